"""Coverage planning of a field: sweeps, the planner, the plan and its metrics (imports `ocp`)."""

__all__ = ["MODES"]

#: The planner's modes (`plan_coverage`'s ``mode``; the complete mode: `coverage.complete`).
MODES = ("complete", "report")
