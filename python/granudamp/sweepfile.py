"""The sweep file: one HDF5 file for a grid of cases, complete at every moment.

File layout (SI units, a ``units`` attribute on every dataset)::

    /                      attrs: format = "granudamp-sweep", base namelist, analysis_cycles
                           (0: automatic), precision, max_cycles, drive ('base' | 'container')
    /cases/<name>          attrs: namelist (the case's full text, as run), every Analysis
                           scalar and its error (units in attrs "units:<name>"), wall_time
                           [s], energy_closure (max |E - E0 - (W_in - D)| / W_in [-]),
                           precision_reached
        series/<name>      t x_b x_m xdd_m F_gx F_gy over the analysed cycles
        xi_by_mechanism/   base drive: one scalar dataset per mechanism [-]
        xi_by_mechanism_error/  its standard errors [-]
        E_d_by_mechanism/  container drive: dissipation per cycle by mechanism [J]
        E_d_by_mechanism_error/  its standard errors [J]
        dissipation_per_cycle/  [J] per mechanism
    /summary/<column>      1-D, one entry per finished case in grid order; the columns
                           of the drive (SUMMARY_COLUMNS or DRIVE_SUMMARY_COLUMNS)

Every finished case is written by copying the file, adding the case and
renaming the copy over the original: a sweep killed at any moment (``kill -9``
too) leaves a readable file with every finished case, and running the same
sweep again computes only the cases that are missing.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from .analysis import MECHANISMS
from .config import Config, ConfigError

__all__ = ["load_sweep", "SweepResult", "SUMMARY_COLUMNS", "DRIVE_SUMMARY_COLUMNS", "FORMAT",
           "summary_columns"]

FORMAT = "granudamp-sweep"
SERIES_UNITS = {"t": "s", "x_b": "m", "x_m": "m", "xdd_m": "m/s^2", "F_gx": "N", "F_gy": "N"}
#: summary columns every sweep has, and their units
_COMMON_COLUMNS = {
    "total_mass": "kg", "number": "-", "acceleration": "m/s^2", "frequency": "Hz",
    "frequency_requested": "Hz", "steady": "-", "precision_reached": "-", "cycles_used": "-",
    "cycles_run": "-", "transient_cycles": "-", "correlation_cycles": "-",
    "drift": "-", "drift_error": "-", "fluctuation": "-", "energy_closure": "-",
    "wall_time": "s",
}
#: summary columns of a base-driven sweep (the paper's analysis) and their units
SUMMARY_COLUMNS = {
    **_COMMON_COLUMNS,
    "m_eq": "kg", "m_eq_error": "kg", "m_rel": "kg", "m_rel_error": "kg", "xi": "-",
    "xi_error": "-", "C_eq": "N s/m", "C_eq_error": "N s/m", "X": "m", "X_error": "m",
    "W_f": "J", "A_m": "m/s^2", "xi_energy": "-", "xi_energy_error": "-",
    "rotational_share": "-",
    **{f"xi_{k}": "-" for k in ("primary_damper", *MECHANISMS)},
    **{f"xi_{k}_error": "-" for k in ("primary_damper", *MECHANISMS)},
}
#: summary columns of a sweep with drive = 'container' (the damper on its own)
DRIVE_SUMMARY_COLUMNS = {
    **_COMMON_COLUMNS,
    "m_eff": "kg", "m_eff_error": "kg", "m_eff_ratio": "-", "m_eff_ratio_error": "-",
    "c_eff": "N s/m", "c_eff_error": "N s/m", "E_d": "J", "E_d_error": "J",
    "E_d_force": "J", "E_d_force_error": "J", "E_d_normalized": "-",
    "E_d_normalized_error": "-", "X_c": "m", "A_c": "m/s^2",
    **{f"E_d_{k}": "J" for k in MECHANISMS},
    **{f"E_d_{k}_error": "J" for k in MECHANISMS},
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


def summary_columns(drive: str) -> dict:
    """The summary columns (name: unit) of a sweep whose cases have excitation.drive `drive`."""
    return DRIVE_SUMMARY_COLUMNS if drive == "container" else SUMMARY_COLUMNS


ANALYSIS_UNITS = {"m_eq": "kg", "m_rel": "kg", "xi": "-", "C_eq": "N s/m", "W_f": "J",
                  "X": "m", "A_m": "m/s^2", "omega": "rad/s", "total_mass": "kg",
                  "cycles_used": "-", "drift": "-", "xi_energy": "-", "rotational_share": "-",
                  "theta": "rad", "mass": "kg", "stiffness": "N/m", "drift_error": "-",
                  "fluctuation": "-", "m_eq_error": "kg", "m_rel_error": "kg", "xi_error": "-",
                  "C_eq_error": "N s/m", "W_f_error": "J", "X_error": "m",
                  "xi_energy_error": "-", "transient_cycles": "-", "correlation_cycles": "cycles",
                  "m_eff": "kg", "m_eff_error": "kg", "m_eff_ratio": "-",
                  "m_eff_ratio_error": "-", "c_eff": "N s/m", "c_eff_error": "N s/m",
                  "E_d": "J", "E_d_error": "J", "E_d_force": "J", "E_d_force_error": "J",
                  "E_d_normalized": "-", "E_d_normalized_error": "-", "X_c": "m",
                  "A_c": "m/s^2", "input_per_cycle": "J"}



@dataclass
class SweepResult:
    """What a sweep file holds: the summary columns (in case order) and the file path."""

    path: Path
    summary: dict
    names: list = field(default_factory=list)
    computed: list = field(default_factory=list)   #: cases computed by this call
    skipped: list = field(default_factory=list)    #: cases found finished in the file
    failed: dict = field(default_factory=dict)     #: case name -> error message (not in the file)
    drive: str = "base"                            #: excitation.drive of the cases


def atomic_update(path: Path, write) -> None:
    """Copy, modify, fsync, rename: the file at `path` is complete at every moment."""
    tmp = path.with_name(path.name + ".part")
    if path.exists():
        shutil.copyfile(path, tmp)
    with h5py.File(tmp, "a") as f:
        write(f)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def init_file(f: h5py.File, base: Config, attrs: dict) -> None:
    f.attrs["format"] = FORMAT
    f.attrs["base_namelist"] = base.to_namelist_text()
    f.attrs["drive"] = base.excitation.drive
    for k, v in attrs.items():
        f.attrs[k] = v
    f.require_group("cases")


def finished_cases(path: Path, texts: dict, attrs: dict) -> set:
    """The cases of `texts` already in the file (same namelist, same run settings)."""
    if not path.exists():
        return set()
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise ConfigError(f"{path} exists and is not a granudamp sweep file; "
                                  "choose another --out")
            found = {n: f["cases"][n].attrs["namelist"] for n in f.get("cases", {})}
            if found:
                for k, v in attrs.items():
                    old = f.attrs.get(k, None)
                    same = old is not None and (old == v or (np.isnan(old) and np.isnan(v)))
                    if not same:
                        raise ConfigError(f"{path} holds cases computed with {k} = {old}, not "
                                          f"{v}; use another --out, or --overwrite to start again")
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


def write_case(f: h5py.File, rec: dict, order: list) -> None:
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
    g.attrs["namelist_run"] = rec["namelist_run"]
    g.attrs["precision_reached"] = rec["precision_reached"]
    g.attrs["cycles_run"] = rec["cycles_run"]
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
    write_summary(f, order)


def write_summary(f: h5py.File, order: list) -> None:
    cases = f["cases"]
    drive = _drive(f)
    columns = summary_columns(drive)
    group, prefix = _BY_MECHANISM[drive]
    names = [n for n in order if n in cases] + sorted(n for n in cases if n not in order)
    cols = {k: [] for k in columns}
    for n in names:
        g = cases[n]
        cfg = Config.from_namelist_text(g.attrs["namelist"])
        row = {"total_mass": g.attrs["total_mass"], "number": g.attrs["number"],
               "acceleration": cfg.excitation.acceleration,
               "frequency": g.attrs["frequency"], "wall_time": g.attrs["wall_time"],
               "frequency_requested": cfg.excitation.frequency,
               "energy_closure": g.attrs["energy_closure"],
               "precision_reached": g.attrs["precision_reached"],
               "cycles_run": g.attrs["cycles_run"]}
        for k in ("steady", "cycles_used", "transient_cycles", "correlation_cycles", "drift",
                  "drift_error", "fluctuation", *_CASE_KEYS[drive]):
            row[k] = g.attrs[k]
        for k in g[group]:
            row[f"{prefix}_{k}"] = g[group][k][()]
            row[f"{prefix}_{k}_error"] = g[f"{group}_error"][k][()]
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
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{path} is not a granudamp sweep file")
        drive = _drive(f)
        if "summary" not in f:
            return SweepResult(path=path, drive=drive,
                               summary={k: np.array([]) for k in summary_columns(drive)})
        s = f["summary"]
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in s["name"][()]]
        summary = {k: s[k][()] for k in s if k != "name"}
    return SweepResult(path=path, summary=summary, names=names, drive=drive)
