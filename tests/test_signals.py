"""SIGINT and SIGTERM, sent for real to a `pontryagin-cov plan` process at several moments.

Each case waits for a visible moment (a progress line on stderr while solving,
the staging folder while writing) before it signals, so no case depends on
a sleep. The output folder must then hold either the complete earlier result,
untouched, or the finished part of the new one with ``"partial"`` in
plan.json, and never half a file.
"""

import glob
import json
import os
import signal
import subprocess
import sys
import time

import pytest

CLI = [sys.executable, "-c", "import sys; from pontryagin_cov.cli import main; sys.exit(main())"]
SMALL = ["plan", "--n-obstacles", "0", "--radius", "2.5", "--no-cross-check"]
# Ten cold-checked slices with obstacles: about a second of solving per slice here.
SLOW = ["plan", "--n-obstacles", "6", "--radius", "0.5", "--cross-check", "cold"]


def _start(args, out):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.Popen(CLI + args + ["--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env)


def _wait_until(proc, ready, timeout=60.0):
    """Poll until ``ready()`` holds (then True) or the process ends (then False)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if ready():
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.005)
    raise AssertionError("the moment to signal never came")


def _stderr_grows(proc):
    """A reader of the child's stderr, true once the progress bar shows a finished slice."""
    os.set_blocking(proc.stderr.fileno(), False)
    seen = []

    def ready():
        chunk = proc.stderr.read()
        if chunk:
            seen.append(chunk)
        return b"/10 slice" in b"".join(seen)

    return ready, seen


def _snapshot(folder):
    return {f: open(os.path.join(folder, f), "rb").read() for f in sorted(os.listdir(folder))}


def _no_half_files(folder):
    names = os.listdir(folder)
    assert not [n for n in names if n.startswith(".")], names  # no staging, no temporaries
    for n in names:
        data = open(os.path.join(folder, n), "rb").read()
        if n.endswith(".png"):
            assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[-8:-4] == b"IEND"
        if n.endswith(".json"):
            json.loads(data)


def _finish(proc):
    out, err = proc.communicate(timeout=60)
    return proc.returncode, err.decode()


def test_interrupt_while_solving_leaves_the_earlier_result(tmp_path):
    out = tmp_path / "out"
    first = _start(SMALL, out)
    assert _finish(first)[0] == 0
    before = _snapshot(out)
    for sig, code, name in ((signal.SIGINT, 130, "SIGINT"), (signal.SIGTERM, 143, "SIGTERM")):
        proc = _start(SLOW + ["--force"], out)
        ready, _ = _stderr_grows(proc)
        assert _wait_until(proc, ready)
        os.kill(proc.pid, sig)
        rc, err = _finish(proc)
        lines = [ln for ln in err.replace("\r", "\n").splitlines() if "pontryagin-cov" in ln]
        assert rc == code
        assert lines == [f"pontryagin-cov plan: interrupted by {name} while solving; "
                         f"nothing written, {str(out)!r} is as it was"]
        assert "Traceback" not in err
        assert _snapshot(out) == before


def test_terminate_while_writing_figures_marks_the_plan_partial(tmp_path):
    """An earlier complete result (pdf figures), then a run with --force writing png and
    svg, terminated among its figures: the folder holds the new part only."""
    out = tmp_path / "out"
    figures = {"metrics.csv", "timings.json", "trajectory.csv"} | {
        f"{n}.{f}" for n in ("coverage", "cumulative", "states_controls",
                             "costates_hamiltonian", "modes") for f in ("png", "svg")}

    def writing():
        return bool(glob.glob(str(out / ".staging-*" / "timings.json")))

    for attempt in range(3):
        assert _finish(_start(SMALL + ["--force", "--format", "pdf"], out))[0] == 0
        proc = _start(SMALL + ["--force", "--format", "png", "svg"], out)
        assert _wait_until(proc, writing)
        os.kill(proc.pid, signal.SIGTERM)
        rc, err = _finish(proc)
        assert rc == 143 and "Traceback" not in err
        if "holds the complete result" not in err:
            break
        # Under heavy load the signal can land after the last figure: the run is then
        # complete, and must say so truthfully; try again for the moment in between.
        _no_half_files(out)
        assert json.loads((out / "plan.json").read_text())["partial"] is None
        assert set(os.listdir(out)) - {"plan.json"} == figures
    assert "marked partial in plan.json" in err
    _no_half_files(out)
    data = json.loads((out / "plan.json").read_text())
    assert data["partial"]["interrupted_by"] == "SIGTERM"
    missing = set(data["partial"]["missing"])
    written = set(os.listdir(out)) - {"plan.json"}
    assert {"metrics.csv", "timings.json"} <= written
    assert missing and not missing & written
    assert missing | written == figures
    assert not [f for f in written if f.endswith(".pdf")]  # no figure of the earlier run
    assert data["counts"]["solved"] == 2  # the solved part is all there


def _handlers_installed(pid):
    """Whether the CLI's `main` has installed its handlers: SIGTERM is caught
    (Python itself catches SIGINT only). Read from /proc/<pid>/status (SigCgt)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            mask = next(int(line.split()[1], 16) for line in f if line.startswith("SigCgt:"))
    except (OSError, StopIteration):
        return False
    return bool(mask & (1 << (signal.SIGTERM - 1)))


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc")
def test_interrupt_of_a_slice_solve_is_one_line(tmp_path):
    """SIGINT as soon as `main` has its handlers (during the lazy imports or the
    solves): one line and 130, whatever the load. Before that moment the signal
    meets Python's own start-up (measured: a signal before the handlers are in place), not the CLI."""
    proc = subprocess.Popen(CLI + ["compare", "--x0", "0", "0.375", "1", "0", "--xf", "10",
                                   "0.375", "1", "0", "--corridor", "0.125", "0.625",
                                   "--obstacle", "5", "0.30", "0.15", "--figure",
                                   str(tmp_path / "c.png")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert _wait_until(proc, lambda: _handlers_installed(proc.pid))
    os.kill(proc.pid, signal.SIGINT)
    rc, err = _finish(proc)
    assert rc == 130 and "Traceback" not in err
    assert err.strip().startswith("pontryagin-cov") and "interrupted by SIGINT" in err
    assert len(err.strip().splitlines()) == 1
    assert not os.path.exists(tmp_path / "c.png") or \
        (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"


def _swallow_a_real_sigint(propagate=False):
    """Send this process a real SIGINT where a C extension is initialised under a
    library's ``except ImportError`` (an optional import): the handler's
    KeyboardInterrupt comes out of the initialisation as an ImportError, which
    the library swallows (``propagate=False``) or lets through (numpy re-raises
    it: "PyCapsule_Import could not import module 'datetime'")."""
    try:
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)  # the handler raises here, at once
            raise AssertionError("the SIGINT never arrived")
        except KeyboardInterrupt as exc:
            raise ImportError("initialization failed") from exc
    except ImportError:
        if propagate:
            raise


def test_a_swallowed_sigint_still_ends_the_run_as_interrupted(monkeypatch, capsys):
    """Before: the slice was solved and the run ended with 0. Now the signal
    recorded by the handler ends it with 130 and its one line."""
    from pontryagin_cov import cli
    from pontryagin_cov.ocp import indirect

    solve = indirect.solve_indirect

    def swallowing_solve(*args, **kwargs):
        _swallow_a_real_sigint()
        return solve(*args, **kwargs)

    monkeypatch.setattr(indirect, "solve_indirect", swallowing_solve)
    before = signal.getsignal(signal.SIGINT)
    code = cli.main(["slice", "--x0", "0", "0", "0", "0", "--xf", "10", "0", "0", "0"])
    out, err = capsys.readouterr()
    assert code == 130
    assert err == "pontryagin-cov slice: interrupted by SIGINT while solving\n"
    assert signal.getsignal(signal.SIGINT) is before  # restored


def test_a_sigint_swallowed_before_solving_stops_at_the_next_stage(tmp_path, monkeypatch,
                                                                   capsys):
    """Swallowed while the plan's inputs are read: the run stops when it enters
    the solving stage (a checkpoint), before any solve, and writes nothing."""
    from pontryagin_cov import cli
    from pontryagin_cov.coverage import planner

    inputs = cli._plan_inputs

    def swallowing_inputs(args):
        _swallow_a_real_sigint()
        return inputs(args)

    planned = []

    def no_plan(*args, **kwargs):
        planned.append(args)
        raise AssertionError("planned after the SIGINT")

    monkeypatch.setattr(cli, "_plan_inputs", swallowing_inputs)
    monkeypatch.setattr(planner, "plan_coverage", no_plan)
    out = tmp_path / "out"
    code = cli.main(SMALL + ["--out", str(out)])
    err = capsys.readouterr().err
    assert planned == []
    assert code == 130
    assert err == (f"pontryagin-cov plan: interrupted by SIGINT while solving; nothing "
                   f"written, {str(out)!r} is as it was\n")
    assert not out.exists() or os.listdir(out) == []


def test_a_sigint_in_an_import_while_parsing_is_one_line(monkeypatch, capsys):
    """numpy's case: the ImportError comes out of the parser's lazy import (it was
    a traceback and exit 1); the recorded signal makes it an interrupt."""
    from pontryagin_cov import cli

    add_plan = cli.COMMANDS["plan"][0]

    def importing_adder(sub):
        _swallow_a_real_sigint(propagate=True)
        add_plan(sub)

    monkeypatch.setitem(cli.COMMANDS, "plan", (importing_adder, cli.COMMANDS["plan"][1]))
    assert cli.main(["derive"]) == 130
    assert capsys.readouterr().err == "pontryagin-cov: interrupted by SIGINT before solving\n"


def test_a_signal_turned_into_an_import_error_is_still_an_interrupt(monkeypatch, capsys):
    # A SIGINT that lands inside a C extension's module initialisation comes
    # out as ``ImportError: initialization failed`` (seen under load); the
    # handler has recorded the signal, so the run ends as interrupted (130),
    # not as an internal error (4).
    import argparse

    from pontryagin_cov import cli

    signals = iter(["SIGINT", "SIGTERM"])

    def command(args):
        cli._RECEIVED.append(next(signals))
        raise ImportError("initialization failed")

    monkeypatch.setitem(cli.COMMANDS, "derive", (cli.COMMANDS["derive"][0], command))
    monkeypatch.setattr(cli, "_RECEIVED", [])
    code = cli._run(argparse.Namespace(command="derive", where="before solving"))
    err = capsys.readouterr().err
    assert code == 130
    assert err == "pontryagin-cov derive: interrupted by SIGINT before solving\n"
    code = cli._run(argparse.Namespace(command="derive", where="while solving"))
    assert code == 143
    assert capsys.readouterr().err == "pontryagin-cov derive: interrupted by SIGTERM while solving\n"


def test_an_import_error_without_a_signal_stays_an_internal_error(monkeypatch, capsys):
    import argparse

    from pontryagin_cov import cli

    def command(args):
        raise ImportError("initialization failed")

    monkeypatch.setitem(cli.COMMANDS, "derive", (cli.COMMANDS["derive"][0], command))
    monkeypatch.setattr(cli, "_RECEIVED", [])
    assert cli._run(argparse.Namespace(command="derive", where="before solving")) == 4
    assert "internal error: ImportError" in capsys.readouterr().err
