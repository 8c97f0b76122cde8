#!/usr/bin/env bash
# Set up granudamp on a fresh Debian/Ubuntu machine: the Fortran compiler and the
# HDF5 Fortran library (Debian packages), then a virtual environment .venv with
# granudamp built from this checkout (meson-python), its test dependencies and those of
# its documentation (the extras "test" and "docs" of pyproject.toml).
# Safe to run again: it only installs what is missing and rebuilds the package.
set -euo pipefail
cd "$(dirname "$0")/.."

need=()
command -v gfortran >/dev/null 2>&1 || need+=(gfortran)
command -v pkg-config >/dev/null 2>&1 || need+=(pkg-config)
[ -e /usr/include/hdf5/serial/hdf5.mod ] || [ -e /usr/include/hdf5.mod ] || need+=(libhdf5-dev)
if [ ${#need[@]} -gt 0 ]; then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    echo "setup: installing ${need[*]} (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
  elif command -v apt-get >/dev/null 2>&1 && command -v sudo >/dev/null 2>&1; then
    echo "setup: installing ${need[*]} (sudo apt-get)"
    sudo apt-get update -qq
    sudo apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
  else
    echo "setup: granudamp needs a Fortran 2008 compiler and the HDF5 Fortran library." >&2
    echo "  Debian/Ubuntu: apt-get install gfortran libhdf5-dev pkg-config" >&2
    echo "  Fedora:        dnf install gcc-gfortran hdf5-devel pkgconf" >&2
    echo "  conda-forge:   conda install gfortran hdf5 pkg-config" >&2
    exit 1
  fi
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
echo "setup: building and installing granudamp into .venv"
.venv/bin/python -m pip install -q ".[test,docs]"
echo "setup: done ($(.venv/bin/python -c 'import granudamp; print("granudamp", granudamp.__version__)'))"
