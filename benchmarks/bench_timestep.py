"""How coarse may the time step be?  The stability limit, and xi, m_eq, E_d and the
energy closure against dt: the accuracy limit.  For each integrator of INTEGRATORS.

The stability limit: the 2, 4 and 6 kg default cases at dt = t_c/N for N in
--stability-divisors (t_c the Hertz contact time at the case's impact speed),
--stability-cycles cycles each from the settled bed (the kernel's own refusal
lifted: run.allow_unstable_dt); a step is unstable where a bed blows up (the
kernel stops it) or its ledger diverges (closure above DIVERGED).  The stability
limit is the coarsest N at which every bed runs stable and every finer N does.

The accuracy limit: the same cases at dt = t_c/N for N in --divisors (default
10, 15, 20, 30, 50, 100), each run to a precision (xi_error / xi, default 3 %,
at most --max-cycles cycles).  The baseline is the finest step.  A step passes
when xi, m_eq and E_d (W_f, the energy the granules take per cycle) agree with
the finest within two combined standard errors at all three masses and the
energy closure (largest |E - E0 - (W_in - D)| over W_in) stays at or below
1e-3 (CLOSURE_LIMIT).  Writes docs/figures/timestep.png (or --figure) and a JSON
of the numbers; prints the tables and both limits.

A chaotic bed can stay in one arrangement for longer than a run, so two runs can
differ by more than the errors estimated within each (measured: the 6 kg case
scatters three times its error from one step to the next, with no order in the
step).  So the benchmark also tests for what a step error would look like, a
trend: for each mass and quantity, a straight line in 1/N through all N, its
slope's error from the larger of the scatter about the line and the runs' own
errors.  The default step it proposes is the coarsest N whose energy closure is
at or below CLOSURE_LIMIT at every mass, once no slope is significant (|z| <= 2); the
pairwise rule (every N against the finest within two combined errors) is
printed beside it.  --replicas R runs each
point R times from starts that differ by a thousandth of a ramp cycle; the
point's value is then the mean of its replicas and its error their standard
error of the mean, which covers that run-to-run spread.

    python benchmarks/bench_timestep.py [--masses 2 4 6] [--divisors 10 15 20 30 50 100]
        [--precision 0.03] [--max-cycles 400] [--replicas 1] [--workers 2] [--json timestep.json]
        [--previous earlier.json] [--integrators rk4]
        [--stability-divisors 1 1.25 1.5 1.75 2 3] [--stability-cycles 20]
        [--bed cylinders|sphere_box|sphere_bore] [--precision 0 --cycles 40]

--bed sphere_box and sphere_bore measure the same on the paper's case with spheres
(granules.shape = 'sphere'), in its box or in a bore of the box's width.

--divisors with no values (`--divisors`) measures the stability limit only.

--previous adds the runs of an earlier JSON (same masses and settings) instead of
running them again, e.g. to try one more divisor against the same baseline.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

import granudamp as gd
from granudamp.sweep import default_case_path

CLOSURE_LIMIT = 1e-3      # the ledger's closure at the accuracy limit [-]
DIVERGED = 0.1            # a closure above this: the ledger has diverged [-]
INTEGRATORS = ("rk4",)    # run.integrator values measured
QUANTITIES = ("xi", "m_eq", "W_f")   # compared with the finest step, within their errors
#: the beds (--bed): the paper's cylinders; its case with spheres, in its box or in a bore
#: as wide (the container's width its diameter)
BEDS = {"cylinders": {},
        "sphere_box": {"granules.shape": "sphere"},
        "sphere_bore": {"granules.shape": "sphere", "container.shape": "bore"}}


def base_case(mass: float, integrator: str, bed: str = "cylinders") -> gd.Config:
    cfg = gd.Config.from_namelist(default_case_path())
    cfg.granules.total_mass = mass
    cfg.output.granule_every = 0
    for key, value in BEDS[bed].items():
        cfg.set(key, value)
    if integrator != "rk4":
        cfg.run.integrator = integrator
    return cfg


def probe(mass: float, divisor: float, cycles: int, integrator: str = "rk4",
          bed: str = "cylinders") -> dict:
    """One stability probe: `cycles` cycles at t_c/divisor, the kernel's limit lifted."""
    cfg = base_case(mass, integrator, bed)
    cfg.run.cycles = cycles
    cfg.run.allow_unstable_dt = True
    cfg.run.dt = cfg.validate()["contact_time"] / divisor
    row = {"mass": mass, "divisor": divisor, "dt": cfg.run.dt, "integrator": integrator,
           "bed": bed}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = gd.simulate(cfg, progress=False)
    except gd.SimulationError as exc:
        return row | {"stable": False, "why": f"blew up: {str(exc)[:90]}"}
    closure = float(np.abs(res.energy_residual()).max() / res.energy["input"][-1])
    if not closure <= DIVERGED:
        return row | {"stable": False, "closure": closure,
                      "why": f"ledger diverged: closure {closure:.2g} > {DIVERGED:g}"}
    return row | {"stable": True, "closure": closure}


def stability_limit(rows, masses, divisors):
    """The coarsest divisor at which every mass runs stable, and every finer one too."""
    ok = {N: all(r["stable"] for r in rows if r["divisor"] == N and r["mass"] in masses)
          for N in divisors}
    passing = [N for N in sorted(divisors) if all(ok[M] for M in divisors if M >= N)]
    return passing[0] if passing else None


def run_one(mass: float, divisor: float, precision: float, max_cycles: int,
            replica: int = 0, integrator: str = "rk4", bed: str = "cylinders",
            cycles: int = 0) -> dict:
    """One accuracy point: the case at t_c/divisor run to `precision` in xi (at most max_cycles cycles; precision 0: `cycles`
    cycles, or the case's run.cycles if 0)."""
    cfg = base_case(mass, integrator, bed)
    if cycles:
        cfg.run.cycles = cycles
    cfg.excitation.ramp_cycles += 1e-3 * replica     # another realization of the same case
    info = cfg.validate()
    cfg.run.dt = info["contact_time"] / divisor
    row = {"mass": mass, "divisor": divisor, "dt": cfg.run.dt, "replica": replica,
           "integrator": integrator, "bed": bed}
    try:
        cfg.validate()
    except gd.ConfigError as exc:
        return row | {"refused": str(exc)}
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # the closure is read below
        res = gd.simulate(cfg, progress=False, precision=precision or None,
                          max_cycles=max_cycles if precision else None)
    wall = time.perf_counter() - t0
    a = gd.analyze(res)
    closure = float(np.abs(res.energy_residual()).max() / res.energy["input"][-1])
    return row | {"xi": a.xi, "xi_error": a.xi_error, "m_eq": a.m_eq, "m_eq_error": a.m_eq_error,
                  "W_f": a.W_f, "W_f_error": a.W_f_error,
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
        for k in QUANTITIES:
            if k not in row:          # an earlier JSON without it
                continue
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


def references(rows, masses, divisors):
    """(mass, quantity) -> the divisor of the finest run that has that quantity (an
    earlier JSON may lack one)."""
    by = {(r["mass"], r["divisor"]): r for r in rows}
    return {(m, k): max((N for N in divisors if k in by[(m, N)]), default=None)
            for m in masses for k in QUANTITIES}


def verdict(rows, masses, divisors, inflate=None):
    """The coarsest divisor that passes the rule against the finest, and why each fails.

    inflate: (mass, quantity) -> factor on every run's error (the run-to-run scatter
    the runs' own errors do not cover, measured about the trend line); None: 1."""
    finest = max(divisors)
    by = {(r["mass"], r["divisor"]): r for r in rows}
    refs = references(rows, masses, divisors)
    reasons = {}
    for N in sorted(divisors):
        why = []
        for m in masses:
            r = by[(m, N)]
            if "refused" in r:
                why.append(f"{m:g} kg: refused (above the stable step)")
                continue
            for k in QUANTITIES:
                if k not in r or refs[(m, k)] is None or refs[(m, k)] == N:
                    continue
                ref = by[(m, refs[(m, k)])]
                f = max(1.0, (inflate or {}).get((m, k), 1.0))
                z = abs(r[k] - ref[k]) / (f * np.hypot(r[f"{k}_error"], ref[f"{k}_error"]))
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
        for k in QUANTITIES:
            rs = [r for r in rows if r["mass"] == m and "refused" not in r and k in r]
            if len(rs) < 3:
                continue
            h = np.array([1.0 / r["divisor"] for r in rs])
            A = np.column_stack([np.ones_like(h), h])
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
    axes[2].axhline(CLOSURE_LIMIT, color="k", ls=":", label=f"limit {CLOSURE_LIMIT:.0e}")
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


def run_stability(args, integrator, pool):
    jobs = [(m, N) for N in args.stability_divisors for m in args.masses]
    futs = [pool.submit(probe, m, N, args.stability_cycles, integrator, args.bed)
            for m, N in jobs]
    rows = []
    for f in as_completed(futs):
        r = f.result()
        rows.append(r)
        print(f"  {integrator}: {r['mass']:g} kg  N = {r['divisor']:g}: "
              + (f"stable, closure {r['closure']:.1e}" if r["stable"] else r["why"]), flush=True)
    divisors = sorted(args.stability_divisors)
    by = {(r["mass"], r["divisor"]): r for r in rows}
    print(f"\n{integrator}: stability, {args.stability_cycles} cycles from the settled bed")
    print("N = t_c/dt | " + " | ".join(f"{m:g} kg" for m in args.masses))
    for N in divisors:
        print(f"{N:10g} | " + " | ".join(
            (f"stable, closure {by[(m, N)]['closure']:.1e}" if by[(m, N)]["stable"]
             else by[(m, N)]["why"][:60]) for m in args.masses))
    limit = stability_limit(rows, args.masses, divisors)
    if limit is None:
        print(f"{integrator}: no step tried is stable at every mass")
    else:
        coarser = [N for N in divisors if N < limit]
        print(f"{integrator}: stability limit dt = t_c/{limit:g} (every bed stable there and at "
              f"every finer step tried" + (f"; t_c/{max(coarser):g} is not)" if coarser else ")"))
    return rows, limit


def run_accuracy(args, integrator, pool, previous):
    rows = [r for r in previous if r.get("integrator", "rk4") == integrator]
    have = {(r["mass"], r["divisor"], r["replica"]) for r in rows}
    jobs = [(m, N, k) for N in args.divisors for m in args.masses for k in range(args.replicas)
            if (m, N, k) not in have]
    jobs.sort(key=lambda j: -j[0] * j[1])          # most expensive first
    futs = [pool.submit(run_one, m, N, args.precision, args.max_cycles, k, integrator, args.bed,
                        args.cycles) for m, N, k in jobs]
    for f in as_completed(futs):
        r = f.result()
        rows.append(r)
        tag = r.get("refused", "")[:60] or (
            f"xi {r['xi']:.4f} +- {r['xi_error']:.4f}  m_eq {r['m_eq']:.3f} +- "
            f"{r['m_eq_error']:.3f}  E_d {1e3 * r['W_f']:.3f} +- {1e3 * r['W_f_error']:.3f} mJ/cycle  "
            f"closure {r['closure']:.1e}  {r['cycles']} cycles  "
            f"{r['wall_per_cycle']:.2f} s/cycle")
        print(f"  {integrator}: {r['mass']:g} kg  N = {r['divisor']:g} (replica {r['replica']}): "
              f"{tag}", flush=True)
    return rows


def report_accuracy(args, integrator, rows):
    if args.replicas > 1:
        for r in combine(rows):
            if "refused" not in r:
                print(f"  {r['mass']:g} kg  N = {r['divisor']:g}: {r['replicas']} replicas, "
                      f"xi {r['xi']:.4f} +- {r['xi_error']:.4f} (within runs "
                      f"{r['xi_within']:.4f}), m_eq {r['m_eq']:.3f} +- {r['m_eq_error']:.3f} "
                      f"(within runs {r['m_eq_within']:.3f})")
    rows = combine(rows)
    divisors = sorted({r["divisor"] for r in rows if r["mass"] in args.masses})
    best, reasons = verdict(rows, args.masses, divisors)
    print(f"\n{integrator}: accuracy")
    print("N = t_c/dt | " + " | ".join(f"{m:g} kg: xi, m_eq [kg], E_d [mJ/cycle], closure"
                                       for m in args.masses))
    by = {(r["mass"], r["divisor"]): r for r in rows}
    for N in divisors:
        cells = []
        for m in args.masses:
            r = by[(m, N)]
            e_d = (f"{1e3 * r['W_f']:.2f}+-{1e3 * r['W_f_error']:.2f}" if "W_f" in r else "-")
            cells.append("refused" if "refused" in r else
                         f"{r['xi']:.4f}+-{r['xi_error']:.4f}, {r['m_eq']:.2f}+-{r['m_eq_error']:.2f}, "
                         f"{e_d}, {r['closure']:.1e}")
        print(f"{N:10g} | " + " | ".join(cells) + ("   <- passes" if not reasons[N] else
                                                    "   fails: " + "; ".join(reasons[N])))
    ref = by[(args.masses[-1], max(divisors))]
    refs = references(rows, args.masses, divisors)
    print(f"\nbaseline: N = {max(divisors):g} (the finest step)" + "".join(
        f"; {k} at {m:g} kg: N = {refs[(m, k)]:g}" for m in args.masses for k in QUANTITIES
        if refs[(m, k)] is not None and refs[(m, k)] != max(divisors)))
    print(f"{integrator}: accuracy limit (each N against the finest within 2 combined errors in "
          f"{', '.join(QUANTITIES)}, closure <= {CLOSURE_LIMIT:.0e}, at every mass): "
          f"dt = t_c/{best:g}")
    slopes = trends(rows, args.masses)
    for (m, k), (z, ratio) in slopes.items():
        print(f"  trend of {k:4s} at {m:g} kg against 1/N: slope z = {z:+.2f}; scatter about "
              f"the line / the runs' errors = {ratio:.2f}")
    best_s, reasons_s = verdict(rows, args.masses, divisors,
                                {key: ratio for key, (_, ratio) in slopes.items()})
    for N in divisors:
        if reasons_s[N]:
            print(f"  N = {N:g} with the errors scaled by that scatter fails: "
                  + "; ".join(reasons_s[N]))
    print(f"{integrator}: accuracy limit with the errors scaled by the run-to-run scatter "
          f"(where it exceeds them): dt = t_c/{best_s:g}")
    best2 = proposal(rows, args.masses, divisors, slopes)
    if best2 is None:
        print("a trend with the step is significant, or no N meets the closure: keep the finest")
    else:
        chosen = by[(args.masses[-1], best2)]
        print(f"no trend with the step; coarsest N with closure <= {CLOSURE_LIMIT:.0e} at every "
              f"mass: dt = t_c/{best2:g}; {args.masses[-1]:g} kg case "
              f"{chosen['wall_per_cycle']:.2f} s/cycle against {ref['wall_per_cycle']:.2f} "
              f"s/cycle at the baseline ({ref['wall_per_cycle'] / chosen['wall_per_cycle']:.1f}x)")
    return rows, {"accuracy": best, "accuracy_scaled_errors": best_s}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--masses", type=float, nargs="+", default=[2.0, 4.0, 6.0])
    p.add_argument("--divisors", type=float, nargs="*", default=[10, 15, 20, 30, 50, 100])
    p.add_argument("--precision", type=float, default=0.03,
                   help="xi_error/xi each run reaches (0: runs of --cycles cycles)")
    p.add_argument("--cycles", type=int, default=0,
                   help="with --precision 0: cycles a run (0: the case's run.cycles)")
    p.add_argument("--max-cycles", type=int, default=400)
    p.add_argument("--replicas", type=int, default=1)
    p.add_argument("--previous", default=None, help="JSON of earlier runs to include")
    p.add_argument("--workers", type=int, default=os.cpu_count())
    p.add_argument("--json", default="timestep.json")
    p.add_argument("--integrators", nargs="+", default=list(INTEGRATORS))
    p.add_argument("--stability-divisors", type=float, nargs="*",
                   default=[1.0, 1.25, 1.5, 1.75, 2.0, 3.0])
    p.add_argument("--stability-cycles", type=int, default=20)
    p.add_argument("--bed", choices=list(BEDS), default="cylinders",
                   help="the paper's cylinders, or its case with spheres in a box or a bore")
    p.add_argument("--figure", default=str(Path(__file__).parent.parent / "docs/figures/timestep.png"))
    args = p.parse_args()
    previous = json.loads(Path(args.previous).read_text()) if args.previous else []
    if isinstance(previous, dict):
        previous = previous.get("accuracy", [])
    for r in previous:
        r.setdefault("replica", 0)
    t0 = time.perf_counter()
    out = {"stability": [], "accuracy": [], "limits": {}}
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for integrator in args.integrators:
            limits = {}
            if args.stability_divisors:
                rows, limits["stability"] = run_stability(args, integrator, pool)
                out["stability"] += rows
            if args.divisors:
                rows = run_accuracy(args, integrator, pool, previous)
                out["accuracy"] += rows
                Path(args.json).write_text(json.dumps(out, indent=1))
                rows, found = report_accuracy(args, integrator, rows)
                limits.update(found)
                if len(args.integrators) == 1:
                    figure(rows, args.masses, Path(args.figure))
                    print(f"figure: {args.figure}")
            out["limits"][integrator] = limits
    Path(args.json).write_text(json.dumps(out, indent=1))
    print(f"\nall runs: {time.perf_counter() - t0:.0f} s wall on {args.workers} workers")
    for integrator, limits in out["limits"].items():
        print(f"{integrator}: " + "; ".join(f"{k} limit t_c/{v:g}" for k, v in limits.items()
                                           if v is not None))


if __name__ == "__main__":
    main()
