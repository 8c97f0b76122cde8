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
        [--steps 4000 8000 16000 32000 64000] [--repeat 3] [--cache DIR] [--cores 2]

(``--cores N``: each timed run on N cores, granudamp on N threads, LAMMPS on N MPI ranks.)

By default each bed has its own steps and cycles (the larger beds fewer, to keep
a run to minutes: BEDS); --steps, --start and --cycles override them for every bed.
--cache DIR keeps the settled beds (pickles) for the next run.

``--protocol steady`` (the 3-D race's default, bench_vs_lammps_3d.py) decides the
needed step from E_d per cycle in steady state instead: each code at each step from
`--seeds` seeds (the settled bed, its velocities perturbed by each seed), each run
`--start` cycles then `--cycles` more; each run's work per cycle (in steady state the
energy the bed dissipates per cycle, E_d) after its start cycles and its MSER
transient, at least MIN_STEADY_CYCLES of them, gives a mean and its standard error
(granudamp.statistics, honest for correlated cycles); the seeds are pooled
(pool_replicas, which adds their scatter); a code's needed step is the coarsest N from
which every finer step's E_d agrees with its finest step's within 1 % or within two
combined standard errors (`steady_needed_step`).  The runs of the accuracy table go
to `--workers` processes; the timed runs are shorter (`--timing START CYCLES`), one
at a time, the codes alternating.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import pickle
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation" / "lammps"))
from compare_lammps import (FREQUENCY, bed_case, container_frame_work,  # noqa: E402
                            cycle_statistics, seeded_state)
from lammps_bed import (TIMING_SECTIONS, lammps_executable, read_cycle_energy,  # noqa: E402
                        read_last_thermo, read_timing, run_lammps, write_lammps_wiggle_case)

import granudamp as gd  # noqa: E402
from granudamp.statistics import mser_truncation, pool_replicas  # noqa: E402

TOLERANCE = 0.01          # E_d within 1 % of the code's own small-step limit
MIN_STEADY_CYCLES = 10    # cycles in steady state a run of the steady protocol averages
AMPLITUDE = 500e-6        # container amplitude [m]
INTEGRATORS = ("rk4", "verlet")    # granudamp's integrators in the race (run.integrator)
# granules -> (steps per cycle to try, start cycles, measured cycles): the larger beds
# fewer; granudamp ramps the drive in over the first start cycle
BEDS = {162: ((4000, 8000, 16000, 32000, 64000), 2, 2),
        2000: ((4000, 8000, 16000), 1, 1),
        20000: ((4000,), 0, 1)}


@dataclass
class Plan:
    """How a bed is raced: the steps per cycle tried (`steps`; `code_steps` code -> its
    own), the start and measured cycles of each accuracy run, the seeds, the protocol
    ('work': the work over the run; 'steady': E_d per cycle in steady state) and the
    timed runs' (start, cycles) (None: those of the accuracy runs)."""

    steps: tuple
    start: float
    cycles: float
    seeds: int = 1
    protocol: str = "work"
    timing: tuple | None = None
    code_steps: dict = field(default_factory=dict)

    def steps_of(self, code: str) -> tuple:
        return tuple(sorted(self.code_steps.get(code, self.steps)))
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


def granudamp_run(integrator, case=case, simulate=gd.simulate, cores=1):
    """A code of the race: granudamp with `integrator` on the beds of `case`, run by
    `simulate` (cfg, state, progress=False); its timed runs on `cores` threads
    (run.threads), its accuracy runs on one (the same numbers on any number)."""
    def run(n, n_steps, start, cycles, state, timed=False):
        cfg = case(n, n_steps, start + cycles, integrator)
        if timed:
            cfg.run.threads = cores
        t0, c0 = time.perf_counter(), time.process_time()
        res = simulate(cfg, state, progress=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        nsteps = int(res.info["nsteps"])
        per_cycle = container_frame_work(res)
        return {"work": float(per_cycle.sum()), "per_cycle": per_cycle, "wall": wall,
                "cpu": cpu, "nsteps": nsteps}
    return run


def lammps_runner(case=case, write=write_lammps_wiggle_case, cores=1):
    """A code of the race: LAMMPS on the beds of `case`, its input written by `write`
    (cfg, info, state, directory, cycles, steps_per_cycle, energy=); its timed runs on
    `cores` MPI ranks (mpirun: LAMMPS's way to use more cores), its energy runs on one."""
    def run(n, n_steps, start, cycles, state, timed=False):
        """timed: the run without the power (its loop time and breakdown); else the energy
        run (its work; its time includes the power's reductions at every step)."""
        cfg = case(n, n_steps, start + cycles)
        info = cfg.validate()
        with tempfile.TemporaryDirectory(prefix="granudamp-race-") as tmp:
            d = Path(tmp)
            write(cfg, info, state, d, start + cycles, n_steps, energy=not timed)
            loop = run_lammps(d, ranks=cores if timed else 1)
            timing = read_timing(d)
            out = {"wall": loop, "cpu": timing["CPU"], "cores": cores if timed else 1,
                   "nsteps": int(round((start + cycles) * n_steps)),
                   "timing": timing, "last": read_last_thermo(d)}
            if not timed:
                out["per_cycle"] = read_cycle_energy(d, 1.0 / FREQUENCY)
                out["work"] = float(out["per_cycle"].sum())
        return out
    return run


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
        print(f"  {code}: needs T/{needed[code]} " + (
            "(one step tried: accuracy not measured)" if math.isnan(bands[code]) else
            f"(tolerance {100 * bands[code]:.2f} % of its finest step)"))
    # timing at the needed steps, the codes alternating
    timed = {code: [] for code in codes}
    for k in range(repeat):
        for code, run in codes.items():
            r = run(n, needed[code], start, cycles, state, timed=True)
            timed[code].append(r)
            extra = ""
            if "timing" in r:
                extra = "; " + breakdown(r["timing"])
                if r["last"] != rows[code, needed[code]]["last"] and r.get("cores", 1) == 1:
                    extra += "; NOT the energy run's trajectory"   # (N ranks sum in another order)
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


def steady_statistics(per_cycle, start: float) -> dict:
    """E_d of one run in steady state: its work per cycle after the `start` cycles and
    the MSER transient, the mean and its standard error (cycle_statistics).  The
    transient cut keeps at least MIN_STEADY_CYCLES cycles ('capped': MSER would cut
    more); 'short': the run has fewer than that after its start."""
    skip = int(math.ceil(start))
    e = np.asarray(per_cycle, dtype=float)[skip:]
    cut = _mser(e)
    capped = e.size - cut < MIN_STEADY_CYCLES and cut > 0
    if capped:
        cut = max(0, e.size - MIN_STEADY_CYCLES)
    out = cycle_statistics(per_cycle, skip, cut)
    out["capped"] = bool(capped)
    out["short"] = bool(e.size < MIN_STEADY_CYCLES)
    return out


def _mser(e) -> int:
    return mser_truncation(e) if e.size >= 8 else 0


def pooled_seeds(stats) -> tuple[float, float]:
    """E_d over the seeds' runs (each a steady_statistics): pool_replicas's value and
    error (the seeds' own errors and, when larger, their scatter)."""
    pooled = pool_replicas([st["mean"] for st in stats], [st["error"] for st in stats])
    return pooled.value, pooled.error


def agreement(table: dict, N: int, fine: int) -> tuple[float, float, bool]:
    """(relative difference, difference in combined standard errors, agrees) of E_d at
    T/N against T/fine: agrees within TOLERANCE or within two combined errors."""
    (e, s), (e0, s0) = table[N], table[fine]
    rel = e / e0 - 1 if e0 != 0 else float("inf")
    comb = math.hypot(s, s0)
    z = (e - e0) / comb if comb > 0 else float("inf") * (e != e0)
    return rel, z, bool(abs(e - e0) <= TOLERANCE * abs(e0) or abs(e - e0) <= 2 * comb)


def steady_needed_step(table: dict, steps) -> int:
    """The coarsest N of `steps` from which every finer step's E_d (table[N] = (E_d,
    error)) agrees with the finest's (`agreement`)."""
    steps = sorted(steps)
    for N in steps:
        if all(agreement(table, M, steps[-1])[2] for M in steps if M >= N):
            return N
    return steps[-1]


_ACCURACY = {}      # what the accuracy pool's processes inherit (fork): codes and states


def _accuracy_job(job):
    code, n, N, start, cycles, seed = job
    r = _ACCURACY["codes"][code](n, N, start, cycles, _ACCURACY["states"][seed])
    return {"per_cycle": np.asarray(r["per_cycle"], dtype=float), "cpu": r["cpu"],
            "nsteps": r["nsteps"]}


def steady_accuracy(n, plan: Plan, states, codes, workers: int, save: Path | None = None) -> dict:
    """Every code's E_d at each of its steps from every seed's state: {(code, N): {'seeds':
    [steady_statistics], 'E': E_d, 'error': its error}} ([J per cycle]); the runs on
    `workers` processes; every run's work per cycle written to `save` (JSON) as it ends."""
    jobs = [(code, n, N, plan.start, plan.cycles, seed)
            for code in codes for N in plan.steps_of(code) for seed in range(len(states))]
    _ACCURACY.update(codes=codes, states=states)
    t0 = time.perf_counter()
    table = {}
    pool = (ProcessPoolExecutor(workers, mp_context=mp.get_context("fork")) if workers > 1
            else None)
    results = pool.map(_accuracy_job, jobs) if pool else map(_accuracy_job, jobs)
    saved = json.loads(save.read_text()) if save is not None and save.exists() else {"runs": []}
    for (code, _, N, start, _, seed), r in zip(jobs, results):
        if save is not None:
            saved["runs"].append({"bed": n, "code": code, "N": N, "start": start, "seed": seed,
                                  "per_cycle": [float(v) for v in r["per_cycle"]],
                                  "cpu": r["cpu"], "nsteps": r["nsteps"], "load": load()})
            save.write_text(json.dumps(saved, indent=0))
        st = steady_statistics(r["per_cycle"], start)
        st["cpu_us_per_step"] = 1e6 * r["cpu"] / r["nsteps"]
        table.setdefault((code, N), {"seeds": []})["seeds"].append(st)
        flags = (" (transient cut capped)" if st["capped"] else "") + (
            f" (FEWER than {MIN_STEADY_CYCLES} cycles)" if st["short"] else "")
        print(f"  {code:18s} T/{N:<6d} seed {seed}: E_d {1e3 * st['mean']:.4f} +- "
              f"{1e3 * st['error']:.4f} mJ/cycle over {st['cycles']} cycles after "
              f"{st['skip']} + {st['transient']}{flags}", flush=True)
    if pool:
        pool.shutdown()
    for row in table.values():
        row["E"], row["error"] = pooled_seeds(row["seeds"])
    print(f"  ({len(jobs)} runs on {workers} workers, {time.perf_counter() - t0:.0f} s)")
    return table


def steady_race(n, plan: Plan, repeat, states, codes, workers: int = 1,
                save: Path | None = None) -> dict:
    """The race of `codes` on the bed of about `n` granules by the steady protocol: E_d
    in steady state at every step of each code from every seed of `states`, its needed
    step (steady_needed_step), then `repeat` timings there (plan.timing's cycles)."""
    t_start, t_cycles = plan.timing or (plan.start, plan.cycles)
    print(f"\n## bed of about {n} granules: E_d per cycle in steady state, {plan.start} start "
          f"cycles + {plan.cycles}, {len(states)} seed(s); timed over {t_start} + {t_cycles} "
          f"cycles", flush=True)
    acc = steady_accuracy(n, plan, states, codes, workers, save)
    needed, accuracy = {}, {}
    print(f"\n| code ({states[0].n} granules) | T/N: E_d +- s.e. [mJ/cycle] (against the "
          "finest: %, combined errors) |\n|---|---|")
    for code in codes:
        steps = plan.steps_of(code)
        table = {N: (acc[code, N]["E"], acc[code, N]["error"]) for N in steps}
        cells = []
        for N in steps:
            e, err = table[N]
            rel, z, ok = agreement(table, N, steps[-1])
            cells.append(f"T/{N}: {1e3 * e:.4f} +- {1e3 * err:.4f}" + (
                "" if N == steps[-1] else f" ({100 * rel:+.2f} %, {z:+.1f} s.e., "
                f"{'agrees' if ok else 'differs'})"))
        print(f"| {code} | " + "; ".join(cells) + " |")
        needed[code] = steady_needed_step(table, steps)
        rel, z, _ = agreement(table, needed[code], steps[-1])
        accuracy[code] = (f"E_d {100 * rel:+.2f} % ({z:+.1f} s.e.) from T/{steps[-1]}"
                          if needed[code] != steps[-1] else
                          f"its finest step (T/{steps[-1]})" + (
                              "; one step tried, accuracy not measured" if len(steps) == 1
                              else ": no coarser step agrees"))
    for code in codes:
        print(f"  {code}: needs T/{needed[code]} ({accuracy[code]})")
    timed = {code: [] for code in codes}
    for k in range(repeat):
        for code, run in codes.items():
            r = run(n, needed[code], t_start, t_cycles, states[0], timed=True)
            timed[code].append(r)
            extra = "; " + breakdown(r["timing"]) if "timing" in r else ""
            print(f"  timed {k + 1}/{repeat} {code:16s} T/{needed[code]}: "
                  f"{1e6 * r['wall'] / r['nsteps']:.1f} us/step wall, "
                  f"{1e6 * r['cpu'] / r['nsteps']:.1f} us/step CPU{extra}", flush=True)
    out = {}
    for code in codes:
        N = needed[code]
        per = statistics.median(r["wall"] / r["nsteps"] for r in timed[code])
        cpu = statistics.median(r["cpu"] / r["nsteps"] for r in timed[code])
        out[code] = {"N": N, "band": float("nan"), "accuracy": accuracy[code],
                     "us_per_step": 1e6 * per, "cpu_us_per_step": 1e6 * cpu,
                     "s_per_s": per * N * FREQUENCY, "cpu_s_per_s": cpu * N * FREQUENCY,
                     "granules": states[0].n, "E_d": acc[code, N]["E"],
                     "E_d_error": acc[code, N]["error"]}
        if "timing" in timed[code][0]:
            out[code]["timing"] = {s: statistics.median(r["timing"][s] for r in timed[code])
                                   for s in ("Loop",) + TIMING_SECTIONS}
    return out


def summary(results, repeat, lmp="LAMMPS (wiggle)") -> None:
    """The race's table (every bed and code: needed step, tolerance, us per step,
    s per simulated s, LAMMPS's breakdown) and each code's speed relative to `lmp`."""
    print("\n| bed | code | needed step | accuracy | us per step (wall, CPU) | "
          "s per simulated s (wall) | LAMMPS: Pair, Neigh, Comm, Output, Modify, Other [s] |")
    print("|---|---|---|---|---|---|---|")
    for n, res in results.items():
        for code, r in res.items():
            t = r.get("timing")
            tcell = ", ".join(f"{t[s]:.3g}" for s in TIMING_SECTIONS) if t else ""
            band = r.get("accuracy") or ("not measured" if math.isnan(r["band"]) else
                                         f"tolerance {100 * r['band']:.2f} %")
            print(f"| {r['granules']} | {code} | T/{r['N']} ({1e6 / FREQUENCY / r['N']:.2f} us) "
                  f"| {band} | {r['us_per_step']:.1f}, "
                  f"{r['cpu_us_per_step']:.1f} | {r['s_per_s']:.2f} | {tcell} |")
    print(f"\nbaseline {lmp} at equal accuracy (wall time per simulated second, medians of "
          f"{repeat}; CPU time beside it):")
    for n, res in results.items():
        for code, r in res.items():
            if code != lmp:
                ratio = res[lmp]["s_per_s"] / r["s_per_s"]
                cpu = res[lmp]["cpu_s_per_s"] / r["cpu_s_per_s"]
                per_step = res[lmp]["cpu_us_per_step"] / r["cpu_us_per_step"]
                print(f"  {r['granules']:6d} granules: {code} is {ratio:.2f}x as fast as LAMMPS "
                      f"({'ahead' if ratio > 1 else 'behind'}; CPU time {cpu:.2f}x; a step, CPU "
                      f"{per_step:.2f}x)")


def arguments(doc: str, beds, protocol: str = "work", extra=None) -> argparse.Namespace:
    """The race's command line (`beds`: the default bed sizes; `protocol`: the default
    way to decide the needed step; `extra` (parser) adds options)."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--beds", type=int, nargs="+", default=sorted(beds),
                   help=f"bed sizes [granules] (default: {' '.join(map(str, sorted(beds)))})")
    p.add_argument("--start", type=int, default=None, help="cycles to start the drive")
    p.add_argument("--cycles", type=int, default=None, help="cycles measured after the start")
    p.add_argument("--steps", type=int, nargs="+", default=None,
                   help="steps per drive cycle to try (dt = T/N), for every code")
    p.add_argument("--repeat", type=int, default=3, help="timings at the needed step")
    p.add_argument("--seed", type=int, default=0, help="the first seed")
    p.add_argument("--cache", type=Path, default=None, help="folder for the settled beds")
    p.add_argument("--protocol", choices=("work", "steady"), default=protocol,
                   help="the needed step from the work over the run ('work') or from E_d "
                   f"per cycle in steady state ('steady'; default {protocol})")
    p.add_argument("--seeds", type=int, default=None, help="seeds of the steady protocol")
    p.add_argument("--workers", type=int, default=2,
                   help="processes for the steady protocol's accuracy runs (default 2)")
    p.add_argument("--save", type=Path, default=None,
                   help="steady protocol: every accuracy run's work per cycle, appended to "
                   "this JSON file as the runs end")
    p.add_argument("--timing", type=float, nargs=2, default=None, metavar=("START", "CYCLES"),
                   help="start and measured cycles of the timed runs (steady protocol)")
    p.add_argument("--cores", type=int, default=1,
                   help="cores of each timed run: granudamp on as many threads (run.threads), "
                   "LAMMPS on as many MPI ranks (default 1; the accuracy runs use one)")
    if extra is not None:
        extra(p)
    args = p.parse_args()
    for name in ("seeds", "workers", "repeat", "cores"):
        value = getattr(args, name)
        if value is not None and value < 1:
            p.error(f"--{name} = {value}: must be a whole number >= 1")
    if args.cores > (os.cpu_count() or 1):
        p.error(f"--cores = {args.cores}: this machine has {os.cpu_count()} cores")
    return args


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def run_races(args, beds, settle, codes, name, after=None) -> dict:
    """Every bed of `args.beds` (its Plan, or (steps, start, cycles), from `beds` unless
    the command line sets them), settled by `settle` (n, n_steps, seed, cache), raced
    by the plan's protocol (or --protocol); `after` (n, state, results of the bed)
    prints more of each bed."""
    if lammps_executable() is None:
        print(f"{name}: skipped: LAMMPS is not installed (apt-get install lammps)")
        return {}
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    print(f"{name}: load average {load()} on {os.cpu_count()} cores at the start", flush=True)
    results = {}
    for n in args.beds:
        plan = beds.get(n, beds[max(beds)])
        if not isinstance(plan, Plan):
            plan = Plan(*plan)
        steps = tuple(sorted(args.steps or plan.steps))
        plan = Plan(steps, args.start if args.start is not None else plan.start,
                    args.cycles or plan.cycles, args.seeds or plan.seeds, args.protocol,
                    tuple(args.timing) if args.timing else plan.timing,
                    {} if args.steps else plan.code_steps)
        first = min(plan.steps)          # the bed settles at the plan's coarsest common step
        if plan.protocol == "steady":
            states = [settle(n, first, args.seed + k, args.cache) for k in range(plan.seeds)]
            results[n] = steady_race(n, plan, args.repeat, states, codes, args.workers,
                                     args.save)
        else:
            states = [settle(n, first, args.seed, args.cache)]
            results[n] = race(n, list(steps), plan.start, plan.cycles, args.repeat, states[0],
                              codes)
        if after is not None:
            after(n, states[0], results[n])
    summary(results, args.repeat)
    print(f"load average at the end: {load()}")
    return results


def main() -> int:
    args = arguments(__doc__, BEDS)
    codes = {f"granudamp ({name})": granudamp_run(name, cores=args.cores) for name in INTEGRATORS}
    codes["LAMMPS (wiggle)"] = lammps_runner(cores=args.cores)
    run_races(args, BEDS, settled, codes, "bench_vs_lammps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
