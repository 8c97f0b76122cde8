"""Peak memory of a long, fully sampled run: does it stay flat while the file grows?

The case of issue 10: 5000 granules (a hex bed in a container 2 sqrt(n) diameters
wide, as bench_scaling.py builds it), a sample and a granule snapshot at every
RK4 step, `--steps` steps.  Each front end runs in its own process and its peak
resident memory (ru_maxrss from wait4) is measured:

  * ``granudamp-solve case.nml out.h5`` (the standalone solver),
  * ``granudamp run case.nml --out out.h5`` (the Python front end),

against two named baselines measured in the same run: the resident memory of a
Python process that only imports granudamp (what any run costs before its first
sample), and the size of the result file (what a run holding its samples in memory
would need at least).  Target: every front end under 400 MB at 3000 steps; and the
memory must not grow with the run (`--steps` 1000 against 3000 shows it).

    python benchmarks/bench_stream_memory.py [--granules 5000] [--steps 1000 3000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from beds import sampled_every_step, wide_bed  # noqa: E402  (bench_scaling.py's beds)

import granudamp as gd  # noqa: E402

TARGET_MB = 400.0


def peak_mb(cmd: list[str]) -> tuple[float, float]:
    """(peak resident memory [MB], wall time [s]) of a command run to its end."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {proc.stderr.read().decode()[-500:]}")
    return usage.ru_maxrss / 1024.0, wall


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--granules", type=int, default=5000)
    p.add_argument("--steps", type=int, nargs="+", default=[1000, 3000])
    args = p.parse_args()
    solver = Path(sys.executable).with_name("granudamp-solve")
    folder = Path(tempfile.mkdtemp(prefix="bench_stream_"))
    base, _ = peak_mb([sys.executable, "-c", "import granudamp"])
    print(f"baseline: a Python process that imports granudamp: {base:.0f} MB")
    rows, ok = [], True
    for steps in args.steps:
        cfg = sampled_every_step(wide_bed(args.granules), steps)
        nml = cfg.to_namelist(folder / f"case{steps}.nml")
        for front, cmd in (("granudamp-solve", [str(solver), str(nml), str(folder / "s.h5")]),
                           ("granudamp run", [sys.executable, "-m", "granudamp", "run",
                                              str(nml), "--out", str(folder / "p.h5")])):
            out = folder / ("s.h5" if front == "granudamp-solve" else "p.h5")
            mb, wall = peak_mb(cmd)
            res = gd.load(out)
            assert res.complete and res.z_h.shape == (steps + 1, args.granules), res.z_h.shape
            size = out.stat().st_size / 2**20
            rows.append((front, steps, mb, size, wall))
            ok &= steps < 3000 or mb <= TARGET_MB
            out.unlink()
    print(f"\n{'front end':<16} {'steps':>6} {'peak MB':>8} {'file MB':>8} "
          f"{'peak/file':>9} {'wall s':>7}")
    for front, steps, mb, size, wall in rows:
        print(f"{front:<16} {steps:>6} {mb:>8.0f} {size:>8.0f} {mb / size:>9.2f} {wall:>7.1f}")
    for front in ("granudamp-solve", "granudamp run"):
        mine = [r for r in rows if r[0] == front]
        if len(mine) >= 2:
            print(f"{front}: {mine[-1][1]} steps against {mine[0][1]}: peak memory "
                  f"{mine[-1][2] / mine[0][2]:.2f}x while the file grew "
                  f"{mine[-1][3] / mine[0][3]:.2f}x")
    print(f"target: under {TARGET_MB:.0f} MB at 3000 steps: {'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
