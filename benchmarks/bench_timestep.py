"""How coarse may the time step be?  xi, m_eq and the energy closure against dt.

The 2, 4 and 6 kg default cases at dt = t_c/N (t_c the Hertz contact time at the
case's impact speed) for N in 10, 15, 20, 30, 50, 100, each run to a precision
(xi_error / xi, default 3 %, at most --max-cycles cycles).  The baseline is the
finest step, N = 100.  The rule for the default step: the coarsest N whose xi
and m_eq agree with the finest within two combined standard errors at all three
masses, and whose energy closure (largest |E - E0 - (W_in - D)| over W_in) stays
at or below 1e-4.  Writes docs/figures/timestep.png (or --figure) and a JSON of
the numbers; prints the table and the verdict.

A chaotic bed can stay in one arrangement for longer than a run, so two runs can
differ by more than the errors estimated within each (measured: the 6 kg case
scatters three times its error from one step to the next, with no order in the
step).  So the benchmark also tests for what a step error would look like, a
trend: for each mass and quantity, a straight line in 1/N through all N, its
slope's error from the larger of the scatter about the line and the runs' own
errors.  The default step it proposes is the coarsest N whose energy closure is
at or below 1e-4 at every mass, once no slope is significant (|z| <= 2); the
issue's rule (every N against the finest within two combined errors) is
printed beside it.  --replicas R runs each
point R times from starts that differ by a thousandth of a ramp cycle; the
point's value is then the mean of its replicas and its error their standard
error of the mean, which covers that run-to-run spread.

    python benchmarks/bench_timestep.py [--masses 2 4 6] [--divisors 10 15 20 30 50 100]
        [--precision 0.03] [--max-cycles 400] [--replicas 1] [--workers 2] [--json timestep.json]
        [--previous earlier.json]

--previous adds the runs of an earlier JSON (same masses and settings) instead of
running them again, e.g. to try one more divisor against the same baseline.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

import granudamp as gd
from granudamp.sweep import default_case_path

CLOSURE_LIMIT = 1e-4


def run_one(mass: float, divisor: float, precision: float, max_cycles: int,
            replica: int = 0) -> dict:
    cfg = gd.Config.from_namelist(default_case_path())
    cfg.granules.total_mass = mass
    cfg.output.granule_every = 0
    cfg.excitation.ramp_cycles += 1e-3 * replica     # another realization of the same case
    info = cfg.validate()
    cfg.run.dt = info["contact_time"] / divisor
    row = {"mass": mass, "divisor": divisor, "dt": cfg.run.dt, "replica": replica}
    try:
        cfg.validate()
    except gd.ConfigError as exc:
        return row | {"refused": str(exc)}
    t0 = time.perf_counter()
    res = gd.simulate(cfg, progress=False, precision=precision, max_cycles=max_cycles)
    wall = time.perf_counter() - t0
    a = gd.analyze(res)
    closure = float(np.abs(res.energy_residual()).max() / res.energy["input"][-1])
    return row | {"xi": a.xi, "xi_error": a.xi_error, "m_eq": a.m_eq, "m_eq_error": a.m_eq_error,
                  "closure": closure, "cycles": a.cycles_used, "steady": bool(a.steady),
                  "precision_reached": bool(res.precision_reached), "wall_time": wall,
                  "wall_per_cycle": wall / (res.t[-1] * res.info["frequency"])}


def combine(rows):
    """One row per (mass, divisor): the mean over replicas, with the replicas' standard
    error of the mean (a single run keeps its own errors)."""
    out = []
    keys = sorted({(r["mass"], r["divisor"]) for r in rows})
    for key in keys:
        rs = [r for r in rows if (r["mass"], r["divisor"]) == key]
        ok = [r for r in rs if "refused" not in r]
        if not ok:
            out.append(rs[0])
            continue
        row = dict(ok[0])
        row["replicas"] = len(ok)
        for k in ("xi", "m_eq"):
            v = np.array([r[k] for r in ok])
            row[k] = float(v.mean())
            if len(ok) > 1:
                row[f"{k}_error"] = float(v.std(ddof=1) / np.sqrt(len(ok)))
                row[f"{k}_within"] = float(np.sqrt(np.mean([r[f"{k}_error"] ** 2 for r in ok])
                                                   / len(ok)))
        for k in ("closure", "wall_per_cycle"):
            row[k] = float(np.max([r[k] for r in ok]) if k == "closure"
                           else np.median([r[k] for r in ok]))
        row["cycles"] = int(np.sum([r["cycles"] for r in ok]))
        out.append(row)
    return out


def verdict(rows, masses, divisors):
    """The coarsest divisor that passes the rule against the finest, and why each fails."""
    finest = max(divisors)
    by = {(r["mass"], r["divisor"]): r for r in rows}
    reasons = {}
    for N in sorted(divisors):
        why = []
        for m in masses:
            r, ref = by[(m, N)], by[(m, finest)]
            if "refused" in r:
                why.append(f"{m:g} kg: refused (above the stable step)")
                continue
            for k in ("xi", "m_eq"):
                z = abs(r[k] - ref[k]) / np.hypot(r[f"{k}_error"], ref[f"{k}_error"])
                if not z <= 2:
                    why.append(f"{m:g} kg: {k} differs by {z:.1f} combined errors")
            if not r["closure"] <= CLOSURE_LIMIT:
                why.append(f"{m:g} kg: energy closure {r['closure']:.1e} > {CLOSURE_LIMIT:.0e}")
        reasons[N] = why
    passing = [N for N in sorted(divisors) if not reasons[N]]
    return (passing[0] if passing else finest), reasons


def trends(rows, masses):
    """(mass, quantity) -> z of the slope of quantity against 1/N (no trend: |z| small)."""
    out = {}
    for m in masses:
        rs = [r for r in rows if r["mass"] == m and "refused" not in r]
        if len(rs) < 3:
            continue
        h = np.array([1.0 / r["divisor"] for r in rs])
        A = np.column_stack([np.ones_like(h), h])
        for k in ("xi", "m_eq"):
            v = np.array([r[k] for r in rs])
            e = np.array([r[f"{k}_error"] for r in rs])
            coef, *_ = np.linalg.lstsq(A, v, rcond=None)
            resid = v - A @ coef
            s2 = max(np.sum(resid**2) / (len(v) - 2), np.mean(e**2))
            out[(m, k)] = (float(coef[1] / np.sqrt(s2 * np.linalg.inv(A.T @ A)[1, 1])),
                           float(np.sqrt(np.sum(resid**2) / (len(v) - 2) / np.mean(e**2))))
    return out


def proposal(rows, masses, divisors, slopes):
    """The coarsest N whose closure is within the limit at every mass, if no trend."""
    if any(abs(z) > 2 for z, _ in slopes.values()):
        return None
    by = {(r["mass"], r["divisor"]): r for r in rows}
    ok = [N for N in sorted(divisors)
          if all("refused" not in by[(m, N)] and by[(m, N)]["closure"] <= CLOSURE_LIMIT
                 for m in masses)]
    return ok[0] if ok else None


def figure(rows, masses, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for i, m in enumerate(masses):
        rs = sorted((r for r in rows if r["mass"] == m and "refused" not in r),
                    key=lambda r: r["divisor"])
        N = np.array([r["divisor"] for r in rs])
        for ax, k, unit in ((axes[0], "xi", "-"), (axes[1], "m_eq", "kg")):
            v = np.array([r[k] for r in rs])
            e = np.array([r[f"{k}_error"] for r in rs])
            ax.errorbar(N * (1 + 0.02 * (i - 1)), v, yerr=2 * e, fmt="o-", capsize=3,
                        color=f"C{i}", label=f"{m:g} kg")
            ax.set(xscale="log", xlabel="N = t_c / dt", ylabel=f"{k} [{unit}]")
        axes[2].plot(N, [r["closure"] for r in rs], "o-", color=f"C{i}", label=f"{m:g} kg")
    axes[2].axhline(CLOSURE_LIMIT, color="k", ls=":", label="limit 1e-4")
    axes[2].set(xscale="log", yscale="log", xlabel="N = t_c / dt",
                ylabel="energy closure |E - E0 - (W_in - D)| / W_in")
    axes[0].set_title("damping ratio (error bars: 2 standard errors)")
    axes[1].set_title("equivalent added mass")
    axes[2].set_title("energy ledger closure")
    for ax in axes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--masses", type=float, nargs="+", default=[2.0, 4.0, 6.0])
    p.add_argument("--divisors", type=float, nargs="+", default=[10, 15, 20, 30, 50, 100])
    p.add_argument("--precision", type=float, default=0.03)
    p.add_argument("--max-cycles", type=int, default=400)
    p.add_argument("--replicas", type=int, default=1)
    p.add_argument("--previous", default=None, help="JSON of earlier runs to include")
    p.add_argument("--workers", type=int, default=os.cpu_count())
    p.add_argument("--json", default="timestep.json")
    p.add_argument("--figure", default=str(Path(__file__).parent.parent / "docs/figures/timestep.png"))
    args = p.parse_args()
    rows = json.loads(Path(args.previous).read_text()) if args.previous else []
    for r in rows:
        r.setdefault("replica", 0)
    have = {(r["mass"], r["divisor"], r["replica"]) for r in rows}
    jobs = [(m, N, k) for N in args.divisors for m in args.masses for k in range(args.replicas)
            if (m, N, k) not in have]
    jobs.sort(key=lambda j: -j[0] * j[1])          # most expensive first
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futs = [pool.submit(run_one, m, N, args.precision, args.max_cycles, k) for m, N, k in jobs]
        for f in as_completed(futs):
            r = f.result()
            rows.append(r)
            tag = r.get("refused", "")[:60] or (
                f"xi {r['xi']:.4f} +- {r['xi_error']:.4f}  m_eq {r['m_eq']:.3f} +- "
                f"{r['m_eq_error']:.3f}  closure {r['closure']:.1e}  {r['cycles']} cycles  "
                f"{r['wall_per_cycle']:.2f} s/cycle")
            print(f"  {r['mass']:g} kg  N = {r['divisor']:g} (replica {r['replica']}): {tag}",
                  flush=True)
    Path(args.json).write_text(json.dumps(rows, indent=1))
    if args.replicas > 1:
        for r in combine(rows):
            if "refused" not in r:
                print(f"  {r['mass']:g} kg  N = {r['divisor']:g}: {r['replicas']} replicas, "
                      f"xi {r['xi']:.4f} +- {r['xi_error']:.4f} (within runs "
                      f"{r['xi_within']:.4f}), m_eq {r['m_eq']:.3f} +- {r['m_eq_error']:.3f} "
                      f"(within runs {r['m_eq_within']:.3f})")
    rows = combine(rows)
    args.divisors = sorted({r["divisor"] for r in rows if r["mass"] in args.masses})
    best, reasons = verdict(rows, args.masses, args.divisors)
    print(f"\nall runs: {time.perf_counter() - t0:.0f} s wall on {args.workers} workers")
    print("N = t_c/dt | " + " | ".join(f"{m:g} kg: xi, m_eq, closure" for m in args.masses))
    by = {(r["mass"], r["divisor"]): r for r in rows}
    for N in sorted(args.divisors):
        cells = []
        for m in args.masses:
            r = by[(m, N)]
            cells.append("refused" if "refused" in r else
                         f"{r['xi']:.4f}+-{r['xi_error']:.4f}, {r['m_eq']:.2f}+-{r['m_eq_error']:.2f}, "
                         f"{r['closure']:.0e}")
        print(f"{N:10g} | " + " | ".join(cells) + ("   <- passes" if not reasons[N] else
                                                    "   fails: " + "; ".join(reasons[N])))
    ref = by[(args.masses[-1], max(args.divisors))]
    print(f"\nbaseline: N = {max(args.divisors):g} (the finest step)")
    print(f"the issue's rule (each N against the finest within 2 combined errors, closure "
          f"<= {CLOSURE_LIMIT:.0e}): dt = t_c/{best:g}")
    slopes = trends(rows, args.masses)
    for (m, k), (z, ratio) in slopes.items():
        print(f"  trend of {k:4s} at {m:g} kg against 1/N: slope z = {z:+.2f}; scatter about "
              f"the line / the runs' errors = {ratio:.2f}")
    best2 = proposal(rows, args.masses, args.divisors, slopes)
    if best2 is None:
        print("a trend with the step is significant, or no N meets the closure: keep the finest")
    else:
        chosen = by[(args.masses[-1], best2)]
        print(f"no trend with the step; coarsest N with closure <= {CLOSURE_LIMIT:.0e} at every "
              f"mass: dt = t_c/{best2:g}; {args.masses[-1]:g} kg case "
              f"{chosen['wall_per_cycle']:.2f} s/cycle against {ref['wall_per_cycle']:.2f} "
              f"s/cycle at the baseline ({ref['wall_per_cycle'] / chosen['wall_per_cycle']:.1f}x)")
    figure(rows, args.masses, Path(args.figure))
    print(f"figure: {args.figure}")


if __name__ == "__main__":
    main()
