"""The lateral seed: the free extremal bent round the discs by a spline QP.

On a sweep the exact extremal is the free extremal plus a lateral deviation
that is small but can be long: to thread a gap of 0.005 between a disc and
the corridor's edge, the 40 x 40 field's slice 75 starts descending 25
length units before it, touching a disc 10 units ahead on the way. Windows
of a few length scales (`~pontryagin_cov.ocp.windows`) cannot hold that, and
a whole-slice direct solve finds it in 2.5 s. The lateral seed finds it in
milliseconds by solving, instead, the linear-quadratic model of the sweep:

* the path is written in the frame of its chord (from the start position to
  the end position): ``p = p0 + s e + n(s) e_perp``, and ``n = n_free + d``
  with ``n_free`` the free extremal's lateral offset;
* the lateral acceleration at speed ``v`` is about ``v^2 d''(s)``, so the
  added control energy is about ``int v^3 d''(s)^2 ds``: a convex quadratic
  in ``d``, with ``d = d' = 0`` at both ends;
* each constraint is a bound on ``n`` at each grid point ``s_j``: a corridor
  edge one bound, a disc passed above ``n >= c_n + h_j`` or below
  ``n <= c_n - h_j`` (``h_j`` its half chord at ``s_j``).

For a choice of sides this is a box-constrained QP with a pentadiagonal
Hessian (`box_qp`, an active-set method with banded solves: 1-7 ms against
0.3-1.2 s of `scipy.optimize.lsq_linear` on 200 points, with the same
minimiser to 1e-11; where that fast pass cycles, a monotone primal
active-set method finishes). A group of overlapping discs is passed on one
side as a whole (a path that is a graph over ``s`` cannot separate two discs
that meet); a side whose disc reaches past a corridor edge is blocked. The
sides start where the free path needs the smaller displacement and go down
the QP's energy by steepest descent over single groups and (up to
`PAIR_GROUPS` groups) neighbouring pairs; above `DESCENT_GROUPS` the lateral
relaxation's programme proposes the one other choice (`_Model.choose_sides`). The seed is that path, timed as the free
extremal runs along the chord, with the costates of a free arc
(``lam_v = -2(1-w)u``, ``lam_x = 2(1-w)u'``); its contacts are a dense
scan's, plus any constraint only the QP's active bounds name. It is a seed only: the exact solve
verifies whatever it is given.

There is no lateral seed when the free path does not advance along its
chord (it turns back) or a grid point has no feasible lateral offset.
"""

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.linalg import solveh_banded

from .budget import check_budget
from .contacts import Contact, detect_contacts
from .problem import Circle, disc_chains

__all__ = ["lateral_seed", "box_qp"]

N_BASE = 100  # uniform grid points along the chord
N_DISC = 13  # extra grid points over each disc's chord span (grown by DISC_GROW)
DISC_GROW = 1.5  # the extra points cover the disc's centre +- DISC_GROW radii
MIN_SPACING = 1e-5  # the least spacing of those points, a fraction of the chord
N_SCAN = 4001  # samples of the free extremal
BOUNDARY_FRACTION = 0.02  # an active run longer than this fraction of tf: a boundary arc
MAX_QP_ITER = 5000  # steps of `box_qp` in all
FAST_ITER = 200  # steps of its fast pass before the monotone method takes over
MAX_PASSES = 4  # passes of the side search (`_Model.choose_sides`)
PAIR_GROUPS = 8  # above this many groups the descent moves single groups only (the pairs double its QPs)
DESCENT_GROUPS = 16  # above this many groups of discs, no descent (see `_Model.choose_sides`)
BAND = 1e-4  # a constraint within this distance of the seed is a contact (as a guess's)


def box_qp(ab, lb, ub, max_iter=MAX_QP_ITER, tol=1e-12):
    """Minimise ``x' H x / 2`` subject to ``lb <= x <= ub``, ``H`` pentadiagonal positive definite.

    First a fast active-set pass from the unconstrained minimiser ``x = 0``:
    each violated run of bounds fixes its most violated point, and a fixed
    point whose multiplier has the wrong sign is released. It usually ends in
    a few steps, but it is not monotone and can cycle (measured: 68 active
    points of a slalom of 16 discs); if it has not ended after `FAST_ITER`
    steps, the primal active-set method (Nocedal and Wright, Algorithm 16.3)
    goes on from its iterate clipped into the box, which decreases the
    objective at every step. Each step solves the free points' system, which
    stays pentadiagonal, by a banded Cholesky factorisation.

    Parameters
    ----------
    ab : ndarray, shape (3, n)
        ``H`` in the upper banded form of `scipy.linalg.solveh_banded`.
    lb, ub : ndarray, shape (n,)
        Bounds (``-inf`` / ``inf`` where there is none), ``lb <= ub``.
    max_iter : int
        Steps of both methods together.
    tol : float
        Violation of a bound (relative to ``max(1, max |x|)``) still counted as met.

    Returns
    -------
    x : ndarray, shape (n,)
    fixed : ndarray of bool, shape (n,)
        The active bounds.
    multipliers : ndarray, shape (n,)
        ``H x`` on the active bounds (zero elsewhere).
    ok : bool
        Whether the KKT conditions hold within ``tol`` after at most ``max_iter`` steps
        (False also where rounding leaves a system without a Cholesky factor).
    """
    try:
        return _box_qp(ab, lb, ub, max_iter, tol)
    except _Indefinite:
        return np.zeros(lb.size), np.zeros(lb.size, dtype=bool), np.zeros(lb.size), False


def _box_qp(ab, lb, ub, max_iter, tol):
    """`box_qp`'s two methods (`_Indefinite` can escape)."""
    n = lb.size
    fixed = np.zeros(n, dtype=bool)
    val = np.zeros(n)
    x = np.zeros(n)
    pinned = np.isfinite(lb) & np.isfinite(ub)
    pinned[pinned] = ub[pinned] - lb[pinned] <= tol * np.maximum(1.0, np.abs(lb[pinned]))  # never released
    for _ in range(min(FAST_ITER, max_iter)):
        x = _free_solve(ab, fixed, np.where(fixed, val, 0.0))
        scale = max(1.0, float(np.max(np.abs(x))))
        below, above = lb - x, x - ub
        viol = np.maximum(below, above)
        viol[fixed] = -np.inf
        bad = np.flatnonzero(viol > tol * scale)
        if bad.size:
            for run in np.split(bad, np.flatnonzero(np.diff(bad) > 1) + 1):
                k = run[np.argmax(viol[run])]
                fixed[k] = True
                val[k] = lb[k] if below[k] > 0 else ub[k]
            continue
        release = _wrong_multiplier(ab, x, fixed, val == lb, pinned)
        if release is None:
            return x, fixed, np.where(fixed, _hess_dot(ab, x), 0.0), True
        fixed[release] = False
    return _primal_active_set(ab, (lb, ub), np.clip(x, lb, ub), pinned, max_iter, tol)


def _primal_active_set(ab, bounds, x, pinned, max_iter, tol):
    """`box_qp` from a feasible ``x`` (``bounds``: ``(lb, ub)``): the working set holds the
    bounds ``x`` is on."""
    lb, ub = bounds
    at_lo, at_hi = x <= lb, x >= ub
    fixed = at_lo | at_hi
    released = None
    for _ in range(max_iter):
        target = _free_solve(ab, fixed, np.where(fixed, x, 0.0))
        p = target - x
        scale = max(1.0, float(np.max(np.abs(x))))
        if np.max(np.abs(p)) <= tol * scale:
            release = _wrong_multiplier(ab, x, fixed, at_lo, pinned)
            if release is None:
                return x, fixed, np.where(fixed, _hess_dot(ab, x), 0.0), True
            fixed[release] = at_lo[release] = at_hi[release] = False
            released = release
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(p < 0, (lb - x) / p, np.where(p > 0, (ub - x) / p, np.inf))
        room[fixed] = np.inf
        k = int(np.argmin(room))
        alpha = min(1.0, max(0.0, float(room[k])))
        x = x + alpha * p
        if alpha < 1.0:
            low = p[k] < 0
            x[k] = lb[k] if low else ub[k]
            fixed[k], at_lo[k], at_hi[k] = True, low, not low
            if alpha == 0.0 and k == released:
                # released on a multiplier at rounding level, it blocks at once: hold it
                pinned = pinned.copy()
                pinned[k] = True
        released = None
    return x, fixed, np.zeros(x.size), False


def _free_solve(ab, fixed, x_fixed):
    """The minimiser over the free points with the fixed ones held at ``x_fixed``
    (`_Indefinite` if rounding leaves their system without a Cholesky factor)."""
    x = x_fixed.copy()
    idx = np.flatnonzero(~fixed)
    if idx.size:
        try:
            x[idx] = solveh_banded(_sub_banded(ab, idx), -_hess_dot(ab, x_fixed)[idx])
        except np.linalg.LinAlgError as exc:
            raise _Indefinite(str(exc)) from exc
    return x


class _Indefinite(Exception):
    """The free points' system of `box_qp` has no Cholesky factor in floating point."""


def _wrong_multiplier(ab, x, fixed, at_lo, pinned):
    """The active bound whose multiplier has the wrong sign most, or None (KKT holds);
    a point whose bounds meet (``pinned``) is held either way."""
    g = _hess_dot(ab, x)
    wrong = np.where(fixed & at_lo, -g, np.where(fixed, g, 0.0))
    wrong[pinned] = 0.0
    if wrong.max() > 1e-10 * max(1e-300, float(np.max(np.abs(g)))):
        return int(np.argmax(wrong))
    return None


def _hess_dot(ab, x):
    """``H x`` for ``H`` in upper banded form with two superdiagonals."""
    y = ab[2] * x
    y[:-1] += ab[1, 1:] * x[1:]
    y[1:] += ab[1, 1:] * x[:-1]
    y[:-2] += ab[0, 2:] * x[2:]
    y[2:] += ab[0, 2:] * x[:-2]
    return y


def _sub_banded(ab, idx):
    """Upper banded form of ``H[idx][:, idx]``: removing points keeps the bandwidth at 2."""
    m = idx.size
    sub = np.zeros((3, m))
    sub[2] = ab[2, idx]
    d1 = np.diff(idx)
    sub[1, 1:] = np.where(d1 == 1, ab[1, idx[1:]], np.where(d1 == 2, ab[0, idx[1:]], 0.0))
    if m > 2:
        sub[0, 2:] = np.where(idx[2:] - idx[:-2] == 2, ab[0, idx[2:]], 0.0)
    return sub


def _second_differences(s, weights):
    """Rows ``sqrt(w_j dA_j) d''(s_j)`` (three-point formula on a nonuniform grid) as diagonals."""
    h = np.diff(s)
    hm, hp = h[:-1], h[1:]
    c0 = 2.0 / (hm * (hm + hp))
    c2 = 2.0 / (hp * (hm + hp))
    rw = np.sqrt(weights[1:-1] * 0.5 * (hm + hp))
    return rw * c0, -rw * (c0 + c2), rw * c2


def _banded_hessian(c0, c1, c2):
    """``A' A`` in upper banded form for ``A`` with rows ``(c0_i, c1_i, c2_i)`` at columns ``i..i+2``,
    restricted to the interior unknowns ``2 .. m-3`` (``d = d' = 0`` at both ends)."""
    r = c0.size  # rows i = 0..m-3, columns i, i+1, i+2 of the full grid 0..m-1
    m = r + 2
    diag = np.zeros(m)
    sup1 = np.zeros(m)  # H[j, j+1] stored at j + 1
    sup2 = np.zeros(m)  # H[j, j+2] stored at j + 2
    for a, ca in enumerate((c0, c1, c2)):
        np.add.at(diag, np.arange(r) + a, ca * ca)
    np.add.at(sup1, np.arange(r) + 1, c0 * c1)
    np.add.at(sup1, np.arange(r) + 2, c1 * c2)
    np.add.at(sup2, np.arange(r) + 2, c0 * c2)
    ab = np.vstack([sup2, sup1, diag])[:, 2:m - 2].copy()
    ab[1, 0] = 0.0
    ab[0, :2] = 0.0
    return ab


class _Seed:
    """The seed path: ``y(t)`` (8, m) with ``tf``."""

    def __init__(self, tf, fn):
        self.tf = float(tf)
        self._fn = fn

    def __call__(self, t):
        return self._fn(np.atleast_1d(np.asarray(t, dtype=float)))


def lateral_seed(problem, free):
    """The lateral seed of a slice and its contacts, or ``(None, None, why)``.

    Parameters
    ----------
    problem : SliceProblem
    free : callable with ``tf``
        The free extremal (``free(t)`` returns ``y`` (8, m)).

    Returns
    -------
    seed : callable with ``tf``, or None
    contacts : list of Contact, or None
        The contacts of a dense scan of the seed (within `BAND`), and the QP's
        active bounds the scan missed (one touch point per run of a
        constraint's active grid points, a boundary arc if the run is long).
    why : str
        What was searched, or why there is no lateral seed.
    """
    model, why = _Model.build(problem, free)
    if model is None:
        return None, None, why
    found, tried = model.choose_sides()
    if found is None:
        return None, None, "the QP of the sides the free path is nearest to has no solution"
    energy, d, active, active_src, force = found
    seed = model.seed(d)
    contacts = model.contacts(seed, active, active_src, force)
    return seed, contacts, (f"{tried} side choice(s) of {model.n_groups} disc "
                            f"group(s) in its model, model energy {energy:.3g}, "
                            f"{len(contacts)} contact(s)")


class _Model:
    """The QP model of a slice in its chord's frame (see the module notes)."""

    @classmethod
    def build(cls, problem, free):
        """``(model, "")``, or ``(None, why)`` where the slice has no lateral model."""
        p0 = np.asarray(problem.x0[:2], dtype=float)
        chord = np.asarray(problem.xf[:2], dtype=float) - p0
        L = float(np.hypot(*chord))
        if L == 0.0:
            return None, "the slice starts where it ends (no chord)"
        m = cls()
        m.problem, m.p0, m.e = problem, p0, chord / L
        m.en = np.array([-m.e[1], m.e[0]])
        m.tf = float(free.tf)
        m.t_scan = np.linspace(0.0, m.tf, N_SCAN)
        y = np.asarray(free(m.t_scan), dtype=float)
        m.s_free = m.e @ (y[:2] - p0[:, None])
        if np.any(np.diff(m.s_free) <= 0.0):
            return None, "the free extremal turns back along its chord"
        m.s = m._grid(L)
        m.n_free = np.interp(m.s, m.s_free, m.en @ (y[:2] - p0[:, None]))
        speed = np.interp(m.s, m.s_free, np.hypot(y[2], y[3]))
        why = m._edge_bounds()
        if why:
            return None, why
        m._disc_bounds()
        if not m.discs:
            return None, "no disc lies across the chord"
        m.ab = _banded_hessian(*_second_differences(m.s, np.maximum(speed, 1e-3) ** 3))
        return m, ""

    def _grid(self, L):
        """``N_BASE`` points along the chord, and ``N_DISC`` more over each disc."""
        s0, s1 = self.s_free[0], self.s_free[-1]
        grids = [np.linspace(s0, s1, N_BASE)]
        for c in self.problem.constraints:
            if c.kind == "circle":
                a, b, rho = c.params
                cs = float(self.e @ (np.array([a, b]) - self.p0))
                # an odd count keeps the centre; no spacing below MIN_SPACING of the chord
                # (measured: a disc of radius 1e-6 made the QP's Hessian indefinite in floats)
                n = min(N_DISC, 2 * int(DISC_GROW * rho / (MIN_SPACING * L)) + 1)
                grids.append(np.linspace(cs - DISC_GROW * rho, cs + DISC_GROW * rho, n) if n > 1
                             else np.array([cs]))
        s = np.unique(np.concatenate(grids))
        s = s[(s >= s0) & (s <= s1)]
        # points closer than MIN_SPACING of the chord merged: 1e-9..1e-8 apart, they left the
        # QP's Hessian without a Cholesky factor in floats (found by review)
        return s[np.concatenate([[True], np.diff(s) > MIN_SPACING * max(L, 1.0)])]

    def _edge_bounds(self):
        """The half-planes' bounds on ``n`` (and which constraint gives each); why not, or ""."""
        m = self.s.size
        self.lo, self.hi = np.full(m, -np.inf), np.full(m, np.inf)
        self.lo_src, self.hi_src = np.full(m, -1), np.full(m, -1)
        chord_pts = self.p0[:, None] + np.outer(self.e, self.s)
        for i, c in enumerate(self.problem.constraints):
            if c.kind != "halfplane":
                continue
            a = np.array(c.params[:2])
            an = float(a @ self.en)
            rhs = c.params[2] - a @ chord_pts  # a . (P + n en) >= c  <=>  an n >= rhs
            if abs(an) < 1e-12:
                if np.any(rhs > 1e-9):
                    return f"{c.name} cuts the chord"
                continue
            bound = rhs / an
            if an > 0:
                sel = bound > self.lo
                self.lo[sel], self.lo_src[sel] = bound[sel], i
            else:
                sel = bound < self.hi
                self.hi[sel], self.hi_src[sel] = bound[sel], i
        return ""

    def _disc_bounds(self):
        """Each disc across the chord: its grid points and its lower and upper edge there."""
        self.discs = []  # (constraint index, grid indices, bottom, top)
        for i, c in enumerate(self.problem.constraints):
            if c.kind != "circle":
                continue
            a, b, rho = c.params
            cs, cn = self.e @ (np.array([a, b]) - self.p0), self.en @ (np.array([a, b]) - self.p0)
            idx = np.flatnonzero(np.abs(self.s - cs) < rho)
            if idx.size:
                h = np.sqrt(rho**2 - (self.s[idx] - cs) ** 2)
                self.discs.append((i, idx, cn - h, cn + h))
        if not self.discs:
            return
        # a path that is a graph over s passes a chain of overlapping discs on one side
        chains = disc_chains([Circle(*self.problem.constraints[d[0]].params) for d in self.discs],
                             touching=False)
        label = {k: g for g, chain in enumerate(chains) for k in chain}
        self.groups = [label[k] for k in range(len(self.discs))]
        self.n_groups = max(self.groups) + 1
        self.centres = np.array([np.mean([self.s[idx].mean() for (_, idx, _, _), g
                                          in zip(self.discs, self.groups) if g == k])
                                 for k in range(self.n_groups)])

    def need(self, g, side):
        """The free path's largest displacement that passing group ``g`` on ``side`` needs."""
        worst = 0.0
        for (_, idx, bot, top), gg in zip(self.discs, self.groups):
            if gg != g:
                continue
            if side > 0:
                if np.any(top > self.hi[idx]):
                    return np.inf
                worst = max(worst, float(np.max(top - self.n_free[idx])))
            else:
                if np.any(bot < self.lo[idx]):
                    return np.inf
                worst = max(worst, float(np.max(self.n_free[idx] - bot)))
        return worst

    def solve(self, sides):
        """The QP of one choice of sides: ``(energy, d, active points, their constraints,
        their forces)``, or None if it has no solution."""
        l, u = self.lo.copy(), self.hi.copy()
        ls, us = self.lo_src.copy(), self.hi_src.copy()
        for (i, idx, bot, top), g in zip(self.discs, self.groups):
            if sides[g] > 0:
                sel = top > l[idx]
                l[idx[sel]], ls[idx[sel]] = top[sel], i
            else:
                sel = bot < u[idx]
                u[idx[sel]], us[idx[sel]] = bot[sel], i
        m = self.s.size
        l, u = l - self.n_free, u - self.n_free
        ends = [0, 1, m - 2, m - 1]
        if np.any(l[ends] > 1e-9) or np.any(u[ends] < -1e-9) or np.any(l > u):
            return None
        check_budget()  # the solve's time budget (up to ~2k QPs a pass)
        d, fixed, mult, ok = box_qp(self.ab, l[2:m - 2], u[2:m - 2])
        if not ok:
            return None
        energy = float(d @ _hess_dot(self.ab, d))
        src = np.where(np.isclose(d, l[2:m - 2], rtol=0, atol=1e-12), ls[2:m - 2], us[2:m - 2])
        return (energy, np.concatenate([[0.0, 0.0], d, [0.0, 0.0]]), np.flatnonzero(fixed) + 2,
                src[fixed], np.abs(mult[fixed]))

    def choose_sides(self):
        """The sides of least QP energy by steepest descent: ``(solution, choices tried)``.

        The sides start where the free path needs the smaller displacement; each
        pass tries every free group's other side, and (up to `PAIR_GROUPS`
        groups) each pair of neighbouring free groups' (two discs close together
        are often passed on one side, which no single flip reaches from a weave
        between them), and keeps the best.
        """
        sides, free_choice = [], []
        for g in range(self.n_groups):
            up, down = self.need(g, 1), self.need(g, -1)
            if not (np.isfinite(up) or np.isfinite(down)):
                return None, 0
            sides.append(1 if up <= down else -1)
            free_choice.append(bool(np.isfinite(up) and np.isfinite(down)))
        best = self.solve(sides)
        if self.n_groups > DESCENT_GROUPS:
            # Each QP costs about (active bounds) x (grid points), so a descent over 2k
            # moves grows like k^3 (measured: 16 / 32 / 64 groups 0.14 / 0.83 / 9.3 s);
            # the lateral relaxation's programme (linear in the groups) proposes one more.
            dp = self._programme_sides()
            found = None if dp is None else self.solve(dp)
            if found is not None and (best is None or found[0] < best[0]):
                best = found
            return best, 1 if dp is None else 2
        if best is None:
            return None, 1
        order = [g for g in np.argsort(self.centres) if free_choice[g]]
        moves = [(g,) for g in order]
        if self.n_groups <= PAIR_GROUPS:
            moves += list(zip(order[:-1], order[1:]))
        tried = 1
        for _ in range(MAX_PASSES):
            pass_best = None
            for move in moves:
                trial = list(sides)
                for g in move:
                    trial[g] = -trial[g]
                found = self.solve(trial)
                tried += 1
                if found is not None and found[0] < (pass_best or best)[0] * (1.0 - 1e-9):
                    pass_best, pass_sides = found, trial
            if pass_best is None:
                break
            best, sides = pass_best, pass_sides
        return best, tried

    def _programme_sides(self):
        """The sides of `~pontryagin_cov.ocp.multiarc._lateral_choice` (a dynamic programme
        over the groups' stages), as this model's sides, or None."""
        from .multiarc import _circle_groups, _lateral_choice

        if abs(self.en[1]) < 1e-9:  # its 'up' and 'down' are in x2: no sense across x2
            return None
        groups = _circle_groups(self.problem)
        choice = _lateral_choice(self.problem, groups)
        if choice is None:
            return None
        up = 1 if self.en[1] > 0 else -1
        sides = [0] * self.n_groups
        for (i, _, _, _), g in zip(self.discs, self.groups):
            side = choice[0].get(groups.get(i))
            if side is not None:
                sides[g] = up if side == "up" else -up
        return sides if all(sides) else None

    def seed(self, d):
        """The seed path of the deviation ``d``: states, and a free arc's costates."""
        w, p0, e, en = self.problem.w, self.p0, self.e, self.en
        lateral = CubicSpline(self.s, self.n_free + d)
        along = CubicSpline(self.t_scan, self.s_free)
        s0, s1 = self.s[0], self.s[-1]

        def y_of_t(t):
            sc = np.clip(along(t), s0, s1)
            v, a, j = along(t, 1), along(t, 2), along(t, 3)
            n0, n1, n2, n3 = (lateral(sc, k) for k in range(4))
            pos = p0[:, None] + np.outer(e, sc) + np.outer(en, n0)
            vel = np.outer(e, v) + np.outer(en, n1 * v)
            u = np.outer(e, a) + np.outer(en, n2 * v**2 + n1 * a)
            du = np.outer(e, j) + np.outer(en, n3 * v**3 + 3 * n2 * v * a + n1 * j)
            return np.vstack([pos, vel, 2 * (1 - w) * du, -2 * (1 - w) * u])

        return _Seed(self.tf, y_of_t)

    def contacts(self, seed, active, active_src, force):
        """The seed's contacts: a dense scan's, and the QP's active bounds it missed."""
        s, tf = self.s, self.tf
        t_of_s = lambda sj: np.interp(sj, self.s_free, self.t_scan)  # noqa: E731
        named = []
        for ci in np.unique(active_src):
            pts, f = active[active_src == ci], force[active_src == ci]
            for run in np.split(np.arange(pts.size), np.flatnonzero(np.diff(pts) > 1) + 1):
                ta, tb = float(t_of_s(s[pts[run[0]]])), float(t_of_s(s[pts[run[-1]]]))
                kind = "boundary" if tb - ta > BOUNDARY_FRACTION * tf else "touch"
                # a touch where the bounds of the run push, on average
                weights = f[run] if f[run].sum() > 0 else np.ones(run.size)
                tm = float(t_of_s(np.average(s[pts[run]], weights=weights)))
                named.append(Contact(int(ci), self.problem.constraints[ci].name, kind, tm, ta, tb, 0.0))
        # The dense scan finds each contact where the seed itself is deepest; it can miss a
        # touch of a small disc (within 1e-4 over 0.004 of arc length, between its samples).
        # The QP's runs of one disc may split where the scan sees one touch, so only a
        # constraint the scan does not see at all is added from them.
        seen = detect_contacts(self.problem, seed, tf, band=BAND)
        for k, c in enumerate(seen):
            if c.kind == "boundary" and self.problem.constraints[c.index].kind == "halfplane":
                # flat on an edge over some grid points, as a spline through the QP's
                # bounds is: a touch in the middle (the active set adds the other end
                # of a true boundary arc, two touches at one height)
                tm = 0.5 * (c.t_start + c.t_end)
                seen[k] = Contact(c.index, c.name, "touch", tm, c.t_start, c.t_end, c.depth)
        found = {c.index for c in seen}
        return sorted(seen + [c for c in named if c.index not in found], key=lambda c: c.t)
