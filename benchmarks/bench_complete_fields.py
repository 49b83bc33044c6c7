"""Complete mode on fields not named in the issue: seeds 6-15 of the report's
distribution (10 x 10, r = 0.125, 10 discs) and two random convex fields.

    python benchmarks/bench_complete_fields.py > benchmarks/bench_complete_fields.txt
"""

import time
import warnings

import numpy as np
from scipy.spatial import ConvexHull

from pontryagin_cov import Field, plan_coverage, random_obstacles


def go(label, field, obstacles, r=0.125):
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plan = plan_coverage(field, r, obstacles, compare=True)
    wall = time.perf_counter() - t0
    rep, price = plan.report_plan, plan.price_of_completeness
    reopened = [sl.index for sl in plan.geometry if getattr(sl, "reopened", None)]
    print(f"{label:<18} complete {plan.metrics.coverage_fraction:.4%} "
          f"(residue {plan.metrics.residue_area:.4f}, {plan.metrics.residue_pieces} pcs) "
          f"report {rep.metrics.coverage_fraction:.4%}  time x{price['time']['ratio']:.4f}  "
          f"failed {plan.n_failed}/{rep.n_failed} infeasible {plan.n_infeasible}/"
          f"{rep.n_infeasible} reopened {reopened}  {wall:.1f} s (both modes)", flush=True)


def main():
    square = Field.rectangle(10.0, 10.0)
    for seed in range(6, 16):
        go(f"square seed {seed}", square, random_obstacles(square, 10, seed=seed))
    rng = np.random.default_rng(7)
    for i in range(2):
        pts = rng.uniform(0.0, 10.0, (12, 2))
        field = Field(pts[ConvexHull(pts).vertices])
        go(f"convex field {i}", field, random_obstacles(field, 10, seed=i))


if __name__ == "__main__":
    main()
