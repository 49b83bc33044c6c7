"""`solve_bvp_blocks`: scipy's `solve_bvp` for a stack of independent arcs, at linear cost.

The multi-arc BVPs of the exact solves (`~pontryagin_cov.ocp.multiarc`,
`~pontryagin_cov.ocp.boundary`) stack ``nb`` arcs of 8 states each, every arc
on its own ``tau in [0, 1]``: arc ``i`` obeys ``dy_i/dtau = f_i(tau, y_i, p)``
and depends on no other arc's state and, among the parameters, only on its
duration ``p[block_params[i]]`` (the jump multipliers enter the junction
conditions only). So ``df/dy`` is block diagonal (``nb`` blocks of ``b x b``)
and ``df/dp`` has one column per block; the arcs are coupled only through the
boundary conditions.

`scipy.integrate.solve_bvp` (``scipy/integrate/_bvp.py``) does not know this:
it takes ``df/dy`` as dense ``n x n`` per node, forms the collocation
Jacobian's ``n x n`` blocks by dense stacked products (``stacked_matmul`` in
``construct_global_jac``, ``n^3`` per node) and hands the sparse LU every one
of those entries, zeros included. With ``n = 8 (K + 1)`` states for ``K``
contacts a Newton step then costs about ``K^3`` (measured on the disc-scaling
benchmark: 47 of 85 s of a 16-disc slice in ``stacked_matmul``).

This module is the same method, step for step, with the Jacobian assembled
from the per-arc blocks: the 4th-order Lobatto IIIA collocation (the solution
a C1 cubic spline whose derivative matches ``f`` at the nodes and the
interval midpoints), the damped Newton iteration on the affine-invariant
criterion ``||J^-1 r||^2`` alternating full and fixed-Jacobian steps, the
residual estimate by a 5-point Lobatto quadrature of the relative residual on
each interval, and the mesh refinement (one node into an interval whose rms
residual is above ``tol``, two above ``100 tol``), with scipy's constants
throughout (J. Kierzenka, L. F. Shampine, "A BVP Solver Based on Residual
Control and the Maltab PSE", ACM TOMS 27(3), 2001, 299-316; U. Ascher, R.
Mattheij, R. Russell, "Numerical Solution of Boundary Value Problems for
ODEs", SIAM 1995). Only the arithmetic of the Jacobian differs: each
collocation block is ``b x b`` (``b^3`` per arc and node), the global matrix
holds only those blocks, the parameter columns of each arc and the nonzero
boundary-condition entries, and its LU sees that structure. The work per
Newton step grows linearly in the number of arcs.

Given the same problem, the iterates are those of `solve_bvp` up to
round-off (the LU's pivot order differs): the tests compare both solvers'
answers.
"""

import functools
from typing import Callable, NamedTuple

import numpy as np
from scipy.optimize import OptimizeResult
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import splu

__all__ = ["solve_bvp_blocks", "BVP"]

EPS = np.finfo(float).eps

TERMINATION_MESSAGES = {  # as solve_bvp's
    0: "The algorithm converged to the desired accuracy.",
    1: "The maximum number of mesh nodes is exceeded.",
    2: "A singular Jacobian encountered when solving the collocation system.",
    3: "The solver was unable to satisfy boundary conditions tolerance on iteration 10.",
}


class BVP(NamedTuple):
    """A boundary-value problem as `scipy.integrate.solve_bvp` takes it.

    Parameters
    ----------
    fun, bc : callable
        The right-hand side ``fun(x, y, p)`` and the boundary conditions
        ``bc(ya, yb, p)``.
    fun_jac : callable
        ``fun``'s Jacobian: dense as for `solve_bvp`, or, with
        ``block_params``, the per-arc blocks of `solve_bvp_blocks`.
    bc_jac : callable, optional
        ``bc``'s Jacobian (None: finite differences, `solve_bvp` only).
    block_params : sequence of int, optional
        For a stack of arcs of equal size: the one parameter each arc's
        right-hand side depends on (None: no block structure).
    """

    fun: Callable
    bc: Callable
    fun_jac: Callable
    bc_jac: Callable = None
    block_params: tuple = None


class _Layout(NamedTuple):
    """The shape of a stacked system: ``nb`` arcs of ``b`` states, ``m`` nodes,
    ``k`` parameters, and the parameter of each arc."""

    nb: int
    b: int
    m: int
    k: int
    block_params: tuple


class _Mesh(NamedTuple):
    """A mesh: its nodes ``x`` and interval lengths ``h = diff(x)``."""

    x: np.ndarray
    h: np.ndarray


class _MeshSystem(NamedTuple):
    """The collocation system on one mesh: its interval lengths ``h``,
    ``col_fun(y, p)`` (`_collocation`), ``bc`` and ``jac(y, p, y_middle)``."""

    h: np.ndarray
    col_fun: Callable
    bc: Callable
    jac: Callable


@functools.lru_cache(maxsize=64)
def _indices(layout):
    """Row and column indices of the collocation part of the global Jacobian.

    Rows: the collocation residual of interval ``j`` and state ``s`` is row
    ``j n + s`` (``n = nb b``); columns: ``y`` at node ``q`` and state ``s``
    is column ``q n + s``, parameter ``l`` is column ``m n + l`` (solve_bvp's
    order). Returns the rows and columns of the diagonal blocks (``y`` at
    the interval's left node), of the same blocks shifted to its right node,
    and of the parameter column of each block.
    """
    nb, b, m, _, block_params = layout
    n = nb * b
    j = np.arange(m - 1)[:, None, None, None]
    i = np.arange(nb)[None, :, None, None]
    r = np.arange(b)[None, None, :, None]
    c = np.arange(b)[None, None, None, :]
    rows = np.broadcast_to(j * n + i * b + r, (m - 1, nb, b, b)).ravel()
    cols = np.broadcast_to(j * n + i * b + c, (m - 1, nb, b, b)).ravel()
    jp = np.arange(m - 1)[:, None, None]
    ip = np.arange(nb)[None, :, None]
    rp = np.arange(b)[None, None, :]
    prow = (jp * n + ip * b + rp).ravel()
    pcol = np.broadcast_to(m * n + np.asarray(block_params)[None, :, None], (m - 1, nb, b)).ravel()
    return rows, cols, prow, pcol


def _collocation(fun, y, p, x, h):
    """Collocation residuals, ``y``, ``f`` at the midpoints and ``f`` at the nodes
    (scipy's ``collocation_fun``)."""
    f = fun(x, y, p)
    y_middle = 0.5 * (y[:, 1:] + y[:, :-1]) - 0.125 * h * (f[:, 1:] - f[:, :-1])
    f_middle = fun(x[:-1] + 0.5 * h, y_middle, p)
    col_res = y[:, 1:] - y[:, :-1] - h / 6 * (f[:, :-1] + f[:, 1:] + 4 * f_middle)
    return col_res, y_middle, f, f_middle


def _global_jac(layout, h, at_nodes, at_middle, dbc):
    """The collocation system's Jacobian from the per-arc blocks (scipy's
    ``construct_global_jac``, block by block).

    ``at_nodes``: ``(dfdy, dfdp)`` at the nodes, of shapes (nb, b, b, m) and
    (nb, b, m), the derivative of each block with respect to its own states
    and its parameter; ``at_middle``: the same at the midpoints (``m - 1``
    points); ``dbc``: the boundary conditions' ``(dya, dyb, dp)``.
    """
    dfdy, dfdp = at_nodes
    dfdy_mid, dfdp_mid = at_middle
    n, m, k = layout.nb * layout.b, layout.m, layout.k
    A = np.moveaxis(dfdy, 3, 0)  # (m, nb, b, b)
    M = np.moveaxis(dfdy_mid, 3, 0)  # (m - 1, nb, b, b)
    hh = h[:, None, None, None]
    eye = np.identity(layout.b)
    MA0 = np.einsum("qiab,qibc->qiac", M, A[:-1])
    MA1 = np.einsum("qiab,qibc->qiac", M, A[1:])
    d0 = -eye - hh / 6 * (A[:-1] + 2 * M) - hh**2 / 12 * MA0
    d1 = eye - hh / 6 * (A[1:] + 2 * M) + hh**2 / 12 * MA1
    P = np.moveaxis(dfdp, 2, 0)  # (m, nb, b)
    Pm = np.moveaxis(dfdp_mid, 2, 0)  # (m - 1, nb, b)
    hp = h[:, None, None]
    Pm = Pm + 0.125 * hp * np.einsum("qiab,qib->qia", M, P[:-1] - P[1:])
    dPhi_dp = -hp / 6 * (P[:-1] + P[1:] + 4 * Pm)

    rows, cols, prow, pcol = _indices(layout)
    dya, dyb, dp = dbc
    r0 = (m - 1) * n
    ia, ja = np.nonzero(dya)
    ib, jb = np.nonzero(dyb)
    ip, jp = np.nonzero(dp)
    data = np.concatenate([d0.ravel(), d1.ravel(), dPhi_dp.ravel(), dya[ia, ja], dyb[ib, jb],
                           dp[ip, jp]])
    row = np.concatenate([rows, rows, prow, r0 + ia, r0 + ib, r0 + ip])
    col = np.concatenate([cols, cols + n, pcol, ja, (m - 1) * n + jb, m * n + jp])
    size = m * n + k
    return csc_matrix((data, (row, col)), shape=(size, size))


def _newton(system, y, p, bvp_tol, bc_tol):
    """scipy's ``solve_newton``: damped Newton with the affine-invariant criterion."""
    n, m = y.shape
    h, col_fun, bc, jac = system
    tol_r = 2 / 3 * h * 5e-2 * bvp_tol
    max_njev, max_iter, sigma, tau, n_trial = 4, 8, 0.2, 0.5, 4
    col_res, y_middle, f, f_middle = col_fun(y, p)
    bc_res = bc(y[:, 0], y[:, -1], p)
    res = np.hstack((col_res.ravel(order="F"), bc_res))
    njev = 0
    singular = False
    recompute_jac = True
    for _ in range(max_iter):
        if recompute_jac:
            J = jac(y, p, y_middle)
            njev += 1
            try:
                LU = splu(J)
            except RuntimeError:
                singular = True
                break
            step = LU.solve(res)
            cost = np.dot(step, step)
        y_step = step[: m * n].reshape((n, m), order="F")
        p_step = step[m * n :]
        alpha = 1
        for trial in range(n_trial + 1):
            y_new = y - alpha * y_step
            p_new = p - alpha * p_step
            col_res, y_middle, f, f_middle = col_fun(y_new, p_new)
            bc_res = bc(y_new[:, 0], y_new[:, -1], p_new)
            res = np.hstack((col_res.ravel(order="F"), bc_res))
            step_new = LU.solve(res)
            cost_new = np.dot(step_new, step_new)
            if cost_new < (1 - 2 * alpha * sigma) * cost:
                break
            if trial < n_trial:
                alpha *= tau
        y, p = y_new, p_new
        if njev == max_njev:
            break
        if (np.all(np.abs(col_res) < tol_r * (1 + np.abs(f_middle)))
                and np.all(np.abs(bc_res) < bc_tol)):
            break
        if alpha == 1:  # a full step: keep the Jacobian (BVP_SOLVER's approach)
            step, cost = step_new, cost_new
            recompute_jac = False
        else:
            recompute_jac = True
    return y, p, singular


def _rms_residuals(fun, sol, mesh, p, r_middle, f_middle):
    """scipy's ``estimate_rms_residuals``: rms relative residual per interval."""
    x, h = mesh
    x_middle = x[:-1] + 0.5 * h
    s = 0.5 * h * (3 / 7) ** 0.5
    x1, x2 = x_middle + s, x_middle - s
    y1, y2 = sol(x1), sol(x2)
    f1, f2 = fun(x1, y1, p), fun(x2, y2, p)
    r1 = (sol(x1, 1) - f1) / (1 + np.abs(f1))
    r2 = (sol(x2, 1) - f2) / (1 + np.abs(f2))
    r_middle = r_middle / (1 + np.abs(f_middle))
    r1 = np.sum(r1 * r1, axis=0)
    r2 = np.sum(r2 * r2, axis=0)
    r_middle = np.sum(r_middle * r_middle, axis=0)
    return (0.5 * (32 / 45 * r_middle + 49 / 90 * (r1 + r2))) ** 0.5


def _spline(y, yp, x, h):
    """The C1 cubic spline of the nodes' values and slopes (scipy's ``create_spline``)."""
    from scipy.interpolate import PPoly

    n, m = y.shape
    c = np.empty((4, n, m - 1), dtype=y.dtype)
    slope = (y[:, 1:] - y[:, :-1]) / h
    t = (yp[:, :-1] + yp[:, 1:] - 2 * slope) / h
    c[0] = t / h
    c[1] = (slope - yp[:, :-1]) / h - t
    c[2] = yp[:, :-1]
    c[3] = y[:, :-1]
    c = np.moveaxis(c, 1, 0)
    return PPoly(c, x, extrapolate=True, axis=1)


def _refine(x, insert_1, insert_2):
    """scipy's ``modify_mesh``: one node into each of ``insert_1``, two into ``insert_2``."""
    return np.sort(np.hstack((x, 0.5 * (x[insert_1] + x[insert_1 + 1]),
                              (2 * x[insert_2] + x[insert_2 + 1]) / 3,
                              (x[insert_2] + 2 * x[insert_2 + 1]) / 3)))


def _checked(bc, start, block_size, block_params):
    """The arguments of `solve_bvp_blocks` as arrays, ``(x, h, y, p, b, block_params)``,
    or a ValueError naming the bad one."""
    x, y, p = start
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError("`x` must be 1 dimensional.")
    h = np.diff(x)
    if np.any(h <= 0):
        raise ValueError("`x` must be strictly increasing.")
    y = np.asarray(y, dtype=float)
    p = np.asarray(p, dtype=float)
    n, k = y.shape[0], p.size
    b = int(block_size)
    block_params = tuple(int(i) for i in block_params)
    nb = len(block_params)
    if y.ndim != 2 or y.shape[1] != x.size:
        raise ValueError(f"`y` must have shape (n, {x.size}), got {y.shape}.")
    if nb * b != n:
        raise ValueError(f"`block_params` names {nb} arcs of `block_size` {b}, "
                         f"but `y` has {n} rows.")
    if any(not 0 <= i < k for i in block_params):
        raise ValueError(f"`block_params` must index `p` (size {k}), got {block_params}.")
    bc_res = np.asarray(bc(y[:, 0], y[:, -1], p), dtype=float)
    if bc_res.shape != (n + k,):
        raise ValueError(f"`bc` must return shape {(n + k,)}, got {bc_res.shape}.")
    return x, h, y, p, b, block_params


def _mesh_system(bvp, layout, mesh):
    """The collocation system of ``bvp`` on ``mesh`` (`_MeshSystem`)."""
    x, h = mesh
    x_middle = x[:-1] + 0.5 * h

    def col_fun(y, p):
        return _collocation(bvp.fun, y, p, x, h)

    def jac(y, p, y_middle):
        at_nodes = bvp.fun_jac(x, y, p)
        at_middle = bvp.fun_jac(x_middle, y_middle, p)
        dbc = bvp.bc_jac(y[:, 0], y[:, -1], p)
        return _global_jac(layout, h, at_nodes, at_middle, dbc)
    return _MeshSystem(h, col_fun, bvp.bc, jac)


def _solve_on_mesh(bvp, layout, mesh, start, tol):
    """One Newton solve on ``mesh`` from ``start = (y, p)``, and its residuals.

    Returns ``(y, p, singular, f, sol, rms_res, max_bc_res)``: the iterate,
    whether the Jacobian was singular, ``f`` at the nodes, the cubic spline,
    the rms residual of each interval and the largest boundary residual.
    """
    x, h = mesh
    y, p, singular = _newton(_mesh_system(bvp, layout, mesh), *start, tol, tol)
    col_res, y_middle, f, f_middle = _collocation(bvp.fun, y, p, x, h)
    max_bc_res = np.max(np.abs(bvp.bc(y[:, 0], y[:, -1], p)))
    sol = _spline(y, f, x, h)
    rms_res = _rms_residuals(bvp.fun, sol, mesh, p, 1.5 * col_res / h, f_middle)
    return y, p, singular, f, sol, rms_res, max_bc_res


def solve_bvp_blocks(bvp, start, *, block_size, tol=1e-3, max_nodes=1000, refine=True):
    """Solve a stacked multi-arc BVP as `scipy.integrate.solve_bvp` does, at linear cost.

    Parameters
    ----------
    bvp : BVP
        ``fun``, ``bc``, ``bc_jac`` as for `solve_bvp` (real values only; the
        boundary conditions are met to ``tol``); ``fun_jac(x, y, p)``
        returns ``(dfdy, dfdp)``: ``dfdy`` of shape ``(nb, b, b, m)``, the
        Jacobian of arc ``i``'s right-hand side with respect to its own
        states, and ``dfdp`` of shape ``(nb, b, m)``, its derivative with
        respect to its parameter ``p[block_params[i]]``; ``block_params``:
        the one parameter each arc's right-hand side depends on.
    start : tuple
        ``(x, y, p)``: the initial mesh, guess and parameters, as for
        `solve_bvp` (``p`` is required: the arcs' durations are in it).
    block_size : int
        ``b``, the states per arc; ``y`` has ``nb b`` rows.
    tol, max_nodes
        As for `solve_bvp`.
    refine : bool
        True: solve_bvp's mesh refinement. False: the mesh is kept, and an
        interval whose residual is above ``tol`` gets another Newton solve
        on it instead (up to solve_bvp's 10 iterations; then status 1 with
        its own message). For arcs whose solutions the collocation
        represents exactly (cubics: the free arcs of a slice), a finer mesh
        adds no accuracy, only unknowns: a residual above ``tol`` there
        means an unconverged Newton iteration, not a coarse mesh.

    Returns
    -------
    OptimizeResult
        With `solve_bvp`'s fields: ``sol`` (a `scipy.interpolate.PPoly`),
        ``p``, ``x``, ``y``, ``yp``, ``rms_residuals``, ``niter``, ``status``
        (its codes 0-3), ``message``, ``success``.
    """
    x, h, y, p, b, block_params = _checked(bvp.bc, start, block_size, bvp.block_params)
    tol = max(tol, 100 * EPS)
    status, iteration, max_iteration = 0, 0, 10
    while True:
        m = x.size
        layout = _Layout(len(block_params), b, m, p.size, block_params)
        y, p, singular, f, sol, rms_res, max_bc_res = _solve_on_mesh(bvp, layout, _Mesh(x, h),
                                                                     (y, p), tol)
        iteration += 1
        if singular:
            status = 2
            break
        insert_1, = np.nonzero((rms_res > tol) & (rms_res < 100 * tol))
        insert_2, = np.nonzero(rms_res >= 100 * tol)
        nodes_added = insert_1.shape[0] + 2 * insert_2.shape[0]
        if not refine and nodes_added > 0:
            if iteration >= max_iteration:
                status = 1
                break
            continue  # another Newton solve on the same mesh, from where this one stopped
        if m + nodes_added > max_nodes:
            status = 1
            break
        if nodes_added > 0:
            x = _refine(x, insert_1, insert_2)
            h = np.diff(x)
            y = sol(x)
        elif max_bc_res <= tol:
            status = 0
            break
        elif iteration >= max_iteration:
            status = 3
            break
    return OptimizeResult(sol=sol, p=p, x=x, y=y, yp=f, rms_residuals=rms_res, niter=iteration,
                          status=status, message=_message(status, refine, x.size, iteration),
                          success=status == 0)


def _message(status, refine, n_nodes, iteration):
    """The result's message: solve_bvp's for ``status``, or that of a kept mesh that ran out."""
    if status == 1 and not refine:
        return (f"The residuals stayed above tol on the fixed mesh of {n_nodes} nodes "
                f"after {iteration} Newton solves.")
    return TERMINATION_MESSAGES[status]
