"""The frequency-response file: stepped-sine chains, complete at every moment.

File layout (HDF5, SI units, a ``units`` attribute on every dataset)::

    /                      attrs: format = "granudamp-frf", base_namelist, precision,
                           max_cycles, cycles
    /chains/<chain>        one mass and one direction: attrs total_mass, direction
        steps/<k>          attrs: frequency and every Analysis scalar with its error
                           (units in attrs "units:<name>"), namelist, wall_time
                           (of the call that finished the step),
                           steady and reason (why not steady; "" when it is),
                           cycles_run (whole cycles after the ramp),
                           cycles_computed (the cycles the kernel computed for the step
                           in the call that finished it, the ramp's included) and
                           cycles_kept (those it continued from the scratch file of an
                           interrupted call, :func:`steps_folder`)
            state/y, state/pairs   the bed after the step (the next step starts there)
    /summary/<column>      one entry per finished step (SUMMARY_UNITS), direction, reason

Each finished step is written by copying the file and renaming the copy over
it (:func:`granudamp.sweepfile.atomic_update`), so a killed run keeps every
finished step and resumes each chain from its last one.  A running step streams its
run to a scratch result file in the folder :func:`steps_folder` (``<name>.steps``
beside the file, ``frf5.h5.steps``), so an interrupted or killed step keeps its cycles and the next call
continues it; the file goes when the step is written here.  ``granudamp predict``
writes the same summary layout (format "granudamp-prediction").
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from .config import Config, ConfigError
from .units import ENERGY_PER_CYCLE

__all__ = ["FORMAT", "SUMMARY_UNITS", "FrfResult", "load_frf", "closed_form_amplitude",
           "steps_folder"]

FORMAT = "granudamp-frf"
#: summary columns and their units
SUMMARY_UNITS = {"frequency": "Hz", "total_mass": "kg", "X": "m", "X_error": "m",
                 "X_transient": "m", "m_eff": "kg", "m_eff_error": "kg", "c_eff": "N s/m",
                 "c_eff_error": "N s/m",
                 "A_m": "m/s^2", "m_eq": "kg", "m_eq_error": "kg", "xi": "-",
                 "xi_error": "-", "steady": "-", "precision_reached": "-",
                 "cycles_used": "-", "cycles_run": "-", "wall_time": "s"}
KEPT_SCALARS = ("X", "X_error", "A_m", "m_eq", "m_eq_error", "m_rel", "xi", "xi_error", "C_eq",
         "C_eq_error", "W_f", "cycles_used", "transient_cycles", "correlation_cycles")
_UNITS = {"X": "m", "X_error": "m", "X_transient": "m", "A_m": "m/s^2", "m_eq": "kg",
          "m_eq_error": "kg", "m_eff": "kg", "m_eff_error": "kg", "c_eff": "N s/m",
          "c_eff_error": "N s/m",
          "m_rel": "kg", "xi": "-", "xi_error": "-", "C_eq": "N s/m", "C_eq_error": "N s/m",
          "W_f": ENERGY_PER_CYCLE, "cycles_used": "-", "transient_cycles": "-",
          "correlation_cycles": "cycles"}


@dataclass
class FrfResult:
    """A frequency-response file's summary (one entry per finished step, chain order).

    Attributes
    ----------
    path : Path
        The frequency-response (or prediction) file.
    summary : dict of numpy.ndarray
        The summary columns (``frequency`` [Hz], ``X`` [m], ``xi`` [-], ...), one entry
        per finished step.
    direction : list of str
        'up' or 'down' of each entry.
    base : Config or None
        The case the chains started from.
    computed : int
        Steps computed by this call [-].
    unresolved : list of float
        Prediction only: frequencies without a root [Hz].
    reasons : list of str
        Why each entry is not steady ("" when it is).
    interpolation_unknown : list of str
        Prediction only: the axes along which the map has too few points to estimate
        the error of its interpolation.
    """

    path: Path
    summary: dict
    direction: list = field(default_factory=list)   #: 'up' or 'down' of each entry
    base: Config | None = None                      #: the case the chains started from
    computed: int = 0                               #: steps computed by this call
    unresolved: list = field(default_factory=list)  #: prediction: frequencies without a root [Hz]
    reasons: list = field(default_factory=list)     #: why each entry is not steady ("": it is)
    #: prediction only: the axes along which the map is too sparse to estimate its
    #: interpolation error
    interpolation_unknown: list = field(default_factory=list)


def closed_form_amplitude(M, K, C, a, frequencies, added_mass=0.0) -> np.ndarray:
    """X [m] of x = x_m - x_b for a base acceleration a sin(w t) [m/s^2] of the linear
    system (M + added_mass) x'' + C x' + K x = -(M + added_mass) a sin(w t)."""
    w = 2 * np.pi * np.asarray(frequencies, dtype=float)
    Mt = M + added_mass
    return Mt * a / np.abs(K - Mt * w**2 + 1j * C * w)


def steps_folder(path: str | Path) -> Path:
    """The folder of the running steps' scratch files of the frequency-response file
    `path`: its whole name and ``.steps``, beside it (``frf5.h5``: ``frf5.h5.steps``; so
    ``x.h5``, ``x.hdf5`` and ``x``, three outputs, have three folders).

    A step streams its run to ``<chain>.step<k>.<key>.h5`` there while it runs (a
    result file, readable and resumable after a kill); the next call of the same
    frequency response continues it, and a step written to `path` removes its file.
    The call removes the folder when it ends (no step runs then), if it is empty."""
    path = Path(path)
    return path.with_name(f"{path.name}.steps")


def remove_scratch(folder: Path, pattern: str = "*", keep: Path | None = None) -> None:
    """Remove the scratch files in `folder` whose names match `pattern` (a step's file,
    its parts and its lock; a glob pattern, escaped by the caller), but for those of the
    file `keep`.  The folder stays (other chains' steps, queued or running, write there):
    :func:`remove_empty_folder` removes it once no step runs.

    A step's file that a live process still writes (the file or one of its parts: its
    lock is held, by the worker of an earlier call that has not ended yet) is not removed
    under its writer: it stays, with its parts and locks, and a one-line warning names
    it."""
    import warnings

    from .safefile import LOCK_SUFFIX, live_writer

    folder = Path(folder)
    if not folder.is_dir():
        return
    files = [p for p in folder.glob(pattern) if p.is_file() and ".step" in p.name
             and not (keep is not None and p.name.startswith(keep.name))]
    written = {}                # step file -> who still writes it (or one of its parts)
    for p in files:
        step = _step_file(p)
        if step in written:
            continue
        # the step's own lock too: a writer holds it while it makes the file under a part
        # name, before the file has its name
        for target in {folder / step, p}:
            writer = "" if target.name.endswith(LOCK_SUFFIX) else live_writer(target)
            if writer:
                written[step] = writer
                break
    for step, writer in written.items():
        warnings.warn(f"{folder / step} is still being written by {writer} (a step of an "
                      "earlier frf call, not ended): kept; the next call removes it once that "
                      "process has ended", stacklevel=2)
    for p in files:
        if _step_file(p) not in written:
            p.unlink(missing_ok=True)


def _step_file(p: Path) -> str:
    """The name of the step's file whose scratch file (itself, a part or a lock) `p` is:
    ``<chain>.step<k>.<key>.h5``."""
    m = re.match(r".*?\.step\d+\.[0-9a-f]+\.h5", p.name)
    return m.group(0) if m else p.name


def remove_empty_folder(folder: Path) -> None:
    """Remove the scratch folder if it is empty (call it only when no step runs: a step
    makes the folder when it starts, and a step queued meanwhile would find it gone)."""
    try:
        Path(folder).rmdir()
    except OSError:         # not there, or not empty (a step's file, or something not ours)
        pass


def init_file(f: h5py.File, base: Config, settings: dict) -> None:
    f.attrs["format"] = FORMAT
    f.attrs["base_namelist"] = base.to_namelist_text()
    for k, v in settings.items():
        f.attrs[k] = v
    f.require_group("chains")


def finished_steps(path: Path, base: Config, settings: dict, chains=None) -> dict:
    """{chain: [finished step indices]} of an existing file made with the same settings;
    with `chains` (as :func:`granudamp.frf._chains` gives them), each chain held must
    have been stepped through the first frequencies its chain asks for."""
    if not path.exists():
        return {}
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise ConfigError(f"{path} exists and is not a granudamp frequency-response "
                                  "file; choose another --out")
            old = f.attrs["base_namelist"]
            old = old.decode() if isinstance(old, bytes) else str(old)
            same = old == base.to_namelist_text() and all(
                (f.attrs[k] == v) or (np.isnan(f.attrs[k]) and np.isnan(v))
                for k, v in settings.items())
            if not same:
                raise ConfigError(f"{path} holds a frequency response of another case or with "
                                  "other settings; use another --out, or --overwrite")
            done, held = {}, {}      # each chain's finished steps, and their frequencies
            for name, g in f["chains"].items():
                done[name] = sorted(int(k) for k in g["steps"])
                held[name] = [float(g["steps"][str(k)].attrs["frequency"]) for k in done[name]]
    except OSError as exc:
        raise ConfigError(f"{path} exists but cannot be read ({exc}); move it away or use "
                          "--overwrite") from None
    if chains is not None:
        _check_chains_continue(path, held, chains)
    return done


def _check_chains_continue(path: Path, held: dict, chains) -> None:
    """A chain in the file is resumed only along the frequencies it was stepped through:
    its finished steps must be the first frequencies asked for (more may follow), else
    the steps kept would stand for frequencies that were not asked for."""
    for name, _, _, fs in chains:
        old = held.get(name, [])
        n = min(len(old), len(fs))
        if not np.allclose(old[:n], fs[:n], rtol=1e-12, atol=0.0):
            def hz(v):
                return ", ".join(f"{x:g}" for x in v) + " Hz"
            raise ConfigError(
                f"{path} holds chain {name} stepped through {hz(old)}; the frequencies "
                f"asked for, {hz(fs)} in this order, do not continue it (a resumed chain "
                "starts with the frequencies it has): ask for those (more may follow), "
                "use another --out, or --overwrite")


def last_state(path: Path, chain: str):
    with h5py.File(path, "r") as f:
        steps = f["chains"][chain]["steps"]
        g = steps[str(max(int(k) for k in steps))]["state"]
        return g["y"][()], np.asarray(g["pairs"][()], dtype=np.int32)


def last_analysis(path: Path, chain: str) -> dict:
    """xi [-], X [m], X_error [m] and m_eq [kg] of the chain's last finished step."""
    with h5py.File(path, "r") as f:
        steps = f["chains"][chain]["steps"]
        s = steps[str(max(int(k) for k in steps))]
        return {k: float(s.attrs[k]) for k in ("xi", "X", "X_error", "m_eq")}


def write_step(f: h5py.File, chain: str, mass: float, way: str, k: int, rec: dict,
                todo: dict) -> None:
    g = f["chains"].require_group(chain)
    g.attrs["total_mass"] = mass
    g.attrs["direction"] = way
    steps = g.require_group("steps")
    if str(k) in steps:
        del steps[str(k)]
    s = steps.create_group(str(k))
    for key, v in rec["analysis"].items():
        s.attrs[key] = v
        s.attrs[f"units:{key}"] = _UNITS.get(key, "Hz" if key == "frequency" else "-")
    s.attrs["namelist"] = rec["namelist"]
    s.attrs["precision_reached"] = rec["precision_reached"]
    s.attrs["cycles_run"] = rec["cycles_run"]
    s.attrs["cycles_computed"] = rec.get("cycles_computed", np.nan)
    s.attrs["cycles_kept"] = rec.get("cycles_kept", 0.0)
    s.attrs["wall_time"] = rec["wall_time"]
    s.attrs["reason"] = rec.get("reason", "")
    st = s.create_group("state")
    st.create_dataset("y", data=rec["state"][0]).attrs["units"] = "SI (the kernel's state)"
    st.create_dataset("pairs", data=rec["state"][1]).attrs["units"] = "- (1-based)"
    write_summary(f, list(todo))


def write_summary(f: h5py.File, order: list) -> None:
    cols = {k: [] for k in SUMMARY_UNITS}
    ways, reasons = [], []
    chains = f["chains"]
    for name in [n for n in order if n in chains] + sorted(n for n in chains if n not in order):
        g = chains[name]
        for k in sorted(g["steps"], key=int):
            s = g["steps"][k]
            row = {key: s.attrs[key] for key in ("frequency", "X", "X_error", "A_m", "m_eq",
                                                 "m_eq_error", "xi", "xi_error", "steady",
                                                 "cycles_used")}
            row |= {"total_mass": g.attrs["total_mass"], "cycles_run": s.attrs["cycles_run"],
                    **{k: s.attrs.get(k, np.nan) for k in ("X_transient", "m_eff",
                                                           "m_eff_error", "c_eff",
                                                           "c_eff_error")},
                    "precision_reached": s.attrs["precision_reached"],
                    "wall_time": s.attrs["wall_time"]}
            for key in cols:
                cols[key].append(row[key])
            ways.append(g.attrs["direction"])
            reasons.append(str(s.attrs.get("reason", "")))
    if "summary" in f:
        del f["summary"]
    out = f.create_group("summary")
    for key, unit in SUMMARY_UNITS.items():
        dtype = bool if key in ("steady", "precision_reached") else float
        out.create_dataset(key, data=np.asarray(cols[key], dtype=dtype)).attrs["units"] = unit
    out.create_dataset("direction", data=np.array(ways, dtype=h5py.string_dtype())
                       ).attrs["units"] = "- ('up' or 'down')"
    out.create_dataset("reason", data=np.array(reasons, dtype=h5py.string_dtype())
                       ).attrs["units"] = "- (why the step is not steady; empty: it is)"


def load_frf(path: str | Path) -> FrfResult:
    """Read the summary of a frequency-response file (of `granudamp frf` or `predict`)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such frequency-response file")
    with h5py.File(path, "r") as f:
        fmt = f.attrs.get("format")
        if fmt not in (FORMAT, "granudamp-prediction"):
            raise ValueError(f"{path} is not a granudamp frequency-response file")
        text = f.attrs["base_namelist"]
        base = Config.from_namelist_text(text.decode() if isinstance(text, bytes) else str(text))
        if "summary" not in f:
            return FrfResult(path=path, summary={k: np.array([]) for k in SUMMARY_UNITS},
                             base=base)
        s = f["summary"]
        summary = {k: s[k][()] for k in s if k not in ("direction", "reason")}
        ways = [w.decode() if isinstance(w, bytes) else str(w) for w in s["direction"][()]]
        reasons = ([w.decode() if isinstance(w, bytes) else str(w) for w in s["reason"][()]]
                   if "reason" in s else [""] * len(ways))
        unresolved = [float(v) for v in np.atleast_1d(f.attrs.get("unresolved_frequencies", []))]
        unknown = f.attrs.get("interpolation_unknown", "")
        unknown = [w for w in (unknown.decode() if isinstance(unknown, bytes)
                               else str(unknown)).split("; ") if w]
    return FrfResult(path=path, summary=summary, direction=ways, base=base,
                     unresolved=unresolved, reasons=reasons, interpolation_unknown=unknown)
