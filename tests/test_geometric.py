"""The geometric seed of a hard slice (pontryagin_cov.ocp.geometric)."""

import numpy as np
import pytest

from pontryagin_cov import Circle, SliceProblem
from pontryagin_cov.ocp.geometric import (SEED_CLEARANCES, GeometricSeed, StraightSeed,
                                          geometric_seed)
from pontryagin_cov.ocp.guess import FreeExtremal, free_extremal
from pontryagin_cov.ocp.routes import segment_distances

# A wall of two overlapping discs across the straight line, with a way round above.
WALL = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], w=0.5, corridor=(-1.0, 3.0),
                    obstacles=[Circle(5, 0.0, 1.0), Circle(5.0, -0.9, 0.6)])


def _path_clearance(seed, obstacles):
    """The least distance from the seed's polyline to each disc's edge."""
    a, b = seed.points[:-1], seed.points[1:]
    centres = np.array([[o.x for o in obstacles], [o.y for o in obstacles]])
    radii = np.array([o.r for o in obstacles])
    return (segment_distances(a, b, centres) - radii[None, :]).min()


def test_round_a_wall_of_discs():
    seed, why = geometric_seed(WALL)
    assert isinstance(seed, GeometricSeed)
    assert "corner" in why
    # the ends are the problem's end states, the legs meet in state
    np.testing.assert_allclose(seed(0.0)[:4, 0], WALL.x0, atol=1e-12)
    np.testing.assert_allclose(seed(seed.tf)[:4, 0], WALL.xf, atol=1e-12)
    for t in seed.breaks[1:-1]:
        np.testing.assert_allclose(seed(t - 1e-9)[:4, 0], seed(t + 1e-9)[:4, 0], atol=1e-6)
    # the corners pass above the wall (the way round inside the corridor), each
    # segment at least half the clearance off every disc's edge
    assert len(seed.points) > 2
    assert np.all(seed.points[1:-1, 1] > 0.9)
    assert np.all(seed.points[:, 1] < 3.0) and np.all(seed.points[:, 1] > -1.0)
    assert _path_clearance(seed, WALL.obstacles) >= 0.5 * SEED_CLEARANCES[0] * (1 - 1e-9)
    # each leg is the free extremal of its own end states: its time is the
    # optimal free time of that leg (closed form)
    for leg in seed.legs:
        assert leg.tf == pytest.approx(FreeExtremal(leg.x0, leg.xf, WALL.w).tf, rel=1e-12)


def test_fixed_final_time_is_kept():
    fixed = SliceProblem(WALL.x0, WALL.xf, w=0.5, corridor=(-1.0, 3.0), tf=14.0,
                         obstacles=WALL.obstacles)
    seed, _ = geometric_seed(fixed)
    assert seed.tf == pytest.approx(14.0, rel=1e-12)
    np.testing.assert_allclose(seed(14.0)[:4, 0], fixed.xf, atol=1e-9)


def test_straight_seed_stays_in_the_corridor():
    # end velocities across the sweep carry the free extremal out of a narrow
    # corridor; the straight segment between the ends passes the small disc
    p = SliceProblem([0, 0.0, 1.0, 1.0], [6, 0.1, 1.0, -1.0], w=0.3, corridor=(-0.05, 0.15),
                     obstacles=[Circle(3.0, 1.0, 0.2)])
    free = free_extremal(p)
    t = np.linspace(0, free.tf, 501)
    assert free(t)[1].max() > 0.15            # the free extremal leaves the corridor
    seed, why = geometric_seed(p, free)
    assert isinstance(seed, StraightSeed) and "straight" in why
    y = seed(np.linspace(0, seed.tf, 2001))
    assert y[1].min() >= -1e-12 and y[1].max() <= 0.1 + 1e-12
    np.testing.assert_allclose(y[:2, 0], p.x0[:2], atol=1e-12)
    np.testing.assert_allclose(y[:2, -1], p.xf[:2], atol=1e-12)
    assert seed.tf == free.tf
    # the costates are the control law's: lam_v = -2 (1 - w) u, with u = v'
    tt = seed.t[50:350]
    u = np.gradient(seed(seed.t)[2], seed.t)[50:350]
    np.testing.assert_allclose(seed(tt)[6], -2 * (1 - p.w) * u, rtol=1e-9, atol=1e-9)


def test_no_path_round_a_wall_across_the_corridor():
    p = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], w=0.5, corridor=(-0.5, 0.5),
                     obstacles=[Circle(5, -0.3, 0.45), Circle(5, 0.3, 0.45)])
    seed, why = geometric_seed(p)
    assert seed is None
    assert "no path" in why


# Case 374 of ``benchmarks/bench_tail.py --cases hard``: the free extremal turns
# back along its chord through a large disc; the exact solves from it and from
# the cheapest direct seed fail, the one from the geometric seed verifies.
HARD = SliceProblem(
    x0=[9.397392612366444, 2.0345869898612183, -1.3199083885701046, 0.5326443474120528],
    xf=[7.038936737469016, 2.0705970202436683, 0.0009080089638237067, -0.0011534357431514522],
    w=0.2895655824548642, corridor=(1.5041805160035002, 2.455586466051972),
    obstacles=[Circle(7.800193492089454, 4.626136333082884, 2.5915133376828683),
               Circle(8.310557003183918, 2.022887120946693, 0.24230761190822903),
               Circle(9.692433533320502, 2.165581680945769, 0.13996732470176138),
               Circle(7.131072505873973, 1.821832607272163, 0.13310190994060656),
               Circle(6.6707416414477825, 1.9735029772331276, 0.1737567734620405)])


def test_the_route_solves_a_hard_slice_from_it():
    """Solved from the geometric seed, and checked without the package's verdict:
    clear of every disc and inside the corridor on a dense grid, and J equal to
    a fine cold direct solve's."""
    from pontryagin_cov import solve_indirect
    from pontryagin_cov.ocp.direct import solve_direct

    res = solve_indirect(HARD)
    assert res.success
    stages = [stage for stage, _ in res.attempts]
    assert "geometric seed" in stages
    assert res.attempts[-1][0].endswith("from the geometric seed)")
    t = np.linspace(0.0, res.tf, 20001)
    x = res.sol(t)
    for o in HARD.obstacles:
        assert np.hypot(x[0] - o.x, x[1] - o.y).min() >= o.r * (1 - 1e-6)
    lo, hi = HARD.corridor
    assert x[1].min() >= lo - 1e-6 and x[1].max() <= hi + 1e-6
    np.testing.assert_allclose(x[:4, 0], HARD.x0, atol=1e-8)
    np.testing.assert_allclose(x[:4, -1], HARD.xf, atol=1e-8)
    seed, _ = geometric_seed(HARD)
    ref = solve_direct(HARD, n_nodes=80, segments="auto", guess=seed)
    assert ref.success
    assert res.cost == pytest.approx(ref.cost, rel=1e-6)


def test_turns_back():
    from pontryagin_cov.ocp.geometric import turns_back

    # a sweep at speed along its chord goes on; HARD ends nearly at rest (speed
    # 1.5e-3), and its free extremal overshoots the end by 8e-7 in the last 2e-3
    # of its time before it comes back: the lateral seed's scan sees that
    assert not turns_back(WALL, free_extremal(WALL))
    assert turns_back(HARD, free_extremal(HARD))
    # a start with the velocity pointing away from the end turns back at once
    away = SliceProblem([0, 0, -1, 0], [10, 0, 1, 0], w=0.5)
    f = free_extremal(away)
    assert turns_back(away, f)
    assert f(np.array([0.0, 0.1]))[0][1] < 0.0     # x1 decreases first: a closed-form fact
