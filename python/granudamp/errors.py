"""The two ways a case can fail, shared by every module (no module imports another for them)."""

from __future__ import annotations

__all__ = ["ConfigError", "SimulationError"]


class ConfigError(ValueError):
    """A configuration field is unknown or out of range (the message names it)."""


class SimulationError(RuntimeError):
    """The run failed (blow-up); ``.result`` holds the samples computed before it."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result
