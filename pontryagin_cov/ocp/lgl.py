"""Legendre-Gauss-Lobatto (LGL) nodes, weights, differentiation and interpolation.

The ``n = N + 1`` LGL nodes on ``[-1, 1]`` are the end points and the ``N - 1``
roots of ``P_N'``, the derivative of the Legendre polynomial of degree ``N``.
They carry the three ingredients of a pseudospectral transcription:

* quadrature weights ``w_j = 2 / (N (N + 1) P_N(x_j)^2)``, exact for
  polynomials of degree ``<= 2N - 1``;
* the differentiation matrix ``D`` (``(D f)_i = p'(x_i)`` for the interpolant
  ``p`` of degree ``<= N`` through ``f_j = p(x_j)``);
* barycentric interpolation of nodal values to any point.

Everything is computed from the three-term Legendre recurrence; the interior
nodes by Newton's method started at the Chebyshev-Gauss-Lobatto points (no
polynomial root finder), which stays accurate up to a few hundred nodes.

References
----------
.. [1] C. Canuto, M. Y. Hussaini, A. Quarteroni, T. A. Zang, "Spectral Methods:
   Fundamentals in Single Domains", Springer, 2006, sec. 2.3.
.. [2] J.-P. Berrut, L. N. Trefethen, "Barycentric Lagrange interpolation",
   SIAM Review 46 (2004) 501-517.
"""

import functools

import numpy as np

__all__ = [
    "LGL",
    "lgl_nodes",
    "differentiation_matrix",
    "interpolation_matrix",
    "barycentric_interpolate",
]


def _check_n(n):
    if isinstance(n, bool) or int(n) != n or int(n) < 2:
        raise ValueError(f"`n` must be an integer >= 2 (number of nodes), got {n!r}.")
    return int(n)


def _legendre_pair(N, x):
    """``(P_N(x), P_{N-1}(x))`` by the three-term recurrence."""
    p_prev = np.ones_like(x)
    p = x.copy()
    for k in range(2, N + 1):
        p_prev, p = p, ((2 * k - 1) * x * p - (k - 1) * p_prev) / k
    return p, p_prev


@functools.lru_cache(maxsize=64)
def _lgl_cached(n):
    N = n - 1
    j = np.arange(n)
    # Chebyshev-Gauss-Lobatto start, ascending; Newton on (1 - x^2) P_N'(x),
    # written with P_N and P_{N-1} only (the update of von Winckel's lglnodes).
    x = -np.cos(np.pi * j / N)
    for _ in range(100):
        p, p_prev = _legendre_pair(N, x)
        dx = (x * p - p_prev) / (n * p)
        x = x - dx
        if np.max(np.abs(dx)) <= 1e-16:
            break
    x[0], x[-1] = -1.0, 1.0
    # Symmetrise: the nodes are symmetric about 0 exactly.
    x = 0.5 * (x - x[::-1])
    if n % 2 == 1:
        x[N // 2] = 0.0
    p, _ = _legendre_pair(N, x)
    w = 2.0 / (N * n * p**2)
    # Barycentric weights: the node polynomial is c (x^2 - 1) P_N'(x), whose
    # derivative at every LGL node is proportional to P_N(x_j) (Legendre's ODE).
    v = 1.0 / p
    v = v / np.max(np.abs(v))
    diff = x[:, None] - x[None, :]
    np.fill_diagonal(diff, 1.0)
    D = (v[None, :] / v[:, None]) / diff
    np.fill_diagonal(D, 0.0)
    # Negative-sum trick: D applied to a constant is zero to rounding.
    np.fill_diagonal(D, -np.sum(D, axis=1))
    for arr in (x, w, v, D):
        arr.setflags(write=False)
    return x, w, v, D


class LGL:
    """The LGL nodes, weights, barycentric weights and differentiation matrix.

    Parameters
    ----------
    n : int
        Number of nodes, ``n = N + 1 >= 2`` (polynomial degree ``N``).

    Attributes
    ----------
    n : int
    x : ndarray, shape (n,)
        Nodes, ascending, ``x[0] = -1``, ``x[-1] = 1``.
    w : ndarray, shape (n,)
        Quadrature weights: ``sum(w * f(x))`` integrates polynomials of degree
        ``<= 2N - 1`` exactly over ``[-1, 1]``.
    v : ndarray, shape (n,)
        Barycentric interpolation weights (scaled to ``max |v| = 1``).
    D : ndarray, shape (n, n)
        Differentiation matrix.

    Examples
    --------
    >>> from pontryagin_cov.ocp.lgl import LGL
    >>> q = LGL(5)
    >>> round(float(q.w @ q.x**4), 12)  # int_{-1}^{1} x^4 dx = 2/5
    0.4
    """

    def __init__(self, n):
        self.n = _check_n(n)
        self.x, self.w, self.v, self.D = _lgl_cached(self.n)

    def interpolation_matrix(self, s):
        """Matrix ``P`` with ``P @ f`` the interpolant at the points ``s``, shape (m, n)."""
        return interpolation_matrix(self.x, self.v, s)

    def interpolate(self, f, s):
        """Interpolant of the nodal values ``f`` (shape (k, n) or (n,)) at ``s``."""
        return barycentric_interpolate(self.x, self.v, f, s)

    def __repr__(self):
        return f"LGL(n={self.n})"


def lgl_nodes(n):
    """LGL nodes and quadrature weights.

    Parameters
    ----------
    n : int
        Number of nodes (``>= 2``).

    Returns
    -------
    x, w : ndarray, shape (n,)
    """
    q = LGL(n)
    return q.x, q.w


def differentiation_matrix(n):
    """LGL differentiation matrix ``D``, shape (n, n).

    Parameters
    ----------
    n : int
        Number of nodes (``>= 2``).
    """
    return LGL(n).D


def interpolation_matrix(x, v, s):
    """Barycentric interpolation matrix from the nodes ``x`` to the points ``s``.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Distinct nodes.
    v : ndarray, shape (n,)
        Barycentric weights of the nodes.
    s : array_like, shape (m,)
        Evaluation points.

    Returns
    -------
    P : ndarray, shape (m, n)
        ``P @ f`` is the interpolant of the nodal values ``f`` at ``s``; a row
        of a point that coincides with a node is the unit vector of that node.
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    diff = s[:, None] - x[None, :]
    exact = diff == 0.0
    diff[exact] = 1.0
    P = v[None, :] / diff
    P /= np.sum(P, axis=1, keepdims=True)
    hit = np.any(exact, axis=1)
    if np.any(hit):
        P[hit] = exact[hit].astype(float)
    return P


def barycentric_interpolate(x, v, f, s):
    """Evaluate the interpolant of nodal values ``f`` at ``s``.

    Parameters
    ----------
    x, v : ndarray, shape (n,)
        Nodes and barycentric weights.
    f : array_like, shape (k, n) or (n,)
        Nodal values, state-major.
    s : array_like, shape (m,)

    Returns
    -------
    ndarray, shape (k, m) or (m,)
    """
    f = np.asarray(f, dtype=float)
    P = interpolation_matrix(x, v, s)
    return f @ P.T
