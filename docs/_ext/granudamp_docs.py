"""Pages of the granudamp documentation generated from the code at build time.

``reference/_generated/namelist_fields.md``: every namelist field with its default,
unit and meaning, from the field table of :mod:`granudamp.config`
(:func:`granudamp.config.reference_markdown`); ``reference/_generated/result_units.md``:
the names and units of the result file's series, energy, granule, particle and info
datasets,
from the kernel that writes them.  Written before the sources are read, so the
reference cannot drift from the code.
"""

from __future__ import annotations

import re
from pathlib import Path


def _units_table(title: str, units: dict[str, str]) -> list[str]:
    rows = [f"**{title}**", "", "| name | unit |", "|---|---|"]
    rows += [f"| `{k}` | {v} |" for k, v in units.items()]
    return rows + [""]


def write_generated(srcdir: Path) -> list[Path]:
    """Write the generated reference pages under `srcdir`/reference/_generated."""
    from granudamp import kernel
    from granudamp.config import reference_markdown
    from granudamp.resultfile import PARTICLE_UNITS

    out = srcdir / "reference" / "_generated"
    out.mkdir(parents=True, exist_ok=True)
    pages = {
        "namelist_fields.md": reference_markdown(),
        "result_units.md": "\n".join(
            _units_table("series", kernel.units("series"))
            + _units_table("energy", kernel.units("energy"))
            + _units_table("granules (cylinders, 2-D)", kernel.units("granules"))
            + _units_table("granules (spheres, 3-D)", kernel.units("granules_3d"))
            + _units_table("particles", PARTICLE_UNITS)
            + _units_table("info", kernel.units("info"))),
    }
    written = []
    for name, text in pages.items():
        path = out / name
        if not path.exists() or path.read_text() != text:   # unchanged: no rebuild
            path.write_text(text)
        written.append(path)
    return written


def _builder_inited(app) -> None:
    write_generated(Path(app.srcdir))


def _documented_fields() -> set[str]:
    """Dataclass fields of the public classes whose docstring lists them (numpydoc
    ``Attributes``): autodoc would document them a second time from their comments."""
    import dataclasses
    import inspect

    import granudamp

    classes = set()
    for obj in vars(granudamp).values():       # the package and its submodules
        members = vars(obj).values() if inspect.ismodule(obj) else [obj]
        classes.update(c for c in members if inspect.isclass(c))
    names = set()
    for cls in classes:
        if dataclasses.is_dataclass(cls) and "Attributes\n" in (cls.__doc__ or ""):
            names.update(f.name for f in dataclasses.fields(cls))
    return names


def _skip_member(app, what, name, obj, skip, options):
    if what == "class" and name in app.env.granudamp_fields and not (
            callable(obj) or isinstance(obj, property)):
        return True
    return None


def _env_ready(app, env, *args) -> None:
    env.granudamp_fields = _documented_fields()


def _escape_bars(app, what, name, obj, options, lines):
    """Docstrings write absolute values in plain text (``max |E - E0| / |W_in|``), which
    reStructuredText would read as substitution references: keep those bars literal.
    Lines of inline literals and of tables are left as they are."""
    for i, line in enumerate(lines):
        if "|" in line and "``" not in line and not line.lstrip().startswith(("|", "+")):
            lines[i] = re.sub(r"(?<!\\)\|", r"\\|", line)


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars, priority=600)
    app.connect("builder-inited", _builder_inited)
    app.connect("env-before-read-docs", _env_ready)
    app.connect("autodoc-skip-member", _skip_member)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}


class ExampleOrder:
    """Sort key of the examples gallery: the order a user meets the jobs in."""

    order = ("plot_paper_sweep.py", "plot_damper_alone.py", "plot_frequency_response.py",
             "plot_export.py")

    def __init__(self, src_dir: str) -> None:
        self.src_dir = src_dir

    def __call__(self, filename: str) -> tuple[int, str]:
        name = Path(filename).name
        return (self.order.index(name) if name in self.order else len(self.order), name)

    def __repr__(self) -> str:        # sphinx-gallery keys its cache on this
        return f"<{type(self).__name__}>"
