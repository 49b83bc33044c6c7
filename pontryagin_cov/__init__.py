"""pontryagin_cov: optimal coverage path planning by the indirect method.

A field is swept back and forth; each sweep (a slice) is a minimum time/energy
optimal-control problem solved from Pontryagin's necessary conditions, which
SymPy derives and `scipy.integrate.solve_bvp` solves.

The public names are imported on first use (PEP 562), so ``import
pontryagin_cov`` and ``pontryagin-cov --help`` load neither SymPy nor the
solvers.
"""

import importlib

__version__ = "0.1.0"

# public name -> submodule that defines it
_EXPORTS = {
    "Circle": "ocp.problem",
    "SliceProblem": "ocp.problem",
    "NecessaryConditions": "ocp.conditions",
    "necessary_conditions": "ocp.conditions",
    "FreeExtremal": "ocp.guess",
    "free_extremal": "ocp.guess",
    "solve_indirect": "ocp.indirect",
    "solve_direct": "ocp.direct",
    "cross_check": "ocp.crosscheck",
    "solve_slice": "ocp.crosscheck",
    "Arc": "ocp.results",
    "CrossCheck": "ocp.results",
    "SliceFailure": "ocp.results",
    "SliceResult": "ocp.results",
    "Trajectory": "ocp.results",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'pontryagin_cov' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
