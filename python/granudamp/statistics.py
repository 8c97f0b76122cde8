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

The start-up transient is cut with MSER (White 1997, the marginal standard
error rule): drop the first ``d`` cycles, where ``d <= N/2`` minimises
``sum_{k > d} (y_k - mean_d)^2 / (N - d)^2``.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["autocorrelation_time", "mean_error", "delta_series", "estimate_with_error",
           "mser_truncation", "C_WINDOW"]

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
