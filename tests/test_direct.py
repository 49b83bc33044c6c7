"""The direct LGL solver against closed forms and the exact multi-arc solution."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.guess import free_extremal
from pontryagin_cov.ocp.problem import Circle, SliceProblem
from pontryagin_cov.exceptions import SliceFailure
from pontryagin_cov.ocp.verify import dense_violation
from conftest import make_obstacle_slice

L = 10.0


obstacle_slice = make_obstacle_slice


@pytest.fixture(scope="module")
def obstacle_direct():
    return solve_direct(obstacle_slice(), n_nodes=40)


@pytest.fixture(scope="module")
def obstacle_indirect():
    from pontryagin_cov.ocp.indirect import solve_indirect

    res = solve_indirect(obstacle_slice())
    assert res.success and res.method == "indirect"
    return res


@pytest.mark.parametrize("w", [0.1, 0.5, 0.9])
def test_rest_to_rest_closed_form(w):
    res = solve_direct(SliceProblem([0, 0, 0, 0], [L, 0, 0, 0], w=w), n_nodes=20)
    assert res.success and res.method == "direct" and res.n_nodes == 20
    tf = (36 * (1 - w) * L**2 / w) ** 0.25
    J = w * tf + (1 - w) * 12 * L**2 / tf**3
    assert res.tf == pytest.approx(tf, abs=1e-7)
    assert res.cost == pytest.approx(J, abs=1e-7)
    # Costates of the cubic: lam1 = 12 (1 - w) c3 (constant), lam_v = -2 (1 - w) u.
    exact = free_extremal(SliceProblem([0, 0, 0, 0], [L, 0, 0, 0], w=w))(res.t_nodes)
    np.testing.assert_allclose(res.lam_nodes, exact[4:], atol=1e-5)
    np.testing.assert_allclose(res.lam_control, exact[6:8], atol=1e-5)
    lam1 = -24 * (1 - w) * L / tf**3
    np.testing.assert_allclose(res.lam_nodes[0], lam1, atol=1e-5)
    # The dense costate interpolant satisfies H = 0 (free final time).
    assert res.max_hamiltonian < 1e-6
    # ...and between the nodes, state and control are the cubic and its u.
    t = np.linspace(0, res.tf, 37)
    np.testing.assert_allclose(res.sol(t)[:4], free_extremal(
        SliceProblem([0, 0, 0, 0], [L, 0, 0, 0], w=w))(t)[:4], atol=1e-7)


@pytest.mark.parametrize("v", [0.5, 1.0])
def test_equal_end_speeds_closed_form(v):
    w = 0.5
    res = solve_direct(SliceProblem([0, 0, v, 0], [L, 0, v, 0], w=w), n_nodes=20)

    def J(T):
        return w * T + (1 - w) * 12 * (L - v * T) ** 2 / T**3

    best = minimize_scalar(J, bounds=(1.0, 40.0), method="bounded",
                           options={"xatol": 1e-12})
    assert res.success
    assert res.tf == pytest.approx(best.x, abs=1e-7)
    assert res.cost == pytest.approx(best.fun, abs=1e-7)
    # lam_v from the KKT multipliers equals the control-based estimate
    np.testing.assert_allclose(res.lam_nodes[2:], res.lam_control, atol=1e-5)


def test_mesh_continuation_and_guess_reuse():
    p = SliceProblem([0, 0, 1, 0], [L, 1.0, 1, 0], w=0.3)
    exact = free_extremal(p)
    staged = solve_direct(p, n_nodes=(8, 20))
    assert staged.success and staged.n_nodes == 20
    assert staged.tf == pytest.approx(exact.tf, abs=1e-7)
    assert staged.cost == pytest.approx(exact.cost, abs=1e-7)
    again = solve_direct(p, n_nodes=24, guess=staged)
    assert again.tf == pytest.approx(exact.tf, abs=1e-7)
    np.testing.assert_allclose(again.lam_nodes, exact(again.t_nodes)[4:], atol=1e-5)


def test_obstacle_slice_clears_the_disc(obstacle_direct):
    res = obstacle_direct
    p = obstacle_slice()
    assert res.success, res.message
    worst, per = dense_violation(p, res.sol, res.tf, n=20001)
    assert worst <= 1e-4
    # The path goes over the disc: at the touch the position is on its top.
    d, t_touch = per["obstacle 0"]
    x = res.sol(np.array([t_touch]))[:2, 0]
    assert abs(d) <= 1e-4
    assert x[0] == pytest.approx(5.0, abs=1e-2)
    assert x[1] == pytest.approx(0.45, abs=1e-3)


def test_nodes_only_rows_pass_through_a_small_disc():
    # The measured failure that motivates check points: one interval, rows at
    # the 20 nodes only, and the straight free extremal (0.075 deep in the
    # disc) stays put.
    with pytest.warns(RuntimeWarning, match="constraint violated"):
        res = solve_direct(obstacle_slice(), n_nodes=20, segments=1, check_points=0,
                           max_refine=0)
    assert not res.success and res.status == 2
    assert res.max_violation == pytest.approx(0.075, abs=1e-6)


def test_obstacle_slice_agrees_with_exact_multi_arc(obstacle_direct, obstacle_indirect):
    d, e = obstacle_direct, obstacle_indirect
    assert d.cost == pytest.approx(e.cost, rel=1e-5)
    assert d.tf == pytest.approx(e.tf, abs=1e-4)
    touch = [a for a in e.arcs if a.kind == "touch"]
    assert len(touch) == 1
    mu = d.constraint_multipliers["obstacle 0"]
    assert np.all(mu["mu"] >= -1e-10)
    # jump lam(t1+) = lam(t1-) + nu grad g: the rows' multipliers sum to nu
    assert mu["total"] == pytest.approx(touch[0].multiplier, rel=1e-3)
    t_active = mu["t"][mu["mu"] > 1e-3 * mu["total"]]
    np.testing.assert_allclose(t_active, touch[0].t_start, atol=1e-3)
    # Costates of the x1 axis, which no jump reaches (grad g = (0, 1) at the
    # touch), agree with the exact ones at every node.
    exact = e.sol(d.t_nodes)
    np.testing.assert_allclose(d.lam_nodes[[0, 2]], exact[[4, 6]], atol=1e-6)
    # The x2 axis has lam2 jumping by nu: its polynomial estimate oscillates
    # (Gibbs), the control-based lam4 = -2 (1 - w) u2 stays within 1e-3.
    np.testing.assert_allclose(d.lam_control[1], exact[7], atol=1e-3)


def test_non_convergence_is_reported():
    with pytest.warns(RuntimeWarning, match="direct"):
        res = solve_direct(obstacle_slice(), n_nodes=20, max_iter=2, max_refine=0)
    assert not res.success and res.status == 1
    assert "SLSQP" in res.message
    with pytest.raises(SliceFailure):
        solve_direct(obstacle_slice(), n_nodes=20, max_iter=2, max_refine=0,
                     raise_on_failure=True)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n_nodes": 3}, "n_nodes"),
        ({"n_nodes": (20, 10)}, "n_nodes"),
        ({"n_nodes": "many"}, "n_nodes"),
        ({"tol": -1.0}, "tol"),
        ({"max_iter": 0}, "max_iter"),
        ({"check_points": -1}, "check_points"),
        ({"check_points": 1.5}, "check_points"),
        ({"max_refine": -1}, "max_refine"),
        ({"constraint_tol": 0.0}, "constraint_tol"),
        ({"hamiltonian_tol": -1.0}, "hamiltonian_tol"),
        ({"blas_threads": 0}, "blas_threads"),
        ({"segments": 0}, "segments"),
        ({"segments": "many"}, "segments"),
        ({"segments": 6, "n_nodes": 20}, "segments"),
        ({"guess": object()}, "guess"),
    ],
)
def test_bad_arguments(kwargs, name):
    p = SliceProblem([0, 0, 0, 0], [L, 0, 0, 0], w=0.5)
    with pytest.raises(ValueError, match=f"`{name}"):
        solve_direct(p, **kwargs)


def planner_slice():
    # A slice of the default coverage plan: the exact extremal touches
    # obstacle 0 at t = 0.8923 (nu = 1.8676) and obstacle 2 at t = 1.6623
    # (nu = 0.6315); obstacle 1 stays clear.
    return SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], w=0.5, corridor=(-0.25, 0.25),
                        obstacles=[Circle(1.1322210842282328, -0.11883808639782067, 0.2340199449548335),
                                   Circle(8.480579390302147, -0.09817156702774277, 0.012818346625399303),
                                   Circle(2.405244964820472, 0.28043137879909263, 0.1802433721803537)])


def test_planner_slice_segments_at_the_touches_match_the_exact_extremal():
    from pontryagin_cov.ocp.crosscheck import CROSS_CHECK_TOLERANCES, solve_slice

    p = planner_slice()
    res = solve_slice(p)
    assert res.method == "indirect" and res.success
    assert res.cost == pytest.approx(3.51882139589243, rel=1e-9)
    d = res.counterpart
    assert d.success and d.n_segments == 3 and d.free_breaks
    assert CROSS_CHECK_TOLERANCES["state_atol"] == 1e-3  # the default, unchanged
    assert res.cross_check.agree
    assert abs(d.cost - res.cost) / res.cost < 1e-5
    # Breaks at the touch points make every segment's exact solution a cubic:
    # the direct solution is the exact extremal to the NLP tolerance.
    assert res.cross_check.cost_rel_diff < 1e-9
    assert res.cross_check.max_state_diff < 1e-6
    touches = sorted((a for a in res.arcs if a.kind == "touch"), key=lambda a: a.t_start)
    assert [a.constraint for a in touches] == ["obstacle 0", "obstacle 2"]
    np.testing.assert_allclose(d.breaks, [a.t_start for a in touches], atol=1e-6)
    for a in touches:
        assert d.constraint_multipliers[a.constraint]["total"] == pytest.approx(a.multiplier, rel=1e-5)
    assert d.constraint_multipliers["obstacle 1"]["total"] == pytest.approx(0.0, abs=1e-9)
    # The costate jump lam(t1+) - lam(t1-) = nu grad g sits at the junction,
    # between the last node of one segment and the first of the next.
    k = int(np.flatnonzero(np.isclose(d.t_nodes, touches[0].t_start))[0])
    c = p.constraints[[q.name for q in p.constraints].index("obstacle 0")]
    x1, x2 = d.x_nodes[0, k], d.x_nodes[1, k]
    jump = d.lam_nodes[:2, k + 1] - d.lam_nodes[:2, k]
    np.testing.assert_allclose(jump, touches[0].multiplier * c.grad(x1, x2), atol=1e-4)


def test_single_interval_converges_only_algebraically_through_a_touch():
    # The same slice on one interval: the kink of u2 between nodes costs
    # accuracy (measured: rel. error in J ~ N^-3.6), segments remove it.
    p = obstacle_slice()
    exact = 3.4436284742  # closed form of document 2 (derivations)
    one = solve_direct(p, n_nodes=20, segments=1)
    seg = solve_direct(p, n_nodes=20)
    assert one.n_segments == 1 and seg.n_segments == 2
    assert abs(one.cost - exact) / exact > 1e-7
    assert seg.cost == pytest.approx(exact, rel=1e-9)
    assert seg.breaks[0] == pytest.approx(seg.tf / 2, abs=1e-7)  # symmetric slice


def test_fixed_segments():
    p = obstacle_slice()
    res = solve_direct(p, n_nodes=40, segments=4)
    assert res.success and res.n_segments == 4 and not res.free_breaks
    np.testing.assert_allclose(np.diff(np.concatenate([[0], res.breaks, [res.tf]])), res.tf / 4,
                               rtol=1e-12)
    assert res.cost == pytest.approx(3.4436284742, rel=1e-5)


# A Bryson-Denham-like slice: x2 rises from 0.375 at speed 1 to the corridor
# edge x2 = 0.6 (ell = 0.225), rides it, and leaves at speed -1. The exact
# extremal (document 2 and test_multiarc): x2 on [0, 3 ell] is Bryson-Denham's
# cubic, x2 = 0.6 on [3 ell, T - 3 ell] (u2 = 0), its mirror image after; x1
# is the free cubic of the x1 axis, and J = min_T [w T + (1 - w) 12 (10 - T)^2
# / T^3] + (1 - w) 8 / (9 ell).
ELL = 0.225


def boundary_arc_slice(corridor):
    return SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], 0.5, corridor=corridor)


def boundary_arc_closed_form(w=0.5):
    """``(T, J)``: the optimal final time (a root of dJ/dT) and cost."""
    from scipy.optimize import brentq

    def dJ(T):
        return w + (1 - w) * (-24 * (L - T) / T**3 - 36 * (L - T) ** 2 / T**4)

    T = brentq(dJ, 1, 9.99, xtol=1e-15, rtol=1e-15)
    return T, w * T + (1 - w) * 12 * (L - T) ** 2 / T**3 + (1 - w) * 8 / (9 * ELL)


def boundary_arc_exact(T, t):
    """States (4, m) and controls (2, m) of the exact boundary-arc extremal."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    a, b = np.linalg.solve([[T**2, T**3], [2 * T, 3 * T**2]], [L - T, 0.0])
    s = np.clip(t / (3 * ELL), 0, 1)          # entry arc: 1 - s
    e = np.clip((T - t) / (3 * ELL), 0, 1)    # exit arc: 1 - e
    x2 = 0.375 + ELL * (1 - (1 - s) ** 3) - ELL * (1 - e) ** 3
    v2 = (1 - s) ** 2 - (1 - e) ** 2
    u2 = -2 / (3 * ELL) * ((1 - s) + (1 - e))
    X = np.vstack([t + a * t**2 + b * t**3, x2, 1 + 2 * a * t + 3 * b * t**2, v2])
    return X, np.vstack([2 * a + 6 * b * t, u2])


def test_boundary_arc_closed_form_is_consistent():
    T, J = boundary_arc_closed_form()
    assert T == pytest.approx(5.877484899694811, abs=1e-12)
    assert J == pytest.approx(5.416279407362271, rel=1e-14)
    # ...and it is the minimum over T of the cost of the structure
    best = minimize_scalar(lambda T: 0.5 * T + 6 * (L - T) ** 2 / T**3, bounds=(1.0, 9.9),
                           method="bounded", options={"xatol": 1e-12})
    assert best.x == pytest.approx(T, abs=1e-6)
    assert best.fun + 4 / (9 * ELL) == pytest.approx(J, rel=1e-14)


def test_corridor_rows_include_the_fixed_end_nodes():
    # The exact extremal, sampled on segments with breaks at its entry and
    # exit, meets every corridor row of the transcription and has the exact
    # cost. (A measured bug: the linear check-point rows dropped the terms of
    # the eliminated end nodes x(0), x(tf), making rows next to the ends up to
    # 0.011 wrong, so the exact path looked infeasible.)
    from pontryagin_cov.ocp.direct import DirectTranscription
    from pontryagin_cov.ocp.transcription import Mesh

    T, J = boundary_arc_closed_form()
    p = boundary_arc_slice((0.125, 0.6))
    hi = [c for c in p.constraints if c.name == "corridor hi"][0]
    h = np.diff([0.0, 3 * ELL, T - 3 * ELL, T])
    tr = DirectTranscription(p, Mesh([6, 31, 6], h / T, free_breaks=True), 1,
                             touches=[(1, hi), (2, hi)])
    z = tr.guess_from(lambda t: boundary_arc_exact(T, t)[0],
                      lambda t: boundary_arc_exact(T, t)[1], h)
    assert np.max(np.abs(tr.defects(z))) < 1e-10
    assert np.max(np.abs(tr.touch_values(z))) < 1e-12
    assert tr.inequalities(z).min() > -1e-12
    assert tr.cost(z) == pytest.approx(J, rel=1e-10)


@pytest.mark.parametrize("corridor", [(0.125, 0.6), (None, 0.6)])
def test_boundary_arc_segments_match_the_closed_form(corridor):
    # 'auto' places the entry and exit junctions of the boundary arc (g = 0,
    # dg/dt = 0 at each) with a segment on the edge between them: every arc
    # of the exact extremal is a cubic on its segment. (Before: 'auto' fell
    # back to one interval, 5.3e-3 above the optimum, and with the one-sided
    # corridor to a wrong structure 2.8e-2 above.)
    T, J = boundary_arc_closed_form()
    p = boundary_arc_slice(corridor)
    assert p.corridor == corridor
    res = solve_direct(p, n_nodes=40)
    assert res.success and res.n_segments == 3 and res.free_breaks
    assert res.cost == pytest.approx(J, rel=1e-7)
    assert res.tf == pytest.approx(T, abs=1e-4)
    # J is quadratic in a break time, so the breaks are known to about the
    # square root of the NLP tolerance (measured: 1.7e-5).
    np.testing.assert_allclose(res.breaks, [3 * ELL, T - 3 * ELL], atol=1e-4)
    t = np.linspace(0, res.tf, 201)
    np.testing.assert_allclose(res.sol(t)[:4], boundary_arc_exact(T, t)[0], atol=1e-4)
    on = (t > res.breaks[0] + 1e-3) & (t < res.breaks[1] - 1e-3)
    # On the edge the NLP is flat in x2 (a dent of depth d costs O(d^2)):
    # measured 1.1e-6 below it, inside the corridor.
    assert np.max(np.abs(res.sol(t[on])[1] - 0.6)) < 1e-5
    assert np.max(np.abs(res.sol.control(t[on])[1])) < 1e-4


def test_small_disc_on_the_sweep_line_segments_at_the_touch():
    # Random slice #14 of benchmarks/bench_direct.py: the disc (diameter 0.27)
    # sits on the sweep line, smaller than the row spacing of the coarse
    # 16-node solve, whose path went straight through it (0.066 deep); the
    # segment solve from there failed and the one-interval fallback missed the
    # keep-out check (1.08e-5). Rows at the coarse dips make the coarse path go
    # round the disc. Exact extremal (solve_indirect): one touch at
    # t = 2.111829364717133 with nu = 0.15681217574143877.
    p = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], w=0.5, corridor=(0.135, 0.625),
                     obstacles=[Circle(3.319460885021323, 0.3782602237104796, 0.13311898723246582)])
    res = solve_direct(p, n_nodes=40)
    assert res.success and res.n_segments == 2 and res.free_breaks
    assert res.max_violation <= 1e-6
    assert res.cost == pytest.approx(3.451178287473442, rel=1e-9)
    assert res.tf == pytest.approx(5.887858587725261, abs=1e-5)
    assert res.breaks[0] == pytest.approx(2.111829364717133, abs=1e-5)
    assert res.constraint_multipliers["obstacle 0"]["total"] == pytest.approx(0.15681217574143877,
                                                                              rel=1e-4)


def test_failed_segments_fall_back_to_one_full_interval(monkeypatch):
    """When the segments at the contacts fail, the result is one interval of
    n_nodes, not the 16-node coarse solve (it once was)."""
    import pontryagin_cov.ocp.direct as direct

    trials = direct._segment_trials

    def failed(*args):
        tr, res, _, _, nit, nref = trials(*args)
        return tr, res, False, False, nit, nref
    monkeypatch.setattr(direct, "_segment_trials", failed)
    res = direct.solve_direct(make_obstacle_slice(), n_nodes=40)
    assert res.n_segments == 1 and res.n_nodes == 40
    assert res.success and res.cost == pytest.approx(3.44362847, rel=1e-4)


def test_with_fractions_keeps_the_transcription_but_the_mesh():
    """`_polish_breaks` re-solves at fixed breaks through `with_fractions`: the same
    nodes, check points, extra check points and touches, on the given segment durations."""
    from pontryagin_cov.ocp.transcription import DirectTranscription, Mesh

    p = make_obstacle_slice()
    c = p.constraints[-1]
    tr = DirectTranscription(p, Mesh([8, 10], [0.5, 0.5], free_breaks=True), 3,
                             [np.array([0.25]), np.array([-0.5, 0.5])], touches=[(1, c)])
    fixed = tr.with_fractions([0.3, 0.9])
    assert fixed.nodes == [8, 10] and fixed.check_points == 3
    assert fixed.touches == tr.touches and not fixed.free_breaks
    assert [e.tolist() for e in fixed.extra_tau] == [e.tolist() for e in tr.extra_tau]
    assert 0.25 in tr.extra_tau[0] and {-0.5, 0.5} <= set(tr.extra_tau[1])
    np.testing.assert_allclose(fixed.fractions, [0.25, 0.75], rtol=1e-15)
    assert fixed.n_free == tr.n_free - 1  # one time (tf) in place of two durations
