"""How a machine's cores are shared between worker processes and the kernel's threads.

A run's kernel steps on ``run.threads`` OpenMP threads; sweeps, frequency responses and
replica sets run several runs side by side in worker processes.  By default they keep
workers x threads <= cores: given the threads of each run, as many workers as that
leaves room for (:func:`share_cores`).
"""

from __future__ import annotations

import os

from .errors import ConfigError

__all__ = ["check_threads", "share_cores"]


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
    many as keep workers x threads <= cores (at least one); threads None: the cores."""
    cores = int(cores or os.cpu_count() or 1)
    return int(workers) if workers else max(1, cores // max(1, int(threads or 1)))
