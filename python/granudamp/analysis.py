"""The paper's analysis (its Sect. 4, MODEL.md Sect. 5), one step further.

Over the last N whole excitation cycles:

* ``x = x_m - x_b``; ``X`` and ``A_m`` are the fundamental amplitudes of ``x``
  and ``xdd_m``; ``f_i = -(M + m_eq) xdd_m`` (paper Eq. 5).
* ``m_eq``: the Lissajous pattern of ``(f_i - K x)`` against ``x`` has no
  inclination, i.e. zero covariance over whole cycles, so
  ``M + m_eq = -K var(x) / cov(xdd_m, x)`` (the paper's Eq. 7 for harmonic signals).
* ``m_rel = m - m_eq``; ``W_f`` = loop area of ``f_i`` against ``x`` per cycle;
  ``C_eq = W_f / (pi w X^2)``; ``xi = C_eq / (2 sqrt((M + m_eq) K))`` (Eqs. 10-12).

Whole cycles for any sampling: each signal is fitted over the window, by linear
least squares, with a mean, a linear drift and harmonics 1..H of the excitation
frequency (H up to 20, below the Nyquist limit of the sampling).  Variances,
covariances and the loop area are then integrals of the fitted series over
whole periods, exact for any signal the series represents, whatever the
number of samples per period or the phase of the first sample.

Beyond the paper, :func:`analyze` splits the granular part of ``xi`` by
mechanism using the energy ledger of a simulation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Analysis", "analyze", "analyze_signals", "mean_cycle", "MECHANISMS",
           "STEADY_TOLERANCE"]

#: granular dissipation mechanisms of the energy ledger
MECHANISMS = ("normal_wall", "normal_granule", "friction_wall", "friction_granule")
#: relative change of the cycle amplitude over the analysed cycles below which a run is steady
STEADY_TOLERANCE = 0.01
MAX_HARMONICS = 20
DEFAULT_CYCLES = 10


@dataclass
class Steadiness:
    """Did the cycle amplitude of x stop drifting over the analysed cycles?

    ``drift`` is the change of the per-cycle amplitude over the analysed cycles
    from a straight-line fit, relative to the mean amplitude; ``drift_error``
    its standard error from the scatter about the line.  A granular damper's
    amplitude fluctuates from cycle to cycle even when its state is
    statistically stationary, so the run is steady when the trend is below
    ``tolerance`` or not significant (within two standard errors).
    ``fluctuation`` is the cycle-to-cycle scatter (standard deviation / mean).
    """

    steady: bool
    drift: float            #: fitted (last - first) / mean of the per-cycle amplitudes [-]
    tolerance: float        #: |drift| below this is steady whatever the scatter [-]
    amplitudes: np.ndarray  #: fundamental amplitude of x in each analysed cycle [m]
    drift_error: float = float("nan")   #: standard error of drift [-]
    fluctuation: float = float("nan")   #: std / mean of the per-cycle amplitudes [-]

    def __bool__(self) -> bool:
        return bool(self.steady)

    def __str__(self) -> str:
        word = "steady" if self.steady else "NOT steady"
        return (f"{word}: amplitude drift {100 * self.drift:+.1f} % +- "
                f"{100 * self.drift_error:.1f} % over the analysed cycles, "
                f"cycle-to-cycle scatter {100 * self.fluctuation:.1f} %")


@dataclass
class Analysis:
    """Equivalent added mass, relative motion mass and damping ratio (SI units)."""

    m_eq: float          #: equivalent added mass [kg] (as computed, may be < 0 or > total_mass)
    m_rel: float         #: relative motion mass m - m_eq [kg]
    xi: float            #: damping ratio, Eq. 12 [-]
    C_eq: float          #: equivalent viscous damping, Eq. 11 [N s/m]
    W_f: float           #: loop area of f_i against x, energy lost per cycle, Eq. 10 [J]
    X: float             #: amplitude of x = x_m - x_b (fundamental) [m]
    A_m: float           #: amplitude of xdd_m (fundamental) [m/s^2]
    omega: float         #: excitation circular frequency [rad/s]
    total_mass: float    #: m, total granular mass [kg]
    cycles_used: int     #: whole cycles analysed
    steady: Steadiness   #: steady-state check of the analysed cycles
    mass: float          #: M [kg]
    stiffness: float     #: K [N/m]
    theta: float = float("nan")  #: phase lead of f_i (i.e. of -xdd_m) over x, Eq. 7 [rad]
    harmonics: int = 1           #: harmonics used in the fit
    window: tuple = (0.0, 0.0)   #: analysed time window [s]
    #: t, x, xdd_m, f_i in the window; fit_x, fit_xdd_m: harmonic coefficients (cos_1, sin_1, ...)
    signals: dict = field(default_factory=dict, repr=False)
    # energy split, from a simulation's ledger (empty for measured signals)
    dissipation_per_cycle: dict = field(default_factory=dict)  #: [J] by mechanism
    xi_by_mechanism: dict = field(default_factory=dict)        #: [-], sums to xi
    xi_energy: float = float("nan")   #: xi from the ledger's input per cycle (check) [-]
    rotational_share: float = float("nan")  #: rotational / total granule kinetic energy [-]

    @property
    def drift(self) -> float:
        return self.steady.drift

    def table(self) -> list[tuple[str, float, str]]:
        rows = [("total_mass", self.total_mass, "kg"), ("m_eq", self.m_eq, "kg"),
                ("m_rel", self.m_rel, "kg"), ("xi", self.xi, "-"), ("C_eq", self.C_eq, "N s/m"),
                ("W_f", self.W_f, "J/cycle"), ("X", self.X, "m"), ("A_m", self.A_m, "m/s^2"),
                ("frequency", self.omega / (2 * np.pi), "Hz"), ("cycles_used", self.cycles_used, "-"),
                ("drift", self.steady.drift, "-"), ("drift_error", self.steady.drift_error, "-"),
                ("fluctuation", self.steady.fluctuation, "-")]
        for k, v in self.xi_by_mechanism.items():
            rows.append((f"xi[{k}]", v, "-"))
        if self.dissipation_per_cycle:
            rows.append(("xi_energy", self.xi_energy, "-"))
            rows.append(("rotational_share", self.rotational_share, "-"))
        return rows

    def __str__(self) -> str:
        lines = [f"{k:>26s} = {v:12.6g} {u}" for k, v, u in self.table()]
        lines.append(f"{'':>26s}   {self.steady}")
        return "\n".join(lines)


def analyze_signals(t, x_b, x_m, xdd_m, *, mass, stiffness, omega, total_mass,
                    cycles=None) -> Analysis:
    """Analyse measured or simulated signals (SI units) over the last whole cycles.

    t [s], x_b [m] base displacement, x_m [m] and xdd_m [m/s^2] of the primary
    mass; mass M [kg], stiffness K [N/m], omega [rad/s] the excitation circular
    frequency, total_mass m [kg] of granules; cycles: how many whole cycles at
    the end (default: the last 10, or all there are).
    """
    t = _array("t", t)
    arrays = {"x_b": _array("x_b", x_b), "x_m": _array("x_m", x_m), "xdd_m": _array("xdd_m", xdd_m)}
    for name, a in arrays.items():
        if a.shape != t.shape:
            raise ValueError(f"{name} has {a.size} samples but t has {t.size}")
    for name, v in (("mass", mass), ("stiffness", stiffness), ("omega", omega)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} is not allowed: it must be a finite number > 0")
    if not np.isfinite(total_mass):
        raise ValueError(f"total_mass = {total_mass!r} is not allowed: it must be finite")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing with at least two samples")

    period = 2 * np.pi / omega
    span = t[-1] - t[0]
    available = int(np.floor(span / period * (1 + 1e-12)))
    if available < 1:
        raise ValueError(f"the signals span {span:.6g} s, less than one excitation period "
                         f"({period:.6g} s): at least one whole cycle is needed")
    if cycles is None:
        n_cyc = min(DEFAULT_CYCLES, available)
    else:
        n_cyc = int(cycles)
        if n_cyc < 1 or n_cyc != cycles:
            raise ValueError(f"cycles = {cycles!r} is not allowed: it must be an integer >= 1")
        if n_cyc > available:
            raise ValueError(f"cycles = {n_cyc} is not allowed: the signals hold only "
                             f"{available} whole cycles")
    t1 = t[-1]
    t0 = t1 - n_cyc * period
    sel = t >= t0 - 1e-12 * period
    tw = t[sel]
    spc = tw.size / n_cyc  # samples per cycle
    H = int(min(MAX_HARMONICS, np.floor((spc - 1) / 2) - 1))
    if H < 1:
        raise ValueError(f"only {spc:.3g} samples per cycle: at least 5 are needed to fit "
                         "the fundamental")
    x = arrays["x_m"][sel] - arrays["x_b"][sel]
    acc = arrays["xdd_m"][sel]

    basis = _basis(tw, omega, H, t0, t1)
    cx = _fit(basis, x)
    ca = _fit(basis, acc)
    X = float(np.hypot(cx[2], cx[3]))
    A_m = float(np.hypot(ca[2], ca[3]))
    if not X > 0:
        raise ValueError("the relative displacement x = x_m - x_b has zero amplitude: "
                         "nothing to analyse")
    var_x = _cov(cx, cx)
    cov_ax = _cov(ca, cx)
    if cov_ax == 0:
        raise ValueError("xdd_m is uncorrelated with x: the equivalent mass is undefined")
    Mt = -stiffness * var_x / cov_ax          # M + m_eq
    m_eq = Mt - mass
    # loop area per cycle: closed integral of f_i dx = -(M + m_eq) * integral of xdd_m dx
    W_f = -Mt * _loop(ca, cx)
    C_eq = W_f / (np.pi * omega * X**2)
    xi = C_eq / (2 * np.sqrt(Mt * stiffness)) if Mt > 0 else float("nan")
    # Eq. 7: phase lead of f_i = -(M + m_eq) xdd_m over x; cos(theta) = K X / ((M + m_eq) A_m)
    phase_x = np.arctan2(cx[2], cx[3])        # x ~ X sin(w t + phase_x)
    phase_a = np.arctan2(-ca[2], -ca[3])      # -xdd_m ~ A sin(w t + phase_a)
    theta = float(np.mod(phase_a - phase_x + np.pi, 2 * np.pi) - np.pi)

    amps = np.array([_cycle_amplitude(tw, x, omega, t0 + k * period, t0 + (k + 1) * period)
                     for k in range(n_cyc)])
    steady = _steadiness(amps)
    return Analysis(m_eq=float(m_eq), m_rel=float(total_mass - m_eq), xi=float(xi),
                    C_eq=float(C_eq), W_f=float(W_f), X=X, A_m=A_m, omega=float(omega),
                    total_mass=float(total_mass), cycles_used=n_cyc, steady=steady,
                    mass=float(mass), stiffness=float(stiffness), theta=theta, harmonics=H,
                    window=(float(t0), float(t1)),
                    signals={"t": tw, "x": x, "xdd_m": acc, "f_i": -Mt * acc,
                             "fit_x": cx[2:], "fit_xdd_m": ca[2:]})


def mean_cycle(a: Analysis, points: int = 400):
    """One period of the fitted (cycle-averaged) x [m] and f_i [N]: the mean Lissajous loop."""
    tau = np.linspace(0, 2 * np.pi, points)
    def series(c):
        k = np.arange(1, len(c) // 2 + 1)[:, None]
        return (c[0::2, None] * np.cos(k * tau) + c[1::2, None] * np.sin(k * tau)).sum(axis=0)
    return series(a.signals["fit_x"]), -(a.mass + a.m_eq) * series(a.signals["fit_xdd_m"])


def analyze(result, cycles=None) -> Analysis:
    """Analyse a simulation :class:`~granudamp.Result`, with the energy split by mechanism.

    Identity (stated and tested): the primary damper's share of Eq. 12 is
    ``xi_C = C / (2 sqrt((M + m_eq) K))`` (its loop area is pi C w X^2 for
    harmonic x); the granular part ``xi - xi_C`` is split over the mechanisms
    in proportion to the energy each dissipates per cycle in the ledger, so
    ``xi_by_mechanism`` sums to ``xi`` exactly and its granular parts to
    ``xi - xi_C``.  ``xi_energy`` is the same damping ratio from the ledger's
    input work per cycle, ``W_in / (2 pi w X^2 sqrt((M + m_eq) K))``: it
    matches ``xi`` when the loop area and the ledger agree (steady state).
    """
    cfg, info = result.config, result.info
    a = analyze_signals(result.t, result.x_b, result.x_m, result.xdd_m,
                        mass=cfg.primary.mass, stiffness=cfg.primary.stiffness,
                        omega=info["omega"], total_mass=info["total_mass"], cycles=cycles)
    t0, t1 = a.window
    n_cyc = a.cycles_used
    e = result.energy
    per_cycle = {k: float(np.interp(t1, result.t, e[k]) - np.interp(t0, result.t, e[k])) / n_cyc
                 for k in ("input", "primary_damper", *MECHANISMS)}
    Mt = a.mass + a.m_eq
    denom = 2 * np.sqrt(Mt * a.stiffness) if Mt > 0 else float("nan")
    xi_C = cfg.primary.damping / denom
    granular = sum(per_cycle[k] for k in MECHANISMS)
    split = {"primary_damper": float(xi_C)}
    for k in MECHANISMS:
        split[k] = float((a.xi - xi_C) * per_cycle[k] / granular) if granular > 0 else 0.0
    a.dissipation_per_cycle = per_cycle
    a.xi_by_mechanism = split
    a.xi_energy = float(per_cycle["input"] / (np.pi * a.omega * a.X**2) / denom)
    sel = (result.t >= t0) & (result.t <= t1)
    ke_t = np.mean(e["kinetic_translation"][sel])
    ke_r = np.mean(e["kinetic_rotation"][sel])
    a.rotational_share = float(ke_r / (ke_t + ke_r)) if ke_t + ke_r > 0 else float("nan")
    return a


# ---------------------------------------------------------------- helpers

def _array(name, a) -> np.ndarray:
    a = np.asarray(a, dtype=float).ravel()
    if not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.isfinite(a))[0])
        raise ValueError(f"{name} holds a non-finite value (NaN or inf) at sample {bad}")
    return a


def _basis(t, omega, H, t0, t1):
    """Columns: 1, (t - t_mid)/T_window, cos(k w t), sin(k w t) for k = 1..H."""
    tau = (t - 0.5 * (t0 + t1)) / (t1 - t0)
    cols = [np.ones_like(t), tau]
    for k in range(1, H + 1):
        cols += [np.cos(k * omega * t), np.sin(k * omega * t)]
    return np.column_stack(cols)


def _fit(basis, y):
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return coef


def _cov(ca, cb):
    """Covariance over whole periods of the harmonic parts: sum (a_k b_k + c_k d_k) / 2."""
    return float(np.dot(ca[2:], cb[2:]) / 2)


def _loop(ca, cx):
    """Closed integral over one period of a dx, for a = sum p_k cos + q_k sin, x likewise.

    x' = sum k w (-a_k sin + b_k cos); the period integral is pi * sum k (p_k b_k - q_k a_k).
    """
    p, q = ca[2::2], ca[3::2]
    a, b = cx[2::2], cx[3::2]
    k = np.arange(1, len(p) + 1)
    return float(np.pi * np.sum(k * (p * b - q * a)))


def _steadiness(amps: np.ndarray) -> Steadiness:
    n = amps.size
    mean = float(np.mean(amps))
    fluct = float(np.std(amps) / mean) if n > 1 else float("nan")
    if n < 2:
        return Steadiness(False, float("nan"), STEADY_TOLERANCE, amps, float("nan"), fluct)
    k = np.arange(n, dtype=float)
    slope, icpt = np.polyfit(k, amps, 1)
    drift = float(slope * (n - 1) / mean)
    if n > 2:
        resid = amps - (slope * k + icpt)
        se = np.sqrt(np.sum(resid**2) / (n - 2) / np.sum((k - k.mean()) ** 2))
        err = float(se * (n - 1) / mean)
    else:
        err = float("nan")
    bound = STEADY_TOLERANCE if not np.isfinite(err) else max(STEADY_TOLERANCE, 2 * err)
    return Steadiness(bool(abs(drift) <= bound), drift, STEADY_TOLERANCE, amps, err, fluct)


def _cycle_amplitude(t, x, omega, ta, tb):
    sel = (t >= ta - 1e-9 * (tb - ta)) & (t <= tb + 1e-9 * (tb - ta))
    if sel.sum() < 4:
        return float("nan")
    B = np.column_stack([np.ones(sel.sum()), np.cos(omega * t[sel]), np.sin(omega * t[sel])])
    c = _fit(B, x[sel])
    return float(np.hypot(c[1], c[2]))
