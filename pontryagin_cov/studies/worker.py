"""One run of a study, a whole coverage plan, as one row of numbers; and the worker's set-up.

A task is a whole plan (a field's 20-41 sweeps; each sweep's windows, turns
and cross-check included), so a task lasts about a second and the
scheduler's cost per task, milliseconds, stays small
(``benchmarks/bench_study.py``).

The necessary conditions are derived once per process: SymPy's derivation and
its lambdified functions live in `~pontryagin_cov.ocp.conditions.necessary_conditions`'
process-wide cache, which a worker keeps from task to task. `init_worker`
fills that cache when the worker starts (the process pool's initializer, and
``client.run`` on a Dask cluster), so no task pays for it; each row says
whether its task derived the conditions after all (``derived``: a Dask worker
that joined after the start derives in its first task, once).
"""

import logging
import math
import os
import signal
import socket
import time
import warnings

__all__ = ["COLUMNS", "TIMING_COLUMNS", "TOTALS", "init_worker", "run_plan"]

logger = logging.getLogger(__name__)

#: The plan totals a row records (`CoverageMetrics.totals`).
TOTALS = ("time", "energy", "cost", "area_covered", "coverage_fraction", "path_length",
          "path_ratio", "overlap", "residue_area")
#: Columns that differ between two runs of the same study (where and how fast it ran).
TIMING_COLUMNS = ("wall_time", "worker", "derived")
#: Every column of the runs CSV, in order: the key, the inputs, the totals,
#: the counts and status, then `TIMING_COLUMNS`.
COLUMNS = ("run", "point", "mode", "seed", "w", "n_obstacles", "obstacle_radius",
           "obstacle_speed", "radius",
           *TOTALS, "n_slices", "n_solved", "n_failed", "n_infeasible", "status", "plan_status",
           "message", *TIMING_COLUMNS)
#: A run's ``status``: every slice solved; some slice infeasible (none failed);
#: some slice failed; the plan raised (a bug, or inputs the planner refused).
RUN_STATUSES = ("solved", "infeasible", "failed", "error")


def _derivations():
    from ..ocp.conditions import necessary_conditions

    return necessary_conditions.cache_info().misses


def init_worker(quiet=True, signals=True):
    """Set up a worker process: conditions derived, signals left to the parent, logs quiet.

    Parameters
    ----------
    quiet : bool
        Silence the package's log below ERROR in this process (each
        infeasible sweep logs a warning; the rows say it instead).
    signals : bool
        Ignore SIGINT and restore SIGTERM's default (a process-pool worker);
        False leaves them to the process (a Dask worker has its own).

    Returns
    -------
    dict
        ``worker`` (host:pid), ``derive_time`` (s, 0 if it was derived
        already) and ``derived`` (whether this call derived the conditions).
    """
    if signals:
        # the parent handles SIGINT (the terminal sends it to every process); SIGTERM
        # ends a worker at once (the pool's terminate), whatever handler the parent
        # had installed before it forked this process
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
        except ValueError:  # not the main thread: nothing to do
            pass
    if quiet:
        logging.getLogger("pontryagin_cov").setLevel(logging.ERROR)
    before = _derivations()
    t0 = time.perf_counter()
    _warm()
    return {"worker": _worker_name(), "derive_time": time.perf_counter() - t0,
            "derived": _derivations() > before}


def _warm():
    """Derive the conditions and lambdify what a plan's solves call (one small slice)."""
    from ..exceptions import PontryaginCovWarning
    from ..ocp.conditions import necessary_conditions
    from ..ocp.crosscheck import solve_slice
    from ..ocp.problem import Circle, SliceProblem

    necessary_conditions()
    p = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], 0.5, corridor=(0.125, 0.625),
                     obstacles=[Circle(5, 0.30, 0.15)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        solve_slice(p, cross_check="warm")


def _worker_name():
    return f"{socket.gethostname()}:{os.getpid()}"


def run_plan(spec, key):
    """Plan one run's field and return its row (every column of `COLUMNS`).

    A plan that raises is a row with ``status='error'`` and the exception in
    ``message``, not a lost study; the totals of a plan count its solved
    slices only (the counts say how many were infeasible or failed).

    Parameters
    ----------
    spec : StudySpec
    key : RunKey

    Returns
    -------
    dict
    """
    from ..coverage.planner import plan_coverage
    from ..exceptions import PLAN_SLICE_FAILED, PLAN_SLICE_INFEASIBLE
    from ..exceptions import PontryaginCovWarning
    from .spec import run_inputs

    t0 = time.perf_counter()
    before = _derivations()
    inputs = run_inputs(spec, key)
    row = {"run": key.id, "point": key.point, "mode": key.mode, "seed": key.seed,
           "w": inputs["w"], "n_obstacles": len(inputs["obstacles"]),
           "obstacle_radius": key.value if spec.kind == "obstacle-radius" else math.nan,
           "obstacle_speed": key.value if spec.kind == "obstacle-speed" else math.nan,
           "radius": spec.radius}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PontryaginCovWarning)
            plan = plan_coverage(inputs["field"], inputs["radius"], inputs["obstacles"],
                                 w=inputs["w"], mode=inputs["mode"],
                                 cross_check=inputs["cross_check"],
                                 boundary_speed=inputs["boundary_speed"],
                                 turns=inputs["turns"])
    except Exception as exc:  # noqa: BLE001 - recorded in the row, the study goes on
        logger.error("run %s raised %s: %s", key.id, type(exc).__name__, exc)
        row.update({k: math.nan for k in TOTALS})
        row.update(n_slices=0, n_solved=0, n_failed=0, n_infeasible=0, status="error",
                   plan_status=-1, message=f"{type(exc).__name__}: {exc}")
    else:
        totals = plan.metrics.totals()
        row.update({k: float(totals[k]) for k in TOTALS})
        status = {PLAN_SLICE_FAILED: "failed", PLAN_SLICE_INFEASIBLE: "infeasible"}.get(
            plan.status, "solved")
        row.update(n_slices=len(plan.slices), n_solved=plan.n_solved, n_failed=plan.n_failed,
                   n_infeasible=plan.n_infeasible, status=status, plan_status=plan.status,
                   message=plan.message)
    row.update(wall_time=time.perf_counter() - t0, worker=_worker_name(),
               derived=_derivations() > before)
    return row
