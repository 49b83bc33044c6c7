"""The same inputs give byte-identical plan.json and metrics.csv; timings live in timings.json."""

import json

from pontryagin_cov.cli import main


def test_two_runs_write_identical_plan_and_metrics(tmp_path, capsys):
    args = ["plan", "--n-obstacles", "2", "--seed", "3", "--radius", "1.0", "--w", "0.4"]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    assert main(args + ["--out", str(tmp_path / "b")]) == 0
    capsys.readouterr()
    for name in ("plan.json", "metrics.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    text = (tmp_path / "a" / "plan.json").read_text()
    assert "solve_time" not in text and "wall_time" not in text
    assert "solve_time" not in (tmp_path / "a" / "metrics.csv").read_text()
    plan = json.loads(text)
    assert plan["partial"] is None and plan["counts"]["slices"] == 5
    timings = json.loads((tmp_path / "a" / "timings.json").read_text())
    assert [s["index"] for s in timings["slices"]] == list(range(5))
    assert 0 < timings["solve_time"] <= timings["wall_time"]
    assert all(s["solve_time"] > 0 for s in timings["slices"])
