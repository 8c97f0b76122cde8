"""Mutated namelists through the three front doors (shared by the test and benchmarks/fuzz_inputs.py).

A front door passes when every input ends one of these ways: accepted (a result,
exit 0), a run that failed with a message (SimulationError, exit 1), or bad input
reported in one line (ConfigError, exit 2).  Never a signal, a traceback, another
exception, or silence.
"""

from __future__ import annotations

import contextlib
import io
import random
import re
import subprocess
from pathlib import Path

import granudamp as gd

#: a tiny valid case: 3 granules, one short cycle
BASE = """&primary mass = 20.0, stiffness = 7.1e5, damping = 37.7 /
&container width = 0.201 /
&granules total_mass = 0.1, radius = 0.005, columns = 20 /
&contact mu_wall = 0.3, restitution_wall = 0.6 /
&excitation base_acceleration = 1.0, frequency = 0.0, ramp_cycles = 0.5 /
&run cycles = 1, settle_time = 0.002, output_every = 0 /
&output granule_every = 1 /
"""
VALUES = ["1e308", "1e400", "-1e308", "1e-320", "0", "-1", "-0.5", "NaN", "nan", "Inf", "-inf",
          "'abc'", "abc", "T", ".false.", "3*2.0", "2*", "1e", "--1", "", "1,2,3", "1d5", "0x10",
          "2147483648", "-2147483649", "99999999999999999999", "1.0e-5", "1e9", "1e6", "'", '"',
          "'lattice'", "'hertz'", "'sgn'", "'regularized'", "0.5", "2", "100000", "1e-30"]
FIELDS = [f"{g}.{n}" for g, n, *_ in gd.field_reference()]
GROUPS = ["primary", "container", "granules", "contact", "excitation", "run", "output"]
QUICK_SECONDS = 0.5   # valid cases estimated to take longer are only started, not run through


def mutate(rng: random.Random, base: str = BASE) -> bytes:
    """One mutated input (bytes: some are not text at all)."""
    kind = rng.randrange(12)
    text = base
    if kind <= 4:                                    # a field set to an odd value
        for _ in range(rng.randint(1, 3)):
            group, name = rng.choice(FIELDS).split(".")
            value = rng.choice(VALUES)
            if f"&{group}" in text:
                text = text.replace(f"&{group} ", f"&{group} {name} = {value}, ", 1)
            else:
                text += f"&{group} {name} = {value} /\n"
    elif kind == 5:                                  # a group missing
        g = rng.choice(GROUPS)
        text = re.sub(rf"&{g}[^\n]*\n", "", text)
    elif kind == 6:                                  # a group repeated
        line = rng.choice(text.splitlines())
        text += line + "\n"
    elif kind == 7:                                  # an unknown group or name
        text += rng.choice(["&extra x = 1 /\n", "&run bogus = 1 /\n", "&primary masss = 2 /\n",
                            "&&run /\n", "&end\n", "$run cycles = 2 $end\n"])
    elif kind == 8:                                  # cut off anywhere
        text = text[:rng.randrange(len(text))]
    elif kind == 9:                                  # random bytes
        return bytes(rng.randrange(256) for _ in range(rng.randint(0, 400)))
    elif kind == 10:                                 # a terminator or quote lost or added
        i = rng.randrange(len(text))
        text = text[:i] + rng.choice(["/", "'", '"', "&", "!", "=", ",", "\n", "*"]) + text[i + 1:]
    else:                                            # lines shuffled, case changed
        lines = text.splitlines()
        rng.shuffle(lines)
        text = "\n".join(lines).upper() + "\n"
    return text.encode()


def _quick(data: bytes) -> tuple[bool, bool]:
    """(valid, quick): does the case pass the checks, and is it estimated to run in seconds?"""
    try:
        cfg = gd.Config.from_namelist_text(data.decode("utf-8"))
        info = cfg.validate()
    except (gd.ConfigError, UnicodeDecodeError):
        return False, False
    return True, info["wall_time_estimate"] < QUICK_SECONDS and info["memory_estimate"] < 2e9


def check_api(data: bytes) -> str:
    """The Python API: 'bad input', 'ran', 'failed run' or 'started' (a valid slow case)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return "bad input"        # the API takes str; bytes that are not text never reach it
    try:
        cfg = gd.Config.from_namelist_text(text)
        info = cfg.validate()
        if not (info["wall_time_estimate"] < QUICK_SECONDS and info["memory_estimate"] < 2e9):
            assert cfg.plan()
            return "started"
        gd.simulate(cfg, progress=False)
        return "ran"
    except gd.ConfigError as exc:
        assert str(exc) and "\n" not in str(exc), repr(exc)
        return "bad input"
    except gd.SimulationError as exc:
        assert str(exc)
        return "failed run"


def check_solver(solver: str, data: bytes, folder: Path) -> str:
    path = folder / "case.nml"
    path.write_bytes(data)
    valid, quick = _quick(data)
    out = folder / "out.h5"
    if valid and not quick:       # a valid long run: it must say what it is about to do, then go
        proc = subprocess.Popen([solver, str(path), str(out), "--overwrite"], stderr=subprocess.PIPE,
                                stdout=subprocess.DEVNULL)
        try:
            first = proc.stderr.readline().decode("utf-8", "replace")
        finally:
            proc.kill()
            proc.wait()
        assert first.startswith("granudamp-solve: ") and "estimated wall time" in first, first
        return "started"
    proc = subprocess.run([solver, str(path), str(out), "--overwrite"], capture_output=True, timeout=120)
    err = proc.stderr.decode("utf-8", "replace")
    assert proc.returncode >= 0, f"killed by signal {-proc.returncode}: {data!r}"
    if proc.returncode == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("granudamp-solve: error: "), err
        return "bad input"
    assert proc.returncode in (0, 1), (proc.returncode, err)
    assert out.exists()
    return "ran" if proc.returncode == 0 else "failed run"


def check_cli(data: bytes, folder: Path) -> str:
    from granudamp.cli import main

    path = folder / "cli.nml"
    path.write_bytes(data)
    valid, quick = _quick(data)
    if valid and not quick:
        return "started"         # the solver check covers the announcement of a long run
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["run", str(path), "--out", str(folder / "cli.h5"), "--overwrite"])
    if rc == 2:
        lines = err.getvalue().strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("granudamp run: error: "), err.getvalue()
        return "bad input"
    assert rc in (0, 1), (rc, err.getvalue())
    assert rc == 0 or "error: " in err.getvalue()
    return "ran" if rc == 0 else "failed run"
