"""The wall list (docs/performance.md, "Scaling"): a step looks for wall contacts only
among the granules near a wall or holding a wall spring, and advances only their wall
springs.  Nothing may be missed: a granule coming from far off meets the wall as it
would, and a run continued from its state (whose first step lists every granule holding a
spring) is the run in one go."""

import numpy as np
import pytest

import granudamp as gd
from granudamp import kernel
from beds import sphere_box
from conftest import single_granule_case, state_of
from granudamp.simulate import to_cycles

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
    whole, half = to_cycles(cfg, 2), to_cycles(cfg, 1)    # whole output intervals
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
    it would pass through the wall).  One kernel call for the whole cycle: no list made
    anew at a call's start can stand in for the kept one."""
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
    info = cfg.validate()
    samples = int(round(1 / (cfg.excitation.frequency * info["dt"] * 5)))   # a cycle
    y, pairs, npairs = state_of(cfg, **arrays).pack(info)
    columns = kernel.GRANULE_3D if shape == "sphere" else kernel.GRANULE
    series, gran = _advance(cfg.to_namelist_text(), info, y, pairs, npairs, samples, 5, 1,
                            columns, snapshots=True)
    x_rel = gran[:, 0, columns.index("z_h")] - series[:, kernel.SERIES.index("x_m")]
    v = gran[:, 0, columns.index("v_h")]
    assert x_rel.max() < w - r + 0.03 * r      # it never went through the wall (Hertz: 1.4 %)
    assert x_rel.max() > w - 1.1 * r           # and the wall did reach it
    assert np.abs(v).max() > 0.5 * 4 * r * omega   # struck, at the wall's speed


def _advance(text, info, y, pairs, npairs, samples, every, calls, columns, snapshots):
    """`samples` samples of `every` steps from the packed state (y, pairs, npairs), in
    `calls` kernel calls of equal length (each makes its wall list anew); y in place.
    Returns the series and, with `snapshots` (the case's output.granule_every = 1), a
    snapshot of every granule at each sample (`columns`: the kernel's, by dimension)."""
    istep = np.array(0, dtype=np.int64)
    violations = np.array(0, dtype=np.int32)
    m = samples // calls
    out_s, out_g = [], []
    for k in range(calls):
        series = np.zeros((m, len(kernel.SERIES)), order="F")
        energy = np.zeros((m, len(kernel.ENERGY)), order="F")
        gran = np.zeros((m if snapshots else 0, info["number"], len(columns)), order="F")
        got, ierr, msg = kernel.advance(text, y, pairs, npairs, istep, m, every, k * m,
                                        series, energy, gran, violations)
        assert ierr == 0 and got == m, msg
        out_s.append(series); out_g.append(gran)
    return np.concatenate(out_s), np.concatenate(out_g)


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
def test_a_bed_listing_many_blocks_of_granules_is_the_same_however_its_run_is_cut(integrator):
    """A kept list holds granules that have left the walls' margin and lacks some that
    have come into it (not yet within reach), and a list made anew (the first step of
    every kernel call) does not: the wall loops' blocks are bounded by the granules'
    numbers, not by their places in the list, so which granules are listed moves no block
    and a run does not depend on where it is cut into kernel calls.  The bed lists over
    256 granules (two blocks of 128 and more), its side rows at the margin of their
    walls, stirred so that some cross it; one kernel call against twenty."""
    cfg = sphere_box(1200, layers=3)                      # 400 spheres on the floor
    cfg.run.integrator = integrator
    cfg.excitation.ramp_cycles = 0.0
    st = gd.initial_state(cfg, settle=False)
    rng = np.random.default_rng(3)
    n = len(st.v_h)
    for k in ("v_h", "v_v", "v_d"):
        setattr(st, k, getattr(st, k) + 0.3 * rng.uniform(-1, 1, n))
    r, c = cfg.granules.radius, cfg.container
    gaps = np.min([st.z_v, st.z_h, c.width - st.z_h, st.z_d, c.depth - st.z_d], axis=0) - r
    assert np.sum(gaps < 0.4 * r) > 2 * 128
    info = cfg.validate()
    text = cfg.to_namelist_text()
    finals = []
    for calls in (1, 20):
        y, pairs, npairs = st.pack(info)
        _advance(text, info, y, pairs, npairs, 20, 20, calls, kernel.GRANULE_3D, False)
        finals.append(gd.State.unpack(y, pairs, npairs, info, 400))
    one, cut = finals
    moved = np.min([one.z_v, one.z_h, c.width - one.z_h, one.z_d, c.depth - one.z_d],
                   axis=0) - r
    assert np.sum((gaps < 0.4 * r) != (moved < 0.4 * r)) > 10   # granules crossed the margin
    assert np.sum(one.ledger[1:]) > 0                           # contacts dissipate
    for k in ("z_h", "z_v", "z_d", "v_h", "v_v", "v_d", "omega", "ledger", "xi_wall"):
        np.testing.assert_array_equal(getattr(cut, k), getattr(one, k), err_msg=k)
