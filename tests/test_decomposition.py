"""Free space, boustrophedon cells, cell order, directions, field input, coverable area."""

import itertools
import json
import math

import numpy as np
import pytest
from shapely.geometry import MultiPolygon, Point, Polygon, box

from pontryagin_cov.coverage.decomposition import (
    cell_direction,
    circle_area_loss,
    circle_polygon,
    classify_discs,
    coverable_area,
    decompose,
    free_space,
    is_monotone,
    sweep_cost,
    sweep_direction,
    sweep_intervals,
)
from pontryagin_cov.coverage.cell_order import order_cells
from pontryagin_cov.coverage.polygons import load_polygon, parse_polygon, ring_crossings, to_geojson
from pontryagin_cov.coverage.field import Field
from pontryagin_cov.ocp.problem import Circle

SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]
L_FIELD = [(0, 0), (10, 0), (10, 5), (5, 5), (5, 10), (0, 10)]
U_FIELD = [(0, 0), (9, 0), (9, 9), (6, 9), (6, 3), (3, 3), (3, 9), (0, 9)]
HOLE = [(3, 3), (6, 3), (6, 6), (3, 6)]
R = 0.25


def check_cells(dec, region, theta, n_lines=201):
    """The cells partition the region and every sweep line meets each cell once."""
    total = sum(c.area for c in dec.cells)
    assert total == pytest.approx(region.area, rel=1e-9)
    for i, j in itertools.combinations(range(len(dec.cells)), 2):
        assert dec.cells[i].intersection(dec.cells[j]).area == pytest.approx(0.0, abs=1e-9)
    normal = np.array([-math.sin(theta), math.cos(theta)])
    for cell in dec.cells:
        b = np.asarray(cell.exterior.coords) @ normal
        lines = np.linspace(b.min(), b.max(), n_lines + 2)[1:-1]  # across the cell's height
        assert np.all(sweep_intervals(cell, theta, lines) == 1)
        assert is_monotone(cell, theta)


def areas(dec):
    return [c.area for c in dec.cells]


# --------------------------------------------------------------------------- circles


def test_circle_area_loss_measured_against_the_closed_forms():
    loss = circle_area_loss(64)
    n = 256
    assert loss["n_vertices"] == n
    inscribed = 1 - n * math.sin(2 * math.pi / n) / (2 * math.pi)
    assert loss["inscribed_loss"] == pytest.approx(inscribed, rel=1e-9)
    assert loss["circumscribed_excess"] == pytest.approx(n * math.tan(math.pi / n) / math.pi - 1, rel=1e-9)
    assert loss["inscribed_loss"] == pytest.approx(1.00396e-4, rel=1e-4)
    assert loss["circumscribed_excess"] == pytest.approx(5.02024e-5, rel=1e-4)


def test_disc_polygon_holds_the_circle_and_is_tangent_at_top_and_bottom():
    theta = 0.3
    poly = circle_polygon(1.0, 2.0, 0.7, 64, theta)
    ang = np.linspace(0, 2 * np.pi, 2000)
    pts = np.column_stack([1.0 + 0.7 * np.cos(ang), 2.0 + 0.7 * np.sin(ang)])
    assert all(poly.buffer(1e-12).contains(Point(p)) for p in pts)
    n = np.array([-math.sin(theta), math.cos(theta)])
    b = np.asarray(poly.exterior.coords) @ n
    centre = np.array([1.0, 2.0]) @ n
    assert b.max() - centre == pytest.approx(0.7, rel=1e-12)
    assert centre - b.min() == pytest.approx(0.7, rel=1e-12)


# --------------------------------------------------------------------------- blocking


def test_blocking_threshold_is_the_corridor_width():
    # W < 4r: small; W = 4r (rho = 2r = 0.5): the sweep through the centre has no passage.
    blocking, small, widths = classify_discs([(5, 5, 0.49), (2, 2, 0.5)], R)
    assert blocking == (1,) and small == (0,)
    assert widths == pytest.approx([0.98, 1.0])


@pytest.mark.parametrize("rho, lo, hi", [(0.3, 0, 0), (0.499, 0, 0), (0.6, 0, 1), (0.75, 1, 1), (1.0, 2, 2)])
def test_criterion_against_the_planners_corridors(rho, lo, hi):
    # The planner's own slices (sweeps 2r apart, corridors +-2r): a disc with rho < 2r
    # never walls a slice off, wherever it lies; from W = 2 rho >= 6r on, some slice
    # always is; in between it depends on the disc's offset to the sweeps.
    from pontryagin_cov.coverage.sweeps import make_slices

    field = Field.rectangle(10, 10)
    counts = [sum(s.infeasible is not None
                  for s in make_slices(field, R, [Circle(x, y, rho)], theta=0.0)[0])
              for x, y in np.random.default_rng(0).uniform(1.5, 8.5, (25, 2))]
    assert (min(counts), max(counts)) == (lo, hi)
    assert (classify_discs([(5, 5, rho)], R)[0] == (0,)) == (rho >= 2 * R)


def test_touching_discs_are_one_group_whose_width_depends_on_theta():
    pair = [(5, 5, 0.3), (5, 5.6, 0.3)]  # stacked: 1.2 across horizontal sweeps, 0.6 across vertical ones
    assert classify_discs(pair, R, 0.0)[:2] == ((0, 1), ())
    assert classify_discs(pair, R, math.pi / 2)[:2] == ((), (0, 1))
    # A gap of 0.05 separates them unless min_gap asks for a wider passage.
    apart = [(5, 5, 0.3), (5, 5.65, 0.3)]
    assert classify_discs(apart, R, 0.0)[:2] == ((), (0, 1))
    assert classify_discs(apart, R, 0.0, min_gap=0.1)[:2] == ((0, 1), ())


def test_disc_touching_the_field_boundary_or_a_hole_is_blocking():
    fs = free_space(SQUARE, holes=[HOLE], discs=[(0.1, 5, 0.1), (5, 5, 0.1), (6.1, 4, 0.1), (8, 8, 0.1)],
                    radius=R)
    assert fs.blocking == (0, 2) and fs.small == (1, 3)  # disc 1 lies inside the hole: harmless


def test_free_space_areas():
    fs = free_space(Field.rectangle(10, 10), discs=[Circle(5, 5, 1.0), (2, 2, 0.1)], radius=R)
    P = [p.area for p in fs.disc_polygons]
    assert fs.blocking == (0,) and fs.small == (1,)
    assert fs.region.area == pytest.approx(100 - P[0], rel=1e-12)
    assert fs.polygon.area == pytest.approx(100 - P[0] - P[1], rel=1e-12)
    assert fs.disc_area_excess == pytest.approx(circle_area_loss(64)["circumscribed_excess"]
                                                * math.pi * (1.0 + 0.01), rel=1e-6)


# --------------------------------------------------------------------------- cells


def test_square_hole_four_cells_by_hand():
    fs = free_space(SQUARE, holes=[HOLE])
    dec = decompose(fs, 0.0)
    assert areas(dec) == pytest.approx([30.0, 9.0, 12.0, 40.0], rel=1e-12)
    assert dec.adjacency == [(0, 1), (0, 2), (1, 3), (2, 3)]
    assert [c["kind"] for c in dec.critical] == ["split", "merge"]
    assert dec.shared[(0, 1)].length == pytest.approx(3.0)
    assert dec.shared[(0, 2)].length == pytest.approx(4.0)
    assert dec.heights == pytest.approx([3.0, 3.0, 3.0, 4.0], rel=1e-12)
    assert dec.neighbours(0) == [1, 2] and dec.neighbours(3) == [1, 2]
    check_cells(dec, fs.region, 0.0)
    dec = decompose(fs, math.pi / 2)  # the same cells turned: left 30, bottom 9, top 12, right 40
    assert sorted(areas(dec)) == pytest.approx([9.0, 12.0, 30.0, 40.0], rel=1e-12)
    assert len(dec.adjacency) == 4
    check_cells(dec, fs.region, math.pi / 2)


def test_thin_cells_merged_while_monotone():
    # All but the top cell are 3 high. The bottom one joins the right one (the longer
    # shared cut, an L); the left one cannot join that (a U) and joins the top one.
    dec = decompose(free_space(SQUARE, holes=[HOLE]), 0.0, min_height=3.5)
    assert areas(dec) == pytest.approx([42.0, 49.0], rel=1e-12)
    assert dec.adjacency == [(0, 1)] and dec.heights == pytest.approx([6.0, 7.0])
    check_cells(dec, free_space(SQUARE, holes=[HOLE]).region, 0.0)


def test_u_field_three_cells_across_its_arms_one_along_them():
    fs = free_space(U_FIELD)
    dec = decompose(fs, 0.0)
    assert areas(dec) == pytest.approx([27.0, 18.0, 18.0], rel=1e-12)
    assert dec.adjacency == [(0, 1), (0, 2)]
    check_cells(dec, fs.region, 0.0)
    dec = decompose(fs, math.pi / 2)
    assert areas(dec) == pytest.approx([63.0], rel=1e-12) and dec.adjacency == []


@pytest.mark.parametrize("theta, expected", [
    (0.0, [75.0]), (math.pi / 4, [75.0]), (math.pi / 2, [75.0]),
    (3 * math.pi / 4, [12.5, 12.5, 50.0]),  # lines x + y = c > 10 meet both arms: merge at (5, 5)
])
def test_l_field(theta, expected):
    fs = free_space(L_FIELD)
    dec = decompose(fs, theta)
    assert areas(dec) == pytest.approx(expected, rel=1e-9)
    if len(expected) == 3:
        assert dec.adjacency == [(0, 2), (1, 2)]
        assert dec.critical[0]["kind"] == "merge"
    check_cells(dec, fs.region, theta)


def test_one_large_disc_radius_1_four_cells_small_disc_kept_inside():
    fs = free_space(SQUARE, discs=[(5, 5, 1.0), (2, 2, 0.1)], radius=R)
    P = fs.disc_polygons[0].area
    dec = decompose(fs)
    assert areas(dec) == pytest.approx([40.0, (20 - P) / 2, (20 - P) / 2, 40.0], rel=1e-12)
    assert dec.adjacency == [(0, 1), (0, 2), (1, 3), (2, 3)]
    assert dec.small_discs == [(1,), (), (), ()]
    check_cells(dec, fs.region, 0.0)


def test_two_discs_radius_1_seven_cells():
    fs = free_space(SQUARE, discs=[(3, 3, 1.0), (7, 7, 1.0)], radius=R)
    h = fs.disc_polygons[0].area / 2
    dec = decompose(fs)
    assert areas(dec) == pytest.approx([20, 6 - h, 14 - h, 20, 14 - h, 6 - h, 20], rel=1e-12)
    assert dec.adjacency == [(0, 1), (0, 2), (1, 3), (2, 3), (3, 4), (3, 5), (4, 6), (5, 6)]
    check_cells(dec, fs.region, 0.0)


def test_disc_radius_2_touching_the_wall_five_cells():
    fs = free_space(SQUARE, discs=[(2, 5, 2.0)], radius=R)
    q = fs.disc_polygons[0].area / 4
    dec = decompose(fs)
    # bottom, the cusp under the disc, right of it, the cusp above, top
    assert areas(dec) == pytest.approx([30, 4 - q, 32 - 2 * q, 4 - q, 30], rel=1e-12)
    assert dec.adjacency == [(0, 1), (0, 2), (2, 4), (3, 4)]
    check_cells(dec, fs.region, 0.0)


@pytest.mark.parametrize("rho", [0.1, 0.5, 1.0, 2.0])
def test_size_study_fields(rho):
    # The report's size study: 10 equal discs, centres uniform in [1, 9]^2 (discs
    # may overlap and reach the boundary), r = 0.25; two seeds, a generic direction.
    for seed in (0, 1):
        discs = [(x, y, rho) for x, y in np.random.default_rng(seed).uniform(1, 9, (10, 2))]
        fs = free_space(SQUARE, discs=discs, radius=R, theta=0.2)
        assert (fs.small == tuple(range(10))) == (rho < 2 * R)
        dec = decompose(fs)
        check_cells(dec, fs.region, 0.2, n_lines=51)
        assert order_cells(dec).unreachable == [] or rho >= 1.0


def test_random_mixed_fields():
    # Non-convex and holed fields, small and large discs mixed, random directions.
    fields = [(U_FIELD, []), (SQUARE, [HOLE]), (L_FIELD, [])]
    for seed in range(9):
        rng = np.random.default_rng(100 + seed)
        ext, holes = fields[seed % 3]
        radii = rng.choice([0.1, 0.4, 1.0], 6)
        discs = [(x, y, r) for (x, y), r in zip(rng.uniform(0.5, 9.5, (6, 2)), radii)]
        theta = float(rng.uniform(0, math.pi))
        fs = free_space(ext, holes=holes, discs=discs, radius=R, theta=theta)
        for min_height in (0.0, 2 * R):
            dec = decompose(fs, min_height=min_height)
            assert sum(c.area for c in dec.cells) == pytest.approx(fs.region.area, rel=1e-9)
            assert all(is_monotone(c, theta) for c in dec.cells)
            order = order_cells(dec)
            assert sorted(order.order + order.unreachable) == list(range(len(dec.cells)))


def test_everything_blocked_leaves_no_cells():
    fs = free_space([(0, 0), (1, 0), (1, 1), (0, 1)], discs=[(0.5, 0.5, 2.0)], radius=R)
    dec = decompose(fs)
    assert dec.cells == [] and dec.area == 0.0
    assert order_cells(dec).order == []


def test_doctests():
    import doctest

    import pontryagin_cov.coverage.cell_order as order
    import pontryagin_cov.coverage.decomposition as mod
    import pontryagin_cov.coverage.polygons as polygons

    for m in (mod, order, polygons):
        assert doctest.testmod(m).failed == 0


@pytest.mark.parametrize("holes, discs, theta, expected", [
    # Two holes with one bottom height: one cut under both.
    ([[(2, 3), (4, 3), (4, 6), (2, 6)], [(6, 3), (8, 3), (8, 6), (6, 6)]], [], 0.0, [30, 6, 6, 6, 40]),
    # Two holes touching at a corner (4, 6).
    ([[(2, 3), (4, 3), (4, 6), (2, 6)], [(4, 6), (6, 6), (6, 8), (4, 8)]], [], 0.0, [30, 6, 18, 8, 8, 20]),
    # A triangular hole: its bottom and top are vertices, its right corner is not critical.
    ([[(1, 3), (4, 5), (1, 7)]], [], 0.0, [30, 4, 30, 30]),
])
def test_degenerate_critical_heights(holes, discs, theta, expected):
    fs = free_space(SQUARE, holes=holes, discs=discs, radius=R)
    dec = decompose(fs, theta)
    assert areas(dec) == pytest.approx(expected, rel=1e-12)
    check_cells(dec, fs.region, theta, n_lines=51)


def test_overlapping_discs_with_one_top_height():
    # The notches between them, under the common tangent at y = 6 and over y = 4, are cells.
    fs = free_space(SQUARE, discs=[(3, 5, 1.0), (4.5, 5, 1.0)], radius=R)
    dec = decompose(fs)
    assert [c["kind"] for c in dec.critical] == ["split", "split", "merge", "merge"]
    # bottom; left of the pair, the lower notch, right of it; the upper notch; top
    assert dec.adjacency == [(0, 1), (0, 2), (0, 3), (1, 5), (3, 5), (4, 5)]
    assert areas(dec)[2] == pytest.approx(areas(dec)[4], rel=1e-9) and 0 < areas(dec)[2] < 0.2
    check_cells(dec, fs.region, 0.0, n_lines=51)


def test_hole_and_large_discs_rotated_sweeps():
    discs = [(x, y, 1.0) for x, y in np.random.default_rng(1).uniform(1, 9, (10, 2))]
    fs = free_space(SQUARE, discs=discs, radius=R, theta=0.4)
    dec = decompose(fs)
    assert len(dec.cells) == 25
    check_cells(dec, fs.region, 0.4, n_lines=101)


# --------------------------------------------------------------------------- order


def brute_force(D, start, nodes):
    rest = [v for v in nodes if v != start]
    return min(sum(D[a, b] for a, b in zip((start,) + p, p)) for p in itertools.permutations(rest))


def test_exact_order_matches_brute_force_and_walk_is_a_walk():
    fs = free_space(SQUARE, discs=[(3, 3, 1.0), (7, 7, 1.0)], radius=R)
    dec = decompose(fs)
    for start in (0, 3, 5):
        o = order_cells(dec, start=start)
        assert o.method == "exact" and o.order[0] == start
        assert sorted(o.order) == list(range(7))
        assert o.cost == pytest.approx(brute_force(o.distances, start, range(7)), rel=1e-12)
        adj = set(dec.adjacency)
        assert all((min(a, b), max(a, b)) in adj for a, b in zip(o.walk[:-1], o.walk[1:]))
        h = order_cells(dec, start=start, exact_limit=0)
        assert h.method == "heuristic" and sorted(h.order) == list(range(7))
        assert h.cost >= o.cost - 1e-12


def test_the_local_search_of_the_cell_order_reports_its_moves():
    """Beyond 12 cells the order is a local search whose length is not known in advance:
    it reports each improving move (a count with no total, the progress line's), over
    both of its seeds, and reporting changes nothing."""
    from pontryagin_cov import _progress
    from pontryagin_cov.coverage.cell_order import MOVES_STAGE

    discs = [(2, 2, 0.6), (5, 5, 0.8), (7, 2, 0.5), (3, 7, 0.7), (8, 7, 0.6), (5, 1.5, 0.4)]
    dec = decompose(free_space(SQUARE, discs=discs, theta=1.1), 1.1)
    events = []
    with _progress.reporting(lambda *e: events.append(e)):
        o = order_cells(dec)
    assert len(dec.cells) == 19 and o.method == "heuristic"
    assert events == [("cell order", 0, None)] + [(MOVES_STAGE, k, None) for k in range(1, 17)]
    assert order_cells(dec).order == o.order


def test_order_cost_by_hand_on_the_hole_field():
    dec = decompose(free_space(SQUARE, holes=[HOLE]), 0.0)
    o = order_cells(dec, start=(0.5, 0.5), metric="centroid")
    c = [np.array(cell.centroid.coords[0]) for cell in dec.cells]
    d = lambda i, j: float(np.hypot(*(c[i] - c[j])))  # noqa: E731
    # From the bottom: bottom, left, top, right or bottom, right, top, left.
    best = min(d(0, 1) + d(1, 3) + d(3, 2), d(0, 2) + d(2, 3) + d(3, 1))
    assert o.cost == pytest.approx(best, rel=1e-12)
    assert o.unreachable == []


def test_unreachable_cells_reported():
    free = MultiPolygon([box(0, 0, 2, 2), box(3, 0, 5, 2)])
    o = order_cells(decompose(free, 0.0))
    assert o.order == [0] and o.unreachable == [1]


# --------------------------------------------------------------------------- directions


def test_cell_direction_msa_beats_global_on_a_tall_strip():
    cell = box(0, 0, 2, 8)
    res = cell_direction(cell, R, 0.0)
    assert res.source == "msa" and res.theta_msa == pytest.approx(math.pi / 2)
    assert res.global_ == pytest.approx({"n_sweeps": 16, "length": 32.0, "turns": 15,
                                         "cost": 32 + 15 * math.pi * R})
    assert res.msa == pytest.approx({"n_sweeps": 4, "length": 32.0, "turns": 3,
                                     "cost": 32 + 3 * math.pi * R})
    # Along the long side already: the global direction stays.
    assert cell_direction(box(0, 0, 8, 2), R, 0.0).source == "global"


def test_msa_direction_skipped_where_the_cell_is_not_monotone():
    # The L's MSA (an edge direction) is admissible only where the L is monotone.
    L = free_space(L_FIELD).region
    assert not is_monotone(L, 3 * math.pi / 4) and is_monotone(L, 0.0)
    res = cell_direction(L, R, 0.0)
    assert is_monotone(L, res.theta)
    assert sweep_cost(L, R, 0.0)["n_sweeps"] == 20
    # A U 12 wide and 9 high: narrowest across horizontal sweeps, which meet both
    # arms; the admissible direction is the vertical one.
    wide_u = Polygon([(0, 0), (12, 0), (12, 9), (8, 9), (8, 3), (4, 3), (4, 9), (0, 9)])
    res = cell_direction(wide_u, R, math.pi / 2)
    assert not res.msa_monotone and res.theta_msa == pytest.approx(math.pi / 2)
    assert res.source == "global" and res.msa == res.global_


def test_global_direction_sum_of_cell_altitudes():
    # U: across its arms 3 + 6 + 6 = 15, along them one cell 9 wide.
    theta, table = sweep_direction(free_space(U_FIELD))
    assert theta == math.pi / 2
    np.testing.assert_allclose(table, [[0.0, 15.0, 3.0], [math.pi / 2, 9.0, 1.0]], rtol=1e-12)
    # Square with a square hole: 3 + 3 + 3 + 4 both ways, the tie goes to 0.
    theta, table = sweep_direction(free_space(SQUARE, holes=[HOLE]))
    assert theta == 0.0 and table[:, 1] == pytest.approx([13.0, 13.0])
    # A 4 x 10 strip with a blocking disc of radius 1 in the middle: 4 + 2 + 2 + 4 or 1 + 2 + 2 + 1.
    theta, table = sweep_direction(free_space([(0, 0), (4, 0), (4, 10), (0, 10)], discs=[(2, 5, 1.0)],
                                              radius=R))
    assert theta == math.pi / 2 and table[:, 1] == pytest.approx([12.0, 6.0], rel=1e-12)


# --------------------------------------------------------------------------- input


def test_geojson_round_trip_polygon_feature_collection():
    ext, holes = parse_polygon({"vertices": SQUARE, "holes": [HOLE]})
    for obj in (to_geojson(ext, holes), to_geojson(ext, holes, feature=True),
                {"type": "FeatureCollection", "features": [to_geojson(ext, holes, feature=True)]}):
        e2, h2 = parse_polygon(json.dumps(obj))
        np.testing.assert_array_equal(e2, ext)
        assert len(h2) == 1
        np.testing.assert_array_equal(h2[0], holes[0])
    g = to_geojson(ext, holes)
    assert g["coordinates"][0][0] == g["coordinates"][0][-1]  # closed rings
    one_part = {"type": "MultiPolygon", "coordinates": [g["coordinates"]]}
    np.testing.assert_array_equal(parse_polygon(one_part)[0], ext)
    with_altitude = {"type": "Polygon", "coordinates": [[c + [100.0] for c in r] for r in g["coordinates"]]}
    np.testing.assert_array_equal(parse_polygon(with_altitude)[0], ext)  # positions may carry z
    ring = np.array(g["coordinates"][0])
    assert np.sum(ring[:-1, 0] * ring[1:, 1] - ring[1:, 0] * ring[:-1, 1]) > 0  # exterior CCW
    hole = np.array(g["coordinates"][1])
    assert np.sum(hole[:-1, 0] * hole[1:, 1] - hole[1:, 0] * hole[:-1, 1]) < 0  # hole CW


def test_parse_accepts_clockwise_open_rings_and_files(tmp_path):
    ext, holes = parse_polygon(U_FIELD[::-1] + [U_FIELD[-1]])  # clockwise, closed
    assert ext.shape == (8, 2) and holes == []
    assert Polygon(ext).exterior.is_ccw and Polygon(ext).area == pytest.approx(63.0)
    path = tmp_path / "u.geojson"
    path.write_text(json.dumps(to_geojson(ext)))
    np.testing.assert_array_equal(load_polygon(path)[0], ext)


def test_bow_tie_refused_naming_the_crossing_edges():
    with pytest.raises(ValueError) as err:
        parse_polygon([(0, 0), (1, 1), (1, 0), (0, 1)])
    assert str(err.value) == ("`data` is not a simple polygon: edge 0 ((0, 0) -> (1, 1)) and "
                              "edge 2 ((1, 0) -> (0, 1)) meet at (0.5, 0.5).")
    assert ring_crossings([(0, 0), (1, 1), (1, 0), (0, 1)]) == [(0, 2, (0.5, 0.5))]
    with pytest.raises(ValueError, match=r"`holes\[0\]` is not a simple polygon: edge 0"):
        free_space(SQUARE, holes=[[(1, 1), (3, 3), (3, 1), (1, 3)]])
    with pytest.raises(ValueError, match="`exterior` is not a simple polygon"):
        free_space([(0, 0), (1, 1), (1, 0), (0, 1)])


@pytest.mark.parametrize("data, match", [
    ("{not json", "`data` is not valid JSON"),
    ({"type": "MultiPolygon", "coordinates": [[], []]}, "`data` is a MultiPolygon of 2 parts"),
    ({"type": "Polygon", "coordinates": []}, "`data['coordinates']` must be a non-empty list of rings"),
    ({"type": "Point", "coordinates": [0, 0]}, "`data` has GeoJSON type 'Point'"),
    ({"type": "FeatureCollection", "features": []}, "`data['features']` must hold exactly one"),
    ({"type": "Feature", "geometry": None}, "`data['geometry']` must be a GeoJSON geometry"),
    ([[0, 0], [1, 0]], "`data` needs at least 3 distinct vertices"),
    ({"type": "Polygon", "coordinates": [[[0, 0], [4, 0], [4, 4], [0, 4]], [[3, 3], [5, 3], [5, 5], [3, 5]]]},
     "`data['coordinates'][1]` must lie inside `data['coordinates'][0]`"),
    ({"type": "Polygon", "coordinates": [[[0, 0], [9, 0], [9, 9], [0, 9]], [[1, 1], [4, 1], [4, 4], [1, 4]],
                                         [[3, 3], [6, 3], [6, 6], [3, 6]]]},
     "`data['coordinates'][2]` overlaps `data['coordinates'][1]`"),
    ({"vertices": [[0, 0], [1, 0], [0, "a"]]}, "`data['vertices']` must be a sequence of"),
    ({"vertices": SQUARE, "holes": [[(1, 1), (3, 3), (3, 1), (1, 3)]]},
     "`data['holes'][0]` is not a simple polygon: edge 0 ((1, 1) -> (3, 3)) and edge 2"),
    ({"shape": []}, "`data` needs a 'vertices' key"),
    # A spike touching the bottom edge: the touching edges are named.
    ([[0, 0], [2, 0], [2, 2], [1, 0], [0, 2]], "edge 0 ((0, 0) -> (2, 0)) and edge 2 ((2, 2) -> (1, 0)) "
                                               "meet at (1, 0)"),
])
def test_bad_input_named(data, match):
    with pytest.raises(ValueError) as err:
        parse_polygon(data)
    assert match in str(err.value)


# --------------------------------------------------------------------------- coverable


def test_pocket_of_known_area():
    # Four right-angle corners no footprint reaches, (4 - pi) r^2 in all, plus what the
    # buffer's inscribed 256-gon misses of the rounding circle.
    corners = (4 - math.pi) * R**2 + circle_area_loss(64)["inscribed_loss"] * math.pi * R**2
    free = MultiPolygon([box(0, 0, 6, 6), box(7, 2, 9, 4)])
    cov = coverable_area(free, R, (0.5, 0.5))
    assert cov.area == pytest.approx(36 - corners, rel=1e-12)
    assert [a for _, a in cov.pockets] == pytest.approx([4 - corners], rel=1e-12)
    assert cov.unreachable_area == pytest.approx(2 * corners, rel=1e-9)
    assert cov.fraction == pytest.approx((36 - corners) / 40, rel=1e-12)
    # Starting in the pocket swaps the two; no start: the largest region.
    assert coverable_area(free, R, (8, 3)).area == pytest.approx(4 - corners, rel=1e-12)
    assert coverable_area(free, R, None).area == pytest.approx(36 - corners, rel=1e-12)


def test_pocket_behind_a_neck_narrower_than_the_footprint():
    dumbbell = [(0, 0), (6, 0), (6, 2.9), (7, 2.9), (7, 2), (9, 2), (9, 4), (7, 4),
                (7, 3.1), (6, 3.1), (6, 6), (0, 6)]
    fs = free_space(dumbbell)
    cov = coverable_area(fs, R, (0.5, 0.5))
    corners = (4 - math.pi) * R**2
    assert len(cov.pockets) == 1
    # The footprint reaches a little into the 0.2 x 1 neck from either side.
    assert 4 - corners - 1e-5 < cov.pocket_area < 4 - corners + 0.1
    assert 36 - corners - 1e-5 < cov.area < 36 - corners + 0.1
    assert cov.area + cov.pocket_area + cov.unreachable_area == pytest.approx(40.2, rel=1e-9)


def test_disc_walling_off_a_strip():
    fs = free_space([(0, 0), (10, 0), (10, 4), (0, 4)], discs=[(5, 2, 2.0)], radius=R)
    cov = coverable_area(fs, R, (0.0, 2.0))
    half = 20 - fs.disc_polygons[0].area / 2
    assert len(cov.pockets) == 1
    assert cov.area == pytest.approx(cov.pocket_area, rel=1e-9)  # mirror images
    # Each side loses two cusps between the wall and the disc (footprint centre at
    # height r, distance rho + r from the disc's centre) and two field corners.
    rho = 2.0
    alpha = math.acos((rho - R) / (rho + R))
    cusp = (2 * math.sqrt(rho * R) * (rho + R) - alpha * rho**2 - (math.pi - alpha) * R**2) / 2
    expected = half - 2 * cusp - (4 - math.pi) * R**2 / 2
    assert cov.pocket_area == pytest.approx(expected, abs=2e-3)  # the polygons' own error
    assert cov.unreachable_area == pytest.approx(4 * cusp + (4 - math.pi) * R**2, abs=4e-3)
    # The slice planner's model (the centre keeps out of the discs, the footprint may
    # overhang them) covers the whole left half, and from the cusps' tips a sliver
    # across the touching points.
    cov0 = coverable_area(fs, R, (0.0, 2.0), clearance=0.0)
    assert half - 1e-9 < cov0.area < half + 5e-3 and cov0.start_distance == 0.0


def _documented(doc, section):
    """Entry names of a numpydoc section (``a, b : type`` lines, unindented)."""
    lines, out, title = doc.splitlines(), [], None
    for line, nxt in zip(lines, lines[1:] + [""]):
        if line.strip() and set(nxt.strip()) == {"-"} and len(nxt.strip()) == len(line.strip()):
            title = line.strip()
        elif title == section and line.strip() and not line.startswith((" ", "\t")) \
                and set(line.strip()) != {"-"}:
            out += [n.strip().lstrip("*") for n in line.split(" : ")[0].split(",")]
    return out


def test_every_argument_is_an_entry_of_its_parameters_section():
    import dataclasses
    import inspect

    import pontryagin_cov.coverage.cell_order as order
    import pontryagin_cov.coverage.decomposition as mod
    import pontryagin_cov.coverage.polygons as polygons

    for mod_, name in [(m, n) for m in (mod, order, polygons) for n in m.__all__]:
        obj = getattr(mod_, name)
        doc = inspect.getdoc(obj) or ""
        assert doc, f"{name} has no docstring"
        if not callable(obj):
            continue
        args = [p for p in inspect.signature(obj).parameters if p not in ("self", "cls")]
        section = "Attributes" if dataclasses.is_dataclass(obj) else "Parameters"
        documented = _documented(doc, section)
        assert [a for a in args if a not in documented] == [], name
        if section == "Parameters":
            assert [d for d in documented if d not in args] == [], name
