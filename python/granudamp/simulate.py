"""Run one case: set up the grid, settle, advance the kernel in chunks."""

from __future__ import annotations

import time
import warnings
from typing import Callable

import numpy as np

from . import kernel
from .config import Config
from .result import Result, State

__all__ = ["simulate", "initial_state"]

_CHUNK_SECONDS = 0.25  # wall time per kernel call: keeps Ctrl-C and the progress bar responsive


def initial_state(cfg: Config, settle: bool = False) -> State:
    """The paper's grid (MODEL.md Sect. 1) at rest, optionally settled under gravity.

    The returned :class:`State` is editable; pass it to :func:`simulate` (which
    then does not settle again).
    """
    text = cfg.to_namelist_text()
    info = kernel.prepare(text)
    y, pairs, npairs = kernel.initial_state(text, info)
    if settle:
        kernel.settle(text, y, pairs, npairs)
    return State.unpack(y, pairs, npairs, info["number"])


def simulate(cfg: Config, state: State | None = None,
             progress: bool | None | Callable[[int, int], None] = None) -> Result:
    """Simulate the case `cfg` and return its :class:`Result`.

    state:    start here instead of the settled grid (no settling then); a
              state with ``step > 0`` continues that run up to the configured end.
    progress: None: a tqdm bar when stderr is a terminal; True/False: always/never;
              or a callable ``progress(samples_done, samples_total)``.

    Ctrl-C stops the run between kernel chunks and returns the partial result
    (``result.interrupted``).  A blow-up raises :class:`SimulationError` whose
    ``.result`` holds the samples computed before it.
    """
    text = cfg.to_namelist_text()
    info = kernel.prepare(text)
    n = info["number"]
    settle_used = 0.0
    if state is None:
        y, pairs, npairs = kernel.initial_state(text, info)
        if cfg.run.settle_time > 0:
            settle_used = kernel.settle(text, y, pairs, npairs)
        step0 = 0
    else:
        if state.n != n:
            raise ValueError(f"the state has {state.n} granules but the case has {n}")
        if state.pairs is None and cfg.run.topology == "lattice":
            state = state.copy()
            _, p0, n0 = kernel.initial_state(text, info)
            state.pairs = p0[:, :int(n0)].T - 1
        y, pairs, npairs = state.pack(info)
        step0 = int(state.step)
    every = info["output_every"]
    total = info["nsamples"]
    first = step0 // every if step0 % every == 0 else None
    if first is None:
        raise ValueError(f"state.step = {step0} is not a multiple of output_every = {every}")
    nsamp = max(total - first, 0)

    series = np.zeros((nsamp, len(kernel.SERIES)), order="F")
    energy = np.zeros((nsamp, len(kernel.ENERGY)), order="F")
    gran = np.zeros((nsamp, n, len(kernel.GRANULE)), order="F")
    istep = np.array(step0, dtype=np.int64)
    violations = np.array(0, dtype=np.int32)

    bar, callback = _progress(progress, nsamp, info)
    done, interrupted, error = 0, False, ""
    chunk = 1
    try:
        if nsamp > 0:  # the starting sample, then chunks of `every` steps per sample
            done, ierr, msg = _advance_into(text, y, pairs, npairs, istep, 1, 0, series, energy, gran, violations, 0)
            error = msg if ierr else ""
        while done < nsamp and not error:
            m = min(chunk, nsamp - done)
            t0 = time.perf_counter()
            k, ierr, msg = _advance_into(text, y, pairs, npairs, istep, m, every, series, energy, gran, violations, done)
            elapsed = time.perf_counter() - t0
            done += k
            if ierr:
                error = msg
            if bar is not None:
                bar.update(k)
            if callback is not None:
                callback(done, nsamp)
            # aim each kernel call at _CHUNK_SECONDS of wall time
            chunk = max(1, min(4 * chunk, int(chunk * _CHUNK_SECONDS / max(elapsed, 1e-6))))
    except KeyboardInterrupt:
        interrupted = True
        warnings.warn(f"interrupted at t = {istep * info['dt']:.6g} s: returning the "
                      f"{done} of {nsamp} samples computed", RuntimeWarning, stacklevel=2)
    finally:
        if bar is not None:
            bar.close()

    result = Result(
        config=cfg.copy(),
        series={k: series[:done, i].copy() for i, k in enumerate(kernel.SERIES)},
        granules={k: np.array(gran[:done, :, i]) for i, k in enumerate(kernel.GRANULE)},
        energy={k: energy[:done, i].copy() for i, k in enumerate(kernel.ENERGY)},
        info=info,
        final_state=State.unpack(y, pairs, npairs, n, int(istep)),
        namelist=text,
        settle_time_used=settle_used,
        lattice_violations=int(violations),
        interrupted=interrupted,
        error=error,
    )
    if error:
        raise kernel.SimulationError(error, result)
    if result.lattice_violations:
        warnings.warn(f"{result.lattice_violations} sampled overlaps between lattice "
                      "non-neighbours: the lattice topology assumption failed in this run",
                      RuntimeWarning, stacklevel=2)
    return result


def _advance_into(text, y, pairs, npairs, istep, m, every, series, energy, gran, violations, at):
    """Advance m samples into rows at..at+m of the output arrays."""
    s = np.zeros((m, series.shape[1]), order="F")
    e = np.zeros((m, energy.shape[1]), order="F")
    g = np.zeros((m, gran.shape[1], gran.shape[2]), order="F")
    k, ierr, msg = kernel.advance(text, y, pairs, npairs, istep, m, every, s, e, g, violations)
    series[at:at + k] = s[:k]
    energy[at:at + k] = e[:k]
    gran[at:at + k] = g[:k]
    return k, ierr, msg


def _progress(progress, total, info):
    if callable(progress) and not isinstance(progress, bool):
        return None, progress
    if progress is False or total == 0:
        return None, None
    from tqdm.auto import tqdm

    bar = tqdm(total=total, unit="sample", desc=f"granudamp n={info['number']}",
               disable=None if progress is None else False, leave=False)
    return bar, None
