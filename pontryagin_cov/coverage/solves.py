"""The sweeps, a stage of a plan (`~pontryagin_cov.coverage.planner`): every sweep solved, in order, by the problem's slice solver.

Each sweep is one call of the plan's `~pontryagin_cov.ocp.solvers.SliceSolver`;
in the complete mode a sweep that a disc crosses is a chain of windows, each
solved by the same solver for its exact extremal
(`~pontryagin_cov.coverage.complete.solve_sweep`). The seed of an indirect
solve is the problem's ``warm_start``: the closed form (None, ``'analytic'``),
the slice's own cold direct solution (``'direct'``), or the previous sweep's
solution mapped into this sweep's frame (``'previous'``; ``'auto'``: where the
two sweeps share a disc, `_MappedGuess`). Each result records the seed it
actually got as ``warm_start``, and ``warm_started`` (whether the previous
sweep's solution seeded it).
"""

import dataclasses
import logging
import math
import time
import warnings

import numpy as np

from .. import _progress
from ..exceptions import PontryaginCovWarning
from .sweeps import SliceFrame

__all__ = ["Sweeps", "solve_sweeps"]

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Sweeps:
    """The solved sweeps (`solve_sweeps`).

    Attributes
    ----------
    results : list of SliceResult
        One per sweep of the layout, in order; an infeasible sweep's result
        has ``status = 6`` (`INFEASIBLE`) and is never dropped.
    solve_time : float
        Wall time of the solves (s).
    """

    results: list
    solve_time: float

    def paths(self, layout):
        """Field-frame positions (2, m) of every solved sweep, None elsewhere."""
        return [sl.frame.to_field(res.x[:2]) if res.success else None
                for sl, res in zip(layout.geometry, self.results)]

    def end_state(self, layout):
        """Where the route stands after the sweeps: the last solved sweep's end state
        ``(x, y, vx, vy)``, field frame (None: no sweep solved). What follows the sweeps
        (the repair tour) starts here."""
        solved = [(sl, res) for sl, res in zip(layout.geometry, self.results) if res.success]
        if not solved:
            return None
        sl, res = solved[-1]
        return sl.frame.state_to_field(np.asarray(res.x)[:4, -1])[:, 0]

    @property
    def any_solved(self):
        """Whether some sweep was solved."""
        return any(r.success for r in self.results)


def solve_sweeps(problem, layout, progress=None):
    """Every sweep of ``layout`` solved in order (see the module notes).

    A failed sweep is logged here once; its result says why.

    Parameters
    ----------
    problem : CoverageProblem
        Its slice solver, mode, radius and ``warm_start``.
    layout : Layout
    progress : callable, optional
        ``progress(k, n, result)``, called after each sweep.

    Returns
    -------
    Sweeps
    """
    results, prev, solve_time = [], None, 0.0
    geometry = layout.geometry
    for k, sl in enumerate(geometry):
        _progress.stage("sweeps", k, len(geometry))
        if sl.problem is None:
            res = _infeasible_result(sl)
        else:
            t0 = time.perf_counter()
            res = _solve_one(problem, sl, _previous_guess(prev, sl, problem.warm_start))
            solve_time += time.perf_counter() - t0
            if res.success:
                prev = (sl, res)
            else:
                logger.warning("slice %d failed (status %d): %s", sl.index, res.status,
                               res.message)
        res["index"] = sl.index
        results.append(res)
        if progress is not None:
            progress(sl.index, len(geometry), res)
    _progress.stage("sweeps", len(geometry), len(geometry))
    return Sweeps(results, solve_time)


def _solve_one(problem, sl, guess):
    """One sweep solved (the planner reports a failed one itself, once), its seed recorded."""
    from .complete import solve_sweep

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        if problem.mode == "complete":
            res = solve_sweep(sl.problem, problem.solver, problem.radius, guess)
        else:
            res = problem.solver(sl.problem, guess)
    # the seed the solver really used: a complete-mode sweep with windows solves
    # its segments from their own closed forms
    res["warm_started"] = guess is not None and res.get("warm_start") in (None, "guess")
    if res["warm_started"]:
        res["warm_start"] = "previous"
    return res


def _previous_guess(prev, sl, warm_start):
    """The previous sweep's solution in this sweep's frame, if ``warm_start`` asks for it."""
    if prev is None or warm_start not in ("previous", "auto"):
        return None
    psl, pres = prev
    if pres.get("method") == "direct":
        return None  # the direct solver is seeded by its own closed form
    common = set(psl.obstacle_ids) & set(sl.obstacle_ids)
    if warm_start == "previous" or (sl.obstacle_ids and common):
        return _MappedGuess(pres, psl, sl)
    return None


class _MappedGuess:
    """A previous slice's solution expressed in the next slice's frame (warm start).

    The path is moved across by the sweep spacing (Algorithm 1), so it runs at
    the same offset from the new sweep line; when the direction of travel
    reverses, time is reversed too: ``x(t) -> x(tf - t)``, velocities and the
    position costates change sign, the velocity costates (hence ``u``) do not,
    which keeps the state, costate and ``H`` equations satisfied.
    """

    def __init__(self, result, prev, cur):
        self._sol = result.sol
        self.tf = float(result.tf)
        self._reverse = prev.forward != cur.forward
        # The previous frame, shifted onto the current sweep line.
        shift = cur.offset - prev.offset
        nrm = np.array([-math.sin(cur.frame.angle), math.cos(cur.frame.angle)])
        if not cur.forward:
            nrm = -nrm
        origin = prev.frame.origin + shift * nrm
        self._prev = SliceFrame(origin=origin, angle=prev.frame.angle)
        self._cur = cur.frame

    def sol(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self._reverse:
            y = np.asarray(self._sol(self.tf - t), dtype=float)
            sign = np.array([1, 1, -1, -1, -1, -1, 1, 1], dtype=float)[:, None]
            y = y * sign
        else:
            y = np.asarray(self._sol(t), dtype=float)
        R = self._cur.rotation.T @ self._prev.rotation
        pos = self._cur.to_local(self._prev.to_field(y[0:2]))
        return np.vstack([pos, R @ y[2:4], R @ y[4:6], R @ y[6:8]])


def _infeasible_result(sl):
    """The result of a slice found infeasible before solving (`INFEASIBLE`)."""
    from ..ocp.verify import infeasible_result

    return infeasible_result(sl.infeasible, method="none", sol=None, niter=0, n_nodes=0,
                             continuation_steps=0, arcs=[], solve_time=0.0,
                             infeasible=True, blocking=sl.blocking)
