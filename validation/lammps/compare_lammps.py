#!/usr/bin/env python3
"""granudamp against LAMMPS: energy dissipated per cycle by the same bed, same drive.

The bed of the default 5 kg case (162 steel cylinders, 20 columns) in its
container, driven horizontally at 27 Hz with container amplitudes of 200 and
500 um, with friction (mu = 0.3) and without, from three seeds each: the
settled bed with its velocities perturbed by 0.1 mm/s (the seed), so that each
seed is a different trajectory of the chaotic bed.  Both codes start from the
same positions and velocities, integrate with the same step (T / steps), and
report the work put into the bed per cycle in the container's frame (LAMMPS:
the pseudo-force's work; granudamp: its lab-frame work corrected to that frame,
see container_frame_work; in steady state the energy the bed dissipates per
cycle); the cycles after the ramp less the MSER transient give the mean and its
standard error (granudamp.statistics).

granudamp uses friction_law = 'linear_history', LAMMPS's law.  The study of
item 5 (how much of a granudamp-LAMMPS difference is the friction law and how
much too few cycles) runs the 200 um bed with friction longer, with both of
granudamp's history laws.

    python validation/lammps/compare_lammps.py            # the full comparison (~15 min)
    python validation/lammps/compare_lammps.py --quick    # 1 seed, 12 cycles: a smoke test

Writes validation/lammps/results.json and prints the tables of the documentation's Validation page.
Skipped, with a message, where LAMMPS (`lmp`, Debian package `lammps`) is absent.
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
from lammps_bed import lammps_executable, read_cycle_energy, run_lammps, write_lammps_case  # noqa: E402

import granudamp as gd  # noqa: E402
from granudamp.statistics import mean_error, mser_truncation  # noqa: E402

HERE = Path(__file__).resolve().parent
FREQUENCY = 27.0          # [Hz]
STEPS_PER_CYCLE = 16000   # dt = T/16000 = 2.31 us, granudamp's default t_c/32 is 2.4 us
PERTURBATION = 1e-4       # [m/s], the seed's velocity perturbation (standard deviation)


def bed_case(amplitude: float, friction: bool, law: str = "linear_history",
             cycles: int = 40, steps_per_cycle: int = STEPS_PER_CYCLE) -> gd.Config:
    """The default 5 kg bed, container driven horizontally at `amplitude` [m]."""
    cfg = gd.default_config(total_mass=5.0)
    cfg.excitation.drive = "container"
    cfg.excitation.frequency = FREQUENCY
    w = 2 * math.pi * FREQUENCY
    cfg.excitation.acceleration = amplitude * w**2
    cfg.contact.friction_law = law
    if not friction:
        cfg.contact.mu_wall = cfg.contact.mu_granule = 0.0
    cfg.run.cycles = cycles
    cfg.run.dt = 1.0 / FREQUENCY / steps_per_cycle
    cfg.run.output_every = steps_per_cycle // 100
    cfg.output.granule_every = 100          # a snapshot at every cycle's start
    return cfg


def seeded_state(cfg: gd.Config, seed: int) -> gd.State:
    """The settled bed, slip springs cleared (LAMMPS starts without history), velocities
    perturbed by N(0, PERTURBATION) with this seed."""
    st = gd.initial_state(cfg, settle=True)
    rng = np.random.default_rng(seed)
    st.v_h = st.v_h + rng.normal(0.0, PERTURBATION, st.n)
    st.v_v = st.v_v + rng.normal(0.0, PERTURBATION, st.n)
    st.xi_wall = np.zeros_like(st.xi_wall)
    st.xi_pair = np.zeros_like(st.xi_pair) if st.xi_pair is not None else None
    return st


def cycle_statistics(per_cycle: np.ndarray, skip: int, cut: int | None = None) -> dict:
    """Mean and standard error of per-cycle energies after `skip` ramp cycles and the
    transient: `cut` more cycles, or (None) as many as MSER finds."""
    e = np.asarray(per_cycle)[skip:]
    if cut is None:
        cut = mser_truncation(e) if e.size >= 8 else 0
    e = e[cut:]
    mean = float(e.mean())
    se, tau = mean_error(e)
    return {"mean": mean, "error": float(se), "cycles": int(e.size), "transient": int(cut),
            "tau": float(tau), "skip": int(skip), "per_cycle": [float(v) for v in per_cycle]}


def common_window(results) -> None:
    """Compare like with like: every run of one bed (setting, seed, length) is analysed
    over the same cycles, after the longest transient any of them shows."""
    groups = {}
    for r in results:
        groups.setdefault((r["amplitude"], r["friction"], r["seed"], r["cycles"], r["study"]),
                          []).append(r)
    for runs in groups.values():
        cut = max(r["input"]["transient"] for r in runs)
        for r in runs:
            r["input"] = cycle_statistics(r["input"]["per_cycle"], r["input"]["skip"], cut)


def container_frame_work(res) -> np.ndarray:
    """Work put in per cycle as LAMMPS counts it, in the container's frame [J].

    granudamp books the work of the moving walls in the lab frame, W; in the
    container's frame the pseudo-force -m a_c does W' = W - d(m v_c v_cm - m v_c^2/2)
    (m the bed's mass, v_cm its centre-of-mass velocity, v_c the container's): the
    same energy per cycle on average, but not cycle by cycle.  Evaluated at the cycle
    starts, where the run keeps a granule snapshot."""
    m = res.info["total_mass"]
    T = 1.0 / FREQUENCY
    edges = T * np.arange(int(round(res.t[-1] / T)) + 1)
    idx = np.searchsorted(res.t, edges - 1e-9 * T)
    snap = np.searchsorted(res.granule_index, idx)
    v_cm = res.v_h[snap].mean(axis=1)
    v_c = res.xd_m[idx]
    lab = np.diff(res.energy["input"][idx])
    return lab - np.diff(m * v_c * v_cm - 0.5 * m * v_c**2)


def run_granudamp(job: dict) -> dict:
    cfg = bed_case(job["amplitude"], job["friction"], job["law"], job["cycles"],
                   job["steps_per_cycle"])
    st = seeded_state(cfg, job["seed"])
    t0 = time.perf_counter()
    res = gd.simulate(cfg, st, progress=False)
    wall = time.perf_counter() - t0
    T = 1.0 / FREQUENCY
    edges = T * np.arange(job["cycles"] + 1)
    dis = np.diff(np.interp(edges, res.t, res.energy["dissipated"]))
    skip = int(math.ceil(cfg.excitation.ramp_cycles))
    return {**job, "code": "granudamp", "wall_time": wall,
            "steps": int(res.info["nsteps"]),
            "input": cycle_statistics(container_frame_work(res), skip),
            "dissipated": cycle_statistics(dis, skip)}


def run_lammps_job(job: dict) -> dict:
    cfg = bed_case(job["amplitude"], job["friction"], "linear_history", job["cycles"],
                   job["steps_per_cycle"])
    info = cfg.validate()
    st = seeded_state(cfg, job["seed"])
    with tempfile.TemporaryDirectory(prefix="granudamp-lammps-") as tmp:
        write_lammps_case(cfg, info, st, Path(tmp), job["cycles"], job["steps_per_cycle"])
        t0 = time.perf_counter()
        loop = run_lammps(Path(tmp))
        wall = time.perf_counter() - t0
        inp = read_cycle_energy(Path(tmp), 1.0 / FREQUENCY)
    skip = int(math.ceil(cfg.excitation.ramp_cycles))
    return {**job, "code": "lammps", "law": "linear_history (LAMMPS)", "wall_time": wall,
            "loop_time": loop, "steps": job["cycles"] * job["steps_per_cycle"],
            "input": cycle_statistics(inp, skip)}


def _run(job):
    return run_lammps_job(job) if job["code"] == "lammps" else run_granudamp(job)


def jobs(amplitudes, seeds, cycles, long_cycles, steps):
    out = []
    for amp in amplitudes:
        for friction in (True, False):
            for seed in range(seeds):
                base = {"amplitude": amp, "friction": friction, "seed": seed, "cycles": cycles,
                        "steps_per_cycle": steps, "study": "comparison"}
                out.append({**base, "code": "granudamp", "law": "linear_history"})
                out.append({**base, "code": "lammps"})
    if long_cycles:
        for seed in range(seeds):
            base = {"amplitude": 200e-6, "friction": True, "seed": seed, "cycles": long_cycles,
                    "steps_per_cycle": steps, "study": "long"}
            out.append({**base, "code": "granudamp", "law": "linear_history"})
            out.append({**base, "code": "granudamp", "law": "history"})
            out.append({**base, "code": "lammps"})
    return out


def pooled(runs) -> tuple[float, float, float]:
    """Mean over seeds of the per-seed means, its standard error (from the per-seed
    errors and, when larger, the seed-to-seed scatter), and the seed range."""
    m = np.array([r["input"]["mean"] for r in runs])
    e = np.array([r["input"]["error"] for r in runs])
    within = math.sqrt(np.sum(e**2)) / len(m)
    between = float(np.std(m, ddof=1) / math.sqrt(len(m))) if len(m) > 1 else 0.0
    return float(m.mean()), max(within, between), float(np.ptp(m))


def table(results, study: str) -> str:
    rows = [r for r in results if r["study"] == study]
    keys = sorted({(r["amplitude"], r["friction"]) for r in rows}, key=lambda k: (k[0], not k[1]))
    lines = ["| container amplitude | friction | code (law) | seeds: mean +- s.e. [mJ/cycle] "
             "| pooled [mJ/cycle] | seed range | cycles |",
             "|---|---|---|---|---|---|---|"]
    for amp, fr in keys:
        groups = {}
        for r in rows:
            if (r["amplitude"], r["friction"]) == (amp, fr):
                groups.setdefault((r["code"], r["law"]), []).append(r)
        for (code, law), runs in sorted(groups.items()):
            runs.sort(key=lambda r: r["seed"])
            per = ", ".join(f"{1e3 * r['input']['mean']:.3f} +- {1e3 * r['input']['error']:.3f}"
                            for r in runs)
            mean, err, rng = pooled(runs)
            cyc = f"{runs[0]['input']['cycles']}-{max(r['input']['cycles'] for r in runs)}"
            lines.append(f"| {1e6 * amp:.0f} um | {'mu = 0.3' if fr else 'none'} | {code} ({law}) "
                         f"| {per} | {1e3 * mean:.3f} +- {1e3 * err:.3f} | {1e3 * rng:.3f} "
                         f"| {cyc} of {runs[0]['cycles']} |")
    return "\n".join(lines)


def differences(results, study: str) -> str:
    """granudamp minus LAMMPS for each setting, in combined standard errors."""
    rows = [r for r in results if r["study"] == study]
    out = []
    for amp, fr in sorted({(r["amplitude"], r["friction"]) for r in rows}):
        sel = [r for r in rows if (r["amplitude"], r["friction"]) == (amp, fr)]
        lmp = [r for r in sel if r["code"] == "lammps"]
        for law in sorted({r["law"] for r in sel if r["code"] == "granudamp"}):
            g = [r for r in sel if r["code"] == "granudamp" and r["law"] == law]
            (mg, eg, _), (ml, el, _) = pooled(g), pooled(lmp)
            z = (mg - ml) / math.hypot(eg, el) if eg or el else float("nan")
            out.append(f"{1e6 * amp:.0f} um, {'friction' if fr else 'no friction'}, granudamp "
                       f"{law}: {100 * (mg / ml - 1):+.1f} % against LAMMPS (z = {z:+.1f})")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--amplitudes", type=float, nargs="+", default=[200.0, 500.0],
                   help="container amplitudes [um] (default: 200 500)")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--cycles", type=int, default=40, help="cycles of each comparison run")
    p.add_argument("--long-cycles", type=int, default=160,
                   help="cycles of the 200 um friction study (0: skip it)")
    p.add_argument("--steps-per-cycle", type=int, default=STEPS_PER_CYCLE)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--quick", action="store_true", help="1 seed, 12 cycles, no long study")
    p.add_argument("--out", type=Path, default=HERE / "results.json")
    p.add_argument("--reuse-lammps", type=Path, default=None, metavar="RESULTS.json",
                   help="take the LAMMPS runs from an earlier results file (same settings) "
                        "instead of running them again")
    args = p.parse_args(argv)
    if lammps_executable() is None:
        print("compare_lammps: skipped: LAMMPS is not installed (Debian: apt-get install "
              "lammps, which provides lmp)")
        return 0
    if args.quick:
        args.seeds, args.cycles, args.long_cycles = 1, 12, 0
    todo = jobs([a * 1e-6 for a in args.amplitudes], args.seeds, args.cycles,
                args.long_cycles, args.steps_per_cycle)
    reused = []
    if args.reuse_lammps:
        old = json.loads(args.reuse_lammps.read_text())
        key = lambda r: (r["amplitude"], r["friction"], r["seed"], r["cycles"],  # noqa: E731
                         r["steps_per_cycle"], r["study"])
        have = {key(r): r for r in old["runs"] if r["code"] == "lammps"}
        reused = [have[key(j)] for j in todo if j["code"] == "lammps" and key(j) in have]
        todo = [j for j in todo if not (j["code"] == "lammps" and key(j) in have)]
        print(f"compare_lammps: {len(reused)} LAMMPS runs taken from {args.reuse_lammps}")
    steps = sum(j["cycles"] * j["steps_per_cycle"] for j in todo)
    print(f"compare_lammps: {len(todo)} runs, {steps:.3g} steps in all; at about 35 us a "
          f"step, {35e-6 * steps / 60 / args.workers:.0f} min on {args.workers} cores",
          flush=True)
    results = list(reused)
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for k, r in enumerate(pool.map(_run, todo), 1):
            results.append(r)
            print(f"  [{k}/{len(todo)}] {r['code']:9s} {r['law']:24s} "
                  f"{1e6 * r['amplitude']:.0f} um friction={r['friction']!s:5s} "
                  f"seed {r['seed']} {r['cycles']} cycles: "
                  f"{1e3 * r['input']['mean']:.3f} +- {1e3 * r['input']['error']:.3f} mJ/cycle "
                  f"({r['wall_time']:.0f} s)", flush=True)
    common_window(results)
    args.out.write_text(json.dumps({"frequency": FREQUENCY, "steps_per_cycle":
                                    args.steps_per_cycle, "perturbation": PERTURBATION,
                                    "runs": results}, indent=1))
    print("\n" + table(results, "comparison"))
    print("\n" + differences(results, "comparison"))
    if args.long_cycles:
        print("\n" + table(results, "long"))
        print("\n" + differences(results, "long"))
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
