"""Wall time of the main job, the default sweep (1-7 kg on cases/paper_sweep.nml, each case
at the default precision), or of the sphere damper's (`--case spheres`), on this machine,
and where its time goes.

Runs the README's command, `granudamp sweep --out granudamp_sweep.h5 --figures
figures` (default case, masses, precision and maximum cycles, the local worker
processes), in a temporary folder, and reads its sweep file.  Prints, per case, its
granules, the cycles and kernel steps it ran (deterministic), the precision
reached, and the CPU time it took in its worker: in the kernel's steps, in the
precision checks, in settling and in the rest of its Python (analysis, record).
Then the figures of the whole command: its wall time; the serial time (the sum of
the cases' CPU times); the CPU time of the command and its workers, polled over its
process tree (per worker, and the parent's own: start-up, the file, the figures);
and the wall time the command would take on an idle machine of `--workers` cores,
from these CPU times: the cases in the sweep's order, each taken by the first worker
free, plus the parent's CPU time (an upper bound of its serial part).  CPU times
depend less on other users of the machine than wall times do, but not nothing:
cache sharing and context switches make them grow with the load, so the load
average before and after is printed, and comparisons are made side by side.

    python benchmarks/bench_sweep.py [--case spheres] [--workers N] [--masses 1 2 3 4 5 6 7]
        [--precision 0.03] [--max-cycles 400] [--set run.integrator=verlet] [--keep DIR]
        [--against PYTHON] [--repeat 1] [--granule-step-ns NS]

--keep DIR keeps the sweep file and its figures (as the README's command writes them) in DIR.
--against PYTHON is the named baseline: the same command run by another installation's
interpreter (``PYTHON -m granudamp sweep ...``, e.g. a virtual environment of another
commit), alternated with this one `--repeat` times (this, other, this, other, ...); the
ratios this/other of the idle-machine estimate, the CPU time per worker and the wall
time are printed pair by pair, with their medians.
--granule-step-ns NS is the kernel's CPU time per granule-step on an idle machine [ns]
(docs/performance.md: 128 under RK4 and 54.3 under Verlet on the default 5 kg bed at a
load below 1); the idle wall time is then also printed with each case's kernel steps,
which are deterministic, at that cost: an estimate that the load of the moment does not
inflate.  The kernel's CPU time per granule-step in the sweep, printed beside it, shows
by how much the load inflated the measured CPU times.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np

import granudamp as gd
from granudamp.cli import summary_table
from granudamp.sweep import case_cost, longest_first, makespan

#: the targets of each built-in case's sweep on an idle 2-core machine [s] (wall time), by
#: case and integrator
TARGETS_S = {("paper", "rk4"): 90.0, ("paper", "verlet"): 60.0,
             ("spheres", "rk4"): 900.0, ("spheres", "verlet"): 900.0}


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
    """Record in `seen` (pid -> CPU time [s]) every living process under `root` (itself too).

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


def run_once(python: str, extra: list, folder: Path, main_job: bool = True) -> dict:
    """The command run by `python` in `folder`: its figures (wall, CPU, per case)."""
    command = [python, "-m", "granudamp", "sweep", "--out", "granudamp_sweep.h5",
               "--figures", "figures", *extra]
    out = folder / "granudamp_sweep.h5"
    for old in (out, folder / "granudamp_sweep.cases"):
        if old.is_dir():
            for f in old.iterdir():
                f.unlink()
            old.rmdir()
        elif old.exists():
            old.unlink()
    before = load()
    t0 = time.perf_counter()
    env = dict(os.environ, PATH=f"{Path(python).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.Popen(command, cwd=folder, stdout=subprocess.DEVNULL, env=env)
    seen: dict = {}
    while proc.poll() is None:
        cpu_of_tree(proc.pid, seen)
        time.sleep(0.2)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed (exit {proc.returncode})")
    res = gd.load_sweep(out)
    s = res.summary
    parent = seen.get(proc.pid, float("nan"))
    return {"python": python, "wall": wall, "cpu": sum(seen.values()), "parent": parent,
            "workers_cpu": sum(v for k, v in seen.items() if k != proc.pid),
            "load_before": before, "load_after": load(), "result": res, "summary": s,
            "main_job": main_job}


def case_attrs(path: Path, name: str) -> dict:
    """The attributes of a case in the sweep file `path` (its namelists, checks)."""
    with h5py.File(path, "r") as f:
        return dict(f["cases"][name].attrs)


def case_cpu(run: dict) -> dict:
    """Each case's CPU time in its worker [s]; for a build whose cases keep none, its wall
    time scaled by the workers' polled CPU time over the sum of the wall times."""
    res, s = run["result"], run["summary"]
    if "cpu_time" in s and np.all(np.isfinite(s["cpu_time"])):
        return dict(zip(res.names, s["cpu_time"]))
    scale = run["workers_cpu"] / float(np.sum(s["wall_time"]))
    return dict(zip(res.names, s["wall_time"] * scale))


def idle_estimate(run: dict, workers: int) -> float:
    """Wall time on an idle machine of `workers` cores from the run's CPU times [s]: its
    cases in the sweep's order (longest expected first), each taken by the first worker
    free, plus the parent's own CPU time."""
    res = run["result"]
    cpu = case_cpu(run)
    order = longest_first(res.names, _schedule_costs(res))
    return makespan([cpu[n] for n in order], workers) + run["parent"]


def _schedule_costs(res) -> dict:
    """The sweep's expected cost of each case, which sets the order the cases start in."""
    return {n: case_cost(gd.Config.from_namelist_text(case_attrs(res.path, n)["namelist"]),
                         SimpleNamespace(replicas=1)) for n in res.names}


def report(run: dict, workers: int, label: str, granule_step_ns: float | None = None,
           case: str = "paper") -> float:
    """Print the run's figures, per case and in all; return its idle-machine estimate [s].

    granule_step_ns: the kernel's CPU time per granule-step on an idle machine [ns]; then
    also the idle wall time with each case's kernel steps at that cost (the steps are
    deterministic, so the estimate does not depend on the load), the rest of each case's
    CPU time (where the build records it) and the parent's as measured."""
    res, s = run["result"], run["summary"]
    nan = np.full(len(res.names), np.nan)
    cpu = np.array([case_cpu(run)[n] for n in res.names])
    kern, chk, stl = (np.asarray(s.get(k, nan)) for k in
                      ("kernel_cpu_time", "check_cpu_time", "settle_cpu_time"))
    print(f"{label}: {run['python']} -m granudamp sweep; load average {run['load_before']} "
          f"before, {run['load_after']} after (1, 5, 15 min) on {os.cpu_count()} cores")
    print(f"  {'case':16s} {'n':>4s} {'cycles':>6s} {'steps':>9s} {'xi_err/xi':>9s}  "
          f"{'CPU [s]':>7s} {'kernel':>7s} {'checks':>6s} {'settle':>6s} {'python':>6s} "
          f"{'wall [s]':>8s}")
    steps_total, granule_steps, integrator = 0, 0, "rk4"
    case_granule_steps = []
    for i, name in enumerate(res.names):
        attrs = case_attrs(res.path, name)
        integrator = gd.Config.from_namelist_text(attrs["namelist"]).run.integrator
        steps = int(gd.kernel.prepare(attrs["namelist_run"])["nsteps"])
        steps_total += steps
        granule_steps += steps * int(s["number"][i])
        case_granule_steps.append(steps * int(s["number"][i]))
        py = cpu[i] - kern[i] - chk[i] - stl[i]
        reached = "" if s["precision_reached"][i] else " (not reached)"
        checks = f"  {int(attrs['checks'])} checks" if "checks" in attrs else ""
        print(f"  {name[:16]:16s} {int(s['number'][i]):4d} {s['cycles_run'][i]:6.0f} "
              f"{steps:9d} {100 * s['xi_error'][i] / s['xi'][i]:7.1f} %  {cpu[i]:7.1f} "
              f"{kern[i]:7.1f} {chk[i]:6.2f} {stl[i]:6.2f} {py:6.2f} {s['wall_time'][i]:8.1f}"
              f"{checks}{reached}")
    serial = float(np.sum(cpu))
    idle = idle_estimate(run, workers)
    share = (f", {100 * np.nansum(kern) / serial:.1f} % of it in the kernel's steps"
             if np.all(np.isfinite(kern)) else " (scaled from wall times)")
    print(f"  {int(np.sum(s['cycles_run']))} cycles, {steps_total:.4g} kernel steps; serial "
          f"(the cases' CPU time) {serial:.1f} s{share}")
    if np.all(np.isfinite(kern)):       # the load's mark on CPU times (--granule-step-ns)
        print(f"  kernel CPU time per granule-step {1e9 * np.sum(kern) / granule_steps:.0f} ns "
              f"({integrator}; against the same on an idle machine it shows the load)")
    print(f"  wall time {run['wall']:.1f} s; CPU time of the command and its workers "
          f"{run['cpu']:.1f} s (polled): {run['workers_cpu'] / workers:.1f} s per worker, "
          f"{run['parent']:.1f} s in the parent (start-up, file, figures)")
    # the targets are the built-in case's sweep: its masses, precision and cycles on 2 workers
    main_job = run["main_job"] and workers == 2
    target = TARGETS_S.get((case, integrator)) if main_job else None
    verdict = "" if target is None else (
        f" (target {target:.0f} s for {integrator}: {'met' if idle <= target else 'MISSED'})")
    print(f"  wall time on {workers} idle cores at these CPU times: {idle:.1f} s{verdict} (CPU "
          f"times grow with the load average: on an idle machine they are lower)")
    if granule_step_ns:
        rest = np.where(np.isfinite(kern), cpu - kern, 0.0)
        cost = dict(zip(res.names, 1e-9 * granule_step_ns * np.array(case_granule_steps) + rest))
        order = longest_first(res.names, _schedule_costs(res))
        steady = makespan([cost[n] for n in order], workers) + run["parent"]
        verdict = "" if target is None else (
            f" (target {target:.0f} s: {'met' if steady <= target else 'MISSED'})")
        kernel_idle = 1e-9 * granule_step_ns * granule_steps
        unrecorded = "" if np.all(np.isfinite(kern)) else "; this build records no rest"
        print(f"  wall time on {workers} idle cores with the kernel at {granule_step_ns:g} ns per "
              f"granule-step: {steady:.1f} s{verdict} (the kernel's steps {kernel_idle:.1f} s of "
              f"CPU; the rest of the cases' CPU time and the parent's as measured{unrecorded})")
    return idle


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="paper", choices=sorted({c for c, _ in TARGETS_S}),
                   help="the built-in case swept (default: paper, the main job)")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--masses", type=float, nargs="+", default=None,
                   help="default: the command's own (1 to 7 kg)")
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--precision", type=float, default=None, help="default: the command's own")
    p.add_argument("--max-cycles", type=int, default=None, help="default: the command's own")
    p.add_argument("--keep", default=None, help="folder to keep the sweep file and figures in")
    p.add_argument("--against", default=None, metavar="PYTHON",
                   help="another installation's interpreter: its sweep alternated with this one")
    p.add_argument("--granule-step-ns", type=float, default=None, metavar="NS",
                   help="the kernel's CPU time per granule-step on an idle machine [ns]: also "
                        "print the idle wall time with the kernel's steps at that cost")
    p.add_argument("--repeat", type=int, default=1, help="pairs with --against (default 1)")
    args = p.parse_args()
    extra = [] if args.case == "paper" else ["--case", args.case]   # older builds: no --case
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
    workers = args.workers or os.cpu_count()
    main_job = not (args.masses or args.precision is not None or args.max_cycles is not None
                    or any(not x.startswith("run.integrator=") for x in args.set))
    with tempfile.TemporaryDirectory() as d:
        folder = Path(args.keep or d)
        folder.mkdir(parents=True, exist_ok=True)
        if not args.against:
            run = run_once(sys.executable, extra, folder, main_job)
            report(run, workers, "this installation", args.granule_step_ns, args.case)
            print(summary_table(run["summary"]))
            return 0
        other = folder / "against"
        other.mkdir(exist_ok=True)
        ratios = {"idle estimate": [], "CPU per worker": [], "wall": []}
        for k in range(args.repeat):
            pair = {}
            for label, python, where in (("this", sys.executable, folder),
                                         ("other", args.against, other)):
                run = run_once(python, extra, where, main_job)
                pair[label] = (run, report(run, workers, f"pair {k + 1}, {label}",
                                            args.granule_step_ns, args.case))
            (a, ia), (b, ib) = pair["this"], pair["other"]
            r = {"idle estimate": ia / ib, "CPU per worker": a["workers_cpu"] / b["workers_cpu"],
                 "wall": a["wall"] / b["wall"]}
            for key, v in r.items():
                ratios[key].append(v)
            print(f"pair {k + 1}: this/other "
                  + ", ".join(f"{key} {v:.3f}" for key, v in r.items()))
        print("this/other, median of the pairs: " + ", ".join(
            f"{key} {statistics.median(v):.3f}" for key, v in ratios.items()))
        print(summary_table(pair["this"][0]["summary"]))
        print("(the other installation's)")
        print(summary_table(pair["other"][0]["summary"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
