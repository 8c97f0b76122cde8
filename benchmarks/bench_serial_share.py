"""Threads in one case: the share of a step that one thread runs alone, counted.

Two threads can run a step at most 1/(s + (1 - s)/2) times as fast as one, s the share
of its work outside the parallel regions, and each region wakes the waiting thread
(docs/performance.md, "Threads").  Wall times on a shared machine scatter too much to
show a few per cent of s; instructions do not.  This script runs the beds of
bench_threads.py (5,000 spheres, 20,000 cylinders, unsettled) for `--steps` steps on two
threads under valgrind's callgrind (which runs the threads one at a time and counts
each one's instructions) and prints, per bed and integrator:

- the instructions of a granule-step, on both threads together;
- s: the main thread's instructions in the steps outside the parallel regions, over
  both threads' instructions in the steps;
- the Amdahl bound 1/(s + (1 - s)/2) on two threads;
- the parallel regions a step opens.

With `--baseline DIR` (the folder that holds another build's `granudamp` package, for
instance an install of main) the same figures of that build are printed beside this
one's: the named baseline.  valgrind must be installed (Debian: `apt-get install
valgrind`); a run takes a minute or two per bed and integrator.

    python benchmarks/bench_serial_share.py [--beds spheres cylinders]
        [--integrators verlet rk4] [--steps 40] [--baseline DIR]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_threads import BEDS, RUN  # noqa: E402  (the same beds and the same run)


def counted(namelist: Path, steps: int, folder: Path, pythonpath: str | None) -> dict:
    """Instruction counts of `steps` steps of the case in `namelist` on two threads."""
    out = folder / "cg.%p"
    # waiting threads sleep at once: callgrind runs one thread at a time, and the turns
    # of a spinning thread (the package's default spins 1,000) would count as its work
    env = dict(os.environ, OMP_NUM_THREADS="2", OMP_WAIT_POLICY="PASSIVE", GOMP_SPINCOUNT="0")
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    for f in folder.glob("cg.*"):
        f.unlink()
    subprocess.run(["valgrind", "--tool=callgrind", "--separate-threads=yes",
                    f"--callgrind-out-file={out}", sys.executable, "-c", RUN, str(namelist),
                    str(steps)], check=True, env=env, capture_output=True, text=True)
    threads = sorted(folder.glob("cg.*-*"))
    main = annotate(threads[0])
    # the API's entry (the link-time inliner may fold gd_run's advance into it)
    step = inclusive(main, r"gd_advance_ \[")
    in_regions = inclusive(main, r"\?\?\?:GOMP_parallel \[")
    regions = sum(int(n) for n in re.findall(r">\s+\?\?\?:GOMP_parallel \((\d+)x\)", main))
    # the team's other thread: the one that ran the regions' bodies (not OpenBLAS's)
    others = [annotate(t) for t in threads[1:]]
    worker = max((total(t) for t in others if "omp_fn" in t), default=0)
    return {"step": step, "serial": step - in_regions, "worker": worker,
            "regions": regions / steps}


def annotate(path: Path) -> str:
    return subprocess.run(["callgrind_annotate", "--inclusive=yes", "--tree=calling",
                           "--threshold=100", str(path)],
                          check=True, capture_output=True, text=True).stdout


def inclusive(text: str, name: str) -> int:
    """The inclusive count of the function `name` (a regular expression), 0 if absent."""
    m = re.search(r"^\s*([\d,]+) \([^)]*\)\s+\*\s+\S*" + name, text, re.M)
    return int(m.group(1).replace(",", "")) if m else 0


def total(text: str) -> int:
    m = re.search(r"^\s*([\d,]+) \([^)]*\)\s+PROGRAM TOTALS", text, re.M)
    return int(m.group(1).replace(",", "")) if m else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--beds", nargs="+", choices=list(BEDS), default=list(BEDS))
    p.add_argument("--integrators", nargs="+", choices=["verlet", "rk4"],
                   default=["verlet", "rk4"])
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--baseline", type=Path, default=None,
                   help="folder holding another build's granudamp package")
    args = p.parse_args()
    if shutil.which("valgrind") is None:
        p.error("valgrind is not installed (Debian: apt-get install valgrind)")
    if args.steps < 1:
        p.error(f"--steps {args.steps}: it must be 1 or more")
    if args.baseline is not None and not (args.baseline / "granudamp").is_dir():
        p.error(f"--baseline {args.baseline}: no granudamp package in that folder")
    builds = {"this build": None}
    if args.baseline is not None:
        builds = {"baseline": str(args.baseline), "this build": None}
    folder = Path(tempfile.mkdtemp(prefix="bench_serial_"))
    print(f"{args.steps} steps on 2 threads under callgrind; s = the main thread's "
          f"instructions outside parallel regions over both threads' in the steps")
    print(f"{'bed':>10s} {'n':>6s} {'integr.':>7s} {'build':>10s} {'instr/granule-step':>18s} "
          f"{'s':>7s} {'bound 2 thr':>11s} {'regions/step':>12s}")
    for bed in args.beds:
        make, n = BEDS[bed]
        for integrator in args.integrators:
            cfg = make(n)
            cfg.run.integrator = integrator
            cfg.run.threads = 2
            namelist = folder / f"{bed}_{integrator}.nml"
            namelist.write_text(cfg.to_namelist_text())
            for name, path in builds.items():
                c = counted(namelist, args.steps, folder, path)
                work = c["step"] + c["worker"]
                s = c["serial"] / work
                print(f"{bed:>10s} {n:6d} {integrator:>7s} {name:>10s} "
                      f"{work / (args.steps * n):18.0f} {100 * s:6.2f}% "
                      f"{1 / (s + (1 - s) / 2):10.2f}x {c['regions']:12.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
