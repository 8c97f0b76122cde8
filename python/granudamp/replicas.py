"""Replicas: independent starts of one case, run side by side, their estimates pooled.

A granular bed keeps one arrangement for longer than a run, so a run's mean
belongs to its arrangement and its error (from within the run) misses the
scatter between arrangements.  Replica ``r`` (0, 1, ..., R - 1) starts from
the case's settled bed thrown up again: every granule gets a random velocity,
of the speed that lifts it ``KICK_HEIGHT`` of its radii, upward at a random angle
(spheres: in a random direction of the upper half-sphere), and a random spin (spheres:
about each axis), from ``numpy.random.default_rng(granules.seed + r)``
(R starts that are exchangeable draws), and the bed settles again
(for up to ``RESETTLE_TIME``, or the case's ``run.settle_time`` if longer)
before the excitation starts.  The top rows land in another arrangement and
the rows below shift: the arrangement is new, not a perturbed trajectory of
the same one.  The ramp and the transient cut (MSER) follow as in every run.

Each estimate is pooled over the replicas with
:func:`granudamp.statistics.pool_replicas` (random effects: the error covers the
scatter within each run and between them); the ratios of the paper's analysis
(m_eq, xi, C_eq, W_f, X) are taken from the weighted mean of the replicas'
cycle means (:func:`granudamp.statistics.pool_estimates`).
:func:`granudamp.simulate.run_replicas` runs them.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .progress import counted
from . import kernel
from .closure import CLOSURE_LIMIT
from .config import Config
from .errors import ConfigError
from .result import State
from .settling import settle
from .statistics import Pooled, pool_estimates, pool_replicas
from .units import estimate_units

__all__ = ["ReplicaSet", "ReplicaWarning", "replica_state", "settled_bed", "replica_seed",
           "pool_analyses", "load_replica_set", "replica_path", "check_replicas",
           "relative_pooled_error", "KICK_HEIGHT", "RESETTLE_TIME"]

#: height a replica's throw lifts each granule, in granule radii [-]
KICK_HEIGHT = 4.0
#: least time a thrown bed may take to settle again [s]
RESETTLE_TIME = 0.5
#: the paper's estimates that are functions of cycle means (pooled from pooled means)
_RATIO_KEYS = ("m_eq", "xi", "C_eq", "W_f", "X")
#: the pooled estimate each drive's precision rule tests
PRECISION_KEY = {"base": "xi", "container": "E_d_force"}


class ReplicaWarning(RuntimeWarning):
    """A replica set's note (:attr:`ReplicaSet.notes`): its pooled errors may be unreliable
    (too few replicas) or its replicas are not steady.  The set's printed table ends with
    the same lines, so the command line, which prints the table, does not show these
    warnings again; a filter on this category silences them in the Python API."""


def check_replicas(replicas) -> int:
    """`replicas` as an int >= 1, or one clear error."""
    if isinstance(replicas, bool) or not isinstance(replicas, (int, np.integer)) or replicas < 1:
        raise ConfigError(f"replicas = {replicas!r} is not allowed: it must be a whole "
                          "number >= 1 (independent starts of the case)")
    return int(replicas)


def replica_seed(cfg: Config, replica: int) -> int:
    """The seed of replica `replica`'s throw: granules.seed + replica."""
    return int(cfg.granules.seed) + int(replica)


def _general_topology(cfg: Config) -> None:
    if cfg.run.topology == "lattice":
        raise ConfigError("replicas need run.topology = 'general': a replica re-arranges "
                          "the bed, which the lattice topology's fixed neighbours cannot follow")


def settled_bed(cfg: Config) -> State:
    """The case's bed settled under gravity, the start every replica is thrown from."""
    _general_topology(cfg)
    text = cfg.to_namelist_text()
    info = kernel.prepare(text)
    y, pairs, npairs = kernel.initial_state(text, info)
    if cfg.run.settle_time > 0:
        settle(text, y, pairs, npairs)
    return State.unpack(y, pairs, npairs, info)


def replica_state(cfg: Config, replica: int, settled: State | None = None) -> State | None:
    """The start of replica `replica` (0, 1, ...): the case's settled bed, thrown up with
    the seed ``granules.seed + replica`` and settled again (see the module's docstring).

    settled: the case's settled bed (:func:`settled_bed`), when the replicas share one
    (it is not changed); None settles it here."""
    _general_topology(cfg)
    bed = settled_bed(cfg) if settled is None else settled
    text = cfg.to_namelist_text()
    info = kernel.prepare(text)
    dim = info.get("dimension", 2)
    st = bed.copy()
    n = st.n
    rng = np.random.default_rng(replica_seed(cfg, replica))
    r = kernel.particles(text)["radius"]                                   # [m], each
    speed = np.sqrt(2.0 * max(cfg.run.gravity, 1.0) * KICK_HEIGHT * r)     # [m/s]
    if dim == 2:
        angle = rng.uniform(0.0, np.pi, n)                                 # upward half-plane
        st.v_h = speed * np.cos(angle)
        st.v_v = speed * np.sin(angle)
        st.omega = rng.uniform(-1.0, 1.0, n) * speed / r                   # [rad/s]
    else:                       # spheres: upward, uniform over the half-sphere of directions
        u = rng.normal(size=(n, 3))
        u[:, 1] = np.abs(u[:, 1])
        u /= np.linalg.norm(u, axis=1)[:, None]
        st.v_h, st.v_v, st.v_d = (speed * u[:, k] for k in range(3))
        spin = rng.uniform(-1.0, 1.0, (n, 3)) * (speed / r)[:, None]      # [rad/s]
        st.omega_h, st.omega_v, st.omega = (spin[:, k] for k in range(3))
    again = cfg.copy()
    again.run.settle_time = max(cfg.run.settle_time, RESETTLE_TIME)
    text = again.to_namelist_text()
    y, pairs, npairs = st.pack(info, cfg)
    settle(text, y, pairs, npairs)
    return State.unpack(y, pairs, npairs, info)


def replica_path(out: str | Path, replica: int) -> Path:
    """Where replica `replica` of a run written to `out` goes: `out` itself for replica 0,
    ``run.replica<r>.h5`` beside it for the others."""
    out = Path(out)
    if replica == 0:
        return out
    return out.with_name(f"{out.stem}.replica{replica}{out.suffix or '.h5'}")


@dataclass
class ReplicaSet:
    """R independent runs of one case and their pooled estimates (SI units).

    ``results[r]`` is replica r (thrown with seed ``seeds[r]``); ``analyses[r]`` its
    analysis; ``pooled`` maps each estimate (``xi``, ``m_eq``, ... or, for a
    container drive, ``m_eff``, ``E_d``, ...) to its :class:`~granudamp.statistics.Pooled`;
    ``precision_reached`` is None without a precision, else whether the pooled error met it.
    """

    results: list
    analyses: list
    pooled: dict
    seeds: list
    precision: float = float("nan")
    precision_reached: bool | None = None
    paths: list = field(default_factory=list)
    #: one line when a replica's file, read back, gives other estimates than the set
    #: recorded (:func:`load_replica_set`), else ''
    recorded_note: str = ""

    @property
    def replicas(self) -> int:
        return len(self.results)

    @property
    def estimates(self) -> list:
        """Per replica: name -> (its estimate, its standard error from within the run)."""
        return [_estimates(a) for a in self.analyses]

    @property
    def note(self) -> str:
        """One line when the pooled errors may be unreliable (too few replicas), else ''."""
        return next((p.note for p in self.pooled.values() if p.note), "")

    @property
    def unsteady_note(self) -> str:
        """One line when some replicas have not reached steady state (their analysed cycles
        drift, so the pooled values average a transient), else ''."""
        drifting = [r for r, a in enumerate(self.analyses) if not a.steady]
        if not drifting:
            return ""
        first = drifting[0]
        return (f"{len(drifting)} of {counted(self.replicas, 'replica')} are not steady (replica {first}: "
                f"{self.analyses[first].steady}): the pooled values include their drift; "
                f"run more cycles")

    @property
    def ledger_note(self) -> str:
        """One line when the energy ledger of some replicas does not close within
        :data:`~granudamp.closure.CLOSURE_LIMIT` (the dissipation they book, and so the
        split by mechanism, is off by as much), else ''."""
        closures = [float(getattr(a, "energy_closure", float("nan"))) for a in self.analyses]
        open_ = [r for r, c in enumerate(closures) if c > CLOSURE_LIMIT]
        if not open_:
            return ""
        worst = max(open_, key=lambda r: closures[r])
        return (f"the energy ledger of {len(open_)} of {counted(self.replicas, 'replica')} does not "
                f"close within {CLOSURE_LIMIT:g} (replica {worst}: {closures[worst]:.2g}): "
                "the dissipation they book is off by as much; lower run.dt")

    @property
    def notes(self) -> list[str]:
        """The set's notes (:attr:`note`, :attr:`unsteady_note`, :attr:`ledger_note`,
        :attr:`recorded_note`) that apply, in that order."""
        return [n for n in (self.note, self.unsteady_note, self.ledger_note,
                            self.recorded_note) if n]

    def warn(self, stacklevel: int = 2) -> None:
        """Each of :attr:`notes` but :attr:`ledger_note` as a :class:`ReplicaWarning`
        (`stacklevel`: as for :func:`warnings.warn`, counted from the caller of this
        method); the ledger's is not warned again: each replica's run warned its own, a
        :class:`~granudamp.closure.LedgerWarning`."""
        ledger = self.ledger_note
        for note in self.notes:
            if note != ledger:
                warnings.warn(note, ReplicaWarning, stacklevel=stacklevel + 1)

    def table(self) -> list[tuple[str, float, float, float, float]]:
        """(name, pooled value, pooled error, within-run error, between-run sd)."""
        return [(k, p.value, p.error, p.within_error, p.between_sd)
                for k, p in self.pooled.items()]

    def __str__(self) -> str:
        seeds = ", ".join(map(str, self.seeds))
        lines = [f"{counted(self.replicas, 'replica')} (throw seeds: {seeds}), pooled:",
                 f"{'':>22s} {'value':>12s} {'error':>10s} {'within':>10s} {'between sd':>10s}"
                 f"  unit"]
        for k, v, e, w, b in self.table():
            lines.append(f"{k:>22s} {v:12.6g} {e:10.3g} {w:10.3g} {b:10.3g}  {estimate_units(k)}")
        lines += [f"note: {note}" for note in self.notes]
        return "\n".join(lines)


def _estimates(a) -> dict:
    """(value, error) of every estimate of an Analysis or DriveAnalysis that has an error."""
    names = [k for k in dir(a) if k.endswith("_error") and not k.startswith("_")
             and k != "relative_error" and k != "relative_xi_error"
             and k != "apparent_mass_error"]
    out = {}
    for ke in sorted(names):
        k = ke[:-len("_error")]
        v, e = getattr(a, k, None), getattr(a, ke)
        if isinstance(v, (int, float, np.floating)) and isinstance(e, (int, float, np.floating)):
            out[k] = (float(v), float(e))
    for group in ("xi_by_mechanism", "E_d_by_mechanism"):
        values, errors = getattr(a, group, {}), getattr(a, f"{group}_error", {})
        for k, v in values.items():
            out[f"{group.split('_by_')[0]}_{k}"] = (float(v), float(errors.get(k, np.nan)))
    return out


def pool_analyses(analyses) -> dict:
    """name -> :class:`~granudamp.statistics.Pooled` over the analyses of R replicas.

    Base drive: m_eq, xi, C_eq, W_f and X from the replicas' per-cycle tables (ratios of
    pooled cycle means); m_rel = m - m_eq; every other estimate with an error, and the
    container drive's, pooled from the replicas' values and errors.
    """
    from .analysis import Analysis, _estimates as paper_estimates

    per = [_estimates(a) for a in analyses]
    names = [k for k in per[0] if all(k in p for p in per)]
    pooled = {}
    for k in names:
        pooled[k] = pool_replicas([p[k][0] for p in per], [p[k][1] for p in per])
    if all(isinstance(a, Analysis) and "cycles" in a.signals for a in analyses):
        a0 = analyses[0]
        for k in _RATIO_KEYS:
            g = (lambda q, k=k: paper_estimates(q[None, :], a0.mass, a0.stiffness, a0.omega,
                                                a0.total_mass)[k])
            pooled[k] = pool_estimates(g, [a.signals["cycles"] for a in analyses])
        m = pooled["m_eq"]
        pooled["m_rel"] = Pooled(a0.total_mass - m.value, m.error, m.within_error,
                                 m.between_sd, m.replicas, m.weights, m.note)
    return pooled


def load_replica_set(path: str | Path, cycles: int | None = None) -> ReplicaSet | None:
    """The replica set a result file of a run with replicas holds, analysed and pooled
    as the run pooled it.

    Parameters
    ----------
    path : str or pathlib.Path
        Replica 0's result file, the one with the group ``/replicas``
        (:func:`granudamp.result.write_replicas`); the other replicas' files are read
        from beside it, by the names that group records.
    cycles : int, optional
        Analyse the last `cycles` whole cycles of each replica (as
        :func:`granudamp.analyze`); by default every cycle after its transient.

    Returns
    -------
    ReplicaSet or None
        Every replica loaded and analysed, and the estimates pooled over them
        (:func:`pool_analyses`); None for the file of a single run.

    Raises
    ------
    FileNotFoundError
        A replica's file is not beside `path` (the message names it).
    OSError, ValueError
        A replica's file cannot be read, or its run not analysed (the message names the
        file and says why).

    Warns
    -----
    ReplicaWarning
        The set's :attr:`~ReplicaSet.note` and :attr:`~ReplicaSet.unsteady_note`, as the
        run warned them (its :attr:`~ReplicaSet.ledger_note` is a line of its table).
    """
    from .analysis import analyze
    from .result import load, load_replicas

    path = Path(path)
    d = load_replicas(path)
    if d is None:
        return None
    paths = [path] + [path.parent / name for name in d["file"][1:]]
    for r, p in enumerate(paths[1:], start=1):
        if not p.is_file():
            raise FileNotFoundError(
                f"{path} holds replica 0 of {counted(d['replicas'], 'replica')}, and replica {r}'s "
                f"file {p} is not there: the pooled analysis needs every replica's file "
                "beside it")
    results, analyses = [], []
    for r, p in enumerate(paths):
        try:
            results.append(load(p))
            analyses.append(analyze(results[-1], cycles=cycles))
        except OSError as exc:           # a damaged or truncated file
            raise OSError(f"replica {r}'s file {p}: {exc}") from exc
        except ValueError as exc:        # a run too short to analyse
            raise ValueError(f"replica {r}'s file {p}: {exc}") from exc
    rs = ReplicaSet(results=results, analyses=analyses, pooled=pool_analyses(analyses),
                    seeds=[int(s) for s in d["seed"]], precision=d["precision"],
                    precision_reached=d["precision_reached"], paths=[str(p) for p in paths])
    if cycles is None:
        rs.recorded_note = _recorded_note(rs, d.get("values", {}))
    rs.warn(stacklevel=2)
    return rs


def _recorded_note(rs: ReplicaSet, recorded: dict) -> str:
    """One line when a replica's estimates, from its file as it is now, differ from those
    the set recorded when it ran (``/replicas/values``): the file was replaced by another
    run or continued since; else ''."""
    for r, now in enumerate(rs.estimates):
        for name, (value, _) in now.items():
            kept = recorded.get(name)
            if kept is None or r >= len(kept):
                continue
            if not (np.isfinite(value) and np.isfinite(kept[r])):
                continue
            if not np.isclose(value, kept[r], rtol=1e-9, atol=0.0):
                return (f"replica {r}'s file ({Path(rs.paths[r]).name}) gives {name} = "
                        f"{value:.6g} where the set recorded {kept[r]:.6g}: the file was "
                        "replaced or continued since, and the pooled values are of the files "
                        "as they are now")
    return ""


def relative_pooled_error(pooled: dict, drive: str) -> float:
    """The pooled error of the precision rule's estimate over its magnitude [-]."""
    p = pooled[PRECISION_KEY[drive]]
    return float(p.error / abs(p.value)) if p.value else float("inf")
