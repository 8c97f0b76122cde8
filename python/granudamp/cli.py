"""Command line: ``granudamp run | analyze | sweep | frf | predict | export | animate | plot |
cases``.

Exit status: 0 done; 1 a run failed (its samples so far are written) or a sweep case
failed; 2 bad input or usage (also an output that exists, without ``--overwrite``, or
that is an input of the command); 3 an output could not be written (a full disk, no
permission, another process writing it) or a service the command needs does not answer
(``sweep --scheduler`` where no Dask scheduler answers); 130 after Ctrl-C, the finished
work kept, or one line saying that nothing was written (SIGTERM stops the same clean way).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from ._version import __version__, kernel_cpu
from .progress import counted

__all__ = ["main"]


def _values(text: str) -> list[float]:
    """One command-line word: numbers (blank- or comma-separated), or ranges START:STOP:STEP
    (STOP included)."""
    words = text.replace(",", " ").split()
    if len(words) != 1:
        return [v for w in words for v in _values(w)]
    parts = text.strip().split(":")
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number or a range START:STOP:STEP (e.g. 1:7:0.5)") from None
    if len(parts) == 1:
        return nums
    if len(parts) == 3 and nums[2] > 0 and nums[1] < nums[0]:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a range START:STOP:STEP: STOP must be >= START; give "
            f"{parts[1]}:{parts[0]}:{parts[2]} (`granudamp frf "
            "--direction down` steps its frequencies downward)")
    if len(parts) != 3 or not nums[2] > 0 or nums[1] < nums[0]:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a range START:STOP:STEP with STEP > 0 and STOP >= START (e.g. 1:7:0.5)")
    start, stop, step = nums
    count = int((stop - start) / step + 1e-9) + 1
    return [round(start + k * step, 12) for k in range(count)]


def _flatten(groups):
    return None if groups is None else [v for g in groups for v in g]


def _precision(text: str) -> float:
    try:
        p = float(text)
    except ValueError:
        p = float("nan")
    if not 0 < p < 1:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not allowed: the precision is a relative standard error in (0, 1), e.g. 0.03")
    return p


def _seconds(option: str):
    """The argparse type of `option`: a number of seconds > 0, else an error (argparse
    puts the option's name before it) with the value and what is allowed."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not (value > 0 and value != float("inf")):
            raise argparse.ArgumentTypeError(
                f"{text!r} is not allowed: it must be a number of seconds > 0, e.g. 5")
        return value
    return parse


def _positive(option: str, what: str, field: str | None = None):
    """The argparse type of `option`: a whole number >= 1 (`what` says what it counts),
    else an error (argparse puts the option's name before it) with the value and what is
    allowed; `field`: the namelist field the option sets, named as the kernel names it."""
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = 0
        if n < 1:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not allowed: it must be a whole number >= 1 ({what})"
                if field is None else
                f"{field} = {text!r} is not allowed: it must be an integer >= 1 ({what}), "
                "e.g. 2")
        return n
    parse.__name__ = option
    return parse


_threads = _positive("--threads", "the OpenMP threads of each run", field="run.threads")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="granudamp", description="Granular damper simulation "
                                "and analysis (SI units). Commands: run, analyze, sweep, frf, predict, "
                                "export, animate, plot, cases.")
    p.add_argument("--version", action="version", version=f"granudamp {__version__} (kernel built for cpu={kernel_cpu})")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="simulate one case and write its HDF5 result")
    r.add_argument("case", nargs="?", help="namelist file or built-in case (paper, spheres; "
                                           "default: paper); or --case")
    r.add_argument("--case", dest="case_option", metavar="CASE",
                   help="the same as the positional CASE, as sweep and frf take it")
    r.set_defaults(run_parser=r)        # for an error about two arguments together
    r.add_argument("--out", help="HDF5 result file (default: &output file of the case)")
    r.add_argument("--mass", type=float, help="total granular mass [kg] (overrides the case)")
    r.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="override a case field, e.g. --set run.cycles=20 (repeatable)")
    r.add_argument("--figures", help="also analyse and write figures to this folder")
    r.add_argument("--resume", metavar="FILE",
                   help="continue the interrupted run in FILE (of granudamp run or granudamp-solve)")
    r.add_argument("--precision", type=_precision, default=None, metavar="P",
                   help="run past run.cycles until xi_error/xi <= P (e.g. 0.03) and steady")
    r.add_argument("--max-cycles", type=_positive("--max-cycles", "cycles"), default=None,
                   help="longest run for --precision [cycles] (default 600)")
    r.add_argument("--replicas", type=_positive("--replicas", "independent starts of the case"),
                   default=1, metavar="R",
                   help="run R independent starts of the case (in parallel) and pool them: "
                        "errors cover the scatter between runs too; replica r >= 1 goes to "
                        "OUT-stem.replica<r>.h5 (default 1)")
    r.add_argument("--threads", type=_threads, default=None, metavar="N",
                   help="OpenMP threads of the run's kernel (sets run.threads; the results "
                        "do not depend on it; replicas run on cores // N processes)")
    r.add_argument("--overwrite", action="store_true",
                   help="replace an existing output file (an interrupted run in it is lost: "
                        "continue it with --resume instead)")

    a = sub.add_parser("analyze", help="m_eq, m_rel, xi and the mechanism split of a result file",
                       description="The analysis of the run in FILE, each estimate with its "
                       "standard error. FILE of a run with --replicas: every replica's file "
                       "(beside FILE) analysed and pooled, the table run --replicas prints.")
    a.add_argument("file", help="HDF5 result of granudamp run, granudamp-solve or simulate")
    a.add_argument("--cycles", type=_positive("--cycles", "whole cycles to analyse"),
                   help="analyse the last N whole cycles (default: every cycle after the transient)")
    a.add_argument("--figures", help="folder for the Lissajous and time-history figures")

    s = sub.add_parser("sweep", help="the 1-7 kg mass sweep (the main job), resumable")
    s.add_argument("--case", help="namelist file or built-in case: paper (the default, the "
                                  "paper's cylinders), spheres (a box of steel balls)")
    s.add_argument("--masses", type=_values, nargs="+", default=None, metavar="M",
                   help="total granular masses [kg], e.g. --masses 1 2 3 or 1:7:0.5 (default 1..7)")
    s.add_argument("--accelerations", type=_values, nargs="+", default=None, metavar="A",
                   help="acceleration amplitudes of the driven part (base, or container with "
                        "--set excitation.drive=container) [m/s^2], values or START:STOP:STEP "
                        "(default 1.0)")
    s.add_argument("--frequencies", type=_values, nargs="+", default=None, metavar="F",
                   help="excitation frequencies [Hz], values or START:STOP:STEP; 0: natural "
                        "frequency with rigid granules (default: the case's)")
    s.add_argument("--out", default="granudamp_sweep.h5", help="HDF5 sweep file")
    s.add_argument("--figures", default=None, help="folder for Figs. 5, 6 and xi by mechanism")
    s.add_argument("--workers", type=_positive("--workers", "worker processes"), default=None,
                   help="local worker processes (default: cores, or cores // --threads)")
    s.add_argument("--threads", type=_threads, default=None, metavar="N",
                   help="OpenMP threads of each case (sets run.threads; the results do not "
                        "depend on it) (default: one a worker, the cores shared among the "
                        "last cases)")
    s.add_argument("--scheduler", default=None,
                   help="Dask distributed scheduler address (tcp://host:port): run the cases there")
    s.add_argument("--connect-timeout", type=_seconds("--connect-timeout"), default=None,
                   metavar="SECONDS",
                   help="how long to wait for --scheduler to answer [s] (default 5)")
    s.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="override a case field, e.g. --set run.cycles=20 (repeatable)")
    s.add_argument("--analysis-cycles", type=_positive("--analysis-cycles", "whole cycles "
                                                        "to analyse"), default=None,
                   help="analyse the last N whole cycles of each run (default: every cycle "
                        "after the transient)")
    s.add_argument("--precision", type=_precision, default=None, metavar="P",
                   help="run each case until xi_error/xi <= P and steady (default 0.03)")
    s.add_argument("--max-cycles", type=_positive("--max-cycles", "cycles"), default=None,
                   help="longest run of a case for its precision [cycles] (default 400)")
    s.add_argument("--fixed-length", action="store_true",
                   help="run each case exactly run.cycles, whatever its precision")
    s.add_argument("--overwrite", action="store_true", help="start a new file instead of resuming")
    s.add_argument("--replicas", type=_positive("--replicas", "independent starts of the case"),
                   default=1, metavar="R",
                   help="R independent starts of each case, pooled (errors cover the "
                        "scatter between runs; --precision tests the pooled error) (default 1)")

    fr = sub.add_parser("frf", help="stepped-sine frequency response of the coupled system, "
                        "resumable")
    fr.add_argument("--case", help="namelist file or built-in case (paper, spheres; default: "
                                   "paper)")
    fr.add_argument("--frequencies", type=_values, nargs="+", required=True, metavar="F",
                    help="excitation frequencies [Hz], values or START:STOP:STEP")
    fr.add_argument("--direction", choices=("up", "down", "both"), default="up",
                    help="step the frequency up, down or both (default: up)")
    fr.add_argument("--masses", type=_values, nargs="+", default=None, metavar="M",
                    help="total granular masses [kg] (default 5)")
    fr.add_argument("--out", default="granudamp_frf.h5", help="HDF5 frequency-response file")
    fr.add_argument("--figures", default=None, help="folder for frf.png")
    fr.add_argument("--workers", type=_positive("--workers", "worker processes"),
                    default=None,
                    help="local worker processes, one chain (mass x direction) each "
                         "(default: cores, or cores // --threads)")
    fr.add_argument("--threads", type=_threads, default=None, metavar="N",
                    help="OpenMP threads of each step (sets run.threads; the results do not "
                         "depend on it) (default: the case's run.threads)")
    fr.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                    help="override a case field (repeatable)")
    fr.add_argument("--cycles", type=_positive("--cycles", "cycles"), default=None,
                    help="least cycles of each step (default 30)")
    fr.add_argument("--precision", type=_precision, default=None, metavar="P",
                    help="run each step until xi_error/xi <= P and steady (default 0.05)")
    fr.add_argument("--max-cycles", type=_positive("--max-cycles", "cycles"), default=None,
                    help="longest run of a step [cycles] (default 400)")
    fr.add_argument("--overwrite", action="store_true", help="start a new file instead of resuming")

    pr = sub.add_parser("predict", help="the coupled response predicted from a damper map "
                        "(a container-drive sweep) by harmonic balance")
    pr.add_argument("map", help="sweep file of a container drive: one mass, accelerations x "
                    "frequencies")
    pr.add_argument("--frequencies", type=_values, nargs="+", required=True, metavar="F",
                    help="frequencies [Hz] to predict at, values or START:STOP:STEP")
    pr.add_argument("--case", help="namelist of the primary system, or a built-in case (paper, "
                                   "spheres; default: paper)")
    pr.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                    help="override a case field (repeatable)")
    pr.add_argument("--out", default="granudamp_prediction.h5", help="HDF5 prediction file")
    pr.add_argument("--figures", default=None, help="folder for frf.png of the prediction")
    pr.add_argument("--overwrite", action="store_true", help="replace an existing --out file")

    ex = sub.add_parser("export", help="a result file for viewers: XDMF (ParaView) or a LAMMPS "
                        "dump (OVITO, VMD)")
    ex.add_argument("file", help="HDF5 result with granule snapshots")
    ex.add_argument("--format", choices=("xdmf", "lammps"), default="xdmf",
                    help="xdmf: an XDMF file that points into FILE (ParaView, VisIt); lammps: a "
                         "LAMMPS text dump (OVITO, VMD) (default: xdmf)")
    ex.add_argument("--out", default=None, help="output file (default: beside FILE, .xdmf or .dump)")
    ex.add_argument("--overwrite", action="store_true", help="replace an existing output file")

    an = sub.add_parser("animate", help="an animation of the bed (mp4 with ffmpeg, else gif)")
    an.add_argument("file", help="HDF5 result with granule snapshots")
    an.add_argument("--out", default="bed.mp4", help="bed.mp4 or bed.gif (default bed.mp4)")
    an.add_argument("--color", choices=("speed", "spin"), default="speed",
                    help="colour the granules by speed or spin (default speed)")
    an.add_argument("--fps", type=int, default=20, help="frames per second (default 20)")
    an.add_argument("--max-frames", type=int, default=400,
                    help="at most this many frames, evenly spaced over the snapshots (default 400)")
    an.add_argument("--view", choices=("projection", "slice"), default=None,
                    help="spheres only: all of them seen along z, the nearest on top "
                         "(projection, the default), or the slice z = --slice-at")
    an.add_argument("--slice-at", type=float, default=None, metavar="Z",
                    help="spheres, --view slice: the plane z [m] (default: the container's "
                         "middle)")
    an.add_argument("--overwrite", action="store_true", help="replace an existing output file")

    pl = sub.add_parser("plot", help="redraw the figures of a sweep, frf or prediction file")
    pl.add_argument("file", help="HDF5 file of granudamp sweep, frf or predict")
    pl.add_argument("--figures", default="figures", help="output folder (default: figures)")
    pl.add_argument("--loops", action="store_true",
                    help="also each case's Lissajous loops and time histories (figures/<case>/)")
    pl.add_argument("--overlay", default=None, metavar="PREDICTION.h5",
                    help="frf files: draw this prediction over the stepped-sine response")

    sub.add_parser("cases", help="list the built-in cases and their namelist files")
    return p


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as the command line shows it: one line ``granudamp: warning: <message>``
    (no file, line or source)."""
    text = str(message).removeprefix("warning: ")
    try:
        print(f"granudamp: warning: {text}", file=file or sys.stderr, flush=True)
    except OSError:             # a closed stderr: the warning cannot be shown
        pass


#: commands running here (main), while which warnings are shown as :func:`_show_warning`
_RUNNING = [0]


def warning_format():
    """The command line's way of showing a warning (:func:`_show_warning`) while a
    command runs here, else None: worker processes started by spawn or forkserver
    inherit nothing of it, and install it themselves (granudamp.workers)."""
    return _show_warning if _RUNNING[0] else None


def main(argv=None) -> int:
    import warnings

    shown = warnings.showwarning
    warnings.showwarning = _show_warning
    _RUNNING[0] += 1
    try:
        return _main(argv)
    finally:
        _RUNNING[0] -= 1
        warnings.showwarning = shown


def _main(argv) -> int:
    args = _parser().parse_args(argv)
    if args.command == "run" and args.case_option is not None:
        if args.case is not None:
            args.run_parser.error(f"the case is given twice, as CASE {args.case!r} and as "
                                  f"--case {args.case_option!r}: give one of them")
        args.case = args.case_option
    from .safefile import terminate_as_interrupt

    previous = terminate_as_interrupt()
    try:
        return _dispatch(args)
    finally:
        if previous is not None:
            import signal

            signal.signal(signal.SIGTERM, previous)


def _dispatch(args) -> int:
    from .errors import ConfigError, SimulationError, UnreachableError
    from .safefile import EXIT_OUTPUT, OutputError, OutputExists

    try:
        return {"run": _run, "analyze": _analyze, "sweep": _sweep, "frf": _frf,
                "predict": _predict, "export": _export, "animate": _animate, "plot": _plot,
                "cases": _cases}[args.command](args)
    except SimulationError as exc:        # the input was fine, the run failed (as the solver: 1)
        print(f"granudamp {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except UnreachableError as exc:       # a service it needs does not answer (as an output: 3)
        print(f"granudamp {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_OUTPUT
    except OutputError as exc:            # an output cannot be written (as the solver: 3)
        print(f"granudamp {args.command}: error: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_OUTPUT
    except OutputExists as exc:           # an output that is there, or is an input
        print(f"granudamp {args.command}: error: {exc.strerror}", file=sys.stderr)
        return 2
    except (ConfigError, ValueError, OSError) as exc:
        words = (exc.strerror if isinstance(exc, OSError) and exc.strerror and
                 exc.filename is None else exc)      # no "[Errno 5]" before the sentence
        print(f"granudamp {args.command}: error: {words}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        said = getattr(exc, "granudamp_outcome", "interrupted; finished work is kept")
        print(f"granudamp {args.command}: {said}", file=sys.stderr)
        return _interrupt_status(exc)


def _signal_status(signum: int | None) -> int:
    """The exit status after the signal `signum` stopped the work: 128 + it (130 after
    Ctrl-C, 143 after SIGTERM; 130 when the signal is not known)."""
    import signal

    return 128 + int(signum or signal.SIGINT)


def _stopped_status(res) -> int:
    """A run that a signal stopped and that returned its result (Result.stopped_by)."""
    return _signal_status(res.stopped_by)


def _interrupt_status(exc: BaseException | None = None) -> int:
    """An interruption raised out of the work: SIGTERM's, or Ctrl-C's."""
    import signal

    from .safefile import _Terminated

    return _signal_status(signal.SIGTERM if isinstance(exc, _Terminated) else None)


def _run(args) -> int:
    from . import simulate
    from .config import Config
    from .simulate import DEFAULT_MAX_CYCLES
    from .builtin import case_path
    from .sweep import _split_override

    from .closure import LedgerWarning
    from .cores import share_cores, warn_oversubscribed
    from .replicas import ReplicaWarning, replica_path
    from .safefile import FileLock, guard_output

    if args.resume:
        from .simulate import resume

        if args.threads is not None:
            raise ValueError("--threads does not apply to --resume: the run continues on "
                             "the run.threads it was started with")
        res = resume(args.resume, progress=True)
        print(f"wrote {args.resume} ({counted(len(res.t), 'sample')}, "
              f"{'complete' if res.complete else 'interrupted again'})")
        return 0 if res.complete else _stopped_status(res)
    cfg = Config.from_namelist(case_path(args.case))
    if args.mass is not None:
        cfg.granules.total_mass, cfg.granules.number = args.mass, -1
    for s in args.set:
        cfg.set(*_split_override(s))
    if args.threads is not None:
        cfg.run.threads = args.threads
    out = Path(args.out or cfg.output.file)
    with FileLock(out):          # a second writer of `out` is refused before any work
        guard_output(out, inputs=(args.case, cfg.excitation.signal_file or None),
                     overwrite=args.overwrite, resume_hint=True)
        if args.replicas > 1:            # replica r >= 1 goes beside `out`: the same rule
            for r in range(1, args.replicas):
                guard_output(replica_path(out, r), overwrite=args.overwrite,
                             inputs=(args.case, cfg.excitation.signal_file or None))
        print(f"granudamp run: {cfg.plan()}" + (
            "" if args.precision is None else
            f"; then on to {'E_d' if cfg.excitation.drive == 'container' else 'xi'} within "
            f"{100 * args.precision:g} % (at most "
            f"{args.max_cycles or DEFAULT_MAX_CYCLES} cycles)"), file=sys.stderr, flush=True)
        procs = min(args.replicas, share_cores(cfg.run.threads, None))   # (run_replicas')
        if args.replicas > 1:
            from .progress import duration_text
            from .sweep import makespan

            one = cfg.validate()["wall_time_estimate"]          # a replica: the plan above
            print(f"granudamp run: {counted(args.replicas, 'replica')} (the settled bed thrown up with "
                  f"seeds {cfg.granules.seed}..{cfg.granules.seed + args.replicas - 1} and "
                  f"settled again) on {counted(procs, 'process')}: about "
                  f"{duration_text(makespan([one] * args.replicas, procs))} of wall time"
                  + ("" if args.precision is None else " to run.cycles"),
                  file=sys.stderr, flush=True)
        warn_oversubscribed(cfg.run.threads, procs)
        outputs = [out] + [replica_path(out, r) for r in range(1, args.replicas)]
        before = _stamps(outputs)
        # a single run's open ledger is said by its printed analysis, or else once at the
        # end, whatever ends the command; a replica set's notes are lines of its table,
        # while each replica's run (in a worker process, maybe) says its own ledger
        held, said = [], []
        kinds = (ReplicaWarning,) if args.replicas > 1 else (LedgerWarning,)
        try:
            try:
                with _said_beside_the_numbers(*kinds) as held:
                    res = simulate(cfg, progress=True, precision=args.precision,
                                   max_cycles=args.max_cycles, out=out, replicas=args.replicas)
            except KeyboardInterrupt as exc:
                if _stamps(outputs) == before:
                    exc.granudamp_outcome = ("interrupted while settling the bed: nothing was "
                                             "written" if cfg.run.settle_time > 0 else
                                             "interrupted: nothing was written")
                raise
            _report_run(args, out, res, said)
        finally:
            if not said:
                _show_held(held, LedgerWarning)     # no analysis printed: said here
        return _stopped_status(res) if res.interrupted else 0


def _report_run(args, out, res, said: list) -> None:
    """Print what `granudamp run` wrote, the replica set's table, and (with
    ``--figures``) the analysis and its figures; `said` gains an entry once a single
    run's analysis, which ends with its ledger's line, is printed."""
    from . import analyze

    reached = "" if res.precision_reached is None else (
        ", precision reached" if res.precision_reached else ", precision NOT reached")
    print(f"wrote {out} ({counted(len(res.t), 'sample')}, {counted(res.info['number'], 'granule')}"
          f"{', interrupted' if res.interrupted else ''}{reached})")
    if res.replicas is not None:
        for p in res.replicas.paths[1:]:
            print(f"wrote {p}")
        print(res.replicas)
    if res.interrupted:
        print(f"granudamp run: interrupted; continue with granudamp run --resume {out}",
              file=sys.stderr)
        return
    if args.figures:
        from .plotting import analysis_figures

        if res.replicas is None:
            a = analyze(res)
            print(a)
            said.append(True)
        else:                           # the pooled table above is the run's analysis
            a = res.replicas.analyses[0]
            print(f"figures of replica 0 ({out}):")
        for p in analysis_figures(a, args.figures, res):
            print(f"wrote {p}")


@contextlib.contextmanager
def _said_beside_the_numbers(*categories):
    """A context in which the warnings of `categories` are held back, not shown: the
    command prints each beside the numbers it qualifies (a replica set's notes,
    :class:`~granudamp.replicas.ReplicaWarning`, as lines of the set's table; a ledger
    that does not close, :class:`~granudamp.closure.LedgerWarning`, as the last line of
    the printed analysis).  Every other warning is shown as it comes.

    Yields
    ------
    list of warnings.WarningMessage
        The warnings held back, in order, for :func:`_show_held` to show those that the
        command ends up not printing.  Hold only warnings raised in this process: a
        worker forked inside the context holds its own in a list the command never sees.
    """
    import warnings

    held = []
    with warnings.catch_warnings():
        shown = warnings.showwarning

        def hold(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, categories):
                held.append(warnings.WarningMessage(message, category, filename, lineno,
                                                    file, line))
            else:
                shown(message, category, filename, lineno, file, line)

        warnings.showwarning = hold
        yield held


def _show_held(held, category=Warning) -> None:
    """Show the warnings of `held` (of :func:`_said_beside_the_numbers`) that are of
    `category`, as they would have been shown when raised."""
    import warnings

    for w in held:
        if issubclass(w.category, category):
            warnings.showwarning(w.message, w.category, w.filename, w.lineno, w.file, w.line)


def _stamps(paths) -> list:
    """What each file of `paths` is now: (size, modification time) or None when it is
    not there; two equal lists mean nothing was written to them in between."""
    def stamp(path):
        try:
            st = Path(path).stat()
        except OSError:
            return None
        return st.st_size, st.st_mtime_ns
    return [stamp(p) for p in paths]


def _analyze(args) -> int:
    """`analyze FILE`: the analysis of the run in FILE; of a run with replicas (FILE is
    replica 0's, with ``/replicas``), each replica's file analysed and the set pooled,
    the table `run --replicas` prints."""
    from . import analyze, load
    from .replicas import ReplicaWarning, load_replica_set
    from .result import load_replicas, replica_of

    res = load(args.file)
    mark = replica_of(args.file)
    if mark is not None:         # a replica r >= 1: its own analysis, and where the set's is
        set_file, r = mark
        try:
            pooled = load_replicas(set_file) is not None
        except (OSError, ValueError, KeyError):
            pooled = False
        print(f"{args.file} is replica {r} of the replica set in {set_file}: " + (
            f"granudamp analyze {set_file} gives the pooled table" if pooled else
            f"{set_file} holds no pooled table (it is not there, or the set did not finish)")
            + f"; replica {r}'s own analysis follows", flush=True)
    try:
        with _said_beside_the_numbers(ReplicaWarning):
            rs = load_replica_set(args.file, cycles=args.cycles)
    except (OSError, ValueError) as exc:   # a replica's file missing, damaged or too short
        rs = None
        print(f"{exc}; the analysis below is replica 0's alone", flush=True)
    for path, one in ([(args.file, res)] if rs is None else zip(rs.paths, rs.results)):
        if not one.complete:
            print(_incomplete_line(path, one), flush=True)
    a = analyze(res, cycles=args.cycles) if rs is None else rs.analyses[0]
    drive = res.config.excitation.drive
    print(f"{args.file}: {counted(res.info['number'], 'granule')}, m = {a.total_mass:.4g} kg, "
          f"f = {a.omega / 6.283185307179586:.4g} Hz, drive = '{drive}', "
          f"direction = '{res.config.primary.direction}'" + (
              "" if rs is None else f"; replica 0 of {rs.replicas} (files: "
              f"{', '.join(Path(p).name for p in rs.paths)})"))
    print(a if rs is None else rs)
    if args.figures:
        from .plotting import analysis_figures

        if rs is not None:
            print(f"figures of replica 0 ({args.file}):")
        for p in analysis_figures(a, args.figures, res):
            print(f"wrote {p}")
    return 0


def _incomplete_line(path, res) -> str:
    """One line: the file holds part of its run (and how to continue it)."""
    total = int(res.info.get("nsamples", len(res.t)))
    share = 100.0 * len(res.t) / max(total, 1)
    if res.error:
        why = f"the run failed ({res.error})"
    elif res.interrupted:
        why = f"the run was interrupted; granudamp run --resume {path} continues it"
    else:
        why = "the file ends early"
    return (f"{path}: INCOMPLETE: {len(res.t)} of {counted(total, 'sample')} ({share:.0f} %), "
            f"t = {res.t[-1] if len(res.t) else 0.0:.6g} s: {why}")


def _sweep(args) -> int:
    from .sweep import (DEFAULT_CONNECT_TIMEOUT, DEFAULT_MASSES, DEFAULT_PRECISION,
                        DEFAULT_SWEEP_MAX_CYCLES, sweep)

    if args.fixed_length and args.precision is not None:
        raise ValueError("--fixed-length and --precision exclude each other")
    if args.connect_timeout is not None and not args.scheduler:
        raise ValueError(f"--connect-timeout {args.connect_timeout:g} is the wait for a Dask "
                         "scheduler: give it with --scheduler ADDRESS, or leave it out")
    precision = None if args.fixed_length else (args.precision or DEFAULT_PRECISION)
    res = sweep(args.case, masses=_flatten(args.masses) or DEFAULT_MASSES,
                accelerations=_flatten(args.accelerations) or (1.0,),
                frequencies=_flatten(args.frequencies),
                out=args.out, figures=args.figures, workers=args.workers,
                scheduler=args.scheduler, overrides=args.set,
                analysis_cycles=args.analysis_cycles, precision=precision,
                max_cycles=args.max_cycles or DEFAULT_SWEEP_MAX_CYCLES,
                overwrite=args.overwrite, progress=True, replicas=args.replicas,
                threads=args.threads, connect_timeout=args.connect_timeout or
                DEFAULT_CONNECT_TIMEOUT)
    print(f"{res.path}: {counted(len(res.names), 'case')} ({len(res.computed)} computed now, "
          f"{len(res.skipped)} already there, {len(res.failed)} failed)")
    if len(res.names):
        print(summary_table(res.summary, res.drive, precision))
    if args.figures and len(res.names):
        print(f"figures in {args.figures}/")
    for name, msg in res.failed.items():
        print(f"granudamp sweep: case {name} failed: {msg}", file=sys.stderr)
    return 1 if res.failed else 0


def _pm(s, i, key, fmt, scale=1.0) -> str:
    """`key` of row i with its one standard error, e.g. '0.0449 +- 0.0011'."""
    return f"{fmt.format(s[key][i] * scale)} +- {fmt.format(s[f'{key}_error'][i] * scale)}"


def _text_table(head, rows, footer=None) -> str:
    """Right-aligned columns under a header and a rule (and a footer line)."""
    widths = [max([len(h), *(len(r[j]) for r in rows)]) for j, h in enumerate(head)]
    line = lambda cells: " | ".join(c.rjust(w) for c, w in zip(cells, widths))  # noqa: E731
    return "\n".join([line(head), "-" * len(line(head))] + [line(r) for r in rows]
                     + ([footer] if footer else []))


#: the precision of a sweep summary's cases, read from their precision_reached column
_RECORDED = "recorded"


def _precision_cell(s, i, value, error, precision=_RECORDED) -> str:
    """The relative error of row i's estimate, and how it stands to the sweep's precision:
    nothing more when it was reached or the sweep had none (`precision` None), '(within
    P %; not steady)' when the error is within it but the run drifts, else '(not
    reached)'."""
    rel = s[error][i] / abs(s[value][i])
    cell = f"{100 * rel:.1f} %"
    if precision is None or s["precision_reached"][i]:
        return cell
    if precision != _RECORDED and rel <= precision and not s["steady"][i]:
        return f"{cell} (within {100 * precision:g} %; not steady)"
    return f"{cell} (not reached)"


def summary_table(s, drive: str = "base", precision=_RECORDED) -> str:
    """The sweep summary, each estimate with one standard error.

    Parameters
    ----------
    s : dict of numpy.ndarray
        The summary columns (:attr:`granudamp.SweepResult.summary`).
    drive : str
        ``excitation.drive`` of the cases: 'base' or 'container'.
    precision : float or None, optional
        The relative error the cases ran to (None: ``--fixed-length``, no target: the
        precision column shows the error alone).  Left out, the cases'
        ``precision_reached`` column alone marks those short of it.
    """
    if drive == "container":
        return _drive_table(s, precision)
    head = ["m [kg]", "n", "a_b [m/s^2]", "f [Hz]", "m_eq [kg]", "m_rel [kg]", "xi [-]",
            "X [um]", "cycles", "steady", "precision", "rot. KE share", "closure"]
    rows = [[f"{s['total_mass'][i]:.3g}", f"{s['number'][i]:.0f}",
             f"{s['acceleration'][i]:.3g}", f"{s['frequency'][i]:.4g}",
             _pm(s, i, "m_eq", "{:.3f}"), _pm(s, i, "m_rel", "{:.3f}"),
             _pm(s, i, "xi", "{:.4f}"), _pm(s, i, "X", "{:.0f}", 1e6),
             f"{s['cycles_used'][i]:.0f}/{s['cycles_run'][i]:.0f}",
             "yes" if s["steady"][i] else "NO",
             _precision_cell(s, i, "xi", "xi_error", precision),
             f"{s['rotational_share'][i]:.3f}", _closure_cell(s, i)]
            for i in range(len(s["total_mass"]))]
    return _text_table(head, rows, "(+- one standard error; cycles: analysed/run; "
                                   "precision: xi_error/xi; closure: the energy ledger's)")


def _drive_table(s, precision=_RECORDED) -> str:
    """The summary of a prescribed-drive sweep: effective mass and dissipation per cycle."""
    head = ["m [kg]", "n", "a_c [m/s^2]", "f [Hz]", "X_c [um]", "m_eff/m", "c_eff [N s/m]",
            "E_d [mJ/cycle]", "E_d/(m X^2 w^2)", "cycles", "steady", "precision", "closure"]
    rows = [[f"{s['total_mass'][i]:.3g}", f"{s['number'][i]:.0f}",
             f"{s['acceleration'][i]:.3g}", f"{s['frequency'][i]:.4g}",
             f"{1e6 * s['X_c'][i]:.0f}", _pm(s, i, "m_eff_ratio", "{:.3f}"),
             _pm(s, i, "c_eff", "{:.3g}"), _pm(s, i, "E_d", "{:.3f}", 1e3),
             _pm(s, i, "E_d_normalized", "{:.4f}"),
             f"{s['cycles_used'][i]:.0f}/{s['cycles_run'][i]:.0f}",
             "yes" if s["steady"][i] else "NO",
             _precision_cell(s, i, "E_d_force", "E_d_force_error", precision),
             _closure_cell(s, i)]
            for i in range(len(s["total_mass"]))]
    return _text_table(head, rows, "(+- one standard error; cycles: analysed/run; "
                                   "precision: relative error of E_d; closure: the energy "
                                   "ledger's)")


def _closure_cell(s, i) -> str:
    """The case's energy closure, and NO when it is above the limit."""
    from .closure import CLOSURE_LIMIT

    if "energy_closure" not in s:
        return "-"
    c = float(s["energy_closure"][i])
    return f"{c:.1e}" + (" NO" if c > CLOSURE_LIMIT else "")


def _frf(args) -> int:
    from .frf import DEFAULT_FRF_CYCLES, DEFAULT_FRF_MAX_CYCLES, DEFAULT_FRF_PRECISION, frf

    res = frf(args.case, frequencies=_flatten(args.frequencies), masses=_flatten(args.masses)
              or (5.0,), direction=args.direction, out=args.out, figures=args.figures,
              workers=args.workers, overrides=args.set,
              precision=args.precision or DEFAULT_FRF_PRECISION,
              max_cycles=args.max_cycles or DEFAULT_FRF_MAX_CYCLES,
              cycles=args.cycles or DEFAULT_FRF_CYCLES, overwrite=args.overwrite, progress=True,
              threads=args.threads)
    print(f"{res.path}: {counted(len(res.summary['frequency']), 'step')} "
          f"({res.computed} computed now)")
    print(frf_table(res.summary, res.direction))
    for i, why in enumerate(res.reasons):
        if why:
            print(f"not steady: {res.direction[i]} {res.summary['frequency'][i]:g} Hz: {why}")
    if args.figures:
        print(f"figure in {args.figures}/frf.png")
    return 0


def _predict(args) -> int:
    import numpy as np

    from .prediction import predict

    res = predict(args.map, frequencies=_flatten(args.frequencies), case=args.case,
                  overrides=args.set, out=args.out, figures=args.figures,
                  overwrite=args.overwrite)
    print(f"{res.path}: {counted(len(res.summary['frequency']), 'solution')} at "
          f"{counted(len(set(res.summary['frequency'])), 'frequency')}")
    print(frf_table(res.summary, res.direction))
    s = res.summary
    if len(s["X"]):
        k = int(np.argmax(s["X"]))
        print(f"peak: X = {1e6 * s['X'][k]:.1f} um at {s['frequency'][k]:g} Hz, "
              f"+- {1e6 * s['X_error_map'][k]:.2g} um from the map's errors and "
              f"+- {1e6 * s['X_error_interpolation'][k]:.2g} um from its interpolation"
              + ("" if not res.unresolved else
                 "; the largest at the frequencies solved only: at "
                 + ", ".join(f"{f:g}" for f in res.unresolved)
                 + " Hz the response is not known and may be larger"))
        if s["X_error_interpolation"][k] > s["X_error_map"][k]:
            from .prediction import DamperMap

            dmap = DamperMap(args.map)
            print("  the interpolation's share shrinks with map points inside "
                  + dmap.interval_text(s["A_m"][k], s["frequency"][k]))
    for axis in res.interpolation_unknown:
        print(f"the map has {axis}: the error of its interpolation there is not estimated "
              "(X_error leaves it out)", file=sys.stderr)
    if res.unresolved:
        print("no solution within the map's accelerations at "
              + ", ".join(f"{f:g}" for f in res.unresolved) + " Hz: extend the map's "
              "--accelerations", file=sys.stderr)
    return 0


def frf_table(s, ways) -> str:
    """A frequency-response summary, each estimate with one standard error."""
    head = ["m [kg]", "way", "f [Hz]", "X [um]", "A_m [m/s^2]", "m_eq [kg]", "xi [-]", "steady"]
    rows = [[f"{s['total_mass'][i]:.3g}", ways[i], f"{s['frequency'][i]:.4g}",
             _pm(s, i, "X", "{:.2f}", 1e6), f"{s['A_m'][i]:.3g}", _pm(s, i, "m_eq", "{:.3f}"),
             _pm(s, i, "xi", "{:.4f}"), "yes" if s["steady"][i] else "NO"]
            for i in range(len(s["frequency"]))]
    return _text_table(head, rows)


def _export(args) -> int:
    from .export import export_lammps_dump, export_xdmf

    write = export_xdmf if args.format == "xdmf" else export_lammps_dump
    print(f"wrote {write(args.file, args.out, overwrite=args.overwrite)}")
    return 0


def _animate(args) -> int:
    from .animate import animate

    print(f"wrote {animate(args.file, args.out, color=args.color, fps=args.fps, max_frames=args.max_frames, overwrite=args.overwrite, view=args.view, slice_at=args.slice_at)}")
    return 0


def _plot(args) -> int:
    import h5py

    from .plotting import case_figures, frf_figure, sweep_figures
    from .sweep import load_sweep

    with h5py.File(args.file, "r") as f:
        fmt = f.attrs.get("format", "")
        fmt = fmt.decode() if isinstance(fmt, bytes) else str(fmt)
    if fmt in ("granudamp-frf", "granudamp-prediction"):
        for p in frf_figure(args.file, args.figures, overlay=args.overlay):
            print(f"wrote {p}")
        return 0

    paths = sweep_figures(args.file, args.figures)
    swept = load_sweep(args.file)
    if args.loops and swept.drive == "container":
        print("granudamp plot: --loops draws the paper's Lissajous loops of a base-driven "
              "sweep; this one has drive = 'container'", file=sys.stderr)
    elif args.loops:
        for name in swept.names:
            paths += case_figures(args.file, name, Path(args.figures) / name)
    for p in paths:
        print(f"wrote {p}")
    return 0


def _cases(args) -> int:
    from .builtin import BUILTIN_CASES, builtin_case_path

    for name, (_, what) in BUILTIN_CASES.items():
        print(f"{name:8s} {builtin_case_path(name)}\n         {what}")
    return 0
