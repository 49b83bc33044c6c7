"""A fixed final time: validation, the condition on H, and Bryson-Denham by both solvers.

The closed forms are those of `pontryagin_cov.teaching_bryson_denham` (derived by SymPy
from the book problem's own conditions). The embedding: ``x2`` is the book's
``x`` under the one-sided corridor ``x2 <= a``, ``x1`` at rest, ``tf = 1``; the
slice cost is ``w + 2 (1 - w) J`` and the slice costates are ``2 (1 - w)``
times the book's (``lam2 = 2 (1 - w) lam_x``, ``lam4 = 2 (1 - w) lam_v``).
"""

import json
import math

import numpy as np
import pytest

from pontryagin_cov import SliceProblem, solve_indirect
from pontryagin_cov import teaching_bryson_denham as bd
from pontryagin_cov.cli import main
from pontryagin_cov.exceptions import INFEASIBLE, ConvergenceWarning
from pontryagin_cov.ocp.conditions import necessary_conditions
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.problem import Circle

from conftest import make_obstacle_slice, no_package_warning

A_VALUES = [(0.3, "free"), (0.2, "touch"), (0.1, "arc"), (0.22, "touch"), (0.05, "arc")]


def bryson_denham_slice(a, w):
    x0, xf, corridor = bd.slice_problem_data(a)
    return SliceProblem(x0, xf, w, corridor=corridor, tf=1.0)


def arc_samples(a, n=12):
    """Times strictly inside each arc of the closed form, and the closed form there."""
    ref = bd.solution(a, [0.0])
    edges = np.concatenate([[0.0], ref["t1"], [1.0]])
    t = np.concatenate([np.linspace(e0, e1, n)[1:-1] for e0, e1 in zip(edges[:-1], edges[1:])])
    return t, bd.solution(a, t)


def hamiltonian_level(a, w):
    """``H`` of the slice, constant: ``w + 2 (1 - w) (lam_x v + lam_v u + u^2 / 2)`` at t = 0."""
    s = bd.solution(a, [0.0])
    book = s["lam_x"][0] * 1.0 + s["lam_v"][0] * s["u"][0] + 0.5 * s["u"][0] ** 2
    return w + 2 * (1 - w) * book


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, -math.inf])
def test_tf_must_be_positive_and_finite(bad):
    with pytest.raises(ValueError, match="`tf`"):
        SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, tf=bad)


@pytest.mark.parametrize("bad", ["1", [1.0], True, object()])
def test_tf_must_be_a_number(bad):
    with pytest.raises(TypeError, match="`tf`"):
        SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, tf=bad)


def test_free_tf_by_default_and_repr():
    p = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5)
    assert p.tf is None and not p.fixed_time
    q = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, tf=np.float64(7))
    assert q.tf == 7.0 and isinstance(q.tf, float) and q.fixed_time
    assert "tf=7.0" in repr(q)


def test_rest_to_rest_in_place_is_well_posed_with_a_fixed_tf():
    # free tf: the optimum is tf = 0 (refused); fixed tf: stay at rest, J = w tf
    with pytest.raises(ValueError, match="tf = 0"):
        SliceProblem([1, 1, 0, 0], [1, 1, 0, 0], 0.5)
    res = solve_indirect(SliceProblem([1, 1, 0, 0], [1, 1, 0, 0], 0.5, tf=3.0))
    assert res.success and res.tf == 3.0
    assert res.cost == pytest.approx(1.5, abs=1e-12)
    assert np.max(np.abs(res.u)) < 1e-12


def test_walled_off_corridor_with_a_fixed_tf_is_infeasible_not_solved():
    # no path joins the end states inside the corridor, for any tf
    p = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], 0.5, corridor=(0.125, 0.625),
                     obstacles=[Circle(5, 0.375, 0.3)], tf=8.0)
    with pytest.warns(ConvergenceWarning, match="no passage"):
        res = solve_indirect(p)
    assert not res.success and res.status == INFEASIBLE
    assert "obstacle 0" in res.message and "no passage" in res.message
    with pytest.warns(ConvergenceWarning, match="no passage"):
        res = solve_direct(p)
    assert not res.success and res.status == INFEASIBLE and "obstacle 0" in res.message


# ------------------------------------------------------------- the condition on H
def test_the_condition_on_H_and_its_reason():
    nc = necessary_conditions()
    assert nc.hamiltonian_rate == 0  # derived: dH/dt = 0 along an extremal
    free, why_free = nc.final_time_condition(fixed=False)
    fixed, why_fixed = nc.final_time_condition(fixed=True)
    assert free == nc.free_time_condition and free.rhs == 0
    assert "transversality" in why_free and "H = 0 all along" in why_free
    assert "no transversality condition" in why_fixed and "H is constant" in why_fixed
    assert fixed.rhs == 0 and fixed.lhs.is_Derivative
    assert "fixed final time" in nc.pretty(fixed_tf=True)
    assert "free final time" not in nc.pretty(fixed_tf=True)


@pytest.mark.parametrize("fmt", ["pretty", "latex", "markdown"])
def test_derive_states_which_condition_holds(capsys, fmt):
    assert main(["derive", "--format", fmt, "--fixed-tf"]) == 0
    out = capsys.readouterr().out
    assert "ixed final time" in out and "no transversality condition" in out
    assert main(["derive", "--format", fmt]) == 0
    out = capsys.readouterr().out
    assert "ree final time" in out and "transversality, dJ/dtf = H(tf) = 0" in out


# ----------------------------------------------------------- the free extremal at T
def test_fixed_tf_free_extremal_is_the_cubic_at_T():
    # rest to rest over L = 10 in T = 5: x = L (3 s^2 - 2 s^3), E = 12 L^2 / T^3
    p = SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], 0.5, tf=5.0)
    for res in (solve_indirect(p), solve_direct(p, n_nodes=20)):
        assert res.success and res.tf == pytest.approx(5.0, abs=1e-12)
        assert res.energy == pytest.approx(12 * 100 / 125, rel=1e-10)
    res = solve_indirect(p)
    assert res.max_hamiltonian < 1e-10  # H constant ...
    # ... at dJ/dT = w - 36 (1 - w) L^2 / T^4 = 0.5 - 2.88, not 0
    assert res.hamiltonian_level == pytest.approx(0.5 - 36 * 0.5 * 100 / 625, rel=1e-10)


@pytest.mark.parametrize("obstacles", [(), (Circle(5, 0.30, 0.15),)])
def test_fixed_tf_at_the_free_optimum_reproduces_the_free_solution(obstacles):
    free = solve_indirect(make_obstacle_slice(obstacles=obstacles))
    fixed = solve_indirect(make_obstacle_slice(obstacles=obstacles, tf=free.tf))
    assert free.success and fixed.success
    assert fixed.tf == free.tf
    assert fixed.cost == pytest.approx(free.cost, abs=1e-9)
    assert fixed.hamiltonian_level == pytest.approx(0.0, abs=1e-7)
    t = np.linspace(0.0, free.tf, 401)
    assert np.max(np.abs(fixed.sol(t) - free.sol(t))[:4]) < 1e-7
    assert [a.kind for a in fixed.arcs] == [a.kind for a in free.arcs]


def test_direct_with_the_indirect_tf_reproduces_the_exact_solution():
    # free tf, the direct tf is 3.5e-7 off the exact one; fixed at it, the
    # direct cost and touch time are the exact ones
    exact = solve_indirect(make_obstacle_slice())
    res = solve_direct(make_obstacle_slice(tf=exact.tf))
    assert res.success and res.tf == pytest.approx(exact.tf, rel=1e-14)
    assert res.cost == pytest.approx(exact.cost, abs=1e-10)
    touch = [arc.t_start for arc in exact.arcs if arc.kind == "touch"]
    np.testing.assert_allclose(res.breaks, touch, atol=1e-7)
    t = np.linspace(0.0, exact.tf, 401)
    assert np.max(np.abs(res.sol(t)[:4] - exact.sol(t)[:4])) < 1e-6  # measured 2.5e-7


def test_a_shorter_tf_costs_more_energy_and_less_time():
    free = solve_indirect(make_obstacle_slice())
    short = solve_indirect(make_obstacle_slice(tf=0.8 * free.tf))
    assert short.success and short.tf == pytest.approx(0.8 * free.tf, rel=1e-14)
    assert short.cost > free.cost and short.energy > free.energy
    # H constant but not 0: dJ/dtf < 0 below the optimum
    assert short.max_hamiltonian < 1e-6 and short.hamiltonian_level < -1e-3


# ------------------------------------------------- Bryson-Denham, indirect solver
@pytest.mark.parametrize("w", [0.5, 0.25])
@pytest.mark.parametrize("a, kind", A_VALUES)
def test_bryson_denham_indirect_against_the_closed_forms(a, kind, w):
    with no_package_warning():
        res = solve_indirect(bryson_denham_slice(a, w))
    # tf is the sum of the arcs' durations, which the fixed-tf condition holds to
    # round-off: 1.0 with solve_bvp's pivot order, 1 ulp under it with the block
    # collocation's (pontryagin_cov.ocp.collocation)
    assert res.success and res.method == "indirect" and res.tf == pytest.approx(1.0, abs=1e-15)
    assert bd.regime(a) == kind
    assert res.cost == pytest.approx(bd.slice_cost(a, w), abs=1e-8)
    ref = bd.solution(a, [0.0])
    touches = [arc for arc in res.arcs if arc.kind == "touch"]
    assert len(touches) == len(ref["t1"])
    assert np.abs(np.array([arc.t_start for arc in touches]) - ref["t1"]).max(initial=0) < 1e-6
    for arc in touches:  # the jump of lam2 = 2 (1 - w) lam_x, nu >= 0
        assert arc.multiplier == pytest.approx(2 * (1 - w) * ref["nu"], rel=1e-8)
    t, s = arc_samples(a)
    y = res.sol(t)
    assert np.max(np.abs(y[1] - s["x"])) < 1e-8 and np.max(np.abs(y[3] - s["v"])) < 1e-8
    assert np.max(np.abs(y[5] - 2 * (1 - w) * s["lam_x"])) < 1e-6
    assert np.max(np.abs(y[7] - 2 * (1 - w) * s["lam_v"])) < 1e-6
    assert np.max(np.abs(y[[0, 2, 4, 6]])) < 1e-12  # x1 at rest, lam1 = lam3 = 0
    assert res.max_hamiltonian < 1e-6
    assert res.hamiltonian_level == pytest.approx(hamiltonian_level(a, w), abs=1e-6)


def test_bryson_denham_boundary_arc_is_on_the_edge_with_zero_costates():
    res = solve_indirect(bryson_denham_slice(0.1, 0.5))
    t = np.linspace(0.31, 0.69, 50)
    y = res.sol(t)
    assert np.max(np.abs(y[1] - 0.1)) < 1e-10 and np.max(np.abs(y[3])) < 1e-10
    assert np.max(np.abs(y[4:])) < 1e-8  # no force on the arc: eta = 0
    assert res.max_violation <= 1e-9


# --------------------------------------------------- Bryson-Denham, direct solver
@pytest.mark.parametrize("a, kind, w", [(0.3, "free", 0.5), (0.2, "touch", 0.5),
                                        (0.1, "arc", 0.5), (0.05, "arc", 0.5), (0.1, "arc", 0.25)])
def test_bryson_denham_direct_against_the_closed_forms(a, kind, w):
    res = solve_direct(bryson_denham_slice(a, w))
    assert res.success and res.tf == pytest.approx(1.0, abs=1e-12)
    assert res.cost == pytest.approx(bd.slice_cost(a, w), abs=1e-8)
    ref = bd.solution(a, [0.0])
    assert len(res.breaks) == len(ref["t1"])
    # the breaks polished (`_polish_breaks`): without it the entry of a = 0.1
    # was 1.7e-4 early, as SLSQP stops where the cost is flat in it
    assert np.abs(np.asarray(res.breaks) - ref["t1"]).max(initial=0) < 1e-6
    t, s = arc_samples(a)
    y = res.sol(t)
    assert np.max(np.abs(y[1] - s["x"])) < 1e-7
    assert np.max(np.abs(y[5] - 2 * (1 - w) * s["lam_x"])) < 1e-6
    assert np.max(np.abs(y[7] - 2 * (1 - w) * s["lam_v"])) < 1e-6


def test_cli_slice_and_compare_take_tf(capsys):
    args = ["--x0", "0", "0", "0", "1", "--xf", "0", "0", "0", "-1", "--corridor", "-1", "0.2",
            "--tf", "1", "--json"]
    assert main(["slice", *args]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["tf"] == pytest.approx(1.0, abs=1e-15) and out["cost"] == pytest.approx(bd.slice_cost(0.2, 0.5), abs=1e-8)
    assert main(["compare", *args, "--figure", ""]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["direct"]["tf"] == pytest.approx(1.0, abs=1e-12)
    assert out["direct"]["cost"] == pytest.approx(bd.slice_cost(0.2, 0.5), abs=1e-8)


# ------------------------------------------------ dJ/dtf = H and curved boundary arcs
def test_the_cost_sensitivity_to_tf_is_the_hamiltonian_level():
    """dJ*/dtf = H(tf): by central differences of fixed-tf solves (touch regime)."""
    x0, xf, corridor = bd.slice_problem_data(0.2)

    def solve(tf):
        res = solve_indirect(SliceProblem(x0, xf, 0.5, corridor=corridor, tf=tf))
        assert res.success and [arc.kind for arc in res.arcs].count("touch") == 1
        return res

    h = 1e-4
    mid = solve(1.0)
    slope = (solve(1.0 + h).cost - solve(1.0 - h).cost) / (2 * h)
    assert slope == pytest.approx(mid.hamiltonian_level, abs=1e-6)
    assert mid.hamiltonian_level == pytest.approx(hamiltonian_level(0.2, 0.5), abs=1e-9)


def test_curved_boundary_arc_with_a_fixed_tf():
    """The U-turn round a disc (tests/test_boundary.py): its boundary-arc BVP
    closes with the arc durations summing to tf; at the free optimum's tf it
    is the free solution, a longer tf costs more and has H = dJ/dtf > 0."""
    from pontryagin_cov.ocp.boundary import solve_boundary_arc
    from pontryagin_cov.ocp.contacts import detect_contacts
    from test_boundary import DISC, UTURN, W, penalty_seed

    _, seed = penalty_seed(UTURN)
    contacts = detect_contacts(UTURN, seed, seed.tf, band=1e-3)
    free = solve_boundary_arc(UTURN, seed, contacts)
    assert free.success

    def solve(tf):
        p = SliceProblem(UTURN.x0, UTURN.xf, W, obstacles=[DISC], tf=tf)
        res = solve_boundary_arc(p, seed, contacts)
        assert res.success and [a.kind for a in res.arcs] == ["free", "boundary", "free"]
        assert res.tf == pytest.approx(tf, rel=1e-14) and res.max_violation <= 1e-9
        assert res.max_hamiltonian <= 1e-9  # H (H_b on the arc) constant
        return res

    same = solve(free.tf)
    assert same.cost == pytest.approx(free.cost, abs=1e-10)
    np.testing.assert_allclose([a.t_end for a in same.arcs], [a.t_end for a in free.arcs],
                               atol=1e-8)
    longer = solve(1.1 * free.tf)
    assert longer.cost > free.cost + 1e-3 and longer.hamiltonian_level > 0.1
    h = 1e-4 * free.tf
    slope = (solve(1.1 * free.tf + h).cost - solve(1.1 * free.tf - h).cost) / (2 * h)
    assert slope == pytest.approx(longer.hamiltonian_level, abs=1e-6)
