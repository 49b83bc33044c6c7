"""The repair, a stage of a plan in the complete mode (`~pontryagin_cov.coverage.planner`):
the repair tour over the sweeps' residue.

The tour itself is `~pontryagin_cov.coverage.repair` (a field as one cell) or
`~pontryagin_cov.coverage.cell_repair` (a plan by cells); this stage starts it
at the last solved sweep's end state, with the problem's slice solver asked
for the exact extremal only.
"""

from .. import _progress

__all__ = ["repair_stage"]


def repair_stage(problem, layout, sweeps, metrics, timeline=None):
    """The repair tour over the sweeps' residue, from the last solved sweep's end state
    (`Sweeps.end_state`), each segment solved for its exact extremal
    (`repair_tour`, or by cells `~pontryagin_cov.coverage.cell_repair.repair_by_cells`).
    None in the report's mode, or when no sweep was solved. The tour's ``solve_time``
    is its wall time (s).

    Parameters
    ----------
    problem : CoverageProblem
    layout : Layout
    sweeps : Sweeps
    metrics : CoverageMetrics
        The sweeps' metrics (their covered region and time).
    timeline : Timeline, optional
        A plan with moving discs (`~pontryagin_cov.coverage.timeline`): the tour
        starts at its ``end``, the time the sweeps and joins end.
    """
    import time
    import warnings

    from ..exceptions import PontryaginCovWarning

    if problem.mode != "complete" or not sweeps.any_solved:
        return None
    t0 = time.perf_counter()
    _progress.stage("repair")
    start = sweeps.end_state(layout)
    solver = problem.solver.exact()
    with warnings.catch_warnings():
        # a failed segment is left out and counted by the tour itself (its message)
        warnings.simplefilter("ignore", PontryaginCovWarning)
        if layout.by_cells:
            from .cell_repair import repair_by_cells

            tour = repair_by_cells(problem, layout.cells, start, metrics, solver,
                                   0.0 if timeline is None else timeline.end)
        else:
            from .repair import repair_tour

            tour = repair_tour(problem, start, metrics, solver, layout.theta,
                               0.0 if timeline is None else timeline.end)
    tour["solve_time"] = time.perf_counter() - t0
    return tour
