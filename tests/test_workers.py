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
