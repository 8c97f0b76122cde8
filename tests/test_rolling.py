"""Rolling resistance (``contact.rolling_law = 'sds'``, LAMMPS's ``rolling sds``) against
closed forms (docs/model.md, Sect. 3, "Rolling and twisting resistance").

A body rolling without slip on a floor under a rolling torque of constant magnitude
M_r = mu_roll F_n R_eff (the slider; a wall's R_eff is the granule's radius r, F_n = m g)
decelerates uniformly.  With the friction force F at the contact point (-r y):
m dv/dt = F and I dw/dt = r F + M_r, rolling v = -r w, so
dv/dt (m + I/r^2) = -M_r/r and

    dv/dt = -mu_roll g / (1 + I/(m r^2)):  5/7 mu_roll g for a sphere (I = 2/5 m r^2),
                                            2/3 mu_roll g for a cylinder (I = 1/2 m r^2),

so it stops after t = v0/a at the distance v0^2/(2 a).  A torque taken as twice or half
of it, an arm other than r, or the inertia of the other shape each miss by 7 % or more.
"""

import numpy as np
import pytest

import granudamp as gd
from granudamp import kernel
from conftest import single_granule_case

R = 0.005                   # the default radius [m]
G = 9.81                    # the default gravity [m/s^2]
MU_ROLL = 0.05


def rolling_case(shape="sphere", **changes) -> gd.Config:
    """One steel granule (r = 5 mm) in a box 0.1 m wide on an immovable primary, with
    rolling resistance stiff enough that its spring's stretch mu_roll F_n/k_roll (0.2 um)
    is nothing beside the roll, damped near critically once the granule stops."""
    return single_granule_case(**{"granules.shape": shape, "run.settle_time": 0.05,
                                  "contact.restitution_wall": 0.5,
                                  "contact.rolling_law": "sds", "contact.k_roll": 1e4,
                                  "contact.gamma_roll": 5.0, "contact.mu_roll": MU_ROLL,
                                  **changes})


def roll(cfg, v0, axis="h", duration=0.33):
    """The granule settled, then set rolling without slip at v0 [m/s] along x (h) or z (d)."""
    st = gd.initial_state(cfg, settle=True)
    st.z_h = np.array([0.03])
    if cfg.granules.shape == "sphere":
        st.z_d = np.array([0.03])
    setattr(st, f"v_{axis}", np.array([v0]))
    if axis == "h":
        st.omega = np.array([-v0 / R])          # v + w x (-r y) = 0: spin about -z
    else:
        st.omega_h = np.array([v0 / R])         # a roll along +z spins about +x
    cfg.run.duration = duration
    res = gd.simulate(cfg, st, progress=False)
    res.start = st
    return res


@pytest.mark.filterwarnings("ignore:warning. the energy ledger closes only:RuntimeWarning")
@pytest.mark.parametrize("axis, integrator", [("h", "rk4"), ("d", "rk4"), ("h", "verlet")])
def test_a_sphere_set_rolling_stops_at_the_closed_form_distance_and_time(axis, integrator):
    """a = 5/7 mu_roll g = 0.350 m/s^2 from v0 = 0.1 m/s: stops after 0.2854 s, 14.27 mm
    on (measured: 5e-4 and 2e-5 of them); the deceleration in the slider regime is
    uniform at that rate (2e-6).  The roll's kinetic energy, 7/10 m v0^2, ends in the
    ledger's wall friction, where rolling resistance books its dashpot and slider (from
    the state set rolling: the first step's cap loads the spring with the dashpot's
    gamma_roll v0/k_roll, as LAMMPS's rescaling does, and that energy is booked against
    the friction until the spring gives it back)."""
    v0 = 0.1
    res = roll(rolling_case(**{"run.integrator": integrator}), v0, axis)
    a = 5 / 7 * MU_ROLL * G
    t = res.t - res.t[0]
    v = res.granules[f"v_{axis}"][:, 0]
    x = res.granules[f"z_{axis}"][:, 0]
    sliding = (t > 0.05) & (t < 0.2)
    assert np.polyfit(t[sliding], v[sliding], 1)[0] == pytest.approx(-a, rel=1e-3)
    t_stop = t[np.argmax(v <= 0.0)]
    assert t_stop == pytest.approx(v0 / a, rel=5e-3)
    assert x[-1] - x[0] == pytest.approx(v0**2 / (2 * a), rel=2e-3)
    # it rolled all the way (the contact point at rest), and it is at rest at the end
    spin = res.granules["omega"][:, 0] if axis == "h" else -res.granules["omega_h"][:, 0]
    assert np.abs(v[sliding] + R * spin[sliding]).max() < 1e-3 * v0
    assert abs(v[-1]) < 1e-3 * v0
    m = res.info["particle_mass"]
    e = res.energy
    lost = e["friction_wall"][-1] - res.start.ledger[4]        # the ledger's friction_wall
    if integrator == "rk4":
        assert lost == pytest.approx(0.7 * m * v0**2, rel=1e-3)
        assert res.energy_closure < 1e-6
    else:
        # velocity Verlet's first evaluation books the power of a spring it does not
        # integrate, -k_roll xi_r . v_r, once, with the spring just loaded by the dashpot
        # (gamma_roll v0/k_roll): 1.9e-3 of the roll's energy at this step, halving with
        # it (the same first-step term as 'linear_history' friction's under Verlet)
        assert lost == pytest.approx(0.7 * m * v0**2, rel=3e-3)
        assert res.energy_closure < 3e-3


def test_a_cylinder_set_rolling_stops_at_its_own_closed_form():
    """Discs (2-D) roll about z: their rolling spring is a scalar along the tangent, the
    torque R_eff F_r; a = 2/3 mu_roll g (I = m r^2/2), 7 % above a sphere's."""
    v0 = 0.1
    res = roll(rolling_case("cylinder"), v0, duration=0.32)
    assert res.info["rolling_history"] == 1 and res.info["twisting_history"] == 0
    a = 2 / 3 * MU_ROLL * G
    t = res.t - res.t[0]
    v = res.v_h[:, 0]
    assert t[np.argmax(v <= 0.0)] == pytest.approx(v0 / a, rel=5e-3)
    assert res.z_h[-1, 0] - res.z_h[0, 0] == pytest.approx(v0**2 / (2 * a), rel=2e-3)


def test_below_the_cap_the_rolling_spring_holds_the_sphere_like_a_pendulum():
    """Spring regime: a sphere nudged so gently that k_roll xi_r stays below mu_roll F_n
    rocks on the spring.  The rolling spring-mass (translation and rotation about the
    contact point, m + I/r^2 = 7/5 m, on the stiffness k_roll: the contact point does
    not slip, the roll is xi_r = x) oscillates at w_n = sqrt(5 k_roll / (7 m))."""
    k = 20.0
    cfg = rolling_case(**{"contact.k_roll": k, "contact.gamma_roll": 0.0,
                          "contact.mu_roll": 10.0})
    v0 = 1e-3
    res = roll(cfg, v0, duration=0.2)
    m = res.info["particle_mass"]
    w_n = np.sqrt(5 * k / (7 * m))
    t = res.t - res.t[0]
    x = res.granules["z_h"][:, 0] - res.granules["z_h"][0, 0]
    np.testing.assert_allclose(x, v0 / w_n * np.sin(w_n * t), rtol=0, atol=2e-3 * v0 / w_n)


def test_rolling_resistance_is_off_by_default_and_adds_no_state():
    """The default case has no rolling or twisting law: no torque records, the layout
    of a case without them."""
    cfg = gd.default_config()
    assert cfg.contact.rolling_law == "none" and cfg.contact.twisting_law == "none"
    info = cfg.validate()
    assert info["rolling_history"] == 0 and info["twisting_history"] == 0
    layout = kernel.state_layout(info)
    assert "torque_wall" not in layout.blocks and layout.n_torque == 0
    on = cfg.copy() if hasattr(cfg, "copy") else gd.Config.from_namelist_text(cfg.to_namelist_text())
    on.contact.rolling_law = "sds"
    info_on = on.validate()
    assert info_on["rolling_history"] == 1
    assert info_on["state_size"] - info["state_size"] == (
        info["wall_slots"] * info["number"] + info["pair_capacity"])


@pytest.mark.parametrize("field, value, allowed", [
    ("rolling_law", "rolls", "'none' or 'sds'"), ("k_roll", 0.0, "> 0"),
    ("gamma_roll", -1.0, ">= 0"), ("mu_roll", float("nan"), ">= 0")])
def test_a_bad_rolling_field_is_refused_naming_it(field, value, allowed):
    cfg = rolling_case()
    cfg.contact.__setattr__(field, value)
    with pytest.raises(gd.ConfigError, match=f"contact.{field}") as exc:
        cfg.validate()
    assert allowed in str(exc.value)


def _turning_bed(**changes):
    """A bed of 12 spheres laid at random (so that they turn about every axis) under a lid,
    shaken hard (30 m/s^2, 25 Hz), with rolling and twisting resistance at every
    contact, pair and wall, at the step of contact_time/32."""
    cfg = gd.default_config(total_mass=0.05)
    for k, v in {"granules.shape": "sphere", "granules.layout": "random",
                 "granules.columns": 4, "container.width": 0.042,
                 "container.lid_height": 0.065, "excitation.drive": "container",
                 "excitation.acceleration": 30.0, "excitation.frequency": 25.0,
                 "excitation.ramp_cycles": 1, "run.cycles": 3, "run.settle_time": 0.15,
                 "output.granule_every": 0, "contact.rolling_law": "sds",
                 "contact.k_roll": 1e3, "contact.gamma_roll": 0.05, "contact.mu_roll": 0.1,
                 "contact.twisting_law": "sds", "contact.k_twist": 1e-4,
                 "contact.gamma_twist": 1e-8, "contact.mu_twist": 5e-4, **changes}.items():
        cfg.set(k, v)
    cfg.run.dt = cfg.validate()["contact_time"] / 32
    return cfg


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_shaken_bed_with_rolling_and_twisting_resistance_closes_its_ledger(seed):
    """Every pair and wall contact rolls and twists: E(t) - E(0) = W_in - D to 2e-5 of
    the input at contact_time/64 (measured: 1.1e-6 to 2.8e-6 on these three beds), with
    the springs of the torque laws in the stored energy and their dissipation in the
    friction's, on three beds laid from different seeds (each a chaotic trajectory).

    How the laws shift the dissipation between walls and pairs is a property of the
    trajectory, not of the laws: the walls' share of the input with the laws against
    without was 0.49 / 0.40, 0.87 / 0.72 and 0.78 / 0.86 on these beds, so no such
    share is asserted here."""
    cfg = _turning_bed(**{"granules.seed": seed})
    cfg.run.dt = cfg.validate()["contact_time"] / 64
    res = gd.simulate(cfg, progress=False)
    e = res.energy
    w_in = e["input"][-1]
    assert w_in > 0
    assert e["friction_wall"][-1] > 0 and e["friction_granule"][-1] > 0
    assert np.abs(res.energy_residual()).max() < 2e-5 * w_in


def test_a_run_continued_from_its_state_is_the_run_in_one_go(tmp_path):
    """The torque springs are part of the state: a run stopped half way, saved to a file
    and resumed gives the numbers of the run in one go, bit for bit."""
    from test_errors import interrupted_run
    cfg = _turning_bed()
    full = gd.simulate(cfg, progress=False)
    part = interrupted_run(cfg, 2)
    held = part.final_state          # every kind of torque spring is loaded where it stopped
    for k in ("xi_roll_pair", "xi_twist_pair", "xi_roll_wall", "xi_twist_wall"):
        assert np.abs(getattr(held, k)).max() > 0, k
    rest = gd.simulate(cfg, part.final_state, progress=False)
    np.testing.assert_array_equal(np.concatenate([part.x_m, rest.x_m[1:]]), full.x_m)
    path = part.to_hdf5(tmp_path / "part.h5")
    done = gd.resume(path, progress=False)
    np.testing.assert_array_equal(done.x_m, full.x_m)
    np.testing.assert_array_equal(done.energy["dissipated"], full.energy["dissipated"])
    for k in ("xi_roll_pair", "xi_twist_pair", "xi_roll_wall", "xi_twist_wall"):
        np.testing.assert_array_equal(getattr(done.final_state, k), getattr(full.final_state, k))


def counter_spun_pair(axis_of, w, fine=64, **changes):
    """Two steel spheres in free space meeting head-on at 0.2 m/s along an oblique line of
    centres n, spinning at +w and -w [rad/s] about the axis axis_of(n): their contact
    points move together (r w_1 + r w_2 = 0), so friction does nothing.  Returns
    (n, the spin axis, the normal impulse J = m |dv_1| [N s], the spins' changes (2, 3),
    I, result) of a run at the step contact_time/fine."""
    cfg = single_granule_case(**{"granules.shape": "sphere", "granules.number": 2,
                                 "granules.columns": 2, "run.gravity": 0.0,
                                 "container.width": 0.2, "contact.damping_law": "hertz",
                                 "contact.restitution_granule": 0.7, **changes})
    cfg.run.dt = cfg.validate()["contact_time"] / fine
    cfg.run.duration = 6e-4
    n = np.array([0.6, 0.48, 0.64])
    n /= np.linalg.norm(n)
    a = axis_of(n)
    c = np.array([0.1, 0.1, 0.1])
    p1, p2 = c - 0.5 * (2 * R + 1e-5) * n, c + 0.5 * (2 * R + 1e-5) * n
    v1, v2 = 0.1 * n, -0.1 * n
    w1, w2 = w * a, -w * a
    st = gd.initial_state(cfg)
    for k, name in enumerate(("h", "v", "d")):
        setattr(st, f"z_{name}", np.array([p1[k], p2[k]]))
        setattr(st, f"v_{name}", np.array([v1[k], v2[k]]))
    st.omega_h, st.omega_v, st.omega = (np.array([w1[k], w2[k]]) for k in range(3))
    res = gd.simulate(cfg, st, progress=False)
    g = res.granules
    vel = np.stack([g["v_h"], g["v_v"], g["v_d"]], axis=-1)
    om = np.stack([g["omega_h"], g["omega_v"], g["omega"]], axis=-1)
    m, inertia = res.info["particle_mass"], res.info["particle_inertia"]
    J = m * abs((vel[-1, 0] - vel[0, 0]) @ n)
    return n, a, J, om[-1] - om[0], inertia, res


def test_counter_spun_spheres_meeting_head_on_lose_spin_by_the_rolling_impulse():
    """Pair contacts: the rolling velocity R_eff (w_1 - w_2) x n = 2 R_eff w a x n, and in
    the slider regime |F_r| = mu_roll F_n, so each sphere's spin changes by the torque
    impulse R_eff mu_roll J / I along -a (sphere 1) and +a (sphere 2), R_eff = r/2: a
    couple, which friction (no slip) and the normal force (no arm) leave alone.  The
    spring is stiff enough (k_roll v_r = 10 N a microsecond, the cap grows by at most
    0.5 N in one) to keep the contact at the cap from its first instant to its last.
    (A dashpot-dominated law would not: once at the cap, a large gamma_roll makes the
    force follow the small changes of v_r and fall below the cap as the cap grows.)"""
    perpendicular = lambda n: np.cross(n, [0.0, 0.0, 1.0]) / np.linalg.norm(np.cross(n, [0, 0, 1.0]))
    n, a, J, dw, inertia, res = counter_spun_pair(
        perpendicular, 20.0, **{"contact.rolling_law": "sds", "contact.k_roll": 1e8,
                                "contact.gamma_roll": 0.0, "contact.mu_roll": 0.1})
    expected = R / 2 * 0.1 * J / inertia
    assert expected > 0.5                           # a change the test can see
    np.testing.assert_allclose(dw[0], -expected * a, rtol=0, atol=1e-2 * expected)
    np.testing.assert_allclose(dw[1], +expected * a, rtol=0, atol=1e-2 * expected)
    # the ledger closes to the caps' O(dt^2): 2.0e-3 at contact_time/32, 4.6e-4 at /64
    assert res.energy["friction_granule"][-1] > 0 and res.energy_closure < 1e-3


def test_a_rolling_spring_given_to_a_case_without_rolling_resistance_is_refused():
    cfg = rolling_case(**{"contact.rolling_law": "none"})
    st = gd.initial_state(cfg)
    st.xi_roll_wall = np.full((1, 6, 3), 1e-6)
    with pytest.raises(ValueError, match="xi_roll_wall is set but the case has no contact.rolling_law"):
        gd.simulate(cfg, st, progress=False)


def test_the_solver_and_the_python_api_give_the_same_numbers_with_rolling_and_twisting(tmp_path):
    """granudamp-solve reads the laws' fields from the namelist and writes the torque
    springs in its state: its run is the Python API's, to rounding."""
    import subprocess
    from conftest import solver_path
    cfg = _turning_bed(**{"run.cycles": 1})
    nml = cfg.to_namelist(tmp_path / "case.nml")
    out = tmp_path / "solve.h5"
    proc = subprocess.run([solver_path(), str(nml), str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    a, b = gd.load(out), gd.simulate(cfg, progress=False)
    assert a.info["rolling_history"] == b.info["rolling_history"] == 3
    assert a.info["twisting_history"] == 1
    for k in b.energy:
        np.testing.assert_allclose(a.energy[k], b.energy[k], rtol=1e-13, atol=1e-300, err_msg=k)
    for k in ("xi_roll_wall", "xi_twist_wall", "xi_roll_pair", "xi_twist_pair"):
        np.testing.assert_allclose(getattr(a.final_state, k), getattr(b.final_state, k),
                                   rtol=1e-12, atol=1e-300, err_msg=k)
    assert np.abs(a.final_state.xi_roll_wall).max() > 0


def test_counter_spun_cylinders_meeting_head_on_lose_spin_by_the_rolling_impulse():
    """The discs' pair contacts (2-D, rolling about z): as the spheres', each spin changes
    by R_eff mu_roll J / I, R_eff = r/2, I = m r^2/2, opposite on the two."""
    cfg = single_granule_case(**{"granules.number": 2, "granules.columns": 2,
                                 "run.gravity": 0.0, "container.width": 0.2,
                                 "contact.damping_law": "hertz",
                                 "contact.restitution_granule": 0.7,
                                 "contact.rolling_law": "sds", "contact.k_roll": 1e8,
                                 "contact.gamma_roll": 0.0, "contact.mu_roll": 0.1})
    cfg.run.dt = cfg.validate()["contact_time"] / 64
    cfg.run.duration = 6e-4
    n = np.array([0.6, 0.8])
    c = np.array([0.1, 0.1])
    p1, p2 = c - 0.5 * (2 * R + 1e-5) * n, c + 0.5 * (2 * R + 1e-5) * n
    w = 20.0
    st = gd.initial_state(cfg)
    st.z_h, st.z_v = np.array([p1[0], p2[0]]), np.array([p1[1], p2[1]])
    st.v_h, st.v_v = np.array([0.1 * n[0], -0.1 * n[0]]), np.array([0.1 * n[1], -0.1 * n[1]])
    st.omega = np.array([w, -w])
    res = gd.simulate(cfg, st, progress=False)
    m, inertia = res.info["particle_mass"], res.info["particle_inertia"]
    J = m * abs((res.v_h[-1, 0] - res.v_h[0, 0]) * n[0] + (res.v_v[-1, 0] - res.v_v[0, 0]) * n[1])
    expected = R / 2 * 0.1 * J / inertia
    assert expected > 0.5
    dw = res.omega[-1] - res.omega[0]
    np.testing.assert_allclose(dw, [-expected, +expected], rtol=0, atol=1e-2 * expected)
    assert res.energy_closure < 1e-3


@pytest.mark.parametrize("shape, law, field, k", [
    ("sphere", "rolling", "k_roll", 1e9), ("cylinder", "rolling", "k_roll", 1e9),
    ("sphere", "twisting", "k_twist", 1e5)])
def test_a_stiff_torque_spring_sets_the_automatic_step_to_half_its_period_over_pi(
        shape, law, field, k):
    """A body turns on the spring at w^2 = k_roll R_eff^2 sum(1/I) (rolling) or
    k_twist sum(1/I) (twisting), I = m r^2/(d - 1): 2/5 m r^2 for a sphere (d = 7/2),
    1/2 m r^2 for a cylinder (d = 3).  Against a wall (which does not turn) sum(1/I) = 1/I
    at R_eff = r; between two equal granules 2/I at R_eff = r/2.  So the wall's rolling is
    the faster (k r^2/I against k r^2/(2 I)) and the pair's twisting (2 k/I against k/I).
    The automatic step is 0.5/w of the faster, and the stable step stays the contacts'
    and the slip springs'."""
    base = gd.default_config(0.08)
    base.granules.shape = shape
    cfg = base.copy()
    setattr(cfg.contact, f"{law}_law", "sds")
    setattr(cfg.contact, field, k)
    info, plain = cfg.validate(), base.validate()
    m, r = info["particle_mass"], cfg.granules.radius
    inertia = m * r**2 * (0.4 if shape == "sphere" else 0.5)
    w = np.sqrt(k * r**2 / inertia) if law == "rolling" else np.sqrt(2 * k / inertia)
    assert 0.5 / w < 0.5 * plain["dt"]                    # the spring binds, by far
    assert info["dt"] == pytest.approx(0.5 / w, rel=1e-12)
    assert info["dt_stable"] == plain["dt_stable"]
    soft = cfg.copy()
    setattr(soft.contact, field, k * 1e-6)                # soft: the contacts' step
    assert soft.validate()["dt"] == plain["dt"]
