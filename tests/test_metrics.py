"""Coverage metrics on cases with analytic answers."""

import math

import numpy as np
import pytest

from pontryagin_cov.coverage.field import Field
from pontryagin_cov.coverage.metrics import coverage_metrics, max_penetration, path_length
from pontryagin_cov.ocp.problem import Circle


def line(x0, y0, x1, y1, m=50):
    return np.vstack([np.linspace(x0, x1, m), np.linspace(y0, y1, m)])


def inscribed_polygon_area(r, quad_segs=64):
    """Area of the regular 4*quad_segs-gon shapely uses for a disc of radius r."""
    n = 4 * quad_segs
    return 0.5 * n * r**2 * math.sin(2 * math.pi / n)


def test_square_with_two_width_2_swaths_is_covered_exactly():
    f = Field.rectangle(4, 4)
    m = coverage_metrics(f, 1.0, [line(0, 1, 4, 1), line(4, 3, 0, 3)])
    assert m.free_area == pytest.approx(16.0, rel=1e-15)
    assert m.cumulative["coverage_fraction"] == pytest.approx([0.5, 1.0], rel=1e-12)
    assert m.area_covered == pytest.approx(16.0, rel=1e-12)
    assert m.overlap == pytest.approx(0.0, abs=1e-9)
    assert m.path_length == pytest.approx(8.0, rel=1e-15)
    assert m.slice_area == pytest.approx([8.0, 8.0], rel=1e-12)


def test_three_swaths_half_overlapping_give_half_three_quarters_one():
    # Fields2Cover's case: a 4 x 4 square and width-2 swaths at y = 1, 2, 3.
    f = Field.rectangle(4, 4)
    m = coverage_metrics(f, 1.0, [line(0, y, 4, y) for y in (1, 2, 3)])
    assert m.cumulative["coverage_fraction"] == pytest.approx([0.5, 0.75, 1.0], rel=1e-12)
    # 3 x 8 covered in sum, 16 in union.
    assert m.overlap == pytest.approx(8.0, rel=1e-12)


def test_report_rectangle_50_sweeps_full_coverage_no_overlap():
    f = Field.rectangle(10, 10)
    r = 0.1
    ys = r + 2 * r * np.arange(50)
    paths = [line(0, y, 10, y) if k % 2 == 0 else line(10, y, 0, y) for k, y in enumerate(ys)]
    m = coverage_metrics(f, r, paths, tf=[5.0] * 50, energy=[1.0] * 50, cost=[3.0] * 50)
    assert m.coverage_fraction == pytest.approx(1.0, abs=1e-6)
    assert m.overlap == pytest.approx(0.0, abs=1e-6)
    assert m.time == pytest.approx(250.0)
    assert m.energy == pytest.approx(50.0)
    assert m.cost == pytest.approx(150.0)
    assert m.cumulative["area"] == pytest.approx(2 * r * 10 * np.arange(1, 51), rel=1e-9)
    assert m.cumulative["time"] == pytest.approx(5.0 * np.arange(1, 51))


def test_obstacle_is_removed_from_free_and_covered_area():
    f = Field.rectangle(4, 4)
    ob = Circle(2.0, 1.0, 0.5)
    m = coverage_metrics(f, 1.0, [line(0, 1, 4, 1, m=101), line(0, 3, 4, 3)], [ob])
    hole = inscribed_polygon_area(0.5)
    assert m.obstacle_area == pytest.approx(hole, rel=1e-12)
    # The inscribed polygon is within the documented 1.6e-4 of the disc.
    assert m.obstacle_area == pytest.approx(math.pi * 0.25, rel=1.6e-4)
    assert m.free_area == pytest.approx(16.0 - hole, rel=1e-12)
    assert m.coverage_fraction == pytest.approx(1.0, rel=1e-12)
    # The first path runs through the centre: penetration r.
    assert m.max_penetration == pytest.approx(0.5, rel=1e-12)


def test_missing_slices_cover_nothing_and_add_nothing():
    f = Field.rectangle(4, 4)
    m = coverage_metrics(
        f, 1.0, [line(0, 1, 4, 1), None], tf=[2.0, None], energy=[0.5, None], cost=[1.0, None]
    )
    assert m.n_slices == 2 and m.n_covered == 1
    assert m.coverage_fraction == pytest.approx(0.5, rel=1e-12)
    assert m.time == pytest.approx(2.0) and m.energy == pytest.approx(0.5)
    assert m.cumulative["area"] == pytest.approx([8.0, 8.0], rel=1e-12)


def test_connectors_count_as_turns_and_optionally_as_coverage():
    f = Field.rectangle(4, 4)
    paths = [line(0, 1, 4, 1), line(4, 3, 0, 3)]
    conn = [line(4, 1, 4, 3, m=2)]
    m = coverage_metrics(f, 1.0, paths, connectors=conn)
    assert m.n_turns == 1 and m.connector_length == pytest.approx(2.0)
    assert m.overlap == pytest.approx(0.0, abs=1e-9)
    mc = coverage_metrics(f, 1.0, paths, connectors=conn, include_connectors=True)
    assert mc.area_covered == pytest.approx(16.0, rel=1e-12)
    # The connector's swath in the field: [3, 4] x [1, 3] plus two quarter discs,
    # all already covered, so all of it is overlap (discs as inscribed polygons).
    assert mc.overlap == pytest.approx(2.0 + math.pi / 2, rel=1.6e-4)


def test_path_ratio_of_a_detour():
    f = Field.rectangle(4, 4)
    detour = np.array([[0.0, 2.0, 4.0], [1.0, 1.0 + 1.5, 1.0]])
    m = coverage_metrics(f, 0.5, [detour], reference_path_length=4.0)
    assert m.path_length == pytest.approx(2 * 2.5, rel=1e-15)
    assert m.path_ratio == pytest.approx(5.0 / 4.0, rel=1e-15)


def test_helpers():
    assert path_length(line(0, 0, 3, 4, m=7)) == pytest.approx(5.0)
    assert max_penetration(np.array([[0.0], [0.0]]), [Circle(0.3, 0.4, 1.0)]) == pytest.approx(0.5)
    assert max_penetration(np.array([[5.0], [0.0]]), [Circle(0.0, 0.0, 1.0)]) == 0.0


def test_bad_inputs_name_the_argument():
    f = Field.rectangle(4, 4)
    with pytest.raises(ValueError, match="`radius`"):
        coverage_metrics(f, 0.0, [line(0, 1, 4, 1)])
    with pytest.raises(ValueError, match=r"`paths\[0\]`"):
        coverage_metrics(f, 1.0, [np.zeros((3, 4))])
    with pytest.raises(ValueError, match="`tf`"):
        coverage_metrics(f, 1.0, [line(0, 1, 4, 1)], tf=[1.0, 2.0])
