"""How long work reports its progress: a bar where someone watches, log lines elsewhere.

A run, a sweep and a frequency response report through :class:`Progress`:

* stderr a terminal, or a Jupyter kernel: a ``tqdm.auto`` bar (a widget in Jupyter);
* otherwise (a script whose output goes to a log, a batch job): :mod:`logging` lines at
  INFO on the ``granudamp`` logger -- one when the work starts (with its estimate), one
  every :data:`LOG_SECONDS` while it goes (done, elapsed, left) and one at its end.

If logging is not configured at all (no handler on any logger), granudamp gives its
own logger a handler to stderr, so that the lines show in a script's log without
setup; configure logging first (``logging.basicConfig(...)``) to route them
elsewhere, or set the ``granudamp`` logger's level to WARNING to silence them.
"""

from __future__ import annotations

import logging
import sys
import time

__all__ = ["Progress", "LOG_SECONDS", "logger", "duration_text", "counted"]

#: seconds between two progress lines in a log [s]
LOG_SECONDS = 5.0
logger = logging.getLogger("granudamp")


def _in_notebook() -> bool:
    """A Jupyter (IPython kernel) session?"""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    try:
        shell = ipython.get_ipython()
    except Exception:           # noqa: BLE001 - an odd IPython: not a notebook
        return False
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


def _watched() -> bool:
    """Does someone watch stderr (a terminal or a notebook), so that a bar can be drawn?"""
    if _in_notebook():
        return True
    try:
        return sys.stderr is not None and sys.stderr.isatty()
    except (AttributeError, ValueError):    # replaced or closed stderr
        return False


def _ensure_handler() -> None:
    """A stderr handler on the granudamp logger when logging is not configured at all."""
    if logger.hasHandlers():
        return
    handler = logging.StreamHandler()       # sys.stderr as it is when a line is written
    handler.setFormatter(logging.Formatter("%(asctime)s %(message)s", "%Y-%m-%d %H:%M:%S"))
    logger.addHandler(handler)
    if logger.level == logging.NOTSET:
        logger.setLevel(logging.INFO)


def counted(n: int, noun: str, plural: str | None = None) -> str:
    """A count and its noun as a person reads them: "1 case", "3 cases", "0 cases".

    `noun` is the singular; its plural is `plural` where given (``"degrees of
    freedom"``), else the noun's last word with ``-s`` (``-es`` after s, x, ch or sh,
    ``-ies`` for a consonant and y: "1 frequency", "2 frequencies"). Every count that
    granudamp prints beside a noun goes through this, so that one is never "1 cases".
    """
    n = int(n)
    if n == 1:
        return f"1 {noun}"
    if plural is None:
        if noun.endswith(("s", "x", "ch", "sh")):
            plural = noun + "es"
        elif noun.endswith("y") and noun[-2:-1] not in ("a", "e", "i", "o", "u", ""):
            plural = noun[:-1] + "ies"
        else:
            plural = noun + "s"
    return f"{n} {plural}"


def duration_text(t: float) -> str:
    """A duration t [s] as a person reads it: "42 s", "3 min 05 s", "1.5 h"."""
    t = max(0.0, t)
    if t < 60:
        return f"{t:.0f} s"
    if t < 3600:
        return f"{int(t // 60)} min {t % 60:02.0f} s"
    return f"{t / 3600:.1f} h"


class Progress:
    """Progress of `total` units of work named `what` (e.g. ``"granudamp run"``).

    progress: None or True: a bar where stderr is watched, log lines otherwise; False:
              nothing.  estimate: what the start line adds (e.g. the run's plan), and
              with `announce` a line printed above the bar too.
              initial: units already done (a resumed sweep).
    """

    def __init__(self, total: int, unit: str, what: str, progress: bool | None = None, *,
                 estimate: str = "", announce: bool = False, initial: int = 0,
                 leave: bool = True):
        self.total, self.unit, self.what = int(total), unit, what
        self.done = self.initial = int(initial)
        self.bar = None
        self.log = False
        self.t0 = self.last = time.monotonic()
        if progress is False:
            return
        if _watched():
            from tqdm.auto import tqdm

            if announce and estimate:
                print(f"{what}: {estimate}", file=sys.stderr, flush=True)

            self.bar = tqdm(total=self.total, initial=self.initial, unit=unit, desc=what,
                            leave=leave)
            return
        self.log = True
        _ensure_handler()
        head = f"{what}: started, {counted(self.total, unit)}"
        if self.initial:
            head += f" ({self.initial} done before)"
        logger.info(head + (f"; {estimate}" if estimate else ""))

    def update(self, n: int = 1, note: str | None = None) -> None:
        """`n` more units done; `note` (the last unit's result) is shown with the bar, and
        logged at once."""
        self.done += n
        if self.bar is not None:
            if note:
                self.bar.set_postfix_str(note, refresh=False)
            self.bar.update(n)
        elif self.log:
            now = time.monotonic()
            if note or now - self.last >= LOG_SECONDS:
                self.last = now
                logger.info(f"{self.what}: {self._status(now)}" + (f"; {note}" if note else ""))

    def write(self, message: str) -> None:
        """A line that must not be lost in the bar (a failure): above the bar, or a warning."""
        if self.bar is not None:
            self.bar.write(message, file=sys.stderr)
        elif self.log:
            logger.warning(message)
        else:
            print(message, file=sys.stderr)

    def close(self) -> None:
        """The end of the work (or of its part done here): the last line."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        elif self.log:
            self.log = False
            now = time.monotonic()
            state = "done" if self.done >= self.total else "stopped"
            logger.info(f"{self.what}: {state}, {counted(self.done - self.initial, self.unit)} in "
                        f"{duration_text(now - self.t0)} ({self.done}/{self.total})")

    def _status(self, now: float) -> str:
        elapsed = now - self.t0
        new = self.done - self.initial
        pct = 100.0 * self.done / self.total if self.total else 100.0
        text = (f"{self.done}/{counted(self.total, self.unit)} ({pct:.0f} %), "
                f"{duration_text(elapsed)} elapsed")
        if new > 0 and self.done < self.total:
            text += f", about {duration_text(elapsed / new * (self.total - self.done))} left"
        return text

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
