"""Where does the energy closure error come from?  The ledger's closure against dt, by contact law.

The rule of bench_timestep.py takes the coarsest step whose energy closure,
the largest |E(t) - E(0) - (W_in - D)| over the run divided by W_in, stays at
or below 1e-4.  This benchmark takes the default case (--mass, 4 kg) for
--cycles cycles at dt = t_c/N, N in --divisors, with the contact variants below,
and prints each one's closure, the sign of its residual at the end (a steady
drift has the sign of the closure; a random walk would not), the order p of
closure ~ dt^p fitted over N, and its ratio to the named baseline, the default
variant, at each N.

    default            friction_law = 'history', mu = 0.3 at walls and between granules
    wall friction      mu_granule = 0
    wall, k_t/k_n ...  the same with the slip spring's stiffness ratio 0.1 or 1 (default 2/7)
    granule friction   mu_wall = 0
    frictionless       mu_wall = mu_granule = 0
    Tsuji damping      damping_law = 'hertz' (no jump of the dashpot at first touch)

    python benchmarks/bench_closure.py [--mass 4] [--cycles 20] [--divisors 10 20 32] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import granudamp as gd
from granudamp.sweep import default_case_path

VARIANTS = {
    "default": {},
    "wall friction": {"contact.mu_granule": 0.0},
    "wall, k_t/k_n 0.1": {"contact.mu_granule": 0.0, "contact.tangential_stiffness_ratio": 0.1},
    "wall, k_t/k_n 1": {"contact.mu_granule": 0.0, "contact.tangential_stiffness_ratio": 1.0},
    "granule friction": {"contact.mu_wall": 0.0},
    "frictionless": {"contact.mu_wall": 0.0, "contact.mu_granule": 0.0},
    "Tsuji damping": {"contact.damping_law": "hertz"},
}


def run_one(variant: str, mass: float, cycles: int, divisor: float) -> dict:
    cfg = gd.Config.from_namelist(default_case_path())
    cfg.granules.total_mass = mass
    cfg.output.granule_every = 0
    cfg.run.cycles = cycles
    for key, value in VARIANTS[variant].items():
        group, name = key.split(".")
        setattr(getattr(cfg, group), name, value)
    cfg.run.dt = cfg.validate()["contact_time"] / divisor
    t0 = time.perf_counter()
    res = gd.simulate(cfg, progress=False)
    residual = res.energy_residual() / res.energy["input"][-1]
    return {"variant": variant, "divisor": divisor, "closure": float(np.abs(residual).max()),
            "final": float(residual[-1]), "wall": time.perf_counter() - t0}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mass", type=float, default=4.0, help="granular mass [kg]")
    p.add_argument("--cycles", type=int, default=20)
    p.add_argument("--divisors", type=float, nargs="+", default=[10, 20, 32])
    p.add_argument("--workers", type=int, default=os.cpu_count())
    args = p.parse_args()
    jobs = [(v, args.mass, args.cycles, n) for v in VARIANTS for n in args.divisors]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(run_one, *zip(*jobs)))
    by = {(r["variant"], r["divisor"]): r for r in rows}
    print(f"energy closure |E - E0 - (W_in - D)|max / W_in, {args.mass:g} kg default case, "
          f"{args.cycles} cycles, dt = t_c/N")
    head = " | ".join(f"{'N = ' + format(n, 'g'):>8s}" for n in args.divisors)
    print(f"{'variant':18s} | {head} | p, closure ~ dt^p | sign at the end | "
          f"vs default at N = {args.divisors[0]:g}")
    for v in VARIANTS:
        c = np.array([by[(v, n)]["closure"] for n in args.divisors])
        p_fit = -np.polyfit(np.log(args.divisors), np.log(c), 1)[0] if np.all(c > 0) else np.nan
        signs = "".join("+" if by[(v, n)]["final"] > 0 else "-" for n in args.divisors)
        ratio = c[0] / by[("default", args.divisors[0])]["closure"]
        cells = " | ".join(f"{x:8.1e}" for x in c)
        print(f"{v:18s} | {cells} | {p_fit:17.1f} | {signs:>15s} | {ratio:8.2g}x")
    wall = {n: np.median([by[(v, n)]["wall"] for v in VARIANTS]) for n in args.divisors}
    print("median wall time per run: " + ", ".join(f"N = {n:g}: {w:.1f} s" for n, w in wall.items()))


if __name__ == "__main__":
    main()
