r"""
The report's weight study: time against energy as w varies
==========================================================

**Objective**: for each weight w in the running cost w + (1 - w)\|u\|^2, plan
the coverage of the 10 x 10 field and record the total time, the total energy
(the integral of \|u\|^2) and the area covered (the report's Fig. 15).

**States**: x = (x1, x2, x3, x4), position then velocity, in each slice's frame.

**Inputs**: u = (u1, u2), the acceleration.

**Known parameters** (facts of the original experiment): r = 0.125 (40
sweeps), 7 obstacles with squared radius 0.06 U(0, 1) (seed 0 here), speed 1
along the sweep at both ends, w = 0.10, 0.15, ..., 0.90.

Each slice trades time against energy along its own Pareto front, so as w
grows the optimal time of every slice falls and its energy rises: the totals
are monotone in w (the report's "additive" effect), which the test of this
example checks.
"""

# %%
import logging
import os
import sys

import numpy as np

from pontryagin_cov import Field, plan_coverage, random_obstacles

logging.basicConfig(level=logging.WARNING)
# the folder of everything this example writes (the tests point it at a tmp dir)
OUT = os.environ.get("PONTRYAGIN_COV_EXAMPLE_OUT", "weight_study-output")
os.makedirs(OUT, exist_ok=True)

weights = np.round(np.arange(0.10, 0.901, 0.05), 2)
if len(sys.argv) > 1:  # e.g. `python weight_study.py 5`: fewer weights
    weights = np.round(np.linspace(0.1, 0.9, int(sys.argv[1])), 2)
field = Field.rectangle(10.0, 10.0)
obstacles = random_obstacles(field, 7, seed=0)

rows = []
for w in weights:
    plan = plan_coverage(field, 0.125, obstacles, w=float(w))
    m = plan.metrics
    rows.append((float(w), m.time, m.energy, m.area_covered, plan.n_solved, len(plan.slices)))
    print(f"w = {w:.2f}: time {m.time:9.4f}  energy {m.energy:9.4f}  area {m.area_covered:8.4f}"
          f"  ({plan.n_solved}/{len(plan.slices)} slices)")
rows = np.array(rows)

# %% The report's Fig. 15
from matplotlib.figure import Figure  # noqa: E402

fig = Figure(figsize=(10, 3.2), layout="constrained")
for ax, k, label in zip(fig.subplots(1, 3), (1, 2, 3), ("total time", "total energy", "area covered")):
    ax.plot(rows[:, 0], rows[:, k], "o-")
    ax.set_xlabel("w")
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
fig.savefig(os.path.join(OUT, "weight_study.png"), dpi=120)
print("wrote", os.path.join(OUT, "weight_study.png"))
