"""The bed moving: an animation of a result's granule snapshots (matplotlib).

Container and granules to scale (each granule a circle of its radius), coloured
by speed [m/s] or by spin [rad/s], with the time and the container's
displacement written on each frame.  mp4 through ffmpeg where it is installed,
gif (Pillow) otherwise or when asked.  The animation is written aside and renamed
over `out` when it is whole; an existing `out` is replaced only with ``overwrite``.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

from .export import container_outline

__all__ = ["animate"]

COLORS = {"speed": ("speed |v| [m/s]", "viridis"), "spin": ("spin omega [rad/s]", "coolwarm")}


def animate(path: str | Path, out: str | Path = "bed.gif", color: str = "speed",
            fps: int = 20, max_frames: int = 400, dpi: int = 100,
            overwrite: bool = False) -> Path:
    """Animate the result file `path` into `out` (.mp4 or .gif); returns the file written
    (a .gif beside `out` when an mp4 was asked for and ffmpeg is missing).  At most
    `max_frames` snapshots, evenly spaced."""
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
    out = Path(out)
    if out.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"{out}: the animation is written as .mp4 or .gif")
    if out.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        out = out.with_suffix(".gif")
        print(f"granudamp animate: ffmpeg is not installed; writing {out} instead",
              file=sys.stderr)
    guard_output(out, inputs=(path,), overwrite=overwrite)
    cfg = res.config
    r = cfg.granules.radius
    frames = np.unique(np.linspace(0, res.z_h.shape[0] - 1, min(max_frames, res.z_h.shape[0]))
                       .round().astype(int))
    t = res.granule_t
    x_m = res.x_m[res.granule_index]
    values = (np.hypot(res.v_h, res.v_v) if color == "speed" else res.omega)
    vmax = float(np.max(np.abs(values[frames]))) or 1.0
    vmin = 0.0 if color == "speed" else -vmax
    height = float(np.max(res.z_v)) + 2 * r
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
    circles = EllipseCollection(widths=2 * r, heights=2 * r, angles=0, units="xy",
                                offsets=np.column_stack([res.z_h[0], res.z_v[0]]),
                                offset_transform=ax.transData, cmap=cmap)
    circles.set_clim(vmin, vmax)
    circles.set_array(values[0])
    ax.add_collection(circles)
    fig.colorbar(circles, ax=ax, label=label, shrink=0.7)
    wall, = ax.plot(*container_outline(cfg, float(x_m[0]), height).T, color="k", lw=2)
    text = ax.set_title(" ", family="monospace", fontsize=9)
    axis = "y" if cfg.primary.direction == "vertical" else "x"

    def draw(k):
        circles.set_offsets(np.column_stack([res.z_h[k], res.z_v[k]]))
        circles.set_array(values[k])
        wall.set_data(*container_outline(cfg, float(x_m[k]), height).T)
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
