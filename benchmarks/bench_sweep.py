"""Wall time of the default sweep (1-7 kg on cases/paper_sweep.nml) on this machine.

Runs `granudamp.sweep` into a temporary file with the local worker processes
and compares against two baselines measured in the same run: the serial time
(the sum of the cases' own wall times) for the parallel speed-up, and the
target of 5 minutes on 2 cores.

    python benchmarks/bench_sweep.py [--workers N] [--masses 1 2 3 4 5 6 7] [--set run.cycles=80]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import granudamp as gd

TARGET_S = 300.0


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--masses", type=float, nargs="+", default=[1, 2, 3, 4, 5, 6, 7])
    p.add_argument("--set", action="append", default=[])
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "bench_sweep.h5"
        t0 = time.perf_counter()
        res = gd.sweep(masses=args.masses, out=out, workers=args.workers, overrides=args.set,
                       progress=False)
        wall = time.perf_counter() - t0
    s = res.summary
    serial = float(np.sum(s["wall_time"]))
    workers = args.workers or os.cpu_count()
    print(f"default sweep: {len(res.names)} cases, {workers} workers, {os.cpu_count()} cores")
    for name, w, n in zip(res.names, s["wall_time"], s["number"]):
        print(f"  {name:24s} {int(n):4d} granules  {w:7.1f} s")
    print(f"wall time {wall:.1f} s; serial (sum of cases) {serial:.1f} s; "
          f"parallel speed-up {serial / wall:.2f}x on {workers} workers")
    print(f"target: whole default sweep under {TARGET_S:.0f} s on 2 cores: "
          f"{'met' if wall <= TARGET_S else 'MISSED'} ({wall / TARGET_S:.2f} of the target)")


if __name__ == "__main__":
    main()
