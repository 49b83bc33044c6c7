"""The figure of both modes side by side: coverage with the residue, and cumulative coverage.

`plot_modes` draws the complete plan and the report's plan of the same field
(`plan_coverage(..., compare=True)` attaches it as ``plan.report_plan``),
each with its residue (the uncovered free area) in red, and a third panel of
the cumulative coverage fraction of both per sweep. matplotlib is imported
lazily, as in every module of `pontryagin_cov.viz`.
"""

import os

import numpy as np

from .._text import plural
from .common import new_figure, save_figure

__all__ = ["plot_modes", "save_modes_figure"]


def _title(name, plan):
    t = plan.metrics.totals()
    return (f"{name}: coverage {t['coverage_fraction']:.4f}, time {t['time']:.2f}\n"
            f"residue {t['residue_area']:.3f} in {plural(t['residue_pieces'], 'piece')} "
            f"(largest {t['residue_largest']:.3f})")


def plot_modes(complete, report=None):
    """Both modes of one field side by side (coverage, residue) and their cumulative coverage.

    Parameters
    ----------
    complete : CoveragePlan
        A plan in ``mode='complete'``.
    report : CoveragePlan, optional
        The same field in ``mode='report'``; default ``complete.report_plan``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .plan import plot_coverage

    report = report if report is not None else complete.report_plan
    if report is None:
        raise ValueError("`report` is missing: plan with compare=True or pass the report's plan.")
    fig = new_figure(figsize=(16, 6.2))
    fig.subplots_adjust(left=0.04, right=0.99, bottom=0.16, top=0.88, wspace=0.18)
    axes = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1, 1, 0.8]})
    for ax, name, plan in ((axes[0], "complete", complete), (axes[1], "report", report)):
        plot_coverage(plan, ax=ax, title=_title(name, plan))
    ax = axes[2]
    for name, plan in (("complete", complete), ("report", report)):
        cum = plan.metrics.cumulative["coverage_fraction"]
        ax.plot(np.arange(1, cum.size + 1), cum, marker=".", lw=1, label=name)
    ax.set_xlabel("iteration (sweep)")
    ax.set_ylabel("cumulative coverage fraction of the free area")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def save_modes_figure(plan, out_dir, formats=("png",), dpi=150):
    """Write `plot_modes` of ``plan`` (with its ``report_plan``) as ``modes.<fmt>``; the paths.

    Parameters
    ----------
    plan : CoveragePlan
        A plan in ``mode='complete'`` with ``report_plan`` attached
        (``compare=True``).
    out_dir : str or path-like
        Directory the files are written to.
    formats : sequence of str
        matplotlib output formats, one file each.
    dpi : float
        Resolution of raster formats.

    Returns
    -------
    list
        The paths written, one per format.
    """
    fig = plot_modes(plan)
    return [save_figure(fig, os.path.join(out_dir, f"modes.{f}"), f, dpi) for f in formats]
