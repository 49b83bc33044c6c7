"""The SymPy derivation: each necessary condition, and the lambdified Jacobians."""

import numpy as np
import pytest
import sympy as sp

from pontryagin_cov import Circle, SliceProblem, necessary_conditions
from conftest import OBSTACLE, make_obstacle_slice


@pytest.fixture(scope="module")
def nc():
    return necessary_conditions()


def test_derivation_is_cached(nc):
    assert necessary_conditions() is nc


def test_control_law_and_convexity(nc):
    l3, l4 = nc.lam[2:]
    w = nc.w
    assert sp.simplify(nc.control_law[nc.u[0]] + l3 / (2 * (1 - w))) == 0
    assert sp.simplify(nc.control_law[nc.u[1]] + l4 / (2 * (1 - w))) == 0
    # d2H/du2 = 2 (1 - w) I: positive definite exactly when w < 1
    assert nc.control_hessian == 2 * (1 - w) * sp.eye(2)


def test_state_and_costate_equations(nc):
    x1, x2, x3, x4 = nc.x
    l1, l2, l3, l4 = nc.lam
    w = nc.w
    assert list(nc.state_equations) == [x3, x4, -l3 / (2 * (1 - w)), -l4 / (2 * (1 - w))]
    assert nc.costate_equations[2] == -l1
    assert nc.costate_equations[3] == -l2
    # With no active constraint (mu = 0) lam1 and lam2 are constant.
    assert nc.costate_equations[0].subs(nc.mu, 0) == 0
    assert nc.costate_equations[1].subs(nc.mu, 0) == 0


def test_free_time_condition_is_H_of_optimal_control(nc):
    H_star = nc.hamiltonian.subs(nc.control_law)
    assert sp.simplify(nc.free_time_condition.lhs - H_star) == 0
    assert nc.free_time_condition.rhs == 0


def test_printable(nc):
    text = nc.pretty()
    tex = nc.latex()
    for word in ("Hamiltonian", "control law", "costate equations", "free final time"):
        assert word in text and word in tex
    assert r"\lambda_{1}" in tex


@pytest.mark.parametrize("mu", [0.0, 50.0])
def test_lambdified_jacobians_match_finite_differences(nc, mu):
    p = make_obstacle_slice(obstacles=[OBSTACLE, Circle(2, 0.5, 0.1)])
    num = nc.numeric(p, mu=mu)
    rng = np.random.default_rng(1)
    y = rng.normal(size=(8, 7))
    y[0] = [5.0, 5.05, 2.0, 2.02, 4.9, 3.0, 5.1]
    y[1] = [0.35, 0.4, 0.45, 0.55, 0.7, 0.1, 0.33]  # inside obstacles and outside the corridor
    dfdy, dfdp = num.fun_jac(0.0, y, np.array([2.0]))
    eps = 1e-6
    for j in range(8):
        e = np.zeros((8, 1))
        e[j] = eps
        fd = (num.fun(0.0, y + e, [2.0]) - num.fun(0.0, y - e, [2.0])) / (2 * eps)
        np.testing.assert_allclose(dfdy[:, j, :], fd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(dfdp[:, 0, :], num.F(y), rtol=1e-12)
    ya, yb = y[:, 0], y[:, 3]
    dya, dyb, _ = num.bc_jac(ya, yb, [2.0])
    for j in range(8):
        e = np.zeros(8)
        e[j] = eps
        fd = (num.bc(ya, yb + e, [2.0]) - num.bc(ya, yb - e, [2.0])) / (2 * eps)
        np.testing.assert_allclose(dyb[:, j], fd, rtol=1e-6, atol=1e-7)
        fd = (num.bc(ya + e, yb, [2.0]) - num.bc(ya - e, yb, [2.0])) / (2 * eps)
        np.testing.assert_allclose(dya[:, j], fd, rtol=1e-6, atol=1e-7)


def test_penalty_term_sums_over_constraints(nc):
    """One derivation, any number of constraints: the sum matches term by term."""
    obstacles = [Circle(5, 0.3, 0.15), Circle(5.05, 0.35, 0.1)]
    p2 = SliceProblem([0, 0.6, 1, 0], [10, 0.6, 1, 0], 0.5, obstacles=obstacles)
    pa = SliceProblem([0, 0.6, 1, 0], [10, 0.6, 1, 0], 0.5, obstacles=obstacles[:1])
    pb = SliceProblem([0, 0.6, 1, 0], [10, 0.6, 1, 0], 0.5, obstacles=obstacles[1:])
    y = np.zeros((8, 3))
    y[0], y[1] = [5.0, 5.02, 9.0], [0.35, 0.3, 0.3]
    f = lambda p: nc.numeric(p, mu=10.0).F(y)[4:6]  # noqa: E731
    np.testing.assert_allclose(f(p2), f(pa) + f(pb), rtol=1e-14)
    # lam' = -mu P'(g) grad g with P = max(0, -g)^3, g = (d^2 - rho^2) / (2 rho)
    a, b, rho = 5, 0.3, 0.15
    g = ((5.0 - a) ** 2 + (0.35 - b) ** 2 - rho**2) / (2 * rho)
    expected = -10.0 * (-3 * g**2) * np.array([0.0, (0.35 - b) / rho])
    np.testing.assert_allclose(f(pa)[:, 0], expected, rtol=1e-12)


def test_boundary_arc_conditions_of_a_corridor_edge(nc):
    """On the upper edge g = hi - x2: g'' = -u2, so the arc has u2 = 0 and
    dH_b/du2 = 0 gives eta = -lam4 (the textbook flat-edge result)."""
    ba = nc.boundary_arc_conditions
    x1, x2, x3, x4 = nc.x
    hi = sp.Symbol("hi")
    edge = {nc.g(x1, x2): hi - x2}
    g2 = ba["g''"].rhs.subs(edge).doit()
    assert sp.simplify(g2 + nc.u[1]) == 0
    eta = ba["multiplier"].rhs.subs(edge).doit()
    assert sp.simplify(eta + nc.lam[3]) == 0
    u_arc = {e.lhs: e.rhs for e in ba["control"]}
    u2 = u_arc[nc.u[1]].subs(ba["_eta"], eta).subs(edge).doit()
    assert sp.simplify(u2) == 0
    # On a circle the arc control keeps g'' = 0: it supplies the centripetal
    # acceleration (|v|^2 / rho toward the centre at a tangent velocity).
    a, b, rho = nc.constraint_params["circle"]
    circ = {nc.g(x1, x2): nc.constraint_kinds["circle"]}
    u_c = [u_arc[ui].subs(ba["_eta"], ba["multiplier"].rhs).subs(circ).doit() for ui in nc.u]
    g2c = ba["g''"].rhs.subs(circ).doit().subs(dict(zip(nc.u, u_c)))
    assert sp.simplify(g2c) == 0
