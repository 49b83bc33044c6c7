"""Quiet solvers (issue 24): numpy's warnings of an overflowing Newton iterate stay inside
the solve that rejects it; only the package's own warnings leave a solver.

The slice below is one that `plan_coverage` solved on the field of 10 discs of
radius 1.0 (r = 0.25, seed 8): a rest-to-rest slice past two discs. Its boundary-arc
solve from the lateral seed overflows ("overflow encountered in dot" in the
Newton iteration, "overflow" and "invalid value encountered in multiply" in the
boundary-arc Jacobian) and fails; the touch-point extremal then verifies.
"""

import warnings

import numpy as np
import pytest
from scipy.optimize import OptimizeResult

from pontryagin_cov import Circle, SliceProblem, solve_slice
from pontryagin_cov.exceptions import PontryaginCovWarning
from pontryagin_cov.ocp.budget import NONFINITE_STATUS, finite_or_failed

SEED_8_SLICE = SliceProblem([0.0, 0.0, 0.0, 0.0], [0.5, -0.027008997281727787, 0.0, 0.0], 0.5,
                            obstacles=[Circle(1.8835272700787282, 0.4638961770640151, 1.0),
                                       Circle(0.3023585976417893, 0.9662188436823405, 1.0)])


#: A turn of a random field of tests/test_properties.py (complete mode: 3.34 x 3.375,
#: r = 0.9, two discs, w = 0.0733): its failed boundary-arc solve ended on values
#: whose measurement overflowed ("overflow encountered in square", in H and the energy).
TURN_SLICE = SliceProblem([0.0, 0.0, -1.1134239941466658e-16, 1.818359375],
                          [1.5408614846751418, 0.0, 3.3402719824399975e-16, -1.818359375],
                          0.07327332199103923, corridor=(-5.175, 1.8),
                          obstacles=[Circle(0.4441204616118952, -1.8331660898434348, 0.650268756198738),
                                     Circle(1.4819821860950855, -1.9620796872750224, 0.22339702745862858)],
                          x1_bounds=(-2.7, 4.2408614846751425))


def _foreign(caught):
    """The RuntimeWarnings caught that are not the package's own."""
    return [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)
            and not issubclass(w.category, PontryaginCovWarning)]


def _solved_quietly_past_a_failed_boundary_arc(problem):
    """``solve_slice`` (cold cross-check) with no foreign warning; its boundary-arc
    solve from the lateral seed failed, and its attempts say so."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = solve_slice(problem, cross_check="cold")
    assert _foreign(caught) == []
    assert dict(res.attempts)["boundary arc from the lateral seed"].startswith(
        "solve_bvp: A singular Jacobian encountered")
    return res


def test_an_overflowing_boundary_arc_solve_is_quiet_and_the_slice_still_verified():
    res = _solved_quietly_past_a_failed_boundary_arc(SEED_8_SLICE)
    assert res.attempts[-1] == ("exact solve from the lateral seed", f"verified: {res.message}")
    assert res.success and res.method == "indirect"
    assert [a.kind for a in res.arcs] == ["free", "touch", "free"]
    assert res.arcs[1].constraint == "obstacle 1" and res.arcs[1].multiplier > 0
    # checked independently: the cold direct solve, and a dense grid of the path
    assert res.cross_check.agree and res.counterpart.success
    assert res.cost == pytest.approx(res.counterpart.cost, rel=1e-9)
    t = np.linspace(0.0, res.tf, 20001)
    y = res.sol(t)
    assert np.max(np.abs(y[:4, 0] - SEED_8_SLICE.x0)) <= 1e-12
    assert np.max(np.abs(y[:4, -1] - SEED_8_SLICE.xf)) <= 1e-12
    for o in SEED_8_SLICE.obstacles:
        assert np.min(np.hypot(y[0] - o.x, y[1] - o.y)) >= o.r - 1e-9
    assert res.max_hamiltonian <= 1e-6


def test_a_failed_boundary_arc_solve_is_measured_quietly():
    """The failed solve is measured (its verdict says it failed) without numpy's
    warnings; the touch-point extremal on the corridor's edge then verifies, as an
    independent direct solve confirms."""
    res = _solved_quietly_past_a_failed_boundary_arc(TURN_SLICE)
    assert res.attempts[-1] == ("exact solve from the free seed", f"verified: {res.message}")
    assert res.success and [a.constraint for a in res.arcs] == [None, "corridor hi", None]
    assert res.cross_check.agree
    assert res.cost == pytest.approx(res.counterpart.cost, rel=1e-9)
    t = np.linspace(0.0, res.tf, 20001)
    assert np.max(res.sol(t)[1]) <= 1.8 + 1e-9


def test_the_issue_check_on_that_slice_raises_nothing_foreign():
    """As the issue asks: RuntimeWarning an error, the package's own allowed."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        warnings.simplefilter("ignore", PontryaginCovWarning)
        res = solve_slice(SEED_8_SLICE, cross_check=None)
    assert res.success and res.cost == pytest.approx(1.1620570372459365, rel=1e-12)


@pytest.mark.parametrize("field, value", [("y", np.nan), ("p", np.inf),
                                          ("rms_residuals", np.nan)])
def test_a_non_finite_solve_is_no_success(field, value):
    """solve_bvp's mesh test passes a NaN residual (NaN > tol is False): such a
    'converged' solve is reported as failed, never hidden."""
    res = OptimizeResult(success=True, status=0, message="converged",
                         y=np.zeros((2, 3)), p=np.array([1.0]), rms_residuals=np.zeros(2))
    res[field] = np.full_like(res[field], value)
    out = finite_or_failed(res)
    assert out is res and not out.success and out.status == NONFINITE_STATUS
    assert out.message == "The Newton iterates overflowed: the solution is not finite."
    good = OptimizeResult(success=True, status=0, message="converged", y=np.zeros((2, 3)),
                          p=None, rms_residuals=np.zeros(2))
    assert finite_or_failed(good).success and good.message == "converged"


def test_two_disc_stages_at_one_time_are_not_joined_and_warn_nothing():
    """The lateral programme (`multiarc._lateral_programme`) with two stages at t = 1
    (lateral extent [-1, 0.5] each, as two discs across the path at one time): no
    cubic of zero duration joins them (it divided by h = 0). The cheapest chain rises
    to the upper edge 0.5 at t = 1 at rest and returns: 12 d^2 / h^3 = 3 per cubic."""
    from pontryagin_cov.ocp.multiarc import _hermite_energy, _lateral_programme

    T = np.array([0.0, 1.0, 1.0, 2.0])
    Y = np.array([[0.0, 0.0], [0.5, -1.0], [0.5, -1.0], [0.0, 0.0]])  # state 0: hi, 1: lo
    V = np.zeros((4, 2))
    ok = np.array([[True, False], [True, True], [True, True], [True, False]])
    inf = np.inf
    bounds = (np.array([-inf, -1.0, -1.0, -inf]), np.array([inf, 0.5, 0.5, inf]),
              np.full(4, -inf), np.full(4, inf))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = _lateral_programme(T, Y, V, ok, bounds)
    assert _foreign(caught) == []
    assert path == [(1, 0), (3, 0)]  # the first stage's upper edge, passing the second there
    assert _hermite_energy(1.0, 0.0, 0.0, 0.5, 0.0) == pytest.approx(3.0, rel=1e-15)
