"""Settling: the bed's fall under gravity before the excitation, and whether it came to rest.

The kernel settles a bed until it has stayed quiet for a settle window, or for at most
``run.settle_time`` (docs/model.md, Sect. 5).  A bed poured from high up may still be
falling when that time is over, and the excitation then starts with granules in the
air.  The kernel measures it (the granules' kinetic energy over sum(m_i g r_i), the
energy of lifting each granule by its radius: :func:`granudamp.kernel.kinetic_ratio`)
and words the note, the same one ``granudamp-solve`` prints; :func:`settle` gives it as
a ``RuntimeWarning``.
"""

from __future__ import annotations

import warnings

import numpy as np

from . import kernel

__all__ = ["settle"]


def settle(text: str, y: np.ndarray, pairs: np.ndarray, npairs: np.ndarray,
           signal=None) -> tuple[float, float]:
    """Settle the bed of the case of namelist `text` (and measured drive `signal`) in place
    (:func:`granudamp.kernel.settle`); return the settling time used [s] and the bed's
    kinetic energy at its end over sum(m_i g r_i) [-].

    When the settling ran the whole ``run.settle_time`` and the bed was still moving
    (that ratio above 0.1), warn in one line: the run's first cycles then shake granules
    still in the air (the transient cut removes them from the analysis, but a longer
    ``settle_time`` starts from a bed).
    """
    used, moving, note = kernel.settle(text, y, pairs, npairs, signal)
    if note:
        warnings.warn(f"warning: {note}", RuntimeWarning, stacklevel=3)
    return used, moving
