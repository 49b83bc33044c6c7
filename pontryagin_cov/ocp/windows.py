"""Direct seeds on windows: the stretches of a long slice where its free extremal cuts into discs.

On a long sweep the discs lie in short stretches, and between them the free
extremal is near the exact one. A direct solve of the whole slice spends its
nodes evenly (40 nodes over a sweep of length 40 leave about four for a
stretch of discs 1.5 long) and its SLSQP iterations on every node (2.4-2.6 s
on the 40 x 40 field's slowest slices). `windowed_seed` solves, instead, a
small direct problem on each window: from the free extremal's state where the
window begins to its state where it ends, free time, the slice's constraints,
16 nodes. The seed is the free extremal outside the windows and the window
solutions inside them, shifted in time; the exact solve verifies whatever it
is given (`~pontryagin_cov.ocp.indirect._Route.exact_from_direct`).

A window is a run of the free extremal inside some disc, grown on both sides
by `MARGIN` times the slice's length scale (the larger of the corridor's
width, for a corridor with both edges, and the widest disc's diameter) in
arc length; windows that meet are merged. A slice with a fixed final time
has no windowed seed (a window of free time would not keep it). A slice whose windows cover more than `MAX_FRACTION` of its time
is not long in this sense: the whole-slice direct seeds serve it.
"""

import numpy as np

from .problem import SliceProblem

__all__ = ["violation_windows", "windowed_seed"]

MARGIN = 3.0  # window growth on each side, in length scales of arc length (see `_length_scale`)
MAX_FRACTION = 0.25  # windows covering more of the free extremal's time: no windowed seed
# (measured on the tail benchmark: windows covering 26 % of a short slice failed in 0.3 s,
# and covering 46 % of another one solved it; on the 40 x 40 field's sweeps they cover ~6 %)
N_SCAN = 4000  # samples of the free extremal scanned for violations
WINDOW_NODES = 16  # LGL nodes of a window's direct solve
MAX_TF_RATIO = 20.0  # a window solved in more than this times its free time, or less: a runaway iterate


def _length_scale(problem):
    circles = [c for c in problem.constraints if c.kind == "circle"]
    scale = 2.0 * max(c.params[2] for c in circles)
    lo, hi = problem.corridor if problem.corridor is not None else (None, None)
    if lo is not None and hi is not None:
        scale = max(scale, hi - lo)
    return scale


def violation_windows(problem, free, n=N_SCAN):
    """Time windows ``[(a, b), ...]`` of ``free`` around its runs inside discs (see the module notes).

    Parameters
    ----------
    problem : SliceProblem
    free : callable with ``tf``
        The free extremal (``free(t)`` returns ``y`` (8, m)).
    n : int
        Samples scanned.
    """
    tf = float(free.tf)
    circles = [c for c in problem.constraints if c.kind == "circle"]
    if not circles:
        return []
    t = np.linspace(0.0, tf, n)
    pos = np.asarray(free(t))[:2]
    inside = np.zeros(n, dtype=bool)
    for c in circles:
        inside |= c.distance(pos[0], pos[1]) < 0.0
    if not inside.any():
        return []
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pos, axis=1)))])
    grow = MARGIN * _length_scale(problem)
    idx = np.flatnonzero(inside)
    out = []
    for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
        sa, sb = s[run[0]] - grow, s[run[-1]] + grow
        a = float(t[np.searchsorted(s, sa)]) if sa > 0.0 else 0.0
        b = float(t[min(np.searchsorted(s, sb), n - 1)]) if sb < s[-1] else tf
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


class _Spliced:
    """Pieces ``(t_start, duration, f)`` joined in time: ``f(s)`` for ``s`` in ``[0, duration]``."""

    def __init__(self, parts):
        self.parts = parts
        self.tf = parts[-1][0] + parts[-1][1]

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y = np.full((8, t.size), np.nan)
        last = len(self.parts) - 1
        for k, (t0, d, f) in enumerate(self.parts):
            sel = t >= t0
            if k < last:
                sel &= t < t0 + d
            if k == 0:
                sel |= t < t0
            if sel.any():
                y[:, sel] = f(np.clip(t[sel] - t0, 0.0, d))
        return y


def windowed_seed(problem, free, solve_direct, max_iter=150):
    """The free extremal with a direct solution on each window, or ``(None, why)``.

    Parameters
    ----------
    problem : SliceProblem
    free : callable with ``tf``
        The free extremal.
    solve_direct : callable
        `~pontryagin_cov.ocp.direct.solve_direct` (passed in: this module
        does not import the direct solver).
    max_iter : int
        SLSQP iterations per NLP of a window's solve.

    Returns
    -------
    seed : callable with ``tf``, or None
    why : str
        The windows used, or why there is no windowed seed.
    """
    if problem.tf is not None:
        return None, "a fixed final time (a window of free time would not keep it)"
    windows = violation_windows(problem, free)
    if not windows:
        return None, "the free extremal enters no disc"
    covered = sum(b - a for a, b in windows)
    if covered > MAX_FRACTION * free.tf:
        return None, (f"its windows cover {covered / free.tf:.0%} of the free extremal's "
                      "time (not a long slice)")
    parts, t_new, t_done = [], 0.0, 0.0

    def free_from(offset):
        return lambda s: np.asarray(free(offset + s), dtype=float)

    for a, b in windows:
        if a > t_done:
            parts.append((t_new, a - t_done, free_from(t_done)))
            t_new += a - t_done
        ya, yb = np.asarray(free(np.array([a, b])), dtype=float)[:4].T
        try:
            sub = SliceProblem(ya, yb, problem.w, corridor=problem.corridor,
                               obstacles=problem.obstacles, x1_bounds=problem.x1_bounds,
                               halfplanes=problem.halfplanes)
        except ValueError as exc:
            return None, f"window [{a:.3g}, {b:.3g}] is no slice: {exc}"
        res = solve_direct(sub, n_nodes=WINDOW_NODES, segments=1, max_refine=2,
                           max_iter=max_iter)
        if res.sol is None or not np.isfinite(res.tf) or res.tf <= 0:
            return None, f"window [{a:.3g}, {b:.3g}]: {res.message}"
        if not 1.0 / MAX_TF_RATIO < res.tf / (b - a) < MAX_TF_RATIO:
            return None, (f"window [{a:.3g}, {b:.3g}]: its solve ran away "
                          f"(tf = {res.tf:.3g} for a window of {b - a:.3g})")
        sol, tf_w = res.sol, float(res.tf)
        parts.append((t_new, tf_w, lambda s, sol=sol: np.asarray(sol(s), dtype=float)))
        t_new += tf_w
        t_done = b
    if t_done < free.tf:
        parts.append((t_new, free.tf - t_done, free_from(t_done)))
    names = ", ".join(f"[{a:.3g}, {b:.3g}]" for a, b in windows)
    return _Spliced(parts), f"{len(windows)} window(s) {names}"
