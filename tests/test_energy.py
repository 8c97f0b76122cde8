"""The energy ledger closes (docs/model.md, Sect. 6 and Sect. 10, item 2)."""

import numpy as np
import pytest

import granudamp as gd

MECHANISMS = ("primary_damper", "normal_wall", "normal_granule", "friction_wall", "friction_granule")


@pytest.mark.slow
@pytest.mark.parametrize("lid", [False, True])
def test_energy_balance_closes_with_every_mechanism_active(lid):
    cfg = gd.default_config(total_mass=1.0)
    cfg.contact.damping_law = "hertz"
    cfg.run.cycles = 12
    cfg.excitation.ramp_cycles = 2
    if lid:  # two rows under a lid 0.1 mm above them
        cfg.container.lid_height = 4 * cfg.granules.radius + 1e-4
    cfg.run.dt = cfg.validate()["contact_time"] / 100   # friction caps are met at O(dt^2)
    state = gd.initial_state(cfg, settle=True)
    if lid:  # the upper row is thrown at the lid
        state.v_v[cfg.granules.columns:] += 0.1
    res = gd.simulate(cfg, state, progress=False)
    e = res.energy
    w_in = e["input"][-1]
    assert w_in > 0
    for k in MECHANISMS:
        assert e[k][-1] > 1e-3 * w_in, f"{k} is not active in this run"
    if lid:
        assert np.any(res.z_v.max(axis=1) > cfg.container.lid_height - 1.01 * cfg.granules.radius)
    # E(t) - E(0) = W_in - D at every sample
    assert np.abs(res.energy_residual()).max() < 1e-5 * w_in
    # the parts add up to the totals
    stored = sum(e[k] for k in ("kinetic_primary", "kinetic_translation", "kinetic_rotation",
                                "spring", "gravity", "contact"))
    np.testing.assert_allclose(stored, e["stored"], rtol=1e-14, atol=1e-14 * np.abs(stored).max())
    np.testing.assert_allclose(sum(e[k] for k in MECHANISMS), e["dissipated"], rtol=1e-13)
    # dissipation never runs backwards
    for k in MECHANISMS:
        assert np.all(np.diff(e[k]) >= -1e-12 * w_in), k


def test_input_work_is_the_base_force_times_base_velocity():
    """W_in = -int (K x + C xd) xd_b dt, checked by quadrature of the sampled series."""
    cfg = gd.default_config(total_mass=2.0)
    cfg.run.cycles = 6
    cfg.run.output_every = 5
    res = gd.simulate(cfg, progress=False)
    K, C = cfg.primary.stiffness, cfg.primary.damping
    x, xd = res.x_m - res.x_b, res.xd_m - res.xd_b
    power = -(K * x + C * xd) * res.xd_b
    w_trap = np.concatenate([[0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t))])
    assert np.abs(w_trap - res.energy["input"]).max() < 2e-3 * res.energy["input"][-1]
    d_trap = np.sum(0.5 * (C * xd[1:]**2 + C * xd[:-1]**2) * np.diff(res.t))
    assert d_trap == pytest.approx(res.energy["primary_damper"][-1], rel=2e-3)


@pytest.mark.slow
def test_full_default_run_closes_its_ledger_and_balances_per_cycle():
    """The built-in default case at 5 kg for its 120 cycles, at the default time step."""
    res = gd.simulate(gd.default_config(total_mass=5.0), progress=False)
    e = res.energy
    # RK4 through impacts: the default step is chosen to keep this at or below 1e-3
    # (benchmarks/bench_timestep.py); at t_c/100 it is 7e-6
    assert np.abs(res.energy_residual()).max() < 1e-3 * e["input"][-1]
    a = gd.analyze(res)
    assert a.steady and a.transient_cycles < 40
    # in steady state the loop's xi and the ledger's agree within their errors
    assert abs(a.xi_energy - a.xi) < 3 * np.hypot(a.xi_error, a.xi_energy_error) + 0.15 * a.xi
    # in steady state the stored energy is periodic: the base's work per cycle is dissipated
    D = a.dissipation_per_cycle
    total = D["primary_damper"] + sum(D[k] for k in ("normal_wall", "normal_granule",
                                                     "friction_wall", "friction_granule"))
    assert total == pytest.approx(D["input"], rel=0.03)
    assert sum(a.xi_by_mechanism.values()) == pytest.approx(a.xi, rel=1e-12)
