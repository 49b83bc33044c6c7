"""Statuses, the exception and the warnings of the package: one table each.

A slice result's ``status`` is an integer with one message in `SLICE_MESSAGES`
(as `scipy.integrate.solve_ivp` keeps its ``MESSAGES``); a coverage plan's
``status`` has its own table, `PLAN_MESSAGES`, since it says something else
(how many of its slices were solved), not how one solve ended.

Warnings are the package's own (`PontryaginCovWarning` and its subclasses),
all `RuntimeWarning` subclasses, so that a caller catching ``RuntimeWarning``
still catches them, and the planner and the CLI silence only these.
"""

__all__ = [
    "MissingExtra",
    "SUCCESS",
    "NOT_CONVERGED",
    "CONSTRAINT_VIOLATED",
    "TIME_REVERSED",
    "HAMILTONIAN_FAILED",
    "INFEASIBLE",
    "SLICE_MESSAGES",
    "PLAN_SOLVED",
    "PLAN_SLICE_FAILED",
    "PLAN_SLICE_INFEASIBLE",
    "PLAN_MESSAGES",
    "SliceFailure",
    "PontryaginCovWarning",
    "ConvergenceWarning",
    "CrossCheckWarning",
    "PlanWarning",
]

# ------------------------------------------------------------ slice statuses
#: The slice is solved: converged, feasible on the dense grid, ``H = 0``.
SUCCESS = 0
#: The solver itself did not converge.
NOT_CONVERGED = 1
#: A constraint is violated beyond tolerance (a penalty-only solution above
#: its accuracy floor, too).
CONSTRAINT_VIOLATED = 2
#: ``tf <= 0``: a time-reversed (or degenerate) extremal, never a solution.
TIME_REVERSED = 3
#: ``max |H|`` above tolerance (the free-final-time condition failed).
HAMILTONIAN_FAILED = 4
#: No feasible path, found geometrically before solving (5 is not used, so
#: that this code keeps the value saved plans and scripts know).
INFEASIBLE = 6

#: Status of a `~pontryagin_cov.ocp.results.SliceResult` -> its meaning.
SLICE_MESSAGES = {
    SUCCESS: "solved",
    NOT_CONVERGED: "the solver did not converge",
    CONSTRAINT_VIOLATED: "a constraint is violated beyond tolerance",
    TIME_REVERSED: "time-reversed or degenerate extremal (tf <= 0)",
    HAMILTONIAN_FAILED: "max |H| above tolerance",
    INFEASIBLE: "infeasible: no passage (found geometrically, before solving)",
}

# ------------------------------------------------------------- plan statuses
#: Every slice of the plan is solved.
PLAN_SOLVED = 0
#: Some feasible slice failed.
PLAN_SLICE_FAILED = 1
#: Every feasible slice is solved, some slice is infeasible.
PLAN_SLICE_INFEASIBLE = 2

#: Status of a `~pontryagin_cov.coverage.plan.CoveragePlan` -> its meaning.
PLAN_MESSAGES = {
    PLAN_SOLVED: "all slices solved",
    PLAN_SLICE_FAILED: "some slice failed",
    PLAN_SLICE_INFEASIBLE: "all feasible slices solved, some slice infeasible",
}


class SliceFailure(RuntimeError):
    """Raised by a solver asked to raise (``raise_on_failure=True``) when it fails.

    Parameters
    ----------
    result : SliceResult
        The failed result, kept as ``.result``.
    """

    def __init__(self, result):
        super().__init__(result.message)
        self.result = result


class MissingExtra(ImportError):
    """An optional extra that a call needs is not installed; the message names the
    extra to install (``pip install "pontryagin_cov[dask]"``)."""


class PontryaginCovWarning(RuntimeWarning):
    """Base of the package's warnings (a `RuntimeWarning`)."""


class ConvergenceWarning(PontryaginCovWarning):
    """A slice was not solved (the result says why: ``status``, ``message``)."""


class CrossCheckWarning(PontryaginCovWarning):
    """Two solutions of one slice disagree, or the check has no verdict."""


class PlanWarning(PontryaginCovWarning):
    """Some slices of a coverage plan failed."""
