"""Figures of a coverage plan (matplotlib, imported lazily; no pyplot, so Agg-safe).

* `plot_coverage`: the report's Figs. 9/10: field, obstacles, sweep paths,
  turn connectors, covered area shaded, infeasible sweeps marked;
* `plot_cumulative`: Figs. 11/13: cumulative area, time and energy per iteration;
* `plot_states_controls`: Figs. 12/14: states and controls of each slice;
* `plot_costates_hamiltonian`: costates and ``H(t)`` (beyond the report);
* `plot_cells`: a field planned by cells: the cells numbered in their
  visiting order, each one's sweep direction, the transfers and their
  waypoints, the walled-off pockets;
* `save_figures`: all of them as PNG (and PDF/SVG on request), written atomically.

The figures of one slice are in `pontryagin_cov.viz.slice`; both modes side
by side in `pontryagin_cov.viz.modes`.

States, controls and costates are drawn in each slice's own frame (``x1``
along the direction of travel, ``x2`` across, zero on the sweep line).
"""

import logging
import os

import numpy as np

from .._text import plural
from .common import FORMATS, new_figure, save_figure

__all__ = [
    "plot_coverage",
    "plot_cumulative",
    "plot_states_controls",
    "plot_costates_hamiltonian",
    "plot_cells",
    "save_figures",
    "cell_label_points",
    "LABEL_REACH",
]

logger = logging.getLogger(__name__)

#: Samples per slice in the time-trace figures (a 3.5-inch panel at 150 dpi
#: is about 500 pixels wide; a slice's output grid can hold thousands).
TRACE_POINTS = 400


def _frame_field(ax, field):
    """Axis limits of the field's bounds with a small margin, equal aspect."""
    x0, y0, x1, y1 = field.bounds
    pad = 0.03 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")


def _solved(plan):
    return [(sl, res) for sl, res in zip(plan.geometry, plan.slices) if res.success]


def _add_polygon(ax, geom, **kw):
    """Fill a shapely (Multi)Polygon, holes included."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    polys = getattr(geom, "geoms", [geom])
    for i, g in enumerate(polys):
        if i:
            kw.pop("label", None)
        if g.is_empty or g.geom_type != "Polygon":
            continue
        verts, codes = [], []
        for ring in [g.exterior, *g.interiors]:
            xy = np.asarray(ring.coords)
            verts.append(xy)
            codes.append([Path.MOVETO] + [Path.LINETO] * (len(xy) - 2) + [Path.CLOSEPOLY])
        ax.add_patch(PathPatch(Path(np.vstack(verts), np.concatenate(codes)), **kw))


def plot_coverage(plan, ax=None, shade=True, title=None):
    """Field, obstacles, paths, connectors and the covered area (report Figs. 9/10).

    Parameters
    ----------
    plan : CoveragePlan
    ax : matplotlib Axes, optional
    shade : bool
        Shade the covered area (union of the swaths in the free area).
    title : str, optional
        Figure title; default: sweeps, obstacles, coverage and time.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if ax is None:
        fig = new_figure(figsize=(7, 7.6))
        fig.subplots_adjust(left=0.09, right=0.97, bottom=0.14, top=0.95)
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    paths = plan.paths()
    if shade:
        _draw_covered(ax, plan)
    _draw_field_and_discs(ax, plan)
    _draw_moving(ax, plan)
    _draw_paths(ax, paths)
    _draw_connectors(ax, plan)
    _draw_failed(ax, plan)
    _frame_field(ax, plan.field)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    m = plan.metrics
    moving = plan.get("moving_obstacles") or ()
    ax.set_title(title or (f"{plural(len(plan.slices), 'sweep')}, "
                           f"{plural(len(plan.obstacles), 'obstacle')}"
                           + (f" and {len(moving)} moving" if moving else "") + ": "
                           f"coverage {m.coverage_fraction:.4f}, time {m.time:.2f}"))
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=4, fontsize="small")
    return fig


def _draw_covered(ax, plan):
    """The covered area the metrics measured, and the residue left uncovered (its slivers not)."""
    covered = plan.metrics.get("covered_region")
    if covered is not None and not covered.is_empty:
        # the union the metrics measured, not a second overlay
        _add_polygon(ax, covered, facecolor="0.85", edgecolor="none", label="covered", zorder=1)
    residue = plan.metrics.get("residue")
    if residue is not None and not residue.is_empty:
        from ..coverage.residue import RESIDUE_STYLE, residue_pieces

        for i, piece in enumerate(residue_pieces(residue)):  # slivers are not drawn
            _add_polygon(ax, piece, label=None if i else "uncovered (residue)",
                         **RESIDUE_STYLE)


def _draw_field_and_discs(ax, plan):
    """The field's edge, its holes and the disc obstacles."""
    from matplotlib.patches import Circle as CirclePatch, Polygon as PolygonPatch

    field = plan.field
    ax.add_patch(PolygonPatch(field.vertices, closed=True, fill=False, edgecolor="k", lw=1.5,
                              zorder=3))
    for i, h in enumerate(getattr(field, "holes", ())):
        ax.add_patch(PolygonPatch(h, closed=True, facecolor="0.45", edgecolor="k", lw=1.0,
                                  zorder=3, label=None if i else "holes"))
    for o in plan.obstacles:
        ax.add_patch(CirclePatch((o.x, o.y), o.r, facecolor="k", edgecolor="k", zorder=4))


def _draw_moving(ax, plan):
    """Each moving disc where it is over the plan: its track (dashed, from ``t = 0`` to the
    plan's end), its outline at both ends, and the disc, filled, where it is when the
    robot passes closest to it (the time written beside it)."""
    from matplotlib.patches import Circle as CirclePatch

    moving = plan.get("moving_obstacles") or ()
    if not moving:
        return
    tr = plan.trajectory(dt=0.05)
    if not tr.t.size:
        return
    t_end = float(tr.t[-1])
    for i, o in enumerate(moving):
        (x0, y0), (x1, y1) = o.centre(0.0), o.centre(t_end)
        ax.plot([x0, x1], [y0, y1], ls="--", lw=0.8, color="tab:purple", zorder=4,
                label=None if i else "moving disc track")
        for x, y in ((x0, y0), (x1, y1)):
            ax.add_patch(CirclePatch((x, y), o.r, fill=False, edgecolor="tab:purple",
                                     lw=0.8, ls=":", zorder=4))
        cx, cy = o.centre(tr.t)
        k = int(np.argmin(np.hypot(tr.x - cx, tr.y - cy)))
        ax.add_patch(CirclePatch((cx[k], cy[k]), o.r, facecolor="tab:purple",
                                 edgecolor="k", zorder=5,
                                 label=None if i else "moving disc at closest approach"))
        ax.annotate(f"t = {tr.t[k]:.1f}", (cx[k], cy[k]), xytext=(4, 4),
                    textcoords="offset points", fontsize="x-small", color="tab:purple",
                    zorder=6)


def _draw_paths(ax, paths):
    """The solved sweeps' paths (`CoveragePlan.paths`: ``None`` for an unsolved one)."""
    first = True
    for p in paths:
        if p is not None:
            ax.plot(p[0], p[1], color="tab:blue", lw=0.9, zorder=5,
                    label="sweep paths" if first else None)
            first = False


def _draw_connectors(ax, plan):
    """The connectors: solved transfers between cells solid, the turns dashed."""
    turn_label = "optimal turns" if plan.turns else "turns (not optimised)"
    transfers = plan.transfers or {}
    first_turn = first_transfer = True
    for i, c in enumerate(plan.connectors):
        tr = transfers.get(i)
        if tr is not None and tr.success:
            ax.plot(c[0], c[1], color="tab:green", lw=1.4, zorder=6,
                    label="transfers (optimal)" if first_transfer else None)
            first_transfer = False
            continue
        ax.plot(c[0], c[1], color="tab:orange", lw=0.9, ls="--", zorder=5,
                label=turn_label if first_turn else None)
        first_turn = False


def _draw_failed(ax, plan):
    """Each infeasible or failed sweep as a dotted red line along its sweep line."""
    first = True
    for sl, res in zip(plan.geometry, plan.slices):
        if not res.success:
            ax.plot([sl.start[0], sl.end[0]], [sl.start[1], sl.end[1]], color="tab:red",
                    lw=1.2, ls=":", zorder=6,
                    label="infeasible / failed sweep" if first else None)
            first = False


def plot_cumulative(plan):
    """Cumulative area covered, time and energy per iteration (report Figs. 11/13).

    Parameters
    ----------
    plan : CoveragePlan

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(figsize=(11, 3.5))
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.15, top=0.96, wspace=0.3)
    cum = plan.metrics.cumulative
    k = np.arange(1, len(plan.slices) + 1)
    for ax, key, label in zip(fig.subplots(1, 3), ("area", "time", "energy"),
                              ("area covered", "time", r"energy $\int |u|^2 dt$")):
        ax.plot(k, cum[key], marker=".", lw=1)
        ax.set_xlabel("iteration (sweep)")
        ax.set_ylabel(f"cumulative {label}")
        ax.grid(alpha=0.3)
    bad = [r["index"] + 1 for r in plan.slices if not r.success]
    if bad:
        for ax in fig.axes:
            for b in bad:
                ax.axvline(b, color="tab:red", lw=0.6, ls=":")
    return fig


def _each_slice(plan, slices):
    pairs = _solved(plan)
    if slices is not None:
        wanted = set(slices)
        pairs = [(sl, res) for sl, res in pairs if sl.index in wanted]
    return pairs


def plot_states_controls(plan, slices=None):
    """States ``x1..x4`` and controls ``u1, u2`` against time (report Figs. 12/14).

    One line per slice, coloured by its sweep number (the colorbar 'sweep',
    numbered from 1 as the iterations of `plot_cumulative`).

    Parameters
    ----------
    plan : CoveragePlan
    slices : iterable of int, optional
        Slice indices to draw (default: every solved slice).

    Returns
    -------
    matplotlib.figure.Figure
    """
    labels = ["$x_1$ (along)", "$x_2$ (across)", "$x_3$", "$x_4$", "$u_1$", "$u_2$"]
    return _traces(plan, slices, labels, lambda res: list(res.x) + list(res.u),
                   "states and controls")


def _trace_lines(pairs, n_rows, rows_of):
    """Per panel, one ``(t, value)`` polyline per slice, at most TRACE_POINTS each."""
    lines = [[] for _ in range(n_rows)]
    for sl, res in pairs:
        # at most TRACE_POINTS per line: the figure shows no more
        keep = np.unique(np.linspace(0, res.t.size - 1, min(res.t.size, TRACE_POINTS)).astype(int))
        for panel, row in zip(lines, rows_of(res)):
            panel.append(np.column_stack([res.t[keep], np.asarray(row, dtype=float)[keep]]))
    return lines


def _traces_title(what, plan, drawn):
    n = len(plan.slices)
    count = plural(n, "sweep") if drawn == n else f"{drawn} of {plural(n, 'sweep')}"
    return f"{what} of {count}, each in its own frame (x1 along the sweep, x2 across)"


def _traces(plan, slices, labels, rows_of, what):
    """A 2 x 3 grid of time traces, one line per slice coloured by its sweep, a colorbar."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize
    from matplotlib.ticker import MaxNLocator

    fig = new_figure(figsize=(11.5, 6.3))
    fig.subplots_adjust(left=0.07, right=0.9, bottom=0.09, top=0.92, wspace=0.3, hspace=0.28)
    axes = fig.subplots(2, 3).ravel()
    pairs = _each_slice(plan, slices)
    sweeps = np.array([sl.index + 1 for sl, _ in pairs], dtype=float)
    first = sweeps.min() if sweeps.size else 1.0
    norm = Normalize(first, max(sweeps.max() if sweeps.size else 0.0, first + 1))
    cmap = __import__("matplotlib").colormaps["viridis"]
    collection = None
    for ax, panel in zip(axes, _trace_lines(pairs, len(labels), rows_of)):
        if panel:
            # one artist per panel; each slice's colour is its sweep number
            collection = LineCollection(panel, array=sweeps, cmap=cmap, norm=norm,
                                        linewidths=0.7)
            ax.add_collection(collection)
            ax.autoscale_view()
    for ax, lab in zip(axes, labels):
        ax.set_xlabel("t")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    for ax in axes[len(labels):]:
        ax.set_visible(False)
    if collection is not None:
        cax = fig.add_axes([0.925, 0.09, 0.015, 0.83])
        bar = fig.colorbar(collection, cax=cax, label="sweep")
        bar.locator = MaxNLocator(integer=True)
        bar.update_ticks()
    fig.suptitle(_traces_title(what, plan, len(pairs)))
    return fig


def plot_costates_hamiltonian(plan, slices=None):
    """Costates ``lam1..lam4`` and the Hamiltonian ``H(t)`` of each slice.

    Parameters
    ----------
    plan : CoveragePlan
    slices : iterable of int, optional
        Slices to draw (default: all solved ones).

    Returns
    -------
    matplotlib.figure.Figure
    """
    labels = [r"$\lambda_1$", r"$\lambda_2$", r"$\lambda_3$", r"$\lambda_4$", "$H$"]
    return _traces(plan, slices, labels,
                   lambda res: list(res.lam) + [np.asarray(res.hamiltonian)],
                   "costates and the Hamiltonian H(t)")


#: Reach of a cell's number and its sweep-direction arrow in `plot_cells` (the
#: arrow's half-length), as a share of the field's larger extent.
LABEL_REACH = 0.07


def cell_label_points(cells, obstacles, reach, avoid=None):
    """Where `plot_cells` writes each cell's number: far from the discs and the other labels.

    Each point is the pole of inaccessibility (shapely's ``polylabel``) of its
    cell less every disc grown by ``reach`` (the label's arrow), less the
    labels placed before it, grown by twice ``reach``, and less `avoid` grown
    by half ``reach``. A cell too small for that gives up, in turn, `avoid`,
    the margin around the discs, the distance to the other labels, then the
    discs.

    Parameters
    ----------
    cells : sequence of shapely Polygon
        The cells, in their visiting order.
    obstacles : sequence of Circle
    reach : float
        How far a label and its arrow reach from their point, in field units.
    avoid : shapely geometry, optional
        Lines best kept clear of the labels (`plot_cells`: the transfers).

    Returns
    -------
    list of shapely Point
        One per cell, inside it.
    """
    from shapely.geometry import Point
    from shapely.ops import unary_union

    plain = unary_union([Point(o.x, o.y).buffer(o.r, 32) for o in obstacles])
    grown = plain.buffer(reach, 16)
    lines = avoid.buffer(reach / 2, 8) if avoid is not None else grown
    points = []
    for cell in cells:
        taken = unary_union([p.buffer(2 * reach, 16) for p in points])
        region = cell
        for blocked in (unary_union([grown, taken, lines]), grown.union(taken),
                        plain.union(taken), plain):
            rest = cell.difference(blocked)
            if rest.area > 1e-9 * cell.area:
                region = rest
                break
        points.append(_pole(region) if region.area > 0 else cell.representative_point())
    return points


def _pole(region):
    """The pole of inaccessibility of the largest-margin piece of a (Multi)Polygon."""
    from shapely.ops import polylabel

    best, margin = None, -1.0
    for piece in getattr(region, "geoms", [region]):
        if piece.geom_type != "Polygon" or piece.is_empty:
            continue
        tol = 1e-3 * max(np.sqrt(piece.area), 1e-12)
        p = polylabel(piece, tolerance=tol)
        m = piece.exterior.distance(p) if piece.contains(p) else 0.0
        m = min([m] + [h.distance(p) for h in piece.interiors])
        if m > margin:
            best, margin = p, m
    return best if best is not None else region.representative_point()


def _transfer_lines(plan):
    """The transfers' paths as one shapely geometry (None without any)."""
    from shapely.geometry import LineString, MultiLineString

    paths = [tr.path[:2].T for tr in (plan.transfers or {}).values()
             if tr.path.size and tr.path.shape[1] > 1]
    return MultiLineString([LineString(p) for p in paths]) if paths else None


def plot_cells(plan, ax=None):
    """The cells of a plan by cells: numbered in visiting order, with their sweep
    directions, the transfers and their waypoints, and the walled-off pockets.

    Parameters
    ----------
    plan : CoveragePlan
        A plan by cells (``plan.layout``).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.patches import Circle as CirclePatch, Polygon as PolygonPatch

    layout = plan["layout"]
    if ax is None:
        fig = new_figure(figsize=(7, 7.6))
        ax = fig.add_subplot(111)
    else:
        fig = ax.figure
    dec = layout.decomposition
    cmap = __import__("matplotlib").colormaps["tab20"]
    polys = [dec.cells[c["cell"]] for c in plan.cells]
    reach = LABEL_REACH * max(np.ptp(np.asarray(plan.field.bounds).reshape(2, 2), axis=0))
    points = cell_label_points(polys, plan.obstacles, reach, _transfer_lines(plan))
    for pos, (c, poly, pt) in enumerate(zip(plan.cells, polys, points)):
        _add_polygon(ax, poly, facecolor=cmap(pos % 20), edgecolor="k", lw=0.6, alpha=0.55,
                     zorder=1)
        d = reach * np.array([np.cos(c["theta"]), np.sin(c["theta"])])
        ax.annotate("", xy=(pt.x + d[0], pt.y + d[1]), xytext=(pt.x - d[0], pt.y - d[1]),
                    arrowprops=dict(arrowstyle="<->", color="0.25", lw=0.8), zorder=7)
        ax.text(pt.x, pt.y, str(pos + 1), ha="center", va="center", fontsize=9,
                fontweight="bold", zorder=8,
                bbox=dict(boxstyle="circle,pad=0.2", fc="w", ec="k", lw=0.5))
    for i, (poly, area) in enumerate(layout.coverable.pockets):
        _add_polygon(ax, poly, facecolor="none", edgecolor="tab:red", hatch="///", lw=0.8,
                     zorder=2, label=None if i else "walled-off pockets")
    field = plan.field
    ax.add_patch(PolygonPatch(field.vertices, closed=True, fill=False, edgecolor="k", lw=1.5,
                              zorder=3))
    for h in field.holes:
        ax.add_patch(PolygonPatch(h, closed=True, facecolor="0.45", edgecolor="k", zorder=3))
    for j, o in enumerate(plan.obstacles):
        blocking = j in layout.free.blocking
        ax.add_patch(CirclePatch((o.x, o.y), o.r, facecolor="k" if blocking else "0.5",
                                 edgecolor="k", zorder=4))
    first = True
    for tr in (plan.transfers or {}).values():
        if tr.path.size:
            ax.plot(tr.path[0], tr.path[1], color="tab:green", lw=1.6, zorder=6,
                    label="transfers" if first else None)
        w = tr.waypoints[1:-1]
        if len(w):
            ax.plot(w[:, 0], w[:, 1], "o", ms=3.5, color="tab:green", mec="k", mew=0.4,
                    zorder=7, label="waypoints" if first else None)
        first = False
    _frame_field(ax, field)
    m = plan.metrics
    ax.set_title(f"{plural(len(plan.cells), 'cell')} ({layout.order.method} order), "
                 f"{plural(len(plan.transfers or {}), 'transfer')}: coverable "
                 f"{m.coverable_fraction:.4f}")
    if not first or layout.coverable.pockets:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=3, fontsize="small")
    return fig


def save_figures(plan, out_dir, formats=("png",), dpi=150, slices=None):
    """Write every figure of `plan` into `out_dir`, atomically.

    Parameters
    ----------
    plan : CoveragePlan
    out_dir : str or path
        Created if missing.
    formats : sequence of {'png', 'pdf', 'svg'}
    dpi : int
    slices : iterable of int, optional
        Slices drawn in the trajectory figures.

    Returns
    -------
    list of str
        The written files: ``coverage``, ``cumulative``, ``states_controls``
        and ``costates_hamiltonian``, and ``cells`` for a plan by cells, one per format.
    """
    formats = (formats,) if isinstance(formats, str) else tuple(formats)
    for f in formats:
        if f not in FORMATS:
            raise ValueError(f"`formats` entries must be among {FORMATS}, got {f!r}.")
    os.makedirs(out_dir, exist_ok=True)
    figures = {
        "coverage": plot_coverage(plan),
        "cumulative": plot_cumulative(plan),
        "states_controls": plot_states_controls(plan, slices),
        "costates_hamiltonian": plot_costates_hamiltonian(plan, slices),
    }
    if plan.layout is not None:
        figures["cells"] = plot_cells(plan)
    written = []
    for name, fig in figures.items():
        for f in formats:
            written.append(save_figure(fig, os.path.join(out_dir, f"{name}.{f}"), f, dpi))
    logger.info("wrote %d figures into %s", len(written), out_dir)
    return written
