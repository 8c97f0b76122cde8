"""Cost per sphere-step from 1,000 to 100,000 spheres: does the 3-D kernel scale as O(n)?

A bed of n spheres (tests/beds.py sphere_box: a hexagonal bed 10 layers deep in a
box as wide as deep, its width growing as sqrt(n), unsettled), `--steps` steps
of each integrator through the kernel with one sample at the end; ns per
sphere-step, median of `--repeat`, and the ratio to the smallest bed (the named
baseline of this benchmark).  Target: flat within 1.5x up to 100,000 spheres.

    python benchmarks/bench_scaling_3d.py [--sizes 1000 10000 100000] [--steps 100]
        [--integrators rk4 verlet]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from granudamp import kernel

TARGET = 1.5

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from beds import sphere_box  # noqa: E402  (the beds, shared with the tests)


def ns_per_step(cfg, steps: int, repeat: int) -> float:
    """Median over `repeat` runs of `steps` kernel steps of `cfg`: ns per granule-step."""
    text = cfg.to_namelist_text()
    info = kernel.prepare(text)
    n = info["number"]
    y0, pairs0, np0 = kernel.initial_state(text, info)
    columns = len(kernel.names("granules_3d" if info.get("dimension", 2) == 3 else "granules"))
    times = []
    for _ in range(repeat):
        y, pairs, npairs = y0.copy(), pairs0.copy(order="F"), np0.copy()
        out = (np.zeros((1, len(kernel.SERIES)), order="F"),
               np.zeros((1, len(kernel.ENERGY)), order="F"),
               np.zeros((1, n, columns), order="F"))
        t0 = time.perf_counter()
        _, ierr, msg = kernel.advance(text, y, pairs, npairs, np.array(0, dtype=np.int64),
                                      1, steps, 0, *out, np.array(0, dtype=np.int32))
        times.append(time.perf_counter() - t0)
        assert ierr == 0, msg
    return statistics.median(times) / (steps * n) * 1e9


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--integrators", nargs="+", default=["rk4", "verlet"])
    args = p.parse_args()
    print(f"bench_scaling_3d: load average {' '.join(f'{v:.2f}' for v in os.getloadavg())} "
          f"at the start")
    print(f"{'spheres':>9s} {'integrator':>10s} {'ns per sphere-step':>19s} "
          f"{'ratio to the smallest':>22s}")
    for integrator in args.integrators:
        base = None
        for n in args.sizes:
            cfg = sphere_box(n)
            cfg.run.integrator = integrator
            ns = ns_per_step(cfg, args.steps, args.repeat)
            base = base or ns
            print(f"{n:9d} {integrator:>10s} {ns:19.1f} {ns / base:22.2f}", flush=True)
    print(f"target: flat within {TARGET}x of the smallest bed")
    print(f"load average at the end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
