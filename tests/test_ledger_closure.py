"""The energy ledger closes for any contact damping, and a run says when it does not.

One frictionless granule bounces on a vertically driven floor (Gamma 2.5, 10 Hz).
For every damping coefficient, from a soft dashpot to one that stops the
granule within a few microseconds, the dissipation the ledger books must be
the energy the motion lost: ``E(t) - E(0) = W_in - D`` at every sample, and per
analysed cycle the ledger's ``E_d`` equals the work of the force's fundamental
``E_d_force = pi c_eff w X_c^2`` (which is the container's work, exactly, for a
harmonic drive) less the change of stored energy.
"""

import warnings

import numpy as np
import pytest

import granudamp as gd
from granudamp.closure import LedgerWarning
from granudamp.result import CLOSURE_LIMIT


def bouncing_granule(damping_law: str, c_wall: float = -1.0, restitution: float = 0.6,
                     cycles: int = 4) -> gd.Config:
    cfg = gd.default_config()
    cfg.granules.number = 1
    cfg.granules.columns = 1
    cfg.container.width = 0.0102
    cfg.contact.mu_wall = cfg.contact.mu_granule = 0.0
    cfg.contact.damping_law = damping_law
    cfg.contact.c_wall = c_wall
    cfg.contact.restitution_wall = restitution
    cfg.excitation.drive = "container"
    cfg.primary.direction = "vertical"
    cfg.excitation.frequency = 10.0
    cfg.excitation.acceleration = 2.5 * cfg.run.gravity
    cfg.excitation.ramp_cycles = 1.0
    cfg.run.cycles = cycles
    cfg.run.settle_time = 0.05
    cfg.output.granule_every = 0
    return cfg


def assert_ledger_closes(res):
    e = res.energy
    assert res.energy_closure < CLOSURE_LIMIT and res.closure_ok
    a = gd.analyze(res, cycles=res.config.run.cycles - 1)
    assert a.energy_closure == res.energy_closure and a.closure_ok
    # the force's fundamental is the container's work (v_c is harmonic)
    assert a.E_d_force == pytest.approx(a.input_per_cycle, rel=1e-9)
    # the ledger's dissipation is that work less what the window stored
    edges = np.array(a.window)
    stored = np.diff(np.interp(edges, res.t, e["stored"]))[0] / a.cycles_used
    assert a.E_d == pytest.approx(a.E_d_force - stored, rel=CLOSURE_LIMIT)
    assert a.E_d_by_mechanism["normal_wall"] == pytest.approx(a.E_d, rel=1e-12)
    return a


@pytest.mark.parametrize("c_wall", [600.0, 6000.0, 2e4, pytest.param(6e4, marks=pytest.mark.slow)])
def test_linear_dashpot_ledger_closes_up_to_a_stiff_dashpot(c_wall):
    cfg = bouncing_granule("linear", c_wall=c_wall)   # m/c = 1.5 us at c = 2e4
    assert_ledger_closes(gd.simulate(cfg, progress=False))


@pytest.mark.parametrize("restitution", [0.6, 0.05, pytest.param(0.001, marks=pytest.mark.slow)])
def test_tsuji_dashpot_ledger_closes_down_to_a_dead_impact(restitution):
    cfg = bouncing_granule("hertz", restitution=restitution)
    assert_ledger_closes(gd.simulate(cfg, progress=False))


def test_a_step_too_coarse_for_the_dashpot_is_flagged_with_one_warning_line():
    cfg = bouncing_granule("linear", c_wall=2e4)
    info = cfg.validate()
    cfg.run.dt = 0.5 * info["dt_stable"]        # = m/c: stable, but the dashpot unresolved
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = gd.simulate(cfg, progress=False)
    ledger = [w for w in caught if "energy ledger" in str(w.message)]
    assert len(ledger) == 1 and "\n" not in str(ledger[0].message)
    assert ledger[0].category is LedgerWarning and issubclass(LedgerWarning, RuntimeWarning)
    assert res.energy_closure > 10 * CLOSURE_LIMIT and not res.closure_ok
    a = gd.analyze(res)
    assert not a.closure_ok and dict((k, v) for k, v, _ in a.table())["closure_ok"] == 0.0
    text = str(a).splitlines()
    assert text[-1].startswith("warning: the energy ledger closes only to")
    # the over-count: the ledger books more than the container put in
    assert a.E_d > a.input_per_cycle * (1 + 10 * CLOSURE_LIMIT)


def _coarse_step_case(tmp_path):
    """The namelist file of the bouncing granule at a step too coarse for its dashpot."""
    cfg = bouncing_granule("linear", c_wall=2e4)
    cfg.run.dt = 0.5 * cfg.validate()["dt_stable"]
    case = tmp_path / "coarse.nml"
    case.write_text(cfg.to_namelist_text())
    return case


def test_cli_says_an_open_ledger_once_beside_the_numbers_it_qualifies(tmp_path, capsys):
    """`granudamp run` says that the ledger does not close in one line, once: the last line
    of the analysis it prints (--figures), else, printing no analysis, a warning; `analyze`
    says it as its analysis's last line.  The Python API warns a LedgerWarning."""
    from granudamp.cli import main

    case, said = _coarse_step_case(tmp_path), "the energy ledger closes only to"
    out = tmp_path / "run.h5"
    assert main(["run", str(case), "--out", str(out), "--figures", str(tmp_path / "f")]) == 0
    shown = capsys.readouterr()
    assert (shown.out + shown.err).count(said) == 1, shown
    analysis = shown.out[shown.out.index("total_mass ="):].splitlines()
    last = max(i for i, x in enumerate(analysis) if not x.startswith("wrote "))
    assert analysis[last].startswith(f"warning: {said}")
    # no analysis printed: the warning is where it is said
    assert main(["run", str(case), "--out", str(tmp_path / "bare.h5")]) == 0
    shown = capsys.readouterr()
    assert (shown.out + shown.err).count(said) == 1
    assert f"granudamp: warning: {said}" in shown.err
    assert main(["analyze", str(out)]) == 0
    shown = capsys.readouterr()
    assert (shown.out + shown.err).count(said) == 1
    assert shown.out.rstrip("\n").splitlines()[-1].startswith(f"warning: {said}")
    # the Python API: a warning of its own category, which a filter silences
    cfg = gd.Config.from_namelist(case)
    with pytest.warns(LedgerWarning, match=said):
        gd.simulate(cfg, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", category=LedgerWarning)
        gd.simulate(cfg, progress=False)


def test_cli_says_an_open_ledger_once_when_its_analysis_fails(tmp_path, capsys, monkeypatch):
    """`granudamp run --figures` holds the ledger's warning for the analysis it prints;
    where that analysis fails, the command says the ledger's line as a warning before
    it ends, not zero times."""
    import granudamp.analysis
    from granudamp.cli import main

    case, said = _coarse_step_case(tmp_path), "the energy ledger closes only to"

    def fails(*args, **kwargs):
        raise ValueError("no whole cycle to analyse")

    monkeypatch.setattr(granudamp.analysis, "analyze", fails)
    monkeypatch.setattr(gd, "analyze", fails)
    assert main(["run", str(case), "--out", str(tmp_path / "run.h5"),
                 "--figures", str(tmp_path / "f")]) == 2
    shown = capsys.readouterr()
    assert "no whole cycle to analyse" in shown.err
    assert (shown.out + shown.err).count(said) == 1, shown
    assert f"granudamp: warning: {said}" in shown.err


def test_a_closing_run_prints_its_closure_and_no_warning():
    res = gd.simulate(bouncing_granule("linear", c_wall=600.0), progress=False)
    a = gd.analyze(res)
    rows = {k: v for k, v, _ in a.table()}
    assert 0 < rows["energy_closure"] < CLOSURE_LIMIT and rows["closure_ok"] == 1.0
    assert "warning" not in str(a)


def _frictionless_pairs_in_a_lattice(shape: str) -> gd.Config:
    """A lattice of granules (their side neighbours touching to the last bit, so that
    they touch and part from one stage of a step to the next) on a floor with friction,
    shaken horizontally for two cycles; no friction between the granules."""
    cfg = gd.default_config(total_mass=0.15 if shape == "sphere" else 0.6)
    cfg.granules.shape = shape
    if shape == "sphere":
        cfg.container.width, cfg.container.depth, cfg.granules.columns = 0.04, 0.03, 3
    else:
        cfg.granules.columns = 8
    cfg.contact.mu_granule = 0.0
    cfg.excitation.drive = "container"
    cfg.excitation.acceleration, cfg.excitation.frequency = 30.0, 25.0
    cfg.excitation.ramp_cycles = 1.0
    cfg.run.cycles = 2
    cfg.run.settle_time = 0.05
    cfg.output.granule_every = 0
    return cfg


@pytest.mark.parametrize("divisor", [11, 18])
@pytest.mark.parametrize("shape", ["sphere", "cylinder"])
def test_pairs_without_friction_book_no_friction_at_any_step(shape, divisor):
    """With mu_granule = 0 no force acts along a pair's tangent, so the pairs' friction
    entry must stay zero and the ledger close to rounding.  The slip springs of such
    contacts are capped at zero force yet grow by the slip within a step; a ledger that
    booked their energy at the rate k_t xi s (RK4's quadrature of it, switched on and off
    as the touching pairs close and open from stage to stage) books a dissipation the
    motion never loses: 0.25 of the input for the spheres at t_c/11, 2e-4 for the
    cylinders.  The energy of the springs is booked from the springs themselves."""
    cfg = _frictionless_pairs_in_a_lattice(shape)
    cfg.run.integrator = "rk4"
    cfg.run.dt = cfg.validate()["contact_time"] / divisor
    res = gd.simulate(cfg, progress=False)
    e = res.energy
    assert e["input"][-1] > 1e-5                   # the floor's friction drives the bed
    assert abs(e["friction_granule"][-1]) < 1e-9 * e["input"][-1]     # measured 2e-14
    assert res.energy_closure < 1e-8                                   # measured 5e-10
