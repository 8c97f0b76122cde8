"""The package as installed: one version for both programs, type information, licence."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import granudamp as gd
from granudamp._version import kernel_cpu as CPU

from conftest import solver_path

ROOT = Path(__file__).resolve().parent.parent


def test_both_programs_report_the_package_version():
    for cmd, name in (([sys.executable, "-m", "granudamp", "--version"], "granudamp"),
                      ([solver_path(), "--version"], "granudamp-solve")):
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        assert out.stdout.strip() == f"{name} {gd.__version__} (kernel built for cpu={CPU})"


def test_the_build_records_the_cpu_its_kernel_was_compiled_for():
    # meson.options `cpu`: 'native' compiles with -march=native and names the target
    assert CPU == "portable" or re.fullmatch(r"native(, [\w.+-]+)*", CPU), CPU


def test_the_solver_usage_names_version():
    out = subprocess.run([solver_path(), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    assert "--version" in out.stderr


def test_the_installed_package_is_typed():
    assert (Path(gd.__file__).parent / "py.typed").is_file()
    assert not (Path(gd.__file__).parent / "_version.py.in").exists()


def test_the_licence_is_the_one_the_metadata_names():
    import importlib.metadata

    meta = importlib.metadata.metadata("granudamp")
    assert "MIT" in (meta.get("License") or meta.get("License-Expression") or "")
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
