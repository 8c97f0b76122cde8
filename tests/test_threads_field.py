"""run.threads: the OpenMP threads a run's kernel uses, as a field of &run (read, echoed,
described, refused when it is no whole number >= 1 in every front end), the threads the
kernel then steps with, and how sweeps, frequency responses and replica sets share the
cores between their workers and the threads."""

import os
import subprocess
import sys
import warnings

import h5py
import pytest

import granudamp as gd
from conftest import solver_path
from granudamp import kernel
from granudamp.cli import main
from granudamp.config import ALLOWED, reference_markdown
from granudamp.cores import check_threads, share_cores

SHORT = "&granules total_mass = 0.2 /\n&run cycles = 2, settle_time = 0.01 /\n" \
        "&output granule_every = 0 /\n"
BAD = [("0", "run.threads = 0 is not allowed: it must be an integer >= 1"),
       ("-3", "run.threads = -3 is not allowed: it must be an integer >= 1"),
       ("1.5", "run.threads = 1.5 is not allowed: it must be an integer"),
       ("'two'", "run.threads = 'two' is not allowed: it must be an integer")]


def short_case(threads: int) -> gd.Config:
    cfg = gd.Config.from_namelist_text(SHORT)
    cfg.run.threads = threads
    return cfg


def test_threads_is_a_run_field_of_default_one_described_and_echoed():
    assert gd.Config().run.threads == 1 and isinstance(gd.Config().run.threads, int)
    assert ALLOWED["run.threads"] == ("integer >= 1", "")
    row = [r for r in reference_markdown().splitlines() if r.startswith("| `threads` |")]
    assert len(row) == 1 and "| `1` |" in row[0] and "OpenMP" in row[0]
    echo = kernel.echo("&run threads = 3 /")
    assert "THREADS=3" in echo.replace(" ", "")
    cfg = gd.Config.from_namelist_text("&run threads = 3 /")
    assert cfg.run.threads == 3
    assert "threads = 3" in cfg.to_namelist_text()
    assert gd.Config.from_namelist_text(cfg.to_namelist_text()).run.threads == 3


@pytest.mark.parametrize("value, message", BAD)
def test_a_bad_thread_count_is_refused_by_the_kernel_and_the_solver(tmp_path, value, message):
    text = f"&run threads = {value} /\n"
    with pytest.raises(gd.ConfigError) as exc:
        gd.Config.from_namelist_text(text).validate()
    assert str(exc.value).startswith(message)
    nml = tmp_path / "c.nml"
    nml.write_text(text)
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "o.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert not (tmp_path / "o.h5").exists()


@pytest.mark.parametrize("value", [0, -1, 1.5, "two", "1.5"])
def test_a_bad_thread_count_is_refused_by_the_python_api(value):
    cfg = gd.default_config(total_mass=0.2)
    with pytest.raises(gd.ConfigError, match=r"^run\.threads = .* is not allowed: it must be"):
        cfg.set("run.threads", value)
        cfg.validate()
    with pytest.raises(gd.ConfigError, match=r"^run\.threads = .* is not allowed"):
        check_threads(value)
    with pytest.raises(gd.ConfigError, match=r"run\.threads = .* is not allowed"):
        gd.sweep(masses=[0.2], threads=value, out="never.h5", progress=False)
    assert not os.path.exists("never.h5")


@pytest.mark.parametrize("command", [["run"], ["sweep"], ["frf", "--frequencies", "30"]])
@pytest.mark.parametrize("value", ["0", "-2", "1.5", "two"])
def test_a_bad_threads_option_exits_2_naming_run_threads(capsys, command, value):
    with pytest.raises(SystemExit) as exc:
        main(command + ["--threads", value, "--out", "never.h5"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"run.threads = '{value}' is not allowed: it must be an integer >= 1" in err
    # the same value given as the field
    assert main(command + ["--set", f"run.threads={value}", "--out", "never.h5"]) == 2
    assert "run.threads = " in capsys.readouterr().err
    assert not os.path.exists("never.h5")


def test_a_run_on_two_threads_runs_and_the_kernel_steps_with_its_threads():
    two = gd.simulate(short_case(2), progress=False)
    assert kernel.threads() == 2            # the entries that stepped it set its threads
    one = gd.simulate(short_case(1), progress=False)
    assert kernel.threads() == 1
    assert two.complete and len(two.t) == len(one.t) > 100
    assert two.config.run.threads == 2 and "threads = 2" in two.namelist.lower()
    # the step's physics is the same: the same steps, the same time axis
    assert two.info["nsteps"] == one.info["nsteps"] and two.t[-1] == one.t[-1]


def test_the_solver_and_the_command_line_run_on_the_threads_asked(tmp_path, capsys):
    nml = tmp_path / "c.nml"
    short_case(2).to_namelist(nml)
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "solve.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    solved = gd.load(tmp_path / "solve.h5")
    assert solved.complete and solved.config.run.threads == 2
    out = tmp_path / "run.h5"
    assert main(["run", str(nml), "--threads", "3", "--out", str(out)]) == 0
    ran = gd.load(out)
    assert ran.complete and ran.config.run.threads == 3 and len(ran.t) == len(solved.t)
    assert main(["run", "--resume", str(out), "--threads", "2"]) == 2
    assert "--threads does not apply to --resume" in capsys.readouterr().err


def test_waiting_threads_spin_briefly_then_sleep_unless_the_user_chose_a_wait_policy():
    code = ("import os, granudamp; "
            "print(os.environ.get('OMP_WAIT_POLICY'), os.environ.get('GOMP_SPINCOUNT'))")
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}

    def policy(**chosen):
        return subprocess.run([sys.executable, "-c", code], env=env | chosen, capture_output=True,
                              text=True, check=True).stdout.split()

    assert policy() == ["PASSIVE", "1000"]
    # and libgomp, loaded by the kernel after them, took both
    shown = subprocess.run([sys.executable, "-c", "import granudamp.kernel"],
                           env=env | {"OMP_DISPLAY_ENV": "VERBOSE"}, capture_output=True,
                           text=True, check=True).stderr
    assert "OMP_WAIT_POLICY = 'PASSIVE'" in shown and "GOMP_SPINCOUNT = '1000'" in shown
    # the user's choice stands, and a spin count is not added to a policy the user set
    assert policy(OMP_WAIT_POLICY="ACTIVE") == ["ACTIVE", "None"]
    assert policy(GOMP_SPINCOUNT="50000") == ["None", "50000"]


def test_workers_times_threads_stay_within_the_cores_by_default():
    assert share_cores(None, None, cores=2) == 2           # one thread a worker
    assert share_cores(2, None, cores=2) == 1
    assert share_cores(3, None, cores=8) == 2
    assert share_cores(4, None, cores=2) == 1               # at least one worker
    assert share_cores(2, 3, cores=2) == 3                  # workers given: as given
    assert check_threads(None) is None and check_threads(2) == 2 and check_threads(2.0) == 2
    with pytest.raises(gd.ConfigError):
        check_threads(True)


def test_a_sweep_gives_each_case_its_threads_and_names_the_case_without_them(tmp_path,
                                                                            monkeypatch):
    import importlib

    sweep_module = importlib.import_module("granudamp.sweep")
    calls = []

    def note_it(name, text, *args):       # what would run, with its threads
        calls.append((name, gd.Config.from_namelist_text(text).run.threads, args[-1]))
        raise RuntimeError("not run")

    monkeypatch.setattr(sweep_module, "run_case", note_it)
    fast = ["run.cycles=6", "run.settle_time=0.01", "excitation.ramp_cycles=1"]
    res = gd.sweep(masses=[0.2, 0.4, 0.6], out=tmp_path / "o.h5", overrides=fast, workers=1,
                   progress=False, precision=None, threads=2)
    assert len(res.failed) == 3
    assert [(t_text, t) for _, t_text, t in calls] == [(1, 2)] * 3
    calls.clear()        # the case's own run.threads stands for --threads
    gd.sweep(masses=[0.2], out=tmp_path / "p.h5", overrides=fast + ["run.threads=3"],
             workers=1, progress=False, precision=None)
    assert [(t_text, t) for _, t_text, t in calls] == [(1, 3)]


def test_a_sweep_resumed_on_other_threads_keeps_its_cases(tmp_path):
    fast = ["run.cycles=6", "run.settle_time=0.01", "excitation.ramp_cycles=1"]
    out = tmp_path / "s.h5"
    first = gd.sweep(masses=[0.2], out=out, overrides=fast, workers=1, progress=False,
                     precision=None, threads=2, analysis_cycles=3)
    assert len(first.computed) == 1
    with h5py.File(out) as f:
        (name,) = list(f["cases"])
        assert f["cases"][name].attrs["threads"] == 2
    again = gd.sweep(masses=[0.2], out=out, overrides=fast, workers=1, progress=False,
                     precision=None, threads=1, analysis_cycles=3)
    assert again.skipped == first.computed and not again.computed


def test_a_frequency_response_steps_on_its_threads(tmp_path):
    out = tmp_path / "f.h5"
    res = gd.frf(frequencies=[30.0], masses=[0.2], out=out, cycles=3, precision=None,
                 overrides=["run.settle_time=0.01", "excitation.ramp_cycles=1"], threads=2,
                 workers=1, progress=False)
    assert res.computed == 1
    with h5py.File(out) as f:
        assert gd.Config.from_namelist_text(f.attrs["base_namelist"]).run.threads == 1
        (chain,) = list(f["chains"])
        step = f["chains"][chain]["steps"]["0"]
        assert gd.Config.from_namelist_text(step.attrs["namelist"]).run.threads == 2


def test_threads_beyond_the_cores_are_named_in_one_line():
    from granudamp.cores import oversubscription

    assert oversubscription(2, 1, cores=2) == "" and oversubscription(1, 2, cores=2) == ""
    assert oversubscription(16, 1, cores=2).startswith("16 threads on 2 cores:")
    assert oversubscription(2, 2, cores=2).startswith(
        "2 processes x 2 threads = 4 threads on 2 cores:")
    assert oversubscription(2, 1, cores=1).startswith("2 threads on 1 core:")
    assert oversubscription(1, 2, cores=1).startswith(
        "2 processes x 1 thread = 2 threads on 1 core:")


def test_the_command_line_warns_of_more_threads_than_cores(tmp_path, monkeypatch, capsys):
    import sys

    import granudamp as gd
    from granudamp.cli import main

    def stop(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(gd, "simulate", stop)
    monkeypatch.setattr(sys.modules["granudamp.cores"], "available_cores", lambda: 2)
    assert main(["run", "spheres", "--threads", "16", "--out", str(tmp_path / "r.h5")]) == 130
    assert "granudamp: warning: 16 threads on 2 cores:" in capsys.readouterr().err
    assert main(["run", "spheres", "--threads", "2", "--out", str(tmp_path / "r.h5")]) == 130
    assert "take turns" not in capsys.readouterr().err
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    assert main(["run", "spheres", "--threads", "2", "--replicas", "2",
                 "--out", str(tmp_path / "r.h5")]) == 130      # one process of 2 threads
    err = capsys.readouterr().err
    assert "on 1 process:" in err and "take turns" not in err


def test_a_sweep_and_a_frequency_response_warn_of_more_threads_than_cores(tmp_path,
                                                                          monkeypatch):
    """The sweep and the frequency response count the processes they start: 2 of 2
    threads on 2 cores are named, 2 of 1 thread are not (no case is run here)."""
    import sys

    import granudamp as gd

    monkeypatch.setattr(sys.modules["granudamp.cores"], "available_cores", lambda: 2)
    monkeypatch.setattr(sys.modules["granudamp.sweep"], "_execute", lambda *a: iter(()))
    with pytest.warns(RuntimeWarning, match=r"2 processes x 2 threads = 4 threads on 2 cores"):
        gd.sweep(masses=[0.2, 0.4], workers=2, threads=2, progress=False,
                 out=tmp_path / "a.h5")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        gd.sweep(masses=[0.2, 0.4], workers=2, threads=1, progress=False,
                 out=tmp_path / "b.h5")
    monkeypatch.setattr(sys.modules["granudamp.frf"], "worker_pool",
                        lambda n: (_ for _ in ()).throw(KeyboardInterrupt))
    with pytest.warns(RuntimeWarning, match=r"2 processes x 2 threads = "):
        with pytest.raises(KeyboardInterrupt):
            gd.frf(frequencies=[25.0], masses=[0.3, 0.5], workers=2, threads=2,
                   progress=False, out=tmp_path / "f.h5")
