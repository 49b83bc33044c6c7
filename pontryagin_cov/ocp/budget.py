"""`solve_bvp` with a work budget: a diverging solve stops early and says so.

`solve_bvp` has only a mesh limit, and a solve that diverges refines its mesh
up to it: measured on the tail benchmark's case 273 (one disc of radius 2.4),
a boundary-arc BVP of 6 arcs (48 states) from a poor seed took 22 s to reach
1081 nodes and fail, where the verified one from a better seed took 0.12 s at
81 nodes. The time of a solve is dominated by its collocation Jacobians, whose
cost grows as ``nodes * n_states^2``; `solve_bvp_within` counts that work over
every Jacobian evaluation and stops the solve when it exceeds its budget. The
count is deterministic (unlike a clock), so a budgeted solve gives the same
answer on a loaded machine as on an idle one.

A whole slice solve has a time budget too (`time_budget`, the CPU time of the
process, so that other jobs on a shared machine do not spend it, while BLAS
threads working for the solve do; measured: with the solving thread's time,
a solve stopped at 8 s had spent 10 s of process time): the
stages of `~pontryagin_cov.ocp.indirect.solve_indirect` check it between
them, and `solve_bvp_within` and the direct solver's SLSQP iterations
(`~pontryagin_cov.ocp.direct`) check it as they go. When it runs out the solve
stops and reports a failure that names the budget, never a result it has not
verified.

A Newton iteration from a poor seed can overflow (the stacked boundary-arc
equations are polynomials of high degree in the states, and a runaway step
squares them): numpy's floating-point warnings inside a solve are the
solve's own business (`quiet_iterates`), since the iteration rejects such a
step (its damped line search halves it, or the solve fails), and a solve
that ends on non-finite values is reported as failed
(`NONFINITE_STATUS`), never as converged.
"""

import contextlib
import contextvars
import time

import numpy as np
import scipy.interpolate
import scipy.optimize
from scipy.integrate import solve_bvp

from .collocation import BVP, solve_bvp_blocks

__all__ = ["solve_bvp_within", "BVP", "BVP_WORK", "time_budget", "stage_budget", "budget_expired",
           "budget_left",
           "OutOfTime", "quiet_iterates", "finite_or_failed", "NONFINITE_STATUS"]

#: Default budget, in Jacobian entries (``nodes * n_states^2`` summed over the
#: evaluations of ``fun_jac``): about 1-2 s on the reference machine, where the
#: verified multi-arc and boundary-arc solves of the tail benchmark need
#: at most a tenth of it.
BVP_WORK = 2.5e6

BUDGET_STATUS = 3  # solve_bvp's own statuses are 0, 1, 2
NONFINITE_STATUS = 4  # a solve that ended on non-finite values (`solve_bvp_within`)


class _OutOfWork(Exception):
    pass


class OutOfTime(Exception):
    """The time budget of the solve in progress (`time_budget`) ran out."""


_BUDGET = contextvars.ContextVar("pontryagin_cov_time_budget", default=None)


@contextlib.contextmanager
def time_budget(seconds):
    """Within this block, `budget_expired` is true once ``seconds`` of CPU time
    (of the process) have passed. Yields the start time.

    Parameters
    ----------
    seconds : float or None
        The budget; None: no budget.
    """
    start = time.process_time()
    token = _BUDGET.set(None if seconds is None else (start, float(seconds)))
    try:
        yield start
    finally:
        _BUDGET.reset(token)


@contextlib.contextmanager
def stage_budget(seconds):
    """A budget of its own for one stage of a budgeted solve: within this block the
    budget is ``seconds`` or what the enclosing budget has left, whichever is less.

    A stage that runs out of it raises `OutOfTime` out of the block; the caller
    catches it, and goes on to its next stage unless `budget_expired` (now the
    enclosing budget's again) says the whole solve is out of time.

    Parameters
    ----------
    seconds : float
    """
    left = budget_left()
    with time_budget(float(seconds) if left is None else min(float(seconds), left)) as start:
        yield start


def budget_expired():
    """Whether the time budget of the enclosing `time_budget` block has run out."""
    b = _BUDGET.get()
    return b is not None and time.process_time() - b[0] > b[1]


def budget_left():
    """Seconds of the enclosing `time_budget` left (at least 0), or None without a budget."""
    b = _BUDGET.get()
    if b is None:
        return None
    return max(0.0, b[1] - (time.process_time() - b[0]))


def check_budget():
    """Raise `OutOfTime` if the time budget has run out."""
    if budget_expired():
        raise OutOfTime


def quiet_iterates():
    """numpy's overflow, invalid-value and division warnings off, for a Newton
    iteration whose steps are judged by their residuals (see the module notes)."""
    return np.errstate(over="ignore", invalid="ignore", divide="ignore")


def finite_or_failed(res):
    """A `solve_bvp` result, marked failed (`NONFINITE_STATUS`) if its solution, parameters
    or residuals are not all finite: a NaN residual passes `solve_bvp`'s mesh test.

    Parameters
    ----------
    res : OptimizeResult
        With ``success``, ``status``, ``message``, ``y``, ``p`` and ``rms_residuals``
        (``p`` and ``rms_residuals`` may be None).

    Returns
    -------
    OptimizeResult
        ``res`` itself, changed in place where it is not finite.
    """
    values = [res.y, res.p, res.rms_residuals]
    if res.success and not all(v is None or np.all(np.isfinite(v)) for v in values):
        res.success, res.status = False, NONFINITE_STATUS
        res.message = "The Newton iterates overflowed: the solution is not finite."
    return res


def solve_bvp_within(bvp, start, *, tol=1e-3, max_nodes=1000, work=BVP_WORK, refine=True):
    """`scipy.integrate.solve_bvp`, stopped once its Jacobian work exceeds ``work``.

    Parameters
    ----------
    bvp : BVP
        The problem (`~pontryagin_cov.ocp.collocation.BVP`: ``fun``, ``bc``,
        ``fun_jac``, ``bc_jac``, ``block_params``). With ``block_params`` (a
        stack of arcs of equal size, arc ``i`` depending on
        ``p[block_params[i]]`` only) the solve is
        `~pontryagin_cov.ocp.collocation.solve_bvp_blocks`, the same method
        at a cost linear in the number of arcs, and ``fun_jac`` gives the
        per-arc blocks; the work counted is then the entries of those
        blocks, ``nodes * n_states * block_size`` per evaluation.
    start : tuple
        ``(x, y, p)``: the initial mesh, guess and parameters (``p`` may be
        None without parameters), as for `solve_bvp`.
    tol, max_nodes
        As for `solve_bvp`.
    work : float
        The budget, in Jacobian entries (default `BVP_WORK`).
    refine : bool
        With ``block_params``: passed on (False: the mesh is kept; see
        `solve_bvp_blocks`).

    Returns
    -------
    OptimizeResult
        `solve_bvp`'s result, or, when the budget ran out, a failed result
        of the same shape (``success=False``, ``status=3``, a message that
        names the budget) holding the initial guess, with ``sol`` its linear
        interpolant, so that callers measure and report it as any failed
        solve. A result that is not finite is failed too
        (`finite_or_failed`). numpy's floating-point warnings are off inside
        the solve (`quiet_iterates`).

    Raises
    ------
    OutOfTime
        The time budget (`time_budget`) ran out.
    """
    x, y, p = start
    n = np.asarray(y).shape[0]
    width = n if bvp.block_params is None else n // len(bvp.block_params)
    spent = [0.0]

    def counted_jac(*args):
        spent[0] += np.asarray(args[0]).size * n * width
        if spent[0] > work:
            raise _OutOfWork
        check_budget()
        return bvp.fun_jac(*args)

    try:
        with quiet_iterates():
            if bvp.block_params is not None:
                res = solve_bvp_blocks(bvp._replace(fun_jac=counted_jac), start, block_size=width,
                                       tol=tol, max_nodes=max_nodes, refine=refine)
            else:
                res = solve_bvp(bvp.fun, bvp.bc, x, y, p, fun_jac=counted_jac, bc_jac=bvp.bc_jac,
                                tol=tol, max_nodes=max_nodes)
        return finite_or_failed(res)
    except _OutOfWork:
        res = scipy.optimize.OptimizeResult(
            sol=scipy.interpolate.interp1d(x, y, axis=1, fill_value="extrapolate"),
            p=np.array(p, dtype=float) if p is not None else None, x=np.asarray(x), y=np.asarray(y),
            yp=None, rms_residuals=None, niter=0, status=BUDGET_STATUS, success=False,
            message=f"work budget ran out ({work:.3g} Jacobian entries, {n} states)")
        return res
