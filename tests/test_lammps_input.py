"""The LAMMPS input of validation/lammps models granudamp's bed with the same constants."""

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import granudamp as gd

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "validation" / "lammps"))
from compare_lammps import bed_case, seeded_state  # noqa: E402
from lammps_bed import (lammps_coefficients, lammps_executable, read_cycle_energy,  # noqa: E402
                        run_lammps, write_lammps_case)


def small_bed(**changes):
    cfg = bed_case(500e-6, friction=True, cycles=3, steps_per_cycle=4000)
    cfg.granules.total_mass = 0.4
    cfg.run.settle_time = 0.05
    for k, v in changes.items():
        cfg.set(k, v)
    return cfg


def test_hertz_constants_match_through_the_effective_radius():
    cfg = small_bed()
    info = cfg.validate()
    co = lammps_coefficients(cfg, info)
    r = cfg.granules.radius
    # LAMMPS hertz: F = k_n sqrt(R_eff) delta^1.5 (R_eff = r/2 pair, r wall)
    assert co["granule"]["kn"] * math.sqrt(r / 2) == pytest.approx(info["k_granule"], rel=1e-14)
    assert co["wall"]["kn"] * math.sqrt(r) == pytest.approx(info["k_wall"], rel=1e-14)
    # both are 4/3 E_eff for one material
    assert co["granule"]["kn"] == pytest.approx(co["wall"]["kn"], rel=1e-12)
    for kind in ("granule", "wall"):
        assert co[kind]["xt"] * co[kind]["eta"] == pytest.approx(info[f"ct_{kind}"], rel=1e-14)
        assert co[kind]["kt"] == info[f"kt_{kind}"]


def test_the_input_holds_the_bed_and_the_drive(tmp_path):
    cfg = small_bed()
    info = cfg.validate()
    st = seeded_state(cfg, seed=1)
    write_lammps_case(cfg, info, st, tmp_path, cycles=3, steps_per_cycle=4000)
    script = (tmp_path / "in.bed").read_text()
    data = (tmp_path / "bed.data").read_text()
    assert f"{st.n} atoms" in data
    atoms = data.split("Atoms # sphere")[1].split("Velocities")[0].split("\n")
    xy = np.array([[float(w) for w in line.split()[4:6]] for line in atoms if line.strip()])
    np.testing.assert_allclose(xy, np.column_stack([st.z_h, st.z_v]), rtol=1e-15)
    assert "nve/sphere disc" in script and "enforce2d" in script
    assert "limit_damping" in script and "linear_history" in script
    assert f"set atom * mass {info['particle_mass']:.17g}" in script
    assert re.search(r"run 12000\b", script)
    # the pseudo-force's acceleration is granudamp's ramped a_c(t): evaluate it here
    vars_ = dict(re.findall(r'variable (\w+) equal "([^"]+)"', script))

    def value(name, t):
        expr = vars_[name]
        for other in ("tau", "R2", "R1", "R"):
            if f"v_{other}" in expr:
                expr = expr.replace(f"v_{other}", f"({value(other, t)!r})")
        expr = expr.replace("^", "**").replace("time", repr(t))
        return eval(expr, {"sin": math.sin, "cos": math.cos})   # noqa: S307 - our own text

    res = gd.simulate(cfg, st, progress=False)
    for k in (3, 50, 120, len(res.t) - 1):
        t = float(res.t[k])
        assert value("ac", t) == pytest.approx(res.xdd_m[k], rel=1e-9, abs=1e-9), t


@pytest.mark.skipif(lammps_executable() is None, reason="LAMMPS (lmp) is not installed")
def test_lammps_runs_the_bed_and_puts_in_the_same_work_as_granudamp(tmp_path):
    """A smoke run where LAMMPS is installed: one sliding row of 13 cylinders, 6 cycles
    after a one-cycle ramp; the work put in over the last four agrees within 0.2 %
    (measured: 0.01 %; the first, ramped cycles differ: each code counts the work in its
    own frame, lab or container, and they differ by the change of stored energy)."""
    cfg = small_bed(**{"contact.friction_law": "linear_history", "run.cycles": 6,
                       "excitation.ramp_cycles": 1})
    info = cfg.validate()
    st = seeded_state(cfg, seed=0)
    write_lammps_case(cfg, info, st, tmp_path, cycles=6, steps_per_cycle=4000)
    run_lammps(tmp_path)
    e_lmp = read_cycle_energy(tmp_path, 1 / 27.0)
    res = gd.simulate(cfg, st, progress=False)
    e_gd = np.diff(np.interp(np.arange(7) / 27.0, res.t, res.energy["input"]))
    assert e_lmp.size == 6
    assert e_lmp[2:].sum() == pytest.approx(e_gd[2:].sum(), rel=2e-3)
