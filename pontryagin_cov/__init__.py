"""pontryagin_cov: optimal coverage path planning by the indirect method.

A field is swept back and forth; each sweep (a slice) is a minimum time/energy
optimal-control problem solved from Pontryagin's necessary conditions, which
SymPy derives and `scipy.integrate.solve_bvp` solves.

The package has two halves: `pontryagin_cov.ocp` solves one slice (and never
imports the other half), `pontryagin_cov.coverage` plans the coverage of a
field from slices. Every public name of both is available here, imported on
first use, so ``import pontryagin_cov`` itself imports neither SymPy nor SciPy.
"""

import importlib
import logging

__version__ = "0.1.0"

# A library never prints: its log records go nowhere unless the application (the CLI, a
# user's script) configures logging; without this, Python's last-resort handler would
# write its warnings to stderr.
logging.getLogger(__name__).addHandler(logging.NullHandler())

# Public name -> the module that defines it (imported on first access).
_EXPORTS = {
    # one slice
    "Circle": "ocp.problem",
    "SliceProblem": "ocp.problem",
    "NecessaryConditions": "ocp.conditions",
    "necessary_conditions": "ocp.conditions",
    "MovingConditions": "ocp.moving",
    "moving_conditions": "ocp.moving",
    "FreeExtremal": "ocp.guess",
    "free_extremal": "ocp.guess",
    "solve_indirect": "ocp.indirect",
    "solve_direct": "ocp.direct",
    "solve_slice": "ocp.crosscheck",
    "SliceSolver": "ocp.solvers",
    "compare_solutions": "ocp.crosscheck",
    "Arc": "ocp.results",
    "CrossCheck": "ocp.results",
    "SliceResult": "ocp.results",
    "Trajectory": "ocp.results",
    # coverage of a field
    "Field": "coverage.field",
    "random_obstacles": "coverage.field",
    "load_obstacles": "coverage.field",
    "msa_direction": "coverage.field",
    "make_slices": "coverage.sweeps",
    "plan_coverage": "coverage.planner",
    "solve_coverage": "coverage.planner",
    "CoverageProblem": "coverage.problem",
    "CoveragePlan": "coverage.plan",
    "CoverageMetrics": "coverage.metrics",
    "coverage_metrics": "coverage.metrics",
    # parameter studies (many plans, in parallel)
    "StudySpec": "studies.spec",
    "study_spec": "studies.spec",
    "run_study": "studies.runner",
    # the exception and the warnings (the status tables: pontryagin_cov.exceptions)
    "SliceFailure": "exceptions",
    "MissingExtra": "exceptions",
    "PontryaginCovWarning": "exceptions",
    "ConvergenceWarning": "exceptions",
    "CrossCheckWarning": "exceptions",
    "PlanWarning": "exceptions",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
