"""The race: granudamp against LAMMPS on the same bed, each at the step it needs.

The bed of validation/lammps (steel cylinders, 500 um container amplitude at
27 Hz, mu = 0.3, friction_law 'linear_history' = LAMMPS's law) at three sizes:
the 162 granules of the default case, and the same bed scaled to about 2,000
and 20,000 granules (the columns and the width grow with sqrt(n), so the bed
keeps its shape).  Each bed is settled once (at the coarsest step tried) and
both codes start from that state and run a few cycles (BEDS: the larger beds
fewer, and fewer steps tried, to keep a run to minutes on a shared machine;
the largest bed one cycle at one step, the step both codes need on the smaller
beds).

Each code runs as its users run it:

* granudamp: `gd.simulate` of the case with its quintic ramp over the first
  cycle (its energy ledger is computed at every step, as in every run), one
  entry per integrator of INTEGRATORS;
* LAMMPS: the container's walls moved by ``fix wall/gran ... wiggle``
  (from rest, A (1 - cos w t)), thermo once a cycle, nothing else at every
  step; the work is read from a separate run of the same input with the walls'
  power averaged over each cycle (write_lammps_wiggle_case): the timed run
  follows the same trajectory (checked: the same kinetic energy at the end to
  the last digit) without that cost.

For dt = T/N, N in the bed's steps, each code reports the work put into the
bed over the whole run (granudamp: its ledger, in the container's frame;
LAMMPS: the walls' work, the same in both frames over whole cycles; over the
measured cycles alone a deep bed's work can be near zero or negative, which no
relative tolerance can judge).
A code's *needed* step is the coarsest from which every finer step's work is
within 1 % of that code's own finest, or within twice the spread of its three
finest steps where the bed's chaos parts even those by more (printed).  Then
each code is timed at its needed step, the codes alternating (granudamp,
LAMMPS, granudamp, ...), `--repeat` times; the medians, LAMMPS's timing
breakdown (Pair, Neigh, Comm, Output, Modify, Other) of every timed run, and
the ratio of wall time per simulated second at equal accuracy; beside it the
ratio of CPU time (granudamp: the process's over `gd.simulate`; LAMMPS: its
loop's, from its "% CPU use"), which the machine's other load changes less.  Skipped, with
a message, where LAMMPS (`lmp`) is not installed.

    python benchmarks/bench_vs_lammps.py [--beds 162 2000 20000] [--start 2] [--cycles 2]
        [--steps 4000 8000 16000 32000 64000] [--repeat 3] [--cache DIR]

By default each bed has its own steps and cycles (the larger beds fewer, to keep
a run to minutes: BEDS); --steps, --start and --cycles override them for every bed.
--cache DIR keeps the settled beds (pickles) for the next run.
"""

from __future__ import annotations

import argparse
import math
import os
import pickle
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation" / "lammps"))
from compare_lammps import FREQUENCY, bed_case, container_frame_work, seeded_state  # noqa: E402
from lammps_bed import (TIMING_SECTIONS, lammps_executable, read_cycle_energy,  # noqa: E402
                        read_last_thermo, read_timing, run_lammps, write_lammps_wiggle_case)

import granudamp as gd  # noqa: E402

TOLERANCE = 0.01          # E_d within 1 % of the code's own small-step limit
AMPLITUDE = 500e-6        # container amplitude [m]
INTEGRATORS = ("rk4", "verlet")    # granudamp's integrators in the race (run.integrator)
# granules -> (steps per cycle to try, start cycles, measured cycles): the larger beds
# fewer; granudamp ramps the drive in over the first start cycle
BEDS = {162: ((4000, 8000, 16000, 32000, 64000), 2, 2),
        2000: ((4000, 8000, 16000), 1, 1),
        20000: ((4000,), 0, 1)}
RACE_BED = 162            # the default 5 kg case's bed
RACE_COLUMNS = 20


def case(n: int, n_steps: int, cycles: int, integrator: str = "rk4") -> gd.Config:
    """The race's bed of about `n` granules at dt = T/n_steps for `cycles` cycles."""
    cfg = bed_case(AMPLITUDE, friction=True, law="linear_history", cycles=cycles,
                   steps_per_cycle=n_steps)
    cfg.excitation.ramp_cycles = 1.0
    if n != RACE_BED:        # the same bed, scaled: columns and width as sqrt(n)
        q = int(round(RACE_COLUMNS * math.sqrt(n / RACE_BED)))
        cfg.granules.number = n
        cfg.granules.columns = q
        cfg.container.width *= q / RACE_COLUMNS
    if integrator != "rk4":
        cfg.run.integrator = integrator
    return cfg


def settled(n: int, n_steps: int, seed: int, cache: Path | None, case=case,
            seeded=seeded_state, tag: str = "race_bed") -> gd.State:
    """The settled bed of about `n` granules of `case` (settled at dt = T/n_steps),
    seeded by `seeded` (cfg, seed), cached in `cache` as `tag`_<n>_seed<seed>_T<n_steps>."""
    path = cache / f"{tag}_{n}_seed{seed}_T{n_steps}.pkl" if cache else None
    if path is not None and path.exists():
        return pickle.loads(path.read_bytes())
    t0 = time.perf_counter()
    state = seeded(case(n, n_steps, 1), seed)
    print(f"  settled the bed of {state.n} granules in {time.perf_counter() - t0:.0f} s",
          flush=True)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(pickle.dumps(state))
    return state


def granudamp_run(integrator, case=case, simulate=gd.simulate):
    """A code of the race: granudamp with `integrator` on the beds of `case`, run by
    `simulate` (cfg, state, progress=False)."""
    def run(n, n_steps, start, cycles, state, timed=False):
        cfg = case(n, n_steps, start + cycles, integrator)
        t0, c0 = time.perf_counter(), time.process_time()
        res = simulate(cfg, state, progress=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        nsteps = int(res.info["nsteps"])
        return {"work": float(container_frame_work(res).sum()), "wall": wall, "cpu": cpu,
                "nsteps": nsteps}
    return run


def lammps_runner(case=case, write=write_lammps_wiggle_case):
    """A code of the race: LAMMPS on the beds of `case`, its input written by `write`
    (cfg, info, state, directory, cycles, steps_per_cycle, energy=)."""
    def run(n, n_steps, start, cycles, state, timed=False):
        """timed: the run without the power (its loop time and breakdown); else the energy
        run (its work; its time includes the power's reductions at every step)."""
        cfg = case(n, n_steps, start + cycles)
        info = cfg.validate()
        with tempfile.TemporaryDirectory(prefix="granudamp-race-") as tmp:
            d = Path(tmp)
            write(cfg, info, state, d, start + cycles, n_steps, energy=not timed)
            loop = run_lammps(d)
            timing = read_timing(d)
            out = {"wall": loop, "cpu": timing["CPU"],
                   "nsteps": int(round((start + cycles) * n_steps)),
                   "timing": timing, "last": read_last_thermo(d)}
            if not timed:
                out["work"] = float(read_cycle_energy(d, 1.0 / FREQUENCY).sum())
        return out
    return run


lammps_run = lammps_runner()


def breakdown(t: dict) -> str:
    return ", ".join(f"{k} {t[k]:.3g} s" for k in TIMING_SECTIONS) + f" (loop {t['Loop']:.3g} s)"


def needed_step(rows, code, steps):
    """The coarsest N from which every finer step is within the tolerance of the finest,
    and the tolerance (1 %, or twice the spread of the three finest steps); one step
    tried: that step, tolerance not measured (NaN)."""
    if len(steps) == 1:
        return steps[0], float("nan")
    ref = rows[code, steps[-1]]["work"]
    band = TOLERANCE
    if len(steps) >= 4:
        fine = np.array([rows[code, m]["work"] for m in steps[-3:]]) / ref
        band = max(TOLERANCE, 2 * float(np.std(fine, ddof=1)))
    for n in steps:
        if all(abs(rows[code, m]["work"] / ref - 1) <= band for m in steps if m >= n):
            return n, band
    return steps[-1], band


def race(n, steps, start, cycles, repeat, state, codes):
    """The race of `codes` (name -> run) on the bed `state` of about `n` granules: each
    code's work at every step of `steps`, its needed step, `repeat` timings there."""
    print(f"\n## bed of about {n} granules: {start} start cycles + {cycles}, dt = T/N for N in "
          f"{', '.join(map(str, steps))}", flush=True)
    rows = {}
    for code, run in codes.items():
        for N in steps:
            r = run(n, N, start, cycles, state)
            rows[code, N] = r
            print(f"  {code:16s} dt = T/{N:<6d} ({1e6 / FREQUENCY / N:6.3f} us): work over the "
                  f"run {1e3 * r['work']:9.4f} mJ, {1e6 * r['wall'] / r['nsteps']:7.1f} "
                  f"us/step{' (with the power at every step)' if 'timing' in r else ''}",
                  flush=True)
    print(f"\n| code ({state.n} granules) | " + " | ".join(
        f"T/{N} ({1e6 / FREQUENCY / N:.3f} us)" for N in steps) + " |")
    print("|---|" + "---|" * len(steps))
    needed, bands = {}, {}
    for code in codes:
        needed[code], bands[code] = needed_step(rows, code, steps)
        ref = rows[code, steps[-1]]["work"]
        cells = [f"{100 * (rows[code, N]['work'] / ref - 1):+.2f} %" for N in steps[:-1]]
        print(f"| {code} | " + " | ".join(cells + [f"{1e3 * ref:.4f} mJ"]) + " |")
    for code in codes:
        print(f"  {code}: needs T/{needed[code]} (tolerance {100 * bands[code]:.2f} % of its "
              "finest step)")
    # timing at the needed steps, the codes alternating
    timed = {code: [] for code in codes}
    for k in range(repeat):
        for code, run in codes.items():
            r = run(n, needed[code], start, cycles, state, timed=True)
            timed[code].append(r)
            extra = ""
            if "timing" in r:
                extra = "; " + breakdown(r["timing"])
                if r["last"] != rows[code, needed[code]]["last"]:
                    extra += "; NOT the energy run's trajectory"
            print(f"  timed {k + 1}/{repeat} {code:16s} T/{needed[code]}: "
                  f"{1e6 * r['wall'] / r['nsteps']:.1f} us/step wall, "
                  f"{1e6 * r['cpu'] / r['nsteps']:.1f} us/step CPU{extra}", flush=True)
    out = {}
    for code in codes:
        N = needed[code]
        per = statistics.median(r["wall"] / r["nsteps"] for r in timed[code])
        cpu = statistics.median(r["cpu"] / r["nsteps"] for r in timed[code])
        out[code] = {"N": N, "band": bands[code], "us_per_step": 1e6 * per,
                     "cpu_us_per_step": 1e6 * cpu, "s_per_s": per * N * FREQUENCY,
                     "cpu_s_per_s": cpu * N * FREQUENCY, "granules": state.n,
                     "work": rows[code, steps[-1]]["work"]}
        if "timing" in timed[code][0]:
            out[code]["timing"] = {s: statistics.median(r["timing"][s] for r in timed[code])
                                   for s in ("Loop",) + TIMING_SECTIONS}
    return out


def summary(results, repeat, lmp="LAMMPS (wiggle)") -> None:
    """The race's table (every bed and code: needed step, tolerance, us per step,
    s per simulated s, LAMMPS's breakdown) and each code's speed relative to `lmp`."""
    print("\n| bed | code | needed step | tolerance | us per step (wall, CPU) | "
          "s per simulated s | LAMMPS: Pair, Neigh, Comm, Output, Modify, Other [s] |")
    print("|---|---|---|---|---|---|---|")
    for n, res in results.items():
        for code, r in res.items():
            t = r.get("timing")
            tcell = ", ".join(f"{t[s]:.3g}" for s in TIMING_SECTIONS) if t else ""
            print(f"| {r['granules']} | {code} | T/{r['N']} ({1e6 / FREQUENCY / r['N']:.2f} us) "
                  f"| {100 * r['band']:.2f} % | {r['us_per_step']:.1f}, "
                  f"{r['cpu_us_per_step']:.1f} | {r['s_per_s']:.2f} | {tcell} |")
    print(f"\nbaseline {lmp} at equal accuracy (wall time per simulated second, medians of "
          f"{repeat}; CPU time beside it):")
    for n, res in results.items():
        for code, r in res.items():
            if code != lmp:
                ratio = res[lmp]["s_per_s"] / r["s_per_s"]
                cpu = res[lmp]["cpu_s_per_s"] / r["cpu_s_per_s"]
                print(f"  {r['granules']:6d} granules: {code} is {ratio:.2f}x as fast as LAMMPS "
                      f"({'ahead' if ratio > 1 else 'behind'}; CPU time {cpu:.2f}x)")


def arguments(doc: str, beds) -> argparse.Namespace:
    """The race's command line (`beds`: the default bed sizes)."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--beds", type=int, nargs="+", default=sorted(beds),
                   help=f"bed sizes [granules] (default: {' '.join(map(str, sorted(beds)))})")
    p.add_argument("--start", type=int, default=None, help="cycles to start the drive")
    p.add_argument("--cycles", type=int, default=None, help="cycles measured after the start")
    p.add_argument("--steps", type=int, nargs="+", default=None,
                   help="steps per drive cycle to try (dt = T/N)")
    p.add_argument("--repeat", type=int, default=3, help="timings at the needed step")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cache", type=Path, default=None, help="folder for the settled beds")
    return p.parse_args()


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def run_races(args, beds, settle, codes, name) -> dict:
    """Every bed of `args.beds` (its steps, start and measured cycles from `beds` unless
    the command line sets them), settled by `settle` (n, n_steps, seed, cache), raced."""
    if lammps_executable() is None:
        print(f"{name}: skipped: LAMMPS is not installed (apt-get install lammps)")
        return {}
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    print(f"{name}: load average {load()} on {os.cpu_count()} cores at the start", flush=True)
    results = {}
    for n in args.beds:
        steps, start, cycles = beds.get(n, beds[max(beds)])
        steps = sorted(args.steps or steps)
        start = args.start if args.start is not None else start
        cycles = args.cycles or cycles
        state = settle(n, steps[0], args.seed, args.cache)
        results[n] = race(n, steps, start, cycles, args.repeat, state, codes)
    summary(results, args.repeat)
    print(f"load average at the end: {load()}")
    return results


def main() -> int:
    args = arguments(__doc__, BEDS)
    codes = {f"granudamp ({name})": granudamp_run(name) for name in INTEGRATORS}
    codes["LAMMPS (wiggle)"] = lammps_run
    run_races(args, BEDS, settled, codes, "bench_vs_lammps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
