"""Closed forms of one sphere's contacts, each named for the defect it catches
(docs/model.md, Sects. 11-12; benchmarks/mutants.py runs these against one-token
mutants of the kernel's sphere contacts).

- Rolling on a soft floor: the lever arm from the centre to the contact is r - delta,
  not r.  With a given soft k_wall the sphere rests at delta/r = 5 %, so the rolling
  condition v + (r - delta) omega = 0 and the speed it ends at, v0/(1 + I/(m (r -
  delta)^2)), are 3.7 % and 3 % away from what an arm r gives.
- A static contact turned through an angle: the spring of its history is carried into
  the new tangent plane keeping its length, so |F_t| = k_t |xi| and the spring energy
  k_t |xi|^2/2 stay what they were (left in the old plane, |F_t| falls to
  k_t |xi| cos(angle)), and F_t . n = 0: the normal force is the Hertz force alone.
- A sphere thrown at each wall of the box by name (floor, lid, left, right, front,
  back) and at the bore's curved wall: it rebounds with the restitution at the Hertz
  contact time, and the wall's own slot holds the contact's spring.

Steel spheres of r = 5 mm (tests/test_spheres.py's case); axes x (h) along the drive,
y (v) up, z (d) depth; omega_h, omega_v, omega about x, y, z.
"""

import numpy as np
import pytest

import granudamp as gd
from conftest import state_of
from test_spheres import R, crossings, e_star, hertz_time, sphere_case, sphere_mass

G = 9.81
K_SOFT = 1.0e4          # a soft wall spring [N/m^1.5]: a resting sphere's delta/r = 5 %

#: the box's walls, in the order of a sphere's wall slots (State.xi_wall[:, slot, :]):
#: name -> (slot, axis of the normal, the wall's side: 0 at the origin, 1 at the far side)
BOX_WALLS = {"floor": (0, 1, 0), "lid": (1, 1, 1), "left": (2, 0, 0), "right": (3, 0, 1),
             "front": (4, 2, 0), "back": (5, 2, 1)}
AXES = ("h", "v", "d")


def kick_forces(cfg, st, n):
    """Force [N] and torque [N m] (n, 3) on each sphere in the Verlet kick block of `st`
    (the rates of its last force evaluation times the masses and inertias)."""
    info = cfg.validate()
    m, inertia = info["particle_mass"], info["particle_inertia"]
    k = np.asarray(st.kick)[1:1 + 6 * n].reshape(6, n)
    return m * k[:3].T, inertia * k[3:].T


# ------------------------------------------------------------ rolling on a soft floor

def _soft_floor(law, integrator):
    """One sphere on a floor of k_wall = K_SOFT (and soft pairs, so that the step follows
    the soft contact), friction mu_wall = 0.3."""
    return sphere_case(**{"contact.k_wall": K_SOFT, "contact.k_granule": K_SOFT,
                          "contact.friction_law": law, "run.integrator": integrator,
                          "contact.damping_law": "hertz", "contact.restitution_wall": 0.2})


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
@pytest.mark.parametrize("law", ["history", "linear_history"])
def test_a_sphere_on_a_soft_floor_rolls_on_the_lever_arm_r_minus_delta(law, integrator):
    """Sent sliding at v0 from rest at its static overlap delta (k delta^1.5 = m g), the
    sphere slides at v0 - mu g t, then rolls: its contact point, a = r - delta below the
    centre, is at rest, v + a omega_z = 0, and the angular momentum about that point,
    I omega + m a v, is what it was: v = v0/(1 + I/(m a^2)).  Friction took the kinetic
    energy that rolling does not keep, q/(1 + q) of m v0^2/2 with q = I/(m a^2), and the
    ledger closes on it.  With delta/r = 5 % an arm r would give v + a omega = 0.037 v0,
    v 3 % higher (5/7 v0) and a loss of 2/7 of the energy instead of 0.3074."""
    cfg = _soft_floor(law, integrator)
    m = sphere_mass(R)
    mu = cfg.contact.mu_wall
    delta = (m * G / K_SOFT) ** (2 / 3)
    a = R - delta
    assert 0.045 < delta / R < 0.055
    v0 = 0.1
    v_end = v0 / (1 + 0.4 * R**2 / a**2)
    t_roll = (v0 - v_end) / (mu * G)
    st = state_of(cfg, z_h=[0.05], z_v=[a], z_d=[0.05], v_h=[v0])
    cfg.run.dt = 2e-5                  # the tangential spring's period (22 ms) over 1100
    cfg.run.duration = 10 * t_roll
    cfg.run.output_every = 1
    res = gd.simulate(cfg, st, progress=False)
    g, t = res.granules, res.t
    v, w, z = g["v_h"][:, 0], g["omega"][:, 0], g["z_v"][:, 0]
    # at rest vertically: the overlap is the static one throughout
    assert np.abs(z - a).max() < 1e-9 * delta
    sliding = (t > 0.2 * t_roll) & (t < 0.8 * t_roll)
    assert np.polyfit(t[sliding], v[sliding], 1)[0] == pytest.approx(-mu * G, rel=2e-3)
    late = t > 7 * t_roll
    arm = z[late]                 # the centre's height over the floor, r - delta
    assert np.abs(v[late] + arm * w[late]).max() < 1e-3 * v0     # measured 9e-5
    assert v[late].mean() == pytest.approx(v_end, rel=1e-4)           # measured 7e-6
    assert w[late].mean() == pytest.approx(-v_end / a, rel=1e-4)
    for k in ("v_v", "v_d", "omega_h", "omega_v"):
        assert np.abs(g[k]).max() < 1e-12, k
    e = res.energy
    e0 = 0.5 * m * v0**2
    assert e["kinetic_translation"][0] == pytest.approx(e0, rel=1e-12)
    q = 0.4 * R**2 / a**2
    assert e["friction_wall"][-1] == pytest.approx(q / (1 + q) * e0, rel=1e-5)
    # measured: RK4 6e-13 / 2e-13, Verlet 2.8e-7 (second order) with either law (Verlet's
    # first evaluation books the work its forces take, -F_t . v_t, not a spring's rate)
    closes = {"rk4": 1e-10, "verlet": 2e-6}[integrator]
    assert np.abs(res.energy_residual()).max() < closes * e0


# ------------------------------------------------------------ a contact turned

def _rotation(axis, angle):
    """The rotation matrix about unit `axis` by `angle` [rad] (Rodrigues)."""
    e = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _one_step(cfg, st, dt=1e-11):
    """The result of one step of dt [s] from st (a sample before and after)."""
    cfg.run.dt = dt
    cfg.run.duration = dt
    cfg.run.output_every = 1
    res = gd.simulate(cfg, st, progress=False)
    assert len(res.t) == 2
    return res


def _forces_after_one_step(cfg, st, n, dt=1e-11):
    """(result, force (n, 3) [N] on each sphere at the start of a step of dt): the rates
    of the kick block under Verlet, the momentum the step added over dt under RK4 (from
    rest, the positions move by some 1e-19 m in so short a step; undamped, e = 1, no
    dashpot adds a force as the spheres start to move)."""
    res = _one_step(cfg, st, dt)
    fin = res.final_state
    if cfg.run.integrator == "verlet":
        return res, kick_forces(cfg, fin, n)[0]
    m = res.info["particle_mass"]
    v0 = np.stack([np.asarray(getattr(st, f"v_{k}"), dtype=float) for k in AXES], axis=1)
    v1 = np.stack([getattr(fin, f"v_{k}") for k in AXES], axis=1)
    return res, m * (v1 - v0) / dt


#: the pair's line of centres before the turn (oblique in all three axes), the tangent
#: of its spring, and the turn: 40 degrees about n x t, so n turns towards t
N_BEFORE = np.array([0.6, 0.48, 0.64])
T_BEFORE = np.cross(N_BEFORE, [0.0, 0.0, 1.0]) / np.linalg.norm(np.cross(N_BEFORE, [0.0, 0.0, 1.0]))
TURN = _rotation(np.cross(N_BEFORE, T_BEFORE), np.radians(40.0))


def _turned_pair(law, integrator, xi_before):
    """Two spheres at rest (no gravity) overlapping by delta along TURN n_before, the
    pair's spring xi_before [m] as it was before the turn; (case, state, delta)."""
    cfg = sphere_case(**{"granules.number": 2, "granules.columns": 2, "run.gravity": 0.0,
                         "container.width": 0.2, "contact.friction_law": law,
                         "run.integrator": integrator, "contact.mu_granule": 0.5,
                         "contact.restitution_granule": 1.0})
    n = TURN @ N_BEFORE
    delta = 2e-6
    c = np.full(3, 0.1)
    p0, p1 = c + 0.5 * (2 * R - delta) * n, c - 0.5 * (2 * R - delta) * n   # n onto sphere 0
    st = state_of(cfg, z_h=[p0[0], p1[0]], z_v=[p0[1], p1[1]], z_d=[p0[2], p1[2]])
    st.pairs = np.array([[0, 1]])
    st.xi_pair = np.asarray(xi_before, dtype=float).reshape(1, 3)
    return cfg, st, delta


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
@pytest.mark.parametrize("law", ["history", "linear_history"])
def test_a_loaded_static_pair_contact_turned_through_an_angle_keeps_its_force_and_energy(
        law, integrator):
    """A static contact whose spring xi = s t (k_t s = mu F_n/2) was set in its tangent
    plane, then turned rigidly by 40 degrees: the spring is the turned one, xi = s TURN t,
    so F_t = -k_t s TURN t on sphere 0 (|F_t| = k_t s, not k_t s cos 40 = 0.77 k_t s),
    F_t . n = 0 (the force along n is the Hertz force k delta^1.5), and the contact
    stores 2/5 k delta^2.5 + k_t s^2/2 before and after the step."""
    info = sphere_case(**{"granules.number": 2, "granules.columns": 2,
                          "contact.restitution_granule": 1.0}).validate()
    k, kt = info["k_granule"], info["kt_granule"]
    delta = 2e-6
    s = 0.25 * k * delta**1.5 / kt          # half the cap mu F_n, mu = 0.5
    cfg, st, delta = _turned_pair(law, integrator, s * T_BEFORE)
    res, f = _forces_after_one_step(cfg, st, 2)
    n, t = TURN @ N_BEFORE, TURN @ T_BEFORE
    fn = k * delta**1.5
    np.testing.assert_allclose(f[0] @ n, fn, rtol=1e-10)
    np.testing.assert_allclose(f[0] - (f[0] @ n) * n, -kt * s * t, rtol=0, atol=1e-10 * kt * s)
    np.testing.assert_allclose(f[1], -f[0], rtol=0, atol=1e-12 * fn)
    xi = res.final_state.xi_pair[0]
    np.testing.assert_allclose(xi, s * t, rtol=0, atol=1e-10 * s)
    stored = 0.4 * k * delta**2.5 + 0.5 * kt * s**2
    np.testing.assert_allclose(res.energy["contact"], stored, rtol=1e-10)


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
@pytest.mark.parametrize("law", ["history", "linear_history"])
def test_a_spring_given_a_normal_part_exerts_no_normal_force(law, integrator):
    """A sphere pressed on the floor by delta (no gravity) with a spring xi = (xa, xn, xc)
    that has a part xn along the floor's normal: the friction force lies in the floor,
    F_y = k delta^1.5 exactly (F_t . n = 0), and the spring is turned into the floor's
    plane keeping its length: F_t = -k_t |xi| (xa, 0, xc)/|(xa, 0, xc)|."""
    cfg = sphere_case(**{"run.gravity": 0.0, "contact.friction_law": law,
                         "run.integrator": integrator, "contact.mu_wall": 0.5,
                         "contact.restitution_wall": 1.0})
    info = cfg.validate()
    k, kt = info["k_wall"], info["kt_wall"]
    delta = 1e-6
    fn = k * delta**1.5
    xi = np.array([0.3, 0.5, -0.2]) * 0.2 * fn / kt / np.sqrt(0.38)   # |xi| k_t = 0.4 mu F_n
    slots = np.zeros((1, 6, 3))
    slots[0, 0] = xi
    st = state_of(cfg, z_h=[0.05], z_v=[R - delta], z_d=[0.05], xi_wall=slots)
    res, f = _forces_after_one_step(cfg, st, 1)
    plane = np.array([xi[0], 0.0, xi[2]])
    np.testing.assert_allclose(f[0, 1], fn, rtol=1e-10)
    np.testing.assert_allclose(f[0, [0, 2]], (-kt * np.linalg.norm(xi) * plane
                                              / np.linalg.norm(plane))[[0, 2]], rtol=1e-10)
    kept = res.final_state.xi_wall[0, 0]
    assert abs(kept[1]) < 1e-10 * np.linalg.norm(xi)
    assert np.linalg.norm(kept) == pytest.approx(np.linalg.norm(xi), rel=1e-10)


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
@pytest.mark.parametrize("law", ["history", "linear_history"])
def test_a_spring_stretched_past_the_cap_is_cut_back_to_it(law, integrator):
    """A sphere pressed on the floor by delta (no gravity), slipping along x at s with
    c_t s = 0.2 mu F_n, its spring stretched along x to xi0 = 3 mu F_n/k_t: the spring is
    cut back to the Coulomb cap at once, 'history' to k_t xi = mu F_n, 'linear_history'
    to spring plus dashpot at the cap, k_t xi + c_t s = mu F_n (xi = 0.8 mu F_n/k_t);
    the friction is -mu F_n along x, and the spring energy cut off, k_t (xi0^2 -
    xi^2)/2, is booked as dissipated at the start."""
    cfg = sphere_case(**{"run.gravity": 0.0, "contact.friction_law": law,
                         "run.integrator": integrator, "contact.mu_wall": 0.5})
    info = cfg.validate()
    k, kt, ct = info["k_wall"], info["kt_wall"], info["ct_wall"]
    delta = 1e-6
    cap = 0.5 * k * delta**1.5
    slip = 0.2 * cap / ct
    xi0 = 3 * cap / kt
    slots = np.zeros((1, 6, 3))
    slots[0, 0, 0] = xi0
    st = state_of(cfg, z_h=[0.05], z_v=[R - delta], z_d=[0.05], v_h=[slip], xi_wall=slots)
    res, f = _forces_after_one_step(cfg, st, 1)
    xi = {"history": cap / kt, "linear_history": 0.8 * cap / kt}[law]
    # (the normal dashpot adds 1e-7 of the cap as the sphere starts to lift off)
    np.testing.assert_allclose(f[0, [0, 2]], [-cap, 0.0], rtol=1e-6, atol=1e-12 * cap)
    kept = res.final_state.xi_wall[0, 0]      # (and the slip of the step, s dt = 5e-7 xi)
    np.testing.assert_allclose(kept, [xi, 0.0, 0.0], rtol=2e-6, atol=1e-12 * xi)
    e = res.energy
    assert e["friction_wall"][0] == pytest.approx(0.5 * kt * (xi0**2 - xi**2), rel=1e-9)
    assert e["contact"][0] == pytest.approx(0.4 * k * delta**2.5 + 0.5 * kt * xi**2, rel=1e-9)


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
@pytest.mark.parametrize("law", ["history", "linear_history"])
def test_a_loaded_static_contact_rolled_round_the_bore_keeps_its_force_and_energy(
        law, integrator):
    """The contact point rolled round the bore's wall by 50 degrees: a sphere at rest
    pressed on the curved wall by delta (no gravity) at azimuth phi, its spring xi = s
    tau(phi - 50 deg) set along the wall's horizontal tangent where the contact was.
    The spring is carried round, xi = s tau(phi), F_t = -k_t s tau(phi) (not
    k_t s cos 50 = 0.64 k_t s), the force along the normal is the Hertz one, and the
    spring stores k_t s^2/2 before and after."""
    W = 0.04
    cfg = sphere_case(**{"container.shape": "bore", "container.width": W, "run.gravity": 0.0,
                         "contact.friction_law": law, "run.integrator": integrator,
                         "contact.mu_wall": 0.5, "contact.restitution_wall": 1.0})
    info = cfg.validate()
    k, kt = info["k_wall"], info["kt_wall"]
    delta = 1e-6
    fn = k * delta**1.5
    s = 0.25 * fn / kt
    phi, before = np.radians(110.0), np.radians(60.0)

    def tangent(angle):      # horizontal, along increasing azimuth in the x-z plane
        return np.array([-np.sin(angle), 0.0, np.cos(angle)])

    rho = np.array([np.cos(phi), 0.0, np.sin(phi)])
    centre = np.array([W / 2, 0.02, W / 2]) + (W / 2 - R + delta) * rho
    slots = np.zeros((1, 3, 3))
    slots[0, 2] = s * tangent(before)
    st = state_of(cfg, z_h=[centre[0]], z_v=[centre[1]], z_d=[centre[2]], xi_wall=slots)
    res, f = _forces_after_one_step(cfg, st, 1)
    n = -rho                                         # into the bore, onto the sphere
    np.testing.assert_allclose(f[0] @ n, fn, rtol=1e-10)
    np.testing.assert_allclose(f[0] - (f[0] @ n) * n, -kt * s * tangent(phi), rtol=0,
                               atol=1e-10 * kt * s)
    np.testing.assert_allclose(res.final_state.xi_wall[0, 2], s * tangent(phi), rtol=0,
                               atol=1e-10 * s)
    stored = 0.4 * k * delta**2.5 + 0.5 * kt * s**2
    np.testing.assert_allclose(res.energy["contact"], stored, rtol=1e-10)


# ------------------------------------------------------------ every wall by name

def _box_case(**changes):
    """One sphere in a closed box 0.1 m wide, high and deep, no gravity."""
    return sphere_case(**{"container.lid_height": 0.1, "run.gravity": 0.0,
                          "contact.damping_law": "hertz", **changes})


def _wall_time(cfg, v0):
    """The Hertz contact time of the sphere at a flat wall at v0 [m/s] (R_eff = r, m_eff
    = m, E* of the granule and the wall) [s]."""
    g, c = cfg.granules, cfg.container
    E = e_star(g.youngs_modulus, g.poisson_ratio, c.youngs_modulus, c.poisson_ratio)
    return hertz_time(sphere_mass(R), R, E, v0)


def _throw(cfg, wall, v0, tangential=0.0, fine=64, stop=None):
    """Throw the sphere at `wall` of BOX_WALLS at v0 [m/s] from 20 um off it, sliding
    along it at `tangential` [m/s]; the result (to the end of the rebound, or to `stop`
    [s]) and the sphere's gap to that wall [m] at each sample."""
    slot, axis, far = BOX_WALLS[wall]
    W = 0.1
    pos = np.full(3, W / 2)
    vel = np.zeros(3)
    pos[axis] = W - R - 2e-5 if far else R + 2e-5
    vel[axis] = v0 if far else -v0
    vel[(axis + 1) % 3] = tangential
    st = state_of(cfg, **{f"z_{k}": [pos[i]] for i, k in enumerate(AXES)},
                  **{f"v_{k}": [vel[i]] for i, k in enumerate(AXES)})
    cfg.run.dt = cfg.validate()["contact_time"] / fine
    cfg.run.duration = stop if stop else 4e-5 / v0 + 6e-4
    cfg.run.output_every = 1
    res = gd.simulate(cfg, st, progress=False)
    z = res.granules[f"z_{AXES[axis]}"][:, 0]
    gap = (W - z if far else z) - R
    return res, gap


@pytest.mark.parametrize("wall", list(BOX_WALLS))
def test_a_sphere_thrown_at_each_wall_of_the_box_rebounds_at_the_hertz_contact_time(wall):
    """Undamped (e = 1): the sphere comes back at v0 after the Hertz contact time of a
    wall contact (R_eff = r, m_eff = m); with e = 0.5 (Tsuji) at 0.5 v0."""
    v0 = 0.2
    slot, axis, far = BOX_WALLS[wall]
    out = 1.0 if far else -1.0          # the direction towards the wall along its axis
    cfg = _box_case(**{"contact.restitution_wall": 1.0})
    res, gap = _throw(cfg, wall, v0, fine=100)
    t_in, t_out = crossings(res.t, gap)
    assert t_out - t_in == pytest.approx(_wall_time(cfg, v0), rel=0.02)
    v = res.granules[f"v_{AXES[axis]}"][:, 0]
    assert v[-1] == pytest.approx(-out * v0, rel=1e-5)
    res, _ = _throw(_box_case(**{"contact.restitution_wall": 0.5}), wall, v0)
    v = res.granules[f"v_{AXES[axis]}"][:, 0]
    assert v[-1] == pytest.approx(-out * 0.5 * v0, rel=0.01)


@pytest.mark.parametrize("wall", list(BOX_WALLS))
def test_each_wall_of_the_box_keeps_its_contact_spring_in_its_own_slot(wall):
    """Half-way through an impact that slides along the wall (friction 'history'), the
    contact's spring is in that wall's slot of State.xi_wall, in the wall's plane, and
    every other slot is empty; after the rebound it is released."""
    v0 = 0.2
    slot, axis, far = BOX_WALLS[wall]
    cfg = _box_case(**{"contact.restitution_wall": 0.5, "contact.friction_law": "history"})
    t_c = _wall_time(cfg, v0)
    res, gap = _throw(cfg.copy(), wall, v0, tangential=0.05, stop=2e-5 / v0 + 0.5 * t_c)
    assert gap[-1] < 0                               # in contact at the end
    xi = res.final_state.xi_wall[0]
    assert np.linalg.norm(xi[slot]) > 0
    assert abs(xi[slot][axis]) < 1e-9 * np.linalg.norm(xi[slot])
    others = np.delete(xi, slot, axis=0)
    assert np.all(others == 0.0)
    res, gap = _throw(cfg.copy(), wall, v0, tangential=0.05)
    assert gap[-1] > 0 and np.all(res.final_state.xi_wall == 0.0)


def test_a_sphere_thrown_at_the_bore_wall_rebounds_at_the_hertz_contact_time_in_its_slot():
    """The bore's curved wall: undamped, the sphere comes back radially at v0 after the
    Hertz contact time of a flat wall within 2 % (in a bore of radius R_b = 20 r, where a
    concave contact's equivalent radius r sqrt(R_b/(R_b - r)) would shorten it by 0.5 %);
    mid-impact, sliding along the wall, its spring is in slot 2 (bottom, lid, the curved
    wall) and the other slots are empty."""
    W = 0.2
    cfg = sphere_case(**{"container.shape": "bore", "container.width": W,
                         "contact.damping_law": "hertz", "contact.restitution_wall": 1.0,
                         "run.gravity": 0.0, "contact.friction_law": "history"})
    v0 = 0.2
    u = np.array([np.cos(0.7), 0.0, np.sin(0.7)])
    start = np.array([W / 2, 0.02, W / 2]) + (W / 2 - R - 2e-5) * u
    st = state_of(cfg, z_h=[start[0]], z_v=[start[1]], z_d=[start[2]],
                  v_h=[v0 * u[0]], v_d=[v0 * u[2]])
    info = cfg.validate()
    cfg.run.dt = info["contact_time"] / 100
    cfg.run.duration = 4e-5 / v0 + 6e-4
    cfg.run.output_every = 1
    res = gd.simulate(cfg, st, progress=False)
    rho = np.hypot(res.z_h[:, 0] - W / 2, res.z_d[:, 0] - W / 2)
    t_in, t_out = crossings(res.t, W / 2 - rho - R)
    assert t_out - t_in == pytest.approx(_wall_time(cfg, v0), rel=0.02)
    v = np.array([res.v_h[-1, 0], res.v_v[-1, 0], res.v_d[-1, 0]])
    np.testing.assert_allclose(v, -v0 * u, rtol=0, atol=1e-5 * v0)
    # mid-impact with a slide along the wall (vertical, so it stays radial)
    st.v_v = np.array([0.05])
    cfg.run.duration = 2e-5 / v0 + 0.5 * (t_out - t_in)
    mid = gd.simulate(cfg, st, progress=False).final_state.xi_wall[0]
    assert abs(mid[2][1]) > 0 and np.linalg.norm(mid[2] - mid[2][1] * np.eye(3)[1]) < \
        1e-9 * abs(mid[2][1])
    assert np.all(mid[[0, 1]] == 0.0)


# ------------------------------------------------------------ a slide round the bore

def test_a_sphere_sliding_round_a_soft_bore_closes_the_ledger_to_rk4s_order():
    """Without gravity a sphere slides round the bore's soft wall (k_wall = 3e5 N/m^1.5,
    delta/r = 1.5 %), started at the overlap that holds it on its circle at v0; friction
    at the cap slows it, so its overlap falls with its speed.  The contact's normal turns
    by Omega dt = 2e-3 in a step, so inside an RK4 step the spring leans out of the
    tangent plane it was turned into at the step's start: the friction force must still
    be the spring's part in the tangent plane.  It then does no work on the radial motion,
    and the ledger closes as RK4 does, E(t) - E(0) = -D to 2e-11 of E(0) (9.5e-10 at twice
    the step, 1.5e-12 at half: fourth order).  A friction force that keeps the spring's
    normal part does that work unbooked: 4.5e-7, falling only as the step."""
    W, K, v0 = 0.02, 3e5, 0.5
    cfg = sphere_case(**{"container.shape": "bore", "container.width": W, "contact.k_wall": K,
                         "contact.k_granule": K, "contact.friction_law": "history",
                         "contact.damping_law": "hertz", "contact.restitution_wall": 0.3,
                         "contact.mu_wall": 0.3, "run.gravity": 0.0})
    m = sphere_mass(R)
    delta = 1e-5
    for _ in range(60):                  # k delta^1.5 = m v0^2/(W/2 - r + delta)
        delta = (m * v0**2 / (W / 2 - R + delta) / K) ** (2 / 3)
    rho = W / 2 - R + delta
    st = state_of(cfg, z_h=[W / 2 + rho], z_v=[0.02], z_d=[W / 2], v_d=[v0])
    cfg.run.dt = 2e-5
    cfg.run.duration = 0.02
    cfg.run.output_every = 5
    res = gd.simulate(cfg, st, progress=False)
    e = res.energy
    speed = np.hypot(res.v_h[:, 0], res.v_d[:, 0])
    assert speed[-1] < 0.75 * v0                          # it slid: friction took a quarter
    assert e["friction_wall"][-1] > 0.2 * e["stored"][0]
    assert np.abs(res.energy_residual()).max() < 1e-9 * e["stored"][0]


def test_a_sphere_pair_that_parts_after_a_slide_releases_its_spring():
    """Two spheres meet obliquely with a slip (friction 'history'), slide, and part: once
    apart the pair, still on the pair list, holds no spring and stores no energy, and the
    spring's energy at the parting went to the friction ledger (which closes)."""
    cfg = sphere_case(**{"granules.number": 2, "granules.columns": 2, "run.gravity": 0.0,
                         "container.width": 0.2, "contact.friction_law": "history",
                         "contact.damping_law": "hertz", "contact.restitution_granule": 0.7,
                         "contact.mu_granule": 0.5})
    info = cfg.validate()
    n = N_BEFORE / np.linalg.norm(N_BEFORE)
    c = np.full(3, 0.1)
    p0, p1 = c + 0.5 * (2 * R + 1e-5) * n, c - 0.5 * (2 * R + 1e-5) * n
    v0 = -0.1 * n + 0.05 * T_BEFORE
    st = state_of(cfg, z_h=[p0[0], p1[0]], z_v=[p0[1], p1[1]], z_d=[p0[2], p1[2]],
                  v_h=[v0[0], -v0[0]], v_v=[v0[1], -v0[1]], v_d=[v0[2], -v0[2]])
    cfg.run.dt = info["contact_time"] / 32
    cfg.run.duration = 1e-5 / 0.2 + 3 * info["contact_time"]
    cfg.run.output_every = 1
    res = gd.simulate(cfg, st, progress=False)
    fin = res.final_state
    d = np.array([fin.z_h[0] - fin.z_h[1], fin.z_v[0] - fin.z_v[1], fin.z_d[0] - fin.z_d[1]])
    assert 2 * R < np.linalg.norm(d) < 2 * R + 1e-4         # parted, and still listed
    assert [list(p) for p in fin.pairs] == [[0, 1]]
    e = res.energy
    assert e["friction_granule"][-1] > 0
    assert np.all(fin.xi_pair == 0.0)
    assert e["contact"][-1] == 0.0
    assert np.abs(res.energy_residual()).max() < 1e-3 * e["stored"][0]   # 9.5e-5 at t_c/32


# ------------------------------------------------------------ the ledger of an impact with spin

def _spinning_impact(target, integrator, fine):
    """An oblique impact with slip of spinning spheres (friction 'history', Tsuji
    damping, no gravity) at t_c/fine: two equal spheres ("pair"), two unequal ones
    ("unequal": radii 1 -+ 0.5 r, seed 3) or one sphere on the floor ("wall"); the
    result."""
    ch = {"run.gravity": 0.0, "contact.friction_law": "history", "contact.damping_law": "hertz",
          "contact.restitution_granule": 0.7, "contact.restitution_wall": 0.5,
          "contact.mu_granule": 0.5, "contact.mu_wall": 0.5, "run.integrator": integrator}
    if target == "wall":
        cfg = sphere_case(**ch)
        st = state_of(cfg, z_h=[0.05], z_v=[R + 2e-5], z_d=[0.05], v_h=[0.05], v_v=[-0.2],
                      v_d=[-0.03], omega_h=[40.0], omega_v=[15.0], omega=[-30.0])
        approach = 0.2
    else:
        ch.update({"granules.number": 2, "granules.columns": 2, "container.width": 0.2})
        if target == "unequal":
            ch.update({"granules.radius_distribution": "uniform", "granules.radius_spread": 0.5,
                       "granules.seed": 3})
        cfg = sphere_case(**ch)
        r = gd.kernel.particles(cfg.to_namelist_text())["radius"]
        n = N_BEFORE / np.linalg.norm(N_BEFORE)
        c = np.full(3, 0.1)
        p0, p1 = c + 0.5 * (r.sum() + 1e-5) * n, c - 0.5 * (r.sum() + 1e-5) * n
        v0 = -0.1 * n + 0.05 * T_BEFORE
        st = state_of(cfg, z_h=[p0[0], p1[0]], z_v=[p0[1], p1[1]], z_d=[p0[2], p1[2]],
                      v_h=[v0[0], -v0[0]], v_v=[v0[1], -v0[1]], v_d=[v0[2], -v0[2]],
                      omega_h=[30.0, -40.0], omega_v=[-10.0, 25.0], omega=[20.0, 5.0])
        approach = 0.2
    info = cfg.validate()
    cfg.run.dt = info["contact_time"] / fine
    cfg.run.duration = 2e-5 / approach + 3 * info["contact_time"]
    cfg.run.output_every = 1
    return gd.simulate(cfg, st, progress=False)


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
@pytest.mark.parametrize("target", ["pair", "unequal", "wall"])
def test_an_oblique_impact_of_spinning_spheres_closes_the_ledger_to_the_integrators_order(
        target, integrator):
    """Friction and normal damping both dissipate (4-19 % and 10-42 % of the energy),
    and E(t) - E(0) = -D to the integrator's order: at t_c/64 within 5e-5 (RK4,
    measured 1.1-3.1e-5) or 6e-4 (Verlet, whose powers are booked at the velocities the
    kicks end at: 1.1-3.6e-4), and at least 3.5 times closer than at t_c/32 (measured
    4.0-6.7 and 4.1-4.5).  A power booked with a wrong sign (the spin's part of the slip
    at the step's end, the damping's) or at the wrong arm leaves an error of first order."""
    res = {fine: _spinning_impact(target, integrator, fine) for fine in (32, 64)}
    who = "wall" if target == "wall" else "granule"
    closure = {}
    for fine, r in res.items():
        e = r.energy
        e0 = e["stored"][0]
        assert e[f"friction_{who}"][-1] > 0.03 * e0
        assert e[f"normal_{who}"][-1] > 0.05 * e0
        closure[fine] = np.abs(r.energy_residual()).max() / e0
    assert closure[64] < {"rk4": 5e-5, "verlet": 6e-4}[integrator]
    assert closure[32] > 3.5 * closure[64]
