"""pontryagin_cov: optimal coverage path planning by the indirect method.

A field is swept back and forth; each sweep (a slice) is a minimum time/energy
optimal-control problem solved from Pontryagin's necessary conditions, which
SymPy derives and `scipy.integrate.solve_bvp` solves.
"""

from .problem import Circle, SliceProblem
from .conditions import NecessaryConditions, necessary_conditions
from .guess import FreeExtremal, free_extremal
from .indirect import solve_indirect
from .direct import solve_direct
from .slice import cross_check, solve_slice
from .results import Arc, CrossCheck, SliceFailure, SliceResult, Trajectory

__version__ = "0.1.0"

__all__ = [
    "Arc",
    "Circle",
    "CrossCheck",
    "FreeExtremal",
    "NecessaryConditions",
    "SliceFailure",
    "SliceProblem",
    "SliceResult",
    "Trajectory",
    "free_extremal",
    "necessary_conditions",
    "solve_indirect",
    "solve_direct",
    "solve_slice",
    "cross_check",
]
