"""The direct Legendre-Gauss-Lobatto (LGL) pseudospectral solver of a slice.

The slice is transcribed on the ``n`` LGL nodes ``tau_k`` of ``[-1, 1]``
(``t = tf (tau + 1) / 2``) into a nonlinear program, solved by SLSQP
(`scipy.optimize.minimize`) with analytic gradients and Jacobians. It serves
two purposes: a warm start for the indirect solver and an independent check
of it.

Notes
-----
Decision vector: the states ``X`` (4, n) at the nodes (the end nodes are fixed
by the boundary conditions and eliminated), the controls ``U`` (2, n) at the
nodes, and ``tf``. The NLP is

.. math::

    \\min\\; J^N = \\frac{t_f}{2} \\sum_k w_k \\left[w + (1 - w)|U_k|^2\\right]

    \\text{s.t.}\\quad \\sum_j D_{kj} X_j - \\frac{t_f}{2} f(X_k, U_k) = 0,
    \\qquad X_0 = x_0,\\; X_{N} = x_f,

    g_i\\big(X(\\tau_c)\\big) \\ge 0 \\text{ at the nodes and check points } \\tau_c,

with the weights of eq. (1) of the source report (its eq. (11) swaps them).
Corridor and ``x1`` bounds are variable bounds at the nodes and linear rows at
the check points; a keep-out disc is a row ``g = (|p - c|^2 - rho^2) / (2 rho)``
at every node and at ``check_points`` points between consecutive nodes,
evaluated on the interpolating polynomial ``X(tau_c) = P X``: with rows at the
nodes only, a path may pass straight through a disc smaller than the node
spacing.

Costates (covector mapping). With the Lagrangian of the NLP written
``L = J^N - sum_k nu_k . c_k - sum_c mu_c g_c`` (the convention of SLSQP's
``multipliers``, ``mu_c >= 0``), the summation-by-parts identity
``w_i D_ij + w_j D_ji = B_ij`` of the LGL rule turns the KKT conditions into
the discrete costate equations for

.. math::

    \\lambda(\\tau_k) = \\nu_k / w_k ,

and the stationarity in ``U_k`` into ``lam_v = -2 (1 - w) U_k``: the second,
control-based estimate, returned as ``lam_control``. A keep-out row adds
``mu_c grad g`` to the discrete costate equation, so the jump of ``lam`` at a
touch point, ``lam(t1+) = lam(t1-) + nu grad g`` (``nu >= 0``, ``g`` in length
units as in `~pontryagin_cov.problem.Constraint`), is approximated by the sum
of the ``mu_c`` of the rows around the touch: ``constraint_multipliers``.

BLAS threads. SLSQP works with dense matrices of a few hundred rows through
BLAS/LAPACK calls; on such small problems a multi-threaded BLAS spends more
time synchronising threads than computing. `solve_direct` therefore limits
BLAS to one thread for the duration of the solve when `threadpoolctl` is
importable (``blas_threads=1``, the default; ``None`` leaves BLAS alone).
Without `threadpoolctl`, set ``OPENBLAS_NUM_THREADS=1`` (or
``OMP_NUM_THREADS=1``, ``MKL_NUM_THREADS=1``) before starting Python.

References
----------
.. [1] F. Fahroo, I. M. Ross, "Costate estimation by a Legendre pseudospectral
   method", J. Guidance, Control, and Dynamics 24 (2001) 270-277.
.. [2] A. E. Bryson, Y.-C. Ho, "Applied Optimal Control", 1975, sec. 3.11.
"""

import contextlib
import logging
import time

import numpy as np
from scipy.optimize import minimize

from .conditions import necessary_conditions
from .guess import free_extremal
from .lgl import LGL
from .results import Trajectory
from .verify import Tolerances, build_result

__all__ = ["solve_direct", "DirectTranscription"]

logger = logging.getLogger(__name__)


@contextlib.contextmanager
def _blas_threads(limit):
    """Limit BLAS threads within the block if `threadpoolctl` is importable."""
    if limit is None:
        yield None
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        logger.debug("threadpoolctl not importable: BLAS threads left unchanged")
        yield None
        return
    with threadpool_limits(limits=int(limit), user_api="blas") as ctl:
        yield ctl


class DirectTranscription:
    """The LGL transcription of one slice: NLP functions and their derivatives.

    Parameters
    ----------
    problem : SliceProblem
    n_nodes : int
        Number of LGL nodes ``n = N + 1``.
    check_points : int
        Keep-out (and corridor) check points between consecutive nodes.
    extra_tau : array_like, optional
        Further check points in ``tau`` (``[-1, 1]``), e.g. where an earlier
        solution's interpolant dipped into a constraint.

    Attributes
    ----------
    rule : LGL
    n_free : int
        Length of the free decision vector ``z`` (interior states, all
        controls, ``tf``).
    """

    def __init__(self, problem, n_nodes, check_points, extra_tau=()):
        self.problem = problem
        self.rule = q = LGL(n_nodes)
        n = self.n = q.n
        self.w = problem.w
        # Full vector: X (4, n) state-major, U (2, n), tf.
        self.n_full = 6 * n + 1
        fixed = np.zeros(self.n_full, dtype=bool)
        for s in range(4):
            fixed[s * n] = fixed[s * n + n - 1] = True
        self.fixed = fixed
        self.free = np.flatnonzero(~fixed)
        self.n_free = self.free.size
        self.template = np.zeros(self.n_full)
        for s in range(4):
            self.template[s * n] = problem.x0[s]
            self.template[s * n + n - 1] = problem.xf[s]

        # Dynamics Jacobian, constant except the tf column and the tf/2 blocks.
        self._DX = np.zeros((4 * n, self.n_full))
        for s in range(4):
            self._DX[s * n:(s + 1) * n, s * n:(s + 1) * n] = q.D
        # Index of the variable that is f_s: x3, x4, u1, u2.
        self._f_cols = [2 * n, 3 * n, 4 * n, 5 * n]

        # Check points strictly between consecutive nodes.
        k = int(check_points)
        if k > 0:
            frac = np.arange(1, k + 1) / (k + 1)
            tc = (q.x[:-1, None] + np.diff(q.x)[:, None] * frac[None, :]).ravel()
        else:
            tc = np.zeros(0)
        tc = np.concatenate([tc, np.asarray(extra_tau, dtype=float).ravel()])
        self.tau_check = tc
        self.P_check = q.interpolation_matrix(tc) if tc.size else np.zeros((0, n))

        # Keep-out rows: nodes then check points, for every disc.
        self.circles = [c for c in problem.constraints if c.kind == "circle"]
        self.tau_keepout = np.concatenate([q.x, tc])
        self.P_keepout = np.vstack([np.eye(n), self.P_check])
        # Linear rows of the half-plane constraints at the check points.
        halfplanes = [c for c in problem.constraints if c.kind == "halfplane"]
        rows, rhs = [], []
        for c in halfplanes:
            n1, n2, cc = c.params
            block = np.zeros((tc.size, self.n_full))
            block[:, 0:n] = n1 * self.P_check
            block[:, n:2 * n] = n2 * self.P_check
            rows.append(block)
            rhs.append(np.full(tc.size, cc))
        self._A_lin = np.vstack(rows)[:, self.free] if rows else np.zeros((0, self.n_free))
        self._b_lin = np.concatenate(rhs) if rhs else np.zeros(0)

    # --- vector layout -------------------------------------------------------
    def full(self, z):
        out = self.template.copy()
        out[self.free] = z
        return out

    def unpack(self, z):
        """``(X (4, n), U (2, n), tf)`` from the free vector ``z``."""
        f = self.full(z)
        n = self.n
        return f[:4 * n].reshape(4, n), f[4 * n:6 * n].reshape(2, n), f[6 * n]

    def pack(self, X, U, tf):
        f = np.concatenate([np.asarray(X, float).ravel(), np.asarray(U, float).ravel(), [tf]])
        return f[self.free]

    def bounds(self):
        """Variable bounds of ``z``: corridor and x1 bounds at the nodes, ``tf > 0``."""
        n = self.n
        lo = np.full(self.n_full, -np.inf)
        hi = np.full(self.n_full, np.inf)
        p = self.problem
        if p.x1_bounds is not None:
            lo[0:n], hi[0:n] = p.x1_bounds
        if p.corridor is not None:
            lo[n:2 * n], hi[n:2 * n] = p.corridor
        lo[6 * n] = 1e-8
        return list(zip(lo[self.free], hi[self.free]))

    # --- objective -----------------------------------------------------------
    def cost(self, z):
        _, U, tf = self.unpack(z)
        run = self.w + (1.0 - self.w) * np.sum(U**2, axis=0)
        return 0.5 * tf * float(self.rule.w @ run)

    def cost_grad(self, z):
        _, U, tf = self.unpack(z)
        n, wq = self.n, self.rule.w
        g = np.zeros(self.n_full)
        g[4 * n:6 * n] = (tf * (1.0 - self.w) * wq[None, :] * U).ravel()
        g[6 * n] = 0.5 * float(wq @ (self.w + (1.0 - self.w) * np.sum(U**2, axis=0)))
        return g[self.free]

    # --- dynamics rows -------------------------------------------------------
    def defects(self, z):
        """``D X_s - (tf / 2) f_s`` at every node, stacked by state, shape (4 n,)."""
        X, U, tf = self.unpack(z)
        F = np.vstack([X[2], X[3], U[0], U[1]])
        return (X @ self.rule.D.T - 0.5 * tf * F).ravel()

    def defects_jac(self, z):
        X, U, tf = self.unpack(z)
        n = self.n
        J = self._DX.copy()
        F = np.vstack([X[2], X[3], U[0], U[1]])
        idx = np.arange(n)
        for s, col in enumerate(self._f_cols):
            J[s * n + idx, col + idx] -= 0.5 * tf
        J[:, 6 * n] = -0.5 * F.ravel()
        return J[:, self.free]

    # --- inequality rows -----------------------------------------------------
    def keepout(self, z):
        """Keep-out values ``g`` (length units), disc-major, shape (n_circles * m,)."""
        X, _, _ = self.unpack(z)
        p1, p2 = self.P_keepout @ X[0], self.P_keepout @ X[1]
        return np.concatenate([c.g(p1, p2) for c in self.circles]) if self.circles else np.zeros(0)

    def keepout_jac(self, z):
        X, _, _ = self.unpack(z)
        n = self.n
        P = self.P_keepout
        p1, p2 = P @ X[0], P @ X[1]
        blocks = []
        for c in self.circles:
            g1, g2 = c.grad(p1, p2)
            B = np.zeros((P.shape[0], self.n_full))
            B[:, 0:n] = g1[:, None] * P
            B[:, n:2 * n] = g2[:, None] * P
            blocks.append(B[:, self.free])
        return np.vstack(blocks) if blocks else np.zeros((0, self.n_free))

    def inequalities(self, z):
        return np.concatenate([self.keepout(z), self._A_lin @ z - self._b_lin])

    def inequalities_jac(self, z):
        return np.vstack([self.keepout_jac(z), self._A_lin])

    @property
    def n_keepout(self):
        return len(self.circles) * self.P_keepout.shape[0]

    @property
    def n_inequalities(self):
        return self.n_keepout + self._A_lin.shape[0]

    def scale(self, z):
        """Variable scales that make the cost Hessian in ``U`` the identity."""
        _, _, tf = self.unpack(z)
        n = self.n
        sc = np.ones(self.n_full)
        sc[4 * n:6 * n] = np.tile(1.0 / np.sqrt(tf * (1.0 - self.w) * self.rule.w), 2)
        return sc[self.free]

    # --- guesses -------------------------------------------------------------
    def guess_from(self, y_of_t, u_of_t, tf):
        """Free vector from state and control functions of physical time."""
        t = tf * (self.rule.x + 1.0) / 2.0
        X = np.asarray(y_of_t(t), dtype=float)[:4]
        U = np.asarray(u_of_t(t), dtype=float)
        return self.pack(X, U, tf)


def _guess_functions(problem, guess):
    """``(y_of_t, u_of_t, tf)`` of an initial guess."""
    w = problem.w
    if guess is None:
        ext = free_extremal(problem)
        return ext, (lambda t: -ext(t)[6:8] / (2.0 * (1.0 - w))), ext.tf
    sol = getattr(guess, "sol", None)
    if sol is None and callable(guess):
        sol = guess
    tf = getattr(guess, "tf", None)
    if not callable(sol) or tf is None:
        raise ValueError(
            "`guess` must be a SliceResult or an object with a callable `sol(t)` "
            "(or itself callable) returning y with shape (8, m), and a final time `tf`."
        )
    tf = float(tf)
    if not np.isfinite(tf) or tf <= 0:
        raise ValueError(f"`guess.tf` must be positive and finite, got {tf!r}.")
    t = np.linspace(0.0, tf, 11)
    y = np.asarray(sol(t), dtype=float)
    if y.shape != (8, t.size) or not np.all(np.isfinite(y)):
        raise ValueError("`guess.sol(t)` must return finite values with shape (8, len(t)).")
    control = getattr(sol, "control", None)
    if callable(control):
        u_of_t = control
    else:
        def u_of_t(t):
            return -np.asarray(sol(t), dtype=float)[6:8] / (2.0 * (1.0 - w))
    return sol, u_of_t, tf


class _DirectPiece:
    """``tau01 -> y (8, m)``: the state interpolant and the costate estimates."""

    def __init__(self, rule, X, lam):
        self.rule = rule
        self.Y = np.vstack([X, lam])

    def __call__(self, tau01):
        s = 2.0 * np.atleast_1d(np.asarray(tau01, dtype=float)) - 1.0
        return self.Y @ self.rule.interpolation_matrix(s).T


class _DirectControl:
    """``t -> u (2, m)``: the interpolant of the nodal controls."""

    def __init__(self, rule, U, tf):
        self.rule, self.U, self.tf = rule, U, tf

    def __call__(self, t):
        s = 2.0 * np.atleast_1d(np.asarray(t, dtype=float)) / self.tf - 1.0
        return self.U @ self.rule.interpolation_matrix(np.clip(s, -1.0, 1.0)).T


def _check_args(n_nodes, tol, max_iter, check_points, max_refine, blas_threads):
    try:
        stages = [int(n_nodes)] if np.ndim(n_nodes) == 0 else [int(k) for k in n_nodes]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`n_nodes` must be an integer or a sequence of integers, got {n_nodes!r}.") from exc
    if not stages or any(k < 4 or k > 400 for k in stages) or np.any(np.diff(stages) <= 0):
        raise ValueError(
            f"`n_nodes` must be an integer in [4, 400] or an increasing sequence of them, "
            f"got {n_nodes!r}."
        )
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"`tol` must be positive and finite, got {tol!r}.")
    if int(max_iter) < 1:
        raise ValueError(f"`max_iter` must be a positive integer, got {max_iter!r}.")
    if isinstance(check_points, bool) or int(check_points) != check_points or check_points < 0:
        raise ValueError(f"`check_points` must be a non-negative integer, got {check_points!r}.")
    if isinstance(max_refine, bool) or int(max_refine) != max_refine or max_refine < 0:
        raise ValueError(f"`max_refine` must be a non-negative integer, got {max_refine!r}.")
    if blas_threads is not None and int(blas_threads) < 1:
        raise ValueError(f"`blas_threads` must be None or a positive integer, got {blas_threads!r}.")
    return stages


def _solve_nlp(tr, z0, tol, max_iter, scale=None):
    """SLSQP on the scaled variables ``z = scale * zs`` (multipliers are unaffected)."""
    sc = np.ones(tr.n_free) if scale is None else np.asarray(scale, dtype=float)
    cons = [{"type": "eq", "fun": lambda zs: tr.defects(sc * zs),
             "jac": lambda zs: tr.defects_jac(sc * zs) * sc}]
    if tr.n_inequalities:
        cons.append({"type": "ineq", "fun": lambda zs: tr.inequalities(sc * zs),
                     "jac": lambda zs: tr.inequalities_jac(sc * zs) * sc})
    bounds = [(lo / s, hi / s) for (lo, hi), s in zip(tr.bounds(), sc)]
    res = minimize(lambda zs: tr.cost(sc * zs), z0 / sc, jac=lambda zs: tr.cost_grad(sc * zs) * sc,
                   method="SLSQP", bounds=bounds, constraints=cons,
                   options={"maxiter": int(max_iter), "ftol": tol})
    res.x = sc * res.x
    return res


_DENSE_TAU = np.linspace(-1.0, 1.0, 4001)


def _dipping_points(tr, z, depth):
    """``tau`` of the local minima where the interpolant violates a constraint by > ``depth``."""
    if not tr.problem.constraints:
        return np.zeros(0)
    X, _, _ = tr.unpack(z)
    s = _DENSE_TAU
    P = tr.rule.interpolation_matrix(s)
    p1, p2 = P @ X[0], P @ X[1]
    h = s[1] - s[0]
    found = []
    for c in tr.problem.constraints:
        d = c.distance(p1, p2)
        k = np.flatnonzero((d[1:-1] <= d[:-2]) & (d[1:-1] <= d[2:]) & (d[1:-1] < -depth)) + 1
        for i in k:
            # vertex of the parabola through the three grid values
            den = d[i - 1] - 2.0 * d[i] + d[i + 1]
            off = 0.5 * (d[i - 1] - d[i + 1]) / den if den > 0 else 0.0
            found.append(s[i] + h * float(np.clip(off, -1.0, 1.0)))
    return np.unique(np.round(np.asarray(found), 14))


def solve_direct(problem, n_nodes=40, *, guess=None, tol=1e-10, max_iter=500, check_points=1,
                 max_refine=6, constraint_tol=1e-6, scaled=True, hamiltonian_tol=None, blas_threads=1,
                 raise_on_failure=False):
    """Solve one slice by the direct LGL pseudospectral method (SLSQP).

    Parameters
    ----------
    problem : SliceProblem
    n_nodes : int or sequence of int
        Number of LGL nodes (``N + 1``, 4 to 400). An increasing sequence, e.g.
        ``(16, 40)``, is a mesh continuation: each solve starts from the
        interpolated solution of the previous one.
    guess : SliceResult or object with ``sol(t)`` and ``tf``, optional
        Initial guess: ``sol(t)`` returns ``y = (x, lam)`` with shape (8, m);
        the control is ``sol.control(t)`` when it exists, else
        ``-lam_v / (2 (1 - w))``. A callable with a ``tf`` attribute (such as
        `~pontryagin_cov.guess.FreeExtremal`) is accepted too. Default: the
        closed-form free extremal (constraints ignored).
    tol : float
        SLSQP accuracy goal (``ftol``).
    max_iter : int
        SLSQP iteration limit per stage.
    check_points : int
        Keep-out and corridor check points between consecutive nodes, on the
        interpolating polynomial.
    max_refine : int
        Rounds of check-point refinement: after each NLP solve, a row is added
        at every local minimum where the interpolant violates a constraint by
        more than ``constraint_tol / 10`` on a grid of 4001 points, and the NLP
        is solved again from the last solution.
    constraint_tol : float
        Accepted violation on the dense interpolant (a distance).
    hamiltonian_tol : float, optional
        Accepted ``max |H|`` of the costate estimates; ``None`` (default)
        reports ``max_hamiltonian`` without judging it. The costate estimate
        of a solution with a touch point is a polynomial through a jump, so its
        ``H`` is not small near the touch even when the primal is accurate.
    blas_threads : int or None
        BLAS threads during the solve (needs `threadpoolctl`, imported lazily;
        see the module notes). ``None`` leaves BLAS alone.
    raise_on_failure : bool
        Raise `~pontryagin_cov.results.SliceFailure` instead of returning
        ``success=False``.

    Returns
    -------
    SliceResult
        With ``method='direct'``, measured and judged by
        `~pontryagin_cov.verify.build_result`; ``sol(t)`` returns the state
        interpolant and the KKT costate estimates, ``sol.control(t)`` the
        control interpolant. Extra attributes:

        ``t_nodes`` : ndarray, shape (n,)
            Node times.
        ``x_nodes``, ``u_nodes`` : ndarray, shape (4, n), (2, n)
        ``lam_nodes`` : ndarray, shape (4, n)
            Costates ``nu_k / w_k`` from the dynamics multipliers.
        ``lam_control`` : ndarray, shape (2, n)
            Velocity costates ``-2 (1 - w) U_k`` from the control.
        ``constraint_multipliers`` : dict
            Disc name -> dict with ``t`` (row times), ``mu`` (row multipliers,
            ``>= 0``) and ``total`` (their sum, the estimate of the jump
            multiplier ``nu`` of a single touch point).
        ``refinements`` : int
            Check-point refinement rounds taken (summed over stages).
        ``nlp`` : OptimizeResult
            The SLSQP result of the final stage.

    Examples
    --------
    >>> from pontryagin_cov import SliceProblem
    >>> from pontryagin_cov.direct import solve_direct
    >>> res = solve_direct(SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], w=0.5), n_nodes=20)
    >>> round(res.tf, 6)   # (36 (1 - w) L^2 / w)^(1/4) = 60^(1/2)
    7.745967
    """
    stages = _check_args(n_nodes, tol, max_iter, check_points, max_refine, blas_threads)
    if hamiltonian_tol is not None and not (np.isfinite(hamiltonian_tol) and hamiltonian_tol > 0):
        raise ValueError(f"`hamiltonian_tol` must be None or positive, got {hamiltonian_tol!r}.")
    if not (np.isfinite(constraint_tol) and constraint_tol > 0):
        raise ValueError(f"`constraint_tol` must be positive and finite, got {constraint_tol!r}.")
    started = time.perf_counter()
    y_of_t, u_of_t, tf0 = _guess_functions(problem, guess)
    w = problem.w
    niter = 0
    refinements = 0
    with _blas_threads(blas_threads):
        for n in stages:
            extra = np.zeros(0)
            z0 = None
            for _ in range(int(max_refine) + 1):
                tr = DirectTranscription(problem, n, check_points, extra)
                if z0 is None:
                    z0 = tr.guess_from(y_of_t, u_of_t, tf0)
                res = _solve_nlp(tr, z0, tol, max_iter, tr.scale(z0) if scaled else None)
                niter += int(res.nit)
                new = _dipping_points(tr, res.x, 0.1 * constraint_tol)
                if new.size == 0 or not res.success:
                    break
                refinements += 1
                extra = np.concatenate([extra, new])
                z0 = res.x
            X, U, tf = tr.unpack(res.x)
            logger.debug("direct n=%d: %s (nit=%d, J=%.12g, %d extra rows)",
                         n, res.message, res.nit, res.fun, extra.size)
            rule = tr.rule
            piece = _DirectPiece(rule, X, np.zeros((4, n)))
            y_of_t = (lambda p, T: (lambda t: p(np.asarray(t) / T)))(piece, tf)
            u_of_t, tf0 = _DirectControl(rule, U, tf), tf

    mult = np.asarray(getattr(res, "multipliers", np.full(4 * n + tr.n_inequalities, np.nan)))
    nu = mult[:4 * n].reshape(4, n)
    lam = nu / rule.w[None, :]
    mu = mult[4 * n:4 * n + tr.n_keepout]
    t_nodes = tf * (rule.x + 1.0) / 2.0
    t_rows = tf * (tr.tau_keepout + 1.0) / 2.0
    order = np.argsort(t_rows)
    m_rows = tr.P_keepout.shape[0]
    multipliers = {}
    for i, c in enumerate(tr.circles):
        mu_c = mu[i * m_rows:(i + 1) * m_rows]
        multipliers[c.name] = {"t": t_rows[order], "mu": mu_c[order], "total": float(np.sum(mu_c))}

    traj = Trajectory([_DirectPiece(rule, X, lam)], [tf], knots=[(rule.x + 1.0) / 2.0],
                      control=_DirectControl(rule, U, tf))
    tols = Tolerances(hamiltonian=np.inf if hamiltonian_tol is None else hamiltonian_tol,
                      constraint=constraint_tol)
    num0 = necessary_conditions().numeric(problem, mu=0.0)
    message = f"SLSQP (n={n}): {res.message}"
    return build_result(
        problem, traj, method="direct", converged=bool(res.success), message=message,
        tolerances=tols, H_of_y=num0.H, raise_on_failure=raise_on_failure,
        niter=niter, n_nodes=n, refinements=refinements, solve_time=time.perf_counter() - started,
        t_nodes=t_nodes, x_nodes=X, u_nodes=U, lam_nodes=lam,
        lam_control=-2.0 * (1.0 - w) * U, constraint_multipliers=multipliers, nlp=res,
    )
