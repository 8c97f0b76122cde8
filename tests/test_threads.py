"""run.threads: a case's steps shared by OpenMP threads give the same numbers, bit for bit,
as on one thread, and the blocks the threads share lose no contact.

The pair list is cut into blocks fixed by its length (1,024 pairs a block, one block below
2,048), the granules into blocks of 128 for their wall contacts; each block adds its contacts
in order into a load of its own, and the loads and the blocks' sums are added in block
order.  Any thread may run any block, so a run on two threads must equal the run on one
exactly: every series, ledger entry and the final state.  The beds here are cut into
several pair blocks; the 5,000 spheres also into blocks of wall contacts, and the 12,000
discs' passes over the state (32,768 entries or more) are long enough for threads to share
them.
"""

import concurrent.futures
import re
from pathlib import Path

import numpy as np
import pytest

import granudamp as gd
from beds import sphere_box, wide_bed
from granudamp.workers import worker_pool

PAIRS_PER_BLOCK = 1024         # fortran/core/gd_blocks.f90
GRANULES_PER_BLOCK = 128


def _numbers(res: gd.Result) -> dict[str, np.ndarray]:
    out = {f"series.{k}": np.asarray(v) for k, v in res.series.items()}
    out.update({f"energy.{k}": np.asarray(v) for k, v in res.energy.items()})
    st = res.final_state
    for k in ("z_h", "z_v", "z_d", "theta", "v_h", "v_v", "v_d", "omega_h", "omega_v", "omega",
              "ledger", "impulse", "xi_wall", "xi_pair", "pair_reference", "kick"):
        v = getattr(st, k)
        if v is not None:
            out[f"final.{k}"] = np.asarray(v, dtype=float)
    return out


def _stirred(cfg: gd.Config, steps: int, speed: float = 0.05) -> tuple[gd.Config, gd.State]:
    """`cfg` for `steps` steps from its unsettled bed with random velocities (up to
    `speed` [m/s]) and spins, so that granules collide, slide and meet the walls."""
    cfg.run.settle_time = 0.0
    cfg.excitation.ramp_cycles = 0.0
    st = gd.initial_state(cfg, settle=False)
    rng = np.random.default_rng(7)
    n = len(st.v_h)
    st.v_h = st.v_h + speed * rng.uniform(-1, 1, n)
    st.v_v = st.v_v + speed * rng.uniform(-1, 1, n)
    if st.v_d is not None:
        st.v_d = st.v_d + speed * rng.uniform(-1, 1, n)
    st.omega = st.omega + rng.uniform(-20, 20, n)
    info = cfg.validate()
    cfg.run.duration = steps * info["dt"]
    cfg.run.output_every = max(1, steps // 20)
    return cfg, st


ENTRIES_SHARED = 32768         # passes over fewer entries run on one thread

BEDS = {  # (config, integrator, steps); each cut into several pair blocks
    "cylinders rk4": lambda: (wide_bed(3000), "rk4", 150),
    "cylinders verlet": lambda: (wide_bed(3000), "verlet", 300),
    "cylinders rk4 rolling": lambda: (wide_bed(3000), "rk4", 100),
    # two layers: over 1,024 spheres on the floor, so the wall contacts are cut into blocks
    "spheres rk4 box": lambda: (sphere_box(5000, layers=2), "rk4", 50),
    "spheres verlet bore": lambda: (sphere_box(1200, layers=12), "verlet", 300),
    # 12,000 discs: RK4's stage arithmetic (3n entries a pass), the kick block, the wall
    # list's scan (4n) and the pairs' rates are long enough to be shared too
    "cylinders rk4 passes shared": lambda: (wide_bed(12_000), "rk4", 40),
    "cylinders verlet passes shared": lambda: (wide_bed(12_000), "verlet", 80),
}


@pytest.mark.parametrize("bed", list(BEDS))
def test_two_threads_give_the_same_numbers_bit_for_bit_as_one(bed):
    cfg, integrator, steps = BEDS[bed]()
    cfg.run.integrator = integrator
    if bed.endswith("bore"):
        cfg.container.shape = "bore"
        cfg.container.width = cfg.container.depth
    if bed.endswith("rolling"):         # the torque laws run on one thread, after the blocks
        cfg.contact.rolling_law = "sds"
    cfg, st = _stirred(cfg, steps)
    one = gd.simulate(cfg.replace(run__threads=1), st, progress=False)
    two = gd.simulate(cfg.replace(run__threads=2), st, progress=False)
    # the bed is cut into several blocks of pairs (and, on the floor, of granules at walls)
    assert len(one.final_state.pairs) >= 2 * PAIRS_PER_BLOCK, len(one.final_state.pairs)
    if bed.endswith("passes shared"):  # 3n entries (and n x walls, 3 walls or more); the pairs
        assert 3 * len(st.z_h) >= ENTRIES_SHARED
        assert len(one.final_state.pairs) >= ENTRIES_SHARED
    if bed == "spheres rk4 box":
        r, c = cfg.granules.radius, cfg.container          # within 0.4 r of a wall
        gaps = [st.z_v, st.z_h, c.width - st.z_h, st.z_d, c.depth - st.z_d]
        near = np.sum(np.any([g - r < 0.4 * r for g in gaps], axis=0))
        assert near >= 2 * GRANULES_PER_BLOCK, near
    assert np.sum(one.final_state.ledger[1:]) > 0              # contacts dissipate
    a, b = _numbers(one), _numbers(two)
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
def test_the_blocks_keep_every_contact(shape):
    """A stirred bed cut into blocks: its energy ledger closes (a block whose load were
    lost gives the granules other forces than the contacts whose work is booked: with
    the blocks' x loads dropped the ledger closes to 55 and 80 of the input, not 1e-4),
    and without gravity and wall friction, in a bed that meets only the floor, the
    horizontal momentum stays what it was to rounding (each pair's forces cancel)."""
    cfg = wide_bed(1500) if shape == "cylinder" else sphere_box(1200, layers=12)
    cfg.run.gravity = 0.0
    cfg.contact.mu_wall = 0.0
    cfg.excitation.acceleration = 0.0
    cfg.run.threads = 2
    cfg, st = _stirred(cfg, 200, speed=0.02)
    m = gd.kernel.particles(cfg.to_namelist_text())["mass"]
    res = gd.simulate(cfg, st, progress=False)
    fin = res.final_state
    assert len(fin.pairs) >= 2 * PAIRS_PER_BLOCK
    moved = np.abs(fin.v_h - st.v_h)
    assert np.max(moved) > 1e-4                         # contacts changed the velocities
    assert res.energy_closure < 1e-3
    scale = np.sum(m * np.abs(fin.v_h))
    assert abs(np.sum(m * fin.v_h) - np.sum(m * st.v_h)) < 1e-12 * scale


def _numbers_of_run(cfg: gd.Config, st: gd.State) -> dict[str, np.ndarray]:
    """(A worker's task.)"""
    return _numbers(gd.simulate(cfg, st, progress=False))


def test_a_worker_forked_after_this_process_ran_threads_runs_threads():
    """GNU libgomp is not fork-safe: a process forked while its parent's OpenMP threads
    are alive waits for them forever at its first parallel region on two threads.  A
    worker pool releases this process's threads before it forks (kernel.release_threads),
    so a worker runs a case on two threads after this process has, with the same
    numbers, and this process's threads come back for its next run."""
    cfg, st = _stirred(wide_bed(3000), 30)
    cfg.run.threads = 2
    here = _numbers_of_run(cfg, st)             # this process's threads are alive now
    with worker_pool(1) as pool:
        task = pool.submit(_numbers_of_run, cfg, st)
        try:
            there = task.result(timeout=120)
        except concurrent.futures.TimeoutError:    # (TimeoutError itself from 3.11 on)
            pytest.fail("the worker did not finish a 30-step run in 120 s: it waits for "
                        "threads forked away from it")
    again = _numbers_of_run(cfg, st)
    assert here.keys() == there.keys() == again.keys()
    for k in here:
        np.testing.assert_array_equal(there[k], here[k], err_msg=k)
        np.testing.assert_array_equal(again[k], here[k], err_msg=k)


def test_the_sizes_here_are_the_kernels():
    """The block sizes and the shared passes' threshold these tests are built on are
    those of fortran/core/gd_blocks.f90 (a change there must be a change here)."""
    source = (Path(__file__).resolve().parents[1] / "fortran" / "core" / "gd_blocks.f90").read_text()
    for name, value in (("PAIRS_PER_BLOCK", PAIRS_PER_BLOCK),
                        ("GRANULES_PER_BLOCK", GRANULES_PER_BLOCK),
                        ("ENTRIES_SHARED", ENTRIES_SHARED)):
        found = re.search(rf"integer, parameter :: {name} = (\d+)", source)
        assert found and int(found.group(1)) == value, name
