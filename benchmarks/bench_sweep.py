"""Wall time of the main job, the default sweep (1-7 kg on cases/paper_sweep.nml, each case
at the default precision), on this machine.

Runs `granudamp.sweep` as the README's command does (default precision and
maximum cycles) into a temporary file with the local worker processes and
compares against two baselines measured in the same run: the serial time (the
sum of the cases' own wall times) for the parallel speed-up, and the target of
120 s on 2 cores.  Prints each case's cycles, precision and time, and the table.

    python benchmarks/bench_sweep.py [--workers N] [--masses 1 2 3 4 5 6 7] [--precision 0.03]
        [--max-cycles 400] [--set run.cycles=80] [--keep DIR]

--keep DIR keeps the sweep file and its figures (as the README's command writes them) in DIR.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import granudamp as gd
from granudamp.sweep import DEFAULT_PRECISION, DEFAULT_SWEEP_MAX_CYCLES
from granudamp.cli import summary_table

TARGET_S = 120.0


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--masses", type=float, nargs="+", default=[1, 2, 3, 4, 5, 6, 7])
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--precision", type=float, default=DEFAULT_PRECISION)
    p.add_argument("--max-cycles", type=int, default=DEFAULT_SWEEP_MAX_CYCLES)
    p.add_argument("--keep", default=None, help="folder to keep the sweep file and figures in")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as d:
        folder = Path(args.keep or d)
        folder.mkdir(parents=True, exist_ok=True)
        out = folder / "granudamp_sweep.h5"
        if out.exists():
            out.unlink()
        t0 = time.perf_counter()
        res = gd.sweep(masses=args.masses, out=out, workers=args.workers, overrides=args.set,
                       precision=args.precision, max_cycles=args.max_cycles, progress=False,
                       figures=folder / "figures")
        wall = time.perf_counter() - t0
    s = res.summary
    serial = float(np.sum(s["wall_time"]))
    workers = args.workers or os.cpu_count()
    print(f"default sweep: {len(res.names)} cases, {workers} workers, {os.cpu_count()} cores, "
          f"precision {100 * args.precision:g} % (at most {args.max_cycles} cycles)")
    for i, name in enumerate(res.names):
        print(f"  {name:24s} {int(s['number'][i]):4d} granules  {s['cycles_run'][i]:4.0f} cycles  "
              f"xi_error/xi {100 * s['xi_error'][i] / s['xi'][i]:4.1f} %"
              f"{'' if s['precision_reached'][i] else ' (not reached)':15s} {s['wall_time'][i]:7.1f} s")
    print(f"wall time {wall:.1f} s; serial (sum of cases) {serial:.1f} s; "
          f"parallel speed-up {serial / wall:.2f}x on {workers} workers")
    print(summary_table(s))
    print(f"target: whole default sweep under {TARGET_S:.0f} s on 2 cores: "
          f"{'met' if wall <= TARGET_S else 'MISSED'} ({wall / TARGET_S:.2f} of the target)")


if __name__ == "__main__":
    main()
