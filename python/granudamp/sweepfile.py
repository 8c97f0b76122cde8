"""The sweep file: one HDF5 file for a grid of cases, complete at every moment.

File layout (SI units, a ``units`` attribute on every dataset)::

    /                      attrs: format = "granudamp-sweep", base namelist, analysis_cycles
                           (0: automatic), precision, max_cycles
    /cases/<name>          attrs: namelist (the case's full text, as run), every Analysis
                           scalar and its error (units in attrs "units:<name>"), wall_time
                           [s], energy_closure (max |E - E0 - (W_in - D)| / W_in [-]),
                           precision_reached
        series/<name>      t x_b x_m xdd_m F_gx over the analysed cycles
        xi_by_mechanism/   one scalar dataset per mechanism [-]
        xi_by_mechanism_error/  its standard errors [-]
        dissipation_per_cycle/  [J] per mechanism
    /summary/<column>      1-D, one entry per finished case in grid order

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

__all__ = ["load_sweep", "SweepResult", "SUMMARY_COLUMNS", "FORMAT"]

FORMAT = "granudamp-sweep"
SERIES_UNITS = {"t": "s", "x_b": "m", "x_m": "m", "xdd_m": "m/s^2", "F_gx": "N", "F_gy": "N"}
#: summary columns and their units
SUMMARY_COLUMNS = {
    "total_mass": "kg", "number": "-", "acceleration": "m/s^2", "frequency": "Hz",
    "frequency_requested": "Hz",
    "m_eq": "kg", "m_eq_error": "kg", "m_rel": "kg", "m_rel_error": "kg", "xi": "-",
    "xi_error": "-", "C_eq": "N s/m", "C_eq_error": "N s/m", "X": "m", "X_error": "m",
    "steady": "-", "precision_reached": "-", "cycles_used": "-", "cycles_run": "-",
    "transient_cycles": "-", "correlation_cycles": "-",
    "drift": "-", "drift_error": "-", "fluctuation": "-", "W_f": "J", "A_m": "m/s^2",
    "xi_energy": "-", "xi_energy_error": "-", "rotational_share": "-", "energy_closure": "-",
    "wall_time": "s",
    **{f"xi_{k}": "-" for k in ("primary_damper", *MECHANISMS)},
    **{f"xi_{k}_error": "-" for k in ("primary_damper", *MECHANISMS)},
}
ANALYSIS_UNITS = {"m_eq": "kg", "m_rel": "kg", "xi": "-", "C_eq": "N s/m", "W_f": "J",
                  "X": "m", "A_m": "m/s^2", "omega": "rad/s", "total_mass": "kg",
                  "cycles_used": "-", "drift": "-", "xi_energy": "-", "rotational_share": "-",
                  "theta": "rad", "mass": "kg", "stiffness": "N/m", "drift_error": "-",
                  "fluctuation": "-", "m_eq_error": "kg", "m_rel_error": "kg", "xi_error": "-",
                  "C_eq_error": "N s/m", "W_f_error": "J", "X_error": "m",
                  "xi_energy_error": "-", "transient_cycles": "-", "correlation_cycles": "cycles"}



@dataclass
class SweepResult:
    """What a sweep file holds: the summary columns (in case order) and the file path."""

    path: Path
    summary: dict
    names: list = field(default_factory=list)
    computed: list = field(default_factory=list)   #: cases computed by this call
    skipped: list = field(default_factory=list)    #: cases found finished in the file
    failed: dict = field(default_factory=dict)     #: case name -> error message (not in the file)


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
    for gname, values, unit in (("xi_by_mechanism", rec["xi_by_mechanism"], "-"),
                                ("xi_by_mechanism_error", rec["xi_by_mechanism_error"], "-"),
                                ("dissipation_per_cycle", rec["dissipation_per_cycle"], "J")):
        sub = g.create_group(gname)
        for k, v in values.items():
            sub.create_dataset(k, data=float(v)).attrs["units"] = unit
    write_summary(f, order)


def write_summary(f: h5py.File, order: list) -> None:
    cases = f["cases"]
    names = [n for n in order if n in cases] + sorted(n for n in cases if n not in order)
    cols = {k: [] for k in SUMMARY_COLUMNS}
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
        for k in ("m_eq", "m_eq_error", "m_rel", "m_rel_error", "xi", "xi_error", "C_eq",
                  "C_eq_error", "X", "X_error", "steady", "cycles_used", "transient_cycles",
                  "correlation_cycles", "drift", "drift_error", "fluctuation", "W_f", "A_m",
                  "xi_energy", "xi_energy_error", "rotational_share"):
            row[k] = g.attrs[k]
        for k in g["xi_by_mechanism"]:
            row[f"xi_{k}"] = g["xi_by_mechanism"][k][()]
            row[f"xi_{k}_error"] = g["xi_by_mechanism_error"][k][()]
        for k in cols:
            cols[k].append(row[k])
    if "summary" in f:
        del f["summary"]
    s = f.create_group("summary")
    s.attrs["order"] = "grid order: accelerations, then frequencies, then masses"
    s.create_dataset("name", data=np.array(names, dtype=h5py.string_dtype())).attrs["units"] = "-"
    for k, unit in SUMMARY_COLUMNS.items():
        dtype = bool if k in ("steady", "precision_reached") else float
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
