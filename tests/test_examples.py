"""The example scripts run, and what they compute is checked against closed forms.

Each example writes into one folder, ``$PONTRYAGIN_COV_EXAMPLE_OUT`` or else
``<example>-output`` in the current directory, and nothing else: every test
runs it from an empty directory and checks what appeared there.
"""

import os
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import no_package_warning

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
T_SWEEP = 5.877484899694811  # argmin_T 0.5 T + 0.5 * 12 (10 - T)^2 / T^3 (tests/test_indirect.py)
J_SWEEP = 0.5 * T_SWEEP + 0.5 * 12 * (10 - T_SWEEP) ** 2 / T_SWEEP**3


def _listing(folder):
    """Every file and folder under `folder`, relative to it."""
    return sorted(os.path.relpath(os.path.join(d, n), folder)
                  for d, dirs, files in os.walk(folder) for n in dirs + files)


def run_example(name, tmp_path, monkeypatch, argv=None, default_out=False):
    """Run examples/`name` from the empty folder ``tmp_path/cwd`` with
    ``PONTRYAGIN_COV_EXAMPLES=small``; its namespace and folder.

    The example writes into ``tmp_path/out`` (``$PONTRYAGIN_COV_EXAMPLE_OUT``),
    or with `default_out` into its default ``<name>-output`` in the cwd; either
    way nothing else appears in the cwd or in `tmp_path`.
    """
    cwd, out = tmp_path / "cwd", tmp_path / "out"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    if default_out:
        monkeypatch.delenv("PONTRYAGIN_COV_EXAMPLE_OUT", raising=False)
        out = cwd / f"{Path(name).stem}-output"
    else:
        monkeypatch.setenv("PONTRYAGIN_COV_EXAMPLE_OUT", str(out))
    monkeypatch.setenv("PONTRYAGIN_COV_EXAMPLES", "small")  # read by the slices and the study
    monkeypatch.setattr(sys, "argv", [name] + list(argv or []))
    before = _listing(cwd)
    with no_package_warning():
        ns = runpy.run_path(str(EXAMPLES / name), run_name="__main__")
    # nothing outside the example's folder: the cwd holds at most that folder
    assert before == []
    outside = [p for p in _listing(cwd) if not (cwd / p).resolve().is_relative_to(out)]
    assert outside == [], f"{name} wrote {outside} outside {out}"
    assert sorted(os.listdir(tmp_path)) == (["cwd"] if default_out else ["cwd", "out"])
    assert _listing(out), f"{name} wrote nothing into {out}"
    return ns, out


def test_plan_report_field(tmp_path, monkeypatch):
    ns, out = run_example("plan_report_field.py", tmp_path, monkeypatch)
    plan, free = ns["plan"], ns["free"]
    assert len(plan.slices) == 40 and all(r.success for r in plan.slices)
    # a constrained optimum costs at least the free one; no path penetrates
    assert all(r.cost >= J_SWEEP * (1 - 1e-12) for r in plan.slices)
    assert sum(r.cost == pytest.approx(J_SWEEP, rel=1e-9) for r in plan.slices) >= 20
    assert plan.metrics.max_penetration <= 1e-9
    assert free.metrics.time == pytest.approx(50 * T_SWEEP, rel=1e-9)
    assert free.metrics.coverage_fraction == pytest.approx(1.0, abs=1e-9)
    assert (out / "plan.json").exists() and (out / "coverage.png").exists()


def test_weight_study_is_monotone(tmp_path, monkeypatch):
    """Every slice trades time for energy along its Pareto front, so as w grows
    the total time falls and the total energy rises (strictly: the free sweeps
    alone are strict)."""
    ns, out = run_example("weight_study.py", tmp_path, monkeypatch, argv=["3"])
    rows = ns["rows"]
    assert list(rows[:, 0]) == [0.1, 0.5, 0.9]
    assert np.all(rows[:, 4] == rows[:, 5])  # every slice solved
    assert np.all(np.diff(rows[:, 1]) < 0) and np.all(np.diff(rows[:, 2]) > 0)
    # at w = 0.5 the plan costs at least 40 free sweeps (a constrained optimum
    # never costs less than the free one)
    cost = 0.5 * rows[1, 1] + 0.5 * rows[1, 2]
    assert cost >= 40 * J_SWEEP * (1 - 1e-12)
    assert (out / "weight_study.png").exists()


def test_bryson_denham_reproduces_the_book(tmp_path, monkeypatch):
    """Three bounds, one in each regime: J = 2, the touch branch, 4 / (9 a)."""
    ns, out = run_example("bryson_denham.py", tmp_path, monkeypatch, argv=["3"])
    results = ns["results"]
    assert list(results) == [0.3, 0.175, 0.05]
    J = {a: (r.cost - 0.5) / (2 * 0.5) for a, r in results.items()}
    assert J[0.3] == pytest.approx(2.0, abs=1e-8)  # free: x = t - t^2
    from pontryagin_cov.teaching_bryson_denham import solution  # the touch branch, by SymPy

    assert J[0.175] == pytest.approx(solution(0.175, [0.0])["J"], abs=1e-8)
    assert J[0.05] == pytest.approx(4 / (9 * 0.05), abs=1e-8)  # boundary arc
    touches = {a: [arc.t_start for arc in r.arcs if arc.kind == "touch"]
               for a, r in results.items()}
    assert touches[0.3] == [] and touches[0.175] == pytest.approx([0.5], abs=1e-6)
    assert touches[0.05] == pytest.approx([0.15, 0.85], abs=1e-6)
    for a, r in results.items():
        assert np.max(r.x[1]) <= a + 1e-9
    assert (out / "bryson_denham.png").exists()


def test_free_slice_meets_its_closed_form(tmp_path, monkeypatch):
    # the one example run with its default folder: free_slice-output in the cwd
    ns, out = run_example("free_slice.py", tmp_path, monkeypatch, default_out=True)
    assert out.name == "free_slice-output"
    rows = ns["rows"]  # w, tf, T (closed form), J, J (closed form), max |dx1|, max |du1|, max |H|
    assert list(rows[:, 0]) == [0.2, 0.5, 0.8]
    assert rows[:, 1] == pytest.approx(rows[:, 2], rel=1e-10)
    assert rows[:, 3] == pytest.approx(rows[:, 4], rel=1e-12)
    assert rows[1, 2] == pytest.approx(T_SWEEP, rel=1e-12) and rows[1, 4] == pytest.approx(J_SWEEP)
    assert max(rows[:, 5]) < 1e-10 and max(rows[:, 6]) < 1e-9 and max(rows[:, 7]) < 1e-10
    assert (out / "free_slice.png").exists()


def test_obstacle_slice_indirect_and_direct_agree(tmp_path, monkeypatch):
    ns, out = run_example("obstacle_slice.py", tmp_path, monkeypatch)
    ind, dct, check, (touch,) = ns["ind"], ns["dct"], ns["check"], ns["touch"]
    assert ind.cost == pytest.approx(3.44362847, abs=5e-9)  # README, tests/test_indirect.py
    assert touch.t_start == pytest.approx(ind.tf / 2, abs=1e-9)  # the disc is centred at x1 = 5
    assert touch.multiplier == pytest.approx(0.07082, abs=1e-5)
    assert check.agree and dct.cost == pytest.approx(ind.cost, rel=1e-9)
    assert ns["nu_direct"] == pytest.approx(touch.multiplier, rel=1e-4)
    assert (out / "obstacle_slice.png").exists()


def test_small_study_trades_time_for_energy_on_every_field(tmp_path, monkeypatch):
    ns, out = run_example("small_study.py", tmp_path, monkeypatch)
    res = ns["res"]
    assert res.counts == {"solved": 6, "infeasible": 0, "failed": 0, "error": 0}
    assert np.all(np.diff(ns["time_of"], axis=1) < 0) and np.all(np.diff(ns["energy_of"], axis=1) > 0)
    assert ns["area_change"] < 1e-3
    # four sweeps of length 4 each: a constrained plan never costs less than the free one
    for r in res.runs:
        T = min(x.real for x in np.roots([r["w"], 0, -12 * (1 - r["w"]), 48 * (1 - r["w"]) * 4,
                                         -36 * (1 - r["w"]) * 16])
                if abs(x.imag) < 1e-9 and 0 < x.real < 4)
        J = r["w"] * T + (1 - r["w"]) * 12 * (4 - T) ** 2 / T**3
        assert r["cost"] >= 4 * J * (1 - 1e-12)
    assert (out / "study.png").exists()


def test_moving_disc_indirect_and_direct_agree(tmp_path, monkeypatch):
    """A disc crossing the sweep: one touch, H jumps by -nu dg/dt there and is 0 at tf; a
    cold direct solve finds the same J, touch and nu, every node clear of the disc where
    it is at that node's time (checked here, apart from the package's verdict)."""
    ns, out = run_example("moving_disc.py", tmp_path, monkeypatch)
    ind, dct, touch = ns["ind"], ns["dct"], ns["touch"]
    assert ind.success and ind.method == "indirect" and dct.success
    assert touch.t_start == pytest.approx(2.9554737, abs=1e-6)  # derivations/07_moving_disc.md
    assert touch.multiplier == pytest.approx(0.124318, abs=1e-6)
    # the jump of H: nu times grad g . v_disc, grad g = (p - c(t1)) / rho, v_disc = (0, -0.2)
    left = ns["left"]
    grad = (left[:2] - np.array([5.0, 0.95 - 0.2 * touch.t_start])) / 0.15
    assert ns["H_jump"] == pytest.approx(touch.multiplier * grad @ np.array([0.0, -0.2]), abs=1e-8)
    assert dct.cost == pytest.approx(ind.cost, rel=1e-6)
    assert dct.breaks[0] == pytest.approx(touch.t_start, abs=1e-5)
    assert ns["nu_direct"] == pytest.approx(touch.multiplier, rel=1e-4)
    cx, cy = 5.0, 0.95 - 0.2 * dct.t_nodes
    assert np.min(np.hypot(dct.x_nodes[0] - cx, dct.x_nodes[1] - cy)) >= 0.15 - 1e-9
    assert (out / "moving_disc.png").exists()
