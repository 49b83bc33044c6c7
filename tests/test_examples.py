"""The example scripts run, and what they compute is checked against closed forms."""

import os
import runpy
import warnings
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
T_SWEEP = 5.877484899694811  # argmin_T 0.5 T + 0.5 * 12 (10 - T)^2 / T^3 (tests/test_indirect.py)
J_SWEEP = 0.5 * T_SWEEP + 0.5 * 12 * (10 - T_SWEEP) ** 2 / T_SWEEP**3


def test_plan_report_field(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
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
