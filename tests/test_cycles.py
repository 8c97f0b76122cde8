"""The per-cycle harmonic fits: the shortcut for evenly spaced samples fits what a
least-squares fit of each cycle on its own fits."""

import numpy as np
import pytest

from granudamp.cycles import COLUMNS, cycle_table

W = 2 * np.pi * 27.3
T = 2 * np.pi / W


def fits_one_by_one(t, x, acc, t0, n_cyc, H):
    """The oracle: each cycle's own least squares with a mean, a drift and H harmonics."""
    edges = t0 + T * np.arange(n_cyc + 1)
    eps = 1e-9 * T
    k = np.arange(1, H + 1)
    rows = []
    for c in range(n_cyc):
        sel = (t >= edges[c] - eps) & (t <= edges[c + 1] + eps)
        tc = t[sel]
        basis = np.column_stack([np.ones_like(tc), (tc - 0.5 * (edges[c] + edges[c + 1])) / T,
                                 np.cos(W * np.outer(tc, k)), np.sin(W * np.outer(tc, k))])
        coef = np.linalg.lstsq(basis, np.column_stack([x[sel], acc[sel]]), rcond=None)[0]
        px, qx, pa, qa = coef[2:2 + H, 0], coef[2 + H:, 0], coef[2:2 + H, 1], coef[2 + H:, 1]
        rows.append([px @ px / 2 + qx @ qx / 2, pa @ px / 2 + qa @ qx / 2,
                     np.pi * np.sum(k * (pa * qx - qa * px))])
    return np.array(rows)


def impacts(t, rng):
    """A wandering response and an acceleration with short impacts between samples."""
    x = 2e-4 * (1 + 0.1 * np.sin(0.03 * W * t)) * np.sin(W * t + 0.4) + 1e-6 * rng.standard_normal(t.size)
    acc = -W**2 * x
    for when in rng.uniform(t[0], t[-1], 300):
        acc += 50.0 * np.exp(-(((t - when) / (0.2 * (t[1] - t[0]))) ** 2))
    return x, acc


@pytest.mark.parametrize("samples_per_cycle", [100.84, 37.3])
def test_evenly_spaced_cycles_fit_as_each_cycle_on_its_own(samples_per_cycle):
    rng = np.random.default_rng(7)
    t = 3.1 + np.arange(int(60 * samples_per_cycle)) * T / samples_per_cycle
    x, acc = impacts(t, rng)
    t0 = t[0] + 0.37 * T
    table, _, _, H = cycle_table(t, x, acc, W, t0, 55)
    ref = fits_one_by_one(t, x, acc, t0, 55, H)
    for j, key in enumerate("VQL"):
        np.testing.assert_allclose(table[:, COLUMNS[key]], ref[:, j], rtol=1e-9,
                                   atol=1e-9 * np.abs(ref[:, j]).max())


def test_a_sample_off_the_grid_and_uneven_samples_are_fitted_one_by_one():
    rng = np.random.default_rng(8)
    t = np.arange(3000) * T / 100.84
    t[-1] = t[-2] + 0.3 * (t[1] - t[0])           # a run's last sample, off its grid
    x, acc = impacts(t, rng)
    n = int((t[-1] - t[0]) / T)
    table, _, _, H = cycle_table(t, x, acc, W, t[-1] - n * T, n)
    ref = fits_one_by_one(t, x, acc, t[-1] - n * T, n, H)
    np.testing.assert_allclose(table[:, :3], ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
    jitter = np.sort(t[0] + (t - t[0]) * (1 + 0.02 * rng.uniform(size=t.size) / t.size))
    x, acc = impacts(jitter, rng)
    table, _, _, H = cycle_table(jitter, x, acc, W, jitter[0], 20)
    ref = fits_one_by_one(jitter, x, acc, jitter[0], 20, H)
    np.testing.assert_allclose(table[:, :3], ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_a_pure_sine_has_the_variance_and_loop_area_of_its_closed_forms():
    # x = X sin(w t), xdd = -w^2 x + a cos(w t): var = X^2/2, cov = -w^2 X^2/2,
    # closed integral of xdd dx = integral of a cos(w t) * X w cos(w t) dt = pi a X
    X, a = 2e-4, 0.7
    t = np.arange(4000) * T / 100.84
    x = X * np.sin(W * t)
    acc = -W**2 * x + a * np.cos(W * t)
    table, *_ = cycle_table(t, x, acc, W, t[0] + 0.2 * T, 30)
    np.testing.assert_allclose(table[:, COLUMNS["V"]], X**2 / 2, rtol=1e-10)
    np.testing.assert_allclose(table[:, COLUMNS["Q"]], -W**2 * X**2 / 2, rtol=1e-10)
    np.testing.assert_allclose(table[:, COLUMNS["L"]], np.pi * a * X, rtol=1e-10)
