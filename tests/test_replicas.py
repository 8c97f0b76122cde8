"""Error bars across runs: replicas of a case and their pooled estimate.

A bed keeps one arrangement for longer than a run, so each run's mean carries an
offset of its own that no error computed within the run can see.  The synthetic
runs here have that character: a per-run random offset plus noise correlated
over several cycles.  Over many independent sets of runs, the pooled errors must
match the scatter of the pooled estimates, and the errors within the runs alone
must not (they undercover by the factor that offset adds).
"""

import numpy as np
import pytest

from granudamp.statistics import (MIN_REPLICAS_BETWEEN, estimate_with_error, pool_estimates,
                                  pool_replicas)


def correlated_runs(rng, runs, cycles, offset_sd, noise_sd=0.1, rho=0.8, mean=1.0):
    """`runs` records of `cycles` cycle values: mean + a per-run offset + AR(1) noise."""
    z = np.empty((runs, cycles))
    z[:, 0] = rng.standard_normal(runs)
    kicks = rng.standard_normal((runs, cycles)) * np.sqrt(1 - rho**2)
    for k in range(1, cycles):
        z[:, k] = rho * z[:, k - 1] + kicks[:, k]
    return mean + offset_sd * rng.standard_normal((runs, 1)) + noise_sd * z


def _experiments(rng, sets, runs, offset_sd, cycles=200):
    """Pooled estimates of `sets` independent sets of `runs` runs each."""
    out = {"value": [], "error": [], "within": [], "single": [], "single_error": []}
    for _ in range(sets):
        y = correlated_runs(rng, runs, cycles, offset_sd)
        est = [estimate_with_error(lambda q: q[0], row[:, None]) for row in y]
        p = pool_replicas([e[0] for e in est], [e[1] for e in est])
        out["value"].append(p.value)
        out["error"].append(p.error)
        out["within"].append(p.within_error)
        out["single"].append(est[0][0])
        out["single_error"].append(est[0][1])
    return {k: np.asarray(v) for k, v in out.items()}


def _rms(a):
    return float(np.sqrt(np.mean(np.square(a))))


@pytest.mark.parametrize("runs", [2, 4])
def test_pooled_errors_match_the_scatter_between_independent_sets_of_runs(runs):
    # the per-run offset (0.03) is twice the within-run error of the mean (about 0.015)
    e = _experiments(np.random.default_rng(19 + runs), 300, runs, offset_sd=0.03)
    scatter = float(e["value"].std(ddof=1))
    assert abs(e["value"].mean() - 1.0) < 3 * scatter / np.sqrt(len(e["value"]))
    assert 0.85 < _rms(e["error"]) / scatter < 1.2
    # the errors within the runs alone undercover: this is what a single run reports
    assert _rms(e["within"]) / scatter < 0.6
    assert _rms(e["single_error"]) / float(e["single"].std(ddof=1)) < 0.65


def test_pooling_adds_nothing_when_the_runs_agree_within_their_errors():
    # long records: the within-run errors are then right on their own
    e = _experiments(np.random.default_rng(7), 300, 4, offset_sd=0.0, cycles=800)
    scatter = float(e["value"].std(ddof=1))
    assert 0.85 < _rms(e["within"]) / scatter < 1.2       # the within-run errors are right
    assert 0.9 < _rms(e["error"]) / scatter < 1.35        # and pooling stays near them
    assert np.all(e["error"] >= e["within"] * (1 - 1e-12))


def test_ratios_are_pooled_from_the_cycle_means_and_their_errors_hold():
    """g = numerator mean / denominator mean (as m_eq and xi are), each run offset."""
    rng = np.random.default_rng(5)
    g = lambda q: q[0] / q[1]  # noqa: E731
    values, errors, within = [], [], []
    for _ in range(250):
        num = correlated_runs(rng, 4, 150, 0.03, mean=1.0)
        den = correlated_runs(rng, 4, 150, 0.02, mean=2.0, noise_sd=0.3)
        tables = [np.column_stack([a, b]) for a, b in zip(num, den)]
        p = pool_estimates(g, tables)
        means = np.array([t.mean(axis=0) for t in tables])
        assert p.value == pytest.approx(g(p.weights @ means), rel=1e-12)
        values.append(p.value)
        errors.append(p.error)
        within.append(p.within_error)
    scatter = float(np.std(values, ddof=1))
    assert abs(np.mean(values) - 0.5) < 3 * scatter / np.sqrt(len(values))
    assert 0.85 < _rms(errors) / scatter < 1.2
    assert _rms(within) / scatter < 0.75


def test_pool_of_known_numbers():
    # equal errors: the plain mean; tau^2 from DerSimonian-Laird by hand
    theta, s = np.array([1.0, 2.0, 3.0]), np.array([0.5, 0.5, 0.5])
    p = pool_replicas(theta, s)
    Q = np.sum((theta - 2.0) ** 2) / 0.25                      # 8
    tau2 = (Q - 2) / (12.0 - 48.0 / 12.0)                       # (8 - 2) / 8 = 0.75
    assert p.value == pytest.approx(2.0)
    assert p.between_sd == pytest.approx(np.sqrt(tau2))
    assert p.within_error == pytest.approx(0.5 / np.sqrt(3))
    assert p.error == pytest.approx(np.sqrt(np.var(theta, ddof=1) / 3))   # q = 1 here
    assert p.note == "" and p.ratio > 1
    # one run is its own estimate and says its error misses the between-run scatter
    one = pool_replicas([0.04], [0.001])
    assert (one.value, one.error) == (0.04, 0.001) and "one run" in one.note
    assert "degree of freedom" in pool_replicas([1.0, 1.1], [0.1, 0.1]).note
    assert MIN_REPLICAS_BETWEEN == 3
    # a mechanism that dissipates nothing in every run; one run without scatter
    assert pool_replicas([0.0, 0.0], [0.0, 0.0]).error == 0.0
    p = pool_replicas([1.0, 2.0, 3.0], [0.0, 0.5, 0.5])
    assert np.isfinite(p.error) and p.error >= np.std([1.0, 2.0, 3.0], ddof=1) / 3
    with pytest.raises(ValueError, match="one error per value"):
        pool_replicas([1.0, 2.0], [0.1])


# ---------------------------------------------------------------- a real bed

import h5py  # noqa: E402

import granudamp as gd  # noqa: E402
from granudamp.errors import ConfigError  # noqa: E402
from granudamp.replicas import replica_path, replica_state, settled_bed  # noqa: E402
from granudamp.simulate import run_replicas  # noqa: E402
from granudamp.result import load_replicas, replica_of  # noqa: E402
from granudamp.sweep import default_case_path  # noqa: E402


def one_kg_case(cycles=20):
    """The 1 kg default case (32 granules, a flying bed whose arrangement lasts)."""
    cfg = gd.Config.from_namelist(default_case_path())
    cfg.granules.total_mass = 1.0
    cfg.output.granule_every = 0
    cfg.run.cycles = cycles
    return cfg


def test_a_replica_set_says_when_its_replicas_are_not_steady_and_gives_units():
    """Pooling replicas that drift averages a transient: the set says so in one line (and
    which replica, with its drift), and its table names each estimate's unit."""
    from types import SimpleNamespace

    from granudamp.cycles import Steadiness
    from granudamp.replicas import ReplicaSet

    def analysed(steady, drift):
        return SimpleNamespace(steady=Steadiness(steady=steady, drift=drift, tolerance=0.05,
                                                 amplitudes=np.ones(12), drift_error=0.02))

    pooled = {"m_eq": pool_replicas([1.0, 1.1, 1.2], [0.1, 0.1, 0.1]),
              "xi": pool_replicas([0.03, 0.031, 0.029], [0.001, 0.001, 0.001])}
    drifting = ReplicaSet(results=[None] * 3, pooled=pooled, seeds=[1, 2, 3],
                          analyses=[analysed(True, 0.01), analysed(False, 0.76),
                                    analysed(False, 0.3)])
    note = drifting.unsteady_note
    assert note.startswith("2 of 3 replicas are not steady (replica 1: NOT steady: "
                           "amplitude drift +76.0 %"), note
    text = str(drifting)
    assert f"note: {note}" in text
    rows = {line.split()[0]: line.split()[-1] for line in text.splitlines()[2:]
            if not line.startswith("note")}
    assert rows == {"m_eq": "kg", "xi": "-"}
    steady = ReplicaSet(results=[None] * 3, pooled=pooled, seeds=[1, 2, 3],
                        analyses=[analysed(True, 0.01)] * 3)
    assert steady.unsteady_note == "" and "note:" not in str(steady)


def test_a_replica_starts_from_another_arrangement_repeatably():
    cfg = one_kg_case()
    base = gd.initial_state(cfg, settle=True)
    one, again, two = replica_state(cfg, 1), replica_state(cfg, 1), replica_state(cfg, 2)
    np.testing.assert_array_equal(one.z_h, again.z_h)      # the seed fixes the throw
    bed = settled_bed(cfg)          # settled once for all replicas: the same starts
    np.testing.assert_array_equal(bed.z_h, base.z_h)
    shared = replica_state(cfg, 1, bed)
    for k in ("z_h", "z_v", "theta", "v_h", "v_v", "omega"):
        np.testing.assert_array_equal(getattr(shared, k), getattr(one, k))
    np.testing.assert_array_equal(bed.z_h, base.z_h)      # and the bed is left as it was
    r = cfg.granules.radius
    for st in (one, two):
        moved = np.hypot(st.z_h - base.z_h, st.z_v - base.z_v) / r
        assert np.median(moved) > 0.1 and moved.max() > 2.0   # the partial top row moved on
        assert np.abs(st.v_h).max() < 0.05 and np.abs(st.v_v).max() < 0.05   # settled again
    assert np.abs(one.z_h - two.z_h).max() > r
    bad = one_kg_case()
    bad.run.topology = "lattice"
    with pytest.raises(ConfigError, match="topology"):
        replica_state(bad, 1)


@pytest.fixture(scope="module")
def three_replicas(tmp_path_factory):
    out = tmp_path_factory.mktemp("replicas") / "run.h5"
    return run_replicas(one_kg_case(), 3, out=out), out


@pytest.mark.slow
def test_replicas_of_a_real_bed_scatter_beyond_their_errors_and_the_pooled_error_covers_it(
        three_replicas):
    rs, _ = three_replicas
    xi = np.array([a.xi for a in rs.analyses])
    within = np.array([a.xi_error for a in rs.analyses])
    # the arrangements differ: the runs scatter more than their own errors say (a single
    # run's error would undercover), by the between-run sd the pooled error takes in
    chi2 = np.sum(((xi - np.average(xi, weights=within**-2)) / within) ** 2) / (len(xi) - 1)
    assert chi2 > 2.0
    p = rs.pooled["xi"]
    assert p.between_sd > 0 and p.error > 1.5 * p.within_error
    # with the between-run variance added, the runs agree with the pooled value
    total = within**2 + p.between_sd**2
    assert np.sum((xi - p.value) ** 2 / total) / (len(xi) - 1) < 1.5
    assert min(xi) < p.value < max(xi)
    # m_rel is m - m_eq with m_eq's error
    assert rs.pooled["m_rel"].value == pytest.approx(rs.analyses[0].total_mass
                                                     - rs.pooled["m_eq"].value)


@pytest.mark.slow
def test_each_replica_and_the_pooled_estimate_are_in_the_files(three_replicas):
    rs, out = three_replicas
    assert [str(replica_path(out, r)) for r in range(3)] == rs.paths
    for path in rs.paths:
        assert gd.load(path).complete
    d = load_replicas(out)
    assert d["replicas"] == 3 and list(d["seed"]) == [1, 2, 3]      # granules.seed + r
    assert d["file"] == ["run.h5", "run.replica1.h5", "run.replica2.h5"]
    np.testing.assert_allclose(d["values"]["xi"], [a.xi for a in rs.analyses])
    np.testing.assert_allclose(d["errors"]["xi"], [a.xi_error for a in rs.analyses])
    assert d["pooled"]["xi"]["value"] == pytest.approx(rs.pooled["xi"].value)
    assert d["pooled"]["xi"]["between_sd"] == pytest.approx(rs.pooled["xi"].between_sd)
    with h5py.File(out, "r") as f:
        assert f["replicas/pooled/m_eq"].attrs["units"] == "kg"
    assert load_replicas(rs.paths[1]) is None


@pytest.mark.slow
def test_the_precision_rule_tests_the_pooled_error(tmp_path):
    cfg = one_kg_case(cycles=10)
    with pytest.warns(RuntimeWarning, match="degree of freedom"):
        res = gd.simulate(cfg, replicas=2, precision=1e-4, max_cycles=15)
    rs = res.replicas
    assert rs.precision_reached is False and res.precision_reached is False
    for r in rs.results:        # run on to max_cycles (rounded up to a whole sample)
        assert 0 <= r.t[-1] - 15 / r.info["frequency"] < r.info["output_every"] * r.info["dt"]
    with pytest.warns(RuntimeWarning):
        easy = gd.simulate(cfg, replicas=2, precision=0.99, max_cycles=15)
    pooled = easy.replicas.pooled["xi"]
    assert easy.replicas.precision_reached == (pooled.error / pooled.value <= 0.99
                                               and all(a.steady for a in easy.replicas.analyses))
    with pytest.raises(ConfigError, match="replicas"):
        gd.simulate(cfg, replicas=0)
    with pytest.raises(ValueError, match="no state"):
        gd.simulate(cfg, gd.initial_state(cfg), replicas=2)


FAST = ["run.cycles=8", "run.settle_time=0.01", "excitation.ramp_cycles=1"]


def test_a_sweep_with_replicas_keeps_each_replica_and_pools_them(tmp_path):
    out = tmp_path / "s.h5"
    res = gd.sweep(masses=[0.4], out=out, overrides=FAST, analysis_cycles=4, precision=None,
                   progress=False, replicas=3, workers=1)
    s = res.summary
    assert list(s["replicas"]) == [3.0]
    with h5py.File(out, "r") as f:
        case = f["cases"][res.names[0]]
        assert case.attrs["replicas"] == 3
        xi, err = case["replicas/values/xi"][()], case["replicas/errors/xi"][()]
        pooled = case["replicas/pooled/xi"]
        assert list(case["replicas/seed"][()]) == [1, 2, 3]
        assert case["replicas/pooled/m_eq"].attrs["units"] == "kg"
        p = pool_replicas(xi, err)       # the summary is the pooled estimate of the three
        assert s["xi"][0] == pytest.approx(pooled[()])
        assert s["xi_error"][0] == pytest.approx(p.error)
        assert s["xi_within_error"][0] == pytest.approx(p.within_error)
        assert s["xi_between_sd"][0] == pytest.approx(p.between_sd)
        assert case["xi_by_mechanism/normal_granule"][()] == pytest.approx(
            case["replicas/pooled/xi_normal_granule"][()])
    # a rerun with another number of replicas is not mixed into the file
    with pytest.raises(ConfigError, match="replicas"):
        gd.sweep(masses=[0.4], out=out, overrides=FAST, analysis_cycles=4, precision=None,
                 progress=False, replicas=1)
    # a single-run sweep has one replica, its within-run error is its error
    one = gd.sweep(masses=[0.4], out=tmp_path / "one.h5", overrides=FAST, analysis_cycles=4,
                   precision=None, progress=False, workers=1).summary
    assert list(one["replicas"]) == [1.0] and np.isnan(one["xi_between_sd"][0])
    assert one["xi_within_error"][0] == one["xi_error"][0]


def test_cli_refuses_a_bad_replica_count(capsys):
    from granudamp.cli import main

    for bad in ("0", "-2", "two"):
        with pytest.raises(SystemExit) as exc:
            main(["run", "--replicas", bad])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert "--replicas" in err and "it must be a whole number >= 1 (independent" in err
    with pytest.raises(ConfigError, match="replicas = 0"):
        gd.sweep(masses=[0.4], replicas=0, progress=False)


@pytest.mark.slow
def test_replica_files_are_continued_in_place_to_the_pooled_precision(tmp_path):
    cfg = gd.Config.from_namelist(default_case_path())
    for s in FAST:
        cfg.set(*s.split("="))
    cfg.granules.total_mass = 0.4
    cfg.output.granule_every = 0
    out = tmp_path / "run.h5"
    res = gd.simulate(cfg, replicas=3, precision=1e-5, max_cycles=14, out=out)
    assert res.precision_reached is False
    for r, path in enumerate(res.replicas.paths):
        done = gd.load(path)
        assert done.complete and path == str(replica_path(out, r))
        assert 0 <= done.t[-1] - 14 / done.info["frequency"] < (
            done.info["output_every"] * done.info["dt"])
        assert replica_of(path) == (None if r == 0 else (out, r))   # kept as continued
    assert not list(tmp_path.glob("*.part"))
    d = load_replicas(out)
    assert d["precision"] == 1e-5 and d["precision_reached"] is False
    np.testing.assert_allclose(d["values"]["xi"], [a.xi for a in res.replicas.analyses])


def test_cli_run_does_not_overwrite_an_existing_replica_file(tmp_path, capsys):
    """`run --replicas R --out run.h5` writes run.replica<r>.h5 beside it: an existing one
    is refused (exit 2, naming it) before any work, as `run.h5` itself would be."""
    from granudamp.cli import main

    kept = tmp_path / "run.replica2.h5"
    kept.write_bytes(b"an earlier result")
    code = main(["run", "--mass", "0.2", "--replicas", "3", "--out", str(tmp_path / "run.h5")])
    assert code == 2
    assert "run.replica2.h5 exists" in capsys.readouterr().err
    assert kept.read_bytes() == b"an earlier result"
    assert not (tmp_path / "run.h5").exists()


@pytest.mark.parametrize("start", ["fork", "spawn"])
def test_replicas_run_by_workers_write_the_file_the_command_holds_locked(tmp_path, start):
    """`granudamp run --replicas R --out F` locks F, and replica 0, run by a worker
    process, writes F: the worker borrows the lock (it is lent, not taken again), with
    any start method, and the lock is still the command's after the workers are done."""
    import subprocess
    import sys

    from granudamp.safefile import FileLock

    out = tmp_path / "run.h5"
    lock = tmp_path / "run.h5.lock"
    if start == "spawn":        # workers that inherit nothing (macOS's default)
        script = tmp_path / "spawned.py"
        script.write_text(
            "import multiprocessing, sys\n"
            "import granudamp as gd\n"
            "from granudamp.safefile import FileLock\n"
            "from granudamp.simulate import run_replicas\n"
            "if __name__ == '__main__':\n"
            "    multiprocessing.set_start_method('spawn')\n"
            "    cfg = gd.Config.from_namelist_text(open(sys.argv[2]).read())\n"
            "    with FileLock(sys.argv[1]):\n"
            "        rs = run_replicas(cfg, 2, out=sys.argv[1], workers=2)\n"
            "    print([gd.load(p).complete for p in rs.paths])\n")
        nml = one_kg_case(cycles=10).to_namelist(tmp_path / "case.nml")
        done = subprocess.run([sys.executable, str(script), str(out), str(nml)],
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        assert done.stdout.split("\n")[-2] == "[True, True]" and not lock.exists()
        return
    with FileLock(out):
        rs = run_replicas(one_kg_case(cycles=10), 2, out=out, workers=2)
        assert [gd.load(p).complete for p in rs.paths] == [True, True]
        assert lock.exists()
        other = subprocess.run(
            [sys.executable, "-c", "import sys; from granudamp.safefile import FileLock; "
             "FileLock(sys.argv[1]).acquire()", str(out)], capture_output=True, text=True)
        assert other.returncode != 0 and "OutputBusy" in other.stderr
    assert not lock.exists()
    assert load_replicas(out)["replicas"] == 2


def _cli_replicas(tmp_path, capsys, replicas=2, options=()):
    """`granudamp run --replicas R` of the small fast case (and `options`): its file and
    what it printed (stdout, stderr)."""
    from granudamp.cli import main

    out = tmp_path / "run.h5"
    sets = [w for s in [*FAST, "output.granule_every=0"] for w in ("--set", s)]
    assert main(["run", "--mass", "0.4", *sets, "--replicas", str(replicas),
                 "--out", str(out), *options]) == 0
    return out, capsys.readouterr()


def test_cli_run_says_each_note_of_a_replica_set_once_beside_its_table(tmp_path, capsys):
    """A replica set's note (two replicas: the between-run variance rests on one degree of
    freedom) is a line of the printed table, under the numbers it qualifies, and is not
    printed again as a warning; other warnings still are."""
    import warnings

    _, printed = _cli_replicas(tmp_path, capsys)
    note = "the between-run variance rests on 1 degree of freedom"
    both = printed.out + printed.err
    assert both.count(note) == 1, both
    line = next(x for x in printed.out.splitlines() if note in x)
    assert line.startswith("note: 2 runs: ")
    assert printed.out.index("2 replicas (throw seeds: 1, 2), pooled:") < printed.out.index(line)
    # only the categories the table says are left to it: any other warning is shown
    from granudamp.cli import _said_beside_the_numbers, _show_held
    from granudamp.closure import LedgerWarning
    from granudamp.replicas import ReplicaWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with _said_beside_the_numbers(ReplicaWarning, LedgerWarning) as held:
            warnings.warn("a replica note", ReplicaWarning)
            warnings.warn("an open ledger", LedgerWarning)
            warnings.warn("another warning", RuntimeWarning)
        assert [str(w.message) for w in caught] == ["another warning"]
        assert [str(w.message) for w in held] == ["a replica note", "an open ledger"]
        _show_held(held, LedgerWarning)         # what the command ends up not printing
    assert [str(w.message) for w in caught] == ["another warning", "an open ledger"]


def test_a_replica_sets_open_ledgers_are_one_note_of_its_table_not_a_warning_again():
    """Replicas whose energy ledgers do not close: one note under the pooled numbers
    (how many, the worst), not warned again by the set (each run warned its own)."""
    import warnings
    from types import SimpleNamespace

    from granudamp.closure import CLOSURE_LIMIT
    from granudamp.replicas import ReplicaSet

    analyses = [SimpleNamespace(energy_closure=c, steady=True)
                for c in (0.1 * CLOSURE_LIMIT, 5 * CLOSURE_LIMIT, 2 * CLOSURE_LIMIT)]
    rs = ReplicaSet(results=[None] * 3, analyses=analyses, pooled={}, seeds=[1, 2, 3])
    assert rs.ledger_note == ("the energy ledger of 2 of 3 replicas does not close within "
                              "0.001 (replica 1: 0.005): the dissipation they book is off "
                              "by as much; lower run.dt")
    assert rs.notes == [rs.ledger_note]
    assert str(rs).splitlines()[-1] == f"note: {rs.ledger_note}"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rs.warn()
    for a in analyses:
        a.energy_closure = 0.5 * CLOSURE_LIMIT
    assert rs.ledger_note == "" and rs.notes == []


def test_cli_run_with_replicas_labels_the_figures_as_replica_0s_as_analyze_does(tmp_path,
                                                                                capsys):
    """`run --replicas R --figures DIR`: the pooled table is the run's analysis; the figures
    are replica 0's, said in one line as `analyze` of the file says it, not replica 0's
    analysis printed unsaid."""
    from granudamp.cli import main

    figures = tmp_path / "figures"
    out, printed = _cli_replicas(tmp_path, capsys, options=("--figures", str(figures)))
    lines = printed.out.splitlines()
    label = lines.index(f"figures of replica 0 ({out}):")
    assert lines[label - 1].startswith("note: ")             # the pooled table's end
    drawn = lines[label + 1:]
    assert drawn and all(x.startswith(f"wrote {figures}") for x in drawn)
    assert "cycles_used =" not in printed.out               # no analysis but the table's
    assert main(["analyze", str(out), "--figures", str(tmp_path / "again")]) == 0
    again = capsys.readouterr().out.splitlines()
    assert again[again.index(f"figures of replica 0 ({out}):") + 1:] == [
        x.replace(str(figures), str(tmp_path / "again")) for x in drawn]


def test_cli_analyze_of_a_replica_file_gives_the_pooled_table_run_printed(tmp_path, capsys):
    """`analyze run.h5` of `run --replicas R --out run.h5` analyses every replica's file
    and pools them as the run did: the same table, notes once, and the files named; a
    file of one run is analysed as before; without a replica's file, the command says so
    and which replica it shows."""
    from granudamp.cli import main
    from granudamp.replicas import ReplicaWarning, load_replica_set

    out, printed = _cli_replicas(tmp_path, capsys)
    table = printed.out[printed.out.index("2 replicas (throw seeds: 1, 2), pooled:"):]
    assert main(["analyze", str(out)]) == 0
    shown = capsys.readouterr()
    head, rest = shown.out.split("\n", 1)
    assert head.endswith("; replica 0 of 2 (files: run.h5, run.replica1.h5)"), head
    assert rest == table
    assert (shown.out + shown.err).count("rests on 1 degree of freedom") == 1
    # the Python API: the same set, its notes as warnings a filter can silence
    with pytest.warns(ReplicaWarning) as caught:
        rs = load_replica_set(out)
    assert [str(w.message) for w in caught] == rs.notes and "degree of freedom" in rs.note
    assert str(rs) + "\n" == table
    assert rs.pooled["xi"].value == pytest.approx(load_replicas(out)["pooled"]["xi"]["value"],
                                                  rel=1e-12)
    with pytest.warns(ReplicaWarning):
        last = load_replica_set(out, cycles=4)
    assert [a.cycles_used for a in last.analyses] == [4, 4]
    # a replica r >= 1's file: one line naming its set and where the pooled table is,
    # then its own analysis
    one = tmp_path / "run.replica1.h5"
    assert load_replica_set(one) is None
    assert replica_of(one) == (out, 1) and replica_of(out) is None
    with h5py.File(one, "r") as f:
        assert f.attrs["replica_of"] == "run.h5" and f.attrs["replica"] == 1
    assert main(["analyze", str(one)]) == 0
    single = capsys.readouterr().out
    line, head, rest = single.split("\n", 2)
    assert line == (f"{one} is replica 1 of the replica set in {out}: granudamp analyze "
                    f"{out} gives the pooled table; replica 1's own analysis follows")
    assert head.startswith(f"{one}: ") and rest == f"{gd.analyze(gd.load(one))}\n"
    assert "replica 0" not in single and "pooled:" not in single
    kept = out.read_bytes()              # a set that did not finish: no table to point to
    out.unlink()
    assert main(["analyze", str(one)]) == 0
    assert capsys.readouterr().out.split("\n", 1)[0] == (
        f"{one} is replica 1 of the replica set in {out}: {out} holds no pooled table (it "
        "is not there, or the set did not finish); replica 1's own analysis follows")
    out.write_bytes(kept)
    # a replica's file replaced by another run: pooled as the files are, and said so
    kept = one.read_bytes()
    one.write_bytes(out.read_bytes())
    assert main(["analyze", str(out)]) == 0
    replaced = capsys.readouterr().out
    assert replaced.count("note: replica 1's file (run.replica1.h5) gives ") == 1, replaced
    assert "the file was replaced or continued since" in replaced
    one.write_bytes(kept)
    assert main(["analyze", str(out)]) == 0
    assert "replaced or continued" not in capsys.readouterr().out
    # a replica's file not there: said in one line, then replica 0 alone
    one.rename(tmp_path / "elsewhere.h5")
    assert main(["analyze", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{out} holds replica 0 of 2 replicas, and replica 1's file ")
    assert lines[0].endswith("is not there: the pooled analysis needs every replica's file "
                             "beside it; the analysis below is replica 0's alone")
    assert "\n".join(lines[2:]) == str(gd.analyze(gd.load(out)))
    # a replica's file damaged: the same, the file named and why
    damaged = tmp_path / "run.replica1.h5"
    damaged.write_bytes((tmp_path / "elsewhere.h5").read_bytes()[:20000])
    assert main(["analyze", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"replica 1's file {damaged}: "), lines[0]
    assert lines[0].endswith("; the analysis below is replica 0's alone")
    assert "\n".join(lines[2:]) == str(gd.analyze(gd.load(out)))


def test_cli_analyze_of_a_run_killed_while_writing_still_analyses_it(tmp_path, capsys):
    """A run killed while writing leaves its file open for SWMR writing, which a plain HDF5
    reader refuses: `analyze` looks for a replica set the way it reads the run, so it
    still analyses what the file holds (and says the file is incomplete)."""
    from conftest import killed_solver_run

    from granudamp.cli import main

    cfg = gd.Config.from_namelist(default_case_path())
    for s in FAST:
        cfg.set(*s.split("="))
    cfg.granules.total_mass = 0.4
    cfg.output.granule_every = 0
    cfg.run.cycles = 400
    out = tmp_path / "killed.h5"
    part = killed_solver_run(cfg.to_namelist(tmp_path / "case.nml"), out, samples=600)
    assert not part.complete
    with pytest.raises(OSError):                # as a plain HDF5 reader finds it
        h5py.File(out, "r")
    assert load_replicas(out) is None
    assert main(["analyze", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{out}: INCOMPLETE: ") and "m_eq =" in "\n".join(lines)


def test_an_energy_per_cycle_has_one_unit_printed_and_stored(tmp_path, capsys):
    """W_f (and every other estimate) has the same unit in the printed analysis, in the
    printed replica table and in the file's units attributes; an energy per cycle (W_f,
    E_d and its parts, their errors) is in J/cycle."""
    import h5py

    from granudamp.apparent_mass import DriveAnalysis
    from granudamp.cycles import Steadiness
    from granudamp.sweepfile import DRIVE_SUMMARY_COLUMNS, SUMMARY_COLUMNS
    from granudamp.units import ANALYSIS_UNITS, ENERGY_PER_CYCLE, estimate_units

    assert ENERGY_PER_CYCLE == "J/cycle"
    out, printed = _cli_replicas(tmp_path, capsys)
    rows = printed.out[printed.out.index("2 replicas (throw seeds"):].splitlines()[2:]
    table = {x[:22].strip(): x[70:] for x in rows if not x.startswith("note: ")}
    analysis = gd.analyze(gd.load(out))
    shown = {k: u for k, _, u in analysis.table()}
    with h5py.File(out) as f:
        stored = {k: f["replicas/pooled"][k].attrs["units"] for k in f["replicas/pooled"]}
        assert f["replicas/values/W_f"].attrs["units"] == ENERGY_PER_CYCLE
    assert table["W_f"] == shown["W_f"] == stored["W_f"] == SUMMARY_COLUMNS["W_f"] == "J/cycle"
    assert all(table[k] == u for k, u in stored.items()), (table, stored)
    assert all(u == ANALYSIS_UNITS[k] for k, u in shown.items() if k in ANALYSIS_UNITS)
    # the damper driven on its own: E_d, its force's and its mechanisms' the same
    steady = Steadiness(steady=True, drift=0.0, tolerance=0.05, amplitudes=np.ones(12),
                        drift_error=0.01)
    d = DriveAnalysis(m_eff=0.1, c_eff=1.0, apparent_mass=0.1 + 0.01j, E_d_force=1e-3,
                      X_c=1e-4, A_c=3.0, omega=170.0, total_mass=0.4, cycles_used=12,
                      steady=steady, E_d=1e-3, E_d_by_mechanism={"normal_wall": 1e-3})
    for k, _, u in d.table():
        name = k.replace("[", "_").rstrip("]")
        if name in DRIVE_SUMMARY_COLUMNS and (name in ANALYSIS_UNITS or k.startswith("E_d")):
            assert u == DRIVE_SUMMARY_COLUMNS[name] == estimate_units(name), k
    assert {u for k, _, u in d.table() if k.startswith("E_d") and "/" not in k[3:]} == {
        "J/cycle"}


def test_a_replica_file_names_its_set_from_its_start(tmp_path):
    """A replica r >= 1's file records its set and r as soon as its run ends, finished
    or cut short (a set interrupted before its /replicas group is written), and keeps
    them when it is resumed."""
    from granudamp.simulate import _start_replica, resume

    cfg = gd.Config.from_namelist(default_case_path())
    for s in FAST:
        cfg.set(*s.split("="))
    cfg.granules.total_mass = 0.2
    cfg.output.granule_every = 0
    main_file, mine = tmp_path / "run.h5", tmp_path / "run.replica2.h5"
    res = _start_replica(cfg.to_namelist_text(), 2, str(mine), main=str(main_file))
    assert replica_of(mine) == (main_file, 2) and res.complete
    calls = {"n": 0}

    def stop_soon(done, total):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
    cut = tmp_path / "cut.replica1.h5"
    gd.simulate(cfg, progress=stop_soon, out=cut)
    from granudamp.result import mark_replica

    mark_replica(cut, tmp_path / "cut.h5", 1)
    assert not gd.load(cut).complete
    assert resume(cut, progress=False).complete
    assert replica_of(cut) == (tmp_path / "cut.h5", 1)
