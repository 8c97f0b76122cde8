"""Faults a user can hit: a full disk, two writers, a killed parent, Ctrl-C, a kill -9
during an export, truncated files, outputs over inputs.  Nothing finished is lost, no
file is left that cannot be opened, nothing hangs, crashes or answers in more than one
line (benchmarks/fault_inputs.py runs many random ones)."""

import os
import re
import shutil
import signal
import subprocess
import sys
import time
import warnings

import h5py
import numpy as np
import pytest

import granudamp as gd
from conftest import solver_path
from test_errors import interrupted_run
from faults import (GRANUDAMP, children, committed_samples, error_lines, half_its_file,
                    parts_left, running, small_disk, tiny_case, wait_for)
from granudamp.safefile import FileLock, OutputBusy, OutputExists


def _resumed_equals_uninterrupted(path, tmp_path, cfg):
    """Resume a copy of `path` (off the small disk) and compare it with one whole run."""
    roomy = tmp_path / "roomy.h5"
    shutil.copyfile(path, roomy)
    full = gd.resume(roomy, progress=False)
    assert full.complete
    ref = gd.simulate(cfg, progress=False)
    np.testing.assert_allclose(full.x_m, ref.x_m, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(np.asarray(full.z_h[-1]), np.asarray(ref.z_h[-1]), rtol=1e-12)


@pytest.mark.parametrize("front", ["python", "solver"])
def test_a_full_disk_is_one_line_and_exit_3_with_every_sample_before_it_kept(tmp_path, front):
    cfg = tiny_case()
    nml = cfg.to_namelist(tmp_path / "case.nml")
    with small_disk(tmp_path, half_its_file(cfg)) as (disk, limit):
        out = disk / "run.h5"
        cmd = ([*GRANUDAMP, "run", str(nml), "--out", str(out)] if front == "python"
               else [solver_path(), str(nml), str(out)])
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120,
                              preexec_fn=limit)
        assert proc.returncode == 3, proc.stderr[-2000:]
        lines = error_lines(proc.stderr)
        assert len(lines) == 1 and "cannot write" in lines[0] and str(out) in lines[0], lines
        assert "--resume" in lines[0]
        part = gd.load(out)                            # readable, marked interrupted
        assert part.interrupted and 0 < len(part.t) < part.info["nsamples"]
        assert np.all(np.asarray(part.z_h[-1]) != 0)   # the last kept snapshot is written
        assert not (disk / "run.h5.lock").exists()
        assert not [p for p in disk.iterdir() if ".part" in p.name]
        _resumed_equals_uninterrupted(out, tmp_path, cfg)


def test_an_hdf5_write_that_fails_anyway_does_not_crash(tmp_path):
    """The disk fills after the room check (another process): HDF5 cannot close such a
    file; the run still ends in one line, exit 3, and the file keeps its samples."""
    cfg = tiny_case()
    nml = cfg.to_namelist(tmp_path / "case.nml")
    script = ("import sys, granudamp.resultfile as rf\n"
              "rf.check_room = lambda path, n: None\n"
              "from granudamp.cli import main\n"
              "sys.exit(main(sys.argv[1:]))\n")
    with small_disk(tmp_path, half_its_file(cfg)) as (disk, limit):
        out = disk / "run.h5"
        proc = subprocess.run([sys.executable, "-c", script, "run", str(nml), "--out", str(out)],
                              capture_output=True, text=True, timeout=120, preexec_fn=limit)
        assert proc.returncode == 3, proc.stderr[-2000:]
        lines = error_lines(proc.stderr)
        assert len(lines) == 1 and "cannot write" in lines[0], lines
        part = gd.load(out)
        assert 0 < len(part.t) < part.info["nsamples"]
        _resumed_equals_uninterrupted(out, tmp_path, cfg)


def test_a_second_writer_is_refused_at_once_in_both_front_ends(tmp_path):
    cfg = tiny_case(400, 0)
    nml = cfg.to_namelist(tmp_path / "case.nml")
    out = tmp_path / "run.h5"
    first = subprocess.Popen([solver_path(), str(nml), str(out)], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    try:
        assert wait_for(lambda: (tmp_path / "run.h5.lock").exists(), 30)
        for cmd in ([solver_path(), str(nml), str(out), "--overwrite"],
                    [*GRANUDAMP, "run", str(nml), "--out", str(out), "--overwrite"],
                    [*GRANUDAMP, "run", "--resume", str(out)]):
            t0 = time.time()
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
            assert proc.returncode == 3, (cmd, proc.stderr)
            lines = error_lines(proc.stderr)
            assert len(lines) == 1 and f"being written by process {first.pid}" in lines[0]
            assert time.time() - t0 < 10
        with pytest.raises(OutputBusy):
            gd.simulate(cfg, progress=False, out=out)
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    FileLock(out).acquire().release()       # a killed writer leaves no lock behind
    assert gd.load(out).interrupted


def _pids_of_workers(parent: int) -> list[int]:
    return [p for p in children(parent) if running(p)]


def _two_cases_on_two_workers(command: str, out, cycles: int) -> list[str]:
    """A `sweep` or `frf` command of two short-lived beds (0.3 and 0.5 kg), each run for
    `cycles` cycles on a worker of its own."""
    common = ["--set", "run.settle_time=0", "--set", "excitation.ramp_cycles=0",
              "--out", str(out), "--workers", "2"]
    if command == "sweep":
        return [*GRANUDAMP, "sweep", "--masses", "0.3", "0.5", "--fixed-length",
                "--set", f"run.cycles={cycles}", *common]
    return [*GRANUDAMP, "frf", "--masses", "0.3", "0.5", "--frequencies", "25",
            "--cycles", str(cycles), "--max-cycles", str(cycles), *common]


@pytest.mark.parametrize("command", ["sweep", "frf"])
def test_workers_end_when_their_parent_is_killed(tmp_path, command):
    cmd = _two_cases_on_two_workers(command, tmp_path / f"{command}.h5", cycles=400)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    try:
        assert wait_for(lambda: len(_pids_of_workers(proc.pid)) >= 2, 60)
        workers = _pids_of_workers(proc.pid)
        time.sleep(0.5)                         # the workers are computing
        os.kill(proc.pid, signal.SIGKILL)       # the parent only
        proc.wait()
        assert wait_for(lambda: not any(running(p) for p in workers), 10), workers
        proc.stdout.read()                      # nobody holds the pipe: it ends
    finally:
        for p in _pids_of_workers(proc.pid):
            os.kill(p, signal.SIGKILL)
        proc.stdout.close()


def _default_sigint():              # Ctrl-C as at a terminal, also under a background job
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("command,how", [("sweep", signal.SIGINT), ("sweep", signal.SIGTERM),
                                         ("frf", signal.SIGINT)])
def test_a_signal_to_the_parent_alone_stops_its_computing_workers(tmp_path, command, how):
    """kill -INT or kill -TERM of the sweep's process (a batch system's, or a user's who
    is not at its terminal, so the workers get no signal of their own): the sweep stops
    its running cases and exits at once with 130 / 143, not after they finish."""
    cmd = _two_cases_on_two_workers(command, tmp_path / f"{command}.h5", cycles=10000)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)
    try:
        assert wait_for(lambda: len(_pids_of_workers(proc.pid)) >= 2, 60)
        workers = _pids_of_workers(proc.pid)
        time.sleep(1.0)                         # the workers are computing
        os.kill(proc.pid, how)                  # the parent only
        _, err = proc.communicate(timeout=20)   # each case needs minutes
        assert proc.returncode == (130 if how == signal.SIGINT else 143), err[-2000:]
        assert wait_for(lambda: not any(running(p) for p in workers), 5), workers
        lines = error_lines(err)
        assert len(lines) == 1 and "interrupted" in lines[0], lines
        assert not parts_left(tmp_path)
    finally:
        for p in _pids_of_workers(proc.pid):
            os.kill(p, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_a_replica_set_stopped_by_its_parent_begins_no_queued_replica(tmp_path):
    """Three replicas on two processes, SIGTERM to the command alone: the two running
    replicas stop at their next kernel call, the third, queued, is not begun (it would
    run until killed after the grace), and the files so far are whole and resumable."""
    out = tmp_path / "run.h5"
    two_cores = ("import os, sys; os.cpu_count = lambda: 2  # 2 processes on any machine\n"
                 "from granudamp.cli import main; sys.exit(main(sys.argv[1:]))")
    cmd = [sys.executable, "-c", two_cores, "run", "--mass", "0.5", "--replicas", "3",
           "--set", "run.cycles=3000", "--set", "run.settle_time=0.02", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert wait_for(lambda: out.exists() and committed_samples(out) > 0, 60)
        t0 = time.time()
        os.kill(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
        took = time.time() - t0
        assert proc.returncode == 143, err[-2000:]
        assert took < 8, took                   # below the 10 s grace: nothing was killed
        assert not parts_left(tmp_path)
        assert gd.load(out).interrupted
        assert not (tmp_path / "run.replica2.h5").exists()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("front", ["python", "solver"])
def test_ctrl_c_exits_130_and_the_run_resumes(tmp_path, front):
    cfg = tiny_case(400, 0)
    nml = cfg.to_namelist(tmp_path / "case.nml")
    out = tmp_path / "run.h5"
    cmd = ([*GRANUDAMP, "run", str(nml), "--out", str(out)] if front == "python"
           else [solver_path(), str(nml), str(out)])
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert wait_for(lambda: out.exists() and committed_samples(out) > 0, 60)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-2000:]
    assert not (tmp_path / "run.h5.lock").exists()
    part = gd.load(out)
    assert part.interrupted and len(part.t) < part.info["nsamples"]
    # analyze says first, in one line, that the file is incomplete
    a = subprocess.run([*GRANUDAMP, "analyze", str(out)], capture_output=True, text=True,
                       timeout=60)
    first = a.stdout.splitlines()[0] if a.stdout else a.stderr
    assert "INCOMPLETE" in first and f"{len(part.t)} of {part.info['nsamples']}" in first
    # re-running the command does not wipe the interrupted file; it says --resume
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert again.returncode == 2 and "--resume" in error_lines(again.stderr)[-1]
    assert len(gd.load(out).t) == len(part.t)


def test_sigterm_stops_a_run_with_143_and_its_file_resumes(tmp_path):
    """SIGTERM (a batch system's stop) ends `granudamp run` as Ctrl-C does, its file kept
    and resumable, with 128 + 15 as its status, the documented one."""
    cfg = tiny_case(400, 0)
    nml = cfg.to_namelist(tmp_path / "case.nml")
    out = tmp_path / "run.h5"
    proc = subprocess.Popen([*GRANUDAMP, "run", str(nml), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert wait_for(lambda: out.exists() and committed_samples(out) > 0, 60)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err[-2000:]
    assert "continue with granudamp run --resume" in err
    part = gd.load(out)
    assert part.interrupted and len(part.t) < part.info["nsamples"]


@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("faults")
    cfg = tiny_case(6, 5)
    res = gd.simulate(cfg, progress=False, out=folder / "run.h5")
    return folder / "run.h5", res


def _main(capsys, *argv):
    """granudamp's exit status and the error lines of its stderr, run in this process."""
    from granudamp.cli import main

    capsys.readouterr()
    rc = main(list(argv))
    return rc, error_lines(capsys.readouterr().err)


def test_an_output_is_never_an_input_nor_an_existing_file_without_overwrite(tmp_path, capsys,
                                                                             result_file):
    path, res = result_file
    before = path.read_bytes()
    nml = tiny_case(1, 0).to_namelist(tmp_path / "case.nml")
    gif = tmp_path / "bed.gif"
    gif.write_bytes(b"GIF89a")
    for cmd in (["export", str(path), "--format", "xdmf", "--out", str(path)],
                ["export", str(path), "--format", "lammps", "--out", str(path), "--overwrite"],
                ["animate", str(path), "--out", str(gif)],
                ["predict", str(path), "--frequencies", "25", "--out", str(path)],
                ["run", str(nml), "--out", str(path)],
                ["run", str(nml), "--out", str(nml), "--overwrite"],
                ["sweep", "--case", str(nml), "--out", str(nml)],
                ["frf", "--case", str(nml), "--frequencies", "25", "--out", str(nml)]):
        rc, lines = _main(capsys, *cmd)
        assert rc == 2, (cmd, lines)
        assert len(lines) == 1 and ("--out" in lines[0] or "--overwrite" in lines[0]), lines
    assert path.read_bytes() == before and gif.read_bytes() == b"GIF89a"
    solver = subprocess.run([solver_path(), str(nml), str(path)], capture_output=True, text=True)
    assert solver.returncode == 2 and "--overwrite" in solver.stderr
    solver = subprocess.run([solver_path(), str(nml), str(nml), "--overwrite"],
                            capture_output=True, text=True)
    assert solver.returncode == 2 and "namelist" in solver.stderr
    assert path.read_bytes() == before
    from granudamp.export import export_lammps_dump

    dump = export_lammps_dump(path, tmp_path / "a.dump")
    with pytest.raises(OutputExists):
        export_lammps_dump(path, dump)
    assert export_lammps_dump(path, dump, overwrite=True) == dump


def test_an_unwritable_output_exits_3_in_both_front_ends(tmp_path):
    nml = tiny_case(1, 0).to_namelist(tmp_path / "case.nml")
    out = tmp_path / "no" / "such" / "dir" / "r.h5"
    for cmd in ([*GRANUDAMP, "run", str(nml), "--out", str(out)], [solver_path(), str(nml), str(out)]):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 3, proc.stderr
        lines = error_lines(proc.stderr)
        assert len(lines) == 1 and "cannot write" in lines[0] and str(out) in lines[0], lines


def test_the_solver_takes_an_output_path_of_any_length(tmp_path):
    nml = tiny_case(1, 0).to_namelist(tmp_path / "case.nml")
    deep = tmp_path
    while len(str(deep)) < 1100:
        deep = deep / ("d" * 100)
    deep.mkdir(parents=True)
    out = deep / "result.h5"
    proc = subprocess.run([solver_path(), str(nml), str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert len(str(out)) > 1024 and gd.load(out).complete


@pytest.mark.parametrize("kind", ["lammps", pytest.param("gif", marks=pytest.mark.slow)])
def test_kill_9_while_writing_leaves_the_old_output_whole(tmp_path, result_file, kind):
    path, _ = result_file
    out = tmp_path / ("run.dump" if kind == "lammps" else "bed.gif")
    cmd = ([*GRANUDAMP, "export", str(path), "--format", "lammps", "--out", str(out)]
           if kind == "lammps" else
           [*GRANUDAMP, "animate", str(path), "--out", str(out), "--max-frames", "4"])
    assert subprocess.run(cmd, capture_output=True, timeout=120).returncode == 0
    good = out.read_bytes()
    proc = subprocess.Popen([*cmd, "--overwrite"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    # kill once the new version is being written
    wait_for(lambda: any(".part" in p.name for p in tmp_path.iterdir()), 60, step=0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert out.read_bytes() == good                   # the old one, whole (never a part)
    # the next writer removes what the killed one left
    assert subprocess.run([*cmd, "--overwrite"], capture_output=True, timeout=120).returncode == 0
    assert out.read_bytes() == good
    assert parts_left(tmp_path) == []


def test_a_truncated_result_is_refused_at_once_naming_it(tmp_path, capsys):
    cfg = tiny_case(8, 5)
    nml = cfg.to_namelist(tmp_path / "case.nml")
    files = []
    done = tmp_path / "done.h5"
    gd.simulate(cfg, progress=False, out=done)
    files.append(done)
    killed = tmp_path / "killed.h5"           # a file still flagged open by its writer
    proc = subprocess.Popen([solver_path(), str(nml), str(killed)], stderr=subprocess.DEVNULL,
                            env=dict(os.environ, GRANUDAMP_CHECKPOINT_SECONDS="0.05"))
    assert wait_for(lambda: killed.exists() and committed_samples(killed) > 0, 60)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    files.append(killed)
    for f in files:
        size = f.stat().st_size
        for keep in (0.1, 0.5, 0.9):
            cut = tmp_path / f"cut_{keep}_{f.name}"
            with open(f, "rb") as src, open(cut, "wb") as dst:
                dst.write(src.read(int(size * keep)))
            t0 = time.time()
            with pytest.raises(OSError, match=str(cut)):
                gd.load(cut)
            assert time.time() - t0 < 1.0
        for command in (["analyze", str(cut)], ["run", "--resume", str(cut)],
                        ["export", str(cut), "--out", str(tmp_path / "x.xdmf")]):
            rc, lines = _main(capsys, *command)
            assert rc == 2, lines
            assert len(lines) == 1 and "truncated" in lines[0] and str(cut) in lines[0], lines


FAST = ["run.cycles=4", "run.settle_time=0.01", "excitation.ramp_cycles=1"]


def test_a_broken_case_file_is_named_and_computed_again_and_a_broken_index_rebuilt(tmp_path):
    out = tmp_path / "s.h5"
    kw = dict(masses=[0.2, 0.4], out=out, overrides=FAST, analysis_cycles=2, precision=None,
              progress=False, workers=1)
    first = gd.sweep(**kw)
    case = gd.sweepfile.case_dir(out) / f"{first.names[0]}.h5"
    data = case.read_bytes()
    case.write_bytes(data[: len(data) // 3])
    with pytest.warns(RuntimeWarning, match=str(case)):
        again = gd.sweep(**kw)
    assert again.computed == [first.names[0]] and again.skipped == [first.names[1]]
    assert again.names == first.names
    np.testing.assert_array_equal(again.summary["xi"], first.summary["xi"])
    index = out.read_bytes()
    out.write_bytes(index[: len(index) // 2])
    with pytest.raises(ValueError, match="running the same sweep again rebuilds it"):
        gd.load_sweep(out)
    with pytest.warns(RuntimeWarning, match="rebuilt from its 2 case files"):
        third = gd.sweep(**kw)
    assert third.computed == [] and sorted(third.skipped) == sorted(first.names)
    np.testing.assert_array_equal(third.summary["xi"], first.summary["xi"])
    with h5py.File(out) as f:
        assert f.attrs["format"] == "granudamp-sweep"
    assert parts_left(tmp_path) == []


def test_a_sweep_on_a_full_disk_ends_in_one_line_and_exit_3(tmp_path):
    cmd = [*GRANUDAMP, "sweep", "--masses", "0.2", "--fixed-length", "--workers", "1",
           "--analysis-cycles", "2"] + [w for s in FAST for w in ("--set", s)]
    with small_disk(tmp_path, 0.02) as (disk, limit):
        out = disk / "s.h5"
        proc = subprocess.run([*cmd, "--out", str(out)], capture_output=True, text=True,
                              timeout=120, preexec_fn=limit)
        assert proc.returncode == 3, proc.stderr[-2000:]
        err = proc.stderr.replace("\r", "\n")
        assert "Traceback" not in err and err.count("error: cannot write") == 1, err[-2000:]
        assert [p for p in disk.rglob("*") if ".part" in p.name or p.suffix == ".lock"] == []


def test_a_damaged_result_is_refused_in_one_line_and_never_hangs(tmp_path, capsys):
    """Bit flips in the metadata of a file a killed run left (SWMR read mode, where
    HDF5 retries a bad checksum for hours by default)."""
    import random

    cfg = tiny_case(6, 5)
    nml = cfg.to_namelist(tmp_path / "case.nml")
    killed = tmp_path / "killed.h5"
    proc = subprocess.Popen([solver_path(), str(nml), str(killed)], stderr=subprocess.DEVNULL,
                            env=dict(os.environ, GRANUDAMP_CHECKPOINT_SECONDS="0.05"))
    assert wait_for(lambda: killed.exists() and committed_samples(killed) > 0, 60)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    data = killed.read_bytes()
    rng = random.Random(7)
    refused = 0
    for trial in range(12):
        b = bytearray(data)
        for _ in range(4):
            k = rng.randrange(0, min(len(b), 64 * 1024))       # where the metadata is
            b[k] ^= 1 << rng.randrange(8)
        flipped = tmp_path / f"flip{trial}.h5"
        flipped.write_bytes(bytes(b))
        t0 = time.time()
        rc, lines = _main(capsys, "analyze", str(flipped))
        assert time.time() - t0 < 5
        assert rc in (0, 2), lines
        if rc == 2:
            refused += 1
            assert len(lines) == 1 and "Traceback" not in lines[0], lines
    assert refused >= 1


def _interrupted_file(cfg, path, callbacks, **kwargs):
    """The run of `cfg` streamed to `path` and stopped by Ctrl-C at its `callbacks`-th
    progress call (its kernel calls lengthen, so a later stop holds more samples), as
    the file holds it; `kwargs` go to simulate."""
    interrupted_run(cfg, callbacks, out=path, **kwargs)
    return gd.load(path)


@pytest.mark.parametrize("precision", [None, 1e-9])
def test_a_resume_killed_as_it_wrote_is_continued_from_the_part_it_left(tmp_path,
                                                                        monkeypatch, precision):
    """kill -9 during a resume of F leaves F.<pid>.part (still marked open for writing by
    its killed writer) and its lock: F's samples and those the resume computed after
    them.  The next resume continues from that part's run, computes only the rest, keeps
    F's replica mark, leaves no part or lock, and ends as the run in one go.  Also for a
    run to a precision (never reached here: it runs to its longest), whose killed part
    records its case lengthened to its longest and the file the case as given."""
    from granudamp.result import mark_replica, replica_of

    sim = sys.modules["granudamp.simulate"]
    cfg = tiny_case(40 if precision is None else 10, granule_every=50)
    longest = {} if precision is None else {"precision": precision, "max_cycles": 40}
    path = tmp_path / "run.h5"
    short = _interrupted_file(cfg, path, 2, **longest)
    mark_replica(path, tmp_path / "main.h5", 3)
    proc = subprocess.Popen([sys.executable, "-c", "import granudamp as gd, sys; "
                             "gd.resume(sys.argv[1], progress=False)", str(path)])
    part = tmp_path / f"run.h5.{proc.pid}.part"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        time.sleep(0.1)
        try:
            if len(gd.load(part).t) > len(short.t) + 300:
                break
        except (OSError, ValueError, KeyError, RuntimeError):
            continue
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    left = gd.load(part)
    assert len(short.t) + 300 < len(left.t) < left.info["nsamples"]
    started, real = [], sim.simulate

    def recording(cfg, state=None, *args, history=None, **kwargs):
        started.append(len(history.t))
        return real(cfg, state, *args, history=history, **kwargs)

    monkeypatch.setattr(sim, "simulate", recording)
    full = gd.resume(path, progress=False)
    assert started == [len(left.t)]
    assert full.complete and replica_of(path) == (tmp_path / "main.h5", 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.h5"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # (a precision not reached: it says so)
        whole = real(cfg, progress=False, **longest)
    np.testing.assert_array_equal(full.x_m, whole.x_m)


def test_a_part_name_with_other_digits_than_ascii_is_left_alone(tmp_path):
    """str.isdigit() takes '²' for a digit and int() then fails: a file named like a part
    with such a pid made every new result file in its folder fail."""
    from granudamp.safefile import remove_stale_parts

    odd = tmp_path / "run.h5.\u00b23.part"
    odd.write_bytes(b"not a part")
    assert remove_stale_parts(tmp_path / "run.h5") == []
    gd.simulate(tiny_case(1), out=tmp_path / "run.h5", progress=False)
    assert odd.read_bytes() == b"not a part"


def test_a_part_that_does_not_continue_the_file_is_not_taken_for_its_run(tmp_path):
    """A dead writer's part of another run (another case written to the same name) is
    removed, and the resume continues the file's own samples."""
    cfg = tiny_case(4)
    path = tmp_path / "run.h5"
    short = _interrupted_file(cfg, path, 2)
    other = cfg.copy()
    other.primary.mass *= 1.5
    _interrupted_file(other, tmp_path / "other.h5", 4)
    dead = subprocess.Popen(["true"])
    dead.wait()
    part = tmp_path / f"run.h5.{dead.pid}.part"
    shutil.move(tmp_path / "other.h5", part)
    full = gd.resume(path, progress=False)
    assert full.complete and not part.exists()
    np.testing.assert_array_equal(full.x_m[:len(short.t)], short.x_m)
    np.testing.assert_array_equal(full.x_m, gd.simulate(cfg, progress=False).x_m)


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def test_ctrl_c_before_a_run_writes_says_nothing_was_written(tmp_path, capsys, monkeypatch):
    from granudamp.cli import main

    monkeypatch.setattr(gd, "simulate", _interrupt)        # as Ctrl-C while settling
    out = tmp_path / "r.h5"
    assert main(["run", "spheres", "--mass", "0.1", "--out", str(out)]) == 130
    assert "interrupted while settling the bed: nothing was written" in capsys.readouterr().err
    assert not out.exists()


def test_ctrl_c_after_a_run_wrote_says_its_work_is_kept(tmp_path, capsys, monkeypatch):
    from granudamp.cli import main

    def write_then_interrupt(cfg, *, out, **kwargs):
        out.write_bytes(b"samples")
        raise KeyboardInterrupt
    monkeypatch.setattr(gd, "simulate", write_then_interrupt)
    assert main(["run", "spheres", "--mass", "0.1", "--out", str(tmp_path / "r.h5")]) == 130
    err = capsys.readouterr().err
    assert "finished work is kept" in err and "nothing was written" not in err


def test_ctrl_c_before_a_sweep_case_finished_says_no_case_was_written(tmp_path, capsys,
                                                                      monkeypatch):
    from granudamp.cli import main

    monkeypatch.setattr(sys.modules["granudamp.sweep"], "run_case", _interrupt)
    assert main(["sweep", "--case", "spheres", "--masses", "0.1", "--fixed-length",
                 "--workers", "1", "--out", str(tmp_path / "s.h5")]) == 130
    err = capsys.readouterr().err
    assert "interrupted before a case finished: no case was written" in err
    assert "finished work is kept" not in err


def test_ctrl_c_before_a_frequency_step_finished_says_no_step_was_written(tmp_path, capsys,
                                                                        monkeypatch):
    from granudamp.cli import main

    monkeypatch.setattr(sys.modules["granudamp.frf"], "run_step", _interrupt)
    assert main(["frf", "--masses", "0.3", "--frequencies", "25", "--workers", "1",
                 "--out", str(tmp_path / "f.h5")]) == 130
    err = capsys.readouterr().err
    assert "interrupted before a frequency step finished: no step was written" in err
    assert "finished work is kept" not in err


def test_the_estimates_before_a_resume_and_a_replica_set_are_for_what_they_will_run(
        tmp_path, caplog):
    """A resumed run announces the samples it has left and their time, not the whole run's
    alone; `run --replicas R` announces the wall time of its R runs on its processes."""
    import logging

    from granudamp.simulate import _progress

    cfg = tiny_case(4, 0)
    info = cfg.validate()
    with caplog.at_level(logging.INFO, logger="granudamp"):
        bar, _ = _progress(None, info["nsamples"] // 4, info, cfg.to_namelist_text())
        bar.close()
    first = caplog.records[0].getMessage()
    assert f"{info['nsamples'] // 4} of its {info['nsamples']} samples left, about" in first
    nml = cfg.replace(run__cycles=10).to_namelist(tmp_path / "case.nml")   # past its ramp
    run = subprocess.run([*GRANUDAMP, "run", str(nml), "--replicas", "3", "--out",
                          str(tmp_path / "r.h5")], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    line = next(x for x in run.stderr.splitlines() if "3 replicas" in x)
    assert re.search(r"on \d processes: about \d+ (s|min \d+ s) of wall time$", line), line
