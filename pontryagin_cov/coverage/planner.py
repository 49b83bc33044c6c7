"""`plan_coverage`: the coverage of a field, planned as a pipeline of named stages.

1. the sweeps (`~pontryagin_cov.coverage.sweeps.make_slices`: MSA direction,
   sweep lines, one `SliceProblem` per sweep, infeasible ones marked);
2. each slice solved (`_solve_slices`), seeded as ``warm_start`` says, by the
   slice solver that ``method`` and ``cross_check`` name (`_solver`);
3. the turns between consecutive pieces (``turns='optimal'``, the default
   with alternating sweeps): each solved as its own minimum time/energy
   problem between the two pieces' end states, constrained to a headland of
   width ``headland`` beyond the field edges and outside the discs
   (`~pontryagin_cov.coverage.turns`); or straight connectors, as in the
   report (``turns='straight'``: not executable, the velocity jumps);
4. the metrics (`~pontryagin_cov.coverage.metrics.coverage_metrics`) and the
   plan's own status (`_plan_status`), into a
   `~pontryagin_cov.coverage.plan.CoveragePlan`.

The vocabulary (the same as `~pontryagin_cov.ocp.crosscheck.solve_slice`'s):
``method`` is the slice solver (``'indirect'`` or ``'direct'``);
``cross_check`` says how each slice is also solved by the other method and
compared (``'warm'``, ``'cold'`` or None); ``warm_start`` names the seed of the
indirect solve: ``None`` or ``'analytic'`` (the closed-form free extremal, the
default), ``'direct'`` (the slice's own cold direct solution), ``'previous'`` (the previous
slice's solution, mapped into this slice's frame) or ``'auto'`` (``'previous'``
where the two slices share an obstacle). Each slice result records the seed it
actually got as ``warm_start``, and ``warm_started`` (whether the previous
slice's solution seeded it).
"""

import logging
import math
import time
import warnings

import numpy as np

from .. import _progress
from .._checks import options
from ..exceptions import (INFEASIBLE, PLAN_SLICE_FAILED, PLAN_SLICE_INFEASIBLE, PLAN_SOLVED,
                          PlanWarning, PontryaginCovWarning)
from ..ocp import METHODS, SLICE_WARM_STARTS
from ..ocp.verify import infeasible_result
from . import MODES
from .field import as_obstacles
from .metrics import coverage_metrics
from .plan import CoveragePlan
from .sweeps import (MAX_OBSTACLES, MAX_SLICES, SliceFrame, connectors as straight_connectors,
                     make_slices)
from .turns import optimal_turns, totals_of_turns

__all__ = ["plan_coverage"]

logger = logging.getLogger(__name__)

#: Values of `plan_coverage`'s ``warm_start``: the seeds of one slice (None is
#: ``'analytic'``) and those of a plan, the previous slice's solution (``'previous'``,
#: or ``'auto'``: where the two slices share an obstacle).
PLAN_WARM_STARTS = (None, *SLICE_WARM_STARTS, "previous", "auto")
TURNS = ("straight", "optimal")
#: The stages a plan reports to ``on_stage`` (`plan_coverage`), in order: a plan by cells
#: has 'decomposition' (counting its cuts), 'coverable area', 'cell order' (then
#: `~pontryagin_cov.coverage.cell_order.MOVES_STAGE` beyond 12 cells), 'cells' (the sweeps
#: of each cell) and 'transfers'; a plan in the complete mode 'repair' (after which
#: the metrics are counted again).
STAGES = ("geometry", "decomposition", "coverable area", "cell order", "cells", "sweeps",
          "transfers", "turns", "metrics", "repair")

#: Default headland width, in coverage radii: one swath (``2r``) beyond the
#: field edge. Measured on Case 2 (the README, "Turns"): the turns between
#: the report's speed-1 sweeps touch its edge (the constraint is active) and
#: cost 27 % more than unconstrained ones, while a width ``r`` doubles their
#: cost and their planning time is five times as long.
HEADLAND_RADII = 2.0


@_progress.installs
def plan_coverage(field, radius, obstacles=(), *, w=0.5, boundary_speed=None, preset=None,
                  method="indirect", cross_check=None, warm_start=None, theta=None,
                  alternate=None, include_connectors=False, solver_options=None,
                  progress=None, x1_bounds=True, turns=None, headland=None, mode=None,
                  compare=False, max_slices=MAX_SLICES, max_obstacles=MAX_OBSTACLES,
                  repair_floor=None, repair_budget=0.0, on_stage=None):
    """Plan the coverage of a field: MSA, slices, Algorithm 1, metrics.

    Parameters
    ----------
    field : Field
    radius : float
        Coverage radius ``r`` of the robot.
    obstacles : sequence of Circle (or dicts / triples)
        Circular obstacles inside the field.
    w : float
        Time weight of the running cost ``w + (1 - w)|u|^2``, ``0 < w < 1``.
    boundary_speed : float, optional
        Speed along the sweep at both ends of every slice (0: rest to rest).
        Default 1 (the report's), or 0 when the turns are optimal and
        ``headland=0``: a sweep that reaches the field edge moving outwards
        cannot turn without leaving the field, so with no headland the
        sweeps end at rest (their normal speed at the edge must be 0, and the
        sweep meets the edge at an angle) and each turn is a rest-to-rest move
        inside the field; a positive ``boundary_speed`` with ``headland=0``
        is refused.
    preset : {None, 'report'}
        ``'report'``: the original code's corridor (lower edge ``y_k - 2r + 0.01``)
        and every sweep solved in the same direction.
    method : {'indirect', 'direct'}
        The slice solver: `~pontryagin_cov.ocp.indirect.solve_indirect` or
        `~pontryagin_cov.ocp.direct.solve_direct`.
    cross_check : {'warm', 'cold'} or None
        Solve each slice by the other method too and compare the two
        (`~pontryagin_cov.ocp.crosscheck.solve_slice`; ``True`` is ``'warm'``,
        ``False`` is None): ``'warm'``, the direct solve starts from the
        indirect solution with its breaks at the touch times; ``'cold'``, an
        independent direct solve from the closed form (what each proves:
        `~pontryagin_cov.ocp.crosscheck.solve_slice`, Notes). Each result then
        has its ``cross_check`` record.
    warm_start : {None, 'analytic', 'direct', 'previous', 'auto'}
        Seed of each indirect solve (see the module notes): ``'previous'``
        maps the previous slice's solution into the slice's frame, ``'auto'``
        does so only where the two slices share an obstacle. A guess seeds
        `solve_indirect`'s constrained solve with its contacts; a neighbour's
        contacts rarely are the slice's own, and the closed form seeds as
        well, so on the report's Case 2 the previous slice gains nothing
        (benchmarks/bench_plan.py): the default is None. Ignored by
        ``method='direct'``.
    theta : float, optional
        Sweep-line direction (radians); default MSA.
    alternate : bool, optional
        Back and forth (default; False under ``preset='report'``).
    include_connectors : bool
        Count the connectors' swaths as covered area (see `metrics`).
    solver_options : dict, optional
        Passed to the slice solver (e.g. ``tol``, ``max_nodes``).
    progress : callable, optional
        ``progress(k, n, result)`` after each slice.
    x1_bounds : bool
        Bound ``x1`` by the sweep's ends (see `make_slices`).
    turns : {'optimal', 'straight'}, optional
        ``'optimal'`` (the default with alternating sweeps): each turn between
        consecutive pieces is solved as its own minimum time/energy problem
        between the end state of one and the start state of the next, inside
        the headland and outside the discs (with every sweep in the same
        direction, ``preset='report'``, a turn crosses the field back, past
        the discs, and turns in the headland at both ends)
        (`~pontryagin_cov.coverage.turns`); ``plan.turns`` holds the
        results, the connectors become the turn paths, ``plan.turn_totals``
        their time, energy and cost, and `CoveragePlan.totals` the whole
        plan's with the sweep-only figures beside them. ``'straight'`` (the
        default under ``preset='report'``): straight connectors at the field
        edge, as in the report, counted but not optimised, and not executable
        (the velocity jumps at both ends).
    headland : float, optional
        Width ``h >= 0`` of the headland beyond the field edges that the
        optimal turns may use (``math.inf``: unbounded). Default ``2 r``
        (`HEADLAND_RADII`). ``0`` keeps the turns inside the field (the
        sweeps then end at rest: see ``boundary_speed``). In the complete
        mode a sweep's end lies at most ``h / 2`` outside the field (and at
        most ``r``: `~pontryagin_cov.coverage.complete.extend_ends`), and
        the repair passes are clipped to the field grown by ``h``.
    mode : {'complete', 'report'}, optional
        ``'complete'`` (the default): each detour around a disc is kept inside
        a window around the disc, so no band opens between sweeps
        (`~pontryagin_cov.coverage.complete`); ``'report'``: each sweep is
        the report's slice, optimised alone. ``preset='report'`` implies
        ``'report'``.
    compare : bool
        Also plan the same field in ``mode='report'`` and attach the price of
        completeness (`~pontryagin_cov.coverage.complete.price_of_completeness`)
        as ``plan.price_of_completeness`` and that plan as ``plan.report_plan``.
    max_slices : int
        Most sweeps accepted (default 1000): a plan with more is refused
        before any solve, with a message naming the count.
    max_obstacles : int
        Most obstacles accepted (default 1000).
    repair_floor : float or None
        Complete mode: repair passes after the last sweep
        (`~pontryagin_cov.coverage.repair`) are added while the coverage is
        below this fraction, whatever they cost. Default
        `~pontryagin_cov.coverage.repair.REPAIR_FLOOR` (0.995).
    repair_budget : float or None
        Complete mode: further repair passes beyond the floor, while the
        tour's time stays within this fraction of the sweeps' time (default
        0: none); None repairs every piece.
    on_stage : callable, optional
        ``on_stage(stage, done, total)`` as each stage of the plan starts
        (``done = 0``) and as it advances (the CLI's progress line; the
        library itself never prints): `STAGES` in order, those of a plan by
        cells among them, with their counts where they have them (``total``
        None otherwise: 'geometry', 'metrics'); the report-mode plan of
        ``compare`` reports as ``'report plan: sweeps'`` and so on.

    Returns
    -------
    CoveragePlan

    Warns
    -----
    PlanWarning
        When some feasible slice failed (the plan says which).

    Examples
    --------
    >>> from pontryagin_cov import Field
    >>> plan = plan_coverage(Field.rectangle(4, 4), 1.0)
    >>> len(plan.slices), round(plan.metrics.coverage_fraction, 9)
    (2, 1.0)
    """
    wall0 = time.perf_counter()
    turns_given = turns
    if turns is None:
        turns = "straight" if (alternate is False or (alternate is None and preset == "report")) \
            else "optimal"
    solver_options = _check_options(method, warm_start, turns, alternate, preset,
                                    solver_options, progress)
    headland, boundary_speed = _headland(headland, boundary_speed, turns, field, radius)
    cell_args = dict(w=w, boundary_speed=boundary_speed, method=method, cross_check=cross_check,
                     warm_start=warm_start, solver_options=solver_options, progress=progress,
                     x1_bounds=x1_bounds, include_connectors=include_connectors,
                     compare=compare, max_slices=max_slices, max_obstacles=max_obstacles,
                     repair_floor=repair_floor, repair_budget=repair_budget, wall0=wall0,
                     turns=turns, headland=headland)
    mode = _resolve_mode(mode, preset)
    obstacles = as_obstacles(obstacles)
    staged = _geometry(field, radius, obstacles, mode, theta, preset, alternate, turns_given,
                       cell_args, w=w, boundary_speed=boundary_speed, x1_bounds=x1_bounds,
                       max_slices=max_slices, max_obstacles=max_obstacles)
    if isinstance(staged, CoveragePlan):
        return staged
    geometry, msa, alternate = staged
    run, cc_mode = _solver(method, cross_check, warm_start)
    base_run = run
    if mode == "complete":
        from .complete import complete_runner

        run = complete_runner(run, radius, method)
    results, solve_time = _solve_slices(geometry, run, warm_start, solver_options, progress)
    connectors = straight_connectors(geometry, alternate)
    turn_results, turn_totals = [], None
    if turns == "optimal":
        turn_results, connectors, turn_totals = _turns(geometry, w, field, obstacles, headland)
    paths = [sl.frame.to_field(res.x[:2]) if res.success else None
             for sl, res in zip(geometry, results)]
    metrics = _metrics(field, radius, obstacles, geometry, results, paths, connectors,
                       include_connectors)
    repairs = None
    if mode == "complete" and any(r.success for r in results):
        t0 = time.perf_counter()
        repairs = _repair_stage(geometry, results, metrics, radius, obstacles, w, base_run,
                                method, solver_options, msa.theta if msa is not None else theta,
                                boundary_speed, repair_floor, repair_budget, field, headland)
        solve_time += time.perf_counter() - t0
        if repairs.segments:
            metrics = _metrics(field, radius, obstacles, geometry, results, paths, connectors,
                               include_connectors, repairs.segments)
            paths = paths + [s.path for s in repairs.segments]
    checks = _cross_check_summary(results)
    exits = [float(np.max(-field.signed_distance(p[0], p[1]))) for p in paths if p is not None]
    counts, status, message = _plan_status(results)
    message = _turns_message(message, turn_results)
    message = _repairs_message(message, repairs)
    logger.info("coverage plan: %s; coverage %.6g, time %.6g", message,
                metrics.coverage_fraction, metrics.time)
    plan = CoveragePlan(
        field=field, radius=float(radius), w=float(w), obstacles=obstacles,
        boundary_speed=float(boundary_speed), preset=preset, method=method,
        theta=msa.theta if msa is not None else float(theta),
        msa=msa, geometry=geometry, slices=results, connectors=connectors, metrics=metrics,
        **counts, success=counts["n_failed"] == 0, status=status, message=message,
        cross_check=cc_mode, warm_start=warm_start, alternate=bool(alternate),
        solve_time=solve_time, field_exit=max(max(exits, default=0.0), 0.0), **checks,
        turns=turn_results, turn_totals=turn_totals, wall_time=time.perf_counter() - wall0,
        mode=mode, turn_mode=turns, headland=headland, repairs=repairs,
    )
    if compare and mode == "complete":
        _attach_report_plan(plan, preset=preset, warm_start=warm_start, theta=theta,
                            alternate=alternate, include_connectors=include_connectors,
                            solver_options=solver_options, x1_bounds=x1_bounds, turns=turns,
                            headland=headland, max_slices=max_slices,
                            max_obstacles=max_obstacles)
        plan["wall_time"] = time.perf_counter() - wall0  # the report plan's included
    return plan


def _attach_report_plan(plan, **kwargs):
    """The plan's field planned again in mode 'report' (`plan_coverage` with ``kwargs``
    and the plan's own inputs), attached as ``plan.report_plan`` with the price of
    completeness (`~pontryagin_cov.coverage.complete.price_of_completeness`)."""
    from .complete import price_of_completeness

    with _progress.nested("report plan"):
        report = plan_coverage(plan.field, plan.radius, plan.obstacles, w=plan.w,
                               boundary_speed=plan.boundary_speed, method=plan.method,
                               cross_check=plan.cross_check, mode="report", **kwargs)
    plan["report_plan"] = report
    plan["price_of_completeness"] = price_of_completeness(plan, report)


def _turns(geometry, w, field, obstacles, headland, cell_of=None):
    """Stage 3: the optimal turns, their paths and their totals (solve time included);
    with ``cell_of`` (sweep index -> cell), only between sweeps of one cell."""
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        # the planner reports failed turns itself, once (`_turns_message`)
        warnings.simplefilter("ignore", PontryaginCovWarning)
        turn_results, paths = optimal_turns(geometry, w, field, obstacles, headland,
                                            cell_of=cell_of)
    totals = totals_of_turns(turn_results, paths)
    totals["solve_time"] = time.perf_counter() - t0
    for res in turn_results:
        if not res.success:
            logger.warning("turn after %s %d failed (status %d): %s", *res.after,
                           res.status, res.message)
    return turn_results, paths, totals


def _turns_message(message, turn_results):
    """The plan's message with its failed turns named (and one `PlanWarning`).

    The slices' status stands; the trajectory is not executable (a straight
    connector replaces each failed turn), and the plan says so.
    """
    failed = [res.after[1] for res in turn_results if not res.success]
    if failed:
        message += (f"; {len(failed)} of {len(turn_results)} turns failed (after "
                    f"sweeps {failed}): straight connectors, not executable")
        warnings.warn(f"coverage plan: {message}", PlanWarning, stacklevel=3)
    return message


def _repairs_message(message, repairs):
    """The plan's message with the repair passes left out for a failed segment named
    (and one `PlanWarning`); the slices' status stands."""
    if repairs is not None and repairs.get("failed"):
        from .._text import plural

        message += (f"; the repair tour left {plural(repairs.failed, 'pass', 'passes')} out: "
                    "a segment was not solved")
        warnings.warn(f"coverage plan: {message}", PlanWarning, stacklevel=3)
    return message


def _headland(headland, boundary_speed, turns, field, radius):
    """The headland width and the sweeps' boundary speed (see `plan_coverage`), checked."""
    from .._checks import real
    from .field import field_and_radius

    r = field_and_radius(field, radius)
    if headland is None:
        headland = HEADLAND_RADII * r
    elif not (isinstance(headland, float) and headland == math.inf):
        headland = real("headland", headland, low=0.0)
    if boundary_speed is None:
        boundary_speed = 0.0 if (turns == "optimal" and headland == 0.0) else 1.0
    else:
        boundary_speed = real("boundary_speed", boundary_speed, low=0.0)
        if turns == "optimal" and headland == 0.0 and boundary_speed > 0.0:
            raise ValueError(
                f"`boundary_speed` {boundary_speed:g} with `headland` 0: a sweep that reaches "
                "the field edge moving outwards cannot turn inside the field; leave "
                "`boundary_speed` out (0, rest to rest) or give a positive `headland`.")
    return headland, boundary_speed


def _geometry(field, radius, obstacles, mode, theta, preset, alternate, turns, cell_args, *,
              w, boundary_speed, x1_bounds, max_slices, max_obstacles):
    """Stage 1: the sweeps ``(geometry, msa, alternate)`` of a convex field; in the
    complete mode, a field with a disc group the corridor cannot absorb (4r or wider
    across the sweeps, or touching the boundary: `~pontryagin_cov.coverage.cells.needs_cells`),
    or whose discs wall off some sweep, is planned by cells instead (the
    `CoveragePlan` of `_plan_by_cells` is returned), as is a field that is not convex."""
    if not field.convex:
        by_cells = _by_cells(field, radius, obstacles, mode, theta, turns, preset,
                             max_slices, max_obstacles, w, boundary_speed)
        return _plan_by_cells(field, radius, obstacles, by_cells, **cell_args)
    with _held_logs("pontryagin_cov.coverage.sweeps") as held:
        geometry, msa = make_slices(field, radius, obstacles, w=w, theta=theta,
                                    boundary_speed=boundary_speed, preset=preset,
                                    alternate=alternate, x1_bounds=x1_bounds,
                                    max_slices=max_slices, max_obstacles=max_obstacles)
    if alternate is None:
        alternate = preset != "report"
    if mode == "complete":
        from .complete import complete_geometry

        from .cells import needs_cells

        th = msa.theta if msa is not None else float(theta)
        walled = [sl.index for sl in geometry if sl.problem is None]
        _, blocking = needs_cells(field, radius, obstacles, th)
        if (walled or blocking) and preset is None:
            # discs the corridor cannot absorb: plan by cells
            logger.info("discs %s are wider than the corridor (sweeps %s walled off): the "
                        "field is planned by cells", list(blocking), walled)
            return _plan_by_cells(field, radius, obstacles,
                                  (th, msa, tuple(sorted(set(blocking) | {
                                      j for sl in geometry for j in sl.blocking}))),
                                  **cell_args)
        held.release()
        geometry = complete_geometry(geometry, field, radius, obstacles, w=w,
                                     theta=msa.theta if msa is not None else theta,
                                     boundary_speed=boundary_speed, x1_bounds=x1_bounds,
                                     alternate=alternate, preset=preset,
                                     reach=0.5 * cell_args["headland"])
    else:
        held.release()
    return geometry, msa, alternate


class _held_logs:
    """Hold a logger's records back until `release` (dropped if never released): the
    sweeps' "walled off, skipped" warnings are not true of a field then planned by cells."""

    def __init__(self, name):
        self.logger = logging.getLogger(name)
        self.records = []

    def __enter__(self):
        self.filter = lambda record: self.records.append(record) and False
        self.logger.addFilter(self.filter)
        return self

    def __exit__(self, *exc):
        self.logger.removeFilter(self.filter)
        return False

    def release(self):
        for record in self.records:
            self.logger.handle(record)
        self.records = []


def _by_cells(field, radius, obstacles, mode, theta, turns, preset, max_slices, max_obstacles,
              w, boundary_speed):
    """``(theta, msa, blocking)`` of a field that is not convex or has holes, every input
    checked, for `_plan_by_cells`; such a field is only planned by cells (the complete mode)."""
    from .._checks import real, weight
    from .cells import needs_cells
    from .field import field_and_radius, msa_direction
    from .sweeps import _check_counts

    r = field_and_radius(field, radius)
    obstacles = _check_counts(field, obstacles, max_slices, max_obstacles)
    weight(w)
    if mode != "complete" or preset is not None:
        raise ValueError(
            "`field` is not convex or has holes: only mode='complete' (the default, without "
            "a preset) covers it, by cells.")
    msa = None
    if theta is None:
        msa = msa_direction(field, obstacles)
        theta = msa.theta
    theta = real("theta", theta)
    _, blocking = needs_cells(field, r, obstacles, theta)
    return theta, msa, blocking


def _plan_by_cells(field, radius, obstacles, by_cells, *, w, boundary_speed, method,
                   cross_check, warm_start, solver_options, progress, x1_bounds,
                   include_connectors, compare, max_slices, max_obstacles, repair_floor,
                   repair_budget, wall0, turns, headland):
    """`plan_coverage` by cells (`~pontryagin_cov.coverage.cells`): layout, solves,
    transfers, the repair tour (`~pontryagin_cov.coverage.cell_repair`) and, with
    ``turns='optimal'``, the turns between the sweeps of each cell."""
    from .cells import cell_report, cell_transfers, layout_cells
    from .complete import complete_runner

    theta, msa, blocking = by_cells
    optimal = turns == "optimal"
    layout = layout_cells(field, radius, obstacles, theta, w=w, boundary_speed=boundary_speed,
                          x1_bounds=x1_bounds, max_slices=max_slices, rest_at_walls=optimal)
    geometry = layout.geometry
    base, cc_mode = _solver(method, cross_check, warm_start)
    run = _reported(complete_runner(base, radius, method))
    results, solve_time = _solve_slices(geometry, run, warm_start, solver_options, progress)
    t0 = time.perf_counter()
    leg_options = dict(solver_options)
    if method == "indirect":
        leg_options.setdefault("formulation", "exact")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        transfers = cell_transfers(layout, results, obstacles, w, base, leg_options, field,
                                   radius)
    solve_time += time.perf_counter() - t0
    turn_results, turn_totals, connectors = _cell_joins(layout, transfers, w, field, obstacles,
                                                        headland if optimal else None)
    paths = [sl.frame.to_field(res.x[:2]) if res.success else None
             for sl, res in zip(geometry, results)]
    metrics = _metrics(field, radius, obstacles, geometry, results, paths, connectors,
                       include_connectors)
    repairs = None
    if any(r.success for r in results):
        t0 = time.perf_counter()
        repairs = _cell_repair_stage(layout, geometry, results, metrics, radius, obstacles, w,
                                     _reported(base), method, field, solver_options,
                                     repair_floor, repair_budget)
        solve_time += time.perf_counter() - t0
        if repairs.segments:
            metrics = _metrics(field, radius, obstacles, geometry, results, paths, connectors,
                               include_connectors, repairs.segments)
    _add_cell_metrics(metrics, layout, transfers)
    pen = _dense_penetration(field, obstacles, geometry, results, transfers, repairs)
    checks = _cross_check_summary(results)
    counts, status, message = _plan_status(results)
    bad = [k for k, tr in transfers.items() if not tr.success]
    if bad:
        message += f"; {len(bad)} of {len(transfers)} transfers failed (after sweeps {bad})"
        if status == PLAN_SOLVED or status == PLAN_SLICE_INFEASIBLE:
            status = PLAN_SLICE_FAILED
            warnings.warn(f"coverage plan: {message}", PlanWarning, stacklevel=3)
    message = _turns_message(message, turn_results)
    if layout.pockets:
        message += (f"; {len(layout.pockets)} walled-off pocket(s) of area "
                    f"{sum(layout.pockets):.6g}, {metrics.pocket_area:.6g} of it out of "
                    "reach, not covered")
    plan = CoveragePlan(
        field=field, radius=float(radius), w=float(w), obstacles=obstacles,
        boundary_speed=float(boundary_speed), preset=None, method=method, theta=float(theta),
        msa=msa, geometry=geometry, slices=results, connectors=connectors, metrics=metrics,
        **counts, success=counts["n_failed"] == 0 and not bad, status=status, message=message,
        cross_check=cc_mode, warm_start=warm_start, alternate=True, solve_time=solve_time,
        field_exit=pen["boundary"], **checks, turns=turn_results, turn_totals=turn_totals,
        wall_time=time.perf_counter() - wall0, mode="complete",
        cells=cell_report(layout, metrics.covered_region), layout=layout,
        transfers=transfers, penetration=pen, blocking=tuple(blocking), turn_mode=turns,
        headland=headland if optimal else None, repairs=repairs,
    )
    logger.info("coverage plan by %d cells: %s; coverable fraction %.6g", len(layout.cells),
                message, metrics.coverable_fraction)
    if compare and field.convex:  # the report's mode needs a convex field
        _attach_report_plan(plan, warm_start=warm_start, theta=theta,
                            include_connectors=include_connectors,
                            solver_options=solver_options, x1_bounds=x1_bounds,
                            max_slices=max_slices, max_obstacles=max_obstacles)
        plan["wall_time"] = time.perf_counter() - wall0  # the report plan's included
    return plan


def _cell_joins(layout, transfers, w, field, obstacles, headland):
    """The turns inside the cells (``headland`` None: none, straight connectors) and
    the path joining each sweep to the next: ``(turns, their totals, connectors)``."""
    geometry = layout.geometry
    turn_results, turn_totals, turn_paths = [], None, {}
    if headland is not None:
        cell_of = {k: i for i, c in enumerate(layout.cells) for k in c["sweeps"]}
        turn_results, paths, turn_totals = _turns(geometry, w, field, obstacles, headland,
                                                  cell_of=cell_of)
        turn_paths = {res.after[1]: p for res, p in zip(turn_results, paths)}
    connectors = []
    for k in range(len(geometry) - 1):
        tr = transfers.get(k)
        if tr is not None and tr.success:
            connectors.append(tr.path)
        elif k in turn_paths:
            connectors.append(turn_paths[k])
        else:
            connectors.append(np.column_stack([geometry[k].end, geometry[k + 1].start]))
    return turn_results, turn_totals, connectors


def _cell_repair_stage(layout, geometry, results, metrics, radius, obstacles, w, run, method,
                       field, options, floor, budget):
    """The repair tour of a plan by cells (`~pontryagin_cov.coverage.cell_repair`)."""
    from .cell_repair import repair_by_cells
    from .repair import REPAIR_FLOOR

    _progress.stage("repair")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        return repair_by_cells(layout, geometry, results, metrics, radius, obstacles, w, run,
                               method, field, options,
                               floor=REPAIR_FLOOR if floor is None else floor, budget=budget)


def _reported(run):
    """``run`` with a ValueError raised inside the slice solver (a degenerate seed of
    an exact structure) turned into a failed result that says so."""
    from ..ocp.verify import infeasible_result

    def guarded(problem, guess, options):
        try:
            return run(problem, guess, options)
        except ValueError as exc:
            res = infeasible_result(f"the solver raised {type(exc).__name__}: {exc}",
                                    method="none", sol=None, niter=0, n_nodes=0,
                                    continuation_steps=0, arcs=[], solve_time=0.0,
                                    stage="slice solver")
            res["status"] = 1
            return res
    return guarded


def _add_cell_metrics(metrics, layout, transfers):
    """Transfers into the totals; the coverable area, its covered fraction, the pockets."""
    solved = [tr for tr in transfers.values() if tr.success]
    # the metrics stay the sweeps' (the report's figures); `CoveragePlan.totals` adds these
    for key in ("time", "energy", "cost"):
        metrics["transfer_" + key] = float(sum(tr[key if key != "time" else "tf"]
                                               for tr in solved))
    cov = layout.coverable
    got = 0.0
    if metrics.covered_region is not None:
        got = float(metrics.covered_region.intersection(cov.region).area)
    metrics["coverable_area"] = float(cov.area)
    metrics["coverable_covered"] = got
    metrics["coverable_fraction"] = got / cov.area if cov.area > 0 else float("nan")
    # the free area no footprint from the start reaches, and the walled-off regions
    metrics["pocket_area"] = max(float(cov.free_area - cov.area), 0.0)
    metrics["pockets"] = layout.pockets
    metrics["n_transfers"] = len(transfers)


def _dense_penetration(field, obstacles, geometry, results, transfers, repairs=None):
    """The dense check of every solved sweep, transfer and repair segment against the
    field's boundary, its holes and every disc (`~pontryagin_cov.coverage.metrics.penetration`)."""
    from .metrics import penetration

    worst = {"boundary": 0.0, "holes": 0.0, "discs": 0.0}
    pieces = list(zip(geometry, results))
    pieces += [(seg, seg.result) for seg in (repairs.segments if repairs is not None else [])]
    for sl, res in pieces:
        if not res.success:
            continue
        t = np.linspace(0.0, float(res.tf), 4001)
        xy = sl.frame.to_field(np.asarray(res.sol(t), dtype=float)[:2])
        for key, val in penetration(field, obstacles, xy).items():
            worst[key] = max(worst[key], val)
    for tr in transfers.values():
        for key, val in tr.penetration.items():
            worst[key] = max(worst[key], val)
    return worst


def _resolve_mode(mode, preset):
    """``mode`` given, or the default: ``'report'`` under ``preset='report'``, else ``'complete'``."""
    if mode is None:
        return "report" if preset == "report" else "complete"
    if mode not in MODES:
        raise ValueError(f"`mode` must be one of {MODES}, got {mode!r}.")
    return mode


def _check_options(method, warm_start, turns, alternate, preset, solver_options, progress):
    """Refuse option values `plan_coverage` does not know, naming the argument.

    Returns the solver options as a dict, their names checked against the
    slice solver's keywords (a typo would otherwise fail in the first solve).
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ValueError(f"`method` must be one of {METHODS}, got {method!r}.")
    if turns not in TURNS:
        raise ValueError(f"`turns` must be 'straight' or 'optimal', got {turns!r}.")
    if isinstance(warm_start, bool) or warm_start not in PLAN_WARM_STARTS:
        raise ValueError(f"`warm_start` must be one of {PLAN_WARM_STARTS}, got {warm_start!r}.")
    if progress is not None and not callable(progress):
        raise TypeError(f"`progress` must be callable or None, got {type(progress).__name__}.")
    return options("solver_options", solver_options, _solver_keywords(method))


def _solver_keywords(method):
    """The keyword options the slice solver of ``method`` takes (``solver_options``)."""
    import inspect

    if method == "indirect":
        from ..ocp.indirect import solve_indirect as solver
    else:
        from ..ocp.direct import solve_direct as solver
    skip = {"problem", "guess", "raise_on_failure"}
    return {k for k in inspect.signature(solver).parameters if k not in skip}


def _solve_slices(geometry, run, warm_start, options, progress):
    """Stage 2: every slice solved in sweep order; ``(results, solve time)``.

    A failed slice is logged here once; its result says why.
    """
    results, prev, solve_time = [], None, 0.0
    for k, sl in enumerate(geometry):
        _progress.stage("sweeps", k, len(geometry))
        if sl.problem is None:
            res = _infeasible_result(sl)
        else:
            guess = _previous_guess(prev, sl, warm_start)
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                # The planner reports failed slices itself, once, below.
                warnings.simplefilter("ignore", PontryaginCovWarning)
                res = run(sl.problem, guess, options)
            solve_time += time.perf_counter() - t0
            # the seed the solver really used: a complete-mode sweep with
            # windows solves its segments from their own closed forms
            got = res.get("warm_start")
            res["warm_started"] = guess is not None and got in (None, "guess", "previous")
            if res["warm_started"]:
                res["warm_start"] = "previous"
            if res.success:
                prev = (sl, res)
            else:
                logger.warning("slice %d failed (status %d): %s", sl.index, res.status,
                               res.message)
        res["index"] = sl.index
        results.append(res)
        if progress is not None:
            progress(sl.index, len(geometry), res)
    _progress.stage("sweeps", len(geometry), len(geometry))
    return results, solve_time


def _previous_guess(prev, sl, warm_start):
    """The previous slice's solution in this slice's frame, if ``warm_start`` asks for it."""
    if prev is None or warm_start not in ("previous", "auto"):
        return None
    psl, pres = prev
    if pres.get("method") == "direct":
        return None  # the direct solver is seeded by its own closed form
    common = set(psl.obstacle_ids) & set(sl.obstacle_ids)
    if warm_start == "previous" or (sl.obstacle_ids and common):
        return _MappedGuess(pres, psl, sl)
    return None


def _repair_stage(geometry, results, metrics, radius, obstacles, w, run, method, options,
                  theta, speed, floor, budget, field, headland):
    """Stage 5 of the complete mode: the repair tour over the sweeps' residue, kept to
    the field grown by the headland (the turns' region)."""
    from .repair import REPAIR_FLOOR, repair_tour

    _progress.stage("repair")
    with warnings.catch_warnings():
        # a failed segment is left out and counted by the tour itself (its message)
        warnings.simplefilter("ignore", PontryaginCovWarning)
        return repair_tour(geometry, results, metrics, radius, obstacles, w, run, method,
                           options, theta=theta, speed=speed,
                           floor=REPAIR_FLOOR if floor is None else floor, budget=budget,
                           field=field, headland=headland)


def _metrics(field, radius, obstacles, geometry, results, paths, connectors, include_connectors,
             repairs=()):
    """Stage 4: the coverage metrics of the solved slices (and the repair tour's segments)."""
    _progress.stage("metrics")
    ok = [res.success for res in results]
    return coverage_metrics(
        field, radius, paths, obstacles,
        repairs=[(s.path, s.result.tf, s.result.energy, s.result.cost) for s in repairs],
        tf=[r.tf if r.success else None for r in results],
        energy=[r.energy if r.success else None for r in results],
        cost=[r.cost if r.success else None for r in results],
        connectors=connectors, include_connectors=include_connectors,
        reference_path_length=sum(sl.length for sl, s in zip(geometry, ok) if s),
    )


def _cross_check_summary(results):
    """The slices whose two solutions disagree, and those where the other method failed."""
    checks = [(r["index"], r["cross_check"]) for r in results if r.get("cross_check") is not None]
    disagree = [k for k, cc in checks if all(cc.success) and not cc.agree]
    other_failed = [k for k, cc in checks if not all(cc.success)]
    if other_failed:
        logger.warning("cross-check: the other method failed on slices %s", other_failed)
    if disagree:
        logger.warning("cross-check disagrees on slices %s", disagree)
    return {"cross_check_disagree": disagree, "cross_check_failed": other_failed}


def _plan_status(results):
    """The plan's counts, its status (`~pontryagin_cov.exceptions.PLAN_MESSAGES`) and message."""
    n = len(results)
    infeasible = [r["index"] for r in results if r.status == INFEASIBLE]
    failed = [r["index"] for r in results if not r.success and r.status != INFEASIBLE]
    counts = {"n_solved": n - len(failed) - len(infeasible), "n_failed": len(failed),
              "n_infeasible": len(infeasible)}
    if failed:
        message = f"{len(failed)} of {n} slices failed: {failed}"
        warnings.warn(f"coverage plan: {message}", PlanWarning, stacklevel=3)
        return counts, PLAN_SLICE_FAILED, message
    if infeasible:
        message = f"all feasible slices solved; {len(infeasible)} infeasible: {infeasible}"
        return counts, PLAN_SLICE_INFEASIBLE, message
    return counts, PLAN_SOLVED, f"all {n} slices solved"


class _MappedGuess:
    """A previous slice's solution expressed in the next slice's frame (warm start).

    The path is moved across by the sweep spacing (Algorithm 1), so it runs at
    the same offset from the new sweep line; when the direction of travel
    reverses, time is reversed too: ``x(t) -> x(tf - t)``, velocities and the
    position costates change sign, the velocity costates (hence ``u``) do not,
    which keeps the state, costate and ``H`` equations satisfied.
    """

    def __init__(self, result, prev, cur):
        self._sol = result.sol
        self.tf = float(result.tf)
        self._reverse = prev.forward != cur.forward
        # The previous frame, shifted onto the current sweep line.
        shift = cur.offset - prev.offset
        nrm = np.array([-math.sin(cur.frame.angle), math.cos(cur.frame.angle)])
        if not cur.forward:
            nrm = -nrm
        origin = prev.frame.origin + shift * nrm
        self._prev = SliceFrame(origin=origin, angle=prev.frame.angle)
        self._cur = cur.frame

    def sol(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self._reverse:
            y = np.asarray(self._sol(self.tf - t), dtype=float)
            sign = np.array([1, 1, -1, -1, -1, -1, 1, 1], dtype=float)[:, None]
            y = y * sign
        else:
            y = np.asarray(self._sol(t), dtype=float)
        R = self._cur.rotation.T @ self._prev.rotation
        pos = self._cur.to_local(self._prev.to_field(y[0:2]))
        return np.vstack([pos, R @ y[2:4], R @ y[4:6], R @ y[6:8]])


def _infeasible_result(sl):
    """The result of a slice found infeasible before solving (`INFEASIBLE`)."""
    return infeasible_result(sl.infeasible, method="none", sol=None, niter=0, n_nodes=0,
                             continuation_steps=0, arcs=[], solve_time=0.0,
                             infeasible=True, blocking=sl.blocking)


def _solver(method, cross_check, warm_start):
    """The slice solver ``run(problem, guess, options)``, and the cross-check mode.

    ``guess`` (the previous slice's solution, or None) seeds the indirect
    solve whenever it is given, cross-checked or not; without one the seed is
    ``warm_start``'s (None: the closed form). The result's ``warm_start``
    says which seed the indirect solve got.
    """
    from ..ocp.crosscheck import _cross_check_mode

    mode = _cross_check_mode(cross_check)
    if mode is not None or warm_start == "direct":
        from ..ocp.crosscheck import solve_slice

        seed = "direct" if warm_start == "direct" else "analytic"
        key = "indirect_options" if method == "indirect" else "direct_options"

        def run(problem, guess, options):
            if method != "indirect" or seed == "direct":
                guess = None  # the direct solve makes its own start
            return solve_slice(problem, method=method, cross_check=mode, warm_start=seed,
                               guess=guess, **{key: options})
    elif method == "indirect":
        from ..ocp.indirect import solve_indirect

        def run(problem, guess, options):
            res = solve_indirect(problem, guess=guess, **options)
            res["warm_start"] = "analytic" if guess is None else "previous"
            return res
    else:
        from ..ocp.direct import solve_direct

        def run(problem, guess, options):
            return solve_direct(problem, **options)
    return run, mode
