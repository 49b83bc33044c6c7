"""Transfers: point-to-point minimum time/energy moves with keep-out discs.

A transfer takes the robot from one state to another (here: from the end of
one cell's last sweep to the start of the next cell's first sweep) as the
stated optimal-control problem of every slice: the double integrator, the
running cost ``w + (1 - w)|u|^2``, free final time, fixed end states, the
discs as keep-out constraints ``g >= 0``. It is solved by the package's slice
solver (`~pontryagin_cov.ocp.indirect.solve_indirect`, exact multi-arc where
a disc is touched; cross-checked by the direct solver when the planner asks).

The slice solver knows discs, half-planes and corridors, not the polygons of
a field's boundary or holes. So a transfer is routed first (`route`): a
straight line where it stays in the free region, else through one waypoint
on each cut segment shared by consecutive cells of the walk (the cells'
adjacency graph), and where a straight leg between two of those still
leaves the free region, through the corners of the shortest path inside it
(a visibility graph of the region shrunk by a clearance). Each leg between
consecutive waypoints is its own exact problem in a frame along the leg; at
a waypoint the state is fixed: the position, and a velocity along the
bisector of the two legs with the mean speed of the shorter leg's
rest-to-rest optimum, or at rest where such a leg left the field or
entered a hole (a stated choice, so each leg is a well-posed
fixed-end-state problem; the principle of optimality makes each leg optimal
for its own end states, not the whole transfer over all waypoint states).
Every leg is checked densely against the field boundary, the holes and every
disc (`~pontryagin_cov.coverage.metrics.penetration`); a transfer whose leg
failed says so in its result.
"""

import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import OptimizeResult

from ..ocp.problem import Circle, SliceProblem
from ..ocp.routes import DiscRoutes, shortest_polyline
from .sweeps import SliceFrame

__all__ = ["TransferResult", "route", "rest_to_rest_time", "leg_problem", "solve_transfer", "Passage",
           "waypoint_states"]

#: Points per leg of the dense check.
N_CHECK = 4001


class TransferResult(OptimizeResult):
    """Result of `solve_transfer` (attribute access).

    Attributes
    ----------
    success : bool
        Every leg solved.
    message : str
    waypoints : ndarray, shape (k + 2, 2)
        Start, waypoints and end, field frame.
    at_rest : bool
        Whether the waypoints are passed at rest (after the moving ones bent a
        leg out of the field or into a hole).
    route : str
        ``'straight'``, ``'cuts'`` (waypoints on the shared cut segments) or
        ``'cuts+corners'`` (some leg routed through corners of the free region).
    legs : list of dict
        Each leg's ``frame`` (`SliceFrame`), ``problem`` (`SliceProblem`,
        leg frame), ``result`` (`SliceResult`) and ``obstacle_ids``.
    tf, cost, energy : float
        Sums over the legs (nan when a leg failed).
    path : ndarray, shape (2, m)
        Field-frame positions of the whole transfer (dense).
    penetration : dict
        ``{'boundary', 'holes', 'discs'}``: how far the dense path leaves the
        field, enters a hole, enters a disc (distances, >= 0).
    """


def rest_to_rest_time(length, w):
    """Optimal final time of the straight rest-to-rest move over `length`.

    ``J(T) = w T + (1 - w) 12 L^2 / T^3`` is least at ``T = (36 (1 - w) L^2 / w)^(1/4)``.

    Parameters
    ----------
    length : float
    w : float

    Returns
    -------
    float
    """
    return (36.0 * (1.0 - w) * length**2 / w) ** 0.25


def _covers(region, a, b):
    """Whether the segment from `a` to `b` lies in `region` (with a rounding margin)."""
    import shapely
    from shapely.geometry import LineString, Point

    if np.allclose(a, b):
        return bool(region.covers(Point(a)))
    return bool(shapely.covers(region, LineString([tuple(a), tuple(b)])))


def _on_segment(seg, n=21):
    """Candidate waypoints along a shared cut segment, its ends kept off by 5 %."""
    s = np.linspace(0.05, 0.95, n)
    return [np.array(seg.interpolate(float(k), normalized=True).coords[0]) for k in s]


def _visibility_path(region, p, q, clearance, keep_out=None):
    """Shortest polygonal path from `p` to `q` inside `region` through corners of the
    region shrunk by `clearance` (simplified within it); None if there is none."""
    import shapely
    from shapely.geometry import LineString

    inner = region.buffer(-clearance).simplify(0.5 * clearance)
    corners = []
    for poly in getattr(inner, "geoms", [inner]):
        if poly.is_empty or poly.geom_type != "Polygon":
            continue
        for ring in [poly.exterior, *poly.interiors]:
            corners.extend(np.asarray(ring.coords)[:-1])
    if keep_out is not None:
        corners = [c for c in corners if not keep_out.intersects(Point(c))]
    nodes = np.array([np.asarray(p, float), np.asarray(q, float)]
                     + [np.asarray(c, float) for c in corners])

    def visible(i, j):
        lines = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
        return shapely.covers(region, lines)

    path = shortest_polyline(nodes, visible)
    return None if path is None else [nodes[k] for k in path]


def route(region, p, q, segments=(), clearance=0.1, keep_out=None):
    """The waypoints of a transfer from `p` to `q` (module notes).

    Parameters
    ----------
    region : shapely geometry
        The free region (field minus holes minus the discs that are walls);
        legs must lie in it.
    p, q : array_like, shape (2,)
    segments : sequence of shapely LineString
        The shared cut segments of the walk from the cell of `p` to the cell of
        `q`, in order.
    clearance : float
        How far corner waypoints keep from the region's boundary.
    keep_out : shapely geometry, optional
        Where no waypoint may lie (the discs inside the region).

    Returns
    -------
    points : list of ndarray, shape (2,)
        ``p``, the waypoints, ``q``.
    kind : str
        ``'straight'``, ``'cuts'`` or ``'cuts+corners'``; ``'unrouted'`` when
        some leg leaves the region and no corner path was found (the leg
        is kept straight and the dense check reports it).
    """
    from shapely.geometry import Point

    p, q = np.asarray(p, float), np.asarray(q, float)
    region = region.buffer(1e-9)
    if _covers(region, p, q):
        return [p, q], "straight"
    points = [p]
    targets = [np.array(s.interpolate(0.5, normalized=True).coords[0]) for s in segments] + [q]
    for k, seg in enumerate(segments):
        nxt = targets[k + 1]
        # a waypoint is a fixed state: never inside a disc (`keep_out`)
        cands = [c for c in _on_segment(seg)
                 if keep_out is None or not keep_out.intersects(Point(c))]
        if not cands:
            continue
        good = [c for c in cands if _covers(region, points[-1], c)]
        pool = good or cands
        points.append(min(pool, key=lambda c: np.hypot(*(c - points[-1])) + np.hypot(*(nxt - c))))
    points.append(q)
    out, kind = [points[0]], "cuts" if segments else "straight"
    for a, b in zip(points[:-1], points[1:]):
        if _covers(region, a, b):
            out.append(b)
            continue
        detour = _visibility_path(region, a, b, clearance, keep_out)
        if detour is None:
            kind = "unrouted"
            out.append(b)
        else:
            kind = "cuts+corners" if kind != "unrouted" else kind
            out.extend(detour[1:])
    return out, kind


def waypoint_states(xa, xb, points, w, at_rest=False, speeds=None):
    """The fixed states of a transfer from `xa` to `xb` through the interior `points`.

    A waypoint fixes the whole state, so each leg between two is a well-posed
    fixed-end-state problem; its velocity is a stated choice (the principle
    of optimality makes each leg optimal for its own end states, not the
    transfer over all waypoint states): along the bisector of its two legs
    (the path's direction there: at a corner round a disc, the tangent), at
    the mean speed of the shorter leg's rest-to-rest optimum
    (`rest_to_rest_time`), a speed the shorter leg can reach and lose again,
    or at rest with ``at_rest``.

    Parameters
    ----------
    xa, xb : array_like, shape (4,)
        End states (field frame).
    points : sequence of array_like, shape (2,)
        The path's positions, its ends included (``points[0]`` is ``xa``'s
        position, ``points[-1]`` ``xb``'s).
    w : float
    at_rest : bool
    speeds : array_like, shape (len(points) - 2,), optional
        The speeds at the interior points instead (the direction is still
        the bisector).

    Returns
    -------
    list of ndarray, shape (4,)
        ``xa``, one state per interior point, ``xb``.

    Examples
    --------
    >>> s = waypoint_states([0, 0, 0, 0], [2, 2, 0, 0], [(0, 0), (2, 0), (2, 2)], 0.5)
    >>> s[1].round(6).tolist()
    [2.0, 0.0, 0.408248, 0.408248]
    """
    pts = [np.asarray(p, dtype=float)[:2] for p in points]
    states = [np.asarray(xa, dtype=float)]
    for k in range(1, len(pts) - 1):
        prev, cur, nxt = pts[k - 1], pts[k], pts[k + 1]
        lens = [float(np.hypot(*(cur - prev))), float(np.hypot(*(nxt - cur)))]
        u = (nxt - prev) / max(float(np.hypot(*(nxt - prev))), 1e-300)
        if speeds is not None:
            speed = float(speeds[k - 1])
        else:
            speed = 0.0 if at_rest else min(lens) / rest_to_rest_time(min(lens), w)
        states.append(np.concatenate([cur, speed * u]))
    states.append(np.asarray(xb, dtype=float))
    return states


def leg_problem(xa, xb, w, obstacles, reach):
    """One leg as a `SliceProblem` in its own frame (origin at `xa`, ``x1`` towards `xb`).

    Parameters
    ----------
    xa, xb : array_like, shape (4,)
        End states in the field frame.
    w : float
    obstacles : sequence of Circle
        Field-frame discs; those within `reach` of the straight leg are kept.
    reach : float

    Returns
    -------
    frame : SliceFrame
    problem : SliceProblem
    ids : tuple of int
        Indices of the discs given to the problem.
    """
    xa, xb = np.asarray(xa, float), np.asarray(xb, float)
    d = xb[:2] - xa[:2]
    frame = SliceFrame(origin=xa[:2].copy(), angle=math.atan2(d[1], d[0]))
    length = float(np.hypot(*d))
    ids, local = [], []
    for j, ob in enumerate(obstacles):
        c = frame.to_local([[ob.x], [ob.y]])[:, 0]
        s = min(max(c[0], 0.0), length)
        if math.hypot(c[0] - s, c[1]) < ob.r + reach:
            ids.append(j)
            local.append(Circle(float(c[0]), float(c[1]), ob.r))
    x0 = np.concatenate([[0.0, 0.0], frame.rotation.T @ xa[2:]])
    xf = np.concatenate([[length, 0.0], frame.rotation.T @ xb[2:]])
    return frame, SliceProblem(x0, xf, w, obstacles=local), tuple(ids)


def _solve_leg(solver, problem):
    """The leg solved by the planner's solver; where that fails, by the direct solver
    alone, marked ``method='direct'``."""
    from ..ocp.direct import solve_direct
    from ..ocp.results import with_reason
    from ..ocp.verify import infeasible_result

    res = solver(problem)
    if res.success:
        return res
    first, tried = f"status {res.status}: {res.message}", list(res.get("attempts", ()))
    try:
        res = solve_direct(problem)
    except ValueError as exc:
        res = infeasible_result(with_reason("the leg failed, and the direct solve raised",
                                            f"{type(exc).__name__}: {exc}"), method="none",
                                sol=None, niter=0, n_nodes=0, continuation_steps=0, arcs=[],
                                solve_time=0.0, stage="direct solve")
        res["status"], res["success"] = 1, False
        res["attempts"] = tried + res["attempts"]
        return res
    res["message"] = with_reason(res.message, f"the indirect solve failed: {first}")
    res["attempts"] = tried + list(res.get("attempts", ()))
    return res


def _solve_legs(states, w, obstacles, solver, passage):
    """Each leg between consecutive states solved; ``(legs, dense path, ok, messages)``.
    With the passage's ``clock`` each leg is posed among the moving discs from the time
    the legs before it end."""
    legs, paths, ok, messages = [], [], True, []
    clock = passage.clock
    for k, (sa, sb) in enumerate(zip(states[:-1], states[1:])):
        length = float(np.hypot(*(sb[:2] - sa[:2])))
        reach = passage.reach
        try:
            frame, problem, ids = leg_problem(
                sa, sb, w, obstacles, 0.5 * length + passage.clearance if reach is None else reach)
            if clock is not None:
                problem = clock.in_frame(frame).pose(problem)
        except ValueError as exc:  # a waypoint in a disc: no such leg, reported
            ok = False
            messages.append(f"leg {k} not posed: {exc}")
            continue
        res = _solve_leg(solver, problem)
        if clock is not None:
            res["t0"] = clock.t
            if res.success:
                clock = clock.later(res.tf)
        legs.append({"frame": frame, "problem": problem, "result": res, "obstacle_ids": ids})
        if not res.success:
            ok = False
            messages.append(f"leg {k} failed (status {res.status}): {res.message}")
            continue
        t = np.linspace(0.0, float(res.tf), N_CHECK)
        paths.append(frame.to_field(np.asarray(res.sol(t), dtype=float)[:2]))
    return legs, (np.hstack(paths) if paths else np.zeros((2, 0))), ok, messages


from shapely.geometry import Point  # noqa: E402  (shapely is a core dependency)


class Passage(NamedTuple):
    """Where a transfer may go (`solve_transfer`).

    Attributes
    ----------
    region : shapely geometry, optional
        The free region the legs must stay in (`route`); None: one straight leg.
    segments : sequence of shapely LineString
        Shared cut segments of the walk, in order (`route`).
    clearance : float
        Corner clearance of `route`.
    field : Field, optional
        For the dense check of the boundary and holes.
    reach : float, optional
        Discs within this distance of a straight leg are its constraints
        (default: half the leg's length plus the clearance).
    clock : Clock, optional
        When: a plan with moving discs (`~pontryagin_cov.coverage.clock`); the
        transfer starts at its time, each leg among every moving disc from the
        time the legs before it end.
    """

    region: object = None
    segments: tuple = ()
    clearance: float = 0.1
    field: object = None
    reach: object = None
    clock: object = None


def solve_transfer(xa, xb, w, obstacles, solver, passage=Passage()):
    """A transfer from state `xa` to state `xb`, each leg an exact optimal-control problem.

    Parameters
    ----------
    xa, xb : array_like, shape (4,)
        Field-frame end states ``(x, y, vx, vy)``.
    w : float
        Time weight of the running cost.
    obstacles : sequence of Circle
        Every disc of the field (keep-out).
    solver : SliceSolver
        The planner's slice solver (`~pontryagin_cov.ocp.solvers.SliceSolver`).
    passage : Passage
        Where the transfer may go (default: one straight leg, no dense check).

    Returns
    -------
    TransferResult
    """
    from .metrics import penetration

    xa, xb = np.asarray(xa, float), np.asarray(xb, float)
    region, clearance, field = passage.region, passage.clearance, passage.field
    if region is None:
        points, kind = [xa[:2], xb[:2]], "straight"
    else:
        import shapely

        discs = [Point(o.x, o.y).buffer(o.r * 1.001 + 1e-9) for o in obstacles]
        points, kind = route(region, xa[:2], xb[:2], passage.segments, clearance,
                             keep_out=shapely.union_all(discs) if discs else None)
    # Drop repeated points (a waypoint on the end itself).
    pts = [points[0]]
    for pt in points[1:]:
        if np.hypot(*(pt - pts[-1])) > 1e-9:
            pts.append(pt)
    if len(pts) == 1:
        pts.append(xb[:2])
    at_rest = False
    while True:
        states = waypoint_states(xa, xb, pts, w, at_rest)
        legs, path, ok, messages = _solve_legs(states, w, obstacles, solver, passage)
        pen = (penetration(field, obstacles, path) if field is not None and path.size
               else {"boundary": 0.0, "holes": 0.0, "discs": 0.0})
        # A moving waypoint bends its legs, which know no walls: where that leaves
        # the field or enters a hole, the waypoints are passed at rest instead
        # (each leg then the straight segment the route checked, bent only by discs).
        if at_rest or len(pts) == 2 or max(pen["boundary"], pen["holes"]) <= 1e-9:
            break
        at_rest = True
    total = (lambda key: float(sum(leg["result"][key] for leg in legs))) if ok else \
        (lambda key: float("nan"))
    message = (f"transfer: {len(legs)} leg{'s' if len(legs) != 1 else ''} ({kind}"
               + (", waypoints at rest)" if at_rest else ")")
               + ("" if ok else "; " + "; ".join(messages)))
    if kind == "unrouted":
        message += "; a leg leaves the free region (no corner path found)"
    return TransferResult(success=ok, status=0 if ok else 1, message=message,
                          waypoints=np.array(pts), route=kind, legs=legs, at_rest=at_rest,
                          tf=total("tf"), cost=total("cost"), energy=total("energy"),
                          path=path, penetration=pen)
