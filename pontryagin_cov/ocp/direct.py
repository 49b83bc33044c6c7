"""The direct Legendre-Gauss-Lobatto (LGL) pseudospectral solver of a slice.

The slice is transcribed on LGL nodes ``tau_k`` of ``[-1, 1]`` into a
nonlinear program, solved by SLSQP (`scipy.optimize.minimize`) with analytic
gradients and Jacobians. It serves two purposes: a warm start for the
indirect solver and an independent check of it.

By default (``segments='auto'``) the time interval is split into LGL
segments: a coarse single-interval solve finds the contacts, and one segment
runs between consecutive contacts, with free break times, the state shared at
each junction, the controls free to jump, and ``g = 0``, ``dg/dt = 0`` at a
contact junction. A boundary arc of a half-plane (a corridor edge, an ``x1``
bound) is two contact junctions, its entry and exit, with one segment on the
edge between them (``x2`` constant, ``u2 = 0``, as in the exact structure of
`pontryagin_cov.ocp.indirect`). Every arc of the exact extremal is a cubic, which a segment
represents exactly, so the solution converges to the exact one at any node
count; on one interval (``segments=1``, the source report's transcription,
described below) the touch point lies between nodes and ``J`` converges only
algebraically (about ``N^-3.2``).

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
units as in `~pontryagin_cov.ocp.problem.Constraint`), is approximated by the sum
of the ``mu_c`` of the rows around the touch: ``constraint_multipliers``.

BLAS threads. SLSQP works with dense matrices of a few hundred rows through
BLAS/LAPACK calls; on such small problems a multi-threaded BLAS spends more
time synchronising threads than computing. `solve_direct` therefore limits
BLAS to one thread for the duration of the solve (``blas_threads=1``, the
default; ``None`` leaves BLAS alone), through `threadpoolctl`, a core
dependency: no environment variable is needed.

References
----------
.. [1] F. Fahroo, I. M. Ross, "Costate estimation by a Legendre pseudospectral
   method", J. Guidance, Control, and Dynamics 24 (2001) 270-277.
.. [2] A. E. Bryson, Y.-C. Ho, "Applied Optimal Control", 1975, sec. 3.11.
"""

import logging
import time

import numpy as np
from scipy.optimize import minimize

from .._threads import blas_threads as _blas_threads
from .conditions import necessary_conditions
from .guess import free_extremal
from .lgl import LGL
from .results import Trajectory
from .verify import Tolerances, build_result

__all__ = ["solve_direct", "DirectTranscription"]

logger = logging.getLogger(__name__)


class DirectTranscription:
    """The multi-segment LGL transcription of one slice: NLP functions and derivatives.

    Parameters
    ----------
    problem : SliceProblem
    n_nodes : int or sequence of int
        LGL nodes of each segment (an int: one segment, the single-interval
        transcription).
    check_points : int
        Keep-out (and corridor) check points between consecutive nodes.
    extra_tau : array_like or sequence of array_like, optional
        Further check points in the local ``tau`` (``[-1, 1]``) of each segment
        (one array per segment; a single array for one segment), e.g. where an
        earlier solution's interpolant dipped into a constraint.
    fractions : array_like, shape (K,), optional
        Segment durations as fractions of ``tf`` (default: equal), the fixed
        mesh when ``free_breaks`` is false and the initial one otherwise.
    free_breaks : bool
        Make the segment durations ``h_k`` decision variables (``tf = sum h_k``)
        instead of fixed fractions of one ``tf``.
    touches : sequence of (int, Constraint)
        Contacts placed at segment junctions: ``(j, c)`` makes ``g_c = 0`` an
        equality at the junction of segments ``j - 1`` and ``j`` (an interior
        point constraint; its inequality row or bound there is dropped).
    windows : sequence of (float, float), optional
        With ``free_breaks``: bounds on each interior break time (one pair per
        junction), keeping a contact junction near the contact it was placed at.

    Attributes
    ----------
    K : int
        Number of segments.
    rules : list of LGL
    M : int
        Number of distinct state nodes (a junction node is shared).
    n_free : int
        Length of the free decision vector ``z``.
    """

    def __init__(self, problem, n_nodes, check_points, extra_tau=(), *, fractions=None,
                 free_breaks=False, touches=(), windows=None):
        self.problem = problem
        nodes = [int(n_nodes)] if np.ndim(n_nodes) == 0 else [int(k) for k in n_nodes]
        K = self.K = len(nodes)
        self.nodes = nodes
        self.rules = [LGL(n) for n in nodes]
        self.w = problem.w
        fr = np.full(K, 1.0 / K) if fractions is None else np.asarray(fractions, dtype=float)
        if fr.shape != (K,) or np.any(fr <= 0):
            raise ValueError(f"`fractions` must be {K} positive numbers, got {fractions!r}.")
        self.fractions = fr / fr.sum()
        self.free_breaks = bool(free_breaks) and K > 1
        M = self.M = sum(n - 1 for n in nodes) + 1
        Nc = self.n_ctrl = sum(nodes)
        self.off = np.concatenate([[0], np.cumsum([n - 1 for n in nodes])[:-1]]).astype(int)
        self.coff = np.concatenate([[0], np.cumsum(nodes)[:-1]]).astype(int)
        self.iT = 4 * M + 2 * Nc
        self.n_time = K if self.free_breaks else 1
        self.n_full = self.iT + self.n_time

        # Full vector: X (4, M) state-major, U (2, Nc), then h (K) or tf.
        fixed = np.zeros(self.n_full, dtype=bool)
        self.template = np.zeros(self.n_full)
        for s in range(4):
            fixed[s * M] = fixed[s * M + M - 1] = True
            self.template[s * M] = problem.x0[s]
            self.template[s * M + M - 1] = problem.xf[s]
        self.fixed = fixed
        self.free = np.flatnonzero(~fixed)
        self.n_free = self.free.size

        # Dynamics rows, segment-major then state then node:
        # D_k X_s - (h_k / 2) f_s, f = (x3, x4, u1, u2).
        n_rows = 4 * Nc
        J0 = np.zeros((n_rows, self.n_full))
        frow, fcol, fseg = [], [], []
        for k, (q, n) in enumerate(zip(self.rules, nodes)):
            o, co = self.off[k], self.coff[k]
            idx = np.arange(n)
            for s in range(4):
                r0 = 4 * co + s * n
                J0[r0:r0 + n, s * M + o:s * M + o + n] = q.D
                col = [2 * M + o, 3 * M + o, 4 * M + co, 4 * M + Nc + co][s] + idx
                frow.append(r0 + idx)
                fcol.append(col)
                fseg.append(np.full(n, k))
        self._J0 = J0
        self._frow = np.concatenate(frow)
        self._fcol = np.concatenate(fcol)
        self._fseg = np.concatenate(fseg)
        self.n_defects = n_rows

        # Quadrature of the cost on every segment's own nodes.
        self._wq = np.concatenate([q.w for q in self.rules])
        self._cseg = np.concatenate([np.full(n, k) for k, n in enumerate(nodes)])

        # Check points strictly between consecutive nodes of each segment.
        per_segment = (isinstance(extra_tau, (list, tuple)) and len(extra_tau) > 0
                       and all(np.ndim(e) == 1 for e in extra_tau))
        if per_segment:
            extra = [np.asarray(e, dtype=float).ravel() for e in extra_tau]
        else:
            extra = [np.asarray(extra_tau, dtype=float).ravel()] + [np.zeros(0)] * (K - 1)
            if K > 1 and extra[0].size:
                raise ValueError("`extra_tau` must hold one array per segment.")
        if len(extra) != K:
            raise ValueError("`extra_tau` must hold one array per segment.")
        # Rows clustered towards each contact junction, on both sides: a path
        # that touches at the junction must not cross the boundary next to it.
        frac_j = (np.arange(1, JUNCTION_ROWS + 1) / (JUNCTION_ROWS + 1)) ** 2
        for j, _ in touches:
            j = int(j)
            if 1 <= j <= K - 1:
                extra[j - 1] = np.concatenate([extra[j - 1], 1.0 - 2.0 * frac_j])
                extra[j] = np.concatenate([extra[j], -1.0 + 2.0 * frac_j])
        extra = [np.unique(e) for e in extra]
        self.extra_tau = extra
        kcp = int(check_points)
        frac = np.arange(1, kcp + 1) / (kcp + 1)
        P_rows, row_seg, row_tau = [], [], []
        # Node rows: every distinct node once (a junction belongs to its left segment).
        P_rows.append(np.eye(M))
        for k, (q, n) in enumerate(zip(self.rules, nodes)):
            lo = 0 if k == 0 else 1
            row_seg.append(np.full(n - lo, k))
            row_tau.append(q.x[lo:])
        # ...then the check points.
        self._P_check_blocks = []
        for k, (q, n) in enumerate(zip(self.rules, nodes)):
            tc = (q.x[:-1, None] + np.diff(q.x)[:, None] * frac[None, :]).ravel()
            tc = np.concatenate([tc, extra[k]])
            B = np.zeros((tc.size, M))
            B[:, self.off[k]:self.off[k] + n] = q.interpolation_matrix(tc)
            P_rows.append(B)
            self._P_check_blocks.append(B)
            row_seg.append(np.full(tc.size, k))
            row_tau.append(tc)
        # Junction node rows belong to the left segment: fix the node order above.
        self.P_keepout = np.vstack(P_rows)
        self.row_seg = np.concatenate(row_seg)
        self.row_tau = np.concatenate(row_tau)
        P_check = np.vstack(self._P_check_blocks)

        self.circles = [c for c in problem.constraints if c.kind == "circle"]
        self.touches = [(int(j), c) for j, c in touches]
        for j, c in self.touches:
            if not 1 <= j <= K - 1:
                raise ValueError(f"`touches`: junction {j} does not exist with {K} segments.")
        self.touch_nodes = np.array([self.off[j] for j, _ in self.touches], dtype=int)
        # keep-out rows of each disc, without the junctions where it is an equality
        self._ko_keep = []
        for c in self.circles:
            keep = np.ones(self.P_keepout.shape[0], dtype=bool)
            for (j, ct), node in zip(self.touches, self.touch_nodes):
                if ct is c:
                    keep[node] = False
            self._ko_keep.append(keep)
        halfplanes = [c for c in problem.constraints if c.kind == "halfplane"]
        rows, rhs = [], []
        for c in halfplanes:
            n1, n2, cc = c.params
            block = np.zeros((P_check.shape[0], self.n_full))
            block[:, 0:M] = n1 * P_check
            block[:, M:2 * M] = n2 * P_check
            rows.append(block)
            rhs.append(np.full(P_check.shape[0], cc))
        if windows is not None and self.free_breaks:
            if len(windows) != K - 1:
                raise ValueError(f"`windows` must hold {K - 1} (lo, hi) pairs.")
            for j, (wlo, whi) in enumerate(windows):
                row = np.zeros((2, self.n_full))
                row[0, self.iT:self.iT + j + 1] = 1.0
                row[1, self.iT:self.iT + j + 1] = -1.0
                rows.append(row)
                rhs.append(np.array([wlo, -whi]))
        if rows:
            A = np.vstack(rows)
            # The fixed end nodes are eliminated from z: their part of each row
            # is a constant, moved to the right-hand side.
            self._A_lin = A[:, self.free]
            self._b_lin = np.concatenate(rhs) - A[:, self.fixed] @ self.template[self.fixed]
        else:
            self._A_lin = np.zeros((0, self.n_free))
            self._b_lin = np.zeros(0)

    # --- vector layout -------------------------------------------------------
    @property
    def rule(self):
        """The LGL rule of a single-segment transcription."""
        if self.K != 1:
            raise AttributeError("`rule` is defined for one segment only; use `rules`.")
        return self.rules[0]

    def full(self, z):
        out = self.template.copy()
        out[self.free] = z
        return out

    def _durations(self, f):
        return f[self.iT:self.iT + self.K].copy() if self.free_breaks else self.fractions * f[self.iT]

    def unpack(self, z):
        """``(X (4, M), U (2, n_ctrl), h (K,))`` from the free vector ``z``."""
        f = self.full(z)
        M, Nc = self.M, self.n_ctrl
        return f[:4 * M].reshape(4, M), f[4 * M:4 * M + 2 * Nc].reshape(2, Nc), self._durations(f)

    def segment(self, k, X, U):
        """States (4, n_k) and controls (2, n_k) of segment ``k``."""
        o, co, n = self.off[k], self.coff[k], self.nodes[k]
        return X[:, o:o + n], U[:, co:co + n]

    def pack(self, X, U, h):
        h = np.asarray(h, dtype=float)
        tpart = h if self.free_breaks else [float(np.sum(h))]
        f = np.concatenate([np.asarray(X, float).ravel(), np.asarray(U, float).ravel(), tpart])
        return f[self.free]

    def starts(self, h):
        return np.concatenate([[0.0], np.cumsum(h)[:-1]])

    def control_times(self, h):
        """Times of the control nodes (segment by segment), shape (n_ctrl,)."""
        st = self.starts(h)
        return np.concatenate([st[k] + h[k] * (q.x + 1.0) / 2.0 for k, q in enumerate(self.rules)])

    def state_times(self, h):
        """Times of the distinct state nodes, shape (M,)."""
        t = self.control_times(h)
        keep = np.ones(self.n_ctrl, dtype=bool)
        keep[self.coff[1:]] = False
        return t[keep]

    def row_times(self, h):
        """Times of the keep-out rows (nodes, then check points)."""
        st = self.starts(h)
        return st[self.row_seg] + h[self.row_seg] * (self.row_tau + 1.0) / 2.0

    def bounds(self):
        """Variable bounds of ``z``: corridor and x1 bounds at the nodes, positive times."""
        M = self.M
        lo = np.full(self.n_full, -np.inf)
        hi = np.full(self.n_full, np.inf)
        p = self.problem
        # A one-sided bound has None on its open side: no bound there.
        for axis, bounds in ((0, p.x1_bounds), (1, p.corridor)):
            if bounds is None:
                continue
            blo, bhi = bounds
            if blo is not None:
                lo[axis * M:(axis + 1) * M] = blo
            if bhi is not None:
                hi[axis * M:(axis + 1) * M] = bhi
        lo[self.iT:] = 1e-8
        for (_, c), node in zip(self.touches, self.touch_nodes):
            if c.kind == "halfplane":
                n1, n2, _ = c.params
                for axis, nk in ((0, n1), (1, n2)):
                    if nk > 0:
                        lo[axis * M + node] = -np.inf
                    elif nk < 0:
                        hi[axis * M + node] = np.inf
        return list(zip(lo[self.free], hi[self.free]))

    # --- objective -----------------------------------------------------------
    def _running(self, U):
        return self.w + (1.0 - self.w) * np.sum(U**2, axis=0)

    def cost(self, z):
        _, U, h = self.unpack(z)
        return 0.5 * float(np.sum(h[self._cseg] * self._wq * self._running(U)))

    def cost_grad(self, z):
        _, U, h = self.unpack(z)
        M, Nc = self.M, self.n_ctrl
        g = np.zeros(self.n_full)
        g[4 * M:4 * M + 2 * Nc] = ((1.0 - self.w) * (h[self._cseg] * self._wq)[None, :] * U).ravel()
        per = 0.5 * np.bincount(self._cseg, weights=self._wq * self._running(U), minlength=self.K)
        if self.free_breaks:
            g[self.iT:] = per
        else:
            g[self.iT] = float(self.fractions @ per)
        return g[self.free]

    # --- dynamics rows -------------------------------------------------------
    def defects(self, z):
        """``D_k X_s - (h_k / 2) f_s`` on every segment, shape (4 n_ctrl,)."""
        f = self.full(z)
        h = self._durations(f)
        return self._J0 @ f - 0.5 * h[self._fseg] * f[self._fcol]

    def defects_jac(self, z):
        f = self.full(z)
        h = self._durations(f)
        J = self._J0.copy()
        J[self._frow, self._fcol] -= 0.5 * h[self._fseg]
        if self.free_breaks:
            J[self._frow, self.iT + self._fseg] = -0.5 * f[self._fcol]
        else:
            J[self._frow, self.iT] = -0.5 * self.fractions[self._fseg] * f[self._fcol]
        return J[:, self.free]

    # --- inequality rows -----------------------------------------------------
    def keepout(self, z):
        """Keep-out values ``g`` (length units), disc-major, shape (n_keepout,)."""
        X, _, _ = self.unpack(z)
        p1, p2 = self.P_keepout @ X[0], self.P_keepout @ X[1]
        if not self.circles:
            return np.zeros(0)
        return np.concatenate([c.g(p1[k], p2[k]) for c, k in zip(self.circles, self._ko_keep)])

    def keepout_jac(self, z):
        X, _, _ = self.unpack(z)
        M = self.M
        P = self.P_keepout
        p1, p2 = P @ X[0], P @ X[1]
        blocks = []
        for c, k in zip(self.circles, self._ko_keep):
            g1, g2 = c.grad(p1[k], p2[k])
            B = np.zeros((int(k.sum()), self.n_full))
            B[:, 0:M] = g1[:, None] * P[k]
            B[:, M:2 * M] = g2[:, None] * P[k]
            blocks.append(B[:, self.free])
        return np.vstack(blocks) if blocks else np.zeros((0, self.n_free))

    def keepout_rows(self, i):
        """Row indices (into `row_times`) of the inequality rows of disc ``i``."""
        return np.flatnonzero(self._ko_keep[i])

    # --- interior point constraints at the contact junctions -----------------
    def touch_values(self, z):
        """``g`` and ``dg/dt = grad g . v`` at each contact junction (touch and tangency)."""
        X, _, _ = self.unpack(z)
        out = []
        for (_, c), n in zip(self.touches, self.touch_nodes):
            g1, g2 = c.grad(X[0, n], X[1, n])
            out.extend([float(c.g(X[0, n], X[1, n])), float(g1 * X[2, n] + g2 * X[3, n])])
        return np.asarray(out)

    def touch_jac(self, z):
        X, _, _ = self.unpack(z)
        M = self.M
        J = np.zeros((2 * len(self.touches), self.n_full))
        for r, ((_, c), n) in enumerate(zip(self.touches, self.touch_nodes)):
            g1, g2 = c.grad(X[0, n], X[1, n])
            J[2 * r, n], J[2 * r, M + n] = g1, g2
            J[2 * r + 1, 2 * M + n], J[2 * r + 1, 3 * M + n] = g1, g2
            if c.kind == "circle":  # grad g = (p - centre) / rho
                rho = c.params[2]
                J[2 * r + 1, n], J[2 * r + 1, M + n] = X[2, n] / rho, X[3, n] / rho
        return J[:, self.free]

    def equalities(self, z):
        return np.concatenate([self.defects(z), self.touch_values(z)])

    def equalities_jac(self, z):
        return np.vstack([self.defects_jac(z), self.touch_jac(z)])

    def inequalities(self, z):
        return np.concatenate([self.keepout(z), self._A_lin @ z - self._b_lin])

    def inequalities_jac(self, z):
        return np.vstack([self.keepout_jac(z), self._A_lin])

    @property
    def n_keepout(self):
        return int(sum(k.sum() for k in self._ko_keep))

    @property
    def n_equalities(self):
        return self.n_defects + 2 * len(self.touches)

    @property
    def n_inequalities(self):
        return self.n_keepout + self._A_lin.shape[0]

    def scale(self, z):
        """Variable scales that make the cost Hessian in ``U`` the identity."""
        _, _, h = self.unpack(z)
        M, Nc = self.M, self.n_ctrl
        sc = np.ones(self.n_full)
        sc[4 * M:4 * M + 2 * Nc] = np.tile(1.0 / np.sqrt(h[self._cseg] * (1.0 - self.w) * self._wq), 2)
        return sc[self.free]

    # --- guesses -------------------------------------------------------------
    def guess_from(self, y_of_t, u_of_t, h):
        """Free vector from state and control functions of physical time.

        ``h`` holds the segment durations (the fixed fractions of their sum are
        used when the breaks are not free).
        """
        h = np.asarray(h, dtype=float)
        if not self.free_breaks:
            h = self.fractions * float(np.sum(h))
        X = np.asarray(y_of_t(self.state_times(h)), dtype=float)[:4]
        st = self.starts(h)
        U = np.hstack([np.asarray(u_of_t(np.clip(st[k] + h[k] * (q.x + 1.0) / 2.0,
                                                 st[k] + 1e-12 * h[k], st[k] + h[k] * (1 - 1e-12))),
                                  dtype=float)
                       for k, q in enumerate(self.rules)])
        return self.pack(X, U, h)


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
    """``tau01 -> y (8, m)``: the state interpolant and the costate estimates of a segment."""

    def __init__(self, rule, X, lam):
        self.rule = rule
        self.Y = np.vstack([X, lam])

    def __call__(self, tau01):
        s = 2.0 * np.atleast_1d(np.asarray(tau01, dtype=float)) - 1.0
        return self.Y @ self.rule.interpolation_matrix(s).T


class _DirectControl:
    """``t -> u (2, m)``: the interpolants of the nodal controls, segment by segment.

    At a segment break the right limit is returned, as `Trajectory` does.
    """

    def __init__(self, rules, U_segments, durations):
        if isinstance(rules, LGL):  # one segment: (rule, U, tf)
            rules, U_segments, durations = [rules], [U_segments], [durations]
        self.rules = list(rules)
        self.U = [np.asarray(u, dtype=float) for u in U_segments]
        self.durations = np.asarray(durations, dtype=float)
        self.starts = np.concatenate([[0.0], np.cumsum(self.durations)[:-1]])
        self.tf = float(np.sum(self.durations))

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.rules) - 1)
        out = np.empty((2, t.size))
        for k in np.unique(idx):
            sel = idx == k
            s = 2.0 * (t[sel] - self.starts[k]) / self.durations[k] - 1.0
            out[:, sel] = self.U[k] @ self.rules[k].interpolation_matrix(np.clip(s, -1.0, 1.0)).T
        return out


def _trajectory(tr, X, U, h, lam_segments=None):
    """The `Trajectory` of a transcription's solution (costates zero if not given)."""
    pieces, u_segs = [], []
    for k, q in enumerate(tr.rules):
        Xk, Uk = tr.segment(k, X, U)
        lam = np.zeros((4, q.n)) if lam_segments is None else lam_segments[k]
        pieces.append(_DirectPiece(q, Xk, lam))
        u_segs.append(Uk)
    return Trajectory(pieces, h, knots=[(q.x + 1.0) / 2.0 for q in tr.rules],
                      control=_DirectControl(tr.rules, u_segs, h))


def _check_args(n_nodes, tol, max_iter, check_points, max_refine, blas_threads, segments):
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
    if isinstance(segments, str):
        if segments != "auto":
            raise ValueError(f"`segments` must be 'auto' or a positive integer, got {segments!r}.")
    elif (isinstance(segments, bool) or not isinstance(segments, (int, np.integer))
          or segments < 1 or 4 * segments > stages[0]):
        raise ValueError(
            f"`segments` must be 'auto' or a positive integer with at least 4 nodes per "
            f"segment (n_nodes = {stages[0]}), got {segments!r}."
        )
    return stages


def _solve_from(tr, y_of_t, u_of_t, h, tol, max_iter, scaled):
    """One NLP solve of transcription ``tr`` from a guess: ``(res, X, U, h, trajectory)``."""
    z0 = tr.guess_from(y_of_t, u_of_t, h)
    res = _solve_nlp(tr, z0, tol, max_iter, tr.scale(z0) if scaled else None)
    X, U, h = tr.unpack(res.x)
    return res, X, U, h, _trajectory(tr, X, U, h)


def _solve_nlp(tr, z0, tol, max_iter, scale=None):
    """SLSQP on the scaled variables ``z = scale * zs`` (multipliers are unaffected)."""
    sc = np.ones(tr.n_free) if scale is None else np.asarray(scale, dtype=float)
    cons = [{"type": "eq", "fun": lambda zs: tr.equalities(sc * zs),
             "jac": lambda zs: tr.equalities_jac(sc * zs) * sc}]
    if tr.n_inequalities:
        cons.append({"type": "ineq", "fun": lambda zs: tr.inequalities(sc * zs),
                     "jac": lambda zs: tr.inequalities_jac(sc * zs) * sc})
    bounds = [(lo / s, hi / s) for (lo, hi), s in zip(tr.bounds(), sc)]
    res = minimize(lambda zs: tr.cost(sc * zs), z0 / sc, jac=lambda zs: tr.cost_grad(sc * zs) * sc,
                   method="SLSQP", bounds=bounds, constraints=cons,
                   options={"maxiter": int(max_iter), "ftol": tol})
    res.x = sc * res.x
    return res


def _minima(t, d, below):
    """Times of the local minima of the samples ``d(t)`` below ``below`` (parabolic vertex)."""
    k = np.flatnonzero((d[1:-1] <= d[:-2]) & (d[1:-1] <= d[2:]) & (d[1:-1] < below)) + 1
    h = t[1] - t[0]
    out = []
    for i in k:
        den = d[i - 1] - 2.0 * d[i] + d[i + 1]
        off = 0.5 * (d[i - 1] - d[i + 1]) / den if den > 0 else 0.0
        out.append(t[i] + h * float(np.clip(off, -1.0, 1.0)))
    return np.asarray(out)


_N_DENSE = 4001


def _dipping_points(tr, traj, depth):
    """Local minima of the interpolant deeper than ``depth`` in a constraint.

    Returns ``(t, constraints)``: the times and the constraint of each dip.
    """
    times, which = [], []
    for k in range(tr.K):
        tau = np.linspace(-1.0, 1.0, max(201, int(_N_DENSE * traj.durations[k] / traj.tf)))
        pos = traj.pieces[k]((tau + 1.0) / 2.0)
        for c in tr.problem.constraints:
            found = _minima(tau, c.distance(pos[0], pos[1]), -depth)
            times.extend((traj.starts[k] + traj.durations[k] * (found + 1.0) / 2.0).tolist())
            which.extend([c] * found.size)
    order = np.argsort(times)
    return np.asarray(times, dtype=float)[order], [which[i] for i in order]


def _contacts(problem, traj, eps, arc_min, t_nodes=None):
    """Contacts of a (coarse) path: ``[(t, constraint), ...]`` sorted by time.

    A local minimum of a constraint's distance below ``eps`` is a touch point;
    a half-plane (corridor) distance below ``eps`` over a stretch longer than
    ``arc_min`` is a boundary arc, contributing its two ends (its entry and
    exit junctions). With the node times ``t_nodes`` of the path, the whole
    interval between two consecutive nodes within ``eps`` of a half-plane
    counts as near it: on a boundary arc of a coarse solve the nodes sit on
    the edge, but the interpolant between them may bulge away by more than
    ``eps`` (measured: up to 4e-3 at 16 nodes), which would split the arc.
    """
    t = np.linspace(0.0, traj.tf, _N_DENSE)
    pos = traj(t)
    if t_nodes is not None:
        t_nodes = np.asarray(t_nodes, dtype=float)
        pos_nodes = traj(t_nodes)
    found = []
    for c in problem.constraints:
        d = c.distance(pos[0], pos[1])
        near = d < eps
        if c.kind == "halfplane" and t_nodes is not None:
            on = c.distance(pos_nodes[0], pos_nodes[1]) < eps
            for k in np.flatnonzero(on[:-1] & on[1:]):
                near |= (t >= t_nodes[k]) & (t <= t_nodes[k + 1])
        if not np.any(near):
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], near.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            if c.kind == "halfplane" and t[b - 1] - t[a] > arc_min:
                found.extend([(float(t[a]), c), (float(t[b - 1]), c)])
            else:
                i = a + int(np.argmin(d[a:b]))
                tm = _minima(t[i - 1:i + 2], d[i - 1:i + 2], np.inf) if 0 < i < t.size - 1 else []
                found.append((float(tm[0]) if len(tm) else float(t[i]), c))
    return sorted(found, key=lambda tc: tc[0])


class _Timed:
    """A guess ``y_of_t`` with its final time, in the shape `_contacts` takes."""

    def __init__(self, y_of_t, tf):
        self.y_of_t, self.tf = y_of_t, float(tf)

    def __call__(self, t):
        return np.asarray(self.y_of_t(t), dtype=float)


def _guess_contacts(problem, guess, y_of_t, tf):
    """Contacts ``[(t, constraint), ...]`` of a guess, for ``contacts='guess'``.

    An exact solution lists its junctions (``guess.arcs``): every touch point
    is a contact, a boundary arc its entry and exit. A guess without arcs is
    scanned like a coarse path, at a depth of ``1e-7``: an exact path touches
    its boundary tangentially and stays within ``CONTACT_EPS`` of it over a
    long stretch (a touch of a corridor edge with curvature 0.012 is within
    1e-3 over 0.8 s), which would read as a boundary arc.
    """
    arcs = getattr(guess, "arcs", None)
    if not arcs:
        return _contacts(problem, _Timed(y_of_t, tf), 1e-7, ARC_MIN * tf)
    by_name = {c.name: c for c in problem.constraints}
    found = []
    for arc in arcs:
        if arc.kind == "touch":
            found.append((float(arc.t_start), by_name[arc.constraint]))
        elif arc.kind == "boundary":
            c = by_name[arc.constraint]
            found.extend([(float(arc.t_start), c), (float(arc.t_end), c)])
    return sorted(found, key=lambda tc: tc[0])


def _merge_contacts(contacts, tf, gap):
    """Contacts sorted, none closer than ``gap`` to another or to 0 and ``tf`` (first kept)."""
    out = []
    for t, c in sorted(contacts, key=lambda tc: tc[0]):
        if gap <= t <= tf - gap and (not out or t - out[-1][0] >= gap):
            out.append((float(t), c))
    return out


ACTIVE_G = 1e-7
# A segment with every node within ARC_G of a half-plane lies on a boundary
# arc: on it the NLP optimum is degenerate in x2 to the SLSQP tolerance
# (measured: nodes up to 7e-8 inside the edge with tol=1e-10), so the test
# is looser than ACTIVE_G.
ARC_G = 1e-5


def _next_contacts(tr, res, dips):
    """The contacts of the next solve, and whether they differ from this one's.

    A junction contact stays if its interior point multiplier is not negative
    (a negative one says the path wants to leave the boundary there). A row of
    a constraint with ``g < ACTIVE_G`` (SLSQP meets active rows to rounding)
    that is not at a junction is a new contact: a touch at its row (the row of
    least ``g`` of a group), or, for a half-plane active over more than
    ``ARC_MIN tf``, a boundary arc with contacts at its first and last rows (a
    segment with all its nodes within ``ARC_G`` of the boundary is a resolved
    arc; a junction contact between two such segments of its half-plane is
    dropped, merging them). Dips of the
    interpolant between rows (``dips``, from `_dipping_points`) are new
    contacts too.
    """
    X, _, h = tr.unpack(res.x)
    tf = float(np.sum(h))
    breaks = np.cumsum(h)[:-1]
    mult = np.asarray(getattr(res, "multipliers", np.zeros(tr.n_equalities)), dtype=float)
    eta = mult[tr.n_defects:tr.n_equalities:2]
    t_rows = tr.row_times(h)
    p1, p2 = tr.P_keepout @ X[0], tr.P_keepout @ X[1]
    # Segments with every node on a half-plane: resolved boundary arcs (the
    # node rows come first in the row order, so row i is node i).
    arc_segs = {}
    for c in tr.problem.constraints:
        if c.kind == "halfplane":
            on = c.g(p1[:tr.M], p2[:tr.M]) < ARC_G
            arc_segs[id(c)] = np.array([np.all(on[tr.off[k]:tr.off[k] + tr.nodes[k]])
                                        for k in range(tr.K)])
    # A junction contact stays if its multiplier is not negative, and it is
    # not inside a boundary arc of its half-plane (both neighbours on it):
    # such a junction splits the arc for nothing and is dropped.
    kept = [(float(breaks[j - 1]), c) for (j, c), e in zip(tr.touches, eta)
            if not e < -1e-9
            and not (id(c) in arc_segs and arc_segs[id(c)][j - 1] and arc_segs[id(c)][j])]
    changed = len(kept) != len(tr.touches)
    junction = np.zeros(t_rows.size, dtype=bool)
    junction[tr.off[1:]] = True
    new = list(zip(*dips)) if len(dips[0]) else []
    for c in tr.problem.constraints:
        active = c.g(p1, p2) < ACTIVE_G
        for t_k, c_k in kept:
            if c_k is c:  # rows next to a junction contact belong to it
                active &= np.abs(t_rows - t_k) > BREAK_GAP * tf
        arc_seg = arc_segs.get(id(c), np.zeros(tr.K, dtype=bool))
        idx = np.flatnonzero(active & ~junction & ~arc_seg[tr.row_seg])
        if idx.size == 0:
            continue
        idx = idx[np.argsort(t_rows[idx])]
        for grp in np.split(idx, np.flatnonzero(np.diff(t_rows[idx]) > ARC_MIN * tf) + 1):
            ta, tb = t_rows[grp[0]], t_rows[grp[-1]]
            if c.kind == "halfplane" and tb - ta > ARC_MIN * tf:
                new.extend([(float(ta), c), (float(tb), c)])
            else:
                new.append((float(t_rows[grp[int(np.argmin(c.g(p1[grp], p2[grp])))]]), c))
    # a new contact replaces a kept one of the same constraint close by: the
    # kept junction is then not where the path meets the boundary
    gap = BREAK_GAP * tf
    kept = [(t, c) for t, c in kept if not any(cn is c and abs(tn - t) < gap for tn, cn in new)]
    merged = _merge_contacts(kept + new, tf, gap)
    changed = changed or [t for t, _ in merged] != [t for t, _ in kept]
    return merged, changed


def _allocate(n_total, durations, n_min):
    """Nodes per segment: about ``n_total`` in all, in proportion to the durations."""
    h = np.asarray(durations, dtype=float)
    n = np.maximum(n_min, np.round(n_total * h / h.sum()).astype(int))
    return [int(k) for k in n]


COARSE_NODES = 16
CONTACT_EPS = 1e-3
ARC_MIN = 0.05
BREAK_GAP = 0.01
WINDOW = 2e-3
JUNCTION_ROWS = 10
MAX_CONTACTS = 6
MIN_SEGMENT_NODES = 6


def _to_segments(sigma, h):
    """Normalised times ``sigma = t / tf`` -> one array of local ``tau`` per segment."""
    h = np.asarray(h, dtype=float)
    edges = np.concatenate([[0.0], np.cumsum(h)]) / np.sum(h)
    out = [[] for _ in h]
    for s in np.asarray(sigma, dtype=float):
        k = int(np.clip(np.searchsorted(edges, s, side="right") - 1, 0, h.size - 1))
        tau = 2.0 * (s - edges[k]) / (edges[k + 1] - edges[k]) - 1.0
        if -1.0 < tau < 1.0:
            out[k].append(tau)
    return [np.asarray(o) for o in out]


def _costates(tr, res):
    """Covector-mapped costates ``nu / w`` per segment (each (4, n_k)), and the
    keep-out multipliers: disc name -> (row times, multipliers)."""
    n_mult = tr.n_equalities + tr.n_inequalities
    mult = np.asarray(getattr(res, "multipliers", np.full(n_mult, np.nan)), dtype=float)
    lam = []
    for k, q in enumerate(tr.rules):
        r0 = 4 * tr.coff[k]
        nu = mult[r0:r0 + 4 * q.n].reshape(4, q.n)
        lam.append(nu / q.w[None, :])
    _, _, h = tr.unpack(res.x)
    t_rows = tr.row_times(h)
    eta = mult[tr.n_defects:tr.n_equalities:2]
    mu = mult[tr.n_equalities:tr.n_equalities + tr.n_keepout]
    out, start = {}, 0
    for i, c in enumerate(tr.circles):
        rows = tr.keepout_rows(i)
        t_c, mu_c = [t_rows[rows]], [mu[start:start + rows.size]]
        start += rows.size
        for ((_, ct), node), e in zip(zip(tr.touches, tr.touch_nodes), eta):
            if ct is c:  # the interior point constraint at a junction
                t_c.append([t_rows[node]])
                mu_c.append([e])
        t_c, mu_c = np.concatenate(t_c), np.concatenate(mu_c)
        order = np.argsort(t_c, kind="stable")
        out[c.name] = (t_c[order], mu_c[order])
    return lam, out


def solve_direct(problem, n_nodes=40, *, guess=None, segments="auto", contacts="coarse",
                 tol=1e-10, max_iter=500, check_points=1, max_refine=6, constraint_tol=1e-6,
                 scaled=True, hamiltonian_tol=None, blas_threads=1, raise_on_failure=False):
    """Solve one slice by the direct LGL pseudospectral method (SLSQP).

    Parameters
    ----------
    problem : SliceProblem
    n_nodes : int or sequence of int
        Number of LGL nodes (``N + 1``, 4 to 400), in all segments together
        (each segment gets a share in proportion to its duration, at least 6). An increasing sequence, e.g.
        ``(16, 40)``, is a mesh continuation: each solve starts from the
        interpolated solution of the previous one.
    segments : 'auto' or int
        ``'auto'`` (default): a coarse single-interval solve (16 nodes, or the
        first of a sequence) locates the contacts with the constraints; the
        final solve has one LGL segment between consecutive contacts, with
        free segment durations, the interior point conditions ``g = 0`` and
        ``dg/dt = 0`` (touch and tangency) at each contact junction, and
        state continuity across junctions (the controls may jump). A
        half-plane within ``1e-3`` of the coarse path over more than
        ``0.05 tf`` is a boundary arc: junctions at its entry and exit, a
        segment on the edge between them (junctions that fall inside an arc
        are dropped). The coarse solve gets rows at its dips first, so that a
        disc smaller than its row spacing is not passed through. The exact
        extremal is then a cubic on every segment, which the transcription
        represents exactly. Contacts that move off their junctions are
        re-placed (up to ``max_refine`` rounds); if this fails, the solve
        falls back to one interval. Without constraints: one interval. An
        int ``K``: ``K`` segments of fixed equal duration.
    contacts : {'coarse', 'guess'}
        Where ``segments='auto'`` finds the contacts: ``'coarse'`` (default)
        by the coarse single-interval solve from ``guess``, an independent
        cold solve; ``'guess'`` on ``guess`` itself (it must be given), with
        no coarse solve: the segment breaks start at the guess's contacts,
        e.g. the touch times of an exact indirect solution (the warm
        cross-check of `~pontryagin_cov.ocp.crosscheck.solve_slice`). The breaks stay
        free and contacts that move off their junctions are re-placed as
        with ``'coarse'``.
    guess : SliceResult or object with ``sol(t)`` and ``tf``, optional
        Initial guess: ``sol(t)`` returns ``y = (x, lam)`` with shape (8, m);
        the control is ``sol.control(t)`` when it exists, else
        ``-lam_v / (2 (1 - w))``. A callable with a ``tf`` attribute (such as
        `~pontryagin_cov.ocp.guess.FreeExtremal`) is accepted too. Default: the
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
    scaled : bool
        Solve on controls rescaled so that the cost Hessian is the identity
        (measured: about 3x fewer SLSQP iterations).
    hamiltonian_tol : float, optional
        Accepted ``max |H|`` of the costate estimates; ``None`` (default)
        reports ``max_hamiltonian`` without judging it. The costate estimate
        of a solution with a touch point is a polynomial through a jump, so its
        ``H`` is not small near the touch even when the primal is accurate.
    blas_threads : int or None
        BLAS threads during the solve (see the module notes). ``None``
        leaves BLAS alone.
    raise_on_failure : bool
        Raise `~pontryagin_cov.exceptions.SliceFailure` instead of returning
        ``success=False``.

    Returns
    -------
    SliceResult
        With ``method='direct'``, measured and judged by
        `~pontryagin_cov.ocp.verify.build_result`; ``sol(t)`` returns the state
        interpolant and the KKT costate estimates, ``sol.control(t)`` the
        control interpolant. Extra attributes:

        ``t_nodes`` : ndarray, shape (n,)
            Node times, segment by segment (a junction appears twice: the
            end of one segment and the start of the next).
        ``x_nodes``, ``u_nodes`` : ndarray, shape (4, n), (2, n)
        ``lam_nodes`` : ndarray, shape (4, n)
            Costates ``nu_k / w_k`` from the dynamics multipliers (per
            segment, so the jump at a contact junction is resolved).
        ``segments``, ``segment_nodes``, ``breaks``, ``free_breaks``
            Number of segments, nodes of each, interior break times, and
            whether the breaks were free.
        ``lam_control`` : ndarray, shape (2, n)
            Velocity costates ``-2 (1 - w) U_k`` from the control.
        ``constraint_multipliers`` : dict
            Disc name -> dict with ``t`` (row times), ``mu`` (row multipliers,
            ``>= 0``, including the interior point condition of a contact
            junction) and ``total`` (their sum, the estimate of the jump
            multiplier ``nu`` of a single touch point).
        ``refinements`` : int
            Check-point refinement rounds taken (summed over stages).
        ``nlp`` : OptimizeResult
            The SLSQP result of the final stage.

    Examples
    --------
    >>> from pontryagin_cov import SliceProblem
    >>> from pontryagin_cov.ocp.direct import solve_direct
    >>> res = solve_direct(SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], w=0.5), n_nodes=20)
    >>> round(res.tf, 6)   # (36 (1 - w) L^2 / w)^(1/4) = 60^(1/2)
    7.745967
    """
    stages = _check_args(n_nodes, tol, max_iter, check_points, max_refine, blas_threads, segments)
    if contacts not in ("coarse", "guess"):
        raise ValueError(f"`contacts` must be 'coarse' or 'guess', got {contacts!r}.")
    if contacts == "guess" and guess is None:
        raise ValueError("`contacts='guess'` needs a `guess` to take the contacts from.")
    if hamiltonian_tol is not None and not (np.isfinite(hamiltonian_tol) and hamiltonian_tol > 0):
        raise ValueError(f"`hamiltonian_tol` must be None or positive, got {hamiltonian_tol!r}.")
    if not (np.isfinite(constraint_tol) and constraint_tol > 0):
        raise ValueError(f"`constraint_tol` must be positive and finite, got {constraint_tol!r}.")
    started = time.perf_counter()
    y_of_t, u_of_t, tf0 = _guess_functions(problem, guess)
    w = problem.w
    niter = 0
    refinements = 0
    auto = segments == "auto" and problem.has_constraints
    if auto or segments == "auto":
        h = np.array([tf0])
    else:
        h = np.full(int(segments), tf0 / int(segments))
    def mesh_loop(stages, h, contacts, auto, y_of_t, u_of_t):
        """The NLP solves of every stage with their refinement rounds."""
        nit = refinements = 0
        free_breaks = auto
        extra_sigma = np.zeros(0)
        refined_contacts = False
        for n in stages:
            for _ in range(int(max_refine) + 1):
                nodes = _allocate(n, h, MIN_SEGMENT_NODES) if h.size > 1 else [n]
                # an extra row next to a junction would duplicate its node row
                cut = np.cumsum(h)[:-1] / np.sum(h)
                extra_sigma = np.array([e for e in extra_sigma
                                        if np.min(np.abs(cut - e), initial=np.inf) > 0.25 * BREAK_GAP])
                win = None
                if free_breaks and refined_contacts:
                    delta = WINDOW * np.sum(h)
                    win = [(t - delta, t + delta) for t in np.cumsum(h)[:-1]]
                tr = DirectTranscription(problem, nodes, check_points, _to_segments(extra_sigma, h),
                                         fractions=h / h.sum(), free_breaks=free_breaks,
                                         touches=[(j + 1, c) for j, (_, c) in enumerate(contacts)],
                                         windows=win)
                res, X, U, h, traj = _solve_from(tr, y_of_t, u_of_t, h, tol, max_iter, scaled)
                nit += int(res.nit)
                y_of_t, u_of_t = traj, traj.control
                t_dip, c_dip = _dipping_points(tr, traj, 0.1 * constraint_tol)
                if not res.success:
                    break
                if auto:
                    contacts, changed = _next_contacts(tr, res, (t_dip, c_dip))
                    logger.debug("direct n=%s: J=%.12g, breaks %s, dips %s -> contacts %s", tr.nodes,
                                 res.fun, np.round(np.cumsum(h)[:-1], 6), np.round(t_dip, 6),
                                 [(round(t, 6), c.name) for t, c in contacts])
                    at_edge = win is not None and any(
                        min(abs(b - lo), abs(hi - b)) < 1e-9 * traj.tf
                        for b, (lo, hi) in zip(np.cumsum(h)[:-1], win))
                    if not changed and t_dip.size == 0 and not at_edge:
                        break
                    refined_contacts = True
                    extra_sigma = np.concatenate([extra_sigma, t_dip / traj.tf])
                    if len(contacts) > MAX_CONTACTS:
                        break
                    if changed:
                        h = np.diff(np.concatenate([[0.0], [t for t, _ in contacts], [traj.tf]]))
                elif t_dip.size == 0:
                    break
                else:
                    extra_sigma = np.concatenate([extra_sigma, t_dip / traj.tf])
                refinements += 1
            logger.debug("direct n=%s: %s (nit=%d, J=%.12g, %d extra rows)",
                         tr.nodes, res.message, res.nit, res.fun, extra_sigma.size)
        return tr, res, t_dip, nit, refinements, contacts

    with _blas_threads(blas_threads):
        if auto and contacts == "guess":
            # The guess's own contacts place the breaks: no coarse solve.
            contacts = _merge_contacts(_guess_contacts(problem, guess, y_of_t, tf0), tf0,
                                       BREAK_GAP * tf0)
            h = np.diff(np.concatenate([[0.0], [t for t, _ in contacts], [tf0]]))
            if len(stages) > 1:
                stages = stages[1:]
        elif auto:
            # A coarse single-interval solve locates the contacts; the segment
            # breaks go there (free), where the exact control has its kinks.
            if len(stages) > 1:
                n_coarse, stages = stages[0], stages[1:]
            else:
                n_coarse = min(COARSE_NODES, stages[0])
            # A path through a disc smaller than the coarse row spacing is
            # feasible at the rows: rows at the dips deeper than CONTACT_EPS,
            # and solve again, so that the contacts are found on a path that
            # goes round the disc (measured: random slice #14 of the benchmark,
            # 0.066 deep in its disc at 16 nodes; the segment solve from there
            # did not converge).
            extra = np.zeros(0)
            for _ in range(int(max_refine) + 1):
                tr = DirectTranscription(problem, n_coarse, check_points, extra)
                res, X, U, h, traj = _solve_from(tr, y_of_t, u_of_t, h, tol, max_iter, scaled)
                niter += int(res.nit)
                y_of_t, u_of_t = traj, traj.control
                t_dip, _ = _dipping_points(tr, traj, CONTACT_EPS)
                if not res.success or t_dip.size == 0:
                    break
                refinements += 1
                extra = np.unique(np.concatenate([extra, 2.0 * t_dip / traj.tf - 1.0]))
            tf = traj.tf
            contacts = _merge_contacts(_contacts(problem, traj, CONTACT_EPS, ARC_MIN * tf,
                                                 tr.state_times(h)), tf, BREAK_GAP * tf)
            logger.debug("direct coarse n=%d: %s; contacts at %s", n_coarse, res.message,
                         [(round(t, 6), c.name) for t, c in contacts])
            h = np.diff(np.concatenate([[0.0], [t for t, _ in contacts], [tf]]))
            y_of_t, u_of_t = traj, traj.control
        else:
            contacts = []
        coarse = (h, y_of_t, u_of_t)
        if auto and len(contacts) <= MAX_CONTACTS:
            tr, res, t_dip, nit, nref, contacts = mesh_loop(stages, h, contacts, True, y_of_t, u_of_t)
            niter, refinements = niter + nit, refinements + nref
            auto = res.success and t_dip.size == 0 and len(contacts) <= MAX_CONTACTS
            if not auto:
                logger.info("direct: segments at the contacts failed (%s); one interval instead",
                            res.message)
        if not auto:
            h, y_of_t, u_of_t = coarse
            if segments == "auto":
                h = np.array([np.sum(h)])
            tr, res, t_dip, nit, nref, contacts = mesh_loop(stages, h, [], False, y_of_t, u_of_t)
            niter, refinements = niter + nit, refinements + nref
    X, U, h = tr.unpack(res.x)
    lam, mu = _costates(tr, res)
    multipliers = {name: {"t": t_c, "mu": mu_c, "total": float(np.sum(mu_c))}
                   for name, (t_c, mu_c) in mu.items()}

    traj = _trajectory(tr, X, U, h, lam)
    X_seg = np.hstack([tr.segment(k, X, U)[0] for k in range(tr.K)])
    tols = Tolerances(hamiltonian=np.inf if hamiltonian_tol is None else hamiltonian_tol,
                      constraint=constraint_tol)
    num0 = necessary_conditions().numeric(problem, mu=0.0)
    message = f"SLSQP (n={tr.n_ctrl}, {tr.K} segment{'s' if tr.K > 1 else ''}): {res.message}"
    return build_result(
        problem, traj, method="direct", converged=bool(res.success), message=message,
        tolerances=tols, H_of_y=num0.H, raise_on_failure=raise_on_failure,
        niter=niter, n_nodes=tr.n_ctrl, refinements=refinements,
        solve_time=time.perf_counter() - started,
        t_nodes=tr.control_times(h), x_nodes=X_seg, u_nodes=U, lam_nodes=np.hstack(lam),
        lam_control=-2.0 * (1.0 - w) * U, constraint_multipliers=multipliers,
        segments=tr.K, segment_nodes=list(tr.nodes), breaks=np.cumsum(h)[:-1],
        free_breaks=tr.free_breaks, nlp=res,
    )
