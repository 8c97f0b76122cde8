"""Single-granule and granule-pair checks against closed forms (docs/model.md, Sect. 10, items 3, 4, 6)."""

import numpy as np
import pytest

import granudamp as gd
from conftest import single_granule_case, state_of


def _impact(cfg, v0):
    """Throw the granule at the floor at v0 [m/s] without gravity; return (e, contact time)."""
    r = cfg.granules.radius
    st = state_of(cfg, z_v=[r + 2e-5], v_v=[-v0])
    cfg.run.duration = 3e-5 / v0 + 6e-4
    if cfg.run.dt == 0:
        # the law to 1 %: at t_c/32 RK4 through the corners of one contact misses e by
        # 0.4 % at most (Tsuji; the linear law's jump at the touch: 1.2 %), at t_c/10 by
        # up to 2 % (a bed's xi, m_eq and E_d do not show it: benchmarks/bench_timestep.py)
        cfg.run.dt = cfg.validate()["contact_time"] / 32
    res = gd.simulate(cfg, st, progress=False)
    t, zv, vv = res.t, res.z_v[:, 0], res.v_v[:, 0]
    inside = zv < r
    k0, k1 = np.flatnonzero(inside)[[0, -1]]
    # linear interpolation of the two crossings of z_v = r
    t_in = t[k0 - 1] + (r - zv[k0 - 1]) / (zv[k0] - zv[k0 - 1]) * (t[k0] - t[k0 - 1])
    t_out = t[k1] + (r - zv[k1]) / (zv[k1 + 1] - zv[k1]) * (t[k1 + 1] - t[k1])
    return vv[-1] / v0, t_out - t_in, res


@pytest.mark.parametrize("v0", [0.05, 0.2, 0.8])
def test_tsuji_damping_gives_the_restitution_at_every_impact_speed(v0):
    cfg = single_granule_case(**{"contact.damping_law": "hertz", "contact.restitution_wall": 0.5,
                                 "run.gravity": 0.0, "run.output_every": 1})
    e, _, _ = _impact(cfg, v0)
    assert e == pytest.approx(0.5, rel=0.01)


def test_linear_damping_gives_the_restitution_at_the_reference_speed_only():
    cfg = single_granule_case(**{"contact.damping_law": "linear", "contact.restitution_wall": 0.5,
                                 "contact.reference_velocity": 0.2, "run.gravity": 0.0,
                                 "run.output_every": 1})
    # the linear dashpot's force jumps at the first touch (c v at zero overlap): at t_c/32
    # RK4 misses e by up to 1.2 % depending on where in a step the touch falls (0.494 to
    # 0.506 over 13 starting gaps), at t_c/100 by 0.1 %
    cfg.run.dt = cfg.validate()["contact_time"] / 100
    e_ref, _, _ = _impact(cfg.copy(), 0.2)
    e_slow, _, _ = _impact(cfg.copy(), 0.02)
    assert e_ref == pytest.approx(0.5, rel=0.01)
    assert e_slow < 0.45  # constant c damps slow impacts more (no speed independence)


@pytest.mark.parametrize("v0", [0.1, 0.4])
def test_undamped_impact_lasts_the_hertz_contact_time(v0):
    cfg = single_granule_case(**{"contact.damping_law": "hertz", "contact.restitution_wall": 1.0,
                                 "run.gravity": 0.0, "run.output_every": 1})
    # a step fine enough for RK4's error at the contact's corners to be below the 1e-6 asked
    # of the rebound (at t_c/32 it is 5e-5)
    cfg.run.dt = cfg.validate()["contact_time"] / 100
    e, t_c, res = _impact(cfg, v0)
    r = cfg.granules.radius
    E, nu = cfg.granules.youngs_modulus, cfg.granules.poisson_ratio
    E_eff = 1 / (2 * (1 - nu**2) / E)
    m = 7850 * np.pi * r**2 * cfg.granules.length
    assert res.info["k_wall"] == pytest.approx(4 / 3 * E_eff * np.sqrt(r), rel=1e-12)
    t_hertz = 2.87 * (m**2 / (r * E_eff**2 * v0)) ** 0.2
    assert t_c == pytest.approx(t_hertz, rel=0.02)
    assert e == pytest.approx(1.0, abs=1e-6)


def test_undamped_granule_rebounds_to_the_drop_height():
    h = 2e-3
    cfg = single_granule_case(**{"contact.damping_law": "hertz", "contact.restitution_wall": 1.0})
    r = cfg.granules.radius
    st = state_of(cfg, z_v=[r + h])
    t_fall = np.sqrt(2 * h / 9.81)
    cfg.run.duration = 2.3 * t_fall
    cfg.run.dt = cfg.validate()["contact_time"] / 32     # the apex to 1e-3: one contact resolved
    res = gd.simulate(cfg, st, progress=False)
    after = res.t > 1.2 * t_fall
    apex = res.z_v[after, 0].max() - r
    assert apex == pytest.approx(h, rel=1e-3)


@pytest.mark.parametrize("law", ["history", "sgn"])
def test_spinning_cylinder_ends_rolling_at_a_third(law):
    """Angular momentum about the contact point: I w0 = (I + m r^2) w, v = -r w."""
    cfg = single_granule_case(**{"contact.friction_law": law, "run.settle_time": 0.05})
    st = gd.initial_state(cfg, settle=True)
    w0 = 40.0
    st.omega = np.array([w0])
    cfg.run.duration = 0.12
    res = gd.simulate(cfg, st, progress=False)
    r = cfg.granules.radius
    late = res.t > 0.09
    v_end = res.v_h[late, 0].mean()
    w_end = res.omega[late, 0].mean()
    assert w_end == pytest.approx(w0 / 3, rel=2e-3)
    assert v_end == pytest.approx(-r * w0 / 3, rel=2e-3)


def test_isolated_pair_conserves_momentum_and_angular_momentum():
    cfg = single_granule_case(**{"granules.number": 2, "granules.columns": 2, "run.gravity": 0.0,
                                 "container.width": 1.0, "contact.damping_law": "hertz",
                                 "contact.restitution_granule": 0.7, "contact.mu_granule": 0.5,
                                 "run.output_every": 1})
    r = cfg.granules.radius
    dz = 0.6 * r
    dx = np.sqrt((2 * r) ** 2 - dz**2) + 1e-5   # 10 um apart, approaching obliquely
    st = state_of(cfg, z_h=[0.40, 0.40 + dx], z_v=[0.3, 0.3 + dz],
                  v_h=[0.3, -0.2], v_v=[0.05, -0.1], omega=[30.0, -80.0])
    cfg.run.duration = 4e-4
    cfg.run.dt = cfg.validate()["contact_time"] / 32     # L to O(dt^4): 2e-12 at t_c/32
    res = gd.simulate(cfg, st, progress=False)
    m, inertia = res.info["particle_mass"], res.info["particle_inertia"]
    assert res.energy["friction_granule"][-1] > 0  # the pair did touch and slip
    px = m * res.v_h.sum(axis=1)
    py = m * res.v_v.sum(axis=1)
    L = (m * (res.z_h * res.v_v - res.z_v * res.v_h) + inertia * res.omega).sum(axis=1)
    scale_p = m * 0.5
    scale_L = m * 0.5 * 0.4
    assert np.ptp(px) / scale_p < 1e-12
    assert np.ptp(py) / scale_p < 1e-12
    # RK4 keeps linear invariants to round-off and this quadratic one to O(dt^4): 2e-12
    # here.  With a lever arm r instead of r - delta/2 the pair would lose
    # delta*F_t*t_c ~ 1e-10 kg m^2/s per contact, 1e-8 of scale_L.
    assert np.ptp(L) / scale_L < 1e-10
