"""Result files sized for people: a few granule snapshots a cycle, deflated, checksummed,
and a plan that says how large the file will be."""

import re
import subprocess
import sys

import h5py
import numpy as np
import pytest

import granudamp as gd
from conftest import solver_path


def small_case(total_mass=5.0, cycles=4):
    cfg = gd.default_config(total_mass=total_mass)
    cfg.run.cycles = cycles
    cfg.run.settle_time = 0.03
    return cfg


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One small default-sampled case of 162 granules, written by both writers."""
    d = tmp_path_factory.mktemp("files")
    cfg = small_case(cycles=3)
    python = d / "python.h5"
    gd.simulate(cfg, progress=False, out=python)
    solver = d / "solver.h5"
    subprocess.run([solver_path(), str(cfg.to_namelist(d / "case.nml")), str(solver)],
                   check=True, capture_output=True)
    return cfg, {"python": python, "solver": solver}


def test_the_default_keeps_about_8_granule_snapshots_a_cycle(runs):
    cfg, files = runs
    info = cfg.validate()
    samples_per_cycle = 1 / (info["frequency"] * info["dt"] * info["output_every"])
    assert 6 <= samples_per_cycle / info["granule_every"] <= 10
    for path in files.values():
        res = gd.load(path)
        assert res.z_h.shape == (info["granule_samples"], res.n)
        np.testing.assert_array_equal(res.granule_index,
                                      np.arange(0, len(res.t), info["granule_every"]))


@pytest.mark.parametrize("writer", ["python", "solver"])
def test_both_writers_deflate_the_snapshots_and_checksum_every_array(runs, writer):
    _, files = runs
    with h5py.File(files[writer], "r") as f:
        for k in gd.kernel.GRANULE:
            d = f["granules"][k]
            assert (d.compression, d.shuffle, d.fletcher32) == ("gzip", True, True), k
            assert d.chunks == (1, d.shape[1]) and d.maxshape == (None, d.shape[1])
        for k in ("series/x_m", "energy/input", "state/y", "state/pairs"):
            assert f[k].fletcher32, k
        stored = sum(f["granules"][k].id.get_storage_size() for k in gd.kernel.GRANULE)
        raw = sum(f["granules"][k].size * 8 for k in gd.kernel.GRANULE)
        assert stored < 0.95 * raw


@pytest.mark.parametrize("writer", ["python", "solver"])
def test_a_flipped_bit_in_the_series_is_an_error_naming_the_file(runs, tmp_path, writer):
    _, files = runs
    path = tmp_path / f"{writer}.h5"
    path.write_bytes(files[writer].read_bytes())
    before = gd.load(path).x_m
    with h5py.File(path, "r") as f:
        chunk = f["series/x_m"].id.get_chunk_info(0)
    with open(path, "r+b") as fh:                 # one bit in the middle of the first chunk
        fh.seek(chunk.byte_offset + chunk.size // 2)
        byte = fh.read(1)[0]
        fh.seek(-1, 1)
        fh.write(bytes([byte ^ 0x08]))
    with pytest.raises(OSError, match=re.escape(str(path)) + " is damaged: /series/x_m"):
        gd.load(path)
    proc = subprocess.run([sys.executable, "-m", "granudamp", "analyze", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and str(path) in proc.stderr, proc.stderr
    assert len(before) > 100                     # (a file that was read whole before)


def test_a_flipped_bit_in_a_snapshot_is_an_error_naming_the_file(runs, tmp_path):
    _, files = runs
    path = tmp_path / "snap.h5"
    path.write_bytes(files["python"].read_bytes())
    with h5py.File(path, "r") as f:
        chunk = f["granules/omega"].id.get_chunk_info(1)
    with open(path, "r+b") as fh:
        fh.seek(chunk.byte_offset + chunk.size // 2)
        byte = fh.read(1)[0]
        fh.seek(-1, 1)
        fh.write(bytes([byte ^ 0x01]))
    res = gd.load(path)
    np.asarray(res.z_h)                          # the other arrays read as written
    with pytest.raises(OSError, match=re.escape(str(path)) + " is damaged: granules/omega"):
        np.asarray(res.omega)


@pytest.mark.parametrize("total_mass, cycles, every", [
    pytest.param(5.0, 4, -1, marks=pytest.mark.slow), (1.0, 4, -1), (0.3, 2, -1),
    pytest.param(5.0, 3, 1, marks=pytest.mark.slow)])
def test_the_plan_states_the_file_size_within_a_factor_of_two(tmp_path, total_mass, cycles,
                                                              every):
    cfg = small_case(total_mass, cycles)
    cfg.output.granule_every = every
    estimate = cfg.validate()["file_size_estimate"]
    stated = re.search(r"result file about ([\d.]+) (kB|MB)", cfg.plan())
    assert stated, cfg.plan()
    assert float(stated[1]) * {"kB": 1e3, "MB": 1e6}[stated[2]] == pytest.approx(estimate,
                                                                              rel=0.05)
    gd.simulate(cfg, progress=False, out=tmp_path / "run.h5")
    subprocess.run([solver_path(), str(cfg.to_namelist(tmp_path / "case.nml")),
                    str(tmp_path / "solver.h5")], check=True, capture_output=True)
    for name in ("run.h5", "solver.h5"):
        size = (tmp_path / name).stat().st_size
        assert 0.5 < estimate / size < 2.0, (name, estimate, size)
