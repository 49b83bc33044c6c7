"""Complete mode against the report's: coverage, residue, time, planning time.

    python benchmarks/bench_complete.py > benchmarks/bench_complete.txt

Case 2 of the report (10 x 10, r = 0.125, w = 0.5, 10 discs, seed 0) and seeds
1-5 of the same distribution, both modes, no cross-check; then the window
half-width a of the complete mode on Case 2 (the choice a = 4r); then the
repair policy (a coverage floor, a time budget beyond it, or every piece) on the
one-disc test field, Case 2 and the two random convex fields of
bench_complete_fields.py. Every complete plan is checked densely (200001
samples a sweep and a repair segment) for entering a disc.
"""

import time
import warnings

import numpy as np
from scipy.spatial import ConvexHull

from pontryagin_cov import Circle, Field, plan_coverage, random_obstacles
from pontryagin_cov.coverage import complete

FIELD = Field.rectangle(10.0, 10.0)
R = 0.125


def penetration(plan):
    worst = 0.0
    rep = plan.get("repairs")
    pieces = list(zip(plan.geometry, plan.slices)) + [
        (s, s.result) for s in (rep.segments if rep is not None else [])]
    for sl, res in pieces:
        if not res.success:
            continue
        xy = sl.frame.to_field(res.sol(np.linspace(0.0, res.tf, 200001))[:2])
        for o in plan.obstacles:
            worst = max(worst, float(np.max(o.r - np.hypot(xy[0] - o.x, xy[1] - o.y))))
    return worst


def run(seed, mode):
    obs = random_obstacles(FIELD, 10, seed=seed)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plan = plan_coverage(FIELD, R, obs, w=0.5, mode=mode)
    return plan, time.perf_counter() - t0


def row(label, plan, wall, ref=None):
    t = plan.metrics.totals()
    widened = sum(r.get("n_widened", 0) for r in plan.slices)
    extra = "" if ref is None else f" {100 * (t['time'] / ref - 1):+7.2f}%"
    print(f"{label:<22} {t['coverage_fraction']:.4%} {t['residue_area']:8.4f} "
          f"{t['residue_pieces']:4d} {t['residue_largest']:8.4f} {t['time']:11.6f}{extra:>9} "
          f"{t['energy']:10.4f} {t['overlap']:8.4f} {plan.n_failed:3d} {widened:3d} "
          f"{penetration(plan):9.1e} {wall:7.2f}")


HEAD = (f"{'plan':<22} {'coverage':>8} {'residue':>8} {'pcs':>4} {'largest':>8} "
        f"{'time':>11} {'vs rep':>9} {'energy':>10} {'overlap':>8} {'bad':>3} {'wid':>3} "
        f"{'in disc':>9} {'plan/s':>7}")


def main():
    run(0, "report")  # SymPy derivation and imports, not timed below
    print("Both modes (bad: failed slices; wid: windows widened; in disc: deepest "
          "point inside a disc, dense)")
    print(HEAD)
    for seed in range(6):
        rep, wr = run(seed, "report")
        com, wc = run(seed, "complete")
        row(f"seed {seed} report", rep, wr)
        row(f"seed {seed} complete", com, wc, rep.metrics.time)
    print()
    print("Window half-width a beyond each disc, complete mode, Case 2 (seed 0)")
    print(HEAD)
    ref = run(0, "report")[0].metrics.time
    default = complete.WINDOW
    try:
        for factor in (8.0, 6.0, 4.0, 3.2):
            complete.WINDOW = factor
            plan, wall = run(0, "complete")
            row(f"a = {factor:g} r", plan, wall, ref)
    finally:
        complete.WINDOW = default
    print()
    print("Repair policy: floor 99.5 % only (default), floor + 10 % budget, every piece; "
          "'vs rep' against mode='report' on the same field")
    print(HEAD + "  passes")
    rng = np.random.default_rng(7)
    fields = [("one disc 4 x 1", Field.rectangle(4.0, 1.0), [Circle(2.0, 0.375, 0.05)]),
              ("Case 2", FIELD, random_obstacles(FIELD, 10, seed=0))]
    for i in range(2):
        pts = rng.uniform(0.0, 10.0, (12, 2))
        f = Field(pts[ConvexHull(pts).vertices])
        fields.append((f"convex field {i}", f, random_obstacles(f, 10, seed=i)))
    for name, f, obs in fields:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = plan_coverage(f, R, obs, mode="report").metrics.time
            for label, budget in (("floor", 0.0), ("+10 %", 0.1), ("all", None)):
                t0 = time.perf_counter()
                plan = plan_coverage(f, R, obs, repair_budget=budget)
                wall = time.perf_counter() - t0
                print(end="")
                row(f"{name[:14]} {label}", plan, wall, ref)
                print(f"{'':<22} {plan.repairs.message}", flush=True)


if __name__ == "__main__":
    main()
