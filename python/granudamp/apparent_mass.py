"""The damper on its own: effective mass and damping under a prescribed container motion.

With ``excitation.drive = 'container'`` the container follows
``x_c(t) = -(a/w^2) R(t) sin(w t)`` exactly and the primary system plays no
part (docs/model.md, Sect. 9).  The damper is then characterised, as in the
power-flow and apparent-mass literature (Masmoudi et al., Granular Matter 18
(2016) 71), by the force ``F`` the container exerts on the granules less their
weight, along the drive axis.  With complex fundamentals over whole cycles
(``e^{+i w t}``):

* apparent mass ``M~ = F~ / a~_c`` [kg];
* ``F_1 = m_eff a_c + c_eff v_c``: ``m_eff = Re M~`` [kg], ``c_eff = -w Im M~`` [N s/m];
* ``E_d`` [J per cycle]: energy the granules dissipate, from the energy ledger, by
  mechanism; it must equal ``E_d_force = pi c_eff w X_c^2``, the work of the
  force's fundamental per cycle (``X_c`` the container's amplitude).

Limits (tests): granules locked to the container give ``M~ = m``; frictionless
granules in a horizontal drive ``M~ = 0``.

The weight is a constant, so it drops out of every fundamental; it is taken out
of ``F`` only so that ``F`` has zero mean on a bed at rest: the floor carries the
weight, so ``F = F_cg + (weight vector along the axis) = F_cg - m g`` for a
vertical drive and ``F = F_cg`` for a horizontal one; then ``sum m_i a_i = F``
(docs/model.md, Sect. 9).

Every estimate is a function of cycle means of per-cycle quantities, with a
standard error from the correlated scatter of the cycles
(:mod:`granudamp.statistics`), after the ramp and the MSER transient, exactly as
in :mod:`granudamp.analysis`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .progress import counted
from .cycles import COLUMNS, MECHANISMS, Steadiness, as_signal, cycle_table, steadiness
from .closure import CLOSURE_LIMIT
from .report import cycles_note, errors_of, report_text
from .statistics import estimate_with_error, mser_truncation
from .units import ENERGY_PER_CYCLE

if TYPE_CHECKING:
    from .result import Result

__all__ = ["DriveAnalysis", "analyze_drive", "analyze_drive_signals", "granule_force",
           "granule_impulse"]


@dataclass
class DriveAnalysis:
    """Apparent mass, effective mass and damping of the damper driven on its own (SI units).

    Each ``*_error`` is one standard error (the model page, docs/model.md, Sects. 8 and 9).

    Attributes
    ----------
    m_eff : float
        Effective mass, the real part of the apparent mass [kg].
    c_eff : float
        Effective damping, ``-omega`` times the imaginary part of the apparent mass [N s/m].
    apparent_mass : complex
        ``F~ / a~_c``, fundamental of the force on the granules (less their weight) over
        that of the container's acceleration [kg].
    E_d_force : float
        ``pi c_eff omega X_c^2``: the work of the force's fundamental per cycle [J/cycle].
    X_c : float
        Container displacement amplitude (fundamental) [m].
    A_c : float
        Container acceleration amplitude, ``omega^2 X_c`` [m/s^2].
    omega : float
        Drive circular frequency [rad/s].
    total_mass : float
        ``m``, total granular mass [kg].
    cycles_used : int
        Whole drive cycles analysed [-].
    steady : Steadiness
        Trend check of the per-cycle force amplitude.
    direction : str
        Drive axis: ``'horizontal'`` (x) or ``'vertical'`` (y).
    window : tuple of float
        Analysed time window ``(start, end)`` [s].
    transient_cycles : int
        Leading whole cycles dropped as start-up transient (MSER) [-].
    correlation_cycles : float
        Integrated autocorrelation time of the per-cycle ``c_eff`` [cycles].
    m_eff_error : float
        One standard error of ``m_eff`` [kg].
    c_eff_error : float
        One standard error of ``c_eff`` [N s/m].
    E_d_force_error : float
        One standard error of ``E_d_force`` [J/cycle].
    E_d, E_d_error : float
        Energy the granules dissipate per cycle, from the energy ledger, and its standard
        error [J/cycle]; equal to ``E_d_force`` within the errors.
    E_d_by_mechanism, E_d_by_mechanism_error : dict
        ``E_d`` split by dissipation mechanism, and one standard error of each [J/cycle].
    input_per_cycle : float
        Work of the container on the granules per cycle [J/cycle].
    """

    m_eff: float            #: effective mass, Re of the apparent mass [kg]
    c_eff: float            #: effective damping, -w Im of the apparent mass [N s/m]
    apparent_mass: complex  #: F~/a~_c [kg]
    E_d_force: float        #: pi c_eff w X_c^2, work of the force's fundamental [J/cycle]
    X_c: float              #: container displacement amplitude (fundamental) [m]
    A_c: float              #: container acceleration amplitude, w^2 X_c [m/s^2]
    omega: float            #: drive circular frequency [rad/s]
    total_mass: float       #: m, total granular mass [kg]
    cycles_used: int        #: whole cycles analysed
    steady: Steadiness      #: trend check of the per-cycle force amplitude
    direction: str = "horizontal"   #: drive axis: 'horizontal' (x) or 'vertical' (y)
    window: tuple = (0.0, 0.0)      #: analysed time window [s]
    transient_cycles: int = 0       #: leading whole cycles dropped as transient (MSER)
    correlation_cycles: float = float("nan")  #: integrated autocorrelation time of c_eff [cycles]
    m_eff_error: float = float("nan")         #: [kg]
    c_eff_error: float = float("nan")         #: [N s/m]
    E_d_force_error: float = float("nan")     #: [J/cycle]
    # from a simulation's energy ledger (nan / empty for measured signals)
    E_d: float = float("nan")                 #: dissipated by the granules per cycle [J/cycle]
    E_d_error: float = float("nan")           #: [J/cycle]
    E_d_by_mechanism: dict = field(default_factory=dict)        #: [J/cycle]
    E_d_by_mechanism_error: dict = field(default_factory=dict)  #: [J/cycle]
    input_per_cycle: float = float("nan")     #: work of the container on the granules [J/cycle]
    #: the run's Result.energy_closure (nan for measured signals) [-]
    energy_closure: float = float("nan")
    signals: dict = field(default_factory=dict, repr=False)

    @property
    def closure_ok(self) -> bool:
        """The run's energy ledger closes within CLOSURE_LIMIT (True for measured signals)."""
        return not self.energy_closure > CLOSURE_LIMIT

    @property
    def apparent_mass_error(self) -> complex:
        """Standard errors of Re and Im of the apparent mass, as one complex number [kg]."""
        return complex(self.m_eff_error, self.c_eff_error / self.omega)

    @property
    def m_eff_ratio(self) -> float:
        """m_eff / m [-]: 1 for granules locked to the container, 0 for none moving with it."""
        return float(self.m_eff / self.total_mass) if self.total_mass else float("nan")

    @property
    def m_eff_ratio_error(self) -> float:
        return float(self.m_eff_error / self.total_mass) if self.total_mass else float("nan")

    @property
    def E_d_normalized(self) -> float:
        """E_d / (m X_c^2 w^2) [-]: dissipation per cycle over twice the peak kinetic
        energy the granules would have moving with the container."""
        ref = self.total_mass * self.X_c**2 * self.omega**2
        return float(self.E_d / ref) if ref > 0 else float("nan")

    @property
    def E_d_normalized_error(self) -> float:
        ref = self.total_mass * self.X_c**2 * self.omega**2
        return float(self.E_d_error / ref) if ref > 0 else float("nan")

    @property
    def relative_error(self) -> float:
        """E_d_force_error / E_d_force [-]: the precision reached (what a precision run tests)."""
        return float(self.E_d_force_error / abs(self.E_d_force)) if self.E_d_force else float("inf")

    def table(self) -> list[tuple[str, float, str]]:
        rows = [("total_mass", self.total_mass, "kg"), ("m_eff", self.m_eff, "kg"),
                ("m_eff_error", self.m_eff_error, "kg"), ("m_eff/m", self.m_eff_ratio, "-"),
                ("c_eff", self.c_eff, "N s/m"), ("c_eff_error", self.c_eff_error, "N s/m"),
                ("E_d", self.E_d, ENERGY_PER_CYCLE),
                ("E_d_error", self.E_d_error, ENERGY_PER_CYCLE),
                ("E_d_force", self.E_d_force, ENERGY_PER_CYCLE),
                ("E_d_force_error", self.E_d_force_error, ENERGY_PER_CYCLE),
                ("E_d/(m X^2 w^2)", self.E_d_normalized, "-"),
                ("X_c", self.X_c, "m"), ("A_c", self.A_c, "m/s^2"),
                ("frequency", self.omega / (2 * np.pi), "Hz"),
                ("cycles_used", self.cycles_used, "-"),
                ("transient_cycles", self.transient_cycles, "-"),
                ("correlation_cycles", self.correlation_cycles, "cycles")]
        for k, v in self.E_d_by_mechanism.items():
            rows.append((f"E_d[{k}]", v, ENERGY_PER_CYCLE))
        if self.energy_closure == self.energy_closure:
            rows.append(("energy_closure", self.energy_closure, "-"))
            rows.append(("closure_ok", float(self.closure_ok), "-"))
        return rows

    def errors(self) -> dict[str, float]:
        """One standard error of each row of :meth:`table` that has one, by the row's name."""
        errors = errors_of(self.table())
        errors |= {"m_eff/m": self.m_eff_ratio_error}
        errors |= {f"E_d[{k}]": v for k, v in self.E_d_by_mechanism_error.items()}
        return errors

    def cycles_note(self) -> str:
        """One line when the analysed cycles are too few for the errors to be trusted
        (fewer than :data:`~granudamp.report.FEW_CYCLES`), else ''."""
        return cycles_note(self.cycles_used)

    def __str__(self) -> str:
        return report_text(self.table(), self.errors(), self.steady, self.cycles_used,
                           self.closure_ok, self.energy_closure)


#: per-cycle columns added to the cycle table: the two fundamental products and |F_1|
_M, _C, _F = len(COLUMNS), len(COLUMNS) + 1, len(COLUMNS) + 2


def analyze_drive_signals(t: ArrayLike, a_c: ArrayLike, F: ArrayLike, *, omega: float,
                          total_mass: float, cycles: int | None = None,
                          start: float | None = None, direction: str = "horizontal",
                          impulse: tuple[ArrayLike, ArrayLike] | None = None) -> DriveAnalysis:
    """Apparent mass, m_eff and c_eff from a prescribed drive's signals, with errors.

    t [s]; a_c [m/s^2] the container's acceleration along the drive axis (what an
    accelerometer gives; its fundamental at `omega` [rad/s] drives the analysis,
    ``X_c = |a_1|/w^2``); F [N] the force of the container on the granules along that
    axis (its mean does not matter); total_mass m [kg].
    cycles / start as in :func:`granudamp.analyze_signals`: None analyses every
    whole cycle after `start` less the MSER transient, an integer the last that many.

    impulse: optional (J_cos, J_sin) [N s], the running integrals of F cos(w t) and
    F sin(w t) at the samples.  The force of impacts lasts microseconds, far less
    than a sample interval, so a fit of sampled F aliases it (tens of per cent
    off for a rattling granule); with these integrals the fundamental of each
    cycle is exact.  A simulation records them (series impulse_cos, impulse_sin).
    """
    t = as_signal("t", t)
    a_c, F = as_signal("a_c", a_c), as_signal("F", F)
    for name, a in (("a_c", a_c), ("F", F)):
        if a.shape != t.shape:
            raise ValueError(f"{name} has {counted(a.size, 'sample')} but t has {t.size}")
    if not (np.isfinite(omega) and omega > 0):
        raise ValueError(f"omega = {omega!r} is not allowed: it must be a finite number > 0")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing with at least two samples")
    period = 2 * np.pi / omega
    first = t[0] if start is None or cycles is not None else max(float(start), t[0])
    available = int(np.floor((t[-1] - first) / period * (1 + 1e-12)))
    if available < 1:
        raise ValueError(f"the signals span {max(t[-1] - first, 0.0):.6g} s after t = "
                         f"{first:.6g} s, less than one drive period ({period:.6g} s)")
    n_cyc = available if cycles is None else int(cycles)
    if cycles is not None and not (1 <= n_cyc <= available and n_cyc == cycles):
        raise ValueError(f"cycles = {cycles!r} is not allowed: it must be an integer in "
                         f"1..{available} (the whole cycles the signals hold)")
    t0 = t[-1] - n_cyc * period
    base, *_ = cycle_table(t, a_c, F, omega, t0, n_cyc)
    if impulse is not None:    # exact fundamentals of F: (2/T) int over the cycle
        edges = t0 + period * np.arange(n_cyc + 1)
        for key, J in zip(("ac", "as"), impulse):
            J = as_signal("impulse", J)
            if J.shape != t.shape:
                raise ValueError(f"impulse has {counted(J.size, 'sample')} but t has {t.size}")
            base[:, COLUMNS[key]] = 2.0 / period * np.diff(np.interp(edges, t, J))
    table = _with_products(base)
    transient = 0
    if cycles is None and n_cyc >= 8:
        cuts = []
        for s in (table[:, _M] / table[:, COLUMNS["P"]], table[:, _C] / table[:, COLUMNS["P"]]):
            if np.all(np.isfinite(s)) and np.ptp(s) > 1e-9 * max(np.abs(s).max(), 1e-300):
                cuts.append(mser_truncation(s))
        transient = max(cuts, default=0)
        table = table[transient:]
        n_cyc -= transient
        t0 += transient * period
    est = _drive_estimates(table, omega)
    if not est["A_c"] > 0:
        raise ValueError("the container does not move (zero displacement amplitude): "
                         "nothing to analyse")
    errors, taus = {}, {}
    for key in ("m_eff", "c_eff", "E_d_force"):
        _, errors[key], taus[key] = estimate_with_error(
            lambda q, key=key: _drive_estimates(q[None, :], omega)[key], table)
    return DriveAnalysis(
        m_eff=est["m_eff"], c_eff=est["c_eff"], apparent_mass=est["apparent_mass"],
        E_d_force=est["E_d_force"], X_c=est["A_c"] / omega**2, A_c=est["A_c"],
        omega=float(omega), total_mass=float(total_mass), cycles_used=n_cyc,
        steady=steadiness(table[:, _F]), direction=direction, window=(float(t0), float(t[-1])),
        transient_cycles=transient, correlation_cycles=taus["c_eff"],
        m_eff_error=errors["m_eff"], c_eff_error=errors["c_eff"],
        E_d_force_error=errors["E_d_force"],
        signals={"cycles": table, "cycle_start": t0 + period * np.arange(n_cyc)})


def granule_force(series, config, total_mass: float) -> np.ndarray:
    """F [N]: force of the container on the granules along the drive axis, less their
    weight along it (``-F_gx``, or ``-F_gy - m g`` for a vertical drive), from a run's
    series (a Result's ``series`` or the samples so far); total_mass m [kg]."""
    if config.primary.direction == "vertical":
        return -np.asarray(series["F_gy"]) - total_mass * config.run.gravity
    return -np.asarray(series["F_gx"])


def granule_impulse(series):
    """(int F cos(w t) dt, int F sin(w t) dt) [N s] of that force, from the kernel's
    impulse_cos and impulse_sin of the granules' force on the container (its opposite;
    the weight drops out of whole cycles)."""
    return -np.asarray(series["impulse_cos"]), -np.asarray(series["impulse_sin"])


def analyze_drive(result: Result, cycles: int | None = None) -> DriveAnalysis:
    """Analyse a ``drive = 'container'`` simulation: m_eff, c_eff, apparent mass, and
    E_d from the energy ledger (total and by mechanism), all with standard errors."""
    if result.config.excitation.drive != "container":
        raise ValueError("analyze_drive needs a run with excitation.drive = 'container' "
                         f"(this one has drive = '{result.config.excitation.drive}'); "
                         "use granudamp.analyze")
    info = result.info
    w = info["omega"]
    a = analyze_drive_signals(result.t, result.xdd_m,
                              granule_force(result.series, result.config, info["total_mass"]),
                              omega=w,
                              total_mass=info["total_mass"], cycles=cycles,
                              start=info.get("ramp_time", 0.0),
                              direction=result.config.primary.direction,
                              impulse=granule_impulse(result.series))
    edges = np.append(a.signals["cycle_start"], a.window[1])
    e = result.energy
    keys = ("input", *MECHANISMS)
    ledger = np.column_stack([np.diff(np.interp(edges, result.t, e[k])) for k in keys])
    table = np.column_stack([a.signals["cycles"], ledger])
    nq = a.signals["cycles"].shape[1]
    col = {k: nq + i for i, k in enumerate(keys)}
    values, errors = {}, {}
    for k in ("input", *MECHANISMS):
        values[k], errors[k], _ = estimate_with_error(lambda q, k=k: q[col[k]], table)
    values["total"], errors["total"], _ = estimate_with_error(
        lambda q: sum(q[col[k]] for k in MECHANISMS), table)
    a.E_d, a.E_d_error = float(values["total"]), float(errors["total"])
    a.E_d_by_mechanism = {k: float(values[k]) for k in MECHANISMS}
    a.E_d_by_mechanism_error = {k: float(errors[k]) for k in MECHANISMS}
    a.input_per_cycle = float(values["input"])
    a.energy_closure = result.energy_closure
    return a


# ---------------------------------------------------------------- helpers

def _with_products(base: np.ndarray) -> np.ndarray:
    """The cycle table with, per cycle, Re and Im of F~ conj(a~) and |F_1|.

    With a ~ ac cos + as sin and F ~ fc cos + fs sin (the table's x and acc columns),
    a~ = ac - i as, F~ = fc - i fs: F~ conj(a~) = (fc ac + fs as) + i (fc as - fs ac).
    """
    ac, as_, fc, fs = (base[:, COLUMNS[k]] for k in ("xc", "xs", "ac", "as"))
    return np.column_stack([base, fc * ac + fs * as_, fc * as_ - fs * ac, np.hypot(fc, fs)])


def _drive_estimates(table, omega) -> dict:
    """m_eff, c_eff, M~ and the fundamental's work per cycle from cycle means.

    M~ = F~/a~ = F~ conj(a~) / |a~|^2; c_eff = -w Im M~; the work per cycle
    pi c_eff w X_c^2 with X_c = |a~|/w^2 is -pi Im(F~ conj(a~)) / w^2."""
    q = np.asarray(table).mean(axis=0)
    P = q[COLUMNS["P"]]            # |a_1|^2
    if not P > 0:
        nan = float("nan")
        return {"m_eff": nan, "c_eff": nan, "apparent_mass": complex(nan, nan),
                "E_d_force": nan, "A_c": 0.0}
    M = complex(q[_M], q[_C]) / P
    c_eff = -omega * M.imag
    return {"m_eff": float(M.real), "c_eff": float(c_eff), "apparent_mass": M,
            "E_d_force": float(-np.pi * q[_C] / omega**2), "A_c": float(np.sqrt(P))}
