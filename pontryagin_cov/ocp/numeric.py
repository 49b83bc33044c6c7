"""The necessary conditions of one slice as numbers: the functions `solve_bvp` calls.

`NumericConditions` holds the lambdified conditions of
`~pontryagin_cov.ocp.conditions.NecessaryConditions` for one problem and
penalty weight, in the shapes `scipy.integrate.solve_bvp` takes; `optimal_control`
is the control law ``u* = -lam[2:4] / (2 (1 - w))`` that every solver and view
of a solution uses (the one place it is written).
"""

import numpy as np

__all__ = ["NumericConditions", "optimal_control"]


def optimal_control(y, w):
    """The optimal control ``u* = -lam[2:4] / (2 (1 - w))`` (from ``dH/du = 0``).

    Parameters
    ----------
    y : ndarray, shape (8, m)
        Stacked state and costate ``(x, lam)``.
    w : float
        Time weight of the running cost.

    Returns
    -------
    ndarray, shape (2, m)
    """
    return -np.asarray(y)[6:8] / (2.0 * (1.0 - w))


class NumericConditions:
    """The lambdified conditions of one problem, in the shapes `solve_bvp` takes.

    ``y`` is the stacked state-costate, shape (8, m); ``p = [tf]``. Built by
    `NecessaryConditions.numeric`. The last boundary condition is the
    free-final-time condition ``H(tf) = 0``, or ``p[0] = tf`` where the
    problem fixes ``tf`` (`final_time_condition`).

    Parameters
    ----------
    nc : NecessaryConditions
        The derivation whose lambdified functions are used.
    problem : SliceProblem
    mu : float
        Penalty weight (0: the exact, unpenalised conditions).
    """

    #: Constraint kinds a subclass adds its own terms of (`~pontryagin_cov.ocp.moving`).
    handled_kinds = ()

    def __init__(self, nc, problem, mu):
        self.problem = problem
        self.w = problem.w
        self.mu = float(mu)
        self.A = np.array(nc._A(problem.w), dtype=float)
        self._nc = nc
        self._groups = []
        unknown = sorted({c.kind for c in problem.constraints} - set(nc.constraint_kinds)
                         - set(self.handled_kinds))
        if unknown and self.mu:
            # a penalty that left a constraint out would solve another problem
            raise NotImplementedError(f"no penalty term of the constraint kind(s) {unknown}")
        for kind in nc.constraint_kinds:
            cons = [c for c in problem.constraints if c.kind == kind]
            if cons:
                params = np.array([c.params for c in cons], dtype=float).T[:, :, None]
                self._groups.append((nc._terms[kind], tuple(params)))

    def _sum(self, name, x1, x2, shape):
        out = np.zeros(shape)
        if self.mu == 0.0:
            return out
        for fns, params in self._groups:
            val = np.asarray(fns[name](x1[None, :], x2[None, :], params, self.mu))
            # val has shape shape[:-1] + (k, m) after broadcasting: sum over k.
            out += np.broadcast_to(val, shape[:-1] + (params[0].shape[0], x1.size)).sum(axis=-2)
        return out

    def F(self, y):
        """Physical-time right-hand side ``(x', lam')``, shape (8, m)."""
        out = self.A @ y
        if self.mu:
            out[4:6] += self._sum("rhs", y[0], y[1], (2, 1, y.shape[1]))[:, 0, :]
        return out

    def dF(self, y):
        """Jacobian ``dF/dy``, shape (8, 8, m)."""
        m = y.shape[1]
        out = np.repeat(self.A[:, :, None], m, axis=2)
        if self.mu:
            out[4:6, 0:2] += self._sum("jac", y[0], y[1], (2, 2, m))
        return out

    def fun(self, tau, y, p):
        return p[0] * self.F(y)

    def fun_jac(self, tau, y, p):
        return p[0] * self.dF(y), self.F(y)[:, None, :]

    def H(self, y):
        """Hamiltonian with ``u = u*``, shape (m,)."""
        y = np.atleast_2d(y)
        out = np.asarray(self._nc._H0(y, self.w), dtype=float) * np.ones(y.shape[1])
        if self.mu:
            out = out + self._sum("H", y[0], y[1], (y.shape[1],))
        return out

    def grad_H(self, y):
        """``dH/dy`` at one point ``y`` (shape (8,)), shape (8,)."""
        y = np.asarray(y, dtype=float)
        out = np.asarray(self._nc._grad_H0(y, self.w), dtype=float).ravel()
        if self.mu:
            x1, x2 = np.array([y[0]]), np.array([y[1]])
            out[:2] += self._sum("grad_H", x1, x2, (1, 2, 1))[0, :, 0]
        return out

    def control(self, y):
        """Optimal control ``u* = -lam[2:4] / (2 (1 - w))``, shape (2, m)."""
        return optimal_control(y, self.w)

    def final_time_condition(self, y_end, duration):
        """The last boundary condition: ``H(tf) = 0`` (free tf) or ``duration - tf`` (fixed).

        Parameters
        ----------
        y_end : ndarray, shape (8,)
            ``y`` at the final time.
        duration : float
            The total duration of the trajectory (``p[0]``, or the sum of the
            arc durations of a stacked problem).

        Returns
        -------
        float
        """
        if self.problem.tf is None:
            return float(self.H(y_end[:, None])[0])
        return float(duration) - self.problem.tf

    def final_time_jac(self, y_end, duration=None):
        """``(d/dy_end, d/dduration)`` of `final_time_condition`: ``(grad H, 0)`` or ``(0, 1)``.

        Parameters
        ----------
        y_end : ndarray, shape (8,)
            ``y`` at the final time.
        duration : float, optional
            The final time (where ``H`` depends on it: moving discs).

        Returns
        -------
        (ndarray, shape (8,), float)
        """
        if self.problem.tf is None:
            return self.grad_H(y_end), 0.0
        return np.zeros(8), 1.0

    def bc(self, ya, yb, p):
        x0, xf = self.problem.x0, self.problem.xf
        return np.concatenate([ya[:4] - x0, yb[:4] - xf, [self.final_time_condition(yb, p[0])]])

    def bc_jac(self, ya, yb, p):
        dya = np.zeros((9, 8))
        dyb = np.zeros((9, 8))
        dp = np.zeros((9, 1))
        dya[:4, :4] = np.eye(4)
        dyb[4:8, :4] = np.eye(4)
        dyb[8], dp[8, 0] = self.final_time_jac(yb, p[0])
        return dya, dyb, dp
