"""Repair passes: the residue that the sweeps leave, covered by passes of its own.

Why
---
Sweeps ``2r`` apart tile the field with no slack, so a sweep that bends round a
disc opens a thin strip on the far side of the disc (the residue of the
windowed sweeps, `~pontryagin_cov.coverage.complete`): no bend of the
neighbouring sweeps can close it without opening another. The complete mode
covers each residue piece by a **repair pass** after the last sweep.

The stated problems
-------------------
A piece is read in the sweep frame ``(a, b)`` (``a`` along the sweeps). It is
cut into bands of height at most ``1.8 r`` across the sweeps; the pass of a
band runs along its mid-line ``b = b_m`` from ``a_s`` to ``a_e``, with

    a_s = min over the band's piece of  a + sqrt(r^2 - (b - b_m)^2),
    a_e = max over the band's piece of  a - sqrt(r^2 - (b - b_m)^2)

(swapped when ``a_s > a_e``). The minimum of a function increasing in ``a``
over a polygon lies on its boundary, so the boundary's vertices give both, and
the straight segment between them covers the band's piece exactly (the
capsule of radius ``r`` round it contains every point).

Each pass is the slice problem of the sweeps: double integrator, running cost
``w + (1 - w)|u|^2``, free final time, fixed end states ``(a_s, b_m)`` and
``(a_e, b_m)`` at the sweeps' end speed along the pass, the discs as keep-out
regions, the corridor ``|x2| <= r``. A **transfer** joins the end state of
the route so far to the start state of the next pass: the same problem in the
field frame with the discs as keep-out and no corridor (like an optimal turn,
it may run in the headland). Every junction fixes the whole state at a free
time, so the tour is a chain of independent `SliceProblem` s: the necessary
conditions at a junction are those of a waypoint (a free costate jump ``pi``,
``H = 0`` on both sides; derivation 4). Each is solved by the planner's slice
solver (exact multi-arc where a disc is touched, cross-checked by the direct
solver when the plan asks).

The route
---------
The tour starts at the last sweep's end state. It takes the passes greedily:
next is the pass (direction and end speeds) whose start the transfer reaches
in the least time. Every candidate's closed-form free transfer time is found
at once (`~pontryagin_cov.ocp.guess.free_times`, the quartic of each pair's
``H = 0`` in one stacked eigenvalue call) and ranks them; only the head is
refined into its transfer (`_Ranking`): the free extremal itself where it
clears every disc (a feasible unconstrained optimum is the constrained one),
else a chain of legs through the corners of the shortest path round the
discs grown by `ROUTE_CLEARANCE` ``r`` (a visibility graph and Dijkstra,
`~pontryagin_cov.ocp.routes.DiscRoutes`), pulled taut to half that
clearance (a corner per disc passed, not per corner of its polygon), each
corner a fixed state along the path at the speed the straight move as long
as the route would have there (`_unrolled_speeds`). Such a candidate is
timed by the sum of its legs' free times and put back in the ranking, until
the head is a refined candidate. A transfer that no path reaches leaves its
passes ``blocked``. Each leg is solved with the discs near it as keep-out
(multi-arc where it touches one); a solved leg that enters a disc its
problem left out is solved again with it (`_Tour._leg`). After one tour the
residue is measured again; a second tour covers what a detour of a pass
left. A piece of at most `MIN_REPAIR_AREA` is not repaired (see its note).

Before issue 25 a candidate's transfer was ranked by its free extremal
alone (three times its time where it met a disc) and routed by a recursive
search of waypoints beside the first disc it met, at ``2r``, ``4r`` or
``8r`` from it: on the 20 x 20 field of the scaling benchmark 15,636 calls
and 31,743 free extremals, 84 of its 100 s, for passes the budget then left
out.
"""

import dataclasses
import math

import numpy as np
from scipy.optimize import OptimizeResult

from .. import _progress
from .._text import plural
from ..ocp.guess import FreeExtremal
from ..ocp.problem import Circle, SliceProblem
from .clock import Clock
from .residue import residue_pieces
from .sweeps import SliceFrame

__all__ = ["REPAIR_FLOOR", "MIN_REPAIR_AREA", "MAX_ROUNDS", "BAND", "WALL_INSET", "pass_lines",
           "clip_segment", "RepairSegment", "plan_repairs", "tour_result", "repair_tour",
           "TourSpec", "tour_limits"]

#: Default coverage floor of the complete mode: below it repair passes are
#: added whatever they cost (the issue's bar for the default plan).
REPAIR_FLOOR = 0.995

#: Residue pieces of at most this area are not repaired. The discs and
#: swaths are inscribed polygons of 256 sides: a swath's edge lies up to
#: ``r (1 - cos(pi/256)) = 7.5e-5 r`` inside the true one, so where two swaths
#: or a swath and a disc meet at a shallow angle the overlay leaves slivers of
#: that width, of area ``7.5e-5 r`` per unit length (``1e-5`` for r = 0.125
#: along 1 unit). Pieces below 1e-6 are of that kind; anything larger is
#: ground the paths truly do not reach.
MIN_REPAIR_AREA = 1e-6
#: Tours at most: the second covers what a pass's detour round a disc left.
MAX_ROUNDS = 3
#: Largest height of a band of a piece, in coverage radii (below 2: the ends
#: of a pass must reach the band's corners).
BAND = 1.8
#: Pass ends are kept this far (in coverage radii) inside the region they are
#: clipped to: the field minus its holes, or the field grown by the headland.
WALL_INSET = 1e-3


class RepairSegment(OptimizeResult):
    """One solved piece of the repair tour.

    Attributes
    ----------
    kind : {'transfer', 'pass'}
    frame : SliceFrame
        The frame its problem is stated in (the field frame for a transfer).
    problem : SliceProblem
    result : SliceResult
    piece : int
        The residue piece the segment serves (the pass's, or the one its
        transfer leads to).
    round : int
        The tour it belongs to (0 first).
    path : ndarray, shape (2, m)
        Its path in the field frame.
    """


def pass_lines(piece, radius, theta, band=BAND):
    """The straight passes that cover one residue piece: ``[(p_start, p_end)]``.

    Parameters
    ----------
    piece : shapely Polygon
        A residue piece (field frame).
    radius : float
        Coverage radius ``r``.
    theta : float
        Sweep direction in radians; the passes run along it.
    band : float
        Largest band height across the sweeps, in radii (``< 2``).

    Returns
    -------
    list of (ndarray, ndarray)
        Each pass's ends in the field frame, shape ``(2,)``, ordered along
        ``+d(theta)``. Their capsules of radius ``r`` cover the piece.

    Examples
    --------
    >>> from shapely.geometry import box
    >>> [(a.round(6).tolist(), b.round(6).tolist())
    ...  for a, b in pass_lines(box(0, 0, 2, 0.1), 0.125, 0.0)]
    [([0.114564, 0.05], [1.885436, 0.05])]
    """
    from shapely.geometry import box

    r = float(radius)
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, s], [-s, c]])  # field -> (a, b)
    from shapely import affinity

    ab = affinity.affine_transform(piece, [c, s, -s, c, 0.0, 0.0])
    a0, b0, a1, b1 = ab.bounds
    n = max(1, math.ceil((b1 - b0) / (band * r) - 1e-12))
    h = (b1 - b0) / n
    out = []
    for i in range(n):
        lo, hi = b0 + i * h, b0 + (i + 1) * h
        part = ab.intersection(box(a0 - 1.0, lo, a1 + 1.0, hi))
        pts = []
        for g in getattr(part, "geoms", [part]):
            if g.geom_type != "Polygon" or g.is_empty:
                continue
            pts.append(np.asarray(g.exterior.coords))
            pts += [np.asarray(ring.coords) for ring in g.interiors]
        if not pts:
            continue
        pts = np.vstack(pts)
        bm = 0.5 * (lo + hi)
        reach = np.sqrt(np.maximum(r * r - (pts[:, 1] - bm) ** 2, 0.0))
        a_s, a_e = float(np.min(pts[:, 0] + reach)), float(np.max(pts[:, 0] - reach))
        a_s, a_e = min(a_s, a_e), max(a_s, a_e)
        out.append(tuple(rot.T @ np.array([a, bm]) for a in (a_s, a_e)))
    return out


def _near(obstacles, pts, reach):
    """The discs within ``reach`` of the segment hull of the points ``pts`` (2, m)."""
    lo, hi = pts.min(axis=1) - reach, pts.max(axis=1) + reach
    return [o for o in obstacles
            if lo[0] - o.r < o.x < hi[0] + o.r and lo[1] - o.r < o.y < hi[1] + o.r]


def _pass_problem(ends, speeds, radius, w, obstacles):
    """A pass from ``p`` to ``q`` (``ends``, field frame) at speeds ``speeds = (c0, c1)``
    along it at its ends: its frame and `SliceProblem`."""
    (p, q), (c0, c1) = ends, speeds
    d = np.asarray(q, dtype=float) - np.asarray(p, dtype=float)
    length = float(np.hypot(*d))
    frame = SliceFrame(origin=np.asarray(p, dtype=float), angle=math.atan2(d[1], d[0]))
    local = []
    r = float(radius)
    if obstacles:
        c = frame.to_local(np.array([[o.x for o in obstacles], [o.y for o in obstacles]]))
        for k, o in enumerate(obstacles):  # every disc in reach of the corridor, at once
            if -2 * r - o.r < c[0, k] < length + 2 * r + o.r and abs(c[1, k]) < r + o.r:
                local.append(Circle(float(c[0, k]), float(c[1, k]), o.r))
    problem = SliceProblem([0.0, 0.0, c0, 0.0], [length, 0.0, c1, 0.0], w,
                           corridor=(-r, r), obstacles=local)
    return frame, problem


def _keep_in_region(field, headland):
    """The `TurnRegion` the tour is kept to (None without a field or a headland)."""
    if field is None or not math.isfinite(headland):
        return None
    from .turns import TurnRegion

    return TurnRegion(field, headland)


def _kept(problem, frame, region, every=False):
    """``problem`` (solved in ``frame``) with the half-planes of the region's edges
    that its closed-form free extremal comes within half a headland of, or of
    ``every`` edge."""
    if every:
        edges = range(len(region))
    else:
        free = FreeExtremal(problem.x0, problem.xf, problem.w)
        xy = frame.to_field(free(np.linspace(0.0, free.tf, 201))[:2])
        edges = np.flatnonzero(region.edge_excess(xy) > -0.5 * region.widths)
    hp = []
    for j in edges:
        n = region.normals[j]
        m = frame.rotation.T @ n            # n . p <= n . v + h, in the frame
        c = float(n @ (region.points[j] - frame.origin)) + float(region.widths[j])
        hp.append((-float(m[0]), -float(m[1]), -c))
    return SliceProblem(problem.x0, problem.xf, problem.w, corridor=problem.corridor,
                        obstacles=list(problem.obstacles), x1_bounds=problem.x1_bounds,
                        halfplanes=hp)


def _run_kept(solver, problem, frame, region):
    """``(problem, result)``: a segment solved inside ``region`` (None: as it is).

    First with the edges its free extremal comes near; a solution that still
    leaves the region (densely checked) is solved again with every edge; one
    that leaves it even then is a failed segment, status 2, saying so.
    """
    from ..exceptions import CONSTRAINT_VIOLATED
    from .turns import HEADLAND_TOL

    if region is None:
        return problem, solver(problem)
    for every in (False, True):
        try:
            kept = _kept(problem, frame, region, every)
        except ValueError as exc:      # an end beyond the headland: not posed
            from ..ocp.verify import infeasible_result
            res = infeasible_result(f"the segment is not posed in the headland: {exc}",
                                    method="none", sol=None, niter=0, n_nodes=0,
                                    continuation_steps=0, arcs=[], solve_time=0.0,
                                    stage="headland segment")
            res.update(status=CONSTRAINT_VIOLATED, success=False)
            return problem, res
        res = solver(kept)
        if not res.success:
            return kept, res
        t = np.linspace(0.0, float(res.tf), 2001)
        excess = region.excess(frame.to_field(np.asarray(res.sol(t), dtype=float)[:2]))
        res["headland_excess"] = excess
        if excess <= HEADLAND_TOL:
            return kept, res
    res["success"] = False
    res["status"] = CONSTRAINT_VIOLATED
    res["message"] = f"the segment leaves the headland by {excess:.3g} with every edge"
    res["attempts"] = list(res.get("attempts", ())) + [("headland check", res["message"])]
    return kept, res


def _field_state(frame, x):
    return frame.state_to_field(np.asarray(x, dtype=float))[:, 0]


_FIELD = SliceFrame(origin=np.zeros(2), angle=0.0)


def _path(frame, res):
    """The path on the solver's mesh (as the sweeps' paths are), field frame."""
    return frame.to_field(np.asarray(res.x, dtype=float)[:2])


def _outside(p, q, obstacles, margin=1e-3):
    """The pass ``p -> q`` with each end that lies in a disc moved along it out of
    the disc (by ``margin`` beyond its edge); None when nothing is left."""
    d = q - p
    length = float(np.hypot(*d))
    if length == 0.0:
        return None if any(np.hypot(*(p - (o.x, o.y))) <= o.r + margin for o in obstacles) \
            else (p, q)
    u = d / length
    lo, hi = 0.0, length
    if obstacles:
        # only a disc the segment meets (within the margin) can hold an end: those
        # are found at once, and looped over in their order
        from ..ocp.routes import segment_distances

        centres = np.array([[o.x for o in obstacles], [o.y for o in obstacles]], dtype=float)
        dist = segment_distances(p[None, :], q[None, :], centres)[0]
        obstacles = [o for o, s in zip(obstacles, dist) if s < o.r + margin + 1e-12]
    moved = True
    while moved:  # again after a move: an end moved out of one disc may lie in an
        moved = False  # overlapping one checked before it (found by the property tests)
        for o in obstacles:
            c = np.array([o.x, o.y]) - p
            s0 = float(np.dot(c, u))
            h2 = (o.r + margin) ** 2 - (float(np.hypot(*c)) ** 2 - s0 * s0)
            if h2 <= 0.0:
                continue
            e0, e1 = s0 - math.sqrt(h2), s0 + math.sqrt(h2)
            if e0 <= lo < e1:
                lo, moved = e1, True
            if e0 < hi <= e1:
                hi, moved = e0, True
    if hi <= lo:
        return None
    return p + lo * u, p + hi * u


def _passes(residue, radius, theta, min_area, obstacles=(), keep=None):
    """``[(piece index, area, p, q)]`` of every piece above ``min_area`` (area shared
    by its passes); a pass is clipped to ``keep`` (the tour's region, see
    `_keep_polygon`), and a pass end inside a disc is moved out of it along the pass."""
    out = []
    for i, piece in enumerate(residue_pieces(residue, min_area)):
        lines = pass_lines(piece, radius, theta)
        if keep is not None:
            lines = [ab for p, q in lines for ab in clip_segment(keep, p, q)]
        lines = [pq for pq in (_outside(p, q, obstacles) for p, q in lines) if pq]
        for p, q in lines:
            out.append((i, piece.area / len(lines), p, q))
    return out


def clip_segment(inner, p, q):
    """The parts of the segment ``p -> q`` inside ``inner``.

    Parameters
    ----------
    inner : shapely geometry
    p, q : array_like, shape (2,)
        The segment's ends.

    Returns
    -------
    list of (ndarray, ndarray)
        The ends of each part inside, in order from ``p``.
    """
    from shapely.geometry import LineString

    part = inner.intersection(LineString([tuple(p), tuple(q)]))
    out = []
    for g in getattr(part, "geoms", [part]):
        if g.geom_type != "LineString" or g.is_empty:
            continue
        a, b = np.asarray(g.coords[0], float), np.asarray(g.coords[-1], float)
        if np.dot(b - a, np.asarray(q) - np.asarray(p)) < 0:
            a, b = b, a
        out.append((a, b))
    return out


def _keep_polygon(region, radius):
    """The polygon the passes of the tour are clipped to: the region
    (`~pontryagin_cov.coverage.turns.TurnRegion.polygon`) shrunk by
    ``WALL_INSET r``, so that a pass ends inside it; None without a keep-in."""
    poly = None if region is None else region.polygon()
    if poly is None:
        return None
    return poly.buffer(-WALL_INSET * float(radius), join_style="mitre", mitre_limit=1e6)


#: The repair transfers' clearance from the discs, in coverage radii: the
#: corners of their routes (`~pontryagin_cov.ocp.routes.DiscRoutes`)
#: lie this far beyond a disc's edge.
ROUTE_CLEARANCE = 1.0
#: The end speeds ``(c0, c1)`` of a pass a candidate may take, as fractions
#: of the sweeps' end speed: at it at both ends, from rest, to rest, at rest.
_SPEEDS = ((1.0, 1.0), (0.0, 1.0), (1.0, 0.0), (0.0, 0.0))


class _Discs:
    """The discs as arrays, and the routes round them: built once per tour.

    The tests a candidate transfer needs (does its free extremal clear the
    discs, does a pass end head into one, which discs does a solved leg
    enter) are numpy over every disc at once.
    """

    def __init__(self, obstacles, radius, keep):
        from ..ocp.routes import DiscRoutes

        self.obstacles, self.radius = list(obstacles), float(radius)
        self.centres = np.array([[o.x, o.y] for o in self.obstacles], dtype=float).reshape(-1, 2)
        self.radii = np.array([o.r for o in self.obstacles], dtype=float)
        self.routes = DiscRoutes(self.obstacles, ROUTE_CLEARANCE * float(radius), keep)

    def distances(self, xy):
        """Distances (k, m) from each disc's centre to the points ``xy`` (2, m)."""
        return np.hypot(xy[0][None, :] - self.centres[:, :1], xy[1][None, :] - self.centres[:, 1:])

    def clear(self, ext, n=256):
        """Whether the closed-form free extremal ``ext`` stays out of every disc (by
        ``1e-3`` of its radius and ``1e-6``, sampled at ``n`` times)."""
        if not self.radii.size:
            return True
        xy = ext(np.linspace(0.0, ext.tf, n))[:2]
        return bool(np.all(self.distances(xy).min(axis=1) > self.radii * (1 + 1e-3) + 1e-6))

    def heads_into(self, p, d, radius):
        """Whether the ray from each ``p[i]`` along ``d[i]`` (m, 2) meets a disc within
        ``4r`` (passing nearer than ``r/2`` to it): a pass ending there would leave the
        next transfer no free way out."""
        if not self.radii.size:
            return np.zeros(len(p), dtype=bool)
        rel = self.centres[None, :, :] - p[:, None, :]             # (m, k, 2)
        along = np.einsum("mki,mi->mk", rel, d)
        s = np.clip(along, 0.0, 4.0 * radius)
        off = rel - s[:, :, None] * d[:, None, :]
        near = np.hypot(off[..., 0], off[..., 1]) < self.radii + 0.5 * radius
        return np.any(near & (along > 0), axis=1)

    def entered(self, xy, tol=1e-9):
        """The discs the path ``xy`` (2, m) enters by more than ``tol``."""
        if not self.radii.size:
            return []
        depth = self.radii - self.distances(xy).min(axis=1)
        return [self.obstacles[k] for k in np.flatnonzero(depth > tol)]


def _candidates(todo, speed, theta, discs, radius):
    """Every pass in both directions at the four end-speed pairs, as arrays.

    A candidate is ``(pass j, start a, end b, direction d, c0, c1)``: the
    transfer ends at ``a`` moving at ``c0`` along ``d``, the pass ends at
    ``b`` at ``c1``. One ending at speed towards a disc within ``4r``
    (`_Discs.heads_into`) is left out. Built once per tour (its passes do not
    change), ranked from each state by `_Ranking`.
    """
    job, ends, dirs, c = [], [], [], []
    for j, (_, _, p, q) in enumerate(todo):
        for a, b in ((p, q), (q, p)):
            length = float(np.hypot(*(b - a)))
            d = (b - a) / length if length > 0 else np.array([math.cos(theta), math.sin(theta)])
            for c0, c1 in _SPEEDS:
                job.append(j)
                ends.append((a, b))
                dirs.append(d)
                c.append((c0 * speed, c1 * speed))
    ends, dirs, c = np.array(ends, dtype=float), np.array(dirs, dtype=float), np.array(c)
    out = {"job": np.array(job, dtype=int), "a": ends[:, 0], "b": ends[:, 1], "d": dirs,
           "c1": c[:, 1], "targets": np.column_stack([ends[:, 0], c[:, :1] * dirs])}
    out["excluded"] = (c[:, 1] > 0) & discs.heads_into(ends[:, 1], dirs, radius)
    return out


def _transfer_states(state, target, w, discs):
    """The transfer from ``state`` to ``target``: ``(states, time)``, or ``(None, inf)``.

    Where the closed-form free extremal clears every disc it is the optimum:
    the two end states, its time the free one. Else the transfer runs
    through the corners of the shortest path round the discs grown by
    `ROUTE_CLEARANCE` ``r`` (`~pontryagin_cov.ocp.routes.DiscRoutes`),
    each corner a fixed state moving along the path
    (`~pontryagin_cov.coverage.transfers.waypoint_states`) at the speed of
    `_unrolled_speeds`; its time is the sum of the legs' free times (and at
    least the straight one's). None: no path reaches ``target``.
    """
    from ..ocp.guess import free_times
    from .transfers import waypoint_states

    if np.allclose(state, target, rtol=0.0, atol=1e-12):
        return [state], 0.0                     # already there: no transfer
    ext = FreeExtremal(state, target, w)
    if discs.clear(ext):
        return [state, target], ext.tf
    pts = discs.routes.path(state[:2], target[:2])
    if pts is None:
        return None, math.inf
    pts = discs.routes.pulled(pts, 0.5 * ROUTE_CLEARANCE * discs.radius)
    states = waypoint_states(state, target, pts, w, speeds=_unrolled_speeds(state, target,
                                                                             pts, w))
    t = float(np.sum(free_times(np.array(states[:-1]), np.array(states[1:]), w)))
    return states, max(t, ext.tf)


def _unrolled_speeds(state, target, pts, w, n=1025):
    """The speeds at the route's corners: those of the free extremal of the straight move
    as long as the route, between the transfer's end speeds, where it has run as far as
    the route has at each corner (the route unrolled onto a line).

    A speed the transfer's own optimum would have if its path were straight: it
    starts and ends as the transfer does, and it neither crawls round a disc
    (the rest-to-rest speed of a corner's short legs) nor races a short route.
    """
    pts = np.asarray(pts, dtype=float)
    run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    line = FreeExtremal([0.0, 0.0, float(np.hypot(*state[2:])), 0.0],
                        [run[-1], 0.0, float(np.hypot(*target[2:])), 0.0], w)
    y = line(np.linspace(0.0, line.tf, n))
    reach = np.maximum.accumulate(y[0])     # where it has run to (first passage)
    return np.abs(np.interp(run[1:-1], reach, y[2]))


def _leg_problems(states, w, obstacles):
    """Each leg between consecutive ``states`` as a `SliceProblem` with the discs near it
    as keep-out (a leg that still touches one is solved as a multi-arc extremal)."""
    return [SliceProblem(x0, x1, w, obstacles=_near(
                obstacles, np.column_stack([x0[:2], x1[:2]]),
                1.0 + max(float(np.hypot(*x0[2:])), float(np.hypot(*x1[2:])))))
            for x0, x1 in zip(states[:-1], states[1:])]


class _Ranking:
    """The candidates ranked from one state, lazily (best-first).

    Every candidate's closed-form free transfer time (one vectorised call,
    `~pontryagin_cov.ocp.guess.free_times`) is its key. `best` refines the
    head into its transfer (`_transfer_states`: the free extremal where it
    clears the discs, else the route round them, whose time is at least the
    key) and puts it back at its refined time, until a refined candidate is
    the head. So the chosen one has the least refined time of all (ties: the
    nearer start, then the faster pass end), and a route is built only for
    the candidates whose free time is below it. The ranking holds while the
    state does (a pass left out for the budget does not move the tour).
    """

    def __init__(self, state, cands, alive, discs, w):
        import heapq

        from ..ocp.guess import free_times

        self.state, self.cands, self.discs, self.w = state, cands, discs, w
        rows = np.flatnonzero(alive[cands["job"]] & ~cands["excluded"])
        key = np.nan_to_num(free_times(state, cands["targets"][rows], w), nan=0.0)
        dist = np.hypot(*(cands["a"][rows] - state[:2]).T)
        self.heap = [(k, s, -c, int(row), None) for k, s, c, row in
                     zip(key.tolist(), dist.tolist(), cands["c1"][rows].tolist(), rows)]
        heapq.heapify(self.heap)

    def best(self, alive):
        """``(row, transfer states)`` of the best candidate of a pass still ``alive``, or
        None when no path reaches any."""
        import heapq

        while self.heap:
            key, s, c, row, states = heapq.heappop(self.heap)
            if not alive[self.cands["job"][row]]:
                continue
            if states is None:
                states, t = _transfer_states(self.state, self.cands["targets"][row], self.w,
                                             self.discs)
                if states is None:
                    continue
                if t > key:
                    heapq.heappush(self.heap, (t, s, c, row, states))
                    continue
            return row, states
        return None


class _Tour:
    """The repair tour's state and tallies as it goes (see `plan_repairs`)."""

    def __init__(self, start, solver, region, discs, w, clock):
        self.state = np.asarray(start, dtype=float)
        self.solver, self.region, self.discs, self.w = solver, region, discs, w
        # the moving discs and the tour's start time: each segment is solved from
        # the time the segments before it end (`self.spent` after the start)
        self.clock = clock
        self.radius = discs.radius
        self.segments, self.failed, self.over, self.blocked, self.spent = [], 0, 0, 0, 0.0

    def tour(self, todo, n_round, left, limits):
        """One tour over the passes ``todo``: the number added. ``limits``: the
        ``speed``, ``theta``, ``budget``, ``floor`` and ``free_area`` of `plan_repairs`."""
        from ..ocp.guess import free_times

        cands = _candidates(todo, limits["speed"], limits["theta"], self.discs, self.radius)
        alive = np.ones(len(todo), dtype=bool)
        self.blocked, added, ranking = 0, 0, None
        while alive.any():
            _progress.stage("repair", len(todo) - int(alive.sum()), len(todo))
            if self._budget_spent(left, limits):
                # the floor met and the budget spent: every pass left is over it (each
                # takes time), with no ranking of the transfers to them
                self.over += int(alive.sum())
                break
            if ranking is None or ranking.state is not self.state:
                ranking = _Ranking(self.state, cands, alive, self.discs, self.w)
            got = ranking.best(alive)
            if got is None:
                # no transfer from here reaches the passes left: they wait for the
                # next tour (from another state) or stay out
                self.blocked += int(alive.sum())
                break
            row, states = got
            j = int(cands["job"][row])
            alive[j] = False
            floor = limits["floor"]
            below_floor = floor is not None and 1.0 - left / limits["free_area"] < floor
            a, b, target = cands["a"][row], cands["b"][row], cands["targets"][row]
            end = np.concatenate([b, cands["c1"][row] * cands["d"][row]])
            # the free transfer's and pass's times (closed form; nan: no move at all)
            estimate = float(np.sum(np.nan_to_num(free_times(
                np.array([self.state, target]), np.array([target, end]), self.w))))
            if (limits["budget"] is not None and self.spent + estimate > limits["budget"]
                    and not below_floor):
                self.over += 1
                continue
            if self.serve(todo[j][0], n_round, _leg_problems(states, self.w, self.discs.obstacles),
                          (a, b, target, cands["c1"][row])):
                left -= todo[j][1]
                added += 1
        _progress.stage("repair", len(todo), len(todo))
        return added

    def _budget_spent(self, left, limits):
        """Whether the coverage floor is met and the time budget already spent."""
        floor, budget = limits["floor"], limits["budget"]
        below_floor = floor is not None and 1.0 - left / limits["free_area"] < floor
        return budget is not None and not below_floor and self.spent >= budget

    def _leg(self, problem, clock):
        """A transfer leg solved in the region (from the ``clock``'s time); one whose path
        enters a disc its problem left out (not near its chord) is stated again with that
        disc."""
        for _ in range(3):
            kept, res = _run_kept(clock.in_frame(_FIELD).bind(self.solver), problem, _FIELD,
                                  self.region)
            if not res.success:
                return kept, res
            t = np.linspace(0.0, float(res.tf), 2001)
            missed = [o for o in self.discs.entered(np.asarray(res.sol(t), dtype=float)[:2])
                      if o not in problem.obstacles]
            if not missed:
                return kept, res
            problem = SliceProblem(problem.x0, problem.xf, problem.w,
                                   obstacles=list(problem.obstacles) + missed)
        res["success"], res["status"] = False, 2
        res["message"] = "the transfer leg enters discs its problem left out"
        return kept, res

    def serve(self, piece, n_round, problems, pass_ends):
        """The transfer legs and the pass ``(a, b, target, c1)`` solved and added: whether
        they were (a failed segment leaves the pass out, counted ``failed``)."""
        a, b, target, c1 = pass_ends
        frame, pp = _pass_problem((a, b), (float(np.hypot(*target[2:])), c1), self.radius,
                                  self.w, self.discs.obstacles)
        legs, clock = [], self.clock.later(self.spent)
        for tp in problems:
            legs.append(self._leg(tp, clock))
            if not legs[-1][1].success:
                break
            clock = clock.later(legs[-1][1].tf)
        p_res = None
        if all(r.success for _, r in legs):
            pp, p_res = _run_kept(clock.in_frame(frame).bind(self.solver), pp, frame,
                                  self.region)
        if p_res is None or not p_res.success:
            self.failed += 1
            return False
        self.spent += sum(float(r.tf) for _, r in legs) + float(p_res.tf)
        for tp, t_res in legs:
            self.segments.append(RepairSegment(kind="transfer", frame=_FIELD, problem=tp,
                                               result=t_res, piece=piece, round=n_round,
                                               path=_path(_FIELD, t_res)))
        self.segments.append(RepairSegment(kind="pass", frame=frame, problem=pp, result=p_res,
                                           piece=piece, round=n_round, path=_path(frame, p_res)))
        self.state = _field_state(frame, pp.xf)
        return True


@dataclasses.dataclass(frozen=True)
class TourSpec:
    """What a repair tour works on: where it starts, what is left, and its limits.

    Attributes
    ----------
    start : ndarray, shape (4,)
        The route's state where the tour begins (the last sweep's end state,
        field frame).
    residue_of : callable
        ``residue_of(paths)`` -> shapely geometry: the residue of the plan
        with the repair paths ``paths`` (list of (2, m)) added to its sweeps.
    area : float
        The area the coverage ``floor`` is a fraction of (the field's free area;
        a plan by cells: the coverable area).
    budget : float or None
        Time the tour may take (None: no limit). A pass whose transfer and
        pass would go beyond it is left out, unless the coverage is still
        below ``floor``.
    floor : float or None
        Coverage fraction below which passes are added whatever the budget.
    min_area : float
        Pieces of at most this area are not repaired.
    max_rounds : int
        Tours at most.
    start_time : float
        The absolute time the tour starts at (the end of the last piece
        before it): with moving discs (``problem.moving_obstacles``) each
        segment is solved from the time the segments before it end
        (`~pontryagin_cov.coverage.clock`).
    """

    start: np.ndarray
    residue_of: object
    area: float
    budget: object = None
    floor: object = None
    min_area: float = MIN_REPAIR_AREA
    max_rounds: int = MAX_ROUNDS
    start_time: float = 0.0


def plan_repairs(problem, spec, solver, theta):
    """The repair tour after the last sweep (see the module notes).

    Parameters
    ----------
    problem : CoverageProblem
        The plan's problem: its radius, discs (keep-out regions of every
        segment), time weight, boundary speed (a pass's speed at both its
        ends) and headland (the tour is kept to the field grown by it, the
        turns' region `~pontryagin_cov.coverage.turns.TurnRegion`; each
        transfer and pass is constrained by the half-planes of its edges,
        `_run_kept`; ``inf``: no keep-in).
    spec : TourSpec
        The start, the residue, the area and the limits.
    solver : SliceSolver
        The slice solver of every segment.
    theta : float
        Sweep direction in radians; the passes run along it.

    Returns
    -------
    OptimizeResult
        ``segments`` (list of `RepairSegment`, in route order), ``time``,
        ``energy``, ``cost``, ``path_length``, ``n_passes``, ``n_rounds``,
        ``failed`` (passes left out because a segment failed),
        ``over_budget`` (passes left out for the budget), ``blocked``
        (passes of the last tour that no disc-free transfer reaches),
        ``coverage`` (the fraction of ``spec.area`` covered after the tour),
        ``success`` (no segment failed), ``message`` (`tour_message`: whether
        the coverage floor is met, and which passes were left out and why).
    """
    radius, obstacles = problem.radius, problem.obstacles
    region = _keep_in_region(problem.field, problem.headland)
    keep = _keep_polygon(region, radius)
    tour = _Tour(spec.start, solver, region, _Discs(obstacles, radius, keep), problem.w,
                 Clock(tuple(problem.moving_obstacles), float(spec.start_time)))
    limits = {"speed": float(problem.boundary_speed), "theta": float(theta),
              "budget": spec.budget, "floor": spec.floor, "free_area": float(spec.area)}
    rounds = 0
    residue = spec.residue_of([])
    for n_round in range(spec.max_rounds):
        todo = _passes(residue, radius, theta, spec.min_area, obstacles, keep)
        if not todo:
            break
        rounds = n_round + 1
        if not tour.tour(todo, n_round, float(residue.area), limits):
            break
        residue = spec.residue_of([s.path for s in tour.segments])
    return tour_result(tour.segments, rounds, tour.over, (tour.failed, "a segment was not solved"),
                       (tour.blocked, "no transfer clears the discs"), budget=spec.budget,
                       floor=spec.floor, coverage=1.0 - float(residue.area) / spec.area)


def tour_message(made, over, left_out, verdict):
    """What the repair tour did, plainly: whether the coverage floor is met (the tour's
    purpose), by how many passes, and which passes were left out and why.

    For instance "coverage floor 0.995 met (0.99641) with no repair pass; 16 further
    passes left out: beyond the floor, over the repair time budget 0".

    Parameters
    ----------
    made : (int, int)
        Passes made, and the tours they took.
    over : int
        Passes left out for the time budget (the floor met).
    left_out : sequence of (int, str)
        Further passes left out, each count with its reason.
    verdict : (float or None, float or None, float or None)
        The coverage floor, the fraction covered after the tour (None: not
        known) and the tour's time budget.
    """
    (n_passes, rounds), (floor, coverage, budget) = made, verdict
    passes = "no repair pass" if not n_passes else (
        f"{plural(n_passes, 'repair pass', 'repair passes')} in {plural(rounds, 'tour')}")
    if floor is None or coverage is None:
        message = passes
    else:
        met = "met" if coverage >= floor else "NOT met"
        message = f"coverage floor {floor:g} {met} ({coverage:.6g}) with {passes}"
    if over:
        message += (f"; {plural(over, 'further pass', 'further passes')} left out: beyond "
                    f"the floor, over the repair time budget {budget:.3g}")
    for count, why in left_out:
        if count:
            message += f"; {plural(count, 'pass', 'passes')} left out: {why}"
    return message


def tour_result(segments, rounds, over, failed, blocked, *, coverage=None, **extra):
    """The repair tour's `OptimizeResult` (see `plan_repairs`) from its segments.

    Parameters
    ----------
    segments : list of RepairSegment
        In route order.
    rounds : int
        The tours made.
    over : int
        Passes left out for the time budget.
    failed, blocked : (int, str)
        The passes left out because a segment failed, and those no transfer
        reaches: each count with the reason the message gives.
    coverage : float, optional
        The fraction covered after the tour (kept, and said against
        ``extra['floor']``).
    **extra
        Kept as they are (``floor`` and ``budget`` are also said in the message).
    """
    from .metrics import path_length

    res = [s.result for s in segments]
    n_passes = sum(1 for s in segments if s.kind == "pass")
    message = tour_message((n_passes, rounds), over, (failed, blocked),
                           (extra.get("floor"), coverage, extra.get("budget")))
    return OptimizeResult(
        segments=segments, time=float(sum(r.tf for r in res)),
        energy=float(sum(r.energy for r in res)), cost=float(sum(r.cost for r in res)),
        path_length=float(sum(path_length(s.path) for s in segments)),
        n_passes=n_passes, n_rounds=rounds, failed=failed[0], over_budget=over,
        blocked=blocked[0], success=failed[0] == 0, message=message, coverage=coverage,
        **extra,
    )


def repair_tour(problem, start, metrics, solver, theta, start_time=0.0):
    """The complete mode's repair tour for a solved plan (the pipeline's repair stage).

    Parameters
    ----------
    problem : CoverageProblem
        The plan's problem (its ``repair_floor`` and ``repair_budget``: see
        `~pontryagin_cov.coverage.planner.plan_coverage`).
    start : ndarray, shape (4,)
        The last solved sweep's end state (field frame), where the tour starts.
    metrics : CoverageMetrics
        The sweeps' metrics (free region, covered region, time).
    solver : SliceSolver
        The slice solver of every segment (the exact extremal only, as the
        windowed sweeps: `SliceSolver.exact`).
    theta : float
        Sweep direction in radians.
    start_time : float
        The absolute time the tour starts at (`TourSpec.start_time`).

    Returns
    -------
    OptimizeResult
        As `plan_repairs`.
    """
    import shapely

    from .metrics import swath

    free, covered = metrics.free_region, metrics.covered_region
    r = problem.radius

    def residue_of(paths):
        union = covered
        if paths:
            union = shapely.union_all(
                ([covered] if covered is not None else [])
                + [swath(q, r).intersection(free) for q in paths])
        return free if union is None else free.difference(union)

    spec = TourSpec(start, residue_of, metrics.free_area, **tour_limits(problem, metrics),
                    start_time=float(start_time))
    return plan_repairs(problem, spec, solver, theta)


def tour_limits(problem, metrics):
    """The tour's ``floor`` and its time ``budget``: `TourSpec`'s limits.

    Parameters
    ----------
    problem : CoverageProblem
        Its ``repair_floor`` (None: `REPAIR_FLOOR`) and ``repair_budget`` (a
        fraction of the sweeps' time; None: no limit).
    metrics : CoverageMetrics
        The sweeps' metrics (their time).
    """
    budget = problem.repair_budget
    return {"floor": REPAIR_FLOOR if problem.repair_floor is None else problem.repair_floor,
            "budget": None if budget is None else float(budget) * metrics.time}

