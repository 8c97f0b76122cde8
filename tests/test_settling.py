"""Settling (docs/model.md, Sect. 5): a bed still falling when its settling time is over
says so in one line, in the Python API and in granudamp-solve, and its result file
records how much it was moving; a bed at rest does not warn."""

import subprocess
import warnings

import h5py
import numpy as np
import pytest

import granudamp as gd
from granudamp import kernel

from beds import sphere_box
from conftest import solver_path

#: the kernel's limit of a bed at rest (gd_integrate's STILL_MOVING) [-]
STILL_MOVING = 0.1


def _poured(n: int, settle_time: float) -> gd.Config:
    cfg = sphere_box(n, layers=2)
    cfg.granules.layout = "random"
    cfg.run.settle_time = settle_time
    return cfg


def _settled(cfg: gd.Config):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        state = gd.initial_state(cfg, settle=True)
    return state, [w for w in caught if "still moving" in str(w.message)]


def _ratio(cfg: gd.Config, state) -> float:
    text = cfg.to_namelist_text()
    y, _, _ = state.pack(kernel.prepare(text))
    return kernel.kinetic_ratio(text, y)


@pytest.mark.parametrize("shape, inertia_factor", [("sphere", 2 / 5), ("cylinder", 1 / 2)])
def test_the_kinetic_ratio_is_the_fall_height_over_the_radius(shape, inertia_factor):
    """Every granule falling at sqrt(2 g h) has h/r; spinning at w about its axis,
    (I w^2 / 2) / (m g r) = inertia_factor r w^2 / (2 g)."""
    cfg = _poured(12, 0.0) if shape == "sphere" else gd.default_config(0.5)
    state = gd.initial_state(cfg)
    r, g, h, w = cfg.granules.radius, cfg.run.gravity, 0.03, 40.0
    assert g == pytest.approx(9.81, rel=0.01)
    state.v_v = np.full(state.n, -np.sqrt(2 * g * h))
    assert _ratio(cfg, state) == pytest.approx(h / r, rel=1e-12)
    state.v_v = np.zeros(state.n)
    state.omega = np.full(state.n, w)
    assert _ratio(cfg, state) == pytest.approx(inertia_factor * r * w**2 / (2 * g), rel=1e-12)


def test_a_pour_settled_too_briefly_says_so_in_one_line_and_one_settled_enough_does_not():
    """40 spheres poured: after 0.02 s they are still in the air (0.02 s of free fall is
    g t^2 / (2 r) = 0.39 of kinetic energy, 4x the limit); after 0.4 s they lie still
    (below a tenth of the limit)."""
    _, caught = _settled(_poured(40, 0.02))
    assert len(caught) == 1
    line = str(caught[0].message)
    assert "\n" not in line and "run.settle_time = 0.02 s" in line
    cfg = _poured(40, 0.4)
    state, caught = _settled(cfg)
    assert caught == []
    assert _ratio(cfg, state) < 0.1 * STILL_MOVING


def test_both_front_doors_say_so_and_the_result_files_record_the_ratio(tmp_path):
    """The same pour, settled 0.02 s and shaken a quarter cycle: granudamp-solve prints
    the kernel's line once on stderr, the Python run warns with the same line, and both
    files record the kinetic ratio settling ended at, the same in both and above the
    limit (the fall's 0.39, less what the few landings took)."""
    cfg = _poured(40, 0.02)
    cfg.run.duration = 0.25 / cfg.excitation.frequency
    nml = cfg.to_namelist(tmp_path / "case.nml")
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "f.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if "still moving" in ln]
    assert len(lines) == 1 and lines[0].startswith("granudamp-solve: warning: ")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = gd.simulate(cfg, out=tmp_path / "p.h5", progress=False)
    said = [str(w.message) for w in caught if "still moving" in str(w.message)]
    assert said == ["warning: " + lines[0].removeprefix("granudamp-solve: warning: ")]
    with h5py.File(tmp_path / "f.h5") as f, h5py.File(tmp_path / "p.h5") as p:
        solver, python = (float(x.attrs["settle_kinetic_ratio"]) for x in (f, p))
    assert solver == python == res.settle_kinetic_ratio == gd.load(tmp_path / "p.h5").settle_kinetic_ratio
    assert STILL_MOVING < solver < 0.39
