"""Everything past the kernel for spheres (3-D), box and bore containers and polydisperse
beds: the result file's particles and snapshots in both writers, export, animation,
the analyses (docs/guide/spheres.md)."""

import subprocess
import sys

import h5py
import numpy as np
import pytest

import granudamp as gd
from conftest import solver_path
from granudamp import kernel

NAMES_2D = "z_h z_v theta v_h v_v omega".split()
NAMES_3D = "z_h z_v z_d v_h v_v v_d omega_h omega_v omega".split()


def small(shape="cylinder", container="box", distribution="mono", spread=0.0, mass=0.15,
          drive="container"):
    """A small bed shaken hard for two cycles, snapshots every 10 samples."""
    cfg = gd.default_config(total_mass=mass)
    cfg.granules.shape = shape
    cfg.container.shape = container
    cfg.granules.radius_distribution = distribution
    cfg.granules.radius_spread = spread
    if shape == "sphere":
        cfg.container.width = 0.04
        cfg.granules.columns = 4
    cfg.excitation.drive = drive
    cfg.excitation.acceleration = 20.0
    cfg.excitation.frequency = 25.0
    cfg.excitation.ramp_cycles = 1
    cfg.run.cycles = 2
    cfg.run.settle_time = 0.05
    cfg.output.granule_every = 10
    return cfg


CASES = {"sphere_box": dict(shape="sphere"),
         "sphere_bore": dict(shape="sphere", container="bore"),
         "sphere_lognormal": dict(shape="sphere", distribution="lognormal", spread=0.2),
         "disc_uniform": dict(distribution="uniform", spread=0.3)}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each case run once in Python (memory, then its file) and by the solver."""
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
