"""The 3-D race: granudamp against LAMMPS on the same bed of spheres, each at the step it needs.

The bed of validation/lammps/compare_lammps_3d.py (steel spheres, r = 5 mm, in a
closed box, 500 um container amplitude at 27 Hz, mu = 0.3, friction_law
'linear_history' = LAMMPS's law) at about 1,000 spheres (a box 10 diameters
wide and deep) and scaled to about 20,000 (width and depth growing as n^(1/3),
so the bed keeps its shape; the lid at twice the bed's height).  The race is
benchmarks/bench_vs_lammps.py's (its `race`, runners and table): each bed
settled once, both codes start from that state; each code's work over the run
at every step tried, its needed step (the coarsest within 1 % of its own finest,
or within twice the spread of its three finest where the bed's chaos parts them
more), then `--repeat` timings at the needed steps, the codes alternating,
LAMMPS's Pair/Neigh/Comm/Output/Modify/Other breakdown printed for every timed
run; the medians and the ratios at equal accuracy.  The larger bed runs fewer
cycles at fewer steps (BEDS), to keep it to minutes on a shared machine.

* granudamp: `gd.simulate`, both integrators (run.integrator 'rk4', 'verlet'),
  a one-cycle quintic ramp, its energy ledger computed at every step;
* LAMMPS: the box's six planes moved by ``fix wall/gran ... wiggle x A T``
  (write_lammps_sphere_case), thermo once a cycle; the work from a separate run
  with the walls' power averaged per cycle (the same trajectory).

    python benchmarks/bench_vs_lammps_3d.py [--beds 1000 20000] [--steps ...] [--repeat 3]
        [--cache DIR]

Skipped, with a message, where LAMMPS (`lmp`) is not installed.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation" / "lammps"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_vs_lammps import (AMPLITUDE, INTEGRATORS, arguments, granudamp_run,  # noqa: E402
                             lammps_runner, run_races, settled)
from compare_lammps_3d import seeded_sphere_state, sphere_bed, sphere_case  # noqa: E402
from lammps_bed import write_lammps_sphere_case  # noqa: E402
from sphere_runs import run_spheres  # noqa: E402

import granudamp as gd  # noqa: E402

# spheres -> (steps per cycle to try, start cycles, measured cycles); granudamp ramps the
# drive in over the first cycle.  T/8000 = 4.63 us is the coarsest step granudamp allows
# these spheres (its stable step 5.96 us); the larger bed is timed over 400 steps
BEDS = {1000: ((8000, 16000), 1, 1),
        20000: ((8000,), 0, 0.05)}
RACE_BED = 1000           # spheres of the smaller bed
RACE_SIDE = 10            # its box: width = depth = 10 diameters
SETTLE_TIME = 0.02        # settling of the smaller bed [s] (velocity Verlet); the larger
#                           bed settles for as many sphere-steps: each bed is timed from
#                           the same state by both codes, which is what the race needs


def case(n: int, n_steps: int, cycles: int, integrator: str = "rk4") -> gd.Config:
    """The race's bed of about `n` spheres at dt = T/n_steps for `cycles` cycles."""
    r = gd.default_config().granules.radius
    q = int(round(RACE_SIDE * (n / RACE_BED) ** (1 / 3)))
    layers = n / q**2
    cfg = sphere_case(AMPLITUDE, friction=True, cycles=cycles, steps_per_cycle=n_steps,
                      number=n, width=2 * r * q, lid=2 * layers * 2 * r)
    cfg.excitation.ramp_cycles = 1.0
    cfg.run.integrator = integrator
    cfg.run.settle_time = SETTLE_TIME * RACE_BED / n
    return cfg


def simulate(cfg, state, progress=False):
    """The runner of granudamp's side: the case through the kernel (sphere_runs)."""
    return run_spheres(cfg, state)


def write_spheres(cfg, info, state, directory, cycles, steps_per_cycle, energy=False):
    """write_lammps_sphere_case from a granudamp state (the writer of lammps_runner)."""
    return write_lammps_sphere_case(cfg, info, sphere_bed(cfg, info, state), directory,
                                    cycles, steps_per_cycle, energy=energy)


def main() -> int:
    args = arguments(__doc__, BEDS)
    codes = {f"granudamp ({name})": granudamp_run(name, case, simulate) for name in INTEGRATORS}
    codes["LAMMPS (wiggle)"] = lammps_runner(case, write_spheres)
    settle = functools.partial(settled, case=functools.partial(case, integrator="verlet"),
                               seeded=seeded_sphere_state, tag="race3d_bed")
    run_races(args, BEDS, settle, codes, "bench_vs_lammps_3d")
    return 0


if __name__ == "__main__":
    sys.exit(main())
