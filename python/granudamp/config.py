"""The one configuration model of granudamp: namelist groups as dataclasses.

Every field has a default (together they are the built-in default case, the
paper's setting), a unit, its allowed values and a meaning, all of them the
kernel's: each field is declared and described by the part of the Fortran kernel
that reads it (a contact law, the container, the stepper...), and the groups here
are made from those descriptions when the package is imported.  A namelist is read
by the Fortran reader of the kernel (the one ``granudamp-solve`` uses), which
returns every field in full; the kernel also reads the text that
:meth:`Config.to_namelist_text` writes.  So the Python API and the standalone
solver parse a case with the same code; range checks (masses > 0, granules that
fit, a stable ``dt``, the memory a run needs...) are done there, once, and reach
Python as :class:`ConfigError` with one sentence naming the field.  A misspelt
attribute (``cfg.granules.raduis = 0.01``) raises too, naming the fields allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import io
import warnings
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


#: The groups of a case, with what each holds (their fields are the kernel's: below)
_GROUP_DOCS = {
    "primary": ("Primary", "Primary system of the paper's Eq. 1: container mass on a spring "
                "and damper."),
    "container": ("Container", "Container (inner dimensions) and its wall material."),
    "granules": ("Granules", "Solid cylinders (axis along z, the paper's) or spheres, of one "
                 "radius or a spread of radii, starting on the paper's square grid (or "
                 "another layout)."),
    "contact": ("Contact", "The contact laws, composed of sub-models chosen by name: normal "
                "spring, normal damping and friction (docs/model.md, Sects. 2 and 3)."),
    "excitation": ("Excitation", "The drive: acceleration a sin(w t) of the base (paper: "
                   "1.0 m/s^2) or of the container.\n\n``base_acceleration`` is accepted as "
                   "the old name of ``acceleration`` (in namelists, ``Config.set`` and as an "
                   "attribute)."),
    "run": ("Run", "Integration and sampling."),
    "output": ("Output", "Where granudamp-solve writes its result."),
}


def _python_value(value: Any) -> Any:
    """A default as f90nml reads it from the kernel's echo, as the field's Python value."""
    return value.strip() if isinstance(value, str) else value


def _make_groups() -> dict:
    """The group dataclasses, their fields (name, default, unit, allowed values, meaning)
    taken from the kernel: each field is described once, by the part of the kernel that
    reads it (fortran/core/gd_fields.f90)."""
    defaults = f90nml.reads(kernel.echo("&run /"))      # every field's default
    rows = kernel.fields()
    sections = {}
    for group, (class_name, doc) in _GROUP_DOCS.items():
        specs = []
        for g, name, unit, rng, note, meaning in rows:
            if g != group:
                continue
            default = _python_value(defaults[group][name])
            specs.append((name, type(default),
                          field(default=default, metadata={"unit": unit, "doc": meaning,
                                                           "range": rng, "note": note})))
        sections[group] = dataclasses.make_dataclass(class_name, specs, bases=(_Group,),
                                                     namespace={"__doc__": doc,
                                                                "__module__": __name__})
    sections["excitation"]._aliases = {"base_acceleration": "acceleration"}
    return sections


_SECTIONS = _make_groups()
Primary, Container, Granules, Contact, Excitation, Run, Output = (
    _SECTIONS[g] for g in ("primary", "container", "granules", "contact", "excitation", "run",
                           "output"))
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
    def from_namelist_text(cls, text: str, *, warn: bool = True,
                           source: str | Path | None = None) -> "Config":
        """Read namelist text with the kernel's Fortran reader (as granudamp-solve does).

        A field given more than once in a group (``&run dt = 1e-6, dt = 2e-6 /``), which
        the reader takes with its last value, is warned of in one line (a UserWarning
        naming the group, the field, its values and the one that holds); `warn` False:
        not (a result file's namelist, warned of when it was run); `source`: the file the
        text is from, named at the warning's head."""
        if "\x00" in text:
            raise ConfigError("the text holds NUL bytes: a namelist is plain text")
        full, notes = kernel.echo_notes(text)   # every field, as the Fortran reader sees them
        for note in notes if warn else ():
            warnings.warn(note if source is None else f"{source}: {note}", UserWarning,
                          stacklevel=2 if source is None else 3)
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
            return cls.from_namelist_text(text, source=path)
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


#: The values the kernel allows for each field, as the kernel's parts describe them:
#: ``(range, note)``.  The range is one of ``"> 0"``, ``">= 0"``, ``"finite"``,
#: ``"[0, 0.5)"``, ``"(0, 1]"``, ``"integer"``, ``"integer >= 0"``, ``"integer >= 1"``,
#: ``"logical"``, ``"path"`` or the choices ``"'a', 'b'"``; the note adds what depends on
#: other fields.  A test probes the kernel at every bound.
ALLOWED: dict[str, tuple[str, str]] = {
    f"{group}.{f.name}": (f.metadata["range"], f.metadata["note"])
    for group, cls in _SECTIONS.items() for f in fields(cls)}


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
