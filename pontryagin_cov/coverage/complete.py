"""Complete coverage (``mode='complete'``): every detour around a disc kept local.

Why
---
Solved alone, a sweep's exact optimum spreads its detour around a disc over the
whole sweep and drifts up to ``2r`` off its line, while its neighbours stay
straight: on the report's Case 2 that leaves 7.6 % of the free area uncovered
(``mode='report'``). Measured alternatives (benchmarks/bench_complete.py, the
README): narrower straight corridors block slices and cover less; windows of
half-width ``a`` beyond each disc cover 98.96 % (a = 8r), 99.29 % (6r),
99.64 % (4r) at +0.66 % time; at 2r (and 3.2r on two other seeds) some
windows have no verified exact extremal (discs nearly centred on the line).

The stated problem of one sweep
-------------------------------
Sweep ``k`` is the problem of the report's mode (same dynamics, running cost
``w + (1 - w)|u|^2``, free final time, corridor, discs, fixed end states) with
**interior-point constraints**: at each window edge ``s_i`` the state must be
the state of the sweep's disc-free optimum ``x*`` (the closed-form straight
extremal) where it passes ``x1 = s_i``:

    x(t_i) = x*(s_i) = (s_i, 0, v*(s_i), 0),   t_i free.

A window is ``[x_c - rho - a, x_c + rho + a]`` around every disc that the sweep
line crosses (``|x2_c| < rho``), overlapping windows merged, clipped to the
sweep. Because each interior point fixes the whole state, the problem
separates into independent segments between consecutive waypoints, each a
`~pontryagin_cov.ocp.problem.SliceProblem` with fixed end states and free
final time, solved by the package's slice solver (exact multi-arc where a
constraint is active; cross-checked by the direct solver when asked). The
necessary conditions at a waypoint: the state is given, the costate jumps by
a free vector ``pi`` (four unknowns for four conditions), and ``H(t_i-) =
H(t_i+) = 0`` (free ``t_i``). Outside the windows the optimum *is* ``x*``
(principle of optimality: an arc of an optimum between two of its own states
is optimal for them), so a sweep without discs on its line is exactly the
report's sweep, and an obstacle-free field gives the closed-form plan.

Where a window's exact solve does not verify, its half-width is doubled (up to
`MAX_WIDENINGS` times) and the sweep re-stated; the result records the
windows actually used.

Three changes of the sweeps themselves (`complete_geometry`): every sweep
runs over its band's extent, so that its swath reaches the band's corners at a
slanted field edge (`extend_ends`); a sweep that a chain of discs walls off
in its ``+-2r`` corridor is re-stated with a ``+-4r`` corridor
(`reopen_blocked`); and where the sweeps ``2r`` apart stop short of the far
side of the field one more sweep runs at ``b_max - r`` (`close_far_side`).
What the windows still leave is covered by the repair tour after the last
sweep (`~pontryagin_cov.coverage.repair`).
"""

import math

import numpy as np

from ..ocp import METHODS
from ..ocp.guess import FreeExtremal
from ..ocp.problem import SliceProblem, disc_chains

__all__ = ["WINDOW", "MAX_WIDENINGS", "BLOCKED_CORRIDOR", "reference_state",
           "sweep_windows", "sweep_segments", "solve_complete_sweep", "solve_sweep",
           "extend_ends", "reopen_blocked", "close_far_side", "complete_geometry", "price_of_completeness"]

#: Half-width of a window beyond a disc, in coverage radii (a = 4r).
WINDOW = 4.0
#: How often a window whose exact solve fails is doubled before the sweep fails.
MAX_WIDENINGS = 2
#: Half-width of the corridor (in coverage radii) of a sweep whose +-2r corridor
#: a chain of discs walls off (the report's mode leaves it unswept).
BLOCKED_CORRIDOR = 4.0


def reference_state(problem, s):
    """The state of the sweep's disc-free optimum ``x*`` where it passes ``x1 = s``.

    ``x*`` is the closed-form free extremal between the sweep's end states (a
    straight line, ``x2 = x4 = 0``); ``x1(t)`` is increasing on it, and the time
    is found by Newton's method on the cubic ``x1(t) = s``.

    Parameters
    ----------
    problem : SliceProblem
        The sweep; its end states ``x0``, ``xf`` and weight ``w`` define ``x*``.
    s : float
        The position ``x1`` on the sweep at which the state is wanted.

    Returns
    -------
    numpy.ndarray
        The state ``(s, 0, v*(s), 0)``, shape ``(4,)``.
    """
    ext = FreeExtremal(problem.x0, problem.xf, problem.w)
    t = np.linspace(0.0, ext.tf, 2001)
    y = ext(t)
    tt = float(np.interp(s, y[0], t))
    for _ in range(8):
        yy = ext(tt)[:, 0]
        step = (yy[0] - s) / yy[2]
        tt -= step
        if abs(step) < 1e-15 * max(ext.tf, 1.0):
            break
    x = ext(tt)[:4, 0].copy()
    x[0] = s  # exact to rounding; x2 = x4 = 0 on the straight optimum
    x[1] = x[3] = 0.0
    return x


def _crossing(problem):
    """Indices of the slice's discs that the sweep line ``x2 = 0`` crosses, with every
    disc overlapping them (a chain of discs is passed as one, so no waypoint lies
    inside a disc of the chain: `disc_chains`, touching discs included)."""
    obs = problem.obstacles
    return sorted(i for chain in disc_chains(obs) if any(abs(obs[k].y) < obs[k].r for k in chain)
                  for i in chain)


def sweep_windows(problem, half_widths):
    """Merged windows ``[lo, hi]`` (x1) around the crossing discs, with their disc indices.

    Parameters
    ----------
    problem : SliceProblem
        The sweep in its own frame (``x1`` from ``x0[0]`` to ``xf[0]``).
    half_widths : dict
        Maps a disc index (into ``problem.obstacles``) to its window's
        half-width beyond the disc; discs not in it get no window.

    Returns
    -------
    list of [float, float, list of int]
        ``[lo, hi, ids]`` per merged window, sorted by ``lo``, clipped to
        ``[0, L]``; ``ids`` the disc indices it holds.
    """
    length = float(problem.xf[0] - problem.x0[0])
    raw = sorted((max(ob.x - ob.r - half_widths[i], 0.0),
                  min(ob.x + ob.r + half_widths[i], length), i)
                 for i, ob in enumerate(problem.obstacles) if i in half_widths)
    merged = []
    for lo, hi, i in raw:
        if merged and lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
            merged[-1][2].append(i)
        else:
            merged.append([lo, hi, [i]])
    return merged


def sweep_segments(problem, half_widths):
    """The segments of a windowed sweep: ``[(SliceProblem, discs of its window or ())]``.

    The sweep's frame has ``x0 = (0, 0, v, 0)`` and ``xf = (L, 0, v, 0)`` (as
    `make_slices` builds it). Each segment keeps the corridor, the x1 bounds
    and the discs that reach into its x1 range.

    Parameters
    ----------
    problem : SliceProblem
        The sweep in its own frame.
    half_widths : dict
        Maps a disc index to its window's half-width beyond the disc (see
        `sweep_windows`).

    Returns
    -------
    list of (SliceProblem, tuple of int)
        The segments in order along the sweep, each with the disc indices of
        its window (``()`` for a segment outside every window).

    Raises
    ------
    ValueError
        When the slice is not in its sweep frame.
    """
    if problem.x0[1] != 0.0 or problem.xf[1] != 0.0 or problem.x0[0] != 0.0:
        raise ValueError("a windowed sweep needs a slice in its sweep frame "
                         "(x0 = (0, 0, v, 0), xf = (L, 0, v, 0)).")
    length = float(problem.xf[0])
    cuts = [(0.0, None)]
    for lo, hi, ids in sweep_windows(problem, half_widths):
        if lo > cuts[-1][0] + 1e-9:
            cuts.append((lo, tuple(ids)))
        else:
            cuts[-1] = (cuts[-1][0], tuple(ids))
        cuts.append((hi, None))
    if cuts[-1][0] < length - 1e-9:
        cuts.append((length, None))
    xs = [c for c, _ in cuts]
    xs[-1] = length
    states = ([problem.x0] + [reference_state(problem, s) for s in xs[1:-1]] + [problem.xf])
    segments = []
    for (x_a, window), s0, s1 in zip(cuts[:-1], states[:-1], states[1:]):
        obs = [ob for ob in problem.obstacles
               if ob.x + ob.r > s0[0] and ob.x - ob.r < s1[0]]
        sp = SliceProblem(s0, s1, problem.w, corridor=problem.corridor, obstacles=obs,
                          x1_bounds=problem.x1_bounds)
        segments.append((sp, window or ()))
    return segments


def _accepted(res):
    return bool(res.success) and res.get("method") in METHODS


def _combine(problem, results, windows, n_widened):
    """One `SliceResult` of the whole sweep from its segments' results
    (`~pontryagin_cov.ocp.chain.chain_results`), with its windows."""
    from ..ocp.chain import chain_results

    n_det = sum(1 for w in windows if w)
    detail = (f"{len(results)} segments, {n_det} detour windows"
              + (f" ({n_widened} widened)" if n_widened else ""))
    return chain_results(results, problem.w, "windowed sweep", detail,
                         windows=[w for w in windows if w], n_widened=n_widened)


def solve_complete_sweep(problem, solver, half_width=0.5, *, max_widenings=MAX_WIDENINGS,
                         clock=None):
    """Solve one sweep of the complete mode (see the module notes).

    Parameters
    ----------
    problem : SliceProblem
        The sweep's slice in its own frame, as `make_slices` builds it.
    solver : SliceSolver
        The plan's slice solver (`~pontryagin_cov.ocp.solvers.SliceSolver`), called
        on every segment.
    half_width : float
        Window half-width ``a`` beyond each disc (default mode: ``WINDOW * r``).
    max_widenings : int
        How often the windows of failed segments are doubled before the sweep
        is returned as it stands.
    clock : Clock, optional
        A plan with moving discs (`~pontryagin_cov.coverage.clock`): the sweep's
        start time and frame; each segment is solved against the moving discs
        from the time the segments before it end.

    Returns
    -------
    SliceResult
        The whole sweep (``sol`` chains the segments); ``segments`` their own
        results, ``windows`` the discs of each detour window, ``waypoint_times``
        the times of the interior points, ``n_widened`` how often a window was
        widened.
    """
    half = {i: float(half_width) for i in _crossing(problem)}
    cache = {}
    n_widened = 0
    while True:
        segments = sweep_segments(problem, half)
        results = _solve_segments(segments, solver, cache, clock)
        bad = [j for j, r in enumerate(results) if not _accepted(r) and segments[j][1]]
        if not bad or n_widened >= max_widenings:
            return _combine(problem, results, [w for _, w in segments], n_widened)
        for j in bad:
            for i in segments[j][1]:
                half[i] *= 2.0
        n_widened += 1


def _solve_segments(segments, solver, cache, clock):
    """Each segment solved in order (a solved one kept in ``cache`` across widenings);
    with a ``clock``, each from the time the segments before it end."""
    results = []
    for sp, _ in segments:
        key = (tuple(sp.x0), tuple(sp.xf), tuple(sp.obstacles),
               None if clock is None else clock.t)
        if key not in cache:
            cache[key] = solver(sp) if clock is None else clock.solve(solver, sp)
        results.append(cache[key])
        if clock is not None and results[-1].success:
            clock = clock.later(results[-1].tf)
    return results


def solve_sweep(problem, solver, radius, seed=None, clock=None):
    """One sweep of the complete mode, by its windows where a disc crosses its line.

    With no disc on the sweep line the straight optimum is feasible: the sweep
    is one segment, the report's slice itself, solved by ``solver`` (with
    ``seed``). Otherwise each window is solved by `solve_complete_sweep` with
    the exact extremal only (`SliceSolver.exact`): a window without a verified
    exact extremal fails fast and is widened, never replaced by a penalty
    solution.

    Parameters
    ----------
    problem : SliceProblem
        The sweep's slice in its own frame.
    solver : SliceSolver
        The plan's slice solver.
    radius : float
        Coverage radius ``r``; the window half-width is ``WINDOW * r``.
    seed : object with ``sol(t)`` and ``tf``, optional
        Seed of a sweep solved whole (the previous sweep's solution).
    clock : Clock, optional
        A plan with moving discs: the sweep's start time and frame
        (`~pontryagin_cov.coverage.clock`). The windows are those of the discs
        at rest (``problem``'s); every segment also avoids the moving discs.

    Returns
    -------
    SliceResult
        With ``windows`` and ``n_widened`` (empty and 0 for a sweep solved whole).
    """
    if not _crossing(problem):
        res = solver(problem, seed) if clock is None else clock.solve(solver, problem, seed)
        res["windows"], res["n_widened"] = [], 0
        return res
    return solve_complete_sweep(problem, solver.exact(), WINDOW * float(radius), clock=clock)


def extend_ends(geometry, problem, theta):
    """Every sweep run over its band's extent, so that its swath reaches the band's corners.

    Sweep ``k`` covers the band ``|b - b_k| <= r``. Where a field edge is
    slanted against the sweeps, the line ``b = b_k`` ends before the band
    does, and a straight sweep between the line's ends leaves a triangle at
    each slanted end (a random convex field: 0.2 of its residue). Here the
    sweep runs from the least to the greatest ``a`` of the field inside the
    band (`_SweepLines.band_extent`): its ends lie in the headland, at most
    ``r`` from the field (the footprint always touches the field), and on a
    rectangle nothing changes. ``reach`` (the headland) caps how far an end
    may lie outside the field: with a headland narrower than ``r`` the ends
    stop at the headland's edge (on the field edge for ``headland=0``), and
    the repair tour covers what is left of the band's corners. A sweep whose
    extended end falls in a disc keeps its old ends.

    Parameters
    ----------
    geometry : list of SweepSlice
        The sweeps, as `make_slices` builds them.
    problem : CoverageProblem
        The plan's problem: field, radius, discs, the slices' time weight,
        boundary speed and ``x1_bounds``, the preset (the report's lifts the
        corridor's lower edge) and the headland (half of it is the greatest
        distance of a sweep end outside the field).
    theta : float
        Sweep-line direction in radians.

    Returns
    -------
    list of SweepSlice
        The geometry with the extended sweeps (``extended`` holds the added
        length at the start and at the end).
    """
    from .sweeps import _SweepLines, check_feasible

    lines = _SweepLines(problem.field, problem.radius, float(theta), problem.obstacles)
    out = []
    for sl in geometry:
        new, local = lines.sweep(sl.index, forward=sl.forward, lift=_lift(problem),
                                 extend=True, reach=0.5 * problem.headland)
        grow = new.length - sl.length
        if grow <= 1e-12 * max(1.0, sl.length):
            out.append(sl)
            continue
        check_feasible(new, local, problem.obstacles)
        if new.infeasible is not None and sl.infeasible is None:
            out.append(sl)
            continue
        if new.infeasible is None:
            new.problem = _sweep_problem(new, local, problem)
        d = sl.frame.rotation[:, 0]
        new.extended = (float(np.dot(sl.start - new.start, d)),
                        float(np.dot(new.end - sl.end, d)))
        out.append(new)
    return out


def _lift(problem):
    """Raise of the corridor's lower edge: the report's preset's, else none."""
    from .sweeps import _REPORT_LOWER_LIFT

    return _REPORT_LOWER_LIFT if problem.preset == "report" else 0.0


def _sweep_problem(sl, local, problem):
    """The `SliceProblem` of sweep ``sl`` (its corridor, the discs ``local`` in its frame),
    as `make_slices` builds it: end speeds ``boundary_speed``, ``x1`` bounded by its ends
    where the problem asks."""
    from ..ocp.problem import Circle

    v = float(problem.boundary_speed)
    return SliceProblem([0.0, 0.0, v, 0.0], [sl.length, 0.0, v, 0.0], problem.w,
                        corridor=sl.corridor, obstacles=[Circle(*c) for c in local],
                        x1_bounds=(0.0, sl.length) if problem.x1_bounds else None)


def reopen_blocked(geometry, problem):
    """Sweeps walled off by discs in their +-2r corridor, re-stated with a +-4r corridor.

    A chain of discs across a sweep's corridor leaves no passage, and the
    report's mode skips that sweep (status 6): its whole band stays
    uncovered. The complete mode widens that sweep's corridor to
    ``+-BLOCKED_CORRIDOR r`` (clipped to the field) and, when the discs leave
    a passage there, solves it like any other (windows around its discs).
    A sweep whose end lies inside a disc stays infeasible. Returns the
    geometry with those sweeps replaced (``reopened`` holds the old reason).

    Parameters
    ----------
    geometry : list of SweepSlice
        The sweeps, as `make_slices` builds them.
    problem : CoverageProblem
        The plan's problem: its field's vertices clip the widened corridor;
        radius, discs, time weight, boundary speed, ``x1_bounds``.

    Returns
    -------
    list of SweepSlice
        The geometry, with the reopened sweeps in place of the blocked ones.
    """
    from dataclasses import replace

    from .sweeps import check_feasible

    out = []
    h = BLOCKED_CORRIDOR * problem.radius
    for sl in geometry:
        if sl.problem is not None or sl.reason == "end in disc":
            out.append(sl)
            continue
        across = sl.frame.to_local(np.asarray(problem.field.vertices, dtype=float).T)[1]
        corridor = (max(-h, float(across.min())), min(h, float(across.max())))
        ids, local = [], []
        for j, ob in enumerate(problem.obstacles):
            c = sl.frame.to_local([[ob.x], [ob.y]])[:, 0]
            if (c[1] + ob.r > corridor[0] and c[1] - ob.r < corridor[1]
                    and c[0] + ob.r > 0 and c[0] - ob.r < sl.length):
                ids.append(j)
                local.append((float(c[0]), float(c[1]), ob.r))
        new = replace(sl, corridor=corridor, obstacle_ids=tuple(ids), infeasible=None,
                      blocking=(), reason=None)
        check_feasible(new, local, problem.obstacles)
        if new.infeasible is not None:
            out.append(sl)
            continue
        new.problem = _sweep_problem(new, local, problem)
        new.reopened = sl.infeasible
        out.append(new)
    return out


#: Relative gap below which `close_far_side` adds no sweep.
FAR_SIDE_TOL = 1e-9


def close_far_side(geometry, problem, theta):
    """One more sweep at ``b_max - r`` where the sweeps ``2r`` apart stop short of the field.

    Sweeps run at ``b_k = b_min + r + 2 r k`` while ``b_k <= b_max - r``: where
    the field's width across the sweeps is not a multiple of ``2r``, a strip
    of width up to ``2r`` along the far side is never swept (a random convex
    field: 0.60 of its 1.17 residue). The complete mode adds the sweep at
    ``b_max - r``, closer than ``2r`` to the last one, built and checked as
    `make_slices` builds the others, over its band's extent (`extend_ends`);
    back and forth, its direction follows the last one's. Returns the
    geometry, extended or not (not when the gap is below `FAR_SIDE_TOL`).

    Parameters
    ----------
    geometry : list of SweepSlice
        The sweeps so far (unchanged when empty).
    problem : CoverageProblem
        The plan's problem (as for `extend_ends`; ``alternate`` too).
    theta : float
        Sweep-line direction in radians.

    Returns
    -------
    list of SweepSlice
        The geometry, with the far-side sweep appended when there is a gap.
    """
    from dataclasses import replace

    from .sweeps import _SweepLines, check_feasible

    r = problem.radius
    lines = _SweepLines(problem.field, r, float(theta), problem.obstacles)
    if not geometry:
        return geometry
    last = geometry[-1].offset
    gap = (lines.b_max - r) - last
    if gap <= FAR_SIDE_TOL * max(1.0, lines.b_max - lines.b_min):
        return geometry
    n = len(geometry)
    k = (lines.b_max - lines.b_min - 2 * r) / (2 * r)  # b_k = b_max - r
    forward = (n % 2 == 0) or not problem.alternate
    sl, local = lines.sweep(k, forward=forward, lift=_lift(problem), extend=True,
                            reach=0.5 * problem.headland)
    sl = replace(sl, index=n)
    check_feasible(sl, local, problem.obstacles)
    if sl.infeasible is None:
        sl.problem = _sweep_problem(sl, local, problem)
    sl.added = f"far-side sweep at b_max - r, {gap:.6g} beyond the last one"
    return list(geometry) + [sl]


def complete_geometry(geometry, problem, theta):
    """The sweeps of the complete mode: `extend_ends`, `reopen_blocked`, then `close_far_side`.

    Parameters
    ----------
    geometry : list of SweepSlice
        The sweeps, as `make_slices` builds them.
    problem : CoverageProblem
        The plan's problem (see `extend_ends`).
    theta : float
        Sweep-line direction in radians.

    Returns
    -------
    list of SweepSlice
        The geometry with blocked sweeps reopened and the far-side sweep added.
    """
    geometry = extend_ends(geometry, problem, theta)
    geometry = reopen_blocked(geometry, problem)
    return close_far_side(geometry, problem, theta)


def price_of_completeness(complete, report):
    """Totals of the complete plan against the report's on the same field.

    Parameters
    ----------
    complete, report : CoveragePlan

    Returns
    -------
    dict
        For each of time, energy, cost, path length, overlap, coverage
        fraction and residue area: ``{'complete', 'report', 'ratio'}``
        (``ratio = complete / report``), plus both plans' solve times.
    """
    out = {}
    a, b = complete.metrics.totals(), report.metrics.totals()
    for key in ("time", "energy", "cost", "path_length", "overlap", "coverage_fraction",
                "residue_area"):
        ratio = a[key] / b[key] if b[key] else float("nan")
        out[key] = {"complete": a[key], "report": b[key],
                    "ratio": ratio if math.isfinite(ratio) else None}
    out["solve_time"] = {"complete": float(complete.solve_time),
                         "report": float(report.solve_time)}
    return out
