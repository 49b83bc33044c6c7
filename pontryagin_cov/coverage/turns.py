"""The turns between sweeps, each solved as its own minimum time/energy problem.

With ``turns='optimal'`` (alternating sweeps only) the move from one sweep's
end state to the next one's start state is a slice of its own, with no
constraint: the robot turns in the headland beyond the field edge.
"""

import numpy as np

from ..ocp.problem import SliceProblem
from .metrics import path_length

__all__ = ["optimal_turns", "totals_of_turns"]


def optimal_turns(geometry, w, connectors, n_samples=101):
    """Each turn solved as its own small optimal-control problem.

    A turn runs from the end state of one sweep to the start state of the
    next (both in the field frame): the same double integrator and running
    cost, free final time, and no constraint: a robot that reaches the field
    edge at speed ``v`` turns in the headland beyond it. Without constraints
    the optimum is the closed-form free extremal (`solve_indirect` confirms it
    in one Newton step). Where a sweep is infeasible, the straight connector
    is kept and that turn is not solved.

    Parameters
    ----------
    geometry : list of SweepSlice
        The sweeps, in order, with their problems (None where infeasible).
    w : float
        Time weight of the running cost.
    connectors : list of ndarray, shape (2, 2)
        The straight connectors, kept where a turn is not solved.
    n_samples : int
        Points of each turn path.

    Returns
    -------
    turns : list of SliceResult or None
    paths : list of ndarray, shape (2, m)
        The turn paths, or the straight connector where no turn was solved.
    """
    from ..ocp.indirect import solve_indirect  # SymPy only when a turn is solved

    turns, paths = [], []
    for k in range(len(geometry) - 1):
        a, b = geometry[k], geometry[k + 1]
        if a.problem is None or b.problem is None:
            turns.append(None)
            paths.append(connectors[k])
            continue
        xa = a.frame.state_to_field(a.problem.xf)[:, 0]
        xb = b.frame.state_to_field(b.problem.x0)[:, 0]
        res = solve_indirect(SliceProblem(xa, xb, w))
        turns.append(res)
        if res.success:
            t = np.linspace(0.0, res.tf, n_samples)
            paths.append(res.sol(t)[:2])
        else:  # reported in the result; the straight connector is drawn
            paths.append(connectors[k])
    return turns, paths


def totals_of_turns(turn_results, connectors):
    """Time, energy and cost of the solved turns, and the length of the turn paths.

    Parameters
    ----------
    turn_results : list of SliceResult or None
    connectors : list of ndarray, shape (2, m)
        The turn paths (or straight connectors).
    """
    solved = [r for r in turn_results if r is not None and r.success]
    return {
        "n_solved": len(solved),
        "time": float(sum(r.tf for r in solved)),
        "energy": float(sum(r.energy for r in solved)),
        "cost": float(sum(r.cost for r in solved)),
        "path_length": float(sum(path_length(p) for p in connectors)),
    }
