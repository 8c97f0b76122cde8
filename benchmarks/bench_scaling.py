"""Cost per granule-step from 200 to 200,000 granules: does the kernel scale as O(n)?

A bed of n granules (tests/beds.py `wide_bed`: hexagonal rows in a container 2*sqrt(n)
diameters wide; for spheres see bench_scaling_3d.py), unsettled, `--steps` steps through
the kernel with one sample at the end, or more for a small bed, so that each timing covers
at least `--work` granule-steps (about a second): CPU time (of this process: the kernel
runs on one core) per granule-step, median of `--repeat`, and its ratio to the
2,500-granule bed, the named baseline of this benchmark.  Target: every bed from 2,500 granules up within 1.3x of it.
The load average before and after is printed with the table: on a shared machine the
large beds, bound by the memory's bandwidth, and the small ones, in the cache, are slowed
differently by other jobs.

--layout random starts from a random bed instead; --shuffle numbers the granules of the
bed at random first (the same bed, its pair list rebuilt: what memory order costs).

--against BUILD times another build's kernel (a directory holding its _kernel.*.so: a
meson build directory, or an installed granudamp's folder) side by side with this one:
each timing in a fresh process, the two builds alternated bed by bed, round by round, so
that the machine's drift falls on both alike; it prints both builds' ratios, the cost of
this build against the other's at each size, and whether their states agree bit for bit.

    python benchmarks/bench_scaling.py [--sizes 200 2500 20000 50000 200000] [--steps 100]
        [--work 4000000] [--repeat 3] [--layout hex|random] [--integrator rk4|verlet] [--shuffle]
        [--against BUILD]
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

import numpy as np

from extension import LOAD_BUILD  # (benchmarks/extension.py)
from granudamp import kernel

TARGET = 1.3
BASELINE = 2500

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from beds import wide_bed  # noqa: E402  (the beds, shared with the tests)


def shuffled(y: np.ndarray, info: dict, seed: int = 1) -> np.ndarray:
    """The state y with its granules numbered at random (RK4 states, before any step):
    the granule columns permuted alike, the pair list's reference positions NaN, so that
    the kernel rebuilds the list first."""
    n, dim = int(info["number"]), int(info["dimension"])
    cols = 6 if dim == 2 else 9
    perm = np.random.default_rng(seed).permutation(n)
    y = y.copy()
    g = y[2:2 + cols * n].reshape(cols, n)         # z_h .. omega, one column each
    g[:] = g[:, perm]
    y[len(y) - dim * n:] = np.nan                  # ref_h, ref_v (, ref_d): the last block
    return y


def time_bed(text: str, y0: np.ndarray, pairs0: np.ndarray, np0, steps: int
             ) -> tuple[float, np.ndarray]:
    """ns per granule-step (CPU time of this process) of `steps` kernel steps of the case
    `text` from the state (y0, pairs0, np0), one sample at the end; and the final state."""
    info = kernel.prepare(text)
    n, cols = int(info["number"]), 6 if int(info["dimension"]) == 2 else 9
    y, pairs, npairs = y0.copy(), pairs0.copy(order="F"), np.copy(np0)
    out = (np.zeros((1, len(kernel.SERIES)), order="F"),
           np.zeros((1, len(kernel.ENERGY)), order="F"), np.zeros((1, n, cols), order="F"))
    t0 = time.process_time()
    _, ierr, msg = kernel.advance(text, y, pairs, npairs, np.array(0, dtype=np.int64), 1, steps,
                                  0, *out, np.array(0, dtype=np.int32))
    t = time.process_time() - t0
    assert ierr == 0, msg
    return t / (steps * n) * 1e9, y


RUN = LOAD_BUILD + r'''
import hashlib
sys.path.insert(0, sys.argv[4])
from bench_scaling import kernel, time_bed      # (the kernel of the build loaded above)
text = open(sys.argv[2]).read()
y0, pairs0, np0 = kernel.initial_state(text, kernel.prepare(text))
ns, y = time_bed(text, y0, pairs0, np0, int(sys.argv[3]))
print(ns, hashlib.sha256(y.tobytes()).hexdigest())
'''


def in_child(build: str, namelist: Path, steps: int) -> tuple[float, str]:
    """ns per granule-step (CPU) of `steps` steps of the bed in `namelist` through the
    kernel of `build` ('' : the installed one), in a fresh process; and its state's hash."""
    proc = subprocess.run([sys.executable, "-c", RUN, build, str(namelist), str(steps),
                           str(Path(__file__).resolve().parent)],
                          capture_output=True, text=True, check=True)
    ns, digest = proc.stdout.split()[-2:]
    return float(ns), digest


def steps_for(n: int, args) -> int:
    """Steps of a bed of n granules: --steps, or enough for --work granule-steps."""
    return max(args.steps, -(-args.work // n))


def side_by_side(args) -> int:
    """--against: this build and another, alternated, each timing in its own process."""
    folder = Path(tempfile.mkdtemp(prefix="bench_scaling_"))
    builds = {"this": "", "other": args.against}
    times = {(b, n): [] for b in builds for n in args.sizes}
    digests = {}
    beds = {}
    for n in args.sizes:
        cfg = wide_bed(n)
        cfg.granules.layout = args.layout
        cfg.run.integrator = args.integrator
        beds[n] = folder / f"bed{n}.nml"
        beds[n].write_text(cfg.to_namelist_text())
    for _ in range(args.repeat):
        for n in args.sizes:
            for b, build in builds.items():
                ns, digests[b, n] = in_child(build, beds[n], steps_for(n, args))
                times[b, n].append(ns)
    print(f"load average after:  {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"this build and {args.against}, alternated {args.repeat} times (CPU-time medians; "
          f"ratio: to the same build's {BASELINE:,}-granule bed):")
    print(f"{'granules':>9s} {'this: ns':>9s} {'ratio':>6s} {'other: ns':>10s} {'ratio':>6s} "
          f"{'this/other':>11s} {'same state':>11s}")
    for n in args.sizes:
        r = [med[b, n] / med[b, BASELINE] if BASELINE in args.sizes else float("nan")
             for b in builds]
        same = "yes" if digests["this", n] == digests["other", n] else "NO"
        print(f"{n:9d} {med['this', n]:9.1f} {r[0]:6.2f} {med['other', n]:10.1f} {r[1]:6.2f} "
              f"{med['this', n] / med['other', n]:11.2f} {same:>11s}")
    return 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[200, 2500, 20000, 50000, 200000])
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--work", type=int, default=4_000_000,
                   help="granule-steps a timing covers at least (small beds take more steps)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--layout", choices=["hex", "random"], default="hex")
    p.add_argument("--integrator", choices=["rk4", "verlet"], default="rk4")
    p.add_argument("--shuffle", action="store_true")
    p.add_argument("--against", metavar="BUILD", default="",
                   help="another build's kernel (a folder holding _kernel.*.so) to alternate with")
    args = p.parse_args()
    if args.against and args.shuffle:
        p.error("--against times the beds as built: leave out --shuffle")
    if args.against and not list(Path(args.against).glob("_kernel.cpython-*.so")):
        p.error(f"--against {args.against}: no _kernel.cpython-*.so in that folder")
    if args.shuffle and args.integrator != "rk4":
        p.error("--shuffle needs --integrator rk4 (a Verlet state ends with its kick block)")
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if args.against:
        return side_by_side(args)
    print(f"{'granules':>9s} {'pairs':>9s} {'ns per granule-step':>20s} "
          f"{'spread':>15s}")
    rows = []
    for n in args.sizes:
        cfg = wide_bed(n)
        cfg.granules.layout = args.layout
        cfg.run.integrator = args.integrator
        text = cfg.to_namelist_text()
        info = kernel.prepare(text)
        y0, pairs0, np0 = kernel.initial_state(text, info)
        if args.shuffle:
            y0 = shuffled(y0, info)
        steps = steps_for(n, args)
        ns = [time_bed(text, y0, pairs0, np0, steps)[0] for _ in range(args.repeat)]
        rows.append((n, int(np0), statistics.median(ns), min(ns), max(ns)))
        print(f"{n:9d} {rows[-1][1]:9d} {rows[-1][2]:20.1f} {f'{min(ns):.0f}-{max(ns):.0f}':>15s}",
              flush=True)
    print(f"load average after:  {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    base = next((r[2] for r in rows if r[0] == BASELINE), None)
    if base is None:
        print(f"(no {BASELINE:,}-granule bed among --sizes: no ratios)")
        return 0
    print(f"ratios to the {BASELINE:,}-granule bed (median {base:.1f} ns), "
          f"target within {TARGET}x from {BASELINE:,} granules up:")
    worst = 1.0
    for n, _, ns, _, _ in rows:
        mark = ""
        if n >= BASELINE:
            worst = max(worst, ns / base)
            mark = "" if ns / base <= TARGET else "  above the target"
        print(f"{n:9d} {ns / base:8.2f}{mark}")
    print(f"largest ratio from {BASELINE:,} up: {worst:.2f} "
          f"(target {TARGET}: {'met' if worst <= TARGET else 'not met'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
