"""The repair tour's routes (issue 25): a visibility graph round the discs grown by a
clearance (`ocp.routes.DiscRoutes`, Dijkstra), the vectorised free times that rank the
tour's candidates (`guess.free_times`), the lazy ranking, and a tour whose transfer is
routed round a disc and solved exactly."""

import math

import numpy as np
import pytest
from shapely.geometry import box

from pontryagin_cov import Circle, random_obstacles
from pontryagin_cov.coverage import repair
from pontryagin_cov.coverage.field import Field
from pontryagin_cov.coverage.metrics import swath
from pontryagin_cov.coverage.transfers import waypoint_states
from pontryagin_cov.ocp.routes import ROUTE_SIDES, DiscRoutes, shortest_polyline
from pontryagin_cov.ocp.guess import FreeExtremal, free_times
from pontryagin_cov.coverage.problem import CoverageProblem
from pontryagin_cov.ocp.solvers import SliceSolver

#: The radius of the circle a grown disc's polygon holds, per unit of grown radius.
INSCRIBED = math.cos(math.pi / ROUTE_SIDES)


def length(pts):
    pts = np.asarray(pts, dtype=float)
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))


def dense(pts, n=400):
    """Points along the polyline, ``n`` per segment (its corners included)."""
    pts = np.asarray(pts, dtype=float)
    s = np.linspace(0.0, 1.0, n)[:, None]
    return np.vstack([a + s * (b - a) for a, b in zip(pts[:-1], pts[1:])])


def clearance(pts, discs):
    """The least distance from the dense polyline to each disc's centre, less nothing."""
    xy = dense(pts)
    return np.array([np.min(np.hypot(xy[:, 0] - d.x, xy[:, 1] - d.y)) for d in discs])


def tangent_arc_tangent(p, q, c, R):
    """The shortest path from p to q outside the circle (c, R): two tangents and the arc
    between them (the segment p-q crosses the circle)."""
    p, q, c = (np.asarray(v, dtype=float) for v in (p, q, c))
    d1, d2 = np.hypot(*(p - c)), np.hypot(*(q - c))
    angle = math.acos(float(np.dot(p - c, q - c)) / (d1 * d2))
    return (math.sqrt(d1**2 - R**2) + math.sqrt(d2**2 - R**2)
            + R * (angle - math.acos(R / d1) - math.acos(R / d2)))


@pytest.mark.parametrize("p, q", [((-1.5, 0.3), (3.2, 0.9)), ((-2.0, 0.5), (4.0, 0.5)),
                                  ((1.0, -1.6), (1.3, 2.4))])
def test_a_route_round_one_disc_is_the_tangent_arc_tangent_path(p, q):
    disc, delta = Circle(1.0, 0.5, 0.4), 0.2
    grown = disc.r + delta
    pts = DiscRoutes([disc], delta).path(p, q)
    assert np.allclose(pts[0], p) and np.allclose(pts[-1], q) and len(pts) > 2
    # the path keeps outside the circle the polygon holds, so it is no shorter than the
    # closed form round that circle, and no longer than round the grown circle itself
    # (which holds the polygon): the two differ by the polygonisation alone
    lo = tangent_arc_tangent(p, q, (disc.x, disc.y), grown * INSCRIBED)
    hi = tangent_arc_tangent(p, q, (disc.x, disc.y), grown)
    assert lo - 1e-12 <= length(pts) <= hi + 1e-12
    assert hi - lo < 0.005 * hi
    assert clearance(pts, [disc])[0] >= grown * INSCRIBED * (1 - 1e-9)


def test_a_route_between_two_discs_is_no_longer_than_any_feasible_polyline():
    # the grown discs leave a gap of 0.23 between them: over, under or through it
    discs = [Circle(0.0, 0.0, 0.5), Circle(1.6, 0.3, 0.6)]
    delta = 0.15
    p, q = np.array([-2.0, 0.1]), np.array([3.5, 0.2])
    pts = DiscRoutes(discs, delta).path(p, q)
    best = length(pts)
    assert np.all(clearance(pts, discs) >= (np.array([d.r for d in discs]) + delta)
                  * INSCRIBED * (1 - 1e-9))
    # any polyline that keeps out of the grown circles keeps out of their polygons, and
    # the route is the shortest such: none of many random ones is shorter
    rng = np.random.default_rng(7)
    feasible = []
    for _ in range(4000):
        mid = rng.uniform((-2.5, -1.5), (4.0, 1.8), size=(rng.integers(1, 3), 2))
        alt = np.vstack([p, mid, q])
        if np.all(clearance(alt, discs) >= np.array([d.r for d in discs]) + delta):
            feasible.append(length(alt))
    assert len(feasible) > 200
    assert best <= min(feasible) + 1e-12
    # and it is a real detour: longer than the straight line through the discs
    assert best > np.hypot(*(q - p)) + 0.05


def test_the_route_over_a_few_discs_is_the_route_over_all_of_them():
    """The graph holds only the discs the path meets (added as it meets them): the path
    is the one of the graph of every disc."""
    field = Field.rectangle(6.0, 6.0)
    discs = random_obstacles(field, 40, seed=3)
    routes = DiscRoutes(discs, 0.125)
    every = np.arange(len(discs))
    rng = np.random.default_rng(1)
    grown = np.array([d.r for d in discs]) + 0.125
    centres = np.array([[d.x, d.y] for d in discs])
    n_detours = 0
    for _ in range(6):
        ends = []
        while len(ends) < 2:
            pt = rng.uniform(0.2, 5.8, size=2)
            if np.all(np.hypot(*(centres - pt).T) > grown):
                ends.append(pt)
        lazy = routes.path(*ends)
        nodes = routes._nodes(np.array(ends), every)
        full = shortest_polyline(nodes, lambda i, j: routes._free(nodes, i, j, every))
        assert lazy is not None and full is not None
        assert length(lazy) == pytest.approx(length(nodes[full]), rel=1e-12)
        n_detours += len(lazy) > 2
    assert n_detours >= 3   # the pairs do meet discs


def test_a_pulled_route_keeps_its_margin_with_fewer_corners():
    disc, delta = Circle(1.0, 0.5, 0.4), 0.2
    routes = DiscRoutes([disc], delta)
    pts = routes.path((-2.0, 0.5), (4.0, 0.5))
    pulled = routes.pulled(pts, 0.5 * delta)
    assert 2 < len(pulled) < len(pts)
    # a subsequence of the route's corners, ends kept, each segment 0.1 off the disc
    assert all(any(np.array_equal(c, d) for d in pts) for c in pulled)
    assert np.array_equal(pulled[0], pts[0]) and np.array_equal(pulled[-1], pts[-1])
    assert clearance(pulled, [disc])[0] >= disc.r + 0.5 * delta
    # and no corner is left that the margin would let it drop
    for k in range(1, len(pulled) - 1):
        skip = [pulled[k - 1], pulled[k + 1]]
        assert clearance(skip, [disc])[0] < disc.r + 0.5 * delta


def test_a_goal_in_a_gap_narrower_than_the_clearance_is_reached():
    """A repair pass of the 20 x 20 field (seed 3) starts in a gap of 0.063 between two
    discs, inside both grown discs: every way out comes nearer one of them than the
    start is, so the route leaves it passing the discs at their edges."""
    discs = [Circle(0.0, 0.0, 0.21089), Circle(0.4318, -0.11332, 0.17237)]
    start, goal = np.array([0.2207, -0.05632]), np.array([-6.0, 14.0])
    pts = DiscRoutes(discs, 0.125).path(goal, start)
    assert pts is not None and np.allclose(pts[-1], start)
    gaps = clearance(pts, discs) - np.array([d.r for d in discs])
    assert np.all(gaps >= np.array([d.r for d in discs]) * 1e-3)   # never into a disc
    assert np.min(gaps) < 0.125                                     # inside the clearance


def test_a_goal_walled_in_by_discs_is_not_reached():
    ring = [Circle(1.2 * math.cos(a), 1.2 * math.sin(a), 0.45)
            for a in np.linspace(0.0, 2 * math.pi, 12, endpoint=False)]
    routes = DiscRoutes(ring, 0.05)
    assert routes.path((3.0, 0.0), (0.0, 0.0)) is None
    inside = routes.path((0.1, 0.0), (-0.2, 0.1))        # inside the ring: straight
    assert len(inside) == 2


def test_a_route_stays_in_its_keep_in_region():
    disc, delta = Circle(0.0, 0.0, 0.5), 0.2
    p, q = (-2.0, -0.2), (2.0, -0.2)
    free = DiscRoutes([disc], delta).path(p, q)
    assert min(y for _, y in free) < -0.6                  # round the disc's lower side
    keep = box(-3.0, -0.5, 3.0, 3.0)
    kept = DiscRoutes([disc], delta, keep=keep).path(p, q)
    assert min(y for _, y in kept) >= -0.5                 # the upper side, inside
    assert length(kept) > length(free)


def test_shortest_polyline_is_dijkstras():
    nodes = np.array([[0.0, 0.0], [4.0, 0.0], [1.0, 1.0], [3.0, 1.0], [2.0, -0.2]])
    # the straight edge, the diagonals 0-3 and 1-2, and node 4's edges but one are
    # blocked: over the top, 0 -> 2 -> 3 -> 1 (4.83), not 0 -> 4 (a dead end)
    blocked = {(0, 1), (0, 3), (1, 2), (1, 4), (2, 4), (3, 4)}
    path = shortest_polyline(nodes, lambda i, j: np.array(
        [(a, b) not in blocked for a, b in zip(i, j)]))
    assert path == [0, 2, 3, 1]
    assert shortest_polyline(nodes, lambda i, j: np.zeros(i.size, dtype=bool)) is None


def test_waypoint_states_move_along_the_path():
    states = waypoint_states([0, 0, 1, 0], [3, 4, 0, 0], [(0, 0), (3, 0), (3, 4)], 0.5)
    v = states[1][2:]
    assert np.allclose(states[1][:2], (3.0, 0.0))
    assert np.allclose(v / np.hypot(*v), np.array([3.0, 4.0]) / 5.0)   # the bisector
    T = (36 * 0.5 * 9 / 0.5) ** 0.25                 # rest-to-rest over the shorter leg, 3
    assert np.hypot(*v) == pytest.approx(3.0 / T, rel=1e-12)


@pytest.mark.parametrize("w", [0.1, 0.5, 0.9])
def test_free_times_are_the_free_extremals(w):
    rng = np.random.default_rng(4)
    x0, xf = rng.normal(size=(300, 4)), rng.normal(size=(300, 4))
    t = free_times(x0, xf, w)
    ref = np.array([FreeExtremal(a, b, w).tf for a, b in zip(x0, xf)])
    assert np.max(np.abs(t / ref - 1.0)) < 1e-12
    one = free_times(x0[0], xf[:3], w)                # broadcast from one state
    assert np.allclose(one, [FreeExtremal(x0[0], b, w).tf for b in xf[:3]], rtol=1e-12)
    assert np.isnan(free_times([1.0, 2.0, 0.0, 0.0], [1.0, 2.0, 0.0, 0.0], w)[0])


def _tour_inputs():
    """A start moving along +x, a disc ahead of it, a pass behind the disc and a pass
    clear above: the discs, the passes ``todo`` and the candidates."""
    discs = repair._Discs([Circle(1.5, 0.0, 0.3)], 0.125, None)
    todo = [(0, 0.1, np.array([2.2, 0.0]), np.array([3.0, 0.0])),
            (1, 0.1, np.array([0.0, 1.8]), np.array([1.0, 1.8]))]
    return discs, todo, repair._candidates(todo, 1.0, 0.0, discs, 0.125)


def test_the_ranking_takes_the_least_routed_time_and_routes_few(monkeypatch):
    discs, todo, cands = _tour_inputs()
    state = np.array([0.0, 0.0, 1.0, 0.0])
    alive = np.ones(len(todo), dtype=bool)
    rows = np.flatnonzero(~cands["excluded"])
    brute = {int(k): repair._transfer_states(state, cands["targets"][k], 0.5, discs)[1]
             for k in rows}
    calls = []
    real = repair._transfer_states
    monkeypatch.setattr(repair, "_transfer_states",
                        lambda *a: calls.append(1) or real(*a))
    row, states = repair._Ranking(state, cands, alive, discs, 0.5).best(alive)
    assert brute[row] == min(brute.values())
    # the free extremal towards the pass behind the disc runs through it: that pass is
    # reached round the disc, and the one above is nearer in routed time
    assert any(brute[k] > free_times(state, cands["targets"][k], 0.5)[0] + 1e-6
               for k in rows if cands["job"][k] == 0)
    assert len(calls) < len(rows)


def test_a_repair_transfer_round_a_disc_is_solved_and_keeps_out_of_it():
    """A pass behind a disc: the tour's transfer runs round it through the corners of
    the route, each leg an exact problem, none entering the disc; the pass covers it."""
    disc = Circle(1.6, 0.5, 0.3)
    strip = box(2.6, 0.45, 3.6, 0.55)
    r = 0.125

    def residue_of(paths):
        out = strip
        for q in paths:
            out = out.difference(swath(q, r))
        return out

    start = np.array([0.0, 0.5, 1.0, 0.0])
    ext = FreeExtremal(start, np.array([2.6 + 0.12, 0.5, 1.0, 0.0]), 0.5)
    xy = ext(np.linspace(0.0, ext.tf, 200))[:2]
    assert np.min(np.hypot(xy[0] - disc.x, xy[1] - disc.y)) < disc.r   # straight: blocked
    problem = CoverageProblem(Field.rectangle(6.0, 2.0, origin=(-1.0, -0.5)), r, [disc],
                              headland=math.inf, boundary_speed=1.0)
    res = repair.plan_repairs(problem, repair.TourSpec(start, residue_of, 10.0), SliceSolver(),
                              0.0)
    assert res.success and res.n_passes == 1 and res.failed == 0 and res.blocked == 0
    kinds = [s.kind for s in res.segments]
    assert kinds[-1] == "pass" and kinds.count("transfer") >= 2   # through a corner
    prev = start
    for seg in res.segments:
        t = np.linspace(0.0, float(seg.result.tf), 20001)
        y = seg.frame.state_to_field(np.asarray(seg.result.sol(t), dtype=float)[:4])
        assert np.max(np.abs(y[:, 0] - prev)) < 1e-8                 # continuous states
        assert np.min(np.hypot(y[0] - disc.x, y[1] - disc.y)) - disc.r > -1e-6
        prev = y[:, -1]
    assert residue_of([s.path for s in res.segments]).area < 1e-6
    assert res.time == pytest.approx(sum(float(s.result.tf) for s in res.segments), rel=1e-12)
