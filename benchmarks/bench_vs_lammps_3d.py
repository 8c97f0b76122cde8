"""The 3-D race: granudamp against LAMMPS on the same bed of spheres, each at the step it needs.

The bed of validation/lammps/compare_lammps_3d.py (steel spheres, r = 5 mm, in a
closed box, 500 um container amplitude at 27 Hz, mu = 0.3, friction_law
'linear_history' = LAMMPS's law) at about 1,000 spheres (a box 10 diameters
wide and deep) and scaled to about 20,000 (width and depth growing as n^(1/3),
so the bed keeps its shape; the lid at twice the bed's height).  The race is
benchmarks/bench_vs_lammps.py's (its runners, its steady protocol and its table):
each bed settled (SETTLE_TIME, velocity Verlet), driven for DRIVE_CYCLES cycles (the
settled hex bed's E_d per cycle falls for more than ten cycles of the drive: 17 mJ in
the second cycle, 5.5 in the twelfth, on the 1,000 bed), its velocities taken relative
to its centre of mass, then perturbed by each seed; both codes start from those states,
walls at rest.

The needed step comes from E_d per cycle in steady state (bench_vs_lammps.py's
``--protocol steady``): each code at each of its steps (BEDS) from every seed, each
run START cycles and CYCLES more, its E_d per cycle after the start and the MSER
transient (at least 10 cycles) with its standard error, the seeds pooled; the
needed step is the coarsest whose E_d, and every finer one's, agrees with the
code's finest within 1 % or within two combined errors.  The 1,000 bed: 3 seeds,
2 + 10 cycles, granudamp's Verlet and RK4 at T/8000 (the coarsest step granudamp's
Verlet allows these spheres; its stable step is 5.48 us) and T/16000, LAMMPS at T/4000,
T/8000 and T/16000.  The 20,000 bed, to keep the race to an hour of CPU: 1 seed,
1 + 3 cycles (fewer than the protocol's 10: the run says so), Verlet and LAMMPS at
T/8000 and T/16000, RK4 at T/8000 only.  Then `--repeat` timings at the needed
steps, shorter (1 + 1 cycles; the 20,000 bed 400 steps), the codes alternating,
LAMMPS's Pair/Neigh/Comm/Output/Modify/Other breakdown printed for every timed run;
the medians and the ratios at equal accuracy; each code's ns per sphere-step and per
contact (closed pairs and wall contacts of the starting bed) beside the floor of
bench_floor.py (the bytes a Verlet step of this bed must move over the triad
bandwidth measured here, at the bed's working set and from memory).

* granudamp: the case through its kernel (validation/lammps/sphere_runs.py, one
  sample a cycle), both integrators (run.integrator 'rk4', 'verlet'), a one-cycle
  quintic ramp, its energy ledger computed at every step;
* LAMMPS: the box's six planes moved by ``fix wall/gran ... wiggle x A T``
  (write_lammps_sphere_case), thermo once a cycle; the work from a separate run
  with the walls' power averaged per cycle (the same trajectory).

``--order`` measures instead each integrator's error in the energy dissipated over a
short window (ORDER_WINDOW cycles from the start of the drive) against dt, from
T/8000 to T/128000, with its order (the slope of log error against log dt), on the
settled 1,000 bed and on the same spheres still falling into the box (the hex bed
lifted 2 mm and thrown down at FALL_SPEED, impacts faster than the steps were chosen
for): granudamp from its ledger and from its energy balance (the work put in less
the change of the stored energy, which leaves the ledger's own error out); LAMMPS
from its energy balance: the walls' work (the trapezoid rule, in the box's frame)
less the change of the bed's energy (kinetic, gravity, Hertz springs of the pairs
and walls, from dumps at the window's ends; its slip springs are not in the dump).

``--cores N`` times each code on N cores (the accuracy runs stay on one each): granudamp
on N threads (run.threads, the same numbers as on one), LAMMPS on N MPI ranks
(``mpirun -np N lmp``: Debian's LAMMPS has no OpenMP styles, so ranks are how its users
use more cores); compare the wall times.

    python benchmarks/bench_vs_lammps_3d.py [--beds 1000 20000] [--steps ...] [--repeat 3]
        [--seeds 3] [--workers 2] [--protocol steady|work] [--cache DIR] [--save FILE]
        [--cores 2]
    python benchmarks/bench_vs_lammps_3d.py --order [--window 0.25] [--plot order.png]

Skipped, with a message, where LAMMPS (`lmp`) is not installed.
"""

from __future__ import annotations

import functools
import math
import pickle
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation" / "lammps"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_floor import bandwidth, floor_ns, step_bytes  # noqa: E402
from bench_vs_lammps import (AMPLITUDE, FREQUENCY, Plan, arguments,  # noqa: E402
                             granudamp_run, lammps_runner, load, run_races, settled)
from compare_lammps_3d import PERTURBATION, seeded_sphere_state, sphere_bed, sphere_case  # noqa: E402
from lammps_bed import lammps_executable, run_lammps, write_lammps_sphere_case  # noqa: E402
from sphere_runs import initial_spheres, run_spheres  # noqa: E402

import granudamp as gd  # noqa: E402

RK4, VERLET, LAMMPS = "granudamp (rk4)", "granudamp (verlet)", "LAMMPS (wiggle)"
# the beds' plans (bench_vs_lammps.Plan): steps per cycle, start and measured cycles of
# the accuracy runs, seeds, the timed runs' (start, cycles).  T/8000 = 4.63 us is the
# coarsest step granudamp's Verlet allows these spheres (its stable step 5.48 us); RK4
# allows T/4000 too (10.85 us), where a simulated second would still cost 1.4 times
# Verlet's at T/8000 (an RK4 step costs 2.8 Verlet steps), and is raced at T/8000 and
# T/16000; RK4, fourth order, needs no step below T/16000 to show its error; LAMMPS runs
# at any step
BEDS = {1000: Plan((8000, 16000), 2, 10, seeds=3, protocol="steady", timing=(1, 1),
                   code_steps={LAMMPS: (4000, 8000, 16000)}),
        20000: Plan((8000, 16000), 1, 3, seeds=1, protocol="steady", timing=(0, 0.05),
                    code_steps={RK4: (8000,)})}
GRANUDAMP_COARSEST = 8000  # steps per cycle: granudamp Verlet's coarsest step for these spheres
RACE_BED = 1000           # spheres of the smaller bed
RACE_SIDE = 10            # its box: width = depth = 10 diameters
SETTLE_TIME = 0.02        # settling of every bed [s] (velocity Verlet)
DRIVE_CYCLES = {1000: 20, 20000: 2}   # cycles the bed is driven before the race starts
ORDER_STEPS = (8000, 16000, 32000, 64000, 128000)   # --order: dt = T/N
ORDER_WINDOW = 0.25       # --order: the window [cycles] from the drive's start
FALL_SPEED = 2.0          # --order: the falling bed's downward speed [m/s]
FALL_LIFT = 2e-3          # --order: and its lift above the floor [m]


def case(n: int, n_steps: int, cycles: int, integrator: str = "rk4") -> gd.Config:
    """The race's bed of about `n` spheres at dt = T/n_steps for `cycles` cycles."""
    r = gd.default_config().granules.radius
    q = int(round(RACE_SIDE * (n / RACE_BED) ** (1 / 3)))
    layers = n / q**2
    cfg = sphere_case(AMPLITUDE, friction=True, cycles=cycles, steps_per_cycle=n_steps,
                      number=n, width=2 * r * q, lid=2 * layers * 2 * r)
    cfg.excitation.ramp_cycles = 1.0
    cfg.run.integrator = integrator
    cfg.run.settle_time = SETTLE_TIME
    return cfg


def driven_bed(n: int, n_steps: int, seed: int, cache: Path | None):
    """The race's starting state for `seed`: the bed of about `n` spheres settled
    (SETTLE_TIME), then driven for DRIVE_CYCLES[n] cycles (velocity Verlet at T/16000)
    so that its arrangement has left the settled hex bed's, its velocities taken relative
    to its centre of mass (the walls start at rest); then perturbed by the seed, slip
    springs cleared (seeded_sphere_state).  Cached in `cache` as the settled bed is."""
    base = settled(n, n_steps, 0, cache, case=functools.partial(case, integrator="verlet"),
                   seeded=seeded_sphere_state, tag="race3d_settled")
    cycles = DRIVE_CYCLES.get(n, 0)
    if cycles == 0:
        return base if seed == 0 else seeded_sphere_state(case(n, n_steps, 1), seed, bed=base)
    path = cache / f"race3d_driven_{n}_{cycles}cycles.pkl" if cache else None
    if path is not None and path.exists():
        bed = pickle.loads(path.read_bytes())
    else:
        t0 = time.perf_counter()
        bed = run_spheres(case(n, 16000, cycles, "verlet"), base).state
        bed.v_h = bed.v_h - bed.v_h.mean()
        bed.v_v = bed.v_v - bed.v_v.mean()
        bed.v_d = bed.v_d - bed.v_d.mean()
        print(f"  drove the bed of {bed.n} spheres for {cycles} cycles in "
              f"{time.perf_counter() - t0:.0f} s", flush=True)
        if path is not None:
            path.write_bytes(pickle.dumps(bed))
    return seeded_sphere_state(case(n, n_steps, 1), seed, bed=bed)


def lammps_case(n: int, n_steps: int, cycles: int, integrator: str = "rk4") -> gd.Config:
    """The case LAMMPS's input is written from: `case` at a step granudamp accepts (the
    writer takes LAMMPS's own step, T/n_steps, which may be coarser)."""
    return case(n, max(n_steps, GRANUDAMP_COARSEST), cycles, integrator)


def simulate(cfg, state, progress=False):
    """The runner of granudamp's side: the case through the kernel (sphere_runs)."""
    return run_spheres(cfg, state)


def write_spheres(cfg, info, state, directory, cycles, steps_per_cycle, energy=False):
    """write_lammps_sphere_case from a granudamp state (the writer of lammps_runner)."""
    return write_lammps_sphere_case(cfg, info, sphere_bed(cfg, info, state), directory,
                                    cycles, steps_per_cycle, energy=energy)


def contacts(cfg, state) -> dict:
    """The bed's listed pairs, closed pairs and wall contacts (the box at rest)."""
    r = cfg.granules.radius
    x = np.column_stack([state.z_h, state.z_v, state.z_d])
    i, j = state.pairs[0, :int(state.npairs)] - 1, state.pairs[1, :int(state.npairs)] - 1
    closed = int(np.count_nonzero(np.sum((x[i] - x[j])**2, axis=1) < (2 * r)**2))
    width, lid = cfg.container.width, cfg.container.lid_height
    depth = cfg.container.depth if cfg.container.depth > 0 else width
    gaps = np.column_stack([x[:, 0], width - x[:, 0], x[:, 1], lid - x[:, 1], x[:, 2],
                            depth - x[:, 2]])
    return {"listed": int(state.npairs), "closed": closed,
            "walls": int(np.count_nonzero(gaps < r))}


def per_sphere(n, state, results) -> None:
    """Each code's CPU ns per sphere-step and per contact beside the floor (bench_floor)."""
    cfg = case(n, 8000, 1)
    c = contacts(cfg, state)
    work_bytes = 8 * state.y.size + 4 * state.pairs.size     # granudamp's state and pair list
    fb = step_bytes(state.n, c["listed"], c["closed"], c["walls"])
    here = bandwidth("triad", work_bytes // 3, 1, repeat=30)
    memory = bandwidth("triad", 256 * 2**20, 1, repeat=10)
    f_here, f_mem = floor_ns(fb, state.n, here), floor_ns(fb, state.n, memory)
    print(f"\n{state.n} spheres: {c['listed']} listed pairs, {c['closed']} closed, {c['walls']} "
          f"wall contacts; a Verlet step moves at least {fb / 1e3:.0f} kB; floor {f_here:.1f} ns "
          f"per sphere-step at the bed's working set ({work_bytes / 2**20:.1f} MB, triad "
          f"{here / 1e9:.1f} GB/s), {f_mem:.1f} ns from memory ({memory / 1e9:.1f} GB/s); "
          f"load {load()}")
    print("| code | step | ns per sphere-step (CPU) | ns per contact (CPU) | over the floor | "
          "ns per sphere-step (wall) |")
    print("|---|---|---|---|---|---|")
    for code, r in results.items():
        ns = 1e3 * r["cpu_us_per_step"] / state.n
        print(f"| {code} | T/{r['N']} | {ns:.0f} | "
              f"{1e3 * r['cpu_us_per_step'] / (c['closed'] + c['walls']):.0f} | "
              f"{ns / f_here:.0f}x | {1e3 * r['us_per_step'] / state.n:.0f} |")


# ---------------------------------------------------------------- --order

def falling_state(cfg, seed: int = 0):
    """The unsettled hex bed of `cfg` lifted FALL_LIFT and thrown down at FALL_SPEED,
    its velocities perturbed as a seed perturbs a settled bed."""
    st = initial_spheres(cfg, settle=False)
    st.z_v = st.z_v + FALL_LIFT
    rng = np.random.default_rng(seed)
    st.v_h = rng.normal(0.0, PERTURBATION, st.n)
    st.v_v = -FALL_SPEED + rng.normal(0.0, PERTURBATION, st.n)
    st.v_d = rng.normal(0.0, PERTURBATION, st.n)
    st.forget_history()
    return st


def granudamp_window_ed(integrator, state, N, window, balance=False) -> float:
    """granudamp's energy dissipated [J] over `window` cycles from `state` at T/N: its
    ledger's, or (`balance`) the work put in less the change of the stored energy, as
    LAMMPS's is measured (lammps_window_ed), which leaves out the ledger's own error."""
    cfg = case(state.n, N, 1, integrator)
    cfg.run.duration = window / FREQUENCY
    res = run_spheres(cfg, state)
    e = res.energy
    if balance:
        return float((e["input"][-1] - e["input"][0]) - (e["stored"][-1] - e["stored"][0]))
    return float(e["dissipated"][-1] - e["dissipated"][0])


def _frames(path: Path) -> list[np.ndarray]:
    """The frames of a LAMMPS custom dump (rows sorted by id)."""
    frames, lines = [], path.read_text().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: NUMBER OF ATOMS"):
            count = int(lines[k + 1])
            while not lines[k].startswith("ITEM: ATOMS"):
                k += 1
            frames.append(np.array([[float(v) for v in ln.split()]
                                    for ln in lines[k + 1:k + 1 + count]]))
            k += count
        k += 1
    return frames


def _bed_energy(cfg, info, frame, t) -> tuple[float, float]:
    """(energy of the bed [J] in the box's frame at time t: kinetic relative to the
    box, rotational, gravity, the pairs' and walls' Hertz springs; the walls' power
    -a_c M v_cm,x [W]) of a dump frame (id x y z vx vy vz wx wy wz)."""
    r, m = cfg.granules.radius, info["particle_mass"]
    w = info["omega"]
    amp = cfg.excitation.acceleration / w**2
    xc, vc, ac = amp * (1 - math.cos(w * t)), amp * w * math.sin(w * t), amp * w**2 * math.cos(w * t)
    x, v, om = frame[:, 1:4], frame[:, 4:7].copy(), frame[:, 7:10]
    power = -ac * m * len(frame) * v[:, 0].mean()
    v[:, 0] -= vc
    e = 0.5 * m * np.sum(v**2) + 0.5 * 0.4 * m * r**2 * np.sum(om**2) + m * cfg.run.gravity * np.sum(x[:, 1])
    pairs = cKDTree(x).query_pairs(2 * r, output_type="ndarray")
    delta = 2 * r - np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    e += 0.4 * info["k_granule"] * np.sum(np.clip(delta, 0, None)**2.5)
    width, lid = cfg.container.width, cfg.container.lid_height
    depth = cfg.container.depth if cfg.container.depth > 0 else width
    gaps = np.column_stack([x[:, 0] - xc, xc + width - x[:, 0], x[:, 1], lid - x[:, 1],
                            x[:, 2], depth - x[:, 2]])
    e += 0.4 * info["k_wall"] * np.sum(np.clip(r - gaps, 0, None)**2.5)
    return float(e), float(power)


def lammps_window_ed(state, N, window) -> float:
    """LAMMPS's energy dissipated [J] over `window` cycles from `state` at T/N: the walls'
    work in the box's frame (their power per step, the trapezoid rule) less the change
    of the bed's energy (_bed_energy, from dumps at the window's ends)."""
    cfg = lammps_case(state.n, N, 1)
    info = cfg.validate()
    steps = int(round(window * N))
    dt = 1.0 / FREQUENCY / N
    with tempfile.TemporaryDirectory(prefix="granudamp-order-") as tmp:
        d = Path(tmp)
        write_lammps_sphere_case(cfg, info, sphere_bed(cfg, info, state), d, window, N,
                                 energy=True)
        text = (d / "in.bed").read_text()
        text = re.sub(r"fix work all ave/time 1 \d+ \d+", f"fix work all ave/time 1 {steps} {steps}",
                      text)
        text = text.replace("\nrun ", f"\ndump ends all custom {steps} ends.dump id x y z vx vy "
                            "vz omegax omegay omegaz\ndump_modify ends sort id format float %.17g"
                            "\nrun ")
        (d / "in.bed").write_text(text)
        run_lammps(d)
        rows = [ln.split() for ln in (d / "power.txt").read_text().splitlines()
                if ln.strip() and not ln.startswith("#")]
        mean_power = float(rows[-1][1])          # over steps 1 .. steps
        frames = _frames(d / "ends.dump")
    first, last = frames[0], frames[-1]
    if len(frames) < 2:
        raise RuntimeError(f"LAMMPS dumped {len(frames)} frame(s) of the window, not 2")
    e0, p0 = _bed_energy(cfg, info, first, 0.0)
    e1, p1 = _bed_energy(cfg, info, last, steps * dt)
    work = mean_power * steps * dt - 0.5 * dt * (p1 - p0)      # trapezoid: steps 0 .. steps
    m_bed = info["particle_mass"] * state.n
    vc1 = cfg.excitation.acceleration / info["omega"] * math.sin(info["omega"] * steps * dt)
    work += 0.5 * m_bed * vc1**2          # the pseudo-force's work: the box's frame
    return work - (e1 - e0)


def order(errors: dict) -> float:
    """The slope of log |error| against log dt over the steps with an error (dt = T/N)."""
    pts = [(math.log(1.0 / N), math.log(abs(e))) for N, e in errors.items() if e != 0]
    if len(pts) < 2:
        return float("nan")
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def order_study(args) -> int:
    """Each integrator's error in E_d over the window against dt on the settled and the
    falling bed of about 1,000 spheres, with its order."""
    steps = sorted(args.steps or ORDER_STEPS)
    window = args.window
    print(f"bench_vs_lammps_3d --order: load average {load()}; E_d over {window} cycles "
          f"({1e3 * window / FREQUENCY:.2f} ms) from the drive's start, dt = T/N for N in "
          f"{', '.join(map(str, steps))}", flush=True)
    settled_bed = settled(RACE_BED, steps[0], args.seed, args.cache,
                          case=functools.partial(case, integrator="verlet"),
                          seeded=seeded_sphere_state, tag="race3d_settled")
    beds = {"settled": settled_bed, "falling": falling_state(case(RACE_BED, steps[0], 1),
                                                              args.seed)}
    runners = {f"{RK4}, ledger": functools.partial(granudamp_window_ed, "rk4"),
               f"{RK4}, balance": functools.partial(granudamp_window_ed, "rk4", balance=True),
               f"{VERLET}, ledger": functools.partial(granudamp_window_ed, "verlet"),
               f"{VERLET}, balance": functools.partial(granudamp_window_ed, "verlet",
                                                       balance=True)}
    if lammps_executable() is not None:
        runners[f"{LAMMPS}, balance"] = lammps_window_ed
    else:
        print("  LAMMPS is not installed: granudamp's integrators only")
    study = {}                        # bed -> code -> {N: relative error}
    for bed, state in beds.items():
        print(f"\n### {bed} bed ({state.n} spheres)\n")
        print("| code | " + " | ".join(f"T/{N}" for N in steps) + " | order |")
        print("|---|" + "---|" * (len(steps) + 1))
        for code, run in runners.items():
            ed = {N: run(state, N, window) for N in steps}
            ref = ed[steps[-1]]
            errors = {N: ed[N] - ref for N in steps[:-1]}
            study.setdefault(bed, {})[code] = {N: errors[N] / ref for N in steps[:-1]}
            cells = [f"{100 * errors[N] / ref:+.3g} %" for N in steps[:-1]]
            print(f"| {code} | " + " | ".join(cells) + f" | {1e3 * ref:.5f} mJ | "
                  f"{order(errors):.2f} |", flush=True)
    if args.plot is not None and len(steps) > 1:
        plot_order(study, steps[-1], window, args.plot)
        print(f"\nfigure: {args.plot}")
    print(f"\nload average at the end: {load()}")
    return 0


def plot_order(study: dict, finest: int, window: float, path: Path) -> None:
    """The order study as a figure: each code's |relative error| in E_d against dt
    (log-log), one panel a bed, the fitted order in the legend, slopes 1 and 2 drawn."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(study), figsize=(5.2 * len(study), 4.2), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, (bed, codes) in zip(axes, study.items()):
        for code, errors in codes.items():
            dt = np.array([1e6 / FREQUENCY / N for N in errors])        # [us]
            err = np.array([abs(e) for e in errors.values()])
            shown = err > 0
            ax.loglog(dt[shown], 100 * err[shown], "o-",
                      label=f"{code}: order {order(errors):.1f}")
        dt = np.array([1e6 / FREQUENCY / N for N in next(iter(codes.values()))])
        for slope, style in ((1, ":"), (2, "--")):
            ax.loglog(dt, 0.05 * (dt / dt[0]) ** slope, "k" + style, lw=0.8,
                      label=f"slope {slope}")
        ax.set_title(f"{bed} bed")
        ax.set_xlabel("time step dt [us]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel(f"|error in E_d| over {window:g} cycles [%] (against T/{finest})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    def more(p):
        p.add_argument("--order", action="store_true",
                       help="each integrator's error in E_d against dt, with its order")
        p.add_argument("--window", type=float, default=ORDER_WINDOW,
                       help=f"--order: the window [cycles] (default {ORDER_WINDOW})")
        p.add_argument("--plot", type=Path, default=None,
                       help="--order: draw the errors against dt into this image (PNG)")
    args = arguments(__doc__, BEDS, protocol="steady", extra=more)
    if args.order:
        if not args.window > 0:
            print(f"bench_vs_lammps_3d: --window = {args.window}: must be > 0 cycles",
                  file=sys.stderr)
            return 2
        return order_study(args)
    # (in this order: the race's two codes first, RK4 last, its runs the longest)
    codes = {VERLET: granudamp_run("verlet", case, simulate, args.cores),
             LAMMPS: lammps_runner(lammps_case, write_spheres, args.cores),
             RK4: granudamp_run("rk4", case, simulate, args.cores)}
    run_races(args, BEDS, driven_bed, codes, "bench_vs_lammps_3d", after=per_sphere)
    return 0


if __name__ == "__main__":
    sys.exit(main())
