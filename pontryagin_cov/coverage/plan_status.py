"""A plan's verdict from its stages' products: its counts, status and message, its
cross-check summary and how far it leaves the field (`assemble_plan`'s parts).

The message says what failed, stage by stage: the sweeps (the status:
`~pontryagin_cov.exceptions.PLAN_MESSAGES`), the transfers between cells, the
turns, the repair tour and, by cells, the pockets walled off from the start.
Each failure also raises one `~pontryagin_cov.exceptions.PlanWarning`.
"""

import logging
import warnings

import numpy as np

from ..exceptions import (INFEASIBLE, PLAN_SLICE_FAILED, PLAN_SLICE_INFEASIBLE, PLAN_SOLVED,
                          PlanWarning)

__all__ = ["plan_status", "cross_check_summary", "field_exit"]

logger = logging.getLogger("pontryagin_cov.coverage.planner")

# the warnings point past the pipeline, at the caller of plan_coverage
_STACKLEVEL = 6


def plan_status(problem, products):
    """``(counts, status, message)`` of a plan (see the module notes).

    Parameters
    ----------
    problem : CoverageProblem
    products : Products
        The stages' products (`~pontryagin_cov.coverage.plan.Products`).
    """
    layout, joins, metrics = products.layout, products.joins, products.metrics
    counts, status, message = _sweeps_status(products.sweeps.results)
    bad = joins.failed_transfers()
    if bad:
        message += (f"; {len(bad)} of {len(joins.transfers)} transfers failed (after sweeps "
                    f"{bad})")
        if status in (PLAN_SOLVED, PLAN_SLICE_INFEASIBLE):
            status = PLAN_SLICE_FAILED
            _warn(message)
    message = _turns_message(message, joins.turns)
    message = _repairs_message(message, products.repairs)
    if layout.by_cells and layout.cells.pockets:
        pockets = layout.cells.pockets
        message += (f"; {len(pockets)} walled-off pocket(s) of area {sum(pockets):.6g}, "
                    f"{metrics.pocket_area:.6g} of it out of reach, not covered")
    counts["success"] = counts["n_failed"] == 0 and not bad
    _log(problem, layout, message, metrics)
    return counts, status, message


def _log(problem, layout, message, metrics):
    if layout.by_cells:
        logger.info("coverage plan by %d cells: %s; coverable fraction %.6g",
                    len(layout.cells.cells), message, metrics.coverable_fraction)
    else:
        logger.info("coverage plan: %s; coverage %.6g, time %.6g", message,
                    metrics.coverage_fraction, metrics.time)


def _warn(message):
    warnings.warn(f"coverage plan: {message}", PlanWarning, stacklevel=_STACKLEVEL)


def _sweeps_status(results):
    """The sweeps' counts, the plan's status and the message's start."""
    n = len(results)
    infeasible = [r["index"] for r in results if r.status == INFEASIBLE]
    failed = [r["index"] for r in results if not r.success and r.status != INFEASIBLE]
    counts = {"n_solved": n - len(failed) - len(infeasible), "n_failed": len(failed),
              "n_infeasible": len(infeasible)}
    if failed:
        message = f"{len(failed)} of {n} slices failed: {failed}"
        _warn(message)
        return counts, PLAN_SLICE_FAILED, message
    if infeasible:
        message = f"all feasible slices solved; {len(infeasible)} infeasible: {infeasible}"
        return counts, PLAN_SLICE_INFEASIBLE, message
    return counts, PLAN_SOLVED, f"all {n} slices solved"


def _turns_message(message, turn_results):
    """The message with its failed turns named (and one `PlanWarning`).

    The slices' status stands; the trajectory is not executable (a straight
    connector replaces each failed turn), and the plan says so.
    """
    failed = [res.after[1] for res in turn_results if not res.success]
    if failed:
        message += (f"; {len(failed)} of {len(turn_results)} turns failed (after "
                    f"sweeps {failed}): straight connectors, not executable")
        _warn(message)
    return message


def _repairs_message(message, repairs):
    """The message with the repair passes left out for a failed segment named (and one
    `PlanWarning`); the slices' status stands."""
    if repairs is not None and repairs.get("failed"):
        from .._text import plural

        message += (f"; the repair tour left {plural(repairs.failed, 'pass', 'passes')} out: "
                    "a segment was not solved")
        _warn(message)
    return message


def cross_check_summary(results):
    """The slices whose two solutions disagree, and those where the other method failed.

    Parameters
    ----------
    results : list of SliceResult
        The sweeps' results, with their ``cross_check`` records.

    Returns
    -------
    dict
        ``cross_check_disagree`` and ``cross_check_failed``: lists of sweep indices.
    """
    checks = [(r["index"], r["cross_check"]) for r in results if r.get("cross_check") is not None]
    disagree = [k for k, cc in checks if all(cc.success) and not cc.agree]
    other_failed = [k for k, cc in checks if not all(cc.success)]
    if other_failed:
        logger.warning("cross-check: the other method failed on slices %s", other_failed)
    if disagree:
        logger.warning("cross-check disagrees on slices %s", disagree)
    return {"cross_check_disagree": disagree, "cross_check_failed": other_failed}


def field_exit(problem, products):
    """``(field_exit, penetration)``: how far the plan leaves the field. By cells, the
    dense check of every solved sweep, transfer and repair segment against the boundary,
    the holes and every disc (`~pontryagin_cov.coverage.metrics.penetration`); one cell:
    the farthest point of the solved paths outside the field, and no penetration record.

    Parameters
    ----------
    problem : CoverageProblem
    products : Products
    """
    layout, repairs = products.layout, products.repairs
    if layout.by_cells:
        pen = _dense_penetration(problem, products)
        return pen["boundary"], pen
    paths = [p for p in products.sweeps.paths(layout) if p is not None]
    paths += [s.path for s in (repairs.segments if repairs is not None else [])]
    exits = [float(np.max(-problem.field.signed_distance(p[0], p[1]))) for p in paths]
    return max(max(exits, default=0.0), 0.0), None


def _dense_penetration(problem, products):
    from .metrics import penetration

    layout, sweeps, repairs = products.layout, products.sweeps, products.repairs
    worst = {"boundary": 0.0, "holes": 0.0, "discs": 0.0}
    pieces = list(zip(layout.geometry, sweeps.results))
    pieces += [(seg, seg.result) for seg in (repairs.segments if repairs is not None else [])]
    for sl, res in pieces:
        if not res.success:
            continue
        t = np.linspace(0.0, float(res.tf), 4001)
        xy = sl.frame.to_field(np.asarray(res.sol(t), dtype=float)[:2])
        for key, val in penetration(problem.field, problem.obstacles, xy).items():
            worst[key] = max(worst[key], val)
    for tr in products.joins.transfers.values():
        for key, val in tr.penetration.items():
            worst[key] = max(worst[key], val)
    return worst
