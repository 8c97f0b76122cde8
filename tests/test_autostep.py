"""The automatic step chosen from the case (docs/model.md, Sect. 5): the kernel's step
against its Python reference (benchmarks/autostep.py) on every kind of case, its time
scales against closed forms, its impact-speed bounds, that it keeps the paper's cases at
the step they have, and that it closes the ledgers of the cases a coarser step left open.
"""

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import granudamp as gd

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import autostep  # noqa: E402


def test_the_contact_time_is_the_kernels_hertz_impact():
    """s_c = 2 (5/4)^(2/5) (2/5) B(2/5, 1/2) = 3.2181: t_c at the kernel's impact speed is
    the kernel's t_c, for discs and spheres (the shorter of the wall's and the pair's)."""
    assert autostep.S_C == pytest.approx(3.2181, abs=1e-4)
    for shape in ("cylinder", "sphere"):
        cfg = gd.default_config(total_mass=2.0)
        cfg.granules.shape = shape
        info = cfg.validate()
        m, v = info["particle_mass"], info["impact_velocity"]
        t_c = min(autostep.contact_time(info["k_wall"], m, v),
                  autostep.contact_time(info["k_granule"], m / 2, v))
        assert t_c == pytest.approx(info["contact_time"], rel=1e-9)


def test_an_undamped_hertz_impact_lasts_the_contact_time():
    """Integrate m x'' = -k x^1.5 from x = 0 at speed v: the contact ends after t_c."""
    from scipy.integrate import solve_ivp

    k, m, v = 1.0e10, 0.03, 0.2
    out = solve_ivp(lambda t, y: [y[1], -k / m * max(y[0], 0.0) ** 1.5], (0, 1e-3), [0.0, v],
                    events=lambda t, y: y[0] if t > 0 else 1.0, rtol=1e-10, atol=1e-16,
                    max_step=1e-7)
    assert out.t_events[0][0] == pytest.approx(autostep.contact_time(k, m, v), rel=1e-4)
    assert out.y_events[0][0][1] == pytest.approx(-v, rel=1e-6)      # elastic: rebound at v
    d = autostep.peak_overlap(k, m, v)
    assert 0.5 * m * v * v == pytest.approx(0.4 * k * d ** 2.5, rel=1e-12)   # all stored


@pytest.mark.parametrize("integrator, divisor", [("rk4", 11.0), ("verlet", 24.0)])
def test_the_paper_cases_keep_their_step(integrator, divisor):
    """The 1-7 kg default cases (the main job) are stepped at t_c/11 under RK4, the step
    they always had, and at t_c/24 under Verlet (t_c/22 left the 2 kg case's ledger at
    1.0e-3 - 1.1e-3), t_c at the container's speed at the bare primary's resonance,
    v* = (a/w) min(1/(2 xi_0), 100), xi_0 = C/(2 sqrt(K (M + m))) (the paper's bare
    primary, xi_0 = 0.0049, is capped at 100): the contact limit binds."""
    for mass in range(1, 8):
        cfg = gd.default_config(total_mass=float(mass))
        cfg.run.integrator = integrator
        info = cfg.validate()
        p = cfg.primary
        xi0 = p.damping / (2 * math.sqrt(p.stiffness * (p.mass + info["total_mass"])))
        v = cfg.excitation.acceleration / info["omega"] * min(1 / (2 * xi0), 100.0)
        assert info["impact_velocity"] == pytest.approx(v, rel=1e-12)
        assert info["dt"] == pytest.approx(info["contact_time"] / divisor, rel=1e-12)
        step = autostep.auto_step(cfg, info)
        assert step.binding.startswith("contact")


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
def test_the_kernel_chooses_the_references_step_on_every_kind_of_case(integrator, tmp_path):
    """The kernel's automatic step is the one the rule's Python reference computes, on
    every kind of case of docs/performance.md (drives, signals, laws, shapes)."""
    for name, case in autostep.cases().items():
        cfg = autostep.configured(case, integrator, workdir=tmp_path)
        info = cfg.validate()
        step = autostep.auto_step(cfg, info)
        assert info["dt"] == pytest.approx(step.dt, rel=1e-9), (name, step.binding)
        assert info["impact_velocity"] == pytest.approx(step.v_impact, rel=1e-12), name


def test_the_plan_states_the_cost_at_the_step_chosen():
    """cfg.plan() counts its steps at info['dt'], which the rule made 11/18 of the base
    drive's for a prescribed drive."""
    for drive in ("base", "container"):
        cfg = gd.default_config(total_mass=1.0)
        cfg.excitation.drive = drive
        cfg.run.cycles = 10
        info = cfg.validate()
        text = cfg.plan()
        steps, dt = re.search(r"([\d.e+]+) RK4 steps of ([\d.e+-]+) s", text).groups()
        assert float(dt) == pytest.approx(info["dt"], rel=1e-3)
        assert float(steps) == pytest.approx(10 / info["frequency"] / info["dt"], rel=1e-3)


def _container(direction="horizontal", a=14.4, f=27.0, e=0.6) -> gd.Config:
    cfg = gd.default_config(total_mass=1.0)
    for key, value in {"excitation.drive": "container", "primary.direction": direction,
                       "excitation.acceleration": a, "excitation.frequency": f,
                       "contact.restitution_wall": e, "contact.restitution_granule": e}.items():
        cfg.set(key, value)
    return cfg


def test_a_prescribed_drive_bounds_its_impacts_by_a_granule_thrown_off_the_walls():
    """v* = 2 (1 + e) a/w: a granule thrown off one wall at (1 + e) a/w meets the other, or
    one thrown the other way; a vertical drive above 1 g adds half a period of free fall."""
    w = 2 * math.pi * 27.0
    for e in (0.6, 0.95):
        cfg = _container(e=e)
        info = cfg.validate()
        assert info["impact_velocity"] == pytest.approx(2 * (1 + e) * 14.4 / w, rel=1e-12)
        assert info["dt"] == pytest.approx(info["contact_time"] / 11, rel=1e-12)
        cfg.run.integrator = "verlet"
        info = cfg.validate()
        assert info["dt"] == pytest.approx(info["contact_time"] / 36, rel=1e-12)
        cfg.run.integrator = "rk4"       # mindlin's spring booked as a rate: finer
        cfg.contact.friction_law = "mindlin"
        info = cfg.validate()
        assert info["dt"] == pytest.approx(info["contact_time"] / 18, rel=1e-12)
    given = _container(e=0.6)                               # a given c: e bounded by 1
    given.contact.c_wall = given.contact.c_granule = 10.0
    assert given.validate()["impact_velocity"] == pytest.approx(2 * 2 * 14.4 / w, rel=1e-12)
    up = _container("vertical", a=20.0)
    v = up.validate()["impact_velocity"]
    assert v == pytest.approx(2 * 1.6 * 20.0 / w + 9.81 * math.pi / w, rel=1e-12)
    below = _container("vertical", a=5.0)                  # below 1 g the bed stays down
    v = below.validate()["impact_velocity"]
    assert v == pytest.approx(max(2 * 1.6 * 5.0 / w, 0.1), rel=1e-12)


def test_the_dashpot_and_the_rk4_friction_limits_follow_their_time_scales():
    """m_eff/(10 c_eff) binds a near-plastic Tsuji dashpot; under RK4 the sgn chatter and
    the tanh relaxation at the impact's peak force bind, under Verlet neither does."""
    cfg = _container()
    cfg.contact.damping_law = "hertz"
    cfg.contact.restitution_wall = 0.02
    cfg.contact.mu_wall = 0.0
    info = cfg.validate()
    step = autostep.auto_step(cfg, info)
    assert step.binding.startswith("dashpot (wall)")
    v = info["impact_velocity"]
    m = info["particle_mass"]
    d = autostep.peak_overlap(info["k_wall"], m, v)
    assert info["dt"] == pytest.approx(m / (10 * info["c_wall"] * d ** 0.25), rel=1e-12)
    for law, key in (("sgn", "sgn chatter"), ("regularized", "tanh")):
        for integrator in ("rk4", "verlet"):
            c = _container()
            c.contact.friction_law = law
            c.run.integrator = integrator
            step = autostep.auto_step(c)
            assert step.binding.startswith(key) == (integrator == "rk4"), (law, integrator)
            info = c.validate()
            tc = info["contact_time"] / (18 if integrator == "rk4" else 36)
            assert (info["dt"] < 0.5 * tc) == (integrator == "rk4"), (law, integrator)
    for law in ("sgn", "regularized"):
        c = _container()
        c.contact.friction_law = law
        info = c.validate()
        v = info["impact_velocity"]
        m_t = info["particle_mass"] / 2 / 3                # the pair's, a disc: m_eff/3
        d = autostep.peak_overlap(info["k_granule"], info["particle_mass"] / 2, v)
        f_peak = info["k_granule"] * d ** 1.5
        if law == "sgn":      # the chatter's slip jump per step at the peak force: v*/1000
            assert 0.3 * f_peak * info["dt"] / m_t == pytest.approx(1e-3 * v, rel=1e-9)
        else:                 # six relaxation times of the tanh law at the peak force
            tau = c.contact.slip_velocity * m_t / (0.3 * f_peak)
            assert info["dt"] == pytest.approx(6 * tau, rel=1e-9)


@pytest.mark.slow
def test_the_damper_on_its_own_closes_its_ledger_at_the_automatic_step():
    """The guide's damper (1 kg driven at 14.4 m/s^2, 27 Hz, 10 cycles): at the automatic
    step its ledger closes within 1e-3, and its E_d is the one a step four times finer
    gives."""
    cfg = _container()
    cfg.excitation.ramp_cycles = 2
    cfg.run.cycles = 10
    cfg.output.granule_every = 0
    res = gd.simulate(cfg, progress=False)
    assert res.energy_closure <= 1e-3
    fine = cfg.copy()
    fine.run.dt = res.info["dt"] / 4
    a, b = gd.analyze(res), gd.analyze(gd.simulate(fine, progress=False))
    assert abs(a.E_d - b.E_d) <= 2 * np.hypot(a.E_d_error, b.E_d_error)


@pytest.mark.slow
def test_a_spinning_cylinder_under_sgn_friction_closes_at_the_automatic_step():
    """The paper's sgn law chatters once the cylinder rolls; at the automatic RK4 step the
    ledger closes within 1e-3 and the cylinder still ends rolling at w0/3."""
    case = autostep.cases()["spinning cylinder, sgn"]
    res = autostep.run(case, "rk4")[0]
    assert res.energy_closure <= 1e-3
    late = res.granule_t > 0.09
    assert res.omega[late, 0].mean() == pytest.approx(autostep.SPIN / 3, rel=2e-3)
