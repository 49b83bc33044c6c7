"""Coverage plans among moving discs: every piece solved in execution order, each at its own
absolute start time, checked independently against the discs where they are at each sample's
time."""

import json
import warnings

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, box

from pontryagin_cov import Field
from pontryagin_cov.coverage.clock import Clock, clearance
from pontryagin_cov.coverage.field import load_obstacles, random_obstacles
from pontryagin_cov.coverage.planner import plan_coverage
from pontryagin_cov.coverage.problem import CoverageProblem
from pontryagin_cov.coverage.sweeps import SliceFrame
from pontryagin_cov.coverage.turns import TurnFrame
from pontryagin_cov.ocp.problem import Circle, SliceProblem

R = 0.125
FIELD = Field.rectangle(10.0, 10.0)
STATIC = random_obstacles(FIELD, 10, seed=0)   # the CLI's default field
#: Three discs crossing the field, each on the path of the plan without them (the
#: robot's position there at t = 60, 150, 250 s less the disc's velocity times that).
MOVING = (Circle(-0.862, -0.875, 0.25, velocity=(0.08, 0.05)),
          Circle(18.995, -5.375, 0.25, velocity=(-0.06, 0.07)),
          Circle(-0.153, 31.125, 0.25, velocity=(0.03, -0.09)))


def _depth(tr, disc):
    """The least ``|p(t) - c(t)| - r`` over the samples, the centre computed here."""
    cx = disc.x + disc.velocity[0] * tr.t
    cy = disc.y + disc.velocity[1] * tr.t
    return float(np.min(np.hypot(tr.x - cx, tr.y - cy) - disc.r))


@pytest.fixture(scope="module")
def plans():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        still = plan_coverage(FIELD, R, STATIC)
        moving = plan_coverage(FIELD, R, list(STATIC) + list(MOVING))
    return still, moving


def test_every_piece_is_solved_and_clears_every_moving_disc(plans):
    still, plan = plans
    assert plan.success and plan.n_solved == 40 and plan.n_failed == 0
    assert plan.turns and all(t.success for t in plan.turns)
    assert plan.repairs.segments and all(s.result.success for s in plan.repairs.segments)
    tr = plan.trajectory(dt=0.01)
    assert tr.executable
    assert np.all(np.diff(tr.t) >= 0.0) and float(np.max(np.diff(tr.t))) <= 0.01 + 1e-12
    depths = [_depth(tr, d) for d in MOVING]
    # no sample inside a disc (a touch point is exact to rounding) ...
    assert min(depths) >= -1e-9, depths
    # ... though the plan without them runs straight through each one
    assert all(_depth(still.trajectory(dt=0.01), d) < -0.2 for d in MOVING)
    assert plan.moving_clearance["clearance"] == pytest.approx(min(depths), abs=1e-12)
    # the discs at rest are kept out as before (touched, to rounding)
    assert plan.metrics.max_penetration <= 1e-9


def test_each_piece_starts_when_the_one_before_it_ends(plans):
    _, plan = plans
    pieces = plan.timeline.pieces
    assert pieces[0][:3] == ("sweep", 0, 0.0)
    assert all(a[3] == b[2] for a, b in zip(pieces[:-1], pieces[1:]))
    assert [p[0] for p in pieces] == ["sweep", "turn"] * 39 + ["sweep"]
    # the trajectory runs the pieces at those very times, and each was solved from its own
    tr = plan.trajectory(dt=0.01)
    run = [p for p in tr.pieces if p[0] in ("sweep", "turn")]
    sweeps = {k: (a, b) for kind, k, a, b in pieces if kind == "sweep"}
    for kind, k, a, b in pieces:
        mine = [p for p in run if p[:2] == (kind, k)]
        assert mine[0][2] == pytest.approx(a, abs=1e-9)
        assert mine[-1][3] == pytest.approx(b, abs=1e-9)
    for res in plan.slices:
        assert res["t0"] == sweeps[res["index"]][0]
        assert res.tf == pytest.approx(np.diff(sweeps[res["index"]])[0], abs=1e-12)
    for turn in plan.turns:
        assert turn["t0"] == sweeps[turn["after"][1]][1]
    # the repair tour starts where the last turn and sweep end, segment after segment
    t = plan.timeline.end
    for seg, piece in zip(plan.repairs.segments, [p for p in tr.pieces if p[0] == "repair"]):
        assert seg.result["t0"] == pytest.approx(t, abs=1e-9) == pytest.approx(piece[2])
        t += float(seg.result.tf)


def test_coverage_of_the_field_less_the_discs_at_rest(plans):
    _, plan = plans
    tr = plan.trajectory(dt=0.01)
    free = box(0.0, 0.0, 10.0, 10.0).difference(
        shapely.union_all([Point(o.x, o.y).buffer(o.r, 256) for o in STATIC]))
    covered = LineString(np.column_stack([tr.x, tr.y])).buffer(R, 64).intersection(free)
    assert covered.area / free.area >= 0.99
    # the metrics measure the same region: the moving discs block no ground for good
    assert plan.metrics.free_area == pytest.approx(free.area, rel=1e-4)
    assert plan.metrics.coverage_fraction == pytest.approx(covered.area / free.area, abs=2e-3)


def test_a_plan_by_cells_transfers_among_moving_discs():
    """A non-convex field (by cells): one disc on the path of the plan without it during
    the first transfer between cells, one during a sweep; each avoided at its own time."""
    field = Field([(0, 0), (6, 0), (6, 6), (3, 3), (0, 6)])
    still = [Circle(1.5, 1.5, 0.3), Circle(4.5, 1.2, 0.4)]
    moving = [Circle(-2.362, 0.856, 0.2, velocity=(0.1, 0.05)),
              Circle(6.374, -0.75, 0.2, velocity=(-0.05, 0.1))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        base = plan_coverage(field, 0.25, still)
        plan = plan_coverage(field, 0.25, still + moving)
    assert plan.layout is not None and len(plan.transfers) == 2
    assert plan.success and plan.n_failed == 0 and all(t.success for t in plan.turns)
    assert all(tr.success for tr in plan.transfers.values())
    tr, tb = plan.trajectory(dt=0.01), base.trajectory(dt=0.01)
    assert tr.executable
    assert min(_depth(tr, d) for d in moving) >= -1e-9
    assert all(_depth(tb, d) < -0.15 for d in moving)
    pieces = plan.timeline.pieces
    assert pieces[0][2] == 0.0 and all(a[3] == b[2] for a, b in zip(pieces[:-1], pieces[1:]))
    first = next(p for p in pieces if p[0] == "transfer")
    assert plan.transfers[first[1]]["t0"] == first[2]
    # the disc met during that transfer: its closest approach falls inside it
    t_near = plan.moving_clearance["t"]
    assert plan.moving_clearance["disc"] == 0 and first[2] < t_near < first[3]
    # each leg from the end of the one before it
    legs = plan.transfers[first[1]].legs
    starts = first[2] + np.concatenate([[0.0], np.cumsum([leg["result"].tf for leg in legs])])
    assert [leg["result"]["t0"] for leg in legs] == pytest.approx(starts[:-1], abs=1e-12)
    assert all(leg["problem"].t0 == leg["result"]["t0"] for leg in legs)
    # the repair tour by cells: from the end of the last sweep, segment after segment
    t = plan.timeline.end
    assert plan.repairs.segments
    for seg in plan.repairs.segments:
        assert seg.result["t0"] == pytest.approx(t, abs=1e-9)
        t += float(seg.result.tf)


def test_a_moving_disc_in_a_piece_frame_is_the_same_disc():
    """`Clock.pose`: the local disc's distance at slice time t is the field disc's at t0 + t."""
    rng = np.random.default_rng(3)
    disc = Circle(2.0, -1.0, 0.4, velocity=(0.3, -0.2))
    frames = [SliceFrame(origin=np.array([1.0, 2.0]), angle=2.1),
              TurnFrame([0.5, -0.5], [[0.0, 1.0], [1.0, 0.0]])]   # a reflection
    for frame in frames:
        clock = Clock((disc,), 4.0, frame)
        sp = clock.pose(SliceProblem([0, 0, 0, 0], [3, 0, 0, 0], 0.5))
        assert sp.t0 == 4.0 and len(sp.constraints) == 1
        q = rng.uniform(-3, 3, (2, 50))
        t = rng.uniform(0, 5, 50)
        rot = frame.rotation if isinstance(frame, SliceFrame) else frame.R
        p = rot @ q + np.asarray(frame.origin)[:, None]
        want = np.hypot(p[0] - 2.0 - 0.3 * (4.0 + t), p[1] + 1.0 + 0.2 * (4.0 + t)) - 0.4
        assert np.allclose(sp.constraints[0].distance(q[0], q[1], t), want, atol=1e-12)


def test_clearance_and_a_piece_not_posed():
    disc = Circle(0.0, 0.0, 1.0, velocity=(1.0, 0.0))
    got = clearance(np.array([0.0, 1.0, 2.0]), np.array([3.0, 3.0, 2.5]), np.zeros(3), [disc])
    assert got == {"clearance": -0.5, "t": 2.0, "disc": 0}
    # a start inside the disc at the piece's start time: a failed result that says so
    res = Clock((disc,), 2.0).solve(None, SliceProblem([2, 0, 0, 0], [5, 0, 0, 0], 0.5))
    assert not res.success and res["t0"] == 2.0 and "not posed" in res.message


def test_the_problem_keeps_the_moving_discs_apart():
    p = CoverageProblem(FIELD, R, [Circle(5, 5, 0.3), MOVING[1]])
    assert p.obstacles == (Circle(5, 5, 0.3),) and p.moving_obstacles == (MOVING[1],)
    assert p.moving and p.report_mode().moving_obstacles == (MOVING[1],)
    # velocity 0 is a disc at rest: the same plan, to the byte
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = plan_coverage(Field.rectangle(4, 4), 0.5, [Circle(2.0, 2.0, 0.3)])
        b = plan_coverage(Field.rectangle(4, 4), 0.5, [Circle(2.0, 2.0, 0.3, velocity=(0, 0))])
    assert json.dumps(a.to_dict(dt=0.05)) == json.dumps(b.to_dict(dt=0.05))
    assert "moving_obstacles" not in a.to_dict()["inputs"] and a.timeline is None


def test_bad_moving_input_is_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match=r"`obstacles\[1\]\['velocity'\]`"):
        plan_coverage(FIELD, R, [{"x": 1, "y": 1, "r": 0.2},
                                 {"x": 2, "y": 2, "r": 0.2, "velocity": [1.0]}])
    with pytest.raises(TypeError, match=r"`obstacles\[0\]\['velocity'\]`"):
        plan_coverage(FIELD, R, [{"x": 2, "y": 2, "r": 0.2, "velocity": ["a", 0]}])
    with pytest.raises(ValueError, match="`turns`"):
        plan_coverage(FIELD, R, MOVING, turns="straight")
    with pytest.raises(TypeError, match=r"`moving_obstacles\[0\]`"):
        CoverageProblem(FIELD, R, moving_obstacles=[Circle(1, 1, 0.2)])
    path = tmp_path / "discs.json"
    path.write_text(json.dumps([{"x": 1, "y": 2, "r": 0.3, "velocity": [0.5, -0.25]},
                                {"x": 3, "y": 4, "r": 0.2}]))
    assert load_obstacles(path) == (Circle(1, 2, 0.3, velocity=(0.5, -0.25)),
                                    Circle(3, 4, 0.2))
    # a moving disc may start outside the field; one at rest may not
    assert CoverageProblem(FIELD, R, [Circle(-3, 5, 0.2, velocity=(1, 0))]).moving
    with pytest.raises(ValueError, match=r"`obstacles\[0\]`"):
        CoverageProblem(FIELD, R, [Circle(-3, 5, 0.2)])


def test_geojson_discs_carry_their_velocity(tmp_path):
    feature = lambda xy, props: {"type": "Feature", "properties": props,  # noqa: E731
                                 "geometry": {"type": "Point", "coordinates": xy}}
    path = tmp_path / "discs.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [
        feature([3, 4], {"r": 0.3, "velocity": [0.05, 0]}), feature([6, 6], {"r": 0.2})]}))
    assert load_obstacles(path) == (Circle(3, 4, 0.3, velocity=(0.05, 0)), Circle(6, 6, 0.2))
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [
        feature([3, 4], {"r": 0.3, "velocity": "east"})]}))
    with pytest.raises(ValueError, match=r"`obstacles\['features'\]\[0\]\['properties'\]"
                                         r"\['velocity'\]` must be a pair"):
        load_obstacles(path)
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [
        feature([3, 4], {"radius": 0.3})]}))
    with pytest.raises(ValueError, match=r"must hold 'r'"):
        load_obstacles(path)


def test_the_command_line_plans_among_moving_discs(tmp_path, capsys):
    from pontryagin_cov.cli import main

    field, discs = tmp_path / "field.json", tmp_path / "discs.json"
    field.write_text(json.dumps({"vertices": [[0, 0], [4, 0], [4, 4], [0, 4]]}))
    # a disc crossing the second sweep's line (y = 1.5) when the robot gets there
    discs.write_text(json.dumps([{"x": 2.0, "y": -1.0, "r": 0.3, "velocity": [0.0, 0.5]}]))
    out = tmp_path / "out"
    code = main(["plan", "--field", str(field), "--obstacles", str(discs), "--radius", "0.5",
                 "--out", str(out), "--dt", "0.01"])
    printed = capsys.readouterr().out
    data = json.loads((out / "plan.json").read_text())
    assert code == 0 and "moving discs       1: least clearance" in printed
    assert data["inputs"]["obstacles"] == []
    assert data["inputs"]["moving_obstacles"] == [{"x": 2.0, "y": -1.0, "r": 0.3,
                                                   "velocity": [0.0, 0.5]}]
    tr = data["trajectory"]
    t, x, y = (np.array(tr[k]) for k in ("t", "x", "y"))
    depth = float(np.min(np.hypot(x - 2.0, y - (-1.0 + 0.5 * t)) - 0.3))
    assert depth >= -1e-9
    assert data["inputs"]["moving_clearance"]["clearance"] == pytest.approx(depth, abs=1e-9)


def test_the_figures_draw_each_moving_disc_where_it_is():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle as DiscPatch

    from pontryagin_cov.viz.animation import _frame_updater
    from pontryagin_cov.viz.plan import plot_coverage

    disc = Circle(2.0, -1.0, 0.3, velocity=(0.0, 0.5))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plan = plan_coverage(Field.rectangle(4, 4), 0.5, [disc], mode="report")
    tr = plan.trajectory(samples=101)
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(xlim=(-1, 5), ylim=(-1, 5))
    times = np.linspace(0.0, float(tr.t[-1]), 7)
    draw = _frame_updater(ax, plan.radius, tr, times, plan.moving_obstacles)
    for i, t in enumerate(times):
        patch = [a for a in draw(i) if isinstance(a, DiscPatch)][-1]
        assert patch.center == pytest.approx((2.0, -1.0 + 0.5 * t), abs=1e-12)
    # the still figure: the disc where the robot passes closest to it
    fig = plot_coverage(plan)
    tr = plan.trajectory(dt=0.05)
    k = int(np.argmin(np.hypot(tr.x - 2.0, tr.y - (-1.0 + 0.5 * tr.t))))
    filled = [p for p in fig.axes[0].patches if isinstance(p, DiscPatch) and p.get_fill()
              and p.radius == 0.3]
    assert [p.center for p in filled] == [pytest.approx((2.0, -1.0 + 0.5 * tr.t[k]))]
