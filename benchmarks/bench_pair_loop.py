"""The cost of a sphere-step on the 1,000-sphere race bed, now and against a baseline build.

The bed is benchmarks/bench_vs_lammps_3d.py's (steel spheres, r = 5 mm, mu = 0.3,
friction_law 'linear_history', 10 x 10 diameters, T/16000), settled there and driven
WARM_CYCLES of a cycle with velocity Verlet, so that its contacts carry loaded slip
springs; each measurement starts from that state.  For velocity Verlet and RK4 it
prints:

* CPU ns per sphere-step: the kernel's CPU time over `--steps` steps (two samples
  included), the median over `--rounds` runs, each run a fresh process, the builds
  alternating (A B A B); the ratio now/baseline is the median of the pair-by-pair
  ratios, with the machine's load beside it;
* instructions per sphere-step (when valgrind is installed): callgrind's count inside
  the stepper's step over `--callgrind-steps` steps (deterministic), and the share of
  it in the pair loop (sphere_pair_contacts with what it calls) and in the power pass
  at the step's end (Verlet).

The baseline is a granudamp installed from a named revision into a folder of its own,
e.g. ``git archive REV | tar -x -C /tmp/base-src && pip install --target /tmp/base
/tmp/base-src``; without it only "now" is printed.

    python benchmarks/bench_pair_loop.py [--baseline DIR --baseline-name REV]
        [--steps 1500] [--rounds 5] [--callgrind-steps 100] [--cache DIR]
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import pickle
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
BED = 1000               # spheres
STEPS_PER_CYCLE = 16000  # dt = T/16000, the race's step for both integrators
WARM_CYCLES = 0.25       # the drive's cycles before the measured steps (velocity Verlet)
STEPPER = {"verlet": "*verlet_step", "rk4": "*rk4_step"}   # callgrind's functions
PAIR_LOOP = "sphere_pair_contacts"
POWER_PASS = "sphere_pair_powers_at_end"


def bed_file(cache: Path) -> Path:
    """The warmed bed's pickle in `cache`, made (and the settled bed cached) when missing."""
    path = cache / f"pair_loop_bed_{BED}_T{STEPS_PER_CYCLE}.pkl"
    if path.exists():
        return path
    sys.path.insert(0, str(HERE)); sys.path.insert(0, str(HERE.parent / "validation" / "lammps"))
    import bench_vs_lammps_3d as race
    from bench_vs_lammps import settled
    from compare_lammps_3d import seeded_sphere_state
    from sphere_runs import run_spheres
    base = settled(BED, 8000, 0, cache, case=functools.partial(race.case, integrator="verlet"),
                   seeded=seeded_sphere_state, tag="race3d_settled")
    cfg = race.case(BED, STEPS_PER_CYCLE, 1, "verlet")
    cfg.run.duration = WARM_CYCLES / race.FREQUENCY
    state = run_spheres(cfg, base).state
    path.write_bytes(pickle.dumps(state))
    return path


def worker(integrator: str, steps: int, bed: Path) -> None:
    """Run `steps` steps of `integrator` from the bed; print the kernel's CPU time [s]."""
    sys.path.insert(0, str(HERE)); sys.path.insert(0, str(HERE.parent / "validation" / "lammps"))
    import bench_vs_lammps_3d as race
    from sphere_runs import run_spheres
    state = pickle.loads(bed.read_bytes())
    cfg = race.case(BED, STEPS_PER_CYCLE, 1, integrator)
    cfg.run.duration = steps * cfg.run.dt
    res = run_spheres(cfg, state)
    print(json.dumps({"cpu": res.cpu, "steps": int(res.info["nsteps"]), "n": int(state.n)}))


def command(python: str, path: str | None, integrator: str, steps: int, bed: Path) -> tuple:
    env = dict(os.environ)
    if path:
        env["PYTHONPATH"] = path + os.pathsep + env.get("PYTHONPATH", "")
    return [python, str(Path(__file__).resolve()), "--worker", integrator, str(steps),
            str(bed)], env


def cpu_ns(python, path, integrator, steps, bed) -> float:
    cmd, env = command(python, path, integrator, steps, bed)
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    r = json.loads(out.strip().splitlines()[-1])
    return r["cpu"] / (r["steps"] * r["n"]) * 1e9


def instructions(python, path, integrator, steps, bed) -> dict:
    """callgrind's instructions per sphere-step inside the stepper's step ('step') and,
    inclusive of what they call, in the pair loop ('pairs') and the power pass ('powers')."""
    cmd, env = command(python, path, integrator, steps, bed)
    with tempfile.TemporaryDirectory(prefix="granudamp-callgrind-") as tmp:
        out = Path(tmp) / "callgrind.out"
        vg = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
              f"--toggle-collect={STEPPER[integrator]}"]
        p = subprocess.run(vg + cmd, env=env, capture_output=True, text=True, check=True)
        r = json.loads(p.stdout.strip().splitlines()[-1])
        table = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100",
                                str(out)], capture_output=True, text=True, check=True).stdout
    per = r["steps"] * r["n"]
    total = int(re.search(r"Collected\s*:\s*(\d+)", p.stderr).group(1))
    counts = {"step": total / per}
    for key, name in (("pairs", PAIR_LOOP), ("powers", POWER_PASS)):
        hits = [int(m.group(1).replace(",", "")) for m in
                re.finditer(r"^\s*([\d,]+)\s.*?" + re.escape(name.lstrip("*")) + r"[\s'.]",
                            table, re.M)]
        counts[key] = max(hits, default=0) / per
    return counts


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worker", nargs=3, metavar=("INTEGRATOR", "STEPS", "BED"),
                   help=argparse.SUPPRESS)
    p.add_argument("--baseline", default=None,
                   help="folder holding a granudamp installed from the baseline revision")
    p.add_argument("--baseline-name", default="baseline", help="the baseline's revision")
    p.add_argument("--steps", type=int, default=1500, help="steps of a timed run")
    p.add_argument("--rounds", type=int, default=5, help="timed runs of each build")
    p.add_argument("--callgrind-steps", type=int, default=100,
                   help="steps of a counted run (0: no counts)")
    p.add_argument("--integrators", nargs="+", choices=sorted(STEPPER), default=["verlet", "rk4"])
    p.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "granudamp-bench",
                   help="folder for the settled and warmed bed")
    args = p.parse_args()
    if args.worker:
        worker(args.worker[0], int(args.worker[1]), Path(args.worker[2]))
        return 0
    for name in ("steps", "rounds"):
        if getattr(args, name) < 1:
            p.error(f"--{name} = {getattr(args, name)} is not allowed: it must be >= 1")
    if args.callgrind_steps < 0:
        p.error(f"--callgrind-steps = {args.callgrind_steps} is not allowed: it must be >= 0")
    if args.baseline and not (Path(args.baseline) / "granudamp").is_dir():
        p.error(f"--baseline = {args.baseline} is not allowed: it holds no granudamp package")
    args.cache.mkdir(parents=True, exist_ok=True)
    bed = bed_file(args.cache)
    builds = {"now": None}
    if args.baseline:
        builds = {args.baseline_name: args.baseline, "now": None}
    counting = args.callgrind_steps > 0 and shutil.which("valgrind") is not None
    print(f"bed of {BED} spheres, dt = T/{STEPS_PER_CYCLE}, {args.steps} steps a timed run, "
          f"{args.rounds} rounds; load {os.getloadavg()[0]:.1f} at the start")
    for integ in args.integrators:
        times = {b: [] for b in builds}
        for _ in range(args.rounds):                   # A B A B
            for b, path in builds.items():
                times[b].append(cpu_ns(sys.executable, path, integ, args.steps, bed))
        print(f"{integ} (load {os.getloadavg()[0]:.1f}):")
        counts = {}
        for b, path in builds.items():
            line = f"  {b:>12s}: {statistics.median(times[b]):7.1f} ns/sphere-step CPU " \
                   f"(min {min(times[b]):.1f}, max {max(times[b]):.1f})"
            if counting:
                counts[b] = instructions(sys.executable, path, integ, args.callgrind_steps, bed)
                line += f"; {counts[b]['step']:7.0f} instructions/sphere-step, pair loop " \
                        f"{counts[b]['pairs']:6.0f}"
                if integ == "verlet":
                    line += f", power pass {counts[b]['powers']:4.0f}"
            print(line)
        if len(builds) == 2:
            base = next(iter(builds))
            ratios = [a / b for a, b in zip(times["now"], times[base])]
            line = f"  now/{base}: CPU {statistics.median(ratios):.3f} (pairs: " \
                   f"{min(ratios):.3f}-{max(ratios):.3f})"
            if counting:
                line += f"; instructions {counts['now']['step'] / counts[base]['step']:.3f}, " \
                        f"pair loop {counts['now']['pairs'] / counts[base]['pairs']:.3f}"
            print(line)
    if args.callgrind_steps > 0 and not counting:
        print("valgrind is not installed: no instruction counts")
    return 0


if __name__ == "__main__":
    sys.exit(main())
