"""Worker processes of sweeps, frequency responses and replica sets.

A pool's workers end with the process that made them (:func:`die_with_parent`), also
when it is killed with ``kill -9``, and they stop when it stops (:func:`stop_workers`):
a sweep that is interrupted, by Ctrl-C at its terminal or by a signal sent to its
process alone (``kill -INT``, a batch system's SIGTERM), ends its running cases and
exits at once instead of waiting for them.  A worker keeps nothing of its own that
a stop could lose: the parent writes every finished record, and a run that writes its
own file (a replica's) closes it as an interrupted run does, ready to be resumed.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

__all__ = ["worker_pool", "stop_workers", "die_with_parent", "STOP_GRACE"]

#: how long a stopped worker has to end its run cleanly before it is killed [s]; a run
#: acts on SIGTERM between kernel calls of about 0.25 s and then closes its file
STOP_GRACE = 10.0


def die_with_parent(parent: int) -> None:
    """Initializer of a worker process: end it when the process `parent` ends (on Linux
    the kernel sends SIGKILL at once, PR_SET_PDEATHSIG; elsewhere a watch thread looks
    every second).

    The worker leaves Ctrl-C to its parent (SIGINT ignored outside a run; a run still
    stops on it, see :class:`granudamp.simulate._StopRequest`) and ends on SIGTERM: so
    Ctrl-C at a terminal, which reaches the whole process group, is answered once, by
    the parent, which then stops its workers (:func:`stop_workers`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # a run cut short here is the parent's stop, which the parent reports in one line
    warnings.filterwarnings("ignore", message="interrupted at t = ", category=RuntimeWarning)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)         # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass

    def alive() -> bool:
        try:
            os.kill(parent, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            pass
        return True

    forked = multiprocessing.get_start_method(allow_none=True) in (None, "fork")
    if (forked and os.getppid() != parent) or not alive():   # it died before we got here
        os._exit(1)

    def watch():
        while alive() and (not forked or os.getppid() == parent):
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="granudamp-parent-watch", daemon=True).start()


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool of `workers` processes that end with this process
    (:func:`die_with_parent`); stop it with :func:`stop_workers` when its work is cut
    short."""
    # forked on Linux, whatever Python's default: a worker shares the locks its parent
    # lends it (granudamp.safefile.lending_lock) and knows its parent by getppid
    context = multiprocessing.get_context("fork") if sys.platform.startswith("linux") else None
    return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=die_with_parent, initargs=(os.getpid(),))


def stop_workers(pool: ProcessPoolExecutor, grace: float = STOP_GRACE) -> None:
    """Cut `pool`'s work short: drop the tasks not started, ask the running ones to stop
    (SIGTERM: a run ends cleanly at its next kernel call, anything else at once), and
    kill a worker still there after `grace` seconds.  Returns when no worker is left.

    ``shutdown(cancel_futures=True)`` alone leaves a running task computing to its end,
    and the interpreter waits for it at exit."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            try:
                os.kill(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + grace
    for p in processes:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join()
