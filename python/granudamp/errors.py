"""The ways a case or a command can fail, shared by every module (no module imports
another for them)."""

from __future__ import annotations

__all__ = ["ConfigError", "SimulationError", "UnreachableError"]


class ConfigError(ValueError):
    """A configuration field is unknown or out of range (the message names it)."""


class SimulationError(RuntimeError):
    """The run failed (blow-up); ``.result`` holds the samples computed before it."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


class UnreachableError(OSError):
    """A service the command needs does not answer (a Dask scheduler at the address
    given, within its connect timeout; the message names the address and what to check).
    The input may be right: the command line exits 3, as for an output it cannot write."""
