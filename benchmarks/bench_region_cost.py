"""Threads in one case: what a parallel region costs against the pass it shares.

The kernel shares a pass entry by entry (y = y + a x and its kin, gd_blocks) between
threads once it has ENTRIES_SHARED entries (32,768, chosen from this measurement).
Each such pass is a parallel region, and a region wakes the team's other thread: with
waiting threads sleeping (OMP_WAIT_POLICY=PASSIVE) that is a system call and, on a
virtual machine, the other core brought back from its halt.  This script compiles a small
OpenMP program with the kernel's compiler (gfortran -O3 -fopenmp) and times, for
passes of n = 8,192 ... 1,048,576 entries, y = y + a x on one thread (the named
baseline) and shared by two threads whose waiting sleeps at once, spins 1,000 turns
first (the package's default: OMP_WAIT_POLICY=PASSIVE GOMP_SPINCOUNT=1000) and spins
(OMP_WAIT_POLICY=ACTIVE GOMP_SPINCOUNT=10000): microseconds a pass, medians of
`--repeat` runs of 2,000 passes each, and what a sleeping region costs beyond half of
one thread's time (sharing pays where one thread's time is more than twice it).

    python benchmarks/bench_region_cost.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import tempfile
from pathlib import Path

SIZES = (8192, 16384, 32768, 65536, 131072, 262144, 1048576)

SOURCE = """
program region_cost
  use omp_lib, only: omp_get_wtime
  implicit none
  integer, parameter :: passes = 2000
  integer :: sizes(7) = [SIZES], s, n, it, i
  real(8), allocatable :: y(:), x(:)
  real(8) :: t0, t_one, t_shared
  do s = 1, size(sizes)
    n = sizes(s)
    allocate (y(n), x(n)); y = 1; x = 2
    t0 = omp_get_wtime()
    do it = 1, passes              ! (each pass reads the last: none can be skipped)
      do i = 1, n
        y(i) = y(i) + 1d-12*x(i)
      end do
    end do
    t_one = (omp_get_wtime() - t0)/passes
    t0 = omp_get_wtime()
    do it = 1, passes
      !$omp parallel do simd schedule(static)
      do i = 1, n
        y(i) = y(i) + 1d-12*x(i)
      end do
      !$omp end parallel do simd
    end do
    t_shared = (omp_get_wtime() - t0)/passes
    print '(i8, 2f12.3, es12.3)', n, 1d6*t_one, 1d6*t_shared, y(n)
    deallocate (y, x)
  end do
end program region_cost
"""


def run(exe: Path, env: dict) -> dict[int, tuple[float, float]]:
    out = subprocess.run([str(exe)], env=env, capture_output=True, text=True, check=True)
    rows = {}
    for line in out.stdout.split("\n"):
        if line.strip():
            n, one, shared, _ = line.split()
            rows[int(n)] = (float(one), float(shared))
    return rows


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args()
    if args.repeat < 1:
        p.error(f"--repeat {args.repeat}: it must be 1 or more")
    if shutil.which("gfortran") is None:
        p.error("gfortran is not installed (./scripts/setup.sh installs it)")
    folder = Path(tempfile.mkdtemp(prefix="bench_region_"))
    src = folder / "region_cost.f90"
    src.write_text(SOURCE.replace("SIZES", ", ".join(map(str, SIZES))))
    exe = folder / "region_cost"
    subprocess.run(["gfortran", "-O3", "-fopenmp", str(src), "-o", str(exe)], check=True)
    policies = {"sleeping": {"OMP_WAIT_POLICY": "PASSIVE", "GOMP_SPINCOUNT": "0"},
                "spin 1,000": {"OMP_WAIT_POLICY": "PASSIVE", "GOMP_SPINCOUNT": "1000"},
                "spinning": {"OMP_WAIT_POLICY": "ACTIVE", "GOMP_SPINCOUNT": "10000"}}
    got = {name: [] for name in policies}
    for _ in range(args.repeat):                 # alternated, so that drift falls on both
        for name, extra in policies.items():
            got[name].append(run(exe, dict(os.environ, OMP_NUM_THREADS="2", **extra)))
    print(f"{os.cpu_count()} cores; y = y + a x, microseconds a pass, medians of "
          f"{args.repeat} runs of 2,000 passes")
    print(f"{'entries':>9s} {'1 thread':>9s} {'2 sleeping':>11s} {'2 spin 1,000':>13s} "
          f"{'2 spinning':>11s} {'sleeping - 1/2':>15s}")
    for n in SIZES:
        one = statistics.median(r[n][0] for name in got for r in got[name])
        shared = {name: statistics.median(r[n][1] for r in got[name]) for name in policies}
        print(f"{n:9d} {one:9.2f} {shared['sleeping']:11.2f} {shared['spin 1,000']:13.2f} "
              f"{shared['spinning']:11.2f} {shared['sleeping'] - one / 2:15.2f}")
    print("(sleeping - 1/2: what two sleeping threads take beyond half of one thread's "
          "time, the cost of their region; sharing pays where one thread's time is more "
          "than twice it)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
