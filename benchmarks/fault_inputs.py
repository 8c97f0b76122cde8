"""Many random file and process faults, each kind in turn; prints how many were survived.

Kinds (each trial at a random moment or size):

* ``disk``      a small disk (tmpfs as root, else RLIMIT_FSIZE) fills during
                ``granudamp run`` or ``granudamp-solve``: exit 3 (or 0 if it fitted) in one
                line, no signal, the file opens, no ``.part`` or lock left behind.
* ``kill``      ``kill -9`` of a run (either front end) at a random moment: the file
                opens (or was not made yet), its samples are whole, and it resumes.
* ``writers``   a second writer of the same output starts at a random moment: one of
                the two is refused in one line (exit 3 while the other writes, exit 2
                once its file exists), the other's run ends complete.
* ``truncate``  a result (complete, or of a killed run) cut at a random length: every
                reader refuses it within a second naming the file (or reads it whole).
* ``parent``    ``kill -9`` of a sweep's parent process: its workers end within 10 s.
* ``export``    ``kill -9`` during ``granudamp export --format lammps --overwrite``: the
                output is the old one or the new one, whole.

    python benchmarks/fault_inputs.py [--trials 10] [--kinds disk,kill,...] [--seed 1]

A survived fault is one that loses no finished sample and leaves no file that cannot
be opened, with no hang, crash or traceback.  Exit status 1 if any fault was not
survived (each one is printed).
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import granudamp as gd  # noqa: E402
from faults import (GRANUDAMP, children, error_lines, half_its_file, parts_left, running, small_disk,  # noqa: E402
                    tiny_case, wait_for)

SOLVER = shutil.which("granudamp-solve") or str(Path(sys.executable).parent / "granudamp-solve")


def _run_cmd(front: str, nml: Path, out: Path, *extra: str) -> list[str]:
    if front == "python":
        return [*GRANUDAMP, "run", str(nml), "--out", str(out), *extra]
    return [SOLVER, str(nml), str(out), *extra]


def _opens(path: Path) -> str:
    """'' if the result file opens and its samples read, else why not."""
    try:
        res = gd.load(path)
        np_t = res.t
        if len(np_t) and not (abs(np_t[-1]) >= 0):
            return "its last time is not a number"
        if res.granules and len(res.granule_index):
            last = res.z_h[-1]
            if (last == 0).all():
                return "its last snapshot is zeros"
        return ""
    except Exception as exc:  # noqa: BLE001 - every failure is a finding
        return f"does not open: {type(exc).__name__}: {exc}"


def trial_disk(rng: random.Random, folder: Path) -> str:
    front = rng.choice(["python", "solver"])
    cfg = tiny_case(rng.randint(10, 30))
    nml = cfg.to_namelist(folder / "case.nml")
    # a disk from a fifth of the planned file to a little more than the whole of it
    with small_disk(folder, rng.uniform(0.4, 2.4) * half_its_file(cfg)) as (disk, limit):
        out = disk / "run.h5"
        proc = subprocess.run(_run_cmd(front, nml, out), capture_output=True, text=True,
                              timeout=300, preexec_fn=limit)
        lines = error_lines(proc.stderr)
        if proc.returncode not in (0, 3):
            return f"{front}: exit {proc.returncode}: {lines[-3:]}"
        if proc.returncode == 3 and (len(lines) != 1 or "cannot write" not in lines[0]):
            return f"{front}: not one line: {lines}"
        if out.exists():
            why = _opens(out)
            if why:
                return f"{front}: the file {why}"
        left = parts_left(disk)
        if left:
            return f"{front}: left behind {left}"
    return ""


def trial_kill(rng: random.Random, folder: Path) -> str:
    front = rng.choice(["python", "solver"])
    cfg = tiny_case(8, rng.choice([0, 1, 7]))
    nml = cfg.to_namelist(folder / "case.nml")
    out = folder / "run.h5"
    proc = subprocess.Popen(_run_cmd(front, nml, out, "--overwrite"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL,
                            env=dict(os.environ, GRANUDAMP_CHECKPOINT_SECONDS="0.05"))
    time.sleep(rng.uniform(0.0, 2.5))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if not out.exists():
        return ""
    why = _opens(out)
    if why.startswith("does not open") and "first sample" in why:
        return ""                               # killed before its first commit
    if why:
        return f"{front}: the file {why}"
    try:
        full = gd.resume(out, progress=False)
    except Exception as exc:  # noqa: BLE001
        return f"{front}: the resume failed: {exc}"
    if not full.complete:
        return f"{front}: the resume did not complete"
    return ""


def trial_writers(rng: random.Random, folder: Path) -> str:
    fronts = [rng.choice(["python", "solver"]) for _ in range(2)]
    cfg = tiny_case(10, 0)
    nml = cfg.to_namelist(folder / "case.nml")
    out = folder / "run.h5"
    out.unlink(missing_ok=True)
    first = subprocess.Popen(_run_cmd(fronts[0], nml, out), stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
    time.sleep(rng.uniform(0.0, 3.0))
    second = subprocess.run(_run_cmd(fronts[1], nml, out), capture_output=True, text=True,
                            timeout=300)
    first_err = first.communicate(timeout=300)[1] if first.stderr else ""
    codes = (first.returncode, second.returncode)
    refused = second if second.returncode != 0 else None
    if sorted(c == 0 for c in codes) != [False, True]:
        # both ran one after the other (the second started after the first ended) is
        # the only way both may end 0 -- and then the second must have been refused
        return f"{fronts}: exit codes {codes} (one writer must be refused)"
    lines = error_lines(second.stderr if refused is not None else first_err)
    loser = second.returncode if refused is not None else first.returncode
    if loser not in (2, 3) or len(lines) != 1:
        return f"{fronts}: the refused writer: exit {loser}, {lines}"
    if not gd.load(out).complete:
        return f"{fronts}: the run that wrote is not complete"
    return ""


_TRUNCATE_SOURCES: dict = {}


def trial_truncate(rng: random.Random, folder: Path) -> str:
    kind = rng.choice(["complete", "killed"])
    src = _TRUNCATE_SOURCES.get(kind)
    if src is None:
        src = folder.parent / f"source_{kind}.h5"
        cfg = tiny_case(6, 5)
        if kind == "complete":
            gd.simulate(cfg, progress=False, out=src)
        else:
            nml = cfg.to_namelist(folder.parent / "src.nml")
            p = subprocess.Popen([SOLVER, str(nml), str(src)], stderr=subprocess.DEVNULL,
                                 env=dict(os.environ, GRANUDAMP_CHECKPOINT_SECONDS="0.05"))
            time.sleep(0.8)
            p.send_signal(signal.SIGKILL)
            p.wait()
        _TRUNCATE_SOURCES[kind] = src
    data = src.read_bytes()
    cut = folder / "cut.h5"
    cut.write_bytes(data[: rng.randrange(0, len(data) + 1)])
    t0 = time.time()
    try:
        gd.load(cut)
        ok = len(cut.read_bytes()) == len(data)
        if not ok:
            return f"{kind}: a file cut to {cut.stat().st_size} of {len(data)} bytes was read"
    except (OSError, ValueError) as exc:
        if str(cut) not in str(exc):
            return f"{kind}: the refusal does not name the file: {exc}"
    except Exception as exc:  # noqa: BLE001
        return f"{kind}: {type(exc).__name__}: {exc}"
    if time.time() - t0 > 1.0:
        return f"{kind}: took {time.time() - t0:.1f} s"
    return ""


def trial_parent(rng: random.Random, folder: Path) -> str:
    out = folder / "sweep.h5"
    cmd = [*GRANUDAMP, "sweep", "--masses", "0.3", "0.5", "--fixed-length", "--workers", "2",
           "--set", "run.cycles=200", "--set", "run.settle_time=0", "--set",
           "excitation.ramp_cycles=0", "--out", str(out), "--overwrite"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: len([p for p in children(proc.pid) if running(p)]) >= 1, 60)
        time.sleep(rng.uniform(0.0, 3.0))
        workers = [p for p in children(proc.pid) if running(p)]
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        if not wait_for(lambda: not any(running(p) for p in workers), 10):
            return f"workers {workers} outlived their parent"
    finally:
        for p in children(proc.pid):
            try:
                os.kill(p, signal.SIGKILL)
            except OSError:
                pass
        proc.stdout.close()
    return ""


_EXPORT: dict = {}


def trial_export(rng: random.Random, folder: Path) -> str:
    if not _EXPORT:
        src = folder.parent / "export_source.h5"
        gd.simulate(tiny_case(6, 2), progress=False, out=src)
        dump = folder.parent / "good.dump"
        from granudamp.export import export_lammps_dump

        export_lammps_dump(src, dump)
        _EXPORT.update(src=src, good=dump.read_bytes())
    out = folder / "run.dump"
    out.write_bytes(_EXPORT["good"])
    proc = subprocess.Popen([*GRANUDAMP, "export", str(_EXPORT["src"]), "--format", "lammps",
                             "--out", str(out), "--overwrite"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    time.sleep(rng.uniform(0.5, 4.0))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if out.read_bytes() != _EXPORT["good"]:
        return f"the dump is not whole ({out.stat().st_size} of {len(_EXPORT['good'])} bytes)"
    return ""


KINDS = {"disk": trial_disk, "kill": trial_kill, "writers": trial_writers,
         "truncate": trial_truncate, "parent": trial_parent, "export": trial_export}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=10, help="faults of each kind (default 10)")
    p.add_argument("--kinds", default=",".join(KINDS), help="comma-separated: " + ", ".join(KINDS))
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()
    rng = random.Random(args.seed)
    failures = 0
    with tempfile.TemporaryDirectory() as d:
        for kind in args.kinds.split(","):
            survived, t0 = 0, time.perf_counter()
            for i in range(args.trials):
                folder = Path(d) / f"{kind}{i}"
                folder.mkdir()
                why = KINDS[kind](rng, folder)
                if why:
                    print(f"  {kind} #{i}: NOT survived: {why}", flush=True)
                else:
                    survived += 1
                shutil.rmtree(folder, ignore_errors=True)
            failures += args.trials - survived
            print(f"{kind:9s} {survived:4d} of {args.trials} survived "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
