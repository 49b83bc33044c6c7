"""`solve_indirect`: a slice solved by the indirect method with `solve_bvp`.

The route, for a slice with constraints:

0. with a guess (a direct solution, say), the exact solve seeded by the
   guess's contacts;
1. the free (unconstrained) extremal, from the closed-form guess; if it
   violates no constraint on a dense grid, it is the answer, with no
   continuation at all;
2. otherwise the exact constrained extremal: the trajectory is split at the
   touch points into arcs, each mapped onto ``[0, 1]`` and stacked into one
   `solve_bvp` system with the arc durations and the jump multipliers as
   unknown parameters (`MultiArcBVP`). Its contacts are seeded from the free
   extremal (where it cuts into a constraint most deeply), and the active set
   is updated until the solution is verified: every multiplier ``nu >= 0``, no
   constraint violated anywhere (dense check), ``H = 0`` on every arc;
3. if that fails, the penalty formulation (`NumericConditions` with ``mu > 0``)
   is solved by continuation on ``mu``; its solution seeds the multi-arc
   problem again, and where it rides on a circle over an interval, the
   boundary-arc problem of `pontryagin_cov.ocp.boundary`;
4. if that fails too, the penalty solution itself is returned, marked
   ``method='penalty'``, with its measured violation.
"""

import logging
import time
from dataclasses import replace

import numpy as np
import scipy.interpolate  # noqa: F401  (solve_bvp imports it lazily: keep that out of solve times)
from scipy.integrate import solve_bvp

from .contacts import detect_contacts
from .conditions import necessary_conditions
from .guess import free_extremal
from .problem import SliceProblem
from .results import INFEASIBLE, Arc, Trajectory
from .verify import Tolerances, build_result, dense_violation

__all__ = ["solve_indirect", "MultiArcBVP", "penalty_continuation"]

logger = logging.getLogger(__name__)

_METHODS = ("auto", "exact", "penalty")
EXACT_MAX_NODES = 300  # an exact (piecewise-cubic) solve needing more is diverging
SEED_VIOLATION = 5e-3
NU_TOL = 1e-9  # a jump multiplier below -NU_TOL * max|nu| has the wrong sign
GUESS_BAND = 1e-4  # a guess's constraint counts as touched within this distance  # penalty continuation stops here when it only seeds the exact solve


def _initial_mesh(problem, guess, n=11):
    """``(tau, y, p)`` for `solve_bvp` from a guess, or from the closed form."""
    if guess is None:
        ext = free_extremal(problem)
        tau = np.linspace(0.0, 1.0, n)
        return tau, ext(tau * ext.tf), np.array([ext.tf])
    sol = getattr(guess, "sol", None)
    tf = getattr(guess, "tf", None)
    if not callable(sol) or tf is None:
        raise TypeError("`guess` must have a callable `sol(t)` and a final time `tf`.")
    tf = float(tf)
    if not np.isfinite(tf) or tf <= 0:
        raise ValueError(f"`guess.tf` must be positive and finite, got {tf!r}.")
    tau = np.linspace(0.0, 1.0, max(n, 41))
    y = np.asarray(sol(tau * tf), dtype=float)
    if y.shape != (8, tau.size) or not np.all(np.isfinite(y)):
        raise ValueError("`guess.sol(t)` must return finite values with shape (8, len(t)).")
    return tau, y, np.array([tf])


def _closed_form_trajectory(problem):
    ext = free_extremal(problem)
    return Trajectory([lambda tau: ext(tau * ext.tf)], [ext.tf])


def _guess_trajectory(guess):
    """A user's guess as a `Trajectory`-like callable with ``tf`` (validated)."""
    tau, y, p = _initial_mesh(None, guess)  # validates sol and tf
    sol, tf = guess.sol, float(p[0])

    class _Guess:
        def __call__(self, t):
            return np.asarray(sol(np.asarray(t, dtype=float)), dtype=float)

    g = _Guess()
    g.tf = tf
    return g


def _single_trajectory(res):
    return Trajectory([res.sol], [float(res.p[0])], knots=[res.x])


class MultiArcBVP:
    """The exact extremal with interior touch points, as one stacked BVP.

    With contacts at ``t_1 < ... < t_K`` the trajectory has ``K + 1`` arcs. Arc
    ``i`` lasts ``T_i`` and is mapped onto ``tau in [0, 1]``; its state and
    costate ``y_i`` (8 rows) obey ``dy_i/dtau = T_i A y_i`` (the free
    equations: no constraint is active inside an arc). The stacked system has
    ``8 (K + 1)`` states and the parameters ``p = (T_0, ..., T_K, nu_1, ..., nu_K)``.

    Boundary conditions, ``9 + 10 K`` of them::

        x_0(0) = x0,   x_K(1) = xf,   H(y_K(1)) = 0,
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
        self.funcs = [self.nc.constraint_functions(problem.constraints[i]) for i in self.indices]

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

    # --- boundary conditions ---------------------------------------------
    def bc(self, ya, yb, p):
        K = self.K
        H = lambda y: self.num.H(y[:, None])[0]  # noqa: E731
        r = [ya[:4] - self.problem.x0, yb[8 * K : 8 * K + 4] - self.problem.xf,
             [H(yb[8 * K : 8 * K + 8])]]
        for j in range(1, K + 1):
            left = yb[8 * (j - 1) : 8 * j]
            right = ya[8 * j : 8 * j + 8]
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
        dyb[8, 8 * K : 8 * K + 8] = self.num.grad_H(yb[8 * K : 8 * K + 8])
        row = 9
        for j in range(1, K + 1):
            L, R = slice(8 * (j - 1), 8 * j), slice(8 * j, 8 * j + 8)
            left, right = yb[L], ya[R]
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

    # --- guess and solution ------------------------------------------------
    def initial_guess(self, seed, tf, times, nus, n=11):
        """Stacked ``(tau, Y, p)`` from a seed trajectory and contact times."""
        edges = np.concatenate([[0.0], times, [tf]])
        T = np.diff(edges)
        tau = np.linspace(0.0, 1.0, n)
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
    """Group label of each circle constraint: overlapping discs share a label."""
    idx = [i for i, c in enumerate(problem.constraints) if c.kind == "circle"]
    parent = {i: i for i in idx}

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for m, i in enumerate(idx):
        ai, bi, ri = problem.constraints[i].params
        for j in idx[m + 1:]:
            aj, bj, rj = problem.constraints[j].params
            if np.hypot(ai - aj, bi - bj) < ri + rj:
                parent[find(i)] = find(j)
    return {i: find(i) for i in idx}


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
    times = np.array([c.t for c in contacts])
    points = [seed(np.array([c.t]))[:2, 0] for c in contacts]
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
    offsets, placed, envelope = [], [], {}
    for c, x in zip(contacts, points):
        con = problem.constraints[c.index]
        d = float(con.distance(x[0], x[1]))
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
        elif d < 0:
            r = x - np.array(con.params[:2])
            offsets.append((con.params[2] - np.hypot(*r)) * r / max(np.hypot(*r), 1e-12))
            placed.append(c)
        else:
            offsets.append(np.zeros(2))
            placed.append(c)
    times = np.array([c.t for c in placed])
    edges = np.concatenate([[0.0], times, [tf]])

    def lifted(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y = np.array(seed(t), dtype=float)
        for k, off in enumerate(offsets):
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

    return lifted, placed


def _nu_estimate(problem, seed, contact, nc):
    """Jump multiplier suggested by a seed: the costate change across the contact."""
    c = problem.constraints[contact.index]
    _, grad_g, _ = nc.constraint_functions(c)
    a, b = contact.t_start, contact.t_end
    width = max(b - a, 1e-9)
    ya, yb = seed(np.array([max(a - width, 0.0), b + width])).T
    ym = seed(np.array([contact.t]))[:, 0]
    gg = grad_g(ym[0], ym[1])
    return max(float((yb[4:6] - ya[4:6]) @ gg / max(gg @ gg, 1e-300)), 0.0)


def _solve_exact(problem, seed, tf, contacts, *, tol, max_nodes, tolerances, max_updates=6,
                 flips=(), _current=None):
    """Active-set loop on the touch points.

    Returns ``((res, bvp, trajectory, niter, dense_violation), message)``, or
    ``(None, why)``.
    """
    nc = necessary_conditions()
    pruned = _current
    if _current is not None:
        current, guess_seed = list(_current), seed
    else:
        guess_seed, contacts = _lift_seed(problem, seed, tf, contacts, flips)
        if guess_seed is None:
            return None, "no other side to pass on"
        current = [(c.index, c.t, _nu_estimate(problem, seed, c, nc)) for c in contacts]
    niter = 0
    guess_tf = tf
    for _ in range(max_updates):
        current.sort(key=lambda c: c[1])
        times = np.array([c[1] for c in current])
        if np.any(np.diff(np.concatenate([[0.0], times, [guess_tf]])) <= 0):
            return None, "contact times are not strictly inside (0, tf)"
        bvp = MultiArcBVP(problem, [c[0] for c in current])
        tau, Y, p = bvp.initial_guess(guess_seed, guess_tf, times, [c[2] for c in current])
        # Every arc of an exact extremal is a cubic, which the collocation
        # solves exactly on a coarse mesh: a solve that needs many nodes is
        # diverging, so it is cut short.
        res = solve_bvp(bvp.fun, bvp.bc, tau, Y, p, fun_jac=bvp.fun_jac, bc_jac=bvp.bc_jac,
                        tol=tol, max_nodes=min(max_nodes, EXACT_MAX_NODES))
        niter += res.niter
        T, nus = res.p[: bvp.n_arcs], res.p[bvp.n_arcs :]
        if not res.success or np.any(T <= 0):
            return None, f"multi-arc solve_bvp failed: {res.message} (durations {T})"
        traj = bvp.trajectory(res)
        # Wrong-sign multiplier: that contact is not active; drop the worst one.
        if np.any(nus < -NU_TOL * max(1.0, float(np.max(np.abs(nus))))):
            k = int(np.argmin(nus))
            current.pop(k)
            guess_seed, guess_tf = traj, traj.tf
            current = [(i, t_, max(nu, 0.0)) for (i, _, _), t_, nu in
                       zip(current, _junction_times(T, k), np.delete(nus, k))]
            if not current:
                return None, "every multiplier had the wrong sign"
            continue
        worst, per = dense_violation(problem, traj, traj.tf)
        if worst <= tolerances.constraint:
            if pruned is None and len(current) > 1 and np.any(nus <= tolerances.constraint):
                # Junctions with nu = 0 are inactive: solve once more without them.
                keep = nus > tolerances.constraint
                edges = np.cumsum(T)[:-1]
                pruned = [(i, float(t_), float(nu)) for (i, _, _), t_, nu, k in
                          zip(current, edges, nus, keep) if k]
                found, _ = _solve_exact(problem, traj, traj.tf, [], tol=tol,
                                        max_nodes=max_nodes, tolerances=tolerances,
                                        max_updates=1, _current=pruned)
                if found is not None:
                    return found, "exact multi-arc extremal"
            return (res, bvp, traj, niter, (worst, per)), "exact multi-arc extremal"
        # An unlisted violation: add it as a contact and solve again.
        name, (dmin, tmin) = min(per.items(), key=lambda kv: kv[1][0])
        index = next(i for i, c in enumerate(problem.constraints) if c.name == name)
        edges = np.cumsum(T)[:-1]
        current = [(i, float(t_), float(nu)) for (i, _, _), t_, nu in zip(current, edges, nus)]
        if any(i == index and abs(t_ - tmin) < 1e-6 * traj.tf for i, t_, _ in current):
            return None, f"{name} violated by {-dmin:.3g} at a listed contact"
        current.append((index, tmin, 0.0))
        guess_seed, guess_tf = traj, traj.tf
    return None, "active-set updates did not settle"


def _structures(contacts, tf, long_fraction=0.05):
    """Candidate junction structures of a seed's contacts, most likely first.

    1. One touch point per contact at its deepest time, except that a contact
       classified as a boundary arc gets two junctions, at its entry and exit.
    2. If some contact spans more than ``long_fraction * tf``: entry and exit
       junctions for each long contact. For a flat constraint (a corridor
       edge) this is exact: between two touch points at the same height with
       zero normal velocity, the free arc is the boundary arc itself (x2
       constant, u2 = 0), so a boundary arc of a half-plane needs no extra
       conditions beyond its entry and exit junctions.
    """
    def split(c):
        return [replace(c, t=c.t_start, kind="touch"), replace(c, t=c.t_end, kind="touch")]

    first = []
    for c in contacts:
        first += split(c) if c.kind == "boundary" else [c]
    out = [first]
    if any(c.t_end - c.t_start > long_fraction * tf for c in contacts):
        second = []
        for c in contacts:
            second += split(c) if c.t_end - c.t_start > long_fraction * tf else [c]
        if second != first:
            out.append(second)
    return out


def _solve_structures(problem, seed, tf, contacts, *, quick=False, **kw):
    """Solve the candidate structures of `_structures`; the cheapest verified one wins.

    Each structure is solved as seeded and with each group of overlapping
    discs passed on its other side (`_lift_seed` with ``flips``): the nearer
    side is not always the cheaper one, for instance when a second obstacle
    squeezes the path on that side. The cheapest verified extremal of the
    first structure that has one is returned. ``quick``: only the first
    structure, with at most two active-set updates per side choice (for a
    guess, which either fits or is not worth more).
    """
    whys = []
    groups = _circle_groups(problem)
    structures = _structures(contacts, tf)
    if quick:
        structures = structures[:1]
        kw = dict(kw, max_updates=2)
    for structure in structures:
        flips = [()] + [(g,) for g in sorted({groups[c.index] for c in structure
                                               if c.index in groups})]
        best, best_cost, tried = None, np.inf, 0
        for flip in flips:
            found, why = _solve_exact(problem, seed, tf, structure, flips=flip, **kw)
            if found is None:
                whys.append(why)
                continue
            tried += 1
            cost = _extremal_cost(problem, found)
            if cost < best_cost:
                best, best_cost = found, cost
        if best is not None:
            note = "exact multi-arc extremal"
            if tried > 1:
                note += f" (the cheapest of {tried} verified side choices)"
            return best, note
    return None, " / ".join(whys) if whys else "no contact found"


def _extremal_cost(problem, found):
    """J of a solved multi-arc extremal (exact piecewise quadrature)."""
    from .verify import _quadrature_nodes

    traj = found[2]
    tq, wq = _quadrature_nodes(traj.breaks, min_intervals=1)
    u = -traj(tq)[6:8] / (2.0 * (1.0 - problem.w))
    return problem.w * traj.tf + (1.0 - problem.w) * float(np.sum(wq * np.sum(u**2, axis=0)))


def _junction_times(T, dropped):
    times = np.cumsum(T)[:-1]
    return np.delete(times, dropped)


def penalty_continuation(problem, start, *, target, mu0=1e2, mu_max=1e12, factor=10.0,
                         min_factor=1.2, tol=1e-6, max_nodes=50000):
    """Solve the penalty problem for growing ``mu`` until the violation is below ``target``.

    Each step is warm-started from the last accepted one. A failed step is
    retried with the square root of the growth factor; the continuation gives
    up when the factor falls below ``min_factor`` or ``mu`` exceeds ``mu_max``.

    Parameters
    ----------
    problem : SliceProblem
    start : tuple
        ``(tau, y, p)`` to start from (e.g. the free extremal's mesh).
    target : float
        Violation (a distance) at which to stop.
    mu0, mu_max : float
        First and largest penalty weight.
    factor, min_factor : float
        Growth factor of ``mu`` per step, and the smallest one tried after failures.
    tol, max_nodes : float, int
        `solve_bvp` tolerance and mesh limit of each step.

    Returns
    -------
    dict
        ``res`` (last accepted `solve_bvp` result), ``num`` (its
        `NumericConditions`), ``violation``, ``steps``, ``niter``,
        ``history`` (list of ``(mu, violation, n_nodes)``), ``reached``.
    """
    nc = necessary_conditions()
    tau, y, p = start
    mu = mu0
    factor0 = factor
    out = {"res": None, "num": None, "violation": np.inf, "steps": 0, "niter": 0,
           "history": [], "reached": False}
    while mu <= mu_max:
        num = nc.numeric(problem, mu=mu)
        res = solve_bvp(num.fun, num.bc, tau, y, p, fun_jac=num.fun_jac, bc_jac=num.bc_jac,
                        tol=tol, max_nodes=max_nodes)
        out["niter"] += res.niter
        ok = res.success and res.p[0] > 0
        if not ok:
            if out["res"] is None and mu == mu0:
                mu0 = mu = mu / 10.0  # too stiff a first step: start softer
                if mu < 1e-2:
                    break
                continue
            factor = np.sqrt(factor)
            if factor < min_factor:
                break
            mu = out["mu"] * factor
            continue
        traj = _single_trajectory(res)
        viol, _ = dense_violation(problem, traj, traj.tf)
        out.update(res=res, num=num, violation=viol, mu=mu, steps=out["steps"] + 1)
        factor = min(factor**2, factor0)  # a success lets a cut step grow back
        out["history"].append((mu, viol, res.x.size))
        logger.debug("penalty mu=%.3g violation=%.3g nodes=%d", mu, viol, res.x.size)
        if viol <= target:
            out["reached"] = True
            break
        tau, y, p = res.x, res.y, res.p
        mu *= factor
    return out


def solve_indirect(problem, guess=None, *, method="auto", tol=1e-8, max_nodes=20000,
                   constraint_tol=1e-6, hamiltonian_tol=1e-6, penalty_tol=1e-4,
                   raise_on_failure=False):
    """Solve one slice by the indirect method.

    Parameters
    ----------
    problem : SliceProblem
    guess : SliceResult or object with ``sol(t)`` and ``tf``, optional
        A solution of the same slice (a direct one, say) that seeds the
        constrained solve: its contacts (constraints within ``1e-4``) give
        the arc structure and its states and costates the initial mesh. The
        free extremal itself always starts from its closed form, with which
        it converges in one Newton iteration; where the guess's structure
        does not verify, the route goes on as without a guess.
    method : {'auto', 'exact', 'penalty'}
        ``'auto'`` and ``'exact'`` return the exact (multi-arc) extremal
        whenever a constraint is active; ``'auto'`` falls back to the penalty
        solution, marked ``method='penalty'``, where the exact solve fails,
        ``'exact'`` then reports failure. ``'penalty'`` returns the penalty
        solution (for comparison and teaching).
    tol : float
        `solve_bvp` residual tolerance of the free and the exact solves
        (penalty continuation steps use ``1e-6``, ``1e-4`` while only seeding).
    max_nodes : int
        `solve_bvp` mesh limit.
    constraint_tol : float
        Accepted violation of the exact solution (a distance).
    hamiltonian_tol : float
        Accepted ``max |H|``.
    penalty_tol : float
        Accepted violation of a penalty solution (its accuracy floor).
    raise_on_failure : bool
        Raise `SliceFailure` instead of returning ``success=False``.

    Returns
    -------
    SliceResult
        ``method`` is ``'indirect'`` for an exact extremal (``arcs`` lists its
        touch points and multipliers, empty when no constraint is active) or
        ``'penalty'``. ``seed`` tells what seeded the exact solve.

    Examples
    --------
    >>> from pontryagin_cov import SliceProblem, solve_indirect
    >>> res = solve_indirect(SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], w=0.5))
    >>> round(res.tf, 6)   # (36 (1 - w) L^2 / w)^(1/4) = 60^(1/2)
    7.745967
    """
    if not isinstance(problem, SliceProblem):
        raise TypeError(f"`problem` must be a SliceProblem, got {type(problem).__name__}.")
    if method not in _METHODS:
        raise ValueError(f"`method` must be one of {_METHODS}, got {method!r}.")
    for name, v in (("tol", tol), ("constraint_tol", constraint_tol),
                    ("hamiltonian_tol", hamiltonian_tol), ("penalty_tol", penalty_tol)):
        if not isinstance(v, (int, float, np.floating, np.integer)) or isinstance(v, bool):
            raise TypeError(f"`{name}` must be a number, got {v!r}.")
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"`{name}` must be positive and finite, got {v!r}.")
    if not isinstance(max_nodes, (int, np.integer)) or isinstance(max_nodes, bool):
        raise TypeError(f"`max_nodes` must be an integer, got {max_nodes!r}.")
    if max_nodes < 41:
        raise ValueError(f"`max_nodes` must be at least 41 (the initial mesh), got {max_nodes}.")
    nc = necessary_conditions()  # derived once per process, not part of the solve time
    started = time.perf_counter()
    num0 = nc.numeric(problem, mu=0.0)
    tols = Tolerances(hamiltonian=hamiltonian_tol, constraint=constraint_tol)
    common = dict(raise_on_failure=raise_on_failure)

    blocking = problem.blocking_obstacles()
    if blocking:
        names = ", ".join(f"obstacle {i}" for i in blocking)
        return build_result(problem, _closed_form_trajectory(problem), method="indirect",
                            converged=False, status=INFEASIBLE,
                            message=f"no passage: {names} wall off the corridor "
                            f"{problem.corridor} between x0 and xf", tolerances=tols,
                            niter=0, n_nodes=0, continuation_steps=0, arcs=[], seed="none",
                            solve_time=time.perf_counter() - started, **common)

    # The free extremal always starts from its closed form: the free problem's
    # H = 0 condition has several roots (tf < 0 among them), and the closed
    # form picks the optimal one. A guess seeds the constrained solve instead.
    seed_guess = _guess_trajectory(guess) if guess is not None else None
    tau, y, p = _initial_mesh(problem, None)
    res = solve_bvp(num0.fun, num0.bc, tau, y, p, fun_jac=num0.fun_jac, bc_jac=num0.bc_jac,
                    tol=tol, max_nodes=max_nodes)
    niter = res.niter
    free = _single_trajectory(res)
    if not res.success or res.p[0] <= 0:
        return build_result(problem, free, method="indirect", converged=res.success,
                            message=f"free extremal: {res.message}", tolerances=tols,
                            H_of_y=num0.H, niter=niter, n_nodes=res.x.size,
                            continuation_steps=0, arcs=[], seed="none",
                            solve_time=time.perf_counter() - started, **common)
    checked = dense_violation(problem, free, free.tf)
    viol = checked[0]
    if viol <= constraint_tol and method != "penalty":
        return build_result(problem, free, method="indirect", converged=True,
                            message="free extremal: no constraint active", tolerances=tols,
                            violation=checked,
                            H_of_y=num0.H, niter=niter, n_nodes=res.x.size,
                            continuation_steps=0, arcs=[], seed="none",
                            solve_time=time.perf_counter() - started, **common)

    failures = []

    def exact_from(name, seed, band, steps=0):
        """The verified exact extremal seeded by ``seed``, as a result, or None."""
        contacts = detect_contacts(problem, seed, seed.tf, band=band)
        if not contacts:
            failures.append(f"{name} seed: it touches no constraint")
            return None
        if any(c.kind == "boundary" and problem.constraints[c.index].kind == "circle"
               for c in contacts):
            # A curved boundary arc: its own stacked BVP (pontryagin_cov.ocp.boundary).
            from .boundary import solve_boundary_arc

            res_b = solve_boundary_arc(problem, seed, contacts, tol=tol, max_nodes=max_nodes,
                                       tolerances=tols, warn=False, seed_name=name)
            if res_b.success:
                res_b["niter"] = res_b.get("niter", 0) + niter
                res_b["continuation_steps"] = steps
                res_b["solve_time"] = time.perf_counter() - started
                return res_b
            failures.append(f"{name} seed, boundary arc: {res_b.message}")
        found, why = _solve_structures(problem, seed, seed.tf, contacts, tol=tol,
                                       max_nodes=max_nodes, tolerances=tols,
                                       quick=name == "guess")
        if found is None:
            failures.append(f"{name} seed: {why}")
            return None
        r, bvp, traj, n_exact, checked_exact = found
        return build_result(problem, traj, method="indirect", converged=True,
                            message=why, tolerances=tols, H_of_y=num0.H,
                            violation=checked_exact,
                            niter=niter + n_exact, n_nodes=r.x.size,
                            continuation_steps=steps, arcs=bvp.arcs(r), seed=name,
                            solve_time=time.perf_counter() - started, **common)

    if method != "penalty":
        seeds = [("guess", seed_guess, GUESS_BAND)] if seed_guess is not None else []
        for name, seed, band in seeds + [("free", free, 0.0)]:
            found = exact_from(name, seed, band)
            if found is not None:
                return found

    # As a seed the penalty solution needs the contact structure only, not accuracy.
    target = penalty_tol if method == "penalty" else SEED_VIOLATION
    if method == "penalty":
        cont = penalty_continuation(problem, (res.x, res.y, res.p), target=target,
                                    max_nodes=max_nodes)
    else:
        cont = penalty_continuation(problem, (res.x, res.y, res.p), target=target,
                                    tol=1e-4, max_nodes=min(max_nodes, 5000), mu_max=1e6)
    niter += cont["niter"]
    if cont["res"] is None:
        return build_result(problem, free, method="penalty", converged=False,
                            message="penalty continuation failed at its first step; "
                            + "; ".join(failures), tolerances=tols, H_of_y=num0.H,
                            niter=niter, n_nodes=res.x.size, continuation_steps=0,
                            arcs=[], seed="none",
                            solve_time=time.perf_counter() - started, **common)
    pen = _single_trajectory(cont["res"])
    if method != "penalty":
        found = exact_from("penalty", pen, 10 * penalty_tol, steps=cont["steps"])
        if found is not None:
            return found
        if method == "exact":
            return build_result(problem, pen, method="penalty", converged=False,
                                message="exact solve failed: " + "; ".join(failures),
                                tolerances=tols, H_of_y=cont["num"].H, niter=niter,
                                n_nodes=cont["res"].x.size,
                                continuation_steps=cont["steps"], arcs=[], seed="penalty",
                                solve_time=time.perf_counter() - started, **common)
        if cont["violation"] > penalty_tol:
            more = penalty_continuation(problem, (cont["res"].x, cont["res"].y, cont["res"].p),
                                        target=penalty_tol, mu0=cont["mu"] * 10,
                                        max_nodes=max_nodes)
            niter += more["niter"]
            if more["res"] is not None:
                more["steps"] += cont["steps"]
                more["history"] = cont["history"] + more["history"]
                cont = more
                pen = _single_trajectory(cont["res"])
    pen_tols = Tolerances(hamiltonian=hamiltonian_tol, constraint=penalty_tol)
    note = "penalty-only solution (mu = %.3g, violation %.3g)" % (cont.get("mu", np.nan),
                                                                   cont["violation"])
    if failures:
        note += "; exact solve failed: " + "; ".join(failures)
    return build_result(problem, pen, method="penalty", converged=cont["res"] is not None,
                        message=note, tolerances=pen_tols, H_of_y=cont["num"].H,
                        niter=niter, n_nodes=pen.breaks.size,
                        continuation_steps=cont["steps"], arcs=[], seed="penalty",
                        penalty_weight=cont.get("mu"), penalty_history=cont["history"],
                        solve_time=time.perf_counter() - started, **common)
