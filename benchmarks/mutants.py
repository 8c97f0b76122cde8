"""Mutation run of the analysis: does the suite catch one-token bugs in it?

Each mutant below changes one token of python/granudamp/apparent_mass.py or
analysis.py (a sign, a variable, an exponent).  For each, the package's Python
source is copied to a scratch directory with the built extension
(granudamp/_kernel*.so of the installed package) beside it, the mutant is
applied to the copy, and the tests named for it run against the copy
(PYTHONPATH), stopping at the first failure.  A mutant is killed when a test
fails, and survives when every test passes.  The unmutated copy runs first and
must pass.  No rebuild is needed: the kernel is not mutated.

    python benchmarks/mutants.py [--only NAME ...] [--list]

prints one line per mutant (killed/survived, the first failing test, seconds)
and the totals; exit status 1 if any mutant survived.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "python" / "granudamp"

SIGNS = "tests/test_signs.py"
DRIVE = (SIGNS, "tests/test_drive.py")
PAPER = (SIGNS, "tests/test_analysis.py")


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str          #: module under python/granudamp
    original: str      #: text that occurs exactly once in it
    mutated: str       #: the same with one token changed
    tests: tuple       #: pytest arguments (files or node ids), fastest first


MUTANTS = [
    # the three the suite once let through
    Mutant("sign of c_eff", "apparent_mass.py",
           "c_eff = -omega * M.imag", "c_eff = omega * M.imag", DRIVE),
    Mutant("sign of the weight in a vertical drive", "apparent_mass.py",
           'return -np.asarray(series["F_gy"]) - total_mass',
           'return -np.asarray(series["F_gy"]) + total_mass', DRIVE),
    Mutant("ke_t for ke_r in the rotational share", "analysis.py",
           "float(ke_r / (ke_t + ke_r))", "float(ke_t / (ke_t + ke_r))", PAPER),
    # more one-token mutants of the drive analysis
    Mutant("sign of E_d_force", "apparent_mass.py",
           '"E_d_force": float(-np.pi * q[_C]', '"E_d_force": float(np.pi * q[_C]', DRIVE),
    Mutant("sign in Im F~ conj(a~)", "apparent_mass.py",
           "fc * as_ - fs * ac", "fc * as_ + fs * ac", DRIVE),
    Mutant("sign in Re F~ conj(a~)", "apparent_mass.py",
           "fc * ac + fs * as_", "fc * ac - fs * as_", DRIVE),
    Mutant("X_c = A_c/w for A_c/w^2", "apparent_mass.py",
           'X_c=est["A_c"] / omega**2', 'X_c=est["A_c"] / omega', DRIVE),
    Mutant("sign of a horizontal drive's force", "apparent_mass.py",
           'return -np.asarray(series["F_gx"])', 'return np.asarray(series["F_gx"])', DRIVE),
    Mutant("sign of the cosine impulse", "apparent_mass.py",
           'return -np.asarray(series["impulse_cos"])', 'return np.asarray(series["impulse_cos"])',
           DRIVE),
    Mutant("kinetic_rotation for kinetic_translation", "analysis.py",
           'ke_t = np.mean(e["kinetic_translation"][sel])',
           'ke_t = np.mean(e["kinetic_rotation"][sel])', PAPER),
    Mutant("the drive's weight from x for y", "apparent_mass.py",
           'if config.primary.direction == "vertical":', 'if config.primary.direction != "vertical":',
           DRIVE),
    # and of the paper's analysis
    Mutant("sign of M + m_eq", "analysis.py",
           "Mt = -stiffness * V / Q", "Mt = stiffness * V / Q", PAPER),
    Mutant("sign of the loop area", "analysis.py",
           "W_f = -Mt * L", "W_f = Mt * L", PAPER),
    Mutant("xi without its factor 2", "analysis.py",
           "xi = C_eq / (2 * np.sqrt(Mt * stiffness))", "xi = C_eq / (1 * np.sqrt(Mt * stiffness))",
           PAPER),
]


def scratch_copy(where: Path) -> Path:
    """The package source with the installed extension beside it, under `where`."""
    import importlib.util

    spec = importlib.util.find_spec("granudamp")
    if spec is None or spec.origin is None:
        sys.exit("mutants: granudamp is not installed in this interpreter (./scripts/setup.sh)")
    built = sorted(Path(spec.origin).parent.glob("_kernel*.so"))
    if not built:
        sys.exit(f"mutants: no built extension beside {spec.origin}; install granudamp first")
    dest = where / "granudamp"
    shutil.copytree(SOURCE, dest, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(built[0], dest / built[0].name)
    return dest


def run_tests(pkg_parent: Path, tests) -> tuple[bool, str, float]:
    """(all passed, the first failing test, seconds) of pytest on the copy."""
    env = dict(os.environ, PYTHONPATH=str(pkg_parent), PYTHONDONTWRITEBYTECODE="1")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                           *tests], cwd=ROOT, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, flags=re.M)
    if proc.returncode not in (0, 1):
        failed = failed or [f"pytest exit {proc.returncode}"]
    return proc.returncode == 0, failed[0] if failed else "", seconds


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", nargs="+", metavar="NAME", help="run the mutants whose name "
                   "contains one of these words")
    p.add_argument("--list", action="store_true", help="list the mutants and exit")
    args = p.parse_args(argv)
    todo = [m for m in MUTANTS if not args.only or any(w in m.name for w in args.only)]
    if args.list:
        for m in todo:
            print(f"{m.name:42s} {m.file}: {m.original!r} -> {m.mutated!r}")
        return 0
    with tempfile.TemporaryDirectory(prefix="granudamp-mutants-") as tmp:
        tmp = Path(tmp)
        pkg = scratch_copy(tmp)
        pristine = {f: (SOURCE / f).read_text() for f in {m.file for m in todo}}
        for m in todo:
            count = pristine[m.file].count(m.original)
            if count != 1:
                sys.exit(f"mutants: {m.name!r}: {m.original!r} occurs {count} times in "
                         f"{m.file} (it must occur once)")
        where = subprocess.run([sys.executable, "-c", "import granudamp; print(granudamp.__file__)"],
                               env=dict(os.environ, PYTHONPATH=str(tmp)), capture_output=True,
                               text=True).stdout.strip()
        if Path(where).parent != pkg:
            sys.exit(f"mutants: the tests would import {where}, not the scratch copy")
        ok, failed, sec = run_tests(tmp, sorted({t for m in todo for t in m.tests}))
        if not ok:
            sys.exit(f"mutants: the unmutated source fails {failed}; fix the suite first")
        print(f"unmutated: the tests pass ({sec:.0f} s)")
        survived = 0
        for m in todo:
            (pkg / m.file).write_text(pristine[m.file].replace(m.original, m.mutated))
            try:
                ok, failed, sec = run_tests(tmp, m.tests)
            finally:
                (pkg / m.file).write_text(pristine[m.file])
            survived += ok
            print(f"{'SURVIVED' if ok else 'killed':>8s}  {m.name:42s} {sec:5.0f} s  "
                  f"{failed}", flush=True)
        print(f"{len(todo) - survived} killed, {survived} survived of {len(todo)} mutants")
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
