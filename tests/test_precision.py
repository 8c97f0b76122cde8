"""Runs to a precision: they stop when xi is known that well and steady, and say so."""

import numpy as np
import pytest

import granudamp as gd


def small_case(**changes):
    cfg = gd.default_config(total_mass=0.3)      # 10 granules: fast
    cfg.primary.damping = 377.0                  # 5 % bare damping: steady within a few cycles
    cfg.run.cycles = 12
    cfg.run.settle_time = 0.01
    cfg.excitation.ramp_cycles = 2
    cfg.output.granule_every = 0
    for k, v in changes.items():
        cfg.set(k, v)
    return cfg


def test_a_run_to_a_precision_stops_once_xi_is_known_that_well():
    res = gd.simulate(small_case(), progress=False, precision=0.1, max_cycles=200)
    assert res.precision_reached is True and res.complete
    a = gd.analyze(res)
    assert a.relative_xi_error <= 0.1 and a.steady
    cycles = res.t[-1] * res.info["frequency"]
    assert 12 <= cycles < 200
    # the result records the run as it was done: the same config reruns it to the same end
    assert res.config.run.duration == pytest.approx(res.t[-1], rel=1e-12)
    assert res.info["nsamples"] == len(res.t)
    again = gd.simulate(res.config, progress=False)
    np.testing.assert_array_equal(again.x_m, res.x_m)


def test_a_precision_out_of_reach_runs_to_the_maximum_and_says_so():
    res = gd.simulate(small_case(), progress=False, precision=1e-4, max_cycles=20)
    assert res.precision_reached is False
    # to the last mid-stroke of the container before the maximum: within half a cycle of it
    assert 19.5 <= res.t[-1] * res.info["frequency"] <= 20
    with pytest.raises(gd.ConfigError, match="max_cycles"):
        gd.simulate(small_case(), progress=False, precision=0.1, max_cycles=5)  # < run.cycles
    with pytest.raises(gd.ConfigError, match="precision"):
        gd.simulate(small_case(), progress=False, precision=-1)


@pytest.mark.slow
def test_an_interrupted_precision_run_resumes_to_its_precision(tmp_path):
    calls = []

    def stop_after_a_few(done, total):
        calls.append(done)
        if len(calls) == 3:
            raise KeyboardInterrupt

    with pytest.warns(RuntimeWarning, match="interrupted"):
        part = gd.simulate(small_case(), progress=stop_after_a_few, precision=0.1, max_cycles=200)
    assert part.interrupted
    part.to_hdf5(tmp_path / "p.h5")
    full = gd.resume(tmp_path / "p.h5")
    assert full.precision_reached is True
    ref = gd.simulate(small_case(), progress=False, precision=0.1, max_cycles=200)
    np.testing.assert_array_equal(full.x_m, ref.x_m)


def test_a_sweep_at_a_precision_records_it_case_by_case(tmp_path):
    res = gd.sweep(masses=[0.3], out=tmp_path / "p.h5", progress=False, precision=0.1,
                   max_cycles=200, overrides=["run.cycles=12", "run.settle_time=0.01",
                                              "excitation.ramp_cycles=2", "primary.damping=377"])
    s = res.summary
    assert s["precision_reached"][0]
    assert s["xi_error"][0] / s["xi"][0] <= 0.1
    assert s["m_rel_error"][0] == s["m_eq_error"][0] > 0
    assert s["cycles_run"][0] >= 12 and s["cycles_used"][0] <= s["cycles_run"][0]
    from granudamp.cli import summary_table
    table = summary_table(s)
    assert "+-" in table and "%" in table


def test_a_sweep_case_short_of_its_precision_says_how_far_and_what_it_would_take(tmp_path):
    import re

    import h5py

    over = ["run.cycles=12", "run.settle_time=0.01", "excitation.ramp_cycles=2",
            "primary.damping=377"]
    with pytest.warns(RuntimeWarning, match=r"xi known to [0-9.]+ %, not 0.002 %, when the run "
                      r"reached max_cycles = 30 \(29 whole cycles\)") as rec:
        res = gd.sweep(masses=[0.3], out=tmp_path / "p.h5", progress=False, precision=2e-5,
                       max_cycles=30, overrides=over)
    s = res.summary
    assert not s["precision_reached"][0] and s["steady"][0]
    with h5py.File(res.path) as f:
        note = f["cases"][res.names[0]].attrs["precision_note"]
    assert note in str(rec[0].message)
    rel = s["xi_error"][0] / s["xi"][0]
    assert f"{100 * rel:.3g} %" in note
    # errors fall as 1/sqrt(cycles analysed): (rel / 2e-5)^2 times the cycles analysed,
    # and the cycles before them (ramp, transient) once more
    need = float(re.search(r"about ([0-9,]+) cycles", note).group(1).replace(",", ""))
    expect = s["cycles_run"][0] - s["cycles_used"][0] + s["cycles_used"][0] * (rel / 2e-5) ** 2
    assert need == pytest.approx(expect, rel=0.05)
    assert need > 30


def test_a_run_to_a_precision_is_checked_and_ends_at_the_container_s_mid_stroke():
    """The analysed cycles end where the run ends; a run to a precision ends (and is
    checked) where the container passes the middle of its stroke, between the bursts of
    impacts at the stroke's ends, whichever phase the case's response has."""
    for frequency in (0.0, 24.0):         # at resonance, and below it (another phase)
        cfg = small_case(**{"excitation.frequency": frequency})
        res = gd.simulate(cfg, progress=False, precision=0.1, max_cycles=200)
        w = res.info["omega"]
        sel = (res.t >= res.info["ramp_time"]) & (res.t <= 12 / res.info["frequency"] + 1e-9)
        t = res.t[sel]
        basis = np.column_stack([np.ones_like(t), t, np.cos(w * t), np.sin(w * t)])
        c, d = np.linalg.lstsq(basis, res.x_m[sel], rcond=None)[0][2:]
        phase = np.mod(w * res.t[-1] + np.arctan2(c, d), np.pi)   # 0 at mid-stroke
        step = w * (res.t[1] - res.t[0])                            # one sample [rad]
        assert phase < step * (1 + 1e-6), (frequency, phase, step)
    fixed = gd.simulate(small_case(), progress=False)             # no precision: as set
    f = fixed.info["frequency"]
    assert fixed.t[-1] * f == pytest.approx(12, abs=2 * fixed.info["dt"] * f)


def _row(xi_error, reached, steady):
    import numpy as np

    return {"xi": np.array([0.01]), "xi_error": np.array([xi_error]),
            "precision_reached": np.array([reached]), "steady": np.array([steady])}


def test_the_precision_cell_says_how_the_error_stands_to_the_target():
    from granudamp.cli import _precision_cell

    # --fixed-length: no target, the error alone, whatever precision_reached holds
    assert _precision_cell(_row(0.00133, False, True), 0, "xi", "xi_error", None) == "13.3 %"
    assert _precision_cell(_row(0.0003, True, True), 0, "xi", "xi_error", 0.1) == "3.0 %"
    assert (_precision_cell(_row(0.0003, False, False), 0, "xi", "xi_error", 0.1)
            == "3.0 % (within 10 %; not steady)")
    assert (_precision_cell(_row(0.0013, False, True), 0, "xi", "xi_error", 0.1)
            == "13.0 % (not reached)")


def test_a_note_within_the_precision_but_not_steady_does_not_say_short_of_it():
    from granudamp.sweep import _Job, precision_note

    record = {"precision_reached": False, "drive": "base", "cycles_run": 29,
              "analysis": {"xi": 0.01, "xi_error": 0.000295, "steady": False,
                           "cycles_used": 20}}
    note = precision_note(record, _Job(None, 0.1, 30))
    assert note.startswith("xi known to 2.95 % (within 10 %) when the run reached "
                           "max_cycles = 30 (29 whole cycles)")
    assert "not 10 %" not in note and "the run is not steady" in note
