"""The `pontryagin-cov` command. Printing and exit codes live here only.

Subcommands:

* ``slice``: solve one slice and print tf, cost, energy, max |H|, max violation
  and the solve time (``--json`` for JSON);
* ``compare``: the same slice by the indirect and the direct solver, side by
  side, with one figure;
* ``derive``: print the necessary conditions (plain text, LaTeX or Markdown);
* ``plan``: plan the coverage of a field and write plan.json, metrics.csv and
  the figures (default: the report's Case 2).

Each subcommand is a pair ``_add_<name>_parser(subparsers)`` /
``_cmd_<name>(args) -> int`` registered in `COMMANDS`.
"""

import argparse
import json
import sys
import time
import warnings

from .exceptions import (PLAN_SLICE_FAILED, PLAN_SLICE_INFEASIBLE, PLAN_SOLVED,
                         PontryaginCovWarning)

#: Exit status of ``pontryagin-cov plan`` for each plan status (2 is bad input).
PLAN_EXIT_CODES = {PLAN_SOLVED: 0, PLAN_SLICE_FAILED: 1, PLAN_SLICE_INFEASIBLE: 3}

__all__ = ["main"]


def _add_slice_options(p):
    p.add_argument("--x0", nargs=4, type=float, required=True, metavar=("X1", "X2", "X3", "X4"),
                   help="initial state: position then velocity")
    p.add_argument("--xf", nargs=4, type=float, required=True, metavar=("X1", "X2", "X3", "X4"),
                   help="final state: position then velocity")
    p.add_argument("--w", type=float, default=0.5, help="time weight, 0 < w < 1 (default 0.5)")
    p.add_argument("--corridor", nargs=2, type=float, metavar=("LO", "HI"),
                   help="corridor bounds on x2")
    p.add_argument("--obstacle", nargs=3, type=float, action="append", default=[],
                   metavar=("X", "Y", "R"), help="circular obstacle (repeatable)")
    p.add_argument("--tf", type=float, default=None,
                   help="fix the final time (default: free, H(tf) = 0)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def _problem_from(args):
    from .ocp.problem import Circle, SliceProblem

    return SliceProblem(args.x0, args.xf, args.w, corridor=args.corridor,
                        obstacles=[Circle(*o) for o in args.obstacle], tf=args.tf)


def _add_slice_parser(sub):
    p = sub.add_parser("slice", help="solve one slice by the indirect method")
    _add_slice_options(p)
    p.add_argument("--formulation", choices=("auto", "exact", "penalty"), default="auto",
                   help="exact multi-arc extremal (auto/exact) or penalty only")
    p.add_argument("--figure", help="save the path and the costates with their jumps here")
    p.add_argument("--with-penalty", action="store_true",
                   help="with --figure: overlay the penalty solution (it smooths the jumps)")


def _print_summary(summary, keys):
    width = max(len(k) for k in keys)
    for k in keys:
        v = summary[k]
        print(f"{k:<{width}}  {v:.10g}" if isinstance(v, float) else f"{k:<{width}}  {v}")


def _cmd_slice(args):
    from .ocp.indirect import solve_indirect

    problem = _problem_from(args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        res = solve_indirect(problem, formulation=args.formulation)
    s = res.summary()
    if args.figure:
        from .plotting import plot_costate_jumps

        penalty = None
        if args.with_penalty and problem.has_constraints:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", PontryaginCovWarning)
                penalty = solve_indirect(problem, formulation="penalty", penalty_tol=2e-3)
        plot_costate_jumps(res, penalty, problem, args.figure)
    if args.json:
        print(json.dumps(s, indent=2))
    else:
        _print_summary(s, ["method", "success", "message", "tf", "cost", "energy",
                           "max_hamiltonian", "max_violation", "solve_time"])
        for a in s["arcs"]:
            if a["kind"] == "touch":
                print(f"touch  t = {a['t_start']:.10g}  {a['constraint']}  "
                      f"nu = {a['multiplier']:.10g}")
    return 0 if res.success else 1


def _add_compare_parser(sub):
    p = sub.add_parser("compare", help="solve one slice indirectly and directly, side by side")
    _add_slice_options(p)
    p.add_argument("--n-nodes", type=int, default=40, help="LGL nodes of the direct solve")
    p.add_argument("--figure", default="compare.png",
                   help="figure file (states, controls, costates, H); '' for none")


def _cmd_compare(args):
    from .ocp.direct import solve_direct
    from .ocp.indirect import solve_indirect
    from .ocp.crosscheck import compare_solutions

    problem = _problem_from(args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        ind = solve_indirect(problem)
        dct = solve_direct(problem, n_nodes=args.n_nodes)
        check = compare_solutions(ind, dct)
    rows = ["success", "tf", "cost", "energy", "max_hamiltonian", "max_violation", "solve_time"]
    a, b = ind.summary(), dct.summary()
    if args.json:
        print(json.dumps({"indirect": a, "direct": b, "cross_check": {
            k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(check).items()}},
            indent=2, default=float))
    else:
        print(f"{'':<16}  {'indirect':>18}  {'direct (N=%d)' % args.n_nodes:>18}")
        for k in rows:
            fa, fb = a[k], b[k]
            fmt = (lambda v: f"{v:>18.10g}") if isinstance(fa, float) else (lambda v: f"{v!s:>18}")
            print(f"{k:<16}  {fmt(fa)}  {fmt(fb)}")
        print(f"relative J difference {check.cost_rel_diff:.3g}, tf difference "
              f"{check.tf_diff:.3g}, max state difference {check.max_state_diff:.3g}: "
              + ("agree" if check.agree else "DISAGREE"))
    if args.figure:
        from .plotting import plot_comparison

        plot_comparison(ind, dct, args.figure)
        if not args.json:
            print(f"figure  {args.figure}")
    return 0 if (ind.success and dct.success) else 1


def _add_derive_parser(sub):
    p = sub.add_parser("derive", help="print the necessary conditions")
    p.add_argument("--format", choices=("pretty", "latex", "markdown"), default="pretty",
                   help="plain text (default), LaTeX or Markdown")
    p.add_argument("--latex", action="store_true", help="same as --format latex")
    p.add_argument("--obstacles", type=int, metavar="N",
                   help="sum the penalty term over N constraints g_1..g_N "
                        "(default: one generic constraint g)")
    p.add_argument("--fixed-tf", action="store_true",
                   help="the conditions of a fixed final time (H constant) instead of a "
                        "free one (H(tf) = 0)")


def _cmd_derive(args):
    from .teaching import format_conditions

    if args.obstacles is not None and args.obstacles < 0:
        raise ValueError(f"`--obstacles` must be a non-negative integer, got {args.obstacles}.")
    print(format_conditions("latex" if args.latex else args.format, args.obstacles,
                            fixed_tf=args.fixed_tf))
    return 0


def _add_plan_parser(sub):
    p = sub.add_parser(
        "plan",
        help="plan the coverage of a field (default: the report's Case 2)",
        description="Plan the coverage of a convex field: MSA sweep direction, one optimal "
        "slice per sweep (Algorithm 1), metrics and figures. Default: the report's Case 2 "
        "(10 x 10 field, r = 0.125, w = 0.5, 10 random obstacles with seed 0). Writes "
        "plan.json, metrics.csv and the figures into --out. Exit status: 0 all slices "
        "solved, 1 some slice failed, 2 bad input or a refused overwrite, 3 some slice "
        "infeasible (none failed).",
    )
    p.add_argument("--field", metavar="FILE",
                   help='JSON field {"vertices": [[x, y], ...]} (default: the 10 x 10 square)')
    p.add_argument("--obstacles", metavar="FILE",
                   help='JSON obstacles [{"x": .., "y": .., "r": ..}, ...] (default: random)')
    p.add_argument("--n-obstacles", type=int, default=10,
                   help="number of random obstacles when no file is given (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random obstacles (default 0)")
    p.add_argument("--w", type=float, default=0.5, help="time weight, 0 < w < 1 (default 0.5)")
    p.add_argument("--radius", type=float, default=0.125,
                   help="coverage radius r of the robot (default 0.125)")
    p.add_argument("--boundary-speed", type=float, default=1.0,
                   help="speed along the sweep at both ends of a slice, 0 = rest to rest "
                   "(default 1)")
    p.add_argument("--method", choices=("indirect", "direct"), default="indirect",
                   help="slice solver (default indirect)")
    p.add_argument("--cross-check", dest="cross_check", choices=("warm", "cold"),
                   default="warm",
                   help="cross-check every slice by the other method: 'warm' (default), the "
                   "direct solve starts from the indirect solution with its breaks at the "
                   "touch times; 'cold', an independent direct solve from the closed form")
    p.add_argument("--no-cross-check", dest="cross_check", action="store_const", const=None,
                   help="skip the cross-check")
    p.add_argument("--preset", choices=("report",),
                   help="'report': the original code's corridors and every sweep in the "
                   "same direction")
    p.add_argument("--mode", choices=("complete", "report"), default=None,
                   help="'complete' (default): detours kept in windows around the discs, "
                   "so no band opens between sweeps, with the price against 'report' in "
                   "the summary; 'report': each sweep optimised alone (implied by "
                   "--preset report)")
    p.add_argument("--turns", choices=("straight", "optimal"), default="straight",
                   help="turns as straight connectors (the report, default) or each solved "
                   "as its own minimum time/energy problem")
    p.add_argument("--out", default="plan-output", metavar="DIR",
                   help="output folder (default plan-output)")
    p.add_argument("--force", action="store_true", help="overwrite earlier results in --out")
    p.add_argument("--format", dest="formats", nargs="+", choices=("png", "pdf", "svg"),
                   default=["png"], help="figure formats (default png)")


def _progress_bar(k, n, res, started, stream=None):
    stream = stream or sys.stderr
    done = k + 1
    width = 30
    fill = int(round(width * done / n))
    state = "ok" if res.success else ("infeasible" if res.get("infeasible") else "FAILED")
    stream.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done:>3}/{n} slice {k:>3} "
                 f"{state:<10} {time.perf_counter() - started:7.2f} s")
    if done == n:
        stream.write("\n")
    stream.flush()


def _cmd_plan(args):
    import os

    from .coverage.field import Field, load_obstacles, random_obstacles
    from .coverage.planner import plan_coverage

    out = args.out
    targets = ["plan.json", "metrics.csv"]
    if os.path.isdir(out) and not args.force:
        existing = [f for f in os.listdir(out)
                    if f in targets or f.split(".")[0] in ("coverage", "cumulative",
                                                          "states_controls",
                                                          "costates_hamiltonian")]
        if existing:
            print(f"pontryagin-cov plan: error: {out!r} already holds results "
                  f"({', '.join(sorted(existing))}); use --force to overwrite them",
                  file=sys.stderr)
            return 2
    field = Field.from_json(args.field) if args.field else Field.rectangle(10.0, 10.0)
    if args.obstacles:
        obstacles = load_obstacles(args.obstacles)
    else:
        obstacles = random_obstacles(field, args.n_obstacles, seed=args.seed)
    started = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        plan = plan_coverage(
            field, args.radius, obstacles, w=args.w,
            boundary_speed=args.boundary_speed, preset=args.preset, method=args.method,
            cross_check=args.cross_check, turns=args.turns, mode=args.mode,
            compare=args.mode != "report" and args.preset != "report",
            progress=lambda k, n, res: _progress_bar(k, n, res, started),
        )
    os.makedirs(out, exist_ok=True)
    plan.to_json(os.path.join(out, "plan.json"))
    plan.metrics_csv(os.path.join(out, "metrics.csv"))
    files = plan.plot(out, formats=args.formats)
    if plan.get("report_plan") is not None:
        from .plot_complete import save_modes_figure

        files += save_modes_figure(plan, out, formats=args.formats)

    print(f"{'slice':>5}  {'status':<10} {'tf':>10} {'cost':>10} {'energy':>10} "
          f"{'violation':>10} {'time/s':>8}")
    for res in plan.slices:
        state = "ok" if res.success else ("infeasible" if res.get("infeasible") else "FAILED")
        num = lambda v: f"{v:10.5f}" if v == v else f"{'-':>10}"
        print(f"{res['index']:>5}  {state:<10} {num(res.tf)} {num(res.cost)} "
              f"{num(res.energy)} {num(res.max_violation)} {res.get('solve_time', 0.0):8.3f}")
        if not res.success:
            print(f"       {res.message}")
    t = plan.metrics.totals()
    print()
    print(f"sweep direction    {plan.theta * 180 / 3.141592653589793:.6g} deg")
    print(f"slices             {len(plan.slices)} (solved {plan.n_solved}, failed "
          f"{plan.n_failed}, infeasible {plan.n_infeasible}); turns {t['n_turns']}")
    if plan.cross_check:
        bad, failed = plan.cross_check_disagree, plan.get("cross_check_failed", [])
        checked = plan.n_solved - len(failed)
        print(f"cross-check        {plan.cross_check}: {checked - len(bad)} of {checked} agree"
              + (f"; disagree on slices {bad}" if bad else "")
              + (f"; the other method failed on slices {failed}" if failed else ""))
    else:
        print("cross-check        off")
    for key in ("time", "energy", "cost", "area_covered", "coverage_fraction", "overlap",
                "path_length", "path_ratio", "max_penetration"):
        print(f"{key:<18} {t[key]:.10g}")
    _print_residue_and_price(plan, t)
    if plan.get("turn_totals"):
        tt = plan.turn_totals
        print(f"turns (optimal)    {tt['n_solved']} solved: time {tt['time']:.10g}, "
              f"energy {tt['energy']:.10g}, cost {tt['cost']:.10g}")
    print(f"solve time         {plan.solve_time:.3f} s")
    print(f"wrote              {os.path.join(out, 'plan.json')}, "
          f"{os.path.join(out, 'metrics.csv')} and {len(files)} figures")
    return PLAN_EXIT_CODES[plan.status]


def _print_residue_and_price(plan, t):
    """The residue (named, never hidden) and, in complete mode, the price against 'report'."""
    print(f"mode               {plan.get('mode')}")
    if t["residue_pieces"]:
        print(f"residue            {t['residue_area']:.6g} uncovered in {t['residue_pieces']} "
              f"pieces (largest {t['residue_largest']:.6g})")
    else:
        print(f"residue            none ({t['residue_area']:.3g})")
    price = plan.get("price_of_completeness")
    if price:
        print("price of completeness (complete / report):")
        for key in ("time", "energy", "cost", "path_length", "overlap", "coverage_fraction",
                    "residue_area"):
            e = price[key]
            ratio = "-" if e["ratio"] is None else f"{e['ratio']:.6f}"
            print(f"  {key:<17} {e['complete']:.10g} / {e['report']:.10g} = {ratio}")


COMMANDS = {
    "slice": (_add_slice_parser, _cmd_slice),
    "compare": (_add_compare_parser, _cmd_compare),
    "derive": (_add_derive_parser, _cmd_derive),
    "plan": (_add_plan_parser, _cmd_plan),
}


def build_parser():
    parser = argparse.ArgumentParser(
        prog="pontryagin-cov",
        description="Optimal coverage path planning by the indirect method of optimal control.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for add, _ in COMMANDS.values():
        add(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    started = time.perf_counter()
    try:
        code = COMMANDS[args.command][1](args)
    except (ValueError, TypeError) as exc:
        print(f"pontryagin-cov {args.command}: error: {exc}", file=sys.stderr)
        return 2
    if args.command != "derive" and not getattr(args, "json", False):
        print(f"wall time  {time.perf_counter() - started:.3f} s", file=sys.stderr)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
