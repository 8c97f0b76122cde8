"""The automatic time step, chosen from the case's physics: the kernel's rule
(fortran/integrate/gd_step.f90, docs/model.md, Sect. 5) written again in Python as its
reference, and the measurements that justify it (the impact speeds a bed really meets,
the ledger's closure).

The reference names the limit that binds a case (bench_autostep.py prints it) and is the
oracle tests/test_autostep.py holds the kernel's step to; runs take the kernel's own
step.  A plain module beside the benchmarks (bench_autostep.py and tests/test_autostep.py
import it).  SI units throughout.

    auto_step(cfg)      -> Step: the rule's dt [s] per integrator, and which limit binds
    impact_speed(cfg)   -> v*, the largest impact speed the drive and gravity can produce
    impact_speeds(res)  -> the largest approach speeds measured at contact onset [m/s]
    cases()             -> every kind of case the documentation shows, small
    closure(res)        -> max |E - E0 - (W_in - D)| / max(|W_in|, D) [-]
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field

import sys
from pathlib import Path

import numpy as np

import granudamp as gd
from granudamp.sweep import default_case_path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from beds import ramped_sine  # noqa: E402

#: the Hertz contact time in units of (m_eff/k)^(2/5) v^(-1/5): an undamped impact,
#: 2 (5/4)^(2/5) int_0^1 du / sqrt(1 - u^(5/2)) = 2 (5/4)^(2/5) (2/5) B(2/5, 1/2) [-]
S_C = 2 * 1.25**0.4 * 0.4 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)
#: the ledger closure a run reports without warning [-]
CLOSURE_LIMIT = 1e-3


# ---------------------------------------------------------------- the rule
#
# dt = min(contact, dashpot, friction law, stable, drive): see auto_step and
# docs/model.md, Sect. 5.  The constants are the kernel's (gd_step), measured by
# bench_autostep.py.

#: steps per Hertz contact at the impact speed bound v*, by how tight the bound is and by
#: integrator.  'loose': discs under a base drive, whose bound (the bare primary's
#: resonance) over-states the bed's real impacts 2.7-4.9 times (the bed damps and detunes
#: that resonance); 'tight': a prescribed drive, whose bound the bed meets, and spheres
#: under a base drive (1.7-1.9 times); RK4 needs no more steps for those (its ledger
#: closes to 1.2e-4 - 3e-4 at t_c/8 there).  Measured: bench_autostep.py.  (Verlet at t_c/22
#: closes the 2 kg default case only to 1.0e-3 - 1.1e-3; at t_c/24 to 8.5e-4.)
STEPS_PER_CONTACT = {("loose", "rk4"): 11.0, ("loose", "verlet"): 24.0,
                     ("tight", "rk4"): 11.0, ("tight", "verlet"): 36.0}
#: RK4 under a tight bound with 'mindlin' friction: its spring's energy, a function of the
#: overlap, is booked as a rate, resolved only over finer steps (gd_step's rated_rk4_steps)
RATED_RK4_STEPS = 18.0
#: steps per dashpot relaxation time m_eff/c_eff (docs/model.md, Sect. 5)
STEPS_PER_DASHPOT = 10.0
#: the resonant amplification the base drive's bound allows at most [-]
MAX_AMPLIFICATION = 100.0
#: RK4 and 'regularized': the step over the tanh law's relaxation time at the impact's
#: peak force, v_eps m_t / (mu F_peak) [-]
TANH_RELAXATIONS = 6.0
#: RK4 and 'sgn': the chatter's slip jump per step at the impact's peak force,
#: mu F_peak dt / m_t, over the impact speed v* [-]
SGN_CHATTER = 1e-3
#: 1/m_t = TANGENTIAL_MASS / m_eff: the contact point's mass for a tangential force
#: (1 + m r^2/I: 3 for a disc, 7/2 for a sphere)
TANGENTIAL_MASS = {"cylinder": 3.0, "sphere": 3.5}


@dataclass
class Step:
    """The rule's step and its reasons (SI)."""

    dt: float                                   #: the step [s]
    binding: str                                #: which limit sets it
    limits: dict = field(default_factory=dict)  #: every limit considered [s]
    v_impact: float = 0.0                       #: the impact speed bound v* [m/s]
    t_c: float = 0.0                            #: Hertz contact time at v* [s]
    why_v: str = ""                             #: what sets v*

    def __str__(self) -> str:
        return f"dt = {self.dt:.4g} s ({self.binding})"


def contact_time(k: float, m_eff: float, v: float) -> float:
    """Duration of an undamped Hertz impact, F = k delta^1.5, at approach speed v [s]."""
    return S_C * (m_eff / k) ** 0.4 * v ** -0.2


def peak_overlap(k: float, m_eff: float, v: float) -> float:
    """The undamped Hertz impact's largest overlap at approach speed v [m]."""
    return (1.25 * m_eff * v * v / k) ** 0.4


def bare_amplification(cfg: gd.Config, info: dict) -> float:
    """The bare primary's resonant amplification of the base's motion, 1/(2 xi) with
    xi = C/(2 sqrt(K (M + m))), capped at MAX_AMPLIFICATION [-].  Taken at resonance
    whatever the drive frequency: a stepped sine passes through it, and the granules'
    effective mass moves it."""
    M, K, C = cfg.primary.mass, cfg.primary.stiffness, cfg.primary.damping
    xi = C / (2 * math.sqrt(K * (M + info["total_mass"])))
    return min(1 / (2 * xi), MAX_AMPLIFICATION) if xi > 0 else MAX_AMPLIFICATION


def restitution(cfg: gd.Config) -> float:
    """The larger of the wall's and the pair's restitution (1 where c is given) [-]."""
    c = cfg.contact
    e_w = c.restitution_wall if c.c_wall < 0 else 1.0
    e_g = c.restitution_granule if c.c_granule < 0 else 1.0
    return max(e_w, e_g)


def impact_speed(cfg: gd.Config, info: dict) -> tuple[float, str, str]:
    """The largest impact speed the case's drive and gravity can produce [m/s], what sets
    it, and how tight that bound is ('loose' or 'tight': STEPS_PER_CONTACT)."""
    a, w = cfg.excitation.acceleration, info["omega"]
    if cfg.excitation.signal_file.strip():
        from granudamp.signalfile import case_signal

        a = float(np.max(np.abs(case_signal(cfg).a)))
    v_ref = cfg.contact.reference_velocity
    V = a / w
    if cfg.excitation.drive == "base":
        amp = bare_amplification(cfg, info)
        v = V * amp
        tight = "tight" if cfg.granules.shape == "sphere" else "loose"
        return max(v_ref, v), f"the container at the bare primary's resonance (x{amp:.3g})", tight
    e = restitution(cfg)
    v = 2 * (1 + e) * V           # a granule thrown off one wall meets the other, or a granule
    why = f"2(1 + e) a/omega (e = {e:.2g})"   # thrown the other way
    g = cfg.run.gravity
    if cfg.primary.direction == "vertical" and a > g:
        v += g * math.pi / w      # thrown off the floor: at most half a period of free fall
        why += " + g T/2 (thrown off the floor)"
    return max(v_ref, v), why, "tight"


def auto_step(cfg: gd.Config, info: dict | None = None) -> Step:
    """The automatic step of `cfg` by the rule: the smallest of the limits below [s]."""
    info = cfg.validate() if info is None else info
    integrator = cfg.run.integrator
    shape = cfg.granules.shape
    n = info["number"]
    period = 2 * math.pi / info["omega"]
    v, why_v, bound = impact_speed(cfg, info)
    limits = {"drive: period/2000": period / 2000.0}
    if n == 0:
        dt = min(limits.values())
        return Step(dt, "drive: period/2000", limits, v, 0.0, why_v)
    m = info["particle_mass"]          # the smallest granule's contacts are the fastest
    r_min, r_max = info["radius_min"], info["radius_max"]
    if r_max > r_min:                  # info's mass is the largest granule's
        m = m * (r_min / r_max) ** (3 if shape == "sphere" else 2)
    div = TANGENTIAL_MASS[shape]
    t_c = math.inf
    for where, m_eff in (("wall", m), ("granule", m / 2)):
        k = info[f"k_{where}"]
        tc = contact_time(k, m_eff, v)
        t_c = min(t_c, tc)
        d = peak_overlap(k, m_eff, v)
        c = info[f"c_{where}"]
        c_eff = c * d ** 0.25 if cfg.contact.damping_law == "hertz" else c
        if c_eff > 0:
            limits[f"dashpot ({where}): m_eff/({STEPS_PER_DASHPOT:g} c_eff)"] = \
                m_eff / (STEPS_PER_DASHPOT * c_eff)
        mu = cfg.contact.mu_wall if where == "wall" else cfg.contact.mu_granule
        law = cfg.contact.friction_law
        f_peak = k * d ** 1.5
        if mu > 0 and law == "regularized" and integrator == "rk4":
            tau = cfg.contact.slip_velocity * m_eff / (div * mu * f_peak)
            limits[f"tanh ({where}): {TANH_RELAXATIONS:g} v_eps m_t/(mu F_peak)"] = \
                TANH_RELAXATIONS * tau
        if mu > 0 and law == "sgn" and integrator == "rk4":
            limits[f"sgn chatter ({where}): {SGN_CHATTER:g} v* m_t/(mu F_peak)"] = \
                SGN_CHATTER * v * m_eff / (div * mu * f_peak)
    N = STEPS_PER_CONTACT[(bound, integrator)]
    if integrator == "rk4" and bound == "tight" and cfg.contact.friction_law == "mindlin":
        N = RATED_RK4_STEPS
    limits[f"contact: t_c(v*)/{N:g}"] = t_c / N
    limits["stable step"] = info["dt_stable"]
    dt_near = period / 20.0
    if cfg.excitation.drive == "base":
        dt_near = min(dt_near, 2.5 / math.sqrt(cfg.primary.stiffness / cfg.primary.mass))
    if cfg.contact.damping_law == "linear":
        for where, m_eff in (("wall", m), ("granule", m / 2)):
            if info[f"c_{where}"] > 0:
                dt_near = min(dt_near, 2 * m_eff / info[f"c_{where}"])
    mu = max(cfg.contact.mu_wall, cfg.contact.mu_granule)
    if cfg.contact.friction_law == "regularized" and mu > 0:   # tanh under the bed's weight
        lam = 2 * div * mu * info["rows"] * max(cfg.run.gravity, 1.0) / cfg.contact.slip_velocity
        dt_near = min(dt_near, 2.5 / lam)
    limits["half the limits near RK4's bound"] = 0.5 * dt_near
    binding = min(limits, key=limits.get)
    return Step(limits[binding], binding, limits, v, t_c, why_v)


# ---------------------------------------------------------------- measurement

def closure(res: gd.Result) -> float:
    """The ledger's closure of a run, as Result.energy_closure reports it [-]."""
    return float(res.energy_closure)


def per_step_window(cfg: gd.Config, res: gd.Result, cycles: float = 1.0,
                    every: int = 1) -> gd.Result:
    """`res` continued for `cycles` more excitation cycles with a sample and a granule
    snapshot every `every` steps (the impacts are resolved when every*dt < t_c/2)."""
    c = cfg.copy()
    info = res.info
    period = 2 * np.pi / info["omega"]
    if c.run.duration > 0:
        c.run.duration = res.t[-1] + cycles * period
    else:
        c.run.cycles = int(round(res.t[-1] / period + cycles)) if c.run.cycles else c.run.cycles
        c.run.duration = res.t[-1] + cycles * period
    c.run.output_every = every
    c.output.granule_every = 1
    st = res.final_state
    if st.step % every:
        raise ValueError(f"state.step {st.step} is not a multiple of {every}")
    return gd.simulate(c, st, progress=False)


def _wall_gaps(res: gd.Result, k: int, pos: np.ndarray, vel: np.ndarray):
    """Each granule's gap [m] and approach speed [m/s] at each wall, at snapshot k.

    pos, vel: (n, dim).  Returns gaps (n, walls), approach (n, walls): approach > 0
    when the granule and the wall close on one another."""
    cfg = res.config
    dim = pos.shape[1]
    vertical = cfg.primary.direction == "vertical"
    axis = 1 if vertical else 0
    isamp = res.granule_index[k]
    c = float(res.x_m[isamp]); vc = float(res.xd_m[isamp])
    off = np.zeros(dim); voff = np.zeros(dim)
    off[axis] = c; voff[axis] = vc
    width = cfg.container.width
    lid = cfg.container.lid_height
    p = pos - off          # container frame
    v = vel - voff
    gaps, app = [], []

    def plane(ax, sense, offset):
        gaps.append(sense * (p[:, ax] - offset))
        app.append(-sense * v[:, ax])

    plane(1, 1.0, 0.0)
    if lid > 0:
        plane(1, -1.0, lid)
    if dim == 3 and cfg.container.shape == "bore":
        dx = p[:, 0] - width / 2; dz = p[:, 2] - width / 2
        rho = np.hypot(dx, dz)
        gaps.append(width / 2 - rho)
        app.append((dx * v[:, 0] + dz * v[:, 2]) / np.maximum(rho, 1e-300))
    else:
        plane(0, 1.0, 0.0)
        plane(0, -1.0, width)
        if dim == 3:
            depth = cfg.container.depth or width
            plane(2, 1.0, 0.0)
            plane(2, -1.0, depth)
    return np.column_stack(gaps), np.column_stack(app)


def impact_speeds(res: gd.Result) -> dict:
    """The approach speeds at contact onset in a run with a snapshot every few steps.

    An onset is a granule-wall or granule-granule distance that was open at one snapshot
    and closed at the next; its speed is the normal approach rate at the snapshot before
    (free flight).  Returns per kind ('wall', 'pair') the largest speed, its 99th
    percentile and the number of onsets."""
    from scipy.spatial import cKDTree

    dim = res.dimension
    cols = ("z_h", "z_v", "z_d")[:dim]
    vcols = ("v_h", "v_v", "v_d")[:dim]
    r = np.asarray(res.radius, dtype=float)
    nk = len(res.granule_index)
    out = {"wall": [], "pair": []}
    prev_wall = prev_pairs = None
    prev_pos = prev_vel = prev_app = None
    reach = 2 * r.max()
    for k in range(nk):
        pos = np.column_stack([np.asarray(res.granules[c][k], dtype=float) for c in cols])
        vel = np.column_stack([np.asarray(res.granules[c][k], dtype=float) for c in vcols])
        gaps, app = _wall_gaps(res, k, pos, vel)
        delta = r[:, None] - gaps
        touching = delta > 0
        tree = cKDTree(pos)
        pairs = tree.query_pairs(reach * 1.0, output_type="ndarray")
        if len(pairs):
            d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
            dist = np.linalg.norm(d, axis=1)
            keep = dist < r[pairs[:, 0]] + r[pairs[:, 1]]
            pairs = pairs[keep]
        pset = {(int(i), int(j)) for i, j in pairs}
        if prev_wall is not None:
            new = touching & ~prev_wall
            out["wall"].extend(prev_app[new].tolist())
            for i, j in pset - prev_pairs:
                dpos = prev_pos[i] - prev_pos[j]
                n = dpos / np.linalg.norm(dpos)
                out["pair"].append(float(-(prev_vel[i] - prev_vel[j]) @ n))
        prev_wall, prev_pairs, prev_pos, prev_vel, prev_app = touching, pset, pos, vel, app
    summary = {}
    for kind, v in out.items():
        v = np.asarray(v)
        summary[kind] = {"max": float(v.max()) if v.size else 0.0,
                         "p99": float(np.percentile(v, 99)) if v.size else 0.0,
                         "onsets": int(v.size)}
    return summary


# ---------------------------------------------------------------- the kinds of case

def _set(cfg: gd.Config, changes: dict) -> gd.Config:
    for key, value in changes.items():
        cfg.set(key, value)
    return cfg


def _default(mass: float, **changes) -> gd.Config:
    cfg = gd.Config.from_namelist(default_case_path())
    cfg.granules.total_mass = mass
    cfg.output.granule_every = 0
    return _set(cfg, changes)


def _damper(mass=1.0, acc=14.4, **changes) -> gd.Config:
    """The guide's damper on its own: the container driven horizontally at 27 Hz."""
    return _default(mass, **{"excitation.drive": "container", "excitation.acceleration": acc,
                             "excitation.frequency": 27.0, "excitation.ramp_cycles": 2,
                             "run.cycles": 12, **changes})


def _one_granule(**changes) -> gd.Config:
    """One steel cylinder in a wide container on an immovable primary (tests/conftest.py)."""
    cfg = gd.default_config()
    _set(cfg, {"output.granule_every": 0, "granules.number": 1, "granules.columns": 1,
               "container.width": 0.1, "primary.mass": 1e9, "primary.stiffness": 1e3,
               "primary.damping": 0.0, "excitation.acceleration": 0.0,
               "excitation.frequency": 10.0, "excitation.ramp_cycles": 0.0,
               "run.settle_time": 0.0})
    return _set(cfg, changes)


def _plastic(shape="cylinder", gap_over_X=0.5, **changes) -> gd.Config:
    """The impact damper of tests/test_drive.py: one frictionless granule, a near-plastic
    Tsuji dashpot (e = 0.02), a gap of gap_over_X container amplitudes, 10 Hz, 20 m/s^2."""
    r, f, acc = 0.005, 10.0, 20.0
    X = acc / (2 * np.pi * f) ** 2
    extra = {"granules.shape": "sphere", "container.depth": 4 * r} if shape == "sphere" else {}
    return _one_granule(**{"excitation.drive": "container", "excitation.acceleration": acc,
                           "excitation.frequency": f, "excitation.ramp_cycles": 2.0,
                           "run.cycles": 10, "run.settle_time": 0.05,
                           "container.width": 2 * r + gap_over_X * X, "contact.mu_wall": 0.0,
                           "contact.damping_law": "hertz", "contact.restitution_wall": 0.02,
                           **extra, **changes})


def _spheres(container="box", mass=0.15, acc=30.0, **changes) -> gd.Config:
    """The small sphere beds of the guide and tests/test_spheres_downstream.py: a box
    0.04 m wide (0.03 deep) or a bore 0.04 m across, the container driven hard."""
    cfg = gd.default_config(total_mass=mass)
    extra = {"container.depth": 0.03} if container == "box" else {}
    return _set(cfg, {"granules.shape": "sphere", "container.shape": container,
                      "container.width": 0.04, "granules.columns": 3,
                      "excitation.drive": "container", "excitation.acceleration": acc,
                      "excitation.frequency": 25.0, "excitation.ramp_cycles": 1,
                      "run.cycles": 8, "run.settle_time": 0.05, "output.granule_every": 0,
                      **extra, **changes})


def _sphere_default(mass=0.5, container="box", **changes) -> gd.Config:
    """The paper's case with spheres (issue 24.5): the default box, or a bore as wide."""
    extra = {} if container == "box" else {"container.shape": "bore"}
    return _default(mass, **{"granules.shape": "sphere", "run.cycles": 30, **extra, **changes})


#: spin of the spinning cylinder [rad/s] and its run [s]
SPIN = 40.0


def _spinning(law="sgn") -> gd.Config:
    return _one_granule(**{"contact.friction_law": law, "run.settle_time": 0.05,
                           "run.duration": 0.12, "output.granule_every": 1})


@dataclass
class Case:
    """A kind of case: its config, and how to start it (None: settle the grid)."""

    name: str
    cfg: gd.Config
    what: str                                   #: 'base', 'container' or 'spin'
    start: object = None                        #: callable(cfg) -> State, or None
    frequencies: tuple = ()                     #: a stepped sine's later steps [Hz]
    signal: object = None                       #: (t, a) of a measured drive, or None


def _spin_start(cfg):
    st = gd.initial_state(cfg, settle=True)
    st.omega = np.array([SPIN])
    return st


def _measured(drive: str) -> Case:
    """tests/test_signal.py's bed (0.5 kg at 30 Hz: one row resting on the floor) driven by
    its own sine as a CSV."""
    cfg = gd.default_config(total_mass=0.5)
    _set(cfg, {"excitation.drive": drive, "excitation.frequency": 30.0,
               "excitation.acceleration": 12.0 if drive == "container" else 2.0,
               "excitation.ramp_cycles": 1.0, "run.cycles": 8, "run.settle_time": 0.02,
               "output.granule_every": 0})
    return Case(f"measured signal, {drive}", cfg, drive, signal=_csv_sine(cfg, 15))


def _csv_sine(cfg: gd.Config, cycles: float) -> tuple:
    """(t, a): the case's ramped sine sampled at 20 kHz for `cycles` cycles (the run,
    settling and a window after it)."""
    f = cfg.excitation.frequency
    t = np.arange(0, cycles / f + 1e-12, 1 / 20000.0)
    return t, ramped_sine(t, cfg.excitation.acceleration, f, cfg.excitation.ramp_cycles)


def cases() -> dict[str, Case]:
    """Every kind of case the documentation shows, small enough to run in seconds."""
    out = [
        Case("base, 2 kg (the paper's)", _default(2.0, **{"run.cycles": 60}), "base"),
        Case("base, 6 kg (the paper's)", _default(6.0, **{"run.cycles": 60}), "base"),
        Case("base, vertical primary", _default(1.5, **{"primary.direction": "vertical",
                                                        "excitation.acceleration": 3.0,
                                                        "excitation.frequency": 25.0,
                                                        "excitation.ramp_cycles": 1,
                                                        "run.cycles": 12}), "base"),
        Case("container, horizontal 14.4 m/s^2", _damper(), "container"),
        Case("container, horizontal 20 m/s^2", _damper(acc=20.0), "container"),
        Case("container, vertical 20 m/s^2", _damper(1.5, 20.0, **{
            "primary.direction": "vertical", "excitation.frequency": 25.0,
            "excitation.ramp_cycles": 1}), "container"),
        Case("stepped sine, 1 kg 26-31 Hz", _default(1.0, **{"excitation.frequency": 26.0,
                                                             "run.cycles": 12}), "base",
             frequencies=(28.0, 29.5, 31.0)),
        _measured("container"),
        _measured("base"),
        Case("measured signal, the damper's 14.4 m/s^2", _damper(), "container",
             signal=_csv_sine(_damper(), 16)),
        Case("plastic impact damper, cylinder", _plastic(), "container"),
        Case("plastic impact damper, sphere", _plastic("sphere"), "container"),
        Case("near-elastic bed, e = 0.95", _damper(**{"contact.restitution_wall": 0.95,
                                                     "contact.restitution_granule": 0.95}),
             "container"),
        Case("Tsuji damping", _damper(**{"contact.damping_law": "hertz"}), "container"),
        Case("friction linear_history", _damper(**{"contact.friction_law": "linear_history"}),
             "container"),
        Case("friction regularized", _damper(**{"contact.friction_law": "regularized"}),
             "container"),
        Case("friction sgn", _damper(0.5, **{"contact.friction_law": "sgn", "run.cycles": 6}),
             "container"),
        Case("spinning cylinder, sgn", _spinning("sgn"), "spin", start=_spin_start),
        Case("spinning cylinder, history", _spinning("history"), "spin", start=_spin_start),
        Case("spheres, box", _spheres("box"), "container"),
        Case("spheres, bore", _spheres("bore"), "container"),
        Case("spheres, the paper's case in a box", _sphere_default(), "base"),
        Case("spheres, the paper's case in a bore", _sphere_default(container="bore"), "base"),
    ]
    return {c.name: c for c in out}


# ---------------------------------------------------------------- running a case

def configured(case: Case, integrator: str = "rk4", dt=None,
               changes: dict | None = None, workdir=None) -> gd.Config:
    """The case's config under `integrator` with `changes`, at `dt` [s] (None: the
    kernel's automatic step; a callable: dt(cfg)), its measured drive written to
    `workdir`."""
    cfg = case.cfg.copy()
    cfg.run.integrator = integrator
    _set(cfg, changes or {})
    if case.signal is not None:
        import tempfile
        from pathlib import Path

        d = Path(workdir or tempfile.mkdtemp(prefix="autostep"))
        path = d / f"signal_{zlib.crc32(case.name.encode())}.csv"
        if not path.exists():
            t, a = case.signal
            path.write_text("time [s],acceleration [m/s^2]\n" + "\n".join(
                f"{ti:.12g},{ai:.17g}" for ti, ai in zip(t, a)) + "\n")
        cfg.excitation.signal_file = str(path)
    return pin(cfg, dt)


def pin(cfg: gd.Config, dt) -> gd.Config:
    """`cfg` at the step dt [s] (None: automatic; callable: dt(cfg)), the kernel's
    refusal of unstable steps lifted (the step is the measurement's, not a user's)."""
    if callable(dt):
        dt = dt(cfg)
    if dt is not None:
        cfg.run.dt = float(dt)
        cfg.run.allow_unstable_dt = True
    return cfg


def run(case: Case, integrator: str = "rk4", dt=None,
        changes: dict | None = None, workdir=None) -> list[gd.Result]:
    """The case's runs (one, or one a frequency of a stepped sine, each continuing the
    last's bed, each at its own step when dt is a callable), warnings silenced (the
    caller reads the closure)."""
    import warnings

    cfg = configured(case, integrator, dt, changes, workdir)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        state = case.start(cfg) if case.start is not None else None
        results = [gd.simulate(cfg, state, progress=False)]
        for f in case.frequencies:
            step = cfg.copy()
            step.excitation.frequency = f
            step.excitation.ramp_cycles = 0.0
            if callable(dt):
                step.run.dt = 0.0
                pin(step, dt)
            st = results[-1].final_state.copy()
            st.step = 0
            st.ledger = np.zeros_like(st.ledger)
            st.impulse = np.zeros_like(st.impulse)
            st.kick = None
            results.append(gd.simulate(step, st, progress=False))
    return results


def closure_of(results: list[gd.Result]) -> float:
    return max(closure(r) for r in results)


def shares(results: list[gd.Result]) -> dict:
    """Each dissipation entry's share of the ledger's total dissipation [-]."""
    keys = ("primary_damper", "normal_wall", "normal_granule", "friction_wall",
            "friction_granule")
    tot = {k: sum(float(r.energy[k][-1]) for r in results) for k in keys}
    d = sum(tot.values())
    return {k: v / d if d > 0 else 0.0 for k, v in tot.items()}


def time_scales(cfg: gd.Config, info: dict, v: float) -> dict:
    """The contacts' time scales [s] at impact speed v [m/s] (docs/model.md, Sects. 2-3):
    Hertz contact time, dashpot relaxation m_eff/c_eff, the tangential spring's period,
    the tanh law's relaxation at the impact's peak force; wall and pair, the shorter."""
    m = info["particle_mass"]
    sphere = cfg.granules.shape == "sphere"
    divisor = 3.5 if sphere else 3.0          # 1/m_t = divisor/m_eff (I = 2/5 or 1/2 m r^2)
    out = {}
    for where, m_eff in (("wall", m), ("granule", m / 2)):
        k = info[f"k_{where}"]
        c = info[f"c_{where}"]
        dmax = (1.25 * m_eff * v * v / k) ** 0.4
        t_c = contact_time(k, m_eff, v)
        c_eff = c * dmax ** 0.25 if cfg.contact.damping_law == "hertz" else c
        kt = info[f"kt_{where}"]
        mu = cfg.contact.mu_wall if where == "wall" else cfg.contact.mu_granule
        row = {"t_c": t_c, "dashpot": m_eff / c_eff if c_eff > 0 else math.inf,
               "delta_max": dmax, "F_peak": k * dmax ** 1.5}
        row["spring"] = (2 * np.pi / math.sqrt(kt * divisor / m_eff)
                         if cfg.contact.friction_law in ("history", "linear_history") and kt > 0
                         else math.inf)
        row["tanh"] = (cfg.contact.slip_velocity * m_eff / (mu * row["F_peak"] * divisor)
                       if cfg.contact.friction_law == "regularized" and mu > 0 else math.inf)
        out[where] = row
    return out
