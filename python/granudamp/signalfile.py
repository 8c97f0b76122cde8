"""The measured drive of a case (``excitation.signal_file``), read once per run.

A run reads its CSV file once (:func:`read_signal`): the bytes are hashed
(SHA-256) and parsed by the kernel's reader (``fortran/drive/gd_signal.f90``: a UTF-8
byte-order mark skipped, a first line without a number taken as a header, a line
mixing numbers and other text an error naming the file, the line and its text),
and the samples are handed to every kernel call.  A file replaced while the run
goes therefore changes nothing; the result file records the absolute path and
the checksum of what was read (``signal_file``, ``signal_sha256`` attributes), and
:func:`check_resume` refuses to continue a run with another file.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import kernel
from .errors import ConfigError

__all__ = ["Signal", "read_signal", "case_signal", "check_resume", "resolve"]


@dataclass(frozen=True)
class Signal:
    """A measured acceleration of the driven part as the kernel uses it.

    path: the file read (absolute); sha256: the hex SHA-256 of its bytes; dt: the
    sampling interval [s]; table: (samples, 2), Fortran order, as the kernel takes it:
    the samples [m/s^2] (the first at t = 0) and their spline's curvature [m/s^4].
    """

    path: Path
    sha256: str
    dt: float
    table: np.ndarray

    @property
    def a(self) -> np.ndarray:
        """The samples [m/s^2], ``a[0]`` at t = 0."""
        return self.table[:, 0]


def resolve(name: str) -> Path:
    """The absolute path a case's ``signal_file`` names (a relative name from the current
    directory, as the kernel opens it)."""
    return Path(os.path.abspath(name))


def read_signal(name: str) -> Signal:
    """Read the signal file `name` (as the case writes it) once: its bytes, checksum and
    samples.  Every problem raises :class:`ConfigError` naming the file."""
    path = resolve(name)
    try:
        content = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"excitation.signal_file '{name}' cannot be opened: "
                          f"{exc.strerror}") from None
    dt, table = kernel.read_signal(content, name)
    return Signal(path=path, sha256=hashlib.sha256(content).hexdigest(), dt=dt, table=table)


def case_signal(cfg) -> Signal | None:
    """The signal of the case `cfg` (a :class:`~granudamp.config.Config`), or None."""
    name = cfg.excitation.signal_file.strip()
    return read_signal(name) if name else None


def check_resume(path: str | Path, cfg, recorded_path: str, recorded_sha256: str) -> Signal | None:
    """The signal to continue the run of the result file `path` with: the one it was run
    with.  Refuses (ConfigError) a file the case's name resolves to elsewhere than the
    recorded one (a relative name seen from another directory) or whose contents differ.
    A file that records no checksum (of granudamp-solve) is continued with the signal as
    found, with a warning."""
    name = cfg.excitation.signal_file.strip()
    if not name:
        return None
    if not recorded_sha256:
        warnings.warn(f"{path} does not record the checksum of its signal file: the run "
                      f"continues with '{name}' as it is now, unchecked", RuntimeWarning,
                      stacklevel=3)
        return read_signal(name)
    here = resolve(name)
    if recorded_path and here != Path(recorded_path):
        raise ConfigError(
            f"{path} was run with excitation.signal_file '{name}' = {recorded_path}; from "
            f"here that name is {here}: resume from {Path(recorded_path).parent} (or use an "
            "absolute signal_file)")
    sig = read_signal(name)
    if sig.sha256 != recorded_sha256:
        raise ConfigError(
            f"{path} was run with excitation.signal_file {sig.path} of SHA-256 "
            f"{recorded_sha256[:16]}..., and the file now holds other data ({sig.sha256[:16]}...): "
            "a resumed run must see the drive it started with; restore that file")
    return sig
