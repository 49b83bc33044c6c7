"""The sweeps and joins of a plan with moving discs, a stage of the pipeline
(`~pontryagin_cov.coverage.planner`): every piece solved in execution order, each
at its own absolute start time.

Without moving discs the sweeps (`~pontryagin_cov.coverage.solves`) and the
joins (`~pontryagin_cov.coverage.joins`) are solved as two stages, each sweep
on its own. A moving disc is where it is when the robot gets there, so here
the pieces are solved in the order the robot executes them: sweep 0 from
``t = 0``, the turn after it from the sweep's end time, the next sweep from
the turn's end, and so on; each through a `~pontryagin_cov.coverage.clock.Clock`
that adds every moving disc to the piece's problem, in the piece's frame, with
``t0`` the piece's start. The products are the same `Sweeps` and `Joins`, and a
`Timeline` of the pieces' start and end times, whose `Timeline.end` is where the
repair tour starts (`~pontryagin_cov.coverage.repair_stage`).

A piece that fails (or cannot be posed: its start inside a disc at its start
time) takes no time on the clock: the pieces after it start where it would
have started, and the plan's status says it failed. The turns take no seed
from one another and no solved turn is reused (a turn among moving discs is a
problem of its own time); the sweeps take no ``warm_start`` from the previous
sweep. By cells, the transfer between two cells starts when the last sweep of
the first ends, each of its legs from the end of the one before it
(`~pontryagin_cov.coverage.transfers.Passage`'s ``clock``).
"""

import dataclasses
import logging
import time
import warnings

from .. import _progress
from ..exceptions import PontryaginCovWarning
from .clock import Clock
from .joins import Joins
from .solves import Sweeps, _infeasible_result

__all__ = ["Timeline", "solve_in_order"]

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Timeline:
    """When each piece of a plan with moving discs runs (`solve_in_order`).

    Attributes
    ----------
    pieces : list of (str, int, float, float)
        ``(kind, index, t0, t1)`` of every solved piece in execution order:
        ``'sweep'`` (its index), ``'turn'`` or ``'transfer'`` (between two
        cells; the index of the sweep it leaves), its absolute start and end
        times.
    end : float
        The absolute time the last of them ends (the repair tour starts then).
    """

    pieces: list
    end: float


def solve_in_order(problem, layout, progress=None):
    """Every sweep, turn and transfer of ``layout`` solved in execution order, each from
    the time the piece before it ends (see the module notes).

    Parameters
    ----------
    problem : CoverageProblem
        With moving discs (``problem.moving``).
    layout : Layout
        A field as one cell or by cells (the transfer between two cells starts
        when the last sweep of the first ends).
    progress : callable, optional
        ``progress(k, n, result)`` after each sweep.

    Returns
    -------
    sweeps : Sweeps
    joins : Joins
    timeline : Timeline
    """
    run = _Run(problem, layout, progress)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        for k, sl in enumerate(layout.geometry):
            run.sweep(k, sl)
    return run.products()


class _Run:
    """The clock and the pieces of `solve_in_order` as it goes."""

    def __init__(self, problem, layout, progress):
        from .cells import transfer_pairs
        from .turns import turn_space

        self.problem, self.geometry, self.progress = problem, layout.geometry, progress
        # by cells: turns inside a cell only, a transfer after the last sweep of each
        self.cells, self.cell_of = layout.cells, layout.cell_of()
        self.pairs = ({} if layout.cells is None else
                      {pair[1][0]["sweeps"][-1]: pair for pair in transfer_pairs(layout.cells)})
        self.transfers, self.transfer_time = {}, 0.0
        self.clock = Clock(tuple(problem.moving_obstacles), 0.0)
        self.space = turn_space(problem.field, problem.w, problem.obstacles,
                                problem.headland)._replace(moving=self.clock.moving)
        self.results, self.turns, self.paths, self.pieces = [], [], [], []
        self.solve_time, self.turn_time = 0.0, 0.0

    def sweep(self, k, sl):
        """Sweep ``k`` solved at the clock's time, then the turn to the next feasible one."""
        from .complete import solve_sweep

        n = len(self.geometry)
        _progress.stage("sweeps", k, n)
        if sl.problem is None:
            res = _infeasible_result(sl)
        else:
            t0, clock = time.perf_counter(), self.clock.in_frame(sl.frame)
            if self.problem.mode == "complete":
                res = solve_sweep(sl.problem, self.problem.solver, self.problem.radius,
                                  clock=clock)
            else:
                res = clock.solve(self.problem.solver, sl.problem)
            self.solve_time += time.perf_counter() - t0
            res["warm_started"], res["t0"] = False, self.clock.t
            self._advance(res, "sweep", k, f"slice {sl.index}")
        res["index"] = sl.index
        self.results.append(res)
        if self.progress is not None:
            self.progress(sl.index, n, res)
        nxt = next((b for b in self.geometry[k + 1:] if b.problem is not None), None)
        same_cell = self.cell_of is None or (
            self.cell_of.get(sl.index) == self.cell_of.get(nxt.index) if nxt else False)
        if sl.problem is not None and nxt is not None and same_cell:
            self.turn(sl, nxt)
        if k in self.pairs:
            self.transfer(k)
        _progress.stage("sweeps", k + 1, n)

    def transfer(self, k):
        """The transfer from sweep ``k`` (its cell's last) to the next cell, at the clock's time."""
        from .cells import cell_transfer

        t0 = time.perf_counter()
        res = cell_transfer(self.problem, self.cells, self.pairs[k],
                            self.problem.solver.exact(), clock=self.clock)
        self.transfer_time += time.perf_counter() - t0
        if res is None:
            return
        res["t0"] = self.clock.t
        self.transfers[k] = res
        self._advance(res, "transfer", k, f"transfer after sweep {k}")

    def turn(self, a, b):
        """The optimal turn from sweep ``a``'s end to sweep ``b``'s start, at the clock's time."""
        import numpy as np

        from .turns import solve_turn

        xa = a.frame.state_to_field(a.problem.xf)[:, 0]
        xb = b.frame.state_to_field(b.problem.x0)[:, 0]
        t0 = time.perf_counter()
        res = solve_turn(xa, xb, self.space._replace(t0=self.clock.t))
        self.turn_time += time.perf_counter() - t0
        res["after"], res["before"] = ("sweep", a.index), ("sweep", b.index)
        res["t0"] = self.clock.t
        self._advance(res, "turn", a.index, f"turn after sweep {a.index}")
        if res.success:
            t = np.linspace(0.0, res.tf, 101)
            self.paths.append(res.frame.to_field(res.sol(t)[:2]))
        else:
            self.paths.append(np.column_stack([xa[:2], xb[:2]]))
        self.turns.append(res)

    def _advance(self, res, kind, index, name):
        """The clock moved on by a solved piece; a failed one logged (it takes no time)."""
        if res.success:
            self.pieces.append((kind, int(index), self.clock.t, self.clock.t + float(res.tf)))
            self.clock = self.clock.later(res.tf)
        else:
            logger.warning("%s failed (status %d): %s", name, res.status, res.message)

    def products(self):
        """``(Sweeps, Joins, Timeline)``."""
        from .turns import totals_of_turns

        from .joins import _connectors

        totals = totals_of_turns(self.turns, self.paths)
        totals["solve_time"] = self.turn_time
        connectors = self.paths
        if self.cells is not None:
            turn_paths = {res["after"][1]: p for res, p in zip(self.turns, self.paths)}
            connectors = _connectors(self.geometry, self.transfers, turn_paths)
        joins = Joins(self.turns, totals, self.transfers, connectors, self.transfer_time)
        return (Sweeps(self.results, self.solve_time), joins,
                Timeline(self.pieces, float(self.clock.t)))
