"""Mindlin's tangential spring, ``friction_law = 'mindlin'`` (docs/model.md, Sect. 3),
against closed forms.

A contact of overlap delta has the radius a = sqrt(R* delta) and the tangential spring
k_t = 8 G* a, 1/G* = (2 - nu_1)/G_1 + (2 - nu_2)/G_2, G = E/(2 (1 + nu)) (for steel on steel
k_t is 4 G*/E* = 0.82 of the normal spring's tangent stiffness 2 E* a); the dashpot is
c_t = x_t c_n.  A granule resting on a floor under a normal load m g sits at the static
overlap delta_s = (m g/k)^(2/3).  Held there, a slip displacement xi of its contact point
pulls it back with F_t = -k_t xi, and the contact point oscillates (Mindlin-Cattaneo, no
slip below mu m g): m dv/dt = F_t, I dw/dt = a_l F_t (lever arm a_l = r - delta_s), so
xi'' = -k_t (1/m + a_l^2/I) xi - c_t (1/m + a_l^2/I) xi': omega^2 = k_t (1/m + a_l^2/I)
(7 k_t/(2 m) for a sphere, 3 k_t/m for a cylinder) and decay rate c_t (1/m + a_l^2/I)/2.
The tolerances would catch a factor of two in k_t, in G* or in the dashpot.
"""

import math
import subprocess

import numpy as np
import pytest

import granudamp as gd
from beds import every_mechanism_booked, shaken_lidded_bed
from conftest import single_granule_case, solver_path, state_of

R = 0.005


def shear_star(cfg):
    """G* of a granule-wall contact from the materials, 1/G* = sum (2 - nu)/G [Pa]."""
    g, c = cfg.granules, cfg.container
    return 1 / sum((2 - nu) * 2 * (1 + nu) / E for E, nu in
                   ((g.youngs_modulus, g.poisson_ratio), (c.youngs_modulus, c.poisson_ratio)))


def mass_and_inertia(cfg):
    info = cfg.validate()
    return info["particle_mass"], info["particle_inertia"]


def resting(shape, gravity, **changes):
    """A granule resting at its static overlap on the floor under `gravity` [m/s^2]."""
    cfg = single_granule_case(**{"granules.shape": shape, "contact.friction_law": "mindlin",
                                 "run.gravity": gravity, "run.output_every": 1, **changes})
    info = cfg.validate()
    m, k = info["particle_mass"], info["k_wall"]
    delta = (m * gravity / k) ** (2 / 3)
    start = {"z_v": [R - delta], "z_h": [0.05]}
    if shape == "sphere":
        start["z_d"] = [0.05]
    return cfg, delta, start


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
@pytest.mark.parametrize("gravity", [9.81, 981.0])
def test_the_spring_of_a_loaded_contact_is_eight_g_star_times_its_radius(shape, gravity):
    """A slip displacement of 1 nm of the contact held at its static overlap: the floor
    pushes back with k_t xi, k_t = 8 G* sqrt(R delta_s); a load 100 times larger makes
    the contact 21.5 times deeper and its spring 4.64 times stiffer (a constant spring
    would not change)."""
    cfg, delta, start = resting(shape, gravity)
    xi0 = 1e-9
    st = state_of(cfg, **start)
    xi = np.zeros_like(st.xi_wall)
    if shape == "sphere":
        xi[0, 0, 0] = xi0             # the floor's slot, along +x
    else:
        xi[0, 0] = xi0
    st.xi_wall = xi
    cfg.run.dt = 1e-8
    cfg.run.duration = 2e-8
    res = gd.simulate(cfg, st, progress=False)
    kt = res.series["F_gx"][0] / xi0          # the granule pushes the container by -F_t
    assert kt == pytest.approx(8 * shear_star(cfg) * math.sqrt(R * delta), rel=1e-6)
    # the spring holds k_t xi^2/2, the contact's energy with the normal spring's
    m = res.info["particle_mass"]
    normal = 0.4 * m * gravity * delta
    assert res.energy["contact"][0] == pytest.approx(normal + 0.5 * kt * xi0**2, rel=1e-9)


@pytest.mark.parametrize("shape, divisor", [("cylinder", 3.0), ("sphere", 3.5)])
@pytest.mark.parametrize("gravity", [9.81, 981.0])
def test_a_contact_held_by_its_load_rings_at_the_mindlin_frequency(shape, divisor, gravity):
    """Set sliding at 4e-5 m/s (a spring of 40 % of the cap at most), a granule on an
    undamped floor (e = 1: no dashpot) oscillates about the stuck contact at
    omega = sqrt(k_t (1/m + a_l^2/I)), with the force k_t v0/omega, and its spring
    stores at most m_t v0^2/2, m_t = m/(1 + m a_l^2/I) (2 m/7, m/3)."""
    cfg, delta, start = resting(shape, gravity, **{"contact.restitution_wall": 1.0})
    m, inertia = mass_and_inertia(cfg)
    kt = 8 * shear_star(cfg) * math.sqrt(R * delta)
    arm = R - delta
    omega = math.sqrt(kt * (1 / m + arm**2 / inertia))
    assert omega == pytest.approx(math.sqrt(divisor * kt / m), rel=1e-3)
    v0 = 4e-5
    assert kt * v0 / omega < 0.4 * cfg.contact.mu_wall * m * gravity
    period = 2 * math.pi / omega
    cfg.run.dt = period / 200
    cfg.run.duration = 6 * period
    res = gd.simulate(cfg, state_of(cfg, v_h=[v0], **start), progress=False)
    f = res.series["F_gx"]                     # = k_t xi = k_t (v0/omega) sin(omega t)
    t = res.t
    up = np.flatnonzero((f[:-1] < 0) & (f[1:] >= 0))
    crossings = t[up] - f[up] / (f[up + 1] - f[up]) * (t[up + 1] - t[up])
    measured = np.diff(crossings).mean()
    assert measured == pytest.approx(period, rel=1e-3)
    assert f.max() == pytest.approx(kt * v0 / omega, rel=2e-3)
    spring = res.energy["contact"] - res.energy["contact"].min()
    m_t = m / (1 + m * arm**2 / inertia)
    assert spring.max() == pytest.approx(0.5 * m_t * v0**2, rel=2e-3)
    assert np.abs(res.energy_residual()).max() < 1e-4 * 0.5 * m_t * v0**2


@pytest.mark.parametrize("factor", [1.0, 0.5])
def test_the_oscillation_decays_at_the_rate_of_x_t_times_the_normal_dashpot(factor):
    """The dashpot c_t = x_t c_n, c_n the normal law's c (the linear dashpot from e = 0.9):
    the ringing decays as exp(-gamma t), gamma = c_t (1/m + a_l^2/I)/2, halved with x_t,
    and its peaks come a damped period 2 pi/omega_d apart (gamma/omega_d = 0.15 and 0.075;
    with e = 0.6 the spring, soft at the static overlap, would be overdamped)."""
    cfg, delta, start = resting("sphere", 9.81, **{"contact.tangential_damping_factor": factor,
                                                   "contact.restitution_wall": 0.9})
    m, inertia = mass_and_inertia(cfg)
    info = cfg.validate()
    kt = 8 * shear_star(cfg) * math.sqrt(R * delta)
    arm = R - delta
    d = 1 / m + arm**2 / inertia
    gamma = factor * info["c_wall"] * d / 2
    omega_d = math.sqrt(kt * d - gamma**2)
    assert 0.02 < gamma / omega_d < 0.3      # a decay one can measure over a few periods
    period = 2 * math.pi / omega_d
    cfg.run.dt = period / 400
    cfg.run.duration = 4 * period
    res = gd.simulate(cfg, state_of(cfg, v_h=[1e-4], **start), progress=False)
    f, t = res.series["F_gx"], res.t
    peaks = np.flatnonzero((f[1:-1] > f[:-2]) & (f[1:-1] >= f[2:])) + 1
    rate = -np.polyfit(t[peaks], np.log(f[peaks]), 1)[0]
    assert rate == pytest.approx(gamma, rel=0.02)
    assert np.diff(t[peaks]).mean() == pytest.approx(period, rel=2e-3)


def loaded_spring(**changes):
    """A sphere resting on the floor under 100 g, its contact's spring pulled by 30 % of
    the cap at half the load; (case, start, m, I, k, k_t at rest, the spring's energy)."""
    g = 981.0
    cfg, delta, start = resting("sphere", g, **{"contact.restitution_wall": 1.0, **changes})
    m, inertia = mass_and_inertia(cfg)
    k = cfg.validate()["k_wall"]
    kt = 8 * shear_star(cfg) * math.sqrt(R * delta)
    xi0 = 0.3 * cfg.contact.mu_wall * 0.5 * m * g / kt      # within the smallest cap
    start["xi0"] = xi0
    omega_t = math.sqrt(kt * (1 / m + R**2 / inertia))
    cfg.run.dt = 2 * math.pi / omega_t / 100
    cfg.run.output_every = 7
    return cfg, start, m, k, 0.5 * kt * xi0**2


def run_loaded(cfg, start, **velocities):
    xi0 = start.pop("xi0")
    st = state_of(cfg, **velocities, **start)
    xi = np.zeros_like(st.xi_wall)
    xi[0, 0, 0] = xi0
    st.xi_wall = xi
    return gd.simulate(cfg, st, progress=False)


def tangential_energy(res, m, k):
    """E_t [J]: the tangential motion's kinetic energy (v_h, the spin) and the spring's
    (the contact's energy less the Hertz spring's), and the overlap [m]."""
    e, gr = res.energy, res.granules
    overlap = R - (gr["z_v"][:, 0] - res.series["x_m"])
    return (0.5 * m * gr["v_h"][:, 0]**2 + e["kinetic_rotation"] + e["contact"]
            - 0.4 * k * overlap**2.5), overlap


def test_a_spring_stiffened_and_softened_slowly_keeps_its_adiabatic_invariant():
    """The floor shaken vertically (0.5 g at 200 Hz, RK4): the load swings from 0.5 to
    1.5 m g, k_t = K sqrt(delta) by -21 % and +15 %, slowly beside the 14 kHz tangential
    ringing.  No dashpots (e = 1) and no slip: the ringing's energy E_t changes only
    through the stiffening, which no force does, so E_t/omega_t stays constant
    (the adiabatic invariant, omega_t ~ delta^(1/4)): E_t swings by 18 % and E_t
    delta^(-1/4) by less than 1 % (a spring of constant k_t would keep E_t; one stiffening
    as delta, not sqrt(delta), would swing 37 %).  The ledger books the stiffening as
    friction: its friction entry is -(E_t(t) - E_t(0))."""
    g = 981.0
    cfg, start, m, k, spring = loaded_spring(**{
        "excitation.drive": "container", "primary.direction": "vertical",
        "excitation.acceleration": 0.5 * g, "excitation.frequency": 200.0})
    cfg.run.duration = 0.01
    w = 2 * math.pi * cfg.excitation.frequency
    res = run_loaded(cfg, start, v_v=[-cfg.excitation.acceleration / w])   # with the floor
    e_t, overlap = tangential_energy(res, m, k)
    assert 0.15 < np.ptp(e_t) / spring < 0.22                # the stiffening works
    invariant = e_t / overlap**0.25
    assert np.ptp(invariant) / invariant.mean() < 0.01
    np.testing.assert_allclose(res.energy["friction_wall"], -(e_t - e_t[0]), atol=1e-3 * spring)
    assert np.abs(res.granules["v_d"]).max() == 0.0 and overlap.min() > 0   # on the floor


@pytest.mark.filterwarnings("ignore:warning. the energy ledger")   # it books next to nothing
@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
def test_a_spring_on_a_ringing_contact_keeps_the_ledger(integrator):
    """The floor still, the sphere set ringing normally (the overlap swinging by +-30 %,
    at 0.6 of the tangential frequency): the spring's energy changes with the overlap and
    the ledger books that change as friction, -(E_t(t) - E_t(0)), under RK4 (its rate) and
    velocity Verlet (its change over each step, from the overlap the step drifted from;
    the first evaluation of a run books half a step of it as a rate: first order in dt,
    3.8e-3 of the spring's energy at this step, 1.6e-3 at half of it)."""
    cfg, start, m, k, spring = loaded_spring(**{"run.integrator": integrator})
    delta = R - start["z_v"][0]
    cfg.run.duration = 0.002
    wn = math.sqrt(1.5 * k * math.sqrt(delta) / m)
    res = run_loaded(cfg, start, v_v=[0.3 * delta * wn])
    e_t, overlap = tangential_energy(res, m, k)
    assert overlap.min() < 0.75 * delta and overlap.max() > 1.25 * delta
    assert np.ptp(e_t) > 0.1 * spring
    tol = 1e-5 if integrator == "rk4" else 1e-2
    np.testing.assert_allclose(res.energy["friction_wall"], -(e_t - e_t[0]), atol=tol * spring)


def test_a_sphere_sliding_onto_a_floor_ends_rolling_at_five_sevenths():
    """The cap: a sphere set down sliding at v0 slides at mu F_n until its contact point
    stops, then rolls on at 5/7 v0 (angular momentum about the contact point)."""
    cfg, delta, start = resting("sphere", 9.81)
    v0 = 0.05
    cfg.run.duration = 0.03               # rolling after 2 v0/(7 mu g) = 5 ms
    res = gd.simulate(cfg, state_of(cfg, v_h=[v0], **start), progress=False)
    late = res.t > 0.02
    assert res.v_h[late, 0].mean() == pytest.approx(5 / 7 * v0, rel=2e-3)
    assert res.omega[late, 0].mean() * R == pytest.approx(-5 / 7 * v0, rel=2e-3)
    assert res.closure_ok


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
def test_an_oblique_impact_releases_its_spring_and_keeps_the_ledger(integrator):
    """A sphere thrown obliquely at a floor slides, sticks, and leaves: its spring, loaded
    while the contact shrinks to nothing (k_t to 0), holds no energy when it opens, and
    the ledger closes through the impact (the linear dashpot, x_t = 1)."""
    cfg = single_granule_case(**{"granules.shape": "sphere", "contact.friction_law": "mindlin",
                                 "run.gravity": 0.0, "run.output_every": 1,
                                 "run.integrator": integrator})
    t_c = cfg.validate()["contact_time"]
    cfg.run.dt = t_c / 200
    cfg.run.duration = 1e-6 / 0.3 + 1.5 * t_c
    res = gd.simulate(cfg, state_of(cfg, z_v=[R + 1e-6], z_h=[0.05], z_d=[0.05],
                                    v_h=[0.2], v_v=[-0.3]), progress=False)
    e = res.energy
    assert e["friction_wall"][-1] > 0.01 * e["dissipated"][-1]
    assert e["contact"][-1] == 0.0 and np.all(res.final_state.xi_wall == 0)
    assert np.abs(res.energy_residual()).max() < 1e-4 * e["dissipated"][-1]


@pytest.mark.parametrize("xt, damping", [(1.0, "linear"), (0.0, "hertz")])
def test_an_impact_sliding_throughout_takes_the_coulomb_impulse(xt, damping):
    """A sphere thrown at a floor at v_n = 0.1 m/s (e = 0.7) with v_t = 0.3 m/s slides
    through the whole impact (it would stick only after 7/2 mu (1 + e) v_n = 0.18 m/s of
    slip is taken): the floor's impulse is mu (1 + e) m v_n along the slip, so it leaves at
    v_t - mu (1 + e) v_n spinning at omega r = 5/2 mu (1 + e) v_n (the spring capped alone;
    LAMMPS's rule, spring plus dashpot at the cap, loads the spring by c_t s/k_t and takes
    40 % less spin at x_t = 1, docs/model.md, Sect. 3).  With the spring alone (x_t = 0)
    the force is at the cap from the touch on when the normal force starts from zero
    (Tsuji's dashpot); the linear dashpot's c v_n at the touch would leave the spring,
    which loads as delta^(1/2) s t, below the cap for a while (measured: 0.6 % less
    impulse)."""
    cfg = single_granule_case(**{"granules.shape": "sphere", "contact.friction_law": "mindlin",
                                 "contact.tangential_damping_factor": xt,
                                 "contact.damping_law": damping,
                                 "contact.restitution_wall": 0.7, "run.gravity": 0.0,
                                 "run.output_every": 1})
    vn, vt = 0.1, 0.3
    t_c = cfg.validate()["contact_time"]
    cfg.run.dt = t_c / 400
    cfg.run.duration = 1e-6 / vn + 2 * t_c
    res = gd.simulate(cfg, state_of(cfg, z_v=[R + 1e-6], z_h=[0.05], z_d=[0.05], v_h=[vt],
                                    v_v=[-vn]), progress=False)
    impulse = cfg.contact.mu_wall * (1 + 0.7) * vn
    assert res.v_v[-1, 0] == pytest.approx(0.7 * vn, rel=2e-3)
    assert res.v_h[-1, 0] == pytest.approx(vt - impulse, rel=2e-3)
    assert -res.omega[-1, 0] * R == pytest.approx(2.5 * impulse, rel=2e-3)


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
def test_the_ledger_closes_for_a_shaken_bed_on_mindlin_springs(shape):
    """A small bed under a lid, shaken hard, every mechanism on: the ledger closes, the
    spring energies booked at each contact's overlap (3e-4 at t_c/32)."""
    cfg = shaken_lidded_bed(shape, **{"contact.friction_law": "mindlin"})
    res = gd.simulate(cfg, progress=False)
    assert every_mechanism_booked(res)
    assert res.energy_closure < 3e-4


def test_the_default_case_on_mindlin_springs_closes_its_ledger_at_the_automatic_step():
    cfg = gd.default_config(total_mass=2.0)
    cfg.contact.friction_law = "mindlin"
    cfg.run.cycles = 4
    cfg.output.granule_every = 0
    res = gd.simulate(cfg, progress=False)
    assert res.closure_ok and res.energy_closure < 1e-3


def test_the_reference_spring_and_a_negative_damping_factor():
    """info's kt_wall is Mindlin's spring at the peak overlap of the reference impact,
    8 G* sqrt(r delta_peak); ct_wall 0 (the dashpot follows the normal one at each
    contact); a negative x_t is refused naming the field."""
    cfg = single_granule_case(**{"granules.shape": "sphere", "contact.friction_law": "mindlin"})
    info = cfg.validate()
    m, k, v = info["particle_mass"], info["k_wall"], cfg.contact.reference_velocity
    d_peak = (1.25 * m * v**2 / k) ** 0.4
    assert info["kt_wall"] == pytest.approx(8 * shear_star(cfg) * math.sqrt(R * d_peak),
                                            rel=1e-12)
    assert info["ct_wall"] == 0.0
    cfg.contact.tangential_damping_factor = -0.5
    with pytest.raises(gd.ConfigError, match=r"contact\.tangential_damping_factor = -0\.5"):
        cfg.validate()


def test_the_solver_refuses_a_negative_damping_factor_in_one_sentence(tmp_path):
    nml = tmp_path / "bad.nml"
    nml.write_text("&contact friction_law = 'mindlin', tangential_damping_factor = -1 /\n")
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "x.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    msg = proc.stderr.strip()
    assert msg.count("\n") == 0 and msg.startswith("granudamp-solve: error:")
    for w in ("contact.tangential_damping_factor", "-1", ">= 0"):
        assert w in msg, msg
