"""The wall list (docs/performance.md, "Scaling"): a step looks for wall contacts only
among the granules near a wall or holding a wall spring, and advances only their wall
springs.  Nothing may be missed: a granule coming from far off meets the wall as it
would, and a run continued from its state (whose first step lists every granule holding a
spring) is the run in one go."""

import numpy as np
import pytest

import granudamp as gd
from conftest import single_granule_case, state_of
from granudamp.simulate import _to_cycles

E_WALL = 0.5


def _thrown(shape, container, integrator):
    """One granule in a container 20 radii wide, 2 radii (five skins) from its side wall,
    7 from the bore's axis and 12 off the floor, thrown at 1 m/s along +x without gravity:
    listed only a few steps before it meets the wall; returns the run and its speed."""
    cfg = single_granule_case(**{"granules.shape": shape, "container.shape": container,
                                 "contact.damping_law": "hertz",
                                 "contact.restitution_wall": E_WALL, "run.gravity": 0.0,
                                 "run.integrator": integrator, "run.output_every": 5})
    r = cfg.granules.radius
    w = 20 * r
    cfg.container.width = w
    if shape == "sphere" and container == "box":
        cfg.container.depth = w
    v0 = 1.0
    arrays = dict(z_h=[w - 3 * r], z_v=[12 * r], v_h=[v0])
    if shape == "sphere":
        arrays["z_d"] = [0.5 * w]
    st = state_of(cfg, **arrays)
    cfg.run.duration = 4 * r / v0                    # there, the bounce and a way back
    cfg.run.dt = cfg.validate()["contact_time"] / 100
    return gd.simulate(cfg, st, progress=False), v0


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
@pytest.mark.parametrize("shape, container", [("cylinder", "box"), ("sphere", "box"),
                                              ("sphere", "bore")])
def test_a_granule_from_far_off_rebounds_from_the_wall_it_meets(shape, container, integrator):
    res, v0 = _thrown(shape, container, integrator)
    r, w = res.config.granules.radius, res.config.container.width
    vh = res.v_h[:, 0]
    assert vh[0] == pytest.approx(v0)
    # back along -x at e v0 (Hertz damping of restitution e: 1 % at t_c/100), inside the wall
    assert vh[-1] == pytest.approx(-E_WALL * v0, rel=0.01)
    assert res.z_h[:, 0].max() < w - r + 0.01 * r
    e_d = 0.5 * res.info["particle_mass"] * v0**2 * (1 - E_WALL**2)
    assert res.energy["normal_wall"][-1] == pytest.approx(e_d, rel=0.02)


def _wide_bed(integrator):
    """A 2-D bed of 400 granules, 40 a row, in a container shaken at 15 m/s^2 (40 Hz),
    history friction at the walls: most granules are far from every wall."""
    cfg = gd.default_config()
    cfg.granules.number = 400
    cfg.granules.columns = 40
    cfg.granules.layout = "hex"
    cfg.container.width = 2 * cfg.granules.radius * 40 * 1.02
    cfg.excitation.drive = "container"
    cfg.excitation.acceleration = 15.0
    cfg.excitation.frequency = 40.0
    cfg.excitation.ramp_cycles = 0.25
    cfg.contact.friction_law = "history"
    cfg.run.integrator = integrator
    cfg.run.settle_time = 0.02
    cfg.output.granule_every = 10
    return cfg


# (a short run of a bed settled for 20 ms only: its ledger closes to 1e-3, and says so;
# what is compared here is one run with the other)
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:warning. the energy ledger closes only")
@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
def test_a_wide_bed_continued_from_its_state_is_the_run_in_one_go(integrator):
    cfg = _wide_bed(integrator)
    whole, half = _to_cycles(cfg, 2), _to_cycles(cfg, 1)    # whole output intervals
    one = gd.simulate(whole, progress=False)
    first = gd.simulate(half, progress=False)
    st = first.final_state
    assert np.any(st.xi_wall != 0)             # it stops with wall springs loaded
    rest = gd.simulate(whole, st, progress=False)
    both = first.then(rest)
    for k in ("x_m", "F_gx", "F_gy"):
        np.testing.assert_array_equal(both.series[k], one.series[k], err_msg=k)
    for k in ("friction_wall", "normal_wall"):
        np.testing.assert_array_equal(both.energy[k], one.energy[k], err_msg=k)
    assert one.energy["friction_wall"][-1] > 0
    # and no granule got through a wall
    r, w = cfg.granules.radius, cfg.container.width
    x_rel = one.z_h - one.series["x_m"][one.granule_index, None]
    assert x_rel.min() > 0.99 * r and x_rel.max() < w - 0.99 * r
    assert one.z_v.min() > 0.99 * r


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
def test_a_spring_left_on_a_granule_far_from_the_walls_is_released_at_the_first_step(
        integrator):
    """A state edited by hand may hold a wall spring on a granule far from every wall: the
    first step's list looks at every granule's springs, so it is released into the
    friction ledger (as every open contact's spring is), not kept for good."""
    cfg = single_granule_case(**{"contact.friction_law": "history", "run.gravity": 0.0,
                                 "run.integrator": integrator, "run.output_every": 1})
    r = cfg.granules.radius
    xi = 1e-6
    st = state_of(cfg, z_h=[0.05], z_v=[10 * r], xi_wall=[[xi, 0.0, 0.0, 0.0]])
    cfg.run.dt = cfg.validate()["contact_time"] / 32
    cfg.run.duration = 10 * cfg.run.dt
    res = gd.simulate(cfg, st, progress=False)
    assert np.all(res.final_state.xi_wall == 0)
    assert res.energy["friction_wall"][-1] > 0


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
@pytest.mark.parametrize("shape, container", [("cylinder", "box"), ("sphere", "bore")])
def test_a_wall_that_comes_to_a_granule_at_rest_meets_it(shape, container, integrator):
    """The list is kept until some granule has moved by half the margin relative to the
    container: a granule at rest far from the walls, in a container shaken by 4 radii
    along x, moves only relative to the container, and the wall that sweeps over its
    place must meet it (a list kept on the granules' own motion would never list it, and
    it would pass through the wall)."""
    cfg = single_granule_case(**{"granules.shape": shape, "container.shape": container,
                                 "run.gravity": 0.0, "run.integrator": integrator,
                                 "run.output_every": 5})
    r = cfg.granules.radius
    w = 20 * r
    cfg.container.width = w
    cfg.excitation.drive = "container"
    omega = 2 * np.pi * cfg.excitation.frequency
    cfg.excitation.acceleration = 4 * r * omega**2        # an amplitude of 4 radii
    arrays = dict(z_h=[w - 3 * r], z_v=[12 * r])          # a gap of 2 radii, five skins
    if shape == "sphere":
        arrays["z_d"] = [0.5 * w]
    cfg.run.cycles = 1
    res = gd.simulate(cfg, state_of(cfg, **arrays), progress=False)
    x_rel = res.z_h[:, 0] - res.series["x_m"][res.granule_index]
    assert x_rel.max() < w - r + 0.03 * r      # it never went through the wall (Hertz: 1.4 %)
    assert x_rel.max() > w - 1.1 * r                      # and the wall did reach it
    assert np.abs(res.v_h[:, 0]).max() > 0.5 * 4 * r * omega   # struck, at the wall's speed
