"""Frequency steps that run on: a longer run continues the one a step has (no cycle is
computed twice), and an interrupted step keeps its cycles and is continued."""

import contextlib
import importlib
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import granudamp as gd
from faults import GRANUDAMP, children, committed_samples, parts_left, running, wait_for
from granudamp.config import Config
from granudamp.frf import _step_case, frf, run_step
from granudamp.frffile import load_frf
from granudamp.sweep import _base_config

frf_module = importlib.import_module("granudamp.frf")    # (granudamp.frf is the function)

LIGHT = {"primary.damping": 37.7, "run.settle_time": 0.0}   # 0.5 %: decay time 32 cycles
BED = {"run.settle_time": 0.02, "excitation.acceleration": 3.0}



@contextlib.contextmanager
def lock_held(path: Path, part: bool = False):
    """A process that holds the lock of `path` (granudamp's FileLock) until the block
    ends, as a writer of another call does; with `part`, also its part file
    ``PATH.<pid>.part`` written, as a writer that is making the file.  Yields it."""
    make = "open(f'{sys.argv[1]}.{os.getpid()}.part', 'wb').write(b'new'); " if part else ""
    holder = subprocess.Popen(
        [sys.executable, "-c", "import os, sys, time; from granudamp.safefile import FileLock; "
         f"FileLock(sys.argv[1]).acquire(); {make}print('held', flush=True); time.sleep(60)",
         str(path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        yield holder
    finally:
        holder.kill()
        holder.wait()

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


# ------------------------------------------------------------ a step cut short

#: a 0.3 kg bed at 26 Hz: its one step runs on to about 240 cycles, in pieces
CUT = dict(masses=[0.3], frequencies=[26.0], overrides=BED, cycles=10, workers=1,
           progress=False)
CUT_CLI = ["frf", "--masses", "0.3", "--frequencies", "26", "--cycles", "10", "--workers",
           "1", "--set", "run.settle_time=0.02", "--set", "excitation.acceleration=3.0"]
CHAIN = "m0.3kg_up"


def steps_folder(out):
    """Where the running steps of the frequency response `out` keep their runs, as the
    guide names it: ``<name>.steps`` beside it (``cut.h5.steps``)."""
    return out.with_name(f"{out.name}.steps")


def _step(path) -> dict:
    """The attributes of the chain's step and the bed it left."""
    with h5py.File(path, "r") as f:
        s = f[f"chains/{CHAIN}/steps/0"]
        return dict(s.attrs) | {"y": s["state/y"][()], "pairs": s["state/pairs"][()]}


@pytest.fixture(scope="module")
def uncut(tmp_path_factory):
    """The step run in one go: its file's summary and step."""
    out = tmp_path_factory.mktemp("uncut") / "uncut.h5"
    res = frf(out=out, **CUT)
    step = _step(out)
    assert step["cycles_run"] > 100
    return res, step


def _length(uncut) -> float:
    """The cycles of the step run in one go (the ramp's included) [cycles]."""
    cfg = _step_case(_base_config(None, BED), 0.3, 26.0, True, 10)
    return uncut[1]["cycles_run"] + np.ceil(cfg.excitation.ramp_cycles)


def _kept_samples(folder) -> int:
    """The most samples a step's scratch file (or its part) in `folder` holds so far."""
    if not folder.is_dir():
        return 0
    return max([committed_samples(p) for p in folder.iterdir() if ".h5" in p.name
                and not p.name.endswith(".lock")] or [0])


def _samples_per_cycle() -> float:
    cfg = _step_case(_base_config(None, BED), 0.3, 26.0, True, 10)
    return (cfg.validate()["nsamples"] - 1) / cfg.run.cycles


def _continues_the_cut_step(out, uncut, kept_at_least: float) -> None:
    """The same call again continues the step from the cycles kept: it computes only the
    rest, its numbers are those of the step run in one go, bit for bit, and the
    scratch file is gone."""
    ref, ref_step = uncut
    res = frf(out=out, **CUT)
    assert res.computed == 1
    step = _step(out)
    assert ref_step["cycles_kept"] == 0
    assert kept_at_least <= step["cycles_kept"] < ref_step["cycles_computed"]
    assert step["cycles_computed"] + step["cycles_kept"] == pytest.approx(
        ref_step["cycles_computed"], rel=1e-12)             # the rest only
    for k, v in ref.summary.items():
        if k != "wall_time":
            np.testing.assert_array_equal(res.summary[k], v, err_msg=k)
    assert res.reasons == ref.reasons
    np.testing.assert_array_equal(step["y"], ref_step["y"])
    np.testing.assert_array_equal(step["pairs"], ref_step["pairs"])
    assert step["namelist"] == ref_step["namelist"]
    assert not steps_folder(out).exists()
    assert not parts_left(out.parent)


def test_an_interrupted_step_keeps_its_cycles_and_the_same_call_continues_it(tmp_path,
                                                                             uncut):
    """Ctrl-C while the step runs on (well into it): the interruption says what it kept,
    the running step's cycles in cut.h5.steps, and the same call continues the step from
    them to the numbers of the step run in one go."""
    out = tmp_path / "cut.h5"
    folder = steps_folder(out)
    enough = 0.4 * _length(uncut) * _samples_per_cycle()
    done = threading.Event()

    def ctrl_c_mid_step():
        t0 = time.monotonic()
        while not done.is_set():
            # (a call that keeps no scratch folder is cut after 3 s, to fail below)
            if _kept_samples(folder) > enough or (not folder.exists()
                                                  and time.monotonic() - t0 > 3):
                os.kill(os.getpid(), signal.SIGINT)
                return
            time.sleep(0.01)

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    watcher = threading.Thread(target=ctrl_c_mid_step, daemon=True)
    try:
        with pytest.raises(KeyboardInterrupt) as cut:
            watcher.start()
            frf(out=out, **CUT)
            time.sleep(30)          # (not reached: the signal comes while it runs)
    finally:
        done.set()
        watcher.join()
        signal.signal(signal.SIGINT, previous)
    said = getattr(cut.value, "granudamp_outcome", "")
    assert said.startswith("interrupted before a frequency step finished"), said
    m = re.search(rf"the running steps' cycles are kept in {re.escape(str(folder))} "
                  rf"\({CHAIN} at 26 Hz: (\d+) cycles\) and the same command continues them",
                  said)
    assert m, said
    kept = int(m.group(1))
    assert 0.3 * _length(uncut) < kept < _length(uncut), said
    assert not parts_left(tmp_path)         # the file closed, its part renamed over it
    _continues_the_cut_step(out, uncut, kept - 1)


def test_a_killed_step_leaves_a_file_the_same_call_continues(tmp_path, uncut):
    """kill -9 of `granudamp frf` while its step runs on (its worker dies with it, in
    the middle of a write): the scratch file keeps the cycles committed, and the same
    call continues the step from them to the numbers of the step run in one go."""
    out = tmp_path / "killed.h5"
    folder = steps_folder(out)
    enough = 0.4 * _length(uncut) * _samples_per_cycle()
    proc = subprocess.Popen([*GRANUDAMP, *CUT_CLI, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=open(tmp_path / "err", "w"))
    try:
        assert wait_for(lambda: _kept_samples(folder) > enough or proc.poll() is not None,
                        180)
        assert proc.poll() is None, (tmp_path / "err").read_text()
        workers = children(proc.pid)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        assert wait_for(lambda: not any(running(p) for p in workers), 10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not out.exists() or load_frf(out).summary["frequency"].size == 0
    kept = _kept_samples(folder) / _samples_per_cycle()
    assert kept > 0.3 * _length(uncut)
    _continues_the_cut_step(out, uncut, 0.9 * kept)


def test_overwrite_removes_the_kept_steps_with_the_file(tmp_path):
    """--overwrite starts again: the frequency-response file and the running steps'
    scratch files go (only those: a file of the user's in the folder stays)."""
    out = tmp_path / "o.h5"
    folder = steps_folder(out)
    folder.mkdir()
    (folder / f"{CHAIN}.step0.0123456789abcdef.h5").write_bytes(b"a step's run")
    (folder / "notes.txt").write_text("mine")
    frf(out=out, masses=[0.0], frequencies=[28.0], overrides=LIGHT, cycles=3,
        precision=None, workers=1, progress=False, overwrite=True)
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize("stop", ["full disk", "Ctrl-C"])
def test_a_call_that_fails_before_its_steps_leaves_no_empty_steps_folder(tmp_path,
                                                                         monkeypatch, stop):
    """--overwrite empties the steps folder; a call that then failed before its step loop
    (here the new file's first write: a full disk, or Ctrl-C) left the folder, empty.  The
    call removes it however it ends, if empty; a folder holding a file of the user's
    stays, and so does that file."""
    from granudamp.safefile import OutputError

    def fails(path, write):
        if stop == "Ctrl-C":
            raise KeyboardInterrupt
        raise OutputError(28, f"cannot write {path}: No space left on device")

    monkeypatch.setattr(frf_module, "atomic_update", fails)
    for mine in (False, True):
        out = tmp_path / f"e{mine:d}.h5"
        folder = steps_folder(out)
        folder.mkdir()
        (folder / f"{CHAIN}.step0.0123456789abcdef.h5").write_bytes(b"a step's run")
        if mine:
            (folder / "notes.txt").write_text("mine")
        with pytest.raises((OutputError, KeyboardInterrupt)):
            frf(out=out, masses=[0.0], frequencies=[28.0], overrides=LIGHT, cycles=3,
                precision=None, workers=1, progress=False, overwrite=True)
        if mine:
            assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]
        else:
            assert not folder.exists()


def test_a_scratch_file_is_named_after_its_step_and_bed_and_used_only_by_its_case(tmp_path):
    """The scratch file's name changes with the step's case, the bed it starts from and
    the previous step's analysis (not with the threads, which change no number); a file
    under the right name that holds a run of another case is not continued but removed."""
    name = frf_module._scratch_path
    base = _base_config(None, LIGHT)
    cfg = _step_case(base, 0.0, 28.0, False, 3)
    bed = (np.arange(6.0), np.array([[1], [2]], dtype=np.int32))
    prior = {"xi": 0.005, "X": 1e-3, "X_error": 1e-6, "m_eq": 0.0}
    one = name(tmp_path, CHAIN, 1, cfg.to_namelist_text(), bed, 0.05, 400, prior)
    assert one == name(tmp_path, CHAIN, 1, cfg.to_namelist_text(), bed, 0.05, 400, dict(prior))
    assert one.name.startswith(f"{CHAIN}.step1.") and one.suffix == ".h5"
    other_bed = (bed[0] + 1e-12, bed[1])
    other = _step_case(base, 0.0, 29.0, False, 3)
    assert len({one, name(tmp_path, CHAIN, 1, cfg.to_namelist_text(), other_bed, 0.05, 400,
                          prior),
                name(tmp_path, CHAIN, 1, other.to_namelist_text(), bed, 0.05, 400, prior),
                name(tmp_path, CHAIN, 1, cfg.to_namelist_text(), bed, 0.05, 400,
                     prior | {"xi": 0.006}),
                name(tmp_path, CHAIN, 1, cfg.to_namelist_text(), bed, 0.03, 400, prior)}) == 5
    run = frf_module._StepRun(cfg.copy(), None, one)
    run.to(2)
    assert one.exists() and run.kept == 0
    threads = cfg.copy()
    threads.run.threads = 2
    assert frf_module._StepRun(threads, None, one).kept >= 2         # the same case
    assert frf_module._StepRun(other, None, one).result is None       # another case
    assert not one.exists()


def test_more_chains_than_workers_each_step_makes_its_scratch_file(tmp_path):
    """Two chains on one worker: the first chain's step written removes its scratch file,
    and the folder must stay for the second chain's step, queued meanwhile (the folder
    was removed when empty, and the second step could not create its file: exit 3)."""
    for i in range(4):              # (it failed on most, not every, call)
        out = tmp_path / f"w{i}.h5"
        res = frf(out=out, masses=[0.0, 1.0], frequencies=[28.0], overrides=BED,
                  cycles=3, precision=None, workers=1, progress=False)
        assert res.computed == 2
        assert not steps_folder(out).exists()


@pytest.mark.parametrize("overwrite", [False, True], ids=["resumed", "overwritten"])
def test_the_kept_steps_of_x_h5_stay_through_an_frf_on_x_hdf5(tmp_path, overwrite):
    """x.h5, x.hdf5 and x are three outputs, with three scratch folders: an frf on x.hdf5
    (resumed or overwritten) leaves the step x.h5 kept (x.h5 and x.hdf5 shared x.steps,
    and the frf on x.hdf5 removed the other step's file of its chain, or all of them)."""
    from granudamp.frffile import steps_folder as folder_of

    kept = folder_of(tmp_path / "x.h5") / "m0kg_up.step0.0123456789abcdef.h5"
    kept.parent.mkdir()
    kept.write_bytes(b"x.h5's step")
    res = frf(out=tmp_path / "x.hdf5", masses=[0.0], frequencies=[28.0], overrides=LIGHT,
              cycles=3, precision=None, workers=1, progress=False, overwrite=overwrite)
    assert res.computed == 1
    assert kept.read_bytes() == b"x.h5's step"
    assert not folder_of(tmp_path / "x.hdf5").exists()
    names = {folder_of(tmp_path / n).name for n in ("x.h5", "x.hdf5", "x")}
    assert names == {"x.h5.steps", "x.hdf5.steps", "x.steps"}


@pytest.mark.parametrize("case", ["same case", "other case"])
def test_a_scratch_file_another_call_still_writes_is_refused_not_removed(tmp_path, case):
    """The worker of an earlier call still writes the step's scratch file (its lock is
    held): the step refuses to start, with OutputBusy naming the file, rather than take
    a run that is still growing, or remove it as another case's (it was not probed: only
    its parts were)."""
    import sys

    from granudamp.safefile import OutputBusy

    base = _base_config(None, LIGHT)
    cfg = _step_case(base, 0.0, 28.0, False, 3)
    scratch = tmp_path / f"{CHAIN}.step1.0123456789abcdef.h5"
    frf_module._StepRun(cfg.copy(), None, scratch).to(2)
    before = scratch.read_bytes()
    with lock_held(scratch):
        step = cfg if case == "same case" else _step_case(base, 0.0, 29.0, False, 3)
        with pytest.raises(OutputBusy) as busy:
            frf_module._StepRun(step.copy(), None, scratch)
    said = str(busy.value)
    assert str(scratch) in said and "another frf call" in said and "\n" not in said, said
    assert scratch.read_bytes() == before


def test_a_scratch_file_of_another_key_still_being_written_is_kept_not_removed(tmp_path):
    """A step removes its chain's scratch files of other keys (left by a kill); one whose
    lock a live process holds (the worker of a killed call, not ended yet) was removed
    under its writer.  It now stays, its lock too, with a one-line warning naming it; a
    file of another key that no process writes still goes."""
    import sys
    import warnings

    out = tmp_path / "busy.h5"
    folder = steps_folder(out)
    folder.mkdir()
    written = folder / "m0kg_up.step0.0123456789abcdef.h5"
    written.write_bytes(b"a step's run, growing")
    left = folder / "m0kg_up.step0.fedcba9876543210.h5"
    left.write_bytes(b"a killed step's run")
    with lock_held(written) as holder:
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always")
            res = frf(out=out, masses=[0.0], frequencies=[28.0], overrides=LIGHT, cycles=3,
                      precision=None, workers=1, progress=False)
        assert res.computed == 1
        assert written.read_bytes() == b"a step's run, growing"
        assert written.with_name(written.name + ".lock").exists()    # the holder's lock
    assert not left.exists()
    lines = [str(w.message) for w in said if str(written) in str(w.message)]
    assert lines and all("\n" not in t and f"process {holder.pid}" in t and "kept" in t
                         for t in lines), [str(w.message) for w in said]


def test_a_step_file_being_made_under_its_part_name_is_not_removed(tmp_path):
    """A writer makes a step's file as <step>.<pid>.part while it holds the step's own lock
    (<step>.lock), before the file has its name: the clean-up of other keys' files must
    see that lock and keep the part and the lock (it checked each file's own lock only)."""
    import sys
    import warnings

    from granudamp.frffile import remove_scratch

    folder = tmp_path / "f.h5.steps"
    folder.mkdir()
    step = folder / "m0kg_up.step0.0123456789abcdef.h5"
    with lock_held(step, part=True) as holder:
        part = folder / f"{step.name}.{holder.pid}.part"
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always")
            remove_scratch(folder, "m0kg_up.step*")
        assert part.read_bytes() == b"new"
        assert step.with_name(step.name + ".lock").exists()
        assert any(f"process {holder.pid}" in str(w.message) for w in said)


def test_the_interruptions_line_counts_only_the_cycles_the_next_call_keeps(tmp_path):
    """The line names the cycles of a running step's scratch file only if the step would
    continue from them: a file under the step's name of another case (it is removed
    when the step starts again) keeps nothing (the line counted any file's cycles)."""
    base = _base_config(None, LIGHT)
    cfg = _step_case(base, 0.0, 28.0, False, 3)
    other = _step_case(base, 0.0, 29.0, False, 3)
    todo = {CHAIN: (0.0, "up", [27.0, 28.0])}
    scratch = tmp_path / f"{CHAIN}.step1.0123456789abcdef.h5"
    note = frf_module._kept_steps_note
    frf_module._StepRun(other.copy(), None, scratch).to(2)
    assert note([(CHAIN, 1, scratch, cfg)], todo, tmp_path) == ""
    assert scratch.exists()                  # (read only)
    kept = frf_module._StepRun(cfg.copy(), None, scratch)
    assert kept.result is None              # what the next call keeps: nothing
    kept.to(2)
    said = note([(CHAIN, 1, scratch, cfg)], todo, tmp_path)
    assert f"({CHAIN} at 28 Hz: {frf_module._StepRun(cfg, None, scratch).kept:.0f} cycles)" \
        in said, said


def test_a_kept_run_run_again_is_not_counted_as_kept(tmp_path):
    """A kept run longer than the step turned out to need has no final state at the
    step's end, and the step is run again from its start (not expected): its cycles
    are then all computed, none kept (they were counted twice, kept and computed)."""
    base = _base_config(None, LIGHT)
    cfg = _step_case(base, 0.0, 28.0, False, 3)
    scratch = tmp_path / f"{CHAIN}.step1.0123456789abcdef.h5"
    frf_module._StepRun(cfg.copy(), None, scratch).to(7)
    step = frf_module._StepRun(cfg.copy(), None, scratch)
    assert step.kept > 6.9
    short = step.to(3)
    assert short.final_state is None and step.computed == 0      # the kept run's start
    res = step.whole(short, 3)
    assert res.final_state is not None
    assert step.kept == 0
    assert 3 <= step.computed < 4                  # (to a whole output interval)
