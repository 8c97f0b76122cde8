"""The bed moving: an animation of a result's granule snapshots (matplotlib).

Container and granules to scale (each granule a circle of its own radius), coloured
by speed [m/s] or by spin [rad/s], with the time and the container's
displacement written on each frame.  Spheres (3-D) are drawn seen along z: either
all of them projected onto the x-y plane (``view = 'projection'``, circles of their
true radius, the farthest from the viewer drawn first, so the nearest are on top;
the viewer stands on the side z < 0, before the wall z = 0), or the slice of the bed
by the plane z = ``slice_at`` (``view = 'slice'``, each sphere cut by it a circle of
its section's radius).  Their spin is the component about z (the drawing's normal),
counter-clockwise positive as for discs.
mp4 through ffmpeg where it is installed, gif (Pillow) otherwise or when asked.  The
animation is written aside and renamed over `out` when it is whole; an existing `out`
is replaced only with ``overwrite``.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

from .export import container_depth, container_outline

__all__ = ["animate", "VIEWS"]

COLORS = {"speed": ("speed |v| [m/s]", "viridis"), "spin": ("spin omega [rad/s]", "coolwarm")}
#: how spheres are drawn (discs are drawn as they are)
VIEWS = ("projection", "slice")


def _view(res, view: str | None, slice_at: float | None) -> tuple[str | None, float | None]:
    """The view of a result and the slice's plane z [m]; one clear error for a view that
    its granules cannot have."""
    if res.dimension == 2:
        if view not in (None, "projection") or slice_at is not None:
            raise ValueError(f"view = {view!r}, slice_at = {slice_at!r}: views and slices "
                             "are for spheres (granules.shape = 'sphere', 3-D); this run's "
                             "discs move in the x-y plane and are drawn as they are")
        return None, None
    view = "projection" if view is None else view
    if view not in VIEWS:
        raise ValueError(f"view = {view!r} is not allowed: it must be one of {', '.join(VIEWS)}")
    depth = container_depth(res.config)
    if view == "projection":
        if slice_at is not None:
            raise ValueError(f"slice_at = {slice_at!r} is for view = 'slice'")
        return view, None
    at = 0.5 * depth if slice_at is None else float(slice_at)
    if not 0.0 <= at <= depth:
        raise ValueError(f"slice_at = {slice_at!r} is not allowed: the plane z = slice_at "
                         f"must cut the container, 0 <= slice_at <= {depth:.6g} m (its depth)")
    return view, at


def _frame_circles(res, k: int, radius: np.ndarray, view: str | None, at: float | None):
    """Snapshot k's circles: (order of drawing, centres (m, 2) [m], diameters (m,) [m])."""
    z_h, z_v = np.asarray(res.z_h[k]), np.asarray(res.z_v[k])
    if view is None:
        order = np.arange(len(z_h))
        diam = 2 * radius
    elif view == "projection":
        order = np.argsort(-np.asarray(res.z_d[k]), kind="stable")     # farthest first
        diam = 2 * radius[order]
    else:
        dz = np.asarray(res.z_d[k]) - at
        order = np.flatnonzero(np.abs(dz) < radius)
        diam = 2 * np.sqrt(radius[order] ** 2 - dz[order] ** 2)
    return order, np.column_stack([z_h[order], z_v[order]]), diam


def _slice_outline(cfg, outline: np.ndarray, at: float) -> np.ndarray:
    """A bore's walls in the slice z = at: the outline narrowed to the chord there."""
    if cfg.container.shape != "bore":
        return outline
    R = 0.5 * cfg.container.width
    half = np.sqrt(max(R * R - (at - R) ** 2, 0.0))
    x0 = outline[:, 0].min()
    out = outline.copy()
    out[:, 0] = np.where(outline[:, 0] <= x0, x0 + R - half, x0 + R + half)
    return out


def animate(path: str | Path, out: str | Path = "bed.gif", color: str = "speed",
            fps: int = 20, max_frames: int = 400, dpi: int = 100,
            overwrite: bool = False, view: str | None = None,
            slice_at: float | None = None) -> Path:
    """Animate the result file `path` into `out` (.mp4 or .gif); returns the file written
    (a .gif beside `out` when an mp4 was asked for and ffmpeg is missing).  At most
    `max_frames` snapshots, evenly spaced.

    view:     spheres only: 'projection' (default) or 'slice' (see the module).
    slice_at: the slice's plane z [m], within the container (default: its middle).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation
    from matplotlib.collections import EllipseCollection

    from .result import load
    from .safefile import guard_output, replacing

    if color not in COLORS:
        raise ValueError(f"color = {color!r} is not allowed: it must be one of "
                         f"{', '.join(COLORS)}")
    res = load(path)
    if not res.granules or res.z_h.shape[0] == 0:
        raise ValueError(f"{path} holds no granule snapshots (output.granule_every = 0): "
                         "nothing to animate")
    view, at = _view(res, view, slice_at)
    out = Path(out)
    if out.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"{out}: the animation is written as .mp4 or .gif")
    if out.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        out = out.with_suffix(".gif")
        print(f"granudamp animate: ffmpeg is not installed; writing {out} instead",
              file=sys.stderr)
    guard_output(out, inputs=(path,), overwrite=overwrite)
    cfg = res.config
    radius = np.asarray(res.radius, dtype=float)
    r = float(np.max(radius))
    frames = np.unique(np.linspace(0, res.z_h.shape[0] - 1, min(max_frames, res.z_h.shape[0]))
                       .round().astype(int))
    t = res.granule_t
    x_m = res.x_m[res.granule_index]
    if color == "speed" and view:
        values = np.sqrt(sum(np.asarray(res.granules[c]) ** 2 for c in ("v_h", "v_v", "v_d")))
    elif color == "speed":
        values = np.hypot(res.v_h, res.v_v)
    else:
        values = np.asarray(res.omega)          # about z: the drawing's normal
    vmax = float(np.max(np.abs(values[frames]))) or 1.0
    vmin = 0.0 if color == "speed" else -vmax
    height = float(np.max(res.z_v)) + 2 * r

    def outline(x):
        line = container_outline(cfg, x, height)
        return _slice_outline(cfg, line, at) if view == "slice" else line

    outline0 = container_outline(cfg, 0.0, height)
    span = np.ptp(x_m[frames]) + 2 * r
    w = cfg.container.width
    fig, ax = plt.subplots(figsize=(8, 8 * (height + span) / (w + span) * 0.9 + 1))
    ax.set_aspect("equal")
    ax.set_xlim(outline0[:, 0].min() + x_m.min() - 2 * r, outline0[:, 0].max() + x_m.max() + 2 * r)
    low = min(0.0, float(np.min(res.z_v)) - r)
    ax.set_ylim(low - 2 * r, height + 2 * r)
    ax.set(xlabel="x [m]", ylabel="y [m]")
    label, cmap = COLORS[color]
    if view:
        label = label.replace("omega", "omega about z")
        ax.set_xlabel("x [m]  (" + ("seen along z" if view == "projection"
                                    else f"slice z = {at:.4g} m") + ")")
    order, centres, diam = _frame_circles(res, frames[0], radius, view, at)
    edges = dict(edgecolors="k", linewidths=0.2) if view else {}   # spheres overlap
    circles = EllipseCollection(widths=diam, heights=diam, angles=0, units="xy",
                                offsets=centres, offset_transform=ax.transData, cmap=cmap,
                                **edges)
    circles.set_clim(vmin, vmax)
    circles.set_array(values[frames[0]][order])
    ax.add_collection(circles)
    fig.colorbar(circles, ax=ax, label=label, shrink=0.7)
    wall, = ax.plot(*outline(float(x_m[frames[0]])).T, color="k", lw=2)
    text = ax.set_title(" ", family="monospace", fontsize=9)
    axis = "y" if cfg.primary.direction == "vertical" else "x"

    def draw(k):
        order, centres, diam = _frame_circles(res, k, radius, view, at)
        circles.set_offsets(centres)
        circles.set_widths(diam)
        circles.set_heights(diam)
        circles.set_array(values[k][order])
        wall.set_data(*outline(float(x_m[k])).T)
        text.set_text(f"t = {t[k]:.4f} s   container {axis} = {1e6 * x_m[k]:+8.1f} um")
        return circles, wall, text

    anim = animation.FuncAnimation(fig, draw, frames=frames, blit=False)
    writer = (animation.FFMpegWriter(fps=fps) if out.suffix.lower() == ".mp4"
              else animation.PillowWriter(fps=fps))
    try:
        with replacing(out, keep_suffix=True) as tmp:
            anim.save(tmp, writer=writer, dpi=dpi)
    finally:
        plt.close(fig)
    return out
