r"""
Coverage of the report's field with 10 obstacles (Case 2)
=========================================================

**Objective**: cover a 10 x 10 field with a robot of coverage radius r by
back-and-forth sweeps, each sweep minimising J = int w + (1 - w)\|u\|^2 dt.

**States**: x = (x1, x2, x3, x4), position then velocity, in each slice's frame.

**Inputs**: u = (u1, u2), the acceleration.

**Known parameters**: r = 0.125 (40 sweeps), w = 0.5, speed 1 along the sweep at
both ends, 10 circular obstacles drawn as in the original experiment (seed 0).
"""

# %%
import logging
import os

from pontryagin_cov import Field, msa_direction, plan_coverage, random_obstacles

logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
# the folder of everything this example writes (the tests point it at a tmp dir)
OUT = os.environ.get("PONTRYAGIN_COV_EXAMPLE_OUT", "plan_report_field-output")
os.makedirs(OUT, exist_ok=True)

field = Field.rectangle(10.0, 10.0)
obstacles = random_obstacles(field, 10, seed=0)
msa = msa_direction(field, obstacles)
print("MSA sweep directions (deg), tied:", [round(float(t) * 180 / 3.141592653589793, 6)
                                            for t in msa.ties])

# %% The plan: one optimal slice per sweep (Algorithm 1)
plan = plan_coverage(field, 0.125, obstacles, w=0.5, boundary_speed=1.0)
m = plan.metrics
print(plan.message)
print(f"time {m.time:.4f}, energy {m.energy:.4f}, cost {m.cost:.4f}")
print(f"coverage {m.coverage_fraction:.4f} of the free area, overlap {m.overlap:.4f}")
print(f"path ratio {m.path_ratio:.6f}, turns {m.n_turns}, max penetration {m.max_penetration:.2e}")

# %% The obstacle-free run of the report (Case 1): 50 sweeps of r = 0.1
free = plan_coverage(field, 0.1, w=0.5, preset="report")
print(f"Case 1 total time {free.metrics.time:.6f} (closed form 50 x 5.877485 = 293.874245; "
      "the report gives 293.26)")

# %% Figures and files
written = plan.plot(OUT, formats=("png",))
written.append(plan.to_json(os.path.join(OUT, "plan.json")))
print("\n".join(written))
