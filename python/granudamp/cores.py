"""How a machine's cores are shared between worker processes and the kernel's threads.

A run's kernel steps on ``run.threads`` OpenMP threads; sweeps, frequency responses and
replica sets run several runs side by side in worker processes.  By default they keep
workers x threads <= cores: given the threads of each run, as many workers as that
leaves room for (:func:`share_cores`).
"""

from __future__ import annotations

import os

from .errors import ConfigError
from .progress import counted

__all__ = ["available_cores", "check_threads", "oversubscription", "share_cores"]


def check_threads(threads) -> int | None:
    """`threads` as a thread count a run may have (``run.threads``: a whole number >= 1),
    or None; anything else is refused naming run.threads."""
    if threads is None:
        return None
    try:
        t = float(threads)
    except (TypeError, ValueError):
        t = float("nan")
    if isinstance(threads, bool) or not (t >= 1 and t.is_integer()):
        raise ConfigError(f"run.threads = {threads!r} is not allowed: it must be an integer "
                          ">= 1 (the OpenMP threads of each run)")
    return int(t)


def share_cores(threads: int | None, workers: int | None, cores: int | None = None) -> int:
    """Worker processes for runs of `threads` threads each: `workers` if given, else as
    many as keep workers x threads <= cores (at least one; cores by default the ones this
    process may run on, :func:`available_cores`); threads None: the cores."""
    cores = int(cores or available_cores())
    return int(workers) if workers else max(1, cores // max(1, int(threads or 1)))


def available_cores() -> int:
    """The cores this process may run on: its affinity mask where the system has one
    (a batch job's share of the machine), else the machine's."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return int(os.cpu_count() or 1)


def oversubscription(threads: int, workers: int = 1, cores: int | None = None) -> str:
    """One line when `workers` processes of `threads` threads each ask for more than the
    `cores` (default: :func:`available_cores`), which they then take turns on; '' when
    they fit."""
    cores = int(cores or available_cores())
    threads, workers = max(1, int(threads or 1)), max(1, int(workers or 1))
    if threads * workers <= cores:
        return ""
    asked = (counted(threads, "thread") if workers == 1 else
             f"{counted(workers, 'process')} x {counted(threads, 'thread')} = "
             f"{counted(threads * workers, 'thread')}")
    return (f"{asked} on {counted(cores, 'core')}: they take turns on the cores and the work runs "
            "slower than on as many threads as cores")


def warn_oversubscribed(threads: int, workers: int = 1) -> None:
    """A RuntimeWarning of one line (:func:`oversubscription`) when `workers` processes of
    `threads` threads each outnumber the cores: the work is done, slower."""
    note = oversubscription(threads, workers)
    if note:
        import warnings

        warnings.warn(note, RuntimeWarning, stacklevel=3)
