"""Shared helpers for the granudamp tests (SI units throughout)."""

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

import granudamp as gd


def single_granule_case(**changes) -> gd.Config:
    """One steel cylinder in a wide container on a (nearly) immovable primary mass, with a
    snapshot at every sample (the tests follow the granule)."""
    cfg = gd.default_config()
    cfg.output.granule_every = 1
    cfg.granules.number = 1
    cfg.granules.columns = 1
    cfg.container.width = 0.1
    cfg.primary.mass = 1e9
    cfg.primary.stiffness = 1e3
    cfg.primary.damping = 0.0
    cfg.excitation.base_acceleration = 0.0
    cfg.excitation.frequency = 10.0
    cfg.excitation.ramp_cycles = 0.0
    cfg.run.settle_time = 0.0
    for key, value in changes.items():
        cfg.set(key, value)
    return cfg


def state_of(cfg: gd.Config, **arrays) -> gd.State:
    """The unsettled initial state of `cfg` with some arrays replaced."""
    st = gd.initial_state(cfg)
    for k, v in arrays.items():
        setattr(st, k, np.asarray(v, dtype=float) if np.ndim(v) else v)
    return st


def solver_path() -> str:
    exe = Path(sys.executable).parent / "granudamp-solve"
    if exe.exists():
        return str(exe)
    found = shutil.which("granudamp-solve")
    if found is None:
        pytest.fail("granudamp-solve is not installed next to this Python or on PATH")
    return found
