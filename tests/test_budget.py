"""Work and time budgets of the slice solvers (`pontryagin_cov.ocp.budget`)."""

import tracemalloc
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from conftest import StepClock

from pontryagin_cov import Circle, SliceProblem, solve_indirect
from pontryagin_cov._text import plural
from pontryagin_cov.ocp.boundary import BoundarySettings, solve_boundary_arc
from pontryagin_cov.ocp.budget import BUDGET_STATUS, BVP, solve_bvp_within
from pontryagin_cov.ocp.contacts import detect_contacts
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.guess import guess_trajectory

# A slice of a random property-test field (2 x 3 rectangle, swath radius 0.3,
# mode 'report'): the start 0.026 from a disc of radius 0.41 whose top leaves
# a gap of 0.094 to the corridor edge. Before the budgets its boundary-arc BVP
# grew its mesh towards 20000 nodes of 40-56 states, and the plan ran out of
# memory (3 GB cap: "Unable to allocate" in solve_bvp's global Jacobian).
HARD = SliceProblem([0.0, 0.0, 1.0, 0.0], [3.0, 0.0, 1.0, 0.0], 0.9192212113773486,
                    corridor=(-0.6, 0.5),
                    obstacles=[Circle(0.4323519055993637, -0.000641717386565599,
                                      0.4061792963010582),
                               Circle(1.6494375906730274, -0.7518928238009481,
                                      0.3000622568454781)],
                    x1_bounds=(0.0, 3.0))


def _bvp():
    """y'' = -y on [0, pi/2], y(0) = 0, y(pi/2) = 1: y = sin."""
    def fun(x, y):
        return np.vstack([y[1], -y[0]])

    def jac(x, y):
        J = np.zeros((2, 2, x.size))
        J[0, 1] = 1.0
        J[1, 0] = -1.0
        return J

    def bc(ya, yb):
        return np.array([ya[0], yb[0] - 1.0])

    x = np.linspace(0.0, np.pi / 2, 5)
    return fun, jac, bc, x, np.zeros((2, x.size))


def test_within_budget_the_solve_is_solve_bvps_own():
    fun, jac, bc, x, y = _bvp()
    res = solve_bvp_within(BVP(fun, bc, jac), (x, y, None), tol=1e-8)
    ref = solve_bvp(fun, bc, x, y, fun_jac=jac, tol=1e-8)
    assert res.success and res.status == 0
    np.testing.assert_array_equal(res.x, ref.x)
    t = np.linspace(0.0, np.pi / 2, 7)
    np.testing.assert_allclose(res.sol(t)[0], np.sin(t), atol=1e-8)


def test_a_spent_budget_is_a_named_failure_holding_the_guess():
    fun, jac, bc, x, y = _bvp()
    res = solve_bvp_within(BVP(fun, bc, jac), (x, y, None), tol=1e-8, work=10.0)
    assert not res.success and res.status == BUDGET_STATUS
    assert res.message.startswith("work budget ran out")
    np.testing.assert_array_equal(res.x, x)
    np.testing.assert_allclose(res.sol(x), y)


def test_boundary_arc_bvp_stops_on_its_work_budget_not_on_memory():
    """The budget bounds every collocation Jacobian by ``BVP_WORK`` entries (20 MB),
    whatever ``max_nodes`` allows (measured: peak 44 MB by tracemalloc; without the
    budget the same solve passed 3 GB)."""
    seed = guess_trajectory(solve_direct(HARD, n_nodes=16, segments=1, max_refine=2,
                                         max_iter=150))
    contacts = detect_contacts(HARD, seed, seed.tf, band=1e-4)
    assert any(c.kind == "boundary" for c in contacts)
    tracemalloc.start()
    try:
        res = solve_boundary_arc(HARD, seed, contacts, BoundarySettings(max_nodes=20000, warn=False))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert not res.success and "work budget ran out" in res.message
    assert peak < 100e6  # bytes, whatever the machine's speed


# Tail benchmark case 80 (`benchmarks/random_slices.py`): no corridor, two large
# overlapping discs across the way (a detour round the whole chain) and three more;
# it fails on the default budget of 8 s, like HARD above.
TAIL_80 = SliceProblem([2.027338372873836, 0.20940232328475505, 0.8386382663443445, 0.42508249892857763],
                       [6.019706753235642, 0.34435662913115583, 0.5809408756467318, -0.2505721235183399],
                       0.12689629424587784,
                       obstacles=[Circle(3.2732552781828264, -1.113132150099128, 1.492042016215524),
                                  Circle(3.3632492422640365, -0.42299393044402744, 0.6600669516718684),
                                  Circle(2.8882282836748496, 2.825209809893453, 2.603404854052721),
                                  Circle(3.2098684314322887, 0.01414136414912931, 0.1641910387535106),
                                  Circle(5.849483073339942, 0.4265662630846946, 0.05275485657895373)])


def test_time_budget_ends_a_hard_slice_at_its_next_check_with_a_named_failure(monkeypatch):
    """The route reads the clock between its stages, at each collocation Jacobian and at
    each SLSQP iteration; once the budget is spent, the next reading ends the solve."""
    from pontryagin_cov.ocp import budget

    clock = StepClock(2.0**-6)  # exact in binary: no rounding at the budget's edge
    monkeypatch.setattr(budget, "time", clock)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = solve_indirect(TAIL_80, time_budget=0.5)
    assert not res.success and res.status == 1
    stage, outcome = res.attempts[-1]
    n = len(res.attempts) - 1
    assert outcome == "the time budget ran out"
    assert res.message == (f"time budget of 0.5 s (CPU) ran out in the {stage}, after "
                           f"{plural(n, 'attempt')} without a verified extremal")
    # reading 1 starts the budget; reading 34, 33/64 s after it, is the first past 0.5 s
    # and it stops the solve: no reading after it
    assert clock.readings == 34


@pytest.mark.parametrize("value, error", [("1", TypeError), (True, TypeError),
                                          (0.0, ValueError), (-1.0, ValueError),
                                          (float("inf"), ValueError)])
def test_time_budget_is_checked(value, error):
    with pytest.raises(error, match="`time_budget`"):
        solve_indirect(HARD, time_budget=value)
