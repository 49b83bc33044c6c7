"""`plan_coverage`: the coverage of a field, planned as one pipeline of named stages.

`plan_coverage` checks its arguments once, into a
`~pontryagin_cov.coverage.problem.CoverageProblem`, and `solve_coverage` runs
the stages on it, each taking the problem and the typed products of the stages
before it:

1. the layout (`~pontryagin_cov.coverage.layout.lay_out` -> `Layout`): the
   sweep lines and one `SliceProblem` per sweep, of the field as one cell or
   by cells;
2. the sweeps (`~pontryagin_cov.coverage.solves.solve_sweeps` -> `Sweeps`):
   each solved by the problem's slice solver
   (`~pontryagin_cov.ocp.solvers.SliceSolver`), seeded as ``warm_start`` says;
3. the joins (`~pontryagin_cov.coverage.joins.join_sweeps` -> `Joins`): the
   turns inside each cell (optimal, or the report's straight connectors) and
   the transfers between cells;
4. the metrics (`~pontryagin_cov.coverage.metrics.plan_metrics` ->
   `CoverageMetrics`);
5. the repair tour of the complete mode
   (`~pontryagin_cov.coverage.repair_stage.repair_stage`), after which the metrics
   are counted again;
6. the plan (`~pontryagin_cov.coverage.plan.assemble_plan` -> `CoveragePlan`),
   built once from the products, with its status and message.

With ``compare`` the same problem in ``mode='report'`` is solved as well
(`CoverageProblem.report_mode`), and the price of completeness attached.

The vocabulary (the same as `~pontryagin_cov.ocp.crosscheck.solve_slice`'s):
``method`` is the slice solver (``'indirect'`` or ``'direct'``);
``cross_check`` says how each slice is also solved by the other method and
compared (``'warm'``, ``'cold'`` or None); ``warm_start`` names the seed of the
indirect solve (`~pontryagin_cov.coverage.solves`).
"""

import time

from .. import _progress
from .._checks import MAX_OBSTACLES, MAX_SLICES
from .problem import HEADLAND_RADII, PLAN_WARM_STARTS, TURNS, CoverageProblem

__all__ = ["plan_coverage", "solve_coverage", "STAGES", "PLAN_WARM_STARTS", "TURNS",
           "HEADLAND_RADII"]

#: The stages a plan reports to ``on_stage`` (`plan_coverage`), in order: a plan by cells
#: has 'decomposition' (counting its cuts), 'coverable area', 'cell order' (then
#: `~pontryagin_cov.coverage.cell_order.MOVES_STAGE` beyond 12 cells), 'cells' (the sweeps
#: of each cell) and 'transfers'; a plan in the complete mode 'repair' (after which
#: the metrics are counted again).
STAGES = ("geometry", "decomposition", "coverable area", "cell order", "cells", "sweeps",
          "transfers", "turns", "metrics", "repair")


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
    if progress is not None and not callable(progress):
        raise TypeError(f"`progress` must be callable or None, got {type(progress).__name__}.")
    problem = CoverageProblem(
        field, radius, obstacles, w=w, boundary_speed=boundary_speed, preset=preset,
        method=method, cross_check=cross_check, warm_start=warm_start, theta=theta,
        alternate=alternate, include_connectors=include_connectors,
        solver_options=solver_options, x1_bounds=x1_bounds, turns=turns, headland=headland,
        mode=mode, compare=compare, max_slices=max_slices, max_obstacles=max_obstacles,
        repair_floor=repair_floor, repair_budget=repair_budget)
    return solve_coverage(problem, progress)


def solve_coverage(problem, progress=None):
    """The plan of a `~pontryagin_cov.coverage.problem.CoverageProblem`: the pipeline's
    stages in order (see the module notes).

    Parameters
    ----------
    problem : CoverageProblem
    progress : callable, optional
        ``progress(k, n, result)`` after each sweep.

    Returns
    -------
    CoveragePlan
    """
    from .joins import join_sweeps
    from .layout import lay_out
    from .metrics import plan_metrics
    from .plan import Products, assemble_plan
    from .repair_stage import repair_stage
    from .solves import solve_sweeps

    wall0 = time.perf_counter()
    layout = lay_out(problem)
    sweeps = solve_sweeps(problem, layout, progress)
    joins = join_sweeps(problem, layout)
    metrics = plan_metrics(problem, layout, sweeps, joins)
    repairs = repair_stage(problem, layout, sweeps, metrics)
    if repairs is not None and repairs.segments:
        metrics = plan_metrics(problem, layout, sweeps, joins, repairs)
    report = _report_plan(problem)
    return assemble_plan(problem, Products(layout, sweeps, joins, metrics, repairs, report),
                         time.perf_counter() - wall0)


def _report_plan(problem):
    """With ``compare``, the same problem planned in mode 'report' (a convex field only)."""
    if not (problem.compare and problem.mode == "complete" and problem.field.convex):
        return None
    with _progress.nested("report plan"):
        return solve_coverage(problem.report_mode())
