"""Slices of a field, Algorithm 1 and `plan_coverage`, against closed forms."""

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pontryagin_cov.coverage.field import Field, random_obstacles
from pontryagin_cov.coverage.planner import plan_coverage
from pontryagin_cov.coverage.solves import _MappedGuess
from pontryagin_cov.coverage.sweeps import make_slices
from pontryagin_cov.exceptions import INFEASIBLE, PLAN_SLICE_INFEASIBLE
from pontryagin_cov.ocp.problem import Circle
from pontryagin_cov.ocp.results import MESSAGE_LIMIT
from conftest import no_package_warning


def free_sweep_time(L, v, w):
    """Optimal tf of a straight sweep of length L with speed v at both ends.

    J(T) = w T + (1 - w) 12 (L - v T)^2 / T^3 (the lateral axis is at rest);
    dJ/dT = w - (1 - w) 12 (L - v T)(3 L - v T) / T^4 = 0 on (0, L / v).
    """
    dJ = lambda T: w - (1 - w) * 12 * (L - v * T) * (3 * L - v * T) / T**4
    return brentq(dJ, 1e-3 * L / max(v, 1e-3), L / v if v else 100 * L, xtol=1e-14, rtol=1e-15)


def rotation(deg):
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


@pytest.mark.parametrize("r, n", [(0.1, 50), (0.125, 40), (0.25, 20)])
def test_sweep_counts_of_the_original_experiment(r, n):
    slices, msa = make_slices(Field.rectangle(10, 10), r)
    assert len(slices) == n
    assert msa.theta == 0.0
    assert [s.offset for s in slices] == pytest.approx(r + 2 * r * np.arange(n), abs=1e-12)


def test_slices_of_a_rotated_rectangle():
    R = rotation(30.0)
    field = Field((R @ np.array([[0, 10, 10, 0], [0, 0, 2, 2]], dtype=float)).T)
    slices, msa = make_slices(field, 0.25)
    assert msa.theta_deg == pytest.approx(30.0, abs=1e-9)
    assert len(slices) == 4
    for k, sl in enumerate(slices):
        b = 0.25 + 0.5 * k
        ends = [R @ [0.0, b], R @ [10.0, b]]
        start, end = ends if k % 2 == 0 else ends[::-1]
        assert sl.start == pytest.approx(start, abs=1e-12)
        assert sl.end == pytest.approx(end, abs=1e-12)
        assert sl.length == pytest.approx(10.0, rel=1e-12)
        assert sl.problem.x0 == pytest.approx([0, 0, 1, 0], abs=1e-12)
        assert sl.problem.xf == pytest.approx([10, 0, 1, 0], abs=1e-12)
        # x1 of the slice frame points along the direction of travel.
        assert sl.frame.to_field([[10.0], [0.0]])[:, 0] == pytest.approx(end, abs=1e-12)
    # Corridors +-2r clipped to the field, in each slice's own x2.
    assert slices[0].corridor == pytest.approx((-0.25, 0.5))
    assert slices[1].corridor == pytest.approx((-0.5, 0.5))
    assert slices[3].corridor == pytest.approx((-0.25, 0.5))  # reversed: x2 points down


def test_slices_of_a_hexagon():
    ang = np.radians(np.arange(0, 360, 60))
    field = Field(np.c_[np.cos(ang), np.sin(ang)])
    r = math.sqrt(3) / 8
    slices, msa = make_slices(field, r, boundary_speed=0.0)
    assert np.degrees(msa.ties) == pytest.approx([0, 60, 120], abs=1e-9)
    assert len(slices) == 4
    for k, sl in enumerate(slices):
        y = -math.sqrt(3) / 2 + r + 2 * r * k
        half = 1 - abs(y) / math.sqrt(3)  # chord of the hexagon at height y
        assert sl.offset == pytest.approx(y, abs=1e-12)
        assert sl.length == pytest.approx(2 * half, rel=1e-12)
        assert sorted([sl.start[0], sl.end[0]]) == pytest.approx([-half, half], abs=1e-12)
        assert sl.problem.x0[2] == 0.0 and sl.problem.xf[2] == 0.0  # rest to rest


def test_report_preset_corridor_and_direction():
    slices, _ = make_slices(Field.rectangle(10, 10), 0.125, preset="report")
    assert all(s.forward for s in slices)
    assert slices[5].corridor == pytest.approx((-0.25 + 0.01, 0.25))
    assert slices[0].corridor == pytest.approx((-0.125, 0.25))  # clipped to the field
    assert slices[39].corridor == pytest.approx((-0.24, 0.125))


def test_obstacles_assigned_to_the_corridors_they_reach():
    ob = Circle(5.0, 1.0, 0.2)  # y in [0.8, 1.2]
    slices, _ = make_slices(Field.rectangle(10, 10), 0.125, [ob])
    # Corridors of sweep k: [0.125 + 0.25 k - 0.25, 0.125 + 0.25 k + 0.25].
    reached = [s.index for s in slices if s.obstacle_ids]
    assert reached == [2, 3, 4, 5]
    loc = slices[3].problem.obstacles[0]  # reversed sweep at y = 0.875
    assert (loc.x, loc.y, loc.r) == pytest.approx((5.0, -0.125, 0.2))


def test_blocking_obstacles_are_reported_and_the_plan_goes_on():
    field = Field.rectangle(10, 1.0)
    # Sweep 1 (y = 0.375) has the corridor [0.125, 0.625]: the first disc spans it.
    # Two touching discs at x = 7 span sweep 2's corridor [0.375, 0.875] together.
    obs = [Circle(3.0, 0.375, 0.3), Circle(7.0, 0.5, 0.13), Circle(7.0, 0.76, 0.13)]
    slices, _ = make_slices(field, 0.125, obs)
    assert slices[1].infeasible is not None and slices[1].blocking == (0,)
    assert "slice 1" in slices[1].infeasible and "obstacle 0" in slices[1].infeasible
    assert slices[2].blocking == (1, 2)
    assert slices[0].infeasible is None and slices[3].infeasible is None
    with no_package_warning():
        plan = plan_coverage(field, 0.125, obs, mode="report")
    assert len(plan.slices) == 4
    assert [r.status == INFEASIBLE for r in plan.slices] == [False, True, True, False]
    assert plan.n_infeasible == 2 and plan.n_solved == 2
    assert plan.status == PLAN_SLICE_INFEASIBLE == 2 and plan.success
    assert plan.slices[1].blocking == (0,)
    # The complete mode re-states both walled-off sweeps with a +-4r corridor
    # clipped to the field (complete.reopen_blocked): the discs leave a passage there.
    # (Not solved here: those wide detours take the exact solver ~30 s each.)
    from pontryagin_cov.coverage.complete import reopen_blocked
    from pontryagin_cov.coverage.problem import CoverageProblem

    reopened = reopen_blocked(slices, CoverageProblem(field, 0.125, obs, w=0.5))
    assert [sl.problem is not None for sl in reopened] == [True] * 4
    assert "obstacle 0" in reopened[1].reopened and "obstacle 1" in reopened[2].reopened
    assert reopened[1].corridor == pytest.approx((-0.5, 0.375), abs=1e-12)
    assert reopened[2].corridor == pytest.approx((-0.5, 0.375), abs=1e-12)
    assert reopened[0] is slices[0] and reopened[3] is slices[3]


def test_mapped_warm_start_reproduces_the_mirrored_free_solution():
    # Consecutive free sweeps are mirror images: the previous solution mapped into
    # the next frame (shift by 2r, reversal of time) is exactly the next solution.
    plan = plan_coverage(Field.rectangle(10, 1.0), 0.125, warm_start="analytic")
    a, b = plan.slices[0], plan.slices[1]
    g = _MappedGuess(a, plan.geometry[0], plan.geometry[1])
    t = np.linspace(0, b.tf, 31)
    assert g.tf == pytest.approx(b.tf, rel=1e-12)
    assert g.sol(t) == pytest.approx(b.sol(t), abs=1e-9)


def test_report_obstacle_free_run_total_time():
    """Case 1: r = 0.1, w = 0.5, 50 sweeps, speed 1 at both ends (report preset)."""
    plan = plan_coverage(Field.rectangle(10, 10), 0.1, w=0.5, preset="report")
    T = free_sweep_time(10.0, 1.0, 0.5)
    assert T == pytest.approx(5.877484899694811, rel=1e-12)
    assert plan.success and plan.n_solved == 50
    assert [r.tf for r in plan.slices] == pytest.approx([T] * 50, rel=1e-9)
    m = plan.metrics
    assert m.time == pytest.approx(50 * T, rel=1e-9)  # 293.874...
    assert m.time == pytest.approx(293.26, rel=5e-3)  # the report's figure
    J = 0.5 * T + 0.5 * 12 * (10 - T) ** 2 / T**3
    assert m.cost == pytest.approx(50 * J, rel=1e-9)
    assert m.energy == pytest.approx(50 * 12 * (10 - T) ** 2 / T**3, rel=1e-9)
    assert m.coverage_fraction == pytest.approx(1.0, abs=1e-6)
    assert m.area_covered == pytest.approx(100.0, abs=1e-4)
    assert m.overlap == pytest.approx(0.0, abs=1e-6)
    assert m.path_length == pytest.approx(500.0, rel=1e-9)
    assert m.path_ratio == pytest.approx(1.0, rel=1e-9)
    assert m.n_turns == 49


def test_ten_obstacle_plan_every_slice_solved_or_infeasible(tmp_path):
    obs = random_obstacles(Field.rectangle(10, 10), 10, seed=0)
    plan = plan_coverage(Field.rectangle(10, 10), 0.125, obs, w=0.5)
    T = free_sweep_time(10.0, 1.0, 0.5)
    J = 0.5 * T + 0.5 * 12 * (10 - T) ** 2 / T**3
    assert len(plan.slices) == 40
    for res in plan.slices:
        assert res.success or res.status == INFEASIBLE, res.message
        if res.success:
            assert res.max_violation <= 1e-4
            # Constraints can only make a slice dearer than the free sweep.
            assert res.cost >= J * (1 - 1e-9)
    m = plan.metrics
    assert m.max_penetration <= 1e-4
    assert plan.field_exit <= 1e-4
    assert m.n_turns == 39
    assert m.path_ratio >= 1.0
    # Totals are the sums over the slices.
    ok = [r for r in plan.slices if r.success]
    assert m.time == pytest.approx(sum(r.tf for r in ok), rel=1e-12)
    assert m.energy == pytest.approx(sum(r.energy for r in ok), rel=1e-12)
    # plan.json: the inputs, the totals, and every slice with its samples.
    path = plan.to_json(tmp_path / "plan.json")
    data = json.loads(open(path).read())
    assert set(data["totals"]) >= {"time", "energy", "cost", "area_covered",
                                   "coverage_fraction", "overlap", "path_length"}
    # the totals include the turns, the sweep-only figures beside them
    assert data["totals"]["sweep_time"] == pytest.approx(m.time, rel=1e-12)
    assert data["totals"]["time"] == pytest.approx(m.time + plan.turn_totals["time"], rel=1e-12)
    assert data["totals"]["cost"] == pytest.approx(m.cost + plan.turn_totals["cost"], rel=1e-12)
    assert data["inputs"]["radius"] == 0.125 and len(data["inputs"]["obstacles"]) == 10
    assert len(data["slices"]) == 40
    s0 = data["slices"][0]
    assert s0["tf"] == pytest.approx(plan.slices[0].tf)
    assert np.array(s0["trajectory"]["x"]).shape == (4, 101)
    assert s0["trajectory"]["x"][0][-1] == pytest.approx(10.0, abs=1e-9)
    # each slice's message is one sentence, its stages' log is "attempts" (issue 24)
    for entry, res in zip(data["slices"], plan.slices):
        assert entry["attempts"] == [list(a) for a in res.attempts]
        assert len(entry["message"]) <= MESSAGE_LIMIT
        if res.success:
            assert entry["attempts"][-1][1] == f"verified: {res.message}"
        else:  # infeasible: found before solving
            assert entry["attempts"] == [["passage check", res.message]]


def test_figures_written(tmp_path):
    plan = plan_coverage(Field.rectangle(4, 4), 1.0)
    files = plan.plot(tmp_path, formats=("png", "svg"))
    assert len(files) == 8
    for f in files:
        head = open(f, "rb").read(8)
        assert head == b"\x89PNG\r\n\x1a\n" if f.endswith(".png") else head.startswith(b"<?xml")
    with pytest.raises(ValueError, match="`formats`"):
        plan.plot(tmp_path, formats=("gif",))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"radius": 0.0}, "`radius`"),
        ({"radius": 20.0}, "`radius`"),
        ({"preset": "paper"}, "`preset`"),
        ({"method": "shooting"}, "`method`"),
        ({"boundary_speed": -1.0}, "`boundary_speed`"),
        ({"warm_start": "yes"}, "`warm_start`"),
        ({"w": 1.0}, "`w`"),
        ({"obstacles": [(12, 5, 0.1)]}, r"`obstacles\[0\]`"),
    ],
)
def test_bad_arguments_name_themselves(kwargs, match):
    args = {"field": Field.rectangle(10, 10), "radius": 0.5}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        plan_coverage(**args)


def test_cli_plan_writes_results_and_refuses_to_overwrite(tmp_path, capsys):
    from pontryagin_cov.cli import main

    out = tmp_path / "out"
    args = ["plan", "--n-obstacles", "0", "--radius", "2.5", "--out", str(out)]
    assert main(args) == 0
    data = json.loads((out / "plan.json").read_text())
    T = free_sweep_time(10.0, 1.0, 0.5)
    assert data["totals"]["sweep_time"] == pytest.approx(2 * T, rel=1e-9)
    assert data["totals"]["time"] == pytest.approx(2 * T + data["turn_totals"]["time"],
                                                   rel=1e-12)
    assert data["totals"]["coverage_fraction"] == pytest.approx(1.0, abs=1e-6)
    assert data["counts"] == {"slices": 2, "solved": 2, "failed": 0, "infeasible": 0,
                              "turns": 1}
    rows = (out / "metrics.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("slice,status,tf")
    assert (out / "coverage.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    assert main(args) == 2
    assert "--force" in capsys.readouterr().err
    assert main(args + ["--force", "--no-cross-check", "--format", "svg"]) == 0
    assert (out / "coverage.svg").exists()


def test_optimal_turns_closed_form():
    """A back-and-forth turn from speed +1 to -1 along x1 with a lateral step
    2r = 0.25: per axis E = 4 / T (x1) and 12 * 0.25^2 / T^3 (x2), so
    dJ/dT = 0 is T^4 - 4 T^2 - 2.25 = 0 at w = 1/2: T = 3 / sqrt(2)."""
    from pontryagin_cov.coverage.field import Field
    from pontryagin_cov.coverage.planner import plan_coverage

    with no_package_warning():
        plan = plan_coverage(Field.rectangle(10, 1.0), 0.125, w=0.5, turns="optimal",
                             headland=math.inf, cross_check=False)
    assert len(plan.turns) == len(plan.slices) - 1 == 3
    T = 3 / np.sqrt(2)
    J = 0.5 * T + 0.5 * (4 / T + 0.75 / T**3)
    for res in plan.turns:
        assert res.success
        assert res.tf == pytest.approx(T, rel=1e-10)
        assert res.cost == pytest.approx(J, rel=1e-10)
    assert plan.turn_totals["time"] == pytest.approx(3 * T, rel=1e-10)
    # The turn path leaves the field beyond its edge (a headland turn) and
    # joins the two sweeps.
    c = plan.connectors[0]
    assert c[0].max() > 10.0
    np.testing.assert_allclose(c[:, 0], plan.geometry[0].end, atol=1e-12)
    np.testing.assert_allclose(c[:, -1], plan.geometry[1].start, atol=1e-9)


def test_turns_argument_is_validated():
    from pontryagin_cov.coverage.field import Field
    from pontryagin_cov.coverage.planner import plan_coverage

    with pytest.raises(ValueError, match="`turns`"):
        plan_coverage(Field.rectangle(4, 4), 1.0, turns="smooth")


def test_barely_overlapping_discs_block_the_corridor():
    """Two discs that overlap by 1e-5 wall off the corridor: an inscribed
    polygon of each would leave a false gap between them."""
    from pontryagin_cov.coverage.sweeps import _passage_exists

    th = math.radians(-90 + 0.703125 + 20 * 1.40625)
    a, r_b = (5, 0.06, 0.2), 0.12
    d = 0.2 + r_b - 1e-5
    b = (5 + d * math.cos(th), 0.06 + d * math.sin(th), r_b)
    assert math.hypot(a[0] - b[0], a[1] - b[1]) < a[2] + b[2]
    assert a[1] + a[2] >= 0.25 and b[1] - b[2] <= -0.25  # each reaches one edge
    assert not _passage_exists(10, (-0.25, 0.25), [a, b])


def test_cross_checked_plan_passes_the_previous_guess(monkeypatch):
    """With the cross-check on, a 'previous' warm start reaches the indirect solve,
    and each slice records the seed it really got (the planner once dropped the
    guess and still said warm_started=True)."""
    import pontryagin_cov.ocp.crosscheck as crosscheck

    seen = []
    real = crosscheck.solve_indirect

    def spy(problem, guess=None, **kw):
        seen.append(guess)
        return real(problem, guess=guess, **kw)

    monkeypatch.setattr(crosscheck, "solve_indirect", spy)
    plan = plan_coverage(Field.rectangle(10, 1.0), 0.125, cross_check=True,
                         warm_start="previous", solver_options={})
    assert len(plan.slices) == 4 and plan.success
    assert [r.warm_start for r in plan.slices] == ["analytic"] + ["previous"] * 3
    assert [r.warm_started for r in plan.slices] == [False, True, True, True]
    assert seen[0] is None  # slice 0: the closed form
    assert all(isinstance(g, _MappedGuess) for g in seen[1:])
    assert all(r.cross_check.agree and r.cross_check.mode == "warm" for r in plan.slices)
    assert plan.cross_check == "warm"


def test_default_plan_records_the_closed_form_seed():
    plan = plan_coverage(Field.rectangle(10, 1.0), 0.125)
    assert [r.warm_start for r in plan.slices] == ["analytic"] * 4
    assert not any(r.warm_started for r in plan.slices)


def test_failed_slice_makes_a_plan_warning_and_its_own_status():
    """A slice that fails (a penalty-only solve asked for an accuracy it cannot
    reach on its mesh: no clock decides it) is reported once, by the plan: a PlanWarning (the slice's own
    ConvergenceWarning is the planner's to silence) and the plan status
    PLAN_SLICE_FAILED, from the plan's own table."""
    import warnings

    from pontryagin_cov.exceptions import (PLAN_MESSAGES, PLAN_SLICE_FAILED, ConvergenceWarning,
                                           PlanWarning)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plan = plan_coverage(Field.rectangle(10, 0.25), 0.125, [Circle(5, 0.125, 0.05)],
                             solver_options={"formulation": "penalty", "penalty_tol": 1e-9,
                                             "max_nodes": 600, "time_budget": None})
    kinds = [type(w.message) for w in caught]
    assert PlanWarning in kinds and ConvergenceWarning not in kinds
    assert issubclass(PlanWarning, RuntimeWarning)
    assert plan.status == PLAN_SLICE_FAILED and not plan.success and plan.n_failed >= 1
    assert PLAN_MESSAGES[plan.status] == "some slice failed"


def _stages(events):
    """The stage names of ``on_stage`` events in order, repeats merged, with their last counts."""
    out = []
    for name, done, total in events:
        if out and out[-1][0] == name:
            out[-1] = (name, done, total)
        else:
            out.append((name, done, total))
    return out


def test_every_stage_reports_itself_in_order_and_nothing_is_printed(capsys):
    """A plan reports its stages to ``on_stage`` (the CLI's progress line), with their
    counts where they have them, and prints nothing itself; the report-mode plan of the
    price of completeness reports inside it, named so."""
    events = []
    with no_package_warning():
        plan_coverage(Field.rectangle(4.0, 1.0), 0.125, [Circle(2.0, 0.375, 0.05)],
                      compare=True, on_stage=lambda *e: events.append(e))
    assert capsys.readouterr() == ("", "")
    assert _stages(events) == [
        ("geometry", 4, 4), ("sweeps", 4, 4), ("turns", 3, 3), ("metrics", 0, None),
        ("repair", 1, 1), ("metrics", 0, None),  # one pass, then the metrics with it
        ("report plan: geometry", 4, 4), ("report plan: sweeps", 4, 4),
        ("report plan: turns", 3, 3), ("report plan: metrics", 0, None)]
    assert [e[1:] for e in events if e[0] == "sweeps"] == [(k, 4) for k in range(5)]


def test_a_plan_by_cells_reports_its_decomposition_cells_and_transfers():
    events = []
    U = [(0, 0), (6, 0), (6, 6), (4, 6), (4, 2), (2, 2), (2, 6), (0, 6)]
    with no_package_warning():
        plan = plan_coverage(Field(U), 0.5, on_stage=lambda *e: events.append(e))
    assert len(plan.layout.cells) == 3 and len(plan.transfers) == 2
    assert _stages(events) == [
        ("decomposition", 1, 1), ("coverable area", 0, None), ("cell order", 0, None),
        ("cells", 3, 3), ("sweeps", 6, 6), ("transfers", 2, 2), ("turns", 3, 3),
        ("metrics", 0, None), ("repair", 0, None)]
    with pytest.raises(TypeError, match="`on_stage` must be callable or None, got int"):
        plan_coverage(Field(U), 0.5, on_stage=3)


def test_a_plan_prints_in_one_line():
    """repr(plan) names its status and counts (OptimizeResult's repr failed on the
    plan's empty dicts)."""
    plan = plan_coverage(Field.rectangle(4, 4), 0.5, [])
    text = repr(plan)
    assert text == (f"CoveragePlan(status=0, mode='complete', slices={len(plan.slices)}, "
                    f"n_solved={plan.n_solved}, n_failed=0, "
                    f"coverage_fraction={plan.metrics.coverage_fraction:.6g})")
    assert plan.n_solved == len(plan.slices) == 4
