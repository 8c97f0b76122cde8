"""What a new user hit, each fixed and held by a test (issue 7, item 5, a-g)."""

import subprocess
import time

import numpy as np
import pytest

import granudamp as gd
from conftest import single_granule_case, solver_path


def test_a_run_ends_at_its_configured_duration_with_sampling_that_fits_it():
    # one granule on an immovable, very slow primary (period 2 pi sqrt(1e7) = 19,900 s)
    cfg = single_granule_case(**{"primary.mass": 1e7, "primary.stiffness": 1.0,
                                 "excitation.frequency": 0.0, "run.duration": 0.4})
    res = gd.simulate(cfg, progress=False)
    assert res.t[-1] == pytest.approx(0.4, abs=res.info["dt"])
    assert 90 <= len(res.t) <= 110            # about 100 samples over the run, not 2
    # a run of whole cycles ends on the last cycle, to the step
    cyc = gd.default_config(total_mass=0.2)
    cyc.run.cycles, cyc.run.settle_time = 3, 0.0
    r = gd.simulate(cyc, progress=False)
    assert r.t[-1] == pytest.approx(3 / r.info["frequency"], abs=r.info["dt"])


def test_lists_and_ranges_are_given_the_argparse_way(capsys):
    from granudamp.cli import _flatten, _parser

    a = _parser().parse_args(["sweep", "--masses", "1", "2", "3", "--accelerations", "0.5:1.5:0.5",
                              "--frequencies", "20", "25:27:1"])
    assert _flatten(a.masses) == [1.0, 2.0, 3.0]
    assert _flatten(a.accelerations) == [0.5, 1.0, 1.5]
    assert _flatten(a.frequencies) == [20.0, 25.0, 26.0, 27.0]
    assert _flatten(_parser().parse_args(["sweep", "--masses", "1:7:0.5"]).masses) == list(
        np.arange(1, 7.01, 0.5))
    with pytest.raises(SystemExit) as exc:
        _parser().parse_args(["sweep", "--masses", "1:7:-1"])
    assert exc.value.code == 2 and "START:STOP:STEP" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:      # downward: the range the other way round
        _parser().parse_args(["frf", "--frequencies", "31:24:0.5"])
    said = capsys.readouterr().err
    assert exc.value.code == 2 and "give 24:31:0.5" in said and "--direction down" in said


def test_a_file_without_a_namelist_group_is_refused_by_both_front_doors(tmp_path):
    junk = tmp_path / "junk.nml"
    junk.write_bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    prose = tmp_path / "prose.nml"
    prose.write_text("mass = 20\nthis is not a namelist\n")
    for path in (junk, prose):
        proc = subprocess.run([solver_path(), str(path), str(tmp_path / "x.h5")],
                              capture_output=True, text=True, errors="replace")
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and "error" in proc.stderr
        assert not (tmp_path / "x.h5").exists()
        with pytest.raises(gd.ConfigError):
            gd.Config.from_namelist(path)
    assert "no namelist group" in subprocess.run(
        [solver_path(), str(prose)], capture_output=True, text=True).stderr


@pytest.mark.parametrize("group,field", [("total_mass = 1e9", "granules.total_mass"),
                                          ("number = 100000000", "granules.number")])
def test_a_case_that_cannot_fit_in_memory_gets_one_line_before_it_starts(tmp_path, group, field):
    nml = tmp_path / "big.nml"
    nml.write_text(f"&granules {group} /\n")
    t0 = time.perf_counter()
    proc = subprocess.run([solver_path(), str(nml)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert time.perf_counter() - t0 < 20
    assert proc.stderr.count("\n") == 1 and field in proc.stderr and "memory" in proc.stderr
    with pytest.raises(gd.ConfigError, match=field.replace(".", r"\.")):
        gd.simulate(gd.Config.from_namelist(nml), progress=False)


def test_a_run_says_what_it_is_about_to_do_before_it_starts(tmp_path):
    cfg = gd.default_config(total_mass=1.0)
    cfg.primary.stiffness = 3.8e-4                    # natural period of 2,800 s
    plan = cfg.plan()
    for word in ("32 granules", "RK4 steps", "samples", "estimated wall time", "days"):
        assert word in plan, plan
    nml = cfg.to_namelist(tmp_path / "slow.nml")
    proc = subprocess.Popen([solver_path(), str(nml), str(tmp_path / "s.h5")],
                            stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stderr.readline()           # before any step is taken
    finally:
        proc.kill()
        proc.wait()
    assert first.startswith("granudamp-solve: 32 granules") and "estimated wall time" in first


def test_a_misspelt_attribute_raises_naming_the_allowed_fields():
    cfg = gd.default_config()
    with pytest.raises(gd.ConfigError, match=r"unknown name 'raduis' in namelist group "
                                             r"&granules \(allowed: number, total_mass, radius"):
        cfg.granules.raduis = 0.01
    with pytest.raises(AttributeError):              # it is an AttributeError as well
        cfg.run.cycels = 3
    with pytest.raises(gd.ConfigError, match="&config|allowed: primary"):
        cfg.primery = None
    cfg.granules.radius = 0.004                      # real fields still set
    assert cfg.granules.radius == 0.004


def test_a_settled_bed_is_static_hertz_and_stays_quiet():
    cfg = gd.default_config(total_mass=2.0)          # 65 granules: 20 columns of 3 or 4
    info = cfg.validate()
    st = gd.initial_state(cfg, settle=True)
    m_p, g, k = info["particle_mass"], cfg.run.gravity, info["k_wall"]
    bottom = np.argsort(st.z_v)[:20]
    x0 = st.z_h[bottom]
    column = [np.sum(np.abs(st.z_h - x) < 0.5 * cfg.granules.radius) for x in x0]
    static = (np.array(column) * m_p * g / k) ** (2 / 3)      # Hertz under the column's weight
    overlap = cfg.granules.radius - st.z_v[bottom]
    np.testing.assert_allclose(overlap, static, rtol=3e-3)
    # 10 ms more at rest: the kinetic energy stays below the settling tolerance throughout
    quiet = cfg.copy()
    quiet.excitation.base_acceleration = 0.0
    quiet.run.duration, quiet.run.output_every = 0.01, 20
    res = gd.simulate(quiet, st, progress=False)
    ke = res.energy["kinetic_translation"] + res.energy["kinetic_rotation"]
    tol = 1e-8 * info["number"] * m_p * g * cfg.granules.radius
    assert ke.max() < tol, ke.max() / tol


def test_the_solver_reads_a_case_from_a_pipe(tmp_path):
    text = "&granules total_mass = 0.1 /\n&run cycles = 1, settle_time = 0.002 /"   # no final newline
    proc = subprocess.run([solver_path(), "/dev/stdin", str(tmp_path / "p.h5")], input=text,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    res = gd.load(tmp_path / "p.h5")
    assert res.info["number"] == 3 and res.complete
    assert gd.Config.from_namelist_text(res.namelist).run.settle_time == 0.002
