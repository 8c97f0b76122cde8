"""granudamp against LAMMPS with rolling resistance: the energy a bed of spheres
dissipates per cycle, with ``rolling sds`` (and ``twisting sds`` with ``--twisting``)
and without.

The bed of validation/lammps/compare_lammps_3d.py (NUMBER steel spheres, r = 5 mm, in
a closed box, driven horizontally at 27 Hz, mu = 0.3, friction 'linear_history' =
LAMMPS's law, linear damping = LAMMPS's ``damping velocity``), the same settled and
perturbed start for both codes, the same step, at one container amplitude; run once
without rolling resistance and once with ``rolling sds K_ROLL GAMMA_ROLL MU_ROLL``
(granudamp: ``contact.rolling_law = 'sds'`` with the same three numbers) at every
pair and wall contact (LAMMPS's ``pair_coeff`` and every ``fix wall/gran granular``).
Each code's work put in per cycle (in steady state the energy the bed dissipates,
E_d), after the ramp and the MSER transient, with its standard error over cycles.

    python benchmarks/rolling_vs_lammps.py [--amplitude 500] [--cycles 12] [--seed 0] [--twisting]

Skipped, with a message, where LAMMPS (`lmp`) is not installed.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation" / "lammps"))
from compare_lammps import FREQUENCY, container_frame_work, cycle_statistics  # noqa: E402
from compare_lammps_3d import NUMBER, PERTURBATION, RAMP_CYCLES, sphere_case  # noqa: E402
from lammps_bed import (SphereBed, lammps_executable, read_cycle_energy,  # noqa: E402
                        run_lammps, write_lammps_sphere_case)

import granudamp as gd  # noqa: E402

K_ROLL = 1.0e4       # [N/m]
GAMMA_ROLL = 0.0     # [N s/m]
MU_ROLL = 0.1        # [-]
#: ``--twisting``: twisting sds as well, K_TWIST [N m/rad], GAMMA_TWIST [N m s/rad] and
#: MU_TWIST [m] (LAMMPS's twisting sds caps the torque at mu_twist F_n: a length), the
#: rolling spring's numbers times r^2 and r (r = 5 mm)
K_TWIST = K_ROLL * 0.005**2
GAMMA_TWIST = 0.0
MU_TWIST = MU_ROLL * 0.005


def case(amplitude: float, cycles: int, rolling: bool, twisting: bool = False) -> gd.Config:
    cfg = sphere_case(amplitude, True, cycles)
    cfg.output.granule_every = 1
    if rolling:
        cfg.contact.rolling_law = "sds"
        cfg.contact.k_roll, cfg.contact.gamma_roll = K_ROLL, GAMMA_ROLL
        cfg.contact.mu_roll = MU_ROLL
        if twisting:
            cfg.contact.twisting_law = "sds"
            cfg.contact.k_twist, cfg.contact.gamma_twist = K_TWIST, GAMMA_TWIST
            cfg.contact.mu_twist = MU_TWIST
    return cfg


def start(cfg: gd.Config, seed: int) -> gd.State:
    """The bed settled (without rolling resistance, so both runs share it), every spring
    cleared (LAMMPS starts without history), each velocity component perturbed by
    N(0, PERTURBATION)."""
    plain = cfg.copy()
    plain.contact.rolling_law = "none"
    plain.contact.twisting_law = "none"
    st = gd.initial_state(plain, settle=True)
    rng = np.random.default_rng(seed)
    for name in ("v_h", "v_v", "v_d"):
        setattr(st, name, getattr(st, name) + rng.normal(0.0, PERTURBATION, st.n))
    st.xi_wall = np.zeros_like(st.xi_wall)
    st.xi_pair = None if st.xi_pair is None else np.zeros_like(st.xi_pair)
    st.kick = None
    return st


def granudamp_ed(cfg: gd.Config, st: gd.State) -> tuple[dict, float]:
    c0 = time.process_time()
    res = gd.simulate(cfg, st, progress=False)
    return (cycle_statistics(container_frame_work(res), int(math.ceil(RAMP_CYCLES))),
            time.process_time() - c0)


def lammps_ed(cfg: gd.Config, st: gd.State, cycles: int, rolling: bool,
              twisting: bool = False) -> tuple[dict, float]:
    info = cfg.validate()
    bed = SphereBed(x=np.column_stack([st.z_h, st.z_v, st.z_d]),
                    v=np.column_stack([st.v_h, st.v_v, st.v_d]),
                    omega=np.column_stack([st.omega_h, st.omega_v, st.omega]),
                    radius=np.full(st.n, cfg.granules.radius),
                    mass=np.full(st.n, info["particle_mass"]))
    steps = int(round(1.0 / (FREQUENCY * cfg.run.dt)))
    with tempfile.TemporaryDirectory(prefix="granudamp-rolling-") as tmp:
        script = write_lammps_sphere_case(cfg, info, bed, Path(tmp), cycles, steps, energy=True)
        if rolling:       # the same sub-model at the pairs and at every wall
            text = script.read_text()
            model = "damping velocity limit_damping"
            assert text.count(model) >= 4, "the model string of lammps_bed changed"
            twist = (f"twisting sds {K_TWIST:.17g} {GAMMA_TWIST:.17g} {MU_TWIST:.17g} "
                     if twisting else "")
            script.write_text(text.replace(
                model, f"damping velocity rolling sds {K_ROLL:.17g} {GAMMA_ROLL:.17g} "
                       f"{MU_ROLL:.17g} {twist}limit_damping"))
        loop = run_lammps(Path(tmp))
        inp = read_cycle_energy(Path(tmp), 1.0 / FREQUENCY)
    return cycle_statistics(inp, int(math.ceil(RAMP_CYCLES))), loop


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--amplitude", type=float, default=500.0, help="container amplitude [um]")
    p.add_argument("--cycles", type=int, default=12)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--twisting", action="store_true",
                   help="add twisting sds to the rolling resistance in both codes")
    args = p.parse_args(argv)
    if lammps_executable() is None:
        print("rolling_vs_lammps: skipped: LAMMPS is not installed (Debian: apt-get install "
              "lammps, which provides lmp)")
        return 0
    print(f"{NUMBER} spheres, {args.amplitude:g} um at {FREQUENCY:g} Hz, {args.cycles} cycles; "
          f"rolling sds {K_ROLL:g} {GAMMA_ROLL:g} {MU_ROLL:g}"
          + (f", twisting sds {K_TWIST:g} {GAMMA_TWIST:g} {MU_TWIST:g}" if args.twisting
             else ""), flush=True)
    print(f"{'rolling':>8} {'code':>10} {'E_d [mJ/cycle]':>20} {'cycles':>7} {'time [s]':>9}",
          flush=True)
    means = {}
    for rolling in (False, True):
        cfg = case(args.amplitude * 1e-6, args.cycles, rolling, args.twisting)
        st = start(cfg, args.seed)
        for code in ("granudamp", "lammps"):
            ed, t = (granudamp_ed(cfg, st) if code == "granudamp"
                     else lammps_ed(cfg, st, args.cycles, rolling, args.twisting))
            means[rolling, code] = ed
            print(f"{'sds' if rolling else 'none':>8} {code:>10} {1e3 * ed['mean']:10.4f} +- "
                  f"{1e3 * ed['error']:6.4f} {ed['cycles']:7d} {t:9.1f}", flush=True)
    for code in ("granudamp", "lammps"):
        off, on = means[False, code], means[True, code]
        print(f"{code}: rolling resistance changes E_d by {on['mean'] / off['mean'] - 1:+.3f}")
    for rolling in (False, True):
        g, lm = means[rolling, "granudamp"], means[rolling, "lammps"]
        diff = g["mean"] - lm["mean"]
        err = math.hypot(g["error"], lm["error"])
        print(f"{'sds' if rolling else 'none'}: granudamp - LAMMPS = {1e3 * diff:+.4f} +- "
              f"{1e3 * err:.4f} mJ/cycle ({diff / lm['mean']:+.3f} of LAMMPS's)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
