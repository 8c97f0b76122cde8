"""Worker processes of sweeps, frequency responses and replica sets.

A pool's workers end with the process that made them (:func:`die_with_parent`), also
when it is killed with ``kill -9``, and they stop when it stops (:func:`stop_workers`):
a sweep that is interrupted, by Ctrl-C at its terminal or by a signal sent to its
process alone (``kill -INT``, a batch system's SIGTERM), ends its running cases and
exits at once instead of waiting for them.  A worker keeps nothing of its own that
a stop could lose: the parent writes every finished record, and a run that writes its
own file (a replica's) closes it as an interrupted run does, ready to be resumed.

In a worker, SIGTERM during a run, from its file's opening to its closing, is noted
(:class:`granudamp.simulate._StopRequest`): the run stops at its next kernel call and
closes its file, and the worker begins no further task (:func:`stop_asked`). Outside a
run a worker holds nothing to lose, and SIGTERM ends it at once (settling included).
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

from .kernel import release_threads

__all__ = ["worker_pool", "stop_workers", "die_with_parent", "stop_asked",
           "note_stop", "STOP_GRACE"]

#: how long a stopped worker has to end its run cleanly before it is killed [s]; a run
#: acts on SIGTERM between kernel calls of about 0.25 s and then closes its file
STOP_GRACE = 10.0

#: this process is a pool's worker, and it was asked to stop (by a signal); a worker
#: is one process of one pool, so this is the process's own state, not shared
_stop = {"worker": False, "asked": False}


def stop_asked() -> bool:
    """Has this process, a pool's worker, been asked to stop (SIGTERM from its parent,
    or Ctrl-C at the terminal during a run)?"""
    return _stop["asked"]


def note_stop() -> None:
    """A stop signal reached a run in this process (its handler calls this): in a
    worker, it begins no further task.  Elsewhere nothing: a run that Ctrl-C stopped in
    an interactive session leaves the next run free to start."""
    if _stop["worker"]:
        _stop["asked"] = True


def _unless_stopped(fn, *args, **kwargs):
    """Run a task in a worker, unless the parent has asked it to stop."""
    if _stop["asked"]:
        raise KeyboardInterrupt("stopped by the parent process")
    return fn(*args, **kwargs)


def _recording(ctx, started: list):
    """The multiprocessing context `ctx`, whose processes are also appended to `started`
    as they are made: a pool given it (``mp_context``) records every worker it starts,
    with any start method, through the pool's public interface alone."""
    class Recording(type(ctx)):
        def Process(self, *args, **kwargs):     # noqa: N802 - the context's own name
            p = ctx.Process(*args, **kwargs)
            started.append(p)
            return p

    return Recording()


class _Pool(ProcessPoolExecutor):
    """A process pool whose tasks are not begun once their worker is asked to stop.  As
    a context manager it stops its workers on every way out of the block but its end
    (Ctrl-C, SIGTERM, an error, a generator closed: :func:`stop_workers`).

    :attr:`started` is every worker process it has started (its multiprocessing
    context records them as they are made, :func:`_recording`), which
    :func:`stop_workers` stops.

    A task handed to it may fork its workers (a forked pool starts them all at its first
    task), so the OpenMP threads of this thread's runs are ended first
    (:func:`granudamp.kernel.release_threads`; the forking thread is the only one a
    child keeps): a worker forked while they live would
    wait for them forever at its first run on two threads.  The next run here starts
    them again."""

    def __init__(self, max_workers: int, context, **kwargs):
        self.started: list = []
        super().__init__(max_workers=max_workers, mp_context=_recording(context, self.started),
                         **kwargs)

    def submit(self, fn, /, *args, **kwargs):
        release_threads()
        return super().submit(_unless_stopped, fn, *args, **kwargs)

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:            # every task done: nothing is running
            self.shutdown(wait=False, cancel_futures=True)
        else:
            stop_workers(self)
        return False


def die_with_parent(parent: int, forked: bool | None = None, show=None) -> None:
    """Initializer of a worker process: end it when the process `parent` ends (on Linux
    the kernel sends SIGKILL at once, PR_SET_PDEATHSIG; elsewhere a watch thread looks
    every second).

    The worker leaves Ctrl-C to its parent (SIGINT ignored outside a run; a run still
    stops on it, see :class:`granudamp.simulate._StopRequest`) and ends on SIGTERM
    outside a run: so Ctrl-C at a terminal, which reaches the whole process group, is
    answered once, by the parent, which then stops its workers (:func:`stop_workers`).
    `forked`: the worker was forked from `parent` (None: multiprocessing's start method
    says).  `show`: the parent's way of showing a warning (the command line's one line,
    ``granudamp: warning: ...``), installed here for a worker that was not forked and so
    inherits nothing of it."""
    _stop.update(worker=True, asked=False)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # a run cut short here is the parent's stop, which the parent reports in one line
    warnings.filterwarnings("ignore", message="interrupted at t = ", category=RuntimeWarning)
    if show is not None:
        warnings.showwarning = show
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

    if forked is None:
        forked = multiprocessing.get_start_method(allow_none=True) in (None, "fork")
    if (forked and os.getppid() != parent) or not alive():   # it died before we got here
        os._exit(1)

    def watch():
        while alive() and (not forked or os.getppid() == parent):
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="granudamp-parent-watch", daemon=True).start()


def worker_pool(workers: int, context=None) -> ProcessPoolExecutor:
    """A process pool of `workers` processes that end with this process
    (:func:`die_with_parent`); used as ``with worker_pool(n) as pool:``, its workers stop
    when the block's work is cut short (:func:`stop_workers`).

    context: the multiprocessing context (or start method, "fork", "spawn",
    "forkserver") the workers are started with; default: multiprocessing's."""
    if context is None or isinstance(context, str):
        context = multiprocessing.get_context(context)
    forked = context.get_start_method() == "fork"     # (a forked worker inherits it all)
    return _Pool(workers, context, initializer=die_with_parent,
                 initargs=(os.getpid(), forked, None if forked else _warning_format()))


def _warning_format():
    """How this process shows a warning, for workers that do not inherit it: the
    command line's one line while a command runs (granudamp.cli.warning_format), else
    None (Python's own)."""
    cli = sys.modules.get("granudamp.cli")
    return None if cli is None else cli.warning_format()


def stop_workers(pool: ProcessPoolExecutor, grace: float = STOP_GRACE) -> None:
    """Cut `pool`'s work short: drop the tasks not started, ask the workers to stop
    (SIGTERM: a run ends cleanly at its next kernel call, a task handed to a worker but
    not begun is refused), and kill a worker still there after `grace` seconds.
    Returns when no worker is left.

    ``shutdown(cancel_futures=True)`` alone leaves a running task computing to its end,
    and the interpreter waits for it at exit."""
    processes = [p for p in getattr(pool, "started", ()) if _started(p)]
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.terminate()                   # SIGTERM, unless it has ended
    deadline = time.monotonic() + grace
    for p in processes:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join()


def _started(p) -> bool:
    """Has the process `p` been started (and not closed)?"""
    try:
        return p.pid is not None
    except ValueError:                  # closed: it has ended and been released
        return False
