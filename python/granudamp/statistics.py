"""Honest error bars for means over correlated cycles of a granular bed.

A granular bed is chaotic: its cycles scatter, and successive cycles are
correlated over several periods (the bed remembers its arrangement).  Every
estimate of :mod:`granudamp.analysis` is a smooth function ``g`` of the means
of per-cycle quantities ``q_k`` (one row per whole excitation cycle).  Its
standard error comes in three steps, each a textbook method:

1. **Delta method.**  ``u_k = grad g(q_mean) . (q_k - q_mean)`` is the
   per-cycle series whose mean carries the first-order fluctuation of ``g``.
2. **Batch length from the data.**  The integrated autocorrelation time of
   ``u`` with Sokal's automatic window, ``tau = 1 + 2 sum_{t=1..W} rho(t)``
   with ``W`` the smallest lag ``>= C_WINDOW * tau(W)`` (Sokal 1997; emcee
   does the same), sets the batch length ``b = max(sqrt(N), C_WINDOW tau)``.
3. **Overlapping batch means** (Meketon & Schmeiser 1984) of length ``b``
   give the variance of the mean.

The Monte Carlo test ``tests/test_statistics.py`` checks on synthetic records
whose parameters wander over several cycles that these errors match the
scatter of the estimates across independent records.

Independent runs (replicas) of one case are pooled by :func:`pool_replicas`
(a random-effects combination, see there): a bed keeps one arrangement for
longer than a run, so the scatter between runs can exceed their errors within.

The start-up transient is cut with MSER (White 1997, the marginal standard
error rule): drop the first ``d`` cycles, where ``d <= N/2`` minimises
``sum_{k > d} (y_k - mean_d)^2 / (N - d)^2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

from .progress import counted
import numpy as np

__all__ = ["autocorrelation_time", "mean_error", "delta_series", "estimate_with_error",
           "mser_truncation", "C_WINDOW", "Pooled", "pool_replicas", "pool_estimates",
           "MIN_REPLICAS_BETWEEN", "Trend", "trend"]

#: Sokal's window constant: sum the autocorrelation out to C_WINDOW * tau
C_WINDOW = 5.0


def autocorrelation_time(u) -> float:
    """Integrated autocorrelation time of the series `u` (in samples, >= 1)."""
    u = np.asarray(u, dtype=float)
    n = u.size
    if n < 4:
        return 1.0
    d = u - u.mean()
    var = float(np.dot(d, d))
    if var == 0.0:
        return 1.0
    f = np.fft.rfft(d, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n] / var   # rho(0..n-1), rho(0) = 1
    taus = 2.0 * np.cumsum(acf) - 1.0               # tau(W) = 1 + 2 sum_{t=1..W} rho(t)
    lags = np.arange(n)
    ok = lags >= C_WINDOW * taus
    w = int(np.argmax(ok)) if ok.any() else n - 1
    return float(min(max(taus[w], 1.0), n / 2.0))


def mean_error(u) -> tuple[float, float]:
    """(standard error of the mean of `u`, cycles per independent sample) under correlation.

    Overlapping batch means (Meketon & Schmeiser 1984) with the batch length
    chosen from the data: ``b = max(sqrt(N), C_WINDOW * tau)``, ``tau`` the
    integrated autocorrelation time, at most N/4.  Batches much longer than
    the correlation time are nearly independent, so the estimate stays honest
    when ``tau`` is underestimated on a short record (slow wander that the
    autocorrelation window cuts off) and when successive cycles anticorrelate.
    The second value, ``N se^2 / s^2``, is the effective correlation time.
    """
    u = np.asarray(u, dtype=float)
    n = u.size
    if n < 2:
        return float("nan"), float("nan")
    s2 = float(np.var(u, ddof=1))
    if s2 == 0.0:
        return 0.0, 1.0
    b = int(min(max(np.ceil(np.sqrt(n)), np.ceil(C_WINDOW * autocorrelation_time(u))), n // 4))
    b = max(b, 1)
    c = np.concatenate([[0.0], np.cumsum(u - u.mean())])
    batch = (c[b:] - c[:-b]) / b                    # means of the N - b + 1 overlapping batches
    sigma2 = n * b / ((n - b) * (n - b + 1)) * float(np.sum(batch**2)) if b > 1 else s2
    se = float(np.sqrt(sigma2 / n))
    return se, float(sigma2 / s2)


@dataclass(frozen=True)
class Trend:
    """A straight line fitted to a correlated series against its index, with the
    slope's standard error and the degrees of freedom of that error (see
    :func:`trend`)."""

    slope: float        #: fitted change per sample [units of the series]
    error: float        #: standard error of the slope under correlation (nan: n < 3)
    dof: float          #: degrees of freedom of `error` (for a Student-t bound)


def trend(u) -> Trend:
    """The least-squares slope of `u` against its index and its honest standard error.

    The residuals ``r`` about the fitted line carry the noise without the trend (a
    real trend does not lengthen their correlation time, as it would that of ``u``).
    Their long-run variance ``s^2 tau`` comes from overlapping batch means of ``r``
    (Meketon & Schmeiser 1984) of length ``b = C_WINDOW tau(r)`` (at most N/4),
    divided by what those batch means give on white noise of unit variance once a
    fitted line is removed, ``tr(B (I - H) B')`` (``B`` the batch-mean matrix, ``H``
    the line's hat matrix), so that the variance is unbiased on white noise.  The
    slope's variance is that long-run variance over ``sum (k - kbar)^2``.  The error
    has ``1.5 (N/b - 1) - 1`` degrees of freedom (those of overlapping batch means,
    less the slope's; at least 1, and N - 2 for batches of one): a bound with Student's
    t quantile holds its level when the error is itself uncertain (a few correlation times in the record; the fixed-b view
    of Kiefer & Vogelsang 2005).  Rates measured on stationary AR(1) records with a
    95 % two-sided bound: 5-7 % false alarms from 15 correlation times up, where the
    residuals' integrated autocorrelation time with a factor 2 gave 9-25 %.
    """
    u = np.asarray(u, dtype=float)
    n = u.size
    if n < 2 or not np.all(np.isfinite(u)):
        return Trend(float("nan"), float("nan"), float("nan"))
    k = np.arange(n, dtype=float)
    kc = k - k.mean()
    sxx = float(np.dot(kc, kc))                     # n (n^2 - 1) / 12
    slope = float(np.dot(kc, u - u.mean()) / sxx)
    if n < 3:
        return Trend(slope, float("nan"), float("nan"))
    r = u - u.mean() - slope * kc
    b = int(max(min(np.ceil(C_WINDOW * autocorrelation_time(r)), n // 4), 1))
    c = np.concatenate([[0.0], np.cumsum(r)])
    batch = (c[b:] - c[:-b]) / b                    # the n - b + 1 overlapping batch means
    m = n - b + 1
    centre = np.arange(m) + (b - 1) / 2.0 - (n - 1) / 2.0   # each batch's mean of k - kbar
    white = m / b - m / n - float(np.dot(centre, centre)) / sxx
    long_run = float(np.dot(batch, batch)) / white
    # batches of one are the residuals themselves: n - 2 degrees of freedom
    dof = n - 2.0 if b == 1 else max(1.5 * (n / b - 1) - 1, 1.0)
    return Trend(slope, float(np.sqrt(long_run / sxx)), float(dof))


def delta_series(g: Callable[[np.ndarray], float], q: np.ndarray) -> np.ndarray:
    """Per-row linearisation ``grad g(q_mean) . (q_k - q_mean)`` (central differences)."""
    q = np.asarray(q, dtype=float)
    qm = q.mean(axis=0)
    scale = np.maximum(np.abs(qm), np.abs(q).max(axis=0))
    grad = np.zeros(qm.size)
    for j in range(qm.size):
        h = 1e-6 * scale[j] if scale[j] > 0 else 1e-12
        up, dn = qm.copy(), qm.copy()
        up[j] += h
        dn[j] -= h
        grad[j] = (g(up) - g(dn)) / (2 * h)
    return (q - qm) @ grad


def estimate_with_error(g: Callable[[np.ndarray], float], q: np.ndarray):
    """(g(mean of rows of q), its standard error, the autocorrelation time of its series)."""
    value = float(g(np.asarray(q, dtype=float).mean(axis=0)))
    if not np.isfinite(value) or len(q) < 2:
        return value, float("nan"), float("nan")
    se, tau = mean_error(delta_series(g, q))
    return value, se, tau


def mser_truncation(y, max_fraction: float = 0.5) -> int:
    """How many leading entries of `y` are transient (MSER; at most max_fraction of them)."""
    y = np.asarray(y, dtype=float)
    n = y.size
    if n < 4:
        return 0
    dmax = int(np.floor(max_fraction * n))
    best, best_d = np.inf, 0
    # suffix sums give every tail's mean and squared deviation at once
    rev = y[::-1]
    s1 = np.cumsum(rev)[::-1]
    s2 = np.cumsum(rev**2)[::-1]
    for d in range(dmax + 1):
        m = n - d
        ss = s2[d] - s1[d] ** 2 / m
        crit = ss / m**2
        if crit < best * (1 - 1e-12):
            best, best_d = crit, d
    return best_d


#: fewest runs whose scatter estimates the between-run variance with some confidence
MIN_REPLICAS_BETWEEN = 3


@dataclass
class Pooled:
    """One estimate pooled over independent runs of a case, with its error budget.

    ``error`` covers the scatter within each run and between the runs;
    ``within_error`` is what the within-run errors alone would give (the
    inverse-variance combination), ``between_sd`` the standard deviation of the
    runs' own means about the common value beyond their within-run errors
    (tau of the random-effects model; 0 when the runs agree within their errors).
    Units are those of the estimate.
    """

    value: float
    error: float
    within_error: float
    between_sd: float
    replicas: int
    weights: np.ndarray     #: relative weight of each run in ``value`` (sums to 1) [-]
    note: str = ""          #: one line when the error may be unreliable, else ''

    @property
    def ratio(self) -> float:
        """error / within_error [-]: how much the between-run scatter adds."""
        return float(self.error / self.within_error) if self.within_error > 0 else float("nan")


def pool_replicas(values: Sequence[float], errors: Sequence[float]) -> Pooled:
    """Pool the estimates `values` of R independent runs with standard errors `errors`.

    The random-effects model ``theta_r = mu + b_r + e_r``: ``e_r`` the run's own
    error (variance ``s_r^2``, from within the run), ``b_r`` its arrangement's offset
    (variance ``tau^2``, the same for every run).  ``tau^2`` is the
    DerSimonian-Laird moment estimate ``max(0, (Q - (R - 1)) / (S1 - S2 / S1))``,
    ``Q = sum w_r (theta_r - theta_w)^2``, ``w_r = 1 / s_r^2``, ``S1 = sum w_r``,
    ``S2 = sum w_r^2``; the pooled value is ``sum w*_r theta_r / sum w*_r`` with
    ``w*_r = 1 / (s_r^2 + tau^2)``.  Its error is the modified Knapp-Hartung one,
    ``sqrt(max(1, q) / sum w*_r)`` with ``q = sum w*_r (theta_r - mu)^2 / (R - 1)``:
    the larger of the model's error and the runs' observed scatter about their mean,
    so it is never below what the errors within the runs say (Roever, Knapp & Friede
    2015).  With fewer than :data:`MIN_REPLICAS_BETWEEN` runs ``note`` says that the
    between-run variance is not (R = 1) or barely (R = 2) estimated.
    """
    theta = np.asarray(values, dtype=float).ravel()
    s = np.asarray(errors, dtype=float).ravel()
    if theta.size == 0 or theta.size != s.size:
        raise ValueError(f"pool_replicas needs one error per value, got "
                         f"{counted(theta.size, 'value')} and {counted(s.size, 'error')}")
    R = theta.size
    if R == 1:
        return Pooled(float(theta[0]), float(s[0]), float(s[0]), float("nan"), 1, np.ones(1),
                      "one run: its error covers the scatter within it, not between "
                      "arrangements (use replicas >= 3)")
    ok = np.isfinite(theta)
    if not ok.all():
        raise ValueError(f"pool_replicas: {counted((~ok).sum(), 'run')} "
                         f"({np.flatnonzero(~ok).tolist()}) with a non-finite estimate")
    if np.all(theta == theta[0]) and np.all(s == 0):      # exact and equal (e.g. zero)
        return Pooled(float(theta[0]), 0.0, 0.0, 0.0, R, np.full(R, 1.0 / R))
    if not np.all(np.isfinite(s) & (s >= 0)) or not np.any(s > 0):
        # no usable within-run error: the runs' scatter is all there is
        mu = float(theta.mean())
        err = float(theta.std(ddof=1) / np.sqrt(R))
        return Pooled(mu, err, float("nan"), float(theta.std(ddof=1)), R, np.full(R, 1.0 / R),
                      "no within-run error: the error is the runs' scatter alone")
    s = np.maximum(s, 1e-3 * float(s.max()))      # a run with no scatter does not take all
    w = 1.0 / s**2
    S1, S2 = float(w.sum()), float((w**2).sum())
    theta_w = float(np.dot(w, theta) / S1)
    Q = float(np.dot(w, (theta - theta_w) ** 2))
    denom = S1 - S2 / S1
    if denom > 1e-9 * S1:
        tau2 = max(0.0, (Q - (R - 1)) / denom)
    else:                                  # one weight dominates: unweighted moments
        tau2 = max(0.0, float(np.var(theta, ddof=1) - np.mean(s**2)))
    ws = 1.0 / (s**2 + tau2)
    mu = float(np.dot(ws, theta) / ws.sum())
    q = float(np.dot(ws, (theta - mu) ** 2) / (R - 1))
    err = float(np.sqrt(max(1.0, q) / ws.sum()))
    note = ""
    if R < MIN_REPLICAS_BETWEEN:
        note = (f"{counted(R, 'run')}: the between-run variance rests on "
                f"{counted(R - 1, 'degree of freedom', 'degrees of freedom')}, "
                "so the pooled error is itself uncertain by a factor of about 2 "
                f"(use replicas >= {MIN_REPLICAS_BETWEEN})")
    return Pooled(mu, err, float(1.0 / np.sqrt(S1)), float(np.sqrt(tau2)), R,
                  ws / ws.sum(), note)


def pool_estimates(g: Callable[[np.ndarray], float], tables: Sequence[np.ndarray]) -> Pooled:
    """Pool a smooth function `g` of cycle means over R runs, each a per-cycle table.

    Each run gives ``g(its cycle means)`` and its error (:func:`estimate_with_error`);
    :func:`pool_replicas` gives the weights and the error; the pooled value is `g` of
    the weighted mean of the runs' cycle means, so a ratio (m_eq, xi) is the ratio of
    pooled means, not a mean of ratios (no bias of order 1/cycles from averaging
    ratios).  To first order in the runs' deviations the two agree, so the error holds.
    """
    tables = [np.asarray(t, dtype=float) for t in tables]
    est = [estimate_with_error(g, t) for t in tables]
    pooled = pool_replicas([e[0] for e in est], [e[1] for e in est])
    if len(tables) > 1:
        means = np.array([t.mean(axis=0) for t in tables])
        value = float(g(pooled.weights @ means))
        if np.isfinite(value):
            pooled.value = value
    return pooled
