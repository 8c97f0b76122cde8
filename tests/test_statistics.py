"""Error bars that mean what they say: Monte Carlo calibration on wandering records.

A granular bed's cycles scatter and are correlated over several cycles.  The
synthetic records here have the same character: the attached mass, the
damping and the amplitude of a linear system wander as AR(1) processes with a
correlation time of several cycles.  Over many independent records, the
standard errors that the analysis reports must match the scatter of its
estimates (and the naive i.i.d. error, which ignores the correlation, must not).
"""

import numpy as np
import pytest

from granudamp.analysis import analyze_signals
from granudamp.statistics import autocorrelation_time, mean_error, mser_truncation

M, K = 20.0, 7.1e5
W = 2 * np.pi * 27.0


def ar1(rng, n, tau_c):
    """Stationary AR(1) with unit variance and correlation time tau_c (rho = exp(-1/tau_c))."""
    rho = np.exp(-1.0 / tau_c)
    z = np.empty(n)
    z[0] = rng.standard_normal()
    for k in range(1, n):
        z[k] = rho * z[k - 1] + np.sqrt(1 - rho**2) * rng.standard_normal()
    return z


def wandering_record(rng, cycles, tau_c, spc=40):
    """x, xdd_m of M + m_a(t), C(t) with m_a, C, amplitude and phase wandering over cycles."""
    T = 2 * np.pi / W
    t = np.arange(int(cycles * spc) + 1) * T / spc
    centres = (np.arange(cycles + 2) - 0.5) * T
    z = [np.interp(t, centres, ar1(rng, cycles + 2, tau_c)) for _ in range(4)]
    m_a = 2.0 + 1.0 * z[0]
    C = 150.0 * (1 + 0.3 * z[1])
    X = 2e-4 * (1 + 0.1 * z[2])
    phase = W * t + 0.1 * z[3]
    x = X * np.sin(phase)
    xd = X * W * np.cos(phase)
    xddm = -(K * x + C * xd) / (M + m_a)
    xb = -(1.0 / W**2) * np.sin(W * t)
    noise = 0.005 * rng.standard_normal((2, t.size))
    return t, xb, x + xb + noise[0] * 2e-4, xddm * (1 + 0 * t) + noise[1] * np.abs(xddm).max()


@pytest.mark.slow
def test_reported_errors_match_the_scatter_of_the_estimates_under_correlation():
    rng = np.random.default_rng(20261214)
    records, cycles, tau_c = 200, 150, 3.0     # tau_int of the AR(1) = (1 + rho)/(1 - rho) = 6.1
    est = {"m_eq": [], "xi": []}
    err = {"m_eq": [], "xi": []}
    for _ in range(records):
        a = analyze_signals(*wandering_record(rng, cycles, tau_c), mass=M, stiffness=K, omega=W,
                            total_mass=5.0, cycles=cycles)
        for k in est:
            est[k].append(getattr(a, k))
            err[k].append(getattr(a, f"{k}_error"))
    for k in est:
        e, s = np.array(est[k]), np.array(err[k])
        scatter = np.std(e, ddof=1)
        ratio = scatter / np.sqrt(np.mean(s**2))
        # 200 records: the scatter itself is known to +-5 %; the errors must be honest to +-20 %
        assert 0.8 < ratio < 1.25, (k, ratio)
        # +-2 errors cover less than 95 %: the error is itself estimated from about N/b = 5
        # independent batches, and Student's t with 4 degrees of freedom covers 88 % at 2
        covered = np.mean(np.abs(e - e.mean()) <= 2 * s)
        assert 0.84 <= covered <= 0.99, (k, covered)


def test_the_calibration_test_would_catch_errors_that_ignore_the_correlation():
    """The i.i.d. error of the same per-cycle series is too small by about sqrt(tau) here."""
    rng = np.random.default_rng(5)
    u = np.array([ar1(rng, 150, 3.0).mean() for _ in range(300)])
    naive = np.mean([np.std(ar1(rng, 150, 3.0), ddof=1) / np.sqrt(150) for _ in range(300)])
    assert np.std(u) / naive > 1.8          # the true error is ~2.5x the naive one
    honest = np.sqrt(np.mean([mean_error(ar1(rng, 150, 3.0))[0] ** 2 for _ in range(300)]))
    assert 0.8 < np.std(u) / honest < 1.25


def test_autocorrelation_time_of_ar1_and_white_noise():
    rng = np.random.default_rng(1)
    white = [autocorrelation_time(rng.standard_normal(2000)) for _ in range(20)]
    assert np.mean(white) == pytest.approx(1.0, abs=0.15)
    rho = np.exp(-1 / 3.0)
    taus = [autocorrelation_time(ar1(rng, 5000, 3.0)) for _ in range(20)]
    assert np.mean(taus) == pytest.approx((1 + rho) / (1 - rho), rel=0.1)


def test_mser_cuts_a_decaying_transient_and_nothing_from_a_steady_record():
    rng = np.random.default_rng(3)
    k = np.arange(200)
    steady = 1 + 0.05 * rng.standard_normal(200)
    assert mser_truncation(steady) < 20
    decaying = steady + 2.0 * np.exp(-k / 8.0)      # settled after about 40 cycles
    d = mser_truncation(decaying)
    assert 25 <= d <= 60


# ------------------------------------------------ the steady test on correlated cycles

def _ar1_rows(rows, n, tau_int, seed, phi=None):
    """`rows` stationary AR(1) records of unit variance, integrated autocorrelation time
    tau_int = (1 + phi) / (1 - phi)."""
    rng = np.random.default_rng(seed)
    phi = (tau_int - 1) / (tau_int + 1) if phi is None else phi
    z = rng.standard_normal((rows, n))
    e = np.empty_like(z)
    e[:, 0] = z[:, 0]
    for k in range(1, n):
        e[:, k] = phi * e[:, k - 1] + np.sqrt(1 - phi**2) * z[:, k]
    return e


def _not_steady_rate(series):
    from granudamp.cycles import steadiness

    return float(np.mean([not steadiness(a).steady for a in series]))


def test_the_steady_test_holds_its_level_on_correlated_stationary_cycles():
    """229 cycles of 3 % scatter correlated over tau = 20 cycles, no trend: a 95 % test
    calls about 5 % of them drifting (7.25 % here); the residuals' autocorrelation time
    with a factor 2 called 22.5 % (its error biased low, a fitted line removed and the
    window cut short), which sends steady runs on to their max_cycles."""
    amps = 1.0 + 0.03 * _ar1_rows(400, 229, 20.0, seed=12345)
    assert _not_steady_rate(amps) < 0.12
    white = 1.0 + 0.03 * _ar1_rows(1000, 120, 1.0, seed=12346)
    assert 0.03 < _not_steady_rate(white) < 0.08          # the level itself (0.057), not 0


def test_the_steady_test_still_sees_a_drift_in_correlated_cycles():
    """The error bar comes from the residuals about the fitted line, so a real trend does
    not widen its own error (the amplitudes' correlation time would: such a test found
    this 5 % drift 67 % of the time); anticorrelated cycles are not taken as correlated."""
    n = 229
    drift = 1.0 + 0.05 * np.arange(n) / (n - 1) + 0.03 * _ar1_rows(400, n, 5.0, seed=54323)
    assert _not_steady_rate(drift) > 0.80                 # 0.8575 (an oracle: 0.91)
    m = 60
    anti = (1.0 + 0.03 * np.arange(m) / (m - 1)
            + 0.03 * _ar1_rows(400, m, None, seed=54321, phi=-0.5))
    assert _not_steady_rate(anti) > 0.80                  # 0.8875; a factor 2 and tau >= 1: 0.65
    white = 1.0 + 0.02 * np.arange(m) / (m - 1) + 0.01 * _ar1_rows(400, m, 1.0, seed=54324)
    assert _not_steady_rate(white) > 0.95                 # 0.97
    # each verdict is the drift against its bound, which the line states
    from granudamp.cycles import STEADY_TOLERANCE, steadiness

    for a in (drift[0], anti[0], white[0], 1.0 + 0.001 * white[1]):
        s = steadiness(a)
        assert s.steady == (abs(s.drift) <= s.bound) and s.bound >= STEADY_TOLERANCE
        assert f"steady within {100 * s.bound:.1f} %" in str(s)


def test_the_trend_error_is_the_textbook_one_on_white_noise():
    """On white noise the slope's error is sigma / sqrt(Sxx) on average (unbiased long-run
    variance), and a linear series has zero error and the exact slope."""
    from granudamp.statistics import trend

    for n, seed in ((200, 7), (20, 8)):     # at n = 20 the removed line's share is large:
        sxx = n * (n * n - 1) / 12.0        # without its correction 0.58, not 1
        e = _ar1_rows(4000, n, 1.0, seed=seed)
        var = np.mean([trend(row).error ** 2 for row in e])
        assert var * sxx == pytest.approx(1.0, rel=0.08), n
    fit = trend(3.0 + 0.25 * np.arange(n))
    assert fit.slope == pytest.approx(0.25, rel=1e-12) and fit.error < 1e-12
    assert np.isnan(trend([1.0, 2.0]).error) and np.isnan(trend([1.0]).slope)
    assert np.isnan(trend([1.0, np.nan, 2.0, 3.0]).error)     # not a number: no trend
    assert trend(np.arange(5.0) ** 2).dof == 3                 # batches of one: n - 2
