"""Two builds of the kernel on the same run, alternated: how much faster is one?

The machines we run on are noisy (the same binary can take 1.7x longer an hour
later), so a build is only compared with another in the same run: the default 5 kg
case for `--cycles` cycles through `gd.simulate`, each build's Python extension
loaded in a fresh process, the two alternated `--rounds` times.  Prints the median
wall time of each and their ratio, and checks that both give the same numbers
bit for bit (x_m, the dissipated energy, F_gx at every sample).

The named baseline is a build directory of the same checkout with other options,
for instance the kernel without link-time optimisation:

    meson setup /tmp/no-lto -Dbuildtype=release -Db_lto=false && ninja -C /tmp/no-lto
    python benchmarks/bench_builds.py /tmp/no-lto [--candidate BUILD_DIR] [--rounds 5]

--candidate defaults to the build granudamp imports now.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from extension import LOAD_BUILD  # (benchmarks/extension.py)

RUN = LOAD_BUILD + r'''
import time
import numpy as np
build, cycles, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
import granudamp as gd
cfg = gd.default_config(total_mass=5.0)
cfg.run.cycles = cycles
cfg.output.granule_every = 0
t0 = time.perf_counter()
r = gd.simulate(cfg, progress=False)
print(time.perf_counter() - t0)
np.save(out, np.column_stack([r.x_m, r.energy["dissipated"], r.F_gx]))
'''


def once(build: str, cycles: int, out: Path) -> float:
    proc = subprocess.run([sys.executable, "-c", RUN, build, str(cycles), str(out)],
                          capture_output=True, text=True, check=True)
    return float(proc.stdout.split()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("baseline", help="build directory of the baseline (holds _kernel.*.so)")
    p.add_argument("--candidate", default="", help="build directory (default: the installed one)")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--cycles", type=int, default=3)
    args = p.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="bench_builds_"))
    names = {"baseline": args.baseline, "candidate": args.candidate}
    times = {k: [] for k in names}
    for _ in range(args.rounds):
        for k, build in names.items():
            times[k].append(once(build, args.cycles, folder / f"{k}.npy"))
    same = np.array_equal(np.load(folder / "baseline.npy"), np.load(folder / "candidate.npy"))
    for k in names:
        print(f"{k:<9} {names[k] or '(installed)'}: median {statistics.median(times[k]):.3f} s "
              f"of {args.rounds} ({', '.join(f'{t:.2f}' for t in sorted(times[k]))})")
    ratio = statistics.median(times["baseline"]) / statistics.median(times["candidate"])
    print(f"the 5 kg default case, {args.cycles} cycles: the candidate is {ratio:.2f}x as fast "
          f"as the baseline; the numbers are {'the same bit for bit' if same else 'DIFFERENT'}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
