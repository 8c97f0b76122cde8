"""Kernel speed on the default 5 kg case, against the NumPy oracle in the same run.

Prints ns per contact evaluation (every granule pair on the list and every
granule-wall check, four RK4 stages a step), granule-steps per second, and the
speed-up over the pure-NumPy oracle of tests/oracle.py measured now, on this
machine.  Medians of repeated timings; targets: <= 20 ns per contact
evaluation on one core, >= 30x the oracle.

    python benchmarks/bench_kernel.py [--mass 5] [--steps 4000] [--repeat 5]
                                      [--integrator rk4|verlet]

(--integrator verlet: one force evaluation a step; the oracle stays RK4.)
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import granudamp as gd
from granudamp import kernel

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracle import Oracle  # noqa: E402

TARGET_NS = 20.0
TARGET_SPEEDUP = 30.0


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mass", type=float, default=5.0)
    p.add_argument("--steps", type=int, default=4000)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--oracle-steps", type=int, default=20)
    p.add_argument("--integrator", choices=["rk4", "verlet"], default="rk4")
    args = p.parse_args()

    cfg = gd.default_config(total_mass=args.mass)
    cfg.run.integrator = args.integrator
    stages = 4 if args.integrator == "rk4" else 1
    text = cfg.to_namelist_text()
    info = kernel.prepare(text)
    n = info["number"]
    state = gd.initial_state(cfg, settle=True)
    y0, pairs0, np0 = state.pack(info)
    walls = 3 if cfg.container.lid_height <= 0 else 4

    times, evals = [], []
    for _ in range(args.repeat):
        y, pairs, npairs = y0.copy(), pairs0.copy(order="F"), np0.copy()
        istep = np.array(0, dtype=np.int64)
        out = (np.zeros((1, len(kernel.SERIES)), order="F"),
               np.zeros((1, len(kernel.ENERGY)), order="F"),
               np.zeros((1, n, 6), order="F"))
        viol = np.array(0, dtype=np.int32)
        t0 = time.perf_counter()
        k, ierr, msg = kernel.advance(text, y, pairs, npairs, istep, 1, args.steps, 0, *out, viol)
        times.append(time.perf_counter() - t0)
        assert ierr == 0, msg
        evals.append(args.steps * stages * (int(npairs) + walls * n))
    t_kernel = statistics.median(times)
    per_step = t_kernel / args.steps
    ns_eval = t_kernel / statistics.median(evals) * 1e9

    ora = Oracle(cfg, info)
    yo = ora.from_state(state)
    otimes = []
    for _ in range(max(1, args.repeat // 2)):
        t0 = time.perf_counter()
        ora.run(yo, args.oracle_steps)
        otimes.append(time.perf_counter() - t0)
    per_step_oracle = statistics.median(otimes) / args.oracle_steps
    speedup = per_step_oracle / per_step

    print(f"case: default, total mass {args.mass:g} kg, {n} granules, dt = {info['dt']:.3e} s, "
          f"{int(np0)} pairs on the list after settling")
    print(f"kernel: {args.steps} steps x {args.repeat}, median {t_kernel:.3f} s "
          f"(spread {min(times):.3f}-{max(times):.3f} s)")
    print(f"  {per_step * 1e6:.2f} us per {args.integrator} step, {n / per_step:.3e} "
          "granule-steps/s")
    print(f"  {ns_eval:.2f} ns per contact evaluation (pairs on the list + {walls} walls per "
          f"granule, {stages} evaluation(s) a step)   target <= {TARGET_NS:g}: "
          f"{'met' if ns_eval <= TARGET_NS else 'MISSED'}")
    print(f"  one excitation cycle: {2 * np.pi / info['omega'] / info['dt']:.0f} steps, "
          f"{2 * np.pi / info['omega'] / info['dt'] * per_step:.2f} s")
    print(f"baseline, NumPy oracle (tests/oracle.py, all {n * (n - 1) // 2} pairs): "
          f"{per_step_oracle * 1e3:.2f} ms per step")
    print(f"  speed-up of the kernel over the oracle: {speedup:.0f}x   target >= "
          f"{TARGET_SPEEDUP:g}: {'met' if speedup >= TARGET_SPEEDUP else 'MISSED'}")


if __name__ == "__main__":
    main()
