"""Long fuzz run: mutated namelists through granudamp-solve, `granudamp run` and the Python API.

Every input must end as a result, a failed run with a message, or bad input in
one line with exit 2; never a signal, a traceback or silence (tests/fuzzing.py
says exactly what is checked).  Prints how many inputs were tried and how each
front door answered, and stops at the first failure with the input that caused it.

    python benchmarks/fuzz_inputs.py [--count 2000] [--seed 1]
"""

from __future__ import annotations

import argparse
import random
import shutil
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from fuzzing import check_api, check_cli, check_solver, mutate  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--count", type=int, default=2000)
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()
    solver = shutil.which("granudamp-solve") or str(Path(sys.executable).parent / "granudamp-solve")
    rng = random.Random(args.seed)
    seen = {"api": Counter(), "solver": Counter(), "cli": Counter()}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        for i in range(args.count):
            data = mutate(rng)
            try:
                seen["api"][check_api(data)] += 1
                seen["solver"][check_solver(solver, data, folder)] += 1
                seen["cli"][check_cli(data, folder)] += 1
            except BaseException as exc:
                print(f"FAILED on input {i} (seed {args.seed}): {type(exc).__name__}: {exc}")
                print(repr(data))
                raise SystemExit(1) from None
            if (i + 1) % 200 == 0:
                print(f"  {i + 1} inputs, {time.perf_counter() - t0:.0f} s", flush=True)
    print(f"{args.count} mutated inputs (seed {args.seed}), {time.perf_counter() - t0:.0f} s: "
          "no signal, no traceback, no silence")
    for door, c in seen.items():
        print(f"  {door:6s}: " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))


if __name__ == "__main__":
    main()
