"""The multi-segment LGL transcription of one slice: the NLP's functions and derivatives.

`DirectTranscription` lays out the decision vector (states and controls at
the LGL nodes of each segment, the segment durations), the dynamics rows, the
keep-out rows at the nodes and check points, the linear corridor rows, and
the interior-point conditions at contact junctions, each with its analytic
Jacobian; `trajectory_of` turns a solution into a
`~pontryagin_cov.ocp.results.Trajectory`. The driver is
`~pontryagin_cov.ocp.direct.solve_direct`, whose module notes give the NLP.
"""

from typing import NamedTuple

import numpy as np

from .lgl import LGL
from .results import Trajectory

__all__ = ["DirectTranscription", "Mesh", "trajectory_of", "JUNCTION_ROWS"]

#: Check rows clustered on each side of a contact junction.
JUNCTION_ROWS = 10


class Mesh(NamedTuple):
    """The segments of a `DirectTranscription`: their nodes and durations.

    Parameters
    ----------
    nodes : int or sequence of int
        LGL nodes of each segment (an int: one segment, the single-interval
        transcription).
    fractions : array_like, shape (K,), optional
        Segment durations as fractions of ``tf`` (default: equal), the fixed
        mesh when ``free_breaks`` is false and the initial one otherwise.
    free_breaks : bool
        Make the segment durations ``h_k`` decision variables (``tf = sum h_k``)
        instead of fixed fractions of one ``tf``.
    windows : sequence of (float, float), optional
        With ``free_breaks``: bounds on each interior break time (one pair per
        junction), keeping a contact junction near the contact it was placed at.
    """

    nodes: object
    fractions: object = None
    free_breaks: bool = False
    windows: object = None


class DirectTranscription:
    """The multi-segment LGL transcription of one slice: NLP functions and derivatives.

    Parameters
    ----------
    problem : SliceProblem
    mesh : Mesh
        The segments: their nodes, durations (``fractions``), whether the
        breaks are free, and the windows of free breaks.
    check_points : int
        Keep-out (and corridor) check points between consecutive nodes.
    extra_tau : array_like or sequence of array_like, optional
        Further check points in the local ``tau`` (``[-1, 1]``) of each segment
        (one array per segment; a single array for one segment), e.g. where an
        earlier solution's interpolant dipped into a constraint.
    touches : sequence of (int, Constraint)
        Contacts placed at segment junctions: ``(j, c)`` makes ``g_c = 0`` an
        equality at the junction of segments ``j - 1`` and ``j`` (an interior
        point constraint; its inequality row or bound there is dropped).
    near : sequence of array_like, optional
        One array of ``(lo, hi)`` intervals of ``sigma = t / tf`` per disc
        (the problem's circles in order): the disc's keep-out rows are kept
        only at rows whose time (on the initial ``fractions``) lies in one of
        them; ``None`` (default) keeps every row of every disc. A disc far
        from the path constrains nothing there, and its rows would only
        enlarge the dense QP of every SLSQP iteration (see
        `~pontryagin_cov.ocp.direct`, "Rows near the path"). With ``near``, a
        disc also has no rows among those clustered at another constraint's
        contact junction.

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

    def __init__(self, problem, mesh, check_points, extra_tau=(), *, touches=(), near=None):
        n_nodes, fractions, free_breaks, windows = mesh
        self.problem = problem
        self.near = None if near is None else [np.asarray(w, dtype=float).reshape(-1, 2)
                                                for w in near]
        self.check_points = int(check_points)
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
        self.touches = [(int(j), c) for j, c in touches]
        for j, c in self.touches:
            if not 1 <= j <= K - 1:
                raise ValueError(f"`touches`: junction {j} does not exist with {K} segments.")
        self._layout()
        self._dynamics_rows()
        P_check = self._check_rows(self._extra_per_segment(extra_tau), int(check_points))
        self._keepout_masks()
        self._linear_rows(P_check, windows)

    def with_fractions(self, fractions):
        """The same transcription (nodes, check points, extra check points, touches)
        on fixed segment durations, `fractions` of ``tf`` (no free breaks, no windows)."""
        return DirectTranscription(self.problem, Mesh(self.nodes, fractions), self.check_points,
                                   self.extra_tau, touches=self.touches, near=self.near)

    def _layout(self):
        """The decision vector: X (4, M) state-major, U (2, n_ctrl), then h (K) or tf."""
        nodes, problem = self.nodes, self.problem
        M = self.M = sum(n - 1 for n in nodes) + 1
        Nc = self.n_ctrl = sum(nodes)
        self.off = np.concatenate([[0], np.cumsum([n - 1 for n in nodes])[:-1]]).astype(int)
        self.coff = np.concatenate([[0], np.cumsum(nodes)[:-1]]).astype(int)
        self.iT = 4 * M + 2 * Nc
        self.n_time = self.K if self.free_breaks else 1
        self.n_full = self.iT + self.n_time
        # The end nodes are fixed by the boundary conditions and eliminated from z.
        fixed = np.zeros(self.n_full, dtype=bool)
        self.template = np.zeros(self.n_full)
        for s in range(4):
            fixed[s * M] = fixed[s * M + M - 1] = True
            self.template[s * M] = problem.x0[s]
            self.template[s * M + M - 1] = problem.xf[s]
        self.fixed = fixed
        self.free = np.flatnonzero(~fixed)
        self.n_free = self.free.size
        self.touch_nodes = np.array([self.off[j] for j, _ in self.touches], dtype=int)

    def _dynamics_rows(self):
        """Rows ``D_k X_s - (h_k / 2) f_s``, f = (x3, x4, u1, u2), segment, state, node order."""
        M, Nc = self.M, self.n_ctrl
        n_rows = 4 * Nc
        J0 = np.zeros((n_rows, self.n_full))
        frow, fcol, fseg = [], [], []
        for k, (q, n) in enumerate(zip(self.rules, self.nodes)):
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
        self._cseg = np.concatenate([np.full(n, k) for k, n in enumerate(self.nodes)])

    def _extra_per_segment(self, extra_tau):
        """The extra check points as one array per segment, with rows at each contact junction."""
        K = self.K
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
        self._clusters = []  # (segment, tau of its clustered rows, the junction's constraint)
        for j, c in self.touches:
            if 1 <= j <= K - 1:
                extra[j - 1] = np.concatenate([extra[j - 1], 1.0 - 2.0 * frac_j])
                extra[j] = np.concatenate([extra[j], -1.0 + 2.0 * frac_j])
                self._clusters += [(j - 1, 1.0 - 2.0 * frac_j, c), (j, -1.0 + 2.0 * frac_j, c)]
        self.extra_tau = [np.unique(e) for e in extra]
        return self.extra_tau

    def _check_rows(self, extra, kcp):
        """Keep-out rows: every distinct node once, then the check points; returns P_check."""
        M = self.M
        frac = np.arange(1, kcp + 1) / (kcp + 1)
        P_rows, row_seg, row_tau = [np.eye(M)], [], []
        # A junction node belongs to its left segment.
        for k, (q, n) in enumerate(zip(self.rules, self.nodes)):
            lo = 0 if k == 0 else 1
            row_seg.append(np.full(n - lo, k))
            row_tau.append(q.x[lo:])
        self._P_check_blocks = []
        for k, (q, n) in enumerate(zip(self.rules, self.nodes)):
            tc = (q.x[:-1, None] + np.diff(q.x)[:, None] * frac[None, :]).ravel()
            tc = np.concatenate([tc, extra[k]])
            B = np.zeros((tc.size, M))
            B[:, self.off[k]:self.off[k] + n] = q.interpolation_matrix(tc)
            P_rows.append(B)
            self._P_check_blocks.append(B)
            row_seg.append(np.full(tc.size, k))
            row_tau.append(tc)
        self.P_keepout = np.vstack(P_rows)
        self.row_seg = np.concatenate(row_seg)
        self.row_tau = np.concatenate(row_tau)
        return np.vstack(self._P_check_blocks)

    def _keepout_masks(self):
        """The inequality rows of each disc: all rows but the junctions where it is an equality."""
        self.circles = [c for c in self.problem.constraints
                        if c.kind in ("circle", "moving circle")]
        if self.near is not None and len(self.near) != len(self.circles):
            raise ValueError(f"`near` must hold one array of intervals per disc "
                             f"({len(self.circles)}), got {len(self.near)}.")
        sigma = self.row_times(self.fractions)
        self._ko_keep = []
        for i, c in enumerate(self.circles):
            keep = np.ones(self.P_keepout.shape[0], dtype=bool)
            if self.near is not None:
                w = self.near[i]
                keep = np.any((sigma[:, None] >= w[None, :, 0]) & (sigma[:, None] <= w[None, :, 1]),
                              axis=1)
                # the rows clustered at another constraint's contact junction
                # are for that constraint: here they are ordinary check rows
                for k, tau, ct in self._clusters:
                    if ct is not c:
                        keep &= ~((self.row_seg == k) & np.isin(self.row_tau, tau))
            for (j, ct), node in zip(self.touches, self.touch_nodes):
                if ct is c:
                    keep[node] = False
            self._ko_keep.append(keep)

    def _linear_rows(self, P_check, windows):
        """Linear rows ``A z >= b``: half-planes at the check points, break-time windows."""
        M, K = self.M, self.K
        rows, rhs = [], []
        for c in (c for c in self.problem.constraints if c.kind == "halfplane"):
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
        """Keep-out values ``g`` (length units), disc-major, shape (n_keepout,); a moving
        disc's rows at each row's own time (`row_times`)."""
        X, _, h = self.unpack(z)
        p1, p2 = self.P_keepout @ X[0], self.P_keepout @ X[1]
        if not self.circles:
            return np.zeros(0)
        t = self.row_times(h)
        return np.concatenate([c.g(p1[k], p2[k], t[k]) for c, k in zip(self.circles, self._ko_keep)])

    def keepout_jac(self, z):
        X, _, h = self.unpack(z)
        M = self.M
        P = self.P_keepout
        p1, p2 = P @ X[0], P @ X[1]
        t = self.row_times(h)
        blocks = []
        for c, k in zip(self.circles, self._ko_keep):
            g1, g2 = c.grad(p1[k], p2[k], t[k])
            B = np.zeros((int(k.sum()), self.n_full))
            B[:, 0:M] = g1[:, None] * P[k]
            B[:, M:2 * M] = g2[:, None] * P[k]
            if c.moving:  # the row's time moves with the durations
                B[:, self.iT:self.iT + self.n_time] = (c.g_t(p1[k], p2[k], t[k])[:, None]
                                                       * self.row_time_jac()[k])
            blocks.append(B[:, self.free])
        return np.vstack(blocks) if blocks else np.zeros((0, self.n_free))

    def row_time_jac(self):
        """``d t_row / d(h or tf)``, shape (rows, n_time): each keep-out row's time is
        ``sum_{i<k} h_i + h_k (tau + 1) / 2`` (free breaks) or ``sigma tf`` (one tf)."""
        if not self.free_breaks:
            return self.row_times(self.fractions)[:, None]
        J = (np.arange(self.K)[None, :] < self.row_seg[:, None]).astype(float)
        J[np.arange(self.row_seg.size), self.row_seg] = (self.row_tau + 1.0) / 2.0
        return J

    def _junction_time_jac(self, j):
        """``d t_j / d(h or tf)`` of the junction of segments ``j - 1`` and ``j``, shape (n_time,)."""
        if not self.free_breaks:
            return np.array([float(np.sum(self.fractions[:j]))])
        return (np.arange(self.K) < j).astype(float)

    def keepout_rows(self, i):
        """Row indices (into `row_times`) of the inequality rows of disc ``i``."""
        return np.flatnonzero(self._ko_keep[i])

    # --- interior point constraints at the contact junctions -----------------
    def touch_values(self, z):
        """``g`` and ``dg/dt = grad g . v`` at each contact junction (touch and tangency)."""
        X, _, h = self.unpack(z)
        out = []
        for (j, c), n in zip(self.touches, self.touch_nodes):
            t = float(np.sum(h[:j]))  # a moving disc where it is at the junction
            g1, g2 = c.grad(X[0, n], X[1, n], t)
            out.extend([float(c.g(X[0, n], X[1, n], t)),
                        float(g1 * X[2, n] + g2 * X[3, n] + c.g_t(X[0, n], X[1, n], t))])
        return np.asarray(out)

    def touch_jac(self, z):
        X, _, h = self.unpack(z)
        M = self.M
        J = np.zeros((2 * len(self.touches), self.n_full))
        for r, ((j, c), n) in enumerate(zip(self.touches, self.touch_nodes)):
            t = float(np.sum(h[:j]))
            g1, g2 = c.grad(X[0, n], X[1, n], t)
            J[2 * r, n], J[2 * r, M + n] = g1, g2
            J[2 * r + 1, 2 * M + n], J[2 * r + 1, 3 * M + n] = g1, g2
            if c.kind == "circle":  # grad g = (p - centre) / rho
                rho = c.params[2]
                J[2 * r + 1, n], J[2 * r + 1, M + n] = X[2, n] / rho, X[3, n] / rho
            elif c.moving:  # relative velocity; g_t = -grad g . v_disc, d/dt of both rows
                rho, va, vb = c.params[2:]
                J[2 * r + 1, n], J[2 * r + 1, M + n] = (X[2, n] - va) / rho, (X[3, n] - vb) / rho
                dt = self._junction_time_jac(j)
                J[2 * r, self.iT:self.iT + self.n_time] = c.g_t(X[0, n], X[1, n], t) * dt
                # d/dt (grad g . (v - v_disc)) = -(v_disc . (v - v_disc)) / rho
                rate = -(va * (X[2, n] - va) + vb * (X[3, n] - vb)) / rho
                J[2 * r + 1, self.iT:self.iT + self.n_time] = rate * dt
        return J[:, self.free]

    # --- a fixed final time ----------------------------------------------------
    @property
    def n_time_rows(self):
        """1 if the problem fixes ``tf`` (the row ``sum h - tf = 0``), else 0."""
        return 0 if self.problem.tf is None else 1

    def time_values(self, z):
        """``sum h - tf`` for a fixed final time (after the touch rows), else empty."""
        if self.problem.tf is None:
            return np.zeros(0)
        return np.array([float(np.sum(self._durations(self.full(z)))) - self.problem.tf])

    def time_jac(self, z):
        J = np.zeros((self.n_time_rows, self.n_full))
        # free breaks: sum of the h_k; one interval: the tf variable itself
        J[:, self.iT:self.iT + self.n_time] = 1.0
        return J[:, self.free]

    def equalities(self, z):
        return np.concatenate([self.defects(z), self.touch_values(z), self.time_values(z)])

    def equalities_jac(self, z):
        return np.vstack([self.defects_jac(z), self.touch_jac(z), self.time_jac(z)])

    def inequalities(self, z):
        return np.concatenate([self.keepout(z), self._A_lin @ z - self._b_lin])

    def inequalities_jac(self, z):
        return np.vstack([self.keepout_jac(z), self._A_lin])

    @property
    def n_keepout(self):
        return int(sum(k.sum() for k in self._ko_keep))

    @property
    def n_equalities(self):
        return self.n_defects + 2 * len(self.touches) + self.n_time_rows

    @property
    def touch_rows(self):
        """The slice of the interior point rows (``g``, ``dg/dt`` per contact) in the equalities."""
        return slice(self.n_defects, self.n_defects + 2 * len(self.touches))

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

    # --- the same rows for a sparse NLP solver (CasADi) --------------------------
    def linear_map(self):
        """``(S, y0)``: the linear part of the rows, ``y = S z + y0``, as a sparse matrix.

        ``y`` stacks the full vector ``f`` (end nodes included), the
        differentiation rows ``D_k X`` of the defects (``J0 f``), the positions
        ``P X1``, ``P X2`` at every keep-out row and the linear rows
        ``A z - b``: every dense linear map of the transcription, so that each
        row of `nonlinear_rows` depends on a few entries of ``y`` only and its
        derivatives are cheap to form (`~pontryagin_cov.ocp.nlp`, IPOPT).
        """
        import scipy.sparse as sp

        M = self.M
        E = sp.csr_matrix((np.ones(self.n_free), (self.free, np.arange(self.n_free))),
                          shape=(self.n_full, self.n_free))
        P = sp.csr_matrix(self.P_keepout)
        pick = [sp.csr_matrix((np.ones(M), (np.arange(M), s * M + np.arange(M))),
                              shape=(M, self.n_full)) for s in (0, 1)]
        T = sp.vstack([sp.identity(self.n_full, format="csr"), sp.csr_matrix(self._J0),
                       P @ pick[0], P @ pick[1]], format="csr")
        S = sp.vstack([T @ E, sp.csr_matrix(self._A_lin)], format="csc")
        return S, np.concatenate([T @ self.template, -self._b_lin])

    def nonlinear_rows(self, y):
        """``(cost, equalities, inequalities)`` as CasADi expressions of ``y`` (`linear_map`).

        The rows of `cost`, `equalities` and `inequalities`, in the same order
        and with the same formulas, each on the few entries of ``y`` it needs:
        ``y = S z + y0`` gives them as functions of ``z``, and CasADi's
        automatic differentiation gives their exact sparse Jacobians and the
        Hessian of the Lagrangian. ``y``: a CasADi SX column. A moving disc's
        rows are written at their own times, linear in the durations
        (`row_time_jac`), so that their derivatives in ``h`` (or ``tf``) are exact.
        """
        import casadi as ca

        def take(v, idx):  # v[idx] as a column (CasADi indexes a 1 x 1 into a row)
            return ca.reshape(v[np.asarray(idx).tolist()], -1, 1)

        M, Nc, nf, R = self.M, self.n_ctrl, self.n_full, self.P_keepout.shape[0]
        f, Df = y[:nf], y[nf:nf + self.n_defects]
        p1, p2 = y[nf + self.n_defects:nf + self.n_defects + R], y[nf + self.n_defects + R:]
        p2, lin = p2[:R], p2[R:]
        h = (f[self.iT:self.iT + self.K] if self.free_breaks
             else ca.DM(self.fractions) * f[self.iT])
        U1, U2 = f[4 * M:4 * M + Nc], f[4 * M + Nc:4 * M + 2 * Nc]
        running = self.w + (1.0 - self.w) * (U1**2 + U2**2)
        cost = 0.5 * ca.sum1(take(h, self._cseg) * ca.DM(self._wq) * running)
        defects = Df - 0.5 * take(h, self._fseg) * take(f, self._fcol)
        X = [f[s * M:(s + 1) * M] for s in range(4)]
        times = f[self.iT:self.iT + self.n_time]
        touch = []
        for (j, c), n in zip(self.touches, self.touch_nodes.tolist()):
            t = ca.dot(ca.DM(self._junction_time_jac(j)), times) if c.moving else None
            g1, g2 = _grad_expr(c, X[0][n], X[1][n], t)
            # d/dt g along the path: grad g . v, relative to a moving disc's velocity
            v1, v2 = (X[2][n] - c.params[3], X[3][n] - c.params[4]) if c.moving else \
                (X[2][n], X[3][n])
            touch += [_g_expr(c, X[0][n], X[1][n], t), g1 * v1 + g2 * v2]
        time_row = [ca.sum1(h) - self.problem.tf] if self.problem.tf is not None else []
        t_rows = (ca.mtimes(ca.DM(self.row_time_jac()), times)
                  if any(c.moving for c in self.circles) else None)
        keepout = [_g_expr(c, take(p1, np.flatnonzero(k)), take(p2, np.flatnonzero(k)),
                           take(t_rows, np.flatnonzero(k)) if c.moving else None)
                   for c, k in zip(self.circles, self._ko_keep)]
        return (cost, ca.vertcat(defects, *touch, *time_row),
                ca.vertcat(*keepout, lin) if self.n_inequalities else ca.SX(0, 1))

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


def _centre_expr(c, t):
    """The centre of a (moving) circle ``c`` at the slice time ``t`` (a CasADi expression)."""
    if c.kind == "circle":
        return c.params[0], c.params[1]
    a, b, _, va, vb = c.params
    return a + va * t, b + vb * t


def _g_expr(c, x1, x2, t=None):
    """`Constraint.g` of ``c`` on CasADi expressions (the same formulas); ``t``: the slice
    time of each point, for a moving circle."""
    if c.kind in ("circle", "moving circle"):
        (a, b), rho = _centre_expr(c, t), c.params[2]
        return ((x1 - a) ** 2 + (x2 - b) ** 2 - rho**2) / (2 * rho)
    c._halfplane_only()
    n1, n2, cc = c.params
    return n1 * x1 + n2 * x2 - cc


def _grad_expr(c, x1, x2, t=None):
    """`Constraint.grad` of ``c`` on CasADi expressions."""
    if c.kind in ("circle", "moving circle"):
        (a, b), rho = _centre_expr(c, t), c.params[2]
        return (x1 - a) / rho, (x2 - b) / rho
    c._halfplane_only()
    return c.params[0], c.params[1]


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


def trajectory_of(tr, X, U, h, lam_segments=None):
    """The `Trajectory` of a transcription's solution (costates zero if not given).

    Parameters
    ----------
    tr : DirectTranscription
    X, U : ndarray, shape (4, M), (2, n_ctrl)
        States at the distinct nodes and controls at every node.
    h : ndarray, shape (K,)
        Segment durations.
    lam_segments : list of ndarray, shape (4, n_k), optional
        Costate estimates of each segment.
    """
    pieces, u_segs = [], []
    for k, q in enumerate(tr.rules):
        Xk, Uk = tr.segment(k, X, U)
        lam = np.zeros((4, q.n)) if lam_segments is None else lam_segments[k]
        pieces.append(_DirectPiece(q, Xk, lam))
        u_segs.append(Uk)
    return Trajectory(pieces, h, knots=[(q.x + 1.0) / 2.0 for q in tr.rules],
                      control=_DirectControl(tr.rules, u_segs, h))
