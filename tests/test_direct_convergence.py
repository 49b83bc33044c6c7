"""The direct solver's J and costate estimates converge to the exact indirect solution.

On the obstacle slice (a touch point at tf / 2, where lambda_2 jumps by nu):
with segments at the contact the estimates are the exact costates to the NLP's
tolerance at any N; on one interval they are one polynomial through the jump,
and their error falls slowly with N. The numbers are those of
``benchmarks/bench_convergence.py`` (``bench_convergence.txt``), with margin.
"""

import numpy as np
import pytest

from pontryagin_cov.ocp.crosscheck import exact_costates_at_nodes
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.indirect import solve_indirect
from pontryagin_cov.ocp.problem import Circle, SliceProblem

OBSTACLE = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625),
                        obstacles=[Circle(5, 0.30, 0.15)])
# the closed form of derivations/02: the root of dJ/dT, its J and nu
TF, J, NU = 5.8802982868080385, 3.443628474247708, 0.07082138595117358


@pytest.fixture(scope="module")
def exact():
    return solve_indirect(OBSTACLE)


def costate_error(d, exact):
    """max over the nodes and the four costates of |lam_N - lam|, over max |lam|."""
    return float(np.max(np.abs(d.lam_nodes - exact_costates_at_nodes(d, exact)))
                 / np.max(np.abs(exact.lam)))


def test_the_exact_costates_are_read_on_each_side_of_the_touch(exact):
    d = solve_direct(OBSTACLE, n_nodes=24, nlp="slsqp")
    assert d.segment_nodes == [12, 12]
    lam = exact_costates_at_nodes(d, exact)
    # lambda_2 is -nu/2 before the touch and +nu/2 after it (derivations/02): the end
    # node of segment 0 gets the left limit, the start of segment 1 the right one
    assert lam[1, 11] == pytest.approx(-NU / 2, rel=1e-9)
    assert lam[1, 12] == pytest.approx(NU / 2, rel=1e-9)
    assert d.t_nodes[11] == d.t_nodes[12] == pytest.approx(TF / 2, abs=1e-6)
    # one interval: each node where its time falls
    one = solve_direct(OBSTACLE, n_nodes=16, segments=1, nlp="slsqp")
    t = one.t_nodes / one.tf * exact.tf
    np.testing.assert_allclose(exact_costates_at_nodes(one, exact), exact.sol(t)[4:],
                               rtol=0, atol=1e-15)


def test_segments_at_the_touch_give_the_exact_costates(exact):
    d = solve_direct(OBSTACLE, n_nodes=24, segments="auto", nlp="slsqp")
    # measured 1.45e-6 (SLSQP's tolerance; IPOPT 1.9e-11): the jump, 0.099 of max |lam|,
    # read on the wrong side of one node would be 7e4 times more
    assert costate_error(d, exact) < 2e-5
    assert d.breaks[0] == pytest.approx(TF / 2, abs=2e-6)  # measured 1.2e-7
    assert d.constraint_multipliers["obstacle 0"]["total"] == pytest.approx(NU, rel=1e-4)


@pytest.mark.parametrize("n", [20, 40])
def test_j_with_segments_at_the_contact_is_the_closed_form(n):
    d = solve_direct(OBSTACLE, n_nodes=n, segments="auto", nlp="slsqp")
    assert d.n_segments == 2 and d.success
    assert abs(d.cost - J) / J < 1e-9  # measured at most 2.1e-11
    assert abs(d.tf - TF) / TF < 1e-6  # measured at most 5.9e-8


def test_one_interval_costates_converge_slowly(exact):
    e16, e40 = (costate_error(solve_direct(OBSTACLE, n_nodes=n, segments=1, nlp="slsqp"), exact)
                for n in (16, 40))
    # measured 0.0224 and 0.0131 (about N^-0.6): the largest errors are at the end nodes
    # (no costate equation there) and, next to the touch, the overshoot of one
    # polynomial through the jump nu (about 9 % of it)
    assert e16 == pytest.approx(0.0224, rel=0.1)
    assert e40 == pytest.approx(0.0131, rel=0.1)
    assert e40 < 0.7 * e16


def test_ipopt_gives_the_costates_to_its_tolerance(exact):
    pytest.importorskip("casadi")
    d = solve_direct(OBSTACLE, n_nodes=24, segments="auto", nlp="ipopt")
    assert costate_error(d, exact) < 1e-8  # measured 1.9e-11
    assert abs(d.cost - J) / J < 1e-12  # measured 1.3e-16


# The boundary-arc slice (Bryson-Denham on x2): entry at 3 ell, exit at T - 3 ell,
# lambda_2 jumps by nu = 4 (1 - w) / (9 ell^2) at the entry (bench_convergence's closed form).
ARC = SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], 0.5, corridor=(0.125, 0.6))
ELL = 0.6 - 0.375
ARC_TF, ARC_J = 5.877484899694811, 5.416279407362271


@pytest.mark.parametrize("n", [16, 80])
def test_the_default_direct_solve_rides_the_arc_on_one_segment(n):
    """``nlp='auto'`` at 16 and 80 nodes: three segments, J at the closed form and
    the costates those of the exact extremal. Before: at 16 SLSQP stalled on the
    edge segment and the solve fell back to one interval (J 1.3e-3 high); at 80
    IPOPT's nodes stood 1.01e-5 off the edge, above the 1e-5 that told a segment
    on it, so two junctions inside the arc stayed (5 segments, the costate
    estimates 100 % off)."""
    pytest.importorskip("casadi")
    d = solve_direct(ARC, n_nodes=n)
    assert d.success and d.n_segments == 3
    assert abs(d.cost - ARC_J) / ARC_J < 1e-9  # measured 8.5e-15 and 1.0e-12
    # the breaks only to the NLP's tolerance (the cost is flat in them to third
    # order): measured 3e-6, and 3.3e-4 with another BLAS kernel (Prescott),
    # where SLSQP converged at 16 nodes on its own
    np.testing.assert_allclose(d.breaks, [3 * ELL, ARC_TF - 3 * ELL], atol=1e-3)
    # measured 1.6e-7 (1.8e-5 with Prescott) and 2.2e-5 of max |lam|
    assert costate_error(d, solve_indirect(ARC)) < 1e-4
