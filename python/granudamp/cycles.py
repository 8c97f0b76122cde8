"""Whole excitation cycles: the per-cycle harmonic fits every analysis is built on.

Each whole cycle of a pair of signals is fitted by linear least squares with a
mean, a linear drift and harmonics 1..H of the excitation frequency (H up to
20, at least two samples per coefficient).  Variances, covariances, loop areas
and fundamentals of a cycle are then integrals of its fitted series over the
period, exact for any signal the series represents, whatever the number of
samples per period or the phase of the first sample.  Used by the paper's
analysis (:mod:`granudamp.analysis`) and by the prescribed-drive analysis
(:mod:`granudamp.apparent_mass`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .statistics import autocorrelation_time

__all__ = ["cycle_table", "steadiness", "Steadiness", "as_signal", "COLUMNS", "MECHANISMS",
           "STEADY_TOLERANCE", "MAX_HARMONICS"]

#: granular dissipation mechanisms of the energy ledger
MECHANISMS = ("normal_wall", "normal_granule", "friction_wall", "friction_granule")
#: relative change of the cycle amplitude over the analysed cycles below which a run is steady
STEADY_TOLERANCE = 0.01
MAX_HARMONICS = 20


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

    Attributes
    ----------
    steady : bool
        True when the trend is below ``tolerance`` or within two standard errors of zero.
    drift : float
        Fitted (last - first) / mean of the per-cycle amplitudes [-].
    tolerance : float
        ``|drift|`` below this is steady whatever the scatter [-].
    amplitudes : numpy.ndarray
        Fundamental amplitude of ``x`` in each analysed cycle [m].
    drift_error : float
        One standard error of ``drift`` [-].
    fluctuation : float
        Standard deviation over mean of the per-cycle amplitudes [-].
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



def as_signal(name, a) -> np.ndarray:
    a = np.asarray(a, dtype=float).ravel()
    if not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.isfinite(a))[0])
        raise ValueError(f"{name} holds a non-finite value (NaN or inf) at sample {bad}")
    return a


#: columns of the per-cycle table of `cycle_table`: var(x), cov(xdd_m, x), closed integral of xdd_m dx,
#: |fundamental of x|^2, |fundamental of xdd_m|^2, and the two fundamentals (cos, sin)
COLUMNS = {"V": 0, "Q": 1, "L": 2, "P": 3, "A": 4, "xc": 5, "xs": 6, "ac": 7, "as": 8}


def cycle_table(t, x, acc, omega, t0, n_cyc):
    """Fit each whole cycle with a mean, a drift and harmonics 1..H; one row per cycle.

    H is the same for every cycle: the most harmonics for which the fit of the
    sparsest cycle has at least twice as many samples as coefficients.
    """
    period = 2 * np.pi / omega
    edges = t0 + period * np.arange(n_cyc + 1)
    eps = 1e-9 * period
    lo = np.searchsorted(t, edges[:-1] - eps, side="left")
    hi = np.searchsorted(t, edges[1:] + eps, side="right")
    n_min = int((hi - lo).min())
    H = int(min(MAX_HARMONICS, np.floor((n_min / 2 - 2) / 2)))
    if H < 1:
        raise ValueError(f"only {n_min} samples in a cycle: at least 8 are needed to fit "
                         "the fundamental of every cycle")
    k = np.arange(1, H + 1)
    table = np.empty((n_cyc, len(COLUMNS)))
    cx_all = np.empty((n_cyc, 2 * H))
    ca_all = np.empty((n_cyc, 2 * H))
    for c in range(n_cyc):
        tc = t[lo[c]:hi[c]]
        tau = (tc - 0.5 * (edges[c] + edges[c + 1])) / period
        ph = omega * np.outer(tc, k)
        basis = np.column_stack([np.ones_like(tc), tau, np.cos(ph), np.sin(ph)])
        coef, *_ = np.linalg.lstsq(basis, np.column_stack([x[lo[c]:hi[c]], acc[lo[c]:hi[c]]]),
                                   rcond=None)
        px, qx = coef[2:2 + H, 0], coef[2 + H:, 0]     # x ~ sum px cos + qx sin
        pa, qa = coef[2:2 + H, 1], coef[2 + H:, 1]
        table[c] = [np.dot(px, px) / 2 + np.dot(qx, qx) / 2,          # var(x) over the cycle
                    np.dot(pa, px) / 2 + np.dot(qa, qx) / 2,          # cov(xdd_m, x)
                    np.pi * np.sum(k * (pa * qx - qa * px)),          # closed integral xdd_m dx
                    px[0] ** 2 + qx[0] ** 2, pa[0] ** 2 + qa[0] ** 2,
                    px[0], qx[0], pa[0], qa[0]]
        cx_all[c, 0::2], cx_all[c, 1::2] = px, qx
        ca_all[c, 0::2], ca_all[c, 1::2] = pa, qa
    return table, cx_all, ca_all, H


def steadiness(amps: np.ndarray) -> Steadiness:
    """Is the per-cycle amplitude `amps` free of a significant trend?  (See Steadiness.)"""
    n = amps.size
    mean = float(np.mean(amps))
    if n > 1 and not np.any(amps):          # nothing moves: steady, trivially
        return Steadiness(True, 0.0, STEADY_TOLERANCE, amps, 0.0, 0.0)
    fluct = float(np.std(amps) / mean) if n > 1 else float("nan")
    if n < 2:
        return Steadiness(False, float("nan"), STEADY_TOLERANCE, amps, float("nan"), fluct)
    k = np.arange(n, dtype=float)
    slope, icpt = np.polyfit(k, amps, 1)
    drift = float(slope * (n - 1) / mean)
    if n > 2:   # the slope's standard error, widened by the residuals' correlation time
        resid = amps - (slope * k + icpt)
        se = np.sqrt(np.sum(resid**2) / (n - 2) / np.sum((k - k.mean()) ** 2))
        err = float(se * np.sqrt(autocorrelation_time(resid)) * (n - 1) / mean)
    else:
        err = float("nan")
    bound = STEADY_TOLERANCE if not np.isfinite(err) else max(STEADY_TOLERANCE, 2 * err)
    return Steadiness(bool(abs(drift) <= bound), drift, STEADY_TOLERANCE, amps, err, fluct)
