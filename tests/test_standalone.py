"""granudamp-solve, the Python API and the HDF5 schema agree (docs/model.md, Sect. 10, item 7)."""

import signal
import subprocess
import time

import h5py
import numpy as np
import pytest

import granudamp as gd
from conftest import killed_solver_run, solver_path
from faults import committed_samples
from granudamp.result import _attr_str


def small_case(drive="base", direction="horizontal"):
    cfg = gd.default_config(total_mass=0.6)
    cfg.run.cycles = 2
    cfg.run.settle_time = 0.01
    cfg.excitation.base_acceleration = 5.0
    cfg.excitation.drive = drive
    cfg.primary.direction = direction
    if drive == "container":
        cfg.excitation.acceleration = 15.0
    return cfg


@pytest.mark.parametrize("drive, direction", [("base", "horizontal"), ("base", "vertical"),
                                              ("container", "horizontal"),
                                              ("container", "vertical")])
def test_solver_and_python_api_give_the_same_numbers(tmp_path, drive, direction):
    cfg = small_case(drive, direction)
    nml = cfg.to_namelist(tmp_path / "case.nml")
    out = tmp_path / "solve.h5"
    proc = subprocess.run([solver_path(), str(nml), str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    a = gd.load(out)
    b = gd.simulate(cfg, progress=False)
    assert a.namelist == nml.read_text()
    assert len(a.t) == len(b.t) == b.info["nsamples"]
    for k in b.series:
        np.testing.assert_allclose(a.series[k], b.series[k], rtol=1e-13, atol=1e-300, err_msg=k)
    for k in b.granules:
        np.testing.assert_allclose(a.granules[k], b.granules[k], rtol=1e-13, atol=1e-300, err_msg=k)
    for k in b.energy:
        np.testing.assert_allclose(a.energy[k], b.energy[k], rtol=1e-13, atol=1e-300, err_msg=k)
    assert a.energy["friction_granule"][-1] > 0   # something happened
    with h5py.File(out) as f:
        assert _attr_str(f.attrs["drive"]) == drive
        assert _attr_str(f.attrs["direction"]) == direction
    for k, v in b.info.items():
        assert a.info[k] == pytest.approx(v, rel=1e-15), k


def test_both_writers_follow_one_schema_with_units_everywhere(tmp_path):
    cfg = small_case()
    nml = cfg.to_namelist(tmp_path / "case.nml")
    subprocess.run([solver_path(), str(nml), str(tmp_path / "f.h5")], check=True, capture_output=True)
    gd.simulate(cfg, progress=False).to_hdf5(tmp_path / "p.h5")
    layouts = []
    for name in ("f.h5", "p.h5"):
        with h5py.File(tmp_path / name) as f:
            items = {}

            def visit(path, obj):
                if isinstance(obj, h5py.Dataset):
                    assert "units" in obj.attrs, f"{name}:{path} has no units"
                    items[path] = obj.shape
            f.visititems(visit)
            info = cfg.validate()
            assert f["granules/z_h"].shape == (info["granule_samples"], info["number"])
            assert len(f["series/t"]) == info["nsamples"]
            for attr in ("namelist", "format", "interrupted", "settle_time_used"):
                assert attr in f.attrs
            layouts.append(items)
    assert layouts[0] == layouts[1]
    back = gd.load(tmp_path / "p.h5")
    assert back.config == cfg


def _structure(path):
    """Every group and dataset of a result file with how it is stored: shape, type,
    chunks, filters, growth and units; and the root's attributes."""
    items = {}
    with h5py.File(path) as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                items[name] = (obj.shape, obj.dtype.str, obj.chunks, obj.compression,
                               obj.compression_opts, obj.shuffle, obj.fletcher32,
                               obj.maxshape, _attr_str(obj.attrs["units"]))
            else:
                items[name] = "group"
        f.visititems(visit)
        attrs = set(f.attrs)
    return items, attrs


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
def test_both_writers_store_every_dataset_alike(tmp_path, shape):
    """One format, defined in the kernel (fortran/output/gd_format.f90), which both writers
    follow: the same datasets, stored alike (type, chunks, checksums, compression, growth,
    units), snapshots of a large bed compressed by both."""
    cfg = small_case()
    cfg.run.cycles = 1
    cfg.granules.shape = shape
    cfg.granules.total_mass = 4.2                   # 136 cylinders
    if shape == "sphere":
        cfg.granules.total_mass = 0.6
        cfg.container.width = 0.08                  # 146 spheres
    assert cfg.validate()["number"] >= 128         # large enough for compressed snapshots
    nml = cfg.to_namelist(tmp_path / "case.nml")
    subprocess.run([solver_path(), str(nml), str(tmp_path / "f.h5")], check=True,
                   capture_output=True)
    gd.simulate(cfg, progress=False).to_hdf5(tmp_path / "p.h5")
    (solver, solver_attrs), (python, python_attrs) = (_structure(tmp_path / n)
                                                      for n in ("f.h5", "p.h5"))
    assert sorted(solver) == sorted(python)
    for name in solver:
        assert solver[name] == python[name], name
    assert solver["granules/z_h"][3] == python["granules/z_h"][3] == "gzip"
    common = {"namelist", "format", "format_version", "writer", "drive", "direction",
              "settle_time_used", "settle_kinetic_ratio", "interrupted", "error",
              "lattice_violations"}
    assert common <= solver_attrs and common <= python_attrs


def test_python_result_round_trips_through_hdf5(tmp_path):
    res = gd.simulate(small_case(), progress=False)
    back = gd.load(res.to_hdf5(tmp_path / "r.h5"))
    for store in ("series", "granules", "energy"):
        for k, v in getattr(res, store).items():
            np.testing.assert_array_equal(getattr(back, store)[k], v)
    np.testing.assert_array_equal(back.final_state.pack(res.info)[0], res.final_state.pack(res.info)[0])
    assert back.final_state.step == res.final_state.step


@pytest.mark.parametrize("text,words", [
    ("&primary mass = -1 /", ["primary.mass", "-1", "> 0"]),
    ("&primary mas = 1 /", ["mas", "&primary", "allowed: mass, stiffness, damping"]),
    ("&granules radius = 0 /", ["granules.radius", "0", "> 0"]),
    ("&primary stiffness = 0 /", ["primary.stiffness", "0", "> 0"]),
    ("&container width = 0.15 /", ["container.width", "0.15", "0.2"]),
    ("&run dt = 1e-4 /", ["run.dt", "1e-4", "stable step"]),
    ("&prim mass = 1 /", ["&prim", "allowed"]),
])
def test_solver_rejects_bad_input_in_one_sentence(tmp_path, text, words):
    nml = tmp_path / "bad.nml"
    nml.write_text(text + "\n")
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "x.h5")], capture_output=True,
                          text=True)
    assert proc.returncode == 2
    msg = proc.stderr.strip()
    assert msg.count("\n") == 0 and msg.startswith("granudamp-solve: error:")
    for w in words:
        assert w in msg
    assert not (tmp_path / "x.h5").exists()


@pytest.mark.parametrize("option", ["--overwrit", "-o", "--force"])
def test_solver_refuses_an_unknown_option_instead_of_writing_a_file_of_its_name(tmp_path,
                                                                                option):
    """`granudamp-solve case.nml --overwrit` ran the case and wrote its result to a file
    named '--overwrit' (exit status 0), the output meant left as it was.  An argument
    that begins with '-' and is no option is refused in one line naming it and the
    options (exit status 2), before the case is read."""
    nml = small_case().to_namelist(tmp_path / "case.nml")
    proc = subprocess.run([solver_path(), str(nml), option], capture_output=True, text=True,
                          cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    msg = proc.stderr.strip()
    assert msg.count("\n") == 0 and msg.startswith("granudamp-solve: error: unknown option")
    assert f"'{option}'" in msg and "--overwrite" in msg
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.nml"]


def test_killed_solver_keeps_its_checkpoint_and_python_resumes_it(tmp_path):
    cfg = small_case()
    cfg.run.cycles = 36
    nml = cfg.to_namelist(tmp_path / "case.nml")
    out = tmp_path / "long.h5"
    part = killed_solver_run(nml, out, samples=1)   # once a checkpoint has samples
    assert part.interrupted and not part.complete
    assert 1 < len(part.t) < part.info["nsamples"]
    full = gd.resume(out, progress=False)
    assert full.complete and not full.interrupted
    ref = gd.simulate(cfg, progress=False)
    np.testing.assert_allclose(full.x_m, ref.x_m, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(full.energy["input"], ref.energy["input"], rtol=1e-11, atol=1e-18)
    assert gd.load(out).complete        # written back


def _default_sigint():              # Ctrl-C as at a terminal, also under a background job
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _stopped_solver(nml, out, how, later):
    """Start granudamp-solve on `nml`, send `how` `later` seconds after its file holds
    samples; return (exit status, stderr, seconds from the signal to the exit)."""
    proc = subprocess.Popen([solver_path(), str(nml), str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        deadline = time.time() + 60
        while time.time() < deadline and proc.poll() is None and committed_samples(out) < 2:
            time.sleep(0.05)
        time.sleep(later)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        t0 = time.time()
        proc.send_signal(how)
        _, err = proc.communicate(timeout=30)
        return proc.returncode, err, time.time() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("how, cycles", [(signal.SIGINT, 100), (signal.SIGTERM, 20000)],
                         ids=["SIGINT", "SIGTERM"])
def test_an_interrupted_solver_closes_its_file_says_so_and_resumes(tmp_path, how, cycles):
    """Ctrl-C (or SIGTERM) while granudamp-solve runs: within a second it writes what it
    has computed, closes the file cleanly (plain h5py opens it, no SWMR), marks it
    interrupted as an interrupted `granudamp run` marks its own, says so in one line
    naming the resume command, and exits 130 (143); `granudamp run --resume` completes
    it to the numbers of an uninterrupted run, bit for bit.  The SIGTERM run is long
    (10 min): its blocks (1 % of the run, about 6 s of wall time) are written whole, the
    kernel chunks within them (0.25 s) are what the signal waits for."""
    from faults import GRANUDAMP, error_lines, tiny_case

    cfg = tiny_case(cycles, -1)                     # 100 cycles: about 5 s of wall time
    nml = cfg.to_namelist(tmp_path / "case.nml")
    out = tmp_path / "run.h5"
    status, err, took = _stopped_solver(nml, out, how, later=0.0 if cycles < 1000 else 2.0)
    assert status == (130 if how == signal.SIGINT else 143), err[-2000:]
    assert took < 2, took                           # the chunk it was in, not its block
    lines = error_lines(err)
    assert len(lines) == 1, lines
    name = "SIGINT" if how == signal.SIGINT else "SIGTERM"
    assert lines[0].startswith(f"granudamp-solve: interrupted ({name}) at t = "), lines[0]
    assert f"granudamp run --resume {out}" in lines[0], lines[0]
    assert not (tmp_path / "run.h5.lock").exists()
    with h5py.File(out, "r") as f:                  # closed cleanly: no SWMR needed
        kept = len(f["series/t"])
        assert f.attrs["interrupted"] == 1.0
        assert _attr_str(f.attrs["error"]).strip() == ""
    part = gd.load(out)
    assert part.interrupted and not part.complete and part.error == ""
    assert 2 <= len(part.t) == kept < part.info["nsamples"]
    assert f"after {kept} of {part.info['nsamples']} samples" in lines[0], lines[0]
    if how == signal.SIGTERM:
        return                                      # the rest is the same as after Ctrl-C
    a = subprocess.run([*GRANUDAMP, "analyze", str(out)], capture_output=True, text=True,
                       timeout=60)
    first = a.stdout.splitlines()[0] if a.stdout else a.stderr
    assert "INCOMPLETE" in first and f"{kept} of {part.info['nsamples']}" in first, first
    done = subprocess.run([*GRANUDAMP, "run", "--resume", str(out)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    full = gd.load(out)
    assert full.complete and not full.interrupted
    ref = gd.simulate(cfg, progress=False)
    assert len(full.t) == len(ref.t)
    for store in ("series", "energy", "granules"):
        for k, v in getattr(ref, store).items():
            np.testing.assert_array_equal(getattr(full, store)[k], v, err_msg=k)
