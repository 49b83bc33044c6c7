"""Penalty continuation: the exterior-penalty problem solved for a growing weight ``mu``.

The penalty solution only approaches the constrained optimum (its violation
falls as ``mu^(-2/5)``); the indirect route uses it as a seed of the exact
problem (`~pontryagin_cov.ocp.multiarc`), and returns it, marked
``method='penalty'``, only where no exact structure verifies.
"""

import logging
from typing import NamedTuple

import numpy as np

from .budget import BVP, solve_bvp_within
from .moving import numeric_conditions
from .results import bvp_trajectory
from .verify import dense_violation

__all__ = ["penalty_continuation", "MuSchedule"]

logger = logging.getLogger(__name__)


#: Smallest fall of the violation over a hundredfold growth of ``mu`` that
#: does not count as a stall (see `penalty_continuation`).
STALL = 2.0


class MuSchedule(NamedTuple):
    """How `penalty_continuation` grows the penalty weight ``mu``.

    Parameters
    ----------
    mu0, mu_max : float
        First and largest penalty weight.
    factor, min_factor : float
        Growth factor of ``mu`` per step, and the smallest one tried after failures.
    stall : float
        Smallest fall of the violation over a hundredfold growth of ``mu``
        that does not stop the continuation (default `STALL`).
    """

    mu0: float = 1e2
    mu_max: float = 1e12
    factor: float = 10.0
    min_factor: float = 1.2
    stall: float = STALL


def _stalled(history, ratio):
    """Whether the violation fell by less than ``ratio`` while ``mu`` grew 100-fold."""
    mu, viol, _ = history[-1]
    for mu_k, viol_k, _ in reversed(history[:-1]):
        if mu / mu_k >= 100.0:
            return viol > viol_k / ratio
    return False


def penalty_continuation(problem, start, *, target, schedule=MuSchedule(), tol=1e-6,
                         max_nodes=50000):
    """Solve the penalty problem for growing ``mu`` until the violation is below ``target``.

    Each step is warm-started from the last accepted one. A failed step is
    retried with the square root of the growth factor; the continuation gives
    up when the factor falls below ``schedule.min_factor``, when ``mu`` exceeds
    ``schedule.mu_max``, or when it stalls: the violation fell by less than a
    factor ``schedule.stall`` while ``mu`` grew a hundredfold. A converging continuation
    falls like ``mu^(-2/5)`` (derivation 2), by a factor 6.3 per hundredfold;
    one that falls by less is held inside a group of discs, between penalty
    forces that balance (measured: 0.0475 at ``mu = 1e2``, 0.0314 at
    ``7.5e7``, after 40 s and 18477 mesh nodes), and will not get out.

    Parameters
    ----------
    problem : SliceProblem
    start : tuple
        ``(tau, y, p)`` to start from (e.g. the free extremal's mesh).
    target : float
        Violation (a distance) at which to stop.
    schedule : MuSchedule
        The first and largest ``mu``, its growth factors and the stall ratio
        (default: ``mu`` from 1e2 to 1e12, tenfold per step).
    tol, max_nodes : float, int
        `solve_bvp` tolerance and mesh limit of each step.

    Returns
    -------
    dict
        ``res`` (last accepted `solve_bvp` result), ``num`` (its
        `NumericConditions`), ``violation``, ``steps``, ``niter``,
        ``history`` (list of ``(mu, violation, n_nodes)``), ``reached``, and
        ``stop``, why it ended: ``'target'``, ``'stalled'``, ``'mu_max'``,
        ``'step failed'`` (the growth factor fell below ``schedule.min_factor``) or
        ``'first step failed'``.
    """
    tau, y, p = start
    mu0, mu_max, factor, min_factor, stall = schedule
    mu = mu0
    factor0 = factor
    out = {"res": None, "num": None, "violation": np.inf, "steps": 0, "niter": 0,
           "history": [], "reached": False, "stop": "mu_max"}
    while mu <= mu_max:
        num = numeric_conditions(problem, mu=mu)
        res = solve_bvp_within(BVP(num.fun, num.bc, num.fun_jac, num.bc_jac), (tau, y, p),
                               tol=tol, max_nodes=max_nodes, work=np.inf)
        out["niter"] += res.niter
        ok = res.success and res.p[0] > 0
        if not ok:
            if out["res"] is None and mu == mu0:
                mu0 = mu = mu / 10.0  # too stiff a first step: start softer
                if mu < 1e-2:
                    out["stop"] = "first step failed"
                    break
                continue
            factor = np.sqrt(factor)
            if factor < min_factor:
                out["stop"] = "step failed"
                break
            mu = out["mu"] * factor
            continue
        traj = bvp_trajectory(res)
        viol, _ = dense_violation(problem, traj, traj.tf)
        out.update(res=res, num=num, violation=viol, mu=mu, steps=out["steps"] + 1)
        factor = min(factor**2, factor0)  # a success lets a cut step grow back
        out["history"].append((mu, viol, res.x.size))
        logger.debug("penalty mu=%.3g violation=%.3g nodes=%d", mu, viol, res.x.size)
        if viol <= target:
            out["reached"] = True
            out["stop"] = "target"
            break
        if _stalled(out["history"], stall):
            out["stop"] = "stalled"
            break
        tau, y, p = res.x, res.y, res.p
        mu *= factor
    return out
