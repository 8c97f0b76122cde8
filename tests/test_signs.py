"""Closed forms that pin every sign of the drive analysis and the contact constants.

Each test is one exact statement a one-token change breaks (benchmarks/mutants.py
applies such changes and runs these tests): the sign of c_eff, the energy of the
force's fundamental, the weight taken out of a vertical drive's force, the
rotational share of a rolling cylinder, the tangential stiffness from its
definition, and a friction contact at each of the four walls against the oracle.
"""

import warnings

import numpy as np
import pytest

import granudamp as gd
from granudamp.apparent_mass import analyze_drive_signals, granule_force
from oracle import Oracle


# ------------------------------------------------------------ drive analysis, synthetic

@pytest.mark.parametrize("c", [3.0, -3.0])
def test_a_synthetic_force_m_a_plus_c_v_gives_m_eff_and_c_eff_with_their_signs(c):
    """F = m a_c + c v_c: m_eff = m, c_eff = c (a negative c feeds energy in), and the
    fundamental's work per cycle is E_d_force = pi c_eff w X_c^2 (positive: dissipated)."""
    w, X_c, m = 2 * np.pi * 20.0, 2e-3, 0.7
    t = np.linspace(0.0, 12 * 2 * np.pi / w, 12 * 400 + 1)
    x = -X_c * np.sin(w * t + 0.3)
    v = -X_c * w * np.cos(w * t + 0.3)
    a = X_c * w**2 * np.sin(w * t + 0.3)
    F = m * a + c * v + 5.0                      # a constant (the weight) does not matter
    r = analyze_drive_signals(t, a, F, omega=w, total_mass=1.0, cycles=12)
    assert r.m_eff == pytest.approx(m, rel=1e-9)
    assert r.c_eff == pytest.approx(c, rel=1e-9)
    assert r.X_c == pytest.approx(X_c, rel=1e-9)
    assert r.E_d_force == pytest.approx(np.pi * c * w * X_c**2, rel=1e-9)
    # the same work straight from its definition: the loop integral of F over x per cycle
    per_cycle = np.trapezoid(F * v, t) / 12
    assert r.E_d_force == pytest.approx(per_cycle, rel=1e-4)
    assert r.apparent_mass == pytest.approx(complex(m, -c / w), rel=1e-9)


# ------------------------------------------------------------ the weight of a vertical drive

def _bed_on_a_vertical_floor(total_mass=0.3):
    cfg = gd.default_config(total_mass=total_mass)
    cfg.excitation.drive = "container"
    cfg.primary.direction = "vertical"
    cfg.excitation.acceleration = 1e-3          # the floor barely moves: the bed rests
    cfg.excitation.frequency = 20.0
    cfg.excitation.ramp_cycles = 1.0
    cfg.run.cycles = 4
    cfg.run.settle_time = 0.15
    cfg.output.granule_every = 0
    return cfg


def test_a_bed_at_rest_on_a_vertical_floor_exerts_a_force_of_zero_mean():
    """F = F_cg - m g: the floor's push less the weight it carries, zero for a bed at rest
    (F_cg alone would be m g; adding the weight instead of removing it, 2 m g)."""
    cfg = _bed_on_a_vertical_floor()
    res = gd.simulate(cfg, progress=False)
    m = res.info["total_mass"]
    F = granule_force(res.series, res.config, m)
    assert abs(np.mean(F)) < 2e-3 * m * cfg.run.gravity
    # the floor does carry the weight: the granules push it down with m g
    assert np.mean(res.series["F_gy"]) == pytest.approx(-m * cfg.run.gravity, rel=2e-3)


@pytest.mark.parametrize("direction", ["horizontal", "vertical"])
def test_the_drive_force_is_the_rate_of_the_granules_momentum(direction):
    """sum m_i a_i = F along the drive axis (F = F_cg, or F_cg - m g vertically): the
    granules' momentum changes by the integral of F, sample by sample."""
    cfg = gd.default_config(total_mass=0.2)
    cfg.excitation.drive = "container"
    cfg.primary.direction = direction
    cfg.excitation.acceleration = 2.0
    cfg.excitation.frequency = 40.0
    cfg.excitation.ramp_cycles = 0.0
    cfg.run.cycles = 1
    cfg.run.settle_time = 0.1
    cfg.run.output_every = 2
    cfg.output.granule_every = 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # a bed at rest takes little work: closure is loose
        res = gd.simulate(cfg, progress=False)
    F = granule_force(res.series, res.config, res.info["total_mass"])
    v = res.v_v if direction == "vertical" else res.v_h
    P = res.info["particle_mass"] * np.asarray(v).sum(axis=1)
    J = np.concatenate([[0.0], np.cumsum(0.5 * (F[1:] + F[:-1]) * np.diff(res.t))])
    assert np.abs(J).max() > 0
    assert np.abs((P - P[0]) - J).max() < 0.02 * np.abs(J).max()


# ------------------------------------------------------------ rotational share

def test_a_cylinder_rolling_on_a_driven_floor_carries_two_thirds_of_its_energy_in_rotation():
    """Rolling without slip on a floor of velocity v_c: v + r w = v_c and, from rest,
    v = v_c/3 (a = a_c/3), so r w = 2 v: KE_rot = (1/2)(m r^2/2) w^2 = m v^2 against
    KE_trans = (1/2) m v^2: the rotational share of the kinetic energy is exactly 2/3.
    (On a fixed floor it would be 1/3: there v = -r w.)"""
    cfg = gd.default_config()
    cfg.granules.number = 1
    cfg.granules.columns = 1
    cfg.container.width = 0.1
    cfg.contact.mu_wall = 1.0                    # a_c/3 needs mu g > a_c/3: it never slips
    cfg.excitation.acceleration = 1.0
    cfg.excitation.frequency = 25.0
    cfg.excitation.ramp_cycles = 2.0
    cfg.run.cycles = 8
    cfg.run.settle_time = 0.05
    cfg.output.granule_every = 0
    res = gd.simulate(cfg, progress=False)
    a = gd.analyze(res, cycles=5)
    assert a.rotational_share == pytest.approx(2 / 3, abs=2e-3)
    e = res.energy
    assert e["kinetic_rotation"].max() > 0.5 * e["kinetic_translation"].max() > 0


# ------------------------------------------------------------ k_t from its definition

def test_the_tangential_stiffness_follows_its_definition_from_the_materials():
    """k_t = ratio * dF_n/d(delta) at the peak overlap of an undamped impact at
    reference_velocity: dF_n/d(delta) = (3/2) k delta_p^(1/2), delta_p = (5 m_eff v^2/(4 k))^(2/5),
    with k = (4/3) E_eff sqrt(R_eff) (wall: R_eff = r, m_eff = m_p; pair: r/2, m_p/2)."""
    cfg = gd.default_config(total_mass=0.5)
    cfg.contact.tangential_stiffness_ratio = 0.4
    info = cfg.validate()
    g, c, ct = cfg.granules, cfg.container, cfg.contact
    m_p = g.density * np.pi * g.radius**2 * g.length
    v = ct.reference_velocity

    def e_eff(e1, n1, e2, n2):
        return 1 / ((1 - n1**2) / e1 + (1 - n2**2) / e2)

    for kind, E, R, m_eff in (
            ("wall", e_eff(g.youngs_modulus, g.poisson_ratio, c.youngs_modulus, c.poisson_ratio),
             g.radius, m_p),
            ("granule", e_eff(g.youngs_modulus, g.poisson_ratio, g.youngs_modulus,
                              g.poisson_ratio), g.radius / 2, m_p / 2)):
        k = 4 / 3 * E * np.sqrt(R)
        assert info[f"k_{kind}"] == pytest.approx(k, rel=1e-12)
        delta_p = (5 * m_eff * v**2 / (4 * k)) ** 0.4
        assert info[f"kt_{kind}"] == pytest.approx(0.4 * 1.5 * k * np.sqrt(delta_p), rel=1e-12)


# ------------------------------------------------------------ friction at every wall

D0 = 2e-7   # initial overlap [m]
WALLS = {  # the centre (in radii) and the velocity [m/s]: into the wall, with a slip along it
    "bottom": ((2.0, 1.0), (0.03, -0.05), (0.0, -D0)),
    "lid": ((2.0, 3.0), (-0.03, 0.05), (0.0, D0)),
    "left": ((1.0, 2.0), (-0.05, 0.03), (-D0, 0.0)),
    "right": ((3.0, 2.0), (0.05, -0.03), (D0, 0.0)),
}


@pytest.mark.parametrize("friction", ["history", "regularized"])
@pytest.mark.parametrize("wall", list(WALLS))
def test_a_friction_contact_at_each_wall_agrees_with_the_oracle(wall, friction):
    """One spinning granule driven into one wall with a slip along it: the kernel's state,
    ledger and slip spring after the contact match the NumPy oracle's."""
    cfg = gd.default_config()
    r = cfg.granules.radius
    cfg.granules.number = 1
    cfg.granules.columns = 1
    cfg.container.width = 4 * r
    cfg.container.lid_height = 4 * r
    cfg.contact.friction_law = friction
    cfg.contact.mu_wall = 0.5
    cfg.excitation.acceleration = 0.0
    cfg.excitation.ramp_cycles = 0.0
    cfg.run.settle_time = 0.0
    info = cfg.validate()
    nsteps = 80
    cfg.run.duration = nsteps * info["dt"]
    cfg.run.output_every = nsteps
    st = gd.initial_state(cfg)
    (cx, cy), (vx, vy), (dx, dy) = WALLS[wall]
    st.z_h, st.z_v = np.array([cx * r + dx]), np.array([cy * r + dy])
    st.v_h, st.v_v = np.array([vx]), np.array([vy])
    st.omega = np.array([40.0])
    res = gd.simulate(cfg, st, progress=False)
    assert res.energy["friction_wall"][-1] > 0, "no friction at this wall"
    ora = Oracle(cfg, info)
    y = ora.run(ora.from_state(st), nsteps)
    ref = ora.from_state(res.final_state)
    for name, sl in (("z", slice(2, 4)), ("theta", slice(4, 5)), ("v", slice(5, 7)),
                     ("omega", slice(7, 8)), ("ledger", slice(8, 14)), ("xi", slice(14, 18))):
        a, b = y[sl], ref[sl]
        scale = max(np.abs(b).max(), 1e-300)
        assert np.abs(a - b).max() <= 1e-9 * scale, name
    # the friction took energy from the spin: |omega| fell
    assert abs(res.final_state.omega[0]) < 40.0
