"""Moving discs: ``Circle(..., velocity=(vx, vy))`` and ``SliceProblem(..., t0=T)``."""

import numpy as np
import pytest

from pontryagin_cov import Circle, SliceProblem, solve_indirect
from pontryagin_cov.ocp.verify import dense_violation

OBSTACLE_SLICE = dict(x0=[0, 0.375, 1, 0], xf=[10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625))


def _fields(res):
    return (res.tf, res.cost, res.max_violation, res.message, res.x.tobytes(), res.lam.tobytes())


def test_circle_centre_moves_with_absolute_time():
    c = Circle(5, 0.3, 0.15, velocity=(2, -1))
    assert c.moving
    assert c.centre(1.5) == (8.0, -1.2)
    assert c.distance(8.0, -1.2 + 0.15, 1.5) == pytest.approx(0.0, abs=1e-15)
    assert not Circle(5, 0.3, 0.15).moving
    assert Circle(5, 0.3, 0.15).velocity == (0.0, 0.0)


@pytest.mark.parametrize("velocity, error", [("ab", TypeError), ((1,), ValueError),
                                             ((np.nan, 0), ValueError), ((True, 0), TypeError)])
def test_bad_velocity_names_the_argument(velocity, error):
    with pytest.raises(error, match="Circle.velocity"):
        Circle(1, 1, 1, velocity=velocity)


@pytest.mark.parametrize("t0, error", [("1", TypeError), (np.inf, ValueError), (None, TypeError)])
def test_bad_t0_names_the_argument(t0, error):
    with pytest.raises(error, match="t0"):
        SliceProblem(**OBSTACLE_SLICE, t0=t0)


def test_slice_sees_the_disc_where_it_is_at_t0():
    disc = Circle(1, 0.3, 0.15, velocity=(0.5, 0.0))
    p = SliceProblem(**OBSTACLE_SLICE, obstacles=[disc], t0=8.0)
    c = p.constraints[-1]
    assert c.kind == "moving circle"
    assert c.params == (5.0, 0.3, 0.15, 0.5, 0.0)   # the centre at t0 = 8, and the velocity
    assert c.centre(2.0) == (6.0, 0.3)
    # x0 inside the disc at the slice's start is refused, named
    with pytest.raises(ValueError, match="`x0`.*inside obstacle 0 at t = 0"):
        SliceProblem(**dict(OBSTACLE_SLICE, x0=[5, 0.3, 1, 0]), obstacles=[disc], t0=8.0)
    # with a fixed tf, xf inside the disc at tf is refused too
    with pytest.raises(ValueError, match="`xf`.*inside obstacle 0 at t = 4"):
        SliceProblem(**dict(OBSTACLE_SLICE, xf=[7, 0.3, 1, 0]), obstacles=[disc], t0=8.0, tf=4.0)


def test_violation_needs_the_time_of_each_point():
    p = SliceProblem(**OBSTACLE_SLICE, obstacles=[Circle(5, 0.3, 0.15, velocity=(1, 0))])
    with pytest.raises(ValueError, match="`t`"):
        p.violation([5.0], [0.3])
    # the point (6, 0.3) is the disc's centre at t = 1 only
    assert p.violation([6.0], [0.3], [1.0]) == pytest.approx(0.15, abs=1e-15)
    assert p.violation([6.0], [0.3], [0.0]) == 0.0


def test_velocity_zero_is_the_static_disc_byte_for_byte():
    static = solve_indirect(SliceProblem(**OBSTACLE_SLICE, obstacles=[Circle(5, 0.30, 0.15)]))
    zero = solve_indirect(SliceProblem(**OBSTACLE_SLICE, t0=3.0,
                                       obstacles=[Circle(5, 0.30, 0.15, velocity=(0, 0))]))
    assert _fields(zero) == _fields(static)
    assert static.tf == pytest.approx(5.88029829, abs=1e-8)
    assert repr(Circle(5, 0.30, 0.15, velocity=(0, 0))) == "Circle(x=5.0, y=0.3, r=0.15)"


def test_dense_check_measures_the_disc_at_each_instant():
    # a straight path x1 = t along x2 = 0.3, a disc on that line moving with it:
    # at rest it would be crossed; moving at speed 1 from x1 = 3 it stays 3 - 0.15 ahead
    p = SliceProblem(**OBSTACLE_SLICE, obstacles=[Circle(3, 0.3, 0.15, velocity=(1, 0))])
    path = lambda t: np.vstack([t, np.full_like(t, 0.3)])  # noqa: E731
    worst, per = dense_violation(p, path, 5.0)
    assert worst == 0.0
    assert per["obstacle 0"][0] == pytest.approx(3.0 - 0.15, abs=1e-12)
    q = SliceProblem(**OBSTACLE_SLICE, obstacles=[Circle(3, 0.3, 0.15)])
    assert dense_violation(q, path, 5.0)[0] == pytest.approx(0.15, abs=1e-9)
