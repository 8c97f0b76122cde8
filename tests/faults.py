"""Faults a user can hit, shared by tests/test_faults.py and benchmarks/fault_inputs.py
(a plain module): a small disk, processes, truncated files."""

from __future__ import annotations

import contextlib
import os
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import granudamp as gd

GRANUDAMP = [sys.executable, "-m", "granudamp"]


def committed_samples(path) -> int:
    """The samples a result file being written holds so far (0 before its first commit,
    or while it cannot be read)."""
    try:
        with gd.resultfile.open_result(path) as f:
            k = int(f["state/current"][()])
            return int(f["state/samples"][k]) if k >= 0 else 0
    except (OSError, KeyError):
        return 0


def tiny_case(cycles: float = 25, granule_every: int = 1) -> gd.Config:
    """32 granules, unsettled: about 100 samples a cycle, a second of wall time per 10
    cycles (with a snapshot at every sample, its file is :func:`half_its_file` x 2)."""
    cfg = gd.default_config(total_mass=1.0)
    cfg.run.cycles = cycles
    cfg.run.settle_time = 0.0
    cfg.output.granule_every = granule_every
    return cfg


def half_its_file(cfg: gd.Config) -> float:
    """Half the size of the result file `cfg` plans [MB]: a disk that fills mid-run."""
    return 0.5 * float(cfg.validate()["file_size_estimate"]) / 2**20


@contextlib.contextmanager
def small_disk(folder: Path, megabytes: float):
    """(directory, preexec_fn): a `megabytes` tmpfs mounted at folder/disk when this
    process may mount (root), else a plain directory and a preexec_fn that limits the
    size of the files a child writes (RLIMIT_FSIZE, SIGXFSZ ignored: writes then fail
    with EFBIG, as on a full disk)."""
    disk = Path(folder) / "disk"
    disk.mkdir(exist_ok=True)
    mounted = False
    if os.geteuid() == 0:
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={int(megabytes * 1024)}k",
                               "tmpfs", str(disk)], capture_output=True)
        mounted = proc.returncode == 0
    limit = int(megabytes * 2**20)

    def limited():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    try:
        yield disk, (None if mounted else limited)
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(disk)], capture_output=True)


#: a progress line of the `granudamp` logger (stderr not a terminal): "2026-01-01 12:00:00
#: granudamp n=32: stopped, ..."
_LOG_LINE = re.compile(r"^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d granudamp ")


def error_lines(stderr: str) -> list[str]:
    """The lines of stderr that are not the plan, a progress bar or a progress line."""
    out = []
    for line in stderr.replace("\r", "\n").splitlines():
        s = line.strip()
        if not s or " %  (t = " in s or "sample/s" in s or "estimated wall time" in s \
                or s.startswith("granudamp n=") or "it/s]" in s \
                or _LOG_LINE.match(s):
            continue
        out.append(s)
    return out


def children(pid: int) -> list[int]:
    """Processes whose parent is `pid` (Linux /proc)."""
    kids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[1]) == pid:
            kids.append(int(d.name))
    return kids


def running(pid: int) -> bool:
    """Is `pid` alive and not a zombie?"""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] not in "ZX"


def wait_for(predicate, timeout: float, step: float = 0.02) -> bool:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return True
        time.sleep(step)
    return predicate()


def parts_left(folder: Path) -> list[Path]:
    return sorted(p for p in Path(folder).rglob("*") if ".part" in p.name or
                  p.name.endswith(".lock"))
