"""Spheres in 3-D, box and bore containers and polydisperse beds against closed forms
(docs/model.md, Sects. 11-13).

Every check goes through the public API (``granudamp.simulate`` on a ``Config``, the
radii a case draws through ``granudamp.kernel.particles``), as the 2-D tests do, with
tolerances that a sign error or a factor of two breaks.
Axes: x (h) along the drive, y (v) up, z (d) depth; omega_h, omega_v, omega are the
angular velocities about x, y and z.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

import granudamp as gd
from granudamp import kernel
from conftest import single_granule_case, state_of

R = 0.005                   # the default radius [m]
RHO = 7850.0                # the default density [kg/m^3]


def sphere_case(**changes) -> gd.Config:
    """One steel sphere (r = 5 mm) in a box 0.1 m wide and deep on an immovable primary,
    a snapshot at every sample."""
    return single_granule_case(**{"granules.shape": "sphere", **changes})


def sphere_mass(r):
    return RHO * 4 / 3 * np.pi * np.asarray(r) ** 3


def e_star(E1, nu1, E2, nu2):
    """1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2."""
    return 1 / ((1 - nu1**2) / E1 + (1 - nu2**2) / E2)


def hertz_time(m_eff, R_eff, E, v):
    """Duration of an undamped Hertz impact at speed v [s]."""
    return 2.87 * (m_eff**2 / (R_eff * E**2 * v)) ** 0.2


def particles(res):
    """Each granule's radius [m], mass [kg] and moment of inertia [kg m^2] of a result."""
    p = res.particles
    return np.asarray(p["radius"]), np.asarray(p["mass"]), np.asarray(p["inertia"])


def case_particles(cfg):
    """The same of a case, before it runs (the kernel's draw from granules.seed)."""
    p = kernel.particles(cfg.to_namelist_text())
    return p["radius"], p["mass"], p["inertia"]


def crossings(t, gap):
    """Times where gap(t) [m] falls below 0 first and rises above 0 last (linear
    interpolation between the samples)."""
    inside = np.flatnonzero(gap < 0)
    k0, k1 = inside[0], inside[-1]
    t_in = t[k0 - 1] + gap[k0 - 1] / (gap[k0 - 1] - gap[k0]) * (t[k0] - t[k0 - 1])
    t_out = t[k1] + gap[k1] / (gap[k1] - gap[k1 + 1]) * (t[k1 + 1] - t[k1])
    return t_in, t_out


# ------------------------------------------------------------ a sphere at a wall

def _wall_impact(cfg, v0, axis="v", fine=32):
    """Throw the sphere at the floor (axis "v"), the left wall x = 0 ("h") or the front
    wall z = 0 ("d") at v0 [m/s] without gravity; return (restitution, contact time,
    result)."""
    r = cfg.granules.radius
    start = {"z_h": [0.05], "z_v": [0.05], "z_d": [0.05]}
    start[f"z_{axis}"] = [r + 2e-5]
    st = state_of(cfg, **start, **{f"v_{axis}": [-v0]})
    cfg.run.duration = 3e-5 / v0 + 6e-4
    cfg.run.output_every = 1
    cfg.run.dt = cfg.validate()["contact_time"] / fine
    res = gd.simulate(cfg, st, progress=False)
    z, v = res.granules[f"z_{axis}"][:, 0], res.granules[f"v_{axis}"][:, 0]
    t_in, t_out = crossings(res.t, z - r)
    return v[-1] / v0, t_out - t_in, res


@pytest.mark.parametrize("axis", ["v", "h", "d"])
@pytest.mark.parametrize("v0", [0.1, 0.4])
def test_an_undamped_sphere_at_a_wall_lasts_the_hertz_contact_time(v0, axis):
    """R_eff = r, m_eff = m = rho 4/3 pi r^3 (a cylinder's m = rho pi r^2 L would be 0.13
    of it: t_c 2.2x shorter), k = 4/3 E* sqrt(r), at the floor, a side and a depth wall."""
    cfg = sphere_case(**{"contact.damping_law": "hertz", "contact.restitution_wall": 1.0,
                         "run.gravity": 0.0})
    e, t_c, res = _wall_impact(cfg, v0, axis, fine=100)
    g, c = cfg.granules, cfg.container
    E = e_star(g.youngs_modulus, g.poisson_ratio, c.youngs_modulus, c.poisson_ratio)
    m = sphere_mass(R)
    assert res.info["particle_mass"] == pytest.approx(m, rel=1e-12)
    assert res.info["particle_inertia"] == pytest.approx(0.4 * m * R**2, rel=1e-12)
    assert res.info["k_wall"] == pytest.approx(4 / 3 * E * np.sqrt(R), rel=1e-12)
    assert t_c == pytest.approx(hertz_time(m, R, E, v0), rel=0.02)
    # RK4 through the first touch and the separation: 1.6e-6 at t_c/100, 3e-7 at t_c/200
    assert e == pytest.approx(1.0, abs=1e-5)
    # a head-on impact: nothing moves sideways, nothing spins
    for k in ("v_h", "v_v", "v_d", "omega_h", "omega_v", "omega"):
        if k != f"v_{axis}":
            assert np.abs(res.granules[k]).max() == 0.0, k


@pytest.mark.parametrize("v0", [0.05, 0.2, 0.8])
def test_tsuji_damping_gives_a_sphere_the_restitution_at_every_impact_speed(v0):
    cfg = sphere_case(**{"contact.damping_law": "hertz", "contact.restitution_wall": 0.5,
                         "run.gravity": 0.0})
    e, _, _ = _wall_impact(cfg, v0)
    assert e == pytest.approx(0.5, rel=0.01)


def test_linear_damping_gives_a_sphere_the_restitution_at_the_reference_speed_only():
    """The linear dashpot's force jumps at the first touch (c v at zero overlap): RK4
    through that step misses e by up to 1.4 % at t_c/32, depending on where in a step the
    touch falls, and by 0.1 % at t_c/100."""
    cfg = sphere_case(**{"contact.damping_law": "linear", "contact.restitution_wall": 0.5,
                         "contact.reference_velocity": 0.2, "run.gravity": 0.0})
    e_ref, _, _ = _wall_impact(cfg.copy(), 0.2, fine=100)
    e_slow, _, _ = _wall_impact(cfg.copy(), 0.02, fine=100)
    assert e_ref == pytest.approx(0.5, rel=0.01)
    assert e_slow < 0.45


def test_an_undamped_sphere_rebounds_to_its_drop_height():
    h = 2e-3
    cfg = sphere_case(**{"contact.damping_law": "hertz", "contact.restitution_wall": 1.0})
    st = state_of(cfg, z_v=[R + h])
    t_fall = np.sqrt(2 * h / 9.81)
    cfg.run.duration = 2.3 * t_fall
    cfg.run.dt = cfg.validate()["contact_time"] / 32
    res = gd.simulate(cfg, st, progress=False)
    apex = res.z_v[res.t > 1.2 * t_fall, 0].max() - R
    assert apex == pytest.approx(h, rel=1e-3)


# ------------------------------------------------------------ two spheres

def _pair_case(**changes):
    return sphere_case(**{"granules.number": 2, "granules.columns": 2, "run.gravity": 0.0,
                          "container.width": 0.2, **changes})


#: the line of centres of the pair impacts: oblique in all three axes
N_PAIR = np.array([0.6, 0.48, 0.64])


def _pair_impact(cfg, v0, fine=32):
    """Two spheres approaching head-on at relative speed v0 [m/s] along N_PAIR, 20 um
    apart; return (restitution, contact time, reduced radius, reduced mass, result)."""
    n = N_PAIR / np.linalg.norm(N_PAIR)
    info = cfg.validate()
    cfg.run.dt = info["contact_time"] / fine
    cfg.run.duration = 2e-5 / v0 + 8e-4
    cfg.run.output_every = 1
    r, m, _ = case_particles(cfg)
    c = np.array([0.1, 0.1, 0.1])
    p1 = c - 0.5 * (r.sum() + 2e-5) * n
    p2 = c + 0.5 * (r.sum() + 2e-5) * n
    # velocities with zero total momentum, relative velocity v0 along -n (approach)
    v1 = +v0 * m[1] / m.sum() * n
    v2 = -v0 * m[0] / m.sum() * n
    st = state_of(cfg, z_h=[p1[0], p2[0]], z_v=[p1[1], p2[1]], z_d=[p1[2], p2[2]],
                  v_h=[v1[0], v2[0]], v_v=[v1[1], v2[1]], v_d=[v1[2], v2[2]])
    res = gd.simulate(cfg, st, progress=False)
    g = res.granules
    dp = np.stack([g["z_h"][:, 1] - g["z_h"][:, 0], g["z_v"][:, 1] - g["z_v"][:, 0],
                   g["z_d"][:, 1] - g["z_d"][:, 0]], axis=1)
    dv = np.stack([g["v_h"][:, 1] - g["v_h"][:, 0], g["v_v"][:, 1] - g["v_v"][:, 0],
                   g["v_d"][:, 1] - g["v_d"][:, 0]], axis=1)
    t_in, t_out = crossings(res.t, np.linalg.norm(dp, axis=1) - r.sum())
    e = (dv[-1] @ n) / v0
    # head-on: the relative velocity stays along the line of centres
    assert np.linalg.norm(dv[-1] - (dv[-1] @ n) * n) < 1e-9 * v0
    return e, t_out - t_in, r[0] * r[1] / r.sum(), m[0] * m[1] / m.sum(), res


def _unequal(**changes):
    """A pair of unequal spheres: radii uniform in r (1 -+ 0.5), the seed giving a ratio
    above 1.3."""
    return _pair_case(**{"granules.radius_distribution": "uniform",
                         "granules.radius_spread": 0.5, "granules.seed": 3, **changes})


@pytest.mark.parametrize("pair", ["equal", "unequal"])
def test_an_undamped_sphere_pair_lasts_the_hertz_contact_time_of_its_reduced_pair(pair):
    """R_eff = r1 r2/(r1 + r2), m_eff = m1 m2/(m1 + m2), k = 4/3 E* sqrt(R_eff); a
    polydisperse pair's constants are its own, not the largest granule's."""
    make = _pair_case if pair == "equal" else _unequal
    cfg = make(**{"contact.damping_law": "hertz", "contact.restitution_granule": 1.0})
    v0 = 0.3
    e, t_c, R_eff, m_eff, res = _pair_impact(cfg, v0, fine=100)
    r, m, inertia = case_particles(cfg)
    if pair == "unequal":
        assert r.max() / r.min() > 1.3, "the seed no longer draws an unequal pair"
    else:
        assert r[0] == r[1] == R
        g = cfg.granules
        E = e_star(g.youngs_modulus, g.poisson_ratio, g.youngs_modulus, g.poisson_ratio)
        assert res.info["k_granule"] == pytest.approx(4 / 3 * E * np.sqrt(R / 2), rel=1e-12)
    np.testing.assert_allclose(m, sphere_mass(r), rtol=1e-12)
    np.testing.assert_allclose(inertia, 0.4 * m * r**2, rtol=1e-12)
    g = cfg.granules
    E = e_star(g.youngs_modulus, g.poisson_ratio, g.youngs_modulus, g.poisson_ratio)
    assert t_c == pytest.approx(hertz_time(m_eff, R_eff, E, v0), rel=0.02)
    assert e == pytest.approx(1.0, abs=1e-5)      # 2e-6 at t_c/100


@pytest.mark.parametrize("pair", ["equal", "unequal"])
@pytest.mark.parametrize("v0", [0.05, 0.5])
def test_tsuji_damping_gives_a_sphere_pair_the_restitution_at_every_speed(pair, v0):
    make = _pair_case if pair == "equal" else _unequal
    cfg = make(**{"contact.damping_law": "hertz", "contact.restitution_granule": 0.6})
    e, *_ = _pair_impact(cfg, v0)
    assert e == pytest.approx(0.6, rel=0.01)


@pytest.mark.parametrize("pair", ["equal", "unequal"])
def test_linear_damping_gives_a_sphere_pair_the_restitution_at_the_reference_speed(pair):
    """The linear c follows from e at v_ref with the pair's own m_eff and k: with the
    largest granule's constants an unequal pair would miss e."""
    make = _pair_case if pair == "equal" else _unequal
    cfg = make(**{"contact.damping_law": "linear", "contact.restitution_granule": 0.5,
                  "contact.reference_velocity": 0.2})
    e_ref, *_ = _pair_impact(cfg.copy(), 0.2, fine=100)     # the first touch: see above
    e_slow, *_ = _pair_impact(cfg.copy(), 0.02, fine=100)
    assert e_ref == pytest.approx(0.5, rel=0.01)
    assert e_slow < 0.45


@pytest.mark.parametrize("pair", ["equal", "unequal"])
def test_an_oblique_sphere_pair_with_slip_conserves_momentum_and_angular_momentum(pair):
    """Torques r_c x F_t with the lever arms to the middle of the overlap: the pair's
    L = sum m p x v + I omega is conserved (to RK4's O(dt^4)) as a vector."""
    make = _pair_case if pair == "equal" else _unequal
    cfg = make(**{"contact.damping_law": "hertz", "contact.restitution_granule": 0.7,
                  "contact.mu_granule": 0.5})
    info = cfg.validate()
    cfg.run.dt = info["contact_time"] / 32
    cfg.run.duration = 5e-4
    cfg.run.output_every = 1
    r, m, inertia = case_particles(cfg)
    n = N_PAIR / np.linalg.norm(N_PAIR)
    c = np.array([0.1, 0.1, 0.1])
    p1, p2 = c - 0.5 * (r.sum() + 1e-5) * n, c + 0.5 * (r.sum() + 1e-5) * n
    # approaching along n with a slip across it, both spinning about skew axes
    v1 = 0.2 * n + np.array([0.1, -0.05, 0.0])
    v2 = -0.1 * n + np.array([-0.05, 0.0, 0.08])
    w1, w2 = np.array([30.0, -10.0, 20.0]), np.array([-40.0, 25.0, 5.0])
    st = state_of(cfg, z_h=[p1[0], p2[0]], z_v=[p1[1], p2[1]], z_d=[p1[2], p2[2]],
                  v_h=[v1[0], v2[0]], v_v=[v1[1], v2[1]], v_d=[v1[2], v2[2]],
                  omega_h=[w1[0], w2[0]], omega_v=[w1[1], w2[1]], omega=[w1[2], w2[2]])
    res = gd.simulate(cfg, st, progress=False)
    assert res.energy["friction_granule"][-1] > 0      # the pair did touch and slip
    g = res.granules
    pos = np.stack([g["z_h"], g["z_v"], g["z_d"]], axis=-1)          # (t, 2, 3)
    vel = np.stack([g["v_h"], g["v_v"], g["v_d"]], axis=-1)
    om = np.stack([g["omega_h"], g["omega_v"], g["omega"]], axis=-1)
    P = (m[None, :, None] * vel).sum(axis=1)
    L = (m[None, :, None] * np.cross(pos, vel) + inertia[None, :, None] * om).sum(axis=1)
    scale_p = m.max() * 0.3
    scale_L = scale_p * 0.1 + inertia.max() * 40
    assert np.abs(P - P[0]).max() / scale_p < 1e-12
    assert np.abs(L - L[0]).max() / scale_L < 1e-10
    # the spin changed: the contact did exert a torque
    assert np.abs(om[-1] - om[0]).max() > 1.0


# ------------------------------------------------------------ sliding and rolling on a floor

@pytest.mark.parametrize("law", ["history", "sgn"])
@pytest.mark.parametrize("axis", ["h", "d"])
def test_a_sphere_sliding_onto_a_floor_ends_rolling_at_five_sevenths(axis, law):
    """m dv/dt = -mu m g, I dw/dt = mu m g r with I = 2/5 m r^2, until v = r |w|:
    v = 5/7 v0 (a cylinder, I = m r^2/2: 2/3).  Rolling: the contact point (-r y) is at
    rest, v + w x (-r y) = 0: a slide along +x spins about -z (omega = -v/r), a slide
    along +z about +x (omega_h = +v/r)."""
    cfg = sphere_case(**{"contact.friction_law": law, "run.settle_time": 0.05})
    st = gd.initial_state(cfg, settle=True)
    st.z_h, st.z_d = np.array([0.05]), np.array([0.05])    # clear of every side wall
    v0 = 0.1
    setattr(st, f"v_{axis}", np.array([v0]))
    cfg.run.duration = 0.03              # rolling from 2/7 v0/(mu g) = 9.7 ms
    res = gd.simulate(cfg, st, progress=False)
    late = res.t > 0.02
    g = {k: res.granules[k][late, 0].mean() for k in
         ("v_h", "v_d", "omega_h", "omega_v", "omega")}
    spin, other = ("omega", "omega_h") if axis == "h" else ("omega_h", "omega")
    sign = -1.0 if axis == "h" else 1.0
    assert g[f"v_{axis}"] == pytest.approx(5 / 7 * v0, rel=2e-3)
    assert g[spin] == pytest.approx(sign * 5 / 7 * v0 / R, rel=2e-3)
    assert abs(g["v_d" if axis == "h" else "v_h"]) < 1e-9 * v0
    assert abs(g[other]) < 1e-9 * v0 / R and abs(g["omega_v"]) < 1e-9 * v0 / R


def test_a_spinning_sphere_set_down_ends_rolling_at_two_sevenths():
    """Angular momentum about the contact point: I w0 = (I + m r^2) w, w = 2/7 w0,
    v = -r w (a cylinder: 1/3)."""
    cfg = sphere_case(**{"run.settle_time": 0.05})
    st = gd.initial_state(cfg, settle=True)
    w0 = 40.0
    st.omega = np.array([w0])
    cfg.run.duration = 0.05
    res = gd.simulate(cfg, st, progress=False)
    late = res.t > 0.035
    assert res.omega[late, 0].mean() == pytest.approx(2 / 7 * w0, rel=2e-3)
    assert res.v_h[late, 0].mean() == pytest.approx(-2 / 7 * R * w0, rel=2e-3)


def _driven(**changes):
    """One sphere in a container driven horizontally at 10 Hz (no primary system)."""
    return sphere_case(**{"excitation.drive": "container", "excitation.ramp_cycles": 2.0,
                          "run.cycles": 14, "run.settle_time": 0.05,
                          "output.granule_every": 0, **changes})


def test_a_sphere_rolling_on_a_driven_floor_carries_two_sevenths_of_its_mass():
    """a + r alpha = a_c, m a = f, I alpha = r f, I = 2/5 m r^2: f = 2/7 m a_c, so
    m_eff = 2/7 m (a cylinder: 1/3 m), and nothing is dissipated."""
    cfg = _driven(**{"excitation.acceleration": 2.0, "contact.mu_wall": 0.5})
    res = gd.simulate(cfg, progress=False)
    a = gd.analyze(res)
    m = sphere_mass(R)
    assert a.m_eff / m == pytest.approx(2 / 7, rel=0.01)
    assert abs(a.c_eff) * a.omega < 0.01 * m * a.omega**2
    # v = 2/7 v_c and r omega = v_c - v = 5/7 v_c at every moment: the rotational share
    # (1/5) m (5/7 v_c)^2 / ((1/2) m (2/7 v_c)^2 + that) = 5/7 (a cylinder's: 2/3)
    e = res.energy
    late = res.t > res.t[-1] / 2
    rot, tra = e["kinetic_rotation"][late].sum(), e["kinetic_translation"][late].sum()
    assert rot / (rot + tra) == pytest.approx(5 / 7, abs=5e-3)


@pytest.mark.parametrize("held", ["between the walls", "on a vertical floor"])
def test_a_sphere_that_cannot_lag_the_container_carries_all_its_mass(held):
    """Held between the side walls (width 2 r), or on a floor driven vertically below 1 g,
    the sphere moves with the container: m_eff = m (not 2/7 m)."""
    if held == "between the walls":
        cfg = _driven(**{"excitation.acceleration": 2.0, "container.width": 2 * R})
    else:
        cfg = _driven(**{"excitation.acceleration": 3.0, "primary.direction": "vertical"})
    res = gd.simulate(cfg, progress=False)
    a = gd.analyze(res)
    assert a.m_eff / sphere_mass(R) == pytest.approx(1.0, rel=0.01)


def test_a_frictionless_sphere_on_a_driven_floor_never_moves():
    cfg = _driven(**{"excitation.acceleration": 2.0, "contact.mu_wall": 0.0,
                     "output.granule_every": 1})
    res = gd.simulate(cfg, progress=False)
    a = gd.analyze(res)
    assert abs(a.m_eff) < 1e-6 * sphere_mass(R)
    assert np.ptp(res.z_h[:, 0]) < 1e-12 and np.ptp(res.z_d[:, 0]) < 1e-12


@pytest.mark.parametrize("gap_over_X", [0.5, pytest.param(1.5, marks=pytest.mark.slow)])
def test_a_spherical_plastic_impact_damper_dissipates_the_closed_form(gap_over_X):
    """As for a cylinder (tests/test_drive.py): E_d = m X^2 w^2 (1 - cos p)^2 per cycle
    with p - sin p = d/X, m the sphere's mass."""
    f, acc = 10.0, 20.0
    w = 2 * np.pi * f
    X = acc / w**2
    d = gap_over_X * X
    cfg = _driven(**{"excitation.acceleration": acc, "excitation.frequency": f,
                     "container.width": 2 * R + d, "container.depth": 4 * R,
                     "contact.mu_wall": 0.0, "contact.damping_law": "hertz",
                     "contact.restitution_wall": 0.02, "run.cycles": 8})
    # at the automatic step, which resolves the near-plastic dashpot (as for cylinders);
    # 8 cycles as good as 16
    assert cfg.validate()["contact_time"] / cfg.validate()["dt"] > 100
    a = gd.analyze(gd.simulate(cfg, progress=False))
    p = brentq(lambda p: p - np.sin(p) - d / X, 1e-9, np.pi)
    expected = sphere_mass(R) * X**2 * w**2 * (1 - np.cos(p)) ** 2
    assert a.X_c == pytest.approx(X, rel=1e-6)
    assert a.E_d == pytest.approx(expected, rel=0.03)
    assert a.E_d_force == pytest.approx(a.E_d, rel=0.01)
    assert a.E_d_by_mechanism["normal_wall"] == pytest.approx(a.E_d, rel=1e-6)


@pytest.mark.parametrize("law, c_wall, restitution", [
    ("linear", -1.0, 0.6), ("hertz", -1.0, 0.6),
    # the stiff dashpots: m/c of the cylinders' 6000 N s/m, and a dead impact
    pytest.param("linear", 800.0, 0.6, marks=pytest.mark.slow),
    pytest.param("hertz", -1.0, 0.05, marks=pytest.mark.slow)])
def test_the_ledger_closes_for_a_sphere_bouncing_on_a_vertically_driven_floor(law, c_wall,
                                                                              restitution):
    """The inelastic bouncing ball of tests/test_ledger_closure.py, a sphere: the ledger
    closes and its E_d is the container's work less what the window stored."""
    from test_ledger_closure import assert_ledger_closes, bouncing_granule
    cfg = bouncing_granule(law, c_wall=c_wall, restitution=restitution)
    cfg.granules.shape = "sphere"
    res = gd.simulate(cfg, progress=False)
    assert res.info["particle_mass"] == pytest.approx(sphere_mass(R), rel=1e-12)
    assert_ledger_closes(res)


# ------------------------------------------------------------ beds of spheres

def _sphere_bed(container="box", number=40, **changes):
    cfg = gd.default_config()
    for k, v in {"granules.shape": "sphere", "granules.number": number,
                 "granules.columns": 4, "granules.layout": "hex",
                 "container.shape": container, "container.width": 0.045,
                 "excitation.acceleration": 0.0, "excitation.frequency": 20.0,
                 "excitation.ramp_cycles": 0.0, "run.cycles": 4, "run.settle_time": 0.3,
                 "output.granule_every": 1, **changes}.items():
        cfg.set(k, v)
    return cfg


def test_a_settled_bed_of_spheres_at_rest_loses_no_energy():
    """No drive: the bed keeps its energy.  Its dissipation and kinetic energy stay far
    below the settling threshold, 1e-8 n m g r (measured: 6e-12 and 9e-13 of n m g r),
    and the ledger closes on that scale (4e-15)."""
    cfg = _sphere_bed()
    res = gd.simulate(cfg, progress=False)
    n, m, g = res.info["number"], res.info["particle_mass"], cfg.run.gravity
    scale = n * m * g * R
    e = res.energy
    assert res.settle_time_used < cfg.run.settle_time          # it did settle
    assert e["dissipated"][-1] - e["dissipated"][0] < 1e-9 * scale
    assert e["kinetic_translation"].max() + e["kinetic_rotation"].max() < 1e-9 * scale
    assert np.abs(res.energy_residual()).max() < 1e-12 * scale
    # the bed stands still
    for k in ("z_h", "z_v", "z_d"):
        assert np.ptp(res.granules[k], axis=0).max() < 1e-6 * R, k


@pytest.mark.slow
@pytest.mark.parametrize("distribution, spread", [("mono", 0.0), ("uniform", 0.3)])
def test_the_ledger_closes_for_a_shaken_bed_of_spheres_with_every_mechanism(distribution,
                                                                           spread):
    """A bed of equal or unequal spheres under a lid, shaken hard (30 m/s^2, 25 Hz):
    every mechanism dissipates, and E(t) - E(0) = W_in - D holds to 1e-4 of the input
    (each unequal pair with its own constants, its own elastic and spring energy)."""
    cfg = gd.default_config(total_mass=0.12)
    for k, v in {"granules.shape": "sphere", "granules.radius_distribution": distribution,
                 "granules.radius_spread": spread, "granules.layout": "grid",
                 "granules.columns": 4, "container.width": 0.042,
                 "container.lid_height": 0.05, "excitation.drive": "container",
                 "excitation.acceleration": 30.0, "excitation.frequency": 25.0,
                 "excitation.ramp_cycles": 1, "run.cycles": 3, "run.settle_time": 0.05,
                 "output.granule_every": 0}.items():
        cfg.set(k, v)
    cfg.run.dt = cfg.validate()["contact_time"] / 64    # the caps' O(dt^2): 1.7e-4 at /32
    res = gd.simulate(cfg, progress=False)
    e = res.energy
    w_in = e["input"][-1]
    assert w_in > 0
    for k in ("normal_wall", "normal_granule", "friction_wall", "friction_granule"):
        assert e[k][-1] > 1e-4 * w_in, f"{k} is not active in this run"
    assert np.abs(res.energy_residual()).max() < 1e-4 * w_in


def test_a_bed_in_a_bore_settles_inside_it():
    """Spheres dropped into a bore from random places come to rest inside it,
    |rho| + r <= W/2 (rho from the axis through (W/2, W/2)) up to a contact's overlap
    (a few 1e-6 r under the bed's weight), on or above the floor.  With no rolling
    resistance in the model, spheres rolling round the curved wall stop slowly: the bed
    is at rest to 1e-4 n m g r, not to the settling criterion's 1e-8, after 0.4 s."""
    cfg = _sphere_bed("bore", number=20, **{"granules.layout": "random",
                                            "run.settle_time": 0.4, "run.cycles": 1})
    W = cfg.container.width
    res = gd.simulate(cfg, progress=False)
    rho = np.hypot(res.z_h[-1] - W / 2, res.z_d[-1] - W / 2)
    assert np.all(rho + R <= W / 2 + 1e-3 * R)
    assert np.all(res.z_v[-1] >= R - 1e-3 * R)
    # the bed spreads over the bore's cross-section: some spheres lean on its wall
    assert np.any(rho + R > W / 2 - 1e-3 * R)
    e = res.energy
    scale = res.info["number"] * res.info["particle_mass"] * cfg.run.gravity * R
    assert e["kinetic_translation"][-1] + e["kinetic_rotation"][-1] < 1e-4 * scale


@pytest.mark.parametrize("angle", [0.0, 35.0, 120.0])
def test_a_sphere_thrown_radially_at_a_bore_bounces_back_radially(angle):
    """The curved wall's normal is radial: a sphere moving along the radius through the
    axis hits the wall head-on and comes back along the same line at e v0 (Tsuji: e
    at any speed).  A box's plane walls would reflect one component only."""
    W = 0.04
    cfg = sphere_case(**{"container.shape": "bore", "container.width": W,
                         "contact.damping_law": "hertz", "contact.restitution_wall": 0.5,
                         "run.gravity": 0.0})
    u = np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle))])   # (x, z)
    v0 = 0.2
    start = W / 2 + (W / 2 - R - 2e-5) * u
    st = state_of(cfg, z_h=[start[0]], z_v=[0.02], z_d=[start[1]],
                  v_h=[v0 * u[0]], v_d=[v0 * u[1]])
    cfg.run.dt = cfg.validate()["contact_time"] / 32
    cfg.run.duration = 6e-4
    cfg.run.output_every = 1
    res = gd.simulate(cfg, st, progress=False)
    v = np.array([res.v_h[-1, 0], res.v_d[-1, 0]])
    assert v @ u == pytest.approx(-0.5 * v0, rel=0.01)
    assert abs(v[0] * u[1] - v[1] * u[0]) < 1e-9 * v0
    assert abs(res.v_v[-1, 0]) < 1e-12
    assert np.abs(np.stack([res.omega_h, res.omega_v, res.omega])).max() < 1e-6


@pytest.mark.parametrize("law", ["history", "sgn"])
def test_a_sphere_sliding_round_a_bore_ends_rolling_at_five_sevenths(law):
    """Without gravity a sphere sent along the bore's wall without spin is held on it by
    the centripetal normal force alone.  Friction along the wall changes its speed,
    m dv/dt = F, and its spin about y, I dw/dt = -a F (arm a = r - delta, contact point
    +a rho/|rho| from the centre), so I w + m a v is kept: rolling, v = a w, it goes on
    at v = v0/(1 + I/(m a^2)) = 5/7 v0 spinning at w = +v/a about +y for a slide along
    +z at rho along +x.  The contact normal turns all the way, so the slip spring is
    carried round in the tangent plane; wrong signs of the wall's slip or torque end
    elsewhere (a slip of v + a w never stops)."""
    W = 0.04
    cfg = sphere_case(**{"container.shape": "bore", "container.width": W,
                         "contact.friction_law": law, "contact.damping_law": "hertz",
                         "contact.restitution_wall": 0.5, "run.gravity": 0.0})
    v0 = 0.2
    st = state_of(cfg, z_h=[W / 2 + (W / 2 - R)], z_v=[0.02], z_d=[W / 2], v_d=[v0])
    cfg.run.duration = 0.3              # rolling after about 0.07 s
    res = gd.simulate(cfg, st, progress=False)
    late = res.t > 0.2
    speed = np.hypot(res.v_h[late, 0], res.v_d[late, 0])
    rho = np.hypot(res.z_h[late, 0] - W / 2, res.z_d[late, 0] - W / 2)
    assert speed.mean() == pytest.approx(5 / 7 * v0, rel=2e-3)
    assert res.omega_v[late, 0].mean() == pytest.approx(5 / 7 * v0 / R, rel=2e-3)
    assert np.abs(res.omega_h[late, 0]).max() < 1e-6 * v0 / R
    assert np.abs(res.omega[late, 0]).max() < 1e-6 * v0 / R
    assert np.abs(rho - (W / 2 - R)).max() < 1e-4 * R          # on the wall all the way
    # it went round, and the contact normal with it: 3.0 rad in 0.3 s
    angle = np.unwrap(np.arctan2(res.z_d[:, 0] - W / 2, res.z_h[:, 0] - W / 2))
    assert angle[-1] - angle[0] > 2.5


def test_a_bore_takes_its_diameter_from_width_and_refuses_another_depth():
    """A bore's cross-section is a circle of diameter container.width: a depth that is
    neither 0 nor the width is refused (not ignored), and a bore too narrow for a sphere
    is refused by its diameter alone."""
    cfg = gd.builtin_case("spheres", total_mass=1.0)
    cfg.container.shape = "bore"
    with pytest.raises(gd.ConfigError, match=r"container.depth = 0.0518 m is not allowed with "
                                             r"container.shape = 'bore'.*use depth = 0"):
        cfg.validate()
    for depth in (0.0, cfg.container.width):
        cfg.container.depth = depth
        cfg.validate()
    cfg.container.depth = 0.0
    cfg.container.width = 0.012
    with pytest.raises(gd.ConfigError) as caught:
        cfg.validate()
    assert "container.width = 0.012 m is not allowed: a bore" in str(caught.value)
    assert "depth" not in str(caught.value)


def test_cylinders_in_a_bore_are_refused():
    cfg = gd.default_config(total_mass=0.5)
    cfg.container.shape = "bore"
    with pytest.raises(gd.ConfigError, match="bore"):
        cfg.validate()


# ------------------------------------------------------------ polydisperse beds

def _poly(distribution, spread, total_mass=0.3, seed=1, **changes):
    cfg = gd.default_config(total_mass=total_mass)
    for k, v in {"granules.shape": "sphere", "granules.radius_distribution": distribution,
                 "granules.radius_spread": spread, "granules.seed": seed,
                 "granules.layout": "random", "container.width": 0.06,
                 "run.settle_time": 0.0, "run.duration": 1e-5,
                 "output.granule_every": 0, **changes}.items():
        cfg.set(k, v)
    return cfg


def _drawn(cfg):
    """The case's derived quantities and each granule's radius, mass and inertia."""
    return cfg.validate(), *case_particles(cfg)


@pytest.mark.parametrize("distribution, spread", [("uniform", 0.3), ("lognormal", 0.25),
                                                  ("mono", 0.0)])
def test_a_polydisperse_bed_meets_its_mass_within_one_granule_and_its_radius_bounds(
        distribution, spread):
    cfg = _poly(distribution, spread)
    info, r, m, inertia = _drawn(cfg)
    n = info["number"]
    assert info["dimension"] == 3
    assert len(r) == len(m) == len(inertia) == n > 20
    # drawn while the next granule brings the total nearer: within half the heaviest
    # granule the distribution allows
    r_top = {"uniform": R * (1 + spread), "lognormal": R * np.exp(3 * spread - spread**2 / 2),
             "mono": R}[distribution]
    assert abs(m.sum() - cfg.granules.total_mass) <= 0.5 * sphere_mass(r_top)
    assert info["total_mass"] == pytest.approx(m.sum(), rel=1e-12)
    assert info["particle_mass"] == m.max()
    assert info["radius_min"] == r.min() and info["radius_max"] == r.max()
    np.testing.assert_allclose(m, sphere_mass(r), rtol=1e-12)
    np.testing.assert_allclose(inertia, 0.4 * m * r**2, rtol=1e-12)
    if distribution == "uniform":
        assert r.min() >= R * (1 - spread) and r.max() <= R * (1 + spread)
        assert r.max() / r.min() > 1.3
    elif distribution == "lognormal":
        # r exp(s g - s^2/2), g a standard normal cut at 3: the mean radius is r
        ln = np.log(r / R) + spread**2 / 2
        assert np.abs(ln).max() <= 3 * spread * (1 + 1e-12)
        assert r.max() / r.min() > 1.3
    else:
        assert np.all(r == R)


def test_uniform_radii_have_the_mean_and_the_spread_of_their_distribution():
    """Uniform in r (1 -+ s): mean r, standard deviation r s/sqrt(3); four standard errors."""
    s = 0.4
    _, r, m, _ = _drawn(_poly("uniform", s, total_mass=2.0, **{"container.width": 0.12}))
    n = len(r)
    sd = R * s / np.sqrt(3)
    assert n > 300
    assert abs(r.mean() - R) < 4 * sd / np.sqrt(n)
    assert r.std() == pytest.approx(sd, rel=4 / np.sqrt(2 * n))


def test_lognormal_radii_have_the_mean_and_the_spread_of_their_distribution():
    """ln r normal with standard deviation s, cut at 3 s (which narrows it by 1.4 %), and
    mean radius r (0.9995 r after the cut at s = 0.2); four standard errors."""
    s = 0.2
    _, r, m, _ = _drawn(_poly("lognormal", s, total_mass=2.0, **{"container.width": 0.12}))
    n = len(r)
    assert n > 300
    assert np.log(r).std() == pytest.approx(0.9866 * s, rel=4 / np.sqrt(2 * n))
    assert abs(r.mean() - 0.99945 * R) < 4 * R * s / np.sqrt(n)


@pytest.mark.parametrize("distribution, spread", [("mono", 0.0), ("uniform", 0.3),
                                                  ("lognormal", 0.25)])
@pytest.mark.parametrize("container", ["box", "bore"])
@pytest.mark.parametrize("layout", ["grid", "hex", "random"])
def test_every_layout_fills_every_container_with_equal_and_unequal_spheres(layout, container,
                                                                          distribution, spread):
    """0.3 kg of spheres in a container 0.1 m wide (and deep): every granule placed, none
    overlapping another or a wall."""
    cfg = _poly(distribution, spread, **{"granules.layout": layout, "granules.columns": 8,
                                         "container.shape": container,
                                         "container.width": 0.1})
    info, r, _, _ = _drawn(cfg)
    st = gd.initial_state(cfg)
    W = cfg.container.width
    x = np.stack([st.z_h, st.z_v, st.z_d], axis=1)
    assert len(x) == info["number"] == len(r)
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    i, j = np.triu_indices(len(r), 1)
    assert np.all(d[i, j] >= (r[i] + r[j]) * (1 - 1e-12))
    assert np.all(st.z_v >= r * (1 - 1e-12))
    if container == "box":
        for z in (st.z_h, st.z_d):
            assert np.all(z >= r * (1 - 1e-12)) and np.all(z <= W - r * (1 - 1e-12))
    else:
        rho = np.hypot(st.z_h - W / 2, st.z_d - W / 2)
        assert np.all(rho + r <= W / 2 * (1 + 1e-12))


def test_a_bed_is_its_seed():
    _, r1, *_ = _drawn(_poly("uniform", 0.3, seed=5))
    _, r2, *_ = _drawn(_poly("uniform", 0.3, seed=5))
    _, r3, *_ = _drawn(_poly("uniform", 0.3, seed=6))
    np.testing.assert_array_equal(r1, r2)
    assert len(r1) != len(r3) or np.any(r1 != r3)


def test_a_result_and_its_file_hold_each_granules_radius_mass_and_inertia(tmp_path):
    """The run's particles are the kernel's draw, and the result file keeps them."""
    cfg = _poly("uniform", 0.3, **{"granules.layout": "grid", "granules.columns": 10})
    _, r, m, inertia = _drawn(cfg)
    res = gd.simulate(cfg, progress=False)
    got = particles(res)
    for a, b in zip(got, (r, m, inertia)):
        np.testing.assert_array_equal(a, b)
    back = gd.load(res.to_hdf5(tmp_path / "poly.h5"))
    for a, b in zip(particles(back), (r, m, inertia)):
        np.testing.assert_array_equal(a, b)
