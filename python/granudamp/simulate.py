"""Run one case: set up the grid, settle, advance the kernel in chunks.

A run goes to its configured end (``run.cycles`` or ``run.duration``), or, with
``precision``, keeps going past it until the damping ratio is known to that
relative standard error and the run is steady (at most ``max_cycles``).
"""

from __future__ import annotations

import contextlib
import math
import os
import time
import warnings
from pathlib import Path
from typing import Callable

import numpy as np

from .progress import counted
from . import kernel
from .config import Config
from .errors import ConfigError
from .closure import LedgerWarning
from .result import (Result, State, carry_replica_mark, closure_warning, load, mark_replica,
                     write_replicas)
from .resultfile import FileArray, ResultWriter, append_run, granule_columns
from .safefile import borrowed_locks, held_locks
from .settling import settle as settle_bed
from .signalfile import Signal, case_signal, check_resume
from .workers import note_stop, stop_asked, worker_pool

__all__ = ["simulate", "initial_state", "resume", "run_replicas", "continue_beside",
           "keep_longer", "to_cycles", "DEFAULT_MAX_CYCLES"]

_CHUNK_SECONDS = 0.25  # wall time per kernel call: keeps Ctrl-C and the progress bar responsive
_SNAPSHOT_BYTES = 16 * 2**20   # granule snapshots a kernel call may hand over at once [B]
#: most excitation cycles a run to a precision may take
DEFAULT_MAX_CYCLES = 600


def initial_state(cfg: Config, settle: bool = False) -> State:
    """The starting bed of `cfg` at rest, optionally settled under gravity.

    The bed is ``granules.layout``: the paper's grid, a hexagonal packing or a
    random one (docs/model.md, Sect. 1).  The returned :class:`State` is editable; pass it to :func:`simulate` (which
    then does not settle again).
    """
    text = cfg.to_namelist_text()
    signal = case_signal(cfg)
    info = kernel.prepare(text, signal)
    y, pairs, npairs = kernel.initial_state(text, info, signal)
    if settle:
        settle_bed(text, y, pairs, npairs, signal)
    return State.unpack(y, pairs, npairs, info)


def simulate(cfg: Config, state: State | None = None,
             progress: bool | None | Callable[[int, int], None] = None, *,
             precision: float | None = None, max_cycles: int | None = None,
             history: Result | None = None, out: str | Path | None = None,
             signal: Signal | None = None,
             replicas: int = 1, cost: dict | None = None) -> Result:
    """Simulate the case `cfg` and return its :class:`Result`.

    state:      start here instead of the settled grid (no settling then); a
                state with ``step > 0`` continues that run up to the configured end.
    progress:   None or True: a tqdm bar on a terminal or in Jupyter, else log lines
                (start with the plan, every few seconds, end: granudamp.progress);
                False: nothing; or a callable ``progress(samples_done, samples_total)``.
    precision:  run past the configured end (``run.cycles`` is then the least)
                until ``xi_error / xi <= precision`` [-] on the cycles after the
                transient and the run is steady, or ``max_cycles`` (default
                600) cycles are done; ``result.precision_reached`` says which.
                The result's config then records the run as ``run.duration``.
    history:    the result that ended at `state` (a resumed run): its samples count
                in the precision checks.
    out:        an HDF5 file the run is written to as it goes (granudamp.resultfile),
                readable at every moment and kept if the run is killed; the result's
                granule arrays are then read from it when used, so memory does not
                grow with the run.  With `history`, the file starts with its samples.
    signal:     the case's measured drive already read (granudamp.signalfile); None:
                ``excitation.signal_file`` is read once, here, and its samples drive
                the whole run (a file replaced meanwhile changes nothing).  The
                result records its absolute path and SHA-256.
    replicas:   run this many independent starts of the case (granudamp.replicas), in
                parallel where cores allow, and pool their estimates; the result is
                replica 0 with ``result.replicas`` (a ReplicaSet: every replica and the
                pooled estimates) and, with `precision`, the rule applies to the pooled
                error.  With `out`, replica r >= 1 goes to ``<out stem>.replica<r>.h5``
                and `out` gains the group ``/replicas``.
    cost:       a dict to which the run adds the CPU time [s] of this process it spent
                in each part: ``'settle'`` (settling the bed), ``'kernel'`` (the kernel's
                steps), ``'checks'`` (the precision checks), and ``'check_count'``
                (how many checks); several runs given one dict add up.

    Ctrl-C stops the run between kernel chunks and returns the partial result
    (``result.interrupted``).  A blow-up raises :class:`SimulationError` whose
    ``.result`` holds the samples computed before it.  A run whose energy ledger does
    not close within ``CLOSURE_LIMIT`` warns so in one line, a
    :class:`granudamp.closure.LedgerWarning` (a ``RuntimeWarning``).
    """
    if not (isinstance(replicas, (int, np.integer)) and not isinstance(replicas, bool)
            and replicas == 1):
        return _simulate_replicas(cfg, state, progress, precision, max_cycles, history, out,
                                  replicas, cost)
    if signal is None:
        signal = case_signal(cfg)
    elif not cfg.excitation.signal_file.strip():
        raise ValueError(f"signal = {signal.path} is given but the case has no "
                         "excitation.signal_file: set it, or give no signal")
    if (history is not None and history.signal_sha256 and signal is not None
            and signal.sha256 != history.signal_sha256):
        raise ConfigError(f"the run to continue was driven by {history.signal_file} of SHA-256 "
                          f"{history.signal_sha256[:16]}..., this one by {signal.path} "
                          f"({signal.sha256[:16]}...): a continued run keeps its drive")
    run_cfg = cfg
    if precision is not None:
        run_cfg = _extended(cfg, precision, max_cycles, signal)
    text = run_cfg.to_namelist_text()
    info = kernel.prepare(text, signal)
    n = info["number"]
    if out is None:
        _check_held_snapshots(info)
    settle_used = settle_moving = 0.0
    cpu_settle = 0.0
    if state is None:
        y, pairs, npairs = kernel.initial_state(text, info, signal)
        if cfg.run.settle_time > 0:
            cpu0 = time.process_time()
            settle_used, settle_moving = settle_bed(text, y, pairs, npairs, signal)
            cpu_settle = time.process_time() - cpu0
        step0 = 0
    else:
        if state.n != n:
            raise ValueError(f"the state has {counted(state.n, 'granule')} but the case has {n}")
        if state.pairs is None and cfg.run.topology == "lattice":
            state = state.copy()
            _, p0, n0 = kernel.initial_state(text, info, signal)
            state.pairs = p0[:, :int(n0)].T - 1
        y, pairs, npairs = state.pack(info, cfg)
        step0 = int(state.step)
    every, total, nsteps = info["output_every"], info["nsamples"], info["nsteps"]
    if step0 % every and step0 != nsteps:
        raise ValueError(f"state.step = {step0} is not a multiple of output_every = {every}")
    first = min(step0 // every, total - 1) if step0 < nsteps else total - 1
    nsamp = total - first if step0 < nsteps else 0
    end_min = (kernel.prepare(cfg.to_namelist_text(), signal)["nsteps"] if precision is not None
               else nsteps)

    particles = kernel.particles(text, signal)
    # from the file's opening to its closing, Ctrl-C and SIGTERM are noted and acted on
    # between kernel chunks (in a worker, outside this window SIGTERM ends it at once)
    with _StopRequest() as stop:
        writer = bar = None
        try:
            if out is not None:
                writer = _open_writer(out, cfg, text, info, (settle_used, settle_moving),
                                      precision, max_cycles, history, signal, particles)
            samples = _Samples(n, info["granule_every"], first, writer, skip=history is not None,
                               signal=signal, columns=granule_columns(info))
            istep = np.array(step0, dtype=np.int64)
            violations = np.array(0, dtype=np.int32)
            bar, callback = _progress(progress, nsamp, info, text)
            interrupted, error, reached = False, "", None
            checks = _CheckCost()
            chunk = 1
            period_steps = 2 * np.pi / info["omega"] / info["dt"]
            next_check = _next_check(step0, end_min, period_steps)
            strokes = None  # precision runs: the container's mid-strokes, found at the first check
            if precision is not None and history is not None and step0 >= end_min:
                strokes = _MidStroke.find({"t": np.zeros(0), "x_m": np.zeros(0)}, history, info,
                                          end_min)
                next_check = strokes.check_after(step0, end_min, period_steps, every, nsteps)
            if nsamp > 0:  # the starting sample, then chunks of `every` steps per sample
                ierr, msg = samples.advance(text, y, pairs, npairs, istep, 1, 0, violations)
                if history is not None:   # its last sample, counted there already
                    violations.fill(0)
                samples.checkpoint(y, pairs, npairs, istep)
                error = msg if ierr else ""
                if bar is not None:
                    bar.update(samples.done)
            while samples.done < nsamp and not error:
                stop.check()
                m = min(chunk, nsamp - samples.done, samples.most)
                if precision is not None:     # stop at the next precision check
                    m = max(1, min(m, -(-(next_check - int(istep)) // every)))
                t0 = time.perf_counter()
                before = samples.done
                ierr, msg = samples.advance(text, y, pairs, npairs, istep, m, every, violations)
                samples.checkpoint(y, pairs, npairs, istep)
                elapsed = time.perf_counter() - t0
                if ierr:
                    error = msg
                if bar is not None:
                    bar.update(samples.done - before)
                if callback is not None:
                    callback(samples.done, nsamp)
                # aim each kernel call at _CHUNK_SECONDS of wall time
                chunk = max(1, min(4 * chunk, int(chunk * _CHUNK_SECONDS / max(elapsed, 1e-6))))
                if precision is not None and not error and int(istep) >= next_check:
                    if strokes is None:  # checks, and the run's end, at the container's mid-stroke
                        strokes = _MidStroke.find(samples.series_so_far(), history, info, end_min)
                        at = strokes.check_after(next_check, end_min, period_steps, every, nsteps)
                        if at > int(istep):
                            next_check = at
                            continue
                    with checks:
                        reached = _precise(run_cfg, info, samples, precision, history)
                    if reached or strokes.last(int(istep), every, nsteps):
                        break
                    next_check = strokes.check_after(int(istep) + 1, end_min, period_steps, every,
                                                     nsteps)
        except KeyboardInterrupt:
            interrupted = True
            warnings.warn(f"interrupted at t = {istep * info['dt']:.6g} s: returning the "
                          f"{samples.done} of {counted(nsamp, 'sample')} computed", RuntimeWarning,
                          stacklevel=2)
        except BaseException:
            if writer is not None:
                writer.abandon()        # the file keeps its samples, marked interrupted
            raise
        finally:
            if bar is not None:
                bar.close()

        # the signals are only noted until the file is closed (a worker's stop too)
        final_cfg = run_cfg
        if precision is not None and not interrupted:
            if reached is None:               # the maximum was reached before a check passed
                with checks:
                    reached = bool(not error and _precise(run_cfg, info, samples, precision,
                                                          history))
            final_cfg = cfg.copy()            # the run as it was done: to its last step
            final_cfg.run.duration = int(istep) * info["dt"]
            info = kernel.prepare(final_cfg.to_namelist_text(), signal)
        elif precision is not None:
            final_cfg = cfg.copy()
        if cost is not None:
            for key, value in (("settle", cpu_settle), ("kernel", samples.kernel_cpu),
                               ("checks", checks.cpu), ("check_count", checks.count)):
                cost[key] = cost.get(key, 0) + value
        series, energy, granules = samples.arrays()
        if writer is not None:       # (the file holds the history's samples too)
            counted_before = history.lattice_violations if history is not None else 0
            writer.close(interrupted=interrupted, error=error,
                         lattice_violations=counted_before + int(violations),
                         precision_reached=reached,
                         namelist=final_cfg.to_namelist_text(), info=info)
    result = Result(
        config=final_cfg.copy(),
        series=series, granules=granules, energy=energy, info=info,
        final_state=State.unpack(y, pairs, npairs, info, int(istep)),
        namelist=final_cfg.to_namelist_text(),
        settle_time_used=settle_used,
        settle_kinetic_ratio=settle_moving,
        lattice_violations=int(violations),
        interrupted=interrupted,
        error=error,
        granule_index=samples.granule_index(),
        precision=float("nan") if precision is None else float(precision),
        precision_reached=reached,
        max_cycles=max_cycles or (DEFAULT_MAX_CYCLES if precision is not None else None),
        signal_file="" if signal is None else str(signal.path),
        signal_sha256="" if signal is None else signal.sha256,
        particles=particles,
    )
    if writer is not None and history is not None:
        result = load(writer.path)          # the history and this run: the whole file
    result.stopped_by = int(stop.signum or 0) if interrupted else 0
    if error:
        raise kernel.SimulationError(error, result)
    if not result.closure_ok:
        warnings.warn(closure_warning(result.energy_closure), LedgerWarning, stacklevel=2)
    if result.lattice_violations:
        warnings.warn(f"{counted(result.lattice_violations, 'sampled overlap')} between lattice "
                      "non-neighbours: the lattice topology assumption failed in this run",
                      RuntimeWarning, stacklevel=2)
    return result


def _simulate_replicas(cfg, state, progress, precision, max_cycles, history, out,
                       replicas, cost=None) -> Result:
    """simulate(..., replicas=R): run R replicas and return replica 0, the set attached."""
    from .replicas import check_replicas

    check_replicas(replicas)
    if state is not None or history is not None:
        raise ValueError("replicas start from their own settled beds: simulate(..., "
                         "replicas=R) takes no state or history")
    rs = run_replicas(cfg, replicas, precision=precision, max_cycles=max_cycles, out=out,
                      progress=progress, cost=cost)
    res = rs.results[0]
    res.replicas = rs
    if precision is not None:
        res.precision, res.precision_reached = float(precision), rs.precision_reached
    return res


class _CheckCost:
    """CPU time [s] and number of the precision checks of a run (``with checks: ...``)."""

    def __init__(self):
        self.cpu, self.count, self._t0 = 0.0, 0, 0.0

    def __enter__(self):
        self._t0 = time.process_time()
        return self

    def __exit__(self, *exc) -> None:
        self.cpu += time.process_time() - self._t0
        self.count += 1


class _StopRequest:
    """Ctrl-C (and SIGTERM) during a run, from its file's opening to its closing: noted
    by the signal handler and acted on between kernel chunks.  Raised where the signal
    lands, a KeyboardInterrupt could meet the clean-up of an HDF5 object, which swallows
    it (the run then went on to its end)."""

    def __init__(self):
        self.signum = None
        self.previous = {}

    def install(self) -> None:
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                try:
                    self.previous[sig] = signal.signal(sig, self._note)
                except (ValueError, OSError):
                    pass
        if stop_asked():            # a worker asked to stop before this run: at once
            self.signum = signal.SIGTERM

    def _note(self, signum, frame) -> None:
        self.signum = signum
        note_stop()                 # in a worker: no further task after this run

    def check(self) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt(f"signal {self.signum}")

    def restore(self) -> None:
        import signal

        for sig, handler in self.previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        self.previous = {}

    def __enter__(self) -> "_StopRequest":
        self.install()
        return self

    def __exit__(self, *exc) -> bool:
        self.restore()
        return False


def _extended(cfg: Config, precision: float, max_cycles: int | None,
              signal: Signal | None = None) -> Config:
    """The case run to max_cycles (the kernel's end); the precision loop stops it earlier."""
    if not (isinstance(precision, (int, float)) and math.isfinite(precision) and precision > 0):
        raise ConfigError(f"precision = {precision!r} is not allowed: it must be a finite "
                          "relative standard error > 0, e.g. 0.03")
    most = DEFAULT_MAX_CYCLES if max_cycles is None else max_cycles
    if cfg.run.duration > 0:
        least = cfg.run.duration * kernel.prepare(cfg.to_namelist_text(), signal)["frequency"]
    else:
        least = cfg.run.cycles
    if not (isinstance(most, (int, np.integer)) and most >= max(least, 1)):
        raise ConfigError(f"max_cycles = {most!r} is not allowed: it must be a whole number "
                          f">= the run's least length ({least:g} cycles, run.cycles or "
                          "run.duration)")
    ext = cfg.copy()
    ext.run.cycles = int(most)
    ext.run.duration = 0.0
    return ext


class _MidStroke:
    """The times at which the container passes the middle of its stroke (its displacement's
    fundamental crosses its mean, twice a cycle), where a run to a precision is checked
    and ends.

    The analysis cuts the record into whole cycles that end at its last sample.  Granules
    strike the walls as the container turns at the ends of its stroke, in bursts; a cycle
    that begins and ends there cuts a burst in two, and its fit (a mean, a drift and
    harmonics) turns each half into noise of its own that does not cancel between
    neighbours, while at mid-stroke the granules are in flight.  Measured on the default
    sweep (docs/performance.md, The main job), windows of the same cycles ending at
    mid-stroke give xi errors up to several times smaller than those ending at a stroke's
    end, and errors that hold across disjoint windows at both.  Checked and ended at
    mid-stroke, a run's precision is also that of one placement of the cycles, not the
    best of the many that checks at other phases would try.

    The phase is that of the fundamental of ``x_m`` (the container, either drive) over
    the samples from the ramp's end to the run's least length, the same for a run and for
    its resumed continuation.
    """

    def __init__(self, t_ref: float | None, half: float, dt: float):
        self.t_ref, self.half, self.dt = t_ref, half, dt

    @classmethod
    def find(cls, series: dict, history: Result | None, info: dict,
             end_min: int) -> "_MidStroke":
        """From the run's series so far (and the `history` before them, if resumed)."""
        w, dt = info["omega"], info["dt"]
        period = 2 * np.pi / w
        t, x = series["t"], series["x_m"]
        if history is not None and len(history.t):
            t = np.concatenate([history.t, t[1:]])
            x = np.concatenate([history.series["x_m"], x[1:]])
        ramp = float(info.get("ramp_time", 0.0))
        sel = (t >= ramp - 1e-9 * period) & (t <= end_min * dt + 1e-9 * period)
        if t[sel].size < 8 or np.ptp(t[sel]) < period:     # not a cycle: no placement
            return cls(None, period / 2, dt)
        tc = t[sel]
        tau = (tc - tc.mean()) / period
        basis = np.column_stack([np.ones_like(tc), tau, np.cos(w * tc), np.sin(w * tc)])
        _, _, c, d = np.linalg.lstsq(basis, x[sel], rcond=None)[0]
        if not np.isfinite(c + d) or c == d == 0:
            return cls(None, period / 2, dt)
        # x_m ~ X sin(w t + psi) with psi = atan2(c, d): through its mean at w t + psi = k pi
        return cls(float(np.mod(-np.arctan2(c, d) / w, period / 2)), period / 2, dt)

    def _sample_at_or_after(self, time: float, every: int) -> int:
        return int(np.ceil(time / self.dt / every - 1e-9)) * every

    def check_step(self, nominal: int, every: int, nsteps: int) -> int:
        """The step of the first sample at or after the first mid-stroke at or after step
        `nominal`; past the run's end, that of its last mid-stroke."""
        if self.t_ref is None:
            return nominal
        k = np.ceil((nominal * self.dt - self.t_ref) / self.half - 1e-9)
        step = self._sample_at_or_after(self.t_ref + k * self.half, every)
        return step if step <= nsteps else self._last_step(every, nsteps)

    def _last_step(self, every: int, nsteps: int) -> int:
        k = np.floor((nsteps * self.dt - self.t_ref) / self.half + 1e-9)
        step = self._sample_at_or_after(self.t_ref + k * self.half, every)
        while step > nsteps and k > 0:
            k -= 1
            step = self._sample_at_or_after(self.t_ref + k * self.half, every)
        return step

    def check_after(self, step: int, first: int, period_steps: float, every: int,
                    nsteps: int) -> int:
        """The first check at or after `step`: the checks of :func:`_next_check` (from
        `first`, the run's least length), each moved to the mid-stroke at or after it; past
        the run's end, its last mid-stroke."""
        nominal = first
        while True:
            at = self.check_step(nominal, every, nsteps)
            if at >= step or nominal > nsteps:
                return at
            nominal += int(max(5 * period_steps, 0.1 * nominal))

    def last(self, step: int, every: int, nsteps: int) -> bool:
        """Is `step` the run's last mid-stroke (no further check before its end)?"""
        return self.t_ref is not None and step >= self._last_step(every, nsteps)


def _next_check(step: int, first: int, period_steps: float) -> int:
    """The first precision check at or after `step`: checks at `first` (the configured end),
    then after every further tenth of the run, at least 5 cycles apart.  The schedule is
    absolute, so a resumed run checks where the uninterrupted one would have."""
    check = first
    while check < step:
        check += int(max(5 * period_steps, 0.1 * check))
    return check


def _precise(cfg: Config, info: dict, out: "_Samples", precision: float,
             history: Result | None = None) -> bool:
    """Steady, and known to `precision`, on the cycles after the transient?  Base drive:
    xi_error/xi; container drive: the relative error of the dissipation per cycle."""
    from .analysis import analyze_signals
    from .apparent_mass import analyze_drive_signals, granule_force, granule_impulse

    s = out.series_so_far()
    if history is not None and len(history.t):     # the run before the resume, then this part
        s = {k: np.concatenate([history.series[k], v[1:]]) for k, v in s.items()}
    try:
        if cfg.excitation.drive == "container":
            a = analyze_drive_signals(s["t"], s["xdd_m"],
                                      granule_force(s, cfg, info["total_mass"]),
                                      omega=info["omega"], total_mass=info["total_mass"],
                                      start=info["ramp_time"],
                                      impulse=granule_impulse(s))
            return bool(a.steady) and bool(a.relative_error <= precision)
        a = analyze_signals(s["t"], s["x_b"], s["x_m"], s["xdd_m"], mass=cfg.primary.mass,
                            stiffness=cfg.primary.stiffness, omega=info["omega"],
                            total_mass=info["total_mass"], start=info["ramp_time"])
    except ValueError:      # not one whole cycle after the ramp yet
        return False
    return bool(a.steady) and bool(a.relative_xi_error <= precision)


class _Samples:
    """The samples of a run as it goes: series and energy rows, and the granule
    snapshots, kept here or (with a writer) appended to the result file as they come.

    skip: the file already ends with this run's first sample (a resumed run's history).
    """

    def __init__(self, n: int, granule_every: int, first: int,
                 writer: ResultWriter | None = None, skip: bool = False,
                 signal: Signal | None = None, columns: list[str] | None = None):
        self.n, self.ge, self.first = n, granule_every, first
        self.writer, self.skip, self.signal = writer, skip, signal
        self.columns = list(kernel.GRANULE if columns is None else columns)
        self.done = 0
        self.kernel_cpu = 0.0           # CPU time in the kernel's calls [s]
        self._series, self._energy, self._gran = [], [], []
        # the most samples one kernel call may take: its snapshots within _SNAPSHOT_BYTES
        snapshot = 8 * len(self.columns) * max(n, 1)           # one snapshot [B]
        self.most = (max(1, _SNAPSHOT_BYTES // snapshot) * granule_every
                     if granule_every > 0 else 2**31 - 1)

    def _snapshots(self, k: int) -> int:
        """Snapshots among run samples [0, k)."""
        return -(-k // self.ge) if self.ge > 0 else 0

    def advance(self, text, y, pairs, npairs, istep, m, every, violations):
        s0 = self.first + self.done
        ng = self._snapshots(s0 + m) - self._snapshots(s0)
        s = np.zeros((m, len(kernel.SERIES)), order="F")
        e = np.zeros((m, len(kernel.ENERGY)), order="F")
        g = np.zeros((max(ng, 1), self.n, len(self.columns)), order="F")
        cpu0 = time.process_time()
        k, ierr, msg = kernel.advance(text, y, pairs, npairs, istep, m, every, s0, s, e,
                                      g[:ng] if ng else g[:0], violations, self.signal)
        self.kernel_cpu += time.process_time() - cpu0
        kept = self._snapshots(s0 + k) - self._snapshots(s0)
        self._series.append(s[:k])
        self._energy.append(e[:k])
        if self.writer is None:
            self._gran.append(g[:kept])
        else:
            a = b = 0
            if self.skip and self.done == 0 and k:     # the history's last sample, again
                a, b = 1, self._snapshots(s0 + 1) - self._snapshots(s0)
            self.writer.append(s[a:k], e[a:k], g[b:kept])
        self.done += k
        return ierr, msg

    def checkpoint(self, y, pairs, npairs, istep) -> None:
        """Hand the state after the samples so far to the file (its resume point)."""
        if self.writer is not None:
            self.writer.checkpoint(y, pairs, int(npairs), int(istep))

    def series_so_far(self) -> dict:
        cols = np.concatenate(self._series) if self._series else np.zeros((0, len(kernel.SERIES)))
        return {k: cols[:, i] for i, k in enumerate(kernel.SERIES)}

    def arrays(self):
        def stack(parts, width):
            return np.concatenate(parts) if parts else np.zeros((0, width))
        s = stack(self._series, len(kernel.SERIES))
        e = stack(self._energy, len(kernel.ENERGY))
        series = {k: s[:, i].copy() for i, k in enumerate(kernel.SERIES)}
        energy = {k: e[:, i].copy() for i, k in enumerate(kernel.ENERGY)}
        if self.writer is not None:            # read from the file when used
            shape = (self.writer.snapshots, self.n)
            return series, energy, {k: FileArray(self.writer.path, f"granules/{k}", shape)
                                    for k in self.columns}
        g = (np.concatenate(self._gran) if self._gran
             else np.zeros((0, self.n, len(self.columns))))
        return series, energy, {k: np.ascontiguousarray(g[:, :, i])
                                for i, k in enumerate(self.columns)}

    def granule_index(self) -> np.ndarray:
        """Indices into the series of the kept granule snapshots."""
        if self.ge <= 0:
            return np.zeros(0, dtype=np.int64)
        start = (-self.first) % self.ge
        return np.arange(start, self.done, self.ge, dtype=np.int64)


def _check_held_snapshots(info: dict) -> None:
    """A run not streamed to a file holds its granule snapshots: refuse one that cannot."""
    # a double per column a granule (six for discs, nine for spheres) [B]
    held = 8.0 * len(granule_columns(info)) * info["number"] * info["granule_samples"]
    try:
        with open("/proc/meminfo") as fh:
            avail = next(int(line.split()[1]) * 1024 for line in fh
                         if line.startswith("MemAvailable:"))
    except (OSError, StopIteration):
        avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    if held > 0.8 * avail:
        raise ConfigError(f"this run would hold {held / 2**30:.1f} GB of granule snapshots "
                          f"({info['granule_samples']} of {counted(info['number'], 'granule')}) in "
                          f"memory and this machine has {avail / 2**30:.1f} GB available: "
                          "stream them to a file with simulate(..., out='run.h5'), or raise "
                          "output.granule_every (0: none)")


def _open_writer(out, cfg: Config, text: str, info: dict, settled: tuple[float, float],
                 precision, max_cycles, history: Result | None, signal: Signal | None,
                 particles: dict) -> ResultWriter:
    """The result file of a streamed run, holding the history's samples if resumed;
    settled: the settling time used [s] and the kinetic ratio it ended at [-]."""
    if history is not None:
        settled = (history.settle_time_used, history.settle_kinetic_ratio)
    writer = ResultWriter(
        out, cfg, text, info, particles=particles,
        settle_time_used=settled[0], settle_kinetic_ratio=settled[1],
        precision=precision,
        max_cycles=max_cycles or (DEFAULT_MAX_CYCLES if precision is not None else None),
        signal=None if signal is None else (str(signal.path), signal.sha256))
    if history is not None:
        try:
            append_run(writer, history.series, history.energy, history.granules)
        except BaseException:
            writer.abandon()
            raise
    return writer


def _progress(progress, total, info, text):
    """A bar on a terminal or in Jupyter, log lines otherwise (granudamp.progress); or
    the caller's callable."""
    if callable(progress) and not isinstance(progress, bool):
        return None, progress
    if progress is False or total == 0:
        return None, None
    from .progress import Progress, duration_text

    estimate = kernel.plan(text)
    if total < info["nsamples"]:        # a run resumed: what is left of it
        left = info["wall_time_estimate"] * total / max(info["nsamples"], 1)
        estimate += (f"; {total} of its {counted(info['nsamples'], 'sample')} left, about "
                     f"{duration_text(left)}")
    return Progress(total, "sample", f"granudamp n={info['number']}", progress,
                    estimate=estimate, leave=False), None


def resume(path: str | Path, progress: bool | None | Callable[[int, int], None] = None,
           save: bool = True) -> Result:
    """Continue an interrupted run stored in `path` to its end (and write it back).

    Works on files of ``Result.to_hdf5`` and of streamed runs (``granudamp run``,
    ``granudamp-solve``, ``simulate(out=...)``), also of a run killed while it wrote.
    With `save` the whole run is streamed to a new file beside `path` (its samples so
    far first), renamed over `path` when it ends: an interrupted resume loses nothing.
    `path` is locked (``PATH.lock``) meanwhile: a second writer is refused.  If the
    new file cannot be written to its end (a full disk), it replaces `path` only if it
    holds more samples, and the error is raised.  A complete run is returned as it is.
    A run driven by a measured signal continues only with the file it started with: its
    name resolved to the same absolute path, its contents of the same SHA-256 (else
    :class:`ConfigError`).
    """
    from .safefile import FileLock, open_hdf5_write, remove_stale_parts

    path = Path(path)
    done = load(path)
    if done.complete:
        return done
    if done.error:
        raise ValueError(f"{path} ended in an error, not an interruption: {done.error}")
    signal = check_resume(path, done.config, done.signal_file, done.signal_sha256)
    precision = None if np.isnan(done.precision) else done.precision
    if not save:
        return done.then(simulate(done.config, done.final_state, progress=progress,
                                  precision=precision, max_cycles=done.max_cycles,
                                  history=done, signal=signal))
    with FileLock(path):
        done = load(path)                # again, under the lock: another resume may have ended
        if done.complete:
            return done
        longer, its_part = _longest_of_its_parts(path, done)
        remove_stale_parts(path, keep=its_part)
        if its_part is not None:         # a killed resume's run: continued, then its part goes
            if longer.complete or _only_its_end_missing(longer):
                longer.write_over(path, complete=True, keep_mark=True)
            else:
                continue_beside(path, done.config, longer, progress=progress,
                                precision=precision, max_cycles=done.max_cycles, signal=signal)
            remove_stale_parts(path)
        elif _only_its_end_missing(done):
            with open_hdf5_write(path) as f:    # every sample is there: it is complete
                f.attrs["interrupted"] = 0.0
        else:
            continue_beside(path, done.config, done, progress=progress, precision=precision,
                            max_cycles=done.max_cycles, signal=signal)
    return load(path)


def continue_beside(path: Path, cfg: Config, done: Result, **kwargs) -> None:
    """Continue the run `done` of the file `path` to the end of `cfg`, streamed with its
    samples so far into ``NAME.<pid>.part`` beside it and renamed over it, also when it
    is interrupted (it then holds more): nothing computed is lost.  If it cannot be
    written to its end (a full disk) or a stop cuts it short, the part replaces `path`
    only if it holds more samples, and the error is raised; after another error the part
    goes and `path` holds the run so far.  A replica's file keeps its mark.  `kwargs`
    go to :func:`simulate`."""
    from .safefile import OutputError, part_path

    part = part_path(path)
    try:
        simulate(cfg, done.final_state, history=done, out=part, **kwargs)
    except (OutputError, KeyboardInterrupt):
        carry_replica_mark(path, part)
        keep_longer(part, path, len(done.t))
        raise
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    carry_replica_mark(path, part)         # a replica's file stays one of its set
    part.replace(path)


def _longest_of_its_parts(path: Path, done: Result) -> tuple[Result, Path | None]:
    """The longer run a killed resume of `path` left, and its part: a resume streams its
    continuation into ``NAME.<pid>.part`` with the samples of `path` first
    (:func:`continue_beside`), so after a ``kill -9`` that part holds more.  The longest
    dead writer's part of the same case that continues `done` sample for sample; (`done`,
    None) if none does.  Nothing is touched: the part, still marked as open for writing
    by its killed writer, is read, never renamed into place."""
    from .safefile import stale_parts

    best, best_part = done, None
    k = len(done.t)
    for part in stale_parts(path):
        try:
            run = load(part)
        except (OSError, ValueError, KeyError, RuntimeError):
            continue
        if (not run.error and run.final_state is not None and len(run.t) > len(best.t)
                and _same_case(run, done)
                and np.array_equal(run.t[:k], done.t) and np.array_equal(run.x_m[:k], done.x_m)):
            best, best_part = run, part
    return best, best_part


def _same_case(a: Result, b: Result) -> bool:
    """Are the runs `a` and `b` of one case?  A run to a precision records the case it
    was opened with, lengthened to its longest (``run.cycles``), until it closes, and the
    case as given after: their lengths are not compared."""
    ca, cb = a.config.copy(), b.config.copy()
    if not (np.isnan(a.precision) or np.isnan(b.precision)):
        if a.precision != b.precision:
            return False
        for c in (ca, cb):
            c.run.cycles, c.run.duration = 1, 0.0
    return ca.to_namelist_text() == cb.to_namelist_text()


def _only_its_end_missing(done: Result) -> bool:
    """Does the interrupted run `done` hold every sample of its fixed length, so that only
    its ending is missing (a stop after the last chunk, a reader that held the file when
    the run set its final attributes)?  Not for a run to a precision (its length was
    being decided) nor on a lattice (its count of lattice violations is set at the end)."""
    return (np.isnan(done.precision) and done.config.run.topology != "lattice"
            and not done.error and done.final_state is not None
            and len(done.t) == done.info["nsamples"]
            and int(done.final_state.step) >= int(done.info["nsteps"]))


def keep_longer(part: Path, path: Path, samples: int) -> None:
    """After a continuation written to `part` failed or was interrupted: `part` replaces
    `path` if it holds more samples than `samples` (those of `path`), else it goes."""
    try:
        longer = len(load(part).t) > samples
    except (OSError, ValueError, KeyError, RuntimeError):
        longer = False
    if longer:
        part.replace(path)
    else:
        part.unlink(missing_ok=True)


# ------------------------------------------------------------ replicas

def _least_cycles(cfg: Config) -> int:
    if cfg.run.duration > 0:
        info = kernel.prepare(cfg.to_namelist_text())
        return max(1, int(np.ceil(cfg.run.duration * info["frequency"] - 1e-9)))
    return int(cfg.run.cycles)


def to_cycles(cfg: Config, cycles: int) -> Config:
    """The case run for `cycles` cycles, rounded up to whole output intervals (as
    ``run.duration``), so that a replica can be continued from its end."""
    c = cfg.copy()
    c.run.cycles = int(cycles)
    c.run.duration = 0.0
    info = kernel.prepare(c.to_namelist_text())
    every, dt = int(info["output_every"]), float(info["dt"])
    steps = -(-int(info["nsteps"]) // every) * every
    c.run.duration = steps * dt
    info = kernel.prepare(c.to_namelist_text())
    if int(info["nsteps"]) != steps or int(info["output_every"]) != every:
        raise RuntimeError(f"cannot align the run to {steps} steps of output_every = {every}")
    return c


def _start_replica(text: str, replica: int, out: str | None, cost: dict | None = None,
                   settled: State | None = None, lent: tuple[str, ...] = (),
                   main: str | None = None) -> Result:
    """Replica `replica` of the case `text` from its own start (thrown from the case's
    settled bed `settled`) to the case's end; `lent`: the locks the caller holds for it
    (replica 0's file, which the command locked); `main`: replica 0's file, which the
    file `out` of a replica >= 1 names as its set's (also when the run is cut short)."""
    from .replicas import replica_state

    cfg = Config.from_namelist_text(text)
    cpu0 = time.process_time()
    state = replica_state(cfg, replica, settled)
    if cost is not None:        # the throw's settling, by replica_state
        cost["settle"] = cost.get("settle", 0.0) + time.process_time() - cpu0
    with borrowed_locks(lent):
        res = simulate(cfg, state, progress=False, out=out, cost=cost)
        if out is not None and replica > 0 and main is not None:
            mark_replica(out, main, replica)
        return load(out) if out is not None else res


def _extend_replica(text: str, state: State | None, out: str | None,
                    cost: dict | None = None) -> Result:
    """Continue a replica (from `state`, or the file `out`) to the end of `text`.

    In memory only the continuation comes back (the caller joins it); a file is
    continued beside itself and renamed over it, so an interruption loses nothing."""
    cfg = Config.from_namelist_text(text)
    if out is None:
        return simulate(cfg, state, progress=False, cost=cost)
    path = Path(out)
    done = load(path)
    part = path.with_name(path.name + ".extend.part")
    try:
        simulate(cfg, done.final_state, progress=False, history=done, out=part, cost=cost)
    except Exception:
        part.unlink(missing_ok=True)       # `path` still holds the replica so far
        raise
    carry_replica_mark(path, part)         # still a replica of its set
    part.replace(path)                     # also when interrupted: then resumable
    return load(path)


def _map(pool, fn, args_list):
    """fn over args_list, in `pool` if there is one; a replica cut short stops them all
    (its file, if any, keeps what it computed)."""
    def checked(r, res):
        if res.interrupted or res.error:
            raise KeyboardInterrupt(f"replica {r} was interrupted")
        return res

    if pool is None:            # one after another: the first cut short stops the rest
        return [checked(r, fn(*a)) for r, a in enumerate(args_list)]
    futures = [pool.submit(fn, *a) for a in args_list]
    return [checked(r, f.result()) for r, f in enumerate(futures)]


def run_replicas(cfg: Config, replicas: int, *, precision: float | None = None,
                 max_cycles: int | None = None, out: str | Path | None = None,
                 workers: int | None = None, progress=None,
                 analysis_cycles: int | None = None,
                 cost: dict | None = None) -> "ReplicaSet":
    """Run `replicas` independent starts of `cfg` (in parallel where cores allow) and pool.

    precision: run every replica past the case's end, a tenth of the run at a time (at
    least 5 cycles), until the pooled error of xi (container drive: E_d_force) over its
    value is at most `precision` [-], or `max_cycles` (default 600).
    out: replica 0 is written to `out`, replica r to :func:`replica_path`.
    workers: processes (default: the cores divided by the case's ``run.threads``, at most
    `replicas`; 1: in this process).
    analysis_cycles: None analyses each replica after its transient (MSER); an integer,
    its last that many whole cycles.
    cost: as for :func:`simulate`, summed over the replicas run in this process
    (``workers = 1``; in worker processes their CPU time is not seen here), the
    pooled checks counted under ``'checks'``.
    """
    from .analysis import analyze as analyze_all
    from .cores import share_cores
    from .replicas import (ReplicaSet, check_replicas, pool_analyses, relative_pooled_error,
                           replica_path, replica_seed, settled_bed)

    def analyze(res):
        if analysis_cycles is None:
            return analyze_all(res)
        T = 2 * np.pi / res.info["omega"]
        whole = max(1, int(np.floor((res.t[-1] - res.t[0]) / T * (1 + 1e-12))))
        return analyze_all(res, cycles=min(int(analysis_cycles), whole))

    R = check_replicas(replicas)
    if precision is not None:
        _extended(cfg, precision, max_cycles)        # the same refusals as one run
    most = (max_cycles or DEFAULT_MAX_CYCLES) if precision is not None else None
    paths = [None if out is None else str(replica_path(out, r)) for r in range(R)]
    # each replica steps on the case's run.threads: as many processes as keep
    # processes x threads <= cores, unless `workers` says otherwise
    nproc = min(R, share_cores(cfg.run.threads, workers))
    pool = worker_pool(nproc) if nproc > 1 else None
    drive = "container" if cfg.excitation.drive == "container" else "base"
    here = cost if pool is None else None       # CPU time is seen only in this process
    checks = _CheckCost()
    # replica 0 writes `out`, which the command may hold locked: lent to its worker
    lent = held_locks([out]) if pool is not None else ()
    with pool if pool is not None else contextlib.nullcontext():   # (stops them if cut short)
        cpu0 = time.process_time()
        bed = settled_bed(cfg)          # settled once: every replica is thrown from it
        if cost is not None:
            cost["settle"] = cost.get("settle", 0.0) + time.process_time() - cpu0
        cycles = _least_cycles(cfg)
        text = (cfg if precision is None else to_cycles(cfg, cycles)).to_namelist_text()
        results = _map(pool, _start_replica,
                       [(text, r, paths[r], here, bed, lent, paths[0]) for r in range(R)])
        with checks:
            analyses = [analyze(res) for res in results]
            pooled = pool_analyses(analyses)
        reached = None
        while precision is not None:
            reached = bool(relative_pooled_error(pooled, drive) <= precision
                           and all(bool(a.steady) for a in analyses))
            if reached or cycles >= most:
                break
            cycles = min(most, cycles + max(5, int(np.ceil(0.1 * cycles))))
            text = to_cycles(cfg, cycles).to_namelist_text()
            parts = _map(pool, _extend_replica,
                         [(text, None if paths[r] else results[r].final_state, paths[r],
                           here) for r in range(R)])
            results = (parts if out is not None
                       else [a.then(b) for a, b in zip(results, parts)])
            with checks:
                analyses = [analyze(res) for res in results]
                pooled = pool_analyses(analyses)
    if cost is not None:
        cost["checks"] = cost.get("checks", 0.0) + checks.cpu
        cost["check_count"] = cost.get("check_count", 0) + checks.count
    rs = ReplicaSet(results=results, analyses=analyses, pooled=pooled,
                    seeds=[replica_seed(cfg, r) for r in range(R)],
                    precision=float("nan") if precision is None else float(precision),
                    precision_reached=reached, paths=[p for p in paths if p])
    rs.warn(stacklevel=2)
    if out is not None:
        write_replicas(out, rs)
    return rs
