#!/usr/bin/env python3
"""granudamp's Hooke spring and Mindlin friction against LAMMPS's on the same bed of spheres.

The bed of validation/lammps/compare_lammps_3d.py (NUMBER steel spheres, r = 5 mm, in
a closed box, driven horizontally at 27 Hz), its contact law made of the sub-models
LAMMPS composes the same way:

* granudamp: ``normal_law = 'hooke'`` (k_n [N/m], the Hertz secant at the reference
  impact), ``damping_law = 'linear'`` (c from e = 0.6), ``friction_law = 'mindlin'``
  (k_t = 8 G* sqrt(R_eff delta), c_t = x_t c), mu = 0.3, velocity Verlet;
* LAMMPS: ``pair_style granular`` and ``fix wall/gran granular`` with ``hooke k_n c
  tangential mindlin 8G* x_t mu damping velocity limit_damping`` (LAMMPS multiplies
  8 G* by the contact radius sqrt(R_eff delta)), its walls moved by ``wiggle``
  (validation/lammps/lammps_bed.py).

Both start from the same settled bed, perturbed by each seed, at the same step; each
code's work put in per cycle (its E_d in steady state) is averaged over the cycles
after the ramp and the longer MSER transient of the two, with its standard error over
cycles, the seeds pooled (compare_lammps.py's statistics).  Two tangential dashpots:
x_t = 0, where both codes' laws are the same (a sliding spring capped at mu F_n), and
x_t = 1, where they differ in what a sliding contact keeps (granudamp caps the spring
alone, LAMMPS spring plus dashpot; docs/model.md, Sect. 3).

    python benchmarks/bench_laws_vs_lammps.py [--seeds 2] [--cycles 12] [--amplitude 500]
        [--xt 0 1] [--workers 2] [--save FILE]

Not part of the test suite (a few minutes of CPU); skipped, with a message, where LAMMPS
(`lmp`) is not installed.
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation" / "lammps"))
from compare_lammps import (FREQUENCY, common_window, container_frame_work,  # noqa: E402
                            cycle_statistics, differences, table)
from compare_lammps_3d import (NUMBER, RAMP_CYCLES, seeded_sphere_state, sphere_bed,  # noqa: E402
                               sphere_case)
from lammps_bed import (lammps_coefficients, lammps_executable, read_cycle_energy,  # noqa: E402
                        read_timing, run_lammps, write_lammps_sphere_case)
from sphere_runs import initial_spheres, run_spheres  # noqa: E402

# dt = T/12000 = 3.09 us, the step both codes run.  It is above granudamp's stable step
# at x_t = 1 (2.42 us: the densest network of these slip springs, damped by dashpots as
# heavy as the normal one, is that fast; 4.83 us at x_t = 0), and this bed, looser than
# that network, holds there: the case allows it (run.allow_unstable_dt), as a user who has
# measured a bed may
STEPS_PER_CYCLE = 12000


def laws_case(amplitude: float, xt: float, cycles: float, steps: int = STEPS_PER_CYCLE):
    """compare_lammps_3d's bed with friction, its contact Hooke + linear dashpot + Mindlin."""
    cfg = sphere_case(amplitude, True, cycles, steps)
    cfg.contact.normal_law = "hooke"
    cfg.contact.friction_law = "mindlin"
    cfg.contact.tangential_damping_factor = xt
    cfg.run.allow_unstable_dt = True
    return cfg


def law_name(xt: float) -> str:
    return f"hooke + mindlin, x_t = {xt:g}"


def run_granudamp(job: dict) -> dict:
    cfg = laws_case(job["amplitude"], job["xt"], job["cycles"], job["steps_per_cycle"])
    res = run_spheres(cfg, seeded_sphere_state(cfg, job["seed"], job["bed"]))
    skip = int(math.ceil(RAMP_CYCLES))
    return {**job, "code": "granudamp", "cpu_time": res.cpu,
            "input": cycle_statistics(container_frame_work(res), skip)}


def run_lammps_job(job: dict) -> dict:
    cfg = laws_case(job["amplitude"], job["xt"], job["cycles"], job["steps_per_cycle"])
    info = cfg.validate()
    st = seeded_sphere_state(cfg, job["seed"], job["bed"])
    with tempfile.TemporaryDirectory(prefix="granudamp-laws-lammps-") as tmp:
        script = write_lammps_sphere_case(cfg, info, sphere_bed(cfg, info, st), Path(tmp),
                                          job["cycles"], job["steps_per_cycle"], energy=True)
        model = [line for line in script.read_text().splitlines()
                 if line.startswith("pair_coeff")][0]
        run_lammps(Path(tmp))
        timing = read_timing(Path(tmp))
        inp = read_cycle_energy(Path(tmp), 1.0 / FREQUENCY)
    return {**job, "code": "lammps", "cpu_time": timing["CPU"], "pair_coeff": model,
            "timing": timing, "input": cycle_statistics(inp, int(math.ceil(RAMP_CYCLES)))}


def _run(job):
    out = run_lammps_job(job) if job["code"] == "lammps" else run_granudamp(job)
    out.pop("bed")
    return out


def _settle(xt: float):
    """The bed settled on its own law (every seed and both codes start from it)."""
    return initial_spheres(laws_case(500e-6, xt, 1), settle=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--amplitude", type=float, default=500.0, help="container amplitude [um]")
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--cycles", type=int, default=12, help="cycles of each run (2 of ramp)")
    p.add_argument("--xt", type=float, nargs="+", default=[0.0, 1.0],
                   help="tangential dashpots x_t = c_t/c (default: 0 1)")
    p.add_argument("--steps-per-cycle", type=int, default=STEPS_PER_CYCLE)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--save", type=Path, help="write the runs as JSON")
    args = p.parse_args(argv)
    if lammps_executable() is None:
        print("bench_laws_vs_lammps: skipped: LAMMPS is not installed (Debian: apt-get "
              "install lammps, which provides lmp)")
        return 0
    amp = args.amplitude * 1e-6
    cfg = laws_case(amp, args.xt[0], 1, args.steps_per_cycle)
    info = cfg.validate()
    co = lammps_coefficients(cfg, info)
    print(f"bench_laws_vs_lammps: {NUMBER} spheres, {args.amplitude:g} um at {FREQUENCY:g} Hz, "
          f"dt = T/{args.steps_per_cycle} = {info['dt'] * 1e6:.3f} us "
          f"(contact time {info['contact_time'] * 1e6:.2f} us)")
    print(f"  wall: k_n = {co['wall']['kn']:.6g} N/m, c = {co['wall']['eta']:.6g} N s/m, "
          f"8 G* = {co['wall']['kt']:.6g} Pa; pair: k_n = {co['granule']['kn']:.6g} N/m, "
          f"c = {co['granule']['eta']:.6g} N s/m, 8 G* = {co['granule']['kt']:.6g} Pa")
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        beds = dict(zip(args.xt, pool.map(_settle, args.xt)))
        todo = []
        for xt in args.xt:
            for seed in range(args.seeds):
                base = {"amplitude": amp, "friction": True, "seed": seed, "cycles": args.cycles,
                        "steps_per_cycle": args.steps_per_cycle, "study": f"x_t = {xt:g}",
                        "law": law_name(xt), "xt": xt, "bed": beds[xt]}
                todo += [{**base, "code": "granudamp"}, {**base, "code": "lammps"}]
        results = []
        for k, r in enumerate(pool.map(_run, todo), 1):
            results.append(r)
            print(f"  [{k}/{len(todo)}] {r['code']:9s} x_t = {r['xt']:g} seed {r['seed']}: "
                  f"{1e3 * r['input']['mean']:.3f} +- {1e3 * r['input']['error']:.3f} mJ/cycle "
                  f"({r['cpu_time']:.0f} s CPU)", flush=True)
    common_window(results)
    for xt in args.xt:
        study = f"x_t = {xt:g}"
        print(f"\n{study}\n" + table(results, study) + "\n" + differences(results, study))
    lmp = [r for r in results if r["code"] == "lammps"]
    if lmp:
        print(f"\nLAMMPS's input: {lmp[0]['pair_coeff']}")
        t = lmp[0]["timing"]
        print("LAMMPS's time (one run): " + ", ".join(
            f"{k} {t[k]:.1f} s" for k in ("Pair", "Neigh", "Comm", "Output", "Modify", "Other")))
    if args.save:
        args.save.write_text(json.dumps(results, indent=1))
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
