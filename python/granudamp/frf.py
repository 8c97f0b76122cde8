"""Frequency response by stepped sine, as a shaker test does it.

The coupled system (primary M, K, C on a moving base, carrying the granules) is
driven at each frequency of a list in turn, up, down or both.  The state
carries over from one frequency to the next: the bed is never reset, so the
hysteresis of a nonlinear damper (an up sweep and a down sweep that jump at
different frequencies) is physical and shows.  Each step runs at least
``cycles`` cycles and then on until it is steady and its damping ratio is known
to ``precision`` (at most ``max_cycles``), and is analysed with the paper's
analysis and its errors on its cycles after the free response has decayed.

A step is steady when (each failure is named in the step's ``reason``):

* what is left of the free response the step change excites is below the error
  the step reports.  The free response decays as ``B exp(-t/tau)``,
  ``tau = 1/(xi w_n)``, ``w_n = sqrt(K/(M + m_eq))`` and xi the smaller of the
  previous step's and this step's measured damping ratio, and is measured: D,
  the step's first cycle (after the ramp, for the first step) less the mean
  cycle of the analysed window (the root-sum-square of their fits' harmonics).
  The free response leaves ``B r`` in the window's mean (r the window's mean of
  ``exp(-t/tau)`` relative to the first cycle) and makes D at least ``B (1 - r)``,
  so it biases X by at most ``X_transient = D r/(1 - r)``.  Near a lightly
  damped resonance this is no scatter: the free response beats against the
  drive at ``|w - w_n|``, slower than any window, and shifts every cycle alike.
  The step is steady when ``X_transient <= max(X_error, TRANSIENT_RESOLUTION X)``,
  the second term for a system whose cycles do not scatter (the empty
  container: there the cycles' standard error is made by the transient itself
  and falls with it), after at least ``FREE_DECAY_TIMES`` decay times.  The
  reported ``X_error`` is the larger of the cycles' standard error and
  ``X_transient``;
* X and xi are known to ``precision`` (``X_error/X``, ``xi_error/xi``);
* the per-cycle amplitude has no trend (:func:`granudamp.cycles.steadiness`).

A step that is not steady runs on for longer (a longer wait, more analysed cycles)
while ``max_cycles`` allows: the longer run continues the one the step has, from its
last state, so no cycle is computed twice, and it gives the numbers one run of the
whole length would, bit for bit (each run ends on a whole output interval).  With
``precision = None`` a step runs ``cycles`` cycles only and says whether that was
enough.

At a step the clock restarts (t = 0) with the base at the same place: x_b is
continuous, and the base velocity changes from -a/w_1 to -a/w_2, by
a |dw|/w^2 (1 % of its amplitude for a 1 % frequency step); the primary's and
the granules' state are continuous.  The first step ramps the excitation in
over ``excitation.ramp_cycles``; the later ones do not.

The file is kept by :mod:`granudamp.frffile` (resumable, complete at every moment).
A running step streams its run to a scratch result file,
``<out>.steps/<chain>.step<k>.<key>.h5`` (the key a digest of the step's case, the bed
it starts from and what steers it), readable and resumable after Ctrl-C, SIGTERM or
``kill -9``; the next identical call continues the step from it (its loop takes the
runs it asked for before from the file's first cycles, the same numbers bit for bit, and
goes on where the file ends), and the file goes when the step is written to the
frequency-response file.  A continued step's ``wall_time`` is that of the call that
finished it (its ``cycles_kept`` came from the calls before).
"""

from __future__ import annotations

import itertools
import time
from concurrent.futures import FIRST_COMPLETED, wait
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from . import kernel
from .analysis import analyze
from .apparent_mass import analyze_drive_signals, granule_force, granule_impulse
from .cycles import cycle_table
from .config import Config, ConfigError
from .frffile import (KEPT_SCALARS, FrfResult, closed_form_amplitude, finished_steps, init_file,
                      last_analysis, last_state, load_frf, remove_empty_folder, remove_scratch,
                      steps_folder, write_step)
from .result import Result, State, load
from .simulate import continue_beside, simulate, to_cycles
from .safefile import PART_SUFFIX, FileLock, OutputBusy, glob_escape, guard_output, live_writer
from .sweepfile import atomic_update
from .progress import counted
from .workers import worker_pool

__all__ = ["frf", "run_step", "load_frf", "FrfResult", "closed_form_amplitude",
           "DEFAULT_FRF_PRECISION", "DEFAULT_FRF_MAX_CYCLES", "DEFAULT_FRF_CYCLES",
           "TRANSIENT_RESOLUTION"]

#: relative standard error of xi each step runs to [-]
DEFAULT_FRF_PRECISION = 0.05
#: longest a step may run [cycles]
DEFAULT_FRF_MAX_CYCLES = 400
#: least cycles of a step [cycles]
DEFAULT_FRF_CYCLES = 30
#: least decay times of the free response before a step's analysed window [-]
FREE_DECAY_TIMES = 3.0
#: least cycles analysed in a step [cycles]
MIN_ANALYSED_CYCLES = 10
#: a free response left in the window below this fraction of X counts as gone when the
#: cycles scatter less (a system without noise, such as the empty container) [-]
TRANSIENT_RESOLUTION = 2e-4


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


def decay_time(base: Config, mass_eq: float, xi: float) -> float:
    """tau = 1/(xi w_n) [s], w_n = sqrt(K/(M + m_eq)): the free response's decay time
    (inf without damping)."""
    Mt = base.primary.mass + max(float(mass_eq), 0.0) if np.isfinite(mass_eq) else \
        base.primary.mass
    w_n = np.sqrt(base.primary.stiffness / Mt)
    return float(1.0 / (xi * w_n)) if np.isfinite(xi) and xi > 0 else float("inf")


def window_decay(tau_cycles: float, wait: float, window: int) -> float:
    """r [-]: the mean of exp(-k/tau_cycles) over the cycles k = wait..wait+window-1, the
    fraction of a free response's amplitude in a step's first cycle (k = 0) that is left,
    on average, in a window of `window` cycles `wait` cycles later (1 without damping)."""
    if not np.isfinite(tau_cycles):
        return 1.0
    k = wait + np.arange(max(int(window), 1))
    return float(np.mean(np.exp(-k / tau_cycles)))


def transient_left(D: float, tau_cycles: float, wait: float, window: int) -> float:
    """X_transient [m]: at most what a free response decaying over tau_cycles [cycles]
    leaves in the mean of a window of `window` cycles, `wait` cycles after the step's first
    cycle, given D [m], that first cycle less the window's mean.

    A free response B exp(-k/tau) leaves B r in the window (r from :func:`window_decay`)
    and makes D at least B (1 - r): it leaves at most D r/(1 - r) (inf when r = 1)."""
    r = window_decay(tau_cycles, wait, window)
    return float(D * r / (1 - r)) if r < 1 else float("inf")


def wait_needed(D: float, tau_cycles: float, window: int, target: float) -> float:
    """Cycles [-] a window of `window` cycles must start after the step's first cycle for
    the free response (first cycle less window mean D [m], decay over tau_cycles [cycles])
    to leave at most `target` [m] in it (:func:`transient_left`): at least
    FREE_DECAY_TIMES decay times (inf without damping)."""
    if not np.isfinite(tau_cycles):
        return float("inf")
    g = window_decay(tau_cycles, 0, window)
    ratio = (D + target) * g / target if target > 0 else np.inf
    return float(tau_cycles * max(FREE_DECAY_TIMES, np.log(ratio) if ratio > 1 else 0.0))


def free_response(res, frequency: float, start: float, mean_cycle: np.ndarray) -> float:
    """D [m]: the step's first whole cycle (from `start` [s]) less the analysed window's
    mean cycle, the root-sum-square of the differences of the harmonics of their fits of
    x = x_m - x_b (`mean_cycle` is the analysis's ``fit_x``: cos and sin coefficients of
    harmonics 1..H interleaved)."""
    x = np.asarray(res.x_m) - np.asarray(res.x_b)
    _, first, _, H = cycle_table(np.asarray(res.t), x, np.asarray(res.xdd_m),
                                 2 * np.pi * frequency, start, 1)
    n = 2 * min(H, len(mean_cycle) // 2)
    return float(np.sqrt(np.sum((first[0, :n] - mean_cycle[:n]) ** 2)))


def damper_in_step(res, window: int) -> dict:
    """m_eff, c_eff [kg, N s/m] and their errors: the apparent mass of the granules in the
    coupled run, over its analysed window (the last `window` cycles), as a map measures
    it under a prescribed drive (:mod:`granudamp.apparent_mass`): the fundamental of the
    force of the container on the granules over that of the container's acceleration.
    With the container's own acceleration amplitude ``A_m`` it is the point of the
    damper's map the step stands on."""
    m = float(res.info["total_mass"])
    if m <= 0:
        return {"m_eff": 0.0, "m_eff_error": 0.0, "c_eff": 0.0, "c_eff_error": 0.0}
    d = analyze_drive_signals(res.t, res.xdd_m, granule_force(res.series, res.config, m),
                              omega=res.info["omega"], total_mass=m, cycles=window,
                              direction=res.config.primary.direction,
                              impulse=granule_impulse(res.series))
    return {"m_eff": d.m_eff, "m_eff_error": d.m_eff_error, "c_eff": d.c_eff,
            "c_eff_error": d.c_eff_error}


class _StepRun:
    """The run of one frequency step so far, made longer by continuing it, and kept in
    a scratch file while the step runs.

    A step that is not yet steady needs a longer run.  The longer run continues the one
    the step has, from its last state, and is joined to it (:meth:`Result.then`): no
    cycle is computed twice.  Each run ends on a whole output interval
    (:func:`granudamp.simulate.to_cycles`), so that its continuation samples the same
    steps as one run of the whole length would, and gives the same numbers, bit for
    bit.

    With `scratch` the run is streamed to that result file (:mod:`granudamp.resultfile`:
    readable at every moment, also after ``kill -9``) and a longer run is written beside
    it (``NAME.<pid>.part``, its samples so far first) and renamed over it, also when it
    is interrupted.  A file found there when the step starts (of an interrupted call;
    the longer of it and a part a kill left) is the step's run so far: the step's loop
    takes its first cycles for the runs it holds (a prefix of one run is that run, bit
    for bit) and continues it where it ends, so an interrupted step loses nothing.

    Parameters
    ----------
    cfg : Config
        The step's case (its length is set here).
    start : State or None
        The bed the step starts from, at the step's t = 0; None: the case's own bed,
        settled (a chain's first step).
    scratch : Path or None
        The step's scratch file (None: the run is held in memory only).  The caller
        names it after everything the step depends on (:func:`_scratch_path`): a file of
        that name is this step's.

    Attributes
    ----------
    result : Result or None
        The step's run so far, from the step's start (None before the first run).
    computed : float
        The excitation cycles this object had the kernel compute [cycles].
    kept : float
        The cycles of the run found in the scratch file when the step started, the
        ramp's included [cycles] (0: none).
    """

    def __init__(self, cfg: Config, start: State | None, scratch: str | Path | None = None):
        self.cfg, self.start = cfg, start
        self.scratch = None if scratch is None else Path(scratch)
        self.ramp = int(np.ceil(cfg.excitation.ramp_cycles))   # the ramp's cycles [-]
        self.frequency = float(cfg.excitation.frequency)        # [Hz]
        self.result = None
        self.computed = 0.0
        self.kept = 0.0
        if self.scratch is not None:
            self.scratch.parent.mkdir(parents=True, exist_ok=True)   # (the step's own)
            self.result = _kept_run(self.scratch, cfg)
            if self.result is not None:
                self.kept = float(self.result.t[-1] * self.frequency)

    def to(self, cycles: int) -> Result:
        """The step's run to `cycles` cycles after the ramp (rounded up to a whole output
        interval), continuing the run so far; KeyboardInterrupt if it is cut short."""
        run_cfg = to_cycles(self.cfg, int(cycles) + self.ramp)
        info = kernel.prepare(run_cfg.to_namelist_text())
        if self.result is not None and len(self.result.t) >= info["nsamples"]:
            return _first_samples(self.result, run_cfg, info)      # a kept run holds it
        if self.result is None:
            piece = simulate(run_cfg, self.start, progress=False, out=self.scratch)
            whole = piece
        elif self.scratch is None:
            piece = simulate(run_cfg, self.result.final_state, progress=False,
                             history=self.result)
            whole = self.result.then(piece)
        else:
            piece = whole = self._continue_file(run_cfg)
        if len(piece.t):
            first = self.result.t[-1] if self.result is not None and len(self.result.t) \
                else piece.t[0]
            self.computed += float((piece.t[-1] - first) * self.frequency)
        if not whole.complete:
            raise KeyboardInterrupt("a frequency step was interrupted")
        self.result = whole
        return whole

    def _continue_file(self, run_cfg: Config) -> Result:
        """The scratch file's run continued to the end of `run_cfg`: written beside it and
        renamed over it, also when interrupted (it then holds more); the whole run."""
        continue_beside(self.scratch, run_cfg, self.result, progress=False)
        return load(self.scratch)

    def whole(self, res: Result, cycles: int) -> Result:
        """`res` with its final state: a run taken from a kept file longer than the step
        turned out to need has none, and is run again to `cycles` cycles (not expected:
        the loop asks for the lengths it asked for before); its cycles are then all
        computed, none kept."""
        if res.final_state is not None:
            return res
        self.result = None
        self.kept = 0.0         # (else the kept cycles would count as kept and computed)
        if self.scratch is not None:
            self.scratch.unlink(missing_ok=True)
        return self.to(cycles)


def _kept_run(path: Path, cfg: Config, tidy: bool = True) -> Result | None:
    """The run a step's scratch file `path` keeps for the step `cfg`: the longest of the
    file and the parts of it a killed writer left that can be read, did not end in an
    error, start at the step's start (t = 0) and are of the step's case (its run's
    length and threads aside); None if none is.  The step takes this run
    (:class:`_StepRun`), and the interruption's line counts it (:func:`_kept_cycles`):
    one function, so the line says the cycles the next call keeps.

    With `tidy` (the step, as it starts): the run kept takes the file's place, and the
    others are removed; :class:`granudamp.safefile.OutputBusy` if the file or a part of
    it is still being written (the worker of an earlier call, still alive), and nothing
    is taken or removed.  Without (the interruption's line): nothing is touched."""
    import errno

    candidates = [path] + sorted(path.parent.glob(f"{glob_escape(path.name)}.*{PART_SUFFIX}"))
    for p in candidates if tidy else ():
        writer = live_writer(p)
        if writer:
            raise OutputBusy(errno.EBUSY, f"{path} is still being written by a step of "
                             f"another frf call ({writer}, lock {p.name}.lock): wait for it "
                             "to end or stop it, then run this call again")
    best, best_run = None, None
    for p in candidates:
        try:
            res = load(p) if p.exists() else None
        except (OSError, ValueError, KeyError, RuntimeError):
            res = None
        if res is not None and (res.error or not len(res.t) or res.t[0] != 0.0
                                or not _same_step(res.config, cfg)):
            res = None
        if res is not None and (best_run is None or len(res.t) > len(best_run.t)):
            best, best_run = p, res
    if not tidy:
        return best_run
    for p in candidates:
        if p != best:
            p.unlink(missing_ok=True)
    if best is None:
        return None
    if best != path:
        best.replace(path)
    return load(path)


def _same_step(a: Config, b: Config) -> bool:
    """The same step's case, but for the run's length and threads."""
    def bare(cfg):
        c = cfg.copy()
        c.run.cycles, c.run.duration, c.run.threads = 0, 0.0, 1
        return c.to_namelist_text()
    return bare(a) == bare(b)


def _first_samples(res: Result, run_cfg: Config, info: dict) -> Result:
    """The run `run_cfg` (of `info`) as the first samples of the longer run `res` (the
    same steps, so the same numbers); its final state only if it is all of `res`."""
    import dataclasses

    n = int(info["nsamples"])
    whole = n == len(res.t)
    return dataclasses.replace(
        res, config=run_cfg.copy(), namelist=run_cfg.to_namelist_text(), info=info,
        series={k: np.asarray(v[:n]) for k, v in res.series.items()},
        energy={k: np.asarray(v[:n]) for k, v in res.energy.items()},
        granules={k: np.zeros((0, res.n)) for k in res.granules},
        granule_index=np.zeros(0, dtype=np.int64),
        final_state=res.final_state if whole else None, interrupted=False, error="")


def _scratch_path(folder: Path, chain: str, k: int, text: str, state_arrays, precision,
                  max_cycles, prior: dict | None) -> Path:
    """The scratch file of step `k` of `chain` in `folder`: ``<chain>.step<k>.<key>.h5``,
    the key a digest of everything the step's run depends on (its namelist, the bed it
    starts from, the settings and the previous step's analysis it is steered by), so a
    file of this name is this step's, from this bed."""
    import hashlib

    h = hashlib.sha256()
    h.update(text.encode())
    h.update(repr((precision, max_cycles, None if prior is None else
                   sorted((k_, float(v)) for k_, v in prior.items()))).encode())
    if state_arrays is not None:
        for a in state_arrays:
            a = np.ascontiguousarray(a)
            h.update(repr((a.dtype.str, a.shape)).encode())
            h.update(a.tobytes())
    return Path(folder) / f"{chain}.step{k}.{h.hexdigest()[:16]}.h5"


def _kept_cycles(path: Path, cfg: Config) -> float:
    """The cycles of the run the step `cfg`'s scratch file keeps, the ramp's included
    (:func:`_kept_run`, read only: what the next call continues from) [cycles]; 0 if
    none."""
    res = _kept_run(path, cfg, tidy=False)
    return float(res.t[-1] * cfg.excitation.frequency) if res is not None else 0.0


def run_step(text: str, state_arrays, precision, max_cycles, prior: dict | None = None,
             scratch: str | None = None) -> dict:
    """One step (in a worker process): simulate from the previous step's bed, analyse
    the cycles after the free response has decayed, run on while not steady (each
    longer run continues the one before, :class:`_StepRun`).

    Parameters
    ----------
    text : str
        The step's namelist (its case at this frequency, :func:`_step_case`).
    state_arrays : tuple of numpy.ndarray or None
        ``(y, pairs)``: the bed the previous step left (kernel state vector, 1-based pair
        list); None for a chain's first step (the case's bed, settled).
    precision : float or None
        The relative standard error of X and xi the step runs to [-]; None: ``cycles``
        cycles only.
    max_cycles : int or None
        The longest the step may run [cycles] (None: ``DEFAULT_FRF_MAX_CYCLES``).
    prior : dict or None
        The previous step's analysis (xi [-], X [m], X_error [m], m_eq [kg]); None for a
        chain's first step.
    scratch : str or None
        The step's scratch file (:class:`_StepRun`): its run is streamed there, and a
        run kept there by an interrupted call is continued; None: held in memory.

    Returns
    -------
    dict
        ``analysis`` (the kept scalars, ``steady``, ``frequency`` [Hz], ``X_transient``
        [m], the damper's apparent mass), ``precision_reached``, ``reason``, ``state``
        (the bed after the step), ``namelist`` (of the run as done), ``cycles_run``
        (whole cycles after the ramp) [cycles], ``cycles_computed`` (the cycles the
        kernel computed for it in this call, the ramp's included), ``cycles_kept`` (those
        a scratch file kept from an interrupted call) [cycles] and ``wall_time`` (of this
        call) [s].
    """
    t0 = time.perf_counter()
    cfg = Config.from_namelist_text(text)
    f = float(cfg.excitation.frequency)
    state = None
    if state_arrays is not None:
        info = cfg.validate()
        y, pairs = state_arrays
        state = State.unpack(y, pairs, pairs.shape[1], info)
        state.ledger = np.zeros_like(state.ledger)
        state.impulse = np.zeros_like(state.impulse)
    ramp = int(np.ceil(cfg.excitation.ramp_cycles))
    start = ramp / f                             # the step's first cycle after the ramp [s]
    least = int(cfg.run.cycles) - ramp           # the step's least cycles after the ramp
    most = max(max_cycles or DEFAULT_FRF_MAX_CYCLES, least)
    # what is known before the step: the previous one's damping, added mass, amplitude and
    # error (its amplitude is this step's first guess); a chain's first step starts from rest
    xi_known = prior["xi"] if prior else float("nan")
    m_eq = prior["m_eq"] if prior else 0.0
    wait = 0.0           # a first step measures its damping first
    if prior:
        X_prev = prior["X"]
        floor = max(prior.get("X_error", 0.0), TRANSIENT_RESOLUTION * X_prev)
        wait = wait_needed(2 * X_prev, decay_time(cfg, m_eq, xi_known) * f,
                           MIN_ANALYSED_CYCLES, floor)
    if precision is None:       # fixed length: `cycles`, analysed after the wait if it fits
        most = least
    analysed = MIN_ANALYSED_CYCLES
    done, tried, res = 0, set(), None
    step_run = _StepRun(cfg, state, scratch)
    while True:
        n_wait = int(np.ceil(wait)) if np.isfinite(wait) else most
        run = min(max(least, n_wait + analysed), most)
        if (max(run, done), n_wait) in tried:
            break                                # nothing more to try within max_cycles
        tried.add((max(run, done), n_wait))
        if run > done:                           # a longer run (a shorter one is re-analysed)
            res = step_run.to(run)
            done = run
        whole = int(np.floor((res.t[-1] * f - ramp) * (1 + 1e-12)))
        # capped by max_cycles, the wait gives way to the least analysed window (and says so)
        window = max(min(MIN_ANALYSED_CYCLES, whole), whole - n_wait)
        a = analyze(res, cycles=window)
        known = [v for v in (a.xi, xi_known) if np.isfinite(v) and v > 0]
        tau = decay_time(cfg, a.m_eq, min(known)) * f if known else float("inf")  # [cycles]
        D = free_response(res, f, start, a.signals["fit_x"])
        waited = whole - window
        left = transient_left(D, tau, waited, window)
        scatter = a.X_error                      # the cycles' standard error
        target = max(scatter, TRANSIENT_RESOLUTION * a.X)
        needed = wait_needed(D, tau, window, target)
        a.X_error = max(scatter, left)           # the error reported covers the transient
        reasons = []
        if not np.isfinite(tau):
            reasons.append("no damping measured: the free response's decay is unknown")
        elif waited < needed:
            floor = (f"the standard error {1e6 * scatter:.3g} um" if scatter >= target else
                     f"{TRANSIENT_RESOLUTION:g} of X, {1e6 * target:.3g} um")
            reasons.append(f"the free response of the step change has not decayed: "
                           f"{counted(waited, 'cycle')} waited of the {np.ceil(needed):.0f} needed "
                           f"(decay time {tau:.3g} cycles); {1e6 * left:.3g} um of it is "
                           f"left in the window, against {floor}")
        errors = {"X": a.X_error / a.X if a.X > 0 else np.inf,
                  "xi": a.xi_error / abs(a.xi) if a.xi else np.inf}
        if precision is not None:
            reasons += [f"{k} known to {v:.2g}, not {precision:g}" for k, v in errors.items()
                        if not v <= precision]
        if window < MIN_ANALYSED_CYCLES:
            reasons.append(f"{counted(window, 'cycle')} analysed, fewer than {MIN_ANALYSED_CYCLES}")
        if not a.steady:
            reasons.append(f"the amplitude drifts by {a.steady.drift:+.2g} over the window"
                           if np.isfinite(a.steady.drift) else "too few cycles for a trend")
        if not reasons:
            break
        if np.isfinite(needed):
            wait = max(wait, needed)
        worst = max(errors.values())
        if precision is not None and worst > precision:   # error ~ 1/sqrt(cycles)
            analysed = int(np.ceil(window * min(max((worst / precision) ** 2, 1.5), 4.0)))
        if not a.steady:
            analysed = max(analysed, 2 * window)
    res = step_run.whole(res, done)
    y, pairs, npairs = res.final_state.pack(res.info, res.config)
    steady = not reasons
    return {"analysis": {k: float(getattr(a, k)) for k in KEPT_SCALARS} | {
                "steady": bool(steady), "frequency": f, "X_transient": float(left)}
            | damper_in_step(res, window),
            "precision_reached": bool(not any(r.startswith(("X known", "xi known"))
                                              for r in reasons)),
            "reason": "; ".join(reasons),
            "state": (y, np.asarray(pairs)[:, :int(npairs)].copy()),
            "namelist": res.namelist, "cycles_run": whole,
            "cycles_computed": step_run.computed, "cycles_kept": step_run.kept,
            "wall_time": time.perf_counter() - t0}


def frf(case: str | Path | Config | None = None, *, frequencies: Sequence[float],
        masses: Sequence[float] = (5.0,), direction: str = "up",
        out: str | Path = "granudamp_frf.h5", figures: str | Path | None = None,
        workers: int | None = None, overrides: Iterable[str] | dict = (),
        precision: float | None = DEFAULT_FRF_PRECISION,
        max_cycles: int | None = DEFAULT_FRF_MAX_CYCLES, cycles: int = DEFAULT_FRF_CYCLES,
        overwrite: bool = False, progress: bool | None = None,
        threads: int | None = None) -> FrfResult:
    """Stepped-sine frequency response of the coupled system for each mass.

    frequencies [Hz] (any order: sorted, then walked up and/or down), masses [kg]
    total granular masses, direction 'up', 'down' or 'both'.  Each step runs at
    least `cycles` cycles and on, at most `max_cycles`, until its analysed window
    starts after the free response of the step change has decayed, X and xi are
    known to `precision` (X_error/X, xi_error/xi) and the amplitude has no trend
    (precision None: `cycles` cycles only); the summary's ``steady`` and the
    result's ``reasons`` say which steps are not steady and why.  Chains (mass x
    direction) run in parallel on `workers` processes; a chain's steps run in order,
    each from the bed the last one left.  Interrupted or killed at any moment, the same
    call continues every chain from its last finished step, and each running step from
    the cycles it kept: a running step streams its run to a scratch file in
    ``<out>.steps/`` beside `out` (``frf5.h5.steps/``,
    :func:`granudamp.frffile.steps_folder`), which goes when the step is written to
    `out`; `overwrite` removes them with `out`.
    `figures`: write frf.png there.  `threads`: the OpenMP threads of each step (its
    ``run.threads``; None: the case's), with `workers` = cores // threads
    unless `workers` is given; the numbers do not depend on them, and the file names its
    case without them (a run resumed on other threads goes on).
    """
    with FileLock(out):                  # a second writer of `out` is refused here
        guard_output(out, inputs=(case if isinstance(case, (str, Path)) else None,),
                     overwrite=True)
        try:
            return _frf_locked(case, frequencies=frequencies, masses=masses,
                               direction=direction, out=out, figures=figures, workers=workers,
                               overrides=overrides, precision=precision,
                               max_cycles=max_cycles, cycles=cycles, overwrite=overwrite,
                               progress=progress, threads=threads)
        finally:    # however the call ends (no step runs now): the folder, if none kept a file
            remove_empty_folder(steps_folder(out))


def _kept_steps_note(running, todo: dict, folder: Path) -> str:
    """What the running steps' scratch files keep, for the interruption's line: "; the
    running steps' cycles are kept in FOLDER (CHAIN at F Hz: N cycles, ...) and the
    same command continues them" ("" when none kept any); `running`: (chain, step,
    scratch file, the step's case) of each running step."""
    kept = []
    for name, k, scratch, cfg in running:
        f = todo[name][2][k]
        cycles = _kept_cycles(scratch, cfg)
        if cycles > 0:
            kept.append(f"{name} at {f:g} Hz: {counted(round(cycles), 'cycle')}")
    if not kept:
        return ""
    return (f"; the running steps' cycles are kept in {folder} ({', '.join(kept)}) and the "
            "same command continues them")


def _frf_locked(case, *, frequencies, masses, direction, out, figures, workers, overrides,
                precision, max_cycles, cycles, overwrite, progress, threads) -> FrfResult:
    """The frequency response, its file locked."""
    from .cores import check_threads, share_cores, warn_oversubscribed
    from .sweep import _base_config

    base = _base_config(case, overrides)
    threads = check_threads(base.run.threads if threads is None else threads)
    base.run.threads = 1        # the case as the file names it; each step gets `threads`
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
    folder = steps_folder(out)          # the running steps' scratch files
    if overwrite:
        out.unlink(missing_ok=True)
        remove_scratch(folder)
    done = finished_steps(out, base, settings, chains)
    if not out.exists():
        atomic_update(out, lambda f: init_file(f, base, settings))
    todo = {name: (m, way, [f for f in fs]) for name, m, way, fs in chains}
    steps_left = sum(len(fs) - len(done.get(name, [])) for name, (m, way, fs) in todo.items())
    bar = None
    if progress is not False:       # a bar on a terminal or in Jupyter, else log lines
        from .progress import Progress

        estimate = (f"{counted(steps_left, 'frequency step')} in {counted(len(todo), 'chain')}, each "
                    f"{cycles} to {max_cycles} cycles"
                    + ("" if precision is None else f" (xi within {100 * precision:g} %)"))
        total = sum(len(fs) for _, (_, _, fs) in todo.items())
        bar = Progress(total, "step", "granudamp frf", progress, initial=total - steps_left,
                       estimate=estimate if steps_left else "", announce=True)
    computed = 0
    nproc = max(1, min(share_cores(threads, workers), len(todo)))
    warn_oversubscribed(threads, nproc)
    pool = worker_pool(nproc)
    running = {}

    def submit(name):
        m, way, fs = todo[name]
        k = len(done.get(name, []))
        if k >= len(fs):
            remove_scratch(folder, f"{glob_escape(name)}.step*")   # (a kill left them)
            return
        state = last_state(out, name) if k else None
        prior = last_analysis(out, name) if k else None
        cfg = _step_case(base, m, fs[k], k == 0, cycles)
        scratch = _scratch_path(folder, name, k, cfg.to_namelist_text(), state, precision,
                                max_cycles, prior)
        remove_scratch(folder, f"{glob_escape(name)}.step*", keep=scratch)   # others'
        cfg.run.threads = threads
        fut = pool.submit(run_step, cfg.to_namelist_text(), state, precision, max_cycles,
                          prior, str(scratch))
        running[fut] = (name, k, scratch, cfg)

    try:
        with pool:  # Ctrl-C, SIGTERM, an error: the running steps stop too
            for name in todo:
                submit(name)
            while running:
                finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
                for fut in finished:
                    name, k, scratch, _ = running[fut]
                    rec = fut.result()      # (a step cut short stays among the running)
                    del running[fut]
                    m, way, fs = todo[name]
                    atomic_update(out, lambda f: write_step(f, name, m, way, k, rec, todo))
                    remove_scratch(folder, f"{glob_escape(scratch.name)}*")
                    done.setdefault(name, []).append(k)
                    computed += 1
                    if bar is not None:
                        a = rec["analysis"]
                        bar.update(1, note=f"{name} {fs[k]:g} Hz: X = {1e6 * a['X']:.1f} um, "
                                           f"xi = {a['xi']:.4f}")
                    submit(name)
    except KeyboardInterrupt as exc:     # what the interruption kept, for the command's line
        before = sum(len(v) for v in done.values()) - computed    # (from the file)
        exc.granudamp_outcome = (
            f"interrupted; the {counted(computed, 'frequency step')} finished "
            f"{'is' if computed == 1 else 'are'} kept in {out}"
            if computed else "interrupted before a frequency step finished: no step was "
            "written" + (f" ({counted(before, 'step')} already in {out} kept)" if before else ""))
        exc.granudamp_outcome += _kept_steps_note(running.values(), todo, folder)
        raise
    finally:
        if bar is not None:
            bar.close()
    result = load_frf(out)
    result.computed = computed
    if figures is not None and len(result.summary["frequency"]):
        from .plotting import frf_figure

        frf_figure(out, figures)
    return result
