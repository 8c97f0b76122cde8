"""Frequency steps that run on: a longer run continues the one a step has (no cycle is
computed twice), and an interrupted step keeps its cycles and is continued."""

import importlib

import numpy as np
import pytest

import granudamp as gd
from granudamp.config import Config
from granudamp.frf import _step_case, run_step
from granudamp.sweep import _base_config

frf_module = importlib.import_module("granudamp.frf")    # (granudamp.frf is the function)

LIGHT = {"primary.damping": 37.7, "run.settle_time": 0.0}   # 0.5 %: decay time 32 cycles
BED = {"run.settle_time": 0.02, "excitation.acceleration": 3.0}


def _same_run(a, b) -> None:
    """Two results hold the same samples and end in the same state, bit for bit."""
    assert len(a.t) == len(b.t)
    for k in b.series:
        np.testing.assert_array_equal(a.series[k], b.series[k], err_msg=k)
    for k in b.energy:
        np.testing.assert_array_equal(a.energy[k], b.energy[k], err_msg=k)
    ya = a.final_state.pack(a.info, a.config)
    yb = b.final_state.pack(b.info, b.config)
    np.testing.assert_array_equal(ya[0], yb[0])
    np.testing.assert_array_equal(np.asarray(ya[1])[:, :int(ya[2])],
                                  np.asarray(yb[1])[:, :int(yb[2])])


@pytest.mark.parametrize("first", [True, False], ids=["first step", "later step"])
def test_a_step_run_made_longer_in_pieces_is_one_run_of_its_whole_length(first):
    """A chain's first step (its bed settled, the ramp) and a later one (from the bed
    the step before left, the clock restarted): run to 3, then 7, then 12 cycles, each
    piece continuing the last, the step holds the samples and the state of one run of
    12 cycles, bit for bit, and the kernel computed each cycle once."""
    StepRun = frf_module._StepRun
    base = _base_config(None, BED)
    start = None
    if not first:
        before = StepRun(_step_case(base, 0.3, 26.0, True, 3), None).to(3)
        y, pairs, npairs = before.final_state.pack(before.info, before.config)
        cfg = _step_case(base, 0.3, 28.0, False, 3)
        start = gd.State.unpack(y, pairs, npairs, cfg.validate())
    cfg = _step_case(base, 0.3, 28.0, first, 3)
    ramp = int(np.ceil(cfg.excitation.ramp_cycles)) if first else 0
    pieces = StepRun(cfg.copy(), start)
    for cycles in (3, 7, 12):
        joined = pieces.to(cycles)
    whole = StepRun(cfg.copy(), start)
    one = whole.to(12)
    _same_run(joined, one)
    assert joined.namelist == one.namelist
    assert pieces.computed == pytest.approx(whole.computed, rel=1e-12)
    assert 12 + ramp <= pieces.computed < 12 + ramp + 1     # to a whole output interval


def test_a_step_that_runs_on_computes_each_cycle_once(monkeypatch):
    """A step off a lightly damped resonance (0.5 %) is not steady after its first run
    and runs on in pieces: each piece starts where the last ended (before, each one ran
    again from the step's start), the cycles computed are the step's length, and the
    bed it leaves is that of one run of that length, bit for bit."""
    real = frf_module.simulate
    pieces = []

    def counted(cfg, state=None, *args, **kwargs):
        res = real(cfg, state, *args, **kwargs)
        pieces.append((float(res.t[0]), float(res.t[-1])))
        return res

    monkeypatch.setattr(frf_module, "simulate", counted)
    base = _base_config(None, LIGHT)
    cfg = _step_case(base, 0.0, 28.0, True, 10)
    rec = run_step(cfg.to_namelist_text(), None, 0.05, 200)
    assert len(pieces) >= 3, pieces
    assert pieces[0][0] == 0.0
    for (_, end), (start, _) in zip(pieces, pieces[1:]):
        assert start == end                     # a continuation, not a new run
    f = cfg.excitation.frequency
    ramp = int(np.ceil(cfg.excitation.ramp_cycles))
    assert rec["cycles_computed"] == pytest.approx(pieces[-1][1] * f, rel=1e-12)
    assert rec["cycles_run"] + ramp <= rec["cycles_computed"] < rec["cycles_run"] + ramp + 1
    one = real(Config.from_namelist_text(rec["namelist"]), None, progress=False)
    np.testing.assert_array_equal(one.final_state.pack(one.info, one.config)[0],
                                  rec["state"][0])
