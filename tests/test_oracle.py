"""The Fortran kernel against the NumPy oracle of tests/oracle.py (same equations, written apart)."""

import numpy as np
import pytest

import granudamp as gd
from oracle import Oracle


@pytest.mark.parametrize("damping,friction,lid", [("hertz", "history", True),
                                                   ("linear", "regularized", False),
                                                   ("linear", "history", False)])
def test_kernel_agrees_with_numpy_oracle(damping, friction, lid):
    cfg = gd.default_config()
    cfg.granules.number = 7
    cfg.granules.columns = 3
    cfg.container.width = 6 * cfg.granules.radius + 2e-4
    if lid:
        cfg.container.lid_height = 6 * cfg.granules.radius + 1e-4
    cfg.contact.damping_law = damping
    cfg.contact.friction_law = friction
    cfg.excitation.base_acceleration = 40.0
    cfg.excitation.ramp_cycles = 0.0
    cfg.run.settle_time = 0.01
    st = gd.initial_state(cfg, settle=True)
    st.v_h = st.v_h + np.linspace(-0.05, 0.05, 7)   # stir: slip, impacts, wall contacts
    st.omega = st.omega + np.linspace(20, -20, 7)
    nsteps = 400
    info = cfg.validate()
    cfg.run.duration = nsteps * info["dt"]
    cfg.run.output_every = nsteps
    res = gd.simulate(cfg, st, progress=False)
    assert res.final_state.step == nsteps

    ora = Oracle(cfg, info)
    y = ora.run(ora.from_state(st), nsteps)
    ref = ora.from_state(res.final_state)
    n = 7
    scales = {  # compare each block on its own scale
        "x_m v_m": (slice(0, 2), None), "z_h": (slice(2, 2 + n), cfg.granules.radius),
        "z_v": (slice(2 + n, 2 + 2 * n), cfg.granules.radius),
        "theta": (slice(2 + 2 * n, 2 + 3 * n), 1.0),
        "velocities": (slice(2 + 3 * n, 2 + 5 * n), None), "omega": (slice(2 + 5 * n, 2 + 6 * n), None),
        "ledger": (slice(2 + 6 * n, 8 + 6 * n), None), "slip springs": (slice(8 + 6 * n, None), None),
    }
    moved = False
    for name, (sl, scale) in scales.items():
        a, b = y[sl], ref[sl]
        s = scale if scale is not None else max(np.abs(a).max(), 1e-300)
        assert np.abs(a - b).max() <= 1e-9 * s, name
        moved |= name == "slip springs" and np.abs(a).max() > 0
    assert res.energy["normal_wall"][-1] > 0 and res.energy["friction_granule"][-1] > 0
    if friction == "history":
        assert moved
