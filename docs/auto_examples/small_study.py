r"""
A small parameter study: the weight w over several random fields
================================================================

**Objective**: for each weight w in the running cost w + (1 - w)\|u\|^2 and
each random field, plan the coverage and record the total time, energy and
area covered: the report's Fig. 15, with statistics over the fields.

**States**: x = (x1, x2, x3, x4) of every sweep, position then velocity.

**Inputs**: u = (u1, u2), the acceleration.

**Known parameters**: the report's weight study (7 discs of squared radius
0.06 U(0, 1), r = 0.125, speed 1 along the sweep at both ends), here on
fewer weights and seeds; ``pontryagin-cov study w`` runs the full one.

Each run is a whole plan, sent to a local process pool (one worker per
core; each worker derives the necessary conditions once). Seed s is the
same field at every w, so the runs of one seed trace how that field's plan
moves along its time/energy trade-off.
"""

# %%
import os

import numpy as np

from pontryagin_cov.studies.runner import run_study
from pontryagin_cov.studies.spec import study_spec

SMALL = os.environ.get("PONTRYAGIN_COV_EXAMPLES") == "small"  # the test suite's setting
if SMALL:  # a 4 x 4 field, four sweeps per plan, serially in this process
    spec = study_spec("w", values=(0.2, 0.5, 0.8), seeds=2, field_size=(4, 4), radius=0.5,
                      n_obstacles=2, cross_check=None)
    workers = 1
else:
    spec = study_spec("w", values=(0.1, 0.3, 0.5, 0.7, 0.9), seeds=4)
    workers = None
# the folder of everything this example writes (the tests point it at a tmp dir)
OUT = os.environ.get("PONTRYAGIN_COV_EXAMPLE_OUT", "small_study-output")

# %% Run it (the rows are written to runs.csv as each plan finishes)
res = run_study(spec, OUT, workers=workers, force=True)
print(f"{len(res.runs)} plans on {res.executor} in {res.elapsed:.1f} s: {res.counts}")
for r in res.summary:
    print(f"w = {r['value']:.2f}: time {r['time_mean']:9.4f} +- {r['time_std']:.3g}, "
          f"energy {r['energy_mean']:9.4f} +- {r['energy_std']:.3g}, "
          f"area {r['area_covered_mean']:.4f} +- {r['area_covered_std']:.3g}")

# %% Per field: time falls and energy rises with w; the area hardly moves
by_seed = {s: sorted((r for r in res.runs if r["seed"] == s), key=lambda r: r["w"])
           for s in range(spec.seeds)}
time_of = np.array([[r["time"] for r in rows] for rows in by_seed.values()])
energy_of = np.array([[r["energy"] for r in rows] for rows in by_seed.values()])
area_of = np.array([[r["area_covered"] for r in rows] for rows in by_seed.values()])
area_change = float(np.max(np.ptp(area_of, axis=1) / area_of.mean(axis=1)))
print(f"time falls on every field: {bool(np.all(np.diff(time_of, axis=1) < 0))}; energy rises: "
      f"{bool(np.all(np.diff(energy_of, axis=1) > 0))}; largest relative change of the area "
      f"over w on one field: {area_change:.2e}")
print("figure:", [f for f in res.files if f.endswith(".png")][0])
