"""One slice: its problem, necessary conditions and solvers (never imports `coverage`).

The vocabulary of `~pontryagin_cov.ocp.crosscheck.solve_slice`, which the
planner and the studies share, is defined here, where importing it imports
no solver.
"""

__all__ = ["METHODS", "SLICE_WARM_STARTS", "CROSS_CHECKS"]

#: Values of ``method``: the slice solvers.
METHODS = ("indirect", "direct")
#: The seeds one slice's indirect solve can get from the slice itself (`solve_slice`'s
#: ``warm_start``): the closed-form free extremal, or the slice's own cold direct
#: solution. A plan adds the seeds of a neighbour (`plan_coverage`'s
#: ``warm_start``: `~pontryagin_cov.coverage.planner.PLAN_WARM_STARTS`).
SLICE_WARM_STARTS = ("analytic", "direct")
#: Values of ``cross_check`` (``True`` is ``'warm'``, ``False`` is None).
CROSS_CHECKS = ("warm", "cold", None)
