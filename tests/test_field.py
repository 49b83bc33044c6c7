"""Field, obstacles and the MSA sweep direction (report eq. 17)."""

import json
import math

import numpy as np
import pytest

from pontryagin_cov.coverage.field import (
    Field,
    as_obstacles,
    check_obstacles,
    load_obstacles,
    msa_cost,
    msa_direction,
    random_obstacles,
    width,
)
from pontryagin_cov.ocp.problem import Circle


def random_convex_polygon(rng, n):
    """Convex hull of random points: a random convex polygon with n corners or fewer."""
    from scipy.spatial import ConvexHull

    pts = rng.normal(size=(n, 2)) * rng.uniform(0.5, 3.0, size=2)
    hull = ConvexHull(pts)
    return pts[hull.vertices]


def test_rectangle_area_bounds_and_orientation():
    f = Field.rectangle(4.0, 3.0, origin=(1.0, 2.0))
    assert f.area == pytest.approx(12.0, rel=1e-15)
    assert f.bounds == (1.0, 2.0, 5.0, 5.0)
    # Clockwise input is reoriented counter-clockwise.
    g = Field([(0, 0), (0, 3), (4, 3), (4, 0)])
    assert g.area == pytest.approx(12.0)
    e = g.edges
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    assert np.all(cross > 0)


def test_collinear_and_closing_vertices_removed():
    f = Field([(0, 0), (1, 0), (2, 0), (2, 2), (0, 2), (0, 0)])
    assert f.vertices.shape == (4, 2)
    assert f.area == pytest.approx(4.0)


@pytest.mark.parametrize(
    "vertices",
    [
        [(0, 0), (1, 1), (1, 0), (0, 1)],  # bow tie
        [(0, 0), (1, 0)],  # too few
        [(0, 0), (1, 1), (2, 2)],  # no area
    ],
)
def test_self_intersecting_or_degenerate_field_refused(vertices):
    with pytest.raises(ValueError, match="`vertices`"):
        Field(vertices)


def test_pentagram_refused():
    ang = np.pi / 2 + 4 * np.pi / 5 * np.arange(5)
    with pytest.raises(ValueError, match="`vertices`"):
        Field(np.c_[np.cos(ang), np.sin(ang)])


def test_rectangle_refuses_bad_sizes():
    with pytest.raises(ValueError, match="`width`"):
        Field.rectangle(0, 1)
    with pytest.raises(ValueError, match="`height`"):
        Field.rectangle(1, -2)


def test_width_of_rectangle_and_circle_cost_is_constant():
    f = Field.rectangle(10.0, 4.0)
    assert width(f.vertices, 0.0) == pytest.approx(4.0)
    assert width(f.vertices, np.pi / 2) == pytest.approx(10.0)
    # Diagonal sweep lines: the width is the projection on (-sin, cos).
    t = np.pi / 4
    assert f.width(t) == pytest.approx((10.0 + 4.0) / math.sqrt(2))
    obs = [Circle(5, 2, 0.3), Circle(2, 2, 0.2)]
    th = np.linspace(0, np.pi, 7)
    assert msa_cost(f, obs, th) - f.width(th) == pytest.approx(np.full(7, 1.0))


def test_square_reports_tie_at_0_and_90_degrees():
    res = msa_direction(Field.rectangle(10, 10), [Circle(5, 5, 0.2)])
    assert np.degrees(res.ties) == pytest.approx([0.0, 90.0], abs=1e-12)
    assert res.theta == 0.0
    assert res.S == pytest.approx(10.0 + 0.4)
    assert res.normal == pytest.approx([0.0, 1.0])


def test_long_rectangle_sweeps_along_its_length():
    # A 10 x 2 rectangle rotated by 30 degrees: the sweep lines run along the long side.
    a = np.radians(30.0)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    v = (R @ np.array([[0, 10, 10, 0], [0, 0, 2, 2]], dtype=float)).T
    res = msa_direction(Field(v))
    assert res.theta_deg == pytest.approx(30.0, abs=1e-9)
    assert res.ties.size == 1
    assert res.S == pytest.approx(2.0, rel=1e-12)


def test_regular_hexagon_has_three_tied_directions():
    ang = np.linspace(0, 2 * np.pi, 7)[:-1]
    res = msa_direction(Field(np.c_[np.cos(ang), np.sin(ang)]))
    assert np.degrees(res.ties) == pytest.approx([0.0, 60.0, 120.0], abs=1e-9)
    assert res.S == pytest.approx(math.sqrt(3.0), rel=1e-12)


@pytest.mark.parametrize("seed", range(12))
def test_msa_matches_brute_force_scan(seed):
    rng = np.random.default_rng(seed)
    poly = random_convex_polygon(rng, int(rng.integers(3, 12)))
    field = Field(poly)
    obs = [Circle(*field.vertices.mean(axis=0), 0.01)]
    res = msa_direction(field, obs)
    scan = np.radians(np.arange(0.0, 180.0, 0.1))
    s_scan = msa_cost(field, obs, scan)
    # Exactness: no scanned direction beats the candidate minimum ...
    assert s_scan.min() >= res.S - 1e-12 * res.S
    # ... and the scan comes within its resolution of it: |dS/dtheta| is at most
    # the diameter, and some grid point lies within 0.05 degree of theta*.
    diam = max(np.hypot(*(p - q)) for p in field.vertices for q in field.vertices)
    assert s_scan.min() - res.S <= diam * np.radians(0.05) + 1e-12
    # The reported minimiser is a genuine minimiser of the same formula.
    assert msa_cost(field, obs, res.theta) == pytest.approx(res.S, rel=1e-15)
    assert np.all(msa_cost(field, obs, res.ties) <= res.S * (1 + 1e-9))


def test_obstacles_from_list_dicts_triples_and_json(tmp_path):
    obs = as_obstacles([Circle(1, 2, 0.5), {"x": 3, "y": 4, "r": 0.25}, (5, 6, 0.1)])
    assert obs == (Circle(1, 2, 0.5), Circle(3, 4, 0.25), Circle(5, 6, 0.1))
    p = tmp_path / "obs.json"
    p.write_text(json.dumps([{"x": 3, "y": 4, "r": 0.25}]))
    assert load_obstacles(p) == (Circle(3, 4, 0.25),)


@pytest.mark.parametrize(
    "bad, match",
    [
        ([{"x": 1, "y": 1, "r": 0.0}], r"`obstacles\[0\]`"),
        ([(1, 1, 0.1), {"x": 1, "y": 1}], r"`obstacles\[1\]`"),
        ([(1, 1, -0.2)], r"`obstacles\[0\]`"),
    ],
)
def test_bad_obstacles_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        as_obstacles(bad)


def test_obstacles_outside_field_refused():
    f = Field.rectangle(10, 10)
    with pytest.raises(ValueError, match=r"`obstacles\[1\]`.*outside"):
        check_obstacles(f, [(5, 5, 1), (11, 5, 0.5)])
    with pytest.raises(ValueError, match=r"`obstacles\[0\]`.*reaches outside"):
        check_obstacles(f, [(0.2, 5, 0.5)])
    # Touching the boundary is allowed.
    assert check_obstacles(f, [(0.5, 5, 0.5)]) == (Circle(0.5, 5, 0.5),)


def test_random_obstacles_follow_the_report_distribution():
    obs = random_obstacles(Field.rectangle(10, 10), 2000, seed=1)
    xy = np.array([(o.x, o.y) for o in obs])
    r = np.array([o.r for o in obs])
    assert xy.min() >= 1.0 and xy.max() <= 9.0
    assert r.max() <= math.sqrt(0.06)
    # r^2 / 0.06 is U(0, 1): mean 1/2, variance 1/12 (sampling error ~ 0.0065 and 0.0026 at 4 sigma).
    u = r**2 / 0.06
    assert abs(u.mean() - 0.5) < 4 * math.sqrt(1 / 12 / 2000)
    assert abs(xy.mean() - 5.0) < 4 * math.sqrt(64 / 12 / 4000)
    # Reproducible from the seed.
    square = Field.rectangle(10, 10)
    assert random_obstacles(square, 5, seed=7) == random_obstacles(square, 5, seed=7)
    assert random_obstacles(square, 5, seed=7) != random_obstacles(square, 5, seed=8)
    with pytest.raises(ValueError, match="`n`"):
        random_obstacles(square, -1)
