"""Command line: ``granudamp run | analyze | sweep | plot | cases``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.replace(",", " ").split()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of numbers") from None


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="granudamp", description="Granular damper simulation "
                                "and analysis (SI units). Commands: run, analyze, sweep, plot.")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="simulate one case and write its HDF5 result")
    r.add_argument("case", nargs="?", help="namelist file (default: the built-in default case)")
    r.add_argument("--out", help="HDF5 result file (default: &output file of the case)")
    r.add_argument("--mass", type=float, help="total granular mass [kg] (overrides the case)")
    r.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="override a case field, e.g. --set run.cycles=20 (repeatable)")
    r.add_argument("--figures", help="also analyse and write figures to this folder")
    r.add_argument("--resume", metavar="FILE",
                   help="continue the interrupted run in FILE (of granudamp run or granudamp-solve)")

    a = sub.add_parser("analyze", help="m_eq, m_rel, xi and the mechanism split of a result file")
    a.add_argument("file", help="HDF5 result of granudamp run, granudamp-solve or simulate")
    a.add_argument("--cycles", type=int, help="whole cycles at the end to analyse (default 10)")
    a.add_argument("--figures", help="folder for the Lissajous and time-history figures")

    s = sub.add_parser("sweep", help="the 1-7 kg mass sweep (the main job), resumable")
    s.add_argument("--case", help="namelist file (default: the built-in cases/paper_sweep.nml)")
    s.add_argument("--masses", type=_floats, default=None,
                   help="total granular masses [kg], e.g. '1 2 3' (default 1..7)")
    s.add_argument("--accelerations", type=_floats, default=None,
                   help="base accelerations [m/s^2] (default 1.0)")
    s.add_argument("--frequencies", type=_floats, default=None,
                   help="excitation frequencies [Hz]; 0: natural frequency with rigid granules "
                        "(default: the case's)")
    s.add_argument("--out", default="granudamp_sweep.h5", help="HDF5 sweep file")
    s.add_argument("--figures", default=None, help="folder for Figs. 5, 6 and xi by mechanism")
    s.add_argument("--workers", type=int, default=None, help="local worker processes (default: cores)")
    s.add_argument("--scheduler", default=None,
                   help="Dask distributed scheduler address (tcp://host:port): run the cases there")
    s.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="override a case field, e.g. --set run.cycles=20 (repeatable)")
    s.add_argument("--analysis-cycles", type=int, default=None,
                   help="whole cycles at the end of each run to analyse (default 60)")
    s.add_argument("--overwrite", action="store_true", help="start a new file instead of resuming")

    pl = sub.add_parser("plot", help="redraw the sweep figures from a sweep file")
    pl.add_argument("file")
    pl.add_argument("--figures", default="figures", help="output folder (default: figures)")
    pl.add_argument("--loops", action="store_true",
                    help="also each case's Lissajous loops and time histories (figures/<case>/)")

    sub.add_parser("cases", help="print the path of the built-in default case")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from .config import ConfigError
    from .kernel import SimulationError

    try:
        return {"run": _run, "analyze": _analyze, "sweep": _sweep, "plot": _plot,
                "cases": _cases}[args.command](args)
    except (ConfigError, SimulationError, ValueError, OSError) as exc:
        print(f"granudamp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"granudamp {args.command}: interrupted; finished work is kept", file=sys.stderr)
        return 130


def _run(args) -> int:
    from . import analyze, simulate
    from .config import Config
    from .sweep import _split_override, default_case_path

    if args.resume:
        from .result import resume

        res = resume(args.resume, progress=True)
        print(f"wrote {args.resume} ({len(res.t)} samples, "
              f"{'complete' if res.complete else 'interrupted again'})")
        return 0
    cfg = Config.from_namelist(args.case or default_case_path())
    if args.mass is not None:
        cfg.granules.total_mass, cfg.granules.number = args.mass, -1
    for s in args.set:
        cfg.set(*_split_override(s))
    out = Path(args.out or cfg.output.file)
    res = simulate(cfg, progress=True)
    res.to_hdf5(out)
    print(f"wrote {out} ({len(res.t)} samples, {res.info['number']} granules"
          f"{', interrupted' if res.interrupted else ''})")
    if args.figures:
        a = analyze(res)
        print(a)
        from .plotting import analysis_figures

        for p in analysis_figures(a, args.figures, res):
            print(f"wrote {p}")
    return 0


def _analyze(args) -> int:
    from . import analyze, load

    res = load(args.file)
    a = analyze(res, cycles=args.cycles)
    print(f"{args.file}: {res.info['number']} granules, m = {a.total_mass:.4g} kg, "
          f"f = {a.omega / 6.283185307179586:.4g} Hz")
    print(a)
    if args.figures:
        from .plotting import analysis_figures

        for p in analysis_figures(a, args.figures, res):
            print(f"wrote {p}")
    return 0


def _sweep(args) -> int:
    from .sweep import DEFAULT_ANALYSIS_CYCLES, DEFAULT_MASSES, SUMMARY_COLUMNS, sweep

    res = sweep(args.case, masses=args.masses or DEFAULT_MASSES,
                accelerations=args.accelerations or (1.0,), frequencies=args.frequencies,
                out=args.out, figures=args.figures, workers=args.workers,
                scheduler=args.scheduler, overrides=args.set,
                analysis_cycles=args.analysis_cycles or DEFAULT_ANALYSIS_CYCLES,
                overwrite=args.overwrite, progress=True)
    print(f"{res.path}: {len(res.names)} cases ({len(res.computed)} computed now, "
          f"{len(res.skipped)} already there, {len(res.failed)} failed)")
    if len(res.names):
        print(summary_table(res.summary))
    if args.figures and len(res.names):
        print(f"figures in {args.figures}/")
    for name, msg in res.failed.items():
        print(f"granudamp sweep: case {name} failed: {msg}", file=sys.stderr)
    return 1 if res.failed else 0


def summary_table(s) -> str:
    cols = [("total_mass", "m [kg]", "{:.3g}"), ("number", "n", "{:.0f}"),
            ("base_acceleration", "a_b [m/s^2]", "{:.3g}"), ("frequency", "f [Hz]", "{:.4g}"),
            ("m_eq", "m_eq [kg]", "{:.3f}"), ("m_rel", "m_rel [kg]", "{:.3f}"),
            ("xi", "xi [-]", "{:.4f}"), ("X", "X [um]", "{:.4g}"), ("drift", "drift", "{:+.3f}"),
            ("drift_error", "+-", "{:.3f}"), ("steady", "steady", "{}"),
            ("rotational_share", "rot. KE share", "{:.3f}")]
    head = " | ".join(h for _, h, _ in cols)
    lines = [head, "-" * len(head)]
    for i in range(len(s["total_mass"])):
        vals = []
        for k, _, fmt in cols:
            v = s[k][i]
            if k == "X":
                v = v * 1e6
            vals.append(fmt.format(bool(v) if k == "steady" else v))
        lines.append(" | ".join(vals))
    return "\n".join(lines)


def _plot(args) -> int:
    from .plotting import case_figures, sweep_figures
    from .sweep import load_sweep

    paths = sweep_figures(args.file, args.figures)
    if args.loops:
        for name in load_sweep(args.file).names:
            paths += case_figures(args.file, name, Path(args.figures) / name)
    for p in paths:
        print(f"wrote {p}")
    return 0


def _cases(args) -> int:
    from .sweep import default_case_path

    print(default_case_path())
    return 0
