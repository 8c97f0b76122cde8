"""Counts printed beside a noun: "1 case", "2 cases", never "1 cases" or "case(s)"
(granudamp.progress.counted, used by every line that prints a count)."""

import logging
import re
import subprocess
import sys

from granudamp.progress import Progress, counted
from granudamp.report import cycles_note
from granudamp.statistics import pool_replicas

#: a count followed by a plural noun where the count is one, or a "(s)" noun
WRONG = re.compile(r"(?<![\d.])1 [a-z ]*?(cases|steps|samples|granules|workers|threads|cores|"
                   r"processes|replicas|cycles|solutions|frequencies)\b|\(s\)")


def test_counted_is_singular_for_one_and_plural_otherwise():
    assert counted(1, "case") == "1 case"
    assert counted(0, "case") == "0 cases"
    assert counted(3, "case") == "3 cases"
    assert counted(1, "frequency") == "1 frequency"
    assert counted(2, "frequency") == "2 frequencies"
    assert counted(2, "process") == "2 processes"
    assert counted(2, "entry") == "2 entries" and counted(2, "day") == "2 days"
    assert counted(4, "frequency step") == "4 frequency steps"
    assert counted(1, "degree of freedom", "degrees of freedom") == "1 degree of freedom"
    assert counted(2, "degree of freedom", "degrees of freedom") == "2 degrees of freedom"


def test_progress_lines_of_one_unit_say_it_in_the_singular(caplog):
    caplog.set_level(logging.INFO, logger="granudamp")
    bar = Progress(1, "case", "granudamp sweep", None)
    bar.update(1, note="m1: xi=0.0300")
    bar.close()
    messages = [r.getMessage() for r in caplog.records if r.name == "granudamp"]
    assert messages[0] == "granudamp sweep: started, 1 case"
    assert messages[1].startswith("granudamp sweep: 1/1 case (100 %)")
    assert messages[2].startswith("granudamp sweep: done, 1 case in")


def test_notes_of_one_say_it_in_the_singular():
    assert cycles_note(1).startswith("1 analysed cycle: ")
    assert cycles_note(0).startswith("0 analysed cycles: ")
    assert "rests on 1 degree of freedom" in pool_replicas([1.0, 1.1], [0.1, 0.1]).note


def _granudamp(tmp_path, *args):
    proc = subprocess.run([sys.executable, "-m", "granudamp", *args], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout + proc.stderr


def test_a_sweep_of_one_case_on_one_worker_says_so_in_the_singular(tmp_path):
    out = _granudamp(tmp_path, "sweep", "--masses", "0.2", "--fixed-length", "--workers", "1",
                     "--set", "run.cycles=8", "--set", "run.settle_time=0.01",
                     "--out", str(tmp_path / "s.h5"))
    assert "1 case to compute" in out and "on 1 worker" in out, out
    assert "started, 1 case;" in out and "done, 1 case in" in out, out
    assert f"{tmp_path / 's.h5'}: 1 case (1 computed now" in out, out
    assert not WRONG.search(out), WRONG.search(out)


def test_a_frequency_response_of_one_step_says_so_in_the_singular(tmp_path):
    out = _granudamp(tmp_path, "frf", "--masses", "0.2", "--frequencies", "30", "--workers",
                     "1", "--cycles", "8", "--max-cycles", "8", "--set", "run.settle_time=0.01",
                     "--out", str(tmp_path / "f.h5"))
    assert f"{tmp_path / 'f.h5'}: 1 step (1 computed now)" in out, out
    assert "started, 1 step;" in out and "done, 1 step in" in out, out


def test_the_kernels_plan_counts_one_granule_as_one():
    """The plan line (run's and granudamp-solve's, made in the kernel) counts as the
    Python lines do."""
    import granudamp as gd
    from granudamp import kernel

    cfg = gd.default_config(total_mass=1.0)
    cfg.granules.number, cfg.run.cycles = 1, 1
    plan = kernel.plan(cfg.to_namelist_text())
    assert plan.startswith("1 granule, ") and not WRONG.search(plan), plan
    cfg.granules.number = 3
    assert kernel.plan(cfg.to_namelist_text()).startswith("3 granules, ")
