"""Cost per granule-step from 200 to 50,000 granules: does the kernel scale as O(n)?

A bed of n granules (random layout, a container 2*sqrt(n) diameters wide, settled
briefly), `--steps` RK4 steps through the kernel with one sample at the end; ns per
granule-step, median of `--repeat`, and the ratio to the smallest bed (the named
baseline of this benchmark).  Target: flat within 1.5x up to 50,000 granules.

    python benchmarks/bench_scaling.py [--sizes 200 2000 20000 50000] [--steps 200]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from granudamp import kernel

TARGET = 1.5

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from beds import wide_bed as case  # noqa: E402  (the beds, shared with the tests)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[200, 2000, 20000, 50000])
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    base = None
    print(f"{'granules':>9s} {'ns per granule-step':>20s} {'ratio to the smallest':>22s}")
    for n in args.sizes:
        cfg = case(n)
        text = cfg.to_namelist_text()
        info = kernel.prepare(text)
        y0, pairs0, np0 = kernel.initial_state(text, info)
        times = []
        for _ in range(args.repeat):
            y, pairs, npairs = y0.copy(), pairs0.copy(order="F"), np0.copy()
            out = (np.zeros((1, len(kernel.SERIES)), order="F"),
                   np.zeros((1, len(kernel.ENERGY)), order="F"), np.zeros((1, n, 6), order="F"))
            t0 = time.perf_counter()
            _, ierr, msg = kernel.advance(text, y, pairs, npairs, np.array(0, dtype=np.int64),
                                          1, args.steps, 0, *out, np.array(0, dtype=np.int32))
            times.append(time.perf_counter() - t0)
            assert ierr == 0, msg
        ns = statistics.median(times) / (args.steps * n) * 1e9
        base = base or ns
        print(f"{n:9d} {ns:20.1f} {ns / base:22.2f}", flush=True)
    print(f"target: flat within {TARGET}x of the smallest bed")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
