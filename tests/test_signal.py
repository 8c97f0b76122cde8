"""A measured acceleration (CSV) replaces the sine: same motion, clear errors, no new band."""

import subprocess

import numpy as np
import pytest

import granudamp as gd
from beds import ramped_sine
from conftest import solver_path


def write_csv(path, t, a, header=True, sep=","):
    lines = (["time [s]" + sep + "acceleration [m/s^2]"] if header else []) + [
        f"{ti:.12g}{sep}{ai:.17g}" for ti, ai in zip(t, a)]
    path.write_text("\n".join(lines) + "\n")
    return path


def pair(tmp_path, cfg, seconds, rate=20000.0):
    """The case with the built-in sine, and the same case driven by its CSV."""
    t = np.arange(0, seconds + 1e-12, 1 / rate)
    a = ramped_sine(t, cfg.excitation.acceleration, cfg.excitation.frequency,
                    cfg.excitation.ramp_cycles)
    sig = cfg.copy()
    sig.excitation.signal_file = str(write_csv(tmp_path / "a.csv", t, a))
    return cfg, sig


def small(total_mass, drive="base", **changes):
    cfg = gd.default_config(total_mass=total_mass)
    cfg.excitation.drive = drive
    cfg.excitation.frequency = 30.0
    cfg.excitation.acceleration = 12.0 if drive == "container" else 2.0
    cfg.excitation.ramp_cycles = 1.0
    cfg.run.cycles = 4
    cfg.run.settle_time = 0.02
    for k, v in changes.items():
        cfg.set(k, v)
    return cfg


def test_a_csv_sine_drives_the_same_motion_as_the_built_in_sine(tmp_path):
    cfg, sig = pair(tmp_path, small(0.0, **{"primary.damping": 377.0}), 0.2)
    a, b = gd.simulate(cfg, progress=False), gd.simulate(sig, progress=False)
    x_a, x_b = a.x_m - a.x_b, b.x_m - b.x_b
    assert np.abs(x_a - x_b).max() < 1e-6 * np.abs(x_a).max()
    np.testing.assert_allclose(b.xdd_m, a.xdd_m, atol=1e-5 * np.abs(a.xdd_m).max())
    np.testing.assert_allclose(b.xdd_b, a.xdd_b, atol=1e-5 * np.abs(a.xdd_b).max())  # ramp kink
    assert np.all(b.x_b == 0)                 # only the acceleration is known
    ga, gb = gd.analyze(a, cycles=3), gd.analyze(b, cycles=3)
    assert gb.X == pytest.approx(ga.X, rel=1e-6)
    assert gb.xi == pytest.approx(ga.xi, rel=1e-4)


@pytest.mark.parametrize("drive", ["base", "container"])
def test_with_granules_the_csv_and_the_sine_dissipate_alike(tmp_path, drive):
    case = small(0.5, drive, **{"output.granule_every": 1})
    # the container drive makes the row on the floor stick and slip twice a cycle under
    # 'history' friction, and RK4's quadrature of the cap's kinks closes the ledger to
    # 1e-3 only from about t_c/128 on (2.8e-3 at t_c/32, 2.1e-3 at t_c/64)
    case.run.dt = case.validate()["contact_time"] / (128 if drive == "container" else 32)
    cfg, sig = pair(tmp_path, case, 0.2)
    a, b = gd.simulate(cfg, progress=False), gd.simulate(sig, progress=False)
    # the trajectories part slowly (the friction caps and the chaos of the bed; at t_c/10
    # they part within these 6 cycles by 3 %)
    assert b.energy["dissipated"][-1] == pytest.approx(a.energy["dissipated"][-1], rel=0.01)
    # the bed moves alike: positions relative to the driven part
    rel_a = (a.z_h - (a.x_m if drive == "container" else a.x_b)[:, None])[-1]
    assert np.abs(b.z_h[-1] - rel_a).max() < 1e-3 * cfg.granules.radius
    if drive == "container":
        da, db = gd.analyze(a, cycles=2), gd.analyze(b, cycles=2)
        assert db.m_eff == pytest.approx(da.m_eff, rel=0.01, abs=1e-3 * da.total_mass)
        assert db.A_c == pytest.approx(12.0, rel=1e-4)


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
@pytest.mark.parametrize("drive", ["base", "container"])
def test_the_driven_frames_ledger_closes(tmp_path, drive, integrator):
    """In the driven part's frame the work input is that of the pseudo-forces -m a(t).
    Frictionless granules that strike the walls: the ledger closes as the lab frame's
    does, at the integrators' O(dt^2) through the corners of impacts.  Velocity Verlet
    books the pseudo-force's work at the step's end velocities, where its two half kicks
    apply it; at the half-step velocities it would be first order (falling 2x)."""
    _, sig = pair(tmp_path, small(1.0, drive, **{"contact.mu_wall": 0.0,
                                                 "contact.mu_granule": 0.0,
                                                 "container.width": 0.2005,
                                                 "run.integrator": integrator}), 0.2)
    closure = []
    for k in (1, 2):
        cfg = sig.copy()
        cfg.run.dt = cfg.validate()["contact_time"] / (32 * k)
        r = gd.simulate(cfg, progress=False)
        e = r.energy
        assert e["normal_wall"][-1] > 1e-3 * e["input"][-1] > 0     # the walls are struck
        closure.append(np.abs(r.energy_residual()).max() / e["dissipated"][-1])
    # measured at t_c/32: RK4 7.8e-6 base, 2.4e-5 container; Verlet 3.4e-4, 1.2e-3
    assert closure[0] < {"rk4": 5e-4, "verlet": 2e-3}[integrator]
    assert closure[1] < closure[0] / 3     # (Verlet at half-step velocities: 1.6x, base)


def test_the_reconstruction_adds_nothing_above_the_signal_band(tmp_path):
    """A 30 Hz sine sampled 12 times a period: between samples the kernel's a(t) is the
    band-limited sine (Lanczos), not a polyline with harmonics at 11 and 13 f."""
    f = 30.0
    t = np.arange(0, 0.5, 1 / (12 * f))
    cfg = small(0.0, **{"primary.damping": 377.0, "run.cycles": 10})
    cfg.excitation.signal_file = str(write_csv(tmp_path / "s.csv", t, np.sin(2 * np.pi * f * t),
                                               header=False, sep=" "))
    res = gd.simulate(cfg, progress=False)
    keep = (res.t > 0.05) & (res.t < 0.3)
    tt, a = res.t[keep], res.xdd_b[keep]
    exact = np.sin(2 * np.pi * f * tt)
    assert np.abs(a - exact).max() < 2e-3
    linear = np.interp(tt, t, np.sin(2 * np.pi * f * t))
    assert np.abs(linear - exact).max() > 10 * np.abs(a - exact).max()


@pytest.mark.parametrize("content, problem", [
    ("t,a\n0,1\n0.001,abc\n", "line 3: 'abc' is not a number"),
    ("0 1\n0.001 2\n0.001 3\n", "line 3: time 0.001 s is not after"),
    ("0 1\n0.001 nan\n", "line 2: the acceleration is not a finite number"),
    ("0 1\n0.001 2 3\n", "line 2 has 3 cells"),
    ("0 1\n0.001 2\n0.0035 1\n0.004 0\n", "not uniform"),
    ("0 1\n0.001 2\n", "holds 0.001 s of signal, the run needs"),
])
def test_a_bad_signal_file_is_one_sentence_naming_file_and_line(tmp_path, content, problem):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    cfg = small(0.0)
    cfg.excitation.signal_file = str(path)
    with pytest.raises(gd.ConfigError) as exc:
        cfg.validate()
    msg = str(exc.value)
    assert str(path) in msg and problem in msg, msg
    nml = cfg.to_namelist(tmp_path / "c.nml")
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "o.h5")], capture_output=True,
                          text=True)
    assert proc.returncode == 2 and problem in proc.stderr and len(proc.stderr.splitlines()) == 1


def test_a_missing_signal_file_is_named(tmp_path):
    cfg = small(0.0)
    cfg.excitation.signal_file = str(tmp_path / "nowhere.csv")
    with pytest.raises(gd.ConfigError, match="nowhere.csv' cannot be opened"):
        cfg.validate()


def test_windows_line_ends_and_a_header_read_alike(tmp_path):
    t = np.arange(0, 0.3, 1e-4)
    a = np.sin(2 * np.pi * 30 * t)
    p1 = write_csv(tmp_path / "unix.csv", t, a, header=False, sep=" ")
    p2 = tmp_path / "dos.csv"
    p2.write_bytes(("t;a\r\n" + "".join(f"{x:.12g};{y:.17g}\r\n" for x, y in zip(t, a))).encode())
    out = []
    for p in (p1, p2):
        cfg = small(0.0, **{"run.cycles": 3})
        cfg.excitation.signal_file = str(p)
        out.append(gd.simulate(cfg, progress=False).xdd_b)
    np.testing.assert_array_equal(out[0], out[1])


def test_a_rewritten_signal_file_is_read_again(tmp_path):
    # the same case text names the file: the kernel's model of it must not keep the old signal
    cfg = small(0.0, **{"primary.damping": 377.0, "run.cycles": 2})
    t = np.arange(0, 0.1 + 1e-12, 1 / 20000.0)
    a_t = ramped_sine(t, 2.0, 30.0, 1.0)
    path = tmp_path / "a.csv"
    cfg.excitation.signal_file = str(path)
    write_csv(path, t, a_t, header=False)
    once = gd.simulate(cfg, progress=False)
    write_csv(path, t, 2 * a_t, header=True)        # twice the signal, and a longer file
    twice = gd.simulate(cfg, progress=False)
    x1, x2 = once.x_m - once.x_b, twice.x_m - twice.x_b   # an empty primary: linear
    np.testing.assert_allclose(x2, 2 * x1, rtol=0, atol=1e-9 * np.abs(x1).max())
    assert np.abs(x1).max() > 0


# ---------------------------------------------------------------- read as written

ROWS = [(0.0, 1.5), (0.001, -2.0), (0.002, 0.25), (0.003, 4.0)]


def body(sep=",", eol="\n"):
    return "".join(f"{t:g}{sep}{a:g}{eol}" for t, a in ROWS)


@pytest.mark.parametrize("content", [
    body(),                                              # header-less
    "\ufeff" + body(),                                   # byte-order mark, header-less
    "\ufefftime [s],acceleration [m/s^2]\n" + body(),    # byte-order mark and header
    '"t","a"\r\n' + body(eol="\r\n"),                    # quoted header, Windows lines
    "# from the shaker\n\nt a\n" + body(sep=" "),        # a comment, a blank line, a header
    "t;a\n" + body(sep=";\t"),
])
def test_every_row_of_a_signal_is_read_as_written(tmp_path, content):
    from granudamp.signalfile import read_signal

    path = tmp_path / "s.csv"
    path.write_bytes(content.encode("utf-8"))
    sig = read_signal(str(path))
    np.testing.assert_array_equal(sig.a, [a for _, a in ROWS])
    assert sig.dt == pytest.approx(0.001, rel=1e-12)
    assert sig.path == path and len(sig.sha256) == 64


@pytest.mark.parametrize("content, line, text", [
    ("0,1.0x\n0.001,2\n0.002,3\n", 1, "'1.0x' is not a number (the line reads '0,1.0x')"),
    ("\ufeffO.000,1\n0.001,2\n0.002,3\n", 1, "'O.000' is not a number"),
    ("t,a\n0,1\n0.001,2x\n", 3, "'2x' is not a number (the line reads '0.001,2x')"),
    ("t,a\nt,a\n0,1\n", 2, "'t' is not a number"),
    ("0 1+2\n0.001 2\n", 1, "'1+2' is not a number"),
])
def test_a_malformed_row_is_an_error_naming_file_row_and_text(tmp_path, content, line, text):
    """A row that mixes numbers and other text is never taken for a header and dropped;
    only a first row without any number is a header."""
    path = tmp_path / "typo.csv"
    path.write_bytes(content.encode("utf-8"))
    cfg = small(0.0)
    cfg.excitation.signal_file = str(path)
    with pytest.raises(gd.ConfigError) as exc:
        gd.simulate(cfg, progress=False)
    msg = str(exc.value)
    assert f"'{path}'" in msg and f"line {line}" in msg and text in msg, msg
    proc = subprocess.run([solver_path(), str(cfg.to_namelist(tmp_path / "c.nml")),
                           str(tmp_path / "o.h5")], capture_output=True, text=True)
    assert proc.returncode == 2 and f"line {line}" in proc.stderr and text in proc.stderr


def test_a_utf16_signal_is_refused_by_name(tmp_path):
    path = tmp_path / "u16.csv"
    path.write_bytes(body().encode("utf-16"))
    cfg = small(0.0)
    cfg.excitation.signal_file = str(path)
    with pytest.raises(gd.ConfigError, match="is UTF-16 text: save it as UTF-8"):
        cfg.validate()


def long_signal(path, seconds=0.2, rate=20000.0, scale=1.0):
    """A 30 Hz sine of 2 m/s^2 as CSV (well over 8 kB), `scale` times it in the middle."""
    t = np.arange(0, seconds + 1e-12, 1 / rate)
    a = 2.0 * np.sin(2 * np.pi * 30.0 * t)
    mid = (t > 0.25 * seconds) & (t < 0.75 * seconds)
    a[mid] *= scale
    path.write_text("".join(f"{ti:.6f},{ai:+.9e}\n" for ti, ai in zip(t, a)))
    return path


def test_a_replaced_signal_file_of_the_same_size_is_read_again(tmp_path):
    """Same size, same first and last 4 kB, other samples in between: another drive."""
    path = tmp_path / "drive.csv"
    cfg = small(0.0, **{"primary.damping": 377.0})
    cfg.excitation.signal_file = str(long_signal(path))
    a = gd.simulate(cfg, progress=False)
    size = path.stat().st_size
    long_signal(path, scale=0.5)
    assert path.stat().st_size == size
    b = gd.simulate(cfg, progress=False)
    late = a.t > 0.1
    assert np.abs(b.xdd_b[late]).max() < 0.6 * np.abs(a.xdd_b[late]).max()


def test_a_run_reads_its_signal_once_and_records_path_and_checksum(tmp_path, monkeypatch):
    """The file replaced while the run goes: the drive is the one read at the start."""
    import hashlib

    import h5py

    monkeypatch.chdir(tmp_path)
    path = long_signal(tmp_path / "drive.csv")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    cfg = small(0.0, **{"primary.damping": 377.0})
    cfg.excitation.signal_file = "drive.csv"                # relative, as a user writes it
    ref = gd.simulate(cfg, progress=False)
    calls = []

    def replace_file(done, total):
        if not calls:
            long_signal(path, scale=0.0)                     # the shaker stopped
        calls.append(done)

    run = gd.simulate(cfg, progress=replace_file, out="run.h5")
    assert len(calls) > 2                                    # the run went on after it
    np.testing.assert_array_equal(run.xdd_b, ref.xdd_b)
    with h5py.File("run.h5", "r") as f:
        assert f.attrs["signal_file"] == str(path) and f.attrs["signal_sha256"] == digest
    back = gd.load("run.h5")
    assert back.signal_sha256 == digest and back.signal_file == str(path)
    back.to_hdf5("copy.h5")
    with h5py.File("copy.h5", "r") as f:
        assert f.attrs["signal_sha256"] == digest


def interrupted_run(tmp_path, name="drive.csv"):
    """A run of a measured drive stopped after a few kernel calls, its file kept."""
    cfg = small(0.0, **{"primary.damping": 377.0})
    cfg.excitation.signal_file = name
    calls = []

    def stop(done, total):
        calls.append(done)
        if len(calls) == 3:
            raise KeyboardInterrupt

    with pytest.warns(RuntimeWarning, match="interrupted"):
        res = gd.simulate(cfg, progress=stop, out=tmp_path / "run.h5")
    assert res.interrupted
    return cfg


def test_a_resume_refuses_another_signal_and_continues_with_the_same(tmp_path, monkeypatch):
    from granudamp.cli import main

    work, elsewhere = tmp_path / "work", tmp_path / "elsewhere"
    work.mkdir(), elsewhere.mkdir()
    monkeypatch.chdir(work)
    path = long_signal(work / "drive.csv")
    cfg = interrupted_run(work)
    # a relative name seen from another directory: refused, even with the same contents
    (elsewhere / "drive.csv").write_bytes(path.read_bytes())
    monkeypatch.chdir(elsewhere)
    with pytest.raises(gd.ConfigError, match="from here that name is .*elsewhere/drive.csv"):
        gd.resume(work / "run.h5")
    assert main(["run", "--resume", str(work / "run.h5")]) == 2
    # the same name, other contents: refused
    monkeypatch.chdir(work)
    good = path.read_bytes()
    long_signal(path, scale=0.5)
    with pytest.raises(gd.ConfigError, match="now holds other data"):
        gd.resume(work / "run.h5")
    before = gd.load(work / "run.h5")
    assert before.interrupted                             # nothing was touched
    with pytest.raises(gd.ConfigError, match="a continued run keeps its drive"):
        gd.simulate(before.config, before.final_state, history=before, progress=False)
    # the file it started with: the resumed run is the uninterrupted one
    path.write_bytes(good)
    done = gd.resume(work / "run.h5", progress=False)
    assert done.complete
    cfg.excitation.signal_file = str(path)
    np.testing.assert_allclose(done.xdd_b, gd.simulate(cfg, progress=False).xdd_b,
                               rtol=0, atol=1e-12)


def test_a_header_with_numbers_in_it_is_refused_with_the_way_out(tmp_path):
    path = tmp_path / "channels.csv"
    path.write_text("channel 1,channel 2\n" + body())
    cfg = small(0.0)
    cfg.excitation.signal_file = str(path)
    with pytest.raises(gd.ConfigError, match="line 1: 'channel' is not a number .*# comment"):
        cfg.validate()
    path.write_text("# channel 1,channel 2\n" + body())
    from granudamp.signalfile import read_signal
    np.testing.assert_array_equal(read_signal(str(path)).a, [a for _, a in ROWS])


def test_the_samples_handed_in_drive_as_the_file_read_by_the_solver(tmp_path):
    """Python reads the signal once and hands samples and spline to the kernel; the
    solver reads the file itself: the same run, bit for bit."""
    cfg = small(0.3, **{"run.cycles": 3, "output.granule_every": 0})
    cfg.excitation.signal_file = str(long_signal(tmp_path / "drive.csv"))
    py = gd.simulate(cfg, progress=False)
    proc = subprocess.run([solver_path(), str(cfg.to_namelist(tmp_path / "c.nml")),
                           str(tmp_path / "solver.h5")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    solver = gd.load(tmp_path / "solver.h5")
    for k in ("xdd_b", "x_m", "F_gx"):
        np.testing.assert_array_equal(solver.series[k], py.series[k])
