"""Parameter studies (the report's Figs. 15-17): many random fields per point, in parallel.

* `spec`: what a study is (`StudySpec`: its kind, points, modes, seeds and
  settings; `study_spec` gives the report's three with its ranges) and the
  inputs of each of its runs (`RunKey`, `run_inputs`);
* `worker`: one run, a whole coverage plan, as a row of numbers
  (`run_plan`), and the per-process set-up (`init_worker`: the necessary
  conditions derived once per worker, not once per task);
* `executors`: where the runs go (`make_executor`: serial, a local process
  pool, or a Dask cluster through ``dask.distributed``'s executor);
* `runner`: `run_study` (the output folder, results written as each run
  finishes, ``resume``, progress, interrupts);
* `summary`: statistics per point (`summarize`).

The figure in the layout of the report's Figs. 15-17 is drawn by
`~pontryagin_cov.viz.study.plot_study`.

The study calls the planner through its public API only
(`~pontryagin_cov.coverage.planner.plan_coverage`).
"""

# Planner modes a study may run: all of `plan_coverage`'s ``mode``, defined by the
# package `pontryagin_cov.coverage`, which imports nothing (no numpy for the CLI's --help).
from ..coverage import MODES

__all__ = ["KINDS", "MODES"]

#: The study kinds, as `pontryagin-cov study` names them.
KINDS = ("w", "n-obstacles", "obstacle-radius", "obstacle-speed")
