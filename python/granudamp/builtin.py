"""The built-in cases: namelists installed with the package, chosen by name.

``granudamp sweep --case spheres`` (and ``run``, ``frf``, ``predict``) take either a
namelist file or the name of a built-in case:

``paper``
    The paper's damper (the default): M = 20 kg, K = 7.1e5 N/m, C = 37.7 N s/m, steel
    cylinders of 10 mm diameter and 50 mm length in a container 201 mm wide, base
    acceleration 1.0 m/s^2 at the natural frequency with the granules rigid
    (``cases/paper_sweep.nml``).
``spheres``
    The same primary system carrying a box of half-inch (12.7 mm) steel bearing balls,
    a 3-D particle damper as one is built: the box has the paper's footprint sized to
    whole balls (204.2 x 51.8 mm, 16 x 4 balls a layer), open at the top, and the
    1-7 kg sweep fills it with 119 to 831 balls (2 to 13 layers); RK4
    (``cases/spheres_sweep.nml``).

Each namelist says field by field why it holds what it holds.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .config import Config
from .errors import ConfigError

__all__ = ["BUILTIN_CASES", "builtin_case", "builtin_case_path", "case_path"]

#: name -> (namelist file in the package's ``cases`` folder, what the case is)
BUILTIN_CASES: dict[str, tuple[str, str]] = {
    "paper": ("paper_sweep.nml", "the paper's 2-D damper: steel cylinders in a box "
                                 "on a 20 kg primary (the default)"),
    "spheres": ("spheres_sweep.nml", "the paper's primary carrying a box of half-inch "
                                     "steel balls (3-D)"),
}


def builtin_case_path(name: str) -> Path:
    """The namelist file of the built-in case `name` (one of :data:`BUILTIN_CASES`)."""
    try:
        file = BUILTIN_CASES[name][0]
    except KeyError:
        raise ConfigError(f"case = {name!r}: no such built-in case; the built-in cases "
                          f"are {', '.join(BUILTIN_CASES)}") from None
    return Path(str(resources.files("granudamp") / "cases" / file))


def case_path(case: str | Path | None) -> Path:
    """The namelist file that `case` names: a file, or the name of a built-in case.

    None is the default case (``paper``).  A regular file of that name in the working
    directory is taken before a built-in case of the same name (a directory of that name
    is not).  A name that is neither is an error that lists the built-in cases.
    """
    if case is None:
        return builtin_case_path("paper")
    path = Path(case)
    if path.is_file() or (path.exists() and str(case) not in BUILTIN_CASES):
        return path
    if str(case) in BUILTIN_CASES:
        return builtin_case_path(str(case))
    if path.suffix == "" and len(path.parts) == 1:      # a bare word: meant as a name
        raise ConfigError(f"case = {str(case)!r}: neither a namelist file nor a built-in "
                          f"case; the built-in cases are {', '.join(BUILTIN_CASES)}")
    return path              # a missing file: reading it names it


def builtin_case(name: str = "paper", total_mass: float | None = None) -> Config:
    """The built-in case `name` as a :class:`~granudamp.Config`.

    Parameters
    ----------
    name : str
        One of :data:`BUILTIN_CASES` (``'paper'``, ``'spheres'``).
    total_mass : float or None
        Total granular mass [kg]; None keeps the namelist's (5 kg).
    """
    cfg = Config.from_namelist(builtin_case_path(name))
    if total_mass is not None:
        cfg.granules.total_mass, cfg.granules.number = float(total_mass), -1
    return cfg
