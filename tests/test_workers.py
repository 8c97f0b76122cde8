"""Worker pools (granudamp.workers): their workers stop when the work is cut short, with
every start method, and say their warnings as the command line does."""

import multiprocessing
import time

import pytest

from granudamp.workers import stop_workers, worker_pool

START_METHODS = [m for m in ("fork", "spawn", "forkserver")
                 if m in multiprocessing.get_all_start_methods()]


def _computing(pool, n: int, seconds: float = 60.0) -> list:
    """`n` tasks of `seconds` each running in `pool`: its started processes, once they
    all run one (a task of theirs has begun: the pool starts a worker per task)."""
    futures = [pool.submit(time.sleep, seconds) for _ in range(n)]
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if len(pool.started) == n and all(f.running() for f in futures):
            break
        time.sleep(0.05)
    assert len(pool.started) == n and all(p.is_alive() for p in pool.started)
    time.sleep(0.5)          # (a running future is one handed to a worker's queue)
    return list(pool.started)


def _ended(processes, within: float = 2.0) -> bool:
    """Have all `processes` ended, their exit status known within `within` seconds? (The
    pool's own thread, seeing its workers gone, reaps them too: the status is set by
    whichever thread reaps a process, a moment after the other's join returns.)"""
    deadline = time.monotonic() + within
    while any(p.exitcode is None for p in processes) and time.monotonic() < deadline:
        time.sleep(0.01)
    return all(p.exitcode is not None for p in processes)


@pytest.mark.parametrize("start", START_METHODS)
def test_stop_workers_ends_every_worker_of_a_pool_with_any_start_method(start):
    """The pool's own record of the workers it started (no private state of
    ProcessPoolExecutor): their tasks are cut short, whichever start method made
    them."""
    pool = worker_pool(2, context=start)
    workers = _computing(pool, 2)
    t0 = time.monotonic()
    stop_workers(pool, grace=5.0)
    assert _ended(workers)
    assert time.monotonic() - t0 < 5.0          # SIGTERM ended them, not the grace's kill


@pytest.mark.parametrize("start", START_METHODS)
def test_stop_workers_still_finds_the_workers_of_a_pool_already_shut_down(start):
    """shutdown(wait=False) drops the executor's own table of processes while they go
    on computing; the workers are still stopped."""
    pool = worker_pool(1, context=start)
    workers = _computing(pool, 1)
    pool.shutdown(wait=False, cancel_futures=True)
    stop_workers(pool, grace=5.0)
    assert _ended(workers)


def test_a_pool_block_cut_short_stops_its_workers():
    """`with worker_pool(n) as pool:` left by an error stops the workers at once."""
    with pytest.raises(RuntimeError):
        with worker_pool(2) as pool:
            workers = _computing(pool, 2)
            raise RuntimeError("cut short")
    assert _ended(workers)


def _shown(message: str) -> str:
    """What this process writes for a warning `message` (a task run in a worker: the
    worker's own stderr may be a forkserver's, not the test's)."""
    import io
    import warnings

    out = io.StringIO()
    warnings.showwarning(message, RuntimeWarning, "somewhere.py", 1, file=out)
    return out.getvalue()


@pytest.mark.parametrize("start", [m for m in START_METHODS if m != "fork"])
def test_workers_not_forked_show_a_warning_in_the_command_lines_one_line(start,
                                                                         monkeypatch):
    """Under spawn and forkserver (macOS; Linux from Python 3.14) a worker inherits
    nothing of the command line's warning format: its initializer installs it, so a
    warning raised in a worker reads `granudamp: warning: ...` and not Python's two
    lines with the file and source.  Outside a command, Python's own format stays."""
    from granudamp import cli

    monkeypatch.setattr(cli, "_RUNNING", [1])          # as while `granudamp ...` runs
    with worker_pool(1, context=start) as pool:
        assert pool.submit(_shown, "a worker's warning").result() == \
            "granudamp: warning: a worker's warning\n"
    monkeypatch.setattr(cli, "_RUNNING", [0])
    with worker_pool(1, context=start) as pool:
        assert pool.submit(_shown, "a library warning").result() == \
            "somewhere.py:1: RuntimeWarning: a library warning\n"


def test_a_command_run_under_spawn_shows_its_workers_warnings_in_one_line(tmp_path):
    """`granudamp run --replicas 2` with workers started by spawn: a warning each
    replica's worker raises (here one added to the replica's task) reads as the command
    line's one line."""
    import subprocess
    import sys

    script = tmp_path / "spawned.py"
    script.write_text(
        "import importlib, multiprocessing, sys, warnings\n"
        "from granudamp.cli import main\n"
        "simulate = importlib.import_module('granudamp.simulate')  # (not gd.simulate)\n"
        "start = simulate._start_replica\n"
        "def warning_start(*args, **kwargs):       # a replica's task, in its worker\n"
        "    warnings.warn(f'replica {args[1]} begins', RuntimeWarning)\n"
        "    return start(*args, **kwargs)\n"
        "if __name__ == '__main__':\n"
        "    multiprocessing.set_start_method('spawn')\n"
        "    simulate._start_replica = warning_start\n"
        "    sys.exit(main(sys.argv[1:]))\n")
    sets = ["run.cycles=6", "run.settle_time=0.01", "excitation.ramp_cycles=1",
            "output.granule_every=0"]
    proc = subprocess.run([sys.executable, str(script), "run", "--mass", "0.2",
                           *[w for s in sets for w in ("--set", s)], "--replicas", "2",
                           "--out", str(tmp_path / "run.h5")],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    said = [line for line in proc.stderr.splitlines() if " begins" in line]
    assert sorted(said) == ["granudamp: warning: replica 0 begins",
                            "granudamp: warning: replica 1 begins"], proc.stderr
    assert "RuntimeWarning" not in proc.stderr and "warnings.warn(" not in proc.stderr
