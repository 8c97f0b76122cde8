"""Thin access to the compiled Fortran kernel (``granudamp._kernel``, built by f2py).

Every call passes the case as namelist text (UTF-8: comments and paths may hold any
character); the kernel parses and validates it with the same code as the standalone
solver.  A measured signal (``excitation.signal_file``) is read once by the caller
(:func:`read_signal`, granudamp.signalfile) and handed to every call as its samples,
so a run's drive cannot change while it goes; without it a call reads the case's
file itself.  Error codes become exceptions.
"""

from __future__ import annotations

import numpy as np

from . import _kernel as _k
from .errors import ConfigError, SimulationError

__all__ = ["SimulationError", "prepare", "plan", "names", "units"]

N_LEDGER = 6  # input, primary_damper, normal_wall, normal_granule, friction_wall, friction_granule
N_IMPULSE = 2  # int F cos(w t) dt, int F sin(w t) dt of the force on the container [N s]


def _text(raw) -> str:
    if isinstance(raw, bytes):
        return raw.decode("utf-8", "replace").rstrip("\x00 ").strip()
    return str(np.asarray(raw).tobytes().decode("utf-8", "replace")).rstrip("\x00 ").strip()


def _bytes(text: str) -> bytes:
    """Namelist or CSV text as the kernel reads it: UTF-8 bytes (f2py takes ASCII str only)."""
    return text.encode("utf-8") if isinstance(text, str) else bytes(text)


_NO_SIGNAL = (0.0, np.zeros((0, 2), order="F"))


def _signal(signal) -> tuple[float, np.ndarray]:
    """(dt [s], table) of a signal read by :func:`read_signal` (None: none)."""
    return _NO_SIGNAL if signal is None else (float(signal.dt), signal.table)


def _check(ierr: int, msg) -> None:
    if ierr == 0:
        return
    text = _text(msg)
    if ierr in (1, 2):
        raise ConfigError(text)
    raise SimulationError(text)


def names(which: str) -> list[str]:
    """Column names defined by the kernel: 'series', 'energy', 'info', 'granules'."""
    return _text(_k.gd_names(which)).split()


def units(which: str) -> dict[str, str]:
    """SI units of the columns of `which`, keyed by name."""
    return dict(zip(names(which), _text(_k.gd_names(which + "_units")).split()))


SERIES = names("series")
ENERGY = names("energy")
INFO = names("info")
GRANULE = names("granules")
INTEGER_INFO = ("number", "columns", "rows", "nsteps", "output_every", "nsamples",
                "pair_capacity", "state_size", "granule_every", "granule_samples")


def read_signal(content: bytes, name: str) -> tuple[float, np.ndarray]:
    """Parse the bytes of a CSV signal file (`name` for messages) with the kernel's reader:
    (sampling interval dt [s], table (samples, 2)): the samples a [m/s^2], the first at
    t = 0, and their spline's curvature [m/s^4], as every call takes them."""
    table, ns, dt, ierr, msg = _k.gd_read_signal(_bytes(content), _bytes(name),
                                                 content.count(b"\n") + 1)
    _check(ierr, msg)
    return float(dt), np.asfortranarray(table[:int(ns)])


def prepare(text: str, signal=None) -> dict:
    """Validate a case and return the derived quantities (SI) keyed by name.

    signal: the case's measured signal already read (granudamp.signalfile.Signal)."""
    info, _, ierr, msg = _k.gd_prepare(_bytes(text), *_signal(signal))
    _check(ierr, msg)
    out = dict(zip(INFO, info[: len(INFO)].tolist()))
    for key in INTEGER_INFO:
        out[key] = int(round(out[key]))
    return out


def plan(text: str, signal=None) -> str:
    """One line: granules, steps, samples, memory and estimated wall time of a run of `text`."""
    _, out, ierr, msg = _k.gd_prepare(_bytes(text), *_signal(signal))
    _check(ierr, msg)
    return _text(out)


def echo(text: str) -> str:
    """The full namelist the kernel reads from `text` (defaults where absent)."""
    out, ierr, msg = _k.gd_echo(_bytes(text))
    _check(ierr, msg)
    return _text(out)


def initial_state(text: str, info: dict, signal=None):
    """The unsettled grid: state vector y, pair list (2, capacity) and pairs in use."""
    y, pairs, npairs, ierr, msg = _k.gd_initial_state(_bytes(text), info["state_size"],
                                                      info["pair_capacity"], *_signal(signal))
    _check(ierr, msg)
    return y, np.asfortranarray(pairs), np.array(npairs, dtype=np.int32)


def settle(text: str, y: np.ndarray, pairs: np.ndarray, npairs: np.ndarray,
           signal=None) -> float:
    """Settle in place; returns the settling time used [s]."""
    t_used, ierr, msg = _k.gd_settle(_bytes(text), y, pairs, npairs, *_signal(signal))
    _check(ierr, msg)
    return float(t_used)


def advance(text, y, pairs, npairs, istep, nsamp, every, sample0, series, energy, gran,
            violations, signal=None):
    """Advance in place; returns (samples recorded, error code, message).

    Granule snapshots of the samples from run index `sample0` on (those the case's
    ``output.granule_every`` keeps) go into the rows of `gran`, in order.
    """
    ndone, ierr, msg = _k.gd_advance(_bytes(text), every, sample0, y, pairs, npairs, istep,
                                     series, energy, gran, violations, *_signal(signal),
                                     nsamp=nsamp, ngran=gran.shape[0])
    return int(ndone), int(ierr), _text(msg)
