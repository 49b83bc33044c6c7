"""Coverage metrics of a plan: area covered, overlap, totals, path ratio (shapely).

Definitions
-----------
free area
    The field minus the union of the obstacle discs.
area covered
    The union of the discs of radius ``r`` centred along every sweep path (the
    buffer of the path polyline), intersected with the free area. The turn
    connectors are **not** included by default: the report does not solve the
    turns, and on a rectangle a connector along the field edge covers only
    ground its two sweeps' end discs already cover, so including it would add
    overlap and no area. Pass ``include_connectors=True`` to count them.
overlap
    Ground covered more than once: the sum of the per-sweep covered areas
    minus the area of their union. Zero for sweeps whose swaths only touch.
totals
    Time ``sum tf``, energy ``sum int |u|^2 dt`` and cost ``sum J`` over the
    solved slices and the repair tour of the complete mode (its transfers
    and passes cover ground and count in every total; the turns between
    sweeps do not, as in the report).
path length, path ratio
    Length of the sweep paths (connectors separately); the report's path
    ratio is the path length with obstacles over the path length without
    them (the straight sweep lines of the same slices).

Discs and buffers are polygons with ``4 * quad_segs`` sides (inscribed), so an
obstacle's area is underestimated by the relative amount
``1 - sin(2 pi / N) N / (2 pi)`` with ``N = 4 quad_segs``: ``1.6e-4`` at the
default ``quad_segs = 64``. Straight swaths clipped to a polygon are exact.
"""

import logging
from typing import NamedTuple

import numpy as np
from scipy.optimize import OptimizeResult

from .field import as_obstacles, field_and_radius
from .residue import residue_metrics

__all__ = ["CoverageMetrics", "coverage_metrics", "path_length", "max_penetration", "penetration",
           "swath", "plan_metrics"]

logger = logging.getLogger(__name__)


class CoverageMetrics(OptimizeResult):
    """Metrics of a coverage plan (attribute access, like `scipy.optimize.OptimizeResult`).

    Attributes
    ----------
    field_area, obstacle_area, free_area : float
    area_covered : float
        Union of the swaths, intersected with the free area.
    coverage_fraction : float
        ``area_covered / free_area``.
    overlap : float
        Sum of the per-sweep covered areas minus ``area_covered``.
    time, energy, cost : float
        Totals over the solved slices and the repair tour.
    path_length : float
        Length of the sweep paths and the repair tour.
    repair_time, repair_energy, repair_cost, repair_length : float
        The repair tour's share of ``time``, ``energy``, ``cost`` and
        ``path_length`` (0 without one).
    n_repairs : int
        Segments of the repair tour (transfers and passes).
    connector_length : float
        Length of the turn connectors.
    n_turns : int
        Number of connectors.
    path_ratio : float
        ``path_length / reference_path_length`` (nan without a reference).
    max_penetration : float
        Deepest point of any sweep path inside an obstacle (a distance, >= 0).
    n_slices, n_covered : int
        Slices given, and slices with a path.
    slice_area : ndarray, shape (k,)
        Covered area of each slice alone (0 for a slice without a path).
    cumulative : dict of ndarray, shape (k,)
        Per slice index, the running totals ``'area'`` (union so far),
        ``'coverage_fraction'``, ``'time'``, ``'energy'``, ``'cost'`` and
        ``'path_length'``: the report's Figs. 11 and 13.
    include_connectors : bool
    free_region, covered_region : shapely geometry
        The free area (field minus discs) and the union of the swaths within
        it, from which the areas above are measured (the coverage figure
        draws them).
    residue_area, residue_pieces, residue_largest : float, int, float
        The uncovered free area, its number of pieces and its largest piece
        (`~pontryagin_cov.coverage.residue.residue_metrics`); ``residue`` is
        its geometry.
    """

    def totals(self):
        """The headline totals as a plain dict (the ``"totals"`` of ``plan.json``)."""
        return {
            "time": float(self.time),
            "energy": float(self.energy),
            "cost": float(self.cost),
            "area_covered": float(self.area_covered),
            "coverage_fraction": float(self.coverage_fraction),
            "overlap": float(self.overlap),
            "path_length": float(self.path_length),
            "connector_length": float(self.connector_length),
            "n_turns": int(self.n_turns),
            "path_ratio": float(self.path_ratio),
            "free_area": float(self.free_area),
            "max_penetration": float(self.max_penetration),
            "residue_area": float(self.get("residue_area", float("nan"))),
            "residue_pieces": int(self.get("residue_pieces", 0)),
            "residue_largest": float(self.get("residue_largest", float("nan"))),
            "repair_time": float(self.get("repair_time", 0.0)),
            "repair_energy": float(self.get("repair_energy", 0.0)),
            "repair_cost": float(self.get("repair_cost", 0.0)),
            "repair_length": float(self.get("repair_length", 0.0)),
            # a plan by cells (`~pontryagin_cov.coverage.cells`) adds these
            **{k: float(self[k]) for k in _CELL_TOTALS if k in self},
        }


#: Totals a plan by cells adds: the coverable area (the start's region), its covered
#: share, the walled-off pockets, and the transfers' part of time, energy and cost.
_CELL_TOTALS = ("coverable_area", "coverable_fraction", "pocket_area", "transfer_time",
                "transfer_energy", "transfer_cost")


def _path(name, p):
    arr = np.asarray(p, dtype=float)
    if arr.ndim != 2 or arr.shape[0] != 2 or arr.shape[1] < 1:
        raise ValueError(f"`{name}` must have shape (2, m) = (x, y) rows, got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be finite.")
    return arr


def path_length(xy):
    """Length of the polyline through the points ``xy``.

    Parameters
    ----------
    xy : ndarray, shape (2, m)
    """
    xy = np.asarray(xy, dtype=float)
    if xy.shape[1] < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(xy, axis=1))))


def max_penetration(xy, obstacles):
    """Deepest point of the polyline vertices inside any obstacle; 0 when none is entered.

    Parameters
    ----------
    xy : ndarray, shape (2, m)
        Polyline vertices.
    obstacles : sequence of Circle
    """
    worst = 0.0
    xy = np.asarray(xy, dtype=float)
    if not len(obstacles) or not xy.size:
        return worst
    lo, hi = xy.min(axis=1), xy.max(axis=1)
    for ob in obstacles:
        # a disc whose centre lies beyond r of the points' bounding box is not entered
        if lo[0] - ob.r <= ob.x <= hi[0] + ob.r and lo[1] - ob.r <= ob.y <= hi[1] + ob.r:
            worst = max(worst, float(np.max(ob.r - np.hypot(xy[0] - ob.x, xy[1] - ob.y))))
    return worst


def penetration(field, obstacles, xy):
    """How far the points `xy` leave the field, enter a hole, enter a disc.

    Parameters
    ----------
    field : Field
        Its exterior and holes.
    obstacles : sequence of Circle
    xy : ndarray, shape (2, m)
        Points of a path (a dense sampling of it: the check is at the points).

    Returns
    -------
    dict
        ``'boundary'``: the largest distance of a point outside the exterior;
        ``'holes'``: the deepest point inside a hole (distance to its edge);
        ``'discs'``: the deepest point inside a disc (`max_penetration`). All
        distances, 0 when nothing is entered.
    """
    import shapely
    from shapely.geometry import Polygon

    xy = np.asarray(xy, dtype=float).reshape(2, -1)
    out = {"boundary": 0.0, "holes": 0.0, "discs": max_penetration(xy, obstacles) if xy.size else 0.0}
    if not xy.size:
        return out
    ext = Polygon(field.vertices)
    outside = ~shapely.contains_xy(ext, xy[0], xy[1])
    if outside.any():
        pts = shapely.points(xy[0, outside], xy[1, outside])
        out["boundary"] = float(np.max(shapely.distance(ext.boundary, pts)))
    for h in field.holes:
        hole = Polygon(h)
        inside = shapely.contains_xy(hole, xy[0], xy[1])
        if inside.any():
            pts = shapely.points(xy[0, inside], xy[1, inside])
            out["holes"] = max(out["holes"], float(np.max(shapely.distance(hole.boundary, pts))))
    return out


def swath(xy, radius, quad_segs=64):
    """The ground a path covers: the polyline ``xy`` (2, m) buffered by ``radius`` (shapely).

    Parameters
    ----------
    xy : ndarray, shape (2, m)
    radius : float
    quad_segs : int
        Polygon resolution of the round caps (shapely's ``quad_segs``).
    """
    from shapely.geometry import LineString, Point

    if xy.shape[1] == 1 or path_length(xy) == 0.0:
        return Point(xy[0, 0], xy[1, 0]).buffer(radius, quad_segs=quad_segs)
    return LineString(xy.T).buffer(radius, quad_segs=quad_segs)


def _per_slice(name, values, k):
    if values is None:
        return np.zeros(k)
    arr = np.array([np.nan if v is None else float(v) for v in values], dtype=float)
    if arr.shape != (k,):
        raise ValueError(f"`{name}` must have one entry per path ({k}), got {arr.size}.")
    return arr


def _free_area(fpoly, obstacles, quad_segs):
    """The field polygon minus the union of the obstacle discs (prepared for overlays)."""
    import shapely

    if obstacles:
        holes = shapely.union_all(
            [shapely.Point(o.x, o.y).buffer(o.r, quad_segs=quad_segs) for o in obstacles]
        )
        free = fpoly.difference(holes)
    else:
        free = fpoly
    shapely.prepare(free)
    return free


def _covered(free, paths, connectors, radius, quad_segs):
    """Covered area of each slice, the running union, the union's area, the overlap, the union.

    ``connectors`` are further paths counted as covering ground after the
    sweeps (the turn paths when asked, the repair passes and transfers).
    """
    k = len(paths)
    swaths = []
    slice_area = np.zeros(k)
    cum_area = np.zeros(k)
    union = None
    for i, p in enumerate(paths):
        if p is not None:
            s = swath(p, radius, quad_segs).intersection(free)
            slice_area[i] = s.area
            swaths.append(s)
            union = s if union is None else union.union(s)
        cum_area[i] = 0.0 if union is None else union.area
    for c in connectors:
        s = swath(c, radius, quad_segs).intersection(free)
        swaths.append(s)
        union = s if union is None else union.union(s)
    area_covered = 0.0 if union is None else float(union.area)
    overlap = float(sum(s.area for s in swaths)) - area_covered
    # Rounding of the polygon overlay can leave a negative residue of order 1e-12.
    if abs(overlap) < 1e-9 * max(area_covered, 1.0):
        overlap = max(overlap, 0.0)
    return slice_area, cum_area, area_covered, overlap, union


def coverage_metrics(
    field,
    radius,
    paths,
    obstacles=(),
    *,
    tf=None,
    energy=None,
    cost=None,
    connectors=(),
    include_connectors=False,
    reference_path_length=None,
    quad_segs=64,
    repairs=(),
):
    """Coverage metrics of a set of sweep paths.

    Parameters
    ----------
    field : Field
    radius : float
        Coverage radius ``r`` of the robot, ``> 0``.
    paths : sequence of (ndarray, shape (2, m)) or None
        Sweep paths in the field frame, in sweep order; ``None`` for a slice
        without a path (infeasible or failed): it covers nothing and adds
        nothing to the totals.
    obstacles : sequence of Circle, optional
    tf, energy, cost : sequence of float, optional
        Per-slice values (``None``/nan where the slice has no solution).
    connectors : sequence of ndarray, shape (2, m), optional
        Turn connectors in the field frame; counted as turns.
    include_connectors : bool, optional
        Whether the connectors' swaths count as covered area (default False,
        see the module notes).
    reference_path_length : float, optional
        Path length without obstacles, for the path ratio.
    quad_segs : int, optional
        Polygon resolution of discs and round caps (shapely's ``quad_segs``).
    repairs : sequence of (ndarray (2, m), float, float, float), optional
        Paths after the last sweep (the complete mode's repair tour) with
        their time, energy and cost: they cover ground and count in the
        totals (``repair_time``, ``repair_length`` apart as well); the
        per-slice and cumulative entries are the sweeps'.

    Returns
    -------
    CoverageMetrics
    """
    radius = field_and_radius(field, radius)
    obstacles = as_obstacles(obstacles)
    paths = [None if p is None else _path(f"paths[{i}]", p) for i, p in enumerate(paths)]
    k = len(paths)
    pieces = _Pieces(
        paths=paths,
        connectors=[_path(f"connectors[{i}]", c) for i, c in enumerate(connectors)],
        per_slice=tuple(_per_slice(name, v, k) for name, v in
                        (("tf", tf), ("energy", energy), ("cost", cost))),
        repairs=[(_path(f"repairs[{i}]", q), float(t), float(e), float(c))
                 for i, (q, t, e, c) in enumerate(repairs)],
        reference_path_length=reference_path_length)
    return _measure(field, radius, obstacles, pieces, bool(include_connectors), quad_segs)


class _Pieces(NamedTuple):
    """What a plan's metrics measure, checked: the sweep paths (None where a sweep has
    none), the connectors, the per-slice ``(tf, energy, cost)`` arrays, the repair
    segments ``(path, tf, energy, cost)`` and the reference path length (or None)."""

    paths: list
    connectors: list
    per_slice: tuple
    repairs: list
    reference_path_length: object


def _measure(field, radius, obstacles, pieces, include_connectors, quad_segs=64):
    """`coverage_metrics` of checked inputs (`_Pieces`)."""
    paths, connectors, repairs = pieces.paths, pieces.connectors, pieces.repairs
    fpoly = field.polygon()
    free = _free_area(fpoly, obstacles, quad_segs)
    free_area = float(free.area)
    slice_area, cum_area, area_covered, overlap, union = _covered(
        free, paths, (connectors if include_connectors else []) + [q for q, *_ in repairs],
        radius, quad_segs)
    rep = tuple(float(sum(x[i] for x in repairs)) for i in (1, 2, 3))
    rep_length = float(sum(path_length(q) for q, *_ in repairs))
    lengths = np.array([0.0 if p is None else path_length(p) for p in paths])
    has = np.array([p is not None for p in paths], dtype=bool)
    tf_k, en_k, cost_k = (np.where(has & np.isfinite(a), a, 0.0) for a in pieces.per_slice)
    pen = max([max_penetration(p, obstacles) for p in paths if p is not None]
              + [max_penetration(q, obstacles) for q, *_ in repairs] or [0.0])
    plen = float(lengths.sum()) + rep_length
    ref = pieces.reference_path_length
    return CoverageMetrics(
        field_area=float(fpoly.area), obstacle_area=float(fpoly.area) - free_area,
        free_area=free_area, area_covered=area_covered,
        coverage_fraction=area_covered / free_area if free_area > 0 else float("nan"),
        overlap=overlap, time=float(tf_k.sum()) + rep[0], energy=float(en_k.sum()) + rep[1],
        cost=float(cost_k.sum()) + rep[2], repair_time=rep[0], repair_energy=rep[1],
        repair_cost=rep[2], repair_length=rep_length, n_repairs=len(repairs),
        path_length=plen, connector_length=float(sum(path_length(c) for c in connectors)),
        n_turns=len(connectors),
        path_ratio=plen / float(ref) if ref is not None and ref > 0 else float("nan"),
        max_penetration=pen, n_slices=len(paths), n_covered=int(has.sum()),
        slice_area=slice_area,
        cumulative={
            "area": cum_area,
            "coverage_fraction": cum_area / free_area if free_area > 0 else cum_area * np.nan,
            "time": np.cumsum(tf_k), "energy": np.cumsum(en_k), "cost": np.cumsum(cost_k),
            "path_length": np.cumsum(lengths),
        },
        include_connectors=include_connectors, radius=radius, free_region=free,
        covered_region=union, **residue_metrics(free, union),
    )


def plan_metrics(problem, layout, sweeps, joins, repairs=None):
    """The metrics, a stage of a plan (`~pontryagin_cov.coverage.planner`): the coverage metrics of its solved sweeps, its joins and (after
    the repair stage) the repair tour's segments; by cells, with the transfers' totals,
    the coverable area and the walled-off pockets (`_add_cell_metrics`).

    Parameters
    ----------
    problem : CoverageProblem
    layout : Layout
    sweeps : Sweeps
    joins : Joins
    repairs : OptimizeResult, optional
        The repair tour (`~pontryagin_cov.coverage.repair_stage.repair_stage`).

    Returns
    -------
    CoverageMetrics
    """
    from .. import _progress

    _progress.stage("metrics")
    results = sweeps.results
    segments = repairs.segments if repairs is not None else ()
    values = [np.array([float(r[key]) if r.success else np.nan for r in results])
              for key in ("tf", "energy", "cost")]
    pieces = _Pieces(
        paths=sweeps.paths(layout), connectors=[np.asarray(c, float) for c in joins.connectors],
        per_slice=tuple(values),
        repairs=[(s.path, float(s.result.tf), float(s.result.energy), float(s.result.cost))
                 for s in segments],
        reference_path_length=sum(sl.length for sl, r in zip(layout.geometry, results)
                                  if r.success))
    metrics = _measure(problem.field, problem.radius, problem.obstacles, pieces,
                       bool(problem.include_connectors))
    if layout.by_cells:
        _add_cell_metrics(metrics, layout.cells, joins.transfers)
    return metrics


def _add_cell_metrics(metrics, cells, transfers):
    """Transfers into the totals; the coverable area, its covered fraction, the pockets."""
    solved = [tr for tr in transfers.values() if tr.success]
    # the metrics stay the sweeps' (the report's figures); `CoveragePlan.totals` adds these
    for key in ("time", "energy", "cost"):
        metrics["transfer_" + key] = float(sum(tr[key if key != "time" else "tf"]
                                               for tr in solved))
    cov = cells.coverable
    got = 0.0
    if metrics.covered_region is not None:
        got = float(metrics.covered_region.intersection(cov.region).area)
    metrics["coverable_area"] = float(cov.area)
    metrics["coverable_covered"] = got
    metrics["coverable_fraction"] = got / cov.area if cov.area > 0 else float("nan")
    # the free area no footprint from the start reaches, and the walled-off regions
    metrics["pocket_area"] = max(float(cov.free_area - cov.area), 0.0)
    metrics["pockets"] = cells.pockets
    metrics["n_transfers"] = len(transfers)
