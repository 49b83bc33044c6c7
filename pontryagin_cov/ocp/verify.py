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

import logging
import warnings

import numpy as np
from scipy.optimize import minimize_scalar

from .results import INFEASIBLE, SliceFailure, SliceResult

__all__ = ["measure", "build_result", "dense_violation", "dense_times", "Tolerances"]

logger = logging.getLogger(__name__)

N_DENSE = 4001
MAX_DENSE = 400_001  # the finest dense grid
REFINE_BELOW = 1e-3  # refine a local minimum of a constraint at least this close
MAX_REFINED = 16  # local minima refined per constraint
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)


class Tolerances:
    """Acceptance thresholds of a slice solution.

    Parameters
    ----------
    hamiltonian : float
        Largest accepted ``max |H|`` (free final time condition along the path).
    constraint : float
        Largest accepted constraint violation, a distance.
    """

    def __init__(self, hamiltonian=1e-6, constraint=1e-6):
        self.hamiltonian = float(hamiltonian)
        self.constraint = float(constraint)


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


def dense_times(problem, x_of_t, tf, n=N_DENSE):
    """A sampling of ``[0, tf]`` fine enough for the problem's smallest obstacle.

    At least ``n`` points, and more where the path is fast or an obstacle
    small: the spacing keeps ``speed * h`` below a quarter of the smallest
    circle radius, so that no disc fits between two samples (up to
    `MAX_DENSE` points).

    Returns
    -------
    t : ndarray, shape (m,)
    pos : ndarray, shape (>= 2, m)
        ``x_of_t(t)``.
    h_speed : float
        The largest distance travelled between two samples.
    """
    t = np.linspace(0.0, tf, max(int(n), 2000))
    pos = x_of_t(t)
    step = float(np.max(np.hypot(np.diff(pos[0]), np.diff(pos[1])))) if t.size > 1 else 0.0
    radii = [c.params[2] for c in problem.constraints if c.kind == "circle"]
    if radii and step > 0:
        needed = int(np.ceil(t.size * step / (0.25 * min(radii))))
        if needed > t.size:
            t = np.linspace(0.0, tf, min(needed, MAX_DENSE))
            pos = x_of_t(t)
            step = float(np.max(np.hypot(np.diff(pos[0]), np.diff(pos[1]))))
    return t, pos, step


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
    """
    t, pos, step = dense_times(problem, x_of_t, tf, n)
    per = {}
    worst = 0.0
    reach = max(REFINE_BELOW, 2.0 * step)
    for c in problem.constraints:
        d = c.distance(pos[0], pos[1])
        k0 = int(np.argmin(d))
        dmin, tmin = float(d[k0]), float(t[k0])
        # Interior local minima near the boundary; a minimum at a (validated,
        # feasible) end point has nothing to refine.
        inner = np.flatnonzero((d[1:-1] <= d[:-2]) & (d[1:-1] <= d[2:]) & (d[1:-1] < reach)) + 1
        for k in inner[np.argsort(d[inner])][:MAX_REFINED]:
            res = minimize_scalar(
                lambda s: float(c.distance(*x_of_t(np.array([s]))[:2, 0])),
                bounds=(t[k - 1], t[k + 1]),
                method="bounded",
                options={"xatol": 1e-12 * max(tf, 1.0)},
            )
            if res.fun < dmin:
                dmin, tmin = float(res.fun), float(res.x)
        per[c.name] = (dmin, tmin)
        worst = max(worst, -dmin)
    return worst, per


def measure(problem, trajectory, H_of_y=None, n_out=None, violation=None):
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

    Returns
    -------
    dict
    """
    w = problem.w
    tf = trajectory.tf
    control = getattr(trajectory, "control", None)

    def u_of(t, y):
        return control(t) if control is not None else -y[6:8] / (2.0 * (1.0 - w))

    tq, wq = _quadrature_nodes(trajectory.breaks)
    yq = trajectory(tq)
    uq = u_of(tq, yq)
    energy = float(np.sum(wq * np.sum(uq**2, axis=0)))
    cost = w * tf + (1.0 - w) * energy

    if n_out is None:
        t = trajectory.breaks
        if t.size < 201:
            t = np.unique(np.concatenate([t, np.linspace(0.0, tf, 201)]))
    else:
        t = np.linspace(0.0, tf, int(n_out))
    y = trajectory(t)
    u = u_of(t, y)
    out = {"t": t, "x": y[:4], "lam": y[4:], "u": u, "tf": tf, "cost": cost, "energy": energy}

    t_dense = np.linspace(0.0, tf, N_DENSE)
    if H_of_y is not None:
        out["hamiltonian"] = H_of_y(y)
        out["max_hamiltonian"] = float(np.max(np.abs(H_of_y(trajectory(t_dense)))))
    else:
        out["hamiltonian"] = np.full(t.shape, np.nan)
        out["max_hamiltonian"] = float("nan")
    worst, per = violation if violation is not None else dense_violation(problem, trajectory, tf)
    out["max_violation"] = worst
    out["constraint_distance"] = per
    return out


def build_result(
    problem,
    trajectory,
    *,
    method,
    converged,
    message,
    tolerances=None,
    H_of_y=None,
    raise_on_failure=False,
    warn=True,
    violation=None,
    status=None,
    **extra,
):
    """Measure a solution and judge it: the `SliceResult` every solver returns.

    The verdict, in order: a positive final time (status 3: a time-reversed
    extremal is never a solution), the solver's own convergence (status 1),
    the constraint violation (status 2), and ``max |H|`` (status 4).

    Parameters
    ----------
    problem : SliceProblem
    trajectory : Trajectory
        The solution, callable in physical time.
    method : str
        ``'indirect'``, ``'penalty'`` or ``'direct'``.
    converged : bool
        Whether the solver itself reported convergence.
    message : str
        The solver's account, kept in the result's message.
    tolerances : Tolerances, optional
    H_of_y : callable, optional
        Hamiltonian of the solved formulation; without it ``max |H|`` is not judged.
    raise_on_failure : bool
        Raise `SliceFailure` instead of returning a failed result.
    warn : bool
        Warn (``RuntimeWarning``) on failure.
    violation : tuple, optional
        A `dense_violation` result the caller has already computed.
    status : int, optional
        The status of a solution that did not converge, if not 1 (e.g.
        `~pontryagin_cov.ocp.results.INFEASIBLE`).
    **extra
        Further result fields (``niter``, ``n_nodes``, ``solve_time``, ...).

    Returns
    -------
    SliceResult
    """
    tol = tolerances or Tolerances()
    tf = float(trajectory.tf)
    if not np.isfinite(tf) or tf <= 0 or status == INFEASIBLE:
        data = {
            "t": np.array([0.0]), "x": np.full((4, 1), np.nan), "u": np.full((2, 1), np.nan),
            "lam": np.full((4, 1), np.nan), "tf": tf, "cost": np.nan, "energy": np.nan,
            "hamiltonian": np.array([np.nan]), "max_hamiltonian": np.nan,
            "max_violation": np.nan, "constraint_distance": {},
        }
        if status == INFEASIBLE:
            data["tf"] = np.nan
            msg = message
        else:
            status = 3
            msg = f"time-reversed or degenerate extremal (tf = {tf:.6g} <= 0); {message}"
    else:
        data = measure(problem, trajectory, H_of_y=H_of_y, violation=violation)
        if not converged:
            status, msg = (1 if status is None else status), message
        elif data["max_violation"] > tol.constraint:
            status = 2
            msg = (
                f"constraint violated by {data['max_violation']:.3g} "
                f"(> {tol.constraint:.3g}); {message}"
            )
        elif H_of_y is not None and not data["max_hamiltonian"] <= tol.hamiltonian:
            status = 4
            msg = f"max |H| = {data['max_hamiltonian']:.3g} (> {tol.hamiltonian:.3g}); {message}"
        else:
            status, msg = 0, message
    result = SliceResult(
        success=status == 0,
        status=status,
        message=msg,
        method=method,
        sol=trajectory,
        **data,
        **extra,
    )
    if status != 0:
        if raise_on_failure:
            raise SliceFailure(result)
        if warn:
            warnings.warn(f"slice not solved ({method}): {msg}", RuntimeWarning, stacklevel=3)
        logger.info("slice failed: %s", msg)
    return result
