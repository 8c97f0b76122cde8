"""The same bed in LAMMPS: input writer, runner and reader (SI units).

A granudamp case with ``excitation.drive = 'container'`` (horizontal) is written
as a LAMMPS input that models the same physics with LAMMPS's own code:

* 2-D discs (``dimension 2``, ``atom_style sphere``, ``fix nve/sphere disc``:
  I = m r^2/2), the mass set per granule to granudamp's m_p = rho pi r^2 L;
* ``pair_style granular``: ``hertz`` with k_n = k / sqrt(R_eff), so that
  k_n sqrt(R_eff) is granudamp's k (R_eff = r/2 for a pair, r at a wall),
  ``damping velocity`` with granudamp's c, ``tangential linear_history`` with
  granudamp's k_t and x_gamma,t = c_t / c, the same mu, ``limit_damping``
  (no tension); granudamp's ``normal_law = 'hooke'`` as ``hooke`` with k_n = k [N/m],
  its ``friction_law = 'mindlin'`` as ``tangential mindlin`` with 8 G* [Pa] and
  x_gamma,t = ``contact.tangential_damping_factor``;
* the container as fixed ``fix wall/gran granular`` walls (x = 0, x = width,
  y = 0) with the wall constants, and its motion as the pseudo-force
  -m a_c(t) on every granule in the container's frame (``fix addforce``), with
  exactly granudamp's ramped a_c(t);
* gravity (``fix gravity``).

The work of the pseudo-force, P = -a_c(t) M v_cm,x, is averaged over every
step of each drive cycle (``fix ave/time``): the energy put in per cycle, which
in steady state is the energy the bed dissipates per cycle.

`write_lammps_wiggle_case` writes the same bed as a LAMMPS user would drive it:
the container's walls moved by ``fix wall/gran ... wiggle x A T`` (LAMMPS moves
a wiggled wall by A (1 - cos w t) from rest: the side walls move, the floor
keeps its place and slides at the walls' velocity A w sin w t), nothing else
evaluated at every step, thermo once a cycle.  Its energy is measured in a
separate run of the same input (``energy=True``), which adds the wall power;
the timed run (``energy=False``) follows the same trajectory to the last bit.

`write_lammps_sphere_case` writes granudamp's 3-D bed (``granules.shape =
'sphere'``, a box) the same way: ``dimension 3``, ``fix nve/sphere`` (I = 2/5 m r^2),
each sphere's diameter and mass from granudamp's (`SphereBed`), and the box's six
planes (``xplane 0 width``, ``yplane 0 lid`` or ``NULL`` for an open top,
``zplane 0 depth``) moved by the same ``wiggle x A T``: the side walls move, the
floor, lid and the two walls normal to z slide at v_c.  The same pair law and
wall law as in 2-D (docs/model.md, Sects. 2 and 3): Hertz with k_n = k /
sqrt(R_eff), ``damping velocity`` with c, ``tangential linear_history``.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["lammps_executable", "write_lammps_case", "write_lammps_wiggle_case", "run_lammps",
           "SphereBed", "write_lammps_sphere_case",
           "read_cycle_energy", "read_timing", "read_last_thermo", "lammps_coefficients", "TIMING_SECTIONS"]

TIMING_SECTIONS = ("Pair", "Neigh", "Comm", "Output", "Modify", "Other")


def lammps_executable() -> str | None:
    """The LAMMPS binary (Debian package `lammps`: lmp), or None."""
    for name in ("lmp", "lmp_serial", "lmp_mpi"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _shear_star(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """Mindlin's effective shear modulus, 1/G* = (2 - nu1)/G1 + (2 - nu2)/G2 [Pa]."""
    return 1.0 / sum(2 * (2 - nu) * (1 + nu) / e for e, nu in ((e1, nu1), (e2, nu2)))


def lammps_coefficients(cfg, info) -> dict:
    """LAMMPS pair and wall coefficients for granudamp's contact constants: the normal
    law ('hertz': k_n = k/sqrt(R_eff) [Pa]; 'hooke': k_n = k [N/m]) and the friction law
    ('history', 'linear_history': LAMMPS's linear_history with k_t [N/m] and x_t = c_t/c;
    'mindlin': LAMMPS's mindlin with k_t = 8 G* [Pa], LAMMPS multiplying it by the contact
    radius sqrt(R_eff delta), and x_t = contact.tangential_damping_factor)."""
    if cfg.contact.damping_law != "linear":
        raise ValueError("the LAMMPS comparison uses damping_law = 'linear' "
                         "(LAMMPS's `damping velocity`)")
    normal = getattr(cfg.contact, "normal_law", "hertz")
    friction = cfg.contact.friction_law
    if friction not in ("linear_history", "history", "mindlin"):
        raise ValueError("the LAMMPS comparison needs a history friction law")
    if getattr(cfg.granules, "radius_distribution", "mono") != "mono":
        raise ValueError(f"granules.radius_distribution = '{cfg.granules.radius_distribution}': "
                         "the LAMMPS comparison maps one pair constant c onto LAMMPS's "
                         "(allowed: 'mono')")
    r = cfg.granules.radius
    g, w = cfg.granules, cfg.container
    out = {}
    for kind, r_eff, mu, other in (("granule", r / 2, cfg.contact.mu_granule, g),
                                   ("wall", r, cfg.contact.mu_wall, w)):
        k, c, kt, ct = (info[f"k_{kind}"], info[f"c_{kind}"], info[f"kt_{kind}"],
                        info[f"ct_{kind}"])
        kn = k if normal == "hooke" else k / math.sqrt(r_eff)
        if friction == "mindlin":
            kt = 8 * _shear_star(g.youngs_modulus, g.poisson_ratio, other.youngs_modulus,
                                 other.poisson_ratio)
            xt = cfg.contact.tangential_damping_factor
        else:
            xt = ct / c if c > 0 else 0.0
        out[kind] = {"normal": "hooke" if normal == "hooke" else "hertz", "kn": kn, "eta": c,
                     "tangential": "mindlin" if friction == "mindlin" else "linear_history",
                     "kt": kt, "xt": xt, "mu": mu}
    return out


def _model(c: dict) -> str:
    return (f"{c.get('normal', 'hertz')} {c['kn']:.17g} {c['eta']:.17g} tangential "
            f"{c.get('tangential', 'linear_history')} {c['kt']:.17g} {c['xt']:.17g} "
            f"{c['mu']:.17g} damping velocity limit_damping")


def _acceleration_variables(cfg, info) -> str:
    """LAMMPS variables for a_c(t) = d^2/dt^2 [-(a/w^2) R(t) sin(w t)], with the quintic
    ramp R of gd_forces (tau = t/t_ramp, held at 1 after the ramp)."""
    a, w, tr = cfg.excitation.acceleration, info["omega"], info["ramp_time"]
    x0 = a / w**2
    if tr <= 0:
        return f'variable ac equal "{a:.17g}*sin({w:.17g}*time)"\n'
    return (f'variable tau equal "(time<{tr:.17g})*time/{tr:.17g}+(time>={tr:.17g})"\n'
            'variable R equal "v_tau^3*(10-15*v_tau+6*v_tau^2)"\n'
            f'variable R1 equal "30*v_tau^2*(1-v_tau)^2/{tr:.17g}"\n'
            f'variable R2 equal "60*v_tau*(1-v_tau)*(1-2*v_tau)/{tr:.17g}^2"\n'
            f'variable ac equal "-{x0:.17g}*(v_R2*sin({w:.17g}*time)'
            f'+2*v_R1*{w:.17g}*cos({w:.17g}*time)-v_R*{w:.17g}^2*sin({w:.17g}*time))"\n')


def _write_data(cfg, info, state, d: Path) -> None:
    """bed.data: the granules of `state` (positions, velocities, spins) in `d`."""
    d.mkdir(parents=True, exist_ok=True)
    r, width = cfg.granules.radius, cfg.container.width
    n = state.n
    top = float(np.max(state.z_v)) + 0.5
    lines = ["granudamp bed (SI units)", "", f"{n} atoms", "1 atom types", "",
             f"{-2 * r:.17g} {width + 2 * r:.17g} xlo xhi",
             f"{-2 * r:.17g} {top:.17g} ylo yhi", f"{-r:.17g} {r:.17g} zlo zhi", "",
             "Atoms # sphere", ""]
    density = info["particle_mass"] / (4.0 / 3.0 * math.pi * r**3)   # overwritten by `set mass`
    for i in range(n):
        lines.append(f"{i + 1} 1 {2 * r:.17g} {density:.17g} {state.z_h[i]:.17g} "
                     f"{state.z_v[i]:.17g} 0.0")
    lines += ["", "Velocities", ""]
    for i in range(n):
        lines.append(f"{i + 1} {state.v_h[i]:.17g} {state.v_v[i]:.17g} 0.0 0.0 0.0 "
                     f"{state.omega[i]:.17g}")
    (d / "bed.data").write_text("\n".join(lines) + "\n")


def _bed_header(cfg, info, co: dict, *, atom_map: bool = False, dimension: int = 2) -> str:
    """The lines every input opens with: the box (2-D: discs of one radius and mass set
    here; 3-D: each sphere's diameter and density in bed.data), the bed of bed.data, the
    neighbour list and the granular pair style.  On several MPI ranks the box is cut
    across, never along the vertical (y): the bed lies on the floor, and LAMMPS's own
    choice cuts the longest side, which leaves the empty space above it to a rank."""
    r = cfg.granules.radius
    if dimension == 3:
        return f"""units si
dimension 3
atom_style sphere
boundary f f f
processors * 1 *
comm_modify vel yes
read_data bed.data
neighbor {0.2 * r:.17g} bin
neigh_modify every 1 delay 0 check yes
pair_style granular
pair_coeff * * {_model(co['granule'])}
"""
    return ("units si\ndimension 2\natom_style sphere\nboundary f f p\nprocessors * 1 1\n"
            + ("atom_modify map array\n" if atom_map else "")
            + f"""comm_modify vel yes
read_data bed.data
set atom * diameter {2 * r:.17g}
set atom * mass {info['particle_mass']:.17g}
neighbor {0.2 * r:.17g} bin
neigh_modify every 1 delay 0 check yes
pair_style granular
pair_coeff * * {_model(co['granule'])}
""")


def write_lammps_case(cfg, info, state, directory: Path, cycles: int, steps_per_cycle: int,
                      log_every: int | None = None) -> Path:
    """Write bed.data and in.bed for `cycles` drive cycles from granudamp `state`."""
    _check_container_drive(cfg)
    d = Path(directory)
    _write_data(cfg, info, state, d)
    width = cfg.container.width
    co = lammps_coefficients(cfg, info)
    T = 2 * math.pi / info["omega"]
    dt = T / steps_per_cycle
    script = f"""# written by granudamp validation/lammps (SI units)
{_bed_header(cfg, info, co, atom_map=True)}fix wallx all wall/gran granular {_model(co['wall'])} xplane 0.0 {width:.17g}
fix wally all wall/gran granular {_model(co['wall'])} yplane 0.0 NULL
fix grav all gravity {cfg.run.gravity:.17g} vector 0 -1 0
{_acceleration_variables(cfg, info)}variable fx atom -mass*v_ac
fix drive all addforce v_fx 0.0 0.0
fix integrate all nve/sphere disc
fix plane all enforce2d
variable P equal -v_ac*mass(all)*vcm(all,x)
fix work all ave/time 1 {steps_per_cycle} {steps_per_cycle} v_P file power.txt
timestep {dt:.17g}
thermo {log_every or steps_per_cycle}
thermo_style custom step time ke v_P
run {cycles * steps_per_cycle}
"""
    (d / "in.bed").write_text(script)
    return d / "in.bed"


def write_lammps_wiggle_case(cfg, info, state, directory: Path, cycles: int,
                             steps_per_cycle: int, energy: bool = False) -> Path:
    """Write bed.data and in.bed for `cycles` drive cycles from granudamp `state`, the
    container's walls moved by ``wiggle``: as a LAMMPS user drives a container.

    The walls move by x_c(t) = A (1 - cos w t) with A = acceleration / w^2 (the
    amplitude of the case's container), from rest, without a ramp: the side walls
    move, the floor slides at v_c = A w sin w t.  Thermo once a cycle.  With
    `energy`, the walls' power on the bed is averaged over each cycle into
    power.txt (read_cycle_energy): the walls' horizontal force on the bed is
    M dv_cm,x/dt (pair forces cancel, gravity is vertical), and v_c is 0 at every
    cycle's start, so the walls' work over a cycle is that of -a_c M v_cm,x,
    a_c = A w^2 cos w t; its reductions cost at every step, so the timed run is
    the one without it (the same trajectory: no variable acts on the granules).
    """
    _check_container_drive(cfg)
    d = Path(directory)
    _write_data(cfg, info, state, d)
    co = lammps_coefficients(cfg, info)
    planes = (("x", "0.0", f"{cfg.container.width:.17g}"), ("y", "0.0", "NULL"))
    body = _wiggle_body(cfg, info, co, planes, state.n * info["particle_mass"], cycles,
                        steps_per_cycle, energy,
                        "fix integrate all nve/sphere disc\nfix plane all enforce2d\n")
    script = ("# written by granudamp validation/lammps (SI units): walls moved by wiggle\n"
              + _bed_header(cfg, info, co) + body)
    (d / "in.bed").write_text(script)
    return d / "in.bed"


def _check_container_drive(cfg) -> None:
    if cfg.excitation.drive != "container" or cfg.primary.direction != "horizontal":
        raise ValueError("the LAMMPS comparison is for drive = 'container', horizontal")


def _wiggle_body(cfg, info, co: dict, planes, mass: float, cycles: float, steps_per_cycle: int,
                 energy: bool, integrate: str, thermo: str = "ke") -> str:
    """The lines after the header of a wiggle input: the walls (one fix per axis of
    `planes`, (axis, lo, hi)) moved by ``wiggle x A T``, gravity, `integrate`, the walls'
    power on the bed of `mass` [kg] with `energy`, the step and thermo once a cycle
    (step, time and `thermo`)."""
    w = info["omega"]
    T = 2 * math.pi / w
    amp = cfg.excitation.acceleration / w**2
    dt = T / steps_per_cycle
    wiggle = f"wiggle x {amp:.17g} {T:.17g}"
    walls = "".join(f"fix wall{axis} all wall/gran granular {_model(co['wall'])} "
                    f"{axis}plane {lo} {hi} {wiggle}\n" for axis, lo, hi in planes)
    power = (f'variable P equal "-{amp * w**2:.17g}*cos({w:.17g}*time)*{mass:.17g}'
             '*vcm(all,x)"\n'
             f"fix work all ave/time 1 {steps_per_cycle} {steps_per_cycle} v_P file power.txt\n"
             if energy else "")
    return f"""{walls}fix grav all gravity {cfg.run.gravity:.17g} vector 0 -1 0
{integrate}{power}timestep {dt:.17g}
thermo {steps_per_cycle}
thermo_style custom step time {thermo}
thermo_modify format float %.17g
run {int(round(cycles * steps_per_cycle))}
"""


@dataclass
class SphereBed:
    """A bed of spheres as LAMMPS reads it (SI units, the container's frame at rest).

    Attributes
    ----------
    x : numpy.ndarray
        Centres (n, 3): horizontal, vertical, depth [m].
    v : numpy.ndarray
        Velocities (n, 3) [m/s].
    omega : numpy.ndarray
        Angular velocities (n, 3) about x, y, z [rad/s].
    radius : numpy.ndarray
        Radii (n,) [m].
    mass : numpy.ndarray
        Masses (n,) [kg].
    """

    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    radius: np.ndarray
    mass: np.ndarray

    @property
    def n(self) -> int:
        return len(self.radius)


def _box(cfg) -> tuple[float, float, float]:
    """(width, lid height (<= 0: open), depth) of a box [m]; depth 0 means the width."""
    depth = cfg.container.depth if cfg.container.depth > 0 else cfg.container.width
    return cfg.container.width, cfg.container.lid_height, depth


def _write_sphere_data(bed: SphereBed, box, amplitude: float, d: Path) -> None:
    """bed.data: the spheres of `bed` (diameter, density from the mass, positions,
    velocities, spins) in a LAMMPS box holding the container of extent `box` moved
    by up to 2 `amplitude` along x."""
    d.mkdir(parents=True, exist_ok=True)
    width, lid, depth = box
    margin = 2 * float(np.max(bed.radius))
    top = lid + margin if lid > 0 else float(np.max(bed.x[:, 1])) + 0.5
    density = bed.mass / (4.0 / 3.0 * math.pi * bed.radius**3)
    lines = ["granudamp bed of spheres (SI units)", "", f"{bed.n} atoms", "1 atom types", "",
             f"{-margin:.17g} {width + 2 * amplitude + margin:.17g} xlo xhi",
             f"{-margin:.17g} {top:.17g} ylo yhi",
             f"{-margin:.17g} {depth + margin:.17g} zlo zhi", "", "Atoms # sphere", ""]
    for i in range(bed.n):
        x, y, z = bed.x[i]
        lines.append(f"{i + 1} 1 {2 * bed.radius[i]:.17g} {density[i]:.17g} {x:.17g} {y:.17g} "
                     f"{z:.17g}")
    lines += ["", "Velocities", ""]
    for i in range(bed.n):
        lines.append(f"{i + 1} " + " ".join(f"{u:.17g}" for u in (*bed.v[i], *bed.omega[i])))
    (d / "bed.data").write_text("\n".join(lines) + "\n")


def write_lammps_sphere_case(cfg, info, bed: SphereBed, directory: Path, cycles: int,
                             steps_per_cycle: int, energy: bool = False) -> Path:
    """Write bed.data and in.bed for `cycles` drive cycles of granudamp's 3-D bed of
    spheres `bed` in its box, the box's six planes moved by ``wiggle``.

    As `write_lammps_wiggle_case` (the walls move by A (1 - cos w t) from rest, the
    walls' power per cycle into power.txt with `energy`), in 3-D: ``dimension 3``,
    ``fix nve/sphere`` (solid spheres, I = 2/5 m r^2), each sphere's diameter and
    mass in bed.data, one ``fix wall/gran`` per axis: ``xplane 0 width``, ``yplane 0
    lid`` (``NULL``: an open top) and ``zplane 0 depth``.  Thermo: step, time, the
    translational and the rotational kinetic energy [J] (``compute ke``,
    ``erotate/sphere``: summed over the spheres, unlike thermo's ``ke``, which LAMMPS
    derives from the temperature and so reads 0 for one sphere).
    """
    _check_container_drive(cfg)
    if getattr(cfg.granules, "shape", "cylinder") != "sphere":
        raise ValueError(f"granules.shape = '{getattr(cfg.granules, 'shape', 'cylinder')}': "
                         "write_lammps_sphere_case writes spheres (allowed: 'sphere'; "
                         "cylinders: write_lammps_wiggle_case)")
    if getattr(cfg.container, "shape", "box") != "box":
        raise ValueError(f"container.shape = '{cfg.container.shape}': LAMMPS's flat walls "
                         "make a box (allowed: 'box')")
    d = Path(directory)
    box = _box(cfg)
    amp = cfg.excitation.acceleration / info["omega"]**2
    _write_sphere_data(bed, box, amp, d)
    co = lammps_coefficients(cfg, info)
    width, lid, depth = box
    planes = (("x", "0.0", f"{width:.17g}"),
              ("y", "0.0", f"{lid:.17g}" if lid > 0 else "NULL"),
              ("z", "0.0", f"{depth:.17g}"))
    body = _wiggle_body(cfg, info, co, planes, float(np.sum(bed.mass)), cycles,
                        steps_per_cycle, energy,
                        "fix integrate all nve/sphere\ncompute translation all ke\n"
                        "compute rotation all erotate/sphere\n",
                        "c_translation c_rotation")
    script = ("# written by granudamp validation/lammps (SI units): spheres in a box, "
              "walls moved by wiggle\n" + _bed_header(cfg, info, co, dimension=3) + body)
    (d / "in.bed").write_text(script)
    return d / "in.bed"


def run_lammps(directory: Path, executable: str | None = None, ranks: int = 1) -> float:
    """Run in.bed in `directory` on `ranks` MPI ranks (mpirun, when more than one);
    returns LAMMPS's loop time [s] (wall)."""
    exe = executable or lammps_executable()
    if exe is None:
        raise FileNotFoundError("LAMMPS (lmp) is not installed: apt-get install lammps")
    d = Path(directory)
    cmd = [exe, "-in", "in.bed", "-log", "log.lammps", "-screen", "none"]
    env = None
    if ranks > 1:
        mpirun = shutil.which("mpirun")
        if mpirun is None:
            raise FileNotFoundError("mpirun is not installed: apt-get install openmpi-bin")
        cmd = [mpirun, "-np", str(ranks)] + cmd
        if os.geteuid() == 0:      # Open MPI refuses root unless told
            env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    proc = subprocess.run(cmd, cwd=d, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        tail = (d / "log.lammps").read_text()[-2000:] if (d / "log.lammps").exists() else ""
        raise RuntimeError(f"LAMMPS failed in {d}: {proc.stderr[-500:]}{tail}")
    for line in (d / "log.lammps").read_text().splitlines():
        if line.startswith("Loop time of"):
            return float(line.split()[3])
    raise RuntimeError(f"no loop time in {d / 'log.lammps'}")


def read_timing(directory: Path) -> dict:
    """LAMMPS's timing breakdown of the run in `directory` (log.lammps): the average
    time [s] of each section of TIMING_SECTIONS, 'Loop', the loop's wall time [s], and
    'CPU', the loop's CPU time [s] over all its processes (its wall time times LAMMPS's
    "% CPU use", an average over the MPI tasks and OpenMP threads it names)."""
    out = {}
    for line in (Path(directory) / "log.lammps").read_text().splitlines():
        if line.startswith("Loop time of"):
            out["Loop"] = float(line.split()[3])
        if "% CPU use with" in line:      # "99.9% CPU use with 2 MPI tasks x 1 OpenMP threads"
            words = line.split()
            tasks = int(words[words.index("MPI") - 1]) * int(words[words.index("OpenMP") - 1])
            out["CPU"] = out["Loop"] * float(line.split("%")[0]) / 100 * tasks
        cells = [c.strip() for c in line.split("|")]
        if len(cells) == 6 and cells[0] in TIMING_SECTIONS:
            out[cells[0]] = float(cells[2])
    missing = [k for k in ("Loop", "CPU") + TIMING_SECTIONS if k not in out]
    if missing:
        raise RuntimeError(f"no {', '.join(missing)} time in {Path(directory) / 'log.lammps'}")
    return out


def read_last_thermo(directory: Path) -> list[float]:
    """The last thermo line of the run in `directory` (log.lammps), as numbers."""
    rows, inside = [], False
    for line in (Path(directory) / "log.lammps").read_text().splitlines():
        if line.split()[:1] == ["Step"]:
            inside = True
        elif line.startswith("Loop time of"):
            inside = False
        elif inside and line.strip():
            rows.append(line)
    return [float(v) for v in rows[-1].split()]


def read_cycle_energy(directory: Path, period: float) -> np.ndarray:
    """Work put in per cycle [J]: the cycle means of P (power.txt) times the period."""
    rows = [line.split() for line in (Path(directory) / "power.txt").read_text().splitlines()
            if line.strip() and not line.startswith("#")]
    return np.array([float(r[1]) for r in rows]) * period
