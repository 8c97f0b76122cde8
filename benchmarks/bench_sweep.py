"""Wall time of the main job, the default sweep (1-7 kg on cases/paper_sweep.nml, each case
at the default precision), on this machine.

Runs the README's command, `granudamp sweep --out granudamp_sweep.h5 --figures
figures` (default case, masses, precision and maximum cycles, the local worker
processes), in a temporary folder, and reads its sweep file.  Prints each
case's cycles, precision and time; the wall time against the target of 120 s
on 2 cores; and two figures less sensitive to other users of the machine: the
serial time (the sum of the cases' own wall times) and the CPU time of the
command and its workers (what the job costs on an idle machine of one core
per worker, whatever the load).  The load average before and after says how
busy the machine was.

    python benchmarks/bench_sweep.py [--workers N] [--masses 1 2 3 4 5 6 7] [--precision 0.03]
        [--max-cycles 400] [--set run.dt=...] [--keep DIR]

--keep DIR keeps the sweep file and its figures (as the README's command writes them) in DIR.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import granudamp as gd
from granudamp.cli import summary_table

TARGET_S = 120.0


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def _stat(pid: str):
    """(parent pid, CPU time [s]) of a process from /proc, or None once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return int(fields[1]), (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cpu_of_tree(root: int, seen: dict) -> None:
    """Record in `seen` (pid -> CPU time [s]) every living process under `root`.

    The sweep leaves its worker processes to end on their own (it does not wait
    for them), so the command's own resource usage need not hold theirs; a poll
    does not depend on it, and keeps each process's last CPU time (at most one
    poll interval of it is lost when a process ends; measured: 139 s polled,
    against 131 s from the command's resource usage in another run)."""
    parents = {}
    for pid in os.listdir("/proc"):
        if pid.isdigit() and (st := _stat(pid)) is not None:
            parents[int(pid)] = st
    for pid, (ppid, cpu) in parents.items():
        p = pid
        while p in parents and p != root:
            p = parents[p][0]
        if p == root:
            seen[pid] = cpu


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--masses", type=float, nargs="+", default=None,
                   help="default: the command's own (1 to 7 kg)")
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--precision", type=float, default=None, help="default: the command's own")
    p.add_argument("--max-cycles", type=int, default=None, help="default: the command's own")
    p.add_argument("--keep", default=None, help="folder to keep the sweep file and figures in")
    args = p.parse_args()
    extra = []
    if args.workers:
        extra += ["--workers", str(args.workers)]
    if args.masses:
        extra += ["--masses", *(f"{m:g}" for m in args.masses)]
    if args.precision is not None:
        extra += ["--precision", f"{args.precision:g}"]
    if args.max_cycles is not None:
        extra += ["--max-cycles", str(args.max_cycles)]
    for s in args.set:
        extra += ["--set", s]
    exe = Path(sys.executable).with_name("granudamp")
    command = [str(exe) if exe.exists() else "granudamp", "sweep",
               "--out", "granudamp_sweep.h5", "--figures", "figures", *extra]
    with tempfile.TemporaryDirectory() as d:
        folder = Path(args.keep or d)
        folder.mkdir(parents=True, exist_ok=True)
        out = folder / "granudamp_sweep.h5"
        if out.exists():
            out.unlink()
        before = load()
        print(f"bench_sweep: {' '.join(command[1:])} (in {folder}); load average {before} "
              f"on {os.cpu_count()} cores", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.Popen(command, cwd=folder, stdout=subprocess.DEVNULL)
        seen = {}
        while proc.poll() is None:
            cpu_of_tree(proc.pid, seen)
            time.sleep(0.2)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            print(f"bench_sweep: the command failed (exit {proc.returncode})")
            return proc.returncode
        cpu = sum(seen.values())
        res = gd.load_sweep(out)
    s = res.summary
    serial = float(np.sum(s["wall_time"]))
    workers = args.workers or os.cpu_count()
    print(f"default sweep: {len(res.names)} cases, {workers} workers, {os.cpu_count()} cores")
    for i, name in enumerate(res.names):
        print(f"  {name:24s} {int(s['number'][i]):4d} granules  {s['cycles_run'][i]:4.0f} cycles  "
              f"xi_error/xi {100 * s['xi_error'][i] / s['xi'][i]:4.1f} %"
              f"{'' if s['precision_reached'][i] else ' (not reached)':15s} {s['wall_time'][i]:7.1f} s")
    print(f"wall time {wall:.1f} s; serial (sum of the cases' wall times) {serial:.1f} s; "
          f"CPU time of the command and its workers {cpu:.1f} s (polled) ({cpu / workers:.1f} s per "
          f"worker: the least wall time on {workers} idle cores)")
    print(f"load average before {before}, after {load()} (1, 5, 15 min) on {os.cpu_count()} cores")
    print(summary_table(s))
    print(f"target: whole default sweep under {TARGET_S:.0f} s on 2 cores: "
          f"{'met' if wall <= TARGET_S else 'MISSED'} ({wall / TARGET_S:.2f} of the target); "
          f"CPU time per worker {cpu / workers:.1f} s "
          f"({'within' if cpu / workers <= TARGET_S else 'above'} it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
