"""The energy ledger's closure: how well E(t) - E(0) = W_in - D holds over a run
(docs/model.md), and the one line a run prints when it does not hold well enough."""
from __future__ import annotations

__all__ = ["CLOSURE_LIMIT", "LedgerWarning", "closure_warning"]

#: largest closure max|E - E0 - (W_in - D)| / max(|W_in|, D) a run reports without warning [-]
CLOSURE_LIMIT = 1e-3


class LedgerWarning(RuntimeWarning):
    """A run whose energy ledger does not close within :data:`CLOSURE_LIMIT`
    (:func:`closure_warning` is its line).  The printed analysis of the run ends with the
    same line, so the command line, where it prints that analysis, does not show this
    warning as well; a filter on this category (or on ``RuntimeWarning``) silences it in
    the Python API."""


def closure_warning(closure: float) -> str:
    """The one warning line of a run whose energy ledger does not close ("" if it does)."""
    if not closure > CLOSURE_LIMIT:
        return ""
    return (f"warning: the energy ledger closes only to {closure:.2g} of the energy it books "
            f"(limit {CLOSURE_LIMIT:g}): the dissipation it books is off by as much; "
            "lower run.dt")
