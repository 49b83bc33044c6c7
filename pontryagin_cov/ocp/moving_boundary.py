"""Boundary arcs and touch points on moving discs, in the BVP of `~pontryagin_cov.ocp.boundary`.

A disc moving at a constant velocity ``V = (va, vb)``, centre
``c(t) = (a + va t, b + vb t)``, is at rest in its own frame: there
``q = p - c(t)`` and ``z = v - V`` obey ``q' = z``, ``z' = u`` (``c'' = 0``),
the cost is unchanged, ``g = (|q|^2 - rho^2) / (2 rho)``, and the
Hamiltonians differ by a term of the costate only,
``H = H_disc(q, z, lam) + lam_p . V`` (``lam`` is the same in both frames:
``lam_p' = -dH/dp = -dH/dq``, ``lam_v' = -dH/dz``). So a boundary arc on the
moving disc is the static boundary arc of a circle centred at the origin
(`~pontryagin_cov.ocp.boundary.boundary_arc_equations` of ``(0, 0, rho)``),
with the arc's block holding the *relative* state ``(q, z)``: its equations
do not depend on time, and each arc still depends on its own duration only.
Derivation 7 (`~pontryagin_cov.ocp.moving.MovingConditions.boundary_arc_conditions`)
derives the same control and ``eta`` in the fixed frame.

The junctions take the time ``t_j = T_0 + ... + T_j`` from the durations
before them: the state is continuous in the fixed frame (``x = (q + c(t_j),
z + V)`` across the frame change), and ``g``, ``g'``, ``g''`` (total
derivatives) and their gradients in ``x`` are the static ones at the
relative state. The Hamiltonian jumps by the amounts the conditions give::

    touch:  H(t+) - H(t-) = -nu g_t
    entry:  H(t+) - H(t-) = -(pi0 g_t + pi1 g'_t)
    exit:   H(t+) - H(t-) = 0

with ``g_t = -grad_p g . V`` and ``g'_t = -grad_p g' . V``; on the arc
``dH/dt = dH/dt|explicit = eta u . V / rho``, which is ``d(lam_p . V)/dt``
(``lam_p' = eta u / rho`` there), and on a free arc ``H`` is constant.
"""

import numpy as np

from .problem import Constraint
from .results import Trajectory

__all__ = ["MovingArcFrames", "junction_rows"]

_ROWS = {"touch": 10, "entry": 11, "exit": 9}


def junction_rows(junction, d_lam, mult):
    """The rows of a junction after its state's continuity, in both boundary-arc BVPs.

    Used by `~pontryagin_cov.ocp.boundary.BoundaryArcBVP` and its moving-disc
    form: the costate's jump against its multipliers, and the constraint's
    conditions there (at an exit: ``eta = 0`` and no jump).

    Parameters
    ----------
    junction : tuple
        ``(kind, eq, y)``: ``'touch'``, ``'entry'`` or ``'exit'``; the
        constraint's equations (``eq(name, y)``); the state and costate where
        the rows are read (the left limit; relative to a moving disc, in its
        frame).
    d_lam : ndarray, shape (4,)
        ``lam(t+) - lam(t-)``.
    mult : ndarray
        The multipliers from the junction's own on (``nu``; ``pi0, pi1`` at an
        entry).

    Returns
    -------
    list of ndarray
    """
    kind, eq, y = junction
    if kind == "exit":
        return [d_lam, eq("eta", y)]
    jump = mult[0] * eq("grad_g", y)
    if kind == "entry":
        jump = jump + mult[1] * eq("grad_g1", y)
    rows = [d_lam - jump, eq("g", y), eq("g1", y)]
    if kind == "entry":
        rows.append(eq("g2_free", y))
    return rows


class MovingArcFrames:
    """What `~pontryagin_cov.ocp.boundary.MovingBoundaryArcBVP` adds to
    `~pontryagin_cov.ocp.boundary.BoundaryArcBVP` (a mixin, first in its bases):
    touch points and boundary arcs on moving discs.

    Parameters
    ----------
    problem : SliceProblem
    structure : list of tuple
        As in `~pontryagin_cov.ocp.boundary.BoundaryArcBVP`.

    Attributes
    ----------
    frames : list of int or None
        Per arc, the index of the moving disc in whose frame its block is held
        (a boundary arc on a moving disc), or None (the fixed frame).
    """

    arc_kinds_solved = ("circle", "moving circle")

    def __init__(self, problem, structure):
        super().__init__(problem, structure)
        self.frames = [index if kind == "boundary" and problem.constraints[index].moving
                       else None for kind, index in self.arc_kinds]

    def _constraint_eq(self, constraint):
        if not constraint.moving:
            return super()._constraint_eq(constraint)
        # the static circle's functions, of the circle at rest at the frame's origin
        return super()._constraint_eq(Constraint("circle", (0.0, 0.0,
                                                            float(constraint.params[2])),
                                                 constraint.name))

    # --- frames ------------------------------------------------------------
    def _shift(self, index, t):
        """``(c(t), V, 0, 0, 0, 0)`` of constraint ``index`` (zeros: None or at rest),
        shape ``(8,) + shape(t)``: the fixed-frame state minus the disc-frame one."""
        t = np.asarray(t, dtype=float)
        out = np.zeros((8,) + t.shape)
        if index is not None and self.problem.constraints[index].moving:
            a, b, _, va, vb = self.problem.constraints[index].params
            out[0], out[1], out[2], out[3] = a + va * t, b + vb * t, va, vb
        return out

    def _rate(self, index):
        """``d _shift / dt``, shape (8,)."""
        return self._shift(index, 1.0) - self._shift(index, 0.0)

    def _velocity(self, index):
        return np.asarray(self.problem.constraints[index].params[3:5], dtype=float)

    def _at(self, j, index, left, t):
        """Junction ``j``'s left limit in the frame of constraint ``index`` (at rest: fixed)."""
        if self.frames[j] == index:
            return left
        return left + self._shift(self.frames[j], t) - self._shift(index, t)

    # --- boundary conditions -------------------------------------------------
    def bc(self, ya, yb, p):
        n = self.n_arcs
        last = yb[8 * (n - 1): 8 * n]
        r = [ya[:4] - self.problem.x0, last[:4] - self.problem.xf,
             [self.num.final_time_condition(last, np.sum(p[:n]))]]
        for j, junction in enumerate(self.junctions):
            r.append(self._junction_rows(j, junction, yb[8 * j: 8 * j + 8],
                                         ya[8 * (j + 1): 8 * (j + 2)], p))
        return np.concatenate(r)

    def _junction_rows(self, j, junction, left, right, p):
        kind, index, k = junction
        n, eq = self.n_arcs, self.eqs[index]
        t = float(np.sum(p[: j + 1]))
        y = self._at(j, index, left, t)
        r = [(right[:4] + self._shift(self.frames[j + 1], t)[:4])
             - (left[:4] + self._shift(self.frames[j], t)[:4])]
        return np.concatenate(r + junction_rows((kind, eq, y), right[4:] - left[4:], p[n + k:]))

    def bc_jac(self, ya, yb, p):
        n = self.n_arcs
        dya, dyb, dp = self._end_jac(yb, p)
        row = 9
        for j, junction in enumerate(self.junctions):
            kind, index, k = junction
            size = _ROWS[kind]
            L, R = slice(8 * j, 8 * j + 8), slice(8 * (j + 1), 8 * (j + 2))
            rows = slice(row, row + size)
            dL, d_t, d_mult = self._junction_jac(j, junction, yb[L], p)
            dya[rows, R] = np.eye(size, 8)
            dyb[rows, L] = dL
            dp[rows, : j + 1] += d_t[:, None]
            if kind != "exit":
                dp[rows, n + k: n + k + d_mult.shape[1]] = d_mult
            row += size
        return dya, dyb, dp

    def _junction_jac(self, j, junction, left, p):
        """Junction ``j``'s rows' derivatives: in its left limit (size, 8), in its time
        (size,: every duration before it) and in its multipliers (size, 1 or 2)."""
        kind, index, k = junction
        n, eq, size = self.n_arcs, self.eqs[index], _ROWS[kind]
        t = float(np.sum(p[: j + 1]))
        y = self._at(j, index, left, t)
        D = np.zeros((size, 8))  # the rows' derivatives in y (the relative left limit)
        d_mult = np.zeros((size, 0))
        if kind == "exit":
            D[8] = eq("d_eta", y)
        else:
            Hj = p[n + k] * eq("hess_g", y).reshape(4, 4)
            cols = [-eq("grad_g", y)]
            if kind == "entry":
                Hj = Hj + p[n + k + 1] * eq("hess_g1", y).reshape(4, 4)
                cols.append(-eq("grad_g1", y))
                D[10] = eq("d_g2_free", y)
            D[4:8, :4] = -Hj
            D[8, :4] = eq("grad_g", y)
            D[9, :4] = eq("grad_g1", y)
            d_mult = np.zeros((size, len(cols)))
            d_mult[4:8] = np.array(cols).T
        dL = D - np.eye(size, 8)
        # y = left + shift(left frame, t) - shift(index, t); continuity across the frames
        dy_dt = (np.zeros(8) if self.frames[j] == index
                 else self._rate(self.frames[j]) - self._rate(index))
        d_t = D @ dy_dt
        d_t[:4] += self._rate(self.frames[j + 1])[:4] - self._rate(self.frames[j])[:4]
        return dL, d_t, d_mult

    # --- guess ----------------------------------------------------------------
    def _from_centre(self, index, t, pos):
        c = self.problem.constraints[index]
        if not c.moving:
            return super()._from_centre(index, t, pos)
        return pos - np.array(c.centre(t)), float(c.params[2])

    def _indirect_costate(self, seed, tf, index, t, y):
        """As `BoundaryArcBVP`'s, in the disc's frame: the block's relative state."""
        if not self.problem.constraints[index].moving:
            return super()._indirect_costate(seed, tf, index, t, y)
        rho = float(self.problem.constraints[index].params[2])
        y = y - self._shift(index, t)
        normal = y[:2] / np.hypot(y[0], y[1])
        y[:2] = rho * normal  # onto the circle
        y[2:4] -= normal * np.sum(normal * y[2:4], axis=0)  # tangent relative velocity
        eta, deta = self._eta_profile(seed, tf, index, t)
        y[4:6] += -deta * normal + eta * y[2:4] / rho
        y[6:8] += eta * normal
        return y

    # --- solution --------------------------------------------------------------
    def trajectory(self, res):
        """The stacked solution in the fixed frame, as a `Trajectory`."""
        n = self.n_arcs
        T = np.asarray(res.p[:n], dtype=float)
        starts = np.concatenate([[0.0], np.cumsum(T)[:-1]])

        def piece(i):
            s, frame = slice(8 * i, 8 * i + 8), self.frames[i]
            if frame is None:
                return lambda tau: res.sol(tau)[s]
            return lambda tau: res.sol(tau)[s] + self._shift(frame, starts[i]
                                                             + np.asarray(tau) * T[i])

        traj = Trajectory([piece(i) for i in range(n)], T, knots=[res.x] * n)
        traj.control = lambda t: self.control(traj, t)
        return traj

    def _on_arc(self, i, y, t):
        """``y`` at the times ``t`` of arc ``i`` relative to the disc it rides."""
        return y - self._shift(self.frames[i], t)

    def hamiltonian(self, traj, t):
        """``H(t)`` in the fixed frame: ``H_disc + lam_p . V`` on a moving disc's arc."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        H = super().hamiltonian(traj, t)
        y, idx = traj(t), traj.piece_index(t)
        for i, frame in enumerate(self.frames):
            if frame is not None:
                sel = idx == i
                H[sel] += self._velocity(frame) @ y[4:6, sel]
        return H

    def arc_H(self, i, y, t):
        frame = self.frames[i]
        if frame is None:
            return super().arc_H(i, y, t)
        rel = y - self._shift(frame, t)
        return float(self.eqs[frame]("H_b", rel[:, None])[0, 0] + self._velocity(frame) @ y[4:6])

    def eta(self, traj, k, n=2001):
        i = [j for j, a in enumerate(self.arc_kinds) if a[0] == "boundary"][k]
        tau = np.linspace(0.0, 1.0, n)
        y = traj.pieces[i](tau) - self._shift(self.frames[i], traj.starts[i]
                                               + tau * traj.durations[i])
        return self.eqs[self.arc_kinds[i][1]]("eta", y)[0]

    # --- the Hamiltonian's prediction -------------------------------------------
    def hamiltonian_jumps(self, res, traj):
        """``[(t_j, H(t_j+) - H(t_j-), predicted)]`` per junction (see the module's notes)."""
        mult = np.asarray(res.p[self.n_arcs:], dtype=float)
        out = []
        for j, (kind, index, k) in enumerate(self.junctions):
            t = float(traj.junctions[j])
            left, right = traj.limits(j)
            actual = self.arc_H(j + 1, right, t) - self.arc_H(j, left, t)
            predicted = 0.0
            c = self.problem.constraints[index]
            if c.moving and kind != "exit":
                y = left - self._shift(index, t)
                V = self._velocity(index)
                g_t = -self.eqs[index]("grad_g", y)[:2] @ V
                predicted = -mult[k] * g_t
                if kind == "entry":
                    predicted -= mult[k + 1] * (-self.eqs[index]("grad_g1", y)[:2] @ V)
            out.append((t, float(actual), float(predicted)))
        return out

    def hamiltonian_reference(self, res, traj):
        """``H(t) - H(tf)`` the conditions predict: the junctions' jumps after ``t``, and on
        each moving disc's arc after ``t`` the integral of ``dH/dt|explicit``, which is
        ``lam_p . V`` from ``max(t, t1)`` to its exit ``t2`` (the costate equation there)."""
        jumps = self.hamiltonian_jumps(res, traj)
        times = np.array([j[0] for j in jumps])
        predicted = np.array([j[2] for j in jumps])
        rides = [(i, traj.starts[i], traj.starts[i] + traj.durations[i], frame)
                 for i, frame in enumerate(self.frames) if frame is not None]

        def reference(t):
            t = np.atleast_1d(np.asarray(t, dtype=float))
            out = -np.sum(predicted[None, :] * (times[None, :] > t[:, None]), axis=1)
            for i, t1, t2, frame in rides:
                V = self._velocity(frame)
                end = V @ traj.pieces[i](np.array([1.0]))[4:6, 0]
                after = t < t2
                out[after] -= end - V @ traj(np.maximum(t[after], t1))[4:6]
            return out

        return reference
