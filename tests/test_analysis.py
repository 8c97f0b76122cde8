"""The analysis against closed-form linear systems (docs/model.md, Sect. 7)."""

import numpy as np
import pytest

import granudamp as gd
from granudamp.analysis import analyze_signals

M, K = 20.0, 7.1e5


def linear_sdof(m_a, C_t, ratio, a_b=1.0, cycles=12, spc=64.0, t_start=0.0, phase=0.3):
    """Steady state of (M + m_a) xdd_m = -K x - C_t xd under base acceleration a_b sin(w t + phase)."""
    Mt = M + m_a
    w = ratio * np.sqrt(K / Mt)
    T = 2 * np.pi / w
    t = t_start + np.arange(int(cycles * spc) + 1) * T / spc
    # relative coordinate: Mt x'' + C_t x' + K x = -Mt xdd_b, xdd_b = a_b sin(w t + phase)
    Xc = -Mt * a_b / (K - Mt * w**2 + 1j * C_t * w)
    e = np.exp(1j * (w * t + phase))
    x, xd = np.imag(Xc * e), np.imag(1j * w * Xc * e)
    xb = -(a_b / w**2) * np.sin(w * t + phase)
    xddm = -(K * x + C_t * xd) / Mt
    return t, xb, x + xb, xddm, w, abs(Xc)


@pytest.mark.parametrize("m_a", [0.0, 1.7, 6.0])
@pytest.mark.parametrize("ratio", [0.5, 1.0, 1.8])
def test_rigidly_attached_mass_and_damping_are_recovered_exactly(m_a, ratio):
    C_t = 180.0
    t, xb, xm, xddm, w, X = linear_sdof(m_a, C_t, ratio)
    a = analyze_signals(t, xb, xm, xddm, mass=M, stiffness=K, omega=w, total_mass=7.0)
    assert a.m_eq == pytest.approx(m_a, abs=1e-6 * (M + m_a))
    assert a.m_rel == pytest.approx(7.0 - m_a, abs=1e-6 * (M + m_a))
    xi = C_t / (2 * np.sqrt((M + m_a) * K))
    assert a.xi == pytest.approx(xi, rel=1e-6)
    assert a.C_eq == pytest.approx(C_t, rel=1e-6)
    assert a.W_f == pytest.approx(np.pi * C_t * w * X**2, rel=1e-6)
    assert a.X == pytest.approx(X, rel=1e-9)
    assert a.theta == pytest.approx(np.arctan2(C_t * w, K), rel=1e-6)
    assert a.steady and abs(a.drift) < 1e-9
    assert a.cycles_used == 12 and a.transient_cycles == 0   # every whole cycle: nothing drifts


@pytest.mark.parametrize("spc,t_start", [(37.31, 0.0), (100.0, 0.0123), (23.9, 1.0 / 7), (1001.7, 3e-4)])
def test_sampling_not_aligned_to_the_period_changes_nothing(spc, t_start):
    t, xb, xm, xddm, w, X = linear_sdof(2.5, 120.0, 1.1, spc=spc, t_start=t_start, cycles=7.37)
    a = analyze_signals(t, xb, xm, xddm, mass=M, stiffness=K, omega=w, total_mass=5.0, cycles=6)
    assert a.m_eq == pytest.approx(2.5, rel=1e-6)
    assert a.xi == pytest.approx(120.0 / (2 * np.sqrt(22.5 * K)), rel=1e-6)


def test_harmonic_distortion_and_noise_give_bounded_error():
    """3rd and 5th harmonics of 20 % and 5 % in xdd_m and 1 % white noise on every signal:
    m_eq within 1 % of M + m_a and xi within 2 % (documented bound)."""
    rng = np.random.default_rng(7)
    t, xb, xm, xddm, w, X = linear_sdof(3.0, 150.0, 0.9, spc=80.0, cycles=20)
    A = np.abs(xddm).max()
    xddm = xddm + 0.2 * A * np.sin(3 * w * t + 0.4) + 0.05 * A * np.sin(5 * w * t)
    noisy = [s + 0.01 * np.abs(s).max() * rng.standard_normal(s.size) for s in (xb, xm, xddm)]
    a = analyze_signals(t, *noisy, mass=M, stiffness=K, omega=w, total_mass=5.0, cycles=15)
    assert abs(a.m_eq - 3.0) < 0.01 * (M + 3.0)
    assert a.xi == pytest.approx(150.0 / (2 * np.sqrt(23.0 * K)), rel=0.02)


def test_drifting_amplitude_is_reported_not_averaged():
    t, xb, xm, xddm, w, X = linear_sdof(1.0, 100.0, 1.0, cycles=12)
    grow = 1 + 0.05 * t / t[-1]
    a = analyze_signals(t, xb, xb + (xm - xb) * grow, xddm * grow, mass=M, stiffness=K, omega=w,
                        total_mass=2.0, cycles=10)
    assert not a.steady
    assert a.drift > 0.03
    assert "NOT steady" in str(a.steady)
    # the automatic window cannot find a steady part either: it says so
    auto = analyze_signals(t, xb, xb + (xm - xb) * grow, xddm * grow, mass=M, stiffness=K,
                           omega=w, total_mass=2.0)
    assert not auto.steady and auto.drift > 0.01


def test_bad_signals_get_a_clear_error():
    t, xb, xm, xddm, w, X = linear_sdof(1.0, 100.0, 1.0, cycles=3)
    kw = dict(mass=M, stiffness=K, omega=w, total_mass=1.0)
    short = t < 0.8 * 2 * np.pi / w
    with pytest.raises(ValueError, match="less than one excitation period"):
        analyze_signals(t[short], xb[short], xm[short], xddm[short], **kw)
    with pytest.raises(ValueError, match="zero amplitude"):
        analyze_signals(t, xb, xb, 0 * xddm, **kw)
    bad = xm.copy()
    bad[17] = np.nan
    with pytest.raises(ValueError, match="x_m holds a non-finite value .* at sample 17"):
        analyze_signals(t, xb, bad, xddm, **kw)
    with pytest.raises(ValueError, match="only 3 whole cycles"):
        analyze_signals(t, xb, xm, xddm, cycles=4, **kw)
    with pytest.raises(ValueError, match="omega"):
        analyze_signals(t, xb, xm, xddm, mass=M, stiffness=K, omega=0.0, total_mass=1.0)


def _printed(cycles, **fields):
    from dataclasses import replace

    t, xb, xm, xddm, w, X = linear_sdof(1.7, 180.0, 1.0, cycles=12)
    a = analyze_signals(t, xb, xm, xddm, mass=M, stiffness=K, omega=w, total_mass=7.0,
                        cycles=cycles)
    return str(replace(a, **fields)).splitlines()


def test_the_printed_analysis_gives_each_estimate_with_its_error():
    lines = _printed(12, xi_by_mechanism={"friction_wall": 0.01},
                     xi_by_mechanism_error={"friction_wall": 0.002},
                     dissipation_per_cycle={"friction_wall": 1.0}, xi_energy=0.02,
                     xi_energy_error=0.003)
    row = {line.split("=")[0].strip(): line for line in lines if " = " in line}
    for k in ("m_eq", "xi", "W_f", "X", "xi[friction_wall]", "xi_energy"):
        assert " +- " in row[k], row[k]
    assert "xi_error" not in row and "+- 0.002 -" in row["xi[friction_wall]"]
    assert not any("no error can be estimated" in line or "the errors are rough" in line
                   for line in lines)


def test_the_printed_analysis_says_when_its_cycles_are_too_few_for_errors():
    one = _printed(1)
    assert "1 analysed cycle: no error can be estimated (run more cycles)" in one
    assert not any("nan" in line for line in one if line.lstrip().startswith("xi ="))
    assert "only 5 analysed cycles: the errors are rough" in _printed(5)


def test_a_damper_driven_on_its_own_is_printed_with_its_errors_and_the_cycles_note():
    """The apparent-mass analysis prints as the base drive's: m_eff, c_eff, E_d with their
    errors beside them (their _error rows not repeated), and the few-cycles line."""
    w, m, X = 2 * np.pi * 30.0, 0.5, 1e-3
    t = np.linspace(0.0, 8 * 2 * np.pi / w, 8 * 400 + 1)
    rng = np.random.default_rng(3)
    a = -X * w**2 * np.sin(w * t)
    F = 0.7 * m * a + 0.2 * m * w * X * w * np.cos(w * t) + 0.05 * rng.normal(size=t.size)
    lines = str(gd.analyze_drive_signals(t, a, F, omega=w, total_mass=m, cycles=6)).splitlines()
    row = {line.split("=")[0].strip(): line for line in lines if " = " in line}
    for k in ("m_eff", "c_eff", "E_d_force"):   # (E_d is the ledger's: none from signals)
        assert " +- " in row[k], row[k]
    assert "m_eff_error" not in row and "E_d_force_error" not in row
    assert "only 6 analysed cycles: the errors are rough" in lines
