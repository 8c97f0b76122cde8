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

from scipy.stats import t as student_t

from .progress import counted
from .statistics import trend

__all__ = ["cycle_table", "steadiness", "Steadiness", "as_signal", "COLUMNS", "MECHANISMS",
           "STEADY_TOLERANCE", "MAX_HARMONICS"]

#: granular dissipation mechanisms of the energy ledger
MECHANISMS = ("normal_wall", "normal_granule", "friction_wall", "friction_granule")
#: relative change of the cycle amplitude over the analysed cycles below which a run is steady
STEADY_TOLERANCE = 0.01
#: one-sided quantile of the steady test's bound on a significant drift (two-sided 95 %)
STEADY_LEVEL = 0.975
MAX_HARMONICS = 20


@dataclass
class Steadiness:
    """Did the cycle amplitude of x stop drifting over the analysed cycles?

    ``drift`` is the change of the per-cycle amplitude over the analysed cycles
    from a straight-line fit, relative to the mean amplitude; ``drift_error``
    its standard error from the scatter about the line.  A granular damper's
    amplitude fluctuates from cycle to cycle even when its state is
    statistically stationary, so the run is steady when the trend is below
    ``tolerance`` or not significant: within ``t drift_error``, ``t`` the two-sided
    95 % quantile of Student's t with the error's degrees of freedom
    (:func:`granudamp.statistics.trend`; about 2 on a long record).
    ``fluctuation`` is the cycle-to-cycle scatter (standard deviation / mean).

    Attributes
    ----------
    steady : bool
        True when the trend is below ``tolerance`` or within its 95 % bound of zero.
    drift : float
        Fitted (last - first) / mean of the per-cycle amplitudes [-].
    tolerance : float
        ``|drift|`` below this is steady whatever the scatter [-].
    amplitudes : numpy.ndarray
        Fundamental amplitude of ``x`` in each analysed cycle [m].
    drift_error : float
        One standard error of ``drift``, honest for correlated cycles [-].
    fluctuation : float
        Standard deviation over mean of the per-cycle amplitudes [-].
    bound : float
        The largest ``|drift|`` that is steady: ``tolerance``, or the 95 % bound of a
        drift the scatter explains where that is larger [-].
    """

    steady: bool
    drift: float            #: fitted (last - first) / mean of the per-cycle amplitudes [-]
    tolerance: float        #: |drift| below this is steady whatever the scatter [-]
    amplitudes: np.ndarray  #: fundamental amplitude of x in each analysed cycle [m]
    drift_error: float = float("nan")   #: standard error of drift [-]
    fluctuation: float = float("nan")   #: std / mean of the per-cycle amplitudes [-]
    bound: float = float("nan")         #: the largest |drift| that is steady [-]

    def __bool__(self) -> bool:
        return bool(self.steady)

    def __str__(self) -> str:
        word = "steady" if self.steady else "NOT steady"
        within = (f" (steady within {100 * self.bound:.1f} %)" if np.isfinite(self.bound)
                  else "")
        return (f"{word}: amplitude drift {100 * self.drift:+.1f} % +- "
                f"{100 * self.drift_error:.1f} % over the analysed cycles{within}, "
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
    Evenly spaced samples (a simulation's) take a shortcut with the same fits: the
    samples of a cycle are its first sample's time plus 0, dt, 2 dt, ..., so its basis
    spans the same space as that of any other cycle with as many samples, and its
    harmonic coefficients are those of one least-squares solution per sample count,
    each pair turned by the phase k w t of the cycle's first sample.
    """
    period = 2 * np.pi / omega
    edges = t0 + period * np.arange(n_cyc + 1)
    eps = 1e-9 * period
    lo = np.searchsorted(t, edges[:-1] - eps, side="left")
    hi = np.searchsorted(t, edges[1:] + eps, side="right")
    n_min = int((hi - lo).min())
    H = int(min(MAX_HARMONICS, np.floor((n_min / 2 - 2) / 2)))
    if H < 1:
        raise ValueError(f"only {counted(n_min, 'sample')} in a cycle: at least 8 are needed to fit "
                         "the fundamental of every cycle")
    k = np.arange(1, H + 1)
    even, dt = _evenly_spaced(t, lo, hi)
    px, qx, pa, qa = (np.empty((n_cyc, H)) for _ in range(4))
    for which, fit in ((even, _harmonics_even), (~even, _harmonics_lstsq)):
        if which.any():
            c = np.flatnonzero(which)
            parts = fit(t, x, acc, omega, edges[c], edges[c + 1], lo[c], hi[c], k, period, dt)
            for whole, part in zip((px, qx, pa, qa), parts):
                whole[c] = part
    table = np.column_stack([
        np.sum(px * px + qx * qx, axis=1) / 2,            # var(x) over the cycle
        np.sum(pa * px + qa * qx, axis=1) / 2,            # cov(xdd_m, x)
        np.pi * np.sum(k * (pa * qx - qa * px), axis=1),  # closed integral xdd_m dx
        px[:, 0] ** 2 + qx[:, 0] ** 2, pa[:, 0] ** 2 + qa[:, 0] ** 2,
        px[:, 0], qx[:, 0], pa[:, 0], qa[:, 0]])
    cx_all = np.empty((n_cyc, 2 * H))
    ca_all = np.empty((n_cyc, 2 * H))
    cx_all[:, 0::2], cx_all[:, 1::2] = px, qx
    ca_all[:, 0::2], ca_all[:, 1::2] = pa, qa
    return table, cx_all, ca_all, H


def _basis(tc, centre, omega, k, period):
    """A cycle's least-squares basis at times tc: 1, (t - centre)/T, cos k w t, sin k w t."""
    tau = (tc - centre) / period
    ph = omega * np.outer(tc, k)
    return np.column_stack([np.ones_like(tc), tau, np.cos(ph), np.sin(ph)])


def _harmonics_lstsq(t, x, acc, omega, start, end, lo, hi, k, period, dt=None):
    """(px, qx, pa, qa) [cycle, harmonic]: cos and sin coefficients of x and acc, one
    least-squares fit per cycle (from `start` to `end`, samples lo:hi)."""
    H = k.size
    out = np.empty((4, lo.size, H))
    for c in range(lo.size):
        tc = t[lo[c]:hi[c]]
        basis = _basis(tc, 0.5 * (start[c] + end[c]), omega, k, period)
        coef, *_ = np.linalg.lstsq(basis, np.column_stack([x[lo[c]:hi[c]], acc[lo[c]:hi[c]]]),
                                   rcond=None)
        out[:, c] = coef[2:2 + H, 0], coef[2 + H:, 0], coef[2:2 + H, 1], coef[2 + H:, 1]
    return tuple(out)


def _evenly_spaced(t, lo, hi):
    """(which cycles have evenly spaced samples, their interval [s]): the median interval
    of the samples the cycles use, and a cycle is even when each of its intervals is that
    one to 1e-9 of it (a simulation's last sample, off its grid, makes its cycle uneven)."""
    a, b = int(lo.min()), int(hi.max())
    d = np.diff(t[a:b])
    if d.size == 0:
        return np.zeros(lo.size, dtype=bool), float("nan")
    dt = float(np.median(d))
    off = np.concatenate([[0], np.cumsum(np.abs(d - dt) > 1e-9 * abs(dt))])
    # intervals t[j+1] - t[j] for j in lo..hi-2 are d[j - a]; a cycle is even if none is off
    bad = off[hi - 1 - a] - off[lo - a]
    return (bad == 0) & (hi - lo >= 2), dt


def _harmonics_even(t, x, acc, omega, start, end, lo, hi, k, period, dt):
    """_harmonics_lstsq for evenly spaced samples.  With t_j = s + j dt (s the cycle's
    first sample), cos k w t_j = cos(k w s) cos(k w j dt) - sin(k w s) sin(k w j dt), and
    (t_j - centre)/T is a mean plus a multiple of j: the cycle's basis is the basis at
    s = 0, centre = 0 times an invertible matrix, block-diagonal with the rotation by
    k w s in each harmonic's pair.  So the coefficients of the fit at s = 0 (one
    least-squares solution per sample count), turned back by k w s, are the cycle's."""
    H = k.size
    counts = hi - lo
    px, qx, pa, qa = (np.empty((lo.size, H)) for _ in range(4))
    for n in np.unique(counts):
        cyc = np.flatnonzero(counts == n)
        tj = dt * np.arange(n)
        q, r = np.linalg.qr(_basis(tj, 0.0, omega, k, period))
        solve = np.linalg.solve(r, q.T)[2:]      # least squares (QR, not SVD): (2H, n)
        idx = lo[cyc, None] + np.arange(n)
        # plain loops, not BLAS: its threads would outnumber the cores in a sweep's workers
        bx = np.einsum("gn,pn->gp", x[idx], solve)                        # (G, 2H)
        ba = np.einsum("gn,pn->gp", acc[idx], solve)
        ph = omega * np.outer(t[lo[cyc]], k)
        C, S = np.cos(ph), np.sin(ph)
        for b, (p, q) in ((bx, (px, qx)), (ba, (pa, qa))):
            bc, bs = b[:, :H], b[:, H:]
            p[cyc] = C * bc - S * bs
            q[cyc] = S * bc + C * bs
    return px, qx, pa, qa


def steadiness(amps: np.ndarray) -> Steadiness:
    """Is the per-cycle amplitude `amps` free of a significant trend?  (See Steadiness.)"""
    n = amps.size
    mean = float(np.mean(amps))
    if n > 1 and not np.any(amps):          # nothing moves: steady, trivially
        return Steadiness(True, 0.0, STEADY_TOLERANCE, amps, 0.0, 0.0, STEADY_TOLERANCE)
    fluct = float(np.std(amps) / mean) if n > 1 else float("nan")
    if n < 2:
        return Steadiness(False, float("nan"), STEADY_TOLERANCE, amps, float("nan"), fluct)
    fit = trend(amps)         # the slope's error honest for correlated cycles
    drift = float(fit.slope * (n - 1) / mean)
    err = float(fit.error * (n - 1) / mean)
    bound = (STEADY_TOLERANCE if not np.isfinite(err) else
             max(STEADY_TOLERANCE, float(student_t.ppf(STEADY_LEVEL, fit.dof)) * err))
    return Steadiness(bool(abs(drift) <= bound), drift, STEADY_TOLERANCE, amps, err, fluct,
                      bound)
