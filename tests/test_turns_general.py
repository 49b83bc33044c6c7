"""Turns in general regions: half-planes at any angle (slanted edges), fields by cells."""

import math

import numpy as np
import pytest

import pontryagin_cov as pc
from pontryagin_cov.coverage.turns import headland_excess, solve_turn, turn_space
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.indirect import solve_indirect

R = 0.125


def _rotated(problem, phi):
    """``problem`` (corridor ``x2 <= hi`` only) turned by ``phi``: its corridor a half-plane."""
    c, s = math.cos(phi), math.sin(phi)
    Q = np.array([[c, -s], [s, c]])

    def state(x):
        return np.concatenate([Q @ x[:2], Q @ x[2:]])
    hi = problem.corridor[1]
    n = Q @ np.array([0.0, -1.0])          # -x2 >= -hi, turned
    return pc.SliceProblem(state(problem.x0), state(problem.xf), problem.w,
                           halfplanes=[(n[0], n[1], -hi)])


def test_a_half_plane_at_an_angle_is_the_turned_corridor():
    """The headland-r turn (a boundary arc on x2 <= r) stated turned by 0.7 rad, its
    edge then a half-plane at that angle: the same extremal (rotation invariance),
    J and tf to 1e-9, its contacts on the half-plane."""
    base = pc.SliceProblem([0.0, 0.0, 0.0, 1.0], [2 * R, 0.0, 0.0, -1.0], 0.5,
                           corridor=(None, R))
    a = solve_indirect(base)
    b = solve_indirect(_rotated(base, 0.7))
    assert a.success and b.success
    assert b.cost == pytest.approx(a.cost, abs=1e-9)
    assert b.tf == pytest.approx(a.tf, abs=1e-9)
    assert [x.kind for x in b.arcs] == [x.kind for x in a.arcs]
    assert len([x for x in b.arcs if x.kind != "free"]) >= 1
    assert {x.constraint for x in b.arcs if x.kind != "free"} == {"half-plane 0"}


@pytest.mark.parametrize("bad, match", [
    ([(0.0, 0.0, 1.0)], r"halfplanes\[0\]"),
    ([(1.0, 2.0)], r"halfplanes\[0\]"),
    ((1.0, 0.0, 1.0), r"halfplanes\[0\]"),
    ("x", "halfplanes"),
])
def test_bad_halfplanes_are_refused(bad, match):
    with pytest.raises((ValueError, TypeError), match=match):
        pc.SliceProblem([0, 0, 1, 0], [1, 0, 1, 0], 0.5, halfplanes=bad)


def test_an_end_outside_a_half_plane_is_refused():
    with pytest.raises(ValueError, match="half-plane 0"):
        pc.SliceProblem([0, 0, 1, 0], [1, 0, 1, 0], 0.5, halfplanes=[(1.0, 1.0, 0.5)])


#: Random convex field 0 of benchmarks/bench_complete.py (12 uniform points, seed 7).
SLANTED = pc.Field([[0.052653045655747244, 8.212284183827663],
                    [2.1530869823559895, 1.6021203385784455],
                    [6.125396042730308, 0.43942007961383367],
                    [7.756856902451935, 2.2520718999059186],
                    [9.955002834343926, 7.92661919213753],
                    [6.221792294411626, 9.889601476818848]])


def test_a_turn_at_a_slanted_corner_touches_both_edges_and_agrees_with_direct():
    """The turn after sweep 7 of that field's default plan ends near the corner of two
    edges at 21 degrees: its own edge's headland is the corridor of its frame, the
    other's a half-plane (before, it left the headland there by 0.108 and failed).
    It touches both, stays in the headland to 1e-9, and a cold direct solve of the
    same problem gives the same J (1e-8) and tf (1e-5)."""
    xa = np.array([2.487197785501648, 1.393303808004866, -0.9649690162131637,
                   -0.2623638651731588])
    xb = np.array([2.159863797956167, 1.5633811753270621, 0.9649690162131636,
                   0.26236386517315896])
    res = solve_turn(xa, xb, turn_space(SLANTED, 0.5, (), 2 * R))
    assert res.success, res.message
    assert len(res.problem.halfplanes) == 1
    touched = {a.constraint for a in res.arcs if a.kind != "free"}
    assert touched == {"corridor hi", "half-plane 0"}
    t = np.linspace(0.0, res.tf, 4001)
    xy = res.frame.to_field(res.sol(t)[:2])
    assert headland_excess(SLANTED, 2 * R, xy) <= 1e-9
    assert headland_excess(SLANTED, 2 * R, xy) >= -1e-6       # it reaches the headland
    direct = solve_direct(res.problem, n_nodes=10)
    assert direct.success
    assert direct.cost == pytest.approx(res.cost, rel=1e-8)
    assert direct.tf == pytest.approx(res.tf, abs=1e-5)
    # the ends are the pieces' states (in the field frame)
    ends = res.frame.state_to_field(res.sol(np.array([0.0, res.tf]))[:4])
    assert np.max(np.abs(ends[:, 0] - xa)) <= 1e-9
    assert np.max(np.abs(ends[:, 1] - xb)) <= 1e-9


def test_a_connector_between_two_ends_at_rest_runs_at_speed_one():
    """A failed turn between two sweep ends at rest (on a hole) is replaced by a straight
    connector: at speed 1 (its ends' speeds are 0 to rounding), not over 1e16 s."""
    from pontryagin_cov.coverage.plan import _connector

    a = np.array([0.0, 0.0, 1e-17, 0.0])
    b = np.array([3.0, 4.0, 0.0, -1e-17])
    duration, evaluate = _connector(a, b)
    assert duration == pytest.approx(5.0, rel=1e-15)
    x, u = evaluate(np.array([duration]))
    assert np.allclose(x[:2, 0], [3.0, 4.0], atol=1e-12) and not u.any()


def test_a_turn_round_a_holes_tip_is_two_legs_through_a_waypoint():
    """Two sweep ends at rest on the two upper edges of a diamond hole, either side of
    its tip: no half-plane out of the hole holds both, so the turn is two legs
    through a waypoint off the tip. The state is continuous at the waypoint, each leg
    stays out of the hole, and a leg with no active constraint is its closed form."""
    from pontryagin_cov.coverage.turns import TurnRegion
    from pontryagin_cov.ocp.guess import FreeExtremal

    tip = np.array([5.0, 6.0])
    hole = [(5.0, 4.0), (4.0, 5.0), (5.0, 6.0), (6.0, 5.0)]     # clockwise
    field = pc.Field([(0, 0), (10, 0), (10, 10), (0, 10)], holes=[hole])
    region = TurnRegion(field, 2 * R)
    xa = np.array([5.3, 5.7, 0.0, 0.0])                 # on the edge (5, 6) - (6, 5)
    xb = np.array([4.6, 5.6, 0.0, 0.0])                 # on the edge (4, 5) - (5, 6)
    res = solve_turn(xa, xb, turn_space(region, 0.5, (), 2 * R))
    assert res.success, res.message
    one, two = res.legs
    assert res.tf == pytest.approx(one.tf + two.tf, rel=1e-15)
    w_end = one.frame.state_to_field(one.sol(np.array([one.tf]))[:4])[:, 0]
    w_start = two.frame.state_to_field(two.sol(np.array([0.0]))[:4])[:, 0]
    assert np.max(np.abs(w_end - w_start)) <= 1e-9
    assert w_end[1] > tip[1]                             # off the tip, above it
    for leg in (one, two):
        xy = leg.frame.to_field(leg.sol(np.linspace(0.0, leg.tf, 2001))[:2])
        assert region.excess(xy) <= 1e-9
        if all(a.kind == "free" for a in leg.arcs):
            assert leg.cost == pytest.approx(
                FreeExtremal(leg.problem.x0, leg.problem.xf, 0.5).cost, rel=1e-9)
    ends = res.sol(np.array([0.0, res.tf]))
    assert np.max(np.abs(ends[:, 0] - xa)) <= 1e-9 and np.max(np.abs(ends[:, 1] - xb)) <= 1e-9


def test_a_failed_repair_segment_is_named_in_the_plan(monkeypatch):
    """The one-disc field's repair tour (one transfer, one pass: derivation 4) with its
    segments made to fail: the pass is left out, the plan's message names it and one
    PlanWarning says so; the residue stays."""
    from pontryagin_cov.coverage import repair
    from pontryagin_cov.exceptions import PlanWarning

    def failing(solver, problem, frame, region):
        kept, res = problem, solver(problem)
        res["success"], res["status"], res["message"] = False, 2, "made to fail"
        return kept, res
    monkeypatch.setattr(repair, "_run_kept", failing)
    with pytest.warns(PlanWarning, match="the repair tour left 1 pass out"):
        plan = pc.plan_coverage(pc.Field.rectangle(4.0, 1.0), R, [pc.Circle(2.0, 0.375, 0.05)])
    assert plan.repairs.failed == 1 and not plan.repairs.segments
    assert "the repair tour left 1 pass out" in plan.message
    assert plan.repairs.message == (
        f"coverage floor 0.995 NOT met ({plan.repairs.coverage:.6g}) with no repair pass; "
        "1 pass left out: a segment was not solved")
    assert plan.repairs.coverage == pytest.approx(plan.metrics.coverage_fraction, abs=1e-12)
    assert plan.metrics.residue_area > 1e-3
