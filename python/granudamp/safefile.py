"""Outputs that survive faults: one lock per output, a guard against overwriting, and
replacement through a temporary file and an atomic rename.

Every command that writes a file goes through this module:

* :class:`FileLock` -- an advisory lock on ``OUT.lock`` beside the output (``flock``,
  exclusive, never waited for): a second writer of the same output is refused at once
  with one line naming the holder's process id.  ``granudamp-solve``
  (``fortran/gd_hdf5.f90``) takes the same lock the same way, so the two front ends
  exclude each other.  The lock file holds the holder's pid and is removed by it at
  the end; the kernel releases a ``flock`` of a killed process by itself, so a lock is
  never left stale.  (HDF5's own file locking does not cover a file in SWMR mode.)
* :func:`guard_output` -- an output is never one of the command's inputs, and an
  existing file is replaced only when asked (``--overwrite``); the refusal says
  ``--resume`` where the file holds a run that can be continued.
* :func:`replacing` -- a new version of a file is written to ``NAME.<pid>.part`` in
  the same directory, synced, and renamed over ``NAME``: a reader (or a crash) sees
  the old file or the new one, whole, never a part.  The ``.part`` file is removed on
  every way out (an exception, Ctrl-C, SIGTERM); those left by a process killed with
  SIGKILL are removed the next time the same file is written.
* :class:`OutputError` -- an output that cannot be written (a full disk, no
  permission, a lock held by another process): one line naming the file; the command
  line exits 3 for it (bad input exits 2).
"""

from __future__ import annotations

import atexit
import errno
import fcntl
import os
import re
import resource
import signal
import struct
import sys
from contextlib import contextmanager
from pathlib import Path
from .progress import counted
from typing import Iterable, Iterator

__all__ = ["OutputError", "OutputBusy", "OutputExists", "FileLock", "guard_output",
           "replacing", "part_path", "remove_stale_parts", "stale_parts", "io_reason", "same_file",
           "fsync_path", "EXIT_OUTPUT", "terminate_as_interrupt", "check_room",
           "keep_broken", "hdf5_replacing", "check_whole", "open_hdf5_read",
           "check_within", "hdf5_extent", "held_locks", "borrowed_locks",
           "open_hdf5_write", "READER_WAIT", "stop_signals_deferred", "live_writer"]

#: exit status of the command line when an output cannot be written
EXIT_OUTPUT = 3
LOCK_SUFFIX = ".lock"
PART_SUFFIX = ".part"


class OutputError(OSError):
    """An output file cannot be written (the message names it); the CLI exits 3."""


class OutputBusy(OutputError):
    """Another process holds the output's lock."""


class OutputExists(FileExistsError):
    """The output exists and replacing it was not asked for (the CLI exits 2)."""


def io_reason(exc: BaseException) -> str:
    """The operating system's words for an I/O failure, e.g. 'No space left on device'
    (HDF5 buries them in a long message: ``error message = '...'``)."""
    text = str(exc)
    found = re.findall(r"error message = '([^']*)'", text)
    if found:
        return found[-1]
    if isinstance(exc, OSError) and exc.errno and exc.strerror:
        return exc.strerror
    m = re.search(r"errno = (\d+)", text)
    if m:
        return os.strerror(int(m.group(1)))
    return text.splitlines()[0].strip("'\"") if text else type(exc).__name__


def same_file(a: str | Path, b: str | Path) -> bool:
    """Do the two paths name one file (the same inode, or the same resolved path)?"""
    a, b = Path(a), Path(b)
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def part_path(path: str | Path, keep_suffix: bool = False) -> Path:
    """Where a new version of `path` is written before the rename: ``NAME.<pid>.part``
    (``STEM.<pid>.part.SUFFIX`` with `keep_suffix`, for writers that go by the suffix)."""
    path = Path(path)
    if keep_suffix and path.suffix:
        return path.with_name(f"{path.stem}.{os.getpid()}{PART_SUFFIX}{path.suffix}")
    return path.with_name(f"{path.name}.{os.getpid()}{PART_SUFFIX}")


def remove_stale_parts(path: str | Path, keep: Path | None = None) -> list[Path]:
    """Remove the ``.part`` files of `path` whose writer no longer runs, but `keep`, and
    the locks those writers left on them; returns the parts removed."""
    removed = []
    for p in stale_parts(path):
        if keep is not None and p == Path(keep):
            continue
        try:
            p.unlink()
            removed.append(p)
        except OSError:
            pass
        try:                   # its dead writer's lock: free, so taken and removed
            FileLock(p).acquire().release()
        except OSError:        # (OutputBusy, OutputError: held, or not to be touched)
            pass
    return removed


def stale_parts(path: str | Path) -> list[Path]:
    """The ``.part`` files of `path` whose writer no longer runs (a killed process), in
    the order of their names."""
    path = Path(path)
    stale = []
    patterns = [(f"{glob_escape(path.name)}.*{PART_SUFFIX}", len(path.name) + 1,
                 len(PART_SUFFIX))]
    if path.suffix:
        patterns.append((f"{glob_escape(path.stem)}.*{PART_SUFFIX}{glob_escape(path.suffix)}",
                         len(path.stem) + 1, len(PART_SUFFIX) + len(path.suffix)))
    try:
        candidates = [(p, a, b) for pat, a, b in patterns for p in path.parent.glob(pat)]
    except OSError:
        return stale
    for p, a, b in sorted(candidates):
        pid = p.name[a:-b]
        if (re.fullmatch("[0-9]{1,9}", pid) and int(pid) != os.getpid()
                and not _pid_alive(int(pid))):
            stale.append(p)
    return stale


def glob_escape(name: str) -> str:
    return re.sub(r"([*?\[])", r"[\1]", name)


def fsync_path(path: str | Path) -> None:
    """Flush a file's data to the disk."""
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path.parent if str(path.parent) else ".", os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def replacing(path: str | Path, keep_suffix: bool = False) -> Iterator[Path]:
    """``with replacing(out) as tmp: write tmp`` -- then `tmp` is synced and renamed over
    `out`; on any exception `tmp` is removed and `out` is left as it was.  An I/O
    failure becomes an :class:`OutputError` naming `out`."""
    path = Path(path)
    tmp = part_path(path, keep_suffix)
    remove_stale_parts(path)
    try:
        yield tmp
        fsync_path(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        if isinstance(exc, OSError) and not isinstance(exc, (OutputError, FileNotFoundError,
                                                               OutputExists)):
            raise OutputError(exc.errno or errno.EIO,
                              f"cannot write {path}: {io_reason(exc)}") from None
        raise
    _fsync_dir(path)


@contextmanager
def hdf5_replacing(path: str | Path, update: bool = False):
    """``with hdf5_replacing(out) as f: write the h5py.File f`` -- the file is built in
    memory and then written through :func:`replacing`: HDF5 never meets a full disk
    (after which it can neither close the file nor exit cleanly), the disk is written
    by plain I/O, and a failure is one :class:`OutputError`.  `update`: start from the
    file's present content (the file then is small: an index, a summary)."""
    import io

    import h5py

    path = Path(path)
    buf = io.BytesIO()
    if update and path.exists():
        buf.write(path.read_bytes())
        buf.seek(0)
    f = h5py.File(buf, "a" if update and buf.getbuffer().nbytes else "w")
    try:
        yield f
    finally:
        f.close()
    with replacing(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(buf.getbuffer())


#: locks this process holds: lock path -> [fd, count] (a flock is per open file, so a
#: second FileLock of the same output in this process shares the first one's)
_HELD: dict[str, list] = {}


def _close_inherited_locks() -> None:          # in a forked child: the lock is the parent's
    for fd, _ in list(_HELD.values()):
        try:
            os.close(fd)
        except OSError:
            pass
    _HELD.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_inherited_locks)


def held_locks(targets: Iterable[str | Path | None]) -> tuple[str, ...]:
    """The locks of `targets` (None skipped) that this process holds: what it may lend
    to a worker process that writes one of them while this process waits for it
    (:func:`borrowed_locks`)."""
    keys = (FileLock(t).key for t in targets if t is not None)
    return tuple(k for k in keys if k in _HELD)


@contextmanager
def borrowed_locks(keys: Iterable[str]) -> Iterator[None]:
    """In a worker process, for the length of a task: take the locks `keys` as held.
    The parent that gave the task holds them (:func:`held_locks`) and waits for it (a
    replica set's first replica goes to the file the command locked).  The worker's own
    acquire and release of such a lock are counted on top of the borrowed one and never
    remove it; it works whatever the start method (fork, spawn, forkserver)."""
    added = [k for k in keys if k not in _HELD]
    for k in added:
        _HELD[k] = [-1, 1]              # no file descriptor of its own: the parent's lock
    try:
        yield
    finally:
        for k in added:
            _HELD.pop(k, None)


class FileLock:
    """The advisory lock of the output `target` (``TARGET.lock``, see the module).

    ``acquire()`` raises :class:`OutputBusy` at once if another process holds it (this
    process may take it again: it is counted).  Usable as a context manager;
    ``release()`` undoes one ``acquire()`` and is idempotent.
    """

    def __init__(self, target: str | Path):
        self.target = Path(target)
        self.path = self.target.with_name(self.target.name + LOCK_SUFFIX)
        self.key = os.path.abspath(self.path)
        self.taken = False

    @property
    def held(self) -> bool:
        return self.taken

    def acquire(self) -> "FileLock":
        if self.taken:
            return self
        if self.key in _HELD:
            _HELD[self.key][1] += 1
            self.taken = True
            return self
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as exc:
                raise OutputError(exc.errno, f"cannot write {self.target}: "
                                  f"{io_reason(exc)} (creating its lock {self.path.name})"
                                  ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                holder = _read_pid(fd)
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    who = f"process {holder}" if holder else "another process"
                    raise OutputBusy(errno.EBUSY, f"{self.target} is being written by {who} "
                                     f"(lock {self.path.name}): wait for it to finish or "
                                     "stop it, or choose another output") from None
                raise OutputError(exc.errno, f"cannot lock {self.target}: "
                                  f"{io_reason(exc)}") from None
            # its last holder may have removed the lock file between our open and flock
            try:
                st = os.stat(self.path)
                fst = os.fstat(fd)
                same = (st.st_ino, st.st_dev) == (fst.st_ino, fst.st_dev)
            except OSError:
                same = False
            if same:
                break
            os.close(fd)
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        except OSError:
            pass                # a full disk: the lock holds, only the pid is missing
        _HELD[self.key] = [fd, 1]
        self.taken = True
        return self

    def release(self) -> None:
        if not self.taken:
            return
        self.taken = False
        entry = _HELD.get(self.key)
        if entry is None:
            return
        entry[1] -= 1
        if entry[1] > 0:
            return
        del _HELD[self.key]
        try:
            os.unlink(self.path)             # while still held: no one locks a dead name
        except OSError:
            pass
        try:
            os.close(entry[0])
        except OSError:
            pass

    def __enter__(self) -> "FileLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def live_writer(path: str | Path) -> str:
    """Who writes `path`, if it is being written (its writer holds its lock; a killed one
    holds none, also while it is a process that has not been reaped): "process PID"
    ("another process" if its lock names none); "" if none does (or this process)."""
    lock = FileLock(path)
    try:
        lock.acquire().release()
    except OutputBusy:
        try:
            pid = int(lock.path.read_text().split()[0])
        except (OSError, ValueError, IndexError):
            return "another process"
        return f"process {pid}"
    except OSError:         # (no lock can be made here: nor by a writer)
        return ""
    return ""


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _describe(path: Path) -> tuple[str, bool]:
    """(what the existing file `path` is, can `granudamp run --resume` continue it?)"""
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError:
        return "a file", False
    if head != b"\x89HDF\r\n\x1a\n":
        return "a file", False
    try:
        with open_hdf5_read(path) as f:
            fmt = f.attrs.get("format", b"")
            fmt = fmt.decode() if isinstance(fmt, bytes) else str(fmt)
            if fmt == "granudamp-result":
                interrupted = float(f.attrs.get("interrupted", 0.0)) != 0.0
                err = f.attrs.get("error", b"")
                err = err.decode() if isinstance(err, bytes) else str(err)
                if interrupted and not err.strip("\x00 "):
                    return "a granudamp result of an interrupted run", True
                return "a granudamp result", False
            return (f"a {fmt} file" if fmt else "an HDF5 file"), False
    except (OSError, ImportError, ValueError, KeyError, RuntimeError):
        return "an HDF5 file", False


def guard_output(out: str | Path, *, inputs: Iterable[str | Path | None] = (),
                 overwrite: bool = False, option: str = "--out",
                 resume_hint: bool = False) -> Path:
    """Refuse an output that is one of the command's `inputs` (always), or that exists
    when `overwrite` is not set (:class:`OutputExists`; with `resume_hint`, a result of
    an interrupted run is pointed to ``granudamp run --resume``).  Returns `out`."""
    out = Path(out)
    for p in inputs:
        if p is not None and str(p) and same_file(out, p):
            raise OutputExists(errno.EEXIST, f"{option} {out} is an input of this command: "
                               f"writing it would destroy what is read; choose another {option}")
    if out.is_dir():
        raise OutputExists(errno.EISDIR, f"{option} {out} is a directory; give a file name")
    if (out.exists() or out.is_symlink()) and not overwrite:
        what, resumable = _describe(out)
        hint = (f"; continue it with granudamp run --resume {out}" if resume_hint and resumable
                else "")
        raise OutputExists(errno.EEXIST, f"{out} exists ({what}); it is not replaced without "
                           f"--overwrite{hint}, or choose another {option}")
    return out


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C would be: the same clean stop (exit 143)."""


def terminate_as_interrupt():
    """Make SIGTERM stop the process as Ctrl-C does (files closed, ``.part`` files
    removed, finished work kept); returns the handler it replaced (None: none replaced)."""
    def handler(signum, frame):
        raise _Terminated()
    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:          # not the main thread
        return None


@contextmanager
def stop_signals_deferred() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP noted while inside and delivered on leaving: a short
    write that must not be cut in the middle (HDF5 leaves a file cut during a write
    marked open for write, and every later read refuses it).  In a worker process
    SIGTERM otherwise ends the process at once.  Outside the main thread, where no
    handler can be set, it does nothing."""
    noted: list = []
    kinds = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    try:
        before = {k: signal.signal(k, lambda signum, frame: noted.append(signum))
                  for k in kinds if signal.getsignal(k) is not signal.SIG_IGN}
    except ValueError:          # not the main thread
        yield
        return
    try:
        yield
    finally:
        for k, handler in before.items():
            signal.signal(k, handler)
        for k in dict.fromkeys(noted):       # each kind once, in the order it came
            os.kill(os.getpid(), k)


def check_room(path: str | Path, nbytes: float) -> None:
    """Refuse (:class:`OutputError`) to write `nbytes` more to the file `path` when the
    file system lacks the room or the process's file-size limit (RLIMIT_FSIZE) would be
    passed: checked before a write, a full disk leaves the file whole and closable."""
    path = Path(path)
    try:
        st = os.statvfs(path.parent if str(path.parent) else ".")
        free = st.f_bavail * st.f_frsize
    except OSError:
        free = None
    if free is not None and nbytes > free:
        raise OutputError(errno.ENOSPC, f"cannot write {path}: {os.strerror(errno.ENOSPC)} "
                          f"({free / 2**20:.1f} MB free, {nbytes / 2**20:.1f} MB needed)")
    soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if soft != resource.RLIM_INFINITY:
        try:
            size = os.path.getsize(path)
        except OSError:
            size = 0
        if size + nbytes > soft:
            raise OutputError(errno.EFBIG, f"cannot write {path}: {os.strerror(errno.EFBIG)} "
                              f"(the process may write files of at most {counted(soft, 'byte')})")


_BROKEN: list = []


def keep_broken(obj) -> None:
    """Hold an HDF5 file whose write failed: HDF5 cannot close it (each try writes again,
    and the library crashes closing it at exit), so it stays open and the process ends
    with :func:`os._exit` (status 3) instead of crashing.  The file keeps every sample
    committed before the failure."""
    _BROKEN.append(obj)


def _exit_without_hdf5_crash() -> None:
    if _BROKEN:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        for key, (fd, _) in list(_HELD.items()):
            try:
                os.unlink(key)
            except OSError:
                pass
        os._exit(EXIT_OUTPUT)


atexit.register(_exit_without_hdf5_crash)


_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def hdf5_extent(path: str | Path) -> tuple[int, int | None, bool]:
    """(size [B], the end of file its HDF5 superblock records (None: unknown), is it
    flagged as open by a writer that has not closed it?)."""
    path = Path(path)
    with open(path, "rb") as fh:
        head = fh.read(64)
        size = os.fstat(fh.fileno()).st_size
    if not head.startswith(_SIGNATURE) or len(head) < 12:
        if len(head) < 8 and _SIGNATURE.startswith(head) and head:
            raise OSError(errno.EIO, f"{path} is truncated ({counted(size, 'byte')}): not a whole HDF5 file")
        return size, None, False     # not HDF5 at offset 0: h5py says what it is
    version = head[8]
    if version in (0, 1):
        width, at, writing = head[13], 24 + (4 if version == 1 else 0), False
    elif version in (2, 3):
        width, at, writing = head[9], 12, bool(head[11] & 0x05)
    else:
        return size, None, False
    if width not in (4, 8) or len(head) < at + 3 * width:
        return size, None, writing
    fmt = "<" + ("I" if width == 4 else "Q") * 3
    base, _, eof = struct.unpack_from(fmt, head, at)
    undefined = (1 << (8 * width)) - 1
    if eof == undefined or base == undefined:
        return size, None, writing
    return size, base + eof, writing


def check_whole(path: str | Path) -> None:
    """Refuse (OSError naming the file) an HDF5 file shorter than the end of file its
    superblock records: cut short by a copy that stopped or ``truncate`` (HDF5 itself
    does not check this in SWMR read mode, and retries for minutes).  A file whose
    writer did not close it may be short when a full disk stopped it: it is let
    through, and its reader checks that the samples it takes lie within it
    (:func:`granudamp.result.load`)."""
    size, end, writing = hdf5_extent(path)
    if end is not None and size < end and not writing:
        raise OSError(errno.EIO, f"{path} is truncated: {size} of the {counted(end, 'byte')} its "
                      "HDF5 header records (cut short by a full disk or an unfinished copy?)")


def check_within(path: str | Path, dataset, rows: int) -> None:
    """Refuse (OSError) a dataset of a short file (see :func:`check_whole`) whose first
    `rows` rows are not all stored within the file (HDF5 would read zeros there)."""
    size, end, _ = hdf5_extent(path)
    if end is None or size >= end:
        return
    d = dataset.id
    layout = dataset.chunks
    if layout is None:
        offset = d.get_offset()
        if offset is not None and offset + d.get_storage_size() > size:
            raise OSError(errno.EIO, f"{path} is truncated: {dataset.name} lies beyond its "
                          f"end ({counted(size, 'byte')})")
        return
    for i in range(d.get_num_chunks()):
        info = d.get_chunk_info(i)
        if info.chunk_offset[0] < rows and info.byte_offset + info.size > size:
            raise OSError(errno.EIO, f"{path} is truncated: the samples of {dataset.name} "
                          f"from row {info.chunk_offset[0]} lie beyond its end ({counted(size, 'byte')})")


#: longest a writer waits for readers to let go of a file it must reopen [s]
READER_WAIT = 10.0


def open_hdf5_write(path: str | Path, mode: str = "r+", wait: float | None = None):
    """The HDF5 file `path` opened to write (h5py.File in `mode`), waiting up to `wait`
    [s] (None: :data:`READER_WAIT`) while readers hold it open.

    HDF5 locks a file it opens: a reader holds a shared lock while the file is open, and
    opening it to write then fails with EAGAIN ("Resource temporarily unavailable").  A
    run's file is written in SWMR mode, which readers do not block, but the final
    attributes are set by reopening it after the SWMR writer closes: a reader that looks
    in between (``granudamp analyze`` on a running file, a notebook that polls it) must
    not make the run fail.  (A new file is made under a part name no reader opens, and
    renamed into place once SWMR writing has begun: ``resultfile.ResultWriter``.)
    Readers open and close within milliseconds, so the open is tried again every 10 ms;
    a file held open for longer than `wait` raises :class:`OutputError` (exit 3), naming
    the file and what holds it.  Our own lock (:class:`FileLock`) keeps other writers
    out meanwhile."""
    import time

    import h5py

    wait = READER_WAIT if wait is None else wait
    deadline = time.monotonic() + wait
    while True:
        try:
            return h5py.File(path, mode)
        except OSError as exc:
            held = exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK) or \
                "unable to lock file" in str(exc)
            if not held:
                raise
            if time.monotonic() >= deadline:
                raise OutputError(errno.EAGAIN, f"cannot write {path}: another process has "
                                  f"held it open to read for over {wait:g} s (HDF5's lock): "
                                  "close that reader") from None
            time.sleep(0.01)


def open_hdf5_read(path: str | Path):
    """An HDF5 file opened to read (h5py.File), also one whose writer has not closed it
    (SWMR read mode, with few metadata read attempts); a truncated file is refused at
    once (:func:`check_whole`)."""
    import h5py

    check_whole(path)
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        try:
            return _open_swmr(path)
        except OSError:
            raise exc from None


#: tries of a SWMR reader at metadata whose checksum fails (HDF5's default, 100, backs
#: off exponentially: a corrupt file hangs for hours; 20 take about a millisecond)
_READ_ATTEMPTS = 20
_SET_ATTEMPTS: list = []


def _metadata_read_attempts():
    """H5Pset_metadata_read_attempts of the libhdf5 h5py uses (None if not found)."""
    if not _SET_ATTEMPTS:
        fn = None
        try:
            import ctypes
            import re

            with open("/proc/self/maps") as fh:
                libs = sorted(set(re.findall(r"(/\S*/libhdf5[-.][^/\s]*)", fh.read())))
            for lib in libs:
                try:
                    fn = ctypes.CDLL(lib).H5Pset_metadata_read_attempts
                except (OSError, AttributeError):
                    continue
                fn.argtypes, fn.restype = [ctypes.c_int64, ctypes.c_uint], ctypes.c_int
                break
        except OSError:
            fn = None
        _SET_ATTEMPTS.append(fn)
    return _SET_ATTEMPTS[0]


def _open_swmr(path):
    """Open in SWMR read mode with few metadata read attempts (see _READ_ATTEMPTS)."""
    import h5py

    setter = _metadata_read_attempts()
    if setter is None:
        return h5py.File(path, "r", libver="latest", swmr=True)
    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_fclose_degree(h5py.h5f.CLOSE_STRONG)
    fapl.set_libver_bounds(h5py.h5f.LIBVER_LATEST, h5py.h5f.LIBVER_LATEST)
    if setter(fapl.id, _READ_ATTEMPTS) < 0:
        return h5py.File(path, "r", libver="latest", swmr=True)
    fid = h5py.h5f.open(os.fsencode(str(path)), h5py.h5f.ACC_RDONLY | h5py.h5f.ACC_SWMR_READ,
                        fapl=fapl)
    return h5py.File(fid)
