"""Shared helpers for the granudamp tests (SI units throughout)."""

import os
import shutil
import signal
import subprocess
import sys
import time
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


def killed_solver_run(nml: Path, out: Path, samples: int) -> gd.Result:
    """Run granudamp-solve on `nml` into `out` with a checkpoint every 0.2 s, kill it
    (SIGKILL) once the file holds more than `samples` samples (at most 120 s), and return
    what the file holds then."""
    env = dict(os.environ, GRANUDAMP_CHECKPOINT_SECONDS="0.2")
    proc = subprocess.Popen([solver_path(), str(nml), str(out)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        try:
            if out.exists() and len(gd.load(out).t) > samples:
                break
        except (OSError, KeyError, ValueError):   # caught between two writes
            pass
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return gd.load(out)                 # readable after kill -9
