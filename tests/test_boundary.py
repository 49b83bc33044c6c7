"""Exact extremals with a curved boundary arc (the path following a circle)."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from pontryagin_cov import Circle, SliceProblem, necessary_conditions
from pontryagin_cov.ocp.contacts import detect_contacts
from pontryagin_cov.ocp.boundary import (BoundaryArcBVP, BoundarySettings, arc_structure,
                                     boundary_arc_equations, solve_boundary_arc)
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.guess import initial_mesh
from pontryagin_cov.ocp.penalty import penalty_continuation
from pontryagin_cov.ocp.results import bvp_trajectory
from pontryagin_cov.ocp.verify import FailureReport, SolverOutput, build_result
from conftest import no_package_warning

W = 0.5
DISC = Circle(0.3, 1.0, 0.9)
# A U-turn around a disc: the free extremal cuts through it, the optimum
# follows the circle from t = 1.394 to t = 2.779.
UTURN = SliceProblem([0, 0, 1, 0], [0, 2, -1, 0], W, obstacles=[DISC])
# The same with a small disc under the approach: a touch point, then the arc.
MIXED = SliceProblem([0, 0, 1, 0], [0, 2, -1, 0], W,
                     obstacles=[DISC, Circle(0.75, 0.12, 0.08)])


def free_start(problem):
    num = necessary_conditions().numeric(problem, mu=0.0)
    tau, y, p = initial_mesh(problem, None)
    res = solve_bvp(num.fun, num.bc, tau, y, p, fun_jac=num.fun_jac, bc_jac=num.bc_jac,
                    tol=1e-8)
    assert res.success
    return res.x, res.y, res.p


def penalty_seed(problem, target=5e-3, tol=1e-4):
    """The seed solve_indirect uses: penalty continuation to a 5e-3 violation."""
    cont = penalty_continuation(problem, free_start(problem), target=target, tol=tol,
                                max_nodes=20000)
    assert cont["reached"]
    return cont, bvp_trajectory(cont["res"])


def cost_of(problem, traj):
    return build_result(problem, SolverOutput(traj, "penalty", converged=True, message=""),
                        report=FailureReport(warn=False)).cost


@pytest.fixture(scope="module")
def uturn():
    _, seed = penalty_seed(UTURN)
    contacts = detect_contacts(UTURN, seed, seed.tf, band=1e-3)
    return seed, contacts, solve_boundary_arc(UTURN, seed, contacts)


# ---------------------------------------------------------------- derivation
def random_arc_state(rng, a, b, rho, speed):
    """A state on the circle, moving along it, with random costates."""
    th = rng.uniform(0, 2 * np.pi)
    n = np.array([np.cos(th), np.sin(th)])
    v = speed * np.array([-n[1], n[0]]) * rng.choice([-1, 1])
    return np.concatenate([[a, b] + rho * n, v, rng.normal(size=4)]), n


def test_arc_equations_closed_forms():
    eq = boundary_arc_equations("circle")
    rng = np.random.default_rng(7)
    a, b, rho, w = 0.3, -1.2, 0.7, 0.35
    for _ in range(20):
        speed = rng.uniform(0.2, 3.0)
        y, n = random_arc_state(rng, a, b, rho, speed)
        call = lambda name, yy=y: eq[name](list(yy), (a, b, rho), w)  # noqa: E731
        p, v, lp, lv = y[:2], y[2:4], y[4:6], y[6:8]
        eta = rho * ((p - [a, b]) @ lv - 2 * (1 - w) * v @ v) / ((p - [a, b]) @ (p - [a, b]))
        assert call("eta")[0] == pytest.approx(eta, rel=1e-12, abs=1e-12)
        u = call("u")
        # g'' = 0: the normal acceleration is the centripetal v^2 / rho, inward,
        # whatever the costates; u = (eta n - lam_v) / (2 (1 - w)).
        assert u @ n == pytest.approx(-speed**2 / rho, rel=1e-12)
        np.testing.assert_allclose(u, (eta * n - lv) / (2 * (1 - w)), atol=1e-12)
        # lam_p' = eta u / rho, lam_v' = -lam_p + 2 eta v / rho.
        F = call("F")
        np.testing.assert_allclose(F[:4], np.concatenate([v, u]), atol=1e-12)
        np.testing.assert_allclose(F[4:6], eta * u / rho, atol=1e-12)
        np.testing.assert_allclose(F[6:8], -lp + 2 * eta * v / rho, atol=1e-12)
        # On the circle H_b = H_free + eta^2 / (4 (1 - w)).
        H_free = w + lp @ v - lv @ lv / (4 * (1 - w))
        assert call("H_b")[0] == pytest.approx(H_free + eta**2 / (4 * (1 - w)), abs=1e-12)
        # Entry jump with any pi0, pi1: H(t1+) - H(t1-) = (1 - w) g''(t1-)^2,
        # a double root, which is why g''(t1-) = 0 is imposed instead.
        pi0, pi1 = rng.normal(size=2)
        y_plus = y.copy()
        y_plus[4:] += pi0 * call("grad_g") + pi1 * call("grad_g1")
        g2 = call("g2_free")[0]
        assert g2 == pytest.approx((v @ v + (p - [a, b]) @ (-lv / (2 * (1 - w)))) / rho)
        jump = eq["H_b"](list(y_plus), (a, b, rho), w)[0] - H_free
        assert jump == pytest.approx((1 - w) * g2**2, abs=1e-11)
        # the analytic Jacobian of the arc equations
        h = 1e-6
        dF = call("dF").reshape(8, 8)
        for j in range(8):
            e = np.zeros(8)
            e[j] = h
            fd = (call("F", y + e) - call("F", y - e)) / (2 * h)
            np.testing.assert_allclose(dF[:, j], fd, rtol=1e-6, atol=1e-7)


def test_bvp_is_square_and_its_jacobians_are_exact():
    _, seed = penalty_seed(MIXED)
    contacts = detect_contacts(MIXED, seed, seed.tf, band=1e-3)
    structure = arc_structure(MIXED, contacts)
    assert [s[0] for s in structure] == ["touch", "boundary"]
    bvp = BoundaryArcBVP(MIXED, structure)
    assert bvp.check_square()
    # 4 arcs (free, free, boundary, free): 32 states, 4 durations, nu, pi0, pi1
    assert (bvp.n_states, bvp.n_params, bvp.n_conditions) == (32, 7, 39)
    tau, Y, p = bvp.initial_guess(seed, seed.tf, structure)
    ya, yb = Y[:, 0] + 0.01, Y[:, -1] - 0.02
    dya, dyb, dp = bvp.bc_jac(ya, yb, p)
    h = 1e-7
    for M, which in ((dya, 0), (dyb, 1), (dp, 2)):
        args = [ya, yb, p]
        for j in range(args[which].size):
            plus = [x.copy() for x in args]
            minus = [x.copy() for x in args]
            plus[which][j] += h
            minus[which][j] -= h
            fd = (bvp.bc(*plus) - bvp.bc(*minus)) / (2 * h)
            np.testing.assert_allclose(M[:, j], fd, rtol=1e-6, atol=1e-6)
    dfdy, dfdp = bvp.fun_jac(tau, Y, p)
    for j in (0, 9, 17, 21, 30):
        e = np.zeros_like(Y)
        e[j] = h
        fd = (bvp.fun(tau, Y + e, p) - bvp.fun(tau, Y - e, p)) / (2 * h)
        np.testing.assert_allclose(dfdy[:, j], fd, rtol=1e-6, atol=1e-6)
    for j in range(p.size):
        e = np.zeros_like(p)
        e[j] = h
        fd = (bvp.fun(tau, Y, p + e) - bvp.fun(tau, Y, p - e)) / (2 * h)
        np.testing.assert_allclose(dfdp[:, j], fd, rtol=1e-6, atol=1e-6)


# ---------------------------------------------------------------- the U-turn
def test_boundary_arc_blocks_are_the_dense_jacobian_and_the_solve_is_solve_bvps(uturn):
    """The block collocation (`pontryagin_cov.ocp.collocation`) on the U-turn's BVP."""
    from pontryagin_cov.ocp.boundary import _refine_boundary_times
    from test_collocation import compare_with_solve_bvp

    seed, contacts, _ = uturn
    structure = arc_structure(UTURN, contacts)
    bvp = BoundaryArcBVP(UTURN, structure)
    structure = _refine_boundary_times(UTURN, seed, seed.tf, structure)
    tau, Y, p = bvp.initial_guess(seed, seed.tf, structure)
    compare_with_solve_bvp(bvp, tau, Y, p, 1e-8)


def test_seed_rides_on_the_circle(uturn):
    seed, contacts, _ = uturn
    (c,) = contacts
    assert c.kind == "boundary" and c.t_end - c.t_start > 0.4 * seed.tf
    t = np.linspace(1.5, 2.7, 200)
    y = seed(t)
    assert np.max(np.abs(UTURN.constraints[0].distance(y[0], y[1]))) < 5e-3


def test_uturn_exact_extremal(uturn):
    _, _, res = uturn
    assert res.success and res.method == "indirect", res.message
    assert res.max_violation <= 1e-9
    assert res.max_hamiltonian <= 1e-9
    assert [a.kind for a in res.arcs] == ["free", "boundary", "free"]
    free0, arc, free1 = res.arcs
    assert arc.constraint == "obstacle 0"
    T = np.array([free0.t_end, arc.t_end - arc.t_start, res.tf - free1.t_start])
    assert np.all(T > 0.3)
    np.testing.assert_allclose(T, [1.394324, 1.385068, 1.394324], atol=2e-6)
    assert T[0] == pytest.approx(T[2], abs=1e-9)  # symmetric about x2 = 1
    # along the arc: on the circle, tangent to it, centripetal normal control
    t = np.linspace(arc.t_start, arc.t_end, 2001)[1:-1]
    y = res.sol(t)
    c = UTURN.constraints[0]
    assert np.max(np.abs(c.distance(y[0], y[1]))) <= 1e-9
    n = (y[:2] - np.array([[0.3], [1.0]])) / 0.9
    assert np.max(np.abs(np.sum(n * y[2:4], axis=0))) <= 1e-8
    u = res.sol.control(t)
    speed2 = np.sum(y[2:4] ** 2, axis=0)
    np.testing.assert_allclose(np.sum(n * u, axis=0), -speed2 / 0.9, atol=1e-7)
    # eta >= 0 on a dense grid of the arc, positive at the entry (= pi1), 0 at the exit
    eta = boundary_arc_equations("circle")["eta"](list(y), (0.3, 1.0, 0.9), W)[0]
    assert np.min(eta) >= 0 and np.max(eta) > 0.4
    m = arc.multiplier
    assert m["eta_min"] >= -1e-12 and abs(m["eta_exit"]) <= 1e-12
    assert m["eta_entry"] == pytest.approx(m["pi1"], abs=1e-9)
    assert m["pi0"] > 0
    # H and the control are continuous at both junctions
    assert len(res.H_jumps) == 2 and max(abs(j) for j in res.H_jumps) <= 1e-10
    for k, tj in enumerate(res.sol.junctions):
        left, right = res.sol.limits(k)
        np.testing.assert_allclose(right[:4], left[:4], atol=1e-12)
        ul = res.sol.control(np.array([tj - 1e-12]))[:, 0]
        ur = res.sol.control(np.array([tj]))[:, 0]
        np.testing.assert_allclose(ul, ur, atol=1e-7)
    # the exit is costate-continuous, the entry jumps by pi0 grad g + pi1 grad g'
    left, right = res.sol.limits(1)
    np.testing.assert_allclose(right[4:], left[4:], atol=1e-12)
    left, right = res.sol.limits(0)
    nl = (left[:2] - [0.3, 1.0]) / 0.9
    jump = np.concatenate([m["pi0"] * nl + m["pi1"] * left[2:4] / 0.9, m["pi1"] * nl])
    np.testing.assert_allclose(right[4:] - left[4:], jump, atol=1e-10)


def test_uturn_cost_above_penalty_costs(uturn):
    """The penalty J approaches the exact J from below, its gap proportional to its dent."""
    _, _, res = uturn
    gaps = []
    for target, tol in ((5e-3, 1e-4), (1e-3, 1e-6)):
        cont, pen = penalty_seed(UTURN, target=target, tol=tol)
        gap = res.cost - cost_of(UTURN, pen)
        assert gap > 0
        gaps.append((gap, cont["violation"]))
    (g4, v4), (g6, v6) = gaps  # mu = 1e4 and mu = 1e6
    assert g6 < g4 / 5 and g6 < 4e-4
    # J_exact - J_mu = C * violation(mu), C = 0.56 for both
    assert g6 / v6 == pytest.approx(g4 / v4, rel=0.03)
    assert res.cost == pytest.approx(2.9327242, abs=1e-7)


def test_uturn_cost_matches_direct(uturn):
    _, _, res = uturn
    with no_package_warning():
        direct = solve_direct(UTURN, n_nodes=30, constraint_tol=1e-4)
    assert direct.success
    assert abs(direct.cost - res.cost) <= 1e-5
    assert abs(direct.tf - res.tf) <= 1e-4


def test_touch_point_then_boundary_arc():
    _, seed = penalty_seed(MIXED)
    contacts = detect_contacts(MIXED, seed, seed.tf, band=1e-3)
    res = solve_boundary_arc(MIXED, seed, contacts)
    assert res.success, res.message
    assert [a.kind for a in res.arcs] == ["free", "touch", "free", "boundary", "free"]
    touch, arc = res.arcs[1], res.arcs[3]
    assert touch.constraint == "obstacle 1" and touch.multiplier > 0.1
    assert arc.multiplier["eta_min"] >= -1e-12
    assert res.max_violation <= 1e-9 and res.max_hamiltonian <= 1e-9
    assert max(abs(j) for j in res.H_jumps) <= 1e-10
    # the small disc pushes the path inward: the arc starts earlier, J rises
    assert arc.t_start < 1.3
    assert 2.9327242 < res.cost < 2.9331
    # the optimum, as the direct solver finds it (the touch-point route of
    # solve_indirect verifies a local extremal passing the small disc on its
    # far side instead, J = 3.0910)
    with no_package_warning():
        direct = solve_direct(MIXED, n_nodes=40, constraint_tol=1e-4)
    assert direct.success
    assert abs(direct.cost - res.cost) <= 1e-5


def test_wrong_structure_is_not_accepted(uturn):
    """Read as one touch point, the U-turn cuts the disc: reported, not hidden."""
    seed, contacts, _ = uturn
    touch = [replace(c, kind="touch") for c in contacts]
    with pytest.warns(RuntimeWarning, match="boundary-arc solve failed"):
        res = solve_boundary_arc(UTURN, seed, touch)
    assert not res.success and res.status == 2
    assert res.max_violation > 1e-3


def test_arc_structure_orders_a_touch_inside_a_half_plane_contact():
    """Regression: the contacts of a direct seed of a cell sweep (size study, radius 0.4,
    seed 2, slice 14): a disc touched at t = 4.277 while the path runs along the
    corridor's upper edge from 4.109 to 4.453. The half-plane contact's touch points
    are at its ends, so the disc's touch lies between them; ordered by the contacts'
    own times it came first and `initial_guess` refused the junction times."""
    from pontryagin_cov.ocp.boundary import junction_times_valid
    from pontryagin_cov.ocp.contacts import Contact
    from pontryagin_cov.ocp.guess import FreeExtremal

    length = 5.154968816575083
    problem = SliceProblem([0.0, 0.0, 1.0, 0.0], [length, 0.0, 0.0, 0.0], W,
                           corridor=(-0.5, 0.25), x1_bounds=(0.0, length), obstacles=[
                               Circle(0.9561030299131286, 0.3241058258981946, 0.4),
                               Circle(-0.38365485137380606, -0.15, 0.4),
                               Circle(3.8947864421373097, -0.039859810119160066, 0.4)])
    names = [c.name for c in problem.constraints]
    assert names[1] == "corridor hi" and names[3] == "x1 hi" and names[6] == "obstacle 2"
    contacts = [Contact(4, "obstacle 0", "boundary", 1.2738, 1.1899, 1.3611, -2.6e-3),
                Contact(6, "obstacle 2", "touch", 4.2768, 4.1124, 4.4497, -0.107),
                Contact(1, "corridor hi", "boundary", 4.2802, 4.1090, 4.4531, -2.8e-3),
                Contact(3, "x1 hi", "boundary", 6.2183, 6.1309, 6.3278, -6.5e-4),
                Contact(3, "x1 hi", "touch", 6.8141, 6.7610, 6.8483, -1.0e-5)]
    structure = arc_structure(problem, contacts)
    assert [item[:3] for item in structure] == [
        ("boundary", 4, 1.1899), ("touch", 1, 4.1090), ("touch", 6, 4.2768),
        ("touch", 1, 4.4531), ("touch", 3, 6.1309), ("touch", 3, 6.3278), ("touch", 3, 6.8141)]

    class Seed:  # any trajectory of the slice with costates; tf past the last contact
        ext = FreeExtremal(problem.x0, problem.xf, W)
        tf = 6.848294626884004

        def sol(self, t):
            return self.ext(np.asarray(t) * self.ext.tf / self.tf)

    seed = Seed()
    assert junction_times_valid(problem, seed, contacts)
    tau, Y, p = BoundaryArcBVP(problem, structure).initial_guess(seed.sol, seed.tf, structure)
    # the arc durations the stacked BVP starts from: positive, summing to tf
    n_arcs = 1 + len(structure) + sum(item[0] == "boundary" for item in structure)
    assert np.all(p[:n_arcs] > 0) and p[:n_arcs].sum() == pytest.approx(seed.tf)


def test_a_collapsed_arc_is_a_failure_not_a_boundary_arc(monkeypatch, uturn):
    """In log durations an arc that should vanish shrinks towards 0+ instead of
    crossing it, so `T <= 0` no longer catches it: an arc shorter than 1e-9 tf is
    refused by name. (The solve is the U-turn's verified one with one duration
    made 1e-12 tf; the other checks it would pass.)"""
    import pontryagin_cov.ocp.boundary as B

    seed, contacts, good = uturn
    assert good.success
    n_arcs = len([a for a in good.arcs if a.kind != "touch"])
    original = B.solve_bvp_within

    def collapsing(*args, **kw):
        res = original(*args, **kw)
        q = res.p.copy()
        q[0] = np.log(1e-12 * np.sum(np.exp(q[:n_arcs])))  # the first arc, as log T
        res.p = q
        return res

    monkeypatch.setattr(B, "solve_bvp_within", collapsing)
    res = solve_boundary_arc(UTURN, seed, contacts, BoundarySettings(warn=False))
    assert not res.success and "a collapsed arc" in res.message


# ------------------------------------------- one ride read as two contacts
# Window segments of the complete mode's default plans (bench_scaling's fields,
# r = 0.125): a disc across the sweep line that the exact extremal rides.
RIDE = SliceProblem([16.603012719338658, 0.0, 2.2565140797430736, 0.0],
                    [17.997539435416492, 0.0, 1.920437043857528, 0.0], W,
                    corridor=(-0.25, 0.25), x1_bounds=(0.0, 20.0),
                    obstacles=[Circle(17.300276077377575, -0.07778138001933677, 0.19726335803891584),
                               Circle(17.575364396262604, 0.14941956827001057, 0.13725581999339848)])
CENTRED = SliceProblem([11.101554759787517, 0.0, 2.8025957180183605, 0.0],
                       [12.590768807612607, 0.0, 2.7397147658236656, 0.0], W,
                       corridor=(-0.25, 0.25), x1_bounds=(0.0, 20.0),
                       obstacles=[Circle(11.846161783700062, 0.01384086819013497, 0.2446070239125456)])


def test_a_coarse_seeds_ripple_does_not_split_its_ride_on_a_circle():
    """A 16-node direct seed rides the disc with ripples between its nodes: it reads as two
    boundary contacts of the disc, and the structure of one boundary arc verifies from it."""
    from pontryagin_cov.ocp.boundary import _merged_rides, _refine_boundary_times
    from pontryagin_cov.ocp.guess import guess_trajectory

    from pontryagin_cov.exceptions import ConvergenceWarning

    with pytest.warns(ConvergenceWarning):  # it violates the disc by 8e-5: a seed, no solution
        seed = guess_trajectory(solve_direct(RIDE, n_nodes=16, segments=1, max_refine=2,
                                             max_iter=150))
    contacts = detect_contacts(RIDE, seed, seed.tf, band=1e-4)
    structure = _refine_boundary_times(RIDE, seed, seed.tf, arc_structure(RIDE, contacts))
    assert [item[0] for item in structure] == ["boundary", "boundary", "touch"]
    merged = _merged_rides(RIDE, seed, structure)
    assert [item[0] for item in merged] == ["boundary", "touch"]
    assert merged[0][2:] == (structure[0][2], structure[1][3])
    res = solve_boundary_arc(RIDE, seed, contacts, BoundarySettings(max_nodes=600, warn=False))
    assert res.success, res.message
    kinds = [a.kind for a in res.arcs]
    assert kinds.count("boundary") == 1 and kinds.count("touch") == 1
    assert res.cost == pytest.approx(6.434282767753, rel=1e-9)


def test_a_path_that_leaves_the_circle_between_two_arcs_is_not_merged():
    """Two boundary items of one circle stay two where the seed runs along their chord
    between them, and are joined where it stays on the circle (1e-3 r off)."""
    from pontryagin_cov.ocp.boundary import _merged_rides

    c = DISC
    gap = lambda t: (t > 1) & (t < 2)  # noqa: E731

    def on_circle(t, lift=0.0):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        rr = c.r * (1 + lift * gap(t))
        return np.array([c.x + rr * np.cos(t), c.y + rr * np.sin(t)])

    def chord(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = on_circle(t)
        p1, p2 = on_circle(1.0)[:, 0], on_circle(2.0)[:, 0]
        out[:, gap(t)] = p1[:, None] + np.outer(p2 - p1, t[gap(t)] - 1)
        return out

    structure = [("boundary", 0, 0.5, 1.0), ("boundary", 0, 2.0, 2.5)]
    assert UTURN.constraints[0].kind == "circle"
    assert _merged_rides(UTURN, chord, structure) == structure
    assert _merged_rides(UTURN, lambda t: on_circle(t, 1e-3), structure) == [
        ("boundary", 0, 0.5, 2.5)]


def test_a_window_through_a_disc_near_its_centre_verifies_without_widening():
    """Every direct seed from the free extremal, which runs through the disc near its centre,
    runs away (tf -> 0); the same seed from the lateral seed leads to the boundary arc."""
    from pontryagin_cov import solve_indirect

    res = solve_indirect(CENTRED, formulation="exact")
    assert res.success, res.message
    assert [a.kind for a in res.arcs].count("boundary") == 1
    assert any("from the lateral seed" in stage for stage, _ in res.attempts)
    assert res.cost == pytest.approx(15.7073155827, rel=1e-8)
