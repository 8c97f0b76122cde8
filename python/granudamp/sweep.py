"""The main job: a grid of cases (total mass x acceleration x frequency), run
in parallel, each to a precision, analysed, and kept in one HDF5 file that
survives being killed.

Each case runs at least ``run.cycles`` cycles and then on until its damping
ratio (base drive) or its dissipation per cycle (``drive = 'container'``, the
damper on its own: m_eff, c_eff, E_d) is known to ``precision`` (relative
standard error) on the cycles after its transient and it is steady, or
``max_cycles`` are done (``precision_reached`` says which, and a case short of its
precision says in one line how far, and about how many cycles it would take).  Every
estimate in the summary carries its standard error.

The cases start costliest first (the kernel's estimate of a case's cost per cycle,
:func:`case_cost`), each on the first worker free, so that the cases left when workers
fall idle are the short ones; each case records the CPU time it took, in all and in
the kernel's steps, its settling and its precision checks.  A case gets one thread per
worker unless the cases are fewer than the cores (:func:`case_threads`); given a number
of threads a case (``run.threads``), the cores are shared out at that many a worker
(:func:`granudamp.cores.share_cores`).  A case's numbers do not depend on its threads:
the file names a case without them (``run.threads = 1`` in its namelist) and records
them beside it.

The file is kept by :mod:`granudamp.sweepfile`; the sweep holds its lock
(``OUT.lock``) while it runs.  Worker processes end when the sweep's process ends,
also when it is killed (``kill -9``), and stop when it is interrupted: none is left
computing or holding the terminal (:mod:`granudamp.workers`).
"""

from __future__ import annotations

import contextlib
import itertools
import threading
import time
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from .analysis import analyze
from .builtin import builtin_case_path, case_path
from .config import Config, ConfigError
from .errors import UnreachableError
from .progress import counted
from .cores import available_cores, check_threads, share_cores, warn_oversubscribed
from .simulate import simulate
from .units import ENERGY_PER_CYCLE
from .sweepfile import (ANALYSIS_UNITS, HEADLINE_ESTIMATES, SUMMARY_COLUMNS, CaseStore,
                        SweepResult, finished_cases, init_file, load_sweep, remove,
                        update_units)
from .workers import worker_pool

__all__ = ["sweep", "default_case_path", "load_sweep", "SweepResult", "SUMMARY_COLUMNS",
           "case_grid", "case_cost", "longest_first", "makespan", "case_threads",
           "precision_note"]

DEFAULT_MASSES = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)
#: relative standard error of xi that each case of the default sweep runs to [-]
DEFAULT_PRECISION = 0.03
#: longest a case of the default sweep may run for its precision [cycles]
DEFAULT_SWEEP_MAX_CYCLES = 400
#: independent starts of each case in the default sweep: one.  The default sweep already
#: takes about 3 times its 2-minute goal on 2 cores, and 2 replicas of the 4 kg case to
#: 3 % in the pooled xi took 165 s of CPU against about 83 s for the single run, so
#: replicas would more than double the overshoot; ask for them with replicas=3.
DEFAULT_SWEEP_REPLICAS = 1
#: how long a sweep waits for its Dask scheduler to answer [s] (Dask's own default, its
#: ``distributed.comm.timeouts.connect``, is 30 s); a scheduler on a network that needs
#: longer is given ``connect_timeout`` (``--connect-timeout``)
DEFAULT_CONNECT_TIMEOUT = 5.0
SERIES_KEPT = ("t", "x_b", "x_m", "xdd_m", "F_gx", "F_gy")
def default_case_path() -> Path:
    """The built-in default case ``cases/paper_sweep.nml`` (installed with the package)."""
    return builtin_case_path("paper")


def exact_number(x: float) -> str:
    """`x` in as few characters as name it exactly: '%g' where that is exact (1, 2.5,
    1e-05), else the shortest text that reads back as `x` ('1.0000001')."""
    x = float(x)
    short = f"{x:g}"
    return short if float(short) == x else repr(x)


def case_grid(base: Config, masses, accelerations, frequencies):
    """(name, Config) for every grid point, masses fastest-varying last.

    A name holds its grid point's values exactly (:func:`exact_number`), so distinct
    points have distinct names; a value given twice is one grid point.
    A sweep reads no granule histories: its cases keep none (``output.granule_every = 0``).
    A case is named without its threads (``run.threads = 1``): the schedule gives them
    (:func:`run_case`), and its numbers do not depend on them.
    """
    def distinct(values):
        return list(dict.fromkeys(float(v) for v in values))
    out = []
    for a, f, m in itertools.product(distinct(accelerations), distinct(frequencies),
                                     distinct(masses)):
        cfg = base.copy()
        cfg.output.granule_every = 0
        cfg.run.threads = 1
        cfg.granules.total_mass = float(m)
        cfg.granules.number = -1
        cfg.excitation.acceleration = float(a)
        cfg.excitation.frequency = float(f)
        fname = "auto" if f == 0 else f"{exact_number(f)}Hz"
        out.append((f"m{exact_number(m)}kg_a{exact_number(a)}_f{fname}", cfg))
    return out


def run_case(name: str, text: str, analysis_cycles: int | None, precision: float | None,
             max_cycles: int | None, replicas: int = 1, threads: int = 1) -> dict:
    """Simulate and analyse one case (runs in a worker process or on a Dask worker).

    analysis_cycles: None analyses the cycles after the transient; an integer, the
    last that many.  precision: run on (up to max_cycles) until xi_error/xi is this small.
    replicas: run that many independent starts of the case, one after the other, and
    keep their pooled estimates (the precision rule then tests the pooled error).
    threads: the threads the schedule gives the case (:func:`case_threads`,
    :func:`granudamp.cores.share_cores`): its ``run.threads``.  A case's numbers do not
    depend on it.

    The record holds the case's CPU time in this process [s] (``cpu_time``) and its
    parts: the kernel's steps, the settling and the precision checks, and the warnings
    the case raised (``warnings``: (category, message) pairs, in order and each once),
    which the sweep shows under the case's name; a case that fails carries them on its
    exception (``case_warnings``).
    """
    import warnings

    with warnings.catch_warnings(record=True) as caught:   # (under the filters in force)
        try:
            record = _run_case(name, text, analysis_cycles, precision, max_cycles, replicas,
                               threads)
        except Exception as exc:        # a failed case's warnings travel with its error
            exc.case_warnings = list(dict.fromkeys((w.category, str(w.message))
                                                   for w in caught))
            raise
    seen = dict.fromkeys((w.category, str(w.message)) for w in caught)
    return record | {"warnings": list(seen)}


def _run_case(name, text, analysis_cycles, precision, max_cycles, replicas, threads) -> dict:
    """:func:`run_case` without its warnings' capture."""
    t0, cpu0 = time.perf_counter(), time.process_time()
    cfg = Config.from_namelist_text(text)
    cfg.run.threads = int(threads)
    cost: dict = {}
    if replicas > 1:
        from .simulate import run_replicas

        rs = run_replicas(cfg, replicas, precision=precision, max_cycles=max_cycles,
                          workers=1, analysis_cycles=analysis_cycles, cost=cost)
        res, a = rs.results[0], rs.analyses[0]
        whole = _whole_cycles(res)
        record = _replicated_record(_case_record(name, text, cfg, res, a, whole, precision,
                                                 t0), rs)
        return record | _cost_fields(cost, cpu0, threads)
    res = simulate(cfg, progress=False, precision=precision, max_cycles=max_cycles, cost=cost)
    if not res.complete:  # interrupted (Ctrl-C reaches the workers too): nothing to keep
        raise KeyboardInterrupt(f"case {name} was interrupted")
    whole = _whole_cycles(res)
    a = analyze(res, cycles=None if analysis_cycles is None else min(analysis_cycles, whole))
    return _case_record(name, text, cfg, res, a, whole, precision, t0) | _cost_fields(
        cost, cpu0, threads)


def _cost_fields(cost: dict, cpu0: float, threads: int) -> dict:
    """What a case cost in its process: CPU time [s] in all, in the kernel's steps, in
    settling and in the precision checks (with their number), and its threads."""
    return {"cpu_time": time.process_time() - cpu0,
            "kernel_cpu_time": float(cost.get("kernel", np.nan)),
            "settle_cpu_time": float(cost.get("settle", np.nan)),
            "check_cpu_time": float(cost.get("checks", np.nan)),
            "checks": int(cost.get("check_count", 0)), "threads": int(threads)}


def _case_record(name, text, cfg, res, a, whole, precision, t0) -> dict:
    """The record of a case (what the sweep file keeps) from its run and analysis."""
    k0 = max(int(np.searchsorted(res.t, a.window[0])) - 1, 0)   # one sample before the window
    sel = np.arange(res.t.size) >= k0
    common = {"steady": bool(a.steady), "drift": a.steady.drift,
              "drift_error": a.steady.drift_error, "fluctuation": a.steady.fluctuation,
              "cycles_used": a.cycles_used, "transient_cycles": a.transient_cycles,
              "correlation_cycles": a.correlation_cycles, "omega": a.omega,
              "total_mass": a.total_mass}
    if cfg.excitation.drive == "container":
        analysis = common | {k: getattr(a, k) for k in _DRIVE_KEYS}
        groups = {"E_d_by_mechanism": (a.E_d_by_mechanism, ENERGY_PER_CYCLE),
                  "E_d_by_mechanism_error": (a.E_d_by_mechanism_error, ENERGY_PER_CYCLE),
                  "dissipation_per_cycle": (a.E_d_by_mechanism, ENERGY_PER_CYCLE)}
        relative = a.relative_error
    else:
        analysis = {k: getattr(a, k) for k in ANALYSIS_UNITS if hasattr(a, k)
                    and k not in ("drift", "drift_error", "fluctuation")} | common
        groups = {"xi_by_mechanism": (a.xi_by_mechanism, "-"),
                  "xi_by_mechanism_error": (a.xi_by_mechanism_error, "-"),
                  "dissipation_per_cycle": (a.dissipation_per_cycle, ENERGY_PER_CYCLE)}
        relative = a.relative_xi_error
    return {
        "name": name, "namelist": text, "namelist_run": res.namelist,
        "number": res.info["number"], "frequency": res.info["frequency"],
        "acceleration": cfg.excitation.acceleration,
        "frequency_requested": cfg.excitation.frequency,
        "analysis": analysis, "groups": groups, "drive": cfg.excitation.drive,
        "series": {k: np.asarray(res.series[k][sel]) for k in SERIES_KEPT},
        "lattice_violations": res.lattice_violations,
        "energy_closure": res.energy_closure,
        "precision_reached": bool(res.precision_reached) if precision is not None else
        bool(relative <= DEFAULT_PRECISION),
        "cycles_run": whole,
        "wall_time": time.perf_counter() - t0,
    }


def _replicated_record(record: dict, rs) -> dict:
    """A case's record with its replicas' pooled estimates in place of replica 0's, and
    each replica's estimate, error and seed (``record['replicas']``)."""
    drive = "container" if record["drive"] == "container" else "base"
    analysis = dict(record["analysis"])
    for k, p in rs.pooled.items():
        if k in analysis:
            analysis[k], analysis[f"{k}_error"] = p.value, p.error
    for k in HEADLINE_ESTIMATES[drive]:
        analysis[f"{k}_within_error"] = rs.pooled[k].within_error
        analysis[f"{k}_between_sd"] = rs.pooled[k].between_sd
    analysis["steady"] = all(bool(a.steady) for a in rs.analyses)
    groups = dict(record["groups"])
    prefix, group = ("E_d", "E_d_by_mechanism") if drive == "container" else (
        "xi", "xi_by_mechanism")
    values = {k: rs.pooled[f"{prefix}_{k}"].value for k in record["groups"][group][0]}
    errors = {k: rs.pooled[f"{prefix}_{k}"].error for k in record["groups"][group][0]}
    groups[group] = (values, groups[group][1])
    groups[f"{group}_error"] = (errors, groups[f"{group}_error"][1])
    per = rs.estimates
    if rs.precision_reached is None:
        from .replicas import relative_pooled_error

        reached = bool(relative_pooled_error(rs.pooled, drive) <= DEFAULT_PRECISION)
    else:
        reached = bool(rs.precision_reached)
    closure = max(float(np.abs(r.energy_residual()).max() / r.energy["input"][-1])
                  for r in rs.results)
    record = record | {
        "analysis": analysis, "groups": groups, "precision_reached": reached,
        "energy_closure": closure,
        "lattice_violations": sum(r.lattice_violations for r in rs.results),
        "cycles_run": min(_whole_cycles(r) for r in rs.results),
        "replicas": {
            "seed": list(rs.seeds), "note": rs.note,
            "values": {k: [p.get(k, (np.nan, np.nan))[0] for p in per] for k in rs.pooled},
            "errors": {k: [p.get(k, (np.nan, np.nan))[1] for p in per] for k in rs.pooled},
            "pooled": {k: (p.value, p.error, p.within_error, p.between_sd)
                       for k, p in rs.pooled.items()}},
    }
    return record


#: the DriveAnalysis scalars a container-driven case keeps
_DRIVE_KEYS = ("m_eff", "m_eff_error", "m_eff_ratio", "m_eff_ratio_error", "c_eff", "c_eff_error", "E_d",
               "E_d_error", "E_d_force", "E_d_force_error", "E_d_normalized",
               "E_d_normalized_error", "X_c", "A_c", "input_per_cycle")


def _whole_cycles(res) -> int:
    T = 2 * np.pi / res.info["omega"]
    return max(1, int(np.floor((res.t[-1] - res.t[0]) / T * (1 + 1e-12))))


def sweep(case: str | Path | Config | None = None, *, masses: Sequence[float] = DEFAULT_MASSES,
          accelerations: Sequence[float] = (1.0,), frequencies: Sequence[float] | None = None,
          out: str | Path = "granudamp_sweep.h5", figures: str | Path | None = None,
          workers: int | None = None, scheduler: str | None = None,
          overrides: Iterable[str] | dict = (), analysis_cycles: int | None = None,
          precision: float | None = DEFAULT_PRECISION,
          max_cycles: int | None = DEFAULT_SWEEP_MAX_CYCLES,
          overwrite: bool = False, progress: bool | None = None,
          replicas: int = DEFAULT_SWEEP_REPLICAS, threads: int | None = None,
          connect_timeout: float = DEFAULT_CONNECT_TIMEOUT) -> SweepResult:
    """Run the grid masses x accelerations x frequencies on a case and keep it in `out`.

    Parameters
    ----------
    case : str, Path, Config or None
        A namelist path, the name of a built-in case (``'paper'``, ``'spheres'``:
        :mod:`granudamp.builtin`) or a Config (default: ``'paper'``).
    masses : sequence of float
        Total granular masses [kg].
    accelerations : sequence of float
        Acceleration amplitudes of the driven part [m/s^2].
    frequencies : sequence of float or None
        Excitation frequencies [Hz], 0 = the case's automatic choice (default: the
        case's own frequency).
    out : str or Path
        The sweep file; its cases go to the directory beside it.
    figures : str, Path or None
        Folder for the sweep's figures (None: none).
    workers : int or None
        Local worker processes (default: the number of cores, divided by `threads` when
        it is given).
    scheduler : str or None
        Address of a Dask distributed scheduler: the cases run on its workers.  It is
        reached before the file is touched; one that does not answer within
        `connect_timeout` raises :class:`~granudamp.errors.UnreachableError`, a malformed
        address ConfigError.
    overrides : iterable of str, or dict
        ``section.field=value`` strings (or a dict) applied to the case.
    analysis_cycles : int or None
        None (default) analyses each case after its transient (MSER); an integer,
        its last that many cycles.
    precision : float or None
        Each case runs on past ``run.cycles`` until ``xi_error / xi <= precision`` [-]
        and it is steady, at most `max_cycles` cycles (None: ``run.cycles`` exactly).
    max_cycles : int or None
        Longest run of a case for its precision [cycles].
    overwrite : bool
        Start a new file; otherwise finished cases found in `out` are kept.
    progress : bool or None
        Show a progress bar (None: when stderr is a terminal).
    replicas : int
        Independent starts of each case (:mod:`granudamp.replicas`), run one after the
        other in the case's worker and pooled: every estimate's error covers the scatter
        within the runs and between them; the precision rule tests the pooled error. Each
        case file keeps every replica's estimates (``/replicas``).
    threads : int or None
        OpenMP threads of each case (its ``run.threads``), with `workers` = cores //
        threads unless `workers` is given.  None: the case's ``run.threads`` if it sets
        more than 1, else one thread a case while the cases fill the cores and the cores
        shared among the last ones (:func:`case_threads`).  On a Dask cluster a case
        runs on `threads` (default 1).
    connect_timeout : float
        How long to wait for a ``tcp://`` `scheduler` to answer its first connection [s]
        (default 5; Dask's client keeps its own timeouts after it).

    Returns
    -------
    SweepResult
        The summary of every finished case in the file.
    """
    base = _base_config(case, overrides)
    connect_timeout = check_connect_timeout(connect_timeout)
    threads = check_threads(threads)
    own = check_threads(base.run.threads)      # the case's own (--set run.threads=N)
    if threads is None and own > 1:
        threads = own
    if frequencies is None:
        frequencies = (base.excitation.frequency,)
    for label, values in (("masses", masses), ("accelerations", accelerations),
                          ("frequencies", frequencies)):
        if len(values) == 0:
            raise ConfigError(f"the sweep needs at least one value in {label}")
    cases = case_grid(base, masses, accelerations, frequencies)
    for name, cfg in cases:
        try:
            cfg.validate()
        except ConfigError as exc:
            raise ConfigError(f"case {name}: {exc}") from None
    from .replicas import check_replicas

    job = _Job(analysis_cycles, precision, max_cycles, check_replicas(replicas), threads)
    if precision is not None:       # refuse a bad precision or maximum before any case runs
        from .simulate import _extended

        _extended(cases[0][1], precision, max_cycles)
    out = Path(out)
    from .safefile import FileLock, guard_output

    lock = FileLock(out).acquire()       # a second sweep on `out` is refused here
    try:
        guard_output(out, inputs=(case if isinstance(case, (str, Path)) else None,),
                     overwrite=True)
        texts = {name: cfg.to_namelist_text() for name, cfg in cases}
        # the finished cases, read once: reading may move a broken file aside
        done = set() if overwrite else finished_cases(out, texts, job.attrs())
        pending = overwrite or any(n not in done for n, _ in cases)
        # the cluster is reached before --overwrite removes anything (and only if a case
        # is left to run: a finished sweep is read without it)
        with _connect(scheduler if pending else None, connect_timeout) as client:
            return _sweep_locked(out, base, cases, texts, job, figures, workers, client,
                                 scheduler is not None, overwrite, done, progress)
    finally:
        lock.release()


def check_connect_timeout(seconds) -> float:
    """`seconds` as a connect timeout [s]: a finite number > 0, else ConfigError naming it."""
    try:
        value = float(seconds)
    except (TypeError, ValueError):
        value = float("nan")
    if not (np.isfinite(value) and value > 0):
        raise ConfigError(f"connect_timeout = {seconds!r} is not allowed: it must be a "
                          "number of seconds > 0, e.g. 5")
    return value


def _answers(scheduler: str, timeout: float) -> None:
    """Refuse a tcp:// `scheduler` whose host has no address (ConfigError) or where
    nothing answers within `timeout` seconds (UnreachableError), before Dask's client
    is made: Dask's own `timeout` would also bound its reconnections and its close.
    Other schemes (tls://, inproc://) are left to Dask."""
    import socket
    from urllib.parse import urlsplit

    if not scheduler.startswith("tcp://"):
        return
    try:
        where = urlsplit(scheduler)
        host, port = where.hostname, where.port
    except ValueError:
        return                              # Dask names what is wrong with it
    if not host or port is None:
        return
    try:
        socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise ConfigError(f"--scheduler {scheduler!r}: the host {host!r} has no address "
                          f"({exc.strerror}); check its name (nothing was computed or "
                          "removed)") from None
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        reason = "" if isinstance(exc, TimeoutError) else f" ({exc.strerror or exc})"
        raise _unreachable(scheduler, f" within {timeout:g} s{reason}") from None


def _unreachable(scheduler: str, how: str) -> UnreachableError:
    """The one line of a scheduler that did not answer (`how`: within what, and why)."""
    return UnreachableError(
        f"--scheduler {scheduler!r}: no Dask scheduler answered there{how}; check that "
        "`dask scheduler` is running on that host and printed this address (its port too) "
        "and that this machine can reach it (a firewall, a VPN), or give --connect-timeout "
        "a longer wait (nothing was computed or removed)")


@contextlib.contextmanager
def _connect(scheduler: str | None, timeout: float = DEFAULT_CONNECT_TIMEOUT):
    """A Dask client of `scheduler` (None: no cluster, the cases run locally), connected
    before the sweep touches its file: an address that is wrong (ConfigError) or does
    not answer within `timeout` seconds (UnreachableError) is refused with the file as
    it was (also under --overwrite)."""
    if not scheduler:
        yield None
        return
    from dask.distributed import Client

    _answers(scheduler, timeout)
    try:
        client = Client(scheduler)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"--scheduler {scheduler!r}: cannot connect to a Dask scheduler "
                          f"there ({exc}); it must be the address a running `dask scheduler` "
                          "prints, such as tcp://host:8786 (nothing was computed or removed)"
                          ) from None
    except OSError as exc:              # (another scheme, or gone since the probe: Dask's wait)
        raise _unreachable(scheduler, f" ({exc})") from None
    with client:
        yield client


def _sweep_locked(out: Path, base: Config, cases, texts: dict, job: "_Job", figures, workers,
                  client, scheduler: bool, overwrite: bool, done: set, progress) -> SweepResult:
    """The sweep, its file locked (`texts`: each case's namelist; `client`: the connected
    Dask client, or None; `scheduler`: the cases are for a Dask cluster; `done`: the cases
    finished in the file, of :func:`~granudamp.sweepfile.finished_cases`, none under
    `overwrite`)."""
    order = [name for name, _ in cases]
    if overwrite:
        remove(out)
    elif done:              # cases of an older version, in its units: they and the new say one
        note = update_units(out)
        if note:
            import warnings

            warnings.warn(note, RuntimeWarning, stacklevel=3)
    todo = [n for n in order if n not in done]
    if not out.exists():
        init_file(out, base, job.attrs(), order)
    store = CaseStore(out, order)
    configs = dict(cases)
    costs = {n: case_cost(configs[n], job) for n in todo}
    todo = longest_first(todo, costs)
    nproc = 1 if scheduler else min(share_cores(job.threads, workers), max(len(todo), 1))
    if not scheduler:                   # (a cluster's cores are its own)
        warn_oversubscribed(job.threads or 1, nproc)
    estimate = (_estimate(todo, configs, job, nproc, scheduler)
                if progress is not False and todo else "")
    bar = _bar(len(order), len(done), progress, estimate)
    warm = _FigureWarmup(figures is not None and not scheduler and nproc > 1)
    computed, failed = [], {}
    try:
        for name, record in _execute(todo, texts, job, workers, client):
            warm.case_done(len(todo) - len(computed) - len(failed) - 1, nproc)
            if isinstance(record, Exception):   # one failed case does not stop the others
                _warn_for_case(name, getattr(record, "case_warnings", ()))
                failed[name] = f"{type(record).__name__}: {record}"
                if bar is not None:
                    bar.write(f"granudamp sweep: case {name} failed: {record}")
                    bar.update(1)
                continue
            _warn_for_case(name, record.pop("warnings", ()))
            record["settings"] = job.attrs()
            note = precision_note(record, job)
            record["precision_note"] = note
            store.record(record)
            computed.append(record["name"])
            if note:
                _say(bar, f"granudamp sweep: case {name}: {note}")
            if bar is not None:
                bar.update(1, note=_postfix(record))
    except KeyboardInterrupt as exc:     # what the interruption kept, for the command's line
        exc.granudamp_outcome = (
            f"interrupted; {out} keeps the {counted(len(computed), 'case')} finished"
            + (f" and the {len(done)} already there" if done else "")
            if computed else "interrupted before a case finished: no case was written"
            + (f" ({out} keeps the {counted(len(done), 'case')} already there)" if done else ""))
        raise
    finally:
        store.close()
        if bar is not None:
            bar.close()
    result = load_sweep(out)
    result.computed = computed
    result.failed = failed
    result.skipped = [n for n in order if n in done]
    if figures is not None and result.names:
        from .plotting import sweep_figures

        sweep_figures(out, figures)
    return result


def _warn_for_case(name: str, caught) -> None:
    """The warnings a case raised (in its worker: :func:`run_case` brings them back),
    raised again here with the case's name after each (a filter on a warning's message,
    which matches its start, still applies)."""
    import warnings

    for category, message in caught:
        warnings.warn(f"{str(message).removeprefix('warning: ')} (case {name})", category,
                      stacklevel=3)


def _say(bar, line: str) -> None:
    """A line above the progress bar (or in the log); with no progress shown, a
    RuntimeWarning."""
    if bar is not None:
        bar.write(line)
    else:
        import warnings

        warnings.warn(line, RuntimeWarning, stacklevel=4)


def precision_note(record: dict, job: "_Job") -> str:
    """One line for a case that ran to max_cycles without its precision: how precise it
    is, and about how many cycles the precision would take at the scatter it showed
    (errors fall as one over the square root of the cycles analysed), or that it is
    not steady.  '' for a case that reached its precision or ran without one."""
    if job.precision is None or record["precision_reached"]:
        return ""
    a = record["analysis"]
    key, what = (("E_d_force", "E_d") if record["drive"] == "container" else ("xi", "xi"))
    rel = abs(a[f"{key}_error"] / a[key]) if a[key] else float("nan")
    within = bool(rel <= job.precision)
    head = (f"{what} known to {100 * rel:.3g} %"
            + (f" (within {100 * job.precision:g} %)" if within else
               f", not {100 * job.precision:g} %,")
            + f" when the run reached max_cycles = {job.max_cycles or DEFAULT_SWEEP_MAX_CYCLES} "
            f"({counted(record['cycles_run'], 'whole cycle')})")
    if not a["steady"]:
        return head + "; the run is not steady (its amplitude still drifts)"
    if within:
        return head
    if not np.isfinite(rel):
        return head
    used = int(a["cycles_used"])
    need = record["cycles_run"] - used + used * (rel / job.precision) ** 2
    return head + (f"; at the scatter it shows, {100 * job.precision:g} % would take about "
                   f"{_round_cycles(need)} cycles")


def _round_cycles(n: float) -> str:
    """A cycle count to two significant figures, e.g. '1,300'."""
    n = float(n)
    if n < 100:
        return f"{n:.0f}"
    digits = int(np.floor(np.log10(n))) - 1
    return f"{round(n, -digits):,.0f}"


def case_cost(cfg: Config, job: "_Job") -> float:
    """Expected cost of a case, for its place in the schedule: the kernel's estimate of
    its wall time on one core at its least length (``run.cycles``), times its replicas [s].

    A run to a precision takes more cycles than that, unknown before it runs; the
    estimate ranks cases by their cost per cycle (granules, steps per cycle, integrator)."""
    from . import kernel

    return job.replicas * float(kernel.prepare(cfg.to_namelist_text())["wall_time_estimate"])


def longest_first(names: Sequence[str], costs: dict) -> list:
    """`names` ordered for a list schedule: the costliest first (ties in the given order),
    so that the cases left at the end, when workers fall idle, are the short ones."""
    rank = {n: i for i, n in enumerate(names)}
    return sorted(names, key=lambda n: (-costs[n], rank[n]))


def makespan(costs: Sequence[float], workers: int) -> float:
    """Wall time of jobs of these `costs` run in this order on `workers` workers, each job
    taken by the first worker free (the sweep's schedule) [the costs' unit]."""
    free = [0.0] * max(1, int(workers))
    for c in costs:
        k = int(np.argmin(free))
        free[k] += float(c)
    return max(free)


def case_threads(cores: int, unfinished: int) -> int:
    """Threads for a case that starts while `unfinished` cases (itself included) are not
    done: one per case while the cases fill the cores, else the cores shared among them
    (a sweep of one case on 2 cores gives it 2)."""
    return max(1, int(cores) // max(1, min(int(unfinished), int(cores))))


class _FigureWarmup:
    """Imports the figure code (matplotlib) in the background once a worker has fallen
    idle for good, so that the figures at the end do not wait for it."""

    def __init__(self, wanted: bool):
        self.wanted, self.thread = wanted, None

    def case_done(self, cases_left: int, workers: int) -> None:
        if self.wanted and self.thread is None and 0 < cases_left < workers:
            self.thread = threading.Thread(target=_import_figures, daemon=True,
                                           name="granudamp-figure-warmup")
            self.thread.start()


def _import_figures() -> None:
    try:
        from . import plotting

        plotting._plt()
        import matplotlib.backends.backend_pdf  # noqa: F401 - the PDF figures' backend
    except Exception:           # noqa: BLE001 - the figures at the end will say it
        pass


def _postfix(record) -> str:
    a = record["analysis"]
    if record["drive"] == "container":
        head = (f"m_eff/m={a['m_eff_ratio']:.3f}+-{a['m_eff_ratio_error']:.3f} "
                f"E_d={a['E_d']:.3g}+-{a['E_d_error']:.2g} J/cycle")
    else:
        head = (f"xi={a['xi']:.4f}+-{a['xi_error']:.4f} "
                f"m_eq={a['m_eq']:.3f}+-{a['m_eq_error']:.3f} kg")
    return (f"{record['name']}: {head} ({counted(record['cycles_run'], 'cycle')}, "
            f"{record['wall_time']:.0f} s)")


def _base_config(case, overrides) -> Config:
    if isinstance(case, Config):
        base = case.copy()
    else:
        base = Config.from_namelist(case_path(case))
    items = overrides.items() if isinstance(overrides, dict) else (
        _split_override(s) for s in overrides)
    for key, value in items:
        base.set(key, value)
    return base


def _split_override(s: str) -> tuple[str, str]:
    if "=" not in s:
        raise ConfigError(f"--set {s!r}: write section.field=value, e.g. run.cycles=20")
    k, v = s.split("=", 1)
    return k.strip(), v.strip()


@dataclass(frozen=True)
class _Job:
    """How every case of a sweep is run and analysed (recorded in the file)."""

    analysis_cycles: int | None
    precision: float | None
    max_cycles: int | None
    replicas: int = 1
    threads: int | None = None      #: each case's threads; None: the schedule's (case_threads)

    def attrs(self) -> dict:
        return {"analysis_cycles": int(self.analysis_cycles or 0),
                "precision": float("nan") if self.precision is None else float(self.precision),
                "max_cycles": int(self.max_cycles or 0) if self.precision is not None else 0,
                "replicas": int(self.replicas)}


def _estimate(todo, cases, job, nproc, scheduler) -> str:
    """One line before the work starts: cases, and the CPU and wall time they should take
    (the wall time of the schedule on `nproc` workers, from the kernel's estimates)."""
    from . import kernel
    from .simulate import _extended

    least, most = [], []
    for name in todo:
        cfg = cases[name]
        least.append(job.replicas * kernel.prepare(cfg.to_namelist_text())["wall_time_estimate"])
        if job.precision is not None:
            ext = _extended(cfg, job.precision, job.max_cycles)
            most.append(job.replicas
                        * kernel.prepare(ext.to_namelist_text())["wall_time_estimate"])
    where = "on the Dask cluster" if scheduler else f"on {counted(nproc, 'worker')}" + (
        "" if job.threads is None else f" of {counted(job.threads, 'thread')}")
    span = _duration(sum(least)) if job.precision is None else (
        f"{_duration(sum(least))} (run.cycles) to {_duration(sum(most))} (max_cycles = "
        f"{job.max_cycles or DEFAULT_SWEEP_MAX_CYCLES})")
    wall = "" if scheduler else (f", about {_duration(makespan(least, nproc))}" + (
        "" if job.precision is None else f" to {_duration(makespan(most, nproc))}")
        + " of wall time")
    what = "E_d" if any(c.excitation.drive == "container" for c in cases.values()) else "xi"
    prec = "" if job.precision is None else f" each to {what} within {100 * job.precision:g} %,"
    if job.replicas > 1:
        prec = f", {counted(job.replicas, 'replica')} each" + (prec.replace(" each to", " pooled to")
                                                    if prec else ",")
    return (f"granudamp sweep: {counted(len(todo), 'case')} to compute{prec} estimated {span} of CPU "
            f"time {where}{wall}")


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _execute(todo, texts, job, workers, scheduler):
    """Yield (name, record or the Exception it raised) as cases complete (local or Dask),
    started in the order of `todo`."""
    if not todo:
        return
    if scheduler:       # the connected Dask client (_connect)
        from dask.distributed import as_completed as dask_completed

        client = scheduler
        # Dask starts the highest priority first: the order of `todo`
        futures = {client.submit(run_case, n, texts[n], job.analysis_cycles, job.precision,
                                 job.max_cycles, job.replicas, job.threads or 1,
                                 key=f"granudamp-{n}", pure=False,
                                 priority=len(todo) - i): n
                   for i, n in enumerate(todo)}
        try:
            for fut in dask_completed(list(futures)):
                yield futures[fut], _outcome(fut.result)
        finally:
            client.cancel(list(futures))
        return
    cores = available_cores()
    nproc = share_cores(job.threads, workers, cores)

    def case_threads_of(unfinished: int) -> int:      # the sweep's, or the schedule's
        return job.threads or case_threads(cores, unfinished)

    if nproc == 1:
        for i, n in enumerate(todo):
            threads = case_threads_of(len(todo) - i)
            yield n, _outcome(lambda: run_case(n, texts[n], job.analysis_cycles, job.precision,
                                               job.max_cycles, job.replicas, threads))
        return
    nproc = min(nproc, len(todo))
    pool = worker_pool(nproc)
    queue = list(todo)
    running: dict = {}

    def start() -> None:            # a case for each idle worker, costliest first
        while queue and len(running) < nproc:
            n = queue.pop(0)
            threads = case_threads_of(len(queue) + len(running) + 1)
            running[pool.submit(run_case, n, texts[n], job.analysis_cycles, job.precision,
                                job.max_cycles, job.replicas, threads)] = n

    with pool:      # Ctrl-C, SIGTERM, an error: the running cases stop too
        start()
        while running:
            finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for fut in finished:
                name = running.pop(fut)
                start()                 # the idle worker's next case before the record
                yield name, _outcome(fut.result)


def _outcome(get):
    """The record, or the exception of a case that failed (Ctrl-C still stops the sweep)."""
    try:
        return get()
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 - reported per case, the sweep goes on
        return exc


def _bar(total, initial, progress, estimate=""):
    """A bar on a terminal or in Jupyter, log lines otherwise (granudamp.progress)."""
    if progress is False:
        return None
    from .progress import Progress

    return Progress(total, "case", "granudamp sweep", progress, initial=initial,
                    estimate=estimate.removeprefix("granudamp sweep: "), announce=True)


