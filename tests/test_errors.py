"""Bad input gets one clear sentence; failures and interruptions lose nothing."""

import sys
import warnings

import numpy as np
import pytest

import granudamp as gd
from conftest import single_granule_case


@pytest.mark.parametrize("key,value,words", [
    ("primary.mass", 0.0, ["primary.mass", "0", "> 0"]),
    ("primary.mass", -3.0, ["primary.mass", "-3", "> 0"]),
    ("primary.stiffness", -1.0, ["primary.stiffness", "-1"]),
    ("granules.radius", -0.005, ["granules.radius", "-0.005"]),
    ("granules.density", 0.0, ["granules.density"]),
    ("contact.k_wall", -5.0, ["contact.k_wall", "-5"]),
    ("container.width", 0.19, ["container.width", "0.19", "2*radius*columns"]),
    ("run.dt", 1e-3, ["run.dt", "stable step"]),
    ("contact.restitution_wall", 1.5, ["contact.restitution_wall", "1.5", "(0, 1]"]),
    ("contact.friction_law", "magic", ["contact.friction_law", "magic", "history"]),
    ("run.topology", "octree", ["run.topology", "octree", "general", "lattice"]),
    ("primary.mass", "nan", ["primary.mass", "NaN", "finite"]),
    ("granules.radius", "inf", ["granules.radius", "Inf", "finite"]),
    ("contact.c_wall", "nan", ["contact.c_wall", "NaN", "finite"]),
])
def test_bad_field_raises_config_error_naming_field_value_and_range(key, value, words):
    cfg = gd.default_config().set(key, value)
    with pytest.raises(gd.ConfigError) as exc:
        gd.simulate(cfg, progress=False)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_a_step_above_the_stable_step_is_refused_with_the_limit_unless_allowed():
    cfg = gd.default_config()
    info = cfg.validate()
    t_c, stable = info["contact_time"], info["dt_stable"]
    assert stable <= t_c / 3 * (1 + 1e-12)      # the contact limit: t_c/1.5, with a margin of 2
    cfg.run.dt = 1.01 * stable
    with pytest.raises(gd.ConfigError) as exc:
        cfg.validate()
    msg = str(exc.value)
    for w in ("run.dt", f"{1.01 * stable:.5g}"[:5], "stable step", f"{stable:.5g}"[:5],
              "run.dt <="):
        assert w in msg, msg
    cfg.run.dt = 0.99 * stable
    assert cfg.validate()["dt"] == cfg.run.dt
    cfg.run.dt = t_c / 1.5                       # measured stable, beyond the margin
    cfg.run.allow_unstable_dt = True
    assert cfg.validate()["dt"] == cfg.run.dt


def test_unknown_names_are_rejected_by_python_and_by_the_kernel(tmp_path):
    with pytest.raises(gd.ConfigError, match="unknown name 'masss' in namelist group &primary"):
        gd.default_config().set("primary.masss", 1.0)
    p = tmp_path / "c.nml"
    p.write_text("&run cycels = 3 /\n")
    with pytest.raises(gd.ConfigError, match="cycels"):
        gd.Config.from_namelist(p)
    from granudamp import kernel
    with pytest.raises(gd.ConfigError, match="unknown name 'CYCELS'|unknown name 'cycels'"):
        kernel.prepare("&run cycels = 3 /\n")
    with pytest.raises(gd.ConfigError, match="an integer"):
        gd.default_config().set("run.cycles", "2.5")


def test_blow_up_names_the_time_and_the_granule_and_keeps_the_samples():
    # a floor so soft that the granule sinks by more than r/2 under its own weight
    cfg = single_granule_case(**{"contact.k_wall": 1e3, "run.duration": 0.2, "run.dt": 1e-5,
                                 "contact.damping_law": "hertz"})
    with pytest.raises(gd.SimulationError) as exc:
        gd.simulate(cfg, progress=False)
    msg = str(exc.value)
    assert "t = " in msg and "granule 1" in msg and "radius/2" in msg
    partial = exc.value.result
    assert 0 < len(partial.t) < partial.info["nsamples"]
    assert partial.error == msg


def test_non_finite_state_is_reported_not_propagated():
    cfg = single_granule_case(**{"run.duration": 1e-3})
    st = gd.initial_state(cfg)
    st.v_v = np.array([np.nan])
    with pytest.raises(gd.SimulationError, match="granule 1 is not finite"):
        gd.simulate(cfg, st, progress=False)


def short_case_and_its_full_run():
    cfg = gd.default_config(total_mass=0.4)
    cfg.run.cycles = 3
    cfg.run.settle_time = 0.01
    return cfg, gd.simulate(cfg, progress=False)


def interrupted_run(cfg, after_chunks, **kwargs):
    """The run as Ctrl-C leaves it after `after_chunks` kernel chunks (a progress callback
    raises); `kwargs` go to simulate (out= streams it to a file)."""
    calls = []

    def stop(done, total):
        calls.append(done)
        if len(calls) == after_chunks:
            raise KeyboardInterrupt

    with pytest.warns(RuntimeWarning, match="interrupted"):
        return gd.simulate(cfg, progress=stop, **kwargs)


def test_interrupted_run_returns_its_samples_and_resumes_to_the_same_numbers():
    cfg, full = short_case_and_its_full_run()
    part = interrupted_run(cfg, 2)
    assert part.interrupted and not part.complete
    k = len(part.t)
    assert 1 < k < len(full.t)
    np.testing.assert_array_equal(part.x_m, full.x_m[:k])
    rest = gd.simulate(cfg, part.final_state, progress=False)
    assert rest.t[0] == part.t[-1]          # it starts from the last sample kept
    np.testing.assert_array_equal(np.concatenate([part.x_m, rest.x_m[1:]]), full.x_m)
    joined = part.then(rest)                # snapshots every few samples, wherever it stopped
    assert full.info["granule_every"] > 1
    np.testing.assert_array_equal(joined.granule_index, full.granule_index)
    np.testing.assert_array_equal(joined.z_v, full.z_v)
    np.testing.assert_array_equal(rest.energy["friction_granule"][-1], full.energy["friction_granule"][-1])


def test_a_resumed_lattice_run_counts_its_violations_as_the_run_in_one_go(tmp_path,
                                                                          monkeypatch):
    """The file of a resumed lattice run recorded only the continuation's count of
    lattice violations, and the continuation counted its starting sample (the history's
    last) a second time, in memory too.  (Kernel calls of one sample each, so that the
    stop falls at 1,300 of 1,502 samples, after the first violations at 934-1,346.)"""
    monkeypatch.setattr(sys.modules["granudamp.simulate"], "_CHUNK_SECONDS", 1e-12)
    cfg = gd.default_config(total_mass=1.0)       # 20 + 12 granules: the partial row rolls off
    cfg.run.topology = "lattice"
    cfg.run.cycles = 15
    with pytest.warns(RuntimeWarning, match="lattice topology assumption failed"):
        whole = gd.simulate(cfg, progress=False)

    def stop(done, total):
        if done >= 1300:
            raise KeyboardInterrupt

    path = tmp_path / "lattice.h5"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gd.simulate(cfg, out=path, progress=stop)
        part = gd.load(path)
        assert len(part.t) == 1300 and 0 < part.lattice_violations < whole.lattice_violations
        in_memory = part.then(gd.simulate(cfg, part.final_state, progress=False, history=part))
        resumed = gd.resume(path, progress=False)
    assert resumed.complete and len(resumed.t) == len(whole.t)
    assert resumed.lattice_violations == whole.lattice_violations
    assert gd.load(path).lattice_violations == whole.lattice_violations
    assert in_memory.lattice_violations == whole.lattice_violations


def test_lattice_topology_reports_when_its_assumption_fails():
    cfg = gd.default_config(total_mass=1.0)       # 20 + 12 granules: the partial row rolls off
    cfg.run.topology = "lattice"
    cfg.run.cycles = 15
    with pytest.warns(RuntimeWarning, match="lattice topology assumption failed"):
        res = gd.simulate(cfg, progress=False)
    assert res.lattice_violations > 0


def test_ctrl_c_returns_the_partial_result_instead_of_killing_python(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "long.py"
    script.write_text(
        "import signal, sys, warnings, granudamp as gd\n"
        "warnings.simplefilter('ignore')\n"
        "# Ctrl-C as in a terminal, even when the test runner was started in the background\n"
        "# (a non-interactive shell starts background jobs with SIGINT ignored)\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "cfg = gd.default_config(total_mass=2.0)\n"
        "cfg.run.cycles = 400\n"
        "cfg.run.settle_time = 0.01\n"
        "seen = []\n"
        "def running(done, total):  # tell the test once samples are being made\n"
        "    if not seen:\n"
        "        seen.append(done)\n"
        "        print('running', flush=True)\n"
        "res = gd.simulate(cfg, progress=running)\n"
        "print(res.interrupted, len(res.t), res.info['nsamples'], flush=True)\n"
        "res.to_hdf5(sys.argv[1])\n")
    out = tmp_path / "partial.h5"
    proc = subprocess.Popen([sys.executable, str(script), str(out)], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "running"
    time.sleep(0.5)                  # in the middle of the run, not before it
    proc.send_signal(signal.SIGINT)
    line = proc.stdout.readline().split()
    assert proc.wait(timeout=60) == 0
    interrupted, k, total = line[0] == "True", int(line[1]), int(line[2])
    assert interrupted and 1 < k < total
    assert gd.load(out).interrupted


def test_an_interrupted_run_saved_to_hdf5_resumes_from_the_file(tmp_path):
    cfg, full = short_case_and_its_full_run()
    part = interrupted_run(cfg, 3)
    path = part.to_hdf5(tmp_path / "part.h5")
    assert gd.load(path).interrupted
    done = gd.resume(path, progress=False)
    assert done.complete
    np.testing.assert_array_equal(done.x_m, full.x_m)
    np.testing.assert_array_equal(done.omega, full.omega)
    np.testing.assert_array_equal(done.energy["dissipated"], full.energy["dissipated"])
    assert gd.load(path).complete


def test_a_hand_made_state_without_a_pair_list_gets_one():
    cfg = gd.default_config(total_mass=0.6)
    cfg.run.cycles = 1
    cfg.run.settle_time = 0.01
    st = gd.initial_state(cfg, settle=True)
    bare = st.copy()
    bare.pairs, bare.xi_pair = None, None          # as a user would build it from positions
    bare.xi_pair = None
    a = gd.simulate(cfg, st, progress=False)
    b = gd.simulate(cfg, bare, progress=False)
    assert a.energy["contact"][0] > 0
    np.testing.assert_allclose(b.energy["contact"][0], a.energy["contact"][0], rtol=1e-12)
    np.testing.assert_allclose(b.x_m, a.x_m, rtol=1e-9, atol=1e-15)
