"""The command line: slice, compare and derive, checked on their printed values."""

import json
import os

import pytest

from pontryagin_cov.cli import main
from conftest import make_obstacle_slice, no_package_warning

OBSTACLE_SLICE = ["--x0", "0", "0.375", "1", "0", "--xf", "10", "0.375", "1", "0",
                  "--corridor", "0.125", "0.625", "--obstacle", "5", "0.30", "0.15"]
J_EXACT = 3.4436284742  # the touch-point optimum (see test_indirect)


def test_slice_json(capsys):
    assert main(["slice", *OBSTACLE_SLICE, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["success"] and out["method"] == "indirect"
    assert out["cost"] == pytest.approx(J_EXACT, rel=1e-9)
    assert out["max_violation"] <= 1e-9
    assert [a["kind"] for a in out["arcs"]] == ["free", "touch", "free"]


def test_slice_penalty_formulation_of_the_readme(capsys):
    """The README's obstacle slice with --formulation penalty: exit 0, the penalty
    solution at its own tolerance (1e-4), J below the exact one by nu * violation."""
    assert main(["slice", *OBSTACLE_SLICE, "--formulation", "penalty", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["success"] and out["method"] == "penalty" and out["violation_tol"] == 1e-4
    assert 1e-6 < out["max_violation"] <= 1e-4 and out["penalty_weight"] == pytest.approx(1e9)
    nu = 0.0708213  # the exact touch multiplier (test_slice_figure_marks_the_jump)
    assert (J_EXACT - out["cost"]) / (nu * out["max_violation"]) == pytest.approx(1, abs=2e-3)
    assert main(["slice", *OBSTACLE_SLICE, "--formulation", "penalty"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == ("penalty          mu = 1e+09: an approximation, judged at its own "
                         "tolerance, violation <= 0.0001; the exact extremal: --formulation auto")


def test_slice_bad_input_exit_code(capsys):
    assert main(["slice", *OBSTACLE_SLICE, "--w", "1.0"]) == 2
    assert "`--w` must lie in the open interval (0, 1)" in capsys.readouterr().err


def test_compare_json_and_figure(tmp_path, capsys):
    fig = tmp_path / "cmp.png"
    assert main(["compare", *OBSTACLE_SLICE, "--json", "--figure", str(fig)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["indirect"]["cost"] == pytest.approx(J_EXACT, rel=1e-9)
    assert out["direct"]["cost"] == pytest.approx(J_EXACT, rel=1e-5)
    assert out["cross_check"]["agree"] is True
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_derive_prints_the_conditions(capsys):
    assert main(["derive"]) == 0
    text = capsys.readouterr().out
    assert "u1 = -" in text and "lambda3" in text and "free final time" in text


def test_slice_figure_marks_the_jump(tmp_path, capsys):
    fig = tmp_path / "jumps.png"
    assert main(["slice", *OBSTACLE_SLICE, "--figure", str(fig)]) == 0
    out = capsys.readouterr().out
    assert "nu = 0.0708213" in out
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_costate_jump_figure_with_penalty():
    from pontryagin_cov import solve_indirect
    from pontryagin_cov.viz.slice import plot_costate_jumps

    p = make_obstacle_slice()
    exact = solve_indirect(p)
    with no_package_warning():
        pen = solve_indirect(p, formulation="penalty", penalty_tol=5e-3)
    fig = plot_costate_jumps(exact, pen, p)
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert any(t.startswith("nu = 0.07082") for t in texts)
    ax_l = fig.axes[1]
    # exact lam2 (solid) is a step of height nu * (0.45 - 0.30) / 0.15 = nu
    lam2 = ax_l.lines[2].get_ydata()
    assert lam2.max() - lam2.min() == pytest.approx(exact.arcs[1].multiplier, rel=1e-6)


def test_an_internal_error_is_one_line_and_exit_4(tmp_path, monkeypatch, capsys):
    from pontryagin_cov.coverage import planner

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(planner, "plan_coverage", broken)
    assert main(["plan", "--n-obstacles", "0", "--radius", "2.5",
                 "--out", str(tmp_path / "out")]) == 4
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["pontryagin-cov plan: internal error: ZeroDivisionError: a bug (exit 4: "
                   "please report it with the command line)"]
    assert not (tmp_path / "out").exists()


SMALL_PLAN = ["plan", "--n-obstacles", "0", "--radius", "2.5", "--no-cross-check"]


def _stage_names(err):
    """The stage names of the progress lines on stderr, in order, repeats merged."""
    import re

    names = []
    for chunk in re.split(r"[\r\n]+", err):
        m = re.fullmatch(r"(?:\[[#.]+\] )?(.+?)(?: \d+/\d+(?: slice .*?)?)?\s+\d+\.\d+ s", chunk)
        if m and (not names or names[-1] != m.group(1)):
            names.append(m.group(1))
    return names


def test_plan_shows_every_stage_in_order_and_the_times_it_records(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(SMALL_PLAN + ["--out", str(out)]) == 0
    std, err = capsys.readouterr()
    assert _stage_names(err) == [
        "geometry", "sweeps", "turns", "metrics", "repair", "report plan: geometry",
        "report plan: sweeps", "report plan: turns", "report plan: metrics", "writing",
        "figures", "writing plan.json"]
    assert "sweeps 2/2 slice   1 ok" in err and "turns 1/1" in err
    assert err.endswith(" s\n") and "wall time" not in err
    # the two times printed are the two timings.json records, as recorded
    timings = json.loads((out / "timings.json").read_text())
    lines = {ln.split()[0] + " " + ln.split()[1]: float(ln.split()[2]) for ln in std.splitlines()
             if ln.startswith(("solve time", "planning time"))}
    assert lines == {"solve time": round(timings["solve_time"], 3),
                     "planning time": round(timings["wall_time"], 3)}
    assert timings["solve_time"] < timings["wall_time"]


def test_plan_method_direct_writes_every_file(tmp_path, capsys):
    """`plan --method direct` (it failed after solving with "'int' object is not
    iterable", exit 2): the one-disc 4 x 1 field, every sweep by the direct solver,
    cross-checked by the indirect one; every file written, the trajectory executable."""
    (tmp_path / "field.json").write_text(json.dumps({"vertices": [[0, 0], [4, 0], [4, 1],
                                                                  [0, 1]]}))
    (tmp_path / "discs.json").write_text(json.dumps([{"x": 2.0, "y": 0.33, "r": 0.05}]))
    out = tmp_path / "out"
    assert main(["plan", "--method", "direct", "--field", str(tmp_path / "field.json"),
                 "--obstacles", str(tmp_path / "discs.json"), "--out", str(out)]) == 0
    summary = capsys.readouterr().out
    # the default warm check cannot be warm here: the indirect solve checks each direct one
    assert "cross-check        cold: " in summary and "cross-check        warm" not in summary
    assert {"plan.json", "metrics.csv", "timings.json", "trajectory.csv", "coverage.png",
            "cumulative.png", "states_controls.png", "costates_hamiltonian.png",
            "modes.png"} <= set(os.listdir(out))
    data = json.loads((out / "plan.json").read_text())
    assert data["inputs"]["method"] == "direct" and data["success"]
    assert {s["method"] for s in data["slices"]} == {"direct"}
    assert data["cross_check_disagree"] == [] and data["cross_check_failed"] == []
    tr = data["trajectory"]
    assert tr["executable"] and max(tr["jumps"]) <= 1e-9
    assert tr["t"][-1] == pytest.approx(data["totals"]["time"], rel=1e-12)
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert [float(r.split(",")[0]) for r in rows[1:]] == tr["t"]


@pytest.mark.parametrize("exc, code, text", [
    (ValueError("a bug"), 4, "internal error: ValueError: a bug (exit 4"),
    (OSError(28, "No space left on device"), 5,
     "error while writing into {out!r}: OSError: [Errno 28] No space left on device (exit 5)"),
])
def test_an_error_after_solving_is_no_bad_input(exc, code, text, tmp_path, monkeypatch, capsys):
    """Exit 2 means bad input found before any solving: an exception once the solving
    has begun is a bug (4) or, an OSError, results that could not be written (5), and
    the output folder is left as it was."""
    from pontryagin_cov.coverage.plan import CoveragePlan

    def broken(self, path=None, dt=0.05):
        raise exc

    monkeypatch.setattr(CoveragePlan, "trajectory_csv", broken)
    out = tmp_path / "out"
    assert main(SMALL_PLAN + ["--out", str(out)]) == code
    err = capsys.readouterr().err.splitlines()
    assert err[-1].startswith("pontryagin-cov plan: ")
    assert text.format(out=str(out)) in err[-1]
    assert not out.exists() or os.listdir(out) == []


def test_a_reader_that_closes_the_output_is_no_error():
    """`pontryagin-cov derive | head`: the reader leaves; the command stops quietly with
    141 (as a process ended by SIGPIPE), never "bad input" (2) with a traceback."""
    import subprocess
    import sys

    code = "import sys; from pontryagin_cov.cli import main; sys.exit(main(['derive']))"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # gone before the first line: every write fails
    err = proc.stderr.read()
    proc.wait(timeout=120)
    assert proc.returncode == 141 and err == b""


def test_a_missing_optional_extra_is_named_before_any_solving(monkeypatch, capsys, tmp_path):
    """A study on a Dask scheduler without the dask extra: one line naming the extra,
    exit 2 (found before any solving), not an internal error."""
    from pontryagin_cov.exceptions import MissingExtra
    from pontryagin_cov.studies import executors

    def no_dask():
        raise MissingExtra(executors.DASK_HINT)

    monkeypatch.setattr(executors, "import_distributed", no_dask)
    code = main(["study", "w", "--values", "0.5", "--seeds", "1", "--field-size", "2", "2",
                 "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path / "study")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[-1].startswith("pontryagin-cov study: error: Dask is an optional extra")


def test_python_dash_m_runs_the_command_line(tmp_path):
    """``python -m pontryagin_cov`` is `pontryagin-cov`: its help and its exit status.

    Run in an empty directory: where the README's first command has run, the
    default ``--out`` already holds a plan, which is refused first."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "pontryagin_cov", "--help"], capture_output=True,
                         text=True, check=False, cwd=tmp_path)
    assert out.returncode == 0 and out.stdout.startswith("usage: pontryagin-cov")
    bad = subprocess.run([sys.executable, "-m", "pontryagin_cov", "plan", "--radius", "-1"],
                         capture_output=True, text=True, check=False, cwd=tmp_path)
    assert bad.returncode == 2 and "radius" in bad.stderr
