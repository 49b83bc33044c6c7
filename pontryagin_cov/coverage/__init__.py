"""Coverage planning of a field: sweeps, the planner, the plan and its metrics (imports `ocp`)."""

__all__ = ["MODES", "TURNS"]

#: The planner's modes (`plan_coverage`'s ``mode``; the complete mode: `coverage.complete`).
MODES = ("complete", "report")
#: The planner's turns (`plan_coverage`'s ``turns``: `coverage.turns`, or straight connectors).
TURNS = ("straight", "optimal")
