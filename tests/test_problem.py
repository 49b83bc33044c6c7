"""Input validation of SliceProblem and Circle: every bad input names its argument."""

import numpy as np
import pytest

from pontryagin_cov import Circle, SliceProblem
from conftest import make_obstacle_slice

X0, XF = [0, 0.375, 1, 0], [10, 0.375, 1, 0]


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(w=0.0), "w"),
        (dict(w=1.0), "w"),
        (dict(w=-0.2), "w"),
        (dict(w=float("nan")), "w"),
        (dict(x0=[0, 0, 0]), "x0"),
        (dict(xf=np.zeros((2, 2))), "xf"),
        (dict(x0=[0, np.inf, 0, 0]), "x0"),
        (dict(xf=[10, np.nan, 0, 0]), "xf"),
        (dict(corridor=(0.6, 0.2)), "corridor"),
        (dict(corridor=(0.2, 0.2)), "corridor"),
        (dict(corridor=(0.0,)), "corridor"),
        (dict(corridor=(0.0, -np.inf)), r"corridor\[1\]"),
        (dict(corridor=(None, None)), "corridor"),
        (dict(corridor=(np.nan, 1.0)), r"corridor\[0\]"),
        (dict(corridor=(0.5, 0.9)), "x0"),  # end state outside the corridor
        (dict(obstacles=[Circle(0, 0.4, 0.1)]), "x0"),  # start inside an obstacle
        (dict(obstacles=[Circle(10, 0.375, 0.2)]), "x0|xf"),
        (dict(x1_bounds=(1.0, 10.0)), "x0"),
        (dict(x1_bounds=(5.0, 1.0)), "x1_bounds"),
        (dict(x0=[1, 1, 0, 0], xf=[1, 1, 0, 0]), "x0"),  # tf* = 0
        # on a boundary, moving out of the feasible set / arriving from outside
        (dict(x0=[0, 0.625, 1, 0.3], corridor=(0.125, 0.625)), "x0"),
        (dict(xf=[10, 0.125, 1, 0.2], corridor=(0.125, 0.625)), "xf"),
        (dict(x0=[0, 0.375, 1, 0], obstacles=[Circle(0.3, 0.375, 0.3)]), "x0"),
    ],
)
def test_bad_problem_inputs(kwargs, name):
    args = dict(x0=X0, xf=XF, w=0.5)
    args.update(kwargs)
    with pytest.raises(ValueError, match=f"`({name})`"):
        SliceProblem(**args)


@pytest.mark.parametrize("r", [0.0, -0.1, float("nan")])
def test_bad_circle_radius(r):
    with pytest.raises(ValueError, match="Circle.r"):
        Circle(1.0, 2.0, r)


def test_obstacles_must_be_circles():
    with pytest.raises(TypeError, match=r"`obstacles\[0\]`"):
        SliceProblem(X0, XF, 0.5, obstacles=[(5, 0.3, 0.1)])


def test_w_must_be_a_number():
    with pytest.raises(TypeError, match="`w`"):
        SliceProblem(X0, XF, "half")


def test_constraint_values_in_length_units():
    p = make_obstacle_slice()
    names = [c.name for c in p.constraints]
    assert names == ["corridor lo", "corridor hi", "obstacle 0"]
    lo, hi, ob = p.constraints
    assert lo.g(3.0, 0.2) == pytest.approx(0.075)
    assert hi.g(3.0, 0.2) == pytest.approx(0.425)
    # circle g = (d^2 - rho^2) / (2 rho) = distance to first order at the boundary
    assert ob.g(5.0, 0.45) == pytest.approx(0.0)
    assert ob.g(5.0, 0.451) == pytest.approx(0.001, rel=1e-2)
    assert ob.distance(5.0, 0.2) == pytest.approx(-0.05)
    assert p.violation(np.array([5.0]), np.array([0.35])) == pytest.approx(0.1)


def test_one_sided_corridor_is_one_constraint_not_none():
    p = SliceProblem(X0, XF, 0.5, corridor=(None, 0.6))
    assert [c.name for c in p.constraints] == ["corridor hi"]
    p = SliceProblem(X0, XF, 0.5, corridor=(0.1, np.inf), x1_bounds=(-np.inf, 10))
    assert [c.name for c in p.constraints] == ["corridor lo", "x1 hi"]
    assert p.violation(np.array([3.0]), np.array([0.05])) == pytest.approx(0.05)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(corridor=("a", 1)), r"corridor\[0\]"),
        (dict(obstacles=None), "obstacles"),
        (dict(obstacles=Circle(5, 0.3, 0.1)), "obstacles"),
        (dict(w=None), "w"),
    ],
)
def test_bad_types_name_the_argument(kwargs, name):
    args = dict(x0=X0, xf=XF, w=0.5)
    args.update(kwargs)
    with pytest.raises(TypeError, match=f"`{name}`"):
        SliceProblem(**args)


def test_boundary_end_state_moving_along_the_edge_is_fine():
    p = SliceProblem([0, 0.625, 1, 0], [10, 0.375, 1, 0], 0.5, corridor=(0.125, 0.625))
    assert p.x0[1] == 0.625


def test_blocking_obstacles():
    corridor = (-0.25, 0.25)
    x0, xf = [0, 0, 1, 0], [10, 0, 1, 0]
    # one disc across the corridor; a chain of two overlapping discs; a gap
    assert SliceProblem(x0, xf, 0.5, corridor=corridor,
                        obstacles=[Circle(5, 0, 0.3)]).blocking_obstacles() == (0,)
    chain = [Circle(5, 0.1, 0.2), Circle(5.1, -0.15, 0.15), Circle(2, 0.1, 0.05)]
    assert SliceProblem(x0, xf, 0.5, corridor=corridor,
                        obstacles=chain).blocking_obstacles() == (0, 1)
    gap = [Circle(5, 0.15, 0.15), Circle(5, -0.16, 0.15)]  # 0.01 apart: a passage
    assert SliceProblem(x0, xf, 0.5, corridor=corridor,
                        obstacles=gap).blocking_obstacles() == ()
    # a one-sided corridor can always be left around the chain
    assert SliceProblem(x0, xf, 0.5, corridor=(None, 0.25),
                        obstacles=[Circle(5, 0, 0.3)]).blocking_obstacles() == ()


def test_chain_reaching_past_the_end_still_blocks():
    """Issue reproducer: one disc spans the corridor and overlaps a second one
    that reaches past the slice's end; the chain's x1 extent is not between
    the ends, yet the first disc walls the end off."""
    p = SliceProblem([7.477733040151792, 7.806973843379723, -0.6364340121644018, -0.11391243335988649],
                     [9.260727592182631, 7.759089840225723, 1.1218496630376338, -0.07685383015544218],
                     0.26217189585683237, corridor=(7.73248205973519, 7.878463783039116),
                     obstacles=[Circle(8.44356256557226, 7.594255418934012, 0.6419522608752929),
                                Circle(9.465413117824056, 7.281512546374786, 0.49915713498101655)])
    assert p.blocking_obstacles() == (0, 1)


def test_chain_bending_back_blocks_by_side_not_by_extent():
    corridor = (-0.25, 0.25)
    # a hook: up from the lower edge at x1 = 6, over to x1 = 3.6 and up to
    # the upper edge; x1 = 4 lies under the hook, walled off from both ends
    hook = [Circle(6, -0.1, 0.2), Circle(5.4, 0.05, 0.45), Circle(4.3, 0.05, 0.7),
            Circle(3.6, 0.2, 0.1)]
    base = dict(corridor=corridor, obstacles=hook)
    assert SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, **base).blocking_obstacles() == (0, 1, 2, 3)
    # both ends on the same side of every wall: nothing blocks
    assert SliceProblem([0, 0, 1, 0], [1, 0, 1, 0], 0.5, **base).blocking_obstacles() == ()
    assert SliceProblem([8, 0, 1, 0], [10, 0, 1, 0], 0.5, **base).blocking_obstacles() == ()


def test_walled_off_reproducer_fails_before_solving_with_status_6():
    from pontryagin_cov import solve_indirect

    p = SliceProblem([7.477733040151792, 7.806973843379723, -0.6364340121644018, -0.11391243335988649],
                     [9.260727592182631, 7.759089840225723, 1.1218496630376338, -0.07685383015544218],
                     0.26217189585683237, corridor=(7.73248205973519, 7.878463783039116),
                     obstacles=[Circle(8.44356256557226, 7.594255418934012, 0.6419522608752929),
                                Circle(9.465413117824056, 7.281512546374786, 0.49915713498101655)])
    with pytest.warns(RuntimeWarning):
        res = solve_indirect(p)
    # refused before any BVP is solved
    assert res.niter == 0 and res.n_nodes == 0
    assert res.status == 6 and not res.success and "obstacle 0, obstacle 1" in res.message
