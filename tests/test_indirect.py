"""solve_indirect against closed forms: free slices, the obstacle slice, failures."""

import numpy as np
import pytest
from scipy.integrate import solve_bvp
from scipy.optimize import brentq

from pontryagin_cov import Circle, SliceFailure, SliceProblem, Trajectory, solve_indirect
from pontryagin_cov.ocp.conditions import necessary_conditions
from pontryagin_cov.ocp.guess import FreeExtremal
from pontryagin_cov.ocp.verify import SolverOutput, build_result
from conftest import make_obstacle_slice, no_package_warning

REL = 1e-8


def axis_energy(T, L, v0, vf):
    """Minimum energy of one double-integrator axis over a fixed time T."""
    D = L - (v0 + vf) * T / 2
    return 12 * D**2 / T**3 + (vf - v0) ** 2 / T


def axis_energy_dT(T, L, v0, vf):
    D = L - (v0 + vf) * T / 2
    dD = -(v0 + vf) / 2
    return 24 * D * dD / T**3 - 36 * D**2 / T**4 - (vf - v0) ** 2 / T**2


def optimal_time(w, axes, lo=1e-3, hi=1e3):
    """argmin_T w T + (1 - w) sum E(T), from dJ/dT = 0 by bracketing."""
    dJ = lambda T: w + (1 - w) * sum(axis_energy_dT(T, *a) for a in axes)  # noqa: E731
    T = brentq(dJ, lo, hi, xtol=1e-15, rtol=1e-15)
    return T, w * T + (1 - w) * sum(axis_energy(T, *a) for a in axes)


@pytest.mark.parametrize("w", [0.1, 0.5, 0.9])
def test_rest_to_rest_closed_form(w):
    L = 10.0
    res = solve_indirect(SliceProblem([0, 0, 0, 0], [L, 0, 0, 0], w))
    tf = (36 * (1 - w) * L**2 / w) ** 0.25
    assert res.success and res.method == "indirect"
    assert res.tf == pytest.approx(tf, rel=REL)
    assert res.cost == pytest.approx(w * tf + (1 - w) * 12 * L**2 / tf**3, rel=REL)
    assert res.energy == pytest.approx(12 * L**2 / tf**3, rel=REL)
    assert res.continuation_steps == 0
    assert res.niter <= 2
    assert repr(res).startswith("SliceResult(method='indirect', success=True, status=0, tf=")


@pytest.mark.parametrize("w", [0.2, 0.5, 0.8])
def test_equal_speed_closed_form(w):
    L, v = 10.0, 1.0
    res = solve_indirect(SliceProblem([0, 0.3, v, 0], [L, 0.3, v, 0], w))
    T, J = optimal_time(w, [(L, v, v)], hi=L / v - 1e-9)
    assert res.tf == pytest.approx(T, rel=REL)
    assert res.cost == pytest.approx(J, rel=REL)


@pytest.mark.parametrize(
    "x0, xf",
    [
        ([0, 0, 0.5, 0], [10, 0, 2.0, 0]),  # along x1
        ([0, 0, 0, -1.0], [0, 6, 0, 0.5]),  # along x2
        ([1, 2, 0.3, -0.4], [7, -3, -1.0, 0.8]),  # diagonal
    ],
)
def test_unequal_end_velocities_closed_form(x0, xf):
    w = 0.4
    res = solve_indirect(SliceProblem(x0, xf, w))
    axes = [(xf[i] - x0[i], x0[i + 2], xf[i + 2]) for i in (0, 1)]
    T, J = optimal_time(w, axes)
    assert res.success
    assert res.tf == pytest.approx(T, rel=REL)
    assert res.cost == pytest.approx(J, rel=REL)
    np.testing.assert_allclose(res.x[:, 0], x0, atol=1e-12)
    np.testing.assert_allclose(res.x[:, -1], xf, atol=1e-10)


def test_costates_and_hamiltonian():
    w = 0.3
    res = solve_indirect(SliceProblem([0, 0, 1, 0], [8, 2, 0, -1], w))
    lam = res.lam
    np.testing.assert_allclose(lam[0], lam[0, 0], atol=1e-10)
    np.testing.assert_allclose(lam[1], lam[1, 0], atol=1e-10)
    np.testing.assert_allclose(lam[2], -2 * (1 - w) * res.u[0], atol=1e-12)
    np.testing.assert_allclose(lam[3], -2 * (1 - w) * res.u[1], atol=1e-12)
    # lam3' = -lam1: lam3 is linear with slope -lam1.
    slope = np.polyfit(res.t, lam[2], 1)[0]
    assert slope == pytest.approx(-lam[0, 0], rel=1e-9)
    assert abs(res.max_hamiltonian) <= 1e-6
    assert np.max(np.abs(res.hamiltonian)) <= 1e-6


def test_obstacle_slice_exact_touch_point():
    """The corridor-and-obstacle slice against its symmetric touch-point optimum.

    By symmetry the path touches the top of the circle, (5, 0.45), at tf / 2
    with x4 = 0 there. Then x1 is the free equal-speed profile and each half of
    x2 is a rest-to-rest cubic over a height of 0.075 in tf / 2:
    J(T) = w T + (1 - w) [12 (10 - T)^2 + 2 * 12 * 0.075^2 * 8] / T^3.
    """
    w = 0.5
    p = make_obstacle_slice(w)
    res = solve_indirect(p)
    h = 0.45 - 0.375
    e2 = 2 * 12 * h**2 * 8

    def dJ(T):
        return w + (1 - w) * (-24 * (10 - T) / T**3 - 3 * (12 * (10 - T) ** 2 + e2) / T**4)

    T = brentq(dJ, 1, 9.99, xtol=1e-15, rtol=1e-15)
    J = w * T + (1 - w) * (12 * (10 - T) ** 2 + e2) / T**3
    assert res.success and res.method == "indirect"
    assert res.tf == pytest.approx(T, rel=REL)
    assert res.cost == pytest.approx(J, rel=REL)
    assert res.max_violation <= 1e-9
    touches = [a for a in res.arcs if a.kind == "touch"]
    assert len(touches) == 1 and touches[0].constraint == "obstacle 0"
    assert touches[0].t_start == pytest.approx(T / 2, rel=1e-8)
    assert touches[0].multiplier > 0
    # The touch point is the top of the circle.
    y = res.sol(np.array([T / 2]))[:, 0]
    assert y[0] == pytest.approx(5.0, abs=1e-8)
    assert y[1] == pytest.approx(0.45, abs=1e-9)


def test_obstacle_slice_penalty_approaches_exact_from_below():
    """The exterior penalty relaxes the constraint: its J is below the exact J."""
    p = make_obstacle_slice()
    exact = solve_indirect(p)
    with no_package_warning():
        pen = solve_indirect(p, formulation="penalty", penalty_tol=2e-3)
    assert pen.method == "penalty" and pen.success
    assert pen.continuation_steps >= 2
    assert 0 < pen.max_violation <= 2e-3
    assert pen.cost < exact.cost
    assert abs(pen.cost - exact.cost) / exact.cost < 1e-4
    # Violation falls monotonically along the continuation.
    viol = [v for _, v, _ in pen.penalty_history]
    assert all(b < a for a, b in zip(viol, viol[1:]))


def test_inactive_constraints_need_no_continuation():
    p = SliceProblem([0, 0.1, 1, 0], [10, 0.1, 1, 0], 0.5, corridor=(0.01, 0.3),
                     obstacles=[Circle(5, 0.9, 0.2)])
    res = solve_indirect(p)
    assert res.success and res.continuation_steps == 0 and res.arcs == []
    assert res.max_violation == 0.0


def test_report_obstacle_free_experiment_total_time():
    """Facts file: r = 0.1, 50 sweeps from x1 = 0 to 10 at speed 1, w = 0.5.

    The report gives a total time of 293.26; every sweep is the same problem
    shifted in x2, so the total is 50 times the equal-speed optimum,
    50 * 5.8774849 = 293.874 (0.21 % above the report).
    """
    r = 0.1
    total = 0.0
    k = 0
    while r + 2 * r * k <= 10 - r + 1e-12:
        y = r + 2 * r * k
        res = solve_indirect(SliceProblem([0, y, 1, 0], [10, y, 1, 0], 0.5,
                                          corridor=(max(y - 2 * r + 0.01, 0), min(y + 2 * r, 10))))
        assert res.success and res.continuation_steps == 0
        total += res.tf
        k += 1
    assert k == 50
    assert total == pytest.approx(293.26, rel=5e-3)
    assert total == pytest.approx(50 * optimal_time(0.5, [(10, 1, 1)], hi=9.999)[0], rel=1e-9)


def test_time_reversed_extremal_is_a_failure():
    """The BVP also has an extremal with tf < 0; it is never accepted."""
    w = 0.5
    x0, xf = np.array([0, 0, 1.0, 0]), np.array([10, 0, 1.0, 0])
    quartic_roots = np.roots([w, 0, -(1 - w) * 12, -2 * (1 - w) * (-240), -3 * (1 - w) * 1200])
    neg = [r.real for r in quartic_roots if abs(r.imag) < 1e-12 and r.real < 0][0]
    ext = FreeExtremal(x0, xf, w, tf=neg)
    num = necessary_conditions().numeric(SliceProblem(x0, xf, w))
    tau = np.linspace(0, 1, 11)
    bvp = solve_bvp(num.fun, num.bc, tau, ext(tau * neg), [neg], fun_jac=num.fun_jac,
                    bc_jac=num.bc_jac, tol=1e-8)
    assert bvp.success and bvp.p[0] < 0  # solve_bvp itself accepts it
    traj = Trajectory([bvp.sol], [bvp.p[0]], knots=[bvp.x])
    with pytest.warns(RuntimeWarning, match="time-reversed"):
        res = build_result(SliceProblem(x0, xf, w),
                           SolverOutput(traj, "indirect", converged=True, message="test",
                                        H_of_y=num.H))
    assert not res.success and res.status == 3

    class Reversed:
        tf = neg
        sol = staticmethod(ext)

    with pytest.raises(ValueError, match="guess.tf"):
        solve_indirect(SliceProblem(x0, xf, w), guess=Reversed())


def test_failure_is_reported_and_can_raise():
    """A penalty asked for 1e-9 on a mesh of 600 nodes cannot reach it (it stops near
    5e-4): a failure by the mesh, not by a clock, so the same on every machine."""
    p = make_obstacle_slice()
    kw = dict(formulation="penalty", penalty_tol=1e-9, max_nodes=600, time_budget=None)
    with pytest.warns(RuntimeWarning, match="not solved"):
        res = solve_indirect(p, **kw)
    assert not res.success and res.status == 2
    assert res.max_violation > 1e-9 and "constraint violated" in res.message
    with pytest.raises(SliceFailure) as info:
        solve_indirect(p, raise_on_failure=True, **kw)
    assert not info.value.result.success and info.value.result.status == 2


def test_warm_start_from_previous_solution():
    p = make_obstacle_slice()
    first = solve_indirect(p)
    again = solve_indirect(p, guess=first)
    assert again.success and again.cost == pytest.approx(first.cost, rel=1e-10)
    assert again.seed == "guess"  # the guess's touch point seeded the exact solve


def test_guess_cannot_lead_the_free_extremal_astray():
    """A guess far from the optimum (here: twice the optimal tf) changes nothing
    for a free slice: its extremal starts from the closed form."""
    p = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5)
    best = solve_indirect(p)

    class Slow:
        tf = 2 * best.tf

        @staticmethod
        def sol(t):
            return best.sol(t / 2)

    res = solve_indirect(p, guess=Slow())
    assert res.success and res.tf == pytest.approx(best.tf, rel=1e-12)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(formulation="newton"), "formulation"),
        (dict(tol=0.0), "tol"),
        (dict(tol=float("nan")), "tol"),
        (dict(max_nodes=3), "max_nodes"),
        (dict(max_nodes=40), "max_nodes"),
        (dict(constraint_tol=-1.0), "constraint_tol"),
    ],
)
def test_bad_solver_arguments(kwargs, name):
    p = SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], 0.5)
    with pytest.raises(ValueError, match=f"`{name}`"):
        solve_indirect(p, **kwargs)


@pytest.mark.parametrize(
    "kwargs, name",
    [(dict(tol=None), "tol"), (dict(max_nodes=float("nan")), "max_nodes"),
     (dict(max_nodes="100"), "max_nodes")],
)
def test_bad_solver_argument_types(kwargs, name):
    p = SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], 0.5)
    with pytest.raises(TypeError, match=f"`{name}`"):
        solve_indirect(p, **kwargs)
    with pytest.raises(TypeError, match="`problem`"):
        solve_indirect(None)


def test_walled_off_corridor_fails_at_once():
    p = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, corridor=(-0.25, 0.25),
                     obstacles=[Circle(5, 0.1, 0.2), Circle(5.1, -0.15, 0.15)])
    with pytest.warns(RuntimeWarning, match="no passage"):
        res = solve_indirect(p)
    assert not res.success and res.status == 6
    assert "obstacle 0, obstacle 1" in res.message
    assert res.niter == 0 and res.continuation_steps == 0  # nothing was attempted


def test_an_unmeasured_violation_is_no_success():
    """A violation that could not be measured (nan) fails the verdict, as an
    unmeasured H does: nan compares False with every tolerance."""
    from pontryagin_cov.exceptions import CONSTRAINT_VIOLATED
    from pontryagin_cov.ocp.verify import Tolerances, _verdict

    status, message = _verdict({"max_violation": float("nan"), "max_hamiltonian": 0.0},
                               True, None, "converged", Tolerances(), True)
    assert status == CONSTRAINT_VIOLATED and "nan" in message


def test_a_runaway_direct_iterate_is_no_seed():
    """The free extremal's J bounds every feasible path's from below: a direct seed
    far above it, or with a final time far off the free one's, is not used."""
    from types import SimpleNamespace

    from pontryagin_cov.ocp.guess import free_extremal
    from pontryagin_cov.ocp.indirect import SEED_COST_RATIO, SEED_TF_RATIO, _runaway

    p = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, obstacles=[Circle(5.0, 0.1, 0.5)])
    free = free_extremal(p)
    assert _runaway(p, SimpleNamespace(cost=3 * free.cost, tf=2 * free.tf)) == ""
    assert "J = " in _runaway(p, SimpleNamespace(cost=1.01 * SEED_COST_RATIO * free.cost,
                                                tf=free.tf))
    assert "tf = " in _runaway(p, SimpleNamespace(cost=free.cost, tf=1.01 * SEED_TF_RATIO * free.tf))
    assert "tf = " in _runaway(p, SimpleNamespace(cost=free.cost, tf=free.tf / SEED_TF_RATIO))
