"""The one place that measures a slice solution and decides whether it succeeded.

Every solver (indirect, penalty, direct) hands its solution here as a
`~pontryagin_cov.ocp.results.Trajectory`; this module measures it on a dense grid
and returns the `~pontryagin_cov.ocp.results.SliceResult`:

* cost and energy by Gauss-Legendre quadrature on the solution's own mesh
  intervals (exact for the piecewise-cubic collocation solution);
* the Hamiltonian along the solution;
* the constraint violation on at least 2000 points (more for small
  obstacles or fast paths, so that no disc fits between two samples), with
  every local minimum near a boundary refined by a bounded scalar
  minimisation, so that a penetration between samples is not missed.
"""

import contextlib
import logging
import warnings
from typing import Callable, NamedTuple

import numpy as np
from scipy.optimize import minimize_scalar

from ..exceptions import (CONSTRAINT_VIOLATED, HAMILTONIAN_FAILED, INFEASIBLE, NOT_CONVERGED,
                          SUCCESS, TIME_REVERSED, ConvergenceWarning, SliceFailure)
from .budget import quiet_iterates
from .numeric import optimal_control
from .results import SliceResult
from .sampling import N_DENSE, dense_times, local_minima

__all__ = ["measure", "build_result", "SolverOutput", "FailureReport", "infeasible_result", "no_passage_message", "report_failure", "attempt_outcome",
           "dense_violation", "cost_and_energy", "Tolerances"]

logger = logging.getLogger(__name__)

REFINE_BELOW = 1e-3  # refine a local minimum of a constraint at least this close
MAX_REFINED = 16  # local minima refined per constraint
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)


class Tolerances:
    """Acceptance thresholds of a slice solution.

    Parameters
    ----------
    hamiltonian : float
        Largest accepted ``max |H|`` (free final time condition along the
        path), or, for a fixed final time, ``max |H(t) - H(tf)|`` (H constant).
    constraint : float
        Largest accepted constraint violation, a distance.
    """

    def __init__(self, hamiltonian=1e-6, constraint=1e-6):
        self.hamiltonian = float(hamiltonian)
        self.constraint = float(constraint)


class SolverOutput(NamedTuple):
    """What a solver produced, for `build_result` to measure and judge.

    Parameters
    ----------
    trajectory : Trajectory
        The solution, callable in physical time.
    method : str
        ``'indirect'``, ``'penalty'`` or ``'direct'``.
    converged : bool
        Whether the solver itself reported convergence.
    message : str
        The solver's account, kept in the result's message.
    status : int, optional
        The status of a solution that did not converge, if not ``NOT_CONVERGED``
        (e.g. `~pontryagin_cov.exceptions.INFEASIBLE`).
    violation : tuple, optional
        A `dense_violation` result the solver has already computed.
    H_of_y : callable, optional
        Hamiltonian of the solved formulation; without it (and ``H_of_t``)
        ``max |H|`` is not judged.
    H_of_t : callable, optional
        The Hamiltonian as a function of time instead (see `measure`).
    stage : str, optional
        The name of the solve in the result's ``attempts``, its one entry
        (default ``'{method} solve'``; a solver of several stages passes its
        own ``attempts`` to `build_result` instead).
    H_reference : callable, optional
        Where ``H`` is not constant (moving discs): ``H(t) - H(tf)`` as the
        necessary conditions predict it, ``H_reference(t)`` -> (m,);
        ``max_hamiltonian`` then measures ``H`` against it (see `measure`).
    """

    trajectory: object
    method: str
    converged: bool
    message: str
    status: int = None
    violation: tuple = None
    H_of_y: Callable = None
    H_of_t: Callable = None
    stage: str = None
    H_reference: Callable = None


class FailureReport(NamedTuple):
    """How a failed result is reported (`report_failure`).

    Parameters
    ----------
    raise_on_failure : bool
        Raise `~pontryagin_cov.exceptions.SliceFailure` instead of returning a
        failed result.
    warn : bool
        Warn (`~pontryagin_cov.exceptions.ConvergenceWarning`) on failure.
    warning : str, optional
        The warning's text before the message (default ``'slice not solved
        (method)'``).
    """

    raise_on_failure: bool = False
    warn: bool = True
    warning: str = None


def _quadrature_nodes(breaks, min_intervals=256):
    """Gauss nodes and weights on the mesh intervals, subdivided to a minimum count."""
    breaks = np.asarray(breaks, dtype=float)
    n_sub = max(1, int(np.ceil(min_intervals / max(len(breaks) - 1, 1))))
    if n_sub > 1:
        fine = [np.linspace(a, b, n_sub + 1)[:-1] for a, b in zip(breaks[:-1], breaks[1:])]
        breaks = np.concatenate(fine + [breaks[-1:]])
    a, b = breaks[:-1, None], breaks[1:, None]
    half = (b - a) / 2
    t = (a + b) / 2 + half * _GL_X[None, :]
    wq = half * _GL_W[None, :]
    return t.ravel(), wq.ravel()


def dense_violation(problem, x_of_t, tf, n=N_DENSE):
    """Largest violation (a distance, >= 0) of the problem's constraints.

    Parameters
    ----------
    problem : SliceProblem
    x_of_t : callable
        ``x_of_t(t)`` returns positions with shape (>= 2, m).
    tf : float
    n : int
        Least number of grid points (at least 2000; more for small obstacles
        or fast paths, see `dense_times`). Every local minimum of a
        constraint's distance that lies within reach of the boundary (closer
        than twice the distance travelled between samples, or `REFINE_BELOW`)
        is refined by a bounded minimisation over its neighbouring cells, the
        lowest `MAX_REFINED` of them per constraint.

    Returns
    -------
    worst : float
    per_constraint : dict
        ``name -> (min distance, time of the minimum)``.

    Notes
    -----
    A moving disc is measured at each sample's own slice time ``t`` (the
    disc where it is at the absolute time ``problem.t0 + t``).
    """
    t, pos, step = dense_times(problem, x_of_t, tf, n)
    per = {}
    worst = 0.0
    reach = max(REFINE_BELOW, 2.0 * step)
    for c in problem.constraints:
        # a moving disc is measured where it is at each sample's own time
        d = c.distance(pos[0], pos[1], t)
        k0 = int(np.argmin(d))
        dmin, tmin = float(d[k0]), float(t[k0])
        # Interior local minima near the boundary; a minimum at a (validated,
        # feasible) end point has nothing to refine.
        inner = local_minima(d, reach)
        for k in inner[np.argsort(d[inner])][:MAX_REFINED]:
            res = minimize_scalar(
                lambda s: float(c.distance(*x_of_t(np.array([s]))[:2, 0], s)),
                bounds=(t[k - 1], t[k + 1]),
                method="bounded",
                options={"xatol": 1e-12 * max(tf, 1.0)},
            )
            if res.fun < dmin:
                dmin, tmin = float(res.fun), float(res.x)
        per[c.name] = (dmin, tmin)
        worst = max(worst, -dmin)
    return worst, per


def cost_and_energy(trajectory, w, min_intervals=256):
    """``(J, E)``: cost and energy of a solution by Gauss-Legendre quadrature on its mesh.

    Exact for the piecewise-cubic collocation solution: 4 Gauss nodes on each
    interval of ``trajectory.breaks`` (subdivided to at least ``min_intervals``).

    Parameters
    ----------
    trajectory : Trajectory
        ``trajectory(t)`` returns ``y`` (8, m); ``trajectory.control``, if set,
        returns ``u`` (2, m), else the optimal control law of the costates.
    w : float
        Time weight: ``J = w tf + (1 - w) E`` with ``E = int |u|^2 dt``.
    min_intervals : int
        Least number of quadrature intervals.
    """
    tq, wq = _quadrature_nodes(trajectory.breaks, min_intervals=min_intervals)
    yq = trajectory(tq)
    uq = _control_of(trajectory, w)(tq, yq)
    energy = float(np.sum(wq * np.sum(uq**2, axis=0)))
    return w * trajectory.tf + (1.0 - w) * energy, energy


def _control_of(trajectory, w):
    """``u(t, y)`` of a solution: its own control (direct ones), else ``u*`` of its costates."""
    control = getattr(trajectory, "control", None)
    if control is not None:
        return lambda t, y: control(t)
    return lambda t, y: optimal_control(y, w)


def measure(problem, trajectory, H_of_y=None, n_out=None, violation=None, H_of_t=None):
    """Dense measurements of a solution.

    Parameters
    ----------
    problem : SliceProblem
    trajectory : Trajectory
        ``trajectory(t)`` returns ``y`` (8, m); ``trajectory.control``, if set,
        returns ``u`` (2, m), else ``u = -lam[2:4] / (2 (1 - w))``.
    H_of_y : callable, optional
        Hamiltonian of the solved formulation, ``H_of_y(y)`` -> (m,).
    n_out : int, optional
        Number of output times (default: the solution's mesh, at least 201 points).
    violation : tuple, optional
        ``dense_violation(problem, trajectory, tf)`` if the caller has it already.
    H_of_t : callable, optional
        The Hamiltonian as a function of time, ``H_of_t(t)`` -> (m,), for a
        solution whose H is not one function of ``y`` (a boundary arc's
        ``H_b``); used instead of ``H_of_y``.

    Returns
    -------
    dict
    """
    tf = trajectory.tf
    u_of = _control_of(trajectory, problem.w)
    cost, energy = cost_and_energy(trajectory, problem.w)

    if n_out is None:
        t = trajectory.breaks
        if t.size < 201:
            t = np.unique(np.concatenate([t, np.linspace(0.0, tf, 201)]))
    else:
        t = np.linspace(0.0, tf, int(n_out))
    y = trajectory(t)
    u = u_of(t, y)
    out = {"t": t, "x": y[:4], "lam": y[4:], "u": u, "tf": tf, "cost": cost, "energy": energy}

    out.update(_hamiltonian_measures(problem, trajectory, (t, y), (H_of_y, H_of_t)))
    worst, per = violation if violation is not None else dense_violation(problem, trajectory, tf)
    out["max_violation"] = worst
    out["constraint_distance"] = per
    return out


def _hamiltonian_measures(problem, trajectory, at, H_of, H_reference=None):
    """``hamiltonian`` (at ``t``), ``hamiltonian_level`` and ``max_hamiltonian``.

    Free ``tf``: ``max_hamiltonian = max |H|``, as ``H = 0`` along the optimum
    (``H(tf) = 0`` by transversality, constant as ``H`` does not depend on t).
    Fixed ``tf``: no condition holds on the value of ``H``, only its
    constancy, so ``max_hamiltonian = max |H(t) - H(tf)|``; ``hamiltonian_level``
    is ``H(tf)`` in both cases. ``H_reference``: ``H(t) - H(tf)`` predicted
    by the conditions where ``H`` is not constant (moving discs:
    ``dH/dt = dH/dt|explicit``, jumps at touch points); ``max_hamiltonian`` is
    then ``max |H(t) - H(tf) - H_reference(t)|`` (fixed ``tf``), ``max |H(t) -
    H_reference(t)|`` (free ``tf``: ``H(tf) = 0``).
    """
    (t, y), (H_of_y, H_of_t) = at, H_of
    tf = trajectory.tf
    if H_of_t is None and H_of_y is None:
        return {"hamiltonian": np.full(t.shape, np.nan), "max_hamiltonian": float("nan"),
                "hamiltonian_level": float("nan")}
    t_dense = np.linspace(0.0, tf, N_DENSE)
    if H_of_t is not None:
        H_t, H_dense = H_of_t(t), H_of_t(t_dense)
    else:
        H_t, H_dense = H_of_y(y), H_of_y(trajectory(t_dense))
    level = float(np.asarray(H_dense)[-1])
    ref = level if problem.tf is not None else 0.0
    if H_reference is not None:
        ref = ref + np.asarray(H_reference(t_dense), dtype=float)
    return {"hamiltonian": H_t, "hamiltonian_level": level,
            "max_hamiltonian": float(np.max(np.abs(np.asarray(H_dense) - ref)))}


def _unmeasured(tf):
    """The measurements of a result that has no solution to measure (all NaN)."""
    return {
        "t": np.array([0.0]), "x": np.full((4, 1), np.nan), "u": np.full((2, 1), np.nan),
        "lam": np.full((4, 1), np.nan), "tf": tf, "cost": np.nan, "energy": np.nan,
        "hamiltonian": np.array([np.nan]), "max_hamiltonian": np.nan, "hamiltonian_level": np.nan,
        "max_violation": np.nan, "constraint_distance": {},
    }


def no_passage_message(problem, blocking):
    """The message of a slice whose obstacles ``blocking`` wall off its corridor.

    Parameters
    ----------
    problem : SliceProblem
        A slice with a two-sided corridor.
    blocking : sequence of int
        Indices of the obstacles (`SliceProblem.blocking_obstacles`).

    Returns
    -------
    str
    """
    names = ", ".join(f"obstacle {i}" for i in blocking)
    lo, hi = problem.corridor
    return f"no passage: {names} wall off the corridor x2 in [{lo:.6g}, {hi:.6g}] between x0 and xf"


def infeasible_result(message, *, method, stage="passage check", **extra):
    """The `SliceResult` of a slice without a feasible path (`INFEASIBLE`), found before solving.

    Parameters
    ----------
    message : str
        Why no path exists (the obstacles responsible).
    method : str
        The solver that would have solved it (``'none'`` when none was asked).
    stage : str
        What found it, the one entry of the result's ``attempts`` (with ``message``).
    **extra
        Further result fields.
    """
    return SliceResult(success=False, status=INFEASIBLE, message=message, method=method,
                       attempts=[(stage, message)], **{**_unmeasured(np.nan), **extra})


def _verdict(data, converged, status, message, tol, judge_H):
    """``(status, message)`` of a measured solution, in the order of `build_result`."""
    if not converged:
        return (NOT_CONVERGED if status is None else status), message
    if not data["max_violation"] <= tol.constraint:  # an unmeasured (nan) violation fails
        return CONSTRAINT_VIOLATED, (f"constraint violated by {data['max_violation']:.3g} "
                                     f"(> {tol.constraint:.3g}); {message}")
    if judge_H and not data["max_hamiltonian"] <= tol.hamiltonian:
        return HAMILTONIAN_FAILED, (f"max |H| = {data['max_hamiltonian']:.3g} "
                                    f"(> {tol.hamiltonian:.3g}); {message}")
    return SUCCESS, message


def build_result(problem, output, *, tolerances=None, report=FailureReport(), **extra):
    """Measure a solution and judge it: the `SliceResult` every solver returns.

    The verdict, in order: a positive final time (``TIME_REVERSED``: a
    time-reversed extremal is never a solution), the solver's own convergence
    (``NOT_CONVERGED``), the constraint violation (``CONSTRAINT_VIOLATED``),
    and ``max |H|`` (``HAMILTONIAN_FAILED``); the codes and their meanings are
    the table `~pontryagin_cov.exceptions.SLICE_MESSAGES`.

    Parameters
    ----------
    problem : SliceProblem
    output : SolverOutput
        The solution and the solver's account of it.
    tolerances : Tolerances, optional
    report : FailureReport
        How a failure is reported (default: warned of, not raised).
    **extra
        Further result fields (``niter``, ``n_nodes``, ``solve_time``, ...;
        ``attempts`` replaces the one entry of ``output.stage``).

    Returns
    -------
    SliceResult
    """
    tol = tolerances or Tolerances()
    trajectory, method, converged, message, status = output[:5]
    tf = float(trajectory.tf)
    if status == INFEASIBLE:
        data, msg = _unmeasured(np.nan), message
    elif not np.isfinite(tf) or tf <= 0:
        data, status = _unmeasured(tf), TIME_REVERSED
        msg = f"time-reversed or degenerate extremal (tf = {tf:.6g} <= 0); {message}"
    else:
        # a solve that did not converge may end on overflowed values: measured
        # quietly (`quiet_iterates`), its verdict is a failure whatever they are
        with contextlib.nullcontext() if converged else quiet_iterates():
            data = measure(problem, trajectory, H_of_y=output.H_of_y, violation=output.violation,
                           H_of_t=output.H_of_t)
            if output.H_reference is not None:  # H not constant: judged against its prediction
                y = np.vstack([data["x"], data["lam"]])
                data.update(_hamiltonian_measures(problem, trajectory, (data["t"], y),
                                                  (output.H_of_y, output.H_of_t),
                                                  output.H_reference))
        status, msg = _verdict(data, converged, status, message, tol,
                               output.H_of_y is not None or output.H_of_t is not None)
    if "attempts" not in extra:
        extra["attempts"] = [(output.stage or f"{method} solve",
                              attempt_outcome(status, message, msg))]
    result = SliceResult(success=status == SUCCESS, status=status, message=msg, method=method,
                         sol=trajectory, **data, **extra)
    return report_failure(result, raise_on_failure=report.raise_on_failure, warn=report.warn,
                          warning=report.warning, stacklevel=4)


def attempt_outcome(status, note, message):
    """The outcome of a stage in ``attempts``: ``'verified: note'``, or the failure's ``message``.

    Parameters
    ----------
    status : int
        The result's status (`~pontryagin_cov.exceptions.SLICE_MESSAGES`).
    note : str
        The stage's own account (the message before the verdict).
    message : str
        The result's message (with the verdict).

    Returns
    -------
    str
    """
    return f"verified: {note}" if status == SUCCESS else message


def report_failure(result, *, raise_on_failure=False, warn=True, warning=None, stacklevel=3):
    """A failed result raised (`SliceFailure`), or warned of (`ConvergenceWarning`) and
    logged; a success as it is.

    Parameters
    ----------
    result : SliceResult
    raise_on_failure : bool
        Raise `SliceFailure` for a failure.
    warn : bool
        Warn of a failure (`ConvergenceWarning`).
    warning : str, optional
        The warning's text before the message (default ``'slice not solved (method)'``).
    stacklevel : int
        Of the warning, counted from this function.

    Returns
    -------
    SliceResult
        ``result`` itself.
    """
    if result.status != SUCCESS:
        if raise_on_failure:
            raise SliceFailure(result)
        if warn:
            warnings.warn(f"{warning or f'slice not solved ({result.method})'}: "
                          f"{result.message}", ConvergenceWarning, stacklevel=stacklevel)
        logger.info("slice failed: %s", result.message)
    return result
