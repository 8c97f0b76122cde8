"""Cost of recording a finished case in the sweep file, from the first case to the 1000th.

One tiny real case (a single granule, 2 cycles) is simulated and analysed once; its
record is then stored under `--cases` different names, as a sweep of that many
tiny cases would store them, and the wall time of each store call is measured.

Two stores in one run:
  * granudamp's: one file per case, the index rebuilt when the cases it lacks
    outnumber those it lists (granudamp.sweepfile.CaseStore);
  * the named baseline "copy-and-rename": the store before it, which copied the
    whole sweep file, added the case and its summary, and renamed the copy over
    the original for every case (its cost grows with the cases already stored,
    so it is run for `--baseline-cases` only).

Prints, per window of cases, the median time per recorded case and the amortised
cost (all time spent so far, index rebuilds included, over the cases so far), and
the ratios of the last window to the first.  Target for granudamp's store: both
ratios at most 1.5.

    python benchmarks/bench_sweep_store.py [--cases 1000] [--baseline-cases 200] [--keep DIR]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from granudamp.config import Config
from granudamp.sweep import case_grid, run_case
from granudamp.sweepfile import (CaseStore, _drive, _summary_row, _write_case, atomic_update,
                                 init_file, load_sweep, summary_columns)

TARGET = 1.5


def tiny_record() -> dict:
    base = Config()
    base.set("run.cycles", 2)
    base.set("run.settle_time", 0.02)
    (name, cfg), = case_grid(base, [0.031], [1.0], [0.0])
    return run_case(name, cfg.to_namelist_text(), 1, None, None)


def copy_and_rename(path: Path, rec: dict, order: list) -> None:
    """The baseline: the whole file copied, the case added, the summary rewritten from
    every case in it, the copy renamed over the original."""
    def write(f):
        _write_case(f["cases"].create_group(rec["name"]), rec)
        drive = _drive(f)
        rows = [_summary_row(f["cases"][n], drive) for n in order if n in f["cases"]]
        if "summary" in f:
            del f["summary"]
        s = f.create_group("summary")
        s["name"] = np.array([n for n in order if n in f["cases"]], dtype=h5py.string_dtype())
        for k in summary_columns(drive):
            s[k] = np.array([r[k] for r in rows], dtype=float)
    atomic_update(path, write)


def measure(path: Path, record: dict, n: int, store: str) -> list[float]:
    names = [f"case{k:05d}" for k in range(n)]
    init_file(path, Config(), {"analysis_cycles": 1, "precision": float("nan"),
                               "max_cycles": 0}, names)
    keeper = CaseStore(path, names)
    times = []
    for name in names:
        rec = dict(record, name=name)
        t0 = time.perf_counter()
        if store == "granudamp":
            keeper.record(rec)
        else:
            copy_and_rename(path, rec, names)
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    if store == "granudamp":
        keeper.close()
    times[-1] += time.perf_counter() - t0
    found = load_sweep(path).names
    assert found == names, f"{store}: {len(found)} cases in the file, expected {n}"
    return times


def windows(times: list[float], width: int) -> list[tuple[int, float, float]]:
    """(cases so far, median of the window, amortised cost so far) per window [s]."""
    out = []
    for a in range(0, len(times), width):
        w = times[a:a + width]
        upto = a + len(w)
        out.append((upto, statistics.median(w), sum(times[:upto]) / upto))
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=1000)
    p.add_argument("--baseline-cases", type=int, default=200)
    p.add_argument("--keep", default=None, help="folder to keep the two sweep files in")
    args = p.parse_args()
    t0 = time.perf_counter()
    record = tiny_record()
    print(f"one tiny case simulated and analysed in {time.perf_counter() - t0:.2f} s "
          f"({record['series']['t'].size} samples kept)")
    folder = Path(args.keep or tempfile.mkdtemp(prefix="bench_store_"))
    folder.mkdir(parents=True, exist_ok=True)
    ratios = {}
    for store, n in (("granudamp", args.cases), ("copy-and-rename", args.baseline_cases)):
        path = folder / f"{store}.h5"
        times = measure(path, record, n, store)
        width = max(1, n // 10)
        rows = windows(times, width)
        print(f"\n{store} store, {n} cases (ms per recorded case, windows of {width}):")
        print(f"  {'cases':>7} {'median':>9} {'amortised':>10}")
        for upto, med, mean in rows:
            print(f"  {upto:>7} {1e3 * med:>9.2f} {1e3 * mean:>10.2f}")
        size = path.stat().st_size + sum(f.stat().st_size for f in
                                         path.with_name(path.stem + ".cases").glob("*.h5"))
        ratios[store] = (rows[-1][1] / rows[0][1], rows[-1][2] / rows[0][2])
        print(f"  last/first window: median {ratios[store][0]:.2f}x, amortised "
              f"{ratios[store][1]:.2f}x; {size / 1e6:.1f} MB on disk; total "
              f"{sum(times):.1f} s")
        with h5py.File(path) as f:
            assert len(f["summary/name"]) == n
    med, mean = ratios["granudamp"]
    ok = med <= TARGET and mean <= TARGET
    print(f"\ngranudamp store, case {args.cases} against case {args.cases // 10}: median "
          f"{med:.2f}x, amortised {mean:.2f}x (target <= {TARGET}): "
          f"{'met' if ok else 'NOT met'}")
    print(f"baseline copy-and-rename grew {ratios['copy-and-rename'][1]:.1f}x (amortised) over "
          f"its {args.baseline_cases} cases")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
