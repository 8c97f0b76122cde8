"""The main job: a grid of cases (total mass x base acceleration x frequency), run
in parallel, analysed, and kept in one HDF5 file that survives being killed.

File layout (SI units, a ``units`` attribute on every dataset)::

    /                      attrs: format = "granudamp-sweep", base namelist, analysis_cycles
    /cases/<name>          attrs: namelist (the case's full text), every Analysis scalar
                           (units in attrs "units:<name>"), wall_time [s], energy_closure
                           (max |E - E0 - (W_in - D)| / W_in over the run [-])
        series/<name>      t x_b x_m xdd_m F_gx over the analysed cycles
        xi_by_mechanism/   one scalar dataset per mechanism [-]
        dissipation_per_cycle/  [J] per mechanism
    /summary/<column>      1-D, one entry per finished case in grid order

Every finished case is written by copying the file, adding the case and
renaming the copy over the original: a sweep killed at any moment (``kill -9``
too) leaves a readable file with every finished case, and running the same
sweep again computes only the cases that are missing.
"""

from __future__ import annotations

import itertools
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Iterable, Sequence

import h5py
import numpy as np

from .analysis import MECHANISMS, analyze
from .config import Config, ConfigError
from .simulate import simulate

__all__ = ["sweep", "default_case_path", "load_sweep", "SweepResult", "SUMMARY_COLUMNS",
           "case_grid"]

FORMAT = "granudamp-sweep"
DEFAULT_MASSES = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)
DEFAULT_ANALYSIS_CYCLES = 60
SERIES_KEPT = ("t", "x_b", "x_m", "xdd_m", "F_gx")
SERIES_UNITS = {"t": "s", "x_b": "m", "x_m": "m", "xdd_m": "m/s^2", "F_gx": "N"}
#: summary columns and their units
SUMMARY_COLUMNS = {
    "total_mass": "kg", "number": "-", "base_acceleration": "m/s^2", "frequency": "Hz",
    "frequency_requested": "Hz",
    "m_eq": "kg", "m_rel": "kg", "xi": "-", "C_eq": "N s/m", "X": "m", "steady": "-",
    "drift": "-", "drift_error": "-", "fluctuation": "-", "W_f": "J", "A_m": "m/s^2",
    "xi_energy": "-", "rotational_share": "-", "energy_closure": "-",
    "wall_time": "s",
    **{f"xi_{k}": "-" for k in ("primary_damper", *MECHANISMS)},
}
ANALYSIS_UNITS = {"m_eq": "kg", "m_rel": "kg", "xi": "-", "C_eq": "N s/m", "W_f": "J",
                  "X": "m", "A_m": "m/s^2", "omega": "rad/s", "total_mass": "kg",
                  "cycles_used": "-", "drift": "-", "xi_energy": "-", "rotational_share": "-",
                  "theta": "rad", "mass": "kg", "stiffness": "N/m", "drift_error": "-",
                  "fluctuation": "-"}


def default_case_path() -> Path:
    """The built-in default case ``cases/paper_sweep.nml`` (installed with the package)."""
    return Path(str(resources.files("granudamp") / "cases" / "paper_sweep.nml"))


@dataclass
class SweepResult:
    """What a sweep file holds: the summary columns (in case order) and the file path."""

    path: Path
    summary: dict
    names: list = field(default_factory=list)
    computed: list = field(default_factory=list)   #: cases computed by this call
    skipped: list = field(default_factory=list)    #: cases found finished in the file
    failed: dict = field(default_factory=dict)     #: case name -> error message (not in the file)


def case_grid(base: Config, masses, accelerations, frequencies):
    """(name, Config) for every grid point, masses fastest-varying last."""
    out = []
    for a, f, m in itertools.product(accelerations, frequencies, masses):
        cfg = base.copy()
        cfg.granules.total_mass = float(m)
        cfg.granules.number = -1
        cfg.excitation.base_acceleration = float(a)
        cfg.excitation.frequency = float(f)
        fname = "auto" if f == 0 else f"{f:g}Hz"
        out.append((f"m{m:g}kg_a{a:g}_f{fname}", cfg))
    return out


def run_case(name: str, text: str, analysis_cycles: int) -> dict:
    """Simulate and analyse one case (runs in a worker process or on a Dask worker)."""
    t0 = time.perf_counter()
    cfg = Config.from_namelist_text(text)
    res = simulate(cfg, progress=False)
    if not res.complete:  # interrupted (Ctrl-C reaches the workers too): nothing to keep
        raise KeyboardInterrupt(f"case {name} was interrupted")
    a = analyze(res, cycles=min(analysis_cycles, _whole_cycles(res)))
    k0 = max(int(np.searchsorted(res.t, a.window[0])) - 1, 0)   # one sample before the window
    sel = np.arange(res.t.size) >= k0
    return {
        "name": name, "namelist": text,
        "number": res.info["number"], "frequency": res.info["frequency"],
        "analysis": {k: getattr(a, k) for k in ANALYSIS_UNITS
                     if k not in ("drift", "drift_error", "fluctuation")} | {
            "drift": a.steady.drift, "drift_error": a.steady.drift_error,
            "fluctuation": a.steady.fluctuation, "steady": bool(a.steady)},
        "xi_by_mechanism": dict(a.xi_by_mechanism),
        "dissipation_per_cycle": dict(a.dissipation_per_cycle),
        "series": {k: np.asarray(res.series[k][sel]) for k in SERIES_KEPT},
        "lattice_violations": res.lattice_violations,
        "energy_closure": float(np.abs(res.energy_residual()).max() / res.energy["input"][-1]),
        "wall_time": time.perf_counter() - t0,
    }


def _whole_cycles(res) -> int:
    T = 2 * np.pi / res.info["omega"]
    return max(1, int(np.floor((res.t[-1] - res.t[0]) / T * (1 + 1e-12))))


def sweep(case: str | Path | Config | None = None, *, masses: Sequence[float] = DEFAULT_MASSES,
          accelerations: Sequence[float] = (1.0,), frequencies: Sequence[float] | None = None,
          out: str | Path = "granudamp_sweep.h5", figures: str | Path | None = None,
          workers: int | None = None, scheduler: str | None = None,
          overrides: Iterable[str] | dict = (), analysis_cycles: int = DEFAULT_ANALYSIS_CYCLES,
          overwrite: bool = False, progress: bool | None = None) -> SweepResult:
    """Run the grid masses x accelerations x frequencies on a case and keep it in `out`.

    case:        a namelist path or Config (default: the built-in ``paper_sweep.nml``)
    masses:      total granular masses [kg]; accelerations: base accelerations [m/s^2];
    frequencies: excitation frequencies [Hz], 0 = the case's automatic choice
                 (default: the case's own frequency)
    overrides:   ``section.field=value`` strings (or a dict) applied to the case
    workers:     local worker processes (default: the number of cores)
    scheduler:   address of a Dask distributed scheduler: the cases run on its workers
    overwrite:   start a new file; otherwise finished cases found in `out` are kept
    """
    base = _base_config(case, overrides)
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
    out = Path(out)
    texts = {name: cfg.to_namelist_text() for name, cfg in cases}
    order = [name for name, _ in cases]
    if overwrite and out.exists():
        out.unlink()
    done = _finished_cases(out, texts)
    todo = [n for n in order if n not in done]
    if not out.exists():
        _atomic_update(out, lambda f: _init_file(f, base, analysis_cycles))

    # largest cases first: the slowest finish no later than the rest
    todo.sort(key=lambda n: -dict(cases)[n].granules.total_mass)
    bar = _bar(len(order), len(done), progress)
    computed, failed = [], {}
    try:
        for name, record in _execute(todo, texts, analysis_cycles, workers, scheduler):
            if isinstance(record, Exception):   # one failed case does not stop the others
                failed[name] = f"{type(record).__name__}: {record}"
                if bar is not None:
                    bar.write(f"granudamp sweep: case {name} failed: {record}")
                    bar.update(1)
                continue
            _atomic_update(out, lambda f: _write_case(f, record, order))
            computed.append(record["name"])
            if bar is not None:
                a = record["analysis"]
                bar.set_postfix_str(f"{record['name']}: xi={a['xi']:.4f} "
                                    f"m_eq={a['m_eq']:.3f} kg ({record['wall_time']:.0f} s)")
                bar.update(1)
    finally:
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


def _base_config(case, overrides) -> Config:
    if case is None:
        base = Config.from_namelist(default_case_path())
    elif isinstance(case, Config):
        base = case.copy()
    else:
        base = Config.from_namelist(case)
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


def _execute(todo, texts, analysis_cycles, workers, scheduler):
    """Yield (name, record or the Exception it raised) as cases complete (local or Dask)."""
    if not todo:
        return
    if scheduler:
        from dask.distributed import Client, as_completed as dask_completed

        with Client(scheduler) as client:
            futures = {client.submit(run_case, n, texts[n], analysis_cycles, key=f"granudamp-{n}",
                                     pure=False): n for n in todo}
            try:
                for fut in dask_completed(list(futures)):
                    yield futures[fut], _outcome(fut.result)
            finally:
                client.cancel(list(futures))
        return
    nproc = workers or os.cpu_count() or 1
    if nproc == 1:
        for n in todo:
            yield n, _outcome(lambda: run_case(n, texts[n], analysis_cycles))
        return
    pool = ProcessPoolExecutor(max_workers=min(nproc, len(todo)))
    futures = {pool.submit(run_case, n, texts[n], analysis_cycles): n for n in todo}
    try:
        for fut in as_completed(futures):
            yield futures[fut], _outcome(fut.result)
    finally:  # on Ctrl-C or an error: drop what has not started, do not wait for it
        pool.shutdown(wait=False, cancel_futures=True)


def _outcome(get):
    """The record, or the exception of a case that failed (Ctrl-C still stops the sweep)."""
    try:
        return get()
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 - reported per case, the sweep goes on
        return exc


def _bar(total, initial, progress):
    if progress is False:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, unit="case", desc="granudamp sweep",
                disable=None if progress is None else False)


# ---------------------------------------------------------------- the file

def _atomic_update(path: Path, write) -> None:
    """Copy, modify, fsync, rename: the file at `path` is complete at every moment."""
    tmp = path.with_name(path.name + ".part")
    if path.exists():
        shutil.copyfile(path, tmp)
    with h5py.File(tmp, "a") as f:
        write(f)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _init_file(f: h5py.File, base: Config, analysis_cycles: int) -> None:
    f.attrs["format"] = FORMAT
    f.attrs["base_namelist"] = base.to_namelist_text()
    f.attrs["analysis_cycles"] = int(analysis_cycles)
    f.require_group("cases")


def _finished_cases(path: Path, texts: dict) -> set:
    if not path.exists():
        return set()
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise ConfigError(f"{path} exists and is not a granudamp sweep file; "
                                  "choose another --out")
            found = {n: f["cases"][n].attrs["namelist"] for n in f.get("cases", {})}
    except OSError as exc:
        raise ConfigError(f"{path} exists but cannot be read ({exc}); move it away or use "
                          "--overwrite") from None
    done = set()
    for name, text in found.items():
        if name not in texts:
            continue
        if text != texts[name]:
            raise ConfigError(f"{path} holds case {name} computed with a different case "
                              "configuration; use another --out, or --overwrite to start again")
        done.add(name)
    return done


def _write_case(f: h5py.File, rec: dict, order: list) -> None:
    cases = f.require_group("cases")
    if rec["name"] in cases:
        del cases[rec["name"]]
    g = cases.create_group(rec["name"])
    g.attrs["namelist"] = rec["namelist"]
    g.attrs["wall_time"] = rec["wall_time"]
    g.attrs["number"] = rec["number"]
    g.attrs["frequency"] = rec["frequency"]
    g.attrs["lattice_violations"] = rec["lattice_violations"]
    g.attrs["energy_closure"] = rec["energy_closure"]
    for k, v in rec["analysis"].items():
        g.attrs[k] = v
        g.attrs[f"units:{k}"] = ANALYSIS_UNITS.get(k, "-")
    s = g.create_group("series")
    for k, v in rec["series"].items():
        s.create_dataset(k, data=v, compression="gzip").attrs["units"] = SERIES_UNITS[k]
    for gname, values, unit in (("xi_by_mechanism", rec["xi_by_mechanism"], "-"),
                                ("dissipation_per_cycle", rec["dissipation_per_cycle"], "J")):
        sub = g.create_group(gname)
        for k, v in values.items():
            sub.create_dataset(k, data=float(v)).attrs["units"] = unit
    _write_summary(f, order)


def _write_summary(f: h5py.File, order: list) -> None:
    cases = f["cases"]
    names = [n for n in order if n in cases] + sorted(n for n in cases if n not in order)
    cols = {k: [] for k in SUMMARY_COLUMNS}
    for n in names:
        g = cases[n]
        cfg = Config.from_namelist_text(g.attrs["namelist"])
        row = {"total_mass": g.attrs["total_mass"], "number": g.attrs["number"],
               "base_acceleration": cfg.excitation.base_acceleration,
               "frequency": g.attrs["frequency"], "wall_time": g.attrs["wall_time"],
               "frequency_requested": cfg.excitation.frequency,
               "energy_closure": g.attrs["energy_closure"]}
        for k in ("m_eq", "m_rel", "xi", "C_eq", "X", "steady", "drift", "drift_error",
                  "fluctuation", "W_f", "A_m", "xi_energy", "rotational_share"):
            row[k] = g.attrs[k]
        for k in g["xi_by_mechanism"]:
            row[f"xi_{k}"] = g["xi_by_mechanism"][k][()]
        for k in cols:
            cols[k].append(row[k])
    if "summary" in f:
        del f["summary"]
    s = f.create_group("summary")
    s.attrs["order"] = "grid order: accelerations, then frequencies, then masses"
    s.create_dataset("name", data=np.array(names, dtype=h5py.string_dtype())).attrs["units"] = "-"
    for k, unit in SUMMARY_COLUMNS.items():
        dtype = bool if k == "steady" else float
        s.create_dataset(k, data=np.asarray(cols[k], dtype=dtype)).attrs["units"] = unit


def load_sweep(path: str | Path) -> SweepResult:
    """Read the summary of a sweep file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such sweep file")
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{path} is not a granudamp sweep file")
        if "summary" not in f:
            return SweepResult(path=path, summary={k: np.array([]) for k in SUMMARY_COLUMNS})
        s = f["summary"]
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in s["name"][()]]
        summary = {k: s[k][()] for k in s if k != "name"}
    return SweepResult(path=path, summary=summary, names=names)
