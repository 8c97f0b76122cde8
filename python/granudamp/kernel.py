"""Thin access to the compiled Fortran kernel (``granudamp._kernel``, built by f2py).

Every call names the case by its namelist text (UTF-8: comments and paths may hold any
character); the kernel parses, validates and derives it once (the same code as the
standalone solver) and keeps the model under a handle, which this module remembers for
the most recent cases (`Model`).  A measured signal (``excitation.signal_file``) is read
once by the caller (:func:`read_signal`, granudamp.signalfile) and handed to the model
when it is built, as its samples: the model owns them, so a run's drive cannot change
while it goes, and a model is found again by the case's text and the checksum of the
signal it was given.  Without a signal a case that names a file has the kernel read it
itself, each time: such a model is not remembered.  Error codes become exceptions.
"""

from __future__ import annotations

import os
from collections import OrderedDict

import numpy as np

# The kernel's OpenMP threads (run.threads) wait for work by spinning briefly, then
# sleeping, unless the user chose otherwise.  libgomp's default spins for some 300,000
# turns, and on a loaded machine (a sweep's workers on 2 cores) a spinning thread takes
# the core from the thread it waits for; a thread that sleeps at once is slow to wake (a
# system call and, on a virtual machine, a halted core brought back: 20-80 us, more than
# a pass of a step between two parallel regions).  1,000 turns (GOMP_SPINCOUNT,
# libgomp's) span most of those gaps; where another process holds a core they cost some
# 15 % more than sleeping at once (docs/performance.md, "Threads").  libgomp reads both
# once, when the extension loads it: so before the import below.
if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
    os.environ["GOMP_SPINCOUNT"] = "1000"

from . import _kernel as _k  # noqa: E402 - after OMP_WAIT_POLICY
from .errors import ConfigError, SimulationError

__all__ = ["SimulationError", "Model", "model", "read_signal", "prepare", "plan", "names",
           "units", "granule_names", "granule_units", "particles", "fields", "result_format",
           "Layout", "state_layout", "threads", "release_threads"]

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
    """Column names defined by the kernel: 'series', 'energy', 'info', 'granules' (the
    snapshot columns of discs, 2-D), 'granules_3d' (of spheres, 3-D)."""
    return _text(_k.gd_names(which)).split()


def units(which: str) -> dict[str, str]:
    """SI units of the columns of `which`, keyed by name."""
    return dict(zip(names(which), _text(_k.gd_names(which + "_units")).split()))


SERIES = names("series")
ENERGY = names("energy")
INFO = names("info")
GRANULE = names("granules")
GRANULE_3D = names("granules_3d")
INTEGER_INFO = ("number", "columns", "rows", "nsteps", "output_every", "nsamples",
                "pair_capacity", "state_size", "granule_every", "granule_samples",
                "dimension", "wall_slots", "contact_history", "kick_size", "rolling_history",
                "twisting_history")


def fields() -> list[tuple[str, str, str, str, str, str]]:
    """Every field of a case as the kernel's parts describe them, in the kernel's order:
    (group, name, unit, allowed range, what it depends on, meaning)."""
    rows = []
    for line in _text(_k.gd_fields()).splitlines():
        if line.strip():
            group, name, unit, rng, note, doc = line.split("|", 5)
            rows.append((group, name, unit, rng, note, doc))
    return rows


def result_format() -> dict[str, str]:
    """The result file's format as the kernel defines it for both writers (fortran/output/
    gd_format.f90): format name and version, chunking, compression, particle datasets."""
    out = {}
    for line in _text(_k.gd_format()).splitlines():
        if line.strip():
            key, _, value = line.partition(" ")
            out[key] = value.strip()
    return out


class Layout:
    """The kernel's state vector layout (fortran/state/gd_state.f90), from the kernel itself:
    ``blocks`` maps each block's name (x_m, v_m, the granule columns, ledger, impulse,
    xi_wall, [torque_wall,] xi_pair, [torque_pair,] ref_h, ref_v[, ref_d], kick) to its
    slice of y; ``hist`` is the entries of one contact's slip spring, ``wall_slots`` a
    granule's wall history slots, ``size`` the length of y.  With rolling or twisting
    resistance every contact also has a torque record of ``n_torque`` entries (blocks
    torque_wall and torque_pair), whose parts ``parts`` maps by name (``xi_roll`` the
    rolling spring, ``xi_twist`` the twisting spring) to their slices of the record."""

    def __init__(self, n: int, capacity: int, dimension: int, wall_slots: int, kick: bool,
                 rolling: int = 0, twisting: int = 0):
        (names, nblocks, first, length, hist, parts, nparts, part_first, part_length, n_torque,
         size, units) = _k.gd_layout(int(n), int(capacity), int(dimension), int(wall_slots),
                                     1 if kick else 0, int(rolling), int(twisting))
        self.units = _text(units)      #: the units attribute of the result file's /state/y
        self.names = _text(names).split()[:int(nblocks)]
        self.blocks = {name: slice(int(first[k]) - 1, int(first[k]) - 1 + int(length[k]))
                       for k, name in enumerate(self.names)}
        self.parts = {name: slice(int(part_first[k]) - 1,
                                  int(part_first[k]) - 1 + int(part_length[k]))
                      for k, name in enumerate(_text(parts).split()[:int(nparts)])}
        self.n, self.capacity, self.dimension = int(n), int(capacity), int(dimension)
        self.hist, self.wall_slots, self.size = int(hist), int(wall_slots), int(size)
        self.n_torque = int(n_torque)

    def __getitem__(self, name: str) -> slice:
        return self.blocks[name]


def state_layout(info: dict) -> Layout:
    """The layout of the state vector of a case of derived quantities `info` (its number,
    dimension, pair_capacity, wall_slots, kick_size and the entries of the rolling and
    twisting springs in a contact's record, rolling_history and twisting_history: 0 when
    absent)."""
    return Layout(info["number"], info["pair_capacity"], int(round(float(info.get("dimension", 2)))),
                  info["wall_slots"], int(info["kick_size"]) > 0,
                  int(round(float(info.get("rolling_history", 0)))),
                  int(round(float(info.get("twisting_history", 0)))))


def granule_names(dimension: int = 2) -> list[str]:
    """The granule snapshot columns of a case whose granules move in `dimension` (2: the
    discs, ``kernel.names('granules')``; 3: spheres, ``kernel.names('granules_3d')``), in
    the kernel's order."""
    if dimension == 2:
        return GRANULE
    if dimension == 3 and GRANULE_3D:
        return GRANULE_3D
    raise ValueError(f"dimension = {dimension!r}: the kernel's granules move in 2 "
                     f"{'or 3 ' if GRANULE_3D else ''}dimensions")


def granule_units(dimension: int = 2) -> dict[str, str]:
    """SI units of the snapshot columns of :func:`granule_names` (`dimension`)."""
    return units("granules" if dimension == 2 else "granules_3d")


def read_signal(content: bytes, name: str) -> tuple[float, np.ndarray]:
    """Parse the bytes of a CSV signal file (`name` for messages) with the kernel's reader:
    (sampling interval dt [s], table (samples, 2)): the samples a [m/s^2], the first at
    t = 0, and their spline's curvature [m/s^4], as a model takes them."""
    table, ns, dt, ierr, msg = _k.gd_read_signal(_bytes(content), _bytes(name),
                                                 content.count(b"\n") + 1)
    _check(ierr, msg)
    return float(dt), np.asfortranarray(table[:int(ns)])


class Model:
    """A case built by the kernel and held open under a handle: its derived quantities
    (`info`, SI, keyed by name) and the one-line plan of its run.

    signal: the case's measured signal already read (granudamp.signalfile.Signal), which
    the model keeps; None: the kernel reads the case's signal file, if it names one
    (`read_file` then says so)."""

    def __init__(self, text: str, signal=None):
        handle, info, plan, read_file, ierr, msg = _k.gd_open(_bytes(text), *_signal(signal))
        _check(ierr, msg)
        self.handle = int(handle)
        self.read_file = bool(read_file)
        self.info = dict(zip(INFO, info[: len(INFO)].tolist()))
        for key in INTEGER_INFO:
            if key in self.info:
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


_OPEN: OrderedDict = OrderedDict()   # (text, SHA-256 of the signal or None) -> Model
_KEEP = 8       # models held open, the most recently used


def model(text: str, signal=None) -> Model:
    """The model of a case (and of the signal handed to it), built once while it stays
    among the most recently used.  A model whose kernel read the case's signal file
    itself (no `signal` handed) is built anew each time, so it sees the file as it is."""
    key = (text, None if signal is None else signal.sha256)
    m = _OPEN.get(key)
    if m is not None:
        _OPEN.move_to_end(key)
        return m
    m = Model(text, signal)
    if not m.read_file:
        _OPEN[key] = m
        while len(_OPEN) > _KEEP:
            _OPEN.popitem(last=False)[1].close()
    return m


def prepare(text: str, signal=None) -> dict:
    """Validate a case and return the derived quantities (SI) keyed by name.

    signal: the case's measured signal already read (granudamp.signalfile.Signal)."""
    return dict(model(text, signal).info)


def plan(text: str, signal=None) -> str:
    """One line: granules, steps, samples, memory and estimated wall time of a run of `text`."""
    return model(text, signal).plan


def particles(text: str, signal=None) -> dict[str, np.ndarray]:
    """Each granule's radius [m], mass [kg] and moment of inertia [kg m^2] in the case
    `text` (arrays [granule], the kernel's order: the columns of its snapshots)."""
    m = model(text, signal)
    radius, mass, inertia, ierr, msg = _k.gd_particles(m.handle, m.info["number"])
    _check(ierr, msg)
    return {"radius": np.array(radius, dtype=float), "mass": np.array(mass, dtype=float),
            "inertia": np.array(inertia, dtype=float)}


def echo(text: str) -> str:
    """The full namelist the kernel reads from `text` (defaults where absent)."""
    return echo_notes(text)[0]


def echo_notes(text: str) -> tuple[str, list[str]]:
    """:func:`echo`, and a line for each field `text` gives more than once in its group
    (the last value holds; a case rarely means that)."""
    out, notes, ierr, msg = _k.gd_echo(_bytes(text))
    _check(ierr, msg)
    return _text(out), [line for line in _text(notes).splitlines() if line.strip()]


def initial_state(text: str, info: dict, signal=None):
    """The unsettled grid: state vector y, pair list (2, capacity) and pairs in use."""
    m = model(text, signal)          # held to the end of the call: it may be uncached
    y, pairs, npairs, ierr, msg = _k.gd_initial_state(m.handle, info["state_size"],
                                                      info["pair_capacity"])
    _check(ierr, msg)
    return y, np.asfortranarray(pairs), np.array(npairs, dtype=np.int32)


def settle(text: str, y: np.ndarray, pairs: np.ndarray, npairs: np.ndarray,
           signal=None) -> tuple[float, float, str]:
    """Settle in place; returns the settling time used [s], the bed's kinetic energy at
    the end over sum(m_i g r_i) (:func:`kinetic_ratio`) [-] and one line when the bed was
    still moving then ('' otherwise)."""
    m = model(text, signal)
    t_used, moving, note, ierr, msg = _k.gd_settle(m.handle, y, pairs, npairs)
    _check(ierr, msg)
    return float(t_used), float(moving), _text(note)


def kinetic_ratio(text: str, y: np.ndarray, signal=None) -> float:
    """The granules' kinetic energy in the state `y`, translation and rotation, over
    sum(m_i g r_i), the energy of lifting each granule by its own radius, g at least
    1 m/s^2 [-]: settling's measure of a bed still moving."""
    m = model(text, signal)
    ratio, ierr, msg = _k.gd_kinetic_ratio(m.handle, np.asarray(y, dtype=float))
    _check(ierr, msg)
    return float(ratio)


def threads() -> int:
    """The OpenMP threads the kernel steps with now: the ``run.threads`` of the case whose
    state it last built, settled or advanced (each of these sets them first)."""
    return int(_k.gd_threads())


def release_threads() -> None:
    """End the kernel's OpenMP threads in this process (its next run starts them again).

    A process must before it forks: GNU libgomp is not fork-safe, and a child forked while
    the parent's threads live waits for them forever at its first run on two threads or
    more (the pools of :func:`granudamp.workers.worker_pool` call this before each task
    they are handed, which may fork their workers).
    Releases the threads the calling thread's runs started: those of every run made from
    this Python thread."""
    status = int(_k.gd_release_threads())
    if status != 0:
        raise SimulationError(f"OpenMP did not release the kernel's threads (omp_pause_resource_all "
                              f"returned {status}): a process forked now could wait for them forever")


def advance(text, y, pairs, npairs, istep, nsamp, every, sample0, series, energy, gran,
            violations, signal=None):
    """Advance in place; returns (samples recorded, error code, message).

    Granule snapshots of the samples from run index `sample0` on (those the case's
    ``output.granule_every`` keeps) go into the rows of `gran`, in order.
    """
    m = model(text, signal)
    ndone, ierr, msg = _k.gd_advance(m.handle, every, sample0, y, pairs, npairs, istep,
                                     series, energy, gran, violations, nsamp=nsamp,
                                     ngran=gran.shape[0])
    return int(ndone), int(ierr), _text(msg)
