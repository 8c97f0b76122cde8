"""Frequency response: stepped sine of the coupled system, and its prediction from a map."""

import subprocess
import sys

import h5py
import numpy as np
import pytest

import granudamp as gd
from granudamp.frf import FREE_DECAY_TIMES, frf, transient_left, wait_needed
from granudamp.frffile import closed_form_amplitude, load_frf
from granudamp.prediction import predict
from granudamp.sweepfile import DRIVE_SUMMARY_COLUMNS

EMPTY = {"primary.damping": 377.0, "run.settle_time": 0.0}   # 5 %: steady within a few cycles
FREQS = [26.0, 29.0, 30.0, 31.0, 34.0]


def test_an_empty_container_follows_the_closed_form_stepped_up_and_down(tmp_path):
    res = frf(frequencies=FREQS, masses=[0.0], direction="both", out=tmp_path / "f.h5",
              figures=tmp_path / "fig", overrides=EMPTY, cycles=30, max_cycles=120,
              workers=2, progress=False)
    s, ways = res.summary, np.array(res.direction)
    assert sorted(ways) == ["down"] * 5 + ["up"] * 5
    p = res.base.primary
    X = closed_form_amplitude(p.mass, p.stiffness, p.damping, 1.0, s["frequency"])
    np.testing.assert_allclose(s["X"], X, rtol=0.01)
    np.testing.assert_allclose(s["m_eq"], 0.0, atol=1e-3 * p.mass)
    np.testing.assert_allclose(s["xi"], p.damping / (2 * np.sqrt(p.mass * p.stiffness)),
                               rtol=0.01)
    up = s["frequency"][ways == "up"]
    assert np.all(np.diff(up) > 0) and np.all(np.diff(s["frequency"][ways == "down"]) < 0)
    assert (tmp_path / "fig" / "frf.png").stat().st_size > 10_000
    again = frf(frequencies=FREQS, masses=[0.0], direction="both", out=tmp_path / "f.h5",
                overrides=EMPTY, cycles=30, max_cycles=120, progress=False)
    assert again.computed == 0


LIGHT = {"primary.damping": 37.7, "run.settle_time": 0.0}   # 0.5 %: decay time 32 cycles


def test_the_empty_container_stepped_through_resonance_meets_the_closed_form_at_every_step(
        tmp_path):
    """24 to 34 Hz and back in 2 Hz steps through the resonance (29.99 Hz, 0.5 %): the
    free response of each step decays by e only every 32 cycles and beats against the
    drive slower than any window, so a step is analysed only once what is left of it is
    below the step's error: every X within 1e-3 of the base-excited oscillator's closed
    form, and within two of its own errors (not 23, as when a window started after a
    fixed fraction of the precision)."""
    fr = [24.0, 26.0, 28.0, 30.0, 32.0, 34.0]
    res = frf(frequencies=fr, masses=[0.0], direction="both", out=tmp_path / "l.h5",
              overrides=LIGHT, cycles=10, workers=2, progress=False)
    s, p = res.summary, res.base.primary
    X = closed_form_amplitude(p.mass, p.stiffness, p.damping, 1.0, s["frequency"])
    assert np.all(s["steady"]) and res.reasons == [""] * 12
    np.testing.assert_allclose(s["X"], X, rtol=1e-3)
    assert np.all(np.abs(s["X"] - X) <= 2 * s["X_error"])
    # what is left of the free response is below the error reported, and the wait was
    # several decay times (1/(zeta w_n) = 32 cycles) at every step after the first
    assert np.all(s["X_transient"] <= s["X_error"])
    assert np.all((s["cycles_run"] - s["cycles_used"])[1:] >= 3 * 31)


def test_a_step_cut_short_by_max_cycles_says_it_is_not_steady_and_why(tmp_path):
    """40 cycles are a decay time and a quarter: the steps say they are not steady, and
    the error they report covers what is left of the free response."""
    res = frf(frequencies=[28.0, 30.0], masses=[0.0], out=tmp_path / "s.h5", overrides=LIGHT,
              cycles=10, max_cycles=40, workers=1, progress=False)
    s, p = res.summary, res.base.primary
    assert not np.any(s["steady"])
    assert all("free response of the step change has not decayed" in r for r in res.reasons)
    X = closed_form_amplitude(p.mass, p.stiffness, p.damping, 1.0, s["frequency"])
    assert np.all(np.abs(s["X"] - X) > 0.01 * X)          # far off: the transient is there
    assert np.all(np.abs(s["X"] - X) <= s["X_error"])      # and the error says so
    assert np.all(s["X_error"] == s["X_transient"])
    proc = subprocess.run([sys.executable, "-m", "granudamp", "frf", "--masses", "0",
                           "--frequencies", "28", "30", "--max-cycles", "40", "--cycles", "10",
                           "--set", "run.settle_time=0", "--out", str(tmp_path / "cli.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count("not steady: up") == 2 and "waited of the" in proc.stdout


def test_the_wait_for_a_free_response_is_the_one_that_leaves_the_target():
    """A free response B exp(-k/tau) (k in cycles from the step's first) leaves B r in a
    window of N cycles from cycle w, r = exp(-w/tau) (1 - exp(-N/tau))/(N (1 - exp(-1/tau))),
    and makes the first cycle less the window's mean D = B (1 - r) when it does not turn:
    the bound D r/(1 - r) is then B r exactly, and the wait computed for a target leaves
    that target."""
    B, tau, N = 3e-3, 31.8, 10
    r = np.exp(-200 / tau) * (1 - np.exp(-N / tau)) / (N * (1 - np.exp(-1 / tau)))
    assert transient_left(B * (1 - r), tau, 200, N) == pytest.approx(B * r, rel=1e-12)
    D = 2.9e-3
    w = wait_needed(D, tau, N, 2.8e-7)
    assert transient_left(D, tau, w, N) == pytest.approx(2.8e-7, rel=1e-9)
    # at least FREE_DECAY_TIMES decay times; nothing is known without damping
    assert wait_needed(D, 2.0, N, 1.0) == FREE_DECAY_TIMES * 2.0
    assert wait_needed(D, np.inf, N, 1e-9) == np.inf
    assert transient_left(D, np.inf, 500, N) == np.inf


def test_a_chain_carries_its_bed_from_step_to_step_and_resumes_where_it_stopped(tmp_path):
    """Each step starts from the bed the previous one left (not a fresh grid), and a file
    holding the first steps resumes with the rest only."""
    over = {"run.settle_time": 0.02, "excitation.acceleration": 3.0}
    kw = dict(masses=[0.3], out=tmp_path / "c.h5", overrides=over, cycles=4, precision=None,
              progress=False, workers=1)
    frf(frequencies=[28.0, 30.0], **kw)
    with h5py.File(tmp_path / "c.h5") as f:
        steps = f["chains/m0.3kg_up/steps"]
        y0 = steps["0/state/y"][()]
        assert sorted(steps) == ["0", "1"]
    more = frf(frequencies=[28.0, 30.0, 32.0], **kw)
    assert more.computed == 1
    # a settled grid has every granule at rest; the bed after a driven step does not
    cfg = gd.default_config(total_mass=0.3)
    st = gd.State.unpack(y0, np.zeros((2, 0), dtype=np.int32), 0, cfg.validate())
    assert np.abs(st.v_h).max() > 1e-6


def test_a_file_is_resumed_only_along_the_frequencies_its_chains_were_stepped_through(
        tmp_path):
    """A file holding 28 and 30 Hz, asked for 28 and 29 Hz: its step at 30 Hz would stand
    for 29 Hz, unasked and uncomputed; refused, with the frequencies held, exit status 2,
    the file as it was."""
    kw = dict(masses=[0.0], out=tmp_path / "c.h5", overrides={"run.settle_time": 0.0},
              cycles=3, precision=None, progress=False, workers=1)
    frf(frequencies=[28.0, 30.0], **kw)
    before = (tmp_path / "c.h5").read_bytes()
    with pytest.raises(gd.ConfigError, match=r"stepped through 28, 30 Hz.*28, 29 Hz"):
        frf(frequencies=[28.0, 29.0], **kw)
    with pytest.raises(gd.ConfigError, match="do not continue it"):
        frf(frequencies=[27.0, 28.0, 30.0], **kw)
    assert (tmp_path / "c.h5").read_bytes() == before

    def cli(*freqs):
        return subprocess.run([sys.executable, "-m", "granudamp", "frf", "--masses", "0",
                               "--frequencies", *freqs, "--cycles", "3", "--max-cycles", "3",
                               "--workers", "1", "--set", "run.settle_time=0",
                               "--out", str(tmp_path / "cli.h5")], capture_output=True,
                              text=True)
    assert cli("28", "30").returncode == 0
    proc = cli("28", "29")
    assert proc.returncode == 2 and "28, 30 Hz" in proc.stderr, proc.stderr
    # the frequencies held, and fewer of them, are the file as it is
    again = frf(frequencies=[28.0], **kw)
    assert again.computed == 0


def test_frf_refuses_a_container_drive_and_a_bad_direction(tmp_path):
    with pytest.raises(gd.ConfigError, match="drive"):
        frf(frequencies=[30.0], out=tmp_path / "x.h5", progress=False,
            overrides={"excitation.drive": "container"})
    with pytest.raises(gd.ConfigError, match="direction"):
        frf(frequencies=[30.0], direction="sideways", out=tmp_path / "x.h5", progress=False)
    proc = subprocess.run([sys.executable, "-m", "granudamp", "frf", "--frequencies", "-3",
                           "--out", str(tmp_path / "y.h5")], capture_output=True, text=True)
    assert proc.returncode == 2 and "frequency" in proc.stderr


def write_map(path, A, f, m_eff, c_eff, total_mass, m_eff_error=0.0, c_eff_error=0.0):
    """A sweep file of a container drive with the given m_eff(A, f), c_eff(A, f) grids
    and standard errors."""
    cfg = gd.default_config()
    cfg.excitation.drive = "container"
    AA, FF = np.meshgrid(A, f, indexing="ij")
    n = AA.size
    cols = {k: np.zeros(n) for k in DRIVE_SUMMARY_COLUMNS}
    cols.update(total_mass=np.full(n, total_mass), A_c=AA.ravel(), acceleration=AA.ravel(),
                frequency=FF.ravel(), m_eff=np.broadcast_to(m_eff, AA.shape).ravel(),
                c_eff=np.broadcast_to(c_eff, AA.shape).ravel(),
                m_eff_error=np.broadcast_to(m_eff_error, AA.shape).ravel(),
                c_eff_error=np.broadcast_to(c_eff_error, AA.shape).ravel())
    with h5py.File(path, "w") as fh:
        fh.attrs["format"] = "granudamp-sweep"
        fh.attrs["drive"] = "container"
        fh.attrs["base_namelist"] = cfg.to_namelist_text()
        s = fh.create_group("summary")
        for k, v in cols.items():
            s.create_dataset(k, data=v)
        s.create_dataset("name", data=np.array([f"c{i}" for i in range(n)],
                                               dtype=h5py.string_dtype()))


def test_a_linear_damper_map_predicts_the_closed_form(tmp_path):
    """m_eff = m and c_eff = c0 everywhere: the damper is a mass m and a dashpot c0 to the
    ground (it acts on the container's absolute velocity), so
    X = |M + m - i c0/w| a / |K - (M + m) w^2 + i w (C + c0)|."""
    m, c0 = 2.0, 50.0
    write_map(tmp_path / "map.h5", np.array([0.1, 1.0, 10.0, 100.0]),
              np.array([25.0, 30.0, 35.0]), m, c0, m)
    fr = np.linspace(26, 34, 9)
    res = predict(tmp_path / "map.h5", frequencies=fr, out=tmp_path / "p.h5")
    p = gd.default_config().primary
    w = 2 * np.pi * fr
    X = np.abs(p.mass + m - 1j * c0 / w) / np.abs(p.stiffness - (p.mass + m) * w**2
                                                  + 1j * w * (p.damping + c0))
    np.testing.assert_allclose(res.summary["X"], X, rtol=1e-9)
    np.testing.assert_allclose(res.summary["m_eff"], m)
    np.testing.assert_allclose(res.summary["c_eff"], c0)
    # what the paper's analysis finds for this motion: the dashpot acts on the container's
    # absolute velocity, so M + m_eq = K / Re((K + i w C)/(M + M~)), above M + m
    Mt = p.mass + m - 1j * c0 / w
    Z = (p.stiffness + 1j * w * p.damping) / Mt
    np.testing.assert_allclose(res.summary["m_eq"], p.stiffness / Z.real - p.mass, rtol=1e-9)
    Meq = p.stiffness / Z.real
    np.testing.assert_allclose(res.summary["xi"], Meq * Z.imag / w / (2 * np.sqrt(Meq * p.stiffness)),
                               rtol=1e-9)
    assert np.all(res.summary["m_eq"] > m)
    assert load_frf(tmp_path / "p.h5").direction == ["predicted"] * 9
    # exact map, nothing curved: no error of either kind
    assert np.all(res.summary["X_error"] <= 1e-12 * res.summary["X"])
    assert res.interpolation_unknown == []


def test_a_rigid_mass_map_gives_the_paper_analysis_its_exact_check(tmp_path):
    """m_eff = m, c_eff = 0: the analysis of the predicted motion returns m_eq = m and
    xi = C/(2 sqrt((M + m) K)) exactly (the model's check for a rigid mass)."""
    m = 3.0
    write_map(tmp_path / "r.h5", np.array([0.1, 1.0, 10.0, 100.0]),
              np.array([25.0, 35.0]), m, 0.0, m)
    res = predict(tmp_path / "r.h5", frequencies=[26.0, 30.0, 33.0], out=tmp_path / "r_p.h5")
    p = gd.default_config().primary
    np.testing.assert_allclose(res.summary["m_eq"], m, rtol=1e-9)
    np.testing.assert_allclose(res.summary["xi"],
                               p.damping / (2 * np.sqrt((p.mass + m) * p.stiffness)), rtol=1e-9)


def linear_damper_X(m, c0, fr):
    """X [m] of the default primary carrying a mass m [kg] and a dashpot c0 [N s/m] to the
    ground, under the default 1 m/s^2 base acceleration, at fr [Hz]."""
    p = gd.default_config().primary
    w = 2 * np.pi * np.asarray(fr)
    return np.abs(p.mass + m - 1j * c0 / w) / np.abs(p.stiffness - (p.mass + m) * w**2
                                                     + 1j * w * (p.damping + c0))


def test_the_map_errors_reach_the_prediction_as_the_closed_form_says(tmp_path):
    """m_eff = 2 +- 0.05 kg at every point of a map in A (one frequency), c_eff = 50: the
    spread of X over the perturbed maps is |dX/dm| times the error of m_eff interpolated
    at the root, 0.05 sqrt((1 - t)^2 + t^2) for the root a fraction t into its interval."""
    m, c0, sd, fr = 2.0, 50.0, 0.05, 27.0
    A = np.array([1.0, 3.0, 5.0, 7.0, 9.0, 11.0, 13.0])
    write_map(tmp_path / "m.h5", A, np.array([fr]), m, c0, m, m_eff_error=sd)
    res = predict(tmp_path / "m.h5", frequencies=[fr], out=tmp_path / "p.h5")
    s = res.summary
    assert s["X"][0] == pytest.approx(linear_damper_X(m, c0, fr), rel=1e-9)
    dXdm = (linear_damper_X(m + 1e-4, c0, fr) - linear_damper_X(m - 1e-4, c0, fr)) / 2e-4
    i = np.searchsorted(A, s["A_m"][0]) - 1
    t = (s["A_m"][0] - A[i]) / (A[i + 1] - A[i])
    expected = abs(dXdm) * sd * np.hypot(1 - t, t)
    assert s["X_error_map"][0] == pytest.approx(expected, rel=0.2)     # 200 draws: ~5 %
    assert s["X_error_interpolation"][0] <= 1e-12 * s["X"][0]          # a straight line
    assert res.interpolation_unknown == ["one frequency, used at every frequency"]


def test_the_interpolation_error_is_what_linear_interpolation_misses_of_a_parabola(tmp_path):
    """m_eff(A) = 4 - 0.04 (A - 7)^2 kg: between two points the straight line misses the
    parabola by 0.04 (A - A_i)(A_i+1 - A), which is what Newton's remainder estimates; the
    prediction's X from the straight lines misses the parabola's own root by as much as
    X_error_interpolation says (within the Monte Carlo's scatter and a factor 1.5)."""
    from granudamp.prediction import DamperMap, harmonic_balance

    A = np.array([1.0, 4.0, 7.0, 10.0, 13.0])
    fr = np.array([23.0, 26.0, 29.0])          # the damper is the same at every frequency
    kappa, c0 = 0.04, 150.0

    def m_of(a):
        return 4.0 - kappa * (np.asarray(a) - 7.0) ** 2

    write_map(tmp_path / "q.h5", A, fr, m_of(A)[:, None], c0, 5.0)
    dmap = DamperMap(tmp_path / "q.h5")
    _, bump, _, bump_f = dmap.interpolation_bumps(np.array([5.5, 8.0]), 25.0)
    line = dmap.apparent_mass(np.array([5.5, 8.0]), 25.0).real
    np.testing.assert_allclose(bump["m_eff"], np.abs(line - m_of([5.5, 8.0])), rtol=1e-12)
    assert np.all(bump_f["m_eff"] == 0)
    p = gd.default_config().primary
    for f in (25.0, 25.7):
        res = predict(tmp_path / "q.h5", frequencies=[f], out=tmp_path / f"q{f}.h5")
        w = 2 * np.pi * f
        exact = harmonic_balance(dmap, p.mass, p.stiffness, p.damping, 1.0, f,
                                 apparent_mass=lambda a: m_of(a) - 1j * c0 / w)
        assert len(exact) == 1 and len(res.summary["X"]) == 1
        miss = abs(res.summary["X"][0] - abs(exact[0][1]))
        assert miss > 1e-3 * abs(exact[0][1])                # the straight lines do miss
        assert res.summary["X_error_map"][0] <= 1e-12 * res.summary["X"][0]
        assert 1 / 1.5 < res.summary["X_error_interpolation"][0] / miss < 1.5


def test_a_damper_that_lets_go_above_an_acceleration_gives_a_jump(tmp_path):
    """m_eff = 5 kg (rigid) below 8 m/s^2 and 0 above 10: at 28.5 Hz the rigid branch
    (A = 7.7) and the free branch (A = 10.3) are both consistent, with a third root
    between them: three amplitudes at one frequency, all reported."""
    A = np.array([0.1, 8.0, 10.0, 100.0])
    m_eff = np.array([5.0, 5.0, 0.0, 0.0])[:, None]
    write_map(tmp_path / "jump.h5", A, np.array([25.0, 35.0]), m_eff, 0.0, 5.0)
    res = predict(tmp_path / "jump.h5", frequencies=[28.5], out=tmp_path / "j.h5")
    s = res.summary
    assert len(s["X"]) == 3
    assert s["A_m"].min() == pytest.approx(7.7, rel=0.02)
    assert s["A_m"].max() == pytest.approx(10.3, rel=0.02)


@pytest.mark.parametrize("field, value, allowed", [
    ("primary.mass", -3, "> 0"), ("primary.stiffness", -5, "> 0"),
    ("primary.damping", -10, ">= 0"), ("excitation.acceleration", -1, ">= 0"),
    ("excitation.acceleration", 0, "> 0")])
def test_a_prediction_refuses_a_primary_or_a_base_motion_out_of_range(tmp_path, field,
                                                                        value, allowed):
    """The case of a prediction is checked as a run's: a negative M or K gave 'no solution
    within the map', a negative C a negative xi, a negative a_b the response to +|a_b|,
    all with exit status 0.  Now one line naming the field, the value and what is allowed,
    exit status 2, and no file."""
    write_map(tmp_path / "map.h5", np.array([0.1, 1.0, 10.0, 100.0]),
              np.array([25.0, 35.0]), 2.0, 50.0, 2.0)
    with pytest.raises(gd.ConfigError, match=f"{field} = {value:g} is not allowed.*{allowed}"):
        predict(tmp_path / "map.h5", frequencies=[28.0], out=tmp_path / "p.h5",
                overrides={field: value})
    proc = subprocess.run([sys.executable, "-m", "granudamp", "predict", str(tmp_path / "map.h5"),
                           "--frequencies", "28", "--set", f"{field}={value}",
                           "--out", str(tmp_path / "p.h5")], capture_output=True, text=True)
    assert proc.returncode == 2 and field in proc.stderr, proc.stderr
    assert not (tmp_path / "p.h5").exists()


def test_the_predicted_peak_says_when_frequencies_without_a_solution_may_hold_a_larger_one(
        tmp_path):
    """A map up to 5 m/s^2 of a rigid 2 kg: near the resonance (about 29 Hz) the container
    would move harder than the map, so those frequencies have no solution.  The peak line
    gave the largest solved amplitude as 'peak' with nothing said; it now says in the same
    line that it is the largest of the frequencies solved and names the others."""
    write_map(tmp_path / "map.h5", np.array([0.1, 1.0, 5.0]), np.array([25.0, 35.0]),
              2.0, 0.0, 2.0)
    proc = subprocess.run([sys.executable, "-m", "granudamp", "predict", str(tmp_path / "map.h5"),
                           "--frequencies", "26:32:1", "--out", str(tmp_path / "p.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    pred = load_frf(tmp_path / "p.h5")
    assert pred.unresolved and len(pred.summary["X"])
    peak = [line for line in proc.stdout.splitlines() if line.startswith("peak:")]
    assert len(peak) == 1
    missing = ", ".join(f"{f:g}" for f in pred.unresolved)
    assert f"the largest at the frequencies solved only: at {missing} Hz" in peak[0], peak[0]


@pytest.mark.slow
def test_granudamp_predict_runs_on_a_real_map(tmp_path):
    # One row of discs on the driven floor: rolling at 2 m/s^2, sliding at 20 m/s^2.
    gd.sweep(masses=[0.3], accelerations=[2.0, 20.0], frequencies=[28.0, 32.0],
             out=tmp_path / "m.h5", precision=None, progress=False, workers=2,
             overrides={"excitation.drive": "container", "run.cycles": 8,
                        "excitation.ramp_cycles": 2, "run.settle_time": 0.02})
    proc = subprocess.run([sys.executable, "-m", "granudamp", "predict", str(tmp_path / "m.h5"),
                           "--frequencies", "28:32:1", "--out", str(tmp_path / "p.h5"),
                           "--figures", str(tmp_path / "fig")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    pred = load_frf(tmp_path / "p.h5")
    s = pred.summary
    assert len(s["X"]) >= 1 and np.all(s["X"] > 0)
    # every frequency has a solution or is named as outside the map
    assert set(np.round(s["frequency"], 9)) | set(pred.unresolved) == {28, 29, 30, 31, 32}
    for f in pred.unresolved:
        assert f"{f:g}" in proc.stderr
    assert (tmp_path / "fig" / "frf.png").exists()


def test_the_frf_help_states_the_defaults_the_command_uses():
    """`granudamp frf --help` names the least cycles, precision and longest run that a step
    gets when the options are left out (the parser leaves them None)."""
    from granudamp.cli import _parser
    from granudamp.frf import DEFAULT_FRF_CYCLES, DEFAULT_FRF_MAX_CYCLES, DEFAULT_FRF_PRECISION

    frf_parser = _parser()._subparsers._group_actions[0].choices["frf"]
    helps = {a.dest: a.help for a in frf_parser._actions}
    assert f"(default {DEFAULT_FRF_CYCLES})" in helps["cycles"]
    assert f"(default {DEFAULT_FRF_PRECISION:g})" in helps["precision"]
    assert f"(default {DEFAULT_FRF_MAX_CYCLES})" in helps["max_cycles"]
