"""The built-in cases (granudamp.builtin): chosen by name on every front door, each what
its namelist and the docs say it is."""

import subprocess
import sys

import h5py
import pytest

import granudamp as gd
from granudamp.builtin import BUILTIN_CASES, builtin_case_path, case_path
from granudamp.errors import ConfigError

#: a sphere sweep small enough for the suite: a few balls, a short settle, two cycles
TINY = ["--set", "run.cycles=2", "--set", "run.settle_time=0.02",
        "--set", "excitation.ramp_cycles=1", "--fixed-length", "--analysis-cycles", "1"]


def builtin_case(name, mass):
    return gd.builtin_case(name, total_mass=mass)


def test_the_paper_case_is_the_default_config():
    assert builtin_case("paper", 3.0).to_dict() == gd.default_config(3.0).to_dict()
    assert case_path(None) == builtin_case_path("paper")


def test_the_sphere_case_is_the_papers_primary_carrying_half_inch_steel_balls():
    """M, K, C the paper's; balls of 12.7 mm, 8.42 g, poured (a random bed); 16 x 4 a
    layer in the box, so 1 kg and 7 kg are 119 and 831 balls, 2 and 13 layers' worth;
    RK4; the same base drive."""
    paper, cfg = builtin_case("paper", 1.0), builtin_case("spheres", 1.0)
    assert (cfg.primary.mass, cfg.primary.stiffness, cfg.primary.damping) == (
        paper.primary.mass, paper.primary.stiffness, paper.primary.damping)
    assert cfg.to_dict()["excitation"] == paper.to_dict()["excitation"]
    assert cfg.granules.shape == "sphere" and cfg.run.integrator == "rk4"
    assert cfg.granules.layout == "random"
    info = cfg.validate()
    assert info["dimension"] == 3
    assert info["particle_mass"] == pytest.approx(7850 * 4 / 3 * 3.141592653589793
                                                  * 0.00635 ** 3, rel=1e-12)
    assert info["particle_mass"] == pytest.approx(8.42e-3, abs=5e-6)
    assert (info["number"], info["columns"]) == (119, 16)
    cfg.granules.total_mass = 7.0
    info = cfg.validate()
    assert info["number"] == 831
    # a layer of 16 x 4 balls fits the box with 1 mm to spare either way
    d = 2 * cfg.granules.radius
    assert cfg.container.width - 16 * d == pytest.approx(1e-3, abs=1e-9)
    assert cfg.container.depth - 4 * d == pytest.approx(1e-3, abs=1e-9)


@pytest.mark.parametrize("mass", [1.0, 4.0, 7.0])
def test_the_sphere_cases_step_is_what_its_namelist_says_at_every_mass_of_the_sweep(mass):
    """run.dt is t_c/5.3 to t_c/5.4 at the automatic step's impact speed over the sweep
    (t_c falls as the heavier charge lowers the drive frequency), coarser than the
    automatic step and 0.58 of the stable step, the slip springs' limit."""
    cfg = builtin_case("spheres", mass)
    info = cfg.validate()
    assert 5.29 <= info["contact_time"] / cfg.run.dt <= 5.45
    assert info["dt"] == cfg.run.dt == pytest.approx(0.58 * info["dt_stable"], rel=0.01)
    cfg.run.dt = 0.0
    assert cfg.validate()["dt"] < 0.7 * info["dt"]


def test_a_name_that_is_neither_a_file_nor_a_built_in_case_is_refused_listing_them(tmp_path):
    with pytest.raises(ConfigError, match="'sphere'.*paper, spheres"):
        case_path("sphere")
    proc = subprocess.run([sys.executable, "-m", "granudamp", "sweep", "--case", "sphere",
                           "--out", str(tmp_path / "s.h5")], capture_output=True, text=True,
                          cwd=tmp_path)
    assert proc.returncode == 2
    assert "'sphere'" in proc.stderr and "paper, spheres" in proc.stderr
    assert not (tmp_path / "s.h5").exists()


def test_a_file_of_a_built_in_name_is_the_users_file(tmp_path, monkeypatch):
    mine = tmp_path / "spheres"
    gd.default_config(0.5).to_namelist(mine)
    monkeypatch.chdir(tmp_path)
    assert case_path("spheres") == mine.relative_to(tmp_path)
    assert gd.Config.from_namelist(case_path("spheres")).granules.shape == "cylinder"


def test_a_directory_of_a_built_in_name_does_not_hide_the_built_in_case(tmp_path,
                                                                         monkeypatch):
    (tmp_path / "spheres").mkdir()
    monkeypatch.chdir(tmp_path)
    assert case_path("spheres") == builtin_case_path("spheres")


def test_cases_lists_every_built_in_case_with_a_file_that_exists():
    proc = subprocess.run([sys.executable, "-m", "granudamp", "cases"], capture_output=True,
                          text=True, check=True)
    for name in BUILTIN_CASES:
        assert name in proc.stdout
        assert builtin_case_path(name).is_file()
        assert str(builtin_case_path(name)) in proc.stdout


def test_the_sphere_sweep_runs_from_its_name_with_the_sweeps_figures(tmp_path):
    out = tmp_path / "spheres.h5"
    proc = subprocess.run([sys.executable, "-m", "granudamp", "sweep", "--case", "spheres",
                           "--masses", "0.05", "0.1", "--workers", "1", "--out", str(out),
                           "--figures", str(tmp_path / "figs"), *TINY],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    res = gd.load_sweep(out)
    assert len(res.names) == 2
    with h5py.File(out) as f:
        base = gd.Config.from_namelist_text(f.attrs["base_namelist"])
    assert base.granules.shape == "sphere" and base.granules.radius == 0.00635
    figures = sorted((tmp_path / "figs").iterdir())
    assert figures and all(p.stat().st_size > 0 for p in figures)


def test_run_takes_the_case_as_case_option_too(tmp_path, monkeypatch):
    from granudamp.cli import main

    seen = []

    def capture(cfg, **kwargs):
        seen.append(cfg.granules.shape)
        raise KeyboardInterrupt
    monkeypatch.setattr(gd, "simulate", capture)
    assert main(["run", "--case", "spheres", "--out", str(tmp_path / "r.h5")]) == 130
    assert seen == ["sphere"]


def test_run_refuses_a_case_given_both_ways_naming_both(capsys):
    from granudamp.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["run", "paper", "--case", "spheres"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "CASE 'paper'" in err and "--case 'spheres'" in err
