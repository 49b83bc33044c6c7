"""The default plan as one executable trajectory: totals with and without the turns,
the headland, the planning time the turns add (Case 2 and fields planned by cells).

For each field the default plan (``plan_coverage(field, r, discs)``: complete
mode, optimal turns in a headland of 2r) and the same plan with the report's
straight connectors (``turns='straight'``) are planned ``--repeat`` times,
alternating, and the best wall time of each is kept. Printed per field: the
number of turns and of failed ones, the totals (time, energy, cost) of the
sweeps alone (the report's figures), of the turns, of the transfers and
repair tour, and of the whole trajectory; the largest state jump; the turns'
own solve time (``turn_totals['solve_time']``) and the two wall times.
``--random N`` adds the first N random fields of ``bench_cells.py``
(star-shaped, every other one with a hole, 2-3 wide and 2-4 small discs,
r = 0.25): turns, failed turns (each named), largest state jump, executable.

Run::

    python benchmarks/bench_trajectory.py [--repeat 2] [--random 10]
"""

import argparse
import os
import sys
import time
import warnings

import numpy as np

import pontryagin_cov as pc
from pontryagin_cov import Field, plan_coverage, random_obstacles
from pontryagin_cov.ocp.problem import Circle

HERE = os.path.dirname(os.path.abspath(__file__))
SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]
HOLE = [(3.5, 3.5), (6.5, 3.5), (6.5, 6.5), (3.5, 6.5)]
L_FIELD = [(0, 0), (6, 0), (6, 3), (3, 3), (3, 6), (0, 6)]


def fields():
    case2 = Field.rectangle(10.0, 10.0)
    return [
        ("Case 2", case2, 0.125, random_obstacles(case2, 10, seed=0)),
        ("10 x 10, 3 x 3 hole", Field(SQUARE, holes=[HOLE]), 0.125, []),
        ("L 6 x 6", Field(L_FIELD), 0.125, [Circle(1.3, 1.2, 0.2), Circle(4.6, 1.9, 0.15)]),
        ("10 x 10, wide disc", case2, 0.125, [Circle(5.0, 5.0, 1.5)]),
    ]


def _plan(field, r, discs, **kw):
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plan = plan_coverage(field, r, discs, **kw)
    return plan, time.perf_counter() - t0


def row(name, field, r, discs, repeat):
    best = {}
    for _ in range(repeat):
        for mode in ("straight", "optimal") if best else ("optimal", "straight"):
            plan, wall = _plan(field, r, discs, turns=mode)
            if mode not in best or wall < best[mode][1]:
                best[mode] = (plan, wall)
    plan, wall = best["optimal"]
    tot = plan.totals()
    tr = plan.trajectory()
    bad = [t for t in plan.turns if not t.success]
    lines = [f"{name} (r = {r:g}, {len(discs)} discs, by cells: {plan.get('layout') is not None}): "
             f"{len(plan.turns)} turns, {len(bad)} failed, headland {plan.headland:g}"]
    for part in ("sweep", "turn", "transfer", "repair"):
        if part in ("transfer", "repair") and not tot.get(f"{part}_time"):
            continue
        lines.append(f"  {part + 's':<10} time {tot[f'{part}_time']:12.6f}  energy "
                     f"{tot[f'{part}_energy']:12.6f}  cost {tot[f'{part}_cost']:12.6f}")
    lines.append(f"  {'with turns':<10} time {tot['time']:12.6f}  energy {tot['energy']:12.6f}  "
                 f"cost {tot['cost']:12.6f}")
    lines.append(f"  largest state jump {float(np.max(tr.jumps, initial=0.0)):.1e}, executable "
                 f"{tr.executable}; turns solved in {plan.turn_totals['solve_time']:.2f} s; "
                 f"whole plan {wall:.2f} s with turns, {best['straight'][1]:.2f} s with "
                 f"straight connectors (best of {repeat})")
    for t in bad:
        lines.append(f"  failed turn after {t.after}: status {t.status}: {t.message[:160]}")
    return lines


def random_rows(n):
    sys.path.insert(0, HERE)
    import bench_cells as bc

    lines, out = [], {}

    def capture(field, discs, mode):
        plan, wall = _plan(field, bc.R, discs, mode=mode)
        out["plan"], out["wall"] = plan, wall
        return {}
    bc._plan = capture
    n_turns = n_bad = 0
    for seed in range(n):
        bc._random_case(seed)
        plan = out["plan"]
        tr = plan.trajectory()
        bad = [t for t in plan.turns if not t.success]
        n_turns += len(plan.turns)
        n_bad += len(bad)
        lines.append(f"  seed {seed}: {len(plan.get('cells') or [])} cells, {len(plan.turns)} "
                     f"turns, {len(bad)} failed, {len(plan.get('transfers') or {})} transfers, "
                     f"largest jump {float(np.max(tr.jumps, initial=0.0)):.1e}, executable "
                     f"{tr.executable}, turns {plan.turn_totals['solve_time']:.1f} s of "
                     f"{out['wall']:.1f} s")
        for t in bad:
            lines.append(f"    failed turn after {t.after}: status {t.status}: {t.message[:160]}")
    lines.append(f"  {n_turns - n_bad} of {n_turns} turns solved")
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--random", type=int, default=0)
    args = ap.parse_args()
    lines = [f"python benchmarks/bench_trajectory.py --repeat {args.repeat} --random {args.random}",
             f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
             f"pontryagin_cov {pc.__version__}", ""]
    for name, field, r, discs in fields():
        got = row(name, field, r, discs, args.repeat)
        lines += got
        print("\n".join(got), flush=True)
    if args.random:
        lines += ["", "random fields of bench_cells.py (r = 0.25), default plan:"]
        lines += random_rows(args.random)
    text = "\n".join(lines) + "\n"
    with open(os.path.join(HERE, "bench_trajectory.txt"), "w") as fh:
        fh.write(text)
    print(text)


if __name__ == "__main__":
    main()
