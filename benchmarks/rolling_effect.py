"""What rolling resistance changes: the built-in sphere damper's xi and m_eq with and
without it (docs/model.md, Sect. 3, "Rolling and twisting resistance").

The built-in sphere case (``--case spheres``: the paper's primary carrying a box of
half-inch steel balls) is run at each mass with ``rolling_law = 'none'`` and with
``rolling_law = 'sds'`` at each ``mu_roll``; the rolling spring and dashpot are the
contact's tangential ones (k_roll = k_t, gamma_roll = c_t of the granule contacts, so
the rolling spring-mass has the friction spring's period and damping).  Each run is
analysed as the sweep analyses it (the paper's Sect. 4, every whole cycle after the
transient); xi and m_eq carry their standard errors.

    python benchmarks/rolling_effect.py [--masses 1 2] [--mu-roll 0.05] [--cycles 120]
        [--dt 6e-6] [--save rows.json] [--figure docs/figures/rolling_effect.png]
    python benchmarks/rolling_effect.py --plot a.json b.json --figure docs/figures/rolling_effect.png

Prints one line a run and draws xi and m_eq against the mass, one curve a mu_roll (from
the runs made, or from the rows of earlier runs saved with --save: masses run apart, in
parallel, drawn together).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import granudamp as gd


def run(mass: float, mu_roll: float | None, cycles: int, dt: float = 0.0):
    cfg = gd.builtin_case("spheres", total_mass=mass)
    cfg.run.cycles = cycles
    if dt > 0:
        cfg.run.dt = dt
    cfg.output.granule_every = 0
    if mu_roll is not None:
        info = cfg.validate()
        cfg.contact.rolling_law = "sds"
        cfg.contact.k_roll = info["kt_granule"]
        cfg.contact.gamma_roll = info["ct_granule"]
        cfg.contact.mu_roll = mu_roll
    t0 = time.process_time()
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        res = gd.simulate(cfg, progress=False)
        a = gd.analyze(res)
    notes = "; ".join(str(w.message).split(":")[0] for w in said)
    return a, res.energy_closure, time.process_time() - t0, notes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--masses", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--mu-roll", type=float, nargs="+", default=[0.05])
    ap.add_argument("--cycles", type=int, default=120)
    ap.add_argument("--dt", type=float, default=0.0, help="run.dt [s] (default: the case's)")
    ap.add_argument("--save", default="", help="write the rows to this JSON file")
    ap.add_argument("--plot", nargs="+", default=[], help="draw the rows of these JSON files")
    ap.add_argument("--figure", default="")
    args = ap.parse_args(argv)
    rows = {}
    if args.plot:
        for path in args.plot:
            for r in json.loads(open(path).read()):
                rows[r["mass"], r["mu_roll"]] = r
    else:
        print(f"{'m [kg]':>7} {'mu_roll':>8} {'xi [%]':>16} {'m_eq [kg]':>18} {'closure':>9} "
              f"{'cpu [s]':>8}  notes", flush=True)
        for mass in args.masses:
            for mu in [None, *args.mu_roll]:
                a, closure, cpu, notes = run(mass, mu, args.cycles, args.dt)
                rows[mass, mu] = {"mass": mass, "mu_roll": mu, "xi": a.xi,
                                  "xi_error": a.xi_error, "m_eq": a.m_eq,
                                  "m_eq_error": a.m_eq_error, "closure": closure, "cpu": cpu,
                                  "cycles": args.cycles, "notes": notes}
                label = "none" if mu is None else f"{mu:g}"
                print(f"{mass:7.2f} {label:>8} {100 * a.xi:8.3f} +- {100 * a.xi_error:5.3f} "
                      f"{a.m_eq:9.4f} +- {a.m_eq_error:6.4f} {closure:9.1e} {cpu:8.1f}  {notes}",
                      flush=True)
        if args.save:
            with open(args.save, "w") as f:
                json.dump(list(rows.values()), f, indent=1)
    masses = sorted({m for m, _ in rows})
    laws = sorted({mu for _, mu in rows}, key=lambda mu: -1.0 if mu is None else mu)
    if args.figure:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(8, 3.2), constrained_layout=True)
        for mu in laws:
            label = "no rolling resistance" if mu is None else f"rolling sds, mu_roll = {mu:g}"
            m = [k for k in masses if (k, mu) in rows]
            for ax, key, scale in ((ax1, "xi", 100.0), (ax2, "m_eq", 1.0)):
                y = [scale * rows[k, mu][key] for k in m]
                e = [scale * rows[k, mu][key + "_error"] for k in m]
                ax.errorbar(m, y, yerr=e, marker="o", capsize=3, label=label)
        ax1.set_xlabel("granular mass m [kg]"); ax1.set_ylabel("damping ratio xi [%]")
        ax2.set_xlabel("granular mass m [kg]"); ax2.set_ylabel("equivalent mass m_eq [kg]")
        ax2.plot(masses, masses, "k:", lw=0.8, label="m_eq = m")
        ax2.legend(fontsize=7, loc="upper left")
        fig.suptitle("The built-in sphere damper with and without rolling resistance",
                     fontsize=9)
        fig.savefig(args.figure, dpi=150)
        print(f"figure: {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
