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
                        read_last_thermo, read_timing, run_lammps, write_lammps_case,
                        write_lammps_wiggle_case)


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


def test_the_wiggle_input_moves_the_walls_and_measures_the_energy_only_when_asked(tmp_path):
    cfg = small_bed()
    info = cfg.validate()
    st = seeded_state(cfg, seed=1)
    w = info["omega"]
    amp, period = cfg.excitation.acceleration / w**2, 2 * math.pi / w
    assert amp == pytest.approx(500e-6, rel=1e-12)
    for energy in (False, True):
        write_lammps_wiggle_case(cfg, info, st, tmp_path, cycles=3, steps_per_cycle=4000,
                                 energy=energy)
        script = (tmp_path / "in.bed").read_text()
        walls = [line for line in script.splitlines() if "wall/gran" in line]
        assert len(walls) == 2
        for line, plane in zip(walls, ("xplane 0.0 ", "yplane 0.0 NULL")):
            assert plane in line
            x, a, T = line.split("wiggle")[1].split()
            assert x == "x" and float(a) == pytest.approx(amp, rel=1e-15)
            assert float(T) == pytest.approx(period, rel=1e-15)
        assert "addforce" not in script and re.search(r"run 12000\b", script)
        assert re.search(r"^thermo 4000$", script, re.M)
        assert ("ave/time" in script) == energy and ("vcm(all,x)" in script) == energy
        if energy:   # P = -a_c M v_cm,x with a_c = A w^2 cos(w t), the walls' acceleration
            expr = re.search(r'variable P equal "([^"]+)"', script).group(1)
            a_c = float(expr.split("*cos(")[0].lstrip("-"))
            assert a_c == pytest.approx(amp * w**2, rel=1e-15)
            assert expr.split("*vcm")[0].endswith(f"{st.n * info['particle_mass']:.17g}")


@pytest.mark.slow
@pytest.mark.skipif(lammps_executable() is None, reason="LAMMPS (lmp) is not installed")
def test_wiggled_walls_put_in_the_container_frame_work_to_first_order_in_dt(tmp_path):
    """The sliding row of 13 cylinders in steady state: the walls moved by wiggle (lab
    frame) put in the work of the pseudo-force input (the container's frame), and of
    granudamp, within 0.3 % at T/4000, converging as dt (measured: -0.17 % at T/4000,
    -0.09 % at T/8000: LAMMPS's forces see the granules' half-step velocities against
    the walls' velocity at the step's end); the timed run (no power) and the energy run
    follow the same trajectory to the last digit."""
    cfg = small_bed(**{"contact.friction_law": "linear_history", "run.cycles": 4,
                       "excitation.ramp_cycles": 1})
    info = cfg.validate()
    st = seeded_state(cfg, seed=0)
    write_lammps_case(cfg, info, st, tmp_path / "frame", cycles=4, steps_per_cycle=4000)
    run_lammps(tmp_path / "frame")
    ref = read_cycle_energy(tmp_path / "frame", 1 / 27.0)[-1]
    off = {}
    for n in (4000, 8000):
        d = tmp_path / f"wiggle{n}"
        write_lammps_wiggle_case(cfg, info, st, d, cycles=4, steps_per_cycle=n, energy=True)
        run_lammps(d)
        e = read_cycle_energy(d, 1 / 27.0)
        assert e.size == 4 and e[-1] == pytest.approx(e[-2], rel=1e-5)   # steady
        off[n] = e[-1] / ref - 1
    assert abs(off[4000]) < 3e-3
    assert abs(off[8000]) == pytest.approx(abs(off[4000]) / 2, rel=0.25)
    res = gd.simulate(cfg, st, progress=False)
    e_gd = np.diff(np.interp(np.arange(5) / 27.0, res.t, res.energy["input"]))
    assert e_gd[-1] == pytest.approx(ref, rel=1e-3)
    timed = tmp_path / "timed"
    write_lammps_wiggle_case(cfg, info, st, timed, cycles=4, steps_per_cycle=4000)
    run_lammps(timed)
    assert read_last_thermo(timed) == read_last_thermo(tmp_path / "wiggle4000")
    t = read_timing(timed)
    assert t["Pair"] > 0 and sum(t[k] for k in ("Pair", "Neigh", "Comm", "Output", "Modify",
                                                 "Other")) == pytest.approx(t["Loop"], rel=0.05)
