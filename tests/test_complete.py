"""Complete mode (`pontryagin_cov.coverage.complete`) and the residue metrics."""

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.spatial import cKDTree
from shapely.geometry import box

from pontryagin_cov import Circle, Field, plan_coverage
from pontryagin_cov.coverage.complete import reference_state, sweep_segments
from pontryagin_cov.coverage.metrics import coverage_metrics
from pontryagin_cov.coverage.repair import MIN_REPAIR_AREA, pass_lines
from pontryagin_cov.coverage.residue import residue_metrics
from pontryagin_cov.ocp.guess import FreeExtremal
from pontryagin_cov.ocp.problem import SliceProblem

R = 0.125
ONE_DISC = Circle(2.0, 0.375, 0.05)  # on the line of sweep 1 of the 4 x 1 field


def closed_form_T(L, w, v=1.0):
    """argmin_T  w T + (1 - w) 12 (L - v T)^2 / T^3 (one straight sweep at speed v)."""
    res = minimize_scalar(lambda T: w * T + (1 - w) * 12 * (L - v * T) ** 2 / T**3,
                          bracket=(1.0, 5.0, 20.0), tol=1e-12)
    return res.x


def raster_residue(plan, h=0.0025):
    """The uncovered free area counted on a grid of cell h, from the plan's paths
    (sweeps and repair tour) sampled densely in time (independent of shapely and
    of the metrics)."""
    pts = []
    repairs = plan.get("repairs")
    pieces = list(zip(plan.geometry, plan.slices)) + [
        (seg, seg.result) for seg in (repairs.segments if repairs is not None else [])]
    for sl, res in pieces:
        t = np.linspace(0.0, res.tf, 20001)
        pts.append(sl.frame.to_field(res.sol(t)[:2]).T)
    tree = cKDTree(np.vstack(pts))
    xmin, ymin = plan.field.vertices.min(axis=0)
    xmax, ymax = plan.field.vertices.max(axis=0)
    gx, gy = np.meshgrid(np.arange(xmin + h / 2, xmax, h), np.arange(ymin + h / 2, ymax, h))
    q = np.column_stack([gx.ravel(), gy.ravel()])
    free = np.ones(len(q), dtype=bool)
    for o in plan.obstacles:
        free &= np.hypot(q[:, 0] - o.x, q[:, 1] - o.y) > o.r
    d, _ = tree.query(q[free])
    return float(np.sum(d > R)) * h * h


def test_closed_form_T():
    assert closed_form_T(10.0, 0.5) == pytest.approx(5.8774849, abs=5e-8)


@pytest.mark.parametrize("mode", ["complete", "report"])
def test_obstacle_free_field_gives_the_closed_form_plan_in_both_modes(mode):
    plan = plan_coverage(Field.rectangle(10, 1.0), R, mode=mode)
    T = closed_form_T(10.0, 0.5)
    assert plan.mode == mode and plan.success and len(plan.slices) == 4
    for res in plan.slices:
        assert res.tf == pytest.approx(T, abs=1e-7)
        assert np.max(np.abs(res.x[1])) < 1e-12  # on its line
    assert plan.metrics.time == pytest.approx(4 * T, abs=4e-7)
    assert plan.metrics.residue_pieces == 0
    assert plan.metrics.residue_area < 1e-9


def test_the_repair_tour_says_the_floor_is_met_and_what_it_left_out():
    """Below the floor (99.34 % < 99.5 %) the one-disc field gets its pass; with a floor
    of 0.99 the sweeps meet it, and the pass is left out for the time budget (0 by
    default): the message says so plainly, not as a failure."""
    field = Field.rectangle(4.0, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan = plan_coverage(field, R, [ONE_DISC], repair_floor=0.99)
    rep = plan.repairs
    assert rep.success and rep.n_passes == 0 and rep.over_budget == 1 and not rep.segments
    assert rep.coverage == pytest.approx(plan.metrics.coverage_fraction, abs=1e-12)
    assert rep.coverage == pytest.approx(0.993355, abs=1e-6)
    assert rep.message == ("coverage floor 0.99 met (0.993355) with no repair pass; 1 further "
                           "pass left out: beyond the floor, over the repair time budget 0")


def test_one_disc_report_gap_and_complete_residue():
    field = Field.rectangle(4.0, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        report = plan_coverage(field, R, [ONE_DISC], mode="report")
        complete = plan_coverage(field, R, [ONE_DISC])
    assert complete.mode == "complete" and report.success and complete.success
    # The gap of the report's sweep that drifts over its whole length, counted
    # independently on a raster, is the metrics' residue.
    gap = raster_residue(report)
    assert gap == pytest.approx(0.10640, abs=1e-3)
    assert report.metrics.residue_area == pytest.approx(gap, abs=1e-3)
    assert report.metrics.residue_pieces == 1
    # The complete mode keeps the detour in its window; the strip it still opens
    # beside the disc (0.02653, a quarter of the gap, coverage 99.34 % < the floor
    # 99.5 %) is covered by one repair pass after the last sweep: nothing is left,
    # on the raster (no cell of 0.0025 uncovered) and in the metrics (below the
    # polygon-sliver bound MIN_REPAIR_AREA = 1e-6, and no piece).
    assert raster_residue(complete) == 0.0
    assert complete.metrics.residue_area < MIN_REPAIR_AREA
    assert complete.metrics.residue_pieces == 0
    assert complete.metrics.coverage_fraction == pytest.approx(1.0, abs=1e-9)
    rep = complete.repairs
    assert rep.success and rep.n_passes == 1 and rep.over_budget == 0
    assert rep.coverage == pytest.approx(complete.metrics.coverage_fraction, abs=1e-12)
    assert rep.message == "coverage floor 0.995 met (1) with 1 repair pass in 1 tour"
    assert [s.kind for s in rep.segments] == ["transfer", "pass"]
    assert all(s.result.method == "indirect" for s in rep.segments)
    # the pass runs along the strip above the disc (y = 0.45 .. 0.5) at its mid-line,
    # from x = 1.45 + sqrt(r^2 - 0.025^2) to 2.55 - sqrt(r^2 - 0.025^2) (the strip's
    # ends from the residue, to its polygon resolution)
    p = rep.segments[1]
    xy = p.frame.to_field(p.result.sol(np.linspace(0.0, p.result.tf, 2001))[:2])
    assert np.ptp(xy[1]) < 1e-9 and xy[1, 0] == pytest.approx(0.475, abs=2e-3)
    assert sorted([xy[0, 0], xy[0, -1]]) == pytest.approx(
        [1.45 + math.sqrt(R**2 - 0.025**2), 2.55 - math.sqrt(R**2 - 0.025**2)], abs=1e-2)
    # every repair segment stays out of the disc (dense check) and starts where the
    # route is: the tour's states are continuous from the last sweep on
    for seg in rep.segments:
        t = np.linspace(0.0, seg.result.tf, 200001)
        q = seg.frame.to_field(seg.result.sol(t)[:2])
        assert np.min(np.hypot(q[0] - ONE_DISC.x, q[1] - ONE_DISC.y) - ONE_DISC.r) > -1e-6
    tr = complete.trajectory()
    assert set(tr.kind) == {"sweep", "turn", "repair"}
    assert np.max(tr.jumps[-2:]) < 1e-9  # last sweep -> transfer -> pass
    assert tr.executable  # optimal turns, and the tour continues the route
    # the repair is counted: its time is in the total, the sweeps alone stay within 1 %
    assert complete.metrics.repair_time == pytest.approx(
        sum(s.result.tf for s in rep.segments), rel=1e-12)
    assert complete.metrics.time - complete.metrics.repair_time < 1.01 * report.metrics.time
    assert complete.metrics.time == pytest.approx(
        sum(r.tf for r in complete.slices) + complete.metrics.repair_time, rel=1e-12)
    tot = complete.totals()
    assert tot["sweep_time"] == pytest.approx(sum(r.tf for r in complete.slices), rel=1e-12)
    assert tot["time"] == pytest.approx(
        tot["sweep_time"] + tot["repair_time"] + tot["turn_time"], rel=1e-12)
    # Sweep 1 is exact on every segment, with the window's waypoints on the straight optimum.
    sweep = complete.slices[1]
    assert [s.method for s in sweep.segments] == ["indirect"] * 3
    assert len(sweep.windows) == 1 and sweep.n_widened == 0
    assert any(a.kind == "touch" for a in sweep.arcs)
    t = np.linspace(0.0, sweep.tf, 200001)
    xy = complete.geometry[1].frame.to_field(sweep.sol(t)[:2])
    assert np.min(np.hypot(xy[0] - ONE_DISC.x, xy[1] - ONE_DISC.y) - ONE_DISC.r) > -1e-6
    # Outside the window [2 - 0.05 - 0.5, 2 + 0.05 + 0.5] the sweep is straight.
    out = np.abs(xy[0] - 2.0) > 0.55 + 1e-9
    assert np.max(np.abs(xy[1, out] - 0.375)) < 1e-9


def test_price_of_completeness_against_the_report_plan():
    plan = plan_coverage(Field.rectangle(4.0, 1.0), R, [ONE_DISC], compare=True)
    price = plan.price_of_completeness
    assert plan.report_plan.mode == "report"
    assert price["time"]["complete"] == pytest.approx(plan.metrics.time, rel=1e-12)
    assert price["time"]["report"] == pytest.approx(plan.report_plan.metrics.time, rel=1e-12)
    assert price["time"]["ratio"] == pytest.approx(
        plan.metrics.time / plan.report_plan.metrics.time, rel=1e-12)
    assert set(price) >= {"time", "energy", "path_length", "overlap", "residue_area"}
    # plan.json carries the price without its wall times, which are in timings.json
    assert plan.to_dict()["price_of_completeness"] == {
        k: v for k, v in price.items() if k != "solve_time"}
    assert plan.timings()["price_of_completeness"]["solve_time"] == price["solve_time"]


def test_reference_state_and_segments():
    p = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, corridor=(-0.25, 0.25),
                     obstacles=[Circle(5.0, 0.05, 0.1)], x1_bounds=(0, 10))
    ext = FreeExtremal(p.x0, p.xf, 0.5)
    x = reference_state(p, 3.0)
    t = np.linspace(0, ext.tf, 100001)
    y = ext(t)
    k = np.argmin(np.abs(y[0] - 3.0))
    assert x[0] == 3.0 and x[1] == 0.0 and x[3] == 0.0
    assert x[2] == pytest.approx(y[2, k], abs=1e-4)
    segs = sweep_segments(p, {0: 0.5})
    assert [s.x0[0] for s, _ in segs] == [0.0, 4.4, 5.6]
    assert [w for _, w in segs] == [(), (0,), ()]
    assert segs[1][0].xf[0] == pytest.approx(5.6)


def test_mode_argument():
    with pytest.raises(ValueError, match="`mode`"):
        plan_coverage(Field.rectangle(4, 1.0), R, mode="full")
    assert plan_coverage(Field.rectangle(4, 1.0), R, preset="report").mode == "report"


def test_residue_metrics_of_hand_computed_shapes():
    m = residue_metrics(box(0, 0, 4, 1), box(0, 0, 1, 1).union(box(2, 0, 3, 1.5)))
    assert m["residue_area"] == pytest.approx(2.0, abs=1e-12)
    assert m["residue_pieces"] == 2 and m["residue_largest"] == pytest.approx(1.0, abs=1e-12)
    full = residue_metrics(box(0, 0, 1, 1), box(-1, -1, 2, 2))
    assert full["residue_area"] == 0.0 and full["residue_pieces"] == 0
    # Through coverage_metrics: a line at y = 0.25 over the whole 4 x 1 field covers
    # [0, 4] x [0, 0.5]; a line at y = 0.75 from x = -1 to x = 2 covers [0, 2] x [0.5, 1]
    # and the half disc of radius 0.25 beyond x = 2: the residue is one piece of
    # area 2 * 0.5 - pi 0.25^2 / 2 (the polygon half disc: 1.6e-4 relative).
    paths = [np.array([[-1.0, 5.0], [0.25, 0.25]]), np.array([[-1.0, 2.0], [0.75, 0.75]])]
    cm = coverage_metrics(Field.rectangle(4, 1), 0.25, paths)
    expect = 1.0 - math.pi * 0.25**2 / 2
    assert cm.residue_area == pytest.approx(expect, abs=2e-5)
    assert cm.residue_pieces == 1 and cm.residue_largest == pytest.approx(expect, abs=2e-5)
    assert cm.totals()["residue_area"] == cm.residue_area


def test_cli_modes(tmp_path, capsys):
    import json

    from pontryagin_cov.cli import main
    obs = tmp_path / "obs.json"
    obs.write_text(json.dumps([{"x": ONE_DISC.x, "y": ONE_DISC.y, "r": ONE_DISC.r}]))
    field = tmp_path / "field.json"
    field.write_text(json.dumps(Field.rectangle(4.0, 1.0).to_dict()))
    base = ["plan", "--field", str(field), "--obstacles", str(obs), "--no-cross-check"]
    assert main(base + ["--out", str(tmp_path / "c")]) == 0
    text = capsys.readouterr().out
    assert "mode               complete" in text and "price of completeness" in text
    data = json.loads((tmp_path / "c" / "plan.json").read_text())
    assert data["inputs"]["mode"] == "complete"
    price = data["price_of_completeness"]
    assert price["residue_area"]["complete"] < MIN_REPAIR_AREA
    assert data["repairs"]["n_passes"] == 1 and data["totals"]["repair_time"] > 0
    assert price["residue_area"]["report"] == pytest.approx(0.10640, abs=1e-3)
    assert data["totals"]["residue_pieces"] == 0
    assert (tmp_path / "c" / "modes.png").read_bytes()[:4] == b"\x89PNG"
    assert main(base + ["--mode", "report", "--out", str(tmp_path / "r")]) == 0
    text = capsys.readouterr().out
    assert "mode               report" in text and "price of completeness" not in text
    assert "residue            0.10" in text
    data = json.loads((tmp_path / "r" / "plan.json").read_text())
    assert data["inputs"]["mode"] == "report" and data["price_of_completeness"] is None


def test_far_side_sweep_closes_the_strip_the_2r_sweeps_leave():
    # 10 x 1.1 with r = 0.125: sweeps at 0.125, ..., 0.875 leave [1.0, 1.1]
    # unswept in the report's mode (area 10 x 0.1 = 1, less the round caps'
    # reach beyond the sweep ends: none, the caps stay within y <= 1.0). The
    # complete mode adds a sweep at 1.1 - r = 0.975, the closed form again.
    field = Field.rectangle(10.0, 1.1)
    report = plan_coverage(field, R, mode="report")
    complete = plan_coverage(field, R)
    assert len(report.slices) == 4 and len(complete.slices) == 5
    assert report.metrics.residue_area == pytest.approx(1.0, abs=1e-9)
    assert report.metrics.residue_pieces == 1
    assert complete.metrics.residue_pieces == 0 and complete.metrics.residue_area < 1e-9
    assert complete.geometry[4].offset == pytest.approx(0.975, abs=1e-12)
    assert "far-side sweep" in complete.geometry[4].added
    assert complete.geometry[4].forward and not complete.geometry[3].forward  # back and forth
    T = closed_form_T(10.0, 0.5)
    assert complete.metrics.time == pytest.approx(5 * T, abs=5e-7)


def test_pass_lines_cover_hand_computed_pieces():
    from shapely.geometry import LineString, box

    # a strip 2 x 0.1 along the sweeps (theta = 0): one pass at its mid-line whose
    # capsule reaches the strip's corners: a = 0 + sqrt(r^2 - 0.05^2) .. 2 - that
    (p, q), = pass_lines(box(0, 0, 2, 0.1), R, 0.0)
    c = math.sqrt(R**2 - 0.05**2)
    assert p.tolist() == pytest.approx([c, 0.05], abs=1e-12)
    assert q.tolist() == pytest.approx([2 - c, 0.05], abs=1e-12)
    # the same strip turned by 30 degrees, with the sweeps: the same pass, turned
    from shapely import affinity
    th = math.radians(30)
    (p2, q2), = pass_lines(affinity.rotate(box(0, 0, 2, 0.1), 30, origin=(0, 0)), R, th)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    assert p2.tolist() == pytest.approx((rot @ p).tolist(), abs=1e-12)
    assert q2.tolist() == pytest.approx((rot @ q).tolist(), abs=1e-12)
    # a piece 0.5 high (more than 1.8 r) takes three bands of 1/6 each, and the
    # capsules of the passes cover it
    piece = box(0, 0, 1, 0.5)
    lines = pass_lines(piece, R, 0.0)
    assert [round(a[1], 12) for a, _ in lines] == pytest.approx([1 / 12, 3 / 12, 5 / 12])
    caps = LineString(lines[0]).buffer(R, quad_segs=256)
    for a, b in lines[1:]:
        caps = caps.union(LineString([a, b]).buffer(R, quad_segs=256))
    assert piece.difference(caps).area < 1e-6


# A slanted five-sided field (random field 21 of benchmarks/bench_cells.py, its
# discs left out): its sweeps' band extents reach 0.238 beyond the field.
SLANTED = [[8.850497063713949, 7.1437321152876425], [8.150066677262782, 7.704031803092928],
           [6.763889393882615, 8.443211915224758], [9.280025071949446, 3.6919315076780235],
           [9.5602793096181, 4.755164581714944]]


@pytest.mark.parametrize("headland, exit_max", [(0.0, 0.0), (0.1, 0.1), (None, 0.25)])
def test_sweep_ends_and_repairs_kept_to_the_headland(headland, exit_max):
    """A sweep end lies at most half the headland (and at most r) outside the
    field, the repair passes stay in the field grown by the headland, every
    turn is solved, and the trajectory never leaves that region."""
    field = Field(SLANTED)
    kw = {} if headland is None else {"headland": headland}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plan = plan_coverage(field, 0.25, [], cross_check=None, **kw)
    h = 0.5 if headland is None else headland
    ends = np.array([[sl.start, sl.end] for sl in plan.geometry]).reshape(-1, 2)
    assert -field.signed_distance(ends[:, 0], ends[:, 1]).min() <= 0.5 * h + 1e-12
    assert plan.field_exit <= exit_max + 1e-9
    assert plan.turns and all(t.success for t in plan.turns)
    tr = plan.trajectory(dt=0.005)
    assert -field.signed_distance(tr.x, tr.y).min() <= h + 1e-9
    if headland == 0.0:
        # before the cap the ends lay 0.238 outside, and the turns and 4 repair
        # passes of this field were not posed
        assert plan.repairs is not None and plan.repairs.failed == 0
    assert plan.metrics.coverage_fraction >= 0.995
