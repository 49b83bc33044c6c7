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
the area (10, 40, 160; `random_obstacles`, ``--seeds``, default 0), by
default in the default mode (``--mode complete``: windows, optimal turns,
the repair tour) with no cross-check; ``--mode report`` plans the report's
sweeps with straight turns, so that the time is the slices' own
(``--cross-check warm``: each slice also solved by the direct method, seeded
by the indirect solution, and compared). The imports and the derivations
(the necessary conditions, the boundary arcs' equations) are done before
the first field (and one solve of a free slice), and the sides are
planned in turn for each seed (the machine's load drifts: interleaved, each
side sees the same). Reported per plan: the CPU time, the
solved/failed/infeasible sweeps, the turns solved/failed, the repair tour's
passes/failed/blocked/over-budget, the coverage, and each stage's share of
the CPU time (`StageTimes`: geometry, sweeps, turns, transfers between
cells, metrics, the repair tour's solves, residue overlays and route);
then the slowest plan of each side and its ratio to the slowest of the
smallest (linear in the area: 4 and 16; issue 25's target for the default
mode: at most 5 and 20).

Run::

    python benchmarks/bench_scaling.py --part discs
    python benchmarks/bench_scaling.py --part fields [--sides 10 20 40] [--seeds 0 1 2 3]
        [--mode complete|report] [--warm-start auto]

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


class StageTimes:
    """CPU time of each planner stage, by wrapping the planner's stage functions.

    The planner records wall times only (``plan.solve_time``, the turns'
    ``solve_time``), and on a shared machine a wall time is mostly the other
    processes' load. So the stage functions are wrapped for the run (module
    attributes, looked up at each call) with `time.process_time`: the pipeline's
    stages, the layout (``layout.lay_out``: slices, windows, the layout by
    cells), the sweeps (``solves.solve_sweeps``), the turns (``joins._turns``),
    the transfers between cells (``cells.cell_transfers``), the metrics
    (``metrics.plan_metrics``, called again after the repairs) and the repair
    tour, split into its segments' own solves (the ``solver`` it is given), its
    residue overlays (its spec's ``residue_of``) and the rest (the route
    search, the pass lines). Each stage's time is its own: less that of the timed stages
    it calls. ``other`` is what no stage holds.
    """

    STAGES = ("geometry", "sweeps", "turns", "transfers", "metrics", "repair solves",
              "repair residue", "repair route")

    def __init__(self):
        from pontryagin_cov.coverage import (cell_repair, cells, joins, layout, metrics, repair,
                                             solves)

        self.times = dict.fromkeys(self.STAGES, 0.0)
        self._patches = [(layout, "lay_out", "geometry", None),
                         (solves, "solve_sweeps", "sweeps", None),
                         (joins, "_turns", "turns", None),
                         (cells, "cell_transfers", "transfers", None),
                         (metrics, "plan_metrics", "metrics", None),
                         (repair, "plan_repairs", "repair route", 2),
                         (cell_repair, "cell_repair_tour", "repair route", 2)]
        self._saved = []
        self._stack = []

    def _timed(self, fn, stage):
        """``fn`` with its CPU time added to ``stage``, less that of the timed stages it calls
        (the tour's solves run inside the tour)."""
        def wrapped(*args, **kwargs):
            self._stack.append([time.process_time(), 0.0])
            try:
                return fn(*args, **kwargs)
            finally:
                t0, inner = self._stack.pop()
                spent = time.process_time() - t0
                self.times[stage] += spent - inner
                if self._stack:
                    self._stack[-1][1] += spent
        return wrapped

    def _tour(self, fn, at):
        """The repair tour with its ``solver`` and ``residue_of`` timed on their own."""
        import dataclasses

        timed = self._timed(fn, "repair route")

        def wrapped(*args, **kwargs):
            args = list(args)
            args[1] = dataclasses.replace(
                args[1], residue_of=self._timed(args[1].residue_of, "repair residue"))
            args[at] = self._timed(args[at], "repair solves")
            return timed(*args, **kwargs)
        return wrapped

    def __enter__(self):
        for module, name, stage, at in self._patches:
            fn = getattr(module, name)
            self._saved.append((module, name, fn))
            setattr(module, name, self._timed(fn, stage) if at is None else self._tour(fn, at))
        return self

    def __exit__(self, *exc):
        for module, name, fn in self._saved:
            setattr(module, name, fn)
        return False


def _field_run(side, seed, mode, cross_check, warm_start):
    """One plan of the fields part: ``(plan, CPU s, stage CPU times)``."""
    field = pc.Field.rectangle(side, side)
    obstacles = pc.random_obstacles(field, int(round(10 * (side / 10.0) ** 2)), seed=seed)
    turns = "optimal" if mode == "complete" else "straight"
    with StageTimes() as stages:
        t0 = time.process_time()
        plan = pc.plan_coverage(field, 0.125, obstacles, mode=mode, turns=turns,
                                cross_check=cross_check, warm_start=warm_start)
        cpu = time.process_time() - t0
    return plan, cpu, stages.times


def _field_row(side, seed, plan, cpu, times):
    """One printed row: the plan's counts, coverage and each stage's share of its CPU time."""
    rep = plan.get("repairs")
    turns = plan.get("turns") or []
    n_turn_failed = sum(1 for t in turns if not t.success)
    tour = "-" if rep is None else (f"{rep.n_passes}p/{rep.failed}f/{rep.blocked}b/"
                                    f"{rep.over_budget}o")
    cells = plan.get("layout")
    cells = "-" if cells is None else str(len(cells.cells))
    shares = " ".join(f"{100 * times[s] / cpu:5.1f}" for s in StageTimes.STAGES)
    other = 100 * (cpu - sum(times.values())) / cpu
    return (f"{side:>3}x{side:<3} {seed:>4} {len(plan.slices):>6} {len(plan.obstacles):>5} "
            f"{cells:>5} {cpu:8.2f}  {plan.n_solved}/{plan.n_failed}/{plan.n_infeasible:<3} "
            f"{len(turns) - n_turn_failed}/{n_turn_failed:<3} {tour:>11} "
            f"{plan.metrics.coverage_fraction:8.5f}  {shares} {other:5.1f}")


def part_fields(sides, seeds=(0,), mode="complete", warm_start=None, cross_check=None):
    """Plans on square fields, the sides interleaved seed by seed (see the module notes)."""
    # Imports and derivations are no slice's work: the lazy imports of the
    # first solve (scipy.integrate and the rest, 0.3 s) once counted in the
    # 10 x 10 field's time, a third of it, and flattered every ratio; the
    # boundary arcs' equations (SymPy, derived once per process on the first
    # boundary arc: 2 s) fell on the first plan with one, the 20 x 20 cell
    # plan of seed 2, a third of its time.
    from pontryagin_cov.ocp.boundary import boundary_arc_equations

    pc.necessary_conditions()
    for kind in ("circle", "halfplane"):
        boundary_arc_equations(kind)
    pc.solve_indirect(pc.SliceProblem([0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 1.0, 0.0], 0.5))
    if cross_check:
        pc.solve_direct(pc.SliceProblem([0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 1.0, 0.0], 0.5))
    print(f"{'field':>7} {'seed':>4} {'sweeps':>6} {'discs':>5} {'cells':>5} {'CPU s':>8}  s/f/i    "
          f"turns  tour p/f/b/o coverage  % of CPU: "
          + " ".join(f"{s.split()[-1][:5]:>5}" for s in StageTimes.STAGES) + " other")
    slowest = {}
    for seed in seeds:
        for side in sides:
            plan, cpu, times = _field_run(side, seed, mode, cross_check, warm_start)
            print(_field_row(side, seed, plan, cpu, times), flush=True)
            for r in plan.slices:
                if not r.success and r.status != 6:
                    print(f"        failed slice {r['index']}: status {r.status}: "
                          f"{r.message[:110]}")
            slowest[side] = max(slowest.get(side, 0.0), cpu)
    base = slowest.get(min(sides))
    if base:
        print("# slowest plan of each side / slowest of the smallest: " + ", ".join(
            f"{side}x{side} {slowest[side]:.2f} s ({slowest[side] / base:.2f})"
            for side in sides if side in slowest))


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
    ap.add_argument("--seeds", type=int, nargs="+", default=[0],
                    help="fields: seeds of the random discs (each side planned per seed, in turn)")
    ap.add_argument("--mode", choices=("complete", "report"), default="complete",
                    help="fields: 'complete' (the default plan, optimal turns) or 'report' "
                    "(straight turns)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    extra = ""
    if args.part == "fields":
        extra = (f" --sides {' '.join(map(str, args.sides))} --seeds "
                 f"{' '.join(map(str, args.seeds))} --mode {args.mode}")
    extra += f" --warm-start {args.warm_start}" if args.warm_start else ""
    extra += f" --cross-check {args.cross_check}" if args.cross_check else ""
    print(f"# python benchmarks/bench_scaling.py --part {args.part}{extra}; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; CPU times")
    if args.part == "discs":
        part_discs(args.ks, args.repeat, args.direct_seed)
    else:
        part_fields(args.sides, args.seeds, args.mode, args.warm_start, args.cross_check)


if __name__ == "__main__":
    main()
