"""Reference runs: short cases of every kind, hashed, to show a change keeps the numbers.

A change that restructures the kernel, or makes it faster, without meaning to change
the physics must leave every number as it was, bit for bit.  This script runs a set of
short cases that between them take every drive (the base, the container horizontal and
vertical, a vertical primary, a measured signal), every friction and damping law, both
integrators, both shapes, every container (2-D box, 3-D box with and without a lid,
bore), every starting layout, beds of unequal sizes, the lattice topology and given
contact constants, through the Python API and (a few) through ``granudamp-solve``, and
prints a SHA-256 of each run's series, energies, granule snapshots and final state.

    python benchmarks/reference_runs.py --record benchmarks/reference_runs.json
    python benchmarks/reference_runs.py --check benchmarks/reference_runs.json [--cases a b]

``--check`` exits 1 and names the cases whose numbers changed.  The hashes hold for one
compiler and one set of build flags (the file records the compiler's version and the
kernel's CPU, meson.options ``cpu``; a native and a portable build give the same
numbers, as no multiply-add is fused).  ``GRANUDAMP_SOLVE`` names the solver to run
(else the one beside this Python), to check a build installed elsewhere (``pip install
--target DIR``: ``PYTHONPATH=DIR GRANUDAMP_SOLVE=DIR/bin/granudamp-solve``).  A new
compiler may round differently, and the file is then recorded again from the build before
the change.  A change that means to round differently (a product by a stored reciprocal
for a division) records it again after itself, having shown the difference is rounding
(docs/developer.md).  Each case also prints its ledger closure, so a changed hash can be
judged.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np

import granudamp as gd
from granudamp._version import kernel_cpu

ROOT = Path(__file__).resolve().parents[1]


def _base(mass: float = 1.0, cycles: int = 3) -> gd.Config:
    cfg = gd.default_config(total_mass=mass)
    cfg.granules.columns = 10
    cfg.run.cycles = cycles
    cfg.run.settle_time = 0.05
    cfg.excitation.ramp_cycles = 1.0
    return cfg


def _spheres(mass: float = 0.15, container: str = "box", cycles: int = 2) -> gd.Config:
    cfg = _base(mass, cycles)
    cfg.granules.shape = "sphere"
    cfg.container.shape = container
    cfg.container.width = 0.06
    cfg.run.settle_time = 0.03
    return cfg


def _signal_file(directory: Path) -> Path:
    """A measured acceleration: two tones and a slow drift, 0.25 s at 10 kHz [m/s^2]."""
    t = np.arange(0.0, 0.25, 1e-4)
    a = 3.0 * np.sin(2 * np.pi * 30.0 * t) + 0.7 * np.sin(2 * np.pi * 71.0 * t + 0.3) + 0.2 * t
    path = directory / "signal.csv"
    np.savetxt(path, np.column_stack([t, a]), delimiter=",", header="t [s], a [m/s^2]")
    return path


def cases(directory: Path) -> dict[str, gd.Config]:
    """The reference cases by name (a measured signal's file is written into `directory`)."""
    signal = _signal_file(directory)
    out: dict[str, gd.Config] = {}
    out["base_rk4"] = _base()
    out["base_verlet"] = _base().replace(run__integrator="verlet")
    out["base_5kg"] = _base(5.0, cycles=2).replace(granules__columns=20)
    out["container_x_random"] = _base().replace(excitation__drive="container",
                                                excitation__acceleration=6.0,
                                                granules__layout="random", granules__seed=3)
    out["container_y_hex_tsuji"] = _base().replace(
        excitation__drive="container", primary__direction="vertical",
        excitation__acceleration=12.0, granules__layout="hex", contact__damping_law="hertz")
    out["vertical_primary"] = _base().replace(primary__direction="vertical")
    out["lattice_lid"] = _base().replace(run__topology="lattice", container__lid_height=0.041,
                                    excitation__acceleration=8.0)
    out["sgn"] = _base().replace(contact__friction_law="sgn")
    out["regularized"] = _base().replace(contact__friction_law="regularized")
    out["linear_history_verlet"] = _base().replace(contact__friction_law="linear_history",
                                                   run__integrator="verlet")
    out["tension_given_k_c"] = _base().replace(contact__no_tension=False,
                                               contact__k_wall=1.2e10, contact__c_wall=40.0)
    out["measured_base"] = _base().replace(excitation__signal_file=str(signal),
                                           excitation__frequency=30.0, run__cycles=0,
                                           run__duration=0.1)
    out["measured_container"] = _base().replace(excitation__signal_file=str(signal),
                                                excitation__drive="container",
                                                excitation__frequency=30.0, run__cycles=0,
                                                run__duration=0.1)
    out["uniform_discs"] = _base(0.5).replace(granules__radius_distribution="uniform",
                                           granules__radius_spread=0.2,
                                           granules__layout="random", granules__seed=2,
                                           container__width=0.3)
    out["sphere_box_rk4"] = _spheres()
    out["sphere_box_verlet_lh"] = _spheres().replace(run__integrator="verlet",
                                                     contact__friction_law="linear_history")
    out["sphere_box_lid_container_y"] = _spheres().replace(
        container__lid_height=0.05, excitation__drive="container",
        primary__direction="vertical", excitation__acceleration=15.0,
        contact__damping_law="hertz", granules__layout="random")
    out["sphere_bore_rk4"] = _spheres(container="bore")
    out["sphere_bore_verlet_lid_sgn"] = _spheres(container="bore").replace(
        run__integrator="verlet", container__lid_height=0.05, contact__friction_law="sgn")
    out["sphere_lognormal_hex"] = _spheres().replace(
        granules__radius_distribution="lognormal", granules__radius_spread=0.15,
        granules__layout="hex", granules__seed=5)
    out["sphere_regularized_tension"] = _spheres().replace(
        contact__friction_law="regularized", contact__no_tension=False)
    return out


#: cases also run through granudamp-solve (its namelist reader, run loop and HDF5 writer)
SOLVER_CASES = ("base_rk4", "sphere_bore_rk4", "container_y_hex_tsuji")


def _digest(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(np.asarray(arrays[name], dtype=float))
        h.update(name.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _state_arrays(state) -> dict[str, np.ndarray]:
    out = {}
    for name, value in vars(state).items():
        if value is None:
            continue
        out[f"final.{name}"] = np.atleast_1d(np.asarray(value, dtype=float))
    return out


def run_api(cfg: gd.Config) -> dict:
    """One case through gd.simulate: its hash, samples and ledger closure."""
    res = gd.simulate(cfg)
    if res.error:
        raise RuntimeError(res.error)
    arrays = {f"series.{k}": v for k, v in res.series.items()}
    arrays.update({f"energy.{k}": v for k, v in res.energy.items()})
    arrays.update({f"granules.{k}": np.asarray(v) for k, v in res.granules.items()})
    arrays.update(_state_arrays(res.final_state))
    stored = res.energy["stored"]
    closure = float(np.max(np.abs(stored - stored[0] - res.energy["input"]
                                  + res.energy["dissipated"]))
                    / max(np.max(np.abs(res.energy["dissipated"])), 1e-300))
    return {"sha256": _digest(arrays), "samples": int(len(res.series["t"])),
            "closure": closure}


def run_solver(cfg: gd.Config, directory: Path, name: str) -> dict:
    """One case through granudamp-solve: the hash of each floating-point dataset it writes
    (a file format that gains a dataset keeps the others' hashes)."""
    solver = Path(os.environ.get("GRANUDAMP_SOLVE")
                  or Path(sys.executable).with_name("granudamp-solve"))
    out = directory / f"{name}.h5"
    cfg = cfg.replace(output__file=str(out))
    nml = cfg.to_namelist(directory / f"{name}.nml")
    subprocess.run([str(solver), str(nml)], check=True, capture_output=True)
    arrays = {}
    with h5py.File(out, "r") as f:
        def visit(key, obj):
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f":
                arrays[key] = obj[()]
        f.visititems(visit)
    return {name: _digest({name: a}) for name, a in arrays.items()}


def compiler() -> str:
    try:
        return subprocess.run(["gfortran", "--version"], capture_output=True,
                              text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        return "unknown"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--record", metavar="FILE", help="write the hashes to FILE")
    mode.add_argument("--check", metavar="FILE", help="compare with the hashes in FILE")
    ap.add_argument("--cases", nargs="+", metavar="NAME", help="only these cases")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        table = cases(tmp)
        names = args.cases or list(table)
        unknown = sorted(set(names) - set(table))
        if unknown:
            ap.error(f"unknown case(s) {', '.join(unknown)} (known: {', '.join(table)})")
        got = {}
        for name in names:
            entry = run_api(table[name])
            if name in SOLVER_CASES:
                entry["solver_datasets"] = run_solver(table[name], tmp, name)
            got[name] = entry
            print(f"{name:30s} {entry['sha256'][:16]}  samples {entry['samples']:5d}  "
                  f"closure {entry['closure']:.1e}", flush=True)
    if args.record:
        Path(args.record).write_text(json.dumps({"compiler": compiler(), "cpu": kernel_cpu,
                                                 "cases": got}, indent=1) + "\n")
        print(f"recorded {len(got)} cases in {args.record}")
        return 0
    ref = json.loads(Path(args.check).read_text())
    if ref.get("compiler") != compiler():
        print(f"note: recorded with {ref.get('compiler')}, checked with {compiler()}")
    if ref.get("cpu", "portable") != kernel_cpu:
        print(f"note: recorded on a kernel built for cpu={ref.get('cpu', 'portable')}, checked "
              f"on one built for cpu={kernel_cpu} (the same numbers are expected: meson.options)")
    changed = []
    for name, entry in got.items():
        old = ref["cases"].get(name)
        if old is None:
            print(f"{name}: not in {args.check}")
            changed.append(name)
            continue
        if old["sha256"] != entry["sha256"]:
            print(f"{name}: its run changed (closure {old['closure']:.1e} -> "
                  f"{entry['closure']:.1e})")
            changed.append(name)
        before, after = old.get("solver_datasets", {}), entry.get("solver_datasets", {})
        differ = sorted(k for k in set(before) & set(after) if before[k] != after[k])
        if differ:
            print(f"{name}: the solver's file changed in {', '.join(differ)}")
            changed.append(name)
        for k in sorted(set(after) - set(before)):
            print(f"{name}: the solver's file has a new dataset {k}")
        for k in sorted(set(before) - set(after)):
            print(f"{name}: the solver's file no longer has the dataset {k}")
            changed.append(name)
    print(f"{len(got) - len(set(changed))} of {len(got)} cases the same bit for bit")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
