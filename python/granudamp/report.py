"""The printed report of an analysis: each estimate beside its standard error, and one
line when the analysed cycles are too few for those errors to be trusted.

Shared by the analysis of a base-driven run (:class:`granudamp.analysis.Analysis`) and
of a damper driven on its own (:class:`granudamp.apparent_mass.DriveAnalysis`).
"""

from __future__ import annotations

import numpy as np

from .progress import counted
from .closure import closure_warning

__all__ = ["FEW_CYCLES", "cycles_note", "report_text"]

#: fewer analysed cycles than this and the errors are rough: the scatter of the
#: per-cycle values and its correlation over cycles rest on a handful of values
FEW_CYCLES = 10


def cycles_note(n: int) -> str:
    """One line when `n` analysed cycles are too few for the errors to be trusted (fewer
    than :data:`FEW_CYCLES`), else ''."""
    n = int(n)
    if n <= 1:
        return (f"{counted(n, 'analysed cycle')}: no error can be estimated "
                "(run more cycles)")
    if n < FEW_CYCLES:
        return f"only {counted(n, 'analysed cycle')}: the errors are rough"
    return ""


def errors_of(rows: list[tuple[str, float, str]]) -> dict[str, float]:
    """The standard errors among `rows` ((name, value, unit); a row ``<name>_error``
    beside a row ``<name>``), by the name of the estimate they belong to."""
    names = {k for k, _, _ in rows}
    return {k.removesuffix("_error"): v for k, v, _ in rows
            if k.endswith("_error") and k.removesuffix("_error") in names}


def report_text(rows: list[tuple[str, float, str]], errors: dict[str, float], steady,
                cycles: int, closure_ok: bool, energy_closure: float) -> str:
    """The report: one line per row (name, value, unit), `value +- error` where `errors`
    has the row's error (its own ``_error`` row then not repeated), the steady check, the
    few-cycles line (:func:`cycles_note`) and, when the energy ledger does not close, its
    warning."""
    note = cycles_note(cycles)
    lines = []
    for k, v, u in rows:
        if k.endswith("_error") and k.removesuffix("_error") in errors:
            continue                    # shown beside its value
        e = errors.get(k)
        shown = "" if e is None or (note and not np.isfinite(e)) else f" +- {e:.3g}"
        lines.append(f"{k:>26s} = {v:12.6g}{shown} {u}")
    lines.append(f"{'':>26s}   {steady}")
    if note:
        lines.append(note)
    if not closure_ok:
        lines.append(closure_warning(energy_closure))
    return "\n".join(lines)
