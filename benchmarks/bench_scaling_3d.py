"""Cost and memory per sphere-step from 1,000 to 1,000,000 spheres: is the 3-D kernel O(n)?

A bed of n spheres (tests/beds.py sphere_box: a hexagonal bed 10 layers deep in a
box as wide as deep, its width growing as sqrt(n), unsettled), each integrator
through the kernel, each timing in a fresh process: after a first step (which makes the
model the later calls reuse), `--steps` steps and 2 x `--steps` steps from the bed as made (one sample at the end of each), and the difference of their
CPU times over `--steps`, which leaves out what a kernel call costs once (its stepper's
arrays, the sample) and times the same stretch of the bed's fall at every size: CPU
time per sphere-step (median of `--repeat`), the share of the longer call's CPU time the
system took (page faults of memory mapped afresh at every step would raise it), ns per
listed pair, and the memory a sphere costs (the process's peak resident memory over its size
before the bed was made, per sphere).  The named baseline of the ratios is the
1,000-sphere bed of the same build.  Target: every bed within 1.3x of it.

--against BUILD times another build's kernel (a folder holding its _kernel.*.so: a
meson build directory or an installed granudamp's folder) alternated with this one,
size by size, round by round, and prints the cost of this build against it at each size
and whether their final states agree bit for bit.

    python benchmarks/bench_scaling_3d.py [--sizes 1000 10000 100000 1000000] [--steps 20]
        [--repeat 3] [--integrators rk4 verlet] [--against BUILD]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from extension import LOAD_BUILD  # (benchmarks/extension.py)

TARGET = 1.3
BASELINE = 1000

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from beds import sphere_box  # noqa: E402  (the beds, shared with the tests)

RUN = LOAD_BUILD + r'''
import hashlib, json, resource
import numpy as np
from granudamp import kernel

def resident(field):
    """The process's resident memory [B]: VmRSS now or VmHWM (its peak)."""
    for line in open("/proc/self/status"):
        if line.startswith(field + ":"):
            return int(line.split()[1]) * 1024

text = open(sys.argv[2]).read()
steps = int(sys.argv[3])
before = resident("VmRSS")
info = kernel.prepare(text)
n = int(info["number"])
y, pairs, npairs = kernel.initial_state(text, info)
columns = len(kernel.names("granules_3d"))
listed = int(npairs)
usage = lambda: resource.getrusage(resource.RUSAGE_SELF)   # (times to the microsecond)

def run(steps):
    """CPU times [s] (user, system) of `steps` steps from the bed as made; the state."""
    state, p, k = y.copy(), pairs.copy(order="F"), npairs.copy()
    out = (np.zeros((1, len(kernel.SERIES)), order="F"),
           np.zeros((1, len(kernel.ENERGY)), order="F"),
           np.zeros((1, n, columns), order="F"))
    c0 = usage()
    _, ierr, msg = kernel.advance(text, state, p, k, np.array(0, dtype=np.int64), 1, steps,
                                  0, *out, np.array(0, dtype=np.int32))
    c1 = usage()
    assert ierr == 0, msg
    return c1.ru_utime - c0.ru_utime, c1.ru_stime - c0.ru_stime, state

run(1)                         # (the first call makes the model the others reuse)
short, long = run(steps), run(2 * steps)
print(json.dumps(dict(n=n, steps=steps, pairs=listed, user=long[0] - short[0],
                      system=long[1] - short[1], share=long[1] / (long[0] + long[1]),
                      memory=resident("VmHWM") - before,
                      digest=hashlib.sha256(long[2].tobytes()).hexdigest())))
'''


def in_child(build: str, namelist: Path, steps: int) -> dict:
    """One timing of `steps` steps of the bed in `namelist` through the kernel of `build`
    ('': the installed one) in a fresh process: its JSON record (times [s], memory [B])."""
    proc = subprocess.run([sys.executable, "-c", RUN, build, str(namelist), str(steps)],
                          capture_output=True, text=True, check=True,
                          cwd=Path(__file__).resolve().parent)
    return json.loads(proc.stdout.splitlines()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000, 1000000])
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--integrators", nargs="+", choices=["rk4", "verlet"],
                   default=["rk4", "verlet"])
    p.add_argument("--against", metavar="BUILD", default="",
                   help="another build's kernel (a folder holding _kernel.*.so) to alternate with")
    args = p.parse_args()
    if args.against and not list(Path(args.against).glob("_kernel.cpython-*.so")):
        p.error(f"--against {args.against}: no _kernel.cpython-*.so in that folder")
    builds = {"this": ""} | ({"other": args.against} if args.against else {})
    print(f"bench_scaling_3d: load average {' '.join(f'{v:.2f}' for v in os.getloadavg())} "
          f"at the start; the cost of steps {args.steps + 1}-{2 * args.steps} from each bed, {args.repeat} rounds, each timing in a "
          f"fresh process" + (f", alternated with {args.against}" if args.against else ""))
    folder = Path(tempfile.mkdtemp(prefix="bench_scaling_3d_"))
    worst = {}
    for integrator in args.integrators:
        beds = {}
        for n in args.sizes:
            cfg = sphere_box(n)
            cfg.run.integrator = integrator
            beds[n] = folder / f"{integrator}{n}.nml"
            beds[n].write_text(cfg.to_namelist_text())
        runs = {(b, n): [] for b in builds for n in args.sizes}
        for _ in range(args.repeat):
            for n in args.sizes:
                for b, build in builds.items():
                    runs[b, n].append(in_child(build, beds[n], args.steps))
        cpu = {k: statistics.median((r["user"] + r["system"]) / (r["steps"] * r["n"]) * 1e9
                                    for r in v) for k, v in runs.items()}
        print(f"\n{integrator}: CPU ns per sphere-step (median), its ratio to the "
              f"{BASELINE:,}-sphere bed, the system's share, ns per listed pair, peak memory "
              f"per sphere")
        print(f"{'spheres':>9s} {'pairs':>9s} {'ns':>8s} {'ratio':>6s} {'system':>7s} "
              f"{'ns/pair':>8s} {'B/sphere':>9s}"
              + (f" {'other ns':>9s} {'ratio':>6s} {'this/other':>11s} {'same':>5s}"
                 if args.against else ""))
        worst[integrator] = 1.0
        for n in args.sizes:
            rec = runs["this", n]
            ratio = cpu["this", n] / cpu["this", BASELINE] if BASELINE in args.sizes \
                else float("nan")
            if n >= BASELINE and BASELINE in args.sizes:
                worst[integrator] = max(worst[integrator], ratio)
            system = statistics.median(r["share"] for r in rec)
            memory = statistics.median(r["memory"] for r in rec) / n
            line = (f"{n:9d} {rec[0]['pairs']:9d} {cpu['this', n]:8.1f} {ratio:6.2f} "
                    f"{system:7.1%} {cpu['this', n] * n / rec[0]['pairs']:8.1f} {memory:9.0f}")
            if args.against:
                other = runs["other", n]
                o_ratio = cpu["other", n] / cpu["other", BASELINE] if BASELINE in args.sizes \
                    else float("nan")
                same = "yes" if rec[0]["digest"] == other[0]["digest"] else "NO"
                line += (f" {cpu['other', n]:9.1f} {o_ratio:6.2f} "
                         f"{cpu['this', n] / cpu['other', n]:11.2f} {same:>5s}")
            print(line, flush=True)
    print(f"\nload average at the end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if BASELINE in args.sizes:
        for integrator, w in worst.items():
            print(f"{integrator}: largest ratio to the {BASELINE:,}-sphere bed {w:.2f} "
                  f"(target {TARGET}: {'met' if w <= TARGET else 'not met'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
