"""The mass sweep: one HDF5 file, resumable after kill -9, local or on a Dask cluster."""

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import granudamp as gd
from granudamp.sweep import default_case_path
from granudamp.sweepfile import SUMMARY_COLUMNS

FAST = ["run.cycles=6", "run.settle_time=0.01", "excitation.ramp_cycles=1"]
MASSES = [0.2, 0.4, 0.6]


def small_sweep(out, **kw):
    kw.setdefault("precision", None)          # fixed length: run.cycles exactly
    return gd.sweep(masses=kw.pop("masses", MASSES), out=out, overrides=FAST, analysis_cycles=3,
                    progress=False, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "ref.h5"
    return small_sweep(out, workers=2)


def test_sweep_file_holds_every_case_and_a_summary_with_units(reference):
    s = reference.summary
    assert reference.names == ["m0.2kg_a1_fauto", "m0.4kg_a1_fauto", "m0.6kg_a1_fauto"]
    np.testing.assert_allclose(s["total_mass"], MASSES, atol=0.031 / 2)
    assert set(SUMMARY_COLUMNS) <= set(s)
    assert np.all(s["xi"] > 0) and np.all(np.isfinite(s["m_eq"]))
    np.testing.assert_allclose(s["m_rel"], s["total_mass"] - s["m_eq"], rtol=1e-12)
    # 6-cycle runs at the default step t_c/32 close to 1e-7..1.3e-4 (it falls as dt^2,
    # benchmarks/bench_timestep.py); a case missing from the ledger would be O(1)
    assert np.all(s["energy_closure"] < 5e-4) and np.all(s["energy_closure"] > 0)
    with h5py.File(reference.path) as f:
        assert f.attrs["format"] == "granudamp-sweep"
        for name in reference.names:
            g = f["cases"][name]
            cfg = gd.Config.from_namelist_text(g.attrs["namelist"])
            assert cfg.run.cycles == 6
            assert g.attrs["units:m_eq"] == "kg"
            for k, v in g.attrs.items():       # every number of the case says its unit
                if not k.startswith("units:") and np.issubdtype(np.asarray(v).dtype, np.number):
                    assert f"units:{k}" in g.attrs, k
            assert (g.attrs["units:frequency"], g.attrs["units:wall_time"]) == ("Hz", "s")
            assert len(g["series/t"]) > 3 * 50
            parts = sum(g["xi_by_mechanism"][k][()] for k in g["xi_by_mechanism"])
            assert parts == pytest.approx(g.attrs["xi"], rel=1e-12)
            # an energy per cycle is in J/cycle, as the printed analysis says it
            assert g.attrs["units:W_f"] == "J/cycle"
            assert {d.attrs["units"] for d in g["dissipation_per_cycle"].values()} == {"J/cycle"}
        for k in f["summary"]:
            assert "units" in f["summary"][k].attrs
        assert f["summary"]["W_f"].attrs["units"] == "J/cycle"


def test_default_case_is_installed_and_readable_by_the_solver(tmp_path):
    from conftest import solver_path

    text = default_case_path().read_text()
    assert "&granules" in text and gd.Config.from_namelist(default_case_path()) == gd.Config()
    nml = tmp_path / "short.nml"
    # the solver reads the whole default case: validate through it with a 1-cycle copy
    import re

    short = re.sub(r"\bcycles = \d+", "cycles = 1", text).replace("total_mass = 5.0", "total_mass = 0.3")
    assert short != text
    nml.write_text(short)
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "x.h5")], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr
    assert gd.load(tmp_path / "x.h5").info["number"] == 10


def test_killed_sweep_keeps_finished_cases_and_resumes_only_the_missing(tmp_path, reference):
    out = tmp_path / "killed.h5"
    cmd = [sys.executable, "-m", "granudamp", "sweep", "--out", str(out), "--workers", "1",
           "--masses", *map(str, MASSES), "--analysis-cycles", "3", "--fixed-length"]
    for s in FAST:
        cmd += ["--set", s]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 300
    n = 0
    while time.time() < deadline and proc.poll() is None:
        n = len(gd.load_sweep(out).names) if out.exists() else 0
        if n >= 1:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert 1 <= n < len(MASSES), "the kill did not land half-way"
    kept = gd.load_sweep(out)            # readable after kill -9
    assert 1 <= len(kept.names) < len(MASSES)
    again = small_sweep(out, workers=1)
    assert sorted(again.skipped) == sorted(kept.names)
    assert sorted(again.computed + again.skipped) == sorted(reference.names)
    assert again.names == reference.names
    for k in ("m_eq", "xi", "X", "C_eq"):
        np.testing.assert_array_equal(again.summary[k], reference.summary[k])


def _as_written_before_the_units_changed(out):
    """Give the sweep at `out` the units attributes granudamp wrote before 74b61a0 (a
    case's own numbers, its counts and settings without a unit) and 4b8aa2e (an energy
    per cycle in 'J'; the summary's correlation_cycles in '-'), with h5py, as those
    versions wrote them: only attributes, the numbers as they are."""
    own = ("wall_time", "number", "frequency", "acceleration", "frequency_requested",
           "lattice_violations", "energy_closure", "precision_reached", "cycles_run",
           "threads", "checks", "replicas")

    def older(name, obj):
        if obj.attrs.get("units") == "J/cycle":
            obj.attrs["units"] = "J"
    for case in (out.parent / (out.stem + ".cases")).glob("*.h5"):
        with h5py.File(case, "r+") as g:
            for k in list(g.attrs):
                if k.removeprefix("units:") in own or k.startswith("units:setting:"):
                    if k.startswith("units:"):
                        del g.attrs[k]
                elif k.startswith("units:") and g.attrs[k] == "J/cycle":
                    g.attrs[k] = "J"
            g.visititems(older)
    with h5py.File(out, "r+") as f:
        f["summary"].visititems(older)
        f["summary/correlation_cycles"].attrs["units"] = "-"


def _units_and_numbers(case):
    """Every units attribute of a case file, and every other attribute and dataset."""
    units, numbers = {}, {}

    def visit(name, obj):
        for k, v in obj.attrs.items():
            (units if k == "units" or k.startswith("units:") else numbers)[f"{name}@{k}"] = v
        if isinstance(obj, h5py.Dataset):
            numbers[name] = obj[()]
    with h5py.File(case, "r") as g:
        visit("/", g)
        g.visititems(visit)
    return units, numbers


def test_a_sweep_resumed_on_an_older_file_brings_its_units_up_to_date(tmp_path):
    """A sweep resumed on a file of an older version added its new cases in J/cycle, with
    every number's unit, beside old cases in J and without them: one file said two
    things. The old cases' units attributes become those of the new cases (their numbers
    as they were), said in one line; a unit no version wrote for the quantity is refused."""
    import re
    import warnings

    out = tmp_path / "s.h5"
    small_sweep(out, masses=[0.2], workers=1)
    _as_written_before_the_units_changed(out)
    old = tmp_path / "s.cases" / "m0.2kg_a1_fauto.h5"
    units_before, numbers_before = _units_and_numbers(old)
    assert units_before["/@units:W_f"] == "J" and "/@units:wall_time" not in units_before
    with pytest.warns(RuntimeWarning) as caught:
        res = small_sweep(out, masses=[0.2, 0.4], workers=1)
    assert res.computed == ["m0.4kg_a1_fauto"] and res.skipped == ["m0.2kg_a1_fauto"]
    said = [str(w.message) for w in caught if "units" in str(w.message)]
    assert len(said) == 1 and said[0].startswith(
        f"{out}: 1 finished case written by an older granudamp had older units attributes, "
        "now those of the new cases ("), said
    assert re.search(r"\(\d+ energies per cycle from 'J' to 'J/cycle', \d+ numbers without a "
                     r"unit are given theirs\); no number was changed$", said[0]), said
    units_after, numbers_after = _units_and_numbers(old)
    new_units, _ = _units_and_numbers(tmp_path / "s.cases" / "m0.4kg_a1_fauto.h5")
    assert units_after == new_units                   # the file says one thing
    assert units_after["/@units:W_f"] == "J/cycle" and units_after["/@units:wall_time"] == "s"
    assert numbers_after.keys() == numbers_before.keys()
    for k, v in numbers_before.items():               # and no number changed
        np.testing.assert_array_equal(numbers_after[k], v, err_msg=k)
    with h5py.File(out) as f:
        assert f["summary/W_f"].attrs["units"] == "J/cycle"
        assert f["summary/correlation_cycles"].attrs["units"] == "cycles"
    with warnings.catch_warnings():                   # once: nothing is left to say
        warnings.simplefilter("error")
        small_sweep(out, masses=[0.2, 0.4], workers=1)

    with h5py.File(old, "r+") as g:                   # a unit of another quantity
        g.attrs["units:W_f"] = "kg"
    before = old.read_bytes()
    with pytest.raises(gd.ConfigError, match=rf"^{out}: case m0.2kg_a1_fauto gives W_f in "
                       r"'kg', where its cases are now written in 'J/cycle', and no version "
                       r"of granudamp wrote 'kg' for it \(allowed: 'J', 'J/cycle'\); use "
                       r"another --out, or --overwrite to start again$"):
        small_sweep(out, masses=[0.2, 0.4, 0.6], workers=1)
    assert old.read_bytes() == before
    assert not (tmp_path / "s.cases" / "m0.6kg_a1_fauto.h5").exists()


def test_a_changed_case_is_not_mixed_into_an_old_file(tmp_path, reference):
    out = tmp_path / "s.h5"
    small_sweep(out, masses=[0.2], workers=1)
    with pytest.raises(gd.ConfigError, match="different case configuration"):
        gd.sweep(masses=[0.2], out=out, overrides=FAST + ["contact.mu_wall=0.2"], progress=False,
                 analysis_cycles=3, precision=None)
    with pytest.raises(gd.ConfigError, match="precision"):   # nor one run to another precision
        gd.sweep(masses=[0.2], out=out, overrides=FAST, progress=False, analysis_cycles=3,
                 precision=0.05)


@pytest.mark.parametrize("address", ["localhost", "http://127.0.0.1:8786"])
def test_a_scheduler_that_cannot_be_reached_leaves_the_file_as_it_was(tmp_path, address):
    """--overwrite with a mistyped --scheduler removed every finished case and then failed
    to connect.  The scheduler is reached first: refused in one line naming --scheduler and
    its value, exit status 2, every case file kept; a finished sweep is still read without
    its cluster."""
    out = tmp_path / "s.h5"
    small_sweep(out, masses=[0.2], workers=1)
    kept = sorted(p.name for p in (tmp_path / "s.cases").iterdir())
    assert kept
    with pytest.raises(gd.ConfigError, match=f"--scheduler '{address}': cannot connect"):
        small_sweep(out, masses=[0.2], scheduler=address, overwrite=True)
    assert sorted(p.name for p in (tmp_path / "s.cases").iterdir()) == kept
    proc = subprocess.run([sys.executable, "-m", "granudamp", "sweep", "--masses", "0.2",
                           "--fixed-length", "--analysis-cycles", "3",
                           *[a for kv in FAST for a in ("--set", kv)], "--out", str(out),
                           "--scheduler", address, "--overwrite"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "--scheduler" in proc.stderr, proc.stderr
    assert sorted(p.name for p in (tmp_path / "s.cases").iterdir()) == kept
    again = small_sweep(out, masses=[0.2], scheduler=address)      # nothing left to run
    assert again.computed == [] and again.names == ["m0.2kg_a1_fauto"]


def _closed_port() -> int:
    """A local port where nothing listens (bound, then closed)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_scheduler_that_does_not_answer_is_refused_within_seconds(tmp_path):
    """Where nothing listens, Dask waits its 30 s connect timeout: the sweep waits 5 s
    (--connect-timeout), then one line naming the address and what to check, and the
    exit status of a resource that cannot be used (3), not of bad input; nothing is
    written."""
    pytest.importorskip("dask.distributed")
    from granudamp.errors import UnreachableError

    address = f"tcp://127.0.0.1:{_closed_port()}"
    out = tmp_path / "s.h5"
    t0 = time.monotonic()
    with pytest.raises(UnreachableError, match=rf"^--scheduler '{address}': no Dask "
                       r"scheduler answered there within 5 s \(Connection refused\); check "
                       r"that `dask scheduler` is running"):
        small_sweep(out, masses=[0.2], scheduler=address)
    assert time.monotonic() - t0 < 15
    assert list(tmp_path.iterdir()) == []
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "granudamp", "sweep", "--masses", "0.2",
                           "--out", str(out), "--scheduler", address,
                           "--connect-timeout", "1"], capture_output=True, text=True,
                          timeout=30)
    assert time.monotonic() - t0 < 15
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.splitlines() == [
        f"granudamp sweep: error: --scheduler '{address}': no Dask scheduler answered there "
        "within 1 s (Connection refused); check that `dask scheduler` is running on that host and printed this "
        "address (its port too) and that this machine can reach it (a firewall, a VPN), or "
        "give --connect-timeout a longer wait (nothing was computed or removed)"]
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(gd.ConfigError, match=r"connect_timeout = 0 is not allowed: it must "
                       r"be a number of seconds > 0"):
        small_sweep(out, masses=[0.2], scheduler=address, connect_timeout=0)
    from granudamp.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["sweep", "--scheduler", address, "--connect-timeout", "-1"])
    assert exc.value.code == 2


def test_a_connect_timeout_without_a_scheduler_is_refused(tmp_path, capsys):
    """--connect-timeout waits for --scheduler: given alone it was accepted and ignored."""
    from granudamp.cli import main

    out = tmp_path / "s.h5"
    assert main(["sweep", "--masses", "0.2", "--out", str(out), "--connect-timeout", "3"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "granudamp sweep: error: --connect-timeout 3 is the wait for a Dask scheduler: give it "
        "with --scheduler ADDRESS, or leave it out"]
    assert not out.exists()


def test_a_scheduler_host_without_an_address_is_bad_input(tmp_path, monkeypatch):
    """A host name that does not resolve is a typo more often than a service down: it is
    refused as bad input (ConfigError, exit 2) naming the host, before Dask is asked."""
    import socket

    pytest.importorskip("dask.distributed")

    def no_address(*args, **kwargs):
        raise socket.gaierror(socket.EAI_NONAME, "Name or service not known")

    monkeypatch.setattr(socket, "getaddrinfo", no_address)
    with pytest.raises(gd.ConfigError, match=r"^--scheduler 'tcp://no-such-host:8786': the "
                       r"host 'no-such-host' has no address \(Name or service not known\)"):
        small_sweep(tmp_path / "s.h5", masses=[0.2], scheduler="tcp://no-such-host:8786")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_dask_cluster_gives_the_local_results(tmp_path, reference):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        res = small_sweep(tmp_path / "dask.h5", scheduler=cluster.scheduler_address)
    assert res.names == reference.names
    for k in ("m_eq", "m_rel", "xi", "C_eq", "X"):
        np.testing.assert_array_equal(res.summary[k], reference.summary[k])


@pytest.mark.slow
def test_figures_are_redrawn_from_the_file_alone(tmp_path, reference):
    from granudamp.cli import main

    assert main(["plot", str(reference.path), "--figures", str(tmp_path / "figs"), "--loops"]) == 0
    for name in reference.names:
        assert (tmp_path / "figs" / name / "lissajous.png").stat().st_size > 5000
    for stem in ("fig5_damping_ratio_relative_mass", "fig6_relative_and_equivalent_mass",
                 "xi_by_mechanism"):
        for ext in ("png", "pdf"):
            p = tmp_path / "figs" / f"{stem}.{ext}"
            assert p.stat().st_size > 5000, p


def test_cli_analyze_prints_a_table_with_units_and_writes_figures(tmp_path, capsys):
    from granudamp.cli import main

    cfg = gd.default_config(total_mass=0.3)
    cfg.run.cycles = 4
    cfg.run.settle_time = 0.01
    path = gd.simulate(cfg, progress=False).to_hdf5(tmp_path / "r.h5")
    assert main(["analyze", str(path), "--cycles", "2", "--figures", str(tmp_path / "f")]) == 0
    out = capsys.readouterr().out
    for word in ("m_eq", "kg", "xi", "xi[friction_granule]", "rotational_share"):
        assert word in out
    assert (tmp_path / "f" / "lissajous.png").exists()
    assert (tmp_path / "f" / "time_histories.pdf").exists()


@pytest.mark.slow
def test_sweep_grid_over_accelerations_and_frequencies(tmp_path):
    res = gd.sweep(masses=[0.3], accelerations=[1.0, 2.0], frequencies=[0.0, 31.0],
                   out=tmp_path / "grid.h5", overrides=FAST, analysis_cycles=3, workers=2,
                   progress=False, precision=None)
    assert res.names == ["m0.3kg_a1_fauto", "m0.3kg_a1_f31Hz", "m0.3kg_a2_fauto", "m0.3kg_a2_f31Hz"]
    s = res.summary
    np.testing.assert_array_equal(s["acceleration"], [1, 1, 2, 2])
    np.testing.assert_array_equal(s["frequency_requested"], [0, 31, 0, 31])
    assert s["frequency"][1] == pytest.approx(31.0)
    # twice the base acceleration, twice the response (at the same frequency, roughly linear)
    assert 1.5 < s["X"][2] / s["X"][0] < 2.5
    from granudamp.plotting import sweep_figures
    assert len(sweep_figures(res.path, tmp_path / "f")) == 6


def test_a_failing_case_is_reported_and_the_others_are_kept(tmp_path, capsys):
    from granudamp.cli import main

    out = tmp_path / "f.h5"
    # a floor so soft that 9 rows of granules sink by more than r/2; one row does not
    args = ["sweep", "--out", str(out), "--masses", "0.2", "5", "--workers", "2",
            "--analysis-cycles", "3", "--fixed-length", "--set", "contact.k_wall=1e4"]
    for s in FAST:
        args += ["--set", s]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "case m5kg_a1_fauto failed" in err and "radius/2" in err
    kept = gd.load_sweep(out)
    assert kept.names == ["m0.2kg_a1_fauto"]


def tiny_record(name):
    """One real finished case (a single granule, 2 cycles), as a sweep records it."""
    from granudamp.sweep import case_grid, run_case

    base = gd.Config()
    for s in ("run.cycles=2", "run.settle_time=0.01"):
        base.set(*s.split("="))
    (_, cfg), = case_grid(base, [0.031], [1.0], [0.0])
    return dict(run_case(name, cfg.to_namelist_text(), 1, None, None), name=name)


@pytest.mark.slow
def test_recording_a_case_writes_its_own_file_and_the_index_rarely(tmp_path, monkeypatch):
    """The cost of a recorded case must not grow with the cases before it: each case is
    one new file, and the index is rebuilt only when the cases it lacks outnumber those
    it lists (log2 N times for N cases), never rewritten per case."""
    from granudamp import sweepfile

    out = tmp_path / "many.h5"
    names = [f"c{k:03d}" for k in range(100)]
    sweepfile.init_file(out, gd.Config(), {"analysis_cycles": 1}, names)
    record = tiny_record("c000")
    rebuilds = []
    real = sweepfile.rebuild_index
    monkeypatch.setattr(sweepfile, "rebuild_index",
                        lambda path, order=None: rebuilds.append(1) or real(path, order))
    store = sweepfile.CaseStore(out, names)
    stamps = {}
    for name in names:
        store.record(dict(record, name=name))
        if name == "c010":
            stamps = {p: p.stat().st_mtime_ns for p in sweepfile.case_dir(out).glob("*.h5")}
    store.close()
    assert len(rebuilds) <= 8, len(rebuilds)           # 8, 16, 32, 64, then the close
    for p, t in stamps.items():                         # written once, never again
        assert p.stat().st_mtime_ns == t
    res = gd.load_sweep(out)
    assert res.names == names
    np.testing.assert_array_equal(res.summary["xi"], np.full(100, record["analysis"]["xi"]))


def test_an_index_behind_its_case_files_is_brought_up_to_date_when_read(tmp_path):
    from granudamp import sweepfile

    out = tmp_path / "behind.h5"
    names = ["a", "b", "c"]
    sweepfile.init_file(out, gd.Config(), {"analysis_cycles": 1}, names)
    store = sweepfile.CaseStore(out, names)
    record = tiny_record("a")
    for name in names:                      # three cases: below the first rebuild
        store.record(dict(record, name=name))
    with h5py.File(out) as f:
        assert len(f["cases"]) == 0         # as a kill -9 would leave it
    assert gd.load_sweep(out).names == names
    with h5py.File(out) as f:               # the index was rebuilt, links and all
        assert sorted(f["cases"]) == names
        assert f["cases/b"].attrs["xi"] == record["analysis"]["xi"]


def test_a_sweep_file_of_the_one_file_layout_is_still_read_and_resumed(tmp_path, reference):
    """Files written before the case files (every case inside the one file) still load,
    and a resumed sweep moves their cases out to case files."""
    from granudamp import sweepfile

    old = tmp_path / "old.h5"
    with h5py.File(reference.path) as f, h5py.File(old, "w") as g:
        for k, v in f.attrs.items():
            if k != "case_order":
                g.attrs[k] = v
        for name in f["cases"]:
            f.copy(f["cases"][name], g.require_group("cases"), name=name)   # inline groups
        f.copy(f["summary"], g, name="summary")
    assert gd.load_sweep(old).names == reference.names
    again = small_sweep(old, workers=1)
    assert sorted(again.skipped) == sorted(reference.names) and not again.computed
    assert sorted(p.stem for p in sweepfile.case_dir(old).glob("*.h5")) == sorted(reference.names)
    for k in ("m_eq", "xi"):
        np.testing.assert_array_equal(again.summary[k], reference.summary[k])


def test_each_case_records_its_cpu_time_and_where_it_went(reference):
    s = reference.summary
    with h5py.File(reference.path) as f:
        for k in ("cpu_time", "kernel_cpu_time", "settle_cpu_time", "check_cpu_time"):
            assert f["summary"][k].attrs["units"] == "s"
        threads = [f["cases"][n].attrs["threads"] for n in reference.names]
    parts = s["kernel_cpu_time"] + s["settle_cpu_time"] + s["check_cpu_time"]
    assert np.all(s["kernel_cpu_time"] > 0) and np.all(s["settle_cpu_time"] > 0)
    assert np.all(s["check_cpu_time"] == 0)            # fixed length: no precision checks
    assert np.all(parts <= s["cpu_time"]) and np.all(s["cpu_time"] <= s["wall_time"] * 1.05)
    # the steps dominate a case; the cases of more granules cost more per cycle
    assert np.all(s["kernel_cpu_time"] > 0.5 * s["cpu_time"])
    assert threads == [1, 1, 1]


def test_the_costliest_cases_start_first_and_a_lone_case_gets_the_cores(tmp_path, monkeypatch):
    """A list schedule finishes soonest when its longest jobs start first; the cost of a
    case per cycle is its granules times its steps per cycle, so a case of more granules
    at a lower frequency (more steps a cycle) goes first."""
    import importlib

    from granudamp.sweep import case_cost, case_threads, longest_first, makespan, _Job

    calls = []

    def note_it(name, text, *args):         # what would run, in order, with its threads
        calls.append((name, args[-1]))
        raise RuntimeError("not run")

    monkeypatch.setattr(importlib.import_module("granudamp.sweep"), "run_case", note_it)
    res = gd.sweep(masses=[0.2, 0.6], frequencies=[40.0, 20.0], out=tmp_path / "o.h5",
                   overrides=FAST, workers=1, progress=False, precision=None)
    assert len(res.failed) == 4
    assert [n for n, _ in calls] == ["m0.6kg_a1_f20Hz", "m0.2kg_a1_f20Hz",
                                     "m0.6kg_a1_f40Hz", "m0.2kg_a1_f40Hz"]
    cores = os.cpu_count() or 1
    assert [t for _, t in calls] == [case_threads(cores, k) for k in (4, 3, 2, 1)]
    # the kernel's estimate: twice the frequency, about half the steps per cycle (the
    # settling adds the same to both: a tenth of the slow one's 100 cycles)
    base = gd.default_config(total_mass=0.6)
    base.run.cycles = 100
    slow, fast = base.copy(), base.copy()
    slow.excitation.frequency, fast.excitation.frequency = 20.0, 40.0
    job = _Job(None, None, None)
    assert 1.6 < case_cost(slow, job) / case_cost(fast, job) < 2.5
    assert longest_first(["a", "b", "c"], {"a": 1.0, "b": 3.0, "c": 1.0}) == ["b", "a", "c"]
    # on two workers the long job first ends with both busy; last, it runs alone
    assert makespan([5, 1, 1, 1, 1, 1], 2) == 5
    assert makespan([1, 1, 1, 1, 1, 5], 2) == 7
    assert makespan([5, 1, 1, 1, 1, 1], 1) == 10
    # one thread a case while the cases fill the cores, the cores shared when fewer
    assert [case_threads(2, k) for k in (7, 2, 1)] == [1, 1, 2]
    assert [case_threads(8, k) for k in (9, 8, 4, 3, 1)] == [1, 1, 2, 2, 8]


def test_a_warning_of_a_sweep_case_names_the_case(monkeypatch):
    import warnings

    sweep_module = sys.modules["granudamp.sweep"]     # granudamp.sweep is also the function

    def warn_and_return(*args):
        warnings.warn("warning: the bed was still moving", RuntimeWarning)
        return {"name": args[0]}
    monkeypatch.setattr(sweep_module, "_run_case", warn_and_return)
    with warnings.catch_warnings(record=True) as caught:     # nothing leaks from the case
        warnings.simplefilter("always")
        record = sweep_module.run_case("m2kg_a1_fauto", "", None, None, None)
    assert caught == []
    assert record["warnings"] == [(RuntimeWarning, "warning: the bed was still moving")]
    with pytest.warns(RuntimeWarning) as rec:
        sweep_module._warn_for_case("m2kg_a1_fauto", record["warnings"])
    assert str(rec[0].message) == "the bed was still moving (case m2kg_a1_fauto)"
    # a filter the user set on the message holds in the case and when it is raised again
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.filterwarnings("ignore", message="warning: the bed was still moving")
        assert sweep_module.run_case("m2kg_a1_fauto", "", None, None, None)["warnings"] == []
        warnings.filterwarnings("ignore", message="the bed was still moving")
        sweep_module._warn_for_case("m2kg_a1_fauto", record["warnings"])
    assert caught == []


def test_a_failed_sweep_case_keeps_its_warnings_with_its_error(monkeypatch):
    import pickle
    import warnings

    sweep_module = sys.modules["granudamp.sweep"]

    def warn_and_fail(*args):
        warnings.warn("warning: the energy ledger closes only to 0.1", RuntimeWarning)
        raise ValueError("the run blew up")
    monkeypatch.setattr(sweep_module, "_run_case", warn_and_fail)
    with pytest.raises(ValueError) as exc:
        sweep_module.run_case("m2kg_a1_fauto", "", None, None, None)
    back = pickle.loads(pickle.dumps(exc.value))           # as from a worker process
    assert back.case_warnings == [(RuntimeWarning,
                                   "warning: the energy ledger closes only to 0.1")]
