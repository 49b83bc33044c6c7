"""The turns between the pieces of a plan, each its own constrained optimal-control problem.

A turn joins the end state of one piece (a sweep, or any later kind of piece)
to the start state of the next: the same double integrator and running cost
``w + (1 - w)|u|^2``, a free final time, and the state constraints

* the **headland**: the field grown by ``h`` beyond each edge (the half-planes
  ``n_j . (p - v_j) <= h`` of the edges, ``n_j`` the outward normal);
  ``h = 0`` keeps the turn inside the field, ``h = inf`` drops the headland;
* the discs, as keep-out regions.

Each turn is stated in a frame of its own (`TurnFrame`): the origin at the
first piece's end, ``x2`` along the outward normal of the field edge it ends
on, ``x1`` along that edge, pointing towards the next piece's start (the frame
may be a reflection: the dynamics and the cost do not change under one). The
headland of that edge is then the one-sided corridor ``x2 <= h``; an edge
parallel to it bounds ``x2`` from below, an edge perpendicular to it bounds
``x1``, and an edge at another angle is a half-plane of the `SliceProblem`
(``halfplanes``), added where the solution would cross it (a slanted edge
near a corner). The slice solver
(`~pontryagin_cov.ocp.indirect.solve_indirect`) solves the exact extremal,
multi-arc where a constraint is active: between two sweeps that end at speed
``v`` the turn touches the headland's edge and runs along it (a boundary arc
of the second-order constraint ``x2 <= h``, enclosed by two touch points)
when ``h`` is below the free turn's reach.

On a field planned by cells (not convex, or with holes: `TurnRegion`) the
region is the exterior grown by ``h``, out of the holes (width 0 there); a
sweep may end on a cut between two cells, and its turn may use the next
cell's free space. The frame's ``x2`` is then the end velocity's direction,
and the turn is constrained by the half-planes of the boundary edges it would
cross, each holding both of its ends (a convex part of the region); a turn
that would need an edge whose half-plane does not hold both ends fails and
says so.

With ``h = 0`` a piece that ends on the field edge moving outwards has no
feasible turn: the sweeps then end at rest (`plan_coverage` sets
``boundary_speed = 0``), and the turn is a rest-to-rest move inside the field.
"""

import math
from typing import NamedTuple, Optional

import numpy as np

from .. import _progress
from ..exceptions import CONSTRAINT_VIOLATED
from ..ocp.problem import Circle, SliceProblem
from ..ocp.results import SliceResult, prefixed_attempts
from ..ocp.verify import infeasible_result
from .metrics import path_length
from ..ocp.routes import segment_distances as _segment_distance

__all__ = ["TurnFrame", "TurnRegion", "TurnSpace", "turn_space", "turn_problem", "solve_turn",
           "plan_turns", "optimal_turns",
           "totals_of_turns", "headland_excess"]

#: Accepted excess of a turn over the headland (a distance).
HEADLAND_TOL = 1e-6


class TurnFrame:
    """An orthonormal frame of one turn: ``field point = origin + R @ local point``.

    Parameters
    ----------
    origin : array_like, shape (2,)
    R : array_like, shape (2, 2)
        Orthonormal columns ``e1, e2`` (the ``x1`` and ``x2`` axes in the field
        frame); ``det R = -1`` (a reflection) is allowed.
    """

    def __init__(self, origin, R):
        self.origin = np.asarray(origin, dtype=float).reshape(2)
        self.R = np.asarray(R, dtype=float).reshape(2, 2)

    def to_local(self, xy):
        """Field points (2, m) to turn coordinates (2, m)."""
        return self.R.T @ (np.asarray(xy, dtype=float).reshape(2, -1) - self.origin[:, None])

    def to_field(self, q):
        """Turn points (2, m) to field coordinates (2, m)."""
        return self.R @ np.asarray(q, dtype=float).reshape(2, -1) + self.origin[:, None]

    def vector_to_field(self, v):
        """Turn-frame vectors (velocities, controls) (2, m) to the field frame."""
        return self.R @ np.asarray(v, dtype=float).reshape(2, -1)

    def state_to_field(self, x):
        """Turn states (4, m) to field states (4, m)."""
        x = np.asarray(x, dtype=float).reshape(4, -1)
        return np.vstack([self.to_field(x[:2]), self.vector_to_field(x[2:])])

    def state_to_local(self, x):
        """Field states (4, m) to turn states (4, m)."""
        x = np.asarray(x, dtype=float).reshape(4, -1)
        return np.vstack([self.to_local(x[:2]), self.R.T @ x[2:]])


def _outward(field):
    """Outward unit normals (n, 2) of the field's edges and their first vertices (n, 2)."""
    return _ring_normals(np.asarray(field.vertices, dtype=float))


def _ring_normals(ring):
    """Unit normals to the right of each edge of a ring (n, 2), and its first vertices (n, 2):
    outward for a counter-clockwise exterior, into the hole for a clockwise hole."""
    e = np.roll(ring, -1, axis=0) - ring
    L = np.hypot(e[:, 0], e[:, 1])
    return np.column_stack([e[:, 1] / L, -e[:, 0] / L]), ring


class TurnRegion:
    """Where a turn may go: the field grown by the headland, out of its holes.

    Each boundary edge ``j`` (the exterior's, counter-clockwise, and each
    hole's, clockwise) is the half-plane ``n_j . (p - v_j) <= h_j`` with its
    normal ``n_j`` pointing out of the free region: ``h_j`` is the headland
    width ``h`` on the exterior and 0 on a hole (a turn never enters a hole).
    On a convex field without holes the region is the intersection of these
    half-planes; otherwise it is the polygon ``exact`` (the exterior grown by
    ``h`` with mitred corners, minus the holes), and a turn is constrained by
    the half-planes of the edges it would cross, each containing both of the
    turn's ends (a convex part of the region around the turn).

    Parameters
    ----------
    field : Field
    headland : float
        Width ``h >= 0`` beyond the exterior's edges (``inf``: no headland there).
    """

    def __init__(self, field, headland):
        self.field = field
        self.headland = float(headland)
        rings = [np.asarray(field.vertices, dtype=float)] + [np.asarray(h, dtype=float)
                                                             for h in field.holes]
        normals, points, widths, ends, prev, nxt = [], [], [], [], [], []
        for k, ring in enumerate(rings):
            n, v = _ring_normals(ring)
            keep = slice(None) if k or math.isfinite(headland) else slice(0, 0)
            o, m = sum(len(x) for x in normals), len(n[keep])
            normals.append(n[keep])
            points.append(v[keep])
            ends.append(np.roll(ring, -1, axis=0)[keep])
            widths.append(np.full(m, headland if k == 0 else 0.0))
            prev += [o + (i - 1) % m for i in range(m)]
            nxt += [o + (i + 1) % m for i in range(m)]
        #: the edges before and after each edge on its ring
        self.neighbours = list(zip(prev, nxt))
        self.normals = np.vstack(normals) if normals else np.zeros((0, 2))
        self.points = np.vstack(points)
        self.ends = np.vstack(ends)
        self.widths = np.concatenate(widths)
        self.convex = bool(field.convex)
        self.exact = None
        if not self.convex:
            from shapely.geometry import Polygon

            region = self.polygon()
            self.exact = (("region", region) if region is not None
                          else ("holes", [Polygon(h) for h in field.holes]))

    def polygon(self):
        """The region as a shapely polygon: the exterior grown by the headland with
        mitred corners, minus the holes (None when the headland is unbounded)."""
        from shapely.geometry import Polygon

        if not math.isfinite(self.headland):
            return None
        outer = Polygon(np.asarray(self.field.vertices, dtype=float))
        if self.headland > 0:
            outer = outer.buffer(self.headland, join_style="mitre", mitre_limit=1e6)
        for h in self.field.holes:
            outer = outer.difference(Polygon(np.asarray(h, dtype=float)))
        return outer

    def __len__(self):
        return len(self.widths)

    def edge_excess(self, xy):
        """``n_j . (p - v_j) - h_j`` maximised over the points, per edge (m,)."""
        xy = np.asarray(xy, dtype=float).reshape(2, -1)
        if not len(self):
            return np.zeros(0)
        return (np.max(self.normals @ xy - np.sum(self.normals * self.points, axis=1)[:, None],
                       axis=1) - self.widths)

    def excess(self, xy):
        """How far the points go out of the region (<= 0 inside; ``-inf`` when unbounded)."""
        xy = np.asarray(xy, dtype=float).reshape(2, -1)
        if self.exact is None:
            return float(np.max(self.edge_excess(xy))) if len(self) else -math.inf
        import shapely

        kind, geom = self.exact
        if kind == "holes":
            if not geom:
                return -math.inf
            inside = np.zeros(xy.shape[1], dtype=bool)
            depth = np.zeros(xy.shape[1])
            for h in geom:
                isin = shapely.contains_xy(h, xy[0], xy[1])
                d = shapely.distance(h.exterior, shapely.points(xy.T))
                depth = np.where(isin, np.maximum(depth, d), depth)
                inside |= isin
            return float(np.max(depth)) if inside.any() else 0.0
        pts = shapely.points(xy.T)
        d = shapely.distance(geom.boundary, pts)
        out = ~shapely.covers(geom, pts)
        return float(np.max(np.where(out, d, -d)))

    def contains_ends(self, j, xa, xb, tol=1e-12):
        """Whether edge ``j``'s half-plane holds both end positions."""
        c = float(self.normals[j] @ self.points[j]) + self.widths[j]
        scale = max(1.0, float(np.max(np.abs(self.points))))
        return all(float(self.normals[j] @ p[:2]) <= c + tol * scale for p in (xa, xb))

    def crossed(self, xy, xa, xb):
        """The edges whose half-planes a path ``xy`` (2, m) crosses where it leaves the region.

        Convex: every edge with a positive excess. Otherwise each point out of
        the region is laid to the edge nearest to it among those it lies
        beyond, preferring edges whose half-plane holds both ends.
        """
        xy = np.asarray(xy, dtype=float).reshape(2, -1)
        if not len(self):
            return []
        if self.exact is None:
            return [int(j) for j in np.flatnonzero(self.edge_excess(xy) > 0.0)]
        import shapely

        kind, geom = self.exact
        pts = shapely.points(xy.T)
        if kind == "holes":
            out = np.zeros(xy.shape[1], dtype=bool)
            for h in geom:
                out |= shapely.contains_xy(h, xy[0], xy[1])
        else:
            out = ~shapely.covers(geom, pts)
        if not out.any():
            return []
        q = xy[:, out]
        beyond = (self.normals @ q - np.sum(self.normals * self.points, axis=1)[:, None]
                  - self.widths[:, None]) > 0.0            # (m, k)
        dist = _segment_distance(self.points, self.ends, q)  # (m, k)
        ok = np.array([self.contains_ends(j, xa, xb) for j in range(len(self))])
        found = set()
        for i in range(q.shape[1]):
            cand = np.flatnonzero(beyond[:, i])
            if not cand.size:
                continue
            good = cand[ok[cand]]
            pool = good if good.size else cand
            found.add(int(pool[np.argmin(dist[pool, i])]))
        return sorted(found)


def _region(field, headland):
    """``field`` as a `TurnRegion` (a region is passed through)."""
    return field if isinstance(field, TurnRegion) else TurnRegion(field, headland)


class TurnSpace(NamedTuple):
    """What the turns of a plan share (`turn_space`).

    Attributes
    ----------
    w : float
        Time weight of the running cost.
    region : TurnRegion
        Where a turn may go: the field grown by the headland, out of its holes.
    obstacles : tuple of Circle
        The plan's discs (field frame).
    options : dict
        Keyword options of `~pontryagin_cov.ocp.indirect.solve_indirect`.
    moving : tuple of Circle
        The plan's moving discs (field frame, `~pontryagin_cov.coverage.clock`):
        every turn avoids them all, where they are from its start time.
    t0 : float
        The absolute time the turn starts at (moving discs only).
    """

    w: float
    region: TurnRegion
    obstacles: tuple = ()
    options: Optional[dict] = None
    moving: tuple = ()
    t0: float = 0.0


def turn_space(field, w, obstacles=(), headland=math.inf, options=None):
    """The `TurnSpace` of a field.

    Parameters
    ----------
    field : Field or TurnRegion
        The field (grown by ``headland``), or a region (passed through).
    w : float
        Time weight of the running cost.
    obstacles : sequence of Circle
        The plan's discs (field frame).
    headland : float
        Width ``h >= 0`` beyond the field edges (``inf``: no headland).
    options : dict, optional
        Keyword options of `~pontryagin_cov.ocp.indirect.solve_indirect`.
    """
    return TurnSpace(float(w), _region(field, headland), tuple(obstacles), dict(options or {}))


def headland_excess(field, headland, xy):
    """How far the points ``xy`` go beyond the headland of width ``headland``: on a convex
    field the largest ``n_j . (p - v_j) - h`` over the edges (<= 0 inside; ``-inf`` for an
    unbounded headland); otherwise the distance out of the `TurnRegion` (negative inside).

    Parameters
    ----------
    field : Field or TurnRegion
    headland : float
        Width ``h`` beyond the edges.
    xy : array_like, shape (2, m)
        Field points.
    """
    return _region(field, headland).excess(xy)


def _edge_of(normals, points, xa):
    """The field edge a piece ends on: among the edges through its end point, the
    one its velocity leaves most steeply; else the nearest edge."""
    d = np.sum(normals * (xa[:2] - points), axis=1)  # <= 0 inside
    scale = max(float(np.ptp(points, axis=0).max()), 1.0)
    on = np.flatnonzero(np.abs(d) <= 1e-9 * scale)
    if on.size:
        return int(on[np.argmax(normals[on] @ xa[2:])])
    return int(np.argmax(d))


def turn_frame(field, xa, xb):
    """The `TurnFrame` of a turn from field state ``xa`` to ``xb`` (see the module notes).

    On a convex field ``x2`` is the outward normal of the edge the first piece
    ends on. Elsewhere (a field planned by cells, where a sweep may end on a
    cut between two cells) ``x2`` is the direction of the end velocity (at
    rest: square to the chord ``xb - xa``); ``x1`` points towards ``xb``.
    """
    xa = np.asarray(xa, dtype=float)
    xb = np.asarray(xb, dtype=float)
    f = field.field if isinstance(field, TurnRegion) else field
    if f.convex:
        normals, points = _outward(f)
        n = normals[_edge_of(normals, points, xa)]
    else:
        speed = float(np.hypot(*xa[2:]))
        chord = xb[:2] - xa[:2]
        if speed > 0:
            n = xa[2:] / speed
        elif np.any(chord):
            c = chord / float(np.hypot(*chord))
            n = np.array([-c[1], c[0]])
        else:
            n = np.array([0.0, 1.0])
    e = np.array([n[1], -n[0]])
    if float(e @ (xb[:2] - xa[:2])) < 0:
        e = -e
    return TurnFrame(xa[:2], np.column_stack([e, n]))


def turn_problem(xa, xb, space, discs=None, edges=None):
    """The turn from field state ``xa`` to ``xb`` as a `SliceProblem` in its own frame.

    Parameters
    ----------
    xa, xb : array_like, shape (4,)
        End state of one piece and start state of the next (field frame).
    space : TurnSpace
        The time weight, the region the turn may use and the plan's discs.
    discs : sequence of int, optional
        Which obstacles are constraints (default: all).
    edges : sequence of int, optional
        Which boundary edges of the `TurnRegion` are constraints (default:
        all). An edge parallel or perpendicular to the frame's axes is a
        bound of ``x2`` (``corridor``) or ``x1`` (``x1_bounds``); one at
        another angle is one of the problem's ``halfplanes``.

    Returns
    -------
    frame : TurnFrame
    problem : SliceProblem
    free_edges : list of int
        Edges that are not constraints of ``problem`` (not among ``edges``):
        measured after the solve.
    """
    xa = np.asarray(xa, dtype=float)
    xb = np.asarray(xb, dtype=float)
    region, obstacles = space.region, space.obstacles
    frame = turn_frame(region, xa, xb)
    bounds = {0: [None, None], 1: [None, None]}
    halfplanes = []
    free_edges = []
    for j in range(len(region)):
        nj, vj, hj = region.normals[j], region.points[j], region.widths[j]
        if edges is not None and j not in edges:
            free_edges.append(j)
            continue
        m = frame.R.T @ nj            # the edge's normal in the turn frame
        c = hj + float(nj @ (vj - frame.origin))   # m . q <= c
        axis = int(np.argmax(np.abs(m)))
        if abs(abs(m[axis]) - 1.0) > 1e-12:
            halfplanes.append((-float(m[0]), -float(m[1]), -c))
            continue
        lo, hi = bounds[axis]
        if m[axis] > 0:
            bounds[axis][1] = c if hi is None else min(hi, c)
        else:
            bounds[axis][0] = -c if lo is None else max(lo, -c)
    circles = []
    for i in (range(len(obstacles)) if discs is None else discs):
        ob = obstacles[i]
        cx, cy = frame.to_local([ob.x, ob.y])[:, 0]
        circles.append(Circle(float(cx), float(cy), ob.r))

    def pair(b):
        return None if b == [None, None] else tuple(b)

    if space.moving:
        from .clock import Clock

        circles += Clock(space.moving, space.t0, frame).local_discs()
    problem = SliceProblem(frame.state_to_local(xa)[:, 0], frame.state_to_local(xb)[:, 0],
                           space.w, corridor=pair(bounds[1]), x1_bounds=pair(bounds[0]),
                           obstacles=circles, halfplanes=halfplanes, t0=space.t0)
    return frame, problem, free_edges


def _near_discs(obstacles, xa, xb, w):
    """The discs the free turn comes near: within the larger of the turn's chord and
    its reach beyond it (a seed of the keep-out set; `solve_turn` adds any other
    disc the solution enters)."""
    from ..ocp.guess import FreeExtremal

    if not obstacles:
        return []
    free = FreeExtremal(xa, xb, w)
    xy = free(np.linspace(0.0, free.tf, 201))[:2]
    chord = float(np.hypot(*(xb[:2] - xa[:2])))
    reach = float(np.max(np.hypot(xy[0] - xa[0], xy[1] - xa[1])))
    margin = max(chord, reach, 1e-3)
    out = []
    for i in _in_reach(obstacles, xy, margin):
        ob = obstacles[i]
        if float(np.min(np.hypot(xy[0] - ob.x, xy[1] - ob.y))) - ob.r < margin:
            out.append(i)
    return out


def _in_reach(obstacles, xy, margin):
    """The discs that may come within ``margin`` of the points ``xy`` (2, m): those whose
    centre lies within ``r + margin`` of the points' bounding box (the others cannot), in
    order; an exact pre-filter of the distance tests."""
    if not obstacles:
        return []
    lo, hi = xy.min(axis=1), xy.max(axis=1)
    c = np.array([[o.x, o.y, o.r] for o in obstacles])
    reach = c[:, 2] + margin
    near = ((c[:, 0] >= lo[0] - reach) & (c[:, 0] <= hi[0] + reach)
            & (c[:, 1] >= lo[1] - reach) & (c[:, 1] <= hi[1] + reach))
    return [int(i) for i in np.flatnonzero(near)]


def _near_edges(region, xa, xb, w):
    """The boundary edges whose half-plane the free turn comes near (within the larger
    of its chord and its reach): the edges a turn is first solved with (`solve_turn`
    adds any other edge the solution crosses). Off a convex field only the edges
    whose half-plane holds both ends, and whose segment the free turn comes near."""
    from ..ocp.guess import FreeExtremal

    if not len(region):
        return []
    free = FreeExtremal(xa, xb, w)
    xy = np.column_stack([free(np.linspace(0.0, free.tf, 201))[:2], xa[:2], xb[:2]])
    chord = float(np.hypot(*(xb[:2] - xa[:2])))
    reach = float(np.max(np.hypot(xy[0] - xa[0], xy[1] - xa[1])))
    margin = max(chord, reach, 1e-3)
    d = region.edge_excess(xy)   # <= 0 inside the headland
    near = np.flatnonzero(d > -margin)
    if region.convex:
        return [int(j) for j in near]
    dist = _segment_distance(region.points, region.ends, xy).min(axis=1)
    return [int(j) for j in near
            if dist[j] < margin + region.widths[j] and region.contains_ends(j, xa, xb)]


def _same_problem(a, b, tol=1e-12):
    """Whether two turn problems have the same data (to ``tol``, absolute)."""
    def close(u, v):
        if u is None or v is None:
            return u is v
        return all((p is None and q is None) or (p is not None and q is not None
                                                 and abs(p - q) <= tol)
                   for p, q in zip(u, v))
    return (a.w == b.w and np.allclose(a.x0, b.x0, rtol=0, atol=tol)
            and np.allclose(a.xf, b.xf, rtol=0, atol=tol)
            and close(a.corridor, b.corridor) and close(a.x1_bounds, b.x1_bounds)
            and len(a.obstacles) == len(b.obstacles)
            and all(close((p.x, p.y, p.r), (q.x, q.y, q.r))
                    for p, q in zip(a.obstacles, b.obstacles))
            and len(a.halfplanes) == len(b.halfplanes)
            and all(close(p, q) for p, q in zip(a.halfplanes, b.halfplanes)))


def solve_turn(xa, xb, space, guess=None, solved=None, corner=True):
    """One turn, solved exactly by `~pontryagin_cov.ocp.indirect.solve_indirect`.

    Parameters
    ----------
    xa, xb : array_like, shape (4,)
        As for `turn_problem`.
    space : TurnSpace
        The time weight, the region, the discs and the solver's options.
    guess : SliceResult, optional
        A solved turn of the same shape in its own frame (the previous turn):
        it seeds the constrained solve, which verifies it like any seed.
    solved : list of SliceResult, optional
        Turns solved before (`plan_turns`): a turn whose problem has the same
        data to 1e-12 takes that solution instead of solving it again (on a
        rectangle the turns between sweeps are one problem in their frames).
    corner : bool
        Whether a turn that needs an edge whose half-plane does not hold both
        ends may be solved as two legs round the corner (`_around_corner`).

    Returns
    -------
    SliceResult
        In the turn's frame, with ``frame`` (`TurnFrame`), ``problem``,
        ``headland``, ``free_edges``, ``headland_excess`` (how far the path
        goes out of the region, <= 0 inside), ``discs`` (the obstacles that
        were constraints) and ``edges`` (the boundary edges whose half-planes
        were). The first solve takes the discs and the edges the free turn
        comes near; a solution that enters another disc, or leaves the region
        across another edge, is solved again with it (at most four times); a
        solution still out of the region then fails with status 2
        (`CONSTRAINT_VIOLATED`). A turn whose region needs an edge whose
        half-plane does not hold both ends (off a convex field: the two ends
        on either side of a corner of the boundary, such as a hole's tip) is
        solved as two legs through a waypoint off that corner
        (`_around_corner`); the result then has ``legs``, and fails with
        status 2 if they do.
    """
    xa = np.asarray(xa, dtype=float)
    xb = np.asarray(xb, dtype=float)
    region = space.region
    discs = _near_discs(space.obstacles, xa, xb, space.w)
    edges = _near_edges(region, xa, xb, space.w)
    if region.convex:
        # an edge at another angle than the frame's axes is a half-plane of its own,
        # added only where the solution crosses it: a turn away from the corners
        # stays one problem with its neighbours' (`plan_turns` reuses it)
        m = np.abs(region.normals @ turn_frame(region, xa, xb).R)
        edges = [j for j in edges if abs(float(m[j].max()) - 1.0) <= 1e-12]
    got = _solve_constrained(xa, xb, space, (discs, edges), (guess, solved))
    if got[0] is None:
        return got[1]
    res, frame, free_edges, (discs, edges), unposed = got
    res.update(frame=frame, headland=region.headland, free_edges=free_edges,
               discs=list(discs), edges=list(edges))
    excess = (region.excess(frame.to_field(res.sol(_dense(res))[:2]))
              if res.get("sol") is not None and np.isfinite(res.tf) and res.tf > 0
              else math.nan)
    res["headland_excess"] = excess
    if res.success and excess > HEADLAND_TOL:
        return _out_of_region(res, (xa, xb), space, (edges, unposed), corner)
    return res


def _solve_constrained(xa, xb, space, constraints, seeds):
    """The turn solved with the discs and edges ``constraints``, each disc it enters and
    each edge it crosses added and the turn solved again (at most five solves):
    ``(result, frame, free_edges, (discs, edges), unposed)``, or ``(None, failed result)``
    for a turn that cannot be posed."""
    from ..ocp.indirect import solve_indirect  # SymPy only when a turn is solved

    (discs, edges), (guess, solved) = constraints, seeds
    region, obstacles = space.region, space.obstacles
    unposed = []
    for _ in range(5):
        try:
            frame, problem, free_edges = turn_problem(xa, xb, space, discs, edges)
        except ValueError as exc:   # an end on a constraint's boundary, moving out of it
            return None, _unposed(exc, (xa, xb), region, (discs, edges))
        # a turn among moving discs is a problem of its own time: never reused
        same = None if space.moving else next(
            (r for r in solved or () if _same_problem(r["problem"], problem)), None)
        if same is not None:
            res = SliceResult(same)   # the same problem's solution, its own record
            res["reused"] = True
        else:
            if guess is not None and not (
                    np.allclose(guess["problem"].x0, problem.x0, atol=1e-6)
                    and np.allclose(guess["problem"].xf, problem.xf, atol=1e-6)):
                guess = None
            res = solve_indirect(problem, guess=guess, **(space.options or {}))
            res["reused"] = False
        res["problem"] = problem
        if not res.success:
            break
        xy = frame.to_field(res.sol(_dense(res))[:2])
        missing = [i for i in _in_reach(obstacles, xy, 0.0) if i not in discs and float(
            np.min(np.hypot(xy[0] - obstacles[i].x, xy[1] - obstacles[i].y))) < obstacles[i].r]
        crossed = [j for j in region.crossed(xy, xa, xb) if j not in edges]
        unposed = [j for j in crossed if not region.contains_ends(j, xa, xb)]
        crossed = [j for j in crossed if j not in unposed]
        if not missing and not crossed:
            break
        discs = sorted(discs + missing)
        edges = sorted(edges + crossed)
        guess = None
    return res, frame, free_edges, (discs, edges), unposed


def _unposed(exc, ends, region, constraints):
    """The failed result of a turn that cannot be posed (an end on a constraint's
    boundary, moving out of it)."""
    discs, edges = constraints
    res = infeasible_result(f"the turn is not posed: {exc}", method="none", sol=None,
                            niter=0, n_nodes=0, continuation_steps=0, arcs=[],
                            solve_time=0.0, stage="turn problem")
    res.update(status=CONSTRAINT_VIOLATED, success=False, frame=turn_frame(region, *ends),
               headland=region.headland, free_edges=[], discs=list(discs),
               edges=list(edges), headland_excess=math.nan, reused=False, problem=None)
    return res


def _out_of_region(res, ends, space, edge_sets, corner):
    """A solved turn that leaves its region, failed with status 2 and saying so, or the
    two legs round the corner of edges whose half-planes do not hold both ends."""
    edges, unposed = edge_sets
    res["success"] = False
    res["status"] = CONSTRAINT_VIOLATED
    why = (f"across the edges {unposed}, whose half-planes do not hold both of its ends"
           if unposed else f"with the edges {edges} as constraints")
    res["message"] = f"the turn leaves its region by {res['headland_excess']:.3g} {why}"
    if unposed and corner:
        chain = _around_corner(*ends, space, unposed)
        if chain is not None:
            return chain
        res["message"] += "; no waypoint off their corners gives two solved legs"
    res["attempts"] = list(res.get("attempts", ())) + [("region check", res["message"])]
    return res


def _around_corner(xa, xb, space, unposed):
    """A turn whose ends lie on either side of a corner of the region's boundary, as two
    legs through a waypoint off that corner, or None.

    The corner ``C`` is where an edge ``j`` of ``unposed`` meets a neighbour
    ``k`` (their lines, each moved out by its width). The waypoint lies off
    ``C`` into the region, along the bisector of ``-n_j`` and ``-n_k``, a
    quarter of the turn's chord away; its velocity is across that bisector,
    towards ``xb``, at the mean speed of the shorter leg's rest-to-rest
    optimum (`~pontryagin_cov.coverage.transfers.rest_to_rest_time`), else at
    rest (a stated choice, as the transfers' waypoints: each leg is then the
    optimum for its own end states, not the turn over every waypoint state).
    Each leg is a turn of its own (`solve_turn`).
    """
    from .transfers import rest_to_rest_time

    region, obstacles, w = space.region, space.obstacles, space.w
    chord = float(np.hypot(*(xb[:2] - xa[:2])))
    for j in unposed:
        for k in region.neighbours[j]:
            A = np.vstack([region.normals[j], region.normals[k]])
            bis = region.normals[j] + region.normals[k]
            if abs(float(np.linalg.det(A))) < 1e-9 or float(np.hypot(*bis)) < 1e-9:
                continue
            C = np.linalg.solve(A, [region.normals[j] @ region.points[j] + region.widths[j],
                                    region.normals[k] @ region.points[k] + region.widths[k]])
            bis = bis / float(np.hypot(*bis))
            W = C - max(0.25 * chord, 1e-3) * bis
            if region.excess(W[:, None]) > -1e-9 or any(
                    math.hypot(W[0] - o.x, W[1] - o.y) <= o.r for o in obstacles):
                continue
            tangent = np.array([-bis[1], bis[0]])
            if float(tangent @ (xb[:2] - xa[:2])) < 0:
                tangent = -tangent
            short = min(float(np.hypot(*(W - xa[:2]))), float(np.hypot(*(xb[:2] - W))))
            for speed in (short / rest_to_rest_time(short, w), 0.0):
                xw = np.concatenate([W, speed * tangent])
                one = solve_turn(xa, xw, space, corner=False)
                two = one.success and solve_turn(xw, xb, space._replace(
                    t0=space.t0 + float(one.tf)), corner=False)
                if two and two.success:
                    return _chain([one, two], (j, k), xw)
    return None


def _chain(legs, corner, xw):
    """The result of a turn made of ``legs`` (each a solved turn in its own frame)."""
    starts = np.concatenate([[0.0], np.cumsum([float(r.tf) for r in legs])])

    def sol(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((4, t.size))
        for i, r in enumerate(legs):
            inside = (t >= starts[i]) & ((t < starts[i + 1]) | (i == len(legs) - 1))
            if inside.any():
                y = np.asarray(r.sol(t[inside] - starts[i]), dtype=float)[:4]
                out[:, inside] = r["frame"].state_to_field(y)
        return out
    message = (f"two legs through the waypoint ({xw[0]:.6g}, {xw[1]:.6g}) at speed "
               f"{float(np.hypot(*xw[2:])):.6g}, off the corner of edges {list(corner)}")
    res = SliceResult(
        success=True, status=0, method="indirect", legs=list(legs), message=message,
        tf=float(starts[-1]), cost=float(sum(r.cost for r in legs)),
        energy=float(sum(r.energy for r in legs)),
        max_violation=float(max(r.max_violation for r in legs)), sol=sol, arcs=[],
        frame=TurnFrame(np.zeros(2), np.eye(2)), problem=None, reused=False,
        headland=legs[0]["headland"], free_edges=[], discs=sorted(set().union(
            *[r["discs"] for r in legs])), edges=sorted(set().union(*[r["edges"] for r in legs])),
        headland_excess=float(max(r["headland_excess"] for r in legs)), corner=list(corner),
        attempts=prefixed_attempts(legs, ["leg 0", "leg 1"])
        + [("turn round the corner", f"verified: {message}")])
    return res


def _dense(res, n=2001):
    return np.linspace(0.0, float(res.tf), n)


def plan_turns(ends, space):
    """The turns between consecutive pieces.

    Parameters
    ----------
    ends : list of ((kind, index), (kind, index), xa, xb)
        For each pair of consecutive pieces, their names and the end state of
        the first and the start state of the second (field frame).
    space : TurnSpace
        As for `solve_turn`.

    Returns
    -------
    list of SliceResult
        One turn per pair (see `solve_turn`), with ``after`` and ``before``,
        the names of the two pieces it joins, and ``reused``: whether its
        problem had the same data (to 1e-12) as one solved before, whose
        solution it then takes (see `solve_turn`; each turn is still checked
        against every disc and edge in its own place). On a rectangle the
        turns between sweeps are one problem in their frames, except near the
        field's corners, where another edge is near. A turn whose own closed
        form did not seed its exact solution (the solver needed a direct or a
        penalty seed) seeds the next one, when their end states coincide in
        their frames (a guess is slower than the closed form where the closed
        form's contacts already give the structure, so only a costly seed is
        passed on).
    """
    out, seed, solved = [], None, []
    for k, (after, before, xa, xb) in enumerate(ends):
        _progress.stage("turns", k, len(ends))
        res = solve_turn(xa, xb, space, guess=seed, solved=solved)
        res["after"], res["before"] = tuple(after), tuple(before)
        if res.success and not res["reused"] and res.get("problem") is not None:
            solved.append(res)
            seed = res if res.get("seed") not in ("free", "none", None) else None
        out.append(res)
    _progress.stage("turns", len(ends), len(ends))
    return out


def optimal_turns(geometry, space, n_samples=101, cell_of=None):
    """The turns between consecutive solved sweeps, and their paths.

    Parameters
    ----------
    geometry : list of SweepSlice
        The sweeps, in order, with their problems (None where infeasible).
    space : TurnSpace
        As for `solve_turn` (`turn_space`).
    n_samples : int
        Points of each turn path.
    cell_of : dict, optional
        Sweep index -> cell (a plan by cells): turns only between consecutive
        sweeps of one cell (a transfer joins the cells).

    Returns
    -------
    turns : list of SliceResult
        One per pair of consecutive feasible sweeps (see `plan_turns`), of
        one cell with ``cell_of``.
    paths : list of ndarray, shape (2, m)
        The turn paths; a straight segment where a turn failed.
    """
    live = [sl for sl in geometry if sl.problem is not None]
    ends = []
    for a, b in zip(live[:-1], live[1:]):
        if cell_of is not None and cell_of.get(a.index) != cell_of.get(b.index):
            continue
        xa = a.frame.state_to_field(a.problem.xf)[:, 0]
        xb = b.frame.state_to_field(b.problem.x0)[:, 0]
        ends.append((("sweep", a.index), ("sweep", b.index), xa, xb))
    turns = plan_turns(ends, space)
    paths = []
    for res, (after, before, xa, xb) in zip(turns, ends):
        if res.success:
            t = np.linspace(0.0, res.tf, n_samples)
            paths.append(res.frame.to_field(res.sol(t)[:2]))
        else:  # reported in the result; the straight connector is drawn
            paths.append(np.column_stack([xa[:2], xb[:2]]))
    return turns, paths


def totals_of_turns(turn_results, connectors):
    """Time, energy and cost of the solved turns, and the length of the turn paths.

    Parameters
    ----------
    turn_results : list of SliceResult or None
    connectors : list of ndarray, shape (2, m)
        The turn paths (or straight connectors).
    """
    solved = [r for r in turn_results if r is not None and r.success]
    return {
        "n_solved": len(solved),
        "n_failed": sum(1 for r in turn_results if r is not None and not r.success),
        "time": float(sum(r.tf for r in solved)),
        "energy": float(sum(r.energy for r in solved)),
        "cost": float(sum(r.cost for r in solved)),
        "path_length": float(sum(path_length(p) for p in connectors)),
    }
