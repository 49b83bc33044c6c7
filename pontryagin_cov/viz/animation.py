"""An animation of the robot along a plan's trajectory (``pontryagin-cov plan --animate``).

The robot's footprint (a disc of the coverage radius) moves along
`~pontryagin_cov.coverage.plan.CoveragePlan.trajectory`; the area it has
covered grows behind it (the path drawn as a stroke of width ``2r``), with a
clock and the kind of piece under way. Written through matplotlib's ffmpeg
writer as MP4 when ffmpeg is on the path, else as a GIF through its Pillow
writer (matplotlib's own dependency). Both are checked only when asked for.
The defaults (240 frames of 4 x 4 inches at 60 dpi, 24 frames per second)
keep a GIF of the report's Case 2 near 1 MB.
"""

import math

import numpy as np

__all__ = ["animate", "animation_suffix"]


def animation_suffix():
    """``'mp4'`` when matplotlib finds ffmpeg, else ``'gif'`` (checked now, not at import)."""
    from matplotlib import animation

    return "mp4" if animation.writers.is_available("ffmpeg") else "gif"


def animate(plan, path, *, frames=240, fps=24, size=4.0, dpi=60):
    """Write the animation of ``plan`` to ``path`` (``.gif`` or ``.mp4``). Returns the path.

    Parameters
    ----------
    plan : CoveragePlan
    path : str or path-like
        The suffix picks the writer: ``.mp4`` (ffmpeg) or ``.gif`` (Pillow).
    frames : int
        Number of frames (>= 2), evenly spaced in time over the whole plan.
    fps : int
        Frames per second of the file.
    size : float
        Width and height of the figure in inches.
    dpi : int
        Resolution of the frames.

    Raises
    ------
    ValueError
        A bad ``frames``, ``fps``, ``size`` or ``dpi``, or an ``.mp4`` without ffmpeg.
    """
    frames, size, dpi, path, writer = _checked(frames, fps, size, dpi, path)
    from matplotlib import animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    tr = plan.trajectory(samples=101)
    fig = Figure(figsize=(size, size), dpi=dpi)
    FigureCanvasAgg(fig)  # no pyplot: Agg-safe, like every figure of `pontryagin_cov.viz`
    ax = fig.add_subplot()
    try:
        _draw_field(ax, plan)
        fig.tight_layout()
        draw = _frame_updater(ax, plan.radius, tr, np.linspace(0.0, float(tr.t[-1]), frames),
                              plan.get("moving_obstacles") or ())
        anim = animation.FuncAnimation(fig, draw, frames=frames, blit=False)
        anim.save(path, writer=writer, dpi=dpi)
    finally:
        fig.clear()
    return path


def _checked(frames, fps, size, dpi, path):
    """`animate`'s checked arguments, and the writer (at ``fps``) for the suffix of ``path``."""
    import os

    from .._checks import integer, real

    frames = integer("frames", frames, low=2)
    fps = integer("fps", fps, low=1)
    size = real("size", size, low=0.0, low_open=True)
    dpi = integer("dpi", dpi, low=10)
    path = os.fspath(path)
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"`path` {path!r} must end in .gif or .mp4.")
    from matplotlib import animation

    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise ValueError(f"`path` {path!r}: MP4 needs ffmpeg, which is not on the path; "
                             "write a .gif instead.")
        writer = animation.FFMpegWriter(fps=fps)
    else:
        writer = animation.PillowWriter(fps=fps)
    return frames, size, dpi, path, writer


def _draw_field(ax, plan):
    """The still part of every frame: the field's edge, the discs, the limits (headland too)."""
    from matplotlib.patches import Circle as DiscPatch, Polygon as PolygonPatch

    r = plan.radius
    ax.add_patch(PolygonPatch(plan.field.vertices, closed=True, fill=False, lw=1.0,
                              color="black"))
    for ob in plan.obstacles:
        ax.add_patch(DiscPatch((ob.x, ob.y), ob.r, color="0.35", zorder=2))
    xmin, ymin, xmax, ymax = plan.field.bounds
    pad = max(3 * r, 0.02 * max(xmax - xmin, ymax - ymin))
    pad += min(float(plan.headland or 0.0), 10 * r) if math.isfinite(
        float(plan.headland or 0.0)) else 0.0
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def _frame_updater(ax, r, tr, times, moving=()):
    """The moving artists on `ax` and ``draw(i)``, which puts them at ``times[i]``:
    the covered area, the footprint, the clock and each moving disc (``moving``) where
    it is at that time.

    Call it once the axes are laid out: the covered area is a stroke ``2 r``
    wide in data units, converted to points from the axes' size on the canvas.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle as DiscPatch

    fig = ax.figure
    # a stroke 2r wide in data units: points per data unit from the axes
    fig.canvas.draw()
    bbox = ax.get_window_extent()
    width_pts = 2 * r * bbox.width / (ax.get_xlim()[1] - ax.get_xlim()[0]) * 72.0 / fig.dpi
    covered = LineCollection([], linewidths=width_pts, colors="#9ecae1",
                             capstyle="round", joinstyle="round", zorder=1)
    ax.add_collection(covered)
    foot = DiscPatch((tr.x[0], tr.y[0]), r, color="#d62728", zorder=3)
    ax.add_patch(foot)
    clock = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left",
                    fontsize=8, family="monospace")
    discs = [DiscPatch(ob.centre(0.0), ob.r, color="tab:purple", zorder=2) for ob in moving]
    for patch in discs:
        ax.add_patch(patch)
    pts = np.column_stack([tr.x, tr.y])
    # the samples up to each frame's time, and the position at that time
    upto = np.searchsorted(tr.t, times, side="right")

    def draw(i):
        k = max(int(upto[i]), 1)
        x = float(np.interp(times[i], tr.t, tr.x))
        y = float(np.interp(times[i], tr.t, tr.y))
        path_xy = np.vstack([pts[:k], [[x, y]]])
        covered.set_segments([path_xy])
        foot.center = (x, y)
        for ob, patch in zip(moving, discs):
            patch.center = tuple(float(c) for c in ob.centre(times[i]))
        piece = tr.kind[min(k - 1, tr.kind.size - 1)]
        clock.set_text(f"t = {times[i]:7.2f} s  {piece}")
        return (covered, foot, clock, *discs)

    return draw
