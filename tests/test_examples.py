"""The example scripts run, and what they compute is checked against closed forms."""

import os
import runpy
from pathlib import Path

import pytest

from conftest import no_package_warning

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
T_SWEEP = 5.877484899694811  # argmin_T 0.5 T + 0.5 * 12 (10 - T)^2 / T^3 (tests/test_indirect.py)
J_SWEEP = 0.5 * T_SWEEP + 0.5 * 12 * (10 - T_SWEEP) ** 2 / T_SWEEP**3


def test_plan_report_field(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with no_package_warning():
        ns = runpy.run_path(str(EXAMPLES / "plan_report_field.py"), run_name="__main__")
    plan, free = ns["plan"], ns["free"]
    assert len(plan.slices) == 40 and all(r.success for r in plan.slices)
    # a constrained optimum costs at least the free one; no path penetrates
    assert all(r.cost >= J_SWEEP * (1 - 1e-12) for r in plan.slices)
    assert sum(r.cost == pytest.approx(J_SWEEP, rel=1e-9) for r in plan.slices) >= 20
    assert plan.metrics.max_penetration <= 1e-9
    assert free.metrics.time == pytest.approx(50 * T_SWEEP, rel=1e-9)
    assert free.metrics.coverage_fraction == pytest.approx(1.0, abs=1e-9)
    assert os.path.exists("plan-example-output/plan.json")


def test_weight_study_is_monotone(tmp_path, monkeypatch):
    """Every slice trades time for energy along its Pareto front, so as w grows
    the total time falls and the total energy rises (strictly: the free sweeps
    alone are strict)."""
    import sys

    import numpy as np

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["weight_study.py", "3"])
    with no_package_warning():
        ns = runpy.run_path(str(EXAMPLES / "weight_study.py"), run_name="__main__")
    rows = ns["rows"]
    assert list(rows[:, 0]) == [0.1, 0.5, 0.9]
    assert np.all(rows[:, 4] == rows[:, 5])  # every slice solved
    assert np.all(np.diff(rows[:, 1]) < 0) and np.all(np.diff(rows[:, 2]) > 0)
    # at w = 0.5 the plan costs at least 40 free sweeps (a constrained optimum
    # never costs less than the free one)
    cost = 0.5 * rows[1, 1] + 0.5 * rows[1, 2]
    assert cost >= 40 * J_SWEEP * (1 - 1e-12)
    assert (tmp_path / "weight_study.png").exists()


def test_bryson_denham_reproduces_the_book(tmp_path, monkeypatch):
    """Three bounds, one in each regime: J = 2, the touch branch, 4 / (9 a)."""
    import sys

    import numpy as np

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["bryson_denham.py", "3"])
    with no_package_warning():
        ns = runpy.run_path(str(EXAMPLES / "bryson_denham.py"), run_name="__main__")
    results = ns["results"]
    assert list(results) == [0.3, 0.175, 0.05]
    J = {a: (r.cost - 0.5) / (2 * 0.5) for a, r in results.items()}
    assert J[0.3] == pytest.approx(2.0, abs=1e-8)  # free: x = t - t^2
    from pontryagin_cov.ocp.bryson_denham import solution  # the touch branch, by SymPy

    assert J[0.175] == pytest.approx(solution(0.175, [0.0])["J"], abs=1e-8)
    assert J[0.05] == pytest.approx(4 / (9 * 0.05), abs=1e-8)  # boundary arc
    touches = {a: [arc.t_start for arc in r.arcs if arc.kind == "touch"]
               for a, r in results.items()}
    assert touches[0.3] == [] and touches[0.175] == pytest.approx([0.5], abs=1e-6)
    assert touches[0.05] == pytest.approx([0.15, 0.85], abs=1e-6)
    for a, r in results.items():
        assert np.max(r.x[1]) <= a + 1e-9
    assert os.path.exists("bryson_denham.png")
