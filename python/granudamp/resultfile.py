"""The result file as a run writes it: chunked datasets that grow sample by sample.

Layout (both writers: this module and ``fortran/output/gd_hdf5.f90``, the format the
kernel defines once for both in ``fortran/output/gd_format.f90``, whose values this
module takes from the kernel; SI units, a ``units`` attribute on every dataset)::

    /                 attrs: namelist, format = "granudamp-result", writer, format_version,
                      drive, direction, settle_time_used [s], settle_kinetic_ratio [-]
                      (the granules' kinetic energy when settling ended over
                      sum(m_i g r_i): above 0.1 the bed was still moving), interrupted (1
                      until the run has ended), error, lattice_violations, precision, precision_reached,
                      max_cycles; signal_file, signal_sha256 (the absolute path and
                      SHA-256 of the measured drive read, when the case has one);
                      replica_of, replica (replica r >= 1 of a replica set: the name of
                      the set's main file, beside it, and r; granudamp.result.mark_replica)
    /info/<name>      scalar derived quantities
    /series/<name>    1-D [sample], extendible
    /energy/<name>    1-D [sample], extendible [J]
    /granules/<name>  2-D [snapshot, granule], extendible (``output.granule_every``): the
                      kernel's snapshot columns, six for discs (2-D: z_h z_v theta v_h v_v
                      omega), nine for spheres (3-D: z_h z_v z_d v_h v_v v_d omega_h
                      omega_v omega); /info/dimension says which (no such entry: 2)
    /particles/<name> 1-D [granule]: each granule's radius [m], mass [kg] and moment of
                      inertia [kg m^2] (a file without them: every granule has the case's
                      granules.radius, info particle_mass and particle_inertia)
    /state/           the state the samples end at, in two slots [2, ...] written in
                      turn: y [2, size] (its layout: granudamp.kernel.state_layout),
                      istep [2], pairs [2, capacity, 2] (1-based) of which npairs [2]
                      are in use, samples [2] and snapshots [2] it comes after; current:
                      the slot to read (-1: none yet)

Every dataset but the scalars (/info, /state/current) is chunked with a Fletcher32
checksum, so a flipped bit is a read error, not a wrong number.  The granule
snapshots of a bed of 128 granules or more are byte-shuffled and deflated (gzip), one
snapshot a chunk: a compressed chunk must be written once, whole, because in SWMR
mode the space of a chunk written again (larger) is never reused.  The series, and
smaller beds' snapshots, stay uncompressed (a partly filled chunk is then rewritten
in place); DEM doubles keep little redundancy anyway (gzip leaves 0.8-0.93 of them).

The file is created with the HDF5 1.10 format (``LIBVER``) and switched to single-writer /
multiple-reader (SWMR) mode before the first sample.  Every append extends the
datasets and writes the samples; the state they end at goes to the slot not in
use, the file is flushed, and only then does ``current`` name that slot (flushed
again): a two-phase commit.  A run killed at any moment (``kill -9`` too) leaves
whole samples up to the current slot's ``samples`` and the state to resume from
them; a reader takes that many samples, whatever lies beyond.  Memory does not
grow with the length of the run.  While the run goes on (or after it
was killed) the file opens only in SWMR read mode (``h5py.File(path, "r",
swmr=True)``); :func:`open_result` does that.  When the run ends, the writer
closes the file and reopens it to set the final attributes.

Faults (:mod:`granudamp.safefile`): the writer holds the lock ``PATH.lock`` from
creation to close, so a second writer of the file (``granudamp run``,
``granudamp-solve``) is refused at once; before each block it checks that the disk
and the file-size limit have room for it, so a full disk stops the run between two
commits with every committed sample readable and resumable
(:class:`~granudamp.safefile.OutputError`, one line naming the file).  A file cut
short (its size below the end its HDF5 superblock records) is refused at once by
:func:`open_result`, naming it.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

import h5py
import numpy as np

from .progress import counted
from . import kernel
from .safefile import (FileLock, OutputError, check_room, check_whole, io_reason,
                       keep_broken, open_hdf5_read, open_hdf5_write, part_path,
                       remove_stale_parts)

__all__ = ["ResultWriter", "FileArray", "open_result", "append_run", "read_state", "FORMAT",
           "PARTICLES", "PARTICLE_UNITS", "granule_columns", "read_particles",
           "case_particles"]

_FORMAT = kernel.result_format()     #: the format, as the kernel defines it for both writers
FORMAT = _FORMAT["format"]
FORMAT_VERSION = float(_FORMAT["format_version"])
SERIES_UNITS = kernel.units("series")
ENERGY_UNITS = kernel.units("energy")
GRANULE_UNITS = {**kernel.units("granules"), **kernel.granule_units(3)}
#: each granule's constants in /particles, and their units
PARTICLES = tuple(_FORMAT["particle_names"].split())
PARTICLE_UNITS = dict(zip(PARTICLES, _FORMAT["particle_units"].split()))
INFO_UNITS = kernel.units("info")
CHUNK_BYTES = int(_FORMAT["chunk_bytes"])   #: size of an uncompressed growing dataset's chunk [B]
#: a granule snapshot of at least this size [B] is compressed, a chunk on its own
COMPRESSED_SNAPSHOT_BYTES = int(_FORMAT["compressed_snapshot_bytes"])
#: the type of the integers of /state (pairs, npairs, samples, snapshots, current)
STATE_INTEGERS = np.dtype(_FORMAT["state_integers"])
GZIP_LEVEL = int(_FORMAT["gzip_level"])   #: gzip level (9 shrinks DEM doubles 1 % more, slower)
#: the file format: HDF5 1.10's objects (SWMR needs them), which ParaView's and VTK's HDF5
#: read; a newer library's own formats for filtered datasets they cannot
LIBVER = ("v110", "latest")
_MARGIN = int(float(_FORMAT["margin_bytes"]))  #: room kept for HDF5's metadata and the final attributes [B]


def granule_columns(info: dict) -> list[str]:
    """The granule snapshot columns of a case of derived quantities `info`, in the kernel's
    order: 2-D (discs) or 3-D (spheres) by ``info["dimension"]`` (absent: 2)."""
    return kernel.granule_names(int(round(float(info.get("dimension", 2)))))


def case_particles(config, info: dict) -> dict:
    """Each granule's radius [m], mass [kg] and moment of inertia [kg m^2] of a 2-D bed of
    equal discs, from its case: what a file without /particles holds."""
    n = int(info["number"])
    return {"radius": np.full(n, float(config.granules.radius)),
            "mass": np.full(n, float(info["particle_mass"])),
            "inertia": np.full(n, float(info["particle_inertia"]))}


def read_particles(f: h5py.File, config, info: dict) -> dict:
    """The /particles of an open result file as arrays [granule] (see the module), or the
    case's equal discs for a file written without them."""
    if "particles" not in f:
        return case_particles(config, info)
    out = {}
    for k in PARTICLES:
        try:
            out[k] = np.asarray(f["particles"][k][()], dtype=float)
        except OSError as exc:
            raise damaged(f.filename, f"particles/{k}", exc) from None
    return out


def open_result(path: str | Path) -> h5py.File:
    """Open a result file to read, also while a run writes it or after it was killed
    (SWMR read mode for a file whose writer has not closed it).  A truncated file is
    refused at once (:func:`check_whole`)."""
    return open_hdf5_read(path)


def damaged(path, name: str, exc: Exception) -> OSError:
    """The error for a dataset of `path` that cannot be read back: its checksum (or its
    compression) fails, so the bytes in the file are not those written."""
    return OSError(f"{path} is damaged: {name} cannot be read back ({exc}): its checksum "
                   "or compression fails")


class FileArray:
    """A dataset of a result file, read when used: ``a[k]`` reads one hyperslab,
    ``np.asarray(a)`` the whole of it.  Nothing is held in memory between uses."""

    def __init__(self, path: Path, name: str, shape: tuple, dtype=np.float64):
        self.path, self.name = Path(path), name
        self.shape, self.dtype = tuple(shape), np.dtype(dtype)

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, key):
        with open_result(self.path) as f:
            d = f[self.name]
            try:
                if d.shape[0] > self.shape[0]:      # a file still growing: read what we know
                    return np.asarray(d[:self.shape[0]])[key]
                return d[key]
            except OSError as exc:
                raise damaged(self.path, self.name, exc) from None

    def __array__(self, dtype=None, copy=None):
        a = self[()] if self.ndim == 0 else self[:]
        return a if dtype is None else a.astype(dtype)

    def __repr__(self) -> str:
        return f"FileArray({str(self.path)!r}, {self.name!r}, shape={self.shape})"


class ResultWriter:
    """Writes a run's samples to its result file as they are computed (see the module).

    path:     the file (created, or truncated); locked (``PATH.lock``) until close
    config, namelist: the case and its text as run; info: its derived quantities (the
              granules, the state vector's size and the pair list's capacity with them)
    settle_time_used [s], settle_kinetic_ratio [-], precision [-] (None: a fixed length),
              max_cycles: as the root attributes record them
    signal:   (absolute path, SHA-256) of the measured drive read; None: the case has none
    particles: each granule's radius [m], mass [kg] and inertia [kg m^2] (arrays [n]
              keyed by name, as ``kernel.particles`` gives them)
    """

    def __init__(self, path: str | Path, config, namelist: str, info: dict, *,
                 settle_time_used: float, precision: float | None, max_cycles: int | None,
                 particles: dict, signal: tuple[str, str] | None = None,
                 settle_kinetic_ratio: float = 0.0):
        self.path = Path(path)
        self.n = int(info["number"])
        self.columns = granule_columns(info)       #: the snapshot columns, kernel order
        self.particles = {k: np.asarray(particles[k], dtype=float).reshape(-1)
                          for k in PARTICLES}
        for k, v in self.particles.items():
            if v.size != self.n:
                raise ValueError(f"particles[{k!r}] has {counted(v.size, 'entry')}, expected "
                                 f"{self.n} (one per granule)")
        state_size, capacity = int(info["state_size"]), int(info["pair_capacity"])
        attrs = {"namelist": namelist, "writer": "granudamp (Python)",
                 "drive": config.excitation.drive, "direction": config.primary.direction,
                 "settle_time_used": float(settle_time_used),
                 "settle_kinetic_ratio": float(settle_kinetic_ratio),
                 "precision": float("nan") if precision is None else float(precision),
                 "precision_reached": -1.0, "max_cycles": float(max_cycles or 0)}
        if signal is not None:
            attrs["signal_file"], attrs["signal_sha256"] = str(signal[0]), str(signal[1])
        self.samples = 0
        self.snapshots = 0
        self.committed = 0          #: samples up to the last commit (what a reader gets)
        self.broken = False
        self.lock = FileLock(self.path).acquire()
        # made under a part name and renamed into place once SWMR writing has begun: a
        # reader that opened the file in between would hold HDF5's lock where the writer
        # must take it (at the creation, and as HDF5 starts SWMR writing); the parts a
        # writer killed before its rename left go now (a live writer's stay)
        remove_stale_parts(self.path)
        made = part_path(self.path)
        try:
            check_room(self.path, _MARGIN)
            self.f = h5py.File(made, "w", libver=LIBVER)    # (a name no reader opens)
        except (OSError, RuntimeError) as exc:
            self.lock.release()
            made.unlink(missing_ok=True)
            if isinstance(exc, OutputError):
                raise
            raise OutputError(getattr(exc, "errno", None) or errno.EIO,
                              f"cannot write {self.path}: {io_reason(exc)}") from None
        try:
            self._create(config, namelist, info, attrs, state_size, capacity)
            os.replace(made, self.path)
        except (OSError, RuntimeError) as exc:
            if made.exists():           # the failure is said of the file's own name
                os.replace(made, self.path)
            self._fail(exc)

    def _create(self, config, namelist, info, attrs, state_size, capacity) -> None:
        n = self.n
        f = self.f
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["interrupted"] = 1.0
        f.attrs["error"] = ""
        f.attrs["lattice_violations"] = 0.0
        for k, v in attrs.items():
            f.attrs[k] = v
        _write_info(f, info)
        rows = max(1, CHUNK_BYTES // 8)
        for group, names, units in (("series", kernel.SERIES, SERIES_UNITS),
                                    ("energy", kernel.ENERGY, ENERGY_UNITS)):
            g = f.create_group(group)
            for k in names:
                _dataset(g, k, (0,), (rows,), units.get(k, "-"), growing=True)
        g = f.create_group("granules")
        compress = 8 * n >= COMPRESSED_SNAPSHOT_BYTES
        rows = 1 if compress else max(1, CHUNK_BYTES // (8 * max(n, 1)))
        for k in self.columns:
            _dataset(g, k, (0, n), (rows, max(n, 1)), GRANULE_UNITS.get(k, "-"), growing=True,
                     compress=compress)
        g = f.create_group("particles")      # one chunk each: written once, whole
        for k in PARTICLES:
            _dataset(g, k, (n,), (max(n, 1),), PARTICLE_UNITS[k])[...] = self.particles[k]
        g = f.create_group("state")          # a chunk a slot: writing one leaves the other
        _dataset(g, "y", (2, state_size), (1, state_size), kernel.state_layout(info).units)
        _dataset(g, "istep", (2,), (1,), "-")
        _dataset(g, "pairs", (2, capacity, 2), (1, capacity, 2), "- (1-based)",
                 dtype=STATE_INTEGERS)
        for k in ("npairs", "samples", "snapshots"):
            _dataset(g, k, (2,), (1,), "-", dtype=STATE_INTEGERS)
        g.create_dataset("current", data=-1, dtype=STATE_INTEGERS).attrs["units"] = "-"
        self.slot = 0
        self._ds = {}
        f.flush()
        f.swmr_mode = True

    def _fail(self, exc: BaseException):
        """A write failed: HDF5 cannot close this file any more (see
        safefile.keep_broken); the committed samples stay readable.  Raises OutputError."""
        self.broken = True
        keep_broken((self.f, getattr(self, "_ds", None)))
        kept = self._kept()
        self.lock.release()
        if isinstance(exc, OutputError):
            raise exc
        raise OutputError(getattr(exc, "errno", None) or errno.EIO,
                          f"cannot write {self.path}: {io_reason(exc)}{kept}") from None

    def _kept(self) -> str:
        """What the failure leaves: the committed samples, or (none yet) no file."""
        if self.committed:
            return (f"; its {counted(self.committed, 'sample')} before the failure are kept "
                    f"(granudamp run --resume {self.path} continues from them)")
        try:
            self.path.unlink()
        except OSError:
            return ""
        return "; nothing was written, the file is removed"

    def _room(self, k: int, s: int) -> None:
        """Refuse a block the disk has no room for, before HDF5 meets the full disk (after
        that, it could not close the file); the file is then closed whole."""
        rows = max(1, CHUNK_BYTES // 8)
        chunks = lambda at, add, per: -(-(at + add) // per) - (-(at // per))  # noqa: E731
        grow = (len(kernel.SERIES) + len(kernel.ENERGY)) * chunks(self.samples, k, rows) * \
            rows * 8
        grow_rows = max(1, CHUNK_BYTES // (8 * max(self.n, 1)))
        grow += len(self.columns) * chunks(self.snapshots, s, grow_rows) * grow_rows * \
            max(self.n, 1) * 8
        try:
            check_room(self.path, grow + _MARGIN)
        except OutputError as exc:
            self.abandon()
            raise OutputError(exc.errno, f"{exc.strerror}{self._kept()}") from None

    def append(self, series: np.ndarray, energy: np.ndarray, granules: np.ndarray) -> None:
        """Samples: series (k, len(SERIES)) and energy (k, len(ENERGY)) rows, and the
        granule snapshots among them (s, n, len(self.columns)); in the kernel's column order."""
        if self.broken:
            raise OutputError(errno.EIO, f"cannot write {self.path}: an earlier write failed")
        k, s = len(series), len(granules)
        self._room(k, s)
        try:
            self._append(series, energy, granules, k, s)
        except (OSError, RuntimeError) as exc:
            self._fail(exc)

    def _append(self, series, energy, granules, k: int, s: int) -> None:
        for group, names, block, at in (("series", kernel.SERIES, series, self.samples),
                                        ("energy", kernel.ENERGY, energy, self.samples)):
            for j, name in enumerate(names):
                d = self._open(f"{group}/{name}")
                d.resize((at + k,))
                if k:
                    d[at:] = block[:, j]
        for j, name in enumerate(self.columns):
            d = self._open(f"granules/{name}")
            d.resize((self.snapshots + s, self.n))
            if s:
                d[self.snapshots:] = granules[:, :, j]
        self.samples += k
        self.snapshots += s

    def checkpoint(self, y: np.ndarray, pairs: np.ndarray, npairs: int, istep: int) -> None:
        """The state the samples so far end at, committed in two phases (see the module)."""
        if self.broken:
            raise OutputError(errno.EIO, f"cannot write {self.path}: an earlier write failed")
        try:
            self._checkpoint(y, pairs, npairs, istep)
        except (OSError, RuntimeError) as exc:
            self._fail(exc)
        self.committed = self.samples

    def _checkpoint(self, y, pairs, npairs, istep) -> None:
        k = self.slot
        st = {name: self._open(f"state/{name}") for name in
              ("y", "istep", "pairs", "npairs", "samples", "snapshots", "current")}
        st["y"][k] = y
        st["istep"][k] = float(istep)
        st["pairs"][k] = np.asarray(pairs).T
        st["npairs"][k] = int(npairs)
        st["samples"][k] = self.samples
        st["snapshots"][k] = self.snapshots
        self.f.flush()                  # the samples and the new slot are on disk ...
        st["current"][()] = k
        self.f.flush()                  # ... before the file says so
        self.slot = 1 - k
        self._ds = {}                   # closed once flushed: memory stays bounded

    def _open(self, name: str) -> h5py.Dataset:
        """A dataset, held open until the next commit: if a write fails, no handle of
        the failed block is closed (closing it would write again)."""
        d = self._ds.get(name)
        if d is None:
            d = self._ds[name] = self.f[name]
        return d

    def close(self, *, interrupted: bool, error: str, lattice_violations: int,
              precision_reached: bool | None, namelist: str | None = None,
              info: dict | None = None) -> Path:
        """End the run: close the SWMR file, reopen it and set the final attributes
        (and the namelist and info of a run whose length was decided as it went)."""
        if self.broken:
            raise OutputError(errno.EIO, f"cannot write {self.path}: an earlier write failed")
        try:
            check_room(self.path, _MARGIN)
            self._ds = {}
            self.f.close()
        except (OSError, RuntimeError) as exc:
            self._fail(exc)
        final = {"interrupted": float(interrupted), "error": error,
                 "lattice_violations": float(lattice_violations),
                 "precision_reached": -1.0 if precision_reached is None
                 else float(precision_reached)}
        if namelist is not None:
            final["namelist"] = namelist
        try:
            with open_hdf5_write(self.path) as f:   # (waits for readers)
                for k, v in final.items():
                    f.attrs[k] = v
                if info is not None:
                    del f["info"]
                    _write_info(f, info)
        except (OSError, RuntimeError) as exc:
            said = exc.strerror if isinstance(exc, OutputError) else \
                f"cannot write {self.path}: {io_reason(exc)}"
            raise OutputError(getattr(exc, "errno", None) or errno.EIO,
                              f"{said} (its samples are kept, marked interrupted: granudamp "
                              f"run --resume {self.path} completes it)") from None
        finally:                # also when Ctrl-C comes while it waits for a reader
            self.lock.release()
        return self.path

    def abandon(self) -> None:
        """Close without the final attributes: the file stays marked interrupted."""
        if not self.broken and getattr(self, "f", None) is not None and self.f.id.valid:
            try:
                ds, self._ds = self._ds, {}
                self.f.close()
            except (OSError, RuntimeError):
                self.broken = True
                keep_broken((self.f, ds))
        self.lock.release()


def _dataset(group: h5py.Group, name: str, shape: tuple, chunks: tuple, units: str, *,
             dtype=float, growing: bool = False, compress: bool = False) -> h5py.Dataset:
    """A chunked dataset of a result file with a Fletcher32 checksum (a flipped bit in the
    file is a read error); `growing`: extendible along its first dimension; `compress`:
    byte-shuffled and deflated (each chunk must then be written once, whole: see the
    module).  Every array dataset of the file is made here (``gd_hdf5.f90``'s
    ``growing`` and ``fixed`` make the same)."""
    filters = dict(chunks=chunks, fletcher32=True)
    if compress:                        # shuffle, deflate, then the checksum of the bytes
        filters.update(shuffle=True, compression="gzip", compression_opts=GZIP_LEVEL)
    if growing:     # along the first dimension only: an extensible-array chunk index,
        # whose appends SWMR does not leave stale (a fixed dimension of 0: all extendible)
        filters["maxshape"] = (None, *shape[1:]) if all(shape[1:]) else (None,) * len(shape)
    elif 0 in shape:                    # an empty array has nothing to check
        filters = {}
    d = group.create_dataset(name, shape=shape, dtype=dtype, **filters)
    d.attrs["units"] = units
    return d


def append_run(writer: ResultWriter, series: dict, energy: dict, granules: dict) -> None:
    """Append a run's samples held as named arrays (granule arrays may be FileArrays:
    they are copied a block of snapshots at a time)."""
    def columns(store, names, length):
        return np.column_stack([np.asarray(store[k], dtype=float) for k in names]) if length \
            else np.zeros((0, len(names)))
    k = len(series["t"])
    names = writer.columns
    writer.append(columns(series, kernel.SERIES, k), columns(energy, kernel.ENERGY, k),
                  np.zeros((0, writer.n, len(names))))
    count = len(granules[names[0]]) if granules else 0
    block = max(1, CHUNK_BYTES * 64 // (8 * len(names) * max(writer.n, 1)))
    none = np.zeros((0, len(kernel.SERIES)))
    for a in range(0, count, block):
        g = np.stack([np.asarray(granules[k][a:a + block], dtype=float)
                      for k in names], axis=-1)
        writer.append(none, np.zeros((0, len(kernel.ENERGY))), g)


def read_state(f: h5py.File):
    """(y, pairs (npairs, 2) 1-based, istep, samples, snapshots) of the committed state;
    samples and snapshots are None for a file of the older layout (format_version 1:
    /state/y a vector, the samples all whole)."""
    st = f["state"]
    if "current" not in st:
        pairs = np.asarray(st["pairs"][()], dtype=np.int64).reshape(-1, 2)
        return st["y"][()], pairs, int(round(float(st["istep"][()]))), None, None
    k = int(st["current"][()])
    if k < 0:
        raise OSError("the run has not written its first sample yet")
    npairs = int(st["npairs"][k])
    pairs = np.asarray(st["pairs"][k, :npairs], dtype=np.int64).reshape(-1, 2)
    return (st["y"][k], pairs, int(round(float(st["istep"][k]))), int(st["samples"][k]),
            int(st["snapshots"][k]))


def _write_info(f: h5py.File, info: dict) -> None:
    g = f.create_group("info")
    for k, v in info.items():
        g.create_dataset(k, data=float(v)).attrs["units"] = INFO_UNITS.get(k, "-")
