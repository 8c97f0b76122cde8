"""The paper's analysis (its Sect. 4; docs/model.md, Sect. 7), with error bars.

Over whole excitation cycles (by default every cycle after the ramp, less the
start-up transient found by MSER):

* ``x = x_m - x_b``; ``X`` and ``A_m`` are the fundamental amplitudes of ``x``
  and ``xdd_m``; ``f_i = -(M + m_eq) xdd_m`` (paper Eq. 5).
* ``m_eq``: the Lissajous pattern of ``(f_i - K x)`` against ``x`` has no
  inclination, i.e. zero covariance over whole cycles, so
  ``M + m_eq = -K var(x) / cov(xdd_m, x)`` (the paper's Eq. 7 for harmonic signals).
* ``m_rel = m - m_eq``; ``W_f`` = loop area of ``f_i`` against ``x`` per cycle;
  ``C_eq = W_f / (pi w X^2)``; ``xi = C_eq / (2 sqrt((M + m_eq) K))`` (Eqs. 10-12).

Whole cycles for any sampling: each cycle is fitted by linear least squares
with a mean, a linear drift and harmonics 1..H of the excitation frequency
(H up to 20, at least two samples per coefficient).  Variances, covariances
and the loop area of a cycle are then integrals of its fitted series over the
period, exact for any signal the series represents, whatever the number of
samples per period or the phase of the first sample.  The estimates are
functions of the cycle means of these per-cycle integrals, so each one gets a
standard error from their scatter, with the correlation between successive
cycles accounted for (:mod:`granudamp.statistics`: delta method, integrated
autocorrelation time).  ``X`` is the RMS over cycles of the fundamental amplitude.

Beyond the paper, :func:`analyze` splits the granular part of ``xi`` by
mechanism using the energy ledger of a simulation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .progress import counted
from .apparent_mass import analyze_drive
from .cycles import (COLUMNS as _COL, MECHANISMS, STEADY_TOLERANCE, Steadiness, as_signal,
                     cycle_table, steadiness)
from .closure import CLOSURE_LIMIT
from .report import FEW_CYCLES, cycles_note, errors_of, report_text
from .statistics import estimate_with_error, mser_truncation
from .units import ENERGY_PER_CYCLE

if TYPE_CHECKING:
    from .apparent_mass import DriveAnalysis
    from .result import Result

__all__ = ["Analysis", "analyze", "analyze_signals", "mean_cycle", "MECHANISMS",
           "STEADY_TOLERANCE", "Steadiness", "FEW_CYCLES"]



@dataclass
class Analysis:
    """Equivalent added mass, relative motion mass and damping ratio (SI units).

    Every estimate is a mean over the analysed cycles; its ``*_error`` is one
    standard error (the model page, docs/model.md, Sects. 7 and 8).

    Attributes
    ----------
    m_eq : float
        Equivalent added mass [kg], from zero inclination of the Lissajous pattern of
        ``f_i - K x`` against ``x``; as computed, so it may be below 0 or above
        ``total_mass`` when the bed does not act as a rigid mass.
    m_rel : float
        Relative motion mass ``total_mass - m_eq`` [kg].
    xi : float
        Damping ratio of the paper's Eq. 12 [-].
    C_eq : float
        Equivalent viscous damping coefficient, Eq. 11 [N s/m].
    W_f : float
        Area of the Lissajous loop of ``f_i`` against ``x``: energy lost per cycle,
        Eq. 10 [J/cycle].
    X : float
        Amplitude of the relative displacement ``x = x_m - x_b`` (fundamental, RMS over
        cycles) [m].
    A_m : float
        Amplitude of the primary's acceleration ``xdd_m`` (fundamental) [m/s^2].
    omega : float
        Excitation circular frequency [rad/s].
    total_mass : float
        ``m``, total granular mass [kg].
    cycles_used : int
        Whole excitation cycles analysed [-].
    steady : Steadiness
        Trend check of the cycle amplitude over the analysed cycles.
    mass : float
        ``M``, mass of the primary system [kg].
    stiffness : float
        ``K``, stiffness of the primary spring [N/m].
    theta : float
        Phase lead of ``f_i`` (that is, of ``-xdd_m``) over ``x``, Eq. 7 [rad].
    harmonics : int
        Harmonics of the excitation frequency in each cycle's fit [-].
    window : tuple of float
        Analysed time window ``(start, end)`` [s].
    m_eq_error, m_rel_error : float
        One standard error of ``m_eq`` and ``m_rel`` (equal: ``m`` is exact) [kg].
    xi_error : float
        One standard error of ``xi`` [-].
    C_eq_error : float
        One standard error of ``C_eq`` [N s/m].
    W_f_error : float
        One standard error of ``W_f`` [J/cycle].
    X_error : float
        One standard error of ``X`` [m].
    correlation_cycles : float
        Integrated autocorrelation time of the per-cycle ``xi``: how many cycles count as
        one independent sample [cycles].
    transient_cycles : int
        Leading whole cycles dropped as start-up transient (MSER) [-].
    signals : dict
        ``t`` [s], ``x`` [m], ``xdd_m`` [m/s^2], ``f_i`` [N] over the window, and
        ``fit_x``, ``fit_xdd_m``: each cycle's harmonic coefficients (cos_1, sin_1, ...).
    dissipation_per_cycle : dict
        Energy dissipated per cycle by each mechanism of the ledger [J/cycle]; empty for
        measured signals.
    xi_by_mechanism, xi_by_mechanism_error : dict
        ``xi`` split by mechanism, and one standard error of each share [-]:
        ``primary_damper`` is ``C / (2 sqrt((M + m_eq) K))``, the granular remainder is
        shared in proportion to each mechanism's dissipation in the ledger; the shares
        sum to ``xi``.
    xi_energy, xi_energy_error : float
        Damping ratio from the ledger's work input per cycle, a check on ``xi``, and its
        standard error [-].
    rotational_share : float
        Rotational over total kinetic energy of the granules, averaged over the analysed
        cycles [-].
    """

    m_eq: float          #: equivalent added mass [kg] (as computed, may be < 0 or > total_mass)
    m_rel: float         #: relative motion mass m - m_eq [kg]
    xi: float            #: damping ratio, Eq. 12 [-]
    C_eq: float          #: equivalent viscous damping, Eq. 11 [N s/m]
    W_f: float           #: loop area of f_i against x, energy lost per cycle, Eq. 10 [J/cycle]
    X: float             #: amplitude of x = x_m - x_b (fundamental) [m]
    A_m: float           #: amplitude of xdd_m (fundamental) [m/s^2]
    omega: float         #: excitation circular frequency [rad/s]
    total_mass: float    #: m, total granular mass [kg]
    cycles_used: int     #: whole cycles analysed
    steady: Steadiness   #: steady-state check of the analysed cycles
    mass: float          #: M [kg]
    stiffness: float     #: K [N/m]
    theta: float = float("nan")  #: phase lead of f_i (i.e. of -xdd_m) over x, Eq. 7 [rad]
    harmonics: int = 1           #: harmonics used in the per-cycle fits
    window: tuple = (0.0, 0.0)   #: analysed time window [s]
    # one standard error of each estimate, from the per-cycle scatter and its correlation
    m_eq_error: float = float("nan")   #: [kg]
    m_rel_error: float = float("nan")  #: [kg] (= m_eq_error: m is exact)
    xi_error: float = float("nan")     #: [-]
    C_eq_error: float = float("nan")   #: [N s/m]
    W_f_error: float = float("nan")    #: [J/cycle]
    X_error: float = float("nan")      #: [m]
    correlation_cycles: float = float("nan")  #: integrated autocorrelation time of xi [cycles]
    transient_cycles: int = 0          #: leading whole cycles dropped as transient (MSER)
    #: t, x, xdd_m, f_i in the window; fit_x, fit_xdd_m: harmonic coefficients (cos_1, sin_1, ...)
    signals: dict = field(default_factory=dict, repr=False)
    # energy split, from a simulation's ledger (empty for measured signals)
    dissipation_per_cycle: dict = field(default_factory=dict)  #: [J/cycle] by mechanism
    xi_by_mechanism: dict = field(default_factory=dict)        #: [-], sums to xi
    xi_by_mechanism_error: dict = field(default_factory=dict)  #: [-], one standard error each
    xi_energy: float = float("nan")   #: xi from the ledger's input per cycle (check) [-]
    xi_energy_error: float = float("nan")  #: [-]
    rotational_share: float = float("nan")  #: rotational / total granule kinetic energy [-]
    #: the run's Result.energy_closure (nan for measured signals) [-]
    energy_closure: float = float("nan")

    @property
    def closure_ok(self) -> bool:
        """The run's energy ledger closes within CLOSURE_LIMIT (True for measured signals)."""
        return not self.energy_closure > CLOSURE_LIMIT

    @property
    def drift(self) -> float:
        return self.steady.drift

    @property
    def relative_xi_error(self) -> float:
        """xi_error / xi [-]: the precision reached."""
        return float(self.xi_error / abs(self.xi)) if self.xi else float("nan")

    def table(self) -> list[tuple[str, float, str]]:
        rows = [("total_mass", self.total_mass, "kg"), ("m_eq", self.m_eq, "kg"),
                ("m_eq_error", self.m_eq_error, "kg"), ("m_rel", self.m_rel, "kg"),
                ("m_rel_error", self.m_rel_error, "kg"), ("xi", self.xi, "-"),
                ("xi_error", self.xi_error, "-"), ("C_eq", self.C_eq, "N s/m"),
                ("C_eq_error", self.C_eq_error, "N s/m"),
                ("W_f", self.W_f, ENERGY_PER_CYCLE), ("X", self.X, "m"), ("A_m", self.A_m, "m/s^2"),
                ("frequency", self.omega / (2 * np.pi), "Hz"), ("cycles_used", self.cycles_used, "-"),
                ("transient_cycles", self.transient_cycles, "-"),
                ("correlation_cycles", self.correlation_cycles, "cycles"),
                ("drift", self.steady.drift, "-"), ("drift_error", self.steady.drift_error, "-"),
                ("fluctuation", self.steady.fluctuation, "-")]
        for k, v in self.xi_by_mechanism.items():
            rows.append((f"xi[{k}]", v, "-"))
        if self.dissipation_per_cycle:
            rows.append(("xi_energy", self.xi_energy, "-"))
            rows.append(("rotational_share", self.rotational_share, "-"))
        if self.energy_closure == self.energy_closure:
            rows.append(("energy_closure", self.energy_closure, "-"))
            rows.append(("closure_ok", float(self.closure_ok), "-"))
        return rows

    def errors(self) -> dict[str, float]:
        """One standard error of each row of :meth:`table` that has one, by the row's name."""
        errors = errors_of(self.table())
        errors |= {"W_f": self.W_f_error, "X": self.X_error, "xi_energy": self.xi_energy_error}
        errors |= {f"xi[{k}]": v for k, v in self.xi_by_mechanism_error.items()}
        return errors

    def cycles_note(self) -> str:
        """One line when the analysed cycles are too few for the errors to be trusted
        (fewer than :data:`~granudamp.report.FEW_CYCLES`), else ''."""
        return cycles_note(self.cycles_used)

    def __str__(self) -> str:
        return report_text(self.table(), self.errors(), self.steady, self.cycles_used,
                           self.closure_ok, self.energy_closure)


def analyze_signals(t: ArrayLike, x_b: ArrayLike, x_m: ArrayLike, xdd_m: ArrayLike, *,
                    mass: float, stiffness: float, omega: float, total_mass: float,
                    cycles: int | None = None, start: float | None = None) -> Analysis:
    """Analyse measured or simulated signals (SI units) over whole cycles, with errors.

    t [s], x_b [m] base displacement, x_m [m] and xdd_m [m/s^2] of the primary
    mass; mass M [kg], stiffness K [N/m], omega [rad/s] the excitation circular
    frequency, total_mass m [kg] of granules.  cycles: None (default) analyses
    every whole cycle after `start` [s] (default: the first sample) less the
    start-up transient found by MSER; an integer analyses the last `cycles`.
    Every estimate carries one standard error (``*_error``) from the scatter of
    the per-cycle values, with their correlation over cycles accounted for
    (:mod:`granudamp.statistics`).
    """
    t = as_signal("t", t)
    arrays = {"x_b": as_signal("x_b", x_b), "x_m": as_signal("x_m", x_m), "xdd_m": as_signal("xdd_m", xdd_m)}
    for name, a in arrays.items():
        if a.shape != t.shape:
            raise ValueError(f"{name} has {counted(a.size, 'sample')} but t has {t.size}")
    for name, v in (("mass", mass), ("stiffness", stiffness), ("omega", omega)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} is not allowed: it must be a finite number > 0")
    if not np.isfinite(total_mass):
        raise ValueError(f"total_mass = {total_mass!r} is not allowed: it must be finite")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing with at least two samples")

    period = 2 * np.pi / omega
    # the automatic window starts at `start`; an explicit number of cycles may reach before it
    first = t[0] if start is None or cycles is not None else max(float(start), t[0])
    span = t[-1] - first
    available = int(np.floor(span / period * (1 + 1e-12)))
    if available < 1:
        after = f" after t = {first:.6g} s (the excitation ramp)" if first > t[0] else ""
        raise ValueError(f"the signals span {max(span, 0.0):.6g} s{after}, less than one "
                         f"excitation period ({period:.6g} s): at least one whole cycle is needed")
    if cycles is None:
        n_cyc = available
    else:
        n_cyc = int(cycles)
        if n_cyc < 1 or n_cyc != cycles:
            raise ValueError(f"cycles = {cycles!r} is not allowed: it must be an integer >= 1")
        if n_cyc > available:
            raise ValueError(f"cycles = {n_cyc} is not allowed: the signals hold only "
                             f"{counted(available, 'whole cycle')}")
    t1 = t[-1]
    t0 = t1 - n_cyc * period
    x_all = arrays["x_m"] - arrays["x_b"]
    table, coef_x, coef_a, H = cycle_table(t, x_all, arrays["xdd_m"], omega, t0, n_cyc)
    transient = 0
    if cycles is None:   # MSER on the amplitude and on the two headline estimates
        transient = _transient_cycles(table, mass, stiffness, omega)
        table, coef_x, coef_a = table[transient:], coef_x[transient:], coef_a[transient:]
        n_cyc -= transient
        t0 += transient * period
    est = _estimates(table, mass, stiffness, omega, total_mass, coef_x, coef_a)
    if not est["X"] > 0:
        raise ValueError("the relative displacement x = x_m - x_b has zero amplitude: "
                         "nothing to analyse")
    if est["cov_ax"] == 0:
        raise ValueError("xdd_m is uncorrelated with x: the equivalent mass is undefined")
    errors, taus = {}, {}
    for key in ("m_eq", "xi", "C_eq", "W_f", "X"):
        _, errors[key], taus[key] = estimate_with_error(
            lambda q, key=key: _estimates(q[None, :], mass, stiffness, omega, total_mass)[key],
            table)
    sel = t >= t0 - 1e-12 * period
    tw, x, acc = t[sel], x_all[sel], arrays["xdd_m"][sel]
    Mt = mass + est["m_eq"]
    amps = np.sqrt(table[:, _COL["P"]])
    return Analysis(m_eq=est["m_eq"], m_rel=float(total_mass - est["m_eq"]), xi=est["xi"],
                    C_eq=est["C_eq"], W_f=est["W_f"], X=est["X"], A_m=est["A_m"],
                    omega=float(omega), total_mass=float(total_mass), cycles_used=n_cyc,
                    steady=steadiness(amps), mass=float(mass), stiffness=float(stiffness),
                    theta=est["theta"], harmonics=H, window=(float(t0), float(t1)),
                    m_eq_error=errors["m_eq"], m_rel_error=errors["m_eq"],
                    xi_error=errors["xi"], C_eq_error=errors["C_eq"], W_f_error=errors["W_f"],
                    X_error=errors["X"], correlation_cycles=taus["xi"],
                    transient_cycles=transient,
                    signals={"t": tw, "x": x, "xdd_m": acc, "f_i": -Mt * acc,
                             "fit_x": coef_x.mean(axis=0), "fit_xdd_m": coef_a.mean(axis=0),
                             "cycles": table, "cycle_start": t0 + period * np.arange(n_cyc)})


def mean_cycle(a: Analysis, points: int = 400):
    """One period of the fitted (cycle-averaged) x [m] and f_i [N]: the mean Lissajous loop."""
    tau = np.linspace(0, 2 * np.pi, points)
    def series(c):
        k = np.arange(1, len(c) // 2 + 1)[:, None]
        return (c[0::2, None] * np.cos(k * tau) + c[1::2, None] * np.sin(k * tau)).sum(axis=0)
    return series(a.signals["fit_x"]), -(a.mass + a.m_eq) * series(a.signals["fit_xdd_m"])


def analyze(result: Result, cycles: int | None = None) -> Analysis | DriveAnalysis:
    """Analyse a simulation :class:`~granudamp.Result`, with the energy split by mechanism.

    A run with ``excitation.drive = 'container'`` (the damper on its own) gets the
    prescribed-drive analysis, :func:`granudamp.apparent_mass.analyze_drive`
    (m_eff, c_eff, apparent mass, E_d); a base-driven run the paper's, below.

    cycles: None (default) analyses every whole cycle after the excitation ramp
    less the transient (MSER); an integer, the last `cycles` whole cycles.

    Identity (stated and tested): the primary damper's share of Eq. 12 is
    ``xi_C = C / (2 sqrt((M + m_eq) K))`` (its loop area is pi C w X^2 for
    harmonic x); the granular part ``xi - xi_C`` is split over the mechanisms
    in proportion to the energy each dissipates per cycle in the ledger, so
    ``xi_by_mechanism`` sums to ``xi`` exactly and its granular parts to
    ``xi - xi_C``.  ``xi_energy`` is the same damping ratio from the ledger's
    input work per cycle, ``W_in / (2 pi w X^2 sqrt((M + m_eq) K))``: it
    matches ``xi`` when the loop area and the ledger agree (steady state).
    Each of them has its standard error in ``xi_by_mechanism_error`` and
    ``xi_energy_error``.
    """
    cfg, info = result.config, result.info
    if cfg.excitation.drive == "container":
        return analyze_drive(result, cycles)
    M, K, w = cfg.primary.mass, cfg.primary.stiffness, info["omega"]
    a = analyze_signals(result.t, result.x_b, result.x_m, result.xdd_m, mass=M, stiffness=K,
                        omega=w, total_mass=info["total_mass"], cycles=cycles,
                        start=info.get("ramp_time", 0.0))
    period = 2 * np.pi / w
    edges = np.append(a.signals["cycle_start"], a.window[1])
    e = result.energy
    keys = ("input", "primary_damper", *MECHANISMS)
    ledger = np.column_stack([np.diff(np.interp(edges, result.t, e[k])) for k in keys])
    table = np.column_stack([a.signals["cycles"], ledger])
    nq = a.signals["cycles"].shape[1]
    col = {k: nq + i for i, k in enumerate(keys)}
    C = cfg.primary.damping

    def parts(q):
        est = _estimates(q[None, :nq], M, K, w, a.total_mass)
        Mt = M + est["m_eq"]
        denom = 2 * np.sqrt(Mt * K) if Mt > 0 else float("nan")
        granular = sum(q[col[k]] for k in MECHANISMS)
        out = {"primary_damper": C / denom}
        for k in MECHANISMS:
            out[k] = (est["xi"] - C / denom) * q[col[k]] / granular if granular > 0 else 0.0
        X2 = q[_COL["P"]]
        out["xi_energy"] = q[col["input"]] / (np.pi * w * X2) / denom
        return out

    names = ("primary_damper", *MECHANISMS, "xi_energy")
    values, errors = {}, {}
    for k in names:
        values[k], errors[k], _ = estimate_with_error(lambda q, k=k: parts(q)[k], table)
    a.dissipation_per_cycle = {k: float(v) for k, v in zip(keys, ledger.mean(axis=0))}
    a.xi_by_mechanism = {k: float(values[k]) for k in names[:-1]}
    a.xi_by_mechanism_error = {k: float(errors[k]) for k in names[:-1]}
    a.xi_energy, a.xi_energy_error = float(values["xi_energy"]), float(errors["xi_energy"])
    sel = (result.t >= a.window[0] - 1e-9 * period) & (result.t <= a.window[1])
    ke_t = np.mean(e["kinetic_translation"][sel])
    ke_r = np.mean(e["kinetic_rotation"][sel])
    a.rotational_share = float(ke_r / (ke_t + ke_r)) if ke_t + ke_r > 0 else float("nan")
    a.energy_closure = result.energy_closure
    return a


# ---------------------------------------------------------------- helpers

def _estimates(table, mass, stiffness, omega, total_mass, coef_x=None, coef_a=None) -> dict:
    """The paper's estimates (Eqs. 5-12) from the cycle means of the per-cycle table."""
    q = np.asarray(table).mean(axis=0)
    V, Q, L, P, A = (q[_COL[k]] for k in ("V", "Q", "L", "P", "A"))
    Mt = -stiffness * V / Q if Q != 0 else float("nan")   # M + m_eq: no inclination
    W_f = -Mt * L                                         # closed integral of f_i dx
    C_eq = W_f / (np.pi * omega * P) if P > 0 else float("nan")
    xi = C_eq / (2 * np.sqrt(Mt * stiffness)) if Mt > 0 else float("nan")
    # Eq. 7: phase lead of f_i = -(M + m_eq) xdd_m over x; x ~ X sin(w t + phase_x)
    phase_x = np.arctan2(q[_COL["xc"]], q[_COL["xs"]])
    phase_a = np.arctan2(-q[_COL["ac"]], -q[_COL["as"]])
    theta = float(np.mod(phase_a - phase_x + np.pi, 2 * np.pi) - np.pi)
    return {"m_eq": float(Mt - mass), "W_f": float(W_f), "C_eq": float(C_eq), "xi": float(xi),
            "X": float(np.sqrt(max(P, 0.0))), "A_m": float(np.sqrt(max(A, 0.0))),
            "theta": theta, "cov_ax": float(Q)}


def _transient_cycles(table, mass, stiffness, omega) -> int:
    """Leading cycles to drop: the largest MSER truncation of the per-cycle amplitude,
    M + m_eq and xi (a series that is constant to round-off has no transient)."""
    if len(table) < 8:
        return 0
    rows = [_estimates(table[k:k + 1], mass, stiffness, omega, 0.0) for k in range(len(table))]
    series = [np.sqrt(table[:, _COL["P"]]), np.array([r["m_eq"] + mass for r in rows]),
              np.array([r["xi"] for r in rows])]
    cuts = [mser_truncation(s) for s in series
            if np.all(np.isfinite(s)) and np.ptp(s) > 1e-9 * np.abs(s).max()]
    return max(cuts, default=0)
