#!/usr/bin/env python3
"""granudamp against LAMMPS in 3-D: energy dissipated per cycle by the same bed of spheres.

A bed of NUMBER steel spheres (r = 5 mm) in a closed box (six walls), driven
horizontally at 27 Hz with container amplitudes of 200 and 500 um, with
friction (mu = 0.3) and without, from three seeds each: the settled bed with its
velocities perturbed by 0.1 mm/s (the seed).  Both codes start from the same
positions and velocities and integrate with the same step (T / steps).

The container moves as each code's users move it: granudamp's follows
x_c = -(a/w^2) R(t) sin(w t) with its quintic ramp R over RAMP_CYCLES cycles;
LAMMPS's six planes are moved by ``fix wall/gran ... wiggle x A T``,
x_c = A (1 - cos w t) from rest (write_lammps_sphere_case).  The two drives
differ in phase and in how they start, not in the steady state they drive the
bed into: each code's work put into the bed per cycle (granudamp: its ledger in
the container's frame, container_frame_work; LAMMPS: the walls' work, the same
in both frames over whole cycles, v_c being 0 at every cycle's start), in steady
state the energy the bed dissipates per cycle E_d, is averaged over the cycles
after the ramp and the longer of the two codes' MSER transients; the mean and its
standard error over cycles (granudamp.statistics), the seeds pooled as in 2-D.

granudamp uses friction_law = 'linear_history' (LAMMPS's law) and the linear
damping law with c from the restitution (LAMMPS's ``damping velocity`` with the
same c).

    python validation/lammps/compare_lammps_3d.py            # the full comparison
    python validation/lammps/compare_lammps_3d.py --quick    # 1 seed, 6 cycles

Writes validation/lammps/results_3d.json and prints the table of the
documentation's Validation page.  Skipped, with a message, where LAMMPS (`lmp`)
is absent.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare_lammps import (FREQUENCY, PERTURBATION, common_window,  # noqa: E402
                            container_frame_work, cycle_statistics, differences, table)
from lammps_bed import (SphereBed, lammps_executable, read_cycle_energy,  # noqa: E402
                        run_lammps, write_lammps_sphere_case)
from sphere_runs import SphereState, initial_spheres, run_spheres  # noqa: E402

import granudamp as gd  # noqa: E402

HERE = Path(__file__).resolve().parent
NUMBER = 200              # spheres
WIDTH = 0.08              # box width = depth [m]: 8 diameters
LID = 0.06                # lid height [m] (the bed is about 3 cm deep): six walls
RAMP_CYCLES = 2.0         # granudamp's ramp; LAMMPS starts its wiggle from rest
STEPS_PER_CYCLE = 10000   # dt = T/10000 = 3.70 us, t_c/11.7 for these spheres
INTEGRATOR = "verlet"     # granudamp's velocity Verlet, LAMMPS's integrator
SETTLE_TIME = 0.1         # [s]


def sphere_case(amplitude: float, friction: bool, cycles: float = 40,
                steps_per_cycle: int = STEPS_PER_CYCLE, number: int = NUMBER,
                width: float = WIDTH, lid: float = LID) -> gd.Config:
    """`number` steel spheres in a closed box of `width` x `lid` x `width` [m], the box
    driven horizontally at `amplitude` [m], 27 Hz, for `cycles` cycles at dt = T/steps."""
    cfg = gd.default_config()
    cfg.granules.shape = "sphere"
    cfg.granules.number = number
    cfg.granules.layout = "hex"
    cfg.granules.columns = int(width / (2 * cfg.granules.radius) + 1e-9) - 1
    cfg.container.width = width
    cfg.container.depth = width
    cfg.container.lid_height = lid
    cfg.excitation.drive = "container"
    cfg.excitation.frequency = FREQUENCY
    cfg.excitation.acceleration = amplitude * (2 * math.pi * FREQUENCY)**2
    cfg.excitation.ramp_cycles = RAMP_CYCLES
    cfg.contact.damping_law = "linear"
    cfg.contact.friction_law = "linear_history"
    if not friction:
        cfg.contact.mu_wall = cfg.contact.mu_granule = 0.0
    cfg.run.integrator = INTEGRATOR
    cfg.run.settle_time = SETTLE_TIME
    cfg.run.cycles = max(1, math.ceil(cycles))
    if cycles != int(cycles):               # a part of a cycle (a timing run)
        cfg.run.duration = cycles / FREQUENCY
    cfg.run.dt = 1.0 / FREQUENCY / steps_per_cycle
    cfg.run.output_every = steps_per_cycle  # a sample and a snapshot at every cycle's start
    cfg.output.granule_every = 1
    return cfg


def seeded_sphere_state(cfg: gd.Config, seed: int, bed: SphereState | None = None) -> SphereState:
    """The settled bed (`bed`, else settled here), slip springs cleared (LAMMPS starts
    without history), each velocity component perturbed by N(0, PERTURBATION) with
    this seed."""
    st = bed.copy() if bed is not None else initial_spheres(cfg, settle=True)
    rng = np.random.default_rng(seed)
    for name in ("v_h", "v_v", "v_d"):
        setattr(st, name, getattr(st, name) + rng.normal(0.0, PERTURBATION, st.n))
    st.forget_history()
    return st


def sphere_bed(cfg: gd.Config, info: dict, state: SphereState) -> SphereBed:
    """The spheres of a granudamp `state` as LAMMPS reads them (one radius and mass:
    write_lammps_sphere_case takes mono beds, where every sphere has info's
    particle_mass)."""
    n = state.n
    return SphereBed(x=np.column_stack([state.z_h, state.z_v, state.z_d]),
                     v=np.column_stack([state.v_h, state.v_v, state.v_d]),
                     omega=np.column_stack([state.omega_h, state.omega_v, state.omega]),
                     radius=np.full(n, cfg.granules.radius),
                     mass=np.full(n, info["particle_mass"]))


def run_granudamp(job: dict) -> dict:
    cfg = sphere_case(job["amplitude"], job["friction"], job["cycles"], job["steps_per_cycle"])
    res = run_spheres(cfg, seeded_sphere_state(cfg, job["seed"], job["bed"]))
    skip = int(math.ceil(RAMP_CYCLES))
    return {**job, "code": "granudamp", "law": "linear_history", "wall_time": res.wall,
            "steps": int(res.info["nsteps"]), "spheres": int(res.info["number"]),
            "input": cycle_statistics(container_frame_work(res), skip),
            "dissipated": cycle_statistics(np.diff(res.energy["dissipated"]), skip)}


def run_lammps_job(job: dict) -> dict:
    cfg = sphere_case(job["amplitude"], job["friction"], job["cycles"], job["steps_per_cycle"])
    info = cfg.validate()
    st = seeded_sphere_state(cfg, job["seed"], job["bed"])
    with tempfile.TemporaryDirectory(prefix="granudamp-lammps-3d-") as tmp:
        write_lammps_sphere_case(cfg, info, sphere_bed(cfg, info, st), Path(tmp),
                                 job["cycles"], job["steps_per_cycle"], energy=True)
        t0 = time.perf_counter()
        loop = run_lammps(Path(tmp))
        wall = time.perf_counter() - t0
        inp = read_cycle_energy(Path(tmp), 1.0 / FREQUENCY)
    return {**job, "code": "lammps", "law": "linear_history (LAMMPS)", "wall_time": wall,
            "loop_time": loop, "steps": job["cycles"] * job["steps_per_cycle"],
            "spheres": st.n, "input": cycle_statistics(inp, int(math.ceil(RAMP_CYCLES)))}


def _run(job):
    out = run_lammps_job(job) if job["code"] == "lammps" else run_granudamp(job)
    out.pop("bed")
    return out


def _settle(friction: bool) -> SphereState:
    """The bed settled once for every run of a friction setting (the amplitude acts only
    after settling)."""
    return initial_spheres(sphere_case(200e-6, friction, 1), settle=True)


def jobs(amplitudes, seeds, cycles, steps, beds):
    out = []
    for amp in amplitudes:
        for friction in (True, False):
            for seed in range(seeds):
                base = {"amplitude": amp, "friction": friction, "seed": seed, "cycles": cycles,
                        "steps_per_cycle": steps, "study": "comparison", "bed": beds[friction]}
                out.append({**base, "code": "granudamp", "law": "linear_history"})
                out.append({**base, "code": "lammps"})
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--amplitudes", type=float, nargs="+", default=[200.0, 500.0],
                   help="container amplitudes [um] (default: 200 500)")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--cycles", type=int, default=20, help="cycles of each run")
    p.add_argument("--steps-per-cycle", type=int, default=STEPS_PER_CYCLE)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--quick", action="store_true", help="1 seed, 6 cycles")
    p.add_argument("--out", type=Path, default=HERE / "results_3d.json")
    args = p.parse_args(argv)
    if lammps_executable() is None:
        print("compare_lammps_3d: skipped: LAMMPS is not installed (Debian: apt-get install "
              "lammps, which provides lmp)")
        return 0
    if args.quick:
        args.seeds, args.cycles = 1, 6
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        beds = dict(zip((True, False), pool.map(_settle, (True, False))))
        print(f"compare_lammps_3d: settled the two beds in {time.perf_counter() - t0:.0f} s",
              flush=True)
        todo = jobs([a * 1e-6 for a in args.amplitudes], args.seeds, args.cycles,
                    args.steps_per_cycle, beds)
        steps = sum(j["cycles"] * j["steps_per_cycle"] for j in todo)
        print(f"compare_lammps_3d: {len(todo)} runs of {NUMBER} spheres, {steps:.3g} steps in "
              f"all, on {args.workers} workers", flush=True)
        results = []
        for k, r in enumerate(pool.map(_run, todo), 1):
            results.append(r)
            print(f"  [{k}/{len(todo)}] {r['code']:9s} {1e6 * r['amplitude']:.0f} um "
                  f"friction={r['friction']!s:5s} seed {r['seed']} {r['cycles']} cycles: "
                  f"{1e3 * r['input']['mean']:.3f} +- {1e3 * r['input']['error']:.3f} mJ/cycle "
                  f"({r['wall_time']:.0f} s)", flush=True)
    common_window(results)
    args.out.write_text(json.dumps({"frequency": FREQUENCY, "steps_per_cycle":
                                    args.steps_per_cycle, "perturbation": PERTURBATION,
                                    "spheres": NUMBER, "box": [WIDTH, LID, WIDTH],
                                    "ramp_cycles": RAMP_CYCLES, "integrator": INTEGRATOR,
                                    "runs": results}, indent=1))
    print("\n" + table(results, "comparison"))
    print("\n" + differences(results, "comparison"))
    print(f"\nwrote {args.out} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
