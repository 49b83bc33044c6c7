"""The geometric seed: a slice's first guess bent round its discs by a shortest path.

The direct solver starts, by default, from the closed-form free extremal. On
the hard slices that extremal runs deep through large or overlapping discs,
and an NLP started there must push the whole path out of them: its iterates
can stall inside, run away, or end on the far side of a wall of discs. The
lateral seed (`~pontryagin_cov.ocp.lateral`) helps where the path deviates a
little from the free one; where it must go a long way round, it does not.

This seed answers the geometric half of the question first: where does a
path round the discs go? It is the shortest path in the plane from the start
to the end position round the discs grown by a small clearance, inside the
slice's corridor, x1 bounds and half-planes (a visibility graph searched by
Dijkstra, `~pontryagin_cov.ocp.routes.DiscRoutes`), pulled taut so that it
bends once per disc it passes. The dynamics half is then the free
extremal's: the path's corners become waypoint states (the position, and a
velocity along the bisector of the two legs at the free extremal's mean
speed), and each leg between consecutive states is the closed-form free
extremal of its own ends (a cubic, with its own optimal time; with a fixed
final time the legs' times are scaled to it). Where the straight segment
between the ends passes every disc, the seed is that segment run at the free
extremal's pace (`StraightSeed`): unlike the free extremal, it stays in the
corridor. Either guess is continuous in state and costate, and free of any
solve: a few milliseconds.

It is only a seed: the direct NLP and then the exact multi-arc solve, each
with its own verdict, decide what it is worth.
"""

import numpy as np

from .guess import FreeExtremal, free_extremal
from .routes import DiscRoutes

__all__ = ["GeometricSeed", "StraightSeed", "geometric_seed", "turns_back", "SEED_CLEARANCES"]

#: Clearances of the shortest path from the discs' edges (problem units), tried
#: in order: a path a little off the discs first, then one that squeezes
#: through gaps narrower than the first.
SEED_CLEARANCES = (0.05, 0.005)
_EXTENT = 1e3  # half-width of the box that stands for an unbounded side of the region


class GeometricSeed:
    """A piecewise free-extremal trajectory through waypoint states.

    Callable as a guess: ``seed(t)`` (or ``seed.sol(t)``) gives ``y = (x, lam)``
    with shape (8, m) for ``0 <= t <= tf``, and ``seed.tf`` the final time.

    Parameters
    ----------
    legs : sequence of FreeExtremal
        Consecutive legs, each from its start state to its end state.
    points : ndarray, shape (k, 2)
        The path's corners (start and end included), for plotting and tests.
    """

    def __init__(self, legs, points):
        self.legs = list(legs)
        self.points = np.asarray(points, dtype=float)
        self.breaks = np.concatenate([[0.0], np.cumsum([leg.tf for leg in self.legs])])
        self.tf = float(self.breaks[-1])
        self.sol = self

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, len(self.legs) - 1)
        out = np.empty((8, t.size))
        for i in np.unique(k):
            at = k == i
            out[:, at] = self.legs[i](t[at] - self.breaks[i])
        return out


def turns_back(problem, free, n=4001):
    """Whether the free extremal ``free`` of ``problem`` turns back along its chord
    (its projection on the chord from start to end is not increasing at ``n``
    samples: the lateral seed's scan, `~pontryagin_cov.ocp.lateral.N_SCAN`).

    Such a free extremal is a poor seed for the whole path: it is not a graph
    over its chord (the lateral seed refuses it for that reason), and a direct
    solve started there has to undo a loop as well as leave the discs. The
    route (`~pontryagin_cov.ocp.indirect`) then tries the geometric seed sooner.

    Parameters
    ----------
    problem : SliceProblem
    free : callable
        The free extremal: ``free(t)`` gives its states (rows 0 and 1 the
        position), ``free.tf`` its final time.
    n : int
        Samples of the scan.

    Returns
    -------
    bool
    """
    chord = problem.xf[:2] - problem.x0[:2]
    length = float(np.hypot(*chord))
    if length == 0.0:
        return True
    y = np.asarray(free(np.linspace(0.0, free.tf, n)), dtype=float)
    s = (chord / length) @ (y[:2] - problem.x0[:2, None])
    return bool(np.any(np.diff(s) <= 0.0))


def _region(problem):
    """The slice's keep-in region as a shapely polygon: its corridor, x1 bounds and
    half-planes inside a large box round the ends and the discs."""
    from shapely.geometry import Polygon, box

    pts = [problem.x0[:2], problem.xf[:2]] + [(o.x, o.y) for o in problem.obstacles]
    centre = np.mean(pts, axis=0)
    big = box(*(centre - _EXTENT), *(centre + _EXTENT))
    region = big
    for con in problem.constraints:
        if con.kind != "halfplane":
            continue
        n1, n2, c = con.params   # n . p >= c: the box's half beyond the line
        foot = np.array([n1, n2]) * c
        along = np.array([-n2, n1]) * 4 * _EXTENT
        inward = np.array([n1, n2]) * 4 * _EXTENT
        half = Polygon([foot - along, foot + along, foot + along + inward, foot - along + inward])
        region = region.intersection(half)
    return region


def _waypoint_states(points, speed):
    """States at the path's interior corners: the position, and ``speed`` along the
    bisector of the incoming and outgoing legs."""
    states = []
    for a, p, b in zip(points[:-2], points[1:-1], points[2:]):
        d_in, d_out = p - a, b - p
        d = d_in / max(np.hypot(*d_in), 1e-12) + d_out / max(np.hypot(*d_out), 1e-12)
        norm = np.hypot(*d)
        v = speed * d / norm if norm > 1e-9 else np.zeros(2)
        states.append(np.concatenate([p, v]))
    return states


class StraightSeed:
    """The straight segment between the ends, run at the free extremal's pace.

    Callable as a guess, like `GeometricSeed`. The position at time ``t`` lies
    on the segment at the share of its length that the free extremal has
    travelled (its arc length) by then, so the seed stays in every convex
    region that holds both ends (a corridor, half-planes), where the free
    extremal, carried by its end velocities, can overshoot. The velocities,
    the control and the costates (``lam_v = -2 (1 - w) u``, ``lam_p = -lam_v'``)
    are differences of a table of 401 times, interpolated linearly.

    Parameters
    ----------
    problem : SliceProblem
    free : FreeExtremal
        The problem's free extremal (its final time and pace).
    """

    def __init__(self, problem, free):
        t = np.linspace(0.0, free.tf, 401)
        y = free(t)
        step = np.hypot(np.diff(y[0]), np.diff(y[1]))
        share = np.concatenate([[0.0], np.cumsum(step)])
        share = share / share[-1] if share[-1] > 0 else t / free.tf
        p0, pf = problem.x0[:2], problem.xf[:2]
        pos = p0[:, None] + share[None, :] * (pf - p0)[:, None]
        vel = np.gradient(pos, t, axis=1)
        lam_v = -2.0 * (1.0 - problem.w) * np.gradient(vel, t, axis=1)
        lam_p = -np.gradient(lam_v, t, axis=1)
        self.t, self.table = t, np.vstack([pos, vel, lam_p, lam_v])
        self.tf = float(free.tf)
        self.points = np.array([p0, pf])
        self.sol = self

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.array([np.interp(t, self.t, row) for row in self.table])


def _corner_seed(problem, free, pts, clearance):
    """A `GeometricSeed` through the corners ``pts`` (start and end included)."""
    p0, pf = problem.x0[:2], problem.xf[:2]
    speed = max(float(np.hypot(*(pf - p0))), 1e-6) / free.tf
    states = [problem.x0] + _waypoint_states(pts, speed) + [problem.xf]
    legs = [FreeExtremal(a, b, problem.w) for a, b in zip(states[:-1], states[1:])]
    if problem.tf is not None:
        scale = problem.tf / sum(leg.tf for leg in legs)
        legs = [FreeExtremal(a, b, problem.w, tf=leg.tf * scale)
                for a, b, leg in zip(states[:-1], states[1:], legs)]
    seed = GeometricSeed(legs, pts)
    return seed, (f"a shortest path round the discs ({len(pts) - 2} corner(s), clearance "
                  f"{clearance:g}), tf = {seed.tf:.4g}")


def geometric_seed(problem, free=None):
    """The geometric seed of ``problem`` (see the module notes), or None with the reason.

    Parameters
    ----------
    problem : SliceProblem
    free : FreeExtremal, optional
        The problem's free extremal (computed when omitted), with the final
        time fixed if the problem's is.

    Returns
    -------
    seed : GeometricSeed, StraightSeed or None
        A `StraightSeed` where the straight segment between the ends passes
        every disc, a `GeometricSeed` through the corners of the shortest
        path round them otherwise; None when no path round the discs stays in
        the region.
    why : str
        What the seed is (its corners and final time), or why there is none.
    """
    free = free_extremal(problem) if free is None else free
    p0, pf = problem.x0[:2], problem.xf[:2]
    pts, clearance = np.array([p0, pf]), 0.0
    if problem.obstacles:
        region = _region(problem)
        for clearance in SEED_CLEARANCES:
            routes = DiscRoutes(problem.obstacles, clearance, keep=region)
            found = routes.path(p0, pf)
            if found is not None:
                pts = np.array(routes.pulled(found, 0.5 * clearance))
                break
        else:
            return None, "no path round the discs stays in the corridor"
    if len(pts) > 2:
        return _corner_seed(problem, free, pts, clearance)
    seed = StraightSeed(problem, free)
    return seed, f"the straight segment between the ends at the free extremal's pace, tf = {seed.tf:.4g}"
