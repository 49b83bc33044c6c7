"""LGL nodes, weights, differentiation and interpolation against exact polynomial calculus."""

import numpy as np
import pytest
from numpy.polynomial import legendre as leg

from pontryagin_cov.ocp.lgl import (
    LGL,
    barycentric_interpolate,
    differentiation_matrix,
    interpolation_matrix,
    lgl_nodes,
)

SIZES = [2, 3, 4, 5, 8, 13, 21, 40, 65]


def test_known_small_rules():
    # n = 3: nodes -1, 0, 1 and Simpson's weights; n = 4: +-1/sqrt(5), weights 1/6, 5/6.
    x, w = lgl_nodes(3)
    np.testing.assert_allclose(x, [-1.0, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(w, [1 / 3, 4 / 3, 1 / 3], rtol=1e-14)
    x, w = lgl_nodes(4)
    s = 1 / np.sqrt(5)
    np.testing.assert_allclose(x, [-1, -s, s, 1], rtol=1e-14)
    np.testing.assert_allclose(w, [1 / 6, 5 / 6, 5 / 6, 1 / 6], rtol=1e-14)
    D = differentiation_matrix(3)
    np.testing.assert_allclose(D, [[-1.5, 2, -0.5], [-0.5, 0, 0.5], [0.5, -2, 1.5]], atol=1e-14)


@pytest.mark.parametrize("n", SIZES + [101, 201])
def test_interior_nodes_are_roots_of_legendre_derivative(n):
    x, _ = lgl_nodes(n)
    N = n - 1
    assert x[0] == -1.0 and x[-1] == 1.0
    assert np.all(np.diff(x) > 0)
    if N >= 2:
        c = np.zeros(n)
        c[-1] = 1.0
        dP = leg.legval(x[1:-1], leg.legder(c))
        # |P_N'| has size N^2 near the ends: compare to that scale.
        assert np.max(np.abs(dP)) < 1e-12 * N**2
    np.testing.assert_allclose(x, -x[::-1], atol=1e-15)


@pytest.mark.parametrize("n", SIZES)
def test_quadrature_exact_to_degree_2N_minus_1(n):
    x, w = lgl_nodes(n)
    N = n - 1
    for k in range(2 * N):
        exact = 0.0 if k % 2 else 2.0 / (k + 1)
        # monomials up to degree 2N-1 grow no larger than 1 on [-1, 1]
        assert w @ x**k == pytest.approx(exact, abs=1e-13)
    # ...but not degree 2N: the rule gives 2/N for int P_N^2 = 2/(2N+1).
    c = np.zeros(n)
    c[-1] = 1.0
    assert w @ leg.legval(x, c) ** 2 == pytest.approx(2.0 / N, rel=1e-12)


@pytest.mark.parametrize("n", SIZES)
def test_differentiation_exact_for_degree_N(n):
    q = LGL(n)
    rng = np.random.default_rng(n)
    c = rng.standard_normal(n)  # Legendre series of degree N
    f = leg.legval(q.x, c)
    df = leg.legval(q.x, leg.legder(c))
    err = np.max(np.abs(q.D @ f - df))
    assert err <= 1e-10 * max(1.0, np.max(np.abs(df)))
    np.testing.assert_allclose(q.D @ np.ones(n), 0.0, atol=1e-12)


@pytest.mark.parametrize("n", SIZES)
def test_summation_by_parts(n):
    # w_i D_ij + w_j D_ji = B_ij, B = diag(-1, 0, ..., 0, 1): the identity behind
    # the covector mapping of the direct solver.
    q = LGL(n)
    B = np.zeros((n, n))
    B[0, 0], B[-1, -1] = -1.0, 1.0
    S = q.w[:, None] * q.D
    np.testing.assert_allclose(S + S.T, B, atol=1e-11 * n)


@pytest.mark.parametrize("n", SIZES)
def test_barycentric_interpolation_exact_for_degree_N(n):
    q = LGL(n)
    rng = np.random.default_rng(100 + n)
    c = rng.standard_normal((3, n))
    f = np.array([leg.legval(q.x, ci) for ci in c])
    s = np.concatenate([np.linspace(-1, 1, 301), q.x[:3]])
    exact = np.array([leg.legval(s, ci) for ci in c])
    got = q.interpolate(f, s)
    assert got.shape == (3, s.size)
    np.testing.assert_allclose(got, exact, atol=1e-10)
    P = q.interpolation_matrix(q.x)
    np.testing.assert_array_equal(P, np.eye(n))
    one = barycentric_interpolate(q.x, q.v, f[0], s)
    assert one.shape == (s.size,)
    np.testing.assert_allclose(interpolation_matrix(q.x, q.v, s) @ f[0], one, atol=1e-14)


def test_large_n_is_accurate():
    q = LGL(201)
    assert q.w.sum() == pytest.approx(2.0, abs=1e-13)
    f = q.x**7 - 3 * q.x**2
    np.testing.assert_allclose(q.D @ f, 7 * q.x**6 - 6 * q.x, atol=1e-9)
    assert q.w @ np.cos(q.x) == pytest.approx(2 * np.sin(1.0), abs=1e-14)


@pytest.mark.parametrize("bad", [1, 0, -3, 2.5, "4", True])
def test_bad_n(bad):
    with pytest.raises(ValueError, match="`n`"):
        LGL(bad)
