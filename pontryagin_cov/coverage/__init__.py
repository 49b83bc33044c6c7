"""Coverage planning of a field: sweeps, the planner, the plan and its metrics (imports `ocp`)."""
