"""The headland width against the cost and the planning time of the turns (Case 2).

The report's Case 2 (10 x 10 field, r = 0.125, 40 sweeps, w = 0.5, 10 random
obstacles, seed 0), default mode, no cross-check. For each headland width h
the 39 turns between the sweeps are solved as constrained optimal-control
problems (`pontryagin_cov.coverage.turns.optimal_turns`); the sweeps end at
speed 1 (the report's) for h > 0 and at rest for h = 0, whose sweeps are
solved again. Printed: the turns' time, energy and cost, the whole plan's
cost (sweeps + turns), the seeds the exact solves used, and the wall time of
the 39 turns (best of ``--repeat``).

Run::

    python benchmarks/bench_turns.py [--repeat 2]
"""

import argparse
import math
import os
import time
import warnings

from pontryagin_cov import Field, plan_coverage, random_obstacles
from pontryagin_cov.coverage.turns import optimal_turns, turn_space
from pontryagin_cov.exceptions import PontryaginCovWarning


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    field = Field.rectangle(10.0, 10.0)
    r = 0.125
    obs = random_obstacles(field, 10, seed=0)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'h / r':>6} {'v end':>5} {'turn time':>10} {'energy':>10} {'cost':>10} "
          f"{'plan cost':>10} {'seeds':<18} {'solve s':>8}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        plans = {v: plan_coverage(field, r, obs, boundary_speed=v, turns="straight")
                 for v in (1.0, 0.0)}
        for h, v in [(math.inf, 1.0), (4 * r, 1.0), (3 * r, 1.0), (2 * r, 1.0),
                     (1.5 * r, 1.0), (r, 1.0), (0.5 * r, 1.0), (0.0, 0.0)]:
            plan = plans[v]
            best = math.inf
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                turns, _ = optimal_turns(plan.geometry, turn_space(field, 0.5, obs, h))
                best = min(best, time.perf_counter() - t0)
            assert all(t.success for t in turns)
            T = sum(t.tf for t in turns)
            E = sum(t.energy for t in turns)
            J = sum(t.cost for t in turns)
            seeds = ",".join(sorted({str(t.get("seed")) for t in turns}))
            print(f"{h / r:6.2f} {v:5.1f} {T:10.4f} {E:10.4f} {J:10.4f} "
                  f"{plan.metrics.cost + J:10.4f} {seeds:<18} {best:8.2f}")


if __name__ == "__main__":
    main()
