"""Everything past the kernel for spheres (3-D), box and bore containers and polydisperse
beds: the result file's particles and snapshots in both writers, states, export,
animation and the analyses (docs/guide/spheres.md)."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

import granudamp as gd
from conftest import killed_solver_run, solver_path
from granudamp import kernel
from granudamp.export import container_depth
from granudamp.simulate import to_cycles

NAMES_2D = "z_h z_v theta v_h v_v omega".split()
NAMES_3D = "z_h z_v z_d v_h v_v v_d omega_h omega_v omega".split()


def small(shape="cylinder", container="box", distribution="mono", spread=0.0, mass=0.15,
          drive="container", **changes):
    """A small bed shaken hard for two cycles, a snapshot every 10 samples."""
    cfg = gd.default_config(total_mass=mass)
    cfg.granules.shape = shape
    cfg.container.shape = container
    cfg.granules.radius_distribution = distribution
    cfg.granules.radius_spread = spread
    if shape == "sphere":
        cfg.container.width = 0.04
        cfg.granules.columns = 3
    else:
        cfg.granules.columns = 8
    cfg.excitation.drive = drive
    cfg.excitation.acceleration = 30.0
    cfg.excitation.frequency = 25.0
    cfg.excitation.ramp_cycles = 1
    cfg.run.cycles = 2
    cfg.run.settle_time = 0.05
    cfg.output.granule_every = 10
    for key, value in changes.items():
        cfg.set(key, value)
    return cfg


CASES = {"sphere_box": dict(shape="sphere", **{"container.depth": 0.03}),
         "sphere_bore": dict(shape="sphere", container="bore"),
         "sphere_lognormal": dict(shape="sphere", distribution="lognormal", spread=0.2),
         "disc_uniform": dict(distribution="uniform", spread=0.3, mass=0.6)}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each case run once in Python (to memory, then written) and by the solver."""
    d = tmp_path_factory.mktemp("spheres")
    out = {}
    for name, kw in CASES.items():
        cfg = small(**kw)
        res = gd.simulate(cfg, progress=False)
        path = res.to_hdf5(d / f"{name}.h5")
        nml = cfg.to_namelist(d / f"{name}.nml")
        solved = d / f"{name}.solve.h5"
        proc = subprocess.run([solver_path(), str(nml), str(solved)], capture_output=True,
                              text=True)
        assert proc.returncode == 0, proc.stderr
        out[name] = (cfg, res, path, solved)
    return out


@pytest.mark.parametrize("name", CASES)
def test_each_granule_keeps_its_radius_mass_and_inertia_in_the_file(runs, name):
    cfg, res, path, solved = runs[name]
    g = cfg.granules
    r = res.radius
    assert r.shape == res.mass.shape == res.inertia.shape == (res.n,)
    if g.shape == "sphere":
        np.testing.assert_allclose(res.mass, g.density * 4 / 3 * np.pi * r**3, rtol=1e-14)
        np.testing.assert_allclose(res.inertia, 0.4 * res.mass * r**2, rtol=1e-14)
    else:
        np.testing.assert_allclose(res.mass, g.density * np.pi * r**2 * g.length, rtol=1e-14)
        np.testing.assert_allclose(res.inertia, 0.5 * res.mass * r**2, rtol=1e-14)
    assert res.mass.sum() == pytest.approx(res.info["total_mass"], rel=1e-12)
    assert abs(res.mass.sum() - g.total_mass) <= res.mass.max()     # within one granule
    assert res.info["radius_min"] == r.min() and res.info["radius_max"] == r.max()
    if g.radius_distribution == "uniform":
        assert np.all(np.abs(r / g.radius - 1) <= g.radius_spread * (1 + 1e-12))
        assert np.ptp(r) > g.radius_spread * g.radius      # a spread, not one radius
    elif g.radius_distribution == "lognormal":
        s = g.radius_spread
        assert np.all(np.abs(np.log(r / g.radius)) <= 3 * s + s**2 / 2 + 1e-12)
        assert np.ptp(r) > 0.5 * s * g.radius
    else:
        np.testing.assert_array_equal(r, g.radius)
    for file in (path, solved):
        back = gd.load(file)
        for k in ("radius", "mass", "inertia"):
            np.testing.assert_array_equal(getattr(back, k), getattr(res, k), err_msg=f"{file}: {k}")
        with h5py.File(file) as f:
            assert {k: f["particles"][k].attrs["units"] for k in f["particles"]} == {
                "radius": "m", "mass": "kg", "inertia": "kg*m^2"} or file == solved


@pytest.mark.parametrize("name", CASES)
def test_the_snapshots_have_the_columns_the_kernel_names(runs, name):
    cfg, res, path, _ = runs[name]
    names = NAMES_3D if cfg.granules.shape == "sphere" else NAMES_2D
    assert kernel.names("granules") == NAMES_2D and kernel.names("granules_3d") == NAMES_3D
    assert res.dimension == (3 if cfg.granules.shape == "sphere" else 2)
    assert res.granule_names == names and list(res.granules) == names
    for k in names:
        assert res.granules[k].shape == (res.info["granule_samples"], res.n), k
    with h5py.File(path) as f:
        assert sorted(f["granules"]) == sorted(names)
    back = gd.load(path)
    for k in names:
        np.testing.assert_array_equal(np.asarray(back.granules[k]), res.granules[k], err_msg=k)
    if res.dimension == 3:             # spheres leave the plane z = const
        assert np.ptp(np.asarray(res.z_d)) > 0.1 * res.radius.min()
        assert np.ptp(np.asarray(res.z_d)) <= container_depth(cfg)


@pytest.mark.parametrize("name", CASES)
def test_the_solvers_file_has_the_python_writers_layout_and_numbers(runs, name):
    cfg, res, path, solved = runs[name]
    layouts = []
    for file in (path, solved):
        with h5py.File(file) as f:
            items = {}

            def visit(key, obj):
                if isinstance(obj, h5py.Dataset):
                    units = obj.attrs["units"]
                    items[key] = (obj.shape, obj.dtype.kind, obj.chunks, obj.compression,
                                  obj.fletcher32, units.decode() if isinstance(units, bytes)
                                  else units)
            f.visititems(visit)
            layouts.append(items)
    assert layouts[0] == layouts[1]
    assert "particles/radius" in layouts[0] and "state/y" in layouts[0]
    a = gd.load(solved)
    for k in res.granules:
        np.testing.assert_allclose(a.granules[k], res.granules[k], rtol=1e-13, atol=1e-300,
                                   err_msg=k)
    for k in res.series:
        np.testing.assert_allclose(a.series[k], res.series[k], rtol=1e-13, atol=1e-300,
                                   err_msg=k)


@pytest.mark.parametrize("name, integrator", [
    ("sphere_box", "rk4"), ("sphere_box", "verlet"),
    ("sphere_bore", "rk4"), ("sphere_bore", "verlet")])
def test_a_sphere_run_continued_from_its_state_is_the_run_in_one_go(name, integrator):
    """State packs and unpacks the spheres' state vector whole: slip vectors, references,
    the Verlet kick block."""
    case = small(**CASES[name], **{"run.integrator": integrator})
    whole, half = to_cycles(case, 2), to_cycles(case, 1)    # whole output intervals
    one = gd.simulate(whole, progress=False)
    first = gd.simulate(half, progress=False)
    st = first.final_state
    slots = 3 if name == "sphere_bore" else 6          # [bottom, lid, bore] or six planes
    assert st.dimension == 3 and st.theta is None and st.xi_wall.shape == (st.n, slots, 3)
    assert st.xi_pair.shape == (len(st.pairs), 3) and np.any(st.xi_pair != 0)
    y, _, _ = st.pack(first.info)
    np.testing.assert_array_equal(gd.State.unpack(*st.pack(first.info), first.info,
                                                  st.step).pack(first.info)[0], y)
    rest = gd.simulate(whole, st, progress=False)
    both = first.then(rest)
    for k in ("x_m", "xdd_m", "F_gx"):
        np.testing.assert_array_equal(both.series[k], one.series[k], err_msg=k)
    np.testing.assert_array_equal(both.z_d, one.z_d)


def test_a_state_of_the_other_shape_is_refused_in_one_line():
    disc = gd.simulate(small(**{"run.cycles": 1, "output.granule_every": 0}), progress=False)
    sphere = small(shape="sphere")
    with pytest.raises(ValueError, match="discs .*3-D"):
        disc.final_state.pack(sphere.validate())
    st = gd.initial_state(sphere)
    st.theta = np.zeros(st.n)
    with pytest.raises(ValueError, match="spheres keep no orientation"):
        st.pack(sphere.validate(), sphere)
    st.theta, st.v_d = None, None
    with pytest.raises(ValueError, match="State.v_d is None"):
        st.pack(sphere.validate(), sphere)


# ------------------------------------------------------------------ viewers

@pytest.mark.parametrize("name", CASES)
def test_the_xdmf_file_gives_each_granule_its_radius_and_spheres_their_depth(runs, name):
    cfg, res, path, _ = runs[name]
    from granudamp.export import export_xdmf

    xdmf = export_xdmf(path, overwrite=True)
    root = ET.parse(xdmf).getroot()
    items = {d.get("Name"): d for d in root.iter("DataItem") if d.get("Name")}
    assert items["radius"].text.strip().endswith(":/particles/radius")
    spheres = res.dimension == 3
    assert ("z_d" in items) == spheres and ("omega_h" in items) == spheres
    vtk_xdmf = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline

    reader = vtk_xdmf.vtkXdmfReader()
    reader.SetFileName(str(xdmf))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    np.testing.assert_allclose(times, res.granule_t, rtol=1e-15)
    for k in (0, len(times) - 1):
        reader.UpdateTimeStep(times[k])
        blocks = reader.GetOutputDataObject(0)
        bed, box = blocks.GetBlock(0), blocks.GetBlock(1)
        pts = vtk_to_numpy(bed.GetPoints().GetData())
        data = bed.GetPointData()
        v = vtk_to_numpy(data.GetArray("velocity"))
        omega = vtk_to_numpy(data.GetArray("omega"))
        np.testing.assert_array_equal(vtk_to_numpy(data.GetArray("radius")), res.radius)
        if spheres:
            np.testing.assert_array_equal(pts, np.column_stack([res.z_h[k], res.z_v[k], res.z_d[k]]))
            np.testing.assert_array_equal(v, np.column_stack([res.v_h[k], res.v_v[k], res.v_d[k]]))
            np.testing.assert_array_equal(omega, np.column_stack([res.omega_h[k], res.omega_v[k],
                                                                  res.omega[k]]))
        else:
            np.testing.assert_array_equal(pts[:, :2], np.column_stack([res.z_h[k], res.z_v[k]]))
            np.testing.assert_array_equal(pts[:, 2], 0.0)
            np.testing.assert_array_equal(omega, res.omega[k])
        walls = vtk_to_numpy(box.GetPoints().GetData())
        x_m, w = res.x_m[res.granule_index[k]], cfg.container.width
        assert walls[:, 0].min() == pytest.approx(x_m, abs=1e-12)
        assert walls[:, 0].max() == pytest.approx(x_m + w, abs=1e-12)
        if spheres:
            assert walls[:, 2].min() == pytest.approx(0, abs=1e-12)
            assert walls[:, 2].max() == pytest.approx(container_depth(cfg), abs=1e-12)
        if cfg.container.shape == "bore":            # every rim point on the circle
            rims = walls[np.isclose(walls[:, 1], 0.0)]
            np.testing.assert_allclose(np.hypot(rims[:, 0] - x_m - w / 2, rims[:, 2] - w / 2),
                                       w / 2, rtol=1e-12)


@pytest.mark.parametrize("name", ["sphere_lognormal", "disc_uniform"])
def test_the_lammps_dump_carries_each_radius_and_the_depth(runs, name):
    cfg, res, path, _ = runs[name]
    from granudamp.export import export_lammps_dump

    lines = export_lammps_dump(path, overwrite=True).read_text().splitlines()
    n, nsnap = res.n, res.z_h.shape[0]
    frame = len(lines) // nsnap
    assert frame == 9 + n and lines.count("ITEM: TIMESTEP") == nsnap
    spheres = res.dimension == 3
    assert lines[4] == ("ITEM: BOX BOUNDS ff ff ff" if spheres else "ITEM: BOX BOUNDS ff ff pp")
    assert lines[8] == ("ITEM: ATOMS id type x y z vx vy vz radius omegax omegay omegaz"
                        if spheres else "ITEM: ATOMS id type x y z vx vy vz radius omegaz")
    k = nsnap - 1
    atoms = np.array([[float(w) for w in line.split()] for line in
                      lines[k * frame + 9:(k + 1) * frame]])
    np.testing.assert_allclose(atoms[:, 8], res.radius, rtol=1e-9)
    np.testing.assert_allclose(atoms[:, 3], res.z_v[k], rtol=1e-9)
    if spheres:
        np.testing.assert_allclose(atoms[:, 4], res.z_d[k], rtol=1e-9)
        np.testing.assert_allclose(atoms[:, 7], res.v_d[k], rtol=1e-9, atol=1e-300)
        np.testing.assert_allclose(atoms[:, 9:], np.column_stack(
            [res.omega_h[k], res.omega_v[k], res.omega[k]]), rtol=1e-9, atol=1e-300)
        lo, hi = (float(w) for w in lines[k * frame + 7].split())
        assert (lo, hi) == (0.0, pytest.approx(container_depth(cfg), rel=1e-9))
        assert np.all(atoms[:, 4] - atoms[:, 8] >= lo - 1e-4 * cfg.granules.radius)
    else:
        np.testing.assert_array_equal(atoms[:, 4], 0.0)


def test_a_projection_draws_the_farthest_first_and_a_slice_cuts_true_sections(runs):
    from granudamp.animate import _frame_circles

    _, res, _, _ = runs["sphere_lognormal"]
    k = res.z_h.shape[0] - 1
    z_d, r = np.asarray(res.z_d[k]), res.radius
    order, centres, diam = _frame_circles(res, k, r, "projection", None)
    assert sorted(order) == list(range(res.n)) and np.all(np.diff(z_d[order]) <= 0)
    np.testing.assert_array_equal(diam, 2 * r[order])
    np.testing.assert_array_equal(centres[:, 1], res.z_v[k][order])
    at = float(np.median(z_d))
    order, centres, diam = _frame_circles(res, k, r, "slice", at)
    cut = np.abs(z_d - at) < r
    assert sorted(order) == list(np.flatnonzero(cut)) and 0 < len(order) < res.n
    np.testing.assert_allclose((diam / 2) ** 2 + (z_d[order] - at) ** 2, r[order] ** 2,
                               rtol=1e-12)


@pytest.mark.parametrize("name, view", [("sphere_bore", "projection"), ("sphere_box", "slice"),
                                        ("disc_uniform", None)])
def test_an_animation_runs_headless_for_every_shape(runs, tmp_path, name, view):
    from PIL import Image

    from granudamp.animate import animate

    _, res, path, _ = runs[name]
    out = animate(path, tmp_path / "bed.gif", color="spin", max_frames=4, dpi=40, view=view)
    with Image.open(out) as im:
        assert im.n_frames == 4


def test_what_a_shape_cannot_show_is_refused_in_one_line(runs, tmp_path):
    from granudamp.animate import animate

    disc, sphere = runs["disc_uniform"][2], runs["sphere_box"][2]
    with pytest.raises(ValueError, match="for spheres"):
        animate(disc, tmp_path / "a.gif", view="slice")
    with pytest.raises(ValueError, match="slice_at = 0.5 is not allowed.*0.03 m"):
        animate(sphere, tmp_path / "a.gif", view="slice", slice_at=0.5)
    with pytest.raises(ValueError, match="view = 'side' is not allowed"):
        animate(sphere, tmp_path / "a.gif", view="side")
    proc = subprocess.run([sys.executable, "-m", "granudamp", "animate", str(disc), "--out",
                           str(tmp_path / "b.gif"), "--view", "slice"], capture_output=True,
                          text=True)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "for spheres" in proc.stderr and not (tmp_path / "b.gif").exists()


# ------------------------------------------------------------------ analyses

@pytest.mark.parametrize("name", ["sphere_bore", "disc_uniform"])
def test_the_analyses_run_on_spheres_and_mixed_radii(runs, name):
    cfg, res, _, _ = runs[name]
    a = gd.analyze(res)                         # container drive: the damper on its own
    assert a.total_mass == pytest.approx(res.mass.sum(), rel=1e-12)
    assert 0 < a.m_eff / a.total_mass < 1.5 and a.c_eff > 0 and a.E_d > 0
    base = gd.simulate(small(**CASES[name], drive="base", **{"run.cycles": 8,
                                                             "output.granule_every": 0}),
                       progress=False)
    b = gd.analyze(base, cycles=2)
    assert np.isfinite(b.m_eq) and np.isfinite(b.xi) and b.xi > 0


@pytest.mark.slow
def test_replicas_of_a_sphere_bed_start_from_different_beds(tmp_path):
    cfg = small(**CASES["sphere_lognormal"], drive="base", **{"run.cycles": 8,
                                                              "output.granule_every": 0})
    res = gd.simulate(cfg, progress=False, replicas=2, out=tmp_path / "r.h5")
    rs = res.replicas
    a, b = (r.final_state for r in rs.results)
    assert a.dimension == b.dimension == 3 and not np.allclose(a.z_d, b.z_d)
    assert np.isfinite(rs.pooled["xi"].value)
    assert gd.result.load_replicas(tmp_path / "r.h5")["replicas"] == 2


def test_a_file_written_without_particles_reads_as_equal_discs_of_the_case(tmp_path):
    cfg = gd.default_config(total_mass=0.3)
    cfg.run.cycles = 1
    cfg.run.settle_time = 0.01
    path = gd.simulate(cfg, progress=False).to_hdf5(tmp_path / "r.h5")
    with h5py.File(path, "r+") as f:
        m = f["particles/mass"][()]
        del f["particles"]
    res = gd.load(path)
    n = res.n
    r, L, rho = cfg.granules.radius, cfg.granules.length, cfg.granules.density
    np.testing.assert_array_equal(res.radius, np.full(n, r))
    np.testing.assert_allclose(res.mass, rho * np.pi * r**2 * L, rtol=1e-14)
    np.testing.assert_allclose(res.inertia, 0.5 * rho * np.pi * r**4 * L, rtol=1e-14)
    np.testing.assert_array_equal(res.mass, m)
    assert res.dimension == 2 and res.granule_names == NAMES_2D


@pytest.mark.parametrize("container, integrator, slots", [("box", "rk4", 6), ("bore", "verlet", 3)])
def test_three_spheres_keep_their_containers_wall_slots_through_a_file(tmp_path, container,
                                                                        integrator, slots):
    """(Three spheres: a box's state under RK4 is as long as a bore's under Verlet.)"""
    cfg = small(shape="sphere", container=container, **{"granules.number": 3,
                                                         "run.integrator": integrator,
                                                         "run.cycles": 1})
    res = gd.simulate(cfg, progress=False)
    back = gd.load(res.to_hdf5(tmp_path / "r.h5"))
    for st in (res.final_state, back.final_state):
        assert st.xi_wall.shape == (3, slots, 3)
    np.testing.assert_array_equal(back.final_state.pack(back.info, back.config)[0],
                                  res.final_state.pack(res.info, cfg)[0])
    assert back.info["wall_slots"] == res.info["wall_slots"] == slots
    again = gd.State.unpack(*res.final_state.pack(res.info), res.info)
    assert again.xi_wall.shape == (3, slots, 3)


@pytest.mark.slow
def test_a_killed_solvers_sphere_run_is_resumed_by_python_as_it_would_have_gone(tmp_path):
    """The solver's 3-D state slots (slip vectors, a bore's three wall slots, references)
    read back and continued by Python."""
    cfg = small(shape="sphere", container="bore", distribution="uniform", spread=0.2,
                **{"run.cycles": 12, "output.granule_every": 40})
    nml = cfg.to_namelist(tmp_path / "case.nml")
    out = tmp_path / "long.h5"
    part = killed_solver_run(nml, out, samples=200)
    assert part.interrupted and 1 < len(part.t) < part.info["nsamples"]
    assert part.final_state.xi_wall.shape == (part.n, 3, 3)
    full = gd.resume(out, progress=False)
    ref = gd.simulate(cfg, progress=False)
    assert full.complete
    np.testing.assert_allclose(full.x_m, ref.x_m, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(np.asarray(full.z_d), ref.z_d, rtol=1e-12, atol=1e-18)
    np.testing.assert_array_equal(full.radius, ref.radius)
