"""`CoveragePlan.trajectory`: the whole plan as one time series, its turns, its files."""

import csv
import io
import math
import warnings

import numpy as np
import pytest

import pontryagin_cov as pc
from pontryagin_cov.coverage.turns import headland_excess, solve_turn, turn_space
from conftest import reintegrated

ONE_DISC = pc.Circle(2.0, 0.33, 0.05)
FIELD = pc.Field.rectangle(4.0, 1.0)
R = 0.125


def _plan(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return pc.plan_coverage(FIELD, R, [ONE_DISC], **kw)


@pytest.fixture(scope="module")
def free_turns():
    """Turns in an unbounded headland: the closed-form free extremal."""
    return _plan(headland=math.inf)


@pytest.fixture(scope="module")
def turned():
    """The default: turns in a headland 2r wide, constrained where they reach it."""
    return _plan()


def _arrays(tr):
    return np.vstack([tr.x, tr.y, tr.vx, tr.vy]), np.vstack([tr.ux, tr.uy])


def test_free_turns_are_the_standard_closed_form(free_turns):
    """Speed 1 reversed, 2r = 0.25 across, w = 0.5: per axis E = 4 / T and
    12 (2r)^2 / T^3, so dJ/dT = 0 is T^4 - 4 T^2 - 2.25 = 0: T = 3 / sqrt(2)."""
    tr = free_turns.trajectory()
    assert tr.executable and set(tr.kind) == {"sweep", "turn"}
    assert np.max(tr.jumps) <= 1e-9
    # 4 sweeps (sweep 1, windowed around the disc, is 3 segments) and 3 turns
    assert [len(r.get("segments") or [r]) for r in free_turns.slices] == [1, 3, 1, 1]
    assert len(tr.breaks) == (4 + 2) + 3 - 1
    T = 3 / np.sqrt(2)
    for k in range(3):
        t = tr.t[(tr.kind == "turn") & (tr.index == k)]
        assert t[-1] - t[0] == pytest.approx(T, abs=1e-8)
    total = free_turns.metrics.time + 3 * T
    assert tr.t[-1] == pytest.approx(total, rel=1e-10)
    assert tr.time == pytest.approx(total, rel=1e-10)


def _headland_turn_cost(h, r, v, w):
    """The optimal turn between two sweeps that end at speed v on the edge, 2r apart,
    in a headland of width h, independently of the slice solvers: at a fixed T the
    problem separates into x1 (rest to rest over 2r: E = 12 (2r)^2 / T^3) and x2 (a
    Bryson-Denham problem, x2(0) = x2(T) = 0, x2' = +-v, x2 <= h: by scaling
    x2 = v T X(t / T), E = v^2 2 J_BD(h / (v T)) / T, J_BD in closed form); the
    free final time minimises the sum."""
    from scipy.optimize import minimize_scalar

    from pontryagin_cov import teaching_bryson_denham as bryson_denham

    def J(T):
        jbd = bryson_denham.solution(h / (v * T), [0.0])["J"]
        return w * T + (1 - w) * (12 * (2 * r) ** 2 / T**3 + v**2 * 2 * jbd / T)

    best = minimize_scalar(J, bounds=(0.2, 5.0), method="bounded",
                           options={"xatol": 1e-12})
    return best.x, best.fun


def test_headland_turn_of_width_r_runs_along_its_edge():
    """Width r: the turn touches x2 = h at t = 3h/v and leaves it at T - 3h/v
    (a boundary arc of the second-order constraint between two touch points),
    against the separable closed form and an independent direct solution."""
    from pontryagin_cov.ocp.direct import solve_direct

    xa, xb = np.array([4.0, 0.125, 1.0, 0.0]), np.array([4.0, 0.375, -1.0, 0.0])
    res = solve_turn(xa, xb, turn_space(FIELD, 0.5, [], R))
    assert res.success and res.method == "indirect"
    T, J = _headland_turn_cost(R, R, 1.0, 0.5)
    # in the boundary-arc regime T^4 = 3 (1 - w) 48 r^2 / w: T = sqrt(12 r)
    assert T == pytest.approx(math.sqrt(12 * R), rel=1e-8)
    assert res.tf == pytest.approx(T, rel=1e-8)
    assert res.cost == pytest.approx(J, rel=1e-9)
    touches = [a for a in res.arcs if a.kind == "touch"]
    assert [a.constraint for a in touches] == ["corridor hi"] * 2
    np.testing.assert_allclose([a.t_start for a in touches], [3 * R, res.tf - 3 * R], atol=1e-8)
    # the active constraint: the turn reaches the headland's edge x = 4 + r and stays on it
    t = np.linspace(0, res.tf, 4001)
    xy = res.frame.to_field(res.sol(t)[:2])
    assert headland_excess(FIELD, R, xy) == pytest.approx(0.0, abs=1e-9)
    on_edge = np.abs(xy[0] - (4.0 + R)) < 1e-9
    assert np.ptp(t[on_edge]) == pytest.approx(res.tf - 6 * R, abs=2e-3)
    direct = solve_direct(res.problem, n_nodes=16)
    assert direct.success
    assert direct.cost == pytest.approx(res.cost, rel=1e-8)
    assert direct.tf == pytest.approx(res.tf, rel=1e-5)


def test_headland_of_width_zero_stops_the_sweeps_and_turns_inside():
    """Width 0: the sweeps end at rest and each turn is the rest-to-rest move along
    the edge (T = (36 (1 - w) (2r)^2 / w)^(1/4)), inside the field."""
    plan = _plan(headland=0.0)
    assert plan.boundary_speed == 0.0
    assert all(np.allclose(sl.problem.xf[2:], 0.0) for sl in plan.geometry)
    T = (36 * 0.5 * (2 * R) ** 2 / 0.5) ** 0.25
    for res in plan.turns:
        assert res.success and res.tf == pytest.approx(T, rel=1e-9)
        assert res.headland_excess <= 1e-12
    tr = plan.trajectory()
    assert tr.executable and np.max(tr.jumps) <= 1e-9
    assert float(np.max(-FIELD.signed_distance(tr.x, tr.y))) <= 1e-9
    with pytest.raises(ValueError, match="`boundary_speed`.*`headland` 0"):
        pc.plan_coverage(FIELD, R, headland=0.0, boundary_speed=1.0)


@pytest.mark.parametrize("bad, match", [(-0.1, "`headland`"), ("1", "`headland`"),
                                        (math.nan, "`headland`")])
def test_bad_headland_is_refused(bad, match):
    with pytest.raises((ValueError, TypeError), match=match):
        pc.plan_coverage(FIELD, R, headland=bad)


def test_default_plan_is_continuous_with_constrained_turns(turned):
    tr = turned.trajectory()
    assert tr.executable and np.max(tr.jumps) <= 1e-9
    assert turned.headland == 2 * R and turned.turn_mode == "optimal"
    for res in turned.turns:
        assert res.success and res.headland_excess <= 1e-9
    # the control jumps only at breaks; each turn of speed 1 reaching 2r out
    # touches the headland's edge once
    assert tr.control_jumps.shape == tr.breaks.shape
    for res in turned.turns:
        assert [a.constraint for a in res.arcs if a.kind == "touch"] == ["corridor hi"]
    whole = turned.totals()
    assert whole["time"] == pytest.approx(whole["sweep_time"] + sum(r.tf for r in turned.turns))
    assert whole["sweep_time"] == turned.metrics.time
    assert tr.t[-1] == pytest.approx(whole["time"], rel=1e-12)


def test_default_plan_case_2_is_one_continuous_trajectory():
    """The report's Case 2 in the default mode, turns in the default headland."""
    field = pc.Field.rectangle(10, 10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pc.exceptions.PontryaginCovWarning)
        plan = pc.plan_coverage(field, R, pc.random_obstacles(field, 10, seed=0))
    assert plan.success and len(plan.turns) == 39
    assert all(res.success and res.headland_excess <= 1e-9 for res in plan.turns)
    # away from the corners the turns are one problem in their frames, solved once
    assert [res.edges for res in plan.turns if not res.reused] == [[0, 1], [3], [1, 2]]
    tr = plan.trajectory(dt=0.05)
    assert tr.executable and np.max(tr.jumps) <= 1e-9
    # each piece's states follow from its controls (from its first sample on);
    # over the whole 288 s plan the rounding of 6000 steps drifts by 8.4e-9
    X, U = _arrays(tr)
    for kind, k, t0, t1 in tr.pieces:
        on = (tr.t >= t0) & (tr.t <= t1) & ((tr.kind == kind) & (tr.index == k))
        assert reintegrated(tr.t[on], X[:, on], U[:, on]) < 1e-9
    assert reintegrated(tr.t, X, U) < 2e-8


def test_a_direct_plan_is_one_continuous_trajectory(turned):
    """method='direct': every sweep (the windowed one as its 3 segments) by the direct
    solver, whose count of LGL segments no longer reads as a windowed sweep's list of
    segments. The trajectory is continuous at every join, keeps out of the disc as the
    indirect plan's does, lasts the sum of its pieces, and costs what the indirect plan
    costs."""
    plan = _plan(method="direct")
    assert plan.success and {r.method for r in plan.slices} == {"direct"}
    assert [len(r.get("segments") or [r]) for r in plan.slices] == [1, 3, 1, 1]
    tr = plan.trajectory()
    assert tr.executable and np.max(tr.jumps) <= 1e-9
    assert [p[0] for p in tr.pieces] == [p[0] for p in turned.trajectory().pieces]
    for t in (tr, turned.trajectory()):
        clearance = float(np.min(np.hypot(t.x - ONE_DISC.x, t.y - ONE_DISC.y))) - ONE_DISC.r
        assert -1e-7 <= clearance <= 1e-7  # the sweep past the disc touches it
    durations = [t1 - t0 for _, _, t0, t1 in tr.pieces]
    pieces = sum(r.tf for r in plan.slices) + sum(r.tf for r in plan.turns)
    assert tr.t[-1] == pytest.approx(sum(durations), rel=1e-12)
    assert tr.t[-1] == pytest.approx(pieces, rel=1e-12)
    assert tr.time == pytest.approx(pieces, rel=1e-12)
    assert plan.totals()["cost"] == pytest.approx(turned.totals()["cost"], rel=1e-8)


def test_turns_keep_out_of_discs_near_the_edge():
    """A disc near the field edge and a rest-to-rest turn along the edge past it;
    every piece continuous, no piece inside a disc."""
    disc = pc.Circle(3.93, 0.5, 0.06)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan = pc.plan_coverage(FIELD, R, [disc], headland=0.0)
    tr = plan.trajectory()
    assert tr.executable and np.max(tr.jumps) <= 1e-9
    assert float(np.min(np.hypot(tr.x - disc.x, tr.y - disc.y))) >= disc.r - 1e-7
    assert any(plan.turns[k].discs == [0] for k in range(len(plan.turns)))


def test_turn_around_a_disc_in_the_headland():
    """A disc on the free turn's apex: the exact turn touches it (touch point,
    multiplier > 0), and leaves no disc-free cheaper turn: it costs more than the
    free turn, and the direct solver from the same seed agrees."""
    xa, xb = np.array([10.0, 0.125, 1.0, 0.0]), np.array([10.0, 0.375, -1.0, 0.0])
    field = pc.Field.rectangle(10.0, 1.0)
    disc = pc.Circle(10.53, 0.25, 0.05)
    free = solve_turn(xa, xb, turn_space(field, 0.5, [], math.inf))
    res = solve_turn(xa, xb, turn_space(field, 0.5, [disc], math.inf))
    assert res.success and res.discs == [0]
    touch = [a for a in res.arcs if a.kind == "touch"]
    assert [a.constraint for a in touch] == ["obstacle 0"] and touch[0].multiplier > 0
    assert res.cost > free.cost
    xy = res.frame.to_field(res.sol(np.linspace(0, res.tf, 4001))[:2])
    assert float(np.min(np.hypot(xy[0] - disc.x, xy[1] - disc.y))) == pytest.approx(
        disc.r, abs=1e-7)


def test_states_are_reproduced_from_the_controls(turned):
    assert reintegrated(turned.trajectory().t, *_arrays(turned.trajectory())) < 1e-9


def test_trajectory_csv_round_trip_and_reintegration(turned, tmp_path):
    path = tmp_path / "trajectory.csv"
    text = turned.trajectory_csv(path, dt=0.05)
    assert path.read_text() == text
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["t", "x", "y", "vx", "vy", "ux", "uy", "kind", "index"]
    data = np.array([[float(v) for v in row[:7]] for row in rows[1:]]).T
    tr = turned.trajectory(dt=0.05)
    for k, name in enumerate(("t", "x", "y", "vx", "vy", "ux", "uy")):
        np.testing.assert_array_equal(data[k], tr[name])  # repr: the floats exactly
    assert [row[7] for row in rows[1:]] == tr.kind.tolist()
    assert [int(row[8]) for row in rows[1:]] == tr.index.tolist()
    # the states follow from the controls of the file alone
    assert reintegrated(data[0], data[1:5], data[5:7]) < 1e-9


def test_uniform_grid_with_breaks_and_junctions(turned):
    tr = turned.trajectory(dt=0.01)
    assert np.all(np.diff(tr.t) >= 0)
    grid = np.arange(0.0, tr.t[-1], 0.01)
    # every grid time is a sample; the others are breaks and junctions
    idx = np.searchsorted(tr.t, grid - 1e-12)
    np.testing.assert_allclose(tr.t[idx], grid, atol=1e-9)
    extra = np.setdiff1d(np.round(tr.t, 9), np.round(grid, 9))
    marks = set(np.round(tr.breaks, 9)) | {round(tr.t[-1], 9)}
    knots = set()
    for res, (kind, k, t0, t1) in zip(turned.turns, [p for p in tr.pieces if p[0] == "turn"]):
        knots |= {round(t0 + a.t_start, 9) for a in res.arcs if a.kind != "free"}
    assert set(extra) <= marks | knots | set(np.round(_sweep_knots(turned, tr), 9))


def _sweep_knots(plan, tr):
    out = []
    sweeps = [p for p in tr.pieces if p[0] == "sweep"]
    parts = [part for res in plan.slices if res.success for part in res.get("segments") or [res]]
    for part, (_, _, t0, _) in zip(parts, sweeps):
        out += [t0 + a.t_start for a in part.arcs if a.kind != "free"]
        out += [t0 + a.t_end for a in part.arcs if a.kind != "free"]
    return out


def test_straight_connectors_are_marked_not_executable():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan = pc.plan_coverage(FIELD, R, turns="straight")
    tr = plan.trajectory()
    assert not tr.executable and "connector" in set(tr.kind)
    # speed 1 along +x at a sweep's end, speed 1 across on the connector
    assert np.max(tr.jumps) == pytest.approx(1.0, abs=1e-9)
    assert plan.totals()["time"] == plan.metrics.time  # connectors count nothing


@pytest.mark.parametrize("kwargs, name", [({"dt": 0.0}, "dt"), ({"dt": "0.1"}, "dt"),
                                          ({"samples": 1}, "samples"),
                                          ({"samples": 2.5}, "samples")])
def test_bad_arguments(turned, kwargs, name):
    with pytest.raises(ValueError, match=f"`{name}`"):
        turned.trajectory(**kwargs)


def test_animation_renders_a_few_frames(turned, tmp_path):
    from PIL import Image

    from pontryagin_cov.viz.animation import animate

    path = animate(turned, tmp_path / "a.gif", frames=3, size=1.5, dpi=40)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 3 and im.size == (60, 60)
        frames = []
        for k in range(3):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB")).astype(int))

    def covered(a):  # pixels of the covered area's light blue
        return float(np.mean(np.all(np.abs(a - [0x9e, 0xca, 0xe1]) < 30, axis=-1)))
    # the covered area grows: nothing at t = 0, the whole 4 x 1 field (a fifth of
    # the square frame, with its margins) at the end
    assert covered(frames[0]) < 0.01 < covered(frames[1]) < covered(frames[2])
    assert covered(frames[2]) > 0.08
    with pytest.raises(ValueError, match="`path`"):
        animate(turned, tmp_path / "a.avi", frames=3)
    with pytest.raises(ValueError, match="`frames`"):
        animate(turned, tmp_path / "b.gif", frames=1)


def test_cli_writes_trajectory_and_animation(tmp_path, capsys):
    import json

    from pontryagin_cov.cli import main

    out = tmp_path / "out"
    args = ["plan", "--n-obstacles", "0", "--radius", "2.5", "--no-cross-check",
            "--out", str(out), "--dt", "0.1"]
    assert main(args + ["--animate", "--frames", "3"]) == 0
    summary = capsys.readouterr().out
    assert "with the turns" in summary and "headland of 5" in summary
    data = json.loads((out / "plan.json").read_text())
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert rows[0] == "t,x,y,vx,vy,ux,uy,kind,index"
    assert len(rows) - 1 == len(data["trajectory"]["t"])
    assert [float(r.split(",")[0]) for r in rows[1:]] == data["trajectory"]["t"]
    assert data["trajectory"]["executable"] and data["turns"] == "optimal"
    assert data["headland"] == 5.0 and len(data["turn_results"]) == 1
    assert data["totals"]["time"] == pytest.approx(
        data["totals"]["sweep_time"] + data["turn_results"][0]["tf"], rel=1e-12)
    assert data["trajectory"]["t"][-1] == pytest.approx(data["totals"]["time"], rel=1e-12)
    assert (out / "animation.gif").read_bytes()[:6] == b"GIF89a"
    for bad, name in ((["--headland", "-1"], "--headland"), (["--dt", "0"], "--dt"),
                      (["--animate", "--frames", "1"], "--frames")):
        assert main(args + ["--force"] + bad) == 2
        assert f"`{name}`" in capsys.readouterr().err


def test_turns_between_sweeps_in_the_same_direction_cross_the_field():
    """preset 'report': every sweep runs along +x, so each turn goes from the right
    edge back to the left one; it turns in the headland at both ends."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan = pc.plan_coverage(FIELD, R, preset="report", turns="optimal")
    tr = plan.trajectory()
    assert tr.executable and np.max(tr.jumps) <= 1e-9
    for res in plan.turns:
        assert res.success and res.headland_excess <= 1e-9
        touches = [a for a in res.arcs if a.kind == "touch"]
        assert {a.constraint for a in touches} == {"corridor hi", "corridor lo"}
        # at its touch points the turn is on the headland's edge, 2r beyond the field
        x = res.frame.to_field(res.sol(np.array([a.t_start for a in touches]))[:2])[0]
        np.testing.assert_allclose(sorted(x), [-2 * R, 4 + 2 * R], atol=1e-9)


def test_a_failed_turn_is_reported_and_leaves_the_trajectory_not_executable(monkeypatch):
    """A turn whose solve fails (here: a tolerance on |H| of 1e-30, below rounding,
    which no extremal meets) says so: its result, the plan's message and one
    PlanWarning; a straight connector replaces it, and the trajectory is not
    executable."""
    from pontryagin_cov.coverage import turns

    original = turns.solve_turn

    def starved(xa, xb, space, *args, **kw):
        return original(xa, xb, space._replace(options={"hamiltonian_tol": 1e-30}), *args, **kw)

    monkeypatch.setattr(turns, "solve_turn", starved)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plan = pc.plan_coverage(FIELD, R)
    assert [type(w.message) for w in caught] == [pc.exceptions.PlanWarning]
    assert "3 of 3 turns failed (after sweeps [0, 1, 2])" in str(caught[0].message)
    assert plan.success  # the sweeps are solved
    assert [res.success for res in plan.turns] == [False] * 3
    assert all(res.message for res in plan.turns)
    tr = plan.trajectory()
    assert not tr.executable and set(tr.kind) == {"sweep", "connector"}
    assert plan.totals()["turn_time"] == 0.0
