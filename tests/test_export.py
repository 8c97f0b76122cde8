"""Results for viewers: XDMF read back by VTK's reader, a LAMMPS dump, an animation."""

import subprocess
import sys

import numpy as np
import pytest

import granudamp as gd


@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    cfg = gd.default_config(total_mass=0.6)
    cfg.run.cycles = 2
    cfg.run.settle_time = 0.02
    cfg.excitation.acceleration = 5.0
    cfg.output.granule_every = 20
    res = gd.simulate(cfg, progress=False)
    path = tmp_path_factory.mktemp("export") / "run.h5"
    res.to_hdf5(path)
    return path, res


def test_the_xdmf_file_is_read_back_by_vtks_reader_as_the_result(result_file):
    vtk_xdmf = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline

    path, res = result_file
    proc = subprocess.run([sys.executable, "-m", "granudamp", "export", str(path), "--format",
                           "xdmf"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    xdmf = path.with_suffix(".xdmf")
    # it points into the HDF5 file: a snapshot costs the same for any number of granules
    assert xdmf.stat().st_size < 40 * res.n + 2500 * res.z_h.shape[0]
    reader = vtk_xdmf.vtkXdmfReader()
    reader.SetFileName(str(xdmf))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    np.testing.assert_allclose(times, res.granule_t, rtol=1e-15)
    for k in (0, 4, len(times) - 1):
        reader.UpdateTimeStep(times[k])
        blocks = reader.GetOutputDataObject(0)
        bed, box = blocks.GetBlock(0), blocks.GetBlock(1)
        pts = vtk_to_numpy(bed.GetPoints().GetData())
        np.testing.assert_array_equal(pts[:, 0], res.z_h[k])
        np.testing.assert_array_equal(pts[:, 1], res.z_v[k])
        data = bed.GetPointData()
        v = vtk_to_numpy(data.GetArray("velocity"))
        np.testing.assert_array_equal(v[:, 0], res.v_h[k])
        np.testing.assert_array_equal(v[:, 1], res.v_v[k])
        np.testing.assert_array_equal(vtk_to_numpy(data.GetArray("omega")), res.omega[k])
        np.testing.assert_array_equal(vtk_to_numpy(data.GetArray("radius")),
                                      res.config.granules.radius)
        walls = vtk_to_numpy(box.GetPoints().GetData())
        x_m = res.x_m[res.granule_index[k]]
        assert walls[:, 0].min() == pytest.approx(x_m, abs=1e-15)
        assert walls[:, 0].max() == pytest.approx(x_m + res.config.container.width, abs=1e-15)


def test_the_lammps_dump_has_the_lammps_layout(result_file):
    path, res = result_file
    from granudamp.export import export_lammps_dump

    dump = export_lammps_dump(path)
    lines = dump.read_text().splitlines()
    n, nsnap = res.n, res.z_h.shape[0]
    assert lines.count("ITEM: TIMESTEP") == nsnap
    assert lines[0] == "ITEM: TIMESTEP" and lines[2] == "ITEM: NUMBER OF ATOMS"
    assert lines[3] == str(n) and lines[4] == "ITEM: BOX BOUNDS ff ff pp"
    assert lines[8] == "ITEM: ATOMS id type x y z vx vy vz radius omegaz"
    frame = len(lines) // nsnap
    assert frame == 9 + n
    k = 3
    atoms = np.array([[float(w) for w in line.split()] for line in
                      lines[k * frame + 9:(k + 1) * frame]])
    np.testing.assert_array_equal(atoms[:, 0], np.arange(1, n + 1))
    np.testing.assert_allclose(atoms[:, 2], res.z_h[k], rtol=1e-9)
    np.testing.assert_allclose(atoms[:, 3], res.z_v[k], rtol=1e-9)
    np.testing.assert_allclose(atoms[:, 9], res.omega[k], rtol=1e-9, atol=1e-300)
    assert int(lines[k * frame + 1]) == round(res.granule_t[k] / res.info["dt"])


@pytest.mark.slow
def test_an_animation_has_a_frame_per_snapshot(result_file, tmp_path):
    from PIL import Image

    path, res = result_file
    proc = subprocess.run([sys.executable, "-m", "granudamp", "animate", str(path), "--out",
                           str(tmp_path / "bed.gif"), "--color", "spin"], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr
    with Image.open(tmp_path / "bed.gif") as im:
        assert im.n_frames == res.z_h.shape[0]


@pytest.mark.slow
def test_a_result_without_snapshots_is_refused_in_one_line(tmp_path):
    cfg = gd.default_config(total_mass=0.3)
    cfg.run.cycles = 1
    cfg.output.granule_every = 0
    gd.simulate(cfg, progress=False).to_hdf5(tmp_path / "none.h5")
    for cmd in (["export", str(tmp_path / "none.h5")], ["animate", str(tmp_path / "none.h5")]):
        proc = subprocess.run([sys.executable, "-m", "granudamp", *cmd], capture_output=True,
                              text=True)
        assert proc.returncode == 2 and "granule_every" in proc.stderr
