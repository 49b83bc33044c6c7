"""The `pontryagin-cov` command. Printing and exit codes live here only.

Subcommands:

* ``slice``: solve one slice and print tf, cost, energy, max |H|, max violation
  and the solve time (``--json`` for JSON);
* ``compare``: the same slice by the indirect and the direct solver, side by
  side, with one figure;
* ``derive``: print the necessary conditions (plain text, LaTeX or Markdown);
* ``plan``: plan the coverage of a field and write plan.json, metrics.csv,
  timings.json and the figures (default: the report's Case 2);
* ``study``: a parameter study (the report's Figs. 15-17) over many random
  fields, in parallel (`pontryagin_cov.studies`).

Each subcommand is a pair ``_add_<name>_parser(subparsers)`` /
``_cmd_<name>(args) -> int`` registered in `COMMANDS`. Every input (numbers,
files, the output folder or figure file) is checked before any solving; a bad
one is one line on stderr naming it and exit status 2, never a traceback
(`EXIT_CODES`). SIGINT and SIGTERM stop the command with one line and the
status 130 or 143; ``plan`` then leaves its output folder either as it was or
holding the finished part of the new result, marked ``"partial"`` in
plan.json (`_write_plan`), and never half a file.
"""

import argparse
import json
import os
import re
import signal
import sys
import time
import warnings

from ._text import plural
from .coverage import MODES, TURNS
from .ocp import CROSS_CHECKS, METHODS
from .exceptions import (MissingExtra, PLAN_SLICE_FAILED, PLAN_SLICE_INFEASIBLE, PLAN_SOLVED,
                         PontryaginCovWarning)

__all__ = ["main", "EXIT_CODES", "PLAN_EXIT_CODES"]

#: Exit status of ``pontryagin-cov plan`` for each plan status (2 is bad input).
PLAN_EXIT_CODES = {PLAN_SOLVED: 0, PLAN_SLICE_FAILED: 1, PLAN_SLICE_INFEASIBLE: 3}

#: Exit status of `pontryagin-cov` -> its meaning (printed by ``--help``).
EXIT_CODES = {
    0: "success (every slice solved)",
    1: "some slice failed: not converged or not verified (the output says which)",
    2: "bad input, a refused overwrite or a missing optional extra, found before any solving",
    3: "plan: some slice is geometrically infeasible, none failed",
    4: "internal error (a bug: please report it with the command line)",
    5: "an OS error after the solving began (the results could not be written: a full disk, "
       "a folder or its permissions changed meanwhile)",
    130: "interrupted by SIGINT (Ctrl-C)",
    141: "the reader of the output closed it (`... | head`): nothing more is printed",
    143: "terminated by SIGTERM",
}

_FIGURE_SUFFIXES = ("png", "pdf", "svg")
_PLAN_FIGURES = ("coverage", "cumulative", "states_controls", "costates_hamiltonian", "cells",
                 "modes")
_PLAN_FILES = ("plan.json", "metrics.csv", "timings.json", "trajectory.csv", "animation.gif",
               "animation.mp4")
#: Most constraints `derive --obstacles` prints (SymPy takes seconds beyond it).
MAX_DERIVE_OBSTACLES = 20


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by SIGTERM, so that it unwinds like Ctrl-C."""


class _Parser(argparse.ArgumentParser):
    """An argument parser that reads ``-1e-3`` as a number and reports errors in one line."""

    # argparse's own pattern misses exponents and infinities, so `--xf -1e-3 0 0 0`
    # would read -1e-3 as an option.
    _NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$",
                         re.IGNORECASE)

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = self._NUMBER

    def error(self, message):
        """Print one line naming the input and exit with status 2.

        Parameters
        ----------
        message : str
        """
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _exit_codes_text():
    return "exit status:\n" + "\n".join(f"  {k:>3}  {v}" for k, v in EXIT_CODES.items())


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

    obstacles = []
    for i, o in enumerate(args.obstacle):
        try:
            obstacles.append(Circle(*o))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"`--obstacle` number {i + 1} {o}: {exc}") from None
    return SliceProblem(args.x0, args.xf, args.w, corridor=args.corridor, obstacles=obstacles,
                        tf=args.tf)


def _subparser(sub, name, **kwargs):
    return sub.add_parser(name, epilog=_exit_codes_text(),
                          formatter_class=argparse.RawDescriptionHelpFormatter, **kwargs)


def _add_slice_parser(sub):
    p = _subparser(sub, "slice", help="solve one slice by the indirect method")
    _add_slice_options(p)
    p.add_argument("--formulation", choices=("auto", "exact", "penalty"), default="auto",
                   help="exact multi-arc extremal (auto/exact) or penalty only")
    p.add_argument("--figure", help="save the path and the costates with their jumps here "
                   "(.png, .pdf or .svg)")
    p.add_argument("--with-penalty", action="store_true",
                   help="with --figure: overlay the penalty solution (it smooths the jumps)")


def _print_summary(summary, keys):
    width = max(len(k) for k in keys)
    for k in keys:
        v = summary[k]
        print(f"{k:<{width}}  {v:.10g}" if isinstance(v, float) else f"{k:<{width}}  {v}")


def _check_figure(path):
    from ._io import check_output_file

    if path is not None and path != "":
        check_output_file("--figure", path, _FIGURE_SUFFIXES)


def _cmd_slice(args):
    if args.figure == "":
        raise ValueError("`--figure` must name a file, got ''.")
    if args.with_penalty and not args.figure:
        raise ValueError("`--with-penalty` draws the penalty path in the figure: give `--figure`.")
    _check_figure(args.figure)
    problem = _problem_from(args)
    from .ocp.indirect import solve_indirect

    args.where, args.solving = "while solving", True
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        res = solve_indirect(problem, formulation=args.formulation)
    s = res.summary()
    if res.get("violation_tol") is not None:  # a penalty solution: judged at its own tolerance
        s["penalty_weight"] = float(res.get("penalty_weight") or "nan")
        s["violation_tol"] = float(res.violation_tol)
    if args.figure:
        from .viz.slice import plot_costate_jumps

        penalty = None
        if args.with_penalty and problem.has_constraints:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", PontryaginCovWarning)
                penalty = solve_indirect(problem, formulation="penalty", penalty_tol=2e-3)
        args.where = "while writing the figure (written atomically: no half file)"
        plot_costate_jumps(res, penalty, problem, args.figure)
    if args.json:
        print(json.dumps(s, indent=2))
    else:
        _print_summary(s, ["method", "success", "message", "tf", "cost", "energy",
                           "max_hamiltonian", "max_violation", "solve_time"])
        if "violation_tol" in s:
            print(f"penalty          mu = {s['penalty_weight']:.3g}: an approximation, judged at "
                  f"its own tolerance, violation <= {s['violation_tol']:.3g}; the exact "
                  "extremal: --formulation auto")
        for a in s["arcs"]:
            if a["kind"] == "touch":
                print(f"touch  t = {a['t_start']:.10g}  {a['constraint']}  "
                      f"nu = {a['multiplier']:.10g}")
    return 0 if res.success else 1


def _add_compare_parser(sub):
    p = _subparser(sub, "compare", help="solve one slice indirectly and directly, side by side")
    _add_slice_options(p)
    p.add_argument("--n-nodes", type=int, default=40, help="LGL nodes of the direct solve")
    p.add_argument("--figure", default=None,
                   help="figure file (states, controls, costates, H); none unless given")


def _cmd_compare(args):
    from ._checks import integer

    _check_figure(args.figure)
    integer("--n-nodes", args.n_nodes, low=3, high=400)
    problem = _problem_from(args)
    from .ocp.crosscheck import compare_solutions
    from .ocp.direct import solve_direct
    from .ocp.indirect import solve_indirect

    args.where, args.solving = "while solving", True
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
        from .viz.slice import plot_comparison

        args.where = "while writing the figure (written atomically: no half file)"
        plot_comparison(ind, dct, args.figure)
        if not args.json:
            print(f"figure  {args.figure}")
    return 0 if (ind.success and dct.success) else 1


def _add_derive_parser(sub):
    p = _subparser(sub, "derive", help="print the necessary conditions")
    p.add_argument("--format", choices=("pretty", "latex", "markdown"), default="pretty",
                   help="plain text (default), LaTeX or Markdown")
    p.add_argument("--latex", action="store_true", help="same as --format latex")
    p.add_argument("--obstacles", type=int, metavar="N",
                   help="sum the penalty term over N constraints g_1..g_N "
                        f"(default: one generic constraint g; at most {MAX_DERIVE_OBSTACLES})")
    p.add_argument("--fixed-tf", action="store_true",
                   help="the conditions of a fixed final time (H constant) instead of a "
                        "free one (H(tf) = 0)")
    p.add_argument("--moving", action="store_true",
                   help="the conditions of a moving disc, g(x1, x2, t): H depends on t and "
                        "jumps at a touch point (not with --obstacles)")


def _cmd_derive(args):
    from ._checks import integer
    from .teaching import format_conditions

    if args.obstacles is not None:
        integer("--obstacles", args.obstacles, low=0, high=MAX_DERIVE_OBSTACLES)
        if args.moving:
            raise ValueError("`--moving` prints one generic constraint g(x1, x2, t): "
                             "leave out `--obstacles`.")
    print(format_conditions("latex" if args.latex else args.format, args.obstacles,
                            fixed_tf=args.fixed_tf, moving=args.moving))
    return 0


def _add_plan_parser(sub):
    p = _subparser(
        sub, "plan",
        help="plan the coverage of a field (default: the report's Case 2)",
        description="Plan the coverage of a field: MSA sweep direction, one optimal "
        "slice per sweep (Algorithm 1), metrics and figures. A field that is not convex, has "
        "holes, or has discs wider than the corridor is covered by cells (boustrophedon "
        "decomposition, transfers between cells). Default: the report's Case 2 "
        "(10 x 10 field, r = 0.125, w = 0.5, 10 random obstacles with seed 0). Writes "
        "plan.json and metrics.csv (byte-identical for the same inputs), timings.json "
        "(the wall times) and the figures into --out.",
    )
    _add_plan_field_options(p)
    _add_plan_solver_options(p)
    _add_plan_output_options(p)


def _add_plan_field_options(p):
    """The field and its obstacles: ``--field``, ``--obstacles`` or random ones."""
    p.add_argument("--field", metavar="FILE",
                   help='JSON field {"vertices": [[x, y], ...], "holes": [[[x, y], ...], ...]} '
                   'or GeoJSON Polygon geometry (default: the 10 x 10 square)')
    p.add_argument("--obstacles", metavar="FILE",
                   help='JSON obstacles [{"x": .., "y": .., "r": ..}, ...] or a GeoJSON '
                        'FeatureCollection of Points with properties r (default: random); '
                        '"velocity": [vx, vy] makes a disc a moving one')
    p.add_argument("--n-obstacles", type=int, default=10,
                   help="number of random obstacles when no file is given (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random obstacles (default 0)")


def _add_plan_solver_options(p):
    """The robot, the slice solver and its cross-check, the mode and the turns."""
    p.add_argument("--w", type=float, default=0.5, help="time weight, 0 < w < 1 (default 0.5)")
    p.add_argument("--radius", type=float, default=0.125,
                   help="coverage radius r of the robot (default 0.125)")
    p.add_argument("--boundary-speed", type=float, default=None,
                   help="speed along the sweep at both ends of a slice, 0 = rest to rest "
                   "(default 1; 0 with --headland 0, where a sweep must stop at the field edge)")
    p.add_argument("--method", choices=METHODS, default="indirect",
                   help="slice solver (default indirect)")
    p.add_argument("--cross-check", dest="cross_check", choices=CROSS_CHECKS[:2],
                   default="warm",
                   help="cross-check every slice by the other method: 'warm' (default), the "
                   "direct solve starts from the indirect solution with its breaks at the "
                   "touch times; 'cold', an independent direct solve from the closed form")
    p.add_argument("--no-cross-check", dest="cross_check", action="store_const", const=None,
                   help="skip the cross-check")
    p.add_argument("--preset", choices=("report",),
                   help="'report': the original code's corridors and every sweep in the "
                   "same direction")
    p.add_argument("--mode", choices=MODES, default=None,
                   help="'complete' (default): detours kept in windows around the discs, "
                   "so no band opens between sweeps, with the price against 'report' in "
                   "the summary; 'report': each sweep optimised alone (implied by "
                   "--preset report)")
    p.add_argument("--turns", choices=TURNS, default=None,
                   help="each turn solved as its own minimum time/energy problem inside the "
                   "headland and outside the discs ('optimal', the default), or straight "
                   "connectors, which no robot can follow ('straight', the report; the "
                   "default with --preset report)")
    p.add_argument("--headland", type=float, default=None, metavar="H",
                   help="width of the headland beyond the field edges that the optimal turns "
                   "may use (default 2 r; 0: the turns stay inside the field and the sweeps "
                   "end at rest; inf: unbounded)")


def _add_plan_output_options(p):
    """The trajectory's time step, the animation, the size limits and the output files."""
    from ._checks import MAX_OBSTACLES, MAX_SLICES

    p.add_argument("--dt", type=float, default=0.05,
                   help="time step of trajectory.csv and of the trajectory in plan.json "
                   "(default 0.05)")
    p.add_argument("--animate", action="store_true",
                   help="also write an animation of the robot along the trajectory "
                   "(animation.mp4 when ffmpeg is present, else animation.gif)")
    p.add_argument("--frames", type=int, default=240,
                   help="frames of the --animate animation (default 240, 10 s at 24 per second)")
    p.add_argument("--max-slices", type=int, default=MAX_SLICES,
                   help=f"refuse a plan of more sweeps than this (default {MAX_SLICES})")
    p.add_argument("--max-obstacles", type=int, default=MAX_OBSTACLES,
                   help=f"refuse a plan of more obstacles than this (default {MAX_OBSTACLES})")
    p.add_argument("--out", default="plan-output", metavar="DIR",
                   help="output folder (default plan-output)")
    p.add_argument("--force", action="store_true", help="overwrite earlier results in --out")
    p.add_argument("--format", dest="formats", nargs="+", choices=_FIGURE_SUFFIXES,
                   default=["png"], help="figure formats (default png)")


class _StageLine:
    """The progress display of ``plan`` on stderr: a line per stage, as soon as it starts.

    Each stage the library reports (``on_stage`` of `plan_coverage`) and the
    command's own ('figures', 'writing') gets a line, rewritten as it advances
    ('sweeps 12/40', with a bar where the stage has a count, and the last
    slice's verdict) and ended when the next one starts; the time on the right
    is the time since the command started. Redrawn at most every `EVERY` s,
    and whenever the stage changes or finishes.
    """

    EVERY = 0.1
    WIDTH = 30

    def __init__(self, started, stream=None):
        self.started, self.stream = started, stream or sys.stderr
        self.name, self.done, self.total, self.note, self.drawn = None, 0, None, "", 0.0

    def stage(self, name, done=0, total=None):
        """``on_stage(name, done, total)``."""
        now = time.perf_counter()
        new = name != self.name
        if new:
            self.close()
            self.note = ""
        self.name, self.done, self.total = name, done, total
        if new or done == total or now - self.drawn >= self.EVERY:
            self._draw(now)

    def slice_done(self, k, n, res):
        """``progress(k, n, result)``: the verdict of slice ``k``."""
        state = "ok" if res.success else ("infeasible" if res.get("infeasible") else "FAILED")
        self.done, self.total, self.note = k + 1, n, f" slice {k:>3} {state}"
        self._draw(time.perf_counter())

    def _draw(self, now):
        text = self.name + (f" {self.done}" if self.total is None and self.done else "")
        if self.total:
            fill = int(round(self.WIDTH * self.done / self.total))
            text = (f"[{'#' * fill}{'.' * (self.WIDTH - fill)}] {self.name} "
                    f"{self.done}/{self.total}{self.note}")
        self.stream.write(f"\r{text:<66} {now - self.started:7.2f} s")
        self.stream.flush()
        self.drawn = now

    def close(self):
        """End the current stage's line (before the next one, or any message)."""
        if self.name is not None:
            self.stream.write("\n")
            self.stream.flush()
        self.name = None


def _is_result_file(name):
    return name in _PLAN_FILES or name.split(".")[0] in _PLAN_FIGURES


def _check_out(args):
    """Refuse an output folder that is not one, cannot be written, or holds results."""
    from ._io import check_output_folder

    out = check_output_folder("--out", args.out)
    if os.path.isdir(out) and not args.force:
        existing = [f for f in os.listdir(out) if _is_result_file(f)]
        if existing:
            raise ValueError(f"`--out` {out!r} already holds results "
                             f"({', '.join(sorted(existing))}); use --force to overwrite them")
    return out


def _plan_inputs(args):
    """The field and the obstacles of ``plan``, every input checked (nothing solved)."""
    from ._checks import integer
    from ._io import check_input_file
    from .coverage.field import Field, load_obstacles, random_obstacles

    max_obstacles = integer("--max-obstacles", args.max_obstacles, low=0)
    integer("--max-slices", args.max_slices, low=1)
    for opt in ("field", "obstacles"):
        if getattr(args, opt) is not None:
            check_input_file(f"--{opt}", getattr(args, opt))
    try:
        field = Field.from_json(args.field) if args.field else Field.rectangle(10.0, 10.0)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`--field` {args.field!r}: {exc}") from None
    if args.obstacles:
        try:
            obstacles = load_obstacles(args.obstacles)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"`--obstacles` {args.obstacles!r}: {exc}") from None
    else:
        n = integer("--n-obstacles", args.n_obstacles, low=0)
        if n > max_obstacles:
            raise ValueError(f"`--n-obstacles` {n} is more than `--max-obstacles` = "
                             f"{max_obstacles} (raise --max-obstacles to plan them anyway)")
        integer("--seed", args.seed, low=0)
        obstacles = random_obstacles(field, n, seed=args.seed)
    return field, obstacles


def _cmd_plan(args):
    from ._checks import integer, real

    out = _check_out(args)
    real("--dt", args.dt, low=0.0, low_open=True)
    if args.animate:
        integer("--frames", args.frames, low=2)
    field, obstacles = _plan_inputs(args)
    from .coverage.planner import plan_coverage

    line = _StageLine(args.started)

    def on_stage(name, done, total):
        if name == "sweeps":  # the solving begins: an error from here on is no bad input
            args.solving = True
        line.stage(name, done, total)

    args.where = f"while solving; nothing written, {out!r} is as it was"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PontryaginCovWarning)
            plan = plan_coverage(
                field, args.radius, obstacles, w=args.w,
                boundary_speed=args.boundary_speed, preset=args.preset, method=args.method,
                cross_check=args.cross_check, turns=args.turns, headland=args.headland,
                mode=args.mode, compare=args.mode != "report" and args.preset != "report",
                max_slices=args.max_slices, max_obstacles=args.max_obstacles,
                progress=line.slice_done, on_stage=on_stage)
        args.solving = True
        files = _write_plan(plan, out, args, line.stage)
    finally:
        line.close()  # a message after it starts on a line of its own
    _print_plan(plan, out, files)
    return PLAN_EXIT_CODES[plan.status]


class _SignalsBlocked:
    """SIGINT and SIGTERM held back (delivered on exit) while the output folder is updated."""

    _SIGNALS = {signal.SIGINT, signal.SIGTERM}

    def __enter__(self):
        signal.pthread_sigmask(signal.SIG_BLOCK, self._SIGNALS)

    def __exit__(self, *exc):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, self._SIGNALS)


def _write_plan(plan, out, args, stage_line=lambda name: None):
    """Write the plan's files into `out` through a staging folder; returns the figure paths.

    Everything is written into ``out/.staging-*`` first, then moved into `out`
    with plan.json last, signals held back meanwhile; ``stage_line(name)`` names
    each stage ('writing', 'figures', 'animation', 'writing plan.json') as it
    starts. Interrupted while writing, the finished files are moved in all the
    same, with a plan.json whose ``"partial"`` names the missing ones; results
    of an earlier run that were not rewritten are removed, so the folder never
    mixes two runs.
    """
    from ._io import StagedFolder

    names = [n for n in _PLAN_FIGURES if (n != "modes" or plan.report_plan is not None)
             and (n != "cells" or plan.layout is not None)]
    expected = ["metrics.csv", "timings.json", "trajectory.csv"] + [
        f"{name}.{f}" for name in names for f in args.formats]
    if args.animate:
        from .viz.animation import animation_suffix

        expected.append(f"animation.{animation_suffix()}")
    earlier = [f for f in os.listdir(out) if _is_result_file(f)] if os.path.isdir(out) else []
    args.where = f"while writing; {out!r} is as it was"
    stage = StagedFolder(out)
    try:
        args.where = f"while writing into {out!r}"
        stage_line("writing")
        plan.metrics_csv(stage.path("metrics.csv"))
        plan.timings_json(stage.path("timings.json"))
        plan.trajectory_csv(stage.path("trajectory.csv"), dt=args.dt)
        stage_line("figures")
        plan.plot(stage.stage, formats=args.formats)
        if plan.report_plan is not None:
            from .viz.modes import save_modes_figure

            save_modes_figure(plan, stage.stage, formats=args.formats)
        if args.animate:
            from .viz.animation import animate

            stage_line("animation")
            animate(plan, stage.path(expected[-1]), frames=args.frames)
        stage_line("writing plan.json")
    except KeyboardInterrupt as exc:
        with _SignalsBlocked():
            done = stage.finished()
            partial = {"interrupted_by": _signal_name(exc),
                       "missing": [f for f in expected if f not in done]}
            plan.to_json(stage.path("plan.json"), partial=partial, dt=args.dt)
            stage.commit(last="plan.json", remove=earlier)
            args.where = (f"while writing; {out!r} holds the finished part, marked partial "
                          "in plan.json")
        raise
    except BaseException:
        stage.discard()
        raise
    with _SignalsBlocked():
        plan.to_json(stage.path("plan.json"), dt=args.dt)
        moved = stage.commit(last="plan.json", remove=earlier)
        args.where = f"after writing; {out!r} holds the complete result"
    return [os.path.join(out, f) for f in moved if f.split(".")[0] in _PLAN_FIGURES]


def _print_cells(plan, t):
    """The summary lines of a plan by cells."""
    layout, pen = plan.layout, plan.penetration
    bad = [k for k, tr in plan.transfers.items() if not tr.success]
    print(f"cells              {len(layout.decomposition.cells)} ({len(plan.cells)} covered, "
          f"order {layout.order.method}, cost {layout.order.cost:.6g}); blocking discs "
          f"{list(layout.free.blocking)}")
    print(f"transfers          {len(plan.transfers)} ({len(bad)} failed): time "
          f"{t['transfer_time']:.10g}, energy {t['transfer_energy']:.10g}")
    print(f"coverable          {t['coverable_area']:.10g} of the free area "
          f"{t['free_area']:.10g}: covered {t['coverable_fraction']:.6f}; pockets "
          f"{[round(a, 6) for a in plan.metrics.pockets]}")
    print(f"penetration        boundary {pen['boundary']:.3g}, holes {pen['holes']:.3g}, "
          f"discs {pen['discs']:.3g} (dense)")


def _print_plan(plan, out, files):
    print(f"{'slice':>5}  {'status':<10} {'tf':>10} {'cost':>10} {'energy':>10} "
          f"{'violation':>10} {'time/s':>8}")
    for res in plan.slices:
        state = "ok" if res.success else ("infeasible" if res.get("infeasible") else "FAILED")
        num = lambda v: f"{v:10.5f}" if v == v else f"{'-':>10}"  # noqa: E731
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
        bad, failed = plan.cross_check_disagree, plan.cross_check_failed
        checked = plan.n_solved - len(failed)
        # the modes the checks were made in: under --method direct every check is cold
        made = sorted({str(r.cross_check.mode) for r in plan.slices
                       if r.get("cross_check") is not None and r.cross_check.mode} or
                      {str(plan.cross_check)})
        print(f"cross-check        {' and '.join(made)}: {checked - len(bad)} of {checked} agree"
              + (f"; disagree on slices {bad}" if bad else "")
              + (f"; the other method failed on slices {failed}" if failed else ""))
    else:
        print("cross-check        off")
    for key in ("time", "energy", "cost", "area_covered", "coverage_fraction", "overlap",
                "path_length", "path_ratio", "max_penetration"):
        print(f"{key:<18} {t[key]:.10g}")
    _print_residue_and_price(plan, t)
    if plan.layout is not None:
        _print_cells(plan, t)
    if plan.get("moving_obstacles"):
        c = plan.moving_clearance
        print(f"moving discs       {len(plan.moving_obstacles)}: least clearance "
              f"{c['clearance']:.3g} (disc {c['disc']}, t = {c['t']:.6g}; every 0.01 s)")
    if plan.turn_totals:
        tt, whole = plan.turn_totals, plan.totals()
        head = plan.headland
        print(f"turns (optimal)    {tt['n_solved']} solved"
              + (f", {tt['n_failed']} FAILED (straight connectors)" if tt["n_failed"] else "")
              + f" in a headland of {head:.6g}: time {tt['time']:.10g}, "
              f"energy {tt['energy']:.10g}, cost {tt['cost']:.10g}")
        print(f"with the turns     time {whole['time']:.10g}, energy {whole['energy']:.10g}, "
              f"cost {whole['cost']:.10g} (the figures above are the sweeps'"
              + (" and the repair tour's)" if t.get("repair_time") else ")"))
    else:
        print("turns              straight connectors (not executable; not counted)")
    # the two times timings.json records, as it records them (wall times, s)
    print(f"solve time         {plan.solve_time:.3f} s: the solves of the sweeps, transfers "
          "and repair passes (timings.json solve_time)")
    print(f"planning time      {plan.wall_time:.3f} s: all of plan_coverage, geometry to "
          "repair" + (", the report plan too" if plan.report_plan is not None else "")
          + " (timings.json wall_time)")
    print(f"wrote              {os.path.join(out, 'plan.json')}, "
          f"{os.path.join(out, 'metrics.csv')}, {os.path.join(out, 'timings.json')}, "
          f"{os.path.join(out, 'trajectory.csv')} and {plural(len(files), 'figure')}")


def _print_residue_and_price(plan, t):
    """The residue (named, never hidden) and, in complete mode, the price against 'report'."""
    rep = plan.repairs
    if rep is not None and (rep.segments or rep.over_budget or rep.failed or rep.blocked):
        print(f"repair tour        {rep.message}"
              + (f"; time {rep.time:.6g}, energy {rep.energy:.6g}" if rep.segments else ""))
    print(f"mode               {plan.mode}")
    if t["residue_pieces"]:
        print(f"residue            {t['residue_area']:.6g} uncovered in "
              f"{plural(t['residue_pieces'], 'piece')} (largest {t['residue_largest']:.6g})")
    else:
        print(f"residue            none ({t['residue_area']:.3g})")
    price = plan.price_of_completeness
    if price:
        print("price of completeness (complete / report):")
        for key in ("time", "energy", "cost", "path_length", "overlap", "coverage_fraction",
                    "residue_area"):
            e = price[key]
            ratio = "-" if e["ratio"] is None else f"{e['ratio']:.6f}"
            print(f"  {key:<17} {e['complete']:.10g} / {e['report']:.10g} = {ratio}")


_STUDY_EXIT = "exit status of study: 0 every plan solved, 1 some plan had a failed sweep or " \
    "raised, 3 some plan had an infeasible sweep (none failed)"


def _add_study_parser(sub):
    from .studies import KINDS, MODES  # no numpy: --help stays light

    p = _subparser(
        sub, "study", help="a parameter study over many random fields (the report's Figs. 15-17)",
        description="Run a parameter study: every point of the varied quantity plans --seeds "
        "random fields (seeds 0, 1, ...), each a whole coverage plan, in parallel. Defaults "
        "are the report's: 'w' 0.10..0.90 step 0.05, 7 discs, r = 0.125; 'n-obstacles' "
        "2..20 step 2, r = 0.25; 'obstacle-radius' 10 equal discs of radius 0.1..2.0, "
        "r = 0.25, in modes report and complete; 'obstacle-speed' the 10 discs moving at "
        "0..1 step 0.1, each in a direction drawn from the seed, r = 0.25, optimal turns. "
        "Writes runs.csv (appended as each run "
        "finishes), summary.csv, study.json and study.png into --out. " + _STUDY_EXIT + ".")
    p.add_argument("kind", choices=KINDS, help="the varied quantity")
    p.add_argument("--values", nargs="+", type=float, metavar="V",
                   help="the points (default: the report's range)")
    p.add_argument("--mode", dest="modes", nargs="+", choices=MODES,
                   help="planner modes (default complete; report and complete for "
                   "obstacle-radius)")
    p.add_argument("--seeds", type=int, default=10, help="random fields per point (default 10)")
    p.add_argument("--radius", type=float, help="coverage radius r (default: the study's)")
    p.add_argument("--w", type=float, help="time weight when w is not varied (default 0.5)")
    p.add_argument("--n-obstacles", type=int, help="discs when their number is not varied")
    p.add_argument("--rad-scale", type=float,
                   help="squared disc radius rad_scale * U(0, 1) when the radius is not varied")
    p.add_argument("--field-size", nargs=2, type=float, metavar=("W", "H"),
                   help="the rectangular field (default 10 10)")
    p.add_argument("--cross-check", dest="cross_check", choices=CROSS_CHECKS[:2],
                   default="warm", help="cross-check every slice (default warm, as plan)")
    p.add_argument("--no-cross-check", dest="cross_check", action="store_const", const=None,
                   help="skip the cross-check")
    p.add_argument("--turns", choices=TURNS,
                   help="turns between sweeps: straight connectors (default, as the report's "
                   "studies; optimal for obstacle-speed) or each solved as its own problem "
                   "(totals count the sweeps)")
    p.add_argument("--workers", type=int,
                   help="local worker processes (default: one per core; 1: serial)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on this Dask scheduler (tcp://host:8786; pip install "
                   "'pontryagin_cov[dask]')")
    p.add_argument("--out", metavar="DIR", help="output folder (default study-KIND)")
    p.add_argument("--resume", action="store_true",
                   help="continue the study in --out, skipping its finished runs")
    p.add_argument("--force", action="store_true", help="replace the study in --out")
    p.add_argument("--format", dest="formats", nargs="+", choices=_FIGURE_SUFFIXES,
                   default=["png"], help="figure formats (default png)")


def _study_spec_from(args):
    from .studies.spec import study_spec

    if args.resume and args.force:
        raise ValueError("`--resume` and `--force` exclude each other: continue the study or "
                         "replace it.")
    varied = {"w": ("--w", args.w), "n-obstacles": ("--n-obstacles", args.n_obstacles),
              "obstacle-radius": ("--rad-scale", args.rad_scale),
              "obstacle-speed": ("", None)}[args.kind]
    if varied[1] is not None:
        raise ValueError(f"`{varied[0]}` is what study {args.kind!r} varies; give its points "
                         "with --values.")
    if args.workers is not None and args.scheduler is not None:
        raise ValueError("`--workers` and `--scheduler` exclude each other: the Dask "
                         "cluster has its own workers.")
    values = args.values
    if values is not None and args.kind == "n-obstacles":
        bad = [v for v in values if v != int(v)] if all(v == v for v in values) else values
        if bad:
            raise ValueError(f"`--values` of study 'n-obstacles' must be whole numbers, got "
                             f"{bad[0]!r}.")
        values = [int(v) for v in values]
    return study_spec(args.kind, values=values, modes=args.modes, seeds=args.seeds,
                      radius=args.radius, w=args.w, n_obstacles=args.n_obstacles,
                      rad_scale=args.rad_scale,
                      field_size=tuple(args.field_size) if args.field_size else None,
                      cross_check=args.cross_check, turns=args.turns)


def _study_progress(state, stream=None):
    stream = stream or sys.stderr
    done, total, c = state["done"], state["total"], state["counts"]
    width = 30
    fill = int(round(width * done / total))
    left = state["left"]
    eta = "" if left != left else (f"about {left:.0f} s left" if left < 120
                                   else f"about {left / 60:.1f} min left")
    stream.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done:>4}/{total} runs  solved "
                 f"{c['solved']} infeasible {c['infeasible']} failed {c['failed'] + c['error']}"
                 f"  {state['elapsed']:6.0f} s, {eta:<22}")
    if done == total:
        stream.write("\n")
    stream.flush()


def _cmd_study(args):
    from .studies.runner import run_study

    spec = _study_spec_from(args)
    out = args.out if args.out is not None else f"study-{args.kind}"
    args.where = "before solving"
    n = len(spec.runs())
    print(f"study {spec.kind!r}: {plural(len(spec.values), 'point')} x "
          f"{plural(len(spec.modes), 'mode')} x {plural(spec.seeds, 'seed')} = "
          f"{plural(n, 'plan')} into {out!r}", file=sys.stderr)
    args.where = (f"while solving; {out!r} keeps every finished run (runs.csv, summary.csv; "
                  "study.json marked partial): --resume continues it")

    def progress(state):  # a run finished: the solving has begun
        args.solving = True
        _study_progress(state)

    res = run_study(spec, out, workers=args.workers, scheduler=args.scheduler,
                    resume=args.resume, force=args.force, progress=progress,
                    formats=args.formats)
    _print_study(res)
    c = res.counts
    return 1 if c["failed"] or c["error"] else (3 if c["infeasible"] else 0)


def _print_study(res):
    spec = res.spec
    label = spec.varied
    keys = ("time", "energy", "path_ratio" if spec.kind != "w" else "area_covered",
            "coverage_fraction")
    print(f"{'mode':<9} {label:>15} {'runs':>4} " + " ".join(f"{k + ' mean+-sd':>26}" for k in keys)
          + f" {'infeasible':>10} {'failed':>6}")
    for r in res.summary:
        stats = " ".join(f"{r[k + '_mean']:>14.6g} +- {r[k + '_std']:<9.3g}" for k in keys)
        print(f"{r['mode']:<9} {r['value']:>15g} {r['runs']:>4} {stats} {r['infeasible']:>10} "
              f"{r['failed'] + r['error']:>6}")
    c = res.counts
    print(f"\nruns               {sum(c.values())} (solved {c['solved']}, infeasible "
          f"{c['infeasible']}, failed {c['failed']}, raised {c['error']}); "
          f"{res.skipped} found finished")
    print(f"executor           {res.executor}")
    print(f"wrote              {', '.join(res.files)}")


COMMANDS = {
    "slice": (_add_slice_parser, _cmd_slice),
    "compare": (_add_compare_parser, _cmd_compare),
    "derive": (_add_derive_parser, _cmd_derive),
    "plan": (_add_plan_parser, _cmd_plan),
    "study": (_add_study_parser, _cmd_study),
}


def build_parser():
    parser = _Parser(
        prog="pontryagin-cov",
        description="Optimal coverage path planning by the indirect method of optimal control.",
        epilog=_exit_codes_text(), formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for add, _ in COMMANDS.values():
        add(sub)
    return parser


#: Library argument -> the option that sets it, for messages that name the argument.
_OPTIONS = {"radius": "--radius", "w": "--w", "boundary_speed": "--boundary-speed",
            "x0": "--x0", "xf": "--xf", "corridor": "--corridor", "turns": "--turns",
            "tf": "--tf", "mode": "--mode", "headland": "--headland", "dt": "--dt",
            "values": "--values", "seeds": "--seeds", "modes": "--mode",
            "n_obstacles": "--n-obstacles", "rad_scale": "--rad-scale",
            "field_size": "--field-size", "workers": "--workers", "scheduler": "--scheduler",
            "out": "--out", "formats": "--format"}


def _as_option(message):
    """A library message that names its arguments, naming their options instead."""
    def option(m):
        if m.group(1) not in _OPTIONS:
            return m.group(0)
        return f"`{_OPTIONS[m.group(1)]}{m.group(2) or ''}`"

    return re.sub(r"`(\w+)(\[\d+\])?`", option, message)


def _signal_name(exc):
    return "SIGTERM" if isinstance(exc, Terminated) else "SIGINT"


_RECEIVED = []  # the signals that reached this run, in order


def _on_sigterm(signum, frame):
    _RECEIVED.append("SIGTERM")
    raise Terminated()


def _on_sigint(signum, frame):
    _RECEIVED.append("SIGINT")
    raise KeyboardInterrupt()


def _raise_received():
    """Raise again a signal that reached this run and was swallowed.

    The handlers raise `KeyboardInterrupt` (or `Terminated`) wherever the
    main thread is; inside a C extension's module initialisation that becomes
    an ``ImportError`` (numpy's: "PyCapsule_Import could not import module
    'datetime'"), and a library that imports an optional module under
    ``except ImportError`` then swallows it and the run would go on to exit 0.
    """
    if _RECEIVED and sys.exc_info()[0] is None:  # not while a signal is being handled
        raise Terminated() if _RECEIVED[-1] == "SIGTERM" else KeyboardInterrupt()


class _Args(argparse.Namespace):
    """The parsed arguments; each new stage (``args.where = ...``) is a checkpoint
    at which a swallowed signal is raised again (`_raise_received`)."""

    def __setattr__(self, name, value):
        super().__setattr__(name, value)
        if name == "where":
            _raise_received()


def _interrupted(name, where):
    """One line for a signal; 143 for SIGTERM, 130 for SIGINT."""
    sig = _RECEIVED[-1]
    print(f"{name}: interrupted by {sig} {where}", file=sys.stderr)
    return 143 if sig == "SIGTERM" else 130


def _run(args):
    """Run the command; every failure becomes one line on stderr and its exit status."""
    name = f"pontryagin-cov {args.command}"
    try:
        code = COMMANDS[args.command][1](args)
        if _RECEIVED:  # swallowed after the last checkpoint: the run still ends as interrupted
            return _interrupted(name, args.where)
        return code
    except KeyboardInterrupt as exc:
        print(f"{name}: interrupted by {_signal_name(exc)} {args.where}", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    except BrokenPipeError:  # `pontryagin-cov derive | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no error at exit
        return 141
    except Exception as exc:
        if _RECEIVED:  # the signal hit a C extension's import, which re-raised it as ImportError
            return _interrupted(name, args.where)
        # MissingExtra: an optional extra that is not installed (its message names it)
        bad_input = isinstance(exc, (ValueError, TypeError, OSError, MissingExtra))
        if bad_input and not getattr(args, "solving", False):  # found before any solving
            print(f"{name}: error: {_as_option(str(exc))}", file=sys.stderr)
            return 2
        if isinstance(exc, OSError):
            print(f"{name}: error {args.where}: {type(exc).__name__}: {exc} (exit 5)",
                  file=sys.stderr)
            return 5
        # a bug (a ValueError or TypeError after the solving began, too): one line
        print(f"{name}: internal error: {type(exc).__name__}: {exc} (exit 4: please report "
              "it with the command line)", file=sys.stderr)
        return 4


def main(argv=None):
    """Run `pontryagin-cov` with the arguments `argv` (default: ``sys.argv[1:]``).

    Parameters
    ----------
    argv : list of str, optional

    Returns
    -------
    int
        The exit status (`EXIT_CODES`).
    """
    previous = {}
    del _RECEIVED[:]
    try:
        for sig, handler in ((signal.SIGTERM, _on_sigterm), (signal.SIGINT, _on_sigint)):
            previous[sig] = signal.signal(sig, handler)
    except ValueError:  # not the main thread: the signals keep their handlers
        pass
    try:
        args = build_parser().parse_args(argv, namespace=_Args())
        args.where = "before solving"  # a checkpoint (`_Args`)
        args.solving = False  # set as the solving begins: an error after it is no bad input
        started = args.started = time.perf_counter()
        code = _run(args)
    except KeyboardInterrupt as exc:  # while parsing (the parser imports lazily)
        print(f"pontryagin-cov: interrupted by {_signal_name(exc)} before solving",
              file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    except Exception:  # a signal in a C extension's import while parsing: ImportError
        if not _RECEIVED:
            raise
        return _interrupted("pontryagin-cov", "before solving")
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    # plan prints the times it records in timings.json instead (`_print_plan`)
    if args.command not in ("derive", "plan") and not getattr(args, "json", False) \
            and code in (0, 1, 3):
        print(f"wall time  {time.perf_counter() - started:.3f} s", file=sys.stderr)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
