"""Figures (matplotlib, written to files): Lissajous loops, time histories, the sweep.

Every error bar is one standard error (the tables' ``+-``), and every figure that draws
error bars says so; legends sit outside the axes, where they cover no data, and on
twin-axis figures name the axis each curve belongs to."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .progress import counted
from .analysis import MECHANISMS, mean_cycle

__all__ = ["analysis_figures", "drive_figures", "sweep_figures", "case_figures", "frf_figure"]

#: the error-bar convention, stated on every figure that draws them
ERRORS = "error bars: ±1 standard error"

LABELS = {"primary_damper": "primary damper C", "normal_wall": "normal damping, walls",
          "normal_granule": "normal damping, granule pairs", "friction_wall": "friction, walls",
          "friction_granule": "friction, granule pairs"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _legend_below(fig, handles=None, labels=None, ncol=2, fontsize=8, caption=None):
    """The figure's legend under its axes, where it covers no data (the figure must use
    layout="constrained"), under a `caption` if given."""
    if handles is None:
        handles, labels = [], []
        for ax in fig.axes:
            h, lab = ax.get_legend_handles_labels()
            handles += h
            labels += lab
    legend = fig.legend(handles, labels, loc="outside lower center", ncol=ncol,
                        fontsize=fontsize, frameon=False, title=caption,
                        title_fontsize=fontsize)
    if caption:
        legend.get_title().set_multialignment("center")


def _save(fig, directory: Path, stem: str, formats=("png", "pdf")) -> list[Path]:
    paths = []
    for ext in formats:
        p = directory / f"{stem}.{ext}"
        fig.savefig(p, dpi=150, bbox_inches="tight")
        paths.append(p)
    return paths


def analysis_figures(a, directory, result=None) -> list[Path]:
    """Lissajous loops of f_i and of (f_i - K x) against x, time histories of x, xdd_m, F_gx.

    For a prescribed drive (a DriveAnalysis) the figures of :func:`drive_figures`."""
    from .apparent_mass import DriveAnalysis

    if isinstance(a, DriveAnalysis):
        return drive_figures(a, directory, result)
    plt = _plt()
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    s = a.signals
    x, fi = s["x"] * 1e6, s["f_i"]
    paths = []
    xm, fm = mean_cycle(a)
    xm = xm * 1e6
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2), layout="constrained")
    ax = axes[0]
    ax.plot(x, fi, lw=0.5, color="0.6", label=counted(a.cycles_used, "analysed cycle"))
    ax.fill(xm, fm, alpha=0.3, color="C0", label=f"mean loop, area W_f = {a.W_f:.4g} J/cycle")
    ax.plot(xm, fm, lw=1.5, color="C0")
    ax.set(xlabel="x = x_m - x_b [um]", ylabel="f_i = -(M + m_eq) xdd_m [N]",
           title="Lissajous loop of the internal force")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=8, frameon=False)
    ax = axes[1]
    ax.plot(x, fi - a.stiffness * s["x"], lw=0.5, color="0.6", label="analysed cycles")
    gm = fm - a.stiffness * xm * 1e-6
    ax.fill(xm, gm, alpha=0.3, color="C1", label="mean loop")
    ax.plot(xm, gm, lw=1.5, color="C1")
    ax.axhline(0, color="k", lw=0.5)
    lim = 1.2 * np.abs(gm).max()
    ax.set_ylim(-lim, lim)
    ax.set(xlabel="x [um]", ylabel="f_i - K x [N]",
           title=f"(f_i - K x) at m_eq = {a.m_eq:.4g} kg: no inclination")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=8, frameon=False)
    fig.suptitle(f"m = {a.total_mass:.3g} kg, xi = {a.xi:.4f} ± {a.xi_error:.4f}, m_rel = "
                 f"{a.m_rel:.3g} ± {a.m_rel_error:.2g} kg (± one standard error); {a.steady}",
                 fontsize=9)
    paths += _save(fig, d, "lissajous")
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    t = s["t"]
    axes[0].plot(t, s["x"] * 1e6, lw=0.8)
    axes[0].set_ylabel("x [um]")
    axes[1].plot(t, s["xdd_m"], lw=0.8, color="C1")
    axes[1].set_ylabel("xdd_m [m/s^2]")
    if result is not None:  # anything with t and F_gx arrays
        sel = (result.t >= t[0]) & (result.t <= t[-1])
        axes[2].plot(result.t[sel], result.F_gx[sel], lw=0.8, color="C2")
    axes[2].set_ylabel("F_gx, granules on container [N]")
    axes[2].set_xlabel("t [s]")
    fig.suptitle("Analysed cycles", fontsize=9)
    paths += _save(fig, d, "time_histories")
    plt.close(fig)
    return paths


def drive_figures(a, directory, result) -> list[Path]:
    """A prescribed drive: energy dissipated in each analysed cycle by mechanism, with the
    mean and its one-standard-error band, and the container's motion with the force it
    exerts on the granules over the last analysed cycles."""
    from .apparent_mass import granule_force

    plt = _plt()
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    paths = []
    edges = np.append(a.signals["cycle_start"], a.window[1])
    e = result.energy
    fig, ax = plt.subplots(figsize=(6.5, 5.2), layout="constrained")
    k = np.arange(1, len(edges))
    bottom = np.zeros(len(k))
    for key in MECHANISMS:
        part = np.diff(np.interp(edges, result.t, e[key])) * 1e3
        ax.bar(k, part, bottom=bottom, width=0.9, label=LABELS[key], alpha=0.85)
        bottom = bottom + part
    ax.axhline(1e3 * a.E_d, color="k", lw=1, label=f"mean E_d = {1e3 * a.E_d:.4g} "
               f"± {1e3 * a.E_d_error:.2g} mJ/cycle (band: ±1 standard error)")
    ax.axhspan(1e3 * (a.E_d - a.E_d_error), 1e3 * (a.E_d + a.E_d_error), color="k",
               alpha=0.12)
    ax.set(xlabel="analysed cycle", ylabel="energy dissipated [mJ/cycle]",
           title=f"m_eff/m = {a.m_eff_ratio:.3f} ± {a.m_eff_ratio_error:.3f}, "
                 f"c_eff = {a.c_eff:.3g} ± {a.c_eff_error:.2g} N s/m\n"
                 "(± one standard error)")
    ax.title.set_fontsize(10)
    _legend_below(fig, fontsize=7)
    paths += _save(fig, d, "dissipation_per_cycle")
    plt.close(fig)
    T = 2 * np.pi / a.omega
    sel = result.t >= a.window[1] - 3 * T
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    axes[0].plot(result.t[sel], 1e6 * result.x_m[sel], lw=1)
    axes[0].set_ylabel(f"container x_c ({a.direction}) [um]")
    F = granule_force(result.series, result.config, result.info["total_mass"])
    axes[1].plot(result.t[sel], F[sel], lw=0.8, color="C2")
    axes[1].set_ylabel("F, container on granules [N]")
    axes[1].set_xlabel("t [s]")
    fig.suptitle("Last analysed cycles (F sampled: impacts between samples are not drawn; "
                 "the analysis integrates them exactly)", fontsize=8)
    paths += _save(fig, d, "time_histories")
    plt.close(fig)
    return paths


def sweep_figures(path, directory) -> list[Path]:
    """The paper's Fig. 5 and Fig. 6 and xi by mechanism against total mass, from the file alone."""
    from .sweepfile import load_sweep

    plt = _plt()
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    swept = load_sweep(path)
    s = swept.summary
    if len(s.get("total_mass", [])) == 0:
        raise ValueError(f"{path} has no finished cases to plot")
    if swept.drive == "container":
        return _drive_figures(s, d)
    paths = []
    groups = _groups(s)
    # Fig. 5: damping ratio and relative motion mass against total mass, twin axes
    fig, ax = plt.subplots(figsize=(6.5, 5.2), layout="constrained")
    ax2 = ax.twinx()
    for k, (label, idx) in enumerate(groups):
        m = s["total_mass"][idx]
        ax.errorbar(m, s["xi"][idx], yerr=_err(s, "xi", idx), fmt="o-", capsize=3,
                    color=f"C{2 * k}", label=f"xi {label} (left axis)")
        ax2.errorbar(m, s["m_rel"][idx], yerr=_err(s, "m_rel", idx), fmt="s--", capsize=3,
                     color=f"C{2 * k + 1}", label=f"m_rel {label} (right axis)")
        _mark_unsteady(ax, m, s["xi"][idx], s["steady"][idx])
    ax.set(xlabel="total granular mass m [kg]", ylabel="damping ratio xi [-]  (circles, solid)")
    ax2.set_ylabel("relative motion mass m - m_eq [kg]  (squares, dashed)")
    _legend_below(fig)
    ax.set_title(f"Fig. 5: damping ratio and relative motion mass\n({ERRORS})", fontsize=10)
    paths += _save(fig, d, "fig5_damping_ratio_relative_mass")
    plt.close(fig)
    # Fig. 6: relative motion mass and equivalent added mass against total mass
    fig, ax = plt.subplots(figsize=(6.5, 5.2), layout="constrained")
    for k, (label, idx) in enumerate(groups):
        m = s["total_mass"][idx]
        ax.errorbar(m, s["m_rel"][idx], yerr=_err(s, "m_rel", idx), fmt="s-", capsize=3,
                    color=f"C{2 * k + 1}", label=f"m_rel {label}")
        ax.errorbar(m, s["m_eq"][idx], yerr=_err(s, "m_eq", idx), fmt="^-", capsize=3,
                    color=f"C{2 * k}", label=f"m_eq {label}")
    lim = [0, float(np.max(s["total_mass"])) * 1.05]
    ax.plot(lim, lim, ":", color="0.5", lw=0.8, label="m (all granules)")
    ax.set(xlabel="total granular mass m [kg]", ylabel="mass [kg]",
           title=f"Fig. 6: relative motion mass and equivalent added mass\n({ERRORS})")
    ax.title.set_fontsize(10)
    _legend_below(fig, ncol=3)
    paths += _save(fig, d, "fig6_relative_and_equivalent_mass")
    plt.close(fig)
    # xi by mechanism, stacked
    label, idx = groups[0]
    m = s["total_mass"][idx]
    keys = ("primary_damper", *MECHANISMS)
    parts = np.array([s[f"xi_{k}"][idx] for k in keys])
    fig, ax = plt.subplots(figsize=(6.5, 6.0), layout="constrained")
    ax.stackplot(m, np.clip(parts, 0, None), labels=[LABELS[k] for k in keys], alpha=0.85)
    ax.errorbar(m, s["xi"][idx], yerr=_err(s, "xi", idx), fmt="ko-", lw=1, ms=4, capsize=3,
                label="xi from the Lissajous loop (the layers sum to it)")
    ax.errorbar(m, s["xi_energy"][idx], yerr=_err(s, "xi_energy", idx), fmt="kx:", lw=0.8,
                capsize=2, label="xi from the energy ledger's input work (the note above)")
    bottom = np.zeros(len(m))
    for k in keys:      # each layer's own error, at its top edge
        top = bottom + np.clip(s[f"xi_{k}"][idx], 0, None)
        ax.errorbar(m, top, yerr=_err(s, f"xi_{k}", idx), fmt="none", ecolor="0.3",
                    elinewidth=0.6, capsize=2)
        bottom = top
    ax.set(xlabel="total granular mass m [kg]", ylabel="damping ratio [-]",
           title=f"Where the energy goes: xi by mechanism {label}\n({ERRORS})")
    ax.title.set_fontsize(10)
    _legend_below(fig, fontsize=7, caption=(
        "The layers split the loop's xi in the shares the ledger books to each mechanism.\n"
        "The ledger's own xi, W_in / (2 pi w X^2 sqrt((M + m_eq) K)), differs from the loop's "
        "where\nthe granules are not a rigid mass plus a linear damper: the loop area of "
        "-(M + m_eq) xdd_m\nis the energy dissipated only for such a damper."))
    paths += _save(fig, d, "xi_by_mechanism")
    plt.close(fig)
    return paths


def _drive_figures(s, d: Path) -> list[Path]:
    """A prescribed-drive sweep: m_eff/m and E_d/(m X^2 w^2) against the drive's
    acceleration, one curve per granular mass (error bars: one standard error)."""
    plt = _plt()
    paths = []
    masses = sorted(set(np.round(s["total_mass"], 9)))
    freqs = sorted(set(np.round(s["frequency"], 6)))
    curves = [(m, f) for m in masses for f in freqs]
    for key, ylabel, stem, title in (
            ("m_eff_ratio", "effective mass ratio m_eff / m [-]", "m_eff_ratio",
             "Effective mass of the damper on its own"),
            ("E_d_normalized", "E_d / (m X_c^2 w^2) [-]", "E_d_normalized",
             "Energy dissipated per cycle, normalised")):
        fig, ax = plt.subplots(figsize=(6.5, 5.2), layout="constrained")
        for k, (m, f) in enumerate(curves):
            idx = np.flatnonzero(np.isclose(s["total_mass"], m) & np.isclose(s["frequency"], f))
            if not idx.size:
                continue
            idx = idx[np.argsort(s["acceleration"][idx])]
            label = ", ".join(([f"m = {m:.3g} kg"] if len(masses) > 1 else []) +
                              ([f"{f:g} Hz"] if len(freqs) > 1 else [])) or f"m = {m:.3g} kg"
            ax.errorbar(s["acceleration"][idx], s[key][idx], yerr=_err(s, key, idx),
                        fmt="o-", ms=4, capsize=3, color=f"C{k % 10}", label=label)
            _mark_unsteady(ax, s["acceleration"][idx], s[key][idx], s["steady"][idx])
        if key == "m_eff_ratio":
            ax.axhline(1.0, ls=":", color="0.5", lw=0.8, label="granules locked to the container")
        if s["acceleration"].min() > 0 and s["acceleration"].max() > 5 * s["acceleration"].min():
            ax.set_xscale("log")
        what = f"m = {masses[0]:.3g} kg" if len(masses) == 1 else \
            f"{', '.join(f'{f:g}' for f in freqs)} Hz"
        ax.set(xlabel="container acceleration amplitude a_c [m/s^2]", ylabel=ylabel,
               title=f"{title} ({what})\n({ERRORS})")
        _legend_below(fig)
        paths += _save(fig, d, stem)
        plt.close(fig)
    return paths


def _groups(s):
    """Curves: one per (base acceleration, requested frequency) of the grid."""
    keys = list(zip(np.round(s["acceleration"], 12), np.round(s["frequency_requested"], 9)))
    distinct = sorted(set(keys), key=keys.index)
    out = []
    for a, f in distinct:
        idx = np.array([i for i, k in enumerate(keys) if k == (a, f)])
        idx = idx[np.argsort(s["total_mass"][idx])]
        fl = "natural" if f == 0 else f"{f:g} Hz"
        label = f"(a_b = {a:g} m/s^2, f {fl})" if len(distinct) > 1 else ""
        out.append((label, idx))
    return out


def _err(s, key, idx):
    """One standard error of `key` (zeros for a file written before errors were kept)."""
    e = s.get(f"{key}_error")
    return np.zeros(len(idx)) if e is None else np.nan_to_num(np.asarray(e)[idx])


def _mark_unsteady(ax, m, y, steady):
    bad = ~np.asarray(steady, dtype=bool)
    if bad.any():
        ax.plot(m[bad], y[bad], "o", mfc="none", mec="r", ms=11, label="not steady")


def case_figures(path, name, directory) -> list[Path]:
    """The Lissajous and time-history figures of one sweep case, from the sweep file alone."""
    from types import SimpleNamespace

    import h5py

    from .analysis import analyze_signals

    with h5py.File(path, "r") as f:
        if name not in f.get("cases", {}):
            raise ValueError(f"{path} has no case {name!r} (it has: {', '.join(f['cases'])})")
        g = f["cases"][name]
        ser = {k: g["series"][k][()] for k in g["series"]}
        at = dict(g.attrs)
    whole = int(np.floor((ser["t"][-1] - ser["t"][0]) * at["omega"] / (2 * np.pi) * (1 + 1e-12)))
    a = analyze_signals(ser["t"], ser["x_b"], ser["x_m"], ser["xdd_m"], mass=at["mass"],
                        stiffness=at["stiffness"], omega=at["omega"], total_mass=at["total_mass"],
                        cycles=max(1, min(int(at["cycles_used"]), whole)))
    return analysis_figures(a, directory, SimpleNamespace(t=ser["t"], F_gx=ser["F_gx"]))


def frf_figure(path, directory, overlay=None) -> list[Path]:
    """frf.png: X against frequency for each mass and direction (one standard error), with
    the bare system (no granules) and the granules as a rigid mass in closed form, and
    the peak reduction against the rigid mass in the title.  `overlay`: a prediction
    file (granudamp predict) drawn over it."""
    from .frffile import closed_form_amplitude, load_frf

    plt = _plt()
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    res = load_frf(path)
    s, ways = res.summary, np.array(res.direction)
    if len(s["frequency"]) == 0:
        raise ValueError(f"{path} has no finished frequency steps to plot")
    p, a = res.base.primary, res.base.excitation.acceleration
    f_all = np.asarray(s["frequency"])
    if overlay is not None:
        f_all = np.concatenate([f_all, load_frf(overlay).summary["frequency"]])
    grid = np.linspace(f_all.min(), f_all.max(), 1600)
    fig, ax = plt.subplots(figsize=(7, 5.8), layout="constrained")
    ax.plot(grid, 1e6 * closed_form_amplitude(p.mass, p.stiffness, p.damping, a, grid), ":",
            color="0.4", lw=1, label="no granules (closed form)")
    titles = []
    for k, m in enumerate(sorted(set(np.round(s["total_mass"], 9)))):
        rigid = closed_form_amplitude(p.mass, p.stiffness, p.damping, a, grid, added_mass=m)
        ax.plot(grid, 1e6 * rigid, "--", color=f"C{k}", lw=0.8,
                label=f"{m:.3g} kg as a rigid mass (closed form)")
        peak = []
        for way, fmt, fill in (("up", "o-", None), ("down", "s--", "none"),
                               ("predicted", "x", None)):
            idx = np.flatnonzero(np.isclose(s["total_mass"], m) & (ways == way))
            if not idx.size:
                continue
            idx = idx[np.argsort(s["frequency"][idx])]
            what = "predicted from the map" if way == "predicted" else f"stepped {way}"
            ax.errorbar(s["frequency"][idx], 1e6 * s["X"][idx], yerr=1e6 * s["X_error"][idx],
                        fmt=fmt, ms=5, capsize=2, color=f"C{k}", mfc=fill,
                        label=f"{m:.3g} kg granules, {what}")
            peak.append(float(np.max(s["X"][idx])))
        if peak:
            titles.append(f"{m:.3g} kg: peak {20 * np.log10(max(peak) / rigid.max()):+.1f} dB "
                          "against the rigid mass")
    if overlay is not None:
        pred = load_frf(overlay)
        ps = pred.summary
        order = np.argsort(ps["frequency"])
        ax.errorbar(ps["frequency"][order], 1e6 * ps["X"][order],
                    yerr=1e6 * ps["X_error"][order], fmt="x", color="k", ms=5, capsize=2,
                    label="predicted from the damper map (harmonic balance)")
    ax.set_yscale("log")
    ax.set(xlabel="frequency [Hz]", ylabel="X, amplitude of x_m - x_b [um]",
           title=f"Stepped-sine response ({ERRORS})\n" + "; ".join(titles))
    ax.title.set_fontsize(9)
    _legend_below(fig, fontsize=7)
    paths = _save(fig, d, "frf")
    plt.close(fig)
    return paths


def beds_figure(beds, path, titles=None) -> list[Path]:
    """Beds side by side, to scale: `beds` a list of (Config, State) (e.g. settled
    layouts), written to `path` (.png and .pdf).  Each granule is drawn at its own
    radius; spheres are seen along z, the nearest (smallest z) on top."""
    from matplotlib.collections import EllipseCollection

    from . import kernel
    from .export import container_outline

    plt = _plt()
    fig, axes = plt.subplots(1, len(beds), figsize=(4.2 * len(beds), 3.2), squeeze=False)
    for k, (cfg, st) in enumerate(beds):
        ax = axes[0, k]
        radius = kernel.particles(cfg.to_namelist_text())["radius"]
        r = float(np.max(radius))
        top = float(np.max(st.z_v)) + 2 * r
        order = (np.arange(st.n) if st.dimension == 2
                 else np.argsort(-np.asarray(st.z_d), kind="stable"))   # farthest first
        d = 2 * radius[order]
        ax.add_collection(EllipseCollection(widths=d, heights=d, angles=0, units="xy",
                                            offsets=np.column_stack([st.z_h[order],
                                                                     st.z_v[order]]),
                                            offset_transform=ax.transData, facecolor="C0",
                                            edgecolor="k", linewidths=0.3))
        ax.plot(*container_outline(cfg, float(st.x_m), top).T, color="k", lw=1.5)
        ax.set_aspect("equal")
        ax.set_xlim(-2 * r, cfg.container.width + 2 * r)
        ax.set_ylim(-r, top + r)
        ax.set_title(titles[k] if titles else cfg.granules.layout, fontsize=9)
        ax.set_xlabel("x [m]")
    axes[0, 0].set_ylabel("y [m]")
    d, stem = Path(path).parent, Path(path).stem
    d.mkdir(parents=True, exist_ok=True)
    paths = _save(fig, d, stem)
    plt.close(fig)
    return paths
