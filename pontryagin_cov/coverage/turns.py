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
parallel to it bounds ``x2`` from below, and an edge perpendicular to it
bounds ``x1``, so on a rectangle every edge is a constraint of the
`SliceProblem`. An edge at another angle is not a constraint of the problem:
the solution is measured against it, and a turn that leaves the headland
there fails, saying so (``headland_excess``). The slice solver
(`~pontryagin_cov.ocp.indirect.solve_indirect`) solves the exact extremal,
multi-arc where a constraint is active: between two sweeps that end at speed
``v`` the turn touches the headland's edge and runs along it (a boundary arc
of the second-order constraint ``x2 <= h``, enclosed by two touch points)
when ``h`` is below the free turn's reach.

With ``h = 0`` a piece that ends on the field edge moving outwards has no
feasible turn: the sweeps then end at rest (`plan_coverage` sets
``boundary_speed = 0``), and the turn is a rest-to-rest move inside the field.
"""

import math

import numpy as np

from ..exceptions import CONSTRAINT_VIOLATED
from ..ocp.problem import Circle, SliceProblem
from ..ocp.results import SliceResult
from .metrics import path_length

__all__ = ["TurnFrame", "turn_problem", "solve_turn", "plan_turns", "optimal_turns",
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
    e = field.edges
    L = np.hypot(e[:, 0], e[:, 1])
    return np.column_stack([e[:, 1] / L, -e[:, 0] / L]), np.asarray(field.vertices)


def headland_excess(field, headland, xy):
    """How far the points ``xy`` go beyond the headland of width ``headland``: the
    largest ``n_j . (p - v_j) - h`` over the edges (<= 0 inside; ``-inf`` for an
    unbounded headland).

    Parameters
    ----------
    field : Field
    headland : float
        Width ``h`` beyond the edges.
    xy : array_like, shape (2, m)
        Field points.
    """
    if not math.isfinite(headland):
        return -math.inf
    n, v = _outward(field)
    xy = np.asarray(xy, dtype=float).reshape(2, -1)
    d = n @ xy - np.sum(n * v, axis=1)[:, None]
    return float(np.max(d) - headland)


def _edge_of(field, xa):
    """The field edge a piece ends on: among the edges through its end point, the
    one its velocity leaves most steeply; else the nearest edge."""
    n, v = _outward(field)
    d = np.sum(n * (xa[:2] - v), axis=1)  # <= 0 inside
    scale = max(float(np.ptp(field.vertices, axis=0).max()), 1.0)
    on = np.flatnonzero(np.abs(d) <= 1e-9 * scale)
    if on.size:
        return int(on[np.argmax(n[on] @ xa[2:])])
    return int(np.argmax(d))


def turn_frame(field, xa, xb):
    """The `TurnFrame` of a turn from field state ``xa`` to ``xb`` (see the module notes)."""
    n_all, _ = _outward(field)
    n = n_all[_edge_of(field, xa)]
    e = np.array([n[1], -n[0]])
    if float(e @ (xb[:2] - xa[:2])) < 0:
        e = -e
    return TurnFrame(xa[:2], np.column_stack([e, n]))


def turn_problem(xa, xb, w, field, obstacles=(), headland=math.inf, discs=None, edges=None):
    """The turn from field state ``xa`` to ``xb`` as a `SliceProblem` in its own frame.

    Parameters
    ----------
    xa, xb : array_like, shape (4,)
        End state of one piece and start state of the next (field frame).
    w : float
    field : Field
    obstacles : sequence of Circle
        The plan's discs (field frame).
    headland : float
        Width ``h >= 0`` beyond the field edges (``inf``: no headland).
    discs : sequence of int, optional
        Which obstacles are constraints (default: all).
    edges : sequence of int, optional
        Which field edges' headlands are constraints (default: all that the
        frame can state).

    Returns
    -------
    frame : TurnFrame
    problem : SliceProblem
    free_edges : list of int
        Edges whose headland is not a constraint of ``problem`` (not among
        ``edges``, or not parallel or perpendicular to the frame's axes):
        measured after the solve.
    """
    xa = np.asarray(xa, dtype=float)
    xb = np.asarray(xb, dtype=float)
    frame = turn_frame(field, xa, xb)
    bounds = {0: [None, None], 1: [None, None]}
    free_edges = []
    if math.isfinite(headland):
        n_all, v_all = _outward(field)
        for j, (nj, vj) in enumerate(zip(n_all, v_all)):
            m = frame.R.T @ nj            # the edge's normal in the turn frame
            c = headland + float(nj @ (vj - frame.origin))   # m . q <= c
            axis = int(np.argmax(np.abs(m)))
            if abs(abs(m[axis]) - 1.0) > 1e-12 or (edges is not None and j not in edges):
                free_edges.append(j)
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

    problem = SliceProblem(frame.state_to_local(xa)[:, 0], frame.state_to_local(xb)[:, 0], w,
                           corridor=pair(bounds[1]), x1_bounds=pair(bounds[0]),
                           obstacles=circles)
    return frame, problem, free_edges


def _near_discs(field, obstacles, xa, xb, w):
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
    for i, ob in enumerate(obstacles):
        if float(np.min(np.hypot(xy[0] - ob.x, xy[1] - ob.y))) - ob.r < margin:
            out.append(i)
    return out


def _near_edges(field, headland, xa, xb, w):
    """The field edges whose headland the free turn comes near (within the larger of
    its chord and its reach): the edges a turn is first solved with (`solve_turn`
    adds any other edge the solution crosses)."""
    from ..ocp.guess import FreeExtremal

    if not math.isfinite(headland):
        return []
    free = FreeExtremal(xa, xb, w)
    xy = np.column_stack([free(np.linspace(0.0, free.tf, 201))[:2], xa[:2], xb[:2]])
    chord = float(np.hypot(*(xb[:2] - xa[:2])))
    reach = float(np.max(np.hypot(xy[0] - xa[0], xy[1] - xa[1])))
    n, v = _outward(field)
    d = n @ xy - np.sum(n * v, axis=1)[:, None] - headland   # <= 0 inside the headland
    return [int(j) for j in np.flatnonzero(np.max(d, axis=1) > -max(chord, reach, 1e-3))]


def _edge_excess(field, headland, xy):
    """``n_j . (p - v_j) - h`` maximised over the points, per edge (n,)."""
    n, v = _outward(field)
    return np.max(n @ xy - np.sum(n * v, axis=1)[:, None], axis=1) - headland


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
                    for p, q in zip(a.obstacles, b.obstacles)))


def solve_turn(xa, xb, w, field, obstacles=(), headland=math.inf, guess=None, options=None,
               solved=None):
    """One turn, solved exactly by `~pontryagin_cov.ocp.indirect.solve_indirect`.

    Parameters
    ----------
    xa, xb, w, field, obstacles, headland
        As for `turn_problem`.
    guess : SliceResult, optional
        A solved turn of the same shape in its own frame (the previous turn):
        it seeds the constrained solve, which verifies it like any seed.
    options : dict, optional
        Keyword options of `solve_indirect`.
    solved : list of SliceResult, optional
        Turns solved before (`plan_turns`): a turn whose problem has the same
        data to 1e-12 takes that solution instead of solving it again (on a
        rectangle the turns between sweeps are one problem in their frames).

    Returns
    -------
    SliceResult
        In the turn's frame, with ``frame`` (`TurnFrame`), ``problem``,
        ``headland``, ``free_edges``, ``headland_excess`` (how far the path
        goes beyond the headland, <= 0 inside), ``discs`` (the obstacles
        that were constraints) and ``edges`` (the field edges whose headland
        was). The first solve takes the discs and the edges the free turn
        comes near; a solution that enters another disc, or crosses the
        headland of another edge the frame can state, is solved again with it
        (at most three times); one that leaves the headland at an edge the
        frame cannot state fails with status 2 (`CONSTRAINT_VIOLATED`).
    """
    from ..ocp.indirect import solve_indirect  # SymPy only when a turn is solved

    xa = np.asarray(xa, dtype=float)
    xb = np.asarray(xb, dtype=float)
    options = dict(options or {})
    discs = _near_discs(field, obstacles, xa, xb, w)
    edges = _near_edges(field, headland, xa, xb, w)
    for _ in range(4):
        frame, problem, free_edges = turn_problem(xa, xb, w, field, obstacles, headland, discs,
                                                  edges)
        same = next((r for r in solved or () if _same_problem(r["problem"], problem)), None)
        if same is not None:
            res = SliceResult(same)   # the same problem's solution, its own record
            res["reused"] = True
        else:
            if guess is not None and not (
                    np.allclose(guess["problem"].x0, problem.x0, atol=1e-6)
                    and np.allclose(guess["problem"].xf, problem.xf, atol=1e-6)):
                guess = None
            res = solve_indirect(problem, guess=guess, **options)
            res["reused"] = False
        res["problem"] = problem
        if not res.success:
            break
        xy = frame.to_field(res.sol(_dense(res))[:2])
        missing = [i for i in range(len(obstacles)) if i not in discs and float(
            np.min(np.hypot(xy[0] - obstacles[i].x, xy[1] - obstacles[i].y))) < obstacles[i].r]
        stateable = set(free_edges) - set(_unstateable(field, frame))
        crossed = [j for j in stateable if _edge_excess(field, headland, xy)[j] > 0.0]
        if not missing and not crossed:
            break
        discs = sorted(discs + missing)
        edges = sorted(edges + crossed)
        guess = None
    res["frame"] = frame
    res["headland"] = float(headland)
    res["free_edges"] = free_edges
    res["discs"] = list(discs)
    res["edges"] = list(edges)
    excess = (headland_excess(field, headland, frame.to_field(res.sol(_dense(res))[:2]))
              if res.get("sol") is not None and np.isfinite(res.tf) and res.tf > 0
              else math.nan)
    res["headland_excess"] = excess
    if res.success and excess > HEADLAND_TOL:
        res["success"] = False
        res["status"] = CONSTRAINT_VIOLATED
        res["message"] = (f"the turn leaves the headland by {excess:.3g} at a field edge "
                          f"{free_edges} that is not a constraint of its frame")
    return res


def _unstateable(field, frame):
    """The edges whose normal is neither axis of the frame (no constraint of its problem)."""
    n_all, _ = _outward(field)
    m = np.abs(n_all @ frame.R)           # rows: |normal . e1|, |normal . e2|
    return [j for j in range(len(n_all)) if abs(float(m[j].max()) - 1.0) > 1e-12]


def _dense(res, n=2001):
    return np.linspace(0.0, float(res.tf), n)


def plan_turns(ends, w, field, obstacles=(), headland=math.inf, options=None):
    """The turns between consecutive pieces.

    Parameters
    ----------
    ends : list of ((kind, index), (kind, index), xa, xb)
        For each pair of consecutive pieces, their names and the end state of
        the first and the start state of the second (field frame).
    w, field, obstacles, headland
        As for `turn_problem`.
    options : dict, optional
        Keyword options of `solve_indirect`.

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
    for after, before, xa, xb in ends:
        res = solve_turn(xa, xb, w, field, obstacles, headland, guess=seed, options=options,
                         solved=solved)
        res["after"], res["before"] = tuple(after), tuple(before)
        if res.success and not res["reused"]:
            solved.append(res)
            seed = res if res.get("seed") not in ("free", "none", None) else None
        out.append(res)
    return out


def optimal_turns(geometry, w, field, obstacles=(), headland=math.inf, n_samples=101,
                  options=None):
    """The turns between consecutive solved sweeps, and their paths.

    Parameters
    ----------
    geometry : list of SweepSlice
        The sweeps, in order, with their problems (None where infeasible).
    w : float
        Time weight of the running cost.
    field : Field
    obstacles : sequence of Circle
    headland : float
    n_samples : int
        Points of each turn path.
    options : dict, optional

    Returns
    -------
    turns : list of SliceResult
        One per pair of consecutive feasible sweeps (see `plan_turns`).
    paths : list of ndarray, shape (2, m)
        The turn paths; a straight segment where a turn failed.
    """
    live = [sl for sl in geometry if sl.problem is not None]
    ends = []
    for a, b in zip(live[:-1], live[1:]):
        xa = a.frame.state_to_field(a.problem.xf)[:, 0]
        xb = b.frame.state_to_field(b.problem.x0)[:, 0]
        ends.append((("sweep", a.index), ("sweep", b.index), xa, xb))
    turns = plan_turns(ends, w, field, obstacles, headland, options)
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
