"""The exact extremal with touch points: one stacked multi-arc BVP and its active set.

`MultiArcBVP` is the stacked system of the arcs between touch points (where a
junction is built: `MultiArcBVP.bc`); `solve_structures` solves it from a seed
solution's contacts: each contact is lifted onto its constraint
(`_lift_seed`), the active set is updated until the solution is verified
(`_solve_exact`: every ``nu >= 0``, no violation on the dense grid), and each
group of overlapping discs is tried on both sides (each flip seeded from
the extremal of the nearer sides, `_flipped_seed`), or, with many groups,
the sides a lateral relaxation chooses by dynamic programming
(`_lateral_choice`, linear in the groups) are solved; the cheapest verified
extremal wins.
"""

from dataclasses import replace

import numpy as np
import scipy.interpolate  # noqa: F401  (solve_bvp imports it lazily: keep that out of solve times)

from .budget import BVP, solve_bvp_within
from .conditions import necessary_conditions
from .guess import FreeExtremal, free_extremal
from .problem import Circle, disc_chains
from .results import Arc, Trajectory, reasons_phrase
from .verify import cost_and_energy, dense_violation

__all__ = ["MultiArcBVP", "LogDurations", "solve_structures"]

EXACT_MAX_NODES = 300  # an exact (piecewise-cubic) solve needing more is diverging
REFINE = False  # free arcs are cubics: the collocation is exact on any mesh (collocation.py)
# A flip from the base extremal converges in a few Newton iterations or is
# left to the free seed. Measured on the 300 cases of benchmarks/bench_tail.py:
# the 39 that verified on the sides asked used 1-7 collocation Jacobians (28 of
# them 1-3), those that failed 8-21 (the free-seed flips that verified: 2-12).
WARM_UPDATES = 3  # active-set updates (2 cut off flips that verify with 3)
WARM_JACOBIANS = 8  # collocation Jacobians, all its BVP solves together
COST_TIE = 1e-9  # side choices whose J agree to this (relative) are a tie: the first one stays
NU_TOL = 1e-9  # a jump multiplier below -NU_TOL * max|nu| has the wrong sign
SMALL_GROUPS = 4  # up to this many groups of discs touched: each is flipped on its own (k + 1 solves)
LATERAL_SLOPES = 15  # lateral velocities per side at a touch of `_lateral_choice`'s programme
LATERAL_SKIP = 12  # stages one free cubic of that programme may pass without touching
LATERAL_SAMPLES = 2001  # samples of the free extremal for the stages (`_lateral_stages`)


class MultiArcBVP:
    """The exact extremal with interior touch points, as one stacked BVP.

    With contacts at ``t_1 < ... < t_K`` the trajectory has ``K + 1`` arcs. Arc
    ``i`` lasts ``T_i`` and is mapped onto ``tau in [0, 1]``; its state and
    costate ``y_i`` (8 rows) obey ``dy_i/dtau = T_i A y_i`` (the free
    equations: no constraint is active inside an arc). The stacked system has
    ``8 (K + 1)`` states and the parameters ``p = (T_0, ..., T_K, nu_1, ..., nu_K)``.

    Boundary conditions, ``9 + 10 K`` of them::

        x_0(0) = x0,   x_K(1) = xf,   H(y_K(1)) = 0  (fixed tf: T_0 + ... + T_K = tf),
        at junction j (left = y_{j-1}(1), right = y_j(0), constraint g_j):
          x_right = x_left,  lam_right = lam_left + nu_j dg_j/dx,
          g_j(x_left) = 0,   dg_j/dt(x_left) = 0.

    The last condition stands in for the continuity of H: with the jump above,
    ``H(right) - H(left) = nu_j dg_j/dt``, so for ``nu_j != 0`` the two are the
    same, but H continuity is also met by ``nu_j = 0`` at any point where the
    path merely crosses the boundary, a spurious root that Newton's method
    finds from a seed that cuts through an obstacle. Tangency excludes it; the
    continuity of H is then verified on the solution.

    Parameters
    ----------
    problem : SliceProblem
    constraint_indices : sequence of int
        Index into ``problem.constraints`` of the constraint touched at each
        junction, in time order.
    """

    def __init__(self, problem, constraint_indices):
        self.problem = problem
        self.nc = necessary_conditions()
        self.num = self.nc.numeric(problem, mu=0.0)
        self.A = self.num.A
        self.indices = list(constraint_indices)
        self.K = len(self.indices)
        self.n_arcs = self.K + 1
        self.funcs = [self._functions(problem.constraints[i]) for i in self.indices]

    def _functions(self, constraint):
        """``(g, grad g, hess g)`` of a static constraint; the six functions of
        `~pontryagin_cov.ocp.moving.MovingConditions.junction_functions` of a moving one."""
        if constraint.moving:
            from .moving import moving_conditions

            return moving_conditions().junction_functions(constraint)
        return self.nc.constraint_functions(constraint)

    # --- right-hand side -------------------------------------------------
    def fun(self, tau, Y, p):
        out = np.empty_like(Y)
        for i in range(self.n_arcs):
            s = slice(8 * i, 8 * i + 8)
            out[s] = p[i] * (self.A @ Y[s])
        return out

    def fun_jac(self, tau, Y, p):
        N, m = Y.shape
        dfdy = np.zeros((N, N, m))
        dfdp = np.zeros((N, p.size, m))
        for i in range(self.n_arcs):
            s = slice(8 * i, 8 * i + 8)
            dfdy[s, s] = p[i] * self.A[:, :, None]
            dfdp[s, i] = self.A @ Y[s]
        return dfdy, dfdp

    def fun_jac_blocks(self, tau, Y, p):
        """`fun_jac` per arc, for `~pontryagin_cov.ocp.collocation.solve_bvp_blocks`:
        ``dfdy`` (n_arcs, 8, 8, m), ``dfdp`` (n_arcs, 8, m) (arc ``i`` depends on ``T_i`` only)."""
        m = Y.shape[1]
        T = np.asarray(p[: self.n_arcs], dtype=float)
        dfdy = np.broadcast_to((T[:, None, None] * self.A)[..., None], (self.n_arcs, 8, 8, m))
        dfdp = np.einsum("ij,ajm->aim", self.A, Y.reshape(self.n_arcs, 8, m))
        return dfdy, dfdp

    block_params = property(lambda self: tuple(range(self.n_arcs)),
                            doc="The parameter each arc depends on: its duration.")

    # --- boundary conditions ---------------------------------------------
    def bc(self, ya, yb, p):
        K = self.K
        r = [ya[:4] - self.problem.x0, yb[8 * K : 8 * K + 4] - self.problem.xf,
             [self.num.final_time_condition(yb[8 * K : 8 * K + 8], np.sum(p[: self.n_arcs]))]]
        for j in range(1, K + 1):
            left = yb[8 * (j - 1) : 8 * j]
            right = ya[8 * j : 8 * j + 8]
            if len(self.funcs[j - 1]) == 6:
                r += self._moving_rows(j, left, right, p)
                continue
            g, grad_g, _ = self.funcs[j - 1]
            nu = p[self.n_arcs + j - 1]
            jump = np.zeros(4)
            jump[:2] = nu * grad_g(left[0], left[1])
            r += [right[:4] - left[:4], right[4:] - left[4:] - jump,
                  [g(left[0], left[1])], [grad_g(left[0], left[1]) @ left[2:4]]]
        return np.concatenate(r)

    def bc_jac(self, ya, yb, p):
        K, N = self.K, 8 * self.n_arcs
        M = N + p.size
        dya, dyb, dp = np.zeros((M, N)), np.zeros((M, N)), np.zeros((M, p.size))
        dya[0:4, 0:4] = np.eye(4)
        dyb[4:8, 8 * K : 8 * K + 4] = np.eye(4)
        dyb[8, 8 * K : 8 * K + 8], dp[8, : self.n_arcs] = self.num.final_time_jac(
            yb[8 * K : 8 * K + 8])
        row = 9
        for j in range(1, K + 1):
            L, R = slice(8 * (j - 1), 8 * j), slice(8 * j, 8 * j + 8)
            left = yb[L]
            if len(self.funcs[j - 1]) == 6:
                self._moving_jac(j, left, p, (dya[row : row + 10, R], dyb[row : row + 10, L],
                                              dp[row : row + 10]))
                row += 10
                continue
            _, grad_g, hess_g = self.funcs[j - 1]
            nu = p[self.n_arcs + j - 1]
            gg = grad_g(left[0], left[1])
            # state continuity
            dya[row : row + 4, R][:, :4] = np.eye(4)
            dyb[row : row + 4, L][:, :4] = -np.eye(4)
            # costate jump
            blk = dya[row + 4 : row + 8, R]
            blk[:, 4:] = np.eye(4)
            dya[row + 4 : row + 8, R] = blk
            blk = dyb[row + 4 : row + 8, L]
            blk[:, 4:] = -np.eye(4)
            blk[:2, :2] = -nu * hess_g(left[0], left[1])
            dyb[row + 4 : row + 8, L] = blk
            dp[row + 4 : row + 6, self.n_arcs + j - 1] = -gg
            # g(x_left) = 0
            blk = dyb[row + 8, L]
            blk[:2] = gg
            dyb[row + 8, L] = blk
            # tangency dg/dt = grad g . v = 0
            blk = dyb[row + 9, L]
            blk[:2] = hess_g(left[0], left[1]) @ left[2:4]
            blk[2:4] = gg
            dyb[row + 9, L] = blk
            row += 10
        return dya, dyb, dp

    def junction_time(self, j, p):
        """The slice time ``t_j = T_0 + ... + T_{j-1}`` of junction ``j`` (1-based)."""
        return float(np.sum(p[:j]))

    def _moving_rows(self, j, left, right, p):
        """The ten conditions of junction ``j`` on a moving disc, at ``t_j`` (`junction_time`):
        ``x`` continuous, ``lam+ = lam- + nu grad_x g``, ``g = 0``, ``grad_x g . v + g_t = 0``."""
        g, grad_g, _, g_t, _, _ = self.funcs[j - 1]
        t, nu = self.junction_time(j, p), p[self.n_arcs + j - 1]
        gg = grad_g(left[0], left[1], t)
        jump = np.concatenate([nu * gg, np.zeros(2)])
        return [right[:4] - left[:4], right[4:] - left[4:] - jump, [g(left[0], left[1], t)],
                [gg @ left[2:4] + g_t(left[0], left[1], t)]]

    def _moving_jac(self, j, left, p, blocks):
        """`_moving_rows`' derivatives, written into ``blocks = (dya, dyb, dp)``, the
        rows of junction ``j`` (the ``dya``, ``dyb`` columns of its right and left arcs).
        ``t_j`` depends on the durations before it: their columns get ``d/dt``."""
        dya, dyb, dp = blocks
        _, grad_g, hess_g, g_t, grad_g_t, g_tt = self.funcs[j - 1]
        t, k = self.junction_time(j, p), self.n_arcs + j - 1
        nu, x1, x2 = p[k], left[0], left[1]
        gg, hh, gtx = grad_g(x1, x2, t), hess_g(x1, x2, t), grad_g_t(x1, x2, t)
        dya[0:4, 0:4] = np.eye(4)
        dyb[0:4, 0:4] = -np.eye(4)
        dya[4:8, 4:8] = np.eye(4)
        dyb[4:8, 4:8] = -np.eye(4)
        dyb[4:6, 0:2] = -nu * hh
        dp[4:6, k] = -gg
        dyb[8, 0:2] = gg
        dyb[9, 0:2] = hh @ left[2:4] + gtx
        dyb[9, 2:4] = gg
        # d/dt_j of the jump, of g and of the tangency (mixed partials: d(grad g)/dt = grad g_t)
        dp[4:6, :j] = (-nu * gtx)[:, None]
        dp[8, :j] = g_t(x1, x2, t)
        dp[9, :j] = gtx @ left[2:4] + g_tt(x1, x2, t)

    def hamiltonian_reference(self, res):
        """``H(t)`` the conditions predict along a solution, or None without moving discs.

        ``H`` is constant on each free arc, ``H(tf) = 0`` (free ``tf``; fixed:
        ``H(tf)`` itself), and at a touch of a moving disc it jumps by
        ``H(t_j+) - H(t_j-) = -nu_j g_t`` (`~pontryagin_cov.ocp.moving`): so
        ``H(t) = H(tf) + sum_{t_j > t} nu_j g_t(x(t_j), t_j)``, returned as
        the offset from ``H(tf)`` (`~pontryagin_cov.ocp.verify.SolverOutput`'s
        ``H_reference``).
        """
        moving = [j for j in range(1, self.K + 1) if len(self.funcs[j - 1]) == 6]
        if not moving:
            return None
        times, jumps = [], []
        for j in moving:
            left = res.sol(np.array([1.0]))[8 * (j - 1) : 8 * j, 0]
            t = self.junction_time(j, res.p)
            times.append(t)
            jumps.append(-res.p[self.n_arcs + j - 1] * self.funcs[j - 1][3](left[0], left[1], t))
        times, jumps = np.array(times), np.array(jumps)
        return lambda t: -np.sum(jumps[None, :] * (times[None, :] > np.asarray(t)[:, None]),
                                 axis=1)

    def hamiltonian_jumps(self, res):
        """``[(t_j, H(t_j+) - H(t_j-), -nu_j g_t)]`` at every junction: the jump of the
        solution's ``H`` and the one the conditions predict (0 at a static constraint)."""
        out = []
        for j in range(1, self.K + 1):
            left = res.sol(np.array([1.0]))[8 * (j - 1) : 8 * j, 0]
            right = res.sol(np.array([0.0]))[8 * j : 8 * j + 8, 0]
            t, nu = self.junction_time(j, res.p), res.p[self.n_arcs + j - 1]
            predicted = (-nu * self.funcs[j - 1][3](left[0], left[1], t)
                         if len(self.funcs[j - 1]) == 6 else 0.0)
            H = self.num.H(np.column_stack([left, right]))
            out.append((t, float(H[1] - H[0]), float(predicted)))
        return out

    # --- guess and solution ------------------------------------------------
    def initial_guess(self, seed, tf, times, nus, n=11):
        """Stacked ``(tau, Y, p)`` from a seed trajectory and contact times."""
        edges = np.concatenate([[0.0], times, [tf]])
        T = np.diff(edges)
        tau = np.linspace(0.0, 1.0, n)
        if (isinstance(seed, Trajectory) and len(seed.pieces) == self.n_arcs
                and np.allclose(seed.durations, T, rtol=0.0, atol=1e-12 * tf)):
            # Arcs of the seed's own: both limits at each junction are kept.
            Y = np.vstack([piece(tau) for piece in seed.pieces])
        else:
            Y = np.vstack([seed(edges[i] + tau * T[i]) for i in range(self.n_arcs)])
        return tau, Y, np.concatenate([T, np.maximum(nus, 0.0)])

    def trajectory(self, res):
        """The stacked solution as a `Trajectory` in physical time."""
        pieces = [
            (lambda s: (lambda tau: res.sol(tau)[s]))(slice(8 * i, 8 * i + 8))
            for i in range(self.n_arcs)
        ]
        return Trajectory(pieces, res.p[: self.n_arcs], knots=[res.x] * self.n_arcs)

    def arcs(self, res):
        """The arc structure of a solution, as a list of `Arc`."""
        T = res.p[: self.n_arcs]
        nus = res.p[self.n_arcs :]
        edges = np.concatenate([[0.0], np.cumsum(T)])
        out = []
        for i in range(self.n_arcs):
            out.append(Arc("free", float(edges[i]), float(edges[i + 1])))
            if i < self.K:
                name = self.problem.constraints[self.indices[i]].name
                out.append(Arc("touch", float(edges[i + 1]), float(edges[i + 1]),
                               name, float(nus[i])))
        return out


class LogDurations:
    """A stacked multi-arc BVP solved for the logarithms of its arcs' durations.

    The unknowns are ``q = (log T_0, ..., log T_K, nu_1, ..., nu_K)``: the
    same boundary-value problem, with the same solution, whose durations
    cannot step to zero or below. The chain rule only scales the duration
    columns of the Jacobians: ``d/d(log T_i) = T_i d/dT_i``. With a fixed
    final time the durations stay linear (`identity`), so that their sum is
    ``tf`` to rounding. Any BVP with ``fun``, ``bc``, ``fun_jac_blocks``,
    ``bc_jac``, ``n_arcs`` and ``block_params`` (durations first in ``p``)
    can be wrapped.

    The boundary-arc BVP (`pontryagin_cov.ocp.boundary`) is solved this way;
    the touch-point solve of `_solve_exact` is not. Measured
    there: on the 300 tail cases log durations solved one case more (189)
    and gave the same J on all others, but on the 40 x 40 field of
    `benchmarks/bench_scaling.py` they led the free seed of two slices to
    verified extremals 40-42 % dearer than the ones found when that solve
    fails and the direct seed takes over (J 12.058 and 11.852 against 8.464
    and 8.473: slices 17 and 88).

    Parameters
    ----------
    bvp : MultiArcBVP
    log : bool
        False: the durations themselves (``q = p``).
    """

    #: Bound on ``|log T_i|`` in the map back (``exp`` of a runaway Newton step overflows).
    MAX_LOG = 50.0

    def __init__(self, bvp, log=True):
        self.bvp = bvp
        self.n_arcs = bvp.n_arcs
        self.block_params = bvp.block_params
        self.log = log

    @classmethod
    def identity(cls, bvp):
        """The same interface with the durations themselves as unknowns (``q = p``)."""
        return cls(bvp, log=False)

    def params(self, q):
        """``p = (T, nu)`` of ``q = (log T, nu)``."""
        q = np.asarray(q, dtype=float)
        if not self.log:
            return q.copy()
        T = np.exp(np.clip(q[: self.n_arcs], -self.MAX_LOG, self.MAX_LOG))
        return np.concatenate([T, q[self.n_arcs :]])

    def logs(self, p):
        """``q = (log T, nu)`` of ``p = (T, nu)`` (every ``T_i > 0``)."""
        p = np.asarray(p, dtype=float)
        if not self.log:
            return p.copy()
        return np.concatenate([np.log(p[: self.n_arcs]), p[self.n_arcs :]])

    def _scale(self, p):
        """``dT/dq`` of the duration columns: ``T`` (or 1 for the identity)."""
        return p[: self.n_arcs] if self.log else np.ones(self.n_arcs)

    def fun(self, tau, Y, q):
        return self.bvp.fun(tau, Y, self.params(q))

    def fun_jac_blocks(self, tau, Y, q):
        p = self.params(q)
        dfdy, dfdp = self.bvp.fun_jac_blocks(tau, Y, p)
        return dfdy, dfdp * self._scale(p)[:, None, None]

    def bc(self, ya, yb, q):
        return self.bvp.bc(ya, yb, self.params(q))

    def bc_jac(self, ya, yb, q):
        p = self.params(q)
        dya, dyb, dp = self.bvp.bc_jac(ya, yb, p)
        dp[:, : self.n_arcs] *= self._scale(p)
        return dya, dyb, dp


def _circle_sides(problem, index, x):
    """Where a point inside a circle may leave it across the sweep: up or down.

    The point is moved along x2 out of the circle, and out of every circle
    whose chord at the same x1 overlaps (transitively) the first one's.
    Returns ``{'up': (i, q), 'down': (i, q)}`` with the boundary point ``q``
    and the index ``i`` of the circle it lies on, for the sides that the
    half-plane constraints (the corridor) allow.
    """
    chords = {}
    for i, c in enumerate(problem.constraints):
        if c.kind == "circle":
            a, b, rho = c.params
            if abs(x[0] - a) < rho:
                h = np.sqrt(rho**2 - (x[0] - a) ** 2)
                chords[i] = (b - h, b + h)
    lo, hi = chords.get(index, (x[1], x[1]))
    lo_i = hi_i = index
    grown = True
    while grown:
        grown = False
        for i, (clo, chi) in chords.items():
            if clo < hi and chi > lo and (clo < lo or chi > hi):
                if clo < lo:
                    lo, lo_i = clo, i
                if chi > hi:
                    hi, hi_i = chi, i
                grown = True
    halfplanes = [c for c in problem.constraints if c.kind == "halfplane"]
    sides = {"up": (hi_i, np.array([x[0], hi])), "down": (lo_i, np.array([x[0], lo]))}
    return {k: (i, q) for k, (i, q) in sides.items()
            if all(c.g(q[0], q[1]) >= 0 for c in halfplanes)}


def _circle_groups(problem):
    """Group label of each circle constraint: overlapping discs share a label (their first)."""
    idx = [i for i, c in enumerate(problem.constraints) if c.kind == "circle"]
    groups = disc_chains([Circle(*problem.constraints[i].params) for i in idx], touching=False)
    return {idx[k]: idx[g[0]] for g in groups for k in g}


def _lift_seed(problem, seed, tf, contacts, flips=()):
    """Move a seed onto its contacts: each contact point is pushed to the constraint.

    A seed that cuts through an obstacle (the free extremal) is shifted, at each
    contact time ``t_c``, by the offset ``d_c`` from its position to a boundary
    point across the sweep (`_circle_sides`), blended in and out by cubic
    Hermite ramps that reach neighbouring contacts (or the ends) with zero
    offset and zero slope. Positions get ``d_c phi(t)`` and velocities
    ``d_c phi'(t)``; costates are kept. The contacts of a group of overlapping
    discs all pass on one side: the nearer side of its deepest contact, or the
    other one for the groups listed in ``flips``.

    Returns
    -------
    lifted : callable or None
        None when a side asked for is not allowed (a corridor edge is in the way).
    contacts : list of Contact
        With the index of the circle each contact was moved onto.
    """
    groups = _circle_groups(problem)
    points = [seed(np.array([c.t]))[:2, 0] for c in contacts]
    direction = _group_sides(problem, contacts, points, groups, flips)
    offsets, placed, envelope = [], [], {}
    for c, x in zip(contacts, points):
        con = problem.constraints[c.index]
        d = float(con.distance(x[0], x[1], c.t))
        if con.kind == "circle" and groups[c.index] in direction:
            sides = _circle_sides(problem, c.index, x)
            side = direction[groups[c.index]]
            if side not in sides:
                return None, contacts
            index, q = sides[side]
            # A group passed on one side touches it where its envelope is
            # highest (passing above) or lowest (below): keep that contact only.
            height = q[1] if side == "up" else -q[1]
            g = groups[c.index]
            if g in envelope and envelope[g][0] >= height:
                continue
            if g in envelope:
                k = envelope[g][1]
                offsets.pop(k)
                placed.pop(k)
                envelope = {h: (v, i - (i > k)) for h, (v, i) in envelope.items()}
            envelope[g] = (height, len(placed))
            offsets.append(q - x if d < 0 else np.zeros(2))
            placed.append(replace(c, index=index, name=problem.constraints[index].name))
        elif d < 0 and con.kind == "halfplane":
            offsets.append(-d * np.array(con.params[:2]))
            placed.append(c)
        elif d < 0 and con.kind in ("circle", "moving circle"):
            # a disc of no group (not passed by side), or a moving disc: out along
            # its radius, from where its centre is at the contact's time
            r = x - np.array(con.centre(c.t), dtype=float)
            offsets.append((con.params[2] - np.hypot(*r)) * r / max(np.hypot(*r), 1e-12))
            placed.append(c)
        elif d < 0:
            raise NotImplementedError(f"no lifting onto a constraint of kind {con.kind!r}")
        else:
            offsets.append(np.zeros(2))
            placed.append(c)
    return _offset_seed(seed, tf, [c.t for c in placed], offsets), placed


def _offset_seed(seed, tf, times, offsets):
    """``seed`` moved by ``offsets[k]`` (shape (2,)) at ``times[k]`` (sorted).

    Each offset is blended in and out by cubic Hermite ramps that reach the
    neighbouring times (or the ends) with zero offset and zero slope:
    positions get ``d_k phi_k(t)``, velocities ``d_k phi_k'(t)``; costates
    are kept.
    """
    edges = np.concatenate([[0.0], times, [tf]])

    def lifted(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y = np.array(seed(t), dtype=float)
        for k, off in enumerate(offsets):
            if not np.any(off):
                continue
            lo, tc, hi = edges[k], edges[k + 1], edges[k + 2]
            phi = np.zeros_like(t)
            dphi = np.zeros_like(t)
            for a, b in ((lo, tc), (hi, tc)):
                sel = (t >= min(a, b)) & (t <= max(a, b))
                s_ = (t[sel] - a) / (b - a)
                phi[sel] = s_**2 * (3 - 2 * s_)
                dphi[sel] = 6 * s_ * (1 - s_) / (b - a)
            y[:2] += off[:, None] * phi
            y[2:4] += off[:, None] * dphi
        return y

    return lifted


def _group_sides(problem, contacts, points, groups, flips):
    """The side (``'up'`` or ``'down'``) each group of discs is passed on.

    The nearer side of the group's deepest contact, or the other one for the
    groups in ``flips``.
    """
    direction = {}
    for c, x in sorted(zip(contacts, points), key=lambda cx: cx[0].depth):
        con = problem.constraints[c.index]
        if con.kind == "circle" and groups[c.index] not in direction:
            sides = _circle_sides(problem, c.index, x)
            if sides:
                near = min(sides, key=lambda k: abs(sides[k][1][1] - x[1]))
                direction[groups[c.index]] = near
    for g in flips:
        if g in direction:
            direction[g] = "down" if direction[g] == "up" else "up"
    return direction


def _flipped_seed(problem, found, group, groups):
    """A verified extremal with one group of discs moved to its other side.

    ``found`` passes every group on some side; the seed returned is its
    trajectory and costates with the junction of ``group`` moved across the
    group to the boundary point on the other side (`_circle_sides`, at the
    same ``x1``), blended in by the ramps of `_offset_seed`; every other
    junction is kept as it is (time and multiplier). A group that ``found``
    touches at several junctions keeps the one whose point on the other
    side is outermost (highest passing above, lowest below); a group it
    does not touch gets a junction where its path comes nearest to the
    group, with ``nu = 0``.

    Returns
    -------
    seed : callable or None
        None when the other side is not allowed (a corridor edge) or no
        point of the path lies across the group.
    current : list of (index, t, nu)
        The junctions of the seed, in time order.
    """
    res, bvp, traj = found[0], found[1], found[2]
    tf = traj.tf
    times = np.cumsum(res.p[: bvp.n_arcs])[:-1]
    nus = res.p[bvp.n_arcs :]
    junctions = [(i, float(t), float(nu)) for i, t, nu in zip(bvp.indices, times, nus)]
    members = [j for j in junctions if groups.get(j[0]) == group]
    if not members:
        # Where the path comes nearest to the group: a junction there.
        discs = [i for i, g in groups.items() if g == group]
        t = np.linspace(0.0, tf, 401)[1:-1]
        x = traj(t)[:2]
        dist = np.array([problem.constraints[i].distance(x[0], x[1]) for i in discs])
        k, m = np.unravel_index(np.argmin(dist), dist.shape)
        members = [(discs[k], float(t[m]), 0.0)]
    best = None
    for i, t, nu in members:
        x = traj(np.array([t]))[:2, 0]
        sides = _circle_sides(problem, i, x)
        if len(sides) < 2:  # one side only: the path is on it
            continue
        other = max(sides, key=lambda s_: abs(sides[s_][1][1] - x[1]))
        index, q = sides[other]
        height = q[1] if other == "up" else -q[1]
        if best is None or height > best[0]:
            best = (height, (index, t, nu), q - x)
    if best is None:
        return None, junctions
    _, moved, offset = best
    current = [j for j in junctions if groups.get(j[0]) != group] + [moved]
    current.sort(key=lambda j: j[1])
    times = np.array([j[1] for j in current])
    Y = traj(times)
    x, v = Y[:2], Y[2:4]
    k = current.index(moved)
    q = x[:, k] + offset
    a, b = problem.constraints[moved[0]].centre(times[k])
    tangent = np.array([-(q[1] - b), q[0] - a])
    tangent *= np.sign(tangent @ v[:, k]) / np.hypot(*tangent)
    x[:, k], v[:, k] = q, np.hypot(*v[:, k]) * tangent
    edges = np.concatenate([[0.0], times, [tf]])
    x = np.column_stack([problem.x0[:2], x, problem.xf[:2]])
    v = np.column_stack([problem.x0[2:], v, problem.xf[2:]])
    # A neighbouring junction that the moved path now clears (its cubic
    # without that junction stays outside the constraint) is dropped: the
    # active-set loop of `_solve_exact` adds it back if it is violated.
    keep = np.ones(edges.size, dtype=bool)
    for j in (k, k + 2):  # the neighbours, in the numbering of edges
        if 1 <= j <= len(current):
            lo, hi = sorted((k + 1, 2 * j - k - 1))
            arc = _cubic_seed(problem, edges[[lo, hi]], x[:, [lo, hi]], v[:, [lo, hi]])
            ts = np.linspace(edges[lo], edges[hi], 41)
            y = arc(ts)
            keep[j] = np.min(problem.constraints[current[j - 1][0]].distance(y[0], y[1],
                                                                            ts)) <= 0.0
    current = [c for c, kept in zip(current, keep[1:-1]) if kept]
    k = current.index(moved)
    edges, x, v = edges[keep], x[:, keep], v[:, keep]
    seed = _cubic_seed(problem, edges, x, v)
    return seed, _seed_multipliers(problem, seed, current,
                                   range(max(k - 1, 0), min(k + 2, len(current))))


def _seed_multipliers(problem, seed, current, which):
    """``current`` with the jump multiplier of each junction in ``which`` read off ``seed``.

    ``seed`` is a `Trajectory` of one arc between consecutive junctions; the
    multiplier is the costate jump across junction ``j`` along the
    constraint's gradient, ``nu = (lam_x(t_j+) - lam_x(t_j-)) . grad g / |grad g|^2``
    (at least 0).
    """
    nc = necessary_conditions()
    current = list(current)
    for j in which:
        left, right = seed.limits(j)
        c = problem.constraints[current[j][0]]
        gg = (c.grad(right[0], right[1], current[j][1]) if c.moving
              else nc.constraint_functions(c)[1](right[0], right[1]))
        current[j] = (current[j][0], current[j][1],
                      max(float((right[4:6] - left[4:6]) @ gg / (gg @ gg)), 0.0))
    return current


def _lateral_stages(problem, ref, groups, n=LATERAL_SAMPLES):
    """Where the free extremal ``ref`` passes each group of discs, in its own frame.

    A group is passed abreast where one of its discs' centres lies within its
    radius along the path's direction; its stage is the median of those
    sample times, ``t_g``. There, with the path's tangent ``tau`` and normal
    ``n`` (``tau`` turned left), the stage holds the group's lateral extent
    ``[lo, hi]`` (its discs' centre offsets along ``n``, minus and plus the
    radius), the discs that attain the two ends, and the lateral bounds
    ``[cl, ch]`` the half-planes (the corridor) leave there. Returns the
    stages in time order and the samples ``(t, position, velocity)``.
    """
    t = np.linspace(0.0, float(ref.tf), n)
    y = np.asarray(ref(t), dtype=float)
    pos, vel = y[:2], y[2:4]
    tau = vel / np.maximum(np.hypot(*vel), 1e-300)
    nrm = np.array([-tau[1], tau[0]])
    members = {}
    for i, g in groups.items():
        members.setdefault(g, []).append(i)
    stages = []
    for g, idx in members.items():
        abreast = []
        for i in idx:
            a, b, rho = problem.constraints[i].params
            along = tau[0] * (a - pos[0]) + tau[1] * (b - pos[1])
            k = int(np.argmin(np.abs(along)))
            if abs(along[k]) < rho and 0 < k < n - 1:
                abreast.append(k)
        if not abreast:
            continue
        k = int(np.median(abreast))
        ext = []
        for i in idx:
            a, b, rho = problem.constraints[i].params
            off = nrm[0, k] * (a - pos[0, k]) + nrm[1, k] * (b - pos[1, k])
            ext.append((off - rho, off + rho, i))
        lo, lo_i = min((e[0], e[2]) for e in ext)
        hi, hi_i = max((e[1], e[2]) for e in ext)
        cl, ch = -np.inf, np.inf
        for c in problem.constraints:
            if c.kind != "halfplane":
                continue
            dn = c.params[0] * nrm[0, k] + c.params[1] * nrm[1, k]
            d = float(c.distance(pos[0, k], pos[1, k]))
            if dn > 1e-9:
                cl = max(cl, -d / dn)
            elif dn < -1e-9:
                ch = min(ch, -d / dn)
        stages.append({"group": g, "k": k, "t": float(t[k]), "lo": lo, "hi": hi,
                       "lo_i": lo_i, "hi_i": hi_i, "cl": cl, "ch": ch})
    stages.sort(key=lambda st: st["t"])
    return stages, (t, pos, vel)


def _hermite(h, y0, v0, y1, v1, s):
    """The cubic through ``(0, y0, v0)`` and ``(h, y1, v1)`` at ``t = s h``."""
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * v0
            + (3 * s2 - 2 * s3) * y1 + (s3 - s2) * h * v1)


def _hermite_energy(h, y0, v0, y1, v1):
    """``int_0^h y''^2 dt`` of that cubic."""
    d = y1 - y0
    return (4.0 / h * (v0 * v0 + v0 * v1 + v1 * v1) - 12.0 / h**2 * d * (v0 + v1)
            + 12.0 / h**3 * d * d)


def _lateral_choice(problem, groups):
    """Sides of the groups of discs from a lateral relaxation, by dynamic programming.

    The relaxation: with ``tf`` held at the free extremal's ``f``, a path
    ``f + d`` (``d = d' = 0`` at both ends) costs exactly ``J_f + (1 - w)
    int |d''|^2`` (``f`` is stationary for that fixed time, and J is
    quadratic), and the discs are kept only at their stages
    (`_lateral_stages`), as a lateral offset ``d . n`` outside the group's
    extent and inside the corridor, with ``d`` along ``n``. Its optimum
    touches some stages at an end of their extent and is one free cubic
    between touches; the programme runs over the touches in time order, with
    the lateral velocity at a touch on a grid (`LATERAL_SLOPES` per side),
    and a cubic may pass up to `LATERAL_SKIP` stages (each on the side it
    passes, within the corridor there). Linear in the number of groups.
    It is a heuristic for the exact problem (not a bound): its sides seed one
    exact solve, which verifies what it finds.

    Returns
    -------
    None, or (sides, junctions)
        ``sides``: ``{group: 'up' or 'down'}`` (as in `_group_passes`) for
        the groups with a stage; ``junctions``: ``(index, t, q, v)`` of each
        touch, the disc's extreme point ``q`` along the normal and the
        velocity ``v`` along the path (tangent to the disc there), in time order.
    """
    ref = free_extremal(problem)
    stages, (t, pos, vel) = _lateral_stages(problem, ref, groups)
    G = len(stages)
    if G == 0:
        return None
    T = np.concatenate([[0.0], [st["t"] for st in stages], [ref.tf]])
    extent = max(max(abs(st["lo"]), abs(st["hi"])) for st in stages)
    slope = 3.0 * extent / max(float(np.min(np.diff(T))), 1e-12)
    q = np.linspace(-1.0, 1.0, LATERAL_SLOPES)
    grid = slope * np.sign(q) * q**2
    m = 2 * LATERAL_SLOPES  # states of a stage: (side, velocity); side 0 touches hi, 1 lo
    Y, V = np.zeros((G + 2, m)), np.zeros((G + 2, m))
    ok = np.zeros((G + 2, m), dtype=bool)
    lo = np.array([-np.inf] + [st["lo"] for st in stages] + [-np.inf])
    hi = np.array([np.inf] + [st["hi"] for st in stages] + [np.inf])
    cl = np.array([-np.inf] + [st["cl"] for st in stages] + [-np.inf])
    ch = np.array([np.inf] + [st["ch"] for st in stages] + [np.inf])
    for j, st in enumerate(stages, start=1):
        for side, y0 in ((0, st["hi"]), (1, st["lo"])):
            sl = slice(side * LATERAL_SLOPES, (side + 1) * LATERAL_SLOPES)
            Y[j, sl], V[j, sl] = y0, grid
            ok[j, sl] = st["cl"] <= y0 <= st["ch"]
    ok[0, 0] = ok[G + 1, 0] = True  # the ends: d = 0, d' = 0
    path = _lateral_programme(T, Y, V, ok, (lo, hi, cl, ch))
    if path is None:
        return None
    return _lateral_touches(problem, stages, (t, pos, vel), (T, Y, V), hi, path)


def _lateral_programme(T, Y, V, ok, bounds):
    """The dynamic programme of `_lateral_choice`: the cheapest chain of touches.

    ``T`` (G + 2): the times of the start, the stages and the end; ``Y``,
    ``V`` (G + 2, m): offset and lateral velocity of each state of a stage,
    ``ok`` which are allowed; ``bounds``: the arrays ``(lo, hi, cl, ch)`` of
    each stage (infinite at the ends). Returns the chain ``[(stage, state),
    ...]`` from the first touch to the end, or None.
    """
    lo, hi, cl, ch = bounds
    G, m = T.size - 2, Y.shape[1]
    cost = np.full((G + 2, m), np.inf)
    cost[0, 0] = 0.0
    back = np.full((G + 2, m, 2), -1, dtype=int)
    for l in range(1, G + 2):
        dst = np.flatnonzero(ok[l])
        for j in range(max(0, l - 1 - LATERAL_SKIP), l):
            src = np.flatnonzero(ok[j] & np.isfinite(cost[j]))
            if src.size == 0 or dst.size == 0:
                continue
            h = T[l] - T[j]
            if h <= 0.0:  # two stages at one time: no cubic joins them (an infinite energy)
                continue
            y0, v0 = Y[j, src][:, None], V[j, src][:, None]
            y1, v1 = Y[l, dst][None, :], V[l, dst][None, :]
            c = cost[j, src][:, None] + _hermite_energy(h, y0, v0, y1, v1)
            if l > j + 1:
                mid = np.arange(j + 1, l)[:, None, None]
                ym = _hermite(h, y0, v0, y1, v1, (T[mid] - T[j]) / h)
                feas = (((ym >= hi[mid]) | (ym <= lo[mid])) & (ym >= cl[mid])
                        & (ym <= ch[mid])).all(axis=0)
                c = np.where(feas, c, np.inf)
            best = np.argmin(c, axis=0)
            cb = c[best, np.arange(dst.size)]
            better = cb < cost[l, dst]
            cost[l, dst[better]] = cb[better]
            back[l, dst[better], 0] = j
            back[l, dst[better], 1] = src[best[better]]
    if not np.isfinite(cost[G + 1, 0]):
        return None
    path, l, state = [], G + 1, 0
    while l > 0:
        path.append((l, state))
        l, state = back[l, state]
    return path[::-1]


def _lateral_touches(problem, stages, samples, states, hi, path):
    """``(sides, junctions)`` of `_lateral_choice` from the programme's chain ``path``
    (``samples``: ``(t, pos, vel)`` of the free extremal; ``states``: the programme's
    ``(T, Y, V)``, see `_lateral_programme`)."""
    t, pos, vel = samples
    T, Y, V = states
    G = len(stages)
    sides, junctions, (j, sj) = {}, [], (0, 0)

    def side_of(st, positive):  # the normal (tau turned left) points up where x1 grows
        return "up" if positive == (vel[0, st["k"]] >= 0.0) else "down"

    for l, state in path:
        h = T[l] - T[j]
        for mid in range(j + 1, l):
            ym = _hermite(h, Y[j, sj], V[j, sj], Y[l, state], V[l, state], (T[mid] - T[j]) / h)
            sides[stages[mid - 1]["group"]] = side_of(stages[mid - 1], ym >= hi[mid])
        if l <= G:
            st = stages[l - 1]
            positive = state < LATERAL_SLOPES
            sides[st["group"]] = side_of(st, positive)
            index = st["hi_i"] if positive else st["lo_i"]
            a, b, rho = problem.constraints[index].params
            k = st["k"]
            speed = np.hypot(*vel[:, k])
            tau = vel[:, k] / speed
            # The touch: where the disc's tangent runs along the relaxed path's
            # direction there (forward speed, lateral velocity), on its side.
            d = speed * tau + V[l, state] * np.array([-tau[1], tau[0]])
            d /= np.hypot(*d)
            centre = np.array([a, b])
            point = centre + (rho if positive else -rho) * np.array([-d[1], d[0]])
            tj = t[k] + float(tau @ (point - pos[:, k])) / speed
            junctions.append((index, tj, point, np.hypot(speed, V[l, state]) * d))
        j, sj = l, state
    junctions.sort(key=lambda jn: jn[1])
    return sides, junctions


def _side_note(n_verified, flipped, lateral):
    """The message of `solve_structures`: what was searched, and how many side choices verified.

    ``flipped``: each group was tried on its other side; ``lateral``: the
    lateral relaxation's sides were solved (True: verified, False: not),
    or None (not solved: the same as a choice above, or not tried).
    """
    note = "exact multi-arc extremal"
    searched = ["the nearer sides"] + (["each group on its other side"] if flipped else [])
    if lateral is not None:
        searched.append("the lateral relaxation's sides" + ("" if lateral else
                                                             " (which did not verify)"))
    if n_verified > 1 or lateral is False:
        note += (f" (the cheapest of {n_verified} verified side choices; searched: "
                 f"{', '.join(searched)})")
    return note


def _solved_already(sides, base_sides, flipped):
    """Whether ``sides`` are the base's, or the base's with one group of ``flipped`` on its other side."""
    differ = [g for g, side in sides.items() if base_sides.get(g) != side]
    return not differ or (len(differ) == 1 and differ[0] in flipped)


def _solve_lateral(problem, choice, kw):
    """`_solve_exact` from the sides of `_lateral_choice`: ``(found, why)``.

    The seed is the free cubic between consecutive touches of the programme
    (`_cubic_seed`), with the multipliers its costate jumps give.
    """
    _, junctions = choice
    tf = free_extremal(problem).tf
    edges = np.concatenate([[0.0], [jn[1] for jn in junctions], [tf]])
    if not np.all(np.isfinite(edges)) or not all(
            np.all(np.isfinite(jn[2])) and np.all(np.isfinite(jn[3])) for jn in junctions):
        return None, "a touch where the free extremal stops (no direction there)"
    if not junctions or np.any(np.diff(edges) <= 0.0):
        return None, "its touches are not strictly inside (0, tf)"
    x = np.column_stack([problem.x0[:2]] + [jn[2] for jn in junctions] + [problem.xf[:2]])
    v = np.column_stack([problem.x0[2:]] + [jn[3] for jn in junctions] + [problem.xf[2:]])
    seed = _cubic_seed(problem, edges, x, v)
    current = _seed_multipliers(problem, seed, [(jn[0], jn[1], 0.0) for jn in junctions],
                                range(len(junctions)))
    return _solve_exact(problem, seed, tf, [], kw, current)


def _cubic_seed(problem, edges, x, v):
    """Free extremal arcs through given states: a cubic in each ``[edges[i], edges[i+1]]``.

    ``x``, ``v`` (2, n) are the positions and velocities at ``edges`` (n).
    Each arc is the closed-form extremal between its end states in its
    duration (`~pontryagin_cov.ocp.guess.FreeExtremal` with that ``tf``), with
    its costates, so it solves the free equations exactly; only the junction
    conditions are left to Newton's method.
    """
    T = np.diff(edges)
    states = np.vstack([x, v])
    arcs = [FreeExtremal(states[:, i], states[:, i + 1], problem.w, tf=T[i])
            for i in range(T.size)]
    return Trajectory([(lambda ext: (lambda tau: ext(np.asarray(tau) * ext.tf)))(ext)
                       for ext in arcs], T)


def _nu_estimate(problem, seed, contact, nc):
    """Jump multiplier suggested by a seed: the costate change across the contact."""
    c = problem.constraints[contact.index]
    a, b = contact.t_start, contact.t_end
    width = max(b - a, 1e-9)
    ya, yb = seed(np.array([max(a - width, 0.0), b + width])).T
    ym = seed(np.array([contact.t]))[:, 0]
    if c.moving:  # the gradient where the disc is at the contact's time
        gg = c.grad(ym[0], ym[1], contact.t)
    else:
        gg = nc.constraint_functions(c)[1](ym[0], ym[1])
    return max(float((yb[4:6] - ya[4:6]) @ gg / max(gg @ gg, 1e-300)), 0.0)


def _solve_exact(problem, seed, tf, contacts, kw, current=None):
    """Active-set loop on the touch points.

    ``kw``: the solve's ``tol``, ``max_nodes`` and ``tolerances``, and optionally
    ``max_updates`` (active-set updates, default 6), ``flips`` (the groups
    `_lift_seed` passes on their other side), ``max_jacobians`` (a work budget
    of the whole loop, in collocation Jacobians; default:
    `~pontryagin_cov.ocp.budget.BVP_WORK` per BVP solve) and ``prune``
    (default True: solve once more without the junctions whose multiplier is
    zero). ``current``: the junctions ``(index, t, nu)`` of a seed already on
    its contacts (used as it is, no lifting).

    Returns ``((res, bvp, trajectory, niter, dense_violation), message)``, or
    ``(None, why)``.
    """
    if current is not None:
        current, guess_seed = list(current), seed
    else:
        guess_seed, contacts = _lift_seed(problem, seed, tf, contacts, kw.get("flips", ()))
        if guess_seed is None:
            return None, "no other side to pass on"
        nc = necessary_conditions()
        current = [(c.index, c.t, _nu_estimate(problem, seed, c, nc)) for c in contacts]
    loop = {"niter": 0, "calls": 0, "jacobians": 0, "seed": guess_seed, "tf": tf}
    for _ in range(kw.get("max_updates", 6)):
        current.sort(key=lambda c: c[1])
        times = np.array([c[1] for c in current])
        if np.any(np.diff(np.concatenate([[0.0], times, [loop["tf"]]])) <= 0):
            return None, "contact times are not strictly inside (0, tf)"
        bvp = MultiArcBVP(problem, [c[0] for c in current])
        res = _exact_step(bvp, current, times, kw, loop)
        T, nus = res.p[: bvp.n_arcs], res.p[bvp.n_arcs:]
        if not res.success or np.any(T <= 0):
            return None, _failed_solve(res, T)
        traj = bvp.trajectory(res)
        loop["seed"], loop["tf"] = traj, traj.tf
        # Wrong-sign multiplier: that contact is not active; drop the worst one.
        if np.any(nus < -NU_TOL * max(1.0, float(np.max(np.abs(nus))))):
            k = int(np.argmin(nus))
            current.pop(k)
            current = [(i, t_, max(nu, 0.0)) for (i, _, _), t_, nu in
                       zip(current, _junction_times(T, k), np.delete(nus, k))]
            if not current:
                return None, "every multiplier had the wrong sign"
            continue
        worst, per = dense_violation(problem, traj, traj.tf)
        if worst <= kw["tolerances"].constraint:
            found = (res, bvp, traj, loop["niter"], (worst, per))
            return _pruned(problem, found, current, kw, loop), "exact multi-arc extremal"
        # An unlisted violation: add it as a contact and solve again.
        name, (dmin, tmin) = min(per.items(), key=lambda kv: kv[1][0])
        index = next(i for i, c in enumerate(problem.constraints) if c.name == name)
        edges = np.cumsum(T)[:-1]
        current = [(i, float(t_), float(nu)) for (i, _, _), t_, nu in zip(current, edges, nus)]
        if any(i == index and abs(t_ - tmin) < 1e-6 * traj.tf for i, t_, _ in current):
            return None, f"{name} violated by {-dmin:.3g} at a listed contact"
        current.append((index, tmin, 0.0))
    return None, "active-set updates did not settle"


def _exact_step(bvp, current, times, kw, loop):
    """One BVP solve of `_solve_exact`'s loop, from ``loop``'s seed, its work counted there."""
    tau, Y, p = bvp.initial_guess(loop["seed"], loop["tf"], times, [c[2] for c in current])
    calls = [0]

    def counted(*args):
        calls[0] += 1
        return bvp.fun_jac_blocks(*args)

    # Every arc of an exact extremal is a cubic, which the collocation
    # solves exactly on a coarse mesh: a solve that needs many nodes is
    # diverging, so it is cut short.
    # On T itself, not log T (measured: see `LogDurations`).
    budget = {}
    if kw.get("max_jacobians") is not None:  # one Jacobian: nodes and midpoints, 8 states per arc
        budget["work"] = ((kw["max_jacobians"] - loop["jacobians"]) * (2 * tau.size - 1)
                          * Y.shape[0] * 8)
    res = solve_bvp_within(BVP(bvp.fun, bvp.bc, counted, bvp.bc_jac, bvp.block_params),
                           (tau, Y, p), tol=kw["tol"],
                           max_nodes=min(kw["max_nodes"], EXACT_MAX_NODES),
                           refine=REFINE, **budget)
    loop["calls"] += calls[0]
    loop["jacobians"] = loop["calls"] // 2
    loop["niter"] += res.niter
    return res


def _pruned(problem, found, current, kw, loop):
    """A verified extremal of `_solve_exact` solved once more without its junctions of
    ``nu = 0`` (inactive), where it has some and ``kw`` asks for it (``prune``); else itself."""
    res, bvp, traj = found[:3]
    T, nus = res.p[: bvp.n_arcs], res.p[bvp.n_arcs:]
    tol_c = kw["tolerances"].constraint
    if not kw.get("prune", True) or len(current) <= 1 or not np.any(nus <= tol_c):
        return found
    keep = nus > tol_c
    edges = np.cumsum(T)[:-1]
    pruned = [(i, float(t_), float(nu)) for (i, _, _), t_, nu, k in
              zip(current, edges, nus, keep) if k]
    budget = kw.get("max_jacobians")
    again, _ = _solve_exact(problem, traj, traj.tf, [], dict(
        kw, max_updates=1, prune=False,
        max_jacobians=None if budget is None else budget - loop["jacobians"]), pruned)
    return found if again is None else again


def _structures(contacts, tf, long_fraction=0.05, flat=()):
    """Candidate junction structures of a seed's contacts, most likely first.

    1. One touch point per contact at its deepest time, except that a contact
       classified as a boundary arc gets two junctions, at its entry and exit.
    2. If some contact spans more than ``long_fraction * tf``: entry and exit
       junctions for each long contact. For a flat constraint (a corridor
       edge) this is exact: between two touch points at the same height with
       zero normal velocity, the free arc is the boundary arc itself (x2
       constant, u2 = 0), so a boundary arc of a half-plane needs no extra
       conditions beyond its entry and exit junctions.
    3. If some contact with a half-plane (``flat``: the indices of the
       problem's half-planes) classified as a boundary arc is no longer than
       ``long_fraction * tf``: that contact as one touch point at its deepest
       time. A touch of a corridor edge stays within the seed's band of it
       for a while (``x2 = hi - a (t - t1)^2 / 2`` is within 1e-4 of it for
       ``|t - t1| < sqrt(2e-4 / a)``, 0.02 s at ``a = 0.4``), and reads as a
       short boundary arc, whose structure then asks for an arc of zero length
       (measured on case 135 of ``bench_tail.py --cases hard``: the two
       junctions' solve never converged, the touch point's verified).
    """
    def split(c):
        return [replace(c, t=c.t_start, kind="touch"), replace(c, t=c.t_end, kind="touch")]

    def long(c):
        return c.t_end - c.t_start > long_fraction * tf

    first = []
    for c in contacts:
        first += split(c) if c.kind == "boundary" else [c]
    out = [first]
    if any(long(c) for c in contacts):
        second = []
        for c in contacts:
            second += split(c) if long(c) else [c]
        if second != first:
            out.append(second)
    def short_flat(c):
        return c.kind == "boundary" and not long(c) and c.index in flat

    if any(short_flat(c) for c in contacts):
        touches = [replace(c, kind="touch") if short_flat(c) else c for c in contacts]
        third = []
        for c in touches:
            third += split(c) if c.kind == "boundary" else [c]
        if all(third != o for o in out):
            out.append(third)
    return out


def solve_structures(problem, seed, tf, contacts, *, quick=False, **kw):
    """Solve the candidate structures of `_structures`; the cheapest verified one wins.

    Each structure is solved as seeded (the nearer side of each group of
    overlapping discs), and, with at most `SMALL_GROUPS` groups touched (or
    ``quick``), with each group passed on its other side (`_lift_seed` with
    ``flips``): the nearer side is not always the cheaper one, for instance
    when a second obstacle squeezes the path on that side. A flip is seeded
    from the verified extremal of the nearer sides (`_flipped_seed`), and
    from the free seed lifted anew when that fails or lands on other sides
    than asked (`_group_passes`). The first structure also gets the sides of
    the lateral relaxation (`_lateral_choice`, `_solve_lateral`), unless
    they are the base's or one of its flips, and with flips only where
    some side choice verified; with more groups these two side choices are all
    that is solved (flipping each group is k + 1 solves of size k). The
    cheapest verified extremal of the first structure that has one is
    returned, its message naming what was searched; side choices as cheap
    to ``COST_TIE`` are a tie, won by the first. ``quick``: only the first
    structure, with at most two active-set updates per side choice but the
    lateral one (for a guess, which either fits or is not worth more).

    Parameters
    ----------
    problem : SliceProblem
    seed : callable
        ``seed(t)`` returns ``y`` (8, m): the solution whose contacts seed the solve.
    tf : float
        Final time of the seed.
    contacts : list of Contact
        From `~pontryagin_cov.ocp.contacts.detect_contacts` on the seed.
    quick : bool
        Only the first structure, with at most two active-set updates.
    **kw
        ``tol``, ``max_nodes``, ``tolerances`` of `_solve_exact`.

    Returns
    -------
    found : tuple or None
        ``(res, bvp, trajectory, niter, dense_violation)`` of the winner.
    message : str
        What was found, or why nothing verified.
    """
    search = _SideSearch(problem, seed, tf, dict(kw, max_updates=2) if quick else kw, kw)
    flat = {i for i, c in enumerate(problem.constraints) if c.kind == "halfplane"}
    structures = _structures(contacts, tf, flat=flat)
    for n_structure, structure in enumerate(structures[:1] if quick else structures):
        verified, flipped, lateral_solved = search.structure(structure, n_structure == 0, quick)
        best, best_cost = None, np.inf
        for found in verified:
            cost = _extremal_cost(problem, found)
            # A side choice as cheap as the best to rounding (mirror images:
            # a disc on the straight line) does not displace it.
            if best is None or cost < best_cost - COST_TIE * max(1.0, abs(best_cost)):
                best, best_cost = found, cost
        if best is not None:
            return best, _side_note(len(verified), flipped, lateral_solved)
    return None, _none_verified(search.whys)


class _SideSearch:
    """The side choices of `solve_structures`, solved structure by structure.

    ``kw``: `_solve_exact`'s settings of the flips, ``lateral_kw`` those of the
    lateral relaxation's sides; ``whys`` collects why each choice failed.
    """

    def __init__(self, problem, seed, tf, kw, lateral_kw):
        self.problem, self.seed, self.tf = problem, seed, tf
        self.kw, self.lateral_kw = kw, lateral_kw
        self.groups = _circle_groups(problem)
        self.whys = []

    def structure(self, structure, first, quick):
        """The verified extremals of one structure: ``(verified, flipped, lateral_solved)``
        (``first``: the first structure, the one the lateral sides are solved for)."""
        groups = self.groups
        touched = sorted({groups[c.index] for c in structure if c.index in groups})
        one_by_one = len(touched) <= SMALL_GROUPS or quick  # a guess's own sides: flipped as before
        base = base_sides = lateral_solved = None
        verified = []
        for flip in [()] + ([(g,) for g in touched] if one_by_one else []):
            candidates, why = self.flip(structure, flip, base, base_sides)
            if flip == () and candidates:
                base = candidates[0]
                base_sides = _group_passes(self.problem, base[2], groups)
            if not candidates:
                self.whys.append(why)
            verified += candidates
        # The sides of the lateral relaxation (`_lateral_choice`) are solved
        # once, after the flips, unless they are the base's or one flip of it.
        # With flips, only when some side choice verified: where none does,
        # the route goes on to its other seeds, as before (measured on tail
        # case 217: the lateral sides verified at J = 2.0655 and stopped the
        # route, whose direct seed leads to 1.9857).
        if first and touched and not (one_by_one and not verified):
            lateral_solved = self.lateral(base_sides, touched if one_by_one else (), verified)
        return verified, one_by_one and len(touched) > 0, lateral_solved

    def flip(self, structure, flip, base, base_sides):
        """The verified extremals of the sides ``flip`` (groups on their other side):
        ``(candidates, why)``."""
        candidates, why, in_class = [], None, False
        if flip and base is not None:
            # From the base extremal: a Newton solve or two. When it lands
            # elsewhere than the base with this group on its other side (a
            # neighbour cleared by the move passed on its other side too),
            # it is one more verified candidate, and the flip from the
            # free seed is solved as before.
            found, why = _solve_flip(self.problem, base, flip[0], self.groups, self.kw)
            if found is not None:
                candidates.append(found)
                wanted = dict(base_sides)
                wanted[flip[0]] = "down" if wanted[flip[0]] == "up" else "up"
                in_class = _group_passes(self.problem, found[2], self.groups) == wanted
        if not in_class:
            found, why = _solve_exact(self.problem, self.seed, self.tf, structure,
                                      dict(self.kw, flips=flip))
            if found is not None:
                candidates.append(found)
        return candidates, why  # the one from the free seed, the flip's last word

    def lateral(self, base_sides, flipped, verified):
        """The lateral relaxation's sides solved, unless they were (appended to ``verified``):
        True if they verified, False if not, None if not solved."""
        choice = _lateral_choice(self.problem, self.groups)
        if choice is None:
            self.whys.append("lateral sides: the relaxation has no feasible path")
            return None
        if base_sides is not None and _solved_already(choice[0], base_sides, flipped):
            return None
        found, why = _solve_lateral(self.problem, choice, self.lateral_kw)
        if found is None:
            self.whys.append(f"lateral sides: {why}")
            return False
        verified.append(found)
        return True


def _failed_solve(res, T):
    """Why a multi-arc solve is no extremal: its `solve_bvp` failed, or an arc's duration."""
    if not res.success:
        return f"multi-arc solve_bvp failed: {res.message}"
    return f"the multi-arc solve gave an arc of duration {float(np.min(T)):.3g} <= 0"


def _none_verified(whys):
    """The message of `solve_structures` when no side choice verified: its reasons, counted."""
    if not whys:
        return "no contact found"
    if len(whys) == 1:
        return whys[0]
    return f"none of {len(whys)} side choices verified: {reasons_phrase(whys)}"


def _group_passes(problem, traj, groups, n=2001):
    """The side (``'up'`` or ``'down'``) on which a path passes each group of discs.

    The side of the disc centre's ``x2`` where the path comes nearest to the group.
    """
    y = traj(np.linspace(0.0, traj.tf, n))
    near = {}
    for i, g in groups.items():
        c = problem.constraints[i]
        d = c.distance(y[0], y[1])
        k = int(np.argmin(d))
        if g not in near or d[k] < near[g][0]:
            near[g] = (d[k], "up" if y[1, k] > c.params[1] else "down")
    return {g: side for g, (_, side) in near.items()}


def _solve_flip(problem, base, group, groups, kw):
    """`_solve_exact` from the verified extremal ``base`` with ``group`` on its other side."""
    lifted, current = _flipped_seed(problem, base, group, groups)
    if lifted is None:
        return None, "no other side to pass on"
    kw = dict(kw, max_updates=min(kw.get("max_updates", 6), WARM_UPDATES),
              max_jacobians=WARM_JACOBIANS)
    return _solve_exact(problem, lifted, base[2].tf, [], kw, current)


def _extremal_cost(problem, found):
    """J of a solved multi-arc extremal (exact piecewise quadrature)."""
    return cost_and_energy(found[2], problem.w, min_intervals=1)[0]


def _junction_times(T, dropped):
    times = np.cumsum(T)[:-1]
    return np.delete(times, dropped)
