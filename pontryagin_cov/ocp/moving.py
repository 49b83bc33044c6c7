"""Necessary conditions of a slice with a time-dependent constraint: moving discs.

A disc whose centre moves, ``c(t) = (a + va t, b + vb t)`` in the slice's
time ``t`` (`~pontryagin_cov.ocp.problem.Constraint`, kind ``'moving circle'``),
is the state constraint

.. math::

    g(x, t) = \\frac{|p - c(t)|^2 - \\rho^2}{2 \\rho} \\ge 0, \\qquad p = (x_1, x_2),

scaled by ``1 / (2 rho)`` as the static circle is, so that ``g`` is the signed
distance to first order and multipliers of different constraints compare.
The derivation is the static one of
`~pontryagin_cov.ocp.conditions.NecessaryConditions`, line by line, with a
generic ``g(x1, x2, t)``::

    H        = L + lam . f + mu P(g(x1, x2, t))
    u*       = solve(dH/du = 0, u)                 (as before)
    x'       =  dH/dlam,   lam' = -dH/dx
    dH/dt    = dH/dt|explicit = mu P'(g) dg/dt|explicit     (no longer 0)
    H(tf)    = 0                                    (free tf: still transversality)

and at a touch point ``t1`` of ``g >= 0`` (an interior point constraint
``N = g(x(t1), t1) = 0`` with multiplier ``nu``; Bryson and Ho, sec. 3.5 and
3.11), in the package's sign of ``nu >= 0``::

    lam(t1+) = lam(t1-) + nu grad_x g,     H(t1+) = H(t1-) - nu dg/dt|explicit,

which is Bryson and Ho's ``lam(t1+) = lam(t1-) - nu' grad_x g``,
``H(t1+) = H(t1-) + nu' dg/dt`` with ``nu' = -nu``. The Hamiltonian jumps.
With the costate jump, the jump of ``H`` is also ``nu grad_x g . v``; equating
the two gives ``nu dg/dt|total = 0``: the path touches the disc with a
velocity tangent to it *relative to the disc*.

`moving_conditions` builds the derivation once per process; its numeric
functions serve the penalty formulation (`MovingNumericConditions`) and the
junctions of the exact multi-arc problem (`junction_functions`).
"""

import functools

import numpy as np
import sympy as sp

from .conditions import (arc_adjoining, junction_symbols, necessary_conditions, penalty,
                         penalty_d1, penalty_d2)
from .numeric import NumericConditions

__all__ = ["MovingConditions", "moving_conditions", "MovingNumericConditions",
           "numeric_conditions"]

_MODULES = [{"Penalty": penalty, "PenaltyD1": penalty_d1, "PenaltyD2": penalty_d2}, "numpy"]


class MovingConditions:
    """The necessary conditions with a time-dependent constraint ``g(x1, x2, t)``.

    Build it through `moving_conditions` (one instance per process). The
    symbols are those of `~pontryagin_cov.ocp.conditions.NecessaryConditions`
    (``x``, ``lam``, ``u``, ``w``, ``mu``, ``nu``), plus the time ``t``.

    Attributes
    ----------
    t : Symbol
        The slice's time.
    hamiltonian : Expr
        ``H(x, u, lam, t)`` with the penalty term ``mu P(g(x1, x2, t))``.
    optimal_hamiltonian : Expr
        ``H`` at ``u = u*``.
    state_equations, costate_equations : Matrix
        ``x' = dH/dlam`` and ``lam' = -dH/dx`` at ``u = u*``.
    hamiltonian_rate : Equality
        ``dH/dt = dH/dt|explicit``, derived along an extremal.
    free_time_condition : Equality
        ``H(tf) = 0``.
    circle : Expr
        ``g`` of a moving circle, parameters ``a, b, rho, va, vb``.
    circle_params : tuple of Symbol
        ``(a, b, rho, va, vb)``.
    junction_conditions : dict
        ``'state'``, ``'constraint'``, ``'costate'``, ``'hamiltonian'``,
        ``'tangency'`` (derived from the two jumps), ``'multiplier_sign'``.
    """

    def __init__(self):
        nc = necessary_conditions()
        self.x, self.lam, self.u = nc.x, nc.lam, nc.u
        self.w, self.mu, self.nu, self.tf = nc.w, nc.mu, nc.nu, nc.tf
        self.t = sp.Symbol("t", real=True)
        self.g = sp.Function("g")
        self.control_law = nc.control_law
        self._extremal(nc)
        self._circle()
        self._junction_conditions()
        self._lambdify()

    def _extremal(self, nc):
        """``H``, the extremal's equations, ``dH/dt`` derived and ``H(tf) = 0``."""
        x1, x2 = self.x[:2]
        g = self.g(x1, x2, self.t)
        lam = sp.Matrix(self.lam)
        H = nc.running_cost + (lam.T * nc.dynamics)[0] + self.mu * nc.P(g)
        self.hamiltonian = H
        self.state_equations = sp.Matrix([H.diff(li) for li in self.lam]).subs(self.control_law)
        self.costate_equations = sp.Matrix([-H.diff(xi) for xi in self.x]).subs(self.control_law)
        x3, x4 = self.x[2:]
        l1, l2, l3, l4 = self.lam
        w = self.w
        H_star = w + l1 * x3 + l2 * x4 - (l3**2 + l4**2) / (4 * (1 - w)) + self.mu * nc.P(g)
        if sp.simplify(H.subs(self.control_law) - H_star) != 0:
            raise RuntimeError("optimal Hamiltonian does not match H(u*)")
        self.optimal_hamiltonian = H_star
        # dH/dt along an extremal: the chain rule with x' = H_lam, lam' = -H_x
        # (H_u = 0 at u*): everything but the explicit dependence on t cancels.
        H_star = self.optimal_hamiltonian
        total = sp.diff(H_star, self.t) + sum(
            H_star.diff(xi) * xd + H_star.diff(li) * ld for xi, li, xd, ld in
            zip(self.x, self.lam, self.state_equations, self.costate_equations))
        explicit = sp.diff(H_star, self.t)
        if sp.simplify(total - explicit) != 0:
            raise RuntimeError("dH/dt along an extremal must equal its explicit part")
        if sp.simplify(explicit) == 0:
            raise RuntimeError("a time-dependent constraint must make H depend on t")
        self.hamiltonian_rate = sp.Eq(sp.Symbol("dH/dt"), explicit)
        self.free_time_condition = sp.Eq(H_star, 0)

    def _circle(self):
        """The moving circle's ``g``, centre ``(a + va t, b + vb t)``."""
        x1, x2 = self.x[:2]
        a, b, rho, va, vb = self.circle_params = sp.symbols("a b rho v_a v_b", real=True)
        self.centre = (a + va * self.t, b + vb * self.t)
        self.circle = ((x1 - self.centre[0]) ** 2 + (x2 - self.centre[1]) ** 2 - rho**2) / (2 * rho)

    def _junction_conditions(self):
        """The touch-point conditions, the tangency derived from the two jumps of ``H``."""
        x1, x2, x3, x4 = self.x
        g = self.g(x1, x2, self.t)
        grad_g = sp.Matrix([g.diff(xi) for xi in self.x])
        g_t = g.diff(self.t)
        lam_minus = sp.Matrix([sp.Symbol(f"lambda{i}^-", real=True) for i in range(1, 5)])
        lam_plus = lam_minus + self.nu * grad_g
        H_exact = self.optimal_hamiltonian.subs(self.mu, 0)
        H_of = lambda lm: H_exact.subs(dict(zip(self.lam, lm)))  # noqa: E731
        # H(t1+) - H(t1-) from the costate jump, set equal to -nu g_t (the jump of H)
        jump_from_costate = sp.expand(H_of(lam_plus) - H_of(lam_minus))
        tangency = sp.factor(jump_from_costate + self.nu * g_t)
        expected = self.nu * (grad_g[0] * x3 + grad_g[1] * x4 + g_t)
        if sp.simplify(tangency - expected) != 0:
            raise RuntimeError("the two jumps of H must give nu dg/dt = 0")
        Hp, Hm = sp.Symbol("H(t_1^+)"), sp.Symbol("H(t_1^-)")
        self.hamiltonian_jump = -self.nu * g_t
        self.junction_conditions = {
            "state": sp.Eq(sp.Function("x")(sp.Symbol("t_1^+")),
                           sp.Function("x")(sp.Symbol("t_1^-"))),
            "constraint": sp.Eq(g, 0),
            "costate": sp.Eq(sp.Matrix([sp.Symbol(f"lambda{i}^+", real=True)
                                        for i in range(1, 5)]), lam_plus),
            "hamiltonian": sp.Eq(Hp, Hm - self.nu * g_t),
            "tangency": sp.Eq(grad_g[0] * x3 + grad_g[1] * x4 + g_t, 0),
            "multiplier_sign": sp.GreaterThan(self.nu, 0, evaluate=False),
        }

    def concrete(self, expr):
        """``expr`` with the generic ``g(x1, x2, t)`` replaced by the moving circle's."""
        x1, x2 = self.x[:2]
        return expr.subs(self.g(x1, x2, self.t), self.circle).doit()

    @functools.cached_property
    def boundary_arc_conditions(self):
        """A boundary arc on a moving circle: ``g = g' = g'' = 0``, its control and multiplier.

        Indirect adjoining as for a disc at rest (Bryson and Ho, sec. 3.11),
        with ``g' = dg/dt`` and ``g'' = d2g/dt2`` the total derivatives (the
        disc's motion included): ``H_b = L + lam . f - eta g''``. The control
        and ``eta`` follow from ``dH_b/du = 0`` and ``g'' = 0``; at the entry
        the costate jumps along ``grad g`` and ``grad g'`` (``pi0``, ``pi1``)
        and ``H`` by ``-(pi0 g_t + pi1 g'_t)``; at the exit both are
        continuous. Derived on first access (the package solves the arc in
        the disc's frame: `~pontryagin_cov.ocp.boundary.MovingBoundaryArcBVP`). Printed in
        the disc's frame: ``xi = p - c(t)`` and ``zeta = v - (va, vb)``, the
        position and velocity relative to the disc, in which the arc is the
        static one.
        """
        f = sp.Matrix([self.x[2], self.x[3], self.u[0], self.u[1]])
        g = self.circle
        L = self.w + (1 - self.w) * (self.u[0] ** 2 + self.u[1] ** 2)
        H = L + (sp.Matrix(self.lam).T * f)[0]
        g1, g2, eta, _, u_arc, eta_value = arc_adjoining(g, self.x, f, H, self.u, t=self.t)
        pi0, pi1, lam_minus, lam_plus = junction_symbols()
        grad = lambda e: sp.Matrix([e.diff(xi) for xi in self.x])  # noqa: E731
        Hp, Hm = sp.Symbol("H(t_1^+)"), sp.Symbol("H(t_1^-)")
        a, b, rho, va, vb = self.circle_params
        xi1, xi2, z1, z2 = sp.symbols("xi1 xi2 zeta1 zeta2", real=True)
        frame = {self.x[0]: xi1 + a + va * self.t, self.x[1]: xi2 + b + vb * self.t,
                 self.x[2]: z1 + va, self.x[3]: z2 + vb}
        rel = lambda e: sp.simplify(sp.expand(e.subs(frame)))  # noqa: E731
        # derivatives first, in the fixed frame; then printed in the disc's
        g_t, g1_t = rel(g.diff(self.t)), rel(g1.diff(self.t))
        grad_g, grad_g1 = grad(g).applyfunc(rel), grad(g1).applyfunc(rel)
        g1, g2 = rel(g1), rel(g2)
        u_arc = {k: rel(v) for k, v in u_arc.items()}
        eta_value = rel(eta_value)
        return {
            "g'": sp.Eq(sp.Symbol("g'"), g1), "g''": sp.Eq(sp.Symbol("g''"), g2),
            "on the arc": [sp.Eq(sp.Symbol("g"), 0), sp.Eq(sp.Symbol("g'"), 0),
                           sp.Eq(sp.Symbol("g''"), 0)],
            "control": [sp.Eq(k, v) for k, v in u_arc.items()],
            "multiplier": sp.Eq(eta, eta_value),
            "entry": [sp.Eq(lam_plus, lam_minus + pi0 * grad_g + pi1 * grad_g1),
                      sp.Eq(Hp, Hm - pi0 * g_t - pi1 * g1_t)],
            "exit": [sp.Eq(lam_plus, lam_minus), sp.Eq(Hp, Hm)],
            "multiplier_sign": sp.GreaterThan(eta, 0, evaluate=False),
        }

    def _lambdify(self):
        """Numeric functions of the moving circle: penalty terms and junction derivatives."""
        x1, x2, t, mu = self.x[0], self.x[1], self.t, self.mu
        params = self.circle_params
        g = self.circle
        term = self.concrete(sp.Matrix(self.costate_equations[:2]) - sp.Matrix(
            self.costate_equations[:2]).subs(mu, 0))
        H_term = self.concrete(self.optimal_hamiltonian - self.optimal_hamiltonian.subs(mu, 0))
        pen = [x1, x2, t, params, mu]
        lam = lambda args, e: sp.lambdify(args, e, modules=_MODULES, cse=True)  # noqa: E731
        self._penalty = {
            "rhs": lam(pen, term), "jac": lam(pen, term.jacobian([x1, x2])),
            "rhs_t": lam(pen, term.diff(t)), "H": lam(pen, H_term),
            "grad_H": lam(pen, sp.Matrix([H_term]).jacobian([x1, x2])),
            "H_t": lam(pen, H_term.diff(t)),
        }
        pos = [x1, x2, t, params]
        grad_g = sp.Matrix([g]).jacobian([x1, x2])
        self._junction = {
            "g": lam(pos, g), "grad_g": lam(pos, grad_g), "hess_g": lam(pos, sp.hessian(g, [x1, x2])),
            "g_t": lam(pos, g.diff(t)), "grad_g_t": lam(pos, grad_g.diff(t)),
            "g_tt": lam(pos, g.diff(t, 2)),
        }

    def junction_functions(self, constraint):
        """``(g, grad g, hess g, g_t, d(grad g)/dt, g_tt)`` of a moving circle at
        ``(x1, x2, t)``: a float, shape (2,), (2, 2), a float, shape (2,), a float.

        Parameters
        ----------
        constraint : Constraint
            Of kind ``'moving circle'``.
        """
        if not constraint.moving:
            raise ValueError(f"{constraint.name} is no moving circle.")
        params = tuple(float(v) for v in constraint.params)
        f = self._junction
        return (lambda x1, x2, t: float(f["g"](x1, x2, t, params)),
                lambda x1, x2, t: np.asarray(f["grad_g"](x1, x2, t, params), dtype=float).ravel(),
                lambda x1, x2, t: np.asarray(f["hess_g"](x1, x2, t, params), dtype=float)
                * np.ones((2, 2)),
                lambda x1, x2, t: float(f["g_t"](x1, x2, t, params)),
                lambda x1, x2, t: np.asarray(f["grad_g_t"](x1, x2, t, params),
                                             dtype=float).ravel() * np.ones(2),
                lambda x1, x2, t: float(f["g_tt"](x1, x2, t, params)))

    def equations(self, fixed_tf=False):
        """The conditions as an ordered dict of name -> SymPy object (or list, with reasons).

        Parameters
        ----------
        fixed_tf : bool
            ``'fixed final time'`` (``tf = T``: no condition on H) in place of
            ``'free final time'`` (``H(tf) = 0``).
        """
        rate = ("H depends on t explicitly, through g(x1, x2, t): along an extremal "
                "dH/dt equals its explicit part (derived), so H is not constant")
        if fixed_tf:
            final = ["fixed final time", [sp.Eq(sp.Symbol("t_f"), sp.Symbol("T")),
                     "fixed tf: no transversality condition; H varies at the rate above"]]
        else:
            final = ["free final time", [self.free_time_condition,
                     "free tf: transversality, H(tf) = 0 (g depends on t, but no terminal "
                     "condition does): at tf only, H is not 0 all along"]]
        return {
            "Hamiltonian": sp.Eq(sp.Symbol("H"), self.hamiltonian),
            "moving circle": sp.Eq(sp.Function("g")(*self.x[:2], self.t), self.circle),
            "control law": [sp.Eq(k, v) for k, v in self.control_law.items()],
            "state equations": sp.Eq(sp.Matrix([sp.Symbol(f"\\dot{{x}}_{i + 1}")
                                                for i in range(4)]), self.state_equations),
            "costate equations": sp.Eq(sp.Matrix([sp.Symbol(f"\\dot{{\\lambda}}_{i + 1}")
                                                  for i in range(4)]), self.costate_equations),
            "dH/dt": [self.hamiltonian_rate, rate],
            final[0]: final[1],
            "touch-point junction": list(self.junction_conditions.values()),
            "boundary arc (moving circle)": [v for row in self.boundary_arc_conditions.values()
                                             for v in (row if isinstance(row, list) else [row])],
        }


@functools.lru_cache(maxsize=1)
def moving_conditions():
    """The process-wide `MovingConditions`, derived on first call."""
    return MovingConditions()


class MovingNumericConditions(NumericConditions):
    """`NumericConditions` of a slice with moving discs: the time enters the penalty terms.

    On the scaled time ``tau = t / tf`` of the single-arc BVP, ``t = tau p[0]``:
    ``dy/dtau = p[0] F(y, tau p[0])``, whose derivative in ``p[0]`` has the
    term ``p[0] tau dF/dt``; ``H(tf) = 0`` depends on ``p[0]`` through ``t = tf``.
    With ``mu = 0`` the functions are those of the static slice.

    Parameters
    ----------
    nc : NecessaryConditions
    problem : SliceProblem
    mu : float
        Penalty weight.
    """

    handled_kinds = ("moving circle",)

    def __init__(self, nc, problem, mu):
        super().__init__(nc, problem, mu)
        moving = [c for c in problem.constraints if c.moving]
        self._mc = moving_conditions()
        self._mparams = tuple(np.array([c.params for c in moving], dtype=float).T[:, :, None])

    def _msum(self, name, y, t, shape):
        """A moving term summed over the moving discs at ``(x1, x2, t)``, shape ``shape``."""
        if self.mu == 0.0:
            return np.zeros(shape)
        t = np.broadcast_to(np.asarray(t, dtype=float), y[0].shape)
        val = np.asarray(self._mc._penalty[name](y[0][None, :], y[1][None, :], t[None, :],
                                                 self._mparams, self.mu))
        k = self._mparams[0].shape[0]
        return np.broadcast_to(val, shape[:-1] + (k, y.shape[1])).sum(axis=-2)

    def F(self, y, t=None):
        """Physical-time right-hand side at slice times ``t``, shape (8, m)."""
        out = super().F(y)
        if self.mu:
            out[4:6] += self._msum("rhs", y, self._time(t), (2, 1, y.shape[1]))[:, 0, :]
        return out

    def dF(self, y, t=None):
        """Jacobian ``dF/dy``, shape (8, 8, m)."""
        out = super().dF(y)
        if self.mu:
            out[4:6, 0:2] += self._msum("jac", y, self._time(t), (2, 2, y.shape[1]))
        return out

    def _time(self, t):
        if t is None:
            raise ValueError("`t` is required: the slice has a moving disc.")
        return t

    def fun(self, tau, y, p):
        return p[0] * self.F(y, tau * p[0])

    def fun_jac(self, tau, y, p):
        t = tau * p[0]
        F = self.F(y, t)
        if self.mu:
            F_t = np.zeros_like(F)
            F_t[4:6] = self._msum("rhs_t", y, t, (2, 1, y.shape[1]))[:, 0, :]
            F = F + p[0] * tau * F_t
        return p[0] * self.dF(y, t), F[:, None, :]

    def H(self, y, t=None):
        """Hamiltonian with ``u = u*`` at slice times ``t``, shape (m,)."""
        y = np.atleast_2d(y)
        out = super().H(y)
        if self.mu:
            out = out + self._msum("H", y, self._time(t), (y.shape[1],))
        return out

    def H_t(self, y, t):
        """The explicit rate ``dH/dt|explicit`` at slice times ``t``, shape (m,)."""
        y = np.atleast_2d(y)
        return self._msum("H_t", y, t, (y.shape[1],))

    def final_time_condition(self, y_end, duration):
        if self.problem.tf is None:
            return float(self.H(y_end[:, None], np.array([duration]))[0])
        return float(duration) - self.problem.tf

    def final_time_jac(self, y_end, duration=None):
        if self.problem.tf is not None:
            return np.zeros(8), 1.0
        out = super().grad_H(y_end)
        if self.mu:
            y = np.asarray(y_end, dtype=float)[:, None]
            out[:2] += self._msum("grad_H", y, np.array([duration]), (1, 2, 1))[0, :, 0]
        return out, float(self.H_t(np.asarray(y_end, dtype=float)[:, None],
                                   np.array([duration]))[0])


def numeric_conditions(problem, mu=0.0):
    """The numeric conditions of any slice at penalty weight ``mu``: those of
    `NecessaryConditions.numeric`, or `MovingNumericConditions` with a moving disc.

    Parameters
    ----------
    problem : SliceProblem
    mu : float
        Penalty weight.

    Returns
    -------
    NumericConditions
    """
    nc = necessary_conditions()
    if problem.moving:
        return MovingNumericConditions(nc, problem, mu)
    return nc.numeric(problem, mu)


#: Intervals of the quadrature of `penalty_hamiltonian`'s reference (4 Gauss nodes each).
RATE_INTERVALS = 4000
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)


def penalty_hamiltonian(num, trajectory):
    """``(H_of_t, H_reference)`` of a penalty solution with moving discs, for the verdict.

    ``H`` is not constant: ``dH/dt = dH/dt|explicit`` along the extremal, so
    the conditions predict ``H(t) - H(tf) = -int_t^tf dH/dt|explicit ds``,
    integrated by Gauss-Legendre quadrature (4 nodes on each of
    `RATE_INTERVALS` intervals, and on the part interval up to ``t``).

    Parameters
    ----------
    num : MovingNumericConditions
        The penalty problem solved.
    trajectory : Trajectory
        Its solution, in physical time.

    Returns
    -------
    H_of_t, H_reference : callable
        ``H`` and the predicted ``H(t) - H(tf)`` at the times ``t``, shape (m,).
    """
    tf = float(trajectory.tf)
    edges = np.linspace(0.0, tf, RATE_INTERVALS + 1)

    def integral(a, b):  # int_a^b dH/dt|explicit, a and b of one shape (m,)
        s = (a[:, None] + (b - a)[:, None] * (_GL_X[None, :] + 1.0) / 2.0).ravel()
        rate = num.H_t(trajectory(s), s).reshape(a.size, _GL_X.size)
        return (b - a) / 2.0 * (rate @ _GL_W)

    cum = np.concatenate([[0.0], np.cumsum(integral(edges[:-1], edges[1:]))])

    def reference(t):
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, tf)
        k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, RATE_INTERVALS - 1)
        upto = cum[k] + integral(edges[k], t)
        return upto - cum[-1]

    return (lambda t: num.H(trajectory(np.atleast_1d(t)), np.atleast_1d(t))), reference
