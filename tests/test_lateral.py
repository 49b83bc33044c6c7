"""The lateral seed (`pontryagin_cov.ocp.lateral`): a spline QP bends the free extremal round the discs."""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from pontryagin_cov import Circle, SliceProblem, solve_indirect
from pontryagin_cov.ocp import indirect, lateral
from pontryagin_cov.ocp.contacts import detect_contacts
from pontryagin_cov.ocp.guess import free_extremal

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _sweep(*discs):
    """A sweep of the 40 x 40 field of `benchmarks/bench_scaling.py --part fields`."""
    return SliceProblem([0.0, 0.0, 1.0, 0.0], [40.0, 0.0, 1.0, 0.0], 0.5, corridor=(-0.25, 0.25),
                        obstacles=[Circle(*d) for d in discs], x1_bounds=(0.0, 40.0))


# Slice 75: the disc at x = 31.95 leaves gaps of 0.0046 below and 0.027 above, and the
# next one, at 33.24, blocks the top. The exact extremal threads the lower gap: it starts
# descending at x = 6.4, touches the disc at 20.6 on the way, and rides the corridor's
# lower edge into the gap. From the free seed every touch-point solve fails; before the
# lateral seed the route found it from the 40-node whole-slice direct seed,
# J = 8.469859054581896, after 4.5 s.
GAP = _sweep((34.36619759800849, -0.40355554210892564, 0.21322225662087316),
             (30.315962481378254, 0.23461356185062954, 0.11807783525437038),
             (31.95272419586343, -0.011389223999632492, 0.23400281198834585),
             (33.242805365541216, 0.11170630300009776, 0.22765582458137348),
             (6.3597124287297895, 0.11234282294385878, 0.1603507919798821),
             (20.640808230548735, -0.31323010786330485, 0.13117214615501308))


def test_box_qp_is_the_bounded_least_squares_minimiser():
    rng = np.random.default_rng(3)
    s = np.sort(np.concatenate([np.linspace(0, 10, 60), rng.uniform(0, 10, 60)]))
    c0, c1, c2 = lateral._second_differences(s, rng.uniform(0.5, 2.0, s.size))
    ab = lateral._banded_hessian(c0, c1, c2)
    m = s.size
    A = np.zeros((m - 2, m))
    for i in range(m - 2):
        A[i, i:i + 3] = c0[i], c1[i], c2[i]
    A = A[:, 2:m - 2]
    n = m - 4
    lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
    for centre, h in ((20, 0.3), (50, -0.2), (64, 0.25), (90, -0.1)):
        bump = np.abs(h) * np.cos(np.linspace(-1.2, 1.2, 9))
        if h > 0:
            lb[centre - 4:centre + 5] = bump
        else:
            ub[centre - 4:centre + 5] = -bump
    x, fixed, mult, ok = lateral.box_qp(ab, lb, ub)
    ref = lsq_linear(A, np.zeros(m - 2), bounds=(lb, ub + 1e-15), method="bvls", tol=1e-14)
    assert ok and ref.success
    np.testing.assert_allclose(x, ref.x, atol=1e-9)
    np.testing.assert_allclose(x @ lateral._hess_dot(ab, x), np.sum((A @ ref.x) ** 2), rtol=1e-9)
    np.testing.assert_allclose(lateral._hess_dot(ab, x), A.T @ (A @ x), atol=1e-9)
    # KKT: a bound pushes outwards, free points feel no force
    assert np.all(mult[fixed & np.isclose(x, lb)] >= -1e-12)
    assert np.all(mult[fixed & np.isclose(x, ub)] <= 1e-12)
    np.testing.assert_allclose(lateral._hess_dot(ab, x)[~fixed], 0.0, atol=1e-9)


def test_the_lateral_seed_threads_the_narrow_gap(monkeypatch):
    calls = []
    original = indirect._Route.exact_from_lateral

    def spy(self):
        found = original(self)
        calls.append(found is not None)
        return found

    monkeypatch.setattr(indirect._Route, "exact_from_lateral", spy)
    res = solve_indirect(GAP)
    assert calls == [True]  # the lateral seed was the answer
    assert res.success and res.method == "indirect" and res.seed == "lateral"
    assert res.max_violation <= 1e-9 and res.max_hamiltonian <= 1e-6
    assert res.cost == pytest.approx(8.469859054581896, rel=1e-9)
    touched = [a.constraint for a in res.arcs if a.kind == "touch"]
    assert touched == ["obstacle 4", "obstacle 5", "corridor lo", "obstacle 2", "obstacle 0"]
    # below the disc at x = 31.95, in its gap of 0.0046 above the corridor's edge
    t = np.linspace(0.0, res.tf, 20001)
    x1, x2 = res.sol(t)[:2]
    k = np.argmin(np.abs(x1 - 31.95272419586343))
    assert -0.25 - 1e-9 <= x2[k] <= -0.011389223999632492 - 0.23400281198834585 + 1e-9


def test_two_close_discs_are_passed_on_one_side_by_a_pair_move():
    # Slice 86: the free path (x2 = 0) is nearer the top of the disc at x = 10.09 and the
    # bottom of the one at 10.74; weaving between them is dear, and so is flipping either
    # alone. The free seed's exact extremal passes above both: J = 8.463988010009123.
    p = _sweep((10.089255170791112, -0.06023046419794653, 0.1315495072809953),
               (13.232421628231744, -0.3338273364274613, 0.22261498900618518),
               (10.744078455914359, 0.05626431827231215, 0.1155300989330556),
               (33.59575376407092, 0.2415601346142502, 0.10728014209589432))
    free = free_extremal(p)
    seed, contacts, why = lateral.lateral_seed(p, free)
    for c in (p.obstacles[0], p.obstacles[2]):
        t = np.linspace(0.0, seed.tf, 40001)
        x1, x2 = seed(t)[:2]
        assert x2[np.argmin(np.abs(x1 - c.x))] >= c.y + c.r - 1e-9  # above
    route = indirect._Route(p, 1e-8, 20000, indirect.Tolerances(hamiltonian=1e-6, constraint=1e-6),
                            False)
    route.free_extremal()
    res = route.exact_from("lateral", seed, lateral.BAND, contacts=contacts)
    assert res is not None and res.success
    assert res.cost == pytest.approx(solve_indirect(p).cost, rel=1e-9)
    assert res.cost == pytest.approx(8.463988010009123, rel=1e-9)


def test_the_qp_names_a_touch_the_dense_scan_misses():
    # Slice 128: two overlapping discs at x = 19.5 pass above together, touching the small
    # one (r = 0.072) over 0.004 of arc length only, between the scan's samples.
    p = _sweep((19.54673148261725, -0.161389300831992, 0.23673320628372982),
               (19.50396615508001, 0.13736048795150424, 0.07183833352507668),
               (32.061852586528346, 0.006311900379785129, 0.053813898763365196))
    seed, contacts, why = lateral.lateral_seed(p, free_extremal(p))
    assert "obstacle 1" not in [c.name for c in detect_contacts(p, seed, seed.tf, band=lateral.BAND)]
    assert [c.name for c in contacts] == ["obstacle 1"]
    res = solve_indirect(p)
    assert res.success and res.seed == "lateral"
    assert [a.constraint for a in res.arcs if a.kind == "touch"] == ["obstacle 1"]


def test_no_lateral_seed_where_the_free_path_turns_back():
    # leaving backwards at speed 3, the free path runs against its chord first
    p = SliceProblem([0.0, 0.0, -3.0, 0.0], [2.0, 0.0, 0.0, 0.0], 0.5,
                     obstacles=[Circle(1.0, 0.0, 0.2)])
    seed, contacts, why = lateral.lateral_seed(p, free_extremal(p))
    assert seed is None and "turns back" in why


def test_box_qp_meets_kkt_where_its_fast_pass_cycles(monkeypatch):
    # The discs benchmark's slalom (16 discs, `benchmarks/bench_scaling.py --part discs`) with
    # every disc passed below: the path dips to the corridor's edge. With 25 grid points per
    # disc the fast pass cycled there (up to 155 points fixed); the monotone primal
    # active-set method ends it, and here it is made to take over after 3 steps.
    monkeypatch.setattr(lateral, "FAST_ITER", 3)
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    from bench_scaling import disc_slice

    p = disc_slice(16)
    model, _ = lateral._Model.build(p, free_extremal(p))
    calls = []
    original = lateral._primal_active_set

    def spy(*args):
        calls.append(1)
        return original(*args)

    monkeypatch.setattr(lateral, "_primal_active_set", spy)
    m = model.s.size
    l, u = model.lo.copy(), model.hi.copy()
    for (_, idx, bot, top), g in zip(model.discs, model.groups):
        u[idx] = np.minimum(u[idx], bot)
    lb, ub = (l - model.n_free)[2:m - 2], (u - model.n_free)[2:m - 2]
    x, fixed, mult, ok = lateral.box_qp(model.ab, lb, ub)
    assert calls and ok
    g = lateral._hess_dot(model.ab, x)
    scale = 1e2 * np.max(model.ab[2]) * np.max(np.abs(x))  # g = H x at rounding level: H is stiff
    assert np.all(x >= lb - 1e-12) and np.all(x <= ub + 1e-12)  # feasible
    np.testing.assert_allclose(g[~fixed], 0.0, atol=1e-12 * scale)  # stationary where free
    on_lo = fixed & np.isclose(x, lb, rtol=0, atol=1e-12)
    assert np.all(g[on_lo] >= -1e-12 * scale) and np.all(g[fixed & ~on_lo] <= 1e-12 * scale)
    assert fixed.sum() > 10


def test_many_groups_take_the_programme_not_a_descent(monkeypatch):
    # 32 discs in a slalom: a descent would solve 2k QPs per pass, each about (active
    # bounds) x (grid points) (measured: 16 / 32 / 64 groups 0.14 / 0.83 / 9.3 s); above
    # DESCENT_GROUPS the nearer sides and the lateral programme's are the two candidates.
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    from bench_scaling import disc_slice

    p = disc_slice(32)
    seed, contacts, why = lateral.lateral_seed(p, free_extremal(p))
    assert lateral.DESCENT_GROUPS < 32
    assert why.startswith("2 side choice(s) of 32 disc group(s)")
    # the seed passes every disc outside it (at its grid points, to rounding)
    t = np.linspace(0.0, seed.tf, 20001)
    x1, x2 = seed(t)[:2]
    assert min(c.distance(x1, x2).min() for c in p.obstacles) > -1e-3


def test_a_disc_far_below_the_grid_spacing_is_no_crash(monkeypatch):
    # radius 1e-6 on the path: 25 points over 3e-6 made the QP's Hessian indefinite in
    # floating point (LinAlgError out of solve_indirect); the grid keeps its centre only
    p = SliceProblem([0, 0, 1, 0], [10, 0.0, 1, 0], 0.5, corridor=(-0.25, 0.25),
                     obstacles=[Circle(5, 0.0003, 1e-6), Circle(5.002, -0.0001, 1e-6)])
    lateral.lateral_seed(p, free_extremal(p))
    res = solve_indirect(p)
    assert res.success and res.max_violation <= 1e-6
    # a factorisation that fails in floating point makes the QP "not ok", never an exception

    def indefinite(*args, **kw):
        raise np.linalg.LinAlgError("2th leading minor not positive definite")

    monkeypatch.setattr(lateral, "solveh_banded", indefinite)
    ab = lateral._banded_hessian(*lateral._second_differences(np.linspace(0, 1, 8), np.ones(8)))
    x, fixed, mult, ok = lateral.box_qp(ab, np.full(4, -np.inf), np.full(4, np.inf))
    assert not ok
    seed, contacts, why = lateral.lateral_seed(p, free_extremal(p))
    assert seed is None and "no solution" in why


@pytest.mark.parametrize("offset", [5e-8, 1e-6])
def test_grid_points_a_hair_apart_are_merged(offset):
    # found by review: a disc repeated 5e-8 along the sweep put grid points 1e-9 of the chord
    # apart, and the QP's Cholesky factorisation failed (LinAlgError out of solve_indirect)
    p = _sweep((17.3, 0.1, 0.2), (17.3 + offset, 0.1, 0.2))
    model, _ = lateral._Model.build(p, free_extremal(p))
    assert np.min(np.diff(model.s)) > lateral.MIN_SPACING * 40.0
    res = solve_indirect(p)
    assert res.success and res.seed == "lateral"
    # one disc (the two coincide to 1e-6): the same extremal as with the first alone
    assert res.cost == pytest.approx(solve_indirect(_sweep((17.3, 0.1, 0.2))).cost, rel=1e-6)
