"""Fields planned by cells: non-convex fields, holes, discs wider than the corridor.

Coarse settings (r = 0.5, no cross-check) keep these fast; the size study and
the random fields are benchmarks (benchmarks/bench_cells.py).
"""

import json
import math

import numpy as np
import pytest

import pontryagin_cov as pc
from pontryagin_cov.coverage.plan import _pieces
from pontryagin_cov.coverage.transfers import Passage, rest_to_rest_time, solve_transfer
from pontryagin_cov.ocp.solvers import SliceSolver
from pontryagin_cov.ocp.problem import Circle
from conftest import reintegrated

L_FIELD = [(0, 0), (6, 0), (6, 3), (3, 3), (3, 6), (0, 6)]
U_FIELD = [(0, 0), (6, 0), (6, 6), (4, 6), (4, 2), (2, 2), (2, 6), (0, 6)]
SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]
HOLE = [(3.5, 3.5), (6.5, 3.5), (6.5, 6.5), (3.5, 6.5)]


SOLVER = SliceSolver("indirect")


# --------------------------------------------------------------------------- fields


def test_non_convex_field_and_holes_accepted():
    f = pc.Field(L_FIELD)
    assert not f.convex and f.area == pytest.approx(27.0)
    g = pc.Field(SQUARE, holes=[HOLE])
    assert not g.convex and g.area == pytest.approx(91.0)
    # holes are stored clockwise; signed distance is negative inside a hole
    h = g.holes[0]
    assert np.sum(h[:, 0] * np.roll(h[:, 1], -1) - np.roll(h[:, 0], -1) * h[:, 1]) < 0
    assert g.signed_distance(5.0, 5.0) == pytest.approx(-1.5)
    assert g.signed_distance(1.0, 5.0) == pytest.approx(1.0)
    assert pc.Field.rectangle(2, 2).convex


def test_geojson_field_with_hole(tmp_path):
    path = tmp_path / "field.geojson"
    ring = [list(p) for p in SQUARE] + [list(SQUARE[0])]
    hole = [list(p) for p in HOLE[::-1]] + [list(HOLE[-1])]
    path.write_text(json.dumps({"type": "Feature", "properties": {},
                                "geometry": {"type": "Polygon", "coordinates": [ring, hole]}}))
    f = pc.Field.from_json(path)
    assert len(f.holes) == 1 and f.area == pytest.approx(91.0)
    assert f.to_dict()["holes"][0]


@pytest.mark.parametrize("holes, match", [
    ([[(1, 1), (3, 3), (3, 1), (1, 3)]], r"`holes\[0\]` is not a simple polygon: edge 0"),
    ([[(8, 8), (12, 8), (12, 12)]], r"`holes\[0\]` must lie inside `vertices`"),
    ([HOLE, [(5, 5), (7, 5), (7, 7)]], r"`holes\[1\]` overlaps `holes\[0\]`"),
])
def test_bad_holes_named(holes, match):
    with pytest.raises(ValueError, match=match):
        pc.Field(SQUARE, holes=holes)


def test_self_intersecting_non_convex_ring_names_edges():
    with pytest.raises(ValueError, match=r"`vertices` is self-intersecting: edge 0 .* and edge 2 .* meet at \(2.4, 0\)"):
        pc.Field([(0, 0), (4, 0), (4, 4), (2, -1), (1, 4), (0, 4)])


def test_report_mode_refuses_a_non_convex_field():
    with pytest.raises(ValueError, match="`field` is not convex or has holes"):
        pc.plan_coverage(pc.Field(L_FIELD), 0.5, mode="report")


# --------------------------------------------------------------------------- transfers


def test_transfer_without_discs_is_the_closed_form():
    w, L = 0.5, 3.0
    res = solve_transfer([1, 1, 0, 0], [1 + L * 0.6, 1 + L * 0.8, 0, 0], w, (), SOLVER)
    T = rest_to_rest_time(L, w)
    assert res.success and len(res.legs) == 1
    assert res.tf == pytest.approx(T, rel=1e-8)
    assert res.cost == pytest.approx(w * T + (1 - w) * 12 * L**2 / T**3, rel=1e-8)


def test_transfer_around_a_disc_is_exact_and_outside_it():
    w = 0.5
    disc = Circle(2.0, 0.05, 0.4)
    res = solve_transfer([0, 0, 0, 0], [4, 0, 0, 0], w, (disc,), SOLVER.exact(),
                         Passage(field=pc.Field.rectangle(10, 10, origin=(-3, -5))))
    assert res.success and res.legs[0]["result"].method == "indirect"
    assert res.penetration["discs"] <= 1e-6
    assert res.tf > rest_to_rest_time(4.0, w)
    d = np.hypot(res.path[0] - disc.x, res.path[1] - disc.y) - disc.r
    assert abs(d.min()) <= 1e-6  # it touches the disc


# --------------------------------------------------------------------------- plans


def _check_plan(plan, least=0.99):
    m = plan.metrics
    assert plan.success, plan.message
    assert m.coverable_fraction >= least
    assert max(plan.penetration.values()) <= 1e-6
    # every cell of the start's region is visited, each by its own sweeps
    dec = plan.layout.decomposition
    assert sorted(c["cell"] for c in plan.cells) == sorted(
        set(range(len(dec.cells))) - set(plan.layout.pocket_cells))
    assert all(c["sweeps"] for c in plan.cells)
    assert len(plan.transfers) == len(plan.cells) - 1
    assert all(tr.success for tr in plan.transfers.values())
    tot = plan.totals()
    assert tot["time"] == pytest.approx(tot["sweep_time"] + tot["transfer_time"]
                                        + tot["turn_time"] + tot["repair_time"], rel=1e-12)
    assert tot["sweep_time"] == pytest.approx(sum(r.tf for r in plan.slices if r.success))
    assert tot["transfer_time"] == pytest.approx(sum(t.tf for t in plan.transfers.values()))
    assert tot["turn_time"] == pytest.approx(sum(t.tf for t in plan.turns))
    assert tot["repair_time"] == pytest.approx(sum(s.result.tf for s in plan.repairs.segments))
    tr = plan.trajectory(dt=0.05)
    assert (tr.kind == "transfer").any() == bool(plan.transfers)
    assert (tr.kind == "repair").any() == bool(plan.repairs.segments)
    # the state is continuous where a transfer or the repair tour begins or ends (at
    # rest), between their legs, and at every turn: one executable trajectory
    kinds = [p[0] for p in _pieces(plan)]
    near = [a in ("transfer", "repair") or b in ("transfer", "repair")
            for a, b in zip(kinds[:-1], kinds[1:])]
    assert sum(near) >= 2 * len(plan.transfers) + len(plan.repairs.segments)
    assert np.all(tr.jumps <= 1e-9) and tr.executable
    assert "connector" not in kinds
    _check_turns_and_transfers(plan, tr)
    return m


def _check_turns_and_transfers(plan, tr):
    """Every turn inside its region (the exterior grown by the headland, out of holes
    and discs); each transfer's legs start and end on the sweeps' states (position
    and velocity); the states rebuilt from the controls alone, piece by piece."""
    from pontryagin_cov.coverage.turns import TurnRegion

    region = TurnRegion(plan.field, plan.headland)
    n_cell_pairs = sum(max(len([k for k in c["sweeps"] if plan.slices[k].success]) - 1, 0)
                       for c in plan.cells)
    assert len(plan.turns) == n_cell_pairs
    for res in plan.turns:
        assert res.success, res.message
        xy = res.frame.to_field(res.sol(np.linspace(0.0, res.tf, 2001))[:2])
        assert region.excess(xy) <= 1e-9
        for ob in plan.obstacles:
            assert np.min(np.hypot(xy[0] - ob.x, xy[1] - ob.y)) >= ob.r - 1e-7
    for k, t in plan.transfers.items():
        a = plan.geometry[t.from_sweep]
        b = plan.geometry[t.to_sweep]
        ra, rb = plan.slices[t.from_sweep], plan.slices[t.to_sweep]
        end = a.frame.state_to_field(ra.sol(np.array([ra.tf]))[:4])[:, 0]
        start = b.frame.state_to_field(rb.sol(np.array([0.0]))[:4])[:, 0]
        legs = [leg["frame"].state_to_field(leg["result"].sol(np.array([0.0, leg["result"].tf]))[:4])
                for leg in t.legs]
        assert np.max(np.abs(legs[0][:, 0] - end)) <= 1e-9
        assert np.max(np.abs(legs[-1][:, 1] - start)) <= 1e-9
        for p, q in zip(legs[:-1], legs[1:]):
            assert np.max(np.abs(p[:, 1] - q[:, 0])) <= 1e-9
    # a sweep end on a hole or a disc is at rest (no room to turn beyond it), one on
    # the exterior or a cut keeps the boundary speed (inside a cell)
    from shapely.geometry import LinearRing, Point
    walls = [LinearRing(h) for h in plan.field.holes] + [
        Point(o.x, o.y).buffer(o.r, quad_segs=64).exterior for o in plan.obstacles]
    at_wall = 0
    for c in plan.cells:
        for i, k in enumerate(c["sweeps"]):
            sl = plan.geometry[k]
            if sl.problem is None:
                continue
            for p, x, inner in ((sl.start, sl.problem.x0, i > 0),
                                (sl.end, sl.problem.xf, i + 1 < len(c["sweeps"]))):
                if min((wl.distance(Point(*p)) for wl in walls), default=1.0) < 0.1 * plan.radius:
                    assert np.hypot(*x[2:]) == 0.0
                    at_wall += 1
                elif inner and sl.length > 4 * plan.radius:
                    assert np.hypot(*x[2:]) == plan.boundary_speed
    if plan.field.holes:
        assert at_wall > 0
    # Exact (1e-9) on pieces of cubic arcs, whose control is linear between samples;
    # a curved boundary arc on a disc (a turn round it) has a smooth control, and
    # its pieces converge at second order (8 times the samples: 64 times less error
    # asymptotically, 39 measured at dt = 0.05 on the wide disc's turns).
    curved = sum(any(a.kind == "boundary" and a.constraint.startswith("obstacle")
                     for a in r.arcs) for r in plan.turns)
    fine = plan.trajectory(dt=0.05 / 8)
    slow = 0
    for k, (_, _, t0, t1) in enumerate(tr.pieces):
        err = _piece_reintegrated(tr, t0, t1)
        if err > 1e-9:
            slow += 1
            assert _piece_reintegrated(fine, *fine.pieces[k][2:]) <= min(err / 20, 1e-6)
    assert slow <= curved


def _piece_reintegrated(tr, t0, t1):
    X = np.vstack([tr.x, tr.y, tr.vx, tr.vy])
    U = np.vstack([tr.ux, tr.uy])
    i = np.flatnonzero((tr.t >= t0) & (tr.t <= t1))
    i = i[1:] if tr.t[i[0]] == tr.t[i[0] + 1] else i     # the right limit at a break
    i = i[:-1] if tr.t[i[-1]] == tr.t[i[-2]] else i
    return reintegrated(tr.t[i], X[:, i], U[:, i])


@pytest.mark.parametrize("vertices, holes, discs, cells", [
    (L_FIELD, (), [(1.3, 1.2, 0.2), (4.6, 1.9, 0.15), (1.6, 4.4, 0.2)], 1),
    (U_FIELD, (), [(1.0, 3.6, 0.2), (3.1, 1.0, 0.15), (5.0, 4.2, 0.2)], 3),
    (SQUARE, [HOLE], [(1.7, 2.2, 0.2), (8.2, 5.1, 0.2), (5.3, 8.4, 0.15)], 4),
])
def test_l_u_and_holed_fields_covered(vertices, holes, discs, cells):
    field = pc.Field(vertices, holes=list(holes))
    plan = pc.plan_coverage(field, 0.5, [Circle(*d) for d in discs])
    m = _check_plan(plan)
    assert len(plan.layout.decomposition.cells) == cells
    assert m.coverable_area == pytest.approx(m.free_area, rel=1e-3)  # no pockets
    assert m.pockets == []


def test_disc_wider_than_the_corridor_splits_the_field():
    field = pc.Field.rectangle(10, 10)
    plan = pc.plan_coverage(field, 0.5, [Circle(5.0, 5.0, 1.5)])
    m = _check_plan(plan)
    # below, left, right and above the disc
    assert len(plan.layout.decomposition.cells) == 4 and plan.layout.free.blocking == (0,)
    assert m.free_area == pytest.approx(100 - math.pi * 1.5**2, rel=2e-4)


def test_walled_off_pocket_reported_with_its_area():
    # a disc tangent to two walls closes the corner: a pocket of rho^2 (1 - pi / 4)
    rho = 1.0
    field = pc.Field.rectangle(6, 4)
    plan = pc.plan_coverage(field, 0.5, [Circle(rho, rho, rho)])
    m = plan.metrics
    assert len(m.pockets) == 1
    assert m.pockets[0] == pytest.approx(rho**2 * (1 - math.pi / 4), rel=2e-3)
    # footprints from the start reach into the pocket near the two tangent points
    assert 0 < m.pocket_area < m.pockets[0]
    assert m.coverable_area + m.pocket_area == pytest.approx(m.free_area, rel=1e-3)
    assert m.coverable_fraction >= 0.99 and max(plan.penetration.values()) <= 1e-6
    assert "walled-off pocket" in plan.message


def test_plan_by_cells_json(tmp_path):
    field = pc.Field(U_FIELD)
    plan = pc.plan_coverage(field, 0.5)
    data = json.loads(open(plan.to_json(tmp_path / "plan.json")).read())
    assert data["cells"]["n_cells"] == 3 and len(data["transfers"]) == 2
    assert data["inputs"]["field"]["vertices"][0] == [0.0, 0.0]
    assert data["totals"]["coverable_fraction"] == pytest.approx(
        plan.metrics.coverable_fraction)


# --------------------------------------------------------------------------- repair tour


def _raster_fraction(field, discs, paths, radius, h=0.02):
    """The share of a raster of step ``h`` over the free area within ``radius`` of the
    densely sampled ``paths`` (an independent coverage measure)."""
    from scipy.spatial import cKDTree
    from shapely import contains_xy

    poly = field.polygon()
    x0, y0, x1, y1 = poly.bounds
    gx, gy = np.meshgrid(np.arange(x0 + h / 2, x1, h), np.arange(y0 + h / 2, y1, h))
    gx, gy = gx.ravel(), gy.ravel()
    free = contains_xy(poly, gx, gy)
    for d in discs:
        free &= np.hypot(gx - d.x, gy - d.y) > d.r
    tree = cKDTree(np.hstack(paths).T)
    dist, _ = tree.query(np.c_[gx[free], gy[free]])
    return float(np.mean(dist <= radius))


def _dense_paths(plan, kinds):
    out = []
    for kind, _, tf, evaluate, _ in _pieces(plan):
        if kind in kinds:
            out.append(evaluate(np.linspace(0.0, tf, max(2, int(tf / 0.002))))[0][:2])
    return out


def test_repair_tour_on_a_plan_by_cells_covers_the_residue_inside_the_field():
    from pontryagin_cov.coverage.metrics import penetration

    discs = [Circle(1.3, 1.2, 0.2), Circle(4.6, 1.9, 0.15), Circle(1.6, 4.4, 0.2)]
    field = pc.Field(L_FIELD)
    plan = pc.plan_coverage(field, 0.5, discs)
    m = _check_plan(plan, least=0.999)
    rep = plan.repairs
    assert rep.n_passes >= 1 and rep.failed == 0 and rep.blocked == 0
    # independently, on a raster of step 0.02: the sweeps alone leave more than the
    # floor allows (so the tour ran), sweeps and tour leave nothing but raster slivers
    sweeps = _raster_fraction(field, discs, _dense_paths(plan, ("sweep",)), 0.5)
    both = _raster_fraction(field, discs, _dense_paths(plan, ("sweep", "repair")), 0.5)
    assert sweeps < 0.995 <= both
    assert both >= 0.999 and m.coverable_fraction == pytest.approx(both, abs=2e-3)
    # every pass runs rest to rest inside the field and out of the discs: the dense check
    for seg in rep.segments:
        xy = seg.frame.to_field(np.asarray(seg.result.sol(
            np.linspace(0.0, seg.result.tf, 20001)), dtype=float)[:2])
        pen = penetration(field, discs, xy)
        assert pen["boundary"] == 0.0 and pen["holes"] == 0.0 and pen["discs"] <= 1e-6
        if seg.kind == "pass":
            assert np.allclose(seg.problem.x0[2:], 0) and np.allclose(seg.problem.xf[2:], 0)
    data = plan.to_dict()
    assert [s["kind"] for s in data["repairs"]["segments"]] == [s.kind for s in rep.segments]
    assert data["repairs"]["time"] == pytest.approx(plan.totals()["repair_time"])


def test_pass_corridor_is_the_walls_clearance():
    from shapely.geometry import Polygon

    from pontryagin_cov.coverage.cell_repair import pass_corridor

    field = Polygon([(0, 0), (6, 0), (6, 4), (0, 4)], [[(2, 1.3), (3, 1.3), (3, 2), (2, 2)]])
    # above the pass at y = 1: the hole's lower edge, 0.3 away; below nothing within r
    assert pass_corridor(field.boundary, (1, 1.0), (5, 1.0), 0.5) == pytest.approx((-0.5, 0.3))
    # reversed, the sides swap; at y = 0.2 the field's edge is 0.2 below
    assert pass_corridor(field.boundary, (5, 1.0), (1, 1.0), 0.5) == pytest.approx((-0.3, 0.5))
    assert pass_corridor(field.boundary, (1, 0.2), (5, 0.2), 0.5) == pytest.approx((-0.2, 0.5))
    # a slanted wall y = 1.1 + 0.05 x: its least height over the pass inside the rectangle
    slanted = Polygon([(0, 0), (6, 0), (6, 1.4), (0, 1.1)])
    assert pass_corridor(slanted.boundary, (1, 0.7), (5, 0.7), 0.5) == pytest.approx(
        (-0.5, 1.15 - 0.7))
