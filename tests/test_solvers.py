"""The slice-solver interface (`SliceSolver`, `SOLVERS`) and the plan's problem
(`CoverageProblem`): checked once, when made, and each bad value refused by name."""

import inspect
import math

import pytest

import pontryagin_cov as pc
from pontryagin_cov.coverage.problem import CoverageProblem
from pontryagin_cov.coverage.transfers import rest_to_rest_time
from pontryagin_cov.ocp.solvers import SOLVERS, SliceSolver, _function


@pytest.mark.parametrize("method", sorted(SOLVERS))
def test_the_table_names_each_solvers_own_keywords(method):
    params = set(inspect.signature(_function(method)).parameters)
    assert set(SOLVERS[method][1]) == params - {"problem", "guess", "raise_on_failure"}


def test_a_free_slice_by_each_method_is_the_closed_form():
    problem = pc.SliceProblem([0, 0, 0, 0], [4, 0, 0, 0], w=0.5)
    for solver in (SliceSolver(), SliceSolver("direct", options={"n_nodes": 20})):
        res = solver(problem)
        assert res.success and res.method == solver.method
        T = rest_to_rest_time(4.0, 0.5)
        assert res.tf == pytest.approx(T, rel=1e-8)
        assert res.cost == pytest.approx(0.5 * T + 0.5 * 12 * 4.0**2 / T**3, rel=1e-8)
    assert SliceSolver()(problem).warm_start == "analytic"


def test_a_cross_checked_solver_attaches_the_other_method():
    res = SliceSolver(cross_check=True)(pc.SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], w=0.5))
    assert res.cross_check.mode == "warm" and res.cross_check.agree


def test_exact_asks_the_indirect_solver_for_the_exact_extremal_only():
    assert SliceSolver().exact().options == {"formulation": "exact"}
    given = SliceSolver(options={"formulation": "penalty"})
    assert given.exact() is given
    direct = SliceSolver("direct")
    assert direct.exact() is direct


@pytest.mark.parametrize("kwargs, kind, match", [
    ({"method": "shooting"}, ValueError, "`method` must be one of"),
    ({"cross_check": "hot"}, ValueError, "`cross_check` must be"),
    ({"warm_start": "previous"}, ValueError, "`warm_start` must be one of"),
    ({"options": {"tol": 1e-8, "nodes": 3}}, ValueError, r"`options` has unknown option\(s\) \['nodes'\]"),
    ({"options": [1]}, TypeError, "`options` must be a dict"),
])
def test_a_bad_solver_setting_is_refused_by_name(kwargs, kind, match):
    with pytest.raises(kind, match=match):
        SliceSolver(**kwargs)


def test_a_value_error_inside_the_solve_is_a_failed_result(monkeypatch):
    from pontryagin_cov.ocp import indirect

    def degenerate(problem, guess=None, **options):
        raise ValueError("a degenerate seed")
    monkeypatch.setattr(indirect, "solve_indirect", degenerate)
    res = SliceSolver()(pc.SliceProblem([0, 0, 0, 0], [1, 0, 0, 0], w=0.5))
    assert not res.success and res.status == 1
    assert res.message.startswith("the solver raised ValueError: a degenerate seed")


def test_the_problem_resolves_every_default():
    field = pc.Field.rectangle(4, 4)
    p = CoverageProblem(field, 0.5, [(2, 2, 0.3)])
    assert (p.mode, p.turns, p.alternate, p.headland, p.boundary_speed) == (
        "complete", "optimal", True, 1.0, 1.0)
    assert p.obstacles == (pc.Circle(2, 2, 0.3),) and p.solver == SliceSolver()
    q = CoverageProblem(field, 0.5, preset="report")
    assert (q.mode, q.turns, q.alternate) == ("report", "straight", False)
    inside = CoverageProblem(field, 0.5, headland=0.0)
    assert inside.boundary_speed == 0.0
    assert CoverageProblem(field, 0.5, headland=math.inf).headland == math.inf
    assert p.report_mode() == CoverageProblem(field, 0.5, [(2, 2, 0.3)], mode="report")


@pytest.mark.parametrize("kwargs, kind, match", [
    ({"radius": -1.0}, ValueError, "`radius` must be >"),
    ({"radius": "1"}, TypeError, "`radius` must be a real number"),
    ({"headland": -0.5}, ValueError, "`headland` must be >= 0"),
    ({"headland": 0.0, "boundary_speed": 1.0}, ValueError, "`boundary_speed` 1 with `headland` 0"),
    ({"mode": "partial"}, ValueError, "`mode` must be one of"),
    ({"turns": "smooth"}, ValueError, "`turns` must be 'straight' or 'optimal'"),
    ({"warm_start": True}, ValueError, "`warm_start` must be one of"),
    ({"solver_options": {"tol2": 1}}, ValueError, r"`solver_options` has unknown option"),
    ({"repair_floor": 1.5}, ValueError, "`repair_floor` must be <= 1"),
    ({"repair_budget": -1}, ValueError, "`repair_budget` must be >= 0"),
    ({"w": 1.0}, ValueError, "`w`"),
    ({"alternate": "yes"}, TypeError, "`alternate` must be a bool or None"),
])
def test_a_bad_plan_argument_is_refused_by_name(kwargs, kind, match):
    args = {"radius": 0.5, **kwargs}
    with pytest.raises(kind, match=match):
        CoverageProblem(pc.Field.rectangle(4, 4), **args)


def test_the_radius_is_checked_once_per_plan(monkeypatch):
    """Every stage reads the checked problem: a plan by cells (an L field with a disc)
    with its repair tour checks the radius once, when its problem is made."""
    from pontryagin_cov import _checks

    calls = []
    real = _checks.real

    def counting(name, value, **kw):
        calls.append(name)
        return real(name, value, **kw)
    monkeypatch.setattr(_checks, "real", counting)
    from pontryagin_cov.coverage import field as field_module
    monkeypatch.setattr(field_module, "real", counting)
    L = pc.Field([[0, 0], [3, 0], [3, 1.5], [1.5, 1.5], [1.5, 3], [0, 3]])
    plan = pc.plan_coverage(L, 0.25, [pc.Circle(0.75, 0.75, 0.2)])
    assert plan.layout is not None and plan.repairs is not None
    assert calls.count("radius") == 1
