"""The race: granudamp against LAMMPS on the same bed, each at the step it needs.

The bed of validation/lammps (162 cylinders, container driven horizontally at
27 Hz, 500 um, mu = 0.3, friction_law 'linear_history' = LAMMPS's law) from
one seeded state, one ramp cycle, then `--cycles` cycles.  For dt = T/N, N in
`--steps` (per cycle), each code reports the work put into the bed over the
cycles after the ramp (granudamp: its ledger, corrected to the container's
frame; LAMMPS: the pseudo-force's work) and its wall time on one core.  A
code's *needed* step is the coarsest from which every finer step's work is
within 1 % of that code's own finest step (its small-step limit), or within
twice the spread of its three finest steps where the bed's chaos parts even
those by more (printed): no step can be asked to beat the chaos.

Printed: the convergence table, then wall time per simulated second of each
code at its needed step (median of `--repeat` timings) and the ratio; and, as
the named baseline of this benchmark, LAMMPS at equal step.  Skipped, with a
message, where LAMMPS (`lmp`) is not installed.

    python benchmarks/bench_vs_lammps.py [--cycles 2] [--steps 4000 8000 16000 32000 64000]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation" / "lammps"))
from compare_lammps import FREQUENCY, bed_case, container_frame_work, seeded_state  # noqa: E402
from lammps_bed import lammps_executable, read_cycle_energy, run_lammps, write_lammps_case  # noqa: E402

import granudamp as gd  # noqa: E402

TOLERANCE = 0.01   # E_d within 1 % of the code's own small-step limit


def case(n_steps: int, cycles: int) -> gd.Config:
    cfg = bed_case(500e-6, friction=True, law="linear_history", cycles=cycles + 1,
                   steps_per_cycle=n_steps)
    cfg.excitation.ramp_cycles = 1.0
    return cfg


def granudamp_run(n_steps, cycles, state):
    cfg = case(n_steps, cycles)
    t0 = time.perf_counter()
    res = gd.simulate(cfg, state, progress=False)
    wall = time.perf_counter() - t0
    return float(container_frame_work(res)[1:].sum()), wall, int(res.info["nsteps"])


def lammps_run(n_steps, cycles, state):
    cfg = case(n_steps, cycles)
    info = cfg.validate()
    with tempfile.TemporaryDirectory(prefix="granudamp-race-") as tmp:
        write_lammps_case(cfg, info, state, Path(tmp), cycles + 1, n_steps)
        loop = run_lammps(Path(tmp))
        e = read_cycle_energy(Path(tmp), 1.0 / FREQUENCY)
    return float(e[1:].sum()), loop, (cycles + 1) * n_steps


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cycles", type=int, default=2, help="cycles after the one ramp cycle")
    p.add_argument("--steps", type=int, nargs="+", default=[4000, 8000, 16000, 32000, 64000],
                   help="steps per drive cycle to try (dt = T/N)")
    p.add_argument("--repeat", type=int, default=3, help="timings at the needed step")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    if lammps_executable() is None:
        print("bench_vs_lammps: skipped: LAMMPS is not installed (apt-get install lammps)")
        return 0
    steps = sorted(args.steps)
    state = seeded_state(case(steps[-1], args.cycles), args.seed)
    rows = {}
    for code, run in (("granudamp", granudamp_run), ("LAMMPS", lammps_run)):
        for n in steps:
            e, wall, nsteps = run(n, args.cycles, state)
            rows[code, n] = (e, wall / nsteps)
            print(f"  {code:9s} dt = T/{n:<6d} ({1e6 / FREQUENCY / n:6.3f} us): work after the "
                  f"ramp {1e3 * e:9.4f} mJ, {1e6 * wall / nsteps:6.1f} us/step", flush=True)
    print("\n| code | dt [us] | work over the cycles after the ramp [mJ] | "
          "off its finest step | us per step |")
    print("|---|---|---|---|---|")
    needed, bands = {}, {}
    for code in ("granudamp", "LAMMPS"):
        ref = rows[code, steps[-1]][0]
        # the bed is chaotic: even steps far below any integration error part its
        # trajectories by a little; the spread of the three finest steps measures that,
        # and a step is good when it is within 1 % or within twice that spread
        fine = np.array([rows[code, m][0] for m in steps[-3:]]) / ref
        bands[code] = max(TOLERANCE, 2 * float(np.std(fine, ddof=1)))
        for n in steps:
            e, per = rows[code, n]
            off = e / ref - 1
            if code not in needed and all(abs(rows[code, m][0] / ref - 1) <= bands[code]
                                          for m in steps if m >= n):
                needed[code] = n
            print(f"| {code} | {1e6 / FREQUENCY / n:.3f} | {1e3 * e:.4f} | {100 * off:+.2f} % "
                  f"| {1e6 * per:.1f} |")
        print(f"  {code}: the three finest steps spread {50 * bands[code]:.2f} % (one standard "
              f"deviation); tolerance {100 * bands[code]:.2f} %")
    # timing at the needed steps, median of repeats; wall time per simulated second
    per_second = {}
    for code, run in (("granudamp", granudamp_run), ("LAMMPS", lammps_run)):
        n = needed[code]
        walls = []
        for _ in range(args.repeat):
            _, wall, nsteps = run(n, args.cycles, state)
            walls.append(wall / nsteps)
        per_second[code] = statistics.median(walls) * n * FREQUENCY
        print(f"\n{code}: needs dt = T/{n} = {1e6 / FREQUENCY / n:.3f} us for the work within "
              f"{100 * bands[code]:.2f} % of its finest step; {statistics.median(walls) * 1e6:.1f} us "
              f"per step (median of {args.repeat}) = {per_second[code]:.1f} s of wall time per "
              "simulated second on one core")
    ratio = per_second["LAMMPS"] / per_second["granudamp"]
    eq = steps[len(steps) // 2]
    eq_ratio = rows["LAMMPS", eq][1] / rows["granudamp", eq][1]
    print(f"\nbaseline LAMMPS: granudamp is {ratio:.2f}x as fast at equal accuracy "
          f"({'ahead' if ratio > 1 else 'behind'}), {eq_ratio:.2f}x at equal step "
          f"(T/{eq}).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
