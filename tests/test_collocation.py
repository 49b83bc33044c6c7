"""`solve_bvp_blocks` (`pontryagin_cov.ocp.collocation`) against scipy's `solve_bvp`.

The block solver is solve_bvp's method with the Jacobian assembled per arc, so
on the same problem it must take the same steps: the same final mesh, the same
iteration count and the same solution up to round-off.
"""

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from pontryagin_cov import Circle, SliceProblem
from pontryagin_cov.ocp.collocation import BVP, solve_bvp_blocks
from pontryagin_cov.ocp.indirect import solve_indirect
from pontryagin_cov.ocp.multiarc import MultiArcBVP


def _bratu_pair():
    """Bratu's y'' + exp(y) = 0 on [0, 1] as two arcs of durations T0, T1 on tau in [0, 1].

    Arc i: d(y, y')/dtau = T_i (y', -exp(y)); y(0) = 0 at the start of arc 0,
    y(1) = 0 at the end of arc 1, (y, y') continuous at the junction, the
    junction where y' = 0 (the symmetric solution's peak) and T0 + T1 = 1.
    So T0 = T1 = 1/2 and the peak is y(1/2) = 2 log cosh(theta / 4) = 0.1405392144 (the closed form
    y = -2 log(cosh((x - 1/2) theta / 2) / cosh(theta / 4)), theta = sqrt(2) cosh(theta / 4) = 1.5171646).
    """
    def fun(tau, Y, p):
        out = np.empty_like(Y)
        for i in range(2):
            out[2 * i] = p[i] * Y[2 * i + 1]
            out[2 * i + 1] = -p[i] * np.exp(Y[2 * i])
        return out

    def jac_dense(tau, Y, p):
        m = Y.shape[1]
        dfdy, dfdp = np.zeros((4, 4, m)), np.zeros((4, 2, m))
        for i in range(2):
            dfdy[2 * i, 2 * i + 1] = p[i]
            dfdy[2 * i + 1, 2 * i] = -p[i] * np.exp(Y[2 * i])
            dfdp[2 * i, i] = Y[2 * i + 1]
            dfdp[2 * i + 1, i] = -np.exp(Y[2 * i])
        return dfdy, dfdp

    def jac_blocks(tau, Y, p):
        dfdy, dfdp = jac_dense(tau, Y, p)
        return (np.stack([dfdy[0:2, 0:2], dfdy[2:4, 2:4]]),
                np.stack([dfdp[0:2, 0], dfdp[2:4, 1]]))

    def bc(ya, yb, p):
        return np.array([ya[0], yb[2], ya[2] - yb[0], ya[3] - yb[1], yb[1], p[0] + p[1] - 1.0])

    def bc_jac(ya, yb, p):
        dya, dyb, dp = np.zeros((6, 4)), np.zeros((6, 4)), np.zeros((6, 2))
        dya[0, 0] = dyb[1, 2] = dya[2, 2] = dya[3, 3] = dyb[4, 1] = 1.0
        dyb[2, 0] = dyb[3, 1] = -1.0
        dp[5] = 1.0
        return dya, dyb, dp

    tau = np.linspace(0.0, 1.0, 4)
    Y = np.zeros((4, tau.size))
    return fun, jac_dense, jac_blocks, bc, bc_jac, tau, Y, np.array([0.3, 0.7])


def test_nonlinear_arcs_take_solve_bvps_steps_mesh_refinement_included():
    fun, jac_dense, jac_blocks, bc, bc_jac, tau, Y, p = _bratu_pair()
    ref = solve_bvp(fun, bc, tau, Y, p, fun_jac=jac_dense, bc_jac=bc_jac, tol=1e-8)
    res = solve_bvp_blocks(BVP(fun, bc, jac_blocks, bc_jac, (0, 1)), (tau, Y, p),
                           block_size=2, tol=1e-8)
    assert ref.success and res.success
    assert ref.x.size > tau.size  # the mesh was refined
    np.testing.assert_array_equal(res.x, ref.x)
    assert res.niter == ref.niter
    np.testing.assert_allclose(res.y, ref.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.p, ref.p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.rms_residuals, ref.rms_residuals, rtol=1e-6, atol=1e-15)
    # and the answer is Bratu's
    np.testing.assert_allclose(res.p, [0.5, 0.5], atol=1e-9)
    assert res.sol(np.array([1.0]))[0, 0] == pytest.approx(0.1405392144, abs=1e-8)


def test_a_spent_mesh_is_solve_bvps_status_1():
    fun, jac_dense, jac_blocks, bc, bc_jac, tau, Y, p = _bratu_pair()
    ref = solve_bvp(fun, bc, tau, Y, p, fun_jac=jac_dense, bc_jac=bc_jac, tol=1e-10,
                    max_nodes=8)
    res = solve_bvp_blocks(BVP(fun, bc, jac_blocks, bc_jac, (0, 1)), (tau, Y, p),
                           block_size=2, tol=1e-10, max_nodes=8)
    assert ref.status == res.status == 1 and not res.success
    assert res.message == ref.message
    np.testing.assert_array_equal(res.x, ref.x)


OBSTACLE = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, obstacles=[Circle(5.0, 0.3, 0.5)])


def compare_with_solve_bvp(bvp, tau, Y, p, tol):
    """Each arc's Jacobian block is the dense Jacobian's diagonal block (and its
    duration's column), and the block solve is solve_bvp's: same mesh, same
    iterations, the same solution to rounding."""
    dense, dense_p = bvp.fun_jac(tau, Y, p)
    blocks, blocks_p = bvp.fun_jac_blocks(tau, Y, p)
    for i in range(bvp.n_arcs):
        s = slice(8 * i, 8 * i + 8)
        np.testing.assert_array_equal(blocks[i], dense[s, s])
        np.testing.assert_array_equal(blocks_p[i], dense_p[s, i])
    ref = solve_bvp(bvp.fun, bvp.bc, tau, Y, p, fun_jac=bvp.fun_jac, bc_jac=bvp.bc_jac, tol=tol,
                    max_nodes=300)
    res = solve_bvp_blocks(BVP(bvp.fun, bvp.bc, bvp.fun_jac_blocks, bvp.bc_jac, bvp.block_params),
                           (tau, Y, p), block_size=8, tol=tol, max_nodes=300)
    assert ref.success and res.success
    np.testing.assert_array_equal(res.x, ref.x)
    assert res.niter == ref.niter
    np.testing.assert_allclose(res.p, ref.p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.y, ref.y, rtol=0, atol=1e-11)
    return res


def test_multiarc_blocks_are_the_dense_jacobian_and_the_solve_is_solve_bvps():
    sol = solve_indirect(OBSTACLE)
    touches = [a for a in sol.arcs if a.kind == "touch"]
    assert sol.success and len(touches) == 1
    bvp = MultiArcBVP(OBSTACLE, [0])
    # a perturbed guess, so that Newton has work to do
    tau, Y, p = bvp.initial_guess(lambda t: sol.sol(t) * 1.02, sol.tf * 0.97,
                                  np.array([touches[0].t_start]), [touches[0].multiplier])
    res = compare_with_solve_bvp(bvp, tau, Y, p, 1e-8)
    np.testing.assert_allclose(res.p[0] + res.p[1], sol.tf, rtol=1e-9)


def test_bad_blocks_are_refused_naming_the_argument():
    fun, _, jac_blocks, bc, bc_jac, tau, Y, p = _bratu_pair()
    with pytest.raises(ValueError, match="block_params"):
        solve_bvp_blocks(BVP(fun, bc, jac_blocks, bc_jac, (0,)), (tau, Y, p), block_size=2)
    with pytest.raises(ValueError, match="block_params"):
        solve_bvp_blocks(BVP(fun, bc, jac_blocks, bc_jac, (0, 2)), (tau, Y, p), block_size=2)


def test_a_kept_mesh_gives_the_same_extremal_and_fails_by_name_where_cubics_do_not_fit():
    # free arcs are cubics: on the kept mesh of 11 nodes the solve is the refined one's
    sol = solve_indirect(OBSTACLE)
    touch = next(a for a in sol.arcs if a.kind == "touch")
    bvp = MultiArcBVP(OBSTACLE, [0])
    tau, Y, p = bvp.initial_guess(lambda t: sol.sol(t) * 1.05, sol.tf * 0.9,
                                  np.array([touch.t_start * 0.95]), [0.0])
    blocks = BVP(bvp.fun, bvp.bc, bvp.fun_jac_blocks, bvp.bc_jac, bvp.block_params)
    kw = dict(block_size=8, tol=1e-8, max_nodes=300)
    refined = solve_bvp_blocks(blocks, (tau, Y, p), **kw)
    kept = solve_bvp_blocks(blocks, (tau, Y, p), refine=False, **kw)
    assert refined.success and kept.success and kept.x.size == tau.size
    np.testing.assert_allclose(kept.p, refined.p, rtol=0, atol=1e-10)
    np.testing.assert_allclose(kept.p[0] + kept.p[1], sol.tf, rtol=1e-10)
    # Bratu's arcs are not cubics: on a kept mesh of 4 nodes the residual stays above tol
    fun, _, jac_blocks, bc, bc_jac, tau, Y, p = _bratu_pair()
    res = solve_bvp_blocks(BVP(fun, bc, jac_blocks, bc_jac, (0, 1)), (tau, Y, p), block_size=2,
                           tol=1e-8, refine=False)
    assert not res.success and res.status == 1 and res.x.size == tau.size
    assert "fixed mesh of 4 nodes after 10 Newton solves" in res.message


def test_log_durations_are_the_same_problem_with_positive_durations():
    """`LogDurations`: its Jacobians are the chain rule's (against central differences),
    and from a rough guess (final time 10 % short, nu 0.3) it reaches `solve_indirect`'s extremal."""
    from pontryagin_cov.ocp.multiarc import LogDurations

    sol = solve_indirect(OBSTACLE)
    touch = next(a for a in sol.arcs if a.kind == "touch")
    bvp = MultiArcBVP(OBSTACLE, [0])
    logs = LogDurations(bvp)
    tau, Y, p = bvp.initial_guess(lambda t: sol.sol(t) * 1.05, sol.tf * 0.9,
                                  np.array([touch.t_start * 0.95]), [0.3])
    q = logs.logs(p)
    np.testing.assert_allclose(logs.params(q), p, rtol=1e-15)
    dfdy, dfdq = logs.fun_jac_blocks(tau, Y, q)
    dya, dyb, dq = logs.bc_jac(Y[:, 0], Y[:, -1], q)
    for j in range(q.size):
        e = np.zeros(q.size)
        e[j] = 1e-6
        fd_f = (logs.fun(tau, Y, q + e) - logs.fun(tau, Y, q - e)) / 2e-6
        fd_bc = (logs.bc(Y[:, 0], Y[:, -1], q + e) - logs.bc(Y[:, 0], Y[:, -1], q - e)) / 2e-6
        np.testing.assert_allclose(dq[:, j], fd_bc, atol=1e-7)
        if j < bvp.n_arcs:  # arc j's right-hand side depends on log T_j only
            np.testing.assert_allclose(fd_f[8 * j:8 * j + 8], dfdq[j], atol=1e-7)
    kw = dict(block_size=8, tol=1e-8, max_nodes=300, refine=False)
    res = solve_bvp_blocks(BVP(logs.fun, logs.bc, logs.fun_jac_blocks, logs.bc_jac,
                               logs.block_params), (tau, Y, q), **kw)
    assert res.success
    p_res = logs.params(res.p)
    np.testing.assert_allclose(p_res[0] + p_res[1], sol.tf, rtol=1e-10)
    np.testing.assert_allclose(p_res[2], touch.multiplier, rtol=1e-8)
