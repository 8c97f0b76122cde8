"""The sweep file: an HDF5 index over one file per finished case, safe at every moment.

A sweep written to ``sweep.h5`` is two things side by side::

    sweep.h5               the index: what a user opens (h5py, granudamp plot, load_sweep)
    sweep.cases/<name>.h5  one file per finished case, written once

Layout of the index as a reader sees it (SI units, a ``units`` attribute on
every dataset)::

    /                      attrs: format = "granudamp-sweep", base namelist, analysis_cycles
                           (0: automatic), precision, max_cycles, drive ('base' | 'container'),
                           case_order (the grid's case names, in grid order)
    /cases/<name>          an HDF5 external link to sweep.cases/<name>.h5 (its root):
                           attrs: namelist (the case's full text, as run), every Analysis
                           scalar and its error (units in attrs "units:<name>"), wall_time
                           [s], energy_closure (max |E - E0 - (W_in - D)| / W_in [-]),
                           precision_reached, precision_note (a case that ran to
                           max_cycles short of its precision: how far, in one line),
                           cpu_time, kernel_cpu_time, settle_cpu_time, check_cpu_time
                           (the CPU time [s] the case took in its worker: in all, in the
                           kernel's steps, settling, the precision checks), checks (how
                           many), threads (the schedule's threads for the case)
        series/<name>      t x_b x_m xdd_m F_gx F_gy over the analysed cycles
        xi_by_mechanism/   base drive: one scalar dataset per mechanism [-]
        xi_by_mechanism_error/  its standard errors [-]
        E_d_by_mechanism/  container drive: dissipation per cycle by mechanism [J/cycle]
        E_d_by_mechanism_error/  its standard errors [J/cycle]
        dissipation_per_cycle/  [J/cycle] per mechanism
    /summary/<column>      1-D, one entry per finished case in grid order; the columns
                           of the drive (SUMMARY_COLUMNS or DRIVE_SUMMARY_COLUMNS)

Recording a case writes its own file (to ``.part``, fsync, rename): the cost is
the same for the thousandth case as for the first, and a sweep killed at any
moment (``kill -9`` too) keeps every finished case.  The index is rebuilt
(written aside and renamed over, so it too is whole at every moment) when the
sweep starts and ends, whenever the cases it lacks outnumber those it has (so
its cost per case stays bounded), and by :func:`load_sweep` when it finds case
files the index does not list.  Running the same sweep again computes only the
cases that are missing.  Move or copy the index and its ``.cases`` directory
together: the links are relative.

Faults: a sweep holds the lock ``sweep.h5.lock`` while it runs (a second sweep on
the same file is refused at once); a case file that cannot be read is named, moved
aside to ``<name>.h5.broken`` and computed again; an index that cannot be read is
rebuilt from the case files (each case file records the run settings it was made
with, so a case of other settings is still refused); the units attributes of cases
an older version wrote are brought up to the present ones when a sweep resumes
(:func:`update_units`; the numbers as they are).  Every file is written to
``NAME.<pid>.part`` and renamed (:mod:`granudamp.safefile`), the ``.part`` removed
on every way out.
"""
from __future__ import annotations

import os
import shutil
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from .progress import counted
from .analysis import MECHANISMS
from .units import ANALYSIS_UNITS, ENERGY_PER_CYCLE, estimate_units
from .config import Config, ConfigError
from .safefile import FileLock, OutputBusy, check_whole, hdf5_replacing

__all__ = ["load_sweep", "SweepResult", "SUMMARY_COLUMNS", "DRIVE_SUMMARY_COLUMNS", "FORMAT",
           "summary_columns"]

FORMAT = "granudamp-sweep"
SERIES_UNITS = {"t": "s", "x_b": "m", "x_m": "m", "xdd_m": "m/s^2", "F_gx": "N", "F_gy": "N"}
#: summary columns every sweep has, and their units
_COMMON_COLUMNS = {
    "total_mass": "kg", "number": "-", "acceleration": "m/s^2", "frequency": "Hz",
    "frequency_requested": "Hz", "steady": "-", "precision_reached": "-", "cycles_used": "-",
    "cycles_run": "-", "transient_cycles": "-", "correlation_cycles": "cycles",
    "drift": "-", "drift_error": "-", "fluctuation": "-", "energy_closure": "-",
    "wall_time": "s", "replicas": "-",
    "cpu_time": "s", "kernel_cpu_time": "s", "settle_cpu_time": "s", "check_cpu_time": "s",
}
#: what a case cost in its worker process (CPU time [s]); nan in files written before
#: the cases recorded it
COST_COLUMNS = ("cpu_time", "kernel_cpu_time", "settle_cpu_time", "check_cpu_time")
#: summary columns of a base-driven sweep (the paper's analysis) and their units
SUMMARY_COLUMNS = {
    **_COMMON_COLUMNS,
    "m_eq": "kg", "m_eq_error": "kg", "m_rel": "kg", "m_rel_error": "kg", "xi": "-",
    "xi_error": "-", "C_eq": "N s/m", "C_eq_error": "N s/m", "X": "m", "X_error": "m",
    "W_f": ENERGY_PER_CYCLE, "A_m": "m/s^2", "xi_energy": "-", "xi_energy_error": "-",
    "rotational_share": "-", "xi_within_error": "-", "xi_between_sd": "-",
    "m_eq_within_error": "kg", "m_eq_between_sd": "kg",
    **{f"xi_{k}": "-" for k in ("primary_damper", *MECHANISMS)},
    **{f"xi_{k}_error": "-" for k in ("primary_damper", *MECHANISMS)},
}
#: summary columns of a sweep with drive = 'container' (the damper on its own)
DRIVE_SUMMARY_COLUMNS = {
    **_COMMON_COLUMNS,
    "m_eff": "kg", "m_eff_error": "kg", "m_eff_ratio": "-", "m_eff_ratio_error": "-",
    "c_eff": "N s/m", "c_eff_error": "N s/m", "E_d": ENERGY_PER_CYCLE,
    "E_d_error": ENERGY_PER_CYCLE, "E_d_force": ENERGY_PER_CYCLE,
    "E_d_force_error": ENERGY_PER_CYCLE, "E_d_normalized": "-",
    "E_d_normalized_error": "-", "X_c": "m", "A_c": "m/s^2",
    "E_d_force_within_error": ENERGY_PER_CYCLE,
    "E_d_force_between_sd": ENERGY_PER_CYCLE,
    "m_eff_within_error": "kg", "m_eff_between_sd": "kg",
    **{f"E_d_{k}": ENERGY_PER_CYCLE for k in MECHANISMS},
    **{f"E_d_{k}_error": ENERGY_PER_CYCLE for k in MECHANISMS},
}
#: which case attributes (per-case Analysis scalars) feed the summary, per drive
_CASE_KEYS = {
    "base": ("m_eq", "m_eq_error", "m_rel", "m_rel_error", "xi", "xi_error", "C_eq",
             "C_eq_error", "X", "X_error", "W_f", "A_m", "xi_energy", "xi_energy_error",
             "rotational_share"),
    "container": ("m_eff", "m_eff_error", "m_eff_ratio", "m_eff_ratio_error", "c_eff",
                  "c_eff_error", "E_d", "E_d_error", "E_d_force", "E_d_force_error",
                  "E_d_normalized", "E_d_normalized_error", "X_c", "A_c"),
}
_BY_MECHANISM = {"base": ("xi_by_mechanism", "xi"), "container": ("E_d_by_mechanism", "E_d")}
#: the estimates whose within-run error and between-run scatter the summary shows
HEADLINE_ESTIMATES = {"base": ("xi", "m_eq"), "container": ("E_d_force", "m_eff")}


def summary_columns(drive: str) -> dict:
    """The summary columns (name: unit) of a sweep whose cases have excitation.drive `drive`."""
    return DRIVE_SUMMARY_COLUMNS if drive == "container" else SUMMARY_COLUMNS





@dataclass
class SweepResult:
    """What a sweep file holds: the summary columns (in case order) and the file path.

    Attributes
    ----------
    path : Path
        The sweep file.
    summary : dict of numpy.ndarray
        The summary columns, one entry per case in case order (units: the file's
        ``units`` attributes; the user guide lists them).
    names : list of str
        The cases' names, in the same order.
    computed : list of str
        Cases computed by this call.
    skipped : list of str
        Cases found finished in the file.
    failed : dict
        Case name to error message, for cases that failed (not in the file).
    drive : str
        ``excitation.drive`` of the cases: 'base' or 'container'.
    """

    path: Path
    summary: dict
    names: list = field(default_factory=list)
    computed: list = field(default_factory=list)   #: cases computed by this call
    skipped: list = field(default_factory=list)    #: cases found finished in the file
    failed: dict = field(default_factory=dict)     #: case name -> error message (not in the file)
    drive: str = "base"                            #: excitation.drive of the cases


def atomic_update(path: Path, write) -> None:
    """Copy, modify, fsync, rename: the file at `path` is complete at every moment (the
    copy, ``NAME.<pid>.part``, is removed if anything fails)."""
    with hdf5_replacing(path, update=True) as f:
        write(f)


def case_dir(path: Path) -> Path:
    """The directory of a sweep's case files: ``sweep.h5`` -> ``sweep.cases``."""
    path = Path(path)
    return path.with_name(path.stem + ".cases")


def _case_file(path: Path, name: str) -> Path:
    return case_dir(path) / f"{name}.h5"


def init_file(path: Path, base: Config, attrs: dict, order: list) -> None:
    """A new sweep at `path`: the index with its settings and no case yet."""
    def write(f):
        f.attrs["format"] = FORMAT
        f.attrs["base_namelist"] = base.to_namelist_text()
        f.attrs["drive"] = base.excitation.drive
        f.attrs["case_order"] = np.array(order, dtype=h5py.string_dtype())
        for k, v in attrs.items():
            f.attrs[k] = v
        f.require_group("cases")
    atomic_update(path, write)


def remove(path: Path) -> None:
    """Delete a sweep: its index and its case files."""
    path = Path(path)
    if case_dir(path).is_dir():
        shutil.rmtree(case_dir(path))
    path.unlink(missing_ok=True)


def _case_files(path: Path) -> dict:
    """name -> path of every finished case file of the sweep at `path`."""
    d = case_dir(path)
    if not d.is_dir():
        return {}
    return {p.name[:-3]: p for p in d.glob("*.h5")}


def _quarantine(p: Path, exc: BaseException) -> None:
    """A case file that cannot be read: say so, move it aside (its case runs again)."""
    from .safefile import io_reason

    aside = p.with_name(p.name + ".broken")
    try:
        os.replace(p, aside)
        where = f"moved to {aside.name}"
    except OSError:
        where = "left in place"
    warnings.warn(f"case file {p} cannot be read ({io_reason(exc)}): {where}; the case is "
                  "computed again", RuntimeWarning, stacklevel=3)


def _same_setting(old, new) -> bool:
    if old is None:
        return False
    try:
        return bool(old == new or (np.isnan(old) and np.isnan(new)))
    except TypeError:
        return False


def _index_readable(path: Path) -> Exception | None:
    """None if the index at `path` opens and reads, else the error."""
    try:
        check_whole(path)
        with h5py.File(path, "r") as f:
            dict(f.attrs)
            list(f.get("cases", {}))
    except (OSError, KeyError, RuntimeError) as exc:
        return exc
    return None


def finished_cases(path: Path, texts: dict, attrs: dict) -> set:
    """The cases of `texts` already finished (same namelist, same run settings).

    A case file that cannot be read is moved aside (its case is computed again); an
    index that cannot be read while case files are there is removed, to be rebuilt
    from them (warned, naming the file)."""
    if not path.exists():
        return set()
    broken = _index_readable(path)
    if broken is not None:
        from .safefile import io_reason

        if not _case_files(path):
            raise ConfigError(f"{path} exists but cannot be read ({io_reason(broken)}) and "
                              "no case file of it is left; move it away or use --overwrite")
        os.replace(path, path.with_name(path.name + ".broken"))
        warnings.warn(f"{path}: the index cannot be read ({io_reason(broken)}); moved to "
                      f"{path.name}.broken and rebuilt from its {len(_case_files(path))} "
                      "case files", RuntimeWarning, stacklevel=2)
        inline, settings = {}, None
    else:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise ConfigError(f"{path} exists and is not a granudamp sweep file; "
                                  "choose another --out")
            inline = {n: f["cases"][n].attrs["namelist"] for n in f.get("cases", {})
                      if not _is_link(f["cases"], n)}
            settings = {k: f.attrs.get(k, _SETTING_DEFAULTS.get(k)) for k in attrs}
    found = dict(inline)
    for n, p in _case_files(path).items():
        try:
            with h5py.File(p, "r") as g:
                found[n] = g.attrs["namelist"]
                own = {k: g.attrs.get(f"setting:{k}", None) for k in attrs}
        except (OSError, KeyError, RuntimeError) as exc:
            _quarantine(p, exc)
            continue
        for k, v in attrs.items():         # the settings a case file records itself
            if own[k] is not None and not _same_setting(own[k], v):
                raise ConfigError(f"{path} holds case {n} computed with {k} = {own[k]}, not "
                                  f"{v}; use another --out, or --overwrite to start again")
    if found and settings is not None:
        for k, v in attrs.items():
            old = settings[k]
            if not _same_setting(old, v):
                raise ConfigError(f"{path} holds cases computed with {k} = {old}, not "
                                  f"{v}; use another --out, or --overwrite to start again")
    done = set()
    for name, text in found.items():
        if name not in texts:
            continue
        if text != texts[name]:
            raise ConfigError(f"{path} holds case {name} computed with a different case "
                              "configuration; use another --out, or --overwrite to start again")
        done.add(name)
    return done


#: run settings a sweep file written before they existed had implicitly
_SETTING_DEFAULTS = {"replicas": 1}


def _is_link(group: h5py.Group, name: str) -> bool:
    return isinstance(group.get(name, getlink=True), h5py.ExternalLink)


class CaseStore:
    """Records the finished cases of one sweep: a file each, the index kept up to date
    at a bounded cost per case (see the module's docstring)."""

    def __init__(self, path: Path, order: list):
        self.path, self.order = Path(path), list(order)
        self.indexed = len(_case_files(self.path))
        self.pending = 0

    def record(self, rec: dict) -> None:
        """Keep one finished case (its own file, atomically); rebuild the index when the
        cases it lacks outnumber those it lists."""
        write_case_file(self.path, rec)
        self.pending += 1
        if self.pending >= max(8, self.indexed):
            self.close()

    def close(self) -> None:
        """Bring the index up to date."""
        rebuild_index(self.path, self.order)
        self.indexed += self.pending
        self.pending = 0


def write_case_file(path: Path, rec: dict) -> None:
    """The case's own file in the sweep's case directory, written aside and renamed."""
    target = _case_file(path, rec["name"])
    target.parent.mkdir(parents=True, exist_ok=True)
    with hdf5_replacing(target) as g:
        _write_case(g, rec)
        for k, v in rec.get("settings", {}).items():   # cycles, a relative precision: "-"
            g.attrs[f"setting:{k}"] = v
            g.attrs[f"units:setting:{k}"] = "-"


def rebuild_index(path: Path, order: list | None = None) -> None:
    """Write the index anew from the case files: a link per case and the summary.

    Cases held inside an index of the older one-file layout are moved out to case
    files first.  The new index is written aside and renamed over the old one.
    """
    path = Path(path)
    with h5py.File(path, "r") as old:
        attrs = dict(old.attrs)
        inline = [n for n in old.get("cases", {}) if not _is_link(old["cases"], n)]
        if inline:
            case_dir(path).mkdir(exist_ok=True)
        for n in inline:                       # the older layout: move each case out
            target = _case_file(path, n)
            with hdf5_replacing(target) as g:
                for k, v in old["cases"][n].attrs.items():
                    g.attrs[k] = v
                for k in old["cases"][n]:
                    old.copy(old["cases"][n][k], g, name=k)
    if order is None:           # the grid order of the sweep that last wrote the index
        order = [n.decode() if isinstance(n, bytes) else str(n)
                 for n in attrs.get("case_order", [])]
    attrs["case_order"] = np.array(order, dtype=h5py.string_dtype())
    rows = _summary_rows(path, attrs)
    with hdf5_replacing(path) as f:
        for k, v in attrs.items():
            f.attrs[k] = v
        cases = f.create_group("cases")
        for n in sorted(rows):
            cases[n] = h5py.ExternalLink(f"{case_dir(path).name}/{n}.h5", "/")
        write_summary(f, order, rows)


def _summary_rows(path: Path, attrs: dict) -> dict:
    """name -> summary row of every readable case file (one that is not is moved aside)."""
    drive = attrs.get("drive", "base")
    drive = drive.decode() if isinstance(drive, bytes) else str(drive)
    rows = {}
    for n, p in _case_files(path).items():
        try:
            with h5py.File(p, "r") as g:
                rows[n] = _summary_row(g, drive)
        except (OSError, KeyError, RuntimeError) as exc:
            _quarantine(p, exc)
    return rows


#: a case's own numbers (attributes of its group, beside the Analysis's) and their units
CASE_ATTR_UNITS = {"wall_time": "s", "number": "-", "frequency": "Hz",
                   "acceleration": "m/s^2",           # requested
                   "frequency_requested": "Hz",       # 0: automatic
                   "lattice_violations": "-", "energy_closure": "-",
                   "precision_reached": "-", "cycles_run": "-"}


#: a unit an older granudamp wrote, and the unit that replaced it for the same quantity
#: and the same numbers: an energy per cycle was labelled 'J' until every one became
#: ENERGY_PER_CYCLE (CHANGELOG: "An energy per cycle had two units").  A number without
#: a unit (before every number of a case carried one) is given its unit too.
RELABELLED_UNITS = {"J": ENERGY_PER_CYCLE}


def _case_attr_unit(key: str) -> str | None:
    """The unit :func:`_write_case` gives a case's number `key` (an attribute of its
    root); None for a name it does not know."""
    if key.startswith("setting:") or key in ("threads", "checks", "replicas"):
        return "-"
    if key in COST_COLUMNS:
        return "s"
    return ANALYSIS_UNITS.get(key, CASE_ATTR_UNITS.get(key))


def _dataset_unit(name: str) -> str | None:
    """The unit :func:`_write_case` gives a case's dataset `name` (a path in its file);
    None for one it does not write."""
    parts = name.split("/")
    if parts[0] == "series" and len(parts) == 2:
        return SERIES_UNITS.get(parts[1])
    if parts[0] in ("xi_by_mechanism", "xi_by_mechanism_error") and len(parts) == 2:
        return "-"
    if parts[0] in ("E_d_by_mechanism", "E_d_by_mechanism_error",
                    "dissipation_per_cycle") and len(parts) == 2:
        return ENERGY_PER_CYCLE
    if parts == ["replicas", "seed"]:
        return "-"
    if parts[0] == "replicas" and len(parts) == 3 and parts[1] in ("values", "errors",
                                                                   "pooled"):
        return estimate_units(parts[2])
    return None


def _unit_text(v) -> str | None:
    return v.decode() if isinstance(v, bytes) else None if v is None else str(v)


def stale_units(g: h5py.Group) -> list:
    """The units of the case file `g` that are not what a case is written with now:
    (object, its units attribute, the unit it has or None, the unit now), the object '/'
    for the root's numbers (attributes ``units:<name>``), else a dataset's path."""
    stale = []
    for k, v in g.attrs.items():
        value = np.asarray(v)
        if k.startswith("units:") or not (np.issubdtype(value.dtype, np.number)
                                          or value.dtype == bool):
            continue
        unit = _unit_text(g.attrs.get(f"units:{k}"))
        now = _case_attr_unit(k)
        if now is None:                 # a number of an older version: '-' if it had none
            now = unit or "-"
        if unit != now:
            stale.append(("/", f"units:{k}", unit, now))

    def visit(name, obj):
        now = _dataset_unit(name) if isinstance(obj, h5py.Dataset) else None
        if now is not None and _unit_text(obj.attrs.get("units")) != now:
            stale.append((name, "units", _unit_text(obj.attrs.get("units")), now))
    g.visititems(visit)
    return stale


def update_units(path: Path) -> str:
    """Bring the units attributes of the finished cases of the sweep at `path` to those
    a case is written with now, so that the cases an older granudamp wrote and those
    written now say the same (``'J'`` of an energy per cycle becomes ``'J/cycle'``, a
    number without a unit is given its unit; :data:`RELABELLED_UNITS`).  Only the
    attributes change, never a number; each case file is rewritten aside and renamed.

    Returns
    -------
    str
        One line saying what was brought up to date ('' when nothing was).

    Raises
    ------
    ConfigError
        A case file gives a unit that is neither the one now nor one an older version
        wrote for the same quantity (nothing is changed then).
    """
    path = Path(path)
    inline = False
    if path.is_file():                  # (an index that could not be read is gone)
        with h5py.File(path, "r") as f:
            inline = any(not _is_link(f["cases"], n) for n in f.get("cases", {}))
    if inline:                          # the older one-file layout: its cases moved out
        rebuild_index(path)
    todo = {}
    for n, p in sorted(_case_files(path).items()):
        try:
            with h5py.File(p, "r") as g:
                stale = stale_units(g)
        except (OSError, KeyError, RuntimeError):
            continue                    # (finished_cases has moved such a file aside)
        for where, key, unit, now in stale:
            if unit is not None and RELABELLED_UNITS.get(unit) != now:
                what = key.removeprefix("units:") if where == "/" else where
                raise ConfigError(
                    f"{path}: case {n} gives {what} in {unit!r}, where its cases are now "
                    f"written in {now!r}, and no version of granudamp wrote {unit!r} for it "
                    "(allowed: " + ", ".join(repr(u) for u in sorted(
                        {now, *(o for o, u in RELABELLED_UNITS.items() if u == now)})) +
                    "); use another --out, or --overwrite to start again")
        if stale:
            todo[n] = (p, stale)
    relabelled = added = 0
    for n, (p, stale) in todo.items():
        with hdf5_replacing(p, update=True) as g:
            for where, key, unit, now in stale:
                (g if where == "/" else g[where]).attrs[key] = now
                relabelled += unit is not None
                added += unit is None
    if not todo:
        return ""
    energies = counted(relabelled, "energy per cycle", "energies per cycle")
    said = ([f"{energies} from 'J' to 'J/cycle'"] if relabelled else []) + (
        [f"{counted(added, 'number')} without a unit are given theirs"] if added else [])
    return (f"{path}: {counted(len(todo), 'finished case')} written by an older granudamp "
            f"had older units attributes, now those of the new cases ({', '.join(said)}); "
            "no number was changed")


def _write_case(g: h5py.Group, rec: dict) -> None:
    """One case's attributes, series and per-mechanism groups into `g`."""
    g.attrs["namelist"] = rec["namelist"]
    g.attrs["namelist_run"] = rec["namelist_run"]
    for k, unit in CASE_ATTR_UNITS.items():
        g.attrs[k] = rec[k]
        g.attrs[f"units:{k}"] = unit
    for k in COST_COLUMNS:
        if k in rec:
            g.attrs[k] = rec[k]
            g.attrs[f"units:{k}"] = "s"
    if "threads" in rec:
        g.attrs["threads"] = rec["threads"]
        g.attrs["checks"] = rec["checks"]
        g.attrs["units:threads"] = g.attrs["units:checks"] = "-"
    if rec.get("precision_note"):
        g.attrs["precision_note"] = rec["precision_note"]
    for k, v in rec["analysis"].items():
        g.attrs[k] = v
        g.attrs[f"units:{k}"] = ANALYSIS_UNITS.get(k, "-")
    s = g.create_group("series")
    for k, v in rec["series"].items():
        s.create_dataset(k, data=v, compression="gzip").attrs["units"] = SERIES_UNITS[k]
    for gname, (values, unit) in rec["groups"].items():
        sub = g.create_group(gname)
        for k, v in values.items():
            sub.create_dataset(k, data=float(v)).attrs["units"] = unit
    g.attrs["replicas"] = len(rec["replicas"]["seed"]) if "replicas" in rec else 1
    g.attrs["units:replicas"] = "-"
    if "replicas" in rec:
        _write_replicas(g, rec["replicas"])


def _write_replicas(g: h5py.Group, reps: dict) -> None:
    """A case's replicas: /replicas with seed [R] (of each replica's throw), values/<name> and
    errors/<name> [R] (each replica's estimate and its within-run error), pooled/<name>
    (attrs error, within_error, between_sd), all in the estimate's units."""
    r = g.create_group("replicas")
    r.attrs["note"] = reps["note"]
    r.create_dataset("seed", data=np.asarray(reps["seed"], dtype=np.int64)).attrs["units"] = "-"
    for sub in ("values", "errors", "pooled"):
        r.create_group(sub)
    for k, (value, error, within, between) in reps["pooled"].items():
        unit = estimate_units(k)
        r["values"].create_dataset(k, data=np.asarray(reps["values"][k], dtype=float))
        r["errors"].create_dataset(k, data=np.asarray(reps["errors"][k], dtype=float))
        d = r["pooled"].create_dataset(k, data=float(value))
        d.attrs.update({"error": float(error), "within_error": float(within),
                        "between_sd": float(between)})
        for ds in (r["values"][k], r["errors"][k], d):
            ds.attrs["units"] = unit


def _summary_row(g: h5py.Group, drive: str) -> dict:
    """One case's entries of the summary columns, from its group."""
    group, prefix = _BY_MECHANISM[drive]
    if "acceleration" in g.attrs:
        requested = g.attrs["acceleration"], g.attrs["frequency_requested"]
    else:                       # written before the case files kept them
        cfg = Config.from_namelist_text(g.attrs["namelist"])
        requested = cfg.excitation.acceleration, cfg.excitation.frequency
    row = {"total_mass": g.attrs["total_mass"], "number": g.attrs["number"],
           "acceleration": requested[0],
           "frequency": g.attrs["frequency"], "wall_time": g.attrs["wall_time"],
           "frequency_requested": requested[1],
           "energy_closure": g.attrs["energy_closure"],
           "precision_reached": g.attrs["precision_reached"],
           "cycles_run": g.attrs["cycles_run"]}
    for k in COST_COLUMNS:
        row[k] = g.attrs.get(k, np.nan)
    for k in ("steady", "cycles_used", "transient_cycles", "correlation_cycles", "drift",
              "drift_error", "fluctuation", *_CASE_KEYS[drive]):
        row[k] = g.attrs[k]
    row["replicas"] = g.attrs.get("replicas", 1)     # a single run: within = the error
    for k in HEADLINE_ESTIMATES[drive]:
        row[f"{k}_within_error"] = g.attrs.get(f"{k}_within_error", g.attrs[f"{k}_error"])
        row[f"{k}_between_sd"] = g.attrs.get(f"{k}_between_sd", np.nan)
    for k in g[group]:
        row[f"{prefix}_{k}"] = g[group][k][()]
        row[f"{prefix}_{k}_error"] = g[f"{group}_error"][k][()]
    return row


def write_summary(f: h5py.File, order: list, rows: dict) -> None:
    """The /summary columns of the cases in `rows` (name -> its summary row, read from
    its case file on its own: through the index's links it would be opened for
    writing, as the index is), grid order first."""
    drive = _drive(f)
    columns = summary_columns(drive)
    names = [n for n in order if n in rows] + sorted(n for n in rows if n not in order)
    cols = {k: [] for k in columns}
    for n in names:
        row = rows[n]
        for k in cols:
            cols[k].append(row[k])
    if "summary" in f:
        del f["summary"]
    s = f.create_group("summary")
    s.attrs["order"] = "grid order: accelerations, then frequencies, then masses"
    s.attrs["drive"] = drive
    s.create_dataset("name", data=np.array(names, dtype=h5py.string_dtype())).attrs["units"] = "-"
    for k, unit in columns.items():
        dtype = bool if k in ("steady", "precision_reached") else float
        s.create_dataset(k, data=np.asarray(cols[k], dtype=dtype)).attrs["units"] = unit


def _drive(f: h5py.File) -> str:
    """The sweep's drive (files written before drives existed are base-driven)."""
    v = f.attrs.get("drive", "base")
    return v.decode() if isinstance(v, bytes) else str(v)


def load_sweep(path: str | Path) -> SweepResult:
    """Read the summary of a sweep file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such sweep file")
    broken = _index_readable(path)
    if broken is not None:
        from .safefile import io_reason

        raise ValueError(f"{path}: the sweep index cannot be read ({io_reason(broken)}); "
                         f"running the same sweep again rebuilds it from its "
                         f"{counted(len(_case_files(path)), 'case file')}")
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{path} is not a granudamp sweep file")
        stale = set(_case_files(path)) - set(f.get("cases", {}))
    if stale:                   # cases recorded after the index was last built
        try:
            with FileLock(path):
                rebuild_index(path)
        except OutputBusy:      # a sweep is writing it: read its case files, write nothing
            return _read_cases(path)
        except OSError as exc:
            warnings.warn(f"{path}: the index lacks {counted(len(stale), 'finished case')} and cannot "
                          f"be rebuilt here ({exc}); reading it as it is", RuntimeWarning,
                          stacklevel=2)
    with h5py.File(path, "r") as f:
        drive = _drive(f)
        if "summary" not in f:
            return SweepResult(path=path, drive=drive,
                               summary={k: np.array([]) for k in summary_columns(drive)})
        s = f["summary"]
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in s["name"][()]]
        summary = {k: s[k][()] for k in s if k != "name"}
    return SweepResult(path=path, summary=summary, names=names, drive=drive)


def _read_cases(path: Path) -> SweepResult:
    """The summary of a sweep that is being written, from its case files (read only)."""
    with h5py.File(path, "r") as f:
        attrs = dict(f.attrs)
        drive = _drive(f)
    order = [n.decode() if isinstance(n, bytes) else str(n)
             for n in attrs.get("case_order", [])]
    rows = {}
    for n, p in _case_files(path).items():
        try:
            with h5py.File(p, "r") as g:
                rows[n] = _summary_row(g, drive)
        except (OSError, KeyError, RuntimeError):
            continue            # the sweep itself deals with it
    names = [n for n in order if n in rows] + sorted(n for n in rows if n not in order)
    summary = {k: np.asarray([rows[n][k] for n in names],
                             dtype=bool if k in ("steady", "precision_reached") else float)
               for k in summary_columns(drive)}
    return SweepResult(path=path, summary=summary, names=names, drive=drive)
