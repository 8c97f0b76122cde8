"""Thin access to the compiled Fortran kernel (``granudamp._kernel``, built by f2py).

Every call names the case by its namelist text; the kernel parses, validates and
derives it once (the same code as the standalone solver) and keeps the model under a
handle, which this module remembers for the most recent cases (`Model`).  Error codes
become exceptions.
"""

from __future__ import annotations

import os
import re
from collections import OrderedDict

import numpy as np

from . import _kernel as _k
from .errors import ConfigError, SimulationError

__all__ = ["SimulationError", "Model", "model", "prepare", "plan", "names", "units"]

N_LEDGER = 6  # input, primary_damper, normal_wall, normal_granule, friction_wall, friction_granule
N_IMPULSE = 2  # int F cos(w t) dt, int F sin(w t) dt of the force on the container [N s]


def _text(raw) -> str:
    if isinstance(raw, bytes):
        return raw.decode("utf-8", "replace").rstrip("\x00 ").strip()
    return str(np.asarray(raw).tobytes().decode("utf-8", "replace")).rstrip("\x00 ").strip()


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


class Model:
    """A case built by the kernel and held open under a handle: its derived quantities
    (`info`, SI, keyed by name) and the one-line plan of its run."""

    def __init__(self, text: str):
        handle, info, plan, ierr, msg = _k.gd_open(text)
        _check(ierr, msg)
        self.handle = int(handle)
        self.info = dict(zip(INFO, info[: len(INFO)].tolist()))
        for key in INTEGER_INFO:
            self.info[key] = int(round(self.info[key]))
        self.plan = _text(plan)

    def close(self) -> None:
        if self.handle:
            _k.gd_close(self.handle)
            self.handle = 0

    def __del__(self):
        try:
            self.close()
        except Exception:       # interpreter shutdown: the module may be gone
            pass


_OPEN: OrderedDict = OrderedDict()   # _key(text) -> Model
_KEEP = 8       # models held open, the most recently used


_SIGNAL = re.compile(r"""signal_file\s*=\s*(['"])(.*?)\1""", re.IGNORECASE)


def _key(text: str):
    """A case's text, with the size and time of the signal file it names (a changed
    file is read again)."""
    found = _SIGNAL.search(text)
    if not found or not found.group(2):
        return text
    try:
        st = os.stat(found.group(2))
    except OSError:
        return text, None
    return text, st.st_size, st.st_mtime_ns


def model(text: str) -> Model:
    """The model of a case, built once while it stays among the most recently used."""
    key = _key(text)
    m = _OPEN.get(key)
    if m is None:
        m = Model(text)
        _OPEN[key] = m
        while len(_OPEN) > _KEEP:
            _OPEN.popitem(last=False)[1].close()
    else:
        _OPEN.move_to_end(key)
    return m


def prepare(text: str) -> dict:
    """Validate a case and return the derived quantities (SI) keyed by name."""
    return dict(model(text).info)


def plan(text: str) -> str:
    """One line: granules, steps, samples, memory and estimated wall time of a run of `text`."""
    return model(text).plan


def echo(text: str) -> str:
    """The full namelist the kernel reads from `text` (defaults where absent)."""
    out, ierr, msg = _k.gd_echo(text)
    _check(ierr, msg)
    return _text(out)


def initial_state(text: str, info: dict):
    """The unsettled grid: state vector y, pair list (2, capacity) and pairs in use."""
    y, pairs, npairs, ierr, msg = _k.gd_initial_state(model(text).handle, info["state_size"],
                                                      info["pair_capacity"])
    _check(ierr, msg)
    return y, np.asfortranarray(pairs), np.array(npairs, dtype=np.int32)


def settle(text: str, y: np.ndarray, pairs: np.ndarray, npairs: np.ndarray) -> float:
    """Settle in place; returns the settling time used [s]."""
    t_used, ierr, msg = _k.gd_settle(model(text).handle, y, pairs, npairs)
    _check(ierr, msg)
    return float(t_used)


def advance(text, y, pairs, npairs, istep, nsamp, every, sample0, series, energy, gran,
            violations):
    """Advance in place; returns (samples recorded, error code, message).

    Granule snapshots of the samples from run index `sample0` on (those the case's
    ``output.granule_every`` keeps) go into the rows of `gran`, in order.
    """
    ndone, ierr, msg = _k.gd_advance(model(text).handle, every, sample0, y, pairs, npairs, istep,
                                     series, energy, gran, violations, nsamp=nsamp,
                                     ngran=gran.shape[0])
    return int(ndone), int(ierr), _text(msg)
