"""Bad input, kind by kind, through the CLI and the library (issue 14).

Each kind must be refused with one line naming the input, a non-zero exit
status (CLI) or a TypeError/ValueError (library), before any solving, with
nothing in an existing output folder touched.

"Before any solving" is checked twice (`no_solving`): every solver entry point
is replaced by one that fails the test, and a profile hook records any call
into the code of a solver (the package's, `solve_bvp`, `minimize`) however it
is reached (an alias the replacement would miss, a thread). That, not a clock,
is what makes a refusal fast: no verdict here depends on the machine's speed.
"""

import json
import os
import sys
import threading

import pytest

import pontryagin_cov as pc
from pontryagin_cov.cli import main

SLICE = ["--x0", "0", "0.375", "1", "0", "--xf", "10", "0.375", "1", "0"]
BOW_TIE = {"vertices": [[0, 0], [4, 4], [4, 0], [0, 4]]}
#: A hole reaching outside its field (a non-convex field is planned by cells: no bad input).
HOLE_OUTSIDE = {"vertices": [[0, 0], [4, 0], [4, 4], [0, 4]], "holes": [[[3, 3], [5, 3], [5, 5]]]}


def _solver_codes():
    """The code objects of every solver entry point (the package's and scipy's)."""
    import scipy.integrate
    import scipy.optimize

    from pontryagin_cov.coverage import solves
    from pontryagin_cov.ocp import (budget, collocation, crosscheck, direct, indirect, multiarc,
                                    penalty)

    functions = [indirect.solve_indirect, direct.solve_direct, crosscheck.solve_slice,
                 solves.solve_sweeps, budget.solve_bvp_within, multiarc.solve_structures,
                 penalty.penalty_continuation, collocation.solve_bvp_blocks,
                 scipy.integrate.solve_bvp, scipy.optimize.minimize]
    return {f.__code__: f"{f.__module__}.{f.__qualname__}" for f in functions}


SOLVER_CODES = _solver_codes()


@pytest.fixture
def no_solving(monkeypatch):
    """Refusals come before solving: every solver replaced by one that fails the
    test, and every call into a solver's code recorded by a profile hook (in
    this thread and any thread started meanwhile) and failed at the end."""
    from pontryagin_cov.coverage import solves
    from pontryagin_cov.ocp import crosscheck, direct, indirect

    def solver(*args, **kwargs):
        raise AssertionError("a solver ran on bad input")

    for module, name in ((indirect, "solve_indirect"), (direct, "solve_direct"),
                         (crosscheck, "solve_slice"), (solves, "solve_sweeps"),
                         (crosscheck, "solve_indirect"), (crosscheck, "solve_direct")):
        monkeypatch.setattr(module, name, solver)
    entered = []

    def hook(frame, event, arg):
        if event == "call" and frame.f_code in SOLVER_CODES:
            entered.append(SOLVER_CODES[frame.f_code])

    before = sys.getprofile()
    sys.setprofile(hook)
    threading.setprofile(hook)
    try:
        yield entered
    finally:
        sys.setprofile(before)
        threading.setprofile(None)
    assert entered == [], f"solvers entered on bad input: {entered}"


def test_the_solver_spy_sees_a_solve_however_it_is_reached(no_solving):
    """The hook of `no_solving` records a solver reached through an alias that the
    replaced module attribute does not cover (here, scipy's `solve_bvp` itself)."""
    from scipy.integrate import solve_bvp
    import numpy as np

    solve_bvp(lambda x, y: np.vstack([y[1], -y[0]]), lambda a, b: np.array([a[0], b[0] - 1]),
              np.linspace(0, 1, 5), np.zeros((2, 5)))
    assert no_solving == ["scipy.integrate._bvp.solve_bvp"]
    no_solving.clear()  # seen: the fixture's own check at the end passes


@pytest.fixture
def folders(tmp_path, monkeypatch):
    """A working folder with input files and an output folder holding an earlier result."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a folder\n")
    (tmp_path / "adir").mkdir()
    (tmp_path / "bad.json").write_text("{vertices: [0, 0]")
    (tmp_path / "bowtie.json").write_text(json.dumps(BOW_TIE))
    (tmp_path / "holeout.json").write_text(json.dumps(HOLE_OUTSIDE))
    (tmp_path / "outside.json").write_text(json.dumps([{"x": 12, "y": 5, "r": 0.5}]))
    (tmp_path / "notalist.json").write_text(json.dumps({"discs": []}))
    (tmp_path / "strings.json").write_text(json.dumps([{"x": "1", "y": 5, "r": 0.5}]))
    res = tmp_path / "results"
    res.mkdir()
    for name in ("plan.json", "metrics.csv", "timings.json", "coverage.png"):
        (res / name).write_text(f"earlier {name}\n")
    return tmp_path


def _snapshot(folder):
    out = {}
    for base, _, files in os.walk(folder):
        for f in files:
            p = os.path.join(base, f)
            out[os.path.relpath(p, folder)] = (open(p, "rb").read(), os.stat(p).st_mtime_ns)
    return out


PLAN = ["plan", "--out", "results", "--force"]

#: (kind, argv, text the one line must contain)
CLI_CASES = [
    ("out is an existing file", ["plan", "--out", "afile"], "`--out` 'afile' is an existing file"),
    ("out under a file", ["plan", "--out", "afile/x"], "lies under"),
    ("out in /proc", ["plan", "--out", "/proc/x"], "`--out` '/proc/x': cannot write"),
    ("out empty", ["plan", "--out", ""], "`--out` must name"),
    ("out holds results", ["plan", "--out", "results"], "use --force"),
    ("field missing", PLAN + ["--field", "nope.json"], "`--field` 'nope.json': no such file"),
    ("field is a folder", PLAN + ["--field", "adir"], "`--field` 'adir' is a folder"),
    ("field bad JSON", PLAN + ["--field", "bad.json"], "'bad.json' is not valid JSON"),
    ("field bow tie", PLAN + ["--field", "bowtie.json"], "self-intersecting: edge 0"),
    ("field hole outside", PLAN + ["--field", "holeout.json"],
     "`holes[0]` must lie inside `vertices`"),
    ("obstacles missing", PLAN + ["--obstacles", "nope.json"], "`--obstacles` 'nope.json'"),
    ("obstacles is a folder", PLAN + ["--obstacles", "adir"], "`--obstacles` 'adir' is a folder"),
    ("obstacle outside the field", PLAN + ["--obstacles", "outside.json"], "`obstacles[0]`"),
    ("obstacles not a list", PLAN + ["--obstacles", "notalist.json"], "JSON list"),
    ("obstacle as strings", PLAN + ["--obstacles", "strings.json"], "`Circle.x`"),
    ("too many random obstacles", PLAN + ["--n-obstacles", "100000"], "`--max-obstacles` = 1000"),
    ("negative obstacle count", PLAN + ["--n-obstacles", "-1"], "`--n-obstacles` must be >= 0"),
    ("negative seed", PLAN + ["--seed", "-1"], "`--seed` must be >= 0"),
    ("too many slices", PLAN + ["--radius", "1e-4"], "`--radius` 0.0001 gives 50000 sweeps"),
    ("negative radius", PLAN + ["--radius", "-1e-3"], "`--radius` must be > 0"),
    ("radius nan", PLAN + ["--radius", "nan"], "`--radius` must be finite"),
    ("radius wider than the field", PLAN + ["--radius", "20"], "`--radius` 20.0 is too large"),
    ("w above one", PLAN + ["--w", "1.5"], "`--w` must lie in"),
    ("w not a number", PLAN + ["--w", "abc"], "argument --w: invalid float value: 'abc'"),
    ("negative boundary speed", PLAN + ["--boundary-speed", "-1"], "`--boundary-speed` must be >= 0.0"),
    ("max slices zero", PLAN + ["--max-slices", "0"], "`--max-slices` must be >= 1"),
    ("unknown figure format", PLAN + ["--format", "gif"], "argument --format: invalid choice"),
    ("negative headland", PLAN + ["--headland", "-1"], "`--headland` must be >= 0.0"),
    ("headland 0 with a boundary speed", PLAN + ["--headland", "0", "--boundary-speed", "1"],
     "`--boundary-speed` 1 with `--headland` 0"),
    ("trajectory time step zero", PLAN + ["--dt", "0"], "`--dt` must be > 0.0"),
    ("animation of one frame", PLAN + ["--animate", "--frames", "1"], "`--frames` must be >= 2"),
    ("state too short", ["slice", "--x0", "1", "0", "0", "0", "--xf", "-1e-3", "0", "0"],
     "argument --xf: expected 4 arguments"),
    ("w zero", ["slice", *SLICE, "--w", "0"], "`--w` must lie in the open interval (0, 1)"),
    ("start inside a disc", ["slice", *SLICE, "--obstacle", "0", "0.375", "0.1"],
     "`--x0` position (0.0, 0.375) lies inside obstacle 0"),
    ("corridor reversed", ["slice", *SLICE, "--corridor", "1", "0"], "`--corridor` must have lo < hi"),
    ("disc radius negative", ["slice", *SLICE, "--obstacle", "5", "1", "-1e-1"],
     "`--obstacle` number 1"),
    ("state beyond magnitude", ["slice", "--x0", "1e308", "0", "0", "0", "--xf", "-1e308", "0",
                                "0", "0"], "beyond the supported magnitude"),
    ("state infinite", ["slice", "--x0", "-inf", "0", "0", "0", *SLICE[5:]], "`--x0` must be finite"),
    ("figure folder missing", ["slice", *SLICE, "--figure", "/proc/nope/f.png"],
     "`--figure` '/proc/nope/f.png': its folder '/proc/nope' does not exist"),
    ("figure under a file", ["compare", *SLICE, "--figure", "afile/x.png"], "is a file"),
    ("figure suffix unknown", ["slice", *SLICE, "--figure", "x.gif"], "must end in one of"),
    ("figure is a folder", ["compare", *SLICE, "--figure", "adir"], "`--figure` 'adir' is a folder"),
    ("figure empty", ["slice", *SLICE, "--figure", ""], "`--figure` must name a file"),
    ("too few nodes", ["compare", *SLICE, "--n-nodes", "1"], "`--n-nodes` must be >= 3"),
    ("derive too many constraints", ["derive", "--obstacles", "50"], "`--obstacles` must be <= 20"),
    ("derive negative", ["derive", "--obstacles", "-2"], "`--obstacles` must be >= 0"),
    ("unknown option", ["plan", "--radious", "1"], "unrecognized arguments: --radious"),
    ("fixed final time negative", ["slice", *SLICE, "--tf", "-1e-3"],
     "`--tf` must be positive and finite, got -0.001"),
]


@pytest.mark.parametrize("argv,text", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_cli_refuses_bad_input_in_one_line(argv, text, folders, no_solving, capsys):
    before = _snapshot(folders)
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2
    assert len(lines) == 1, lines
    assert text in lines[0]
    assert lines[0].startswith("pontryagin-cov")
    assert out == ""
    assert _snapshot(folders) == before


def _plan(**kwargs):
    args = {"field": pc.Field.rectangle(4, 4), "radius": 1.0}
    args.update(kwargs)
    return lambda: pc.plan_coverage(**args)


def _problem(**kwargs):
    args = {"x0": [0, 0.375, 1, 0], "xf": [10, 0.375, 1, 0], "w": 0.5}
    args.update(kwargs)
    return lambda: pc.SliceProblem(**args)


#: (kind, call, exception, text of the message)
LIBRARY_CASES = [
    ("state as strings", _problem(x0=["0", "0.375", "1", "0"]), TypeError, "`x0` must hold real"),
    ("w as a string", _problem(w="0.5"), TypeError, "`w` must be a real number, got str"),
    ("w as a bool", _problem(w=True), TypeError, "`w` must be a real number, got bool"),
    ("state too large", _problem(x0=[1e308, 0, 0, 0], xf=[-1e308, 0, 0, 0]), ValueError,
     "`x0` has an entry 1e+308 beyond the supported magnitude"),
    ("state of shape 3", _problem(xf=[1, 2, 3]), ValueError, "`xf` must have shape (4)"),
    ("state ragged", _problem(xf=[1, [2, 3], 3, 4]), TypeError, "`xf` must"),
    ("corridor as strings", _problem(corridor=("0", "1")), TypeError, "`corridor[0]`"),
    ("obstacle not a Circle", _problem(obstacles=[(5, 0.3, 0.1)]), TypeError, "`obstacles[0]`"),
    ("circle as strings", lambda: pc.Circle("1", 0, 1), TypeError, "`Circle.x`"),
    ("circle too large", lambda: pc.Circle(0, 0, 1e7), ValueError, "`Circle.r`"),
    ("rectangle as strings", lambda: pc.Field.rectangle("a", 2), TypeError, "`width`"),
    ("field of strings", lambda: pc.Field([["0", "0"], ["1", "0"], ["0", "1"]]), TypeError,
     "`vertices`"),
    ("field bow tie", lambda: pc.Field(BOW_TIE["vertices"]), ValueError,
     "`vertices` is self-intersecting: edge 0 ((0, 0) -> (4, 4)) and edge 2 ((4, 0) -> (0, 4)) "
     "meet at (2, 2)"),
    ("theta as a string", _plan(theta="a"), TypeError, "`theta` must be a real number"),
    ("radius as a string", _plan(radius="0.5"), TypeError, "`radius` must be a real number"),
    ("boundary speed as a string", _plan(boundary_speed="1"), TypeError, "`boundary_speed`"),
    ("solver options not a dict", _plan(solver_options=3), TypeError,
     "`solver_options` must be a dict of keyword options, got int 3"),
    ("solver option misspelt", _plan(solver_options={"tol2": 1e-8}), ValueError,
     "`solver_options` has unknown option(s) ['tol2']"),
    ("too many slices", _plan(radius=1e-4), ValueError,
     "gives 20000 sweeps across this field, more than `max_slices` = 1000"),
    ("too many obstacles", _plan(obstacles=[pc.Circle(2, 2, 0.001)] * 1001), ValueError,
     "`obstacles` holds 1001 discs, more than `max_obstacles` = 1000"),
    ("progress not callable", _plan(progress=3), TypeError, "`progress` must be callable"),
    ("alternate not a bool", _plan(alternate="yes"), TypeError, "`alternate`"),
    ("random count as a string", lambda: pc.random_obstacles(pc.Field.rectangle(4, 4), "3"),
     TypeError, "`n` must be an integer"),
    # Found by tests/test_properties.py (each was an unclear error or an overflow):
    ("int beyond the floats", _problem(w=10**400), ValueError, "`w` (an integer of 1329 bits)"),
    ("huge int as a width", lambda: pc.Field.rectangle(10**400, 1), ValueError, "`width`"),
    ("huge int in a corridor", _problem(corridor=(10**400, 2)), ValueError, "`corridor[0]`"),
    ("obstacles as a bool", _plan(obstacles=True), TypeError,
     "`obstacles` must be a sequence of circles, got bool"),
    ("w denormal", _plan(w=8.439209821062342e-227), ValueError, "`w` = 8.439209821062342e-227 "
     "lies within 1e-12 of 0"),
    ("w within 1e-12 of one", _problem(w=1 - 1e-14), ValueError, "lies within 1e-12 of 1"),
    ("random seed as a float", lambda: pc.random_obstacles(pc.Field.rectangle(4, 4), 3, 0.5),
     TypeError, "`seed` must be an integer"),
    # Found in the review of Field's validation (s3): holes skipped the exterior's checks.
    ("hole of strings", lambda: pc.Field(HOLE_OUTSIDE["vertices"],
                                         [[("1", "1"), ("2", "1"), ("2", "2")]]),
     TypeError, "`holes[0]` must hold real numbers"),
    ("hole with a bool", lambda: pc.Field(HOLE_OUTSIDE["vertices"],
                                          [[(True, 1), (2, 1), (2, 2)]]),
     TypeError, "`holes[0]` must hold real numbers, got a bool"),
    ("state holding a bool", _problem(x0=[0, True, 1, 0]), TypeError,
     "`x0` must hold real numbers, got a bool"),
    # Found by tests/test_properties.py's junk rings (s3): an AttributeError, not a line.
    ("hole equal to the field", lambda: pc.Field([(1, 1), (2, 1), (2, 2)], [[(1, 1), (2, 1), (2, 2)]]),
     ValueError, "`vertices` with its holes is not a valid polygon: "),
    ("hole too large", lambda: pc.Field(HOLE_OUTSIDE["vertices"], [[(1, 1), (2e6, 1), (2, 2)]]),
     ValueError, "`holes[0]` has an entry 2e+06 beyond the supported magnitude"),
]


@pytest.mark.parametrize("call,exc,text", [c[1:] for c in LIBRARY_CASES],
                         ids=[c[0] for c in LIBRARY_CASES])
def test_library_refuses_bad_input_naming_it(call, exc, text, no_solving):
    with pytest.raises(exc) as info:
        call()
    message = str(info.value)
    assert text in message
    assert "\n" not in message


def test_the_counts_of_kinds():
    """Issue 14 asks for at least 30 kinds of bad input, each tested."""
    assert len({c[0] for c in CLI_CASES}) == len(CLI_CASES) >= 30
    assert len({c[0] for c in LIBRARY_CASES}) == len(LIBRARY_CASES) >= 20


def test_exit_codes_are_in_the_help(capsys):
    with pytest.raises(SystemExit) as info:
        main(["plan", "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    for code in ("  0  success", "  2  bad input", "130  interrupted by SIGINT",
                 "143  terminated by SIGTERM"):
        assert code in text


@pytest.mark.parametrize("value", ["-1e-3", "-1E+2", "-.5", "-2", "-0.25e1"])
def test_negative_numbers_in_any_notation(value, capsys):
    from pontryagin_cov.cli import build_parser

    args = build_parser().parse_args(["slice", "--x0", "1", "0", "0", "0",
                                      "--xf", value, value, "0", "0", "--w", "0.5"])
    assert args.xf == [float(value), float(value), 0.0, 0.0]
    args = build_parser().parse_args(["plan", "--boundary-speed", value, "--radius", value])
    assert args.boundary_speed == args.radius == float(value)
