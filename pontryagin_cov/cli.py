"""The `pontryagin-cov` command. Printing and exit codes live here only.

Subcommands:

* ``slice``: solve one slice and print tf, cost, energy, max |H|, max violation
  and the solve time (``--json`` for JSON);
* ``derive``: print the necessary conditions (plain text or LaTeX).

Each subcommand is a pair ``_add_<name>_parser(subparsers)`` /
``_cmd_<name>(args) -> int`` registered in `COMMANDS`.
"""

import argparse
import json
import sys
import time
import warnings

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
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def _problem_from(args):
    from .problem import Circle, SliceProblem

    return SliceProblem(args.x0, args.xf, args.w, corridor=args.corridor,
                        obstacles=[Circle(*o) for o in args.obstacle])


def _add_slice_parser(sub):
    p = sub.add_parser("slice", help="solve one slice by the indirect method")
    _add_slice_options(p)
    p.add_argument("--method", choices=("auto", "exact", "penalty"), default="auto",
                   help="exact multi-arc extremal (auto/exact) or penalty only")


def _print_summary(summary, keys):
    width = max(len(k) for k in keys)
    for k in keys:
        v = summary[k]
        print(f"{k:<{width}}  {v:.10g}" if isinstance(v, float) else f"{k:<{width}}  {v}")


def _cmd_slice(args):
    from .indirect import solve_indirect

    problem = _problem_from(args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = solve_indirect(problem, method=args.method)
    s = res.summary()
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


def _add_derive_parser(sub):
    p = sub.add_parser("derive", help="print the necessary conditions")
    p.add_argument("--latex", action="store_true", help="print LaTeX instead of plain text")


def _cmd_derive(args):
    from .conditions import necessary_conditions

    nc = necessary_conditions()
    print(nc.latex() if args.latex else nc.pretty())
    return 0


COMMANDS = {
    "slice": (_add_slice_parser, _cmd_slice),
    "derive": (_add_derive_parser, _cmd_derive),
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
