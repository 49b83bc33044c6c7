"""The joins, a stage of a plan (`~pontryagin_cov.coverage.planner`): what takes the robot from each sweep to the next.

Inside a cell, consecutive sweeps are joined by a turn: with
``turns='optimal'`` each is its own minimum time/energy problem between the two
sweeps' end states, in the headland and outside the discs
(`~pontryagin_cov.coverage.turns`); with ``turns='straight'``, the report's
straight connector at the field edge (not executable: the velocity jumps).
Between the cells of a plan by cells a transfer
(`~pontryagin_cov.coverage.transfers`) routes the robot through the free
region, each leg an exact problem solved by the plan's slice solver.
"""

import dataclasses
import logging
import time
import warnings
from typing import Optional

import numpy as np

from ..exceptions import PontryaginCovWarning

__all__ = ["Joins", "join_sweeps"]

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Joins:
    """The joins of a plan (`join_sweeps`).

    Attributes
    ----------
    turns : list of SliceResult
        The optimal turns (empty with straight turns), each with ``after`` and
        ``before`` (the pieces it joins).
    turn_totals : dict or None
        Their time, energy, cost, path length, counts and ``solve_time``
        (`~pontryagin_cov.coverage.turns.totals_of_turns`); None without turns.
    transfers : dict
        Plan by cells: the index of a cell's last sweep -> the `TransferResult`
        to the next cell's first sweep (empty for one cell).
    connectors : list of ndarray, shape (2, m)
        The path from each sweep to the next, field frame: the transfer, the
        turn, or the straight connector.
    solve_time : float
        Wall time of the transfers' solves (s); the turns' is in ``turn_totals``.
    """

    turns: list
    turn_totals: Optional[dict]
    transfers: dict
    connectors: list
    solve_time: float = 0.0

    def failed_transfers(self):
        """The sweeps after which the transfer failed."""
        return [k for k, tr in self.transfers.items() if not tr.success]


def join_sweeps(problem, layout):
    """The turns and (by cells) the transfers between the sweeps of ``layout``, from each
    sweep's end state to the next one's start (a failed sweep is joined too).

    Parameters
    ----------
    problem : CoverageProblem
    layout : Layout

    Returns
    -------
    Joins
    """
    from .sweeps import connectors as straight_connectors

    transfers, solve_time = {}, 0.0
    if layout.by_cells:
        t0 = time.perf_counter()
        transfers = _transfers(problem, layout)
        solve_time = time.perf_counter() - t0
    turns, totals, turn_paths = [], None, {}
    if problem.turns == "optimal":
        turns, paths, totals = _turns(problem, layout)
        turn_paths = {res.after[1]: p for res, p in zip(turns, paths)}
        if not layout.by_cells:
            return Joins(turns, totals, transfers, paths, solve_time)
    elif not layout.by_cells:
        return Joins([], None, {}, straight_connectors(layout.geometry, problem.alternate))
    return Joins(turns, totals, transfers, _connectors(layout.geometry, transfers, turn_paths),
                 solve_time)


def _transfers(problem, layout):
    """The transfers between the cells, each leg solved for its exact extremal."""
    from .cells import cell_transfers

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        return cell_transfers(problem, layout.cells, problem.solver.exact())


def _turns(problem, layout):
    """The optimal turns, their paths and their totals (solve time included); by cells,
    only between sweeps of one cell."""
    from .turns import optimal_turns, totals_of_turns, turn_space

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        # the planner reports failed turns itself, once (its message)
        warnings.simplefilter("ignore", PontryaginCovWarning)
        space = turn_space(problem.field, problem.w, problem.obstacles, problem.headland)
        turns, paths = optimal_turns(layout.geometry, space, cell_of=layout.cell_of())
    totals = totals_of_turns(turns, paths)
    totals["solve_time"] = time.perf_counter() - t0
    for res in turns:
        if not res.success:
            logger.warning("turn after %s %d failed (status %d): %s", *res.after,
                           res.status, res.message)
    return turns, paths, totals


def _connectors(geometry, transfers, turn_paths):
    """The path joining each sweep to the next: its solved transfer, its turn, or a
    straight connector."""
    out = []
    for k in range(len(geometry) - 1):
        tr = transfers.get(k)
        if tr is not None and tr.success:
            out.append(tr.path)
        elif k in turn_paths:
            out.append(turn_paths[k])
        else:
            out.append(np.column_stack([geometry[k].end, geometry[k + 1].start]))
    return out

