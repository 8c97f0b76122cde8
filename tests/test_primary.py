"""The primary system alone: the kernel against closed forms (docs/model.md, Sect. 10, item 1)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import granudamp as gd


def empty_case(ratio=1.0, zeta=0.05, cycles=40):
    cfg = gd.default_config()
    cfg.granules.number = 0
    M, K = cfg.primary.mass, cfg.primary.stiffness
    cfg.primary.damping = 2 * zeta * np.sqrt(M * K)
    cfg.excitation.frequency = ratio * np.sqrt(K / M) / (2 * np.pi)
    cfg.run.cycles = cycles
    return cfg


def test_empty_container_follows_the_exact_solution_of_the_ramped_ode():
    cfg = empty_case(ratio=0.8, zeta=0.01, cycles=12)
    res = gd.simulate(cfg, progress=False)
    M, K, C = cfg.primary.mass, cfg.primary.stiffness, cfg.primary.damping
    info = res.info
    w, T_r, a_b = info["omega"], info["ramp_time"], cfg.excitation.base_acceleration

    def base(t):
        tau = np.clip(t / T_r, 0, 1)
        R = tau**3 * (10 - 15 * tau + 6 * tau**2)
        R1 = np.where(t < T_r, 30 * tau**2 * (1 - tau) ** 2 / T_r, 0.0)
        x0 = a_b / w**2
        return -x0 * R * np.sin(w * t), -x0 * (R1 * np.sin(w * t) + R * w * np.cos(w * t))

    def f(t, y):
        xb, vb = base(t)
        return [y[1], (-K * (y[0] - xb) - C * (y[1] - vb)) / M]

    sol = solve_ivp(f, (0, res.t[-1]), [0.0, 0.0], t_eval=res.t, rtol=1e-12, atol=1e-16,
                    method="DOP853")
    scale = np.abs(sol.y[0]).max()
    assert np.abs(res.x_m - sol.y[0]).max() < 1e-7 * scale
    xb, vb = base(res.t)
    assert np.abs(res.x_b - xb).max() < 1e-12 * np.abs(xb).max()
    # xdd_m is Eq. 1 at each sample, not a finite difference
    np.testing.assert_allclose(res.xdd_m, (-K * (res.x_m - res.x_b) - C * (res.xd_m - res.xd_b)) / M,
                               rtol=0, atol=1e-12 * np.abs(res.xdd_m).max())


@pytest.mark.parametrize("ratio", [0.6, 1.0, 1.5])
def test_empty_container_reaches_the_closed_form_base_excited_amplitude(ratio):
    zeta = 0.05
    cfg = empty_case(ratio=ratio, zeta=zeta, cycles=60)
    res = gd.simulate(cfg, progress=False)
    M, K, C = cfg.primary.mass, cfg.primary.stiffness, cfg.primary.damping
    w = res.info["omega"]
    X = M * cfg.excitation.base_acceleration / np.hypot(K - M * w**2, C * w)
    a = gd.analyze(res, cycles=10)
    assert a.X == pytest.approx(X, rel=1e-4)
    assert a.m_eq == pytest.approx(0.0, abs=1e-4 * M)
    assert a.m_rel == pytest.approx(0.0, abs=1e-4 * M)
    assert a.xi == pytest.approx(C / (2 * np.sqrt(M * K)), rel=1e-4)
    assert a.steady
