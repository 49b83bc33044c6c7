"""solve_slice and cross_check: indirect and direct solutions compared."""

import numpy as np
import pytest

from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.guess import free_extremal
from pontryagin_cov.ocp.indirect import solve_indirect
from pontryagin_cov.ocp.problem import SliceProblem
from pontryagin_cov.ocp.results import CrossCheck
from pontryagin_cov.ocp.crosscheck import CROSS_CHECK_TOLERANCES, compare_solutions, solve_slice
from pontryagin_cov.exceptions import ConvergenceWarning, CrossCheckWarning
from conftest import make_obstacle_slice


obstacle_slice = make_obstacle_slice


@pytest.fixture(scope="module")
def obstacle_result():
    return solve_slice(obstacle_slice(), warm_start="direct")


def test_obstacle_slice_warm_started_and_checked(obstacle_result):
    res = obstacle_result
    assert res.success and res.method == "indirect" and res.warm_start == "direct"
    assert res.counterpart.method == "direct" and res.counterpart.success
    cc = res.cross_check
    # the direct warm start is an independent solve: the check is cold
    assert isinstance(cc, CrossCheck) and cc.agree and cc.mode == "cold"
    # The record holds the measured differences, recomputed here by hand.
    d = res.counterpart
    assert cc.cost_rel_diff == pytest.approx(abs(res.cost - d.cost) / res.cost, rel=1e-12)
    assert cc.cost_rel_diff < 1e-5
    assert cc.tf_diff == pytest.approx(abs(res.tf - d.tf), rel=1e-12)
    s = np.linspace(0, 1, 1001)
    dx = np.max(np.abs(res.sol(s * res.tf)[:4] - d.sol(s * d.tf)[:4]))
    assert cc.max_state_diff == pytest.approx(dx, rel=1e-12)
    assert cc.max_state_diff < 1e-3
    assert cc.max_hamiltonian == (pytest.approx(res.max_hamiltonian), pytest.approx(d.max_hamiltonian))
    # The same exact extremal as the indirect solver started from the closed form.
    ref = solve_indirect(obstacle_slice())
    assert res.cost == pytest.approx(ref.cost, rel=1e-9)
    assert res.tf == pytest.approx(ref.tf, abs=1e-7)


def test_free_slice_analytic_warm_start_matches_closed_form():
    p = SliceProblem([0, 0, 1, 0], [10, 0.5, 1, 0], w=0.3)
    exact = free_extremal(p)
    res = solve_slice(p, warm_start="analytic", n_nodes=20)
    assert res.warm_start == "analytic" and res.method == "indirect"
    assert res.cost == pytest.approx(exact.cost, rel=1e-9)
    assert res.counterpart.cost == pytest.approx(exact.cost, rel=1e-9)
    cc = res.cross_check
    assert cc.agree
    assert cc.cost_rel_diff < 1e-9 and cc.tf_diff < 1e-7
    # no touch point: the direct costate estimates are exact too
    assert cc.max_costate_diff < 1e-5


def test_direct_method_checked_by_indirect():
    p = SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], w=0.5)
    res = solve_slice(p, method="direct", n_nodes=20)
    assert res.method == "direct" and res.counterpart.method == "indirect"
    assert res.tf == pytest.approx(60**0.5, abs=1e-7)
    assert res.cross_check.agree and res.cross_check.tf_diff < 1e-7


def test_no_cross_check():
    p = SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], w=0.5)
    res = solve_slice(p, warm_start="analytic", cross_check=False)
    assert res.cross_check is None and res.counterpart is None
    assert res.tf == pytest.approx(60**0.5, abs=1e-7)


def test_disagreement_warns(obstacle_result):
    # A tolerance below the measured difference must trigger the warning.
    measured = obstacle_result.cross_check.cost_rel_diff
    assert measured > 0
    with pytest.warns(CrossCheckWarning, match="disagree"):
        res = solve_slice(obstacle_slice(), warm_start="analytic", cross_check="cold",
                          cross_check_tolerances={"cost_rtol": measured / 10})
    assert not res.cross_check.agree
    assert res.cross_check.tolerances["cost_rtol"] == measured / 10


def test_cross_check_of_different_slices_disagrees():
    # The free extremal through the disc against the solution around it.
    p = obstacle_slice()
    free = solve_direct(SliceProblem(p.x0, p.xf, p.w), n_nodes=20)
    around = solve_direct(p, n_nodes=40)
    cc = compare_solutions(around, free)
    assert not cc.agree
    assert cc.cost_rel_diff == pytest.approx(abs(around.cost - free.cost) / around.cost, rel=1e-12)
    assert cc.cost_rel_diff > CROSS_CHECK_TOLERANCES["cost_rtol"]
    # the detour over the disc: 0.45 - 0.375 at its top, more than 0.05
    assert cc.max_state_diff > 0.05


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"method": "shooting"}, "method"),
        ({"warm_start": "random"}, "warm_start"),
        ({"cross_check": "hot"}, "cross_check"),
        ({"warm_start": "direct", "guess": object()}, "guess"),
        ({"direct_options": {"contacts": "guess"}}, "direct_options"),
        ({"direct_options": [1]}, "direct_options"),
        ({"indirect_options": {"guess": None}}, "indirect_options"),
    ],
)
def test_bad_arguments(kwargs, name):
    with pytest.raises(ValueError, match=f"`{name}`"):
        solve_slice(SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], w=0.5), **kwargs)


def test_cross_check_bad_tolerance_key():
    p = SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], w=0.5)
    r = solve_direct(p, n_nodes=12)
    with pytest.raises(ValueError, match="`tolerances`"):
        compare_solutions(r, r, tolerances={"J": 1.0})


def test_failed_counterpart_is_no_disagreement():
    """A direct solve stopped after two iterations fails: the cross-check says
    so (success flags) instead of reporting two solutions that disagree."""
    from pontryagin_cov import compare_solutions, solve_direct, solve_indirect

    p = make_obstacle_slice()
    exact = solve_indirect(p)
    with pytest.warns(ConvergenceWarning, match="not solved"):
        stopped = solve_direct(p, n_nodes=40, max_iter=2)
    assert not stopped.success
    cc = compare_solutions(exact, stopped)
    assert cc.success == (True, False) and not cc.agree


def test_warm_cross_check_starts_at_the_touch_and_agrees_with_cold():
    """The warm check's segments break at the exact touch time; its verdict
    and J agree with the cold, independent check."""
    p = obstacle_slice()
    warm = solve_slice(p)
    cold = solve_slice(p, cross_check="cold")
    assert warm.warm_start == "analytic" and warm.cross_check.mode == "warm"
    assert cold.cross_check.mode == "cold"
    touch = [a.t_start for a in warm.arcs if a.kind == "touch"]
    assert len(touch) == 1 and touch[0] == pytest.approx(warm.tf / 2, abs=1e-9)
    d = warm.counterpart
    assert d.n_segments == 2 and d.breaks == pytest.approx(touch, abs=1e-6)
    assert d.n_nodes < cold.counterpart.n_nodes
    for res in (warm, cold):
        assert res.cross_check.agree
        assert res.counterpart.cost == pytest.approx(3.44362847, abs=1e-7)


def test_warm_cross_check_is_no_echo():
    """Started from a wrong extremal (the exact solution for w = 0.6, passed as
    the guess of the w = 0.5 slice), the warm direct solve leaves it for the
    true optimum, and the cross-check of the wrong one disagrees."""
    p = obstacle_slice()
    wrong = solve_indirect(SliceProblem(p.x0, p.xf, 0.6, corridor=p.corridor,
                                        obstacles=p.obstacles))
    right = solve_indirect(p)
    assert wrong.cost != pytest.approx(right.cost, rel=1e-3)
    d = solve_direct(p, 16, guess=wrong, contacts="guess")
    assert d.success and d.cost == pytest.approx(right.cost, rel=1e-8)
    cc = compare_solutions(wrong, d)
    assert not cc.agree and cc.tf_diff > 0.1


def test_contacts_from_the_guess_need_a_guess():
    with pytest.raises(ValueError, match="`contacts='guess'` needs a `guess`"):
        solve_direct(obstacle_slice(), contacts="guess")
    with pytest.raises(ValueError, match="`contacts`"):
        solve_direct(obstacle_slice(), contacts="nearby")
