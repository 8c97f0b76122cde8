"""Frequency response by stepped sine, as a shaker test does it.

The coupled system (primary M, K, C on a moving base, carrying the granules) is
driven at each frequency of a list in turn, up, down or both.  The state
carries over from one frequency to the next: the bed is never reset, so the
hysteresis of a nonlinear damper (an up sweep and a down sweep that jump at
different frequencies) is physical and shows.  Each step runs at least
``cycles`` cycles and then on until it is steady and its damping ratio is known
to ``precision`` (at most ``max_cycles``), and is analysed on its cycles after
the transient (MSER) with the paper's analysis and its errors.

At a step the clock restarts (t = 0) with the base at the same place: x_b is
continuous, and the base velocity changes from -a/w_1 to -a/w_2, by
a |dw|/w^2 (1 % of its amplitude for a 1 % frequency step); the primary's and
the granules' state are continuous.  The first step ramps the excitation in
over ``excitation.ramp_cycles``; the later ones do not.

The file is kept by :mod:`granudamp.frffile` (resumable, complete at every moment).
"""

from __future__ import annotations

import itertools
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, wait
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from .analysis import analyze
from .config import Config, ConfigError
from .frffile import (KEPT_SCALARS, FrfResult, closed_form_amplitude, finished_steps, init_file,
                      last_state, load_frf, write_step)
from .result import State
from .simulate import simulate
from .sweep import worker_pool
from .sweepfile import atomic_update

__all__ = ["frf", "run_step", "load_frf", "FrfResult", "closed_form_amplitude",
           "DEFAULT_FRF_PRECISION", "DEFAULT_FRF_MAX_CYCLES", "DEFAULT_FRF_CYCLES"]

#: relative standard error of xi each step runs to [-]
DEFAULT_FRF_PRECISION = 0.05
#: longest a step may run [cycles]
DEFAULT_FRF_MAX_CYCLES = 200
#: least cycles of a step [cycles]
DEFAULT_FRF_CYCLES = 30


def _chains(masses, frequencies, direction):
    freqs = sorted(float(f) for f in frequencies)
    ways = {"up": ("up",), "down": ("down",), "both": ("up", "down")}.get(direction)
    if ways is None:
        raise ConfigError(f"direction = {direction!r} is not allowed: it must be 'up', "
                          "'down' or 'both'")
    out = []
    for m, way in itertools.product(masses, ways):
        out.append((f"m{m:g}kg_{way}", float(m), way, freqs if way == "up" else freqs[::-1]))
    return out


def _step_case(base: Config, mass: float, frequency: float, first: bool, cycles: int) -> Config:
    cfg = base.copy()
    cfg.granules.total_mass, cfg.granules.number = float(mass), -1
    cfg.excitation.frequency = float(frequency)
    cfg.run.duration = 0.0
    cfg.output.granule_every = 0
    if first:   # the ramp, then `cycles` cycles
        cfg.run.cycles = int(cycles) + int(np.ceil(cfg.excitation.ramp_cycles))
    else:
        cfg.excitation.ramp_cycles = 0.0
        cfg.run.cycles = int(cycles)
    return cfg


def run_step(text: str, state_arrays, precision, max_cycles) -> dict:
    """One step (in a worker process): simulate from the previous step's bed, analyse."""
    t0 = time.perf_counter()
    cfg = Config.from_namelist_text(text)
    state = None
    if state_arrays is not None:
        info = cfg.validate()
        y, pairs = state_arrays
        state = State.unpack(y, pairs, pairs.shape[1], info["number"], 0)
        state.ledger = np.zeros_like(state.ledger)
        state.impulse = np.zeros_like(state.impulse)
    res = simulate(cfg, state, progress=False, precision=precision, max_cycles=max_cycles)
    if not res.complete:
        raise KeyboardInterrupt("a frequency step was interrupted")
    a = analyze(res)
    y, pairs, npairs = res.final_state.pack(res.info)
    whole = int(np.floor(res.t[-1] * res.info["frequency"] * (1 + 1e-12)))
    return {"analysis": {k: float(getattr(a, k)) for k in KEPT_SCALARS} | {
                "steady": bool(a.steady), "frequency": float(cfg.excitation.frequency)},
            "precision_reached": bool(res.precision_reached),
            "state": (y, np.asarray(pairs)[:, :int(npairs)].copy()),
            "namelist": res.namelist, "cycles_run": whole,
            "wall_time": time.perf_counter() - t0}


def frf(case: str | Path | Config | None = None, *, frequencies: Sequence[float],
        masses: Sequence[float] = (5.0,), direction: str = "up",
        out: str | Path = "granudamp_frf.h5", figures: str | Path | None = None,
        workers: int | None = None, overrides: Iterable[str] | dict = (),
        precision: float | None = DEFAULT_FRF_PRECISION,
        max_cycles: int | None = DEFAULT_FRF_MAX_CYCLES, cycles: int = DEFAULT_FRF_CYCLES,
        overwrite: bool = False, progress: bool | None = None) -> FrfResult:
    """Stepped-sine frequency response of the coupled system for each mass.

    frequencies [Hz] (any order: sorted, then walked up and/or down), masses [kg]
    total granular masses, direction 'up', 'down' or 'both'.  Each step runs at
    least `cycles` cycles and on to `precision` (xi_error/xi) and steadiness, at
    most `max_cycles`.  Chains (mass x direction) run in parallel on `workers`
    processes; a chain's steps run in order, each from the bed the last one left.
    Killed at any moment, the same call continues every chain from its last
    finished step.  `figures`: write frf.png there.
    """
    from .safefile import FileLock, guard_output
    from .sweep import _base_config

    with FileLock(out):                  # a second writer of `out` is refused here
        guard_output(out, inputs=(case if isinstance(case, (str, Path)) else None,),
                     overwrite=True)
        return _frf_locked(case, frequencies=frequencies, masses=masses, direction=direction,
                           out=out, figures=figures, workers=workers, overrides=overrides,
                           precision=precision, max_cycles=max_cycles, cycles=cycles,
                           overwrite=overwrite, progress=progress)


def _frf_locked(case, *, frequencies, masses, direction, out, figures, workers, overrides,
                precision, max_cycles, cycles, overwrite, progress) -> FrfResult:
    """The frequency response, its file locked."""
    from .sweep import _base_config

    base = _base_config(case, overrides)
    if base.excitation.drive != "base":
        raise ConfigError("a frequency response is of the coupled system: excitation.drive "
                          "must be 'base' (for the damper on its own, sweep a container drive)")
    if len(frequencies) == 0 or len(masses) == 0:
        raise ConfigError("the frequency response needs at least one frequency and one mass")
    for f in frequencies:
        if not (np.isfinite(f) and f > 0):
            raise ConfigError(f"frequency = {f!r} Hz is not allowed: it must be > 0")
    if not (isinstance(cycles, (int, np.integer)) and cycles >= 1):
        raise ConfigError(f"cycles = {cycles!r} is not allowed: it must be an integer >= 1")
    chains = _chains(masses, frequencies, direction)
    for _, m, _, fs in chains:
        _step_case(base, m, fs[0], True, cycles).validate()
    out = Path(out)
    settings = {"precision": float("nan") if precision is None else float(precision),
                "max_cycles": int(max_cycles or 0), "cycles": int(cycles)}
    if overwrite and out.exists():
        out.unlink()
    done = finished_steps(out, base, settings)
    if not out.exists():
        atomic_update(out, lambda f: init_file(f, base, settings))
    todo = {name: (m, way, [f for f in fs]) for name, m, way, fs in chains}
    steps_left = sum(len(fs) - len(done.get(name, [])) for name, (m, way, fs) in todo.items())
    if progress is not False and steps_left:
        print(f"granudamp frf: {steps_left} frequency steps in {len(todo)} chain(s), each "
              f"{cycles} to {max_cycles} cycles"
              + ("" if precision is None else f" (xi within {100 * precision:g} %)"),
              file=sys.stderr, flush=True)
    bar = None
    if progress is not False:
        from tqdm.auto import tqdm

        total = sum(len(fs) for _, (_, _, fs) in todo.items())
        bar = tqdm(total=total, initial=total - steps_left, unit="step", desc="granudamp frf",
                   disable=None if progress is None else False)
    computed = 0
    nproc = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    pool = worker_pool(nproc)
    running = {}

    def submit(name):
        m, way, fs = todo[name]
        k = len(done.get(name, []))
        if k >= len(fs):
            return
        state = last_state(out, name) if k else None
        cfg = _step_case(base, m, fs[k], k == 0, cycles)
        fut = pool.submit(run_step, cfg.to_namelist_text(), state, precision, max_cycles)
        running[fut] = (name, k)

    try:
        for name in todo:
            submit(name)
        while running:
            finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for fut in finished:
                name, k = running.pop(fut)
                rec = fut.result()
                m, way, fs = todo[name]
                atomic_update(out, lambda f: write_step(f, name, m, way, k, rec, todo))
                done.setdefault(name, []).append(k)
                computed += 1
                if bar is not None:
                    a = rec["analysis"]
                    bar.set_postfix_str(f"{name} {fs[k]:g} Hz: X = {1e6 * a['X']:.1f} um, "
                                        f"xi = {a['xi']:.4f}")
                    bar.update(1)
                submit(name)
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
        if bar is not None:
            bar.close()
    result = load_frf(out)
    result.computed = computed
    if figures is not None and len(result.summary["frequency"]):
        from .plotting import frf_figure

        frf_figure(out, figures)
    return result
