"""Streaming output: the result file grows as the run goes, readable at every moment,
kept whole by a kill, and memory that does not grow with the run."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import granudamp as gd
from beds import sampled_every_step, wide_bed
from conftest import solver_path
from granudamp.resultfile import FileArray


def bed(number=1000, steps=200):
    """A wide bed (benchmarks/bench_scaling.py's) sampled, snapshots and all, every step."""
    return sampled_every_step(wide_bed(number), steps)


def peak_mb(cmd) -> float:
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0, proc.stderr.read().decode()
    return usage.ru_maxrss / 1024.0


@pytest.mark.slow
@pytest.mark.parametrize("front", ["solver", "python"])
def test_memory_does_not_grow_with_the_run(tmp_path, front):
    """1000 granules, a snapshot a step: 1600 steps hold 55 MB more samples than 400
    steps; streamed, the peak memory grows by at most the kernel's snapshot blocks (two of
    at most 16 MB, which a run fills as its calls lengthen, so a short run may not reach
    them: the growth is 14-16 MB here), well below the 55 MB of a run held in memory."""
    peaks, sizes = [], []
    for steps in (400, 1600):
        nml = bed(steps=steps).to_namelist(tmp_path / f"c{steps}.nml")
        out = tmp_path / f"{front}{steps}.h5"
        cmd = ([solver_path(), str(nml), str(out)] if front == "solver" else
               [sys.executable, "-m", "granudamp", "run", str(nml), "--out", str(out)])
        peaks.append(peak_mb(cmd))
        res = gd.load(out)
        assert res.z_h.shape == (steps + 1, 1000)
        sizes.append(8 * sum(a.size for a in (*res.series.values(), *res.granules.values()))
                     / 2**20)                  # the samples' bytes (the file is compressed)
    grown = sizes[1] - sizes[0]
    assert grown > 50
    import importlib

    blocks = 2 * importlib.import_module("granudamp.simulate")._SNAPSHOT_BYTES / 2**20  # [MB]
    assert blocks < 0.6 * grown
    assert peaks[1] - peaks[0] < blocks, (peaks, sizes)


def test_a_streamed_run_is_the_run_and_its_granules_are_read_when_used(tmp_path):
    cfg = bed(number=60, steps=300)
    cfg.output.granule_every = 7
    held = gd.simulate(cfg, progress=False)
    streamed = gd.simulate(cfg, progress=False, out=tmp_path / "s.h5")
    assert isinstance(streamed.granules["z_h"], FileArray)
    loaded = gd.load(tmp_path / "s.h5")
    assert isinstance(loaded.granules["omega"], FileArray)
    for res in (streamed, loaded):
        assert res.complete
        for k in ("t", "x_m", "F_gx", "impulse_cos"):
            np.testing.assert_array_equal(res.series[k], held.series[k])
        np.testing.assert_array_equal(res.energy["dissipated"], held.energy["dissipated"])
        assert res.z_h.shape == held.z_h.shape == (-(-301 // 7), 60)   # every 7th of 301
        np.testing.assert_array_equal(np.asarray(res.v_v), held.v_v)
        np.testing.assert_array_equal(res.theta[3], held.theta[3])       # one hyperslab
        np.testing.assert_array_equal(res.final_state.z_v, held.final_state.z_v)


def long_case():
    cfg = gd.default_config(total_mass=0.6)
    cfg.run.cycles = 30
    cfg.run.settle_time = 0.01
    cfg.excitation.base_acceleration = 5.0
    # a run long enough to be caught growing and killed (at the default step it can end
    # between two looks at the file)
    cfg.run.dt = cfg.validate()["contact_time"] / 32
    return cfg


@pytest.mark.slow
@pytest.mark.parametrize("front", ["solver", "python"])
def test_the_file_is_readable_while_it_is_written_and_whole_after_kill_9(tmp_path, front):
    cfg = long_case()
    nml = cfg.to_namelist(tmp_path / "case.nml")
    out = tmp_path / "long.h5"
    cmd = ([solver_path(), str(nml), str(out)] if front == "solver" else
           [sys.executable, "-m", "granudamp", "run", str(nml), "--out", str(out)])
    env = dict(os.environ, GRANUDAMP_CHECKPOINT_SECONDS="0.05")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    seen, deadline = [], time.time() + 120
    while time.time() < deadline and proc.poll() is None and len(seen) < 4:
        if out.exists():
            try:
                part = gd.load(out)          # while the writer has it open
            except (OSError, KeyError):      # created, datasets not yet made
                time.sleep(0.02)
                continue
            k = len(part.t)
            assert part.interrupted          # until the run has ended
            assert np.all(np.diff(part.t) > 0) and len(part.energy["input"]) == k
            if k > 1 and (not seen or k > seen[-1]):
                seen.append(k)
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(seen) >= 2, f"the file did not grow while the run went on: {seen}"
    part = gd.load(out)                      # readable after kill -9
    assert part.interrupted and not part.complete
    assert seen[-1] <= len(part.t) < part.info["nsamples"]
    full = gd.resume(out, progress=False)
    assert full.complete and gd.load(out).complete
    ref = gd.simulate(cfg, progress=False)
    np.testing.assert_allclose(full.x_m, ref.x_m, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(full.energy["dissipated"], ref.energy["dissipated"], rtol=1e-11,
                               atol=1e-18)
    np.testing.assert_allclose(np.asarray(full.z_v), ref.z_v, rtol=1e-12, atol=1e-15)


def test_a_run_too_big_to_hold_is_refused_unless_streamed(tmp_path):
    cfg = bed(number=5000, steps=10)
    cfg.run.duration = 2.0
    cfg.run.output_every = 1
    with pytest.raises(gd.ConfigError, match="out="):
        gd.simulate(cfg, progress=False)


def _short_run(front, cycles, tmp_path, i):
    """A short run of a small bed by `front` (the solver or `granudamp run`), started:
    its process and its file."""
    cfg = gd.default_config(total_mass=0.3)
    cfg.run.cycles, cfg.run.settle_time = cycles, 0.0
    nml = cfg.to_namelist(tmp_path / "c.nml")
    out = tmp_path / f"r{i}.h5"
    cmd = ([solver_path(), str(nml), str(out)] if front == "solver" else
           [sys.executable, "-m", "granudamp", "run", str(nml), "--out", str(out)])
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True), out


@pytest.mark.parametrize("front", ["solver", "python"])
def test_a_reader_looking_in_as_the_run_ends_does_not_make_it_fail(tmp_path, front):
    """The final attributes are set by reopening the file once the SWMR writer has
    closed it; a reader that has it open just then (HDF5's shared lock) made that reopen
    fail with EAGAIN, and the run exit 3 with its file marked interrupted, in 6 runs of
    10.  The writer now waits for the reader.  Four short runs, read in a tight loop from
    the moment they hold a sample (a running file, as a user looks at it)."""
    from granudamp.resultfile import open_result

    for i in range(4):
        proc, out = _short_run(front, 3, tmp_path, i)
        reads = 0
        while proc.poll() is None:              # (from its first sample: a running file)
            try:
                with open_result(out) as f:
                    reads += int(f["state/current"][()]) >= 0
            except (OSError, KeyError):        # not yet made, or being made
                time.sleep(0.001)
        err = proc.stderr.read()
        assert proc.returncode == 0, err
        assert reads > 0
        assert gd.load(out).complete


def test_a_reader_that_keeps_the_file_open_is_named_when_the_wait_runs_out(tmp_path):
    """A reader in another process holding the file open longer than the writer waits
    (a notebook's open h5py.File): the reopen says what holds it, in one line."""
    from granudamp import safefile

    cfg = gd.default_config(total_mass=0.3)
    cfg.run.cycles, cfg.run.settle_time = 1, 0.0
    out = tmp_path / "held.h5"
    assert gd.simulate(cfg, progress=False, out=out).complete
    reader = subprocess.Popen([sys.executable, "-c", "import h5py, sys, time; "
                               "f = h5py.File(sys.argv[1], 'r'); print('open', flush=True); "
                               "time.sleep(60)", str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert reader.stdout.readline().strip() == "open"
        with pytest.raises(safefile.OutputError,
                           match=r"cannot write .*held\.h5: another process has held it open "
                                 r"to read for over 0\.2 s \(HDF5's lock\): close that reader"):
            with safefile.open_hdf5_write(out, wait=0.2):
                pass
    finally:
        reader.kill()
        reader.wait()
    with safefile.open_hdf5_write(out, wait=0.2) as f:     # let go of: at once
        assert f.attrs["interrupted"] == 0.0


def test_a_run_whose_end_a_reader_blocked_says_so_and_resume_completes_it(tmp_path,
                                                                         monkeypatch):
    """A reader that holds the file across the run's end for longer than the writer
    waits: the run fails in one line that names the reader and the resume, keeps every
    sample, and `resume` completes the file without computing anything again."""
    from granudamp import safefile

    monkeypatch.setattr(safefile, "READER_WAIT", 0.3)
    cfg = gd.default_config(total_mass=0.3)
    cfg.run.cycles, cfg.run.settle_time = 150, 0.0     # (a few s: the reader starts first)
    out = tmp_path / "blocked.h5"
    reader = subprocess.Popen([sys.executable, "-c", "import h5py, os, sys, time\n"
                               "while True:\n"
                               "    try:\n"
                               "        f = h5py.File(sys.argv[1], 'r', swmr=True); break\n"
                               "    except OSError:\n"
                               "        time.sleep(0.005)\n"
                               "print('open', flush=True); time.sleep(60)", str(out)],
                              stdout=subprocess.PIPE, text=True)
    try:
        with pytest.raises(safefile.OutputError) as failed:
            gd.simulate(cfg, progress=False, out=out)
        assert reader.stdout.readline().strip() == "open"
    finally:
        reader.kill()
        reader.wait()
    said = str(failed.value)
    assert "another process has held it open to read for over 0.3 s" in said, said
    assert f"granudamp run --resume {out} completes it" in said, said
    kept = gd.load(out)
    assert not kept.complete and len(kept.t) == kept.info["nsamples"]
    done = gd.resume(out, progress=False)
    assert done.complete and gd.load(out).complete
    np.testing.assert_array_equal(done.x_m, kept.x_m)
    assert not list(tmp_path.glob("*.part")) and not list(tmp_path.glob("*.lock"))


def test_a_replicas_mark_is_not_cut_by_a_stop_signal(tmp_path):
    """A worker writes a replica's mark into its finished file after its run, where
    SIGTERM (a stopped set) would end it at once, in the middle of HDF5's write: a file
    cut there is marked open for write and every later read refuses it.  The write holds
    the signal back and lets it act after: the process still ends by it, the file whole."""
    cfg = gd.default_config(total_mass=0.3)
    cfg.run.cycles, cfg.run.settle_time = 1, 0.0
    out = tmp_path / "run.replica1.h5"
    assert gd.simulate(cfg, progress=False, out=out).complete
    code = ("import os, signal, sys\n"
            "import h5py\n"
            "from granudamp import safefile\n"
            "signal.signal(signal.SIGTERM, signal.SIG_DFL)\n"
            "with safefile.stop_signals_deferred(), h5py.File(sys.argv[1], 'a') as f:\n"
            "    os.kill(os.getpid(), signal.SIGTERM)\n"
            "    f.attrs['replica'] = 1\n"
            "    print('written', flush=True)\n"
            "print('not reached', flush=True)\n")
    proc = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == -signal.SIGTERM, proc.stderr
    assert proc.stdout.split() == ["written"]
    done = gd.load(out)                      # readable: the write was not cut
    assert done.complete


@pytest.mark.parametrize("front", ["solver", "python"])
def test_a_result_file_is_readable_from_the_moment_it_has_its_name(tmp_path, front):
    """The file is made under a part name and renamed into place once SWMR writing has
    begun.  Made under its own name, a reader that found it in its first milliseconds
    held HDF5's lock where the writer had to take it (at the creation, and as HDF5 1.10
    starts SWMR writing), and the run failed with exit 3 in about 1 run of 25; and it
    found a file not yet readable.  Now the first look at the name finds the file whole
    and the run ends well."""
    from granudamp.resultfile import open_result

    for i in range(3):
        proc, out = _short_run(front, 1, tmp_path, i)
        while not out.exists() and proc.poll() is None:
            pass
        assert out.exists(), proc.stderr.read()
        with open_result(out) as f:              # the first look: whole, SWMR
            assert f.attrs["format"] and "state/current" in f
        proc.wait(timeout=120)
        assert proc.returncode == 0, proc.stderr.read()
        assert gd.load(out).complete
        assert not list(tmp_path.glob("*.part"))


def _ended_pid() -> int:
    """The id of a process that has ended and been reaped: no process runs under it."""
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


@pytest.mark.parametrize("front", ["solver", "python"])
def test_a_new_result_file_removes_the_parts_killed_writers_left(tmp_path, front):
    """A writer killed (kill -9) between making NAME.<pid>.part and renaming it to NAME
    leaves the part, with no sample; a new run of NAME did not look for it, and such parts
    piled up.  It now removes those whose writer no longer runs, and keeps a live one's."""
    dead = tmp_path / f"r0.h5.{_ended_pid()}.part"
    dead.write_bytes(b"")
    with subprocess.Popen(["sleep", "60"]) as writer:       # a live process's part
        live = tmp_path / f"r0.h5.{writer.pid}.part"
        live.write_bytes(b"a live writer's")
        try:
            proc, out = _short_run(front, 1, tmp_path, 0)
            proc.wait(timeout=120)
        finally:
            writer.kill()
    assert proc.returncode == 0, proc.stderr.read()
    assert gd.load(out).complete
    assert not dead.exists()
    assert live.read_bytes() == b"a live writer's"
    assert sorted(p.name for p in tmp_path.glob("*.part")) == [live.name]
