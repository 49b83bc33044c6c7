"""Repair passes on a plan by cells: the residue of the coverable area, covered inside the field.

Why
---
A cell's sweeps bend round the small discs inside it (the complete mode's
windows), and a bend opens a thin strip beside the disc that no neighbouring
sweep closes (`~pontryagin_cov.coverage.repair`). A plan by cells has the
same residue, and more at the cells' slanted edges. As in the convex case,
each residue piece is covered by a **repair pass** after the last cell, with
the same policy: passes are added while the coverable fraction is below
``floor`` (0.995 by default), and beyond it within ``budget``.

What differs from `~pontryagin_cov.coverage.repair`
--------------------------------------------------
The field has walls the slice solver does not know (its boundary and holes,
polygons), so every segment of this tour is stated so that it stays inside:

* The residue is the **coverable** area not covered (the walled-off pockets
  are not the tour's to cover), and its pieces are read in the direction of
  the cell that holds most of each.
* A pass is the band's mid-line of `~pontryagin_cov.coverage.repair.pass_lines`
  clipped to the field minus its holes shrunk by ``1e-3 r`` (so its ends are
  never on a wall), its ends moved out of the discs by ``0.05 r``. It runs
  **rest to rest** (a robot cannot turn in a wall, so the transfers start and
  end at rest, as those between cells do), so its free extremal is the
  straight segment itself. Its corridor is ``|x2| <= r`` clipped on each
  side to the clearance of the walls: the least ``|x2|`` of the field's
  boundary and holes inside the rectangle ``[0, L] x [0, +-r]`` of the pass
  frame, attained at a vertex of the polygonal boundary clipped to it, so the
  corridor lies inside the field exactly. The discs within reach are its
  keep-out constraints, and a pass they wall off in that corridor
  (`SliceProblem.blocking_obstacles`) is not posed: it is counted ``blocked``.
* A transfer is `~pontryagin_cov.coverage.transfers.solve_transfer` through
  the free region (straight where the segment lies in it, else through the
  corners of a shortest path in it shrunk by ``r/2``), every leg an exact
  point-to-point problem with the discs as keep-out, as between cells.
* Every segment is checked densely against the boundary, the holes and the
  discs (`~pontryagin_cov.coverage.metrics.penetration`, 4001 points); a
  pass or transfer that leaves the field or enters a hole by more than
  ``1e-9`` is dropped (counted ``failed``) and its piece left to the next tour.

The route
---------
From the last sweep's end state, the next pass (either direction) is the one
of least time per area covered, the time taken as the rest-to-rest optima of
the straight transfer and pass (``(36 (1 - w) L^2 / w)^(1/4)`` each); its
transfer and the pass are solved. Measured against the nearest pass first
(as in the convex tour) on three fields of the size study (radius 0.3 seed 4,
0.4 seeds 0 and 2), both reach the floor; the tour took 26.3, 64.4, 61.3
instead of 29.7, 82.0, 77.8. After a tour the
residue is measured again (a pass clipped at a wall, or one that bent round
a disc, leaves some), up to `~pontryagin_cov.coverage.repair.MAX_ROUNDS` tours.
"""

import math
from typing import NamedTuple

import numpy as np

from .. import _progress
from ..ocp.problem import Circle, SliceProblem
from .repair import (MIN_REPAIR_AREA, WALL_INSET, RepairSegment, clip_segment,
                     pass_lines, tour_result)
from .clock import Clock
from .residue import residue_pieces
from .sweeps import SliceFrame
from .transfers import N_CHECK, Passage, rest_to_rest_time, solve_transfer

__all__ = ["pass_corridor", "cell_passes", "cell_repair_tour", "repair_by_cells"]

#: How far (in coverage radii) a pass end is moved out of a disc.
DISC_INSET = 0.05
#: Boundary or hole penetration above which a repair segment is dropped.
WALL_TOL = 1e-9


def pass_corridor(walls, p, q, radius):
    """The corridor ``(lo, hi)`` of the pass ``p -> q``: ``|x2| <= r`` clipped to the walls.

    Parameters
    ----------
    walls : shapely geometry
        The field's boundary and holes' rings (lines).
    p, q : array_like, shape (2,)
        The pass's ends (field frame).
    radius : float

    Returns
    -------
    (float, float)
        ``lo <= 0 <= hi`` in the pass frame (``x1`` along ``q - p``): on each
        side the least ``|x2|`` of the walls inside ``[0, L] x [0, +-r]``, at
        most ``r``.

    Examples
    --------
    >>> from shapely.geometry import box
    >>> pass_corridor(box(0, 0, 4, 1).boundary, (1, 0.2), (3, 0.2), 0.5)
    (-0.2, 0.5)
    """
    from shapely.geometry import Polygon

    p, q = np.asarray(p, float), np.asarray(q, float)
    d = q - p
    length = float(np.hypot(*d))
    u = d / length
    n = np.array([-u[1], u[0]])
    r = float(radius)
    out = []
    for sign in (-1.0, 1.0):
        rect = Polygon([p, q, q + sign * r * n, p + sign * r * n])
        hit = walls.intersection(rect)
        pts = [np.asarray(g.coords) for g in getattr(hit, "geoms", [hit])
               if not g.is_empty and g.geom_type in ("LineString", "Point", "LinearRing")]
        clear = r
        if pts:
            xy = np.vstack(pts) - p
            clear = min(r, float(np.min(np.abs(xy @ n))))
        out.append(sign * clear)
    return out[0], out[1]


def _out_of_discs(p, q, obstacles, margin):
    """The segment with each end inside a disc (or within ``margin`` of it) moved along
    it out of the disc; None when nothing is left."""
    d = q - p
    length = float(np.hypot(*d))
    if length == 0.0:
        return None
    u = d / length
    lo, hi = 0.0, length
    for o in obstacles:
        c = np.array([o.x, o.y]) - p
        s0 = float(np.dot(c, u))
        h2 = (o.r + margin) ** 2 - (float(np.dot(c, c)) - s0 * s0)
        if h2 <= 0.0:
            continue
        e0, e1 = s0 - math.sqrt(h2), s0 + math.sqrt(h2)
        if e0 <= lo < e1:
            lo = e1
        if e0 < hi <= e1:
            hi = e0
    if hi <= lo:
        return None
    return p + lo * u, p + hi * u


#: Passes shorter than this many coverage radii are dropped (`cell_passes`).
MIN_PASS_RADII = 0.01


def cell_passes(residue, radius, directions, inner, obstacles, min_area=MIN_REPAIR_AREA):
    """``[(piece index, area, p, q)]``: the passes of every residue piece above ``min_area``.

    Parameters
    ----------
    residue : shapely geometry
        The coverable area not covered.
    radius : float
    directions : callable
        ``directions(piece)`` -> the pass direction (radians) of a piece.
    inner : shapely geometry
        The field minus its holes shrunk by ``WALL_INSET r``: passes are clipped to it.
    obstacles : sequence of Circle
    min_area : float

    Returns
    -------
    list of (int, float, ndarray, ndarray)
        The piece's area is shared by its passes.
    """
    r = float(radius)
    min_length = MIN_PASS_RADII * r
    out = []
    for i, piece in enumerate(residue_pieces(residue, min_area)):
        lines = []
        for p, q in pass_lines(piece, r, directions(piece)):
            for a, b in clip_segment(inner, p, q):
                pq = _out_of_discs(a, b, obstacles, DISC_INSET * r)
                if pq is not None and float(np.hypot(*(pq[1] - pq[0]))) >= min_length:
                    lines.append(pq)
        for p, q in lines:
            out.append((i, piece.area / len(lines), p, q))
    return out


def _pass_problem(p, q, w, radius, obstacles, walls):
    """The rest-to-rest pass ``p -> q`` (field frame): its frame and `SliceProblem`."""
    d = np.asarray(q, float) - np.asarray(p, float)
    length = float(np.hypot(*d))
    frame = SliceFrame(origin=np.asarray(p, float), angle=math.atan2(d[1], d[0]))
    corridor = pass_corridor(walls, p, q, radius)
    local = []
    for o in obstacles:
        c = frame.to_local([[o.x], [o.y]])[:, 0]
        if (-o.r < c[0] < length + o.r and c[1] - o.r < corridor[1]
                and c[1] + o.r > corridor[0]):
            local.append(Circle(float(c[0]), float(c[1]), o.r))
    return frame, SliceProblem([0.0, 0.0, 0.0, 0.0], [length, 0.0, 0.0, 0.0], w,
                               corridor=corridor, obstacles=local)


def _estimate(here, a, b, w):
    """Rest-to-rest times of the straight moves ``here -> a`` and ``a -> b`` (the tour's score)."""
    return (rest_to_rest_time(float(np.hypot(*(a - here))), w)
            + rest_to_rest_time(float(np.hypot(*(b - a))), w))


def _next_pass(here, todo, w):
    """``(j, a, b)``: the pass of ``todo`` (either direction, ``a`` its start) of least time
    per area covered, the time `_estimate`'s, every candidate scored at once (numpy: the
    tour's ranking was a Python loop over all of them at every step)."""
    ends = np.array([(p, q) for _, _, p, q in todo], dtype=float)      # (n, 2, 2)
    a = ends.reshape(-1, 2)                                              # p0, q0, p1, q1, ...
    b = ends[:, ::-1].reshape(-1, 2)                                     # q0, p0, q1, p1, ...
    area = np.repeat([float(t[1]) for t in todo], 2)
    score = (rest_to_rest_time(np.hypot(*(a - here).T), w)
             + rest_to_rest_time(np.hypot(*(b - a).T), w)) / area
    k = int(np.argmin(score))                                            # the first least
    return k // 2, a[k], b[k]


def _dense(frame, res):
    t = np.linspace(0.0, float(res.tf), N_CHECK)
    return frame.to_field(np.asarray(res.sol(t), dtype=float)[:2])


class _Where(NamedTuple):
    """Where a tour by cells goes: ``region`` (the free region the transfers are routed
    through), ``inner`` (the field minus its holes, shrunk by ``WALL_INSET r``), ``walls``
    (the field's boundary) and ``directions`` (``directions(piece)`` -> the pass
    direction of a residue piece, radians)."""

    region: object
    inner: object
    walls: object
    directions: object


class _Context(NamedTuple):
    """The plan's problem, the slice solver and where the tour goes (`_Where`)."""

    problem: object
    solver: object
    where: _Where


def cell_repair_tour(problem, spec, solver, where):
    """The repair tour of a plan by cells (see the module notes).

    Parameters
    ----------
    problem : CoverageProblem
        The plan's problem (radius, discs, time weight; its field for the dense
        check of the boundary and holes).
    spec : TourSpec
        The start, the residue of the coverable area, the coverable area (the
        ``floor`` is a fraction of it) and the limits
        (`~pontryagin_cov.coverage.repair.TourSpec`; ``budget`` a time).
    solver : SliceSolver
        The slice solver of every segment.
    where : _Where
        The free region, the inset field, the walls and the pass directions.

    Returns
    -------
    OptimizeResult
        As `~pontryagin_cov.coverage.repair.plan_repairs`, with ``penetration``
        (the worst of the kept segments, ``{'boundary', 'holes', 'discs'}``).
    """
    ctx = _Context(problem, solver, where)
    clock = Clock(tuple(problem.moving_obstacles), float(spec.start_time))
    state = np.asarray(spec.start, dtype=float)
    segments, failed, over, spent, rounds, blocked = [], 0, 0, 0.0, 0, 0
    worst = {"boundary": 0.0, "holes": 0.0, "discs": 0.0}
    notes = []
    residue = spec.residue_of([])
    for n_round in range(spec.max_rounds):
        todo = cell_passes(residue, problem.radius, where.directions, where.inner,
                           problem.obstacles, spec.min_area)
        if not todo:
            break
        rounds = n_round + 1
        left = float(residue.area)
        added, n_todo = 0, len(todo)
        while todo:
            _progress.stage("repair", n_todo - len(todo), n_todo)
            here = state[:2]
            j, a, b = _next_pass(here, todo, problem.w)
            piece, area = todo.pop(j)[:2]
            below_floor = spec.floor is not None and 1.0 - left / spec.area < spec.floor
            estimate = _estimate(here, a, b, problem.w)
            if spec.budget is not None and spent + estimate > spec.budget and not below_floor:
                over += 1
                continue
            got = _serve(ctx, state, (a, b, piece), n_round, clock.later(spent))
            if isinstance(got, str):
                blocked += got == "blocked"
                failed += got != "blocked"
                if got != "blocked":
                    notes.append(got)
                continue
            new, pen = got
            for key in worst:
                worst[key] = max(worst[key], pen[key])
            spent += sum(float(seg.result.tf) for seg in new)
            segments.extend(new)
            frame, pp = new[-1].frame, new[-1].problem
            left -= area
            state = frame.state_to_field(pp.xf)[:, 0]
            added += 1
        _progress.stage("repair", n_todo, n_todo)
        if not added:
            break
        residue = spec.residue_of([s.path for s in segments])
    return tour_result(segments, rounds, over,
                       (failed, "a segment was not solved or left the field"),
                       (blocked, "walled off by discs in the pass corridor"), budget=spec.budget,
                       floor=spec.floor, penetration=worst, notes=notes,
                       residue_area=float(residue.area),
                       coverage=1.0 - float(residue.area) / spec.area)


def _serve(ctx, state, pass_ends, n_round, clock):
    """The transfer from ``state`` to the rest state at ``a`` and the pass ``a -> b``
    (``pass_ends = (a, b, piece)``), solved and densely checked from the ``clock``'s
    time: ``(segments, penetration)``, or ``'blocked'``, or a note of what failed."""
    from .metrics import penetration

    a, b, piece = pass_ends
    p, solver = ctx.problem, ctx.solver
    frame, pp = _pass_problem(a, b, p.w, p.radius, p.obstacles, ctx.where.walls)
    if pp.blocking_obstacles():
        return "blocked"
    worst = {"boundary": 0.0, "holes": 0.0, "discs": 0.0}
    legs = []
    if float(np.hypot(*(a - state[:2]))) > 1e-9 or np.any(state[2:]):
        tr = solve_transfer(state, np.concatenate([a, [0.0, 0.0]]), p.w, p.obstacles, solver,
                            Passage(ctx.where.region, (), 0.5 * p.radius, p.field,
                                    clock=clock if clock.moving else None))
        if not tr.success:
            return f"transfer to piece {piece}: {tr.message}"
        if max(tr.penetration["boundary"], tr.penetration["holes"]) > WALL_TOL:
            return (f"transfer to piece {piece} leaves the field by "
                    f"{max(tr.penetration['boundary'], tr.penetration['holes']):.3g}")
        worst = dict(tr.penetration)
        legs = tr.legs
        clock = clock.later(tr.tf)
    p_res = clock.in_frame(frame).bind(solver)(pp)
    if not p_res.success:
        return f"pass of piece {piece}: status {p_res.status}: {p_res.message}"
    pen = penetration(p.field, p.obstacles, _dense(frame, p_res))
    if max(pen["boundary"], pen["holes"]) > WALL_TOL:
        return (f"pass of piece {piece} leaves the field by "
                f"{max(pen['boundary'], pen['holes']):.3g}")
    out = [RepairSegment(kind="transfer", frame=leg["frame"], problem=leg["problem"],
                         result=leg["result"], piece=piece, round=n_round,
                         path=leg["frame"].to_field(np.asarray(leg["result"].x, float)[:2]))
           for leg in legs]
    out.append(RepairSegment(kind="pass", frame=frame, problem=pp, result=p_res, piece=piece,
                             round=n_round, path=frame.to_field(np.asarray(p_res.x, float)[:2])))
    return out, {key: max(worst[key], pen[key]) for key in pen}


def repair_by_cells(problem, layout, start, metrics, solver, start_time=0.0):
    """The repair tour of a solved plan by cells (the pipeline's repair stage).

    Parameters
    ----------
    problem : CoverageProblem
        The plan's problem (its ``repair_floor`` and ``repair_budget``).
    layout : CellLayout
    start : ndarray, shape (4,)
        The last solved sweep's end state (field frame), where the tour starts.
    metrics : CoverageMetrics
        The sweeps' metrics (covered region, time).
    solver : SliceSolver
        The slice solver of every segment (the exact extremal only).
    start_time : float
        The absolute time the tour starts at (with moving discs:
        `~pontryagin_cov.coverage.repair.TourSpec.start_time`).

    Returns
    -------
    OptimizeResult
        As `cell_repair_tour`.
    """
    import shapely

    from .metrics import swath
    from .repair import TourSpec, tour_limits

    r = problem.radius
    target = layout.coverable.region
    covered = metrics.covered_region

    def residue_of(paths):
        union = covered
        if paths:
            union = shapely.union_all(([covered] if covered is not None else [])
                                      + [swath(q, r) for q in paths])
        return target if union is None else target.difference(union)

    cells = [(layout.decomposition.cells[c["cell"]], float(c["theta"])) for c in layout.cells]
    theta0 = float(layout.decomposition.theta)

    def directions(piece):
        best = max(cells, key=lambda ct: ct[0].intersection(piece).area, default=None)
        return theta0 if best is None or best[0].intersection(piece).area <= 0 else best[1]

    where = _Where(layout.free.region, layout.free.field.buffer(-WALL_INSET * r),
                   problem.field.polygon().boundary, directions)
    spec = TourSpec(start, residue_of, float(layout.coverable.area),
                    **tour_limits(problem, metrics), start_time=float(start_time))
    return cell_repair_tour(problem, spec, solver, where)
