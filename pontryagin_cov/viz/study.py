"""The figure of a study, in the layout of the report's Figs. 15-17.

One panel per total against the varied quantity: the report's three (total
time, total energy, and the area covered (Fig. 15) or the path ratio A_rel
(Figs. 16-17)), and the coverage fraction beside them. Each shows the mean
over the seeds as a line, one standard deviation either side as a band and
the smallest and largest value as a lighter band; one line per planner mode.
Below them, per point, how many plans had a geometrically infeasible sweep
and how many had a failed one (or raised).
"""

import numpy as np

from .._text import plural
from .common import MODE_COLOURS, new_figure, no_offsets, save_figure

__all__ = ["plot_study", "study_figure", "PANELS"]

#: The totals drawn for each study, with their axis labels.
PANELS = {
    "w": (("time", "total time"), ("energy", "total energy"), ("area_covered", "area covered"),
          ("coverage_fraction", "coverage fraction")),
    "n-obstacles": (("time", "total time"), ("energy", "total energy"),
                    ("path_ratio", "path ratio A_rel"), ("coverage_fraction", "coverage fraction")),
}
PANELS["obstacle-radius"] = PANELS["obstacle-speed"] = PANELS["n-obstacles"]
_XLABEL = {"w": "weight w", "n-obstacles": "number of discs", "obstacle-radius": "disc radius",
           "obstacle-speed": "disc speed"}


def plot_study(spec, summary, path, formats=("png",), dpi=130):
    """Draw the study's figure from its summary and write it as ``path.<format>``.

    Parameters
    ----------
    spec : StudySpec
    summary : list of dict
        `~pontryagin_cov.studies.summary.summarize` of the study's runs.
    path : str
        File name without suffix.
    formats : sequence of str
        ``'png'``, ``'pdf'``, ``'svg'``.
    dpi : int
        Resolution of a PNG.

    Returns
    -------
    list of str
        The files written (each atomically).
    """
    fig = study_figure(spec, summary)
    return [save_figure(fig, f"{path}.{f}", f, dpi=dpi) for f in formats]


def study_figure(spec, summary):
    """The study's figure (`plot_study` writes it): one panel per total, the counts below.

    The axes show their values in full, without an offset ("+9.925e1"):
    the totals of one study are often close together.

    Parameters
    ----------
    spec : StudySpec
    summary : list of dict
        `~pontryagin_cov.studies.summary.summarize` of the study's runs.

    Returns
    -------
    matplotlib.figure.Figure
    """
    panels = PANELS[spec.kind]
    fig = new_figure(figsize=(3.3 * len(panels), 4.6))
    grid = fig.add_gridspec(2, len(panels), height_ratios=(3, 1.1), hspace=0.35, wspace=0.35,
                            left=0.06, right=0.985, top=0.88, bottom=0.11)
    x = np.asarray(spec.values, dtype=float)
    step = float(np.min(np.diff(np.sort(x)))) if len(x) > 1 else 1.0
    xlim = (x.min() - step / 2, x.max() + step / 2)
    for j, (key, label) in enumerate(panels):
        ax = fig.add_subplot(grid[0, j])
        ax.set_xlim(*xlim)
        for mode in spec.modes:
            _band(ax, x, [r for r in summary if r["mode"] == mode], key, mode)
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3)
        if j == 0 and len(spec.modes) > 1:
            ax.legend(fontsize=8)
    ax = fig.add_subplot(grid[1, :])
    _counts(ax, spec, summary, x, step)
    ax.set_xlim(*xlim)
    fig.suptitle(_title(spec), fontsize=10)
    return no_offsets(fig)


def _band(ax, x, rows, key, mode):
    mean, std, lo, hi = (np.array([r[f"{key}_{s}"] for r in rows], dtype=float)
                         for s in ("mean", "std", "min", "max"))
    colour = MODE_COLOURS.get(mode, "C2")
    std = np.where(np.isnan(std), 0.0, std)
    ax.fill_between(x, lo, hi, color=colour, alpha=0.12, lw=0)
    ax.fill_between(x, mean - std, mean + std, color=colour, alpha=0.3, lw=0)
    ax.plot(x, mean, "o-", color=colour, ms=3, lw=1.2, label=f"mode '{mode}'")


def _counts(ax, spec, summary, x, step):
    from matplotlib.ticker import MaxNLocator

    width = 0.8 * step / (2 * len(spec.modes))
    for m, mode in enumerate(spec.modes):
        rows = [r for r in summary if r["mode"] == mode]
        infeasible = np.array([r["infeasible"] for r in rows])
        failed = np.array([r["failed"] + r["error"] for r in rows])
        offset = (2 * m - len(spec.modes) + 0.5) * width
        colour = MODE_COLOURS.get(mode, "C2")
        ax.bar(x + offset, infeasible, width, color=colour, alpha=0.45,
               label=f"'{mode}': plans with an infeasible sweep")
        ax.bar(x + offset + width, failed, width, color="k", alpha=0.7 if m else 0.45,
               label=f"'{mode}': plans with a failed sweep (or raised)")
        for xi, n_inf, n_fail in zip(x + offset, infeasible, failed):
            for dx, n in ((0.0, n_inf), (width, n_fail)):
                if n:
                    ax.text(xi + dx, n, str(n), ha="center", va="bottom", fontsize=6)
    if len(x) <= 25:
        ax.set_xticks(x)
        ax.tick_params(axis="x", labelsize=7)
    ax.set_ylim(0, spec.seeds * 1.6)  # room for the legend above the bars
    # counts of plans: whole numbers, at most 0 ... seeds in three steps (a short panel)
    ax.yaxis.set_major_locator(MaxNLocator(nbins=3, integer=True))
    ax.set_ylabel(f"plans of {spec.seeds}", fontsize=8)
    ax.set_xlabel(_XLABEL[spec.kind])
    ax.legend(fontsize=7, ncol=2 * len(spec.modes), loc="upper left")
    ax.grid(alpha=0.3, axis="y")


def _title(spec):
    fixed = {"w": f"{plural(spec.n_obstacles, 'disc')} (squared radius {spec.rad_scale:g} "
                  "U(0,1))",
             "n-obstacles": f"w = {spec.w:g}, squared disc radius {spec.rad_scale:g} U(0,1)",
             "obstacle-radius": f"{plural(spec.n_obstacles, 'equal disc')}, w = {spec.w:g}",
             "obstacle-speed": f"{plural(spec.n_obstacles, 'moving disc')} (squared radius "
                               f"{spec.rad_scale:g} U(0,1)), w = {spec.w:g}"}[spec.kind]
    return (f"study '{spec.kind}': {fixed}, r = {spec.radius:g}, "
            f"{spec.field_size[0]:g} x {spec.field_size[1]:g} field, "
            f"{plural(spec.seeds, 'seed')} per point; line: mean, bands: +-1 s.d. and min-max")
