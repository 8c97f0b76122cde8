"""Progress: a bar where someone watches, log lines (start, progress, end) in a script's log."""

import logging
import subprocess
import sys
import textwrap

import granudamp as gd
from granudamp import progress


SCRIPT = textwrap.dedent("""
    import granudamp as gd
    import granudamp.progress
    granudamp.progress.LOG_SECONDS = 0.0       # a line at every kernel call
    cfg = gd.default_config(total_mass=0.6)
    cfg.run.cycles = 3
    cfg.run.settle_time = 0.02
    res = gd.simulate(cfg)
    print(len(res.t))
""")


def test_a_run_with_stderr_redirected_logs_start_progress_and_end(tmp_path):
    log = tmp_path / "run.log"
    with open(log, "w") as err:
        proc = subprocess.run([sys.executable, "-c", SCRIPT], stdout=subprocess.PIPE,
                              stderr=err, text=True, timeout=120)
    assert proc.returncode == 0, log.read_text()
    samples = int(proc.stdout)
    lines = log.read_text().splitlines()
    assert "\r" not in log.read_text()                     # no bar drawn into the log
    assert lines[0].endswith(f"granudamp n=19: started, {samples} samples; 19 granules, "
                             + lines[0].split("; 19 granules, ", 1)[1])
    assert "estimated wall time" in lines[0] and "result file about" in lines[0]
    middle = [line for line in lines[1:-1] if " samples (" in line]
    assert middle and all("elapsed" in line for line in middle), lines
    assert any("left" in line for line in middle), lines
    assert f"granudamp n=19: done, {samples} samples in" in lines[-1], lines


def test_configured_logging_gets_the_lines_and_a_sweep_logs_each_case_result(caplog):
    caplog.set_level(logging.INFO, logger="granudamp")
    bar = progress.Progress(3, "case", "granudamp sweep", None, initial=1, estimate="2 cases")
    bar.update(1, note="m1: xi=0.0300")
    bar.update(1)                                    # (within LOG_SECONDS: no line)
    bar.write("granudamp sweep: case m3 failed: boom")
    bar.close()
    messages = [(r.levelno, r.getMessage()) for r in caplog.records if r.name == "granudamp"]
    assert messages[0] == (logging.INFO, "granudamp sweep: started, 3 cases (1 done before); "
                                         "2 cases")
    assert messages[1][1].startswith("granudamp sweep: 2/3 cases (67 %)")
    assert messages[1][1].endswith("; m1: xi=0.0300")
    assert messages[2] == (logging.WARNING, "granudamp sweep: case m3 failed: boom")
    assert messages[3][1].startswith("granudamp sweep: done, 2 cases in")
    assert len(messages) == 4


def test_no_progress_is_silent(caplog, capsys):
    caplog.set_level(logging.INFO, logger="granudamp")
    cfg = gd.default_config(total_mass=0.3)
    cfg.run.cycles = 1
    cfg.run.settle_time = 0.0
    gd.simulate(cfg, progress=False)
    assert not [r for r in caplog.records if r.name == "granudamp"]
    assert capsys.readouterr().err == ""
