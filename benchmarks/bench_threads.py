"""Threads in one case: the speed-up of run.threads = 2 over 1 on one bed.

Two beds (tests/beds.py): 5,000 spheres (`sphere_box`: a hexagonal bed 10 layers deep
in a box) and 20,000 cylinders (`wide_bed`: hexagonal rows), unsettled, `--steps`
steps through the kernel with one sample at the end.  Each timing runs in a fresh
process; one thread and two alternate (1 2 1 2 ...) `--repeat` times so that the
machine's drift falls on both alike.  Printed per bed and integrator: the medians of
wall time and of CPU time (of the whole process: all its threads) per granule-step, the
speed-up (wall time on one thread over wall time on two, the named baseline being one
thread), the CPU time two threads spend against one (their overhead), the context
switches a step on two threads (each wakes a sleeping thread; bench_serial_share.py
counts the parallel regions), and whether the two final states agree bit for bit
(they must: the numbers do not depend on the number of threads).  The load average
before and after is printed: on a shared machine a second thread only helps when a
core is free, so read the speed-up beside the load.

    python benchmarks/bench_threads.py [--beds spheres cylinders] [--steps 200]
        [--repeat 5] [--integrators verlet rk4] [--threads 2]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from beds import sphere_box, wide_bed  # noqa: E402  (the beds, shared with the tests)

TARGET = 1.8          # the speed-up asked of two threads on 2 cores

BEDS = {"spheres": (sphere_box, 5000), "cylinders": (wide_bed, 20000)}

RUN = r'''
import glob, hashlib, sys, time
import numpy as np
from granudamp import kernel
def switches():   # context switches of all the process's threads so far (Linux)
    n = 0
    for f in glob.glob("/proc/self/task/*/status"):
        for line in open(f):
            if line.startswith(("voluntary_ctxt_switches", "nonvoluntary_ctxt_switches")):
                n += int(line.split()[1])
    return n
text, steps = open(sys.argv[1]).read(), int(sys.argv[2])
info = kernel.prepare(text)
n, cols = int(info["number"]), 6 if int(info["dimension"]) == 2 else 9
y, pairs, npairs = kernel.initial_state(text, info)
y, pairs, npairs = y.copy(), pairs.copy(order="F"), np.copy(npairs)
out = (np.zeros((1, len(kernel.SERIES)), order="F"),
       np.zeros((1, len(kernel.ENERGY)), order="F"), np.zeros((1, n, cols), order="F"))
s0, w0, c0 = switches(), time.perf_counter(), time.process_time()
_, ierr, msg = kernel.advance(text, y, pairs, npairs, np.array(0, dtype=np.int64), 1, steps,
                              0, *out, np.array(0, dtype=np.int32))
w, c = time.perf_counter() - w0, time.process_time() - c0
sw = switches() - s0
assert ierr == 0, msg
print(w / (steps * n) * 1e9, c / (steps * n) * 1e9, int(npairs), sw / steps,
      hashlib.sha256(y.tobytes()).hexdigest())
'''


def timed(namelist: Path, steps: int, env: dict) -> tuple[float, float, int, str, float]:
    """(wall ns, CPU ns) per granule-step of `steps` steps of the case in `namelist`, its
    pairs listed, its final state's hash and the context switches a step (of all the
    process's threads: a sleeping thread woken counts one), in a fresh process."""
    proc = subprocess.run([sys.executable, "-c", RUN, str(namelist), str(steps)],
                          capture_output=True, text=True, check=True, env=env)
    wall, cpu, npairs, sw, digest = proc.stdout.split()[-5:]
    return float(wall), float(cpu), int(npairs), digest, float(sw)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--beds", nargs="+", choices=list(BEDS), default=list(BEDS))
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--integrators", nargs="+", choices=["verlet", "rk4"], default=["verlet"])
    p.add_argument("--threads", type=int, default=2, help="the threads set against one")
    args = p.parse_args()
    if args.threads < 2:
        p.error(f"--threads {args.threads}: it must be 2 or more (set against one thread)")
    folder = Path(tempfile.mkdtemp(prefix="bench_threads_"))
    counts = (1, args.threads)
    print(f"{os.cpu_count()} cores; load average before: "
          f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}", flush=True)
    rows = []
    for bed in args.beds:
        make, n = BEDS[bed]
        for integrator in args.integrators:
            files = {}
            for t in counts:
                cfg = make(n)
                cfg.run.integrator = integrator
                if hasattr(cfg.run, "threads"):
                    cfg.run.threads = t
                files[t] = folder / f"{bed}_{integrator}_{t}.nml"
                files[t].write_text(cfg.to_namelist_text())
            got = {t: [] for t in counts}
            for _ in range(args.repeat):
                for t in counts:
                    env = dict(os.environ, OMP_NUM_THREADS=str(t))
                    got[t].append(timed(files[t], args.steps, env))
            wall = {t: statistics.median(g[0] for g in got[t]) for t in counts}
            cpu = {t: statistics.median(g[1] for g in got[t]) for t in counts}
            ratios = [a[0] / b[0] for a, b in zip(got[1], got[args.threads])]
            woken = statistics.median(g[4] for g in got[args.threads])
            same = len({g[3] for t in counts for g in got[t]}) == 1
            rows.append((bed, n, integrator, got[1][0][2], wall, cpu, ratios, same, woken))
            print(f"  {bed} {integrator}: done", flush=True)
    print(f"load average after:  {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    t2 = args.threads
    print(f"\n{args.steps} steps a timing, {args.repeat} alternated pairs, medians "
          f"(ns per granule-step; speed-up: wall on 1 thread / wall on {t2}, median of the "
          f"pairs' ratios and their range; target {TARGET}x):")
    print(f"{'bed':>10s} {'n':>6s} {'integr.':>7s} {'pairs':>7s} {'wall 1':>8s} "
          f"{f'wall {t2}':>8s} {'speed-up':>9s} {'range':>11s} {'CPU 1':>8s} {f'CPU {t2}':>8s} "
          f"{f'CPU {t2}/1':>8s} {'switches':>8s} {'same bits':>9s}")
    for bed, n, integrator, npairs, wall, cpu, ratios, same, woken in rows:
        print(f"{bed:>10s} {n:6d} {integrator:>7s} {npairs:7d} {wall[1]:8.1f} {wall[t2]:8.1f} "
              f"{statistics.median(ratios):9.2f} {f'{min(ratios):.2f}-{max(ratios):.2f}':>11s} "
              f"{cpu[1]:8.1f} {cpu[t2]:8.1f} {cpu[t2] / cpu[1]:8.2f} {woken:8.1f} "
              f"{'yes' if same else 'NO':>9s}")
    print(f"(switches: context switches a step on {t2} threads, median; each wakes a "
          f"sleeping thread at a parallel region or barrier)")
    return 0 if all(r[7] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
