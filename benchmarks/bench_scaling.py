"""How the solve time grows: discs per slice, and the field's size.

``--part discs``: one slice, the corridor (0, 1) from x = 0 to 10 at speed 1,
with k = 1, 2, 4, 8, 16 discs of radius 0.12 spaced evenly along it, their
centres 0.1 above and below the middle line in turn (each reaches across it,
so each is a contact). Reported: the CPU time of `solve_indirect` (the best
of ``--repeat`` runs), its verdict, J, the contacts, and the growth exponent
between consecutive k (``log(t_2k / t_k) / log 2``; the issue's target is at
most 1.3). ``--direct-seed`` also times the direct solver on each slice: the
warm cross-check's `solve_direct` (16 nodes, its breaks at the route's
contacts) and a cold one (its own coarse search; CPU time, status, segments,
J and the growth exponent), and solves each slice from the cold direct
solution, which tells whether the route's verified extremal is the cheapest
one it knows of (before the lateral relaxation's sides it was not at k = 16:
the side choices were tried one group at a time, J 5.4206 against 4.7586),
and whether the direct J is that of a verified extremal.

``--part fields``: `plan_coverage` on square fields of side 10, 20 and 40 with
the coverage radius r = 0.125 (40, 80, 160 sweeps) and discs in proportion to
the area (10, 40, 160; `random_obstacles`, seed 0), in mode 'report' with
straight turns and no cross-check (``--cross-check warm``: each slice also
solved by the direct method, seeded by the indirect solution, and compared),
so that the time is the slices' own; the imports and the derivation are done
before the first field (one solve of a free slice).
Reported: the CPU time, the ratios to the 10 x 10 field (linear in the area:
4 and 16; the target: at most 6 and 24), the solved/failed/infeasible
counts and the share of the three slowest slices.

Run::

    python benchmarks/bench_scaling.py --part discs
    python benchmarks/bench_scaling.py --part fields [--sides 10 20 40] [--warm-start auto]

``--warm-start`` (``plan_coverage``'s ``warm_start``: ``previous`` seeds each
slice by its neighbour's solution mapped into its frame, ``auto`` only where
the two share a disc) measures what reuse across slices gives.
"""

import argparse
import math
import os
import time
import warnings

import numpy as np

import pontryagin_cov as pc


def disc_slice(k):
    discs = [pc.Circle(10.0 * (i + 0.5) / k, 0.5 + (0.1 if i % 2 == 0 else -0.1), 0.12)
             for i in range(k)]
    return pc.SliceProblem([0.0, 0.5, 1.0, 0.0], [10.0, 0.5, 1.0, 0.0], 0.5,
                           corridor=(0.0, 1.0), obstacles=discs)


def part_discs(ks, repeat, direct_seed=False):
    pc.necessary_conditions()  # the derivation is not part of a solve
    print(f"{'k':>3} {'CPU s':>8} {'verdict':<10} {'J':>12} {'contacts':>8}  exponent  message")
    prev = prev_d = None
    for k in ks:
        p = disc_slice(k)
        best, res = np.inf, None
        for _ in range(repeat):
            t0 = time.process_time()
            res = pc.solve_indirect(p)
            best = min(best, time.process_time() - t0)
        touches = sum(1 for a in res.arcs if a.kind in ("touch", "boundary"))
        expo = "" if prev is None else f"{math.log(best / prev[1]) / math.log(k / prev[0]):8.2f}"
        print(f"{k:>3} {best:8.3f} {'success' if res.success else 'status %d' % res.status:<10} "
              f"{res.cost:12.8f} {touches:>8}  {expo:>8}  {res.message[:150]}", flush=True)
        prev = (k, best)
        if direct_seed:
            # the same slice seeded by a cold direct solution: is the route's extremal the cheapest?
            # (the cold direct solve is timed too: its CPU time, segments and growth exponent)
            t0 = time.process_time()
            warm = pc.solve_direct(p, 16, guess=res, contacts="guess")  # the warm cross-check's
            t_w = time.process_time() - t0
            print(f"      warm solve_direct (16 nodes, contacts of the route's extremal): {t_w:.3f} s "
                  f"CPU, status {warm.status}, {warm['n_segments']} segments, J {warm.cost:.8f} "
                  f"({(warm.cost - res.cost) / res.cost:+.1e} relative)")
            t0 = time.process_time()
            d = pc.solve_direct(p)
            t_d = time.process_time() - t0
            seeded = pc.solve_indirect(p, guess=d)
            expo_d = "" if prev_d is None else f", exponent {math.log(t_d / prev_d[1]) / math.log(k / prev_d[0]):.2f}"
            prev_d = (k, t_d)
            print(f"      cold solve_direct: {t_d:.3f} s CPU{expo_d}, status {d.status}, "
                  f"{d['n_segments']} segments, J {d.cost:.8f}")
            print(f"      seeded by it: {'success' if seeded.success else 'status %d' % seeded.status} "
                  f"J {seeded.cost:.8f} ({100 * (seeded.cost - res.cost) / res.cost:+.1f} % against "
                  f"the route's; direct J {(d.cost - seeded.cost) / seeded.cost:+.2e} relative to it)",
                  flush=True)


def part_fields(sides, warm_start=None, cross_check=None):
    # Imports and derivations are no slice's work: the lazy imports of the
    # first solve (scipy.integrate and the rest, 0.3 s) once counted in the
    # 10 x 10 field's time, a third of it, and flattered every ratio.
    pc.necessary_conditions()
    pc.solve_indirect(pc.SliceProblem([0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 1.0, 0.0], 0.5))
    if cross_check:
        pc.solve_direct(pc.SliceProblem([0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 1.0, 0.0], 0.5))
    base = None
    print(f"{'field':>7} {'sweeps':>6} {'discs':>5} {'CPU s':>8} {'ratio':>6}  "
          f"solved/failed/infeasible  top-3 share")
    for side in sides:
        field = pc.Field.rectangle(side, side)
        obstacles = pc.random_obstacles(field, int(round(10 * (side / 10.0) ** 2)), seed=0)
        times = []

        def progress(k, n, result):
            times.append(time.process_time())

        t0 = time.process_time()
        plan = pc.plan_coverage(field, 0.125, obstacles, mode="report", turns="straight",
                                cross_check=cross_check, progress=progress,
                                warm_start=warm_start)
        cpu = time.process_time() - t0
        per = np.diff(np.concatenate([[t0], times])) if times else np.zeros(0)
        top3 = float(np.sum(np.sort(per)[-3:]) / max(per.sum(), 1e-300))
        base = cpu if base is None else base
        print(f"{side:>3}x{side:<3} {len(plan.slices):>6} {len(obstacles):>5} {cpu:8.2f} "
              f"{cpu / base:6.2f}  {plan.n_solved}/{plan.n_failed}/{plan.n_infeasible}"
              f"{'':>16}{100 * top3:5.1f} %", flush=True)
        for r in plan.slices:
            if not r.success and r.status != 6:
                print(f"        failed slice {r['index']}: status {r.status}: {r.message[:110]}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("discs", "fields"), required=True)
    ap.add_argument("--ks", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--direct-seed", action="store_true",
                    help="discs: also solve each slice seeded by a cold solve_direct (slow: ~10 s at k = 16)")
    ap.add_argument("--sides", type=int, nargs="+", default=[10, 20, 40])
    ap.add_argument("--warm-start", choices=("previous", "auto"), default=None)
    ap.add_argument("--cross-check", choices=("warm", "cold"), default=None,
                    help="plan_coverage's cross_check (default: none)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    extra = f" --warm-start {args.warm_start}" if args.warm_start else ""
    extra += f" --cross-check {args.cross_check}" if args.cross_check else ""
    print(f"# python benchmarks/bench_scaling.py --part {args.part}{extra}; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; CPU times")
    if args.part == "discs":
        part_discs(args.ks, args.repeat, args.direct_seed)
    else:
        part_fields(args.sides, args.warm_start, args.cross_check)


if __name__ == "__main__":
    main()
