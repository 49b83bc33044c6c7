"""The command line: slice, compare and derive, checked on their printed values."""

import json

import pytest

from pontryagin_cov.cli import main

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


def test_slice_bad_input_exit_code(capsys):
    assert main(["slice", *OBSTACLE_SLICE, "--w", "1.0"]) == 2
    assert "`w`" in capsys.readouterr().err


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
