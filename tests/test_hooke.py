"""The linear normal spring, ``normal_law = 'hooke'`` (docs/model.md, Sect. 2), against the
closed forms of a linear spring-dashpot.

An impact on F = k delta + c d(delta)/dt of reduced mass m is a damped oscillator of
omega = sqrt(k/m), zeta = c/(2 sqrt(k m)), omega_d = omega sqrt(1 - zeta^2): it lasts
t_c = pi/omega_d and rebounds at e = exp(-pi zeta/sqrt(1 - zeta^2)) when the contact may
pull (no_tension = .false.: it ends when delta returns to 0), at every impact speed.  With
no tension (the default) it ends earlier, where the force k delta + c delta' reaches 0:
omega_d t* = pi - atan(2 zeta sqrt(1 - zeta^2)/(1 - 2 zeta^2)) (zeta < 1/sqrt 2), and
e = -delta'(t*)/v0 with delta'(t) = v0 exp(-zeta omega t)(cos omega_d t - zeta/sqrt(1 -
zeta^2) sin omega_d t).  The tolerances would catch a factor of two in k (t_c by sqrt 2),
in c or in the stored energy k delta^2/2.
"""

import math
import subprocess

import numpy as np
import pytest

import granudamp as gd
from beds import every_mechanism_booked, shaken_lidded_bed
from conftest import single_granule_case, solver_path, state_of

R = 0.005          # the default radius [m]
RHO = 7850.0       # the default density [kg/m^3]


def e_star(cfg):
    g, c = cfg.granules, cfg.container
    return 1 / ((1 - g.poisson_ratio**2) / g.youngs_modulus
                + (1 - c.poisson_ratio**2) / c.youngs_modulus)


def zeta_of(e):
    """Damping ratio of a linear spring-dashpot that rebounds at e (contact ending at delta = 0)."""
    return -math.log(e) / math.sqrt(math.pi**2 + math.log(e)**2)


def no_tension_end(zeta, omega):
    """Duration [s] and restitution of a linear spring-dashpot impact that ends where its
    force reaches zero."""
    s = math.sqrt(1 - zeta**2)
    wd = omega * s
    t = (math.pi - math.atan2(2 * zeta * s, 1 - 2 * zeta**2)) / wd
    e = -math.exp(-zeta * omega * t) * (math.cos(wd * t) - zeta / s * math.sin(wd * t))
    return t, e


def hooke_case(shape="cylinder", **changes):
    return single_granule_case(**{"granules.shape": shape, "contact.normal_law": "hooke",
                                  "run.gravity": 0.0, "run.output_every": 1, **changes})


def impact(cfg, v0, fine=200):
    """Throw the granule at the floor at v0 [m/s] (one sample a step of t_c/fine, the
    touch in the middle of the sixth step at every speed: the linear dashpot's jump there
    costs RK4 an error of first order in the step, the same at every speed):
    (restitution, contact time, result).  The contact begins where the gap closes; it
    ends where the gap opens again, or, with no tension, at the end of the last step in
    which the floor still pushed (the velocity is constant after it)."""
    r = cfg.granules.radius
    t_c = cfg.validate()["contact_time"]
    cfg.run.dt = t_c / fine
    middle = 0.5 * cfg.container.width
    start = {"z_h": [middle], "z_d": [middle]} if cfg.granules.shape == "sphere" else {"z_h": [middle]}
    gap0 = 5.5 * cfg.run.dt * v0           # the touch in the middle of a step, at any speed
    cfg.run.duration = gap0 / v0 + 1.5 * t_c
    st = state_of(cfg, z_v=[r + gap0], v_v=[-v0], **start)
    res = gd.simulate(cfg, st, progress=False)
    t, gap = res.t, res.z_v[:, 0] - r
    inside = np.flatnonzero(gap < 0)
    k0, k1 = inside[0], inside[-1]
    t_in = t[k0 - 1] + gap[k0 - 1] / (gap[k0 - 1] - gap[k0]) * (t[k0] - t[k0 - 1])
    if cfg.contact.no_tension:
        t_out = t[np.flatnonzero(np.diff(res.v_v[:, 0]) != 0)[-1] + 1]
    else:
        t_out = t[k1] + gap[k1] / (gap[k1] - gap[k1 + 1]) * (t[k1 + 1] - t[k1])
    return res.v_v[-1, 0] / v0, t_out - t_in, res


def test_the_default_spring_is_the_hertz_secant_at_the_reference_impact():
    """hooke_k_wall = 0: k = k_H sqrt(delta_peak), k_H = 4/3 E* sqrt(R), delta_peak =
    (5 m v_ref^2/(4 k_H))^(2/5): a spring whose reference impact is as stiff on average
    as the Hertz one; the pair's with R = r/2, m = m_p/2; a given spring is taken as it is."""
    for shape in ("cylinder", "sphere"):
        cfg = hooke_case(shape)
        info = cfg.validate()
        mass = RHO * (math.pi * R**2 * cfg.granules.length if shape == "cylinder"
                      else 4 / 3 * math.pi * R**3)
        assert info["particle_mass"] == pytest.approx(mass, rel=1e-12)
        E, v = e_star(cfg), cfg.contact.reference_velocity
        for key, r_eff, m_eff in (("k_wall", R, mass), ("k_granule", R / 2, mass / 2)):
            kh = 4 / 3 * E * math.sqrt(r_eff)
            d_peak = (1.25 * m_eff * v**2 / kh) ** 0.4
            assert info[key] == pytest.approx(kh * math.sqrt(d_peak), rel=1e-12), (shape, key)
        # the step's contact time is the linear spring's pi sqrt(m/k), the shorter of the two
        t_c = min(math.pi * math.sqrt(mass / info["k_wall"]),
                  math.pi * math.sqrt(mass / 2 / info["k_granule"]))
        assert info["contact_time"] == pytest.approx(t_c, rel=1e-5)
    cfg = hooke_case(**{"contact.hooke_k_wall": 2.5e6, "contact.hooke_k_granule": 4e6})
    info = cfg.validate()
    assert (info["k_wall"], info["k_granule"]) == (2.5e6, 4e6)


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
@pytest.mark.parametrize("e", [0.3, 0.8])
def test_with_tension_a_linear_impact_rebounds_at_e_after_pi_over_omega_d(shape, e):
    """no_tension = .false.: the bisection finds zeta of the closed form, c = 2 zeta
    sqrt(k m), and at impact speeds of the reference and 5x it the contact lasts
    pi/omega_d and rebounds at e (a linear dashpot on a linear spring: e and t_c are
    independent of the speed)."""
    cfg = hooke_case(shape, **{"contact.restitution_wall": e, "contact.no_tension": False})
    info = cfg.validate()
    m, k, c = info["particle_mass"], info["k_wall"], info["c_wall"]
    zeta = zeta_of(e)
    assert c == pytest.approx(2 * zeta * math.sqrt(k * m), rel=1e-4)
    omega = math.sqrt(k / m)
    for v0 in (0.1, 0.5):
        e_meas, t_c, _ = impact(cfg.copy(), v0, fine=1000)   # (t_c/200: e within 3e-3)
        assert t_c == pytest.approx(math.pi / (omega * math.sqrt(1 - zeta**2)), rel=2e-3), v0
        assert e_meas == pytest.approx(e, rel=2e-3), v0


@pytest.mark.parametrize("e", [0.3, 0.8])
def test_without_tension_the_impact_ends_where_the_force_vanishes(e):
    """no_tension = .true. (the default): the contact ends at omega_d t* = pi - atan(2 zeta
    sqrt(1 - zeta^2)/(1 - 2 zeta^2)), and the kernel's dashpot is the zeta whose force-free
    end rebounds at e; the same restitution at a slow and a fast impact."""
    cfg = hooke_case("sphere", **{"contact.restitution_wall": e})
    info = cfg.validate()
    m, k, c = info["particle_mass"], info["k_wall"], info["c_wall"]
    omega = math.sqrt(k / m)
    zeta = c / (2 * math.sqrt(k * m))
    t_end, e_closed = no_tension_end(zeta, omega)
    assert e_closed == pytest.approx(e, rel=1e-4)
    # more damping than with tension: the pull that no longer slows the rebound
    assert zeta > zeta_of(e)
    for v0 in (0.02, 0.6):
        e_meas, t_c, _ = impact(cfg.copy(), v0, fine=1000)
        assert e_meas == pytest.approx(e, rel=3e-3), v0
        assert t_c == pytest.approx(t_end, rel=5e-3), v0


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
@pytest.mark.parametrize("v0", [0.02, 0.6])
def test_an_undamped_linear_spring_stores_the_impact_and_gives_it_back(shape, v0):
    """e = 1: the largest overlap is v0 sqrt(m/k) and there the contact holds k delta^2/2
    = m v0^2/2, all the kinetic energy; it rebounds at v0 after pi sqrt(m/k), the same at
    0.02 and 0.6 m/s (a Hertz spring's would differ by 30^(1/5) = 1.97)."""
    cfg = hooke_case(shape, **{"contact.restitution_wall": 1.0, "contact.no_tension": False})
    e, t_c, res = impact(cfg, v0, fine=400)
    m, k = res.info["particle_mass"], res.info["k_wall"]
    r = cfg.granules.radius
    assert e == pytest.approx(1.0, abs=1e-5)     # RK4 at the touch's kink: 1.5e-6
    assert t_c == pytest.approx(math.pi * math.sqrt(m / k), rel=2e-3)
    d_max = r - res.z_v[:, 0].min()
    assert d_max == pytest.approx(v0 * math.sqrt(m / k), rel=1e-4)
    assert res.energy["contact"].max() == pytest.approx(0.5 * m * v0**2, rel=1e-4)
    assert np.abs(res.energy_residual()).max() < 1e-5 * 0.5 * m * v0**2


@pytest.mark.parametrize("e", [1.0, 0.7])
def test_a_dropped_sphere_rebounds_to_e_squared_of_its_height(e):
    """Dropped from h under gravity onto a Hooke floor it rises to e^2 h, to 5e-3: the
    weight during the 46 us contact shifts the spring's rest by m g/k, 1.2e-3 of the
    overlap at 1 mm, and the rebound by about as much (measured: 1 + 1.4e-6 for e = 1,
    0.998 of e^2 h for e = 0.7).  The step t_c/100 resolves the linear dashpot's jump at
    the touch (at t_c/64 RK4 through that step misses e by 0.2 %)."""
    h = 1e-3
    cfg = single_granule_case(**{"granules.shape": "sphere", "contact.normal_law": "hooke",
                                 "contact.restitution_wall": e})
    t_fall = math.sqrt(2 * h / cfg.run.gravity)
    cfg.run.duration = (1 + e + 0.2) * t_fall
    cfg.run.dt = cfg.validate()["contact_time"] / 100
    cfg.run.output_every = 40                    # a sample every 18 us: the apex to 1e-6
    st = state_of(cfg, z_v=[R + h], z_h=[0.05], z_d=[0.05])
    res = gd.simulate(cfg, st, progress=False)
    apex = res.z_v[res.t > 1.2 * t_fall, 0].max() - R
    assert apex == pytest.approx(e**2 * h, rel=5e-3)


def test_a_sphere_pair_on_a_linear_spring_has_its_reduced_mass():
    """Two equal spheres meeting head on at relative speed v: the pair's spring k_granule
    and m_eff = m/2 give t_c = pi sqrt(m/(2 k)) and, undamped, they part at the same speed."""
    cfg = single_granule_case(**{"granules.shape": "sphere", "granules.number": 2,
                                 "granules.columns": 2, "contact.normal_law": "hooke",
                                 "contact.restitution_granule": 1.0, "run.gravity": 0.0,
                                 "run.output_every": 1, "container.width": 0.1})
    info = cfg.validate()
    m, k = info["particle_mass"], info["k_granule"]
    v = 0.2
    gap = 1e-6
    st = state_of(cfg, z_h=[0.05 - R - gap / 2, 0.05 + R + gap / 2], z_v=[0.05, 0.05],
                  z_d=[0.05, 0.05], v_h=[v / 2, -v / 2])
    t_c = math.pi * math.sqrt(m / (2 * k))
    cfg.run.dt = t_c / 400
    cfg.run.duration = gap / v + 1.5 * t_c
    res = gd.simulate(cfg, st, progress=False)
    d = res.z_h[:, 1] - res.z_h[:, 0] - 2 * R
    inside = np.flatnonzero(d < 0)
    k0, k1 = inside[0], inside[-1]
    t_in = res.t[k0 - 1] + d[k0 - 1] / (d[k0 - 1] - d[k0]) * (res.t[k0] - res.t[k0 - 1])
    t_out = res.t[k1] + d[k1] / (d[k1] - d[k1 + 1]) * (res.t[k1 + 1] - res.t[k1])
    assert t_out - t_in == pytest.approx(t_c, rel=2e-3)
    assert res.v_h[-1, 1] - res.v_h[-1, 0] == pytest.approx(v, rel=1e-6)


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
def test_the_ledger_closes_for_a_shaken_bed_on_linear_springs(shape):
    """A small bed under a lid, shaken hard (30 m/s^2, 25 Hz), every mechanism on:
    E(t) - E(0) = W_in - D with the stored energy k delta^2/2, to 3e-4 of the energy
    booked at t_c/32 (cylinders, spheres measured 5.5e-4, 4.1e-4 at t_c/11; 8.4e-5,
    8.5e-5 at t_c/22; 2e-5, 1.1e-4 at t_c/32: the truncation at the spring's kink at the
    touch, falling with the step)."""
    cfg = shaken_lidded_bed(shape, **{"contact.normal_law": "hooke"})
    res = gd.simulate(cfg, progress=False)
    assert every_mechanism_booked(res)
    assert res.energy_closure < 3e-4


def test_the_default_case_on_linear_springs_closes_its_ledger_at_the_automatic_step():
    """The paper's 2 kg case with normal_law = 'hooke': the automatic step (t_c/11 of the
    linear spring's pi sqrt(m/k)) keeps the ledger within its limit, 1e-3 (measured 9e-5;
    the 6 kg case 9e-4)."""
    cfg = gd.default_config(total_mass=2.0)
    cfg.contact.normal_law = "hooke"
    cfg.run.cycles = 4
    cfg.output.granule_every = 0
    res = gd.simulate(cfg, progress=False)
    assert res.info["dt"] == pytest.approx(res.info["contact_time"] / 11, rel=0.05)
    assert res.closure_ok and res.energy_closure < 1e-3


def test_tsuji_damping_and_a_negative_spring_are_refused_naming_the_field():
    cfg = hooke_case(**{"contact.damping_law": "hertz"})
    with pytest.raises(gd.ConfigError, match=r"contact\.damping_law = 'hertz' is not allowed "
                                             r"with normal_law = 'hooke'"):
        cfg.validate()
    cfg = hooke_case(**{"contact.hooke_k_wall": -1.0})
    with pytest.raises(gd.ConfigError, match=r"contact\.hooke_k_wall = -1.* >= 0 \[N/m"):
        cfg.validate()
    cfg = hooke_case(**{"contact.normal_law": "hook"})
    with pytest.raises(gd.ConfigError, match=r"contact\.normal_law = 'hook'.*'hertz'.*'hooke'"):
        cfg.validate()


@pytest.mark.parametrize("text, words", [
    ("&contact normal_law = 'hooke', hooke_k_wall = -2e6 /",
     ["contact.hooke_k_wall", "-2", ">= 0", "N/m"]),
    ("&contact normal_law = 'hooke', hooke_k_granule = -1 /",
     ["contact.hooke_k_granule", "-1", ">= 0", "N/m"]),
    ("&contact normal_law = 'hooke', damping_law = 'hertz' /",
     ["contact.damping_law", "'hertz'", "normal_law = 'hooke'"]),
])
def test_the_solver_refuses_a_bad_linear_spring_in_one_sentence(tmp_path, text, words):
    """granudamp-solve reads the same fields and refuses the same values, naming them."""
    nml = tmp_path / "bad.nml"
    nml.write_text(text + "\n")
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "x.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    msg = proc.stderr.strip()
    assert msg.count("\n") == 0 and msg.startswith("granudamp-solve: error:")
    for w in words:
        assert w in msg, msg
