"""The exact extremal with boundary arcs on circles, as one stacked multi-arc BVP.

A boundary arc of the second-order constraint ``g(x1, x2) >= 0`` (the path
following a circle over an interval) is solved with the indirect adjoining of
`NecessaryConditions.boundary_arc_conditions`: on the arc the control and the
multiplier ``eta`` of ``g'' = 0`` are substituted from ``dH_b/du = 0`` and
``g'' = 0``, and the state and costate obey ``x' = f(x, u_b)``,
``lam' = -dH_b/dx`` (derived here from those SymPy objects, with their
Jacobians, and lambdified once per constraint kind).

The trajectory is a sequence of arcs, each mapped onto ``tau in [0, 1]`` and
stacked (8 states per arc), with the arc durations and the junction
multipliers as `solve_bvp` parameters: a free arc obeys the free equations, a
boundary arc the boundary-arc equations. Junctions::

    touch point (free | free):   x continuous, lam+ = lam- + nu grad g,
                                 g = 0, g' = 0                          (10)
    entry (free | boundary):     x continuous, lam+ = lam- + pi0 grad g + pi1 grad g',
                                 g = 0, g' = 0, g''(t1-) = 0            (11)
    exit (boundary | free):      x continuous, lam continuous, eta(t2-) = 0   (9)

plus ``x(0) = x0``, ``x(tf) = xf``, ``H(tf) = 0`` (9; with a fixed ``tf``
the arc durations sum to ``tf`` instead). With ``n`` arcs, ``K_t``
touch points and ``K_b`` boundary arcs (``n = 1 + K_t + 2 K_b``) that is
``9 + 10 K_t + 20 K_b`` conditions for ``8 n`` states and ``n + K_t + 2 K_b``
parameters: the same number (`BoundaryArcBVP.check_square`).

Why ``g''(t1-) = 0`` and ``eta(t2-) = 0`` instead of H continuity: on a circle
(``|grad g| = 1`` on the boundary) the boundary-arc Hamiltonian is
``H_b = H_free(lam) + eta^2 / (4 (1 - w))``, so at the exit
``H(t2+) - H(t2-) = -eta(t2-)^2 / (4 (1 - w))``, and with the entry jump
``H(t1+) - H(t1-) = (1 - w) g''(t1-)^2``. H continuity is a double root of
each, which leaves the Newton matrix singular at the solution; the simple
roots ``g''(t1-) = 0`` and ``eta(t2-) = 0`` are the same conditions (both say:
the control is continuous at the junction). H continuity is verified on the
solution.
"""

import contextlib
from typing import NamedTuple
import functools
import time

import numpy as np
import sympy as sp

from .budget import BVP, quiet_iterates, solve_bvp_within
from .conditions import necessary_conditions
from .moving_boundary import MovingArcFrames, junction_rows
from .multiarc import LogDurations
from .problem import Constraint
from .results import Arc, Trajectory, reasons_phrase
from .verify import FailureReport, SolverOutput, Tolerances, build_result, dense_violation

__all__ = ["BoundaryArcBVP", "MovingBoundaryArcBVP", "boundary_arc_equations",
           "boundary_arc_functions", "solve_boundary_arc", "BoundarySettings", "arc_structure"]

COLLAPSED = 1e-9  # an arc shorter than this times tf has collapsed: the structure is wrong
ETA_TOL = 1e-9  # eta below -ETA_TOL * max(1, max eta) on a boundary arc has the wrong sign
NU_TOL = 1e-9
RIDE_GAP = 0.25  # a seed this close to a circle between two of its boundary contacts (a fraction of
# their chord's sagitta) rides it (`_merged_rides`)


def _lambdify_list(args, exprs):
    """A function of ``args`` returning ``exprs`` as one float array (vectorised).

    Constant entries are broadcast to the shape of the array arguments.
    """
    flat = list(exprs)
    f = sp.lambdify(args, flat, modules="numpy", cse=True)

    def call(*a):
        vals = f(*a)
        shape = np.broadcast(*[np.asarray(v) for v in vals]).shape if vals else ()
        return np.array([np.broadcast_to(np.asarray(v, dtype=float), shape) for v in vals])

    return call


@functools.lru_cache(maxsize=None)
def boundary_arc_equations(kind):
    """The boundary-arc functions of a constraint kind, derived and lambdified once.

    Built from `NecessaryConditions.boundary_arc_conditions`: its Hamiltonian
    ``H_b``, control ``u(eta)`` and multiplier ``eta``, with the generic
    ``g(x1, x2)`` replaced by the kind's expression. Every function takes
    ``(y, params, w)``: ``y`` a sequence of 8 arrays (or floats), ``params``
    the constraint's parameters.

    Parameters
    ----------
    kind : {'circle', 'halfplane'}
        The constraint kind.

    Returns
    -------
    dict
        ``'F'`` (8 rows: ``x' = f(x, u_b)``, ``lam' = -dH_b/dx``), ``'dF'``
        (64 rows, ``dF_i/dy_j`` at ``8 i + j``), ``'eta'``, ``'d_eta'`` (8),
        ``'u'`` (2), ``'H_b'``, ``'g'``, ``'g1'`` (``g'``), ``'grad_g'``,
        ``'grad_g1'`` (4 each, in ``x``), ``'hess_g'``, ``'hess_g1'`` (16 each),
        ``'g2_free'`` (``g''`` with the free control ``u*``), ``'d_g2_free'``
        (8), and ``'sym'``: the SymPy expressions.
    """
    nc = necessary_conditions()
    ba = nc.boundary_arc_conditions
    x1, x2 = nc.x[:2]
    params = nc.constraint_params[kind]
    concrete = {nc.g(x1, x2): nc.constraint_kinds[kind]}
    eta_s, eta_v = ba["_eta"], ba["_eta_value"]

    def conc(e):
        return sp.sympify(e).subs(concrete).doit()

    u_eta = [ba["_u"][ui] for ui in nc.u]
    on_arc = {ui: ue.subs(eta_s, eta_v) for ui, ue in zip(nc.u, u_eta)}
    H_b = ba["hamiltonian"].rhs
    costate = ba["costate"].rhs  # -dH_b/dx at fixed u and eta
    # u and eta are substituted after differentiating: dH_b/du = 0 on the arc
    # and the eta term multiplies g'' = 0, so the substitution commutes.
    costate_arc = costate.subs({ui: ue for ui, ue in zip(nc.u, u_eta)}).subs(eta_s, eta_v)
    state_arc = nc.dynamics.subs(on_arc)
    y = list(nc.x) + list(nc.lam)
    F = sp.Matrix.vstack(state_arc, costate_arc).applyfunc(conc)
    dF = F.jacobian(y)
    eta = conc(eta_v)
    u = [conc(on_arc[ui]) for ui in nc.u]
    Hb = conc(H_b.subs(on_arc).subs(eta_s, eta_v))
    g = conc(nc.g(x1, x2))
    g1 = conc(ba["g'"].rhs)
    g2_free = conc(ba["g''"].rhs.subs(nc.control_law))
    x = list(nc.x)
    grad_g = [sp.diff(g, xi) for xi in x]
    grad_g1 = [sp.diff(g1, xi) for xi in x]
    hess_g = [sp.diff(g, a, b) for a in x for b in x]
    hess_g1 = [sp.diff(g1, a, b) for a in x for b in x]
    args = [y, params, nc.w]
    out = {
        "F": _lambdify_list(args, list(F)),
        "dF": _lambdify_list(args, list(dF)),
        "eta": _lambdify_list(args, [eta]),
        "d_eta": _lambdify_list(args, [sp.diff(eta, yi) for yi in y]),
        "u": _lambdify_list(args, u),
        "H_b": _lambdify_list(args, [Hb]),
        "g": _lambdify_list(args, [g]),
        "g1": _lambdify_list(args, [g1]),
        "grad_g": _lambdify_list(args, grad_g),
        "grad_g1": _lambdify_list(args, grad_g1),
        "hess_g": _lambdify_list(args, hess_g),
        "hess_g1": _lambdify_list(args, hess_g1),
        "g2_free": _lambdify_list(args, [g2_free]),
        "d_g2_free": _lambdify_list(args, [sp.diff(g2_free, yi) for yi in y]),
        "sym": {"F": F, "eta": eta, "u": u, "H_b": Hb, "g": g, "g'": g1, "g''_free": g2_free,
                "y": y, "params": params, "w": nc.w},
    }
    return out


def boundary_arc_functions(constraint):
    """``(eta(y, w), u(y, w))`` on a boundary arc of ``constraint``.

    ``y`` has shape (8, m); ``eta`` returns shape (m,), ``u`` shape (2, m): the
    multiplier of ``g'' = 0`` and the control of the boundary arc, from
    `boundary_arc_equations`.

    Parameters
    ----------
    constraint : Constraint
    """
    eq = boundary_arc_equations(constraint.kind)
    params = tuple(float(v) for v in constraint.params)

    def eta(y, w):
        return eq["eta"](list(np.asarray(y, dtype=float)), params, w)[0]

    def u(y, w):
        return eq["u"](list(np.asarray(y, dtype=float)), params, w)

    return eta, u


class _ConstraintEq:
    """`boundary_arc_equations` bound to one constraint and weight."""

    def __init__(self, constraint, w):
        self.eq = boundary_arc_equations(constraint.kind)
        self.params = tuple(float(v) for v in constraint.params)
        self.w = float(w)
        self.constraint = constraint

    def __call__(self, name, y):
        return self.eq[name](list(y), self.params, self.w)


def arc_structure(problem, contacts):
    """The arc sequence of a list of contacts (from `detect_contacts`), in time order.

    A circle contact classified ``'boundary'`` becomes a boundary arc from its
    entry to its exit; a half-plane boundary contact becomes two touch points
    (entry and exit: the free arc between them is the boundary arc, as in
    `pontryagin_cov.ocp.multiarc`); a ``'touch'`` contact a touch point.

    Parameters
    ----------
    problem : SliceProblem
    contacts : list of Contact

    Returns
    -------
    list of tuple
        ``('touch', index, t)`` and ``('boundary', index, t_entry, t_exit)``,
        ordered by their (entry) times.

    Notes
    -----
    The items are ordered by their own times, not by the contacts' times
    ``c.t``: a half-plane contact's two touch points lie at its ``t_start``
    and ``t_end``, on either side of its ``c.t``, so a touch of another
    constraint inside that interval (a disc touched while the path runs along
    the corridor's edge) comes between them. Ordered by ``c.t`` it came
    before the first, and the junction times did not increase (measured on
    a cell sweep of the size study, radius 0.4, seed 2, where the exact
    solve was then given up).
    """
    out = []
    for c in contacts:
        kind = problem.constraints[c.index].kind
        if c.kind == "boundary" and kind in ("circle", "moving circle"):
            out.append(("boundary", c.index, float(c.t_start), float(c.t_end)))
        elif c.kind == "boundary":
            out += [("touch", c.index, float(c.t_start)), ("touch", c.index, float(c.t_end))]
        else:
            out.append(("touch", c.index, float(c.t)))
    return sorted(out, key=lambda item: item[2])


class BoundaryArcBVP:
    """The stacked BVP of a sequence of free arcs, touch points and boundary arcs.

    Parameters
    ----------
    problem : SliceProblem
    structure : list of tuple
        From `arc_structure` (times are ignored here): ``('touch', index)`` or
        ``('boundary', index)`` items, in time order.

    Attributes
    ----------
    arc_kinds : list of (str, int or None)
        ``('free', None)`` or ``('boundary', index)`` per arc.
    junctions : list of (str, int, int)
        ``(kind, constraint index, parameter index)`` per junction, kind
        ``'touch'``, ``'entry'`` or ``'exit'``; the parameter index points at
        ``nu`` (touch) or ``pi0`` (entry; ``pi1`` follows it), -1 for an exit.
    """

    def __init__(self, problem, structure):
        self.problem = problem
        self.nc = necessary_conditions()
        self.num = self.nc.numeric(problem, mu=0.0)
        self.A = self.num.A
        self.w = problem.w
        self.arc_kinds = [("free", None)]
        self.junctions = []
        n_mult = 0
        for item in structure:
            kind, index = item[0], item[1]
            if kind == "touch":
                self.junctions.append(("touch", index, n_mult))
                n_mult += 1
                self.arc_kinds.append(("free", None))
            elif kind == "boundary":
                if problem.constraints[index].kind not in self.arc_kinds_solved:
                    raise ValueError("boundary arcs are solved here on circles only")
                self.junctions.append(("entry", index, n_mult))
                n_mult += 2
                self.arc_kinds.append(("boundary", index))
                self.junctions.append(("exit", index, -1))
                self.arc_kinds.append(("free", None))
            else:
                raise ValueError(f"unknown structure item {item!r}")
        self.n_arcs = len(self.arc_kinds)
        self.n_mult = n_mult
        self.eqs = {i: self._constraint_eq(problem.constraints[i])
                    for i in {j[1] for j in self.junctions}}

    #: The constraint kinds a boundary arc of this BVP rides (`MovingBoundaryArcBVP` adds
    #: the moving circle).
    arc_kinds_solved = ("circle",)

    def _constraint_eq(self, constraint):
        """The junction and arc functions of ``constraint`` (`_ConstraintEq`)."""
        return _ConstraintEq(constraint, self.w)

    # --- size -------------------------------------------------------------
    @property
    def n_states(self):
        return 8 * self.n_arcs

    @property
    def n_params(self):
        return self.n_arcs + self.n_mult

    @property
    def n_conditions(self):
        rows = {"touch": 10, "entry": 11, "exit": 9}
        return 9 + sum(rows[j[0]] for j in self.junctions)

    def check_square(self):
        """``n_conditions == n_states + n_params``, or raise."""
        if self.n_conditions != self.n_states + self.n_params:
            raise RuntimeError(f"BVP not square: {self.n_conditions} conditions for "
                               f"{self.n_states} states and {self.n_params} parameters")
        return True

    # --- right-hand side --------------------------------------------------
    def fun(self, tau, Y, p):
        out = np.empty_like(Y)
        for i, (kind, index) in enumerate(self.arc_kinds):
            s = slice(8 * i, 8 * i + 8)
            if kind == "free":
                out[s] = p[i] * (self.A @ Y[s])
            else:
                out[s] = p[i] * self.eqs[index]("F", Y[s])
        return out

    def fun_jac(self, tau, Y, p):
        N, m = Y.shape
        dfdy = np.zeros((N, N, m))
        dfdp = np.zeros((N, p.size, m))
        for i, (kind, index) in enumerate(self.arc_kinds):
            s = slice(8 * i, 8 * i + 8)
            if kind == "free":
                dfdy[s, s] = p[i] * self.A[:, :, None]
                dfdp[s, i] = self.A @ Y[s]
            else:
                eq = self.eqs[index]
                dfdy[s, s] = p[i] * eq("dF", Y[s]).reshape(8, 8, m)
                dfdp[s, i] = eq("F", Y[s])
        return dfdy, dfdp

    def fun_jac_blocks(self, tau, Y, p):
        """`fun_jac` per arc, for `~pontryagin_cov.ocp.collocation.solve_bvp_blocks`:
        ``dfdy`` (n_arcs, 8, 8, m), ``dfdp`` (n_arcs, 8, m) (arc ``i`` depends on ``T_i`` only)."""
        m = Y.shape[1]
        nb = len(self.arc_kinds)
        dfdy = np.empty((nb, 8, 8, m))
        dfdp = np.empty((nb, 8, m))
        for i, (kind, index) in enumerate(self.arc_kinds):
            s = slice(8 * i, 8 * i + 8)
            if kind == "free":
                dfdy[i] = p[i] * self.A[:, :, None]
                dfdp[i] = self.A @ Y[s]
            else:
                eq = self.eqs[index]
                dfdy[i] = p[i] * eq("dF", Y[s]).reshape(8, 8, m)
                dfdp[i] = eq("F", Y[s])
        return dfdy, dfdp

    block_params = property(lambda self: tuple(range(len(self.arc_kinds))),
                            doc="The parameter each arc depends on: its duration.")

    # --- boundary conditions ----------------------------------------------
    def bc(self, ya, yb, p):
        n = self.n_arcs
        last = yb[8 * (n - 1): 8 * n]
        r = [ya[:4] - self.problem.x0, last[:4] - self.problem.xf,
             [self.num.final_time_condition(last, np.sum(p[:n]))]]
        for j, (kind, index, k) in enumerate(self.junctions):
            left = yb[8 * j: 8 * j + 8]
            right = ya[8 * (j + 1): 8 * (j + 2)]
            r.append(right[:4] - left[:4])
            r += junction_rows((kind, self.eqs[index], left), right[4:] - left[4:], p[n + k:])
        return np.concatenate(r)

    def _end_jac(self, yb, p):
        """``(dya, dyb, dp)`` of `bc_jac` with the rows of the end states and of
        ``H(tf) = 0`` (the first 9) filled in, the junctions' rows still zero."""
        n, N = self.n_arcs, self.n_states
        M = N + p.size
        dya, dyb, dp = np.zeros((M, N)), np.zeros((M, N)), np.zeros((M, p.size))
        L_last = slice(8 * (n - 1), 8 * n)
        dya[0:4, 0:4] = np.eye(4)
        dyb[4:8, 8 * (n - 1): 8 * (n - 1) + 4] = np.eye(4)
        dyb[8, L_last], dp[8, :n] = self.num.final_time_jac(yb[L_last])
        return dya, dyb, dp

    def bc_jac(self, ya, yb, p):
        n = self.n_arcs
        dya, dyb, dp = self._end_jac(yb, p)
        row = 9
        for j, (kind, index, k) in enumerate(self.junctions):
            L, R = slice(8 * j, 8 * j + 8), slice(8 * (j + 1), 8 * (j + 2))
            left = yb[L]
            eq = self.eqs[index]
            dL = np.zeros((11, 8))
            dR = np.zeros((11, 8))
            dR[:8, :8] = np.eye(8)
            dL[:8, :8] = -np.eye(8)
            if kind == "exit":
                dL[8] = eq("d_eta", left)
                dya[row: row + 9, R] = dR[:9]
                dyb[row: row + 9, L] = dL[:9]
                row += 9
                continue
            Hj = p[n + k] * eq("hess_g", left).reshape(4, 4)
            dp[row + 4: row + 8, n + k] = -eq("grad_g", left)
            if kind == "entry":
                Hj = Hj + p[n + k + 1] * eq("hess_g1", left).reshape(4, 4)
                dp[row + 4: row + 8, n + k + 1] = -eq("grad_g1", left)
            dL[4:8, :4] -= Hj
            dL[8, :4] = eq("grad_g", left)
            dL[9, :4] = eq("grad_g1", left)
            size = 10
            if kind == "entry":
                dL[10] = eq("d_g2_free", left)
                size = 11
            dya[row: row + size, R] = dR[:size]
            dyb[row: row + size, L] = dL[:size]
            row += size
        return dya, dyb, dp

    # --- guess --------------------------------------------------------------
    def initial_guess(self, seed, tf, structure, n=41):
        """Stacked ``(tau, Y, p)`` from a seed trajectory (a penalty solution, say).

        Free arcs take the seed as it is. On a boundary arc the seed's position
        and velocity are projected onto the circle and its tangent, and its
        (direct-adjoining) costate is turned into the indirect one:
        ``lam_i = lam_d - eta' grad g + eta grad g'`` with ``eta'' = nu``, the
        seed's constraint multiplier density ``nu = n . dlam_p/dt`` (``n`` the
        unit normal), integrated back from ``tf`` (so that ``eta`` and
        ``eta'`` vanish after the last contact). The entry multipliers follow
        as ``pi0 = -eta'(t1)``, ``pi1 = eta(t1)``; a touch point's ``nu`` is
        the jump of the seed's ``lam_p`` along ``grad g`` across it.
        """
        times = []
        for item in structure:
            times += [item[2]] if item[0] == "touch" else [item[2], item[3]]
        edges = np.concatenate([[0.0], times, [tf]])
        if np.any(np.diff(edges) <= 0):
            raise ValueError(f"junction times not increasing inside (0, tf): {edges}")
        T = np.diff(edges)
        tau = np.linspace(0.0, 1.0, n)
        blocks = []
        for i, (kind, index) in enumerate(self.arc_kinds):
            t = edges[i] + tau * T[i]
            yi = np.array(seed(t), dtype=float)
            if kind == "boundary":
                yi = self._indirect_costate(seed, tf, index, t, yi)
            blocks.append(yi)
        mult = np.zeros(self.n_mult)
        for j, (kind, index, k) in enumerate(self.junctions):
            t1 = edges[j + 1]
            if kind == "entry":
                eta, deta = self._eta_profile(seed, tf, index, np.array([t1]))
                mult[k], mult[k + 1] = -deta[0], eta[0]
            elif kind == "touch":
                c = self.problem.constraints[index]
                h = 1e-3 * tf
                ya, yb = seed(np.array([max(t1 - h, 0.0), min(t1 + h, tf)])).T
                gg = c.grad(*seed(np.array([t1]))[:2, 0], t1)
                mult[k] = max(float((yb[4:6] - ya[4:6]) @ gg / max(gg @ gg, 1e-300)), 0.0)
        return tau, np.vstack(blocks), np.concatenate([T, mult])

    def _eta_profile(self, seed, tf, index, t, n=20001):
        """``eta(t)`` and ``eta'(t)`` from the seed's multiplier density (see `initial_guess`)."""
        s = np.linspace(0.0, tf, n)
        y = np.array(seed(s), dtype=float)
        r, rho = self._from_centre(index, s, y[:2])
        normal = r / np.hypot(r[0], r[1])
        dlam = np.gradient(y[4:6], s, axis=1)
        nu = np.maximum(np.sum(normal * dlam, axis=0), 0.0)
        # Only near this constraint: elsewhere lam_p is constant on a free arc.
        nu[np.hypot(r[0], r[1]) - rho > 0.05 * rho] = 0.0
        # eta'(t) = -int_t^tf nu, eta(t) = int_t^tf (s - t) nu ds.
        ds = np.diff(s)
        mid = 0.5 * (nu[1:] + nu[:-1]) * ds
        I0 = np.concatenate([np.cumsum(mid[::-1])[::-1], [0.0]])  # int_t^tf nu
        mids = 0.5 * (nu[1:] * s[1:] + nu[:-1] * s[:-1]) * ds
        I1 = np.concatenate([np.cumsum(mids[::-1])[::-1], [0.0]])  # int_t^tf s nu
        eta = np.interp(t, s, I1) - t * np.interp(t, s, I0)
        return np.maximum(eta, 0.0), -np.interp(t, s, I0)

    def _from_centre(self, index, t, pos):
        """``(pos - centre, rho)`` of circle ``index`` at the positions ``pos`` (2, m)
        and slice times ``t``."""
        a, b, rho = self.problem.constraints[index].params
        return pos - np.array([[a], [b]]), rho

    def _indirect_costate(self, seed, tf, index, t, y):
        a, b, rho = self.problem.constraints[index].params
        r = y[:2] - np.array([[a], [b]])
        dist = np.hypot(r[0], r[1])
        normal = r / dist
        y = y.copy()
        y[:2] = np.array([[a], [b]]) + rho * normal  # onto the circle
        y[2:4] -= normal * np.sum(normal * y[2:4], axis=0)  # tangent velocity
        eta, deta = self._eta_profile(seed, tf, index, t)
        y[4:6] += -deta * normal + eta * y[2:4] / rho  # - eta' grad g + eta grad_p g'
        y[6:8] += eta * normal  # eta grad_v g'
        return y

    # --- solution ------------------------------------------------------------
    def trajectory(self, res):
        """The stacked solution as a `Trajectory`, with the boundary-arc control."""
        n = self.n_arcs
        pieces = [(lambda s: (lambda tau: res.sol(tau)[s]))(slice(8 * i, 8 * i + 8))
                  for i in range(n)]
        traj = Trajectory(pieces, res.p[:n], knots=[res.x] * n)
        traj.control = lambda t: self.control(traj, t)
        return traj

    def _per_arc(self, traj, t, free_fn, boundary_name):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y = traj(t)
        idx = traj.piece_index(t)
        out = free_fn(y)
        for i, (kind, index) in enumerate(self.arc_kinds):
            sel = idx == i
            if kind == "boundary" and np.any(sel):
                out[..., sel] = self.eqs[index](boundary_name, self._on_arc(i, y[:, sel], t[sel]))
        return out

    def _on_arc(self, i, y, t):
        """The states and costates ``y`` at the times ``t`` of boundary arc ``i`` as its
        constraint's equations read them: as they are (a disc at rest; relative to a
        moving disc, `~pontryagin_cov.ocp.moving_boundary.MovingArcFrames`)."""
        return y

    def control(self, traj, t):
        """``u(t)``: ``-lam_v / (2 (1 - w))`` on free arcs, ``u_b`` on boundary arcs."""
        return self._per_arc(traj, t, self.num.control, "u")

    def hamiltonian(self, traj, t):
        """``H(t)``: the free ``H`` on free arcs, ``H_b`` on boundary arcs."""
        return self._per_arc(traj, t, lambda y: self.num.H(y)[None, :], "H_b")[0]

    def eta(self, traj, k, n=2001):
        """``eta`` on a dense grid of the ``k``-th arc (a boundary arc)."""
        i = [j for j, a in enumerate(self.arc_kinds) if a[0] == "boundary"][k]
        y = traj.pieces[i](np.linspace(0.0, 1.0, n))
        return self.eqs[self.arc_kinds[i][1]]("eta", y)[0]

    def arc_H(self, i, y, t):
        """``H`` of arc ``i`` at the state-costate ``y`` (8,) at slice time ``t``."""
        return _arc_H(self, i, y)

    def hamiltonian_reference(self, res, traj):
        """``H(t) - H(tf)`` the conditions predict: None, ``H`` is constant (discs at rest)."""
        return None

    def arcs(self, res, traj):
        """The arc structure of a solution, as a list of `Arc`."""
        n = self.n_arcs
        T, mult = res.p[:n], res.p[n:]
        edges = np.concatenate([[0.0], np.cumsum(T)])
        out = []
        kb = 0
        for i, (kind, index) in enumerate(self.arc_kinds):
            if kind == "free":
                out.append(Arc("free", float(edges[i]), float(edges[i + 1])))
            else:
                eta = self.eta(traj, kb)
                kb += 1
                k = self.junctions[i - 1][2]
                out.append(Arc("boundary", float(edges[i]), float(edges[i + 1]),
                               self.problem.constraints[index].name,
                               {"pi0": float(mult[k]), "pi1": float(mult[k + 1]),
                                "eta_min": float(np.min(eta)), "eta_max": float(np.max(eta)),
                                "eta_entry": float(eta[0]), "eta_exit": float(eta[-1])}))
            if i < len(self.junctions) and self.junctions[i][0] == "touch":
                _, index_t, k = self.junctions[i]
                out.append(Arc("touch", float(edges[i + 1]), float(edges[i + 1]),
                               self.problem.constraints[index_t].name, float(mult[k])))
        return out


class MovingBoundaryArcBVP(MovingArcFrames, BoundaryArcBVP):
    """`BoundaryArcBVP` with touch points and boundary arcs on moving discs: each arc
    on a moving disc is held in the disc's frame (`~pontryagin_cov.ocp.moving_boundary`).

    Parameters
    ----------
    problem : SliceProblem
    structure : list of tuple
        As in `BoundaryArcBVP`; a ``('boundary', index)`` item may be a moving circle.

    Attributes
    ----------
    frames : list of int or None
        Per arc, the moving disc in whose frame its block is held, or None.
    """


class BoundarySettings(NamedTuple):
    """How `solve_boundary_arc` solves and reports.

    Attributes
    ----------
    tol, max_nodes : float, int
        `solve_bvp` tolerance and mesh limit.
    tolerances : Tolerances, optional
        Accepted violation and ``max |H|`` (default ``1e-6`` each).
    raise_on_failure, warn : bool
        As in `pontryagin_cov.ocp.verify.build_result`.
    """

    tol: float = 1e-8
    max_nodes: int = 5000
    tolerances: object = None
    raise_on_failure: bool = False
    warn: bool = True


def solve_boundary_arc(problem, seed, contacts, settings=BoundarySettings(), seed_name="penalty"):
    """The exact extremal with boundary arcs on circles (and touch points).

    Parameters
    ----------
    problem : SliceProblem
    seed : SliceResult or callable
        A solution of the slice with costates (a penalty solution, typically):
        ``seed(t)`` or ``seed.sol(t)`` returns ``y`` (8, m), ``seed.tf`` its
        final time.
    contacts : list of Contact
        From `pontryagin_cov.ocp.contacts.detect_contacts` on the seed; circle
        contacts of kind ``'boundary'`` become boundary arcs from
        ``t_start`` to ``t_end`` (see `arc_structure`).
    settings : BoundarySettings
        The solve's tolerance and mesh limit, the accepted violation and
        ``max |H|``, and how a failure is reported.
    seed_name : str
        Kept as the result's ``seed``.

    Returns
    -------
    SliceResult
        ``method='indirect'``; ``arcs`` lists free arcs, touch points (with
        ``nu``) and boundary arcs (``multiplier``: ``pi0``, ``pi1`` and the
        dense ``eta`` statistics). ``hamiltonian`` and ``max_hamiltonian``
        are those of the arc-wise Hamiltonian (``H_b`` on boundary arcs),
        ``H_jumps`` the jumps of H at the junctions. Success needs
        `solve_bvp` success, positive durations, every ``nu >= 0`` and
        ``eta >= 0`` (dense), the violation and ``max |H|`` within
        ``tolerances``.
    """
    started = time.perf_counter()
    tol, max_nodes = settings.tol, settings.max_nodes
    tols = settings.tolerances or Tolerances()
    sol = seed.sol if hasattr(seed, "sol") and callable(seed.sol) else seed
    tf = float(seed.tf)
    structure = _refine_boundary_times(problem, sol, tf, arc_structure(problem, contacts))
    ridden = _merged_rides(problem, sol, structure)
    solve = {"tol": tol, "max_nodes": max_nodes, "tolerances": tols, "started": started}
    report = {"raise_on_failure": settings.raise_on_failure, "warn": settings.warn,
              "seed": seed_name}
    if ridden != structure:
        # One ride on a circle that the seed's ripples split (see `_merged_rides`): solved
        # as one boundary arc first, as the seed read it when that does not verify.
        res = _solve_structure(problem, (sol, tf), ridden, solve,
                               dict(report, raise_on_failure=False, warn=False))
        if res.success:
            return res
    return _solve_structure(problem, (sol, tf), structure, solve, report)


def _solve_structure(problem, seed, structure, solve, report):
    """`solve_boundary_arc` of one arc structure (its times refined) from ``seed``, ``(sol,
    tf)``: the judged result. ``solve``: ``tol``, ``max_nodes``, ``tolerances`` and the time
    the solve ``started``; ``report``: `_judged`'s."""
    sol, tf = seed
    tol, max_nodes, tols, started = (solve[k] for k in ("tol", "max_nodes", "tolerances",
                                                        "started"))
    if any(problem.constraints[item[1]].moving for item in structure):
        bvp = MovingBoundaryArcBVP(problem, structure)
    else:
        bvp = BoundaryArcBVP(problem, structure)
    bvp.check_square()
    tau, Y, p = bvp.initial_guess(sol, tf, structure)
    # durations as logarithms with a free final time, as in the multi-arc solve
    logs = LogDurations(bvp) if problem.tf is None else LogDurations.identity(bvp)
    res = solve_bvp_within(BVP(logs.fun, logs.bc, logs.fun_jac_blocks, logs.bc_jac,
                               logs.block_params), (tau, Y, logs.logs(p)), tol=tol,
                           max_nodes=max_nodes)
    res.p = logs.params(res.p)
    # A failed solve may end on overflowed values: measuring it is as quiet as its
    # iterations were (`quiet_iterates`), and it is reported as failed all the same.
    with contextlib.nullcontext() if res.success else quiet_iterates():
        return _judged(problem, bvp, res, tols, report, started)


def _judged(problem, bvp, res, tols, report, started):
    """The `SliceResult` of a boundary-arc solve ``res``: its checks (durations,
    ``nu``, ``eta``), the jumps of H, and `build_result` (``report``: its
    ``raise_on_failure``, ``warn`` and the result's ``seed``)."""
    T = res.p[: bvp.n_arcs]
    traj = bvp.trajectory(res)
    why = []
    if not res.success:
        why.append(f"solve_bvp: {res.message}")
    if np.any(T <= 0):
        why.append(f"an arc of duration {float(np.min(T)):.3g} <= 0")
    elif np.any(T < COLLAPSED * np.sum(T)):
        # in log durations an arc that should vanish shrinks towards 0+ instead of
        # crossing it: its structure (two junctions at one time) is not this one
        why.append(f"a collapsed arc: duration {float(np.min(T)):.3g} of {float(np.sum(T)):.3g}")
    arcs = bvp.arcs(res, traj) if np.all(T > 0) else []
    for a in arcs:
        if a.kind == "touch" and a.multiplier < -NU_TOL:
            why.append(f"nu = {a.multiplier:.3g} < 0 at t = {a.t_start:.6g}")
        if a.kind == "boundary":
            m = a.multiplier
            if m["eta_min"] < -ETA_TOL * max(1.0, m["eta_max"]):
                why.append(f"eta = {m['eta_min']:.3g} < 0 on the boundary arc of {a.constraint}")
    jumps = []
    if np.all(T > 0):
        for k in range(traj.junctions.size):
            left, right = traj.limits(k)
            t_k = float(traj.junctions[k])
            jumps.append(float(bvp.arc_H(k + 1, right, t_k) - bvp.arc_H(k, left, t_k)))
    violation = dense_violation(problem, traj, traj.tf) if np.all(T > 0) else None
    converged = not why
    kinds = [j[0] for j in bvp.junctions]
    message = (f"exact extremal: {kinds.count('entry')} boundary arc(s), "
               f"{kinds.count('touch')} touch point(s)" if converged else reasons_phrase(why, shown=2))
    # H is arc-wise (H_b on a boundary arc): judged as a function of time.
    H_of_t = (lambda t: bvp.hamiltonian(traj, t)) if np.all(T > 0) else None
    # with a moving disc H is not constant: judged against the conditions' prediction
    H_ref = bvp.hamiltonian_reference(res, traj) if np.all(T > 0) else None
    result = build_result(problem, SolverOutput(traj, "indirect", converged, message,
                                                violation=violation, H_of_t=H_of_t,
                                                H_reference=H_ref,
                                                stage="boundary-arc solve"), tolerances=tols,
                          report=FailureReport(report["raise_on_failure"], report["warn"],
                                               "boundary-arc solve failed"),
                          niter=res.niter, n_nodes=res.x.size, continuation_steps=0,
                          arcs=arcs, seed=report["seed"], H_jumps=jumps)
    result["solve_time"] = time.perf_counter() - started
    return result


def junction_times_valid(problem, seed, contacts):
    """Whether the junction times `solve_boundary_arc` would start from increase strictly in (0, tf)."""
    sol = seed.sol if hasattr(seed, "sol") and callable(seed.sol) else seed
    tf = float(seed.tf)
    structure = _refine_boundary_times(problem, sol, tf, arc_structure(problem, contacts))
    times = []
    for item in structure:
        times += [item[2]] if item[0] == "touch" else [item[2], item[3]]
    return bool(np.all(np.diff(np.concatenate([[0.0], times, [tf]])) > 0))


def _arc_H(bvp, i, y):
    kind, index = bvp.arc_kinds[i]
    if kind == "free":
        return float(bvp.num.H(y[:, None])[0])
    return float(bvp.eqs[index]("H_b", y[:, None])[0, 0])


def _merged_rides(problem, sol, structure, n=401):
    """The structure with each run of boundary arcs on one circle that the seed rides as one.

    A coarse direct seed rides a circle with ripples between its collocation
    nodes: where it bulges out by more than the detection band, one ride
    reads as two boundary contacts of the circle, and the structure of two
    boundary arcs with a free arc between them does not solve (measured on
    the 20 x 20 field, seed 3, sweep 26: a 16-node seed 1.4e-4 off the circle
    between its two contacts, against the band's 1e-4; the solve failed, and
    so did that of a 40-node seed, 1.0e-4 off; the segmented seed's single
    contact verified at the same J to 4e-5). A path that leaves a circle and
    comes back to it runs outside the chord between the two points, which
    lies the chord's sagitta off the circle at its middle; two consecutive
    boundary arcs of one circle, nothing between them, whose seed stays
    within `RIDE_GAP` of that sagitta of the circle in the gap are joined.
    It is a structure to try: the seed's own comes after it (`solve_boundary_arc`).
    """
    out = []
    for item in structure:
        prev = out[-1] if out else None
        if (item[0] == "boundary" and prev is not None and prev[0] == "boundary"
                and prev[1] == item[1] and item[2] > prev[3]):
            c = problem.constraints[item[1]]
            rho = c.params[2]
            t = np.linspace(prev[3], item[2], n)
            pos = np.asarray(sol(t), dtype=float)[:2]
            if c.moving:  # the chord and the sagitta in the disc's frame
                pos = pos - np.array(c.centre(t))
                c = Constraint("circle", (0.0, 0.0, rho), c.name)
            half = 0.5 * float(np.hypot(*(pos[:, -1] - pos[:, 0])))
            sagitta = rho - np.sqrt(max(rho**2 - half**2, 0.0))
            if np.max(np.abs(c.distance(pos[0], pos[1]))) <= RIDE_GAP * sagitta:
                out[-1] = ("boundary", item[1], prev[2], item[3])
                continue
        out.append(item)
    return out


def _refine_boundary_times(problem, sol, tf, structure, n=8001):
    """Entry and exit of each boundary arc: the first and last time the seed is inside.

    A penalty seed dents the circle over the whole arc; the detection band
    widens the run by the approach on either side.
    """
    t = np.linspace(0.0, tf, n)
    pos = np.asarray(sol(t), dtype=float)[:2]
    out = []
    for item in structure:
        if item[0] == "boundary":
            _, index, t1, t2 = item
            d = problem.constraints[index].distance(pos[0], pos[1], t)
            inside = np.flatnonzero((d <= 0) & (t >= t1) & (t <= t2))
            if inside.size >= 2 and t[inside[-1]] - t[inside[0]] > 0.5 * (t2 - t1):
                t1, t2 = float(t[inside[0]]), float(t[inside[-1]])
            item = ("boundary", index, t1, t2)
        out.append(item)
    return out
