"""Settling: the bed's fall under gravity before the excitation, and whether it came to rest.

The kernel settles a bed until it has stayed quiet for a settle window, or for at most
``run.settle_time`` (docs/model.md, Sect. 5).  A bed poured from high up may still be
falling when that time is over, and the excitation then starts with granules in the
air.  :func:`settle` says so in one line (a ``RuntimeWarning``).
"""

from __future__ import annotations

import warnings

import numpy as np

from . import kernel
from .config import Config
from .result import State

__all__ = ["settle", "kinetic_ratio", "STILL_MOVING"]

#: the granules' kinetic energy over sum(m_i g r_i) (the energy of lifting each granule
#: by its own radius) above which a bed is still moving when its settling ends [-].  A
#: bed at rest, still ringing, is well below it: the built-in sphere damper's 7 kg pour
#: is at 11 after 0.2 s of settling (its top balls still falling) and at 1.6e-3 after 0.4 s.
STILL_MOVING = 0.1


def kinetic_ratio(state: State, particles: dict, gravity: float) -> float:
    """The granules' kinetic energy, translation and rotation, over sum(m_i g r_i) [-].

    particles: each granule's ``mass`` [kg], ``inertia`` [kg m^2] and ``radius`` [m]
    (:func:`granudamp.kernel.particles`); gravity [m/s^2], at least 1 counted (as the
    kernel's own test of rest does, so a bed without gravity has a scale too).
    """
    velocities = [getattr(state, k, None) for k in ("v_h", "v_v", "v_d")]
    spins = [getattr(state, k, None) for k in ("omega_h", "omega_v", "omega")]
    v2 = sum(np.asarray(v) ** 2 for v in velocities if v is not None)
    w2 = sum(np.asarray(w) ** 2 for w in spins if w is not None)
    m, inertia, r = particles["mass"], particles["inertia"], particles["radius"]
    kinetic = 0.5 * np.sum(m * v2) + 0.5 * np.sum(inertia * w2)
    return float(kinetic / np.sum(m * max(gravity, 1.0) * r))


def settle(cfg: Config, text: str, y: np.ndarray, pairs: np.ndarray, npairs: np.ndarray,
           info: dict, signal=None) -> float:
    """Settle the bed of the case `cfg` (its namelist `text`, its kernel `info`) in place
    (:func:`granudamp.kernel.settle`) and return the settling time used [s].

    When the settling ran the whole ``run.settle_time`` and the bed is still moving
    (:func:`kinetic_ratio` above :data:`STILL_MOVING`), warn in one line: the run's first
    cycles then shake granules still in the air (the transient cut removes them from the
    analysis, but a longer ``settle_time`` starts from a bed).
    """
    used = kernel.settle(text, y, pairs, npairs, signal)
    settle_time = cfg.run.settle_time
    if used < settle_time - 0.5 * info["dt"]:
        return used                                   # it came to rest before the limit
    state = State.unpack(y.copy(), pairs, npairs, info)
    ratio = kinetic_ratio(state, kernel.particles(text, signal), cfg.run.gravity)
    if ratio > STILL_MOVING:
        warnings.warn(f"warning: the bed was still moving when its settling ended (its "
                      f"kinetic energy after the whole run.settle_time = {settle_time:g} s "
                      f"is {ratio:.3g} times that of lifting each granule by its radius; at "
                      f"rest it is below {STILL_MOVING:g}): raise run.settle_time",
                      RuntimeWarning, stacklevel=3)
    return used
