"""The one configuration model of granudamp: namelist groups as dataclasses.

Every field has a default (together they are the built-in default case, the
paper's setting) and a unit.  A namelist is read by the Fortran reader of the
kernel (the one ``granudamp-solve`` uses), which returns every field in full;
the kernel also reads the text that :meth:`Config.to_namelist_text` writes.  So
the Python API and the standalone solver parse a case with the same code; range
checks (masses > 0, granules that fit, a stable ``dt``, the memory a run needs...)
are done there, once, and reach Python as :class:`ConfigError` with one sentence
naming the field.  A misspelt attribute (``cfg.granules.raduis = 0.01``) raises
too, naming the fields allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import io
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import f90nml

from . import kernel
from .errors import ConfigError

__all__ = ["Config", "ConfigError", "UnknownFieldError", "default_config", "field_reference",
           "reference_markdown", "ALLOWED", "allowed_text"]


class UnknownFieldError(ConfigError, AttributeError):
    """An attribute that is not a field of its namelist group (a typo, usually)."""


def _f(default: Any, unit: str, doc: str):
    return field(default=default, metadata={"unit": unit, "doc": doc})


class _Group:
    """A namelist group: its fields are its only attributes (a misspelt one raises).

    ``_aliases`` maps old field names to the current ones."""

    _aliases: dict = {}

    def __getattr__(self, name: str) -> Any:
        alias = type(self)._aliases.get(name)
        if alias is None:
            raise AttributeError(name)
        return getattr(self, alias)

    def __setattr__(self, name: str, value: Any) -> None:
        name = type(self)._aliases.get(name, name)
        allowed = [f.name for f in fields(self)]
        if name not in allowed:
            group = _GROUP_NAMES.get(type(self), type(self).__name__.lower())
            raise UnknownFieldError(f"unknown name '{name}' in namelist group &{group} "
                                    f"(allowed: {', '.join(allowed)})")
        object.__setattr__(self, name, value)


@dataclass
class Primary(_Group):
    """Primary system of the paper's Eq. 1: container mass on a spring and damper."""

    mass: float = _f(20.0, "kg", "M, mass of the primary system (the container)")
    stiffness: float = _f(7.1e5, "N/m", "K, spring between base and container (29.99 Hz empty)")
    damping: float = _f(37.7, "N s/m", "C, viscous damper between base and container (0.50 % empty)")
    direction: str = _f("horizontal", "-", "'horizontal': the container moves along x (paper); "
                        "'vertical': along y, gravity on M too (it rests at its static deflection)")


@dataclass
class Container(_Group):
    """Container (inner dimensions) and its wall material."""

    width: float = _f(0.201, "m", "l, inner width along x; must be >= 2*radius*columns; a "
                      "bore's diameter")
    lid_height: float = _f(0.0, "m", "h, height of the lid above the bottom; <= 0: open top")
    youngs_modulus: float = _f(206e9, "Pa", "E of the walls")
    poisson_ratio: float = _f(0.3, "-", "nu of the walls")
    shape: str = _f("box", "-", "'box' (walls at x = 0, width; spheres also z = 0, depth) or "
                    "'bore' (a vertical cylindrical hole of diameter width; spheres only)")
    depth: float = _f(0.0, "m", "extent of a box of spheres along z; 0: equal to width "
                      "(cylinders: 0, their length is granules.length)")


@dataclass
class Granules(_Group):
    """Solid cylinders (axis along z, the paper's) or spheres, of one radius or a spread
    of radii, starting on the paper's square grid (or another layout)."""

    number: int = _f(-1, "-", "n; < 0: round(total_mass/m_p)")
    total_mass: float = _f(5.0, "kg", "m, total granular mass (used when number < 0)")
    radius: float = _f(0.005, "m", "r")
    length: float = _f(0.05, "m", "L, axial length (container depth)")
    density: float = _f(7850.0, "kg/m^3", "rho; m_p = rho*pi*r^2*L")
    youngs_modulus: float = _f(206e9, "Pa", "E of the granules")
    poisson_ratio: float = _f(0.3, "-", "nu of the granules")
    columns: int = _f(20, "-", "q, granules per row; rows fill from the bottom")
    layout: str = _f("grid", "-", "starting bed: 'grid' (the paper's square grid), 'hex' "
                     "(rows sqrt(3) r apart, every other one shifted by r) or 'random' (no "
                     "overlap, a box filled to 35 %, from seed); settling makes each a bed")
    seed: int = _f(1, "-", "seed of layout = 'random' and of the radii (the same seed, the "
                   "same bed)")
    shape: str = _f("cylinder", "-", "'cylinder' (2-D: discs of length L in the x-y plane, the "
                    "paper's) or 'sphere' (3-D: m_p = rho*4/3*pi*r^3, I = 2/5 m_p r^2)")
    radius_distribution: str = _f("mono", "-", "'mono' (every radius r), 'uniform' (r*(1 +- "
                                  "radius_spread)) or 'lognormal' (mean r, sigma of ln r = "
                                  "radius_spread, cut at 3 sigma); radii drawn from seed")
    radius_spread: float = _f(0.0, "-", "width of the radius distribution: 'uniform' in [0, 1), "
                              "'lognormal' in [0, 1]; 'mono': 0")


@dataclass
class Contact(_Group):
    """Hertz springs and dampers, Coulomb friction (docs/model.md, Sects. 2 and 3)."""

    damping_law: str = _f("linear", "-", "'linear' (paper: F = k d^1.5 + c dd) or 'hertz' (Tsuji: c ~ d^0.25)")
    c_wall: float = _f(-1.0, "N s/m", "linear law: granule-wall c; < 0: from restitution_wall")
    c_granule: float = _f(-1.0, "N s/m", "linear law: granule-granule c; < 0: from restitution_granule")
    restitution_wall: float = _f(0.6, "-", "e granule-wall (linear law: at reference_velocity)")
    restitution_granule: float = _f(0.6, "-", "e granule-granule (linear law: at reference_velocity)")
    k_wall: float = _f(0.0, "N/m^1.5", "k_a; 0: (4/3) E_eff sqrt(r)")
    k_granule: float = _f(0.0, "N/m^1.5", "k_b; 0: (4/3) E_eff sqrt(r/2)")
    mu_wall: float = _f(0.3, "-", "mu_a, granule-wall friction coefficient")
    mu_granule: float = _f(0.3, "-", "mu_b, granule-granule friction coefficient")
    friction_law: str = _f("history", "-", "'history' (Cundall-Strack spring capped at mu F_n), 'linear_history' (LAMMPS: spring + dashpot capped), 'sgn' (paper) or 'regularized' (tanh)")
    no_tension: bool = _f(True, "-", "F_n = max(F_n, 0): a contact pushes, never pulls")
    reference_velocity: float = _f(0.1, "m/s", "impact speed at which e fixes a linear c; floor of the dt impact speed")
    slip_velocity: float = _f(2e-4, "m/s", "slip scale of friction_law = 'regularized'")
    tangential_stiffness_ratio: float = _f(0.2857142857142857, "-", "'history': k_t / (tangent normal stiffness at a reference_velocity impact)")


@dataclass
class Excitation(_Group):
    """The drive: acceleration a sin(w t) of the base (paper: 1.0 m/s^2) or of the container.

    ``base_acceleration`` is accepted as the old name of ``acceleration`` (in
    namelists, ``Config.set`` and as an attribute).
    """

    drive: str = _f("base", "-", "'base': the base under the primary moves (paper Eq. 1); "
                    "'container': the container follows x_c = -(a/w^2) R(t) sin(w t), M, K, C unused")
    acceleration: float = _f(1.0, "m/s^2", "a, amplitude of the driven part's acceleration "
                             "(base or container); old name base_acceleration")
    frequency: float = _f(0.0, "Hz", "excitation frequency; 0: natural frequency with rigid granules")
    ramp_cycles: float = _f(5.0, "-", "cycles of smooth (quintic) amplitude ramp at the start")
    signal_file: str = _f("", "-", "CSV of a measured acceleration of the driven part (t [s], "
                          "a [m/s^2]; header optional; comma or whitespace; uniformly sampled) "
                          "replacing the sine and its ramp; frequency still sets the analysis")

    _aliases = {"base_acceleration": "acceleration"}


@dataclass
class Run(_Group):
    """Integration and sampling."""

    dt: float = _f(0.0, "s", "time step; 0: Hertz contact time / 11 under RK4, the coarsest "
                   "step whose xi, m_eq and E_d agree with the finest and whose ledger closes "
                   "to 1e-3 (benchmarks/bench_timestep.py), / 22 under Verlet, whose ledger "
                   "closes to 1e-3 there; refused above the stable step (t_c/3, or a lower "
                   "relaxation limit)")
    cycles: int = _f(120, "-", "excitation cycles to run (after settling); with a precision, "
                     "the least")
    duration: float = _f(0.0, "s", "> 0: run this long instead of `cycles` (the last sample "
                         "is at the end)")
    settle_time: float = _f(0.2, "s", "longest settling under gravity before excitation; 0: none")
    output_every: int = _f(0, "-", "RK4 steps per sample; 0: about 100 samples per cycle "
                           "(or per run, if shorter)")
    topology: str = _f("general", "-", "'general': all pairs (Verlet list); 'lattice': grid neighbours only (the paper)")
    gravity: float = _f(9.81, "m/s^2", "g")
    allow_unstable_dt: bool = _f(False, "-", "accept run.dt above the stable step, to measure "
                                 "where a bed blows up (benchmarks/bench_timestep.py); such a "
                                 "run may stop with a blow-up or a diverged ledger")
    integrator: str = _f("rk4", "-", "'rk4': classical Runge-Kutta (the paper); 'verlet': "
                         "velocity Verlet as LAMMPS (fix nve/sphere disc, histories advanced "
                         "and capped in the force evaluation)")


@dataclass
class Output(_Group):
    """Where granudamp-solve writes its result."""

    file: str = _f("granudamp_run.h5", "-", "HDF5 result file of granudamp-solve")
    granule_every: int = _f(-1, "-", "granule snapshots (for viewers and animations) every N "
                            "samples, the series keep every sample; < 0: about 8 a cycle "
                            "(every 13th sample at the automatic sampling); 0: none")


_SECTIONS = {
    "primary": Primary,
    "container": Container,
    "granules": Granules,
    "contact": Contact,
    "excitation": Excitation,
    "run": Run,
    "output": Output,
}
_GROUP_NAMES = {cls: name for name, cls in _SECTIONS.items()}


@dataclass
class Config(_Group):
    """A complete granudamp case.  Sections as attributes: ``cfg.primary.mass``.

    Every field, with its default and unit, is listed in the namelist reference of
    the documentation (generated from this module's field table).

    Attributes
    ----------
    primary : Primary
        ``&primary``: M, K, C and the direction of the primary system.
    container : Container
        ``&container``: inner width, lid and wall material.
    granules : Granules
        ``&granules``: number or total mass, size, material, starting layout.
    contact : Contact
        ``&contact``: contact stiffness, damping and friction laws.
    excitation : Excitation
        ``&excitation``: drive, acceleration, frequency, ramp, measured signal.
    run : Run
        ``&run``: time step, length, settling, sampling, contact search, gravity.
    output : Output
        ``&output``: result file of granudamp-solve, granule snapshot interval.
    """

    primary: Primary = field(default_factory=Primary)
    container: Container = field(default_factory=Container)
    granules: Granules = field(default_factory=Granules)
    contact: Contact = field(default_factory=Contact)
    excitation: Excitation = field(default_factory=Excitation)
    run: Run = field(default_factory=Run)
    output: Output = field(default_factory=Output)

    # ------------------------------------------------------------ build
    @classmethod
    def from_dict(cls, data: dict) -> "Config":
        """Build from ``{group: {name: value}}``; unknown names raise ConfigError."""
        cfg = cls()
        for group, values in data.items():
            for name, value in (values or {}).items():
                cfg.set(f"{group}.{name}", value)
        return cfg

    @classmethod
    def from_namelist_text(cls, text: str) -> "Config":
        """Read namelist text with the kernel's Fortran reader (as granudamp-solve does)."""
        if "\x00" in text:
            raise ConfigError("the text holds NUL bytes: a namelist is plain text")
        full = kernel.echo(text)            # every field, as the Fortran reader sees them
        data = {group: dict(values) for group, values in f90nml.reads(full).items()}
        return cls.from_dict(data)

    @classmethod
    def from_namelist(cls, path: str | Path) -> "Config":
        """Read a namelist file (the format of ``granudamp-solve``)."""
        path = Path(path)
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise ConfigError(f"cannot read the namelist file {path}: {exc.strerror}") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ConfigError(f"{path}: not a text file (byte {exc.start} is not UTF-8): "
                              "a namelist is plain text") from None
        try:
            return cls.from_namelist_text(text)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None

    # ------------------------------------------------------------ edit
    def set(self, key: str, value: Any) -> "Config":
        """Set ``section.field`` in place (value may be a string, as from the CLI)."""
        section, name = _split_key(key)
        sec = getattr(self, section)
        ftype = {f.name: f.type for f in fields(sec)}[name]
        setattr(sec, name, _coerce(key, value, ftype))
        return self

    def get(self, key: str) -> Any:
        section, name = _split_key(key)
        return getattr(getattr(self, section), name)

    def replace(self, **changes: Any) -> "Config":
        """A copy with changes, keys ``section__field`` or ``{"section.field": v}``."""
        new = self.copy()
        for key, value in changes.items():
            new.set(key.replace("__", "."), value)
        return new

    def copy(self) -> "Config":
        return copy.deepcopy(self)

    def to_dict(self) -> dict:
        return {s: dataclasses.asdict(getattr(self, s)) for s in _SECTIONS}

    # ------------------------------------------------------------ write
    def to_namelist_text(self) -> str:
        """Every field, floats in round-trip precision (the kernel's input)."""
        nml = f90nml.Namelist()
        for s in _SECTIONS:
            nml[s] = f90nml.Namelist(dataclasses.asdict(getattr(self, s)))
        buf = io.StringIO()
        nml.write(buf, sort=False)
        return buf.getvalue()

    def to_namelist(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(self.to_namelist_text(), encoding="utf-8")
        return path

    # ------------------------------------------------------------ check
    def validate(self) -> dict:
        """Check every range in the kernel; returns the derived model quantities."""
        return kernel.prepare(self.to_namelist_text())

    def plan(self) -> str:
        """One line: granules, steps, samples, memory and estimated wall time of this run."""
        return kernel.plan(self.to_namelist_text())


def _split_key(key: str) -> tuple[str, str]:
    parts = key.strip().lower().split(".")
    if len(parts) != 2:
        raise ConfigError(f"'{key}' is not a field: write section.field, e.g. run.cycles")
    section, name = parts
    if section in _SECTIONS:
        name = _SECTIONS[section]._aliases.get(name, name)
    if section not in _SECTIONS:
        raise ConfigError(
            f"unknown namelist group &{section} (allowed: {', '.join('&' + s for s in _SECTIONS)})"
        )
    allowed = [f.name for f in fields(_SECTIONS[section])]
    if name not in allowed:
        raise ConfigError(
            f"unknown name '{name}' in namelist group &{section} (allowed: {', '.join(allowed)})"
        )
    return section, name


_INT_MAX = 2**31 - 1


def _coerce(key: str, value: Any, ftype: Any) -> Any:
    ftype = {"float": float, "int": int, "str": str, "bool": bool}.get(ftype, ftype)
    if ftype is bool:
        if isinstance(value, str):
            v = value.strip().lower().strip(".")
            if v in ("t", "true", "1", "yes", "on"):
                return True
            if v in ("f", "false", "0", "no", "off"):
                return False
            raise ConfigError(f"{key} = {value!r} is not allowed: it must be true or false")
        return bool(value)
    if ftype is int:
        try:
            f = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{key} = {value!r} is not allowed: it must be an integer") from None
        if not f.is_integer():
            raise ConfigError(f"{key} = {value!r} is not allowed: it must be an integer")
        if abs(f) > _INT_MAX:        # the kernel's integers are 32-bit
            raise ConfigError(f"{key} = {value!r} is not allowed: it must be an integer of "
                              f"magnitude at most {_INT_MAX}")
        return int(f)
    if ftype is float:
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{key} = {value!r} is not allowed: it must be a number") from None
    return str(value).strip()  # Fortran pads strings with blanks


def default_config(total_mass: float = 5.0) -> Config:
    """The built-in default case (the paper's setting), with ``total_mass`` [kg] of granules.

    A small-amplitude primary system with a relatively high natural frequency:
    M = 20 kg, K = 7.1e5 N/m (29.99 Hz empty), C = 37.7 N s/m (0.50 % bare
    damping); steel cylinders r = 5 mm, L = 50 mm in 20 columns, a container
    1 mm wider than 20 diameters, open top; mu = 0.3, e = 0.6; base acceleration
    1.0 m/s^2 at the natural frequency of the system with the granules rigid.
    See ``cases/paper_sweep.nml`` for the reasons, field by field.
    """
    cfg = Config()
    cfg.granules.total_mass = float(total_mass)
    cfg.granules.number = -1
    return cfg


#: The values the kernel allows for each field (``gd_params`` checks them when a run is
#: prepared): ``(range, note)``.  The range is one of ``"> 0"``, ``">= 0"``,
#: ``"finite"``, ``"[0, 0.5)"``, ``"(0, 1]"``, ``"integer"``, ``"integer >= 0"``,
#: ``"integer >= 1"``, ``"logical"``, ``"path"`` or the choices ``"'a', 'b'"``; the
#: note adds what depends on other fields.  A test probes the kernel at every bound.
ALLOWED: dict[str, tuple[str, str]] = {
    "primary.mass": ("> 0", ""),
    "primary.stiffness": ("> 0", ""),
    "primary.damping": (">= 0", ""),
    "primary.direction": ("'horizontal', 'vertical'", ""),
    "container.width": ("> 0", ">= 2 radius columns (a row must fit)"),
    "container.lid_height": ("finite", "<= 0: open top; else above the starting bed"),
    "container.youngs_modulus": ("> 0", ""),
    "container.poisson_ratio": ("[0, 0.5)", ""),
    "container.shape": ("'box', 'bore'", "'bore' needs granules.shape = 'sphere'"),
    "container.depth": (">= 0", "0: equal to width; cylinders need 0"),
    "granules.number": ("integer", "< 0: from total_mass"),
    "granules.total_mass": (">= 0", "used when number < 0"),
    "granules.radius": ("> 0", ""),
    "granules.length": ("> 0", ""),
    "granules.density": ("> 0", ""),
    "granules.youngs_modulus": ("> 0", ""),
    "granules.poisson_ratio": ("[0, 0.5)", ""),
    "granules.columns": ("integer >= 1", ""),
    "granules.layout": ("'grid', 'hex', 'random'", "run.topology = 'lattice' needs 'grid'"),
    "granules.seed": ("integer", ""),
    "granules.shape": ("'cylinder', 'sphere'", "spheres need run.topology = 'general'"),
    "granules.radius_distribution": ("'mono', 'uniform', 'lognormal'",
                                     "not 'mono': run.topology = 'general'"),
    "granules.radius_spread": ("[0, 1)", "'mono': 0; 'lognormal': [0, 1]"),
    "contact.damping_law": ("'linear', 'hertz'", ""),
    "contact.c_wall": ("finite", "< 0: from restitution_wall; must be < 0 with 'hertz'"),
    "contact.c_granule": ("finite", "< 0: from restitution_granule; must be < 0 with 'hertz'"),
    "contact.restitution_wall": ("(0, 1]", ""),
    "contact.restitution_granule": ("(0, 1]", ""),
    "contact.k_wall": (">= 0", "0: Hertz"),
    "contact.k_granule": (">= 0", "0: Hertz"),
    "contact.mu_wall": (">= 0", ""),
    "contact.mu_granule": (">= 0", ""),
    "contact.friction_law": ("'history', 'linear_history', 'sgn', 'regularized'", ""),
    "contact.no_tension": ("logical", ""),
    "contact.reference_velocity": ("> 0", ""),
    "contact.slip_velocity": ("> 0", ""),
    "contact.tangential_stiffness_ratio": ("> 0", ""),
    "excitation.drive": ("'base', 'container'", ""),
    "excitation.acceleration": (">= 0", ""),
    "excitation.frequency": (">= 0", "0: natural frequency"),
    "excitation.ramp_cycles": (">= 0", ""),
    "excitation.signal_file": ("path", "'': the sine"),
    "run.dt": (">= 0", "0: automatic; at most the stable step"),
    "run.allow_unstable_dt": ("logical", ""),
    "run.cycles": ("integer >= 1", "when duration is 0"),
    "run.duration": (">= 0", "0: use cycles"),
    "run.settle_time": (">= 0", ""),
    "run.output_every": ("integer >= 0", "0: automatic"),
    "run.topology": ("'general', 'lattice'", ""),
    "run.integrator": ("'rk4', 'verlet'", ""),
    "run.gravity": (">= 0", ""),
    "output.file": ("path", ""),
    "output.granule_every": ("integer", "< 0: about 8 snapshots a cycle; 0: none"),
}


def allowed_text(key: str) -> str:
    """What the kernel allows for ``section.field``, in words (``"> 0"``, choices...)."""
    rng, note = ALLOWED.get(key, ("", ""))
    return f"{rng}; {note}" if rng and note else rng or note


def field_reference() -> list[tuple[str, str, Any, str, str]]:
    """(group, name, default, unit, meaning) for every field, for docs and checks."""
    rows = []
    for s, cls in _SECTIONS.items():
        for f in fields(cls):
            rows.append((s, f.name, f.default, f.metadata["unit"], f.metadata["doc"]))
    return rows


def reference_markdown() -> str:
    """The documentation's namelist reference: one table per group, from the fields themselves."""
    out = []
    for s, cls in _SECTIONS.items():
        out += [f"**&{s}**", "", "| field | default | unit | allowed | meaning |",
                "|---|---|---|---|---|"]
        for f in fields(cls):
            d = f.default
            shown = f"'{d}'" if isinstance(d, str) else (
                (".true." if d else ".false.") if isinstance(d, bool) else f"{d:g}")
            doc = f.metadata["doc"].replace("*", r"\*").replace("|", r"\|")   # Markdown
            out.append(f"| `{f.name}` | `{shown}` | {f.metadata['unit']} | "
                       f"{allowed_text(f'{s}.{f.name}')} | {doc} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"
