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
    """The solver the tests run: $GRANUDAMP_SOLVE if set (a build elsewhere, e.g. one
    installed with pip --target beside another checkout's environment), else the one next
    to this Python, else the one on PATH."""
    chosen = os.environ.get("GRANUDAMP_SOLVE")
    if chosen:
        return chosen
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


# ------------------------------------------------------------------ the ledger guard
#
# Every run at the automatic step (run.dt = 0) must close its energy ledger within
# CLOSURE_LIMIT: a warning the user cannot avoid without guessing a step teaches them to
# ignore warnings.  The guard wraps granudamp's simulate wherever the package calls it
# (the API, the CLI in this process, resume, replicas, sweeps and frequency steps, whose
# worker processes are forked with it) and makes such a run raise LedgerNotClosed, which
# fails the test; a sweep's worker hands it back and the sweep raises it instead of
# recording a failed case.  A run that pins run.dt chose its step and may warn (a test
# that measures a coarse step).  A process started anew (the solver executable, a Dask
# cluster) is outside the guard.

class LedgerNotClosed(AssertionError):
    """A run at the automatic step whose ledger does not close."""


def _guarded(simulate):
    from granudamp.closure import CLOSURE_LIMIT

    def guarded(*args, **kwargs):
        res = simulate(*args, **kwargs)
        if not res.config.run.dt > 0 and not res.closure_ok:
            raise LedgerNotClosed(
                f"the energy ledger closes only to {res.energy_closure:.2g} (limit "
                f"{CLOSURE_LIMIT:g}) at the automatic step {res.info['dt']:.4g} s = t_c/"
                f"{res.info['contact_time'] / res.info['dt']:.3g} of a {res.config.run.integrator}"
                f" run of {res.n} granule(s) ({res.config.granules.shape}, "
                f"{res.config.excitation.drive} drive, {res.config.primary.direction}): the "
                "automatic step must close it; a run that means a coarser step pins run.dt")
        return res

    guarded.__wrapped__ = simulate
    return guarded


@pytest.fixture(autouse=True, scope="session")
def ledger_guard():
    """Runs at the automatic step fail the test when their ledger does not close: for the
    whole session, so that the runs of module- and session-scoped fixtures are guarded too
    (they fail the tests that use them)."""
    with pytest.MonkeyPatch.context() as monkeypatch:
        simulate_module = sys.modules["granudamp.simulate"]   # (granudamp.simulate: the function)
        sweep_module = sys.modules["granudamp.sweep"]

        original = simulate_module.simulate
        guarded = _guarded(original)
        for name, module in list(sys.modules.items()):
            if (name == "granudamp" or name.startswith("granudamp.")) and \
                    getattr(module, "simulate", None) is original:
                monkeypatch.setattr(module, "simulate", guarded)
        outcome = sweep_module._outcome

        def guarded_outcome(get):
            record = outcome(get)
            if isinstance(record, LedgerNotClosed):
                raise record
            return record

        monkeypatch.setattr(sweep_module, "_outcome", guarded_outcome)
        yield
