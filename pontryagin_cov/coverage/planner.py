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
   the transfers between cells; with moving discs (``problem.moving``) stages
   2 and 3 are one, `~pontryagin_cov.coverage.timeline.solve_in_order` ->
   ``(Sweeps, Joins, Timeline)``: every sweep, turn and transfer solved in
   execution order, each from the absolute time the piece before it ends;
4. the metrics (`~pontryagin_cov.coverage.metrics.plan_metrics` ->
   `CoverageMetrics`);
5. the repair tour of the complete mode
   (`~pontryagin_cov.coverage.repair_stage.repair_stage`), after which the metrics
   are counted again (with moving discs it starts at ``Timeline.end``, each of
   its segments from the time the one before it ends);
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
from .problem import HEADLAND_RADII, PARAMETERS_DOC, PLAN_WARM_STARTS, TURNS, CoverageProblem

__all__ = ["plan_coverage", "solve_coverage", "STAGES", "PLAN_WARM_STARTS", "TURNS",
           "HEADLAND_RADII"]

#: The stages a plan reports to ``on_stage`` (`plan_coverage`), in order, by the steps
#: they count: 'geometry' (the sweep lines of a field as one cell) and, by cells,
#: 'decomposition' (counting its cuts), 'coverable area', 'cell order' (then
#: `~pontryagin_cov.coverage.cell_order.MOVES_STAGE` beyond 12 cells) and 'cells' (the
#: sweeps of each cell) are the layout; 'sweeps' is `solves`; 'transfers' and 'turns'
#: are the joins; 'metrics'; 'repair' (the complete mode, after which the metrics are
#: counted again).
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
{problem_parameters}    progress : callable, optional
        ``progress(k, n, result)`` after each slice.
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


plan_coverage.__doc__ = plan_coverage.__doc__.replace("{problem_parameters}", PARAMETERS_DOC)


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
    if problem.moving:
        from .timeline import solve_in_order

        sweeps, joins, timeline = solve_in_order(problem, layout, progress)
    else:
        sweeps, timeline = solve_sweeps(problem, layout, progress), None
        joins = join_sweeps(problem, layout)
    metrics = plan_metrics(problem, layout, sweeps, joins)
    repairs = repair_stage(problem, layout, sweeps, metrics, timeline)
    if repairs is not None and repairs.segments:
        metrics = plan_metrics(problem, layout, sweeps, joins, repairs)
    report = _report_plan(problem)
    return assemble_plan(problem, Products(layout, sweeps, joins, metrics, repairs, report,
                                           timeline), time.perf_counter() - wall0)


def _report_plan(problem):
    """With ``compare``, the same problem planned in mode 'report' (a convex field only)."""
    if not (problem.compare and problem.mode == "complete" and problem.field.convex):
        return None
    with _progress.nested("report plan"):
        return solve_coverage(problem.report_mode())
