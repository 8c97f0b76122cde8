"""Inputs read as written: UTF-8 text and paths in every front end, integer fields,
run lengths and sweep case names."""

import re
import subprocess
import warnings

import numpy as np
import pytest

import granudamp as gd
from conftest import solver_path
from granudamp.cli import main

UTF8_CASE = """! a case with non-ASCII comments: µ = 0.3, Δt = auto, 振動
&granules total_mass = 0.2 /   ! µ_wall = 0.3
&excitation frequency = 30.0, ramp_cycles = 1.0, acceleration = 2.0 /
&run cycles = 3, settle_time = 0.01 /
&output granule_every = 10 /
"""


def test_utf8_comments_and_paths_work_in_every_front_end(tmp_path, capsys):
    folder = tmp_path / "mesures µ-Δ"
    folder.mkdir()
    t = np.arange(0, 0.2, 1e-4)
    signal = folder / "accélération.csv"
    signal.write_text("t [s],a [m/s²]\n" + "".join(
        f"{x:.6f},{2 * np.sin(2 * np.pi * 30 * x):.9e}\n" for x in t), encoding="utf-8")
    nml = folder / "cas µ.nml"
    nml.write_text(UTF8_CASE.replace("ramp_cycles = 1.0,",
                                     f"ramp_cycles = 1.0, signal_file = '{signal}',"),
                   encoding="utf-8")
    cfg = gd.Config.from_namelist(nml)
    assert cfg.excitation.signal_file == str(signal) and cfg.granules.total_mass == 0.2
    out = folder / "résultat.h5"
    assert main(["run", str(nml), "--out", str(out)]) == 0
    res = gd.load(out)
    assert res.complete and res.signal_file == str(signal)
    assert main(["analyze", str(out)]) == 0
    assert "m_eq" in capsys.readouterr().out
    assert main(["export", str(out), "--out", str(folder / "lit µ.xdmf")]) == 0
    assert (folder / "lit µ.xdmf").exists()
    # an interrupted run of the same case resumes from the CLI
    calls = []

    def stop(done, total):
        calls.append(done)
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.warns(RuntimeWarning, match="interrupted"):
        gd.simulate(cfg, progress=stop, out=folder / "coupé.h5")
    assert main(["run", "--resume", str(folder / "coupé.h5")]) == 0
    assert gd.load(folder / "coupé.h5").complete
    # and the solver reads the same file
    proc = subprocess.run([solver_path(), str(nml), str(folder / "solveur.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "µ = 0.3" in gd.load(folder / "solveur.h5").namelist      # the text as written
    assert main(["analyze", str(folder / "solveur.h5")]) == 0


@pytest.mark.parametrize("text, field", [
    ("&run cycles = 6.7 /", "run.cycles = 6.7"),
    ("&run cycles = 1e3 /", "run.cycles = 1e3"),
    ("&granules number = 3.5 /", "granules.number = 3.5"),
    ("&output granule_every = 0.5 /", "output.granule_every = 0.5"),
])
def test_a_fraction_for_an_integer_field_is_named(tmp_path, text, field):
    with pytest.raises(gd.ConfigError) as exc:
        gd.Config.from_namelist_text(text)
    assert str(exc.value) == f"{field} is not allowed: it must be an integer"
    nml = tmp_path / "c.nml"
    nml.write_text(text + "\n")
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "o.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and f"{field} is not allowed" in proc.stderr
    # an unknown name is still one
    with pytest.raises(gd.ConfigError, match="unknown name 'cycels' in namelist group &run"):
        gd.Config.from_namelist_text("&run cycles = 6, cycels = 6 /")


@pytest.mark.parametrize("text, field, part", [
    ("&primary mass = 20.0 kg /", "primary.mass = 20.0 kg", "kg"),
    ("&granules total_mass = abc\n radius = 0.005 /", "granules.total_mass = abc", "abc"),
    ("&granules radius = 0.005\n total_mass = 1..5 /", "granules.total_mass = 1..5", ".5"),
    ("&contact friction_law = history\n mu_wall = 0.3 /", "contact.friction_law = history",
     "history"),
    ("&contact no_tension = 3 /", "contact.no_tension = 3", None),
])
def test_a_value_the_reader_cannot_read_is_named_with_its_field(tmp_path, text, field, part):
    """A unit after a value, a word where a number goes, unquoted text: the reader takes
    the rest for a name, and the message was 'unknown name 'kg'' with the fields of one
    part of the group as the allowed names.  Now the field and its value, what cannot be
    read and how values are written, in the API and the solver (exit status 2)."""
    with pytest.raises(gd.ConfigError) as exc:
        gd.Config.from_namelist_text(text)
    msg = str(exc.value)
    assert msg.startswith(f"{field} cannot be read"), msg
    assert "unknown name" not in msg and "a number is written 20.0" in msg
    if part is not None:
        assert f"'{part}' is not part of a value" in msg
    nml = tmp_path / "c.nml"
    nml.write_text(text.replace("/", "\n/") + "\n")
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "o.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and f"{field} cannot be read" in proc.stderr, proc.stderr
    assert not (tmp_path / "o.h5").exists()


@pytest.mark.parametrize("text, field", [
    ("&granules total_mass = 1e, number = 10 /", "granules.total_mass = 1e"),
    ("&granules number = 10, total_mass = 1e, seed = 3 /", "granules.total_mass = 1e"),
    ("&granules total_mass = 1e\n number = 10 /", "granules.total_mass = 1e"),
    ("&primary mass = 20.0, stiffness = 1e /", "primary.stiffness = 1e"),
    ("&contact mu_wall = 0.3, no_tension = 3 /", "contact.no_tension = 3"),
])
def test_a_value_the_reader_cannot_read_among_other_fields_is_named(tmp_path, text, field):
    """A value of the wrong kind in a group of several fields: the reader's message
    ('Bad real number in item 1 of list input', the item counted in the slice one part
    of the model reads) went out with the slice's names; now the field and its value,
    as for a group of one field, in the API (at reading and at validate) and the solver."""
    from granudamp import kernel

    for read in (lambda: gd.Config.from_namelist_text(text),
                 lambda: kernel.prepare(text)):     # what validate() hands the kernel
        with pytest.raises(gd.ConfigError) as exc:
            read()
        msg = str(exc.value)
        assert msg.startswith(f"{field} cannot be read ("), msg
        assert "in item" not in msg and "allowed names" not in msg, msg
        assert "a number is written 20.0" in msg
    nml = tmp_path / "c.nml"
    nml.write_text(text.replace("/", "\n/") + "\n")
    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "o.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert f"{field} cannot be read (" in proc.stderr and "in item" not in proc.stderr, \
        proc.stderr
    assert not (tmp_path / "o.h5").exists()


def test_set_refuses_a_fraction_for_an_integer_field(capsys):
    assert main(["run", "--set", "run.cycles=6.7", "--out", "never.h5"]) == 2
    assert "run.cycles = '6.7' is not allowed: it must be an integer" in capsys.readouterr().err


def test_a_run_too_long_to_record_names_the_field_and_the_limit():
    cfg = gd.default_config(total_mass=0.2)
    cfg.run.cycles = 1_000_000_000
    with pytest.raises(gd.ConfigError) as exc:
        cfg.validate()
    msg = str(exc.value)
    assert msg.startswith("run.cycles = 1000000000 is not allowed") and "2147483647" in msg
    assert "-2.1" not in msg
    with pytest.raises(gd.ConfigError, match="at most 2147483647"):
        cfg.set("run.cycles", 1e10)


def test_a_run_of_n_cycles_holds_n_whole_cycles():
    """The Hertz step does not divide the period (84,337.44 steps in 6 cycles), and the
    run still ends at or after its last cycle (not dt/2 before it), within one step."""
    cycles = 6
    cfg = gd.default_config(total_mass=0.5)
    cfg.run.cycles, cfg.run.settle_time, cfg.output.granule_every = cycles, 0.01, 0
    res = gd.simulate(cfg, progress=False)
    end = cycles / res.info["frequency"]
    assert end * (1 - 1e-14) <= res.t[-1] < end + res.info["dt"]
    assert abs(end / res.info["dt"] - round(end / res.info["dt"])) > 0.01   # not a whole step
    a = gd.analyze(res)                      # 5 ramp cycles: what is left is analysed
    assert a.cycles_used == cycles - 5


def test_sweep_case_names_are_exact_and_unique():
    from granudamp.sweep import case_grid

    base = gd.default_config()
    masses = [1.0, 1.0000001, 1.0000002, 1.0000003, 1.0]
    cases = case_grid(base, masses, [1.0, 0.1 + 0.2], [0.0, 30.000001])
    names = [n for n, _ in cases]
    assert len(names) == len(set(names)) == 4 * 2 * 2          # the repeated 1.0 is one point
    for name, cfg in cases:
        m = float(name.split("kg")[0][1:])
        a = float(name.split("_a")[1].split("_f")[0])
        assert (m, a) == (cfg.granules.total_mass, cfg.excitation.acceleration)
    assert names[0] == "m1kg_a1_fauto"                        # plain values stay short
    assert "m1.0000001kg_a0.30000000000000004_f30.000001Hz" in names


@pytest.mark.parametrize("field", ["excitation.signal_file", "output.file"])
def test_a_path_too_long_for_the_kernel_is_refused_not_cut(field):
    cfg = gd.default_config()
    cfg.set(field, "/tmp/" + "d" * 1100 + ".csv")
    with pytest.raises(gd.ConfigError, match=f"{field} is not allowed: a path may have at "
                       "most 1023 bytes"):
        cfg.validate()


@pytest.mark.parametrize("argv", [
    ["sweep", "--workers", "-1"], ["sweep", "--workers", "0"], ["sweep", "--max-cycles", "0"],
    ["sweep", "--analysis-cycles", "0"], ["frf", "--frequencies", "30", "--workers", "0"],
    ["frf", "--frequencies", "30", "--max-cycles", "-2"],
    ["frf", "--frequencies", "30", "--cycles", "0"], ["run", "--max-cycles", "0"],
    ["analyze", "x.h5", "--cycles", "0"]])
def test_a_count_option_below_one_is_refused_naming_it(argv, capsys):
    option, value = next((a, b) for a, b in zip(argv, argv[1:])
                         if a in ("--workers", "--max-cycles", "--analysis-cycles", "--cycles"))
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}: '{value}' is not allowed" in err and ">= 1" in err


def test_the_command_line_shows_a_warning_in_one_line(tmp_path, capsys, monkeypatch):
    import warnings

    def warn(*args, **kwargs):
        warnings.warn("warning: the bed was still moving", RuntimeWarning)
        raise KeyboardInterrupt
    monkeypatch.setattr(gd, "simulate", warn)
    shown = warnings.showwarning
    assert main(["run", "spheres", "--out", str(tmp_path / "r.h5")]) == 130
    err = capsys.readouterr().err.splitlines()
    assert "granudamp: warning: the bed was still moving" in err
    assert not any("RuntimeWarning" in line or ".py:" in line for line in err)
    assert warnings.showwarning is shown            # the library's own is left as it was


DUPLICATED = "&run dt = 1e-6, cycles = 2, dt = 2e-6 /\n&granules total_mass = 0.2, number = 10 /\n"
DUP_NOTE = ("namelist group &run gives dt twice (dt = 1e-6, then dt = 2e-6): the last, "
            "dt = 2e-6, holds (give each field once)")


def test_a_field_given_twice_in_a_group_is_warned_of_in_one_line(tmp_path, capsys):
    """The reader takes `dt = 1e-6, dt = 2e-6` with the last value, silently; a case
    rarely means that.  One warning line naming the group, the field, both values and the
    one that holds: in the API, on the command line and in the solver."""
    with pytest.warns(UserWarning) as caught:
        cfg = gd.Config.from_namelist_text(DUPLICATED)
    assert [str(w.message) for w in caught] == [DUP_NOTE]
    assert cfg.run.dt == 2e-6
    with pytest.warns(UserWarning) as caught:      # three times, names in any case
        gd.Config.from_namelist_text("&granules total_mass = 0.2\n number = 10, "
                                     "Total_Mass = 0.3 ! a note\n total_mass=0.4 /")
    assert [str(w.message) for w in caught] == [
        "namelist group &granules gives total_mass 3 times (total_mass = 0.2, then "
        "total_mass = 0.3, then total_mass = 0.4): the last, total_mass = 0.4, holds "
        "(give each field once)"]
    with pytest.warns(UserWarning) as caught:      # an empty value keeps the one before
        assert gd.Config.from_namelist_text("&run dt = 1e-6, dt = , cycles = 2 /").run.dt \
            == 1e-6
    assert [str(w.message) for w in caught] == [
        "namelist group &run gives dt twice (dt = 1e-6, then dt = ): dt = 1e-6 holds, an "
        "empty value keeping the one before (give each field once)"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")             # each field once: no warning
        gd.Config.from_namelist_text("&run dt = 1e-6, cycles = 2 /")
        gd.Config.from_namelist_text("&run dt = 1e-6 /\n&primary mass = 20.0 /")
    nml = tmp_path / "c.nml"
    nml.write_text(DUPLICATED)
    with pytest.warns(UserWarning, match=rf"^{re.escape(str(nml))}: namelist group &run"):
        gd.Config.from_namelist(nml)

    import granudamp as gdmod

    def stop(*args, **kwargs):
        raise KeyboardInterrupt
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(gdmod, "simulate", stop)
        assert main(["run", "--case", str(nml), "--out", str(tmp_path / "r.h5")]) == 130
    err = capsys.readouterr().err
    assert f"granudamp: warning: {nml}: {DUP_NOTE}\n" in err, err

    proc = subprocess.run([solver_path(), str(nml), str(tmp_path / "o.h5")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines()[0] == f"granudamp-solve: warning: {DUP_NOTE}"
    with warnings.catch_warnings():
        warnings.simplefilter("error")             # warned of when it ran, not at loading
        assert gd.load(tmp_path / "o.h5").config.run.dt == 2e-6


@pytest.mark.parametrize("text", [
    "&run dt = 1e-6,\n dt\n = 2e-6 /",                   # the name and its '=' on two lines
    "&run dt = 1e-6,\n dt ! the step\n = 2e-6 /",        # a comment between them
    "&run dt = 1e-6,\n dt\n\n   ! the step\n   = 2e-6 /",  # a blank line and a comment line
    "&run DT = 1e-6, Dt = 2e-6 /",                         # names in any case
    "&run dt = 1e-6,\n DT\n = 2e-6 /",                     # both
], ids=["line-break", "comment", "blank-and-comment-lines", "case", "case-and-line-break"])
def test_a_field_given_twice_is_warned_of_however_its_name_and_equals_are_written(
        tmp_path, text):
    """gfortran's reader allows blanks, line breaks and comments between a name and its
    '=' and takes names in any case; the second dt is a repeat however it is written:
    the same one line in the API and in the solver, and the last value holds."""
    with pytest.warns(UserWarning) as caught:
        cfg = gd.Config.from_namelist_text(text)
    assert [str(w.message) for w in caught] == [DUP_NOTE]
    assert cfg.run.dt == 2e-6
    nml, out = tmp_path / "c.nml", tmp_path / "o.h5"
    nml.write_text(text + "\n")
    out.write_bytes(b"")            # the solver says its notes, then refuses the output
    proc = subprocess.run([solver_path(), str(nml), str(out)], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2 and "exists" in proc.stderr, proc.stderr
    assert proc.stderr.splitlines()[0] == f"granudamp-solve: warning: {DUP_NOTE}"


@pytest.mark.parametrize("text, dt, cycles", [
    ("&run dt\n = 2e-6 /", 2e-6, 120),                   # the group's first item
    ("&run dt ! the step\n = 2e-6, cycles = 3 /", 2e-6, 3),
    ("&run cycles = 3,\n dt\n = 2e-6 /", 2e-6, 3),       # after another part's field
])
def test_a_field_whose_equals_is_on_the_next_line_is_read_once(text, dt, cycles):
    """A field written with its '=' on the next line is one item: read, once, with no
    warning (it was dropped as the group's first item, or taken as part of the value
    before it, which another part of the model could not read)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cfg = gd.Config.from_namelist_text(text)
    assert (cfg.run.dt, cfg.run.cycles) == (dt, cycles)


def test_a_string_holding_a_field_and_equals_is_a_value_not_a_repeat(tmp_path):
    """A string value that holds "dt = 1" or its own group's "file = " is a value: no
    warning in the API or the solver; and elements of an array, x(1) and x(2), are two
    fields (the reader's notes, before the model refuses a subscript on a scalar)."""
    text = ("&run dt = 1e-6 /\n&output file = 'run dt = 1, file = b.h5' /\n"
            "&excitation signal_file = \"it's dt = 1e-6, dt = 2e-6.csv\" /\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cfg = gd.Config.from_namelist_text(text)
    assert cfg.output.file == "run dt = 1, file = b.h5" and cfg.run.dt == 1e-6
    nml, out = tmp_path / "c.nml", tmp_path / "o.h5"
    nml.write_text(text)
    out.write_bytes(b"")
    proc = subprocess.run([solver_path(), str(nml), str(out)], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2 and "warning" not in proc.stderr, proc.stderr
    from granudamp import kernel

    def notes(text):
        return kernel._text(kernel._k.gd_echo(kernel._bytes(text))[1])
    assert notes("&run dt(1) = 1e-6, dt(2) = 2e-6 /") == ""
    assert notes("&run dt(1) = 1e-6,\n DT (1) ! again\n = 2e-6 /") == (
        "namelist group &run gives dt(1) twice (dt(1) = 1e-6, then dt(1) = 2e-6): the "
        "last, dt(1) = 2e-6, holds (give each field once)")


def test_many_fields_given_twice_are_warned_of_in_whole_lines_and_counted():
    """More repeated fields than the kernel's buffer of notes holds: the lines that fit,
    whole, then one line counting the rest (not a line cut in the middle of a word)."""
    import re
    import warnings

    text = gd.default_config().to_namelist_text()
    doubled = []
    for line in text.splitlines():
        doubled.append(line)
        if re.match(r"\s*\w+\s*=", line):
            doubled.append(line)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gd.Config.from_namelist_text("\n".join(doubled))
    said = [str(w.message) for w in caught]
    fields = sum(bool(re.match(r"\s*\w+\s*=", line)) for line in text.splitlines())
    whole = [s for s in said if re.fullmatch(r"namelist group &\w+ gives \w+ twice \(.*\): "
                                             r"the last, .* holds \(give each field once\)", s)]
    rest = re.fullmatch(r"(\d+) more fields are given more than once \(the last value of "
                        r"each holds\)", said[-1])
    assert rest and len(whole) == len(said) - 1, said[-3:]
    assert len(whole) + int(rest.group(1)) == fields
