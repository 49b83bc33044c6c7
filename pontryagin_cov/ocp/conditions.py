"""Necessary conditions of a slice, derived once by SymPy and lambdified.

The derivation follows Pontryagin's principle line by line, as a reader of a
textbook would write it::

    H         = L + lam . f + mu * sum_i P(g_i(x1, x2))
    u*        = solve(dH/du = 0, u)          (d2H/du2 = 2 (1 - w) I > 0)
    x'        =  dH/dlam
    lam'      = -dH/dx
    H(tf)     = 0                             (free tf: transversality)
    dH/dt     = dH/dt|explicit = 0            (H autonomous: H constant)

With a fixed final time (``SliceProblem(..., tf=T)``) there is no
transversality condition on ``H``: the condition ``H(tf) = 0`` is replaced by
``tf = T``, and ``H`` is constant at a value the solution fixes
(`NecessaryConditions.final_time_condition`).

with ``L = w + (1 - w)(u1^2 + u2^2)`` and an exterior penalty ``P(g)`` of each
state constraint ``g_i >= 0``. The constraint term is derived once for a
generic constraint ``g(x1, x2)``; the numeric functions sum it over any number
of constraints, vectorised, so one derivation serves every slice.

Time is scaled to ``tau = t / tf`` on ``[0, 1]``: ``dy/dtau = tf * F(y)``, with
``tf`` the unknown parameter of `scipy.integrate.solve_bvp`.

The junction conditions of an exact constrained extremal (a touch point of the
constraint ``g >= 0`` at a free time ``t1``) are stated here too, for display
(`equations`, the derivation documents)::

    x(t1+)   = x(t1-),      g(x(t1)) = 0,
    lam(t1+) = lam(t1-) + nu * dg/dx,   nu >= 0,
    H(t1+)   = H(t1-),   which with the jump is  nu * dg/dt(t1) = 0.

The boundary conditions that `solve_bvp` solves at a junction are written
numerically in `~pontryagin_cov.ocp.multiarc.MultiArcBVP.bc` (with ``g``,
``grad g`` and ``hess g`` lambdified from here by `constraint_functions`).
"""

import functools
import time

import numpy as np
import sympy as sp

from .numeric import NumericConditions

__all__ = ["NecessaryConditions", "necessary_conditions", "penalty", "penalty_d1", "penalty_d2"]


# The exterior penalty P(g) = max(0, -g)^3: zero where the constraint holds,
# twice continuously differentiable (C2), as Newton's method on the costate
# equations needs P' and P'' to be continuous.
def penalty(g):
    """``P(g) = max(0, -g)^3``.

    Parameters
    ----------
    g : ndarray
        Constraint values (``g >= 0`` feasible).
    """
    return np.maximum(-g, 0.0) ** 3


def penalty_d1(g):
    """``P'(g) = -3 max(0, -g)^2``.

    Parameters
    ----------
    g : ndarray
        Constraint values (``g >= 0`` feasible).
    """
    return -3.0 * np.maximum(-g, 0.0) ** 2


def penalty_d2(g):
    """``P''(g) = 6 max(0, -g)``.

    Parameters
    ----------
    g : ndarray
        Constraint values (``g >= 0`` feasible).
    """
    return 6.0 * np.maximum(-g, 0.0)


class _PenaltyFunction(sp.Function):
    """Base of the symbolic penalty P and its derivatives, printed as P, P', P''."""

    _symbol = "P"

    def _latex(self, printer):
        return f"{self._symbol}\\left({printer._print(self.args[0])}\\right)"

    def _sympystr(self, printer):
        return f"{self._symbol}({printer._print(self.args[0])})"

    def _pretty(self, printer):
        return printer._print_Function(self, func_name=self._symbol)



class PenaltyD2(_PenaltyFunction):
    _symbol = "P''"


class PenaltyD1(_PenaltyFunction):
    _symbol = "P'"

    def fdiff(self, argindex=1):
        return PenaltyD2(self.args[0])


class Penalty(_PenaltyFunction):
    """The exterior penalty P(g) of a constraint g >= 0 (numerically `penalty`)."""

    def fdiff(self, argindex=1):
        return PenaltyD1(self.args[0])


def arc_adjoining(g, x, f, H, u, t=None):
    """The indirect adjoining of a second-order state constraint ``g >= 0``
    on a boundary arc (Bryson & Ho, sec. 3.11), shared by the disc at rest and
    the moving one.

    ``g' = grad g . f (+ dg/dt)`` and ``g''`` likewise are the total
    derivatives (the explicit ``t`` part only with ``t``); ``H_b = H - eta g''``
    with ``H = L + lam . f``; the control from ``dH_b/du = 0`` and ``eta`` from
    ``g'' = 0``.
    Returns ``(g1, g2, eta, H_b, u_arc, eta_value)``.
    """
    x, f = sp.Matrix(x), sp.Matrix(f)

    def total(e):
        return sp.expand((sp.Matrix([e]).jacobian(x) * f)[0] + (e.diff(t) if t is not None else 0))

    g1 = total(g)
    g2 = total(g1)
    eta = sp.Symbol("eta", real=True)
    H_b = H - eta * g2
    u_arc = sp.solve([H_b.diff(u[0]), H_b.diff(u[1])], list(u), dict=True)[0]
    eta_arc = sp.solve(g2.subs(u_arc), eta)
    if len(eta_arc) != 1:
        raise RuntimeError("g'' = 0 must fix the multiplier eta uniquely")
    return g1, g2, eta, H_b, u_arc, eta_arc[0]


def junction_symbols():
    """``(pi0, pi1, lambda^-, lambda^+)``: the entry's multipliers and the costates
    on both sides of a junction, as the boundary-arc conditions print them."""
    pi0, pi1 = sp.symbols("pi0 pi1", real=True)
    lam_minus = sp.Matrix([sp.Symbol(f"lambda{i}^-", real=True) for i in range(1, 5)])
    lam_plus = sp.Matrix([sp.Symbol(f"lambda{i}^+", real=True) for i in range(1, 5)])
    return pi0, pi1, lam_minus, lam_plus


class NecessaryConditions:
    """The necessary conditions of the slice problem, symbolic and numeric.

    Build it through `necessary_conditions`, which caches one instance per
    process. Every attribute below is a read-only SymPy object, printable for
    teaching (`pretty`, `latex`); the ``numeric`` functions are lambdified from
    them with ``cse=True``.

    Attributes
    ----------
    x, lam, u : tuple of Symbol
        States ``(x1, x2, x3, x4)``, costates ``(lam1, ..., lam4)``, controls.
    w, mu, tf, nu : Symbol
        Time weight, penalty weight, final time, junction multiplier.
    running_cost : Expr
        ``L = w + (1 - w)(u1^2 + u2^2)``.
    dynamics : Matrix
        ``f(x, u)``, shape (4, 1).
    hamiltonian : Expr
        ``H(x, u, lam)`` with a generic constraint term ``mu * P(g(x1, x2))``.
    control_law : dict
        ``{u1: ..., u2: ...}`` from ``dH/du = 0``.
    control_hessian : Matrix
        ``d2H/du2``; positive definite for ``w < 1``.
    state_equations, costate_equations : Matrix
        ``x' = dH/dlam`` and ``lam' = -dH/dx`` with ``u = u*``.
    free_time_condition : Equality
        ``H(tf) = 0``.
    hamiltonian_rate : Expr
        ``dH/dt`` along an extremal (``x' = dH/dlam``, ``lam' = -dH/dx``),
        derived: identically 0, as ``H`` has no explicit ``t``. Hence H is
        constant for a fixed and a free final time alike.
    scaled_equations : Matrix
        ``dy/dtau = tf * (x', lam')`` on ``tau in [0, 1]``.
    constraint_kinds : dict
        ``{'circle': g, 'halfplane': g}`` with parameters ``a, b, rho`` and
        ``n1, n2, c``.
    junction_conditions : dict
        Touch-point conditions: ``'state'``, ``'costate'``, ``'hamiltonian'``,
        ``'constraint'``.
    """

    def __init__(self):
        start = time.perf_counter()
        self._declare_symbols()
        H = self._hamiltonian()
        self._control_law(H)
        self._extremal_equations(H)
        self._constraints()
        self._junction_conditions()
        self._lambdify()
        self.derivation_time = time.perf_counter() - start

    def _declare_symbols(self):
        """States, costates, controls, and the symbols ``w, mu, tf, nu, tau``."""
        self.x = sp.symbols("x1:5", real=True)
        self.lam = sp.symbols("lambda1:5", real=True)
        self.u = sp.symbols("u1:3", real=True)
        self.w, self.mu, self.tf, self.nu = sp.symbols("w mu t_f nu", positive=True)
        self.tau = sp.Symbol("tau", nonnegative=True)

    def _hamiltonian(self):
        """``L``, ``f`` and ``H`` with the generic penalised constraint; returns ``H``."""
        x1, x2, x3, x4 = self.x
        u1, u2 = self.u
        w, mu = self.w, self.mu
        lam = sp.Matrix(self.lam)
        # Constraint g(x1, x2) >= 0 with an exterior penalty P: generic here,
        # made concrete only when lambdified.
        self.P = Penalty
        self.g = sp.Function("g")
        g = self.g(x1, x2)

        self.running_cost = w + (1 - w) * (u1**2 + u2**2)
        self.dynamics = sp.Matrix([x3, x4, u1, u2])
        H = self.running_cost + (lam.T * self.dynamics)[0] + mu * self.P(g)
        self.hamiltonian = H
        return H

    def _control_law(self, H):
        """``d2H/du2`` and ``u*`` from ``dH/du = 0``, checked against its textbook form."""
        u1, u2 = self.u
        _, _, l3, l4 = self.lam
        w = self.w
        u = sp.Matrix(self.u)
        dH_du = sp.Matrix([H.diff(ui) for ui in u])
        self.control_hessian = sp.hessian(H, u)
        solution = sp.solve(list(dH_du), list(u), dict=True)
        if len(solution) != 1:
            raise RuntimeError("dH/du = 0 must have exactly one solution")
        # Written in the textbook form u* = -lam_v / (2 (1 - w)), and checked
        # against what sp.solve found.
        u_star = {u1: -l3 / (2 * (1 - w)), u2: -l4 / (2 * (1 - w))}
        if any(sp.simplify(solution[0][k] - v) != 0 for k, v in u_star.items()):
            raise RuntimeError("control law does not match dH/du = 0")
        self.control_law = u_star

    def _extremal_equations(self, H):
        """The state and costate equations at ``u*``, ``H*``, ``H(tf) = 0``, ``dH/dt``
        and the equations on ``tau``."""
        x1, x2, x3, x4 = self.x
        l1, l2, l3, l4 = self.lam
        w, mu, u_star = self.w, self.mu, self.control_law
        self.state_equations = sp.Matrix([H.diff(li) for li in self.lam]).subs(u_star)
        self.costate_equations = sp.Matrix([-H.diff(xi) for xi in self.x]).subs(u_star)
        H_star = (
            w + l1 * x3 + l2 * x4 - (l3**2 + l4**2) / (4 * (1 - w)) + mu * self.P(self.g(x1, x2))
        )
        if sp.simplify(H.subs(u_star) - H_star) != 0:
            raise RuntimeError("optimal Hamiltonian does not match H(u*)")
        self.optimal_hamiltonian = H_star
        self.free_time_condition = sp.Eq(self.optimal_hamiltonian, 0)
        self.hamiltonian_rate = self._hamiltonian_rate(H)
        self.scaled_equations = self.tf * sp.Matrix.vstack(
            self.state_equations, self.costate_equations
        )

    def _constraints(self):
        """The concrete constraint functions ``g`` of each kind, and their parameters."""
        x1, x2 = self.x[:2]
        a, b, rho, n1, n2, c = sp.symbols("a b rho n1 n2 c", real=True)
        self.constraint_params = {"circle": (a, b, rho), "halfplane": (n1, n2, c)}
        self.constraint_kinds = {
            "circle": ((x1 - a) ** 2 + (x2 - b) ** 2 - rho**2) / (2 * rho),
            "halfplane": n1 * x1 + n2 * x2 - c,
        }

    def _junction_conditions(self):
        """The touch-point conditions (`junction_conditions`)."""
        x1, x2, x3, x4 = self.x
        g = self.g(x1, x2)
        lam_minus = sp.Matrix([sp.Symbol(f"lambda{i}^-", real=True) for i in range(1, 5)])
        lam_plus = sp.Matrix([sp.Symbol(f"lambda{i}^+", real=True) for i in range(1, 5)])
        grad_g = sp.Matrix([g.diff(xi) for xi in self.x])
        H_exact = self.optimal_hamiltonian.subs(self.mu, 0)  # exact conditions: no penalty
        H_of = lambda lm: H_exact.subs(dict(zip(self.lam, lm)))  # noqa: E731
        self.junction_conditions = {
            "state": sp.Eq(sp.Function("x")(sp.Symbol("t_1^+")),
                           sp.Function("x")(sp.Symbol("t_1^-"))),
            "constraint": sp.Eq(g, 0),
            "costate": sp.Eq(lam_plus, lam_minus + self.nu * grad_g),
            "hamiltonian": sp.Eq(H_of(lam_plus), H_of(lam_minus)),
            # H(t1+) - H(t1-) = nu dg/dt: for nu != 0, H continuity is tangency.
            "tangency": sp.Eq(grad_g[0] * x3 + grad_g[1] * x4, 0),
            "multiplier_sign": sp.GreaterThan(self.nu, 0, evaluate=False),
        }

    def _hamiltonian_rate(self, H):
        """``dH/dt = H_t + H_x . x' + H_lam . lam' + H_u . u'`` on an extremal, derived.

        ``H_t = 0`` (no explicit time), ``H_u = 0`` at ``u*``, and with
        ``x' = H_lam``, ``lam' = -H_x`` the other terms cancel.
        """
        t = sp.Symbol("t", real=True)
        H_star = H.subs(self.control_law)
        rate = sp.diff(H_star, t) + sum(
            H_star.diff(xi) * H_star.diff(li) + H_star.diff(li) * (-H_star.diff(xi))
            for xi, li in zip(self.x, self.lam))
        rate = sp.simplify(rate)
        if rate != 0:
            raise RuntimeError("dH/dt must vanish along an extremal of an autonomous problem")
        return rate

    def final_time_condition(self, fixed=False):
        """The condition on H at the final time, with its reason.

        Parameters
        ----------
        fixed : bool
            Whether the final time is fixed (``SliceProblem(..., tf=T)``).

        Returns
        -------
        equation : Equality
            Free: ``H(tf) = 0``. Fixed: ``dH/dt = 0`` (H constant; no
            condition on its value).
        reason : str
            Why it holds.
        """
        H_t = sp.Symbol("H", real=True)
        constant = ("H does not depend on t explicitly, so dH/dt = dH/dt|explicit = 0 "
                    "along an extremal (derived: hamiltonian_rate = "
                    f"{self.hamiltonian_rate}): H is constant")
        if not fixed:
            return self.free_time_condition, (
                "free tf: transversality, dJ/dtf = H(tf) = 0 (the optimal cost does not "
                f"change to first order with tf); {constant}, so H = 0 all along")
        return sp.Eq(sp.Derivative(sp.Function("H")(sp.Symbol("t")), sp.Symbol("t")), 0), (
            f"fixed tf: tf = T is given, so there is no transversality condition and "
            f"H(tf) = 0 is dropped (the BVP closes with tf = T instead); {constant}, "
            "at a value the solution fixes")

    @functools.cached_property
    def boundary_arc_conditions(self):
        """Necessary conditions on a boundary arc of the second-order constraint g >= 0.

        Indirect adjoining (Bryson & Ho, sec. 3.11): on the arc g = 0 and
        g' = 0, and g'' = 0 is the control constraint adjoined with a
        multiplier eta(t) >= 0: H_b = L + lam . f - eta g''. The control and
        eta follow from dH_b/du = 0 and g'' = 0; at the entry the costate jumps
        along grad g and grad g' (multipliers pi0, pi1), at the exit it is
        continuous. Derived on first access (not part of the cold derivation).

        For a corridor edge (a half-plane) the arc has u2 = 0 and eta = -lam4
        (for the upper edge), and the solver represents it exactly by two
        touch points (entry and exit) enclosing a free arc on the edge, on
        which eta = 0. Curved boundary arcs (circles) are not solved exactly.
        """
        x1, x2, x3, x4 = self.x
        g = self.g(x1, x2)
        grad_g = sp.Matrix([g.diff(xi) for xi in self.x])
        H = self.running_cost + (sp.Matrix(self.lam).T * self.dynamics)[0]
        g1, g2, eta, H_b, u_arc, eta_value = arc_adjoining(g, self.x, self.dynamics, H, self.u)
        pi0, pi1, lam_minus, lam_plus = junction_symbols()
        grad_g1 = sp.Matrix([g1.diff(xi) for xi in self.x])
        return {
            "g'": sp.Eq(sp.Symbol("g'"), g1),
            "g''": sp.Eq(sp.Symbol("g''"), g2),
            "on the arc": [sp.Eq(g, 0), sp.Eq(g1, 0), sp.Eq(g2, 0)],
            "hamiltonian": sp.Eq(sp.Symbol("H_b"), H_b),
            "control": [sp.Eq(k, v) for k, v in u_arc.items()],
            "multiplier": sp.Eq(eta, eta_value),
            "costate": sp.Eq(sp.Matrix([sp.Symbol(f"\\dot{{\\lambda}}_{i + 1}") for i in range(4)]),
                             sp.Matrix([-H_b.diff(xi) for xi in self.x])),
            "entry": sp.Eq(lam_plus, lam_minus + pi0 * grad_g + pi1 * grad_g1),
            "exit": sp.Eq(lam_plus, lam_minus),
            "multiplier_sign": sp.GreaterThan(eta, 0, evaluate=False),
            "_eta": eta, "_u": u_arc, "_eta_value": eta_value,
        }

    # ------------------------------------------------------------------ numeric
    def _concrete(self, expr, kind):
        """Replace the generic constraint g(x1, x2) by one of a given kind."""
        x1, x2 = self.x[:2]
        return expr.subs(self.g(x1, x2), self.constraint_kinds[kind]).doit()

    def _lambdify(self):
        x1, x2 = self.x[:2]
        y = list(self.x) + list(self.lam)
        w, mu = self.w, self.mu
        modules = [
            {"Penalty": penalty, "PenaltyD1": penalty_d1, "PenaltyD2": penalty_d2},
            "numpy",
        ]
        rhs = sp.Matrix.vstack(self.state_equations, self.costate_equations)
        free = {mu: 0}
        rhs_free = rhs.subs(free)
        # The constraint-free right-hand side is linear in y: F0(y) = A(w) y.
        A = rhs_free.jacobian(y)
        if any(s in A.free_symbols for s in y):
            raise RuntimeError("free right-hand side expected to be linear in y")
        self.rhs_matrix = A
        self._A = sp.lambdify([w], A, modules="numpy")

        # One constraint's contribution to (lam1', lam2') and its Jacobian in (x1, x2).
        term = (rhs - rhs_free)[4:6, 0]
        term_jac = term.jacobian([x1, x2])
        H0 = self.optimal_hamiltonian.subs(free)
        H_term = self.optimal_hamiltonian - H0
        grad_H0 = sp.Matrix([H0]).jacobian(y)
        grad_H_term = sp.Matrix([H_term]).jacobian([x1, x2])
        self._H0 = sp.lambdify([y, w], H0, modules="numpy", cse=True)
        self._grad_H0 = sp.lambdify([y, w], grad_H0, modules="numpy", cse=True)

        self._terms = {}
        for kind, params in self.constraint_params.items():
            gk = self.constraint_kinds[kind]
            args = [x1, x2, params, mu]
            grad_gk = sp.Matrix([gk]).jacobian([x1, x2])
            hess_gk = sp.hessian(gk, [x1, x2])
            self._terms[kind] = {
                "g": sp.lambdify([x1, x2, params], gk, modules="numpy"),
                "grad_g": sp.lambdify([x1, x2, params], grad_gk, modules="numpy"),
                "hess_g": sp.lambdify([x1, x2, params], hess_gk, modules="numpy"),
                "rhs": sp.lambdify(args, self._concrete(term, kind), modules=modules, cse=True),
                "jac": sp.lambdify(args, self._concrete(term_jac, kind), modules=modules, cse=True),
                "H": sp.lambdify(args, self._concrete(H_term, kind), modules=modules, cse=True),
                "grad_H": sp.lambdify(
                    args, self._concrete(grad_H_term, kind), modules=modules, cse=True
                ),
            }

    def constraint_functions(self, constraint):
        """``(g, grad g, hess g)`` of one constraint at a point ``(x1, x2)``.

        Returns three callables of ``(x1, x2)`` giving a float, shape (2,) and
        shape (2, 2): the lambdified SymPy derivatives of the constraint kind.
        """
        fns = self._terms[constraint.kind]
        params = tuple(float(v) for v in constraint.params)
        return (
            lambda x1, x2: float(fns["g"](x1, x2, params)),
            lambda x1, x2: np.asarray(fns["grad_g"](x1, x2, params), dtype=float).ravel(),
            lambda x1, x2: np.asarray(fns["hess_g"](x1, x2, params), dtype=float)
            * np.ones((2, 2)),
        )

    def numeric(self, problem, mu=0.0):
        """Numeric functions of ``problem`` at penalty weight ``mu``.

        Returns
        -------
        NumericConditions
            Without the terms of a moving disc, which need the time: with a
            penalty (``mu > 0``) and a moving disc it raises
            `NotImplementedError`; build
            `~pontryagin_cov.ocp.moving.numeric_conditions` instead.
        """
        return NumericConditions(self, problem, mu)

    # ------------------------------------------------------------ printing
    def equations(self, fixed_tf=False):
        """The conditions as an ordered dict of name -> SymPy object.

        Parameters
        ----------
        fixed_tf : bool
            The conditions of a fixed final time: ``'fixed final time'``
            (H constant) in place of ``'free final time'`` (``H(tf) = 0``).
            Each holds the equation and its reason (a str).
        """
        tf_name = "fixed final time" if fixed_tf else "free final time"
        return {
            "Hamiltonian": sp.Eq(sp.Symbol("H"), self.hamiltonian),
            "control law": [sp.Eq(k, v) for k, v in self.control_law.items()],
            "d2H/du2": self.control_hessian,
            "state equations": sp.Eq(
                sp.Matrix([sp.Symbol(f"\\dot{{x}}_{i + 1}") for i in range(4)]),
                self.state_equations,
            ),
            "costate equations": sp.Eq(
                sp.Matrix([sp.Symbol(f"\\dot{{\\lambda}}_{i + 1}") for i in range(4)]),
                self.costate_equations,
            ),
            tf_name: list(self.final_time_condition(fixed_tf)),
            "touch-point junction": list(self.junction_conditions.values()),
            "boundary arc": [v for k, v in self.boundary_arc_conditions.items()
                             if not k.startswith("_")],
        }

    def pretty(self, fixed_tf=False):
        """The conditions as plain text (a reason as a ``because:`` line).

        Parameters
        ----------
        fixed_tf : bool
            Print the fixed-final-time condition (see `equations`).
        """
        lines = []
        for name, eq in self.equations(fixed_tf).items():
            lines.append(f"{name}:")
            for e in eq if isinstance(eq, list) else [eq]:
                lines.append(f"  because: {e}" if isinstance(e, str) else
                             "  " + sp.pretty(e, use_unicode=False).replace("\n", "\n  "))
        return "\n".join(lines)

    def latex(self, fixed_tf=False):
        """The conditions as LaTeX, one ``name: $...$`` line each.

        Parameters
        ----------
        fixed_tf : bool
            Print the fixed-final-time condition (see `equations`).
        """
        lines = []
        for name, eq in self.equations(fixed_tf).items():
            for e in eq if isinstance(eq, list) else [eq]:
                lines.append(f"{name}: because {e}" if isinstance(e, str)
                             else f"{name}: $${sp.latex(e)}$$")
        return "\n".join(lines)


@functools.lru_cache(maxsize=1)
def necessary_conditions():
    """The process-wide `NecessaryConditions`, derived on first call."""
    return NecessaryConditions()
