"""Statistics per point of a study: counts by status and the spread of each total.

The statistics of a point are over its plans that finished without a failed
slice: those whose every slice was solved and those where some sweep is
geometrically infeasible (a disc walls its corridor off; the plan goes on
without it, so its totals, coverage included, say what the method gives on
that field). A plan with a failed slice (not converged or not verified) has
no total for that slice and is only counted, as is a plan that raised.
"""

import math

import numpy as np

from .worker import TOTALS

__all__ = ["STATISTICS", "summarize", "summary_columns"]

#: Statistics of each total per point (``<total>_<statistic>`` columns).
STATISTICS = ("mean", "std", "min", "max", "ci95")

def summary_columns():
    """The columns of the summary CSV, in order.

    Returns
    -------
    list of str
    """
    return (["mode", "point", "value", "runs", "solved", "infeasible", "failed", "error",
             "in_statistics", "slices_infeasible", "slices_failed"]
            + [f"{k}_{s}" for k in TOTALS for s in STATISTICS])


def _stats(values):
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return dict.fromkeys(STATISTICS, math.nan)
    std = float(np.std(v, ddof=1)) if v.size > 1 else math.nan
    df = v.size - 1
    if df:
        from scipy.stats import t

        ci95 = float(t.ppf(0.975, df)) * std / math.sqrt(v.size)  # half-width, Student's t
    else:
        ci95 = math.nan
    return {"mean": float(np.mean(v)), "std": std, "min": float(np.min(v)),
            "max": float(np.max(v)), "ci95": ci95}


def summarize(spec, rows):
    """One summary row per (mode, point) of `spec`, from the run rows there are.

    Parameters
    ----------
    spec : StudySpec
    rows : iterable of dict
        Rows of the runs CSV (`~pontryagin_cov.studies.worker.run_plan`);
        only one per run (the last).

    Returns
    -------
    list of dict
        Keyed by `summary_columns`; a point without runs yet has zero counts
        and NaN statistics.
    """
    by_run = {r["run"]: r for r in rows}
    out = []
    for mode in spec.modes:
        for i, value in enumerate(spec.values):
            runs = [r for r in by_run.values() if r["mode"] == mode and r["point"] == i]
            count = {s: sum(r["status"] == s for r in runs)
                     for s in ("solved", "infeasible", "failed", "error")}
            used = [r for r in runs if r["status"] in ("solved", "infeasible")]
            row = {"mode": mode, "point": i, "value": value, "runs": len(runs), **count,
                   "in_statistics": len(used),
                   "slices_infeasible": sum(r["n_infeasible"] for r in runs),
                   "slices_failed": sum(r["n_failed"] for r in runs)}
            for k in TOTALS:
                for s, v in _stats([r[k] for r in used]).items():
                    row[f"{k}_{s}"] = v
            out.append(row)
    return out
