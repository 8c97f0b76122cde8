"""The damper on its own and a vertical primary (docs/model.md, Sect. 9), against closed forms.

Prescribed container motion x_c = -(a/w^2) R(t) sin(w t): the apparent mass
M~ = F~/a~_c of the force F the container exerts on the granules (less their
weight), m_eff = Re M~, c_eff = -w Im M~, and the energy E_d they dissipate.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

import granudamp as gd
from conftest import single_granule_case


def driven(direction="horizontal", **changes) -> gd.Config:
    """One steel cylinder in a container driven at 10 Hz (no primary system)."""
    return single_granule_case(**{"excitation.drive": "container",
                                  "primary.direction": direction,
                                  "excitation.ramp_cycles": 2.0, "run.cycles": 14,
                                  "run.settle_time": 0.05, "output.granule_every": 0,
                                  **changes})


def m_p(cfg) -> float:
    return cfg.validate()["particle_mass"]


def test_a_rolling_cylinder_on_a_driven_floor_has_a_third_of_its_mass():
    """Enough friction to stop slip, but nothing stops rolling: a + r alpha = a_c,
    m a = f, I alpha = r f with I = m r^2/2 give a = a_c/3, so m_eff = m_p/3.

    (The issue's "moves with it, m_eff = m_p" holds only for a granule that cannot
    roll; the next test holds it between the walls.)"""
    cfg = driven(**{"excitation.acceleration": 2.0, "contact.mu_wall": 0.5})
    res = gd.simulate(cfg, progress=False)
    a = gd.analyze(res)
    assert isinstance(a, gd.DriveAnalysis)
    assert a.m_eff / m_p(cfg) == pytest.approx(1 / 3, rel=0.01)
    assert abs(a.c_eff) * a.omega < 0.01 * m_p(cfg) * a.omega**2   # no damping to speak of
    assert a.A_c == pytest.approx(2.0, rel=1e-6)
    assert res.energy["kinetic_rotation"].max() > 0.1 * res.energy["kinetic_translation"].max()


def test_a_granule_held_between_the_walls_moves_with_the_container():
    cfg = driven(**{"excitation.acceleration": 2.0, "container.width": 0.01})   # = 2 r
    a = gd.analyze(gd.simulate(cfg, progress=False))
    assert a.m_eff / m_p(cfg) == pytest.approx(1.0, rel=0.01)
    assert a.E_d_normalized < 1e-3


def test_a_granule_on_a_vertically_driven_floor_below_one_g_moves_with_it():
    cfg = driven("vertical", **{"excitation.acceleration": 3.0})
    res = gd.simulate(cfg, progress=False)
    a = gd.analyze(res)
    assert a.direction == "vertical"
    assert a.m_eff / m_p(cfg) == pytest.approx(1.0, rel=0.01)
    assert abs(a.c_eff) < 0.01 * m_p(cfg) * a.omega
    # the floor carries the weight: F_gy = -m g on average, and F has no mean
    assert np.mean(res.F_gy) == pytest.approx(-m_p(cfg) * 9.81, rel=0.02)


def test_a_frictionless_granule_on_a_horizontally_driven_floor_never_moves():
    cfg = driven(**{"excitation.acceleration": 2.0, "contact.mu_wall": 0.0,
                    "output.granule_every": 1})
    res = gd.simulate(cfg, progress=False)
    a = gd.analyze(res)
    assert abs(a.m_eff) < 1e-6 * m_p(cfg)
    assert abs(a.E_d) < 1e-12
    assert np.ptp(res.z_h[:, 0]) < 1e-12


@pytest.mark.parametrize("gap_over_X", [0.5, pytest.param(1.5, marks=pytest.mark.slow)])
def test_a_plastic_impact_damper_dissipates_the_closed_form(gap_over_X):
    """One frictionless granule, restitution near 0, gap d, horizontal drive X sin(w t).

    It rides a wall while the wall pushes it, leaves at the wall's peak speed X w when
    the wall starts to decelerate, flies free and meets the other wall after a phase
    p with X (p - sin p) = d at relative speed X w (1 - cos p), losing that energy;
    twice a cycle: E_d = m X^2 w^2 (1 - cos p)^2 (p < pi)."""
    r = 0.005
    f, acc = 10.0, 20.0
    w = 2 * np.pi * f
    X = acc / w**2
    d = gap_over_X * X
    cfg = driven(**{"excitation.acceleration": acc, "excitation.frequency": f,
                    "container.width": 2 * r + d, "contact.mu_wall": 0.0,
                    "contact.damping_law": "hertz", "contact.restitution_wall": 0.02,
                    "run.cycles": 16})
    # a near-plastic Hertz dashpot ends the contact within a fraction of t_c: the
    # automatic step resolves the dashpot (m_eff/(10 c_eff), about t_c/210 here), where the
    # ledger closes; at t_c/10 E_d is 6-9 % high (and the ledger's closure says so)
    assert cfg.validate()["contact_time"] / cfg.validate()["dt"] > 100
    a = gd.analyze(gd.simulate(cfg, progress=False))
    p = brentq(lambda p: p - np.sin(p) - d / X, 1e-9, np.pi)
    expected = m_p(cfg) * X**2 * w**2 * (1 - np.cos(p))**2
    assert a.X_c == pytest.approx(X, rel=1e-6)
    assert a.E_d == pytest.approx(expected, rel=0.03)
    # the ledger and the force's fundamental tell the same dissipation
    assert a.E_d_force == pytest.approx(a.E_d, rel=0.01)
    assert a.E_d_by_mechanism["normal_wall"] == pytest.approx(a.E_d, rel=1e-6)


@pytest.mark.slow
def test_the_ledger_closes_for_a_bed_under_both_drives_and_directions():
    for drive in ("base", "container"):
        for direction in ("horizontal", "vertical"):
            cfg = gd.default_config(total_mass=1.5)
            cfg.excitation.drive = drive
            cfg.primary.direction = direction
            cfg.excitation.acceleration = 20.0 if drive == "container" else 3.0
            cfg.excitation.frequency = 25.0
            cfg.excitation.ramp_cycles = 1
            cfg.run.cycles = 4
            cfg.run.settle_time = 0.05
            cfg.run.dt = cfg.validate()["contact_time"] / 64   # caps' O(dt^2) closure < 1e-4
            res = gd.simulate(cfg, progress=False)
            e = res.energy
            assert e["input"][-1] > 0, (drive, direction)
            assert e["dissipated"][-1] > 0.1 * e["input"][-1], (drive, direction)
            assert np.abs(res.energy_residual()).max() < 1e-4 * e["input"][-1], (drive, direction)
            if drive == "container":
                assert e["spring"].max() == e["kinetic_primary"].max() == 0.0
                assert e["primary_damper"][-1] == 0.0


def test_an_empty_vertical_primary_rests_at_its_deflection_and_has_the_bare_damping():
    """No granules, vertical, base-driven: M yd'' = -K (y - y_b) - C (yd - yd_b) - M g.
    Static deflection -M g/K; about it the base-excited closed form; m_eq = 0, xi = C/(2 sqrt(MK))."""
    cfg = gd.default_config()
    cfg.primary.direction = "vertical"
    cfg.primary.damping = 377.0     # 5 %: steady within a few cycles
    cfg.granules.number = 0
    cfg.excitation.ramp_cycles = 2
    cfg.run.cycles = 40
    res = gd.simulate(cfg, progress=False)
    M, K, C = cfg.primary.mass, cfg.primary.stiffness, cfg.primary.damping
    assert res.info["rest_position"] == pytest.approx(-M * 9.81 / K, rel=1e-12)
    a = gd.analyze(res)
    assert abs(a.m_eq) < 1e-4 * M
    assert a.xi == pytest.approx(C / (2 * np.sqrt(M * K)), rel=0.01)
    w = res.info["omega"]
    X = M * cfg.excitation.acceleration / np.hypot(K - M * w**2, C * w)
    assert a.X == pytest.approx(X, rel=0.01)
    late = res.t > res.t[-1] - 10 * 2 * np.pi / w
    assert np.mean((res.x_m - res.x_b)[late]) == pytest.approx(-M * 9.81 / K, rel=1e-3)


def test_a_settled_bed_on_a_vertical_primary_starts_in_equilibrium():
    """Settled at the static deflection -(M + m) g/K, with no excitation nothing moves."""
    cfg = gd.default_config(total_mass=0.5)
    cfg.primary.direction = "vertical"
    cfg.excitation.acceleration = 0.0
    cfg.run.cycles = 3
    res = gd.simulate(cfg, progress=False)
    M, K, m = cfg.primary.mass, cfg.primary.stiffness, res.info["total_mass"]
    y_s = -(M + m) * 9.81 / K
    assert res.x_m[0] == pytest.approx(y_s, rel=1e-12)
    assert np.ptp(res.x_m) < 1e-4 * abs(y_s)
    assert np.mean(res.F_gy) == pytest.approx(-m * 9.81, rel=1e-3)


@pytest.mark.slow
def test_a_heavy_vertical_bed_is_mostly_carried_at_low_acceleration():
    """Well below 1 g (off resonance, 15 Hz against 30 Hz) the bed rides the vertically
    moving primary almost rigidly: m_eq -> m."""
    cfg = gd.default_config(total_mass=1.0)
    cfg.primary.direction = "vertical"
    cfg.excitation.acceleration = 0.3
    cfg.excitation.frequency = 15.0
    cfg.run.cycles = 30
    a = gd.analyze(gd.simulate(cfg, progress=False))
    assert a.m_eq == pytest.approx(a.total_mass, rel=0.03)


def test_the_old_name_base_acceleration_still_reads():
    old = gd.Config.from_namelist_text("&excitation base_acceleration = 2.5 /")
    assert old.excitation.acceleration == 2.5
    assert old.excitation.base_acceleration == 2.5
    with pytest.raises(gd.ConfigError, match="base_acceleration.*acceleration"):
        gd.Config.from_namelist_text("&excitation base_acceleration = 2.5, acceleration = 1 /")
    cfg = gd.default_config()
    cfg.set("excitation.base_acceleration", 3.0)
    assert cfg.excitation.acceleration == 3.0
    assert "base_acceleration" not in cfg.to_namelist_text()


@pytest.mark.parametrize("field, value, allowed", [
    ("excitation.drive", "shaker", "'base'"),
    ("primary.direction", "up", "'vertical'"),
    ("contact.friction_law", "lammps", "'linear_history'"),
])
def test_bad_drive_direction_and_friction_law_are_named(field, value, allowed):
    cfg = gd.default_config()
    cfg.set(field, value)
    with pytest.raises(gd.ConfigError, match=field.replace(".", r"\.") + f".*{allowed}"):
        cfg.validate()


@pytest.mark.slow
def test_a_prescribed_drive_sweep_keeps_m_eff_and_E_d_with_errors_and_draws_them(tmp_path):
    """One row of cylinders: rolling (m_eff = m/3, no loss) below 3 mu g, sliding above."""
    res = gd.sweep(masses=[0.3, 0.6], accelerations=[4.0, 20.0], out=tmp_path / "d.h5",
                   figures=tmp_path / "fig", workers=2, precision=None, progress=False,
                   overrides={"excitation.drive": "container", "excitation.frequency": 27.0,
                              "run.cycles": 10, "excitation.ramp_cycles": 2,
                              "run.settle_time": 0.05})
    assert res.drive == "container"
    s = res.summary
    for k in ("m_eff", "m_eff_error", "c_eff", "c_eff_error", "E_d", "E_d_error",
              "m_eff_ratio", "E_d_normalized", "E_d_friction_wall", "X_c"):
        assert k in s, k
    slow = s["acceleration"] == 4.0
    np.testing.assert_allclose(s["m_eff_ratio"][slow], 1 / 3, rtol=0.01)
    assert np.all(s["E_d"][~slow] > 100 * np.abs(s["E_d"][slow]).max())
    np.testing.assert_allclose(s["E_d_force"][~slow], s["E_d"][~slow], rtol=0.01)
    for stem in ("m_eff_ratio", "E_d_normalized"):
        assert (tmp_path / "fig" / f"{stem}.png").stat().st_size > 10_000
    again = gd.sweep(masses=[0.3, 0.6], accelerations=[4.0, 20.0], out=tmp_path / "d.h5",
                     workers=1, precision=None, progress=False,
                     overrides={"excitation.drive": "container", "excitation.frequency": 27.0,
                                "run.cycles": 10, "excitation.ramp_cycles": 2,
                                "run.settle_time": 0.05})
    assert again.computed == [] and len(again.skipped) == 4
