"""The penalty fallback of `solve_indirect` is judged as an exact result (issue 14).

Where no exact structure verifies, 'auto' returns the penalty solution
(``method='penalty'``). It stands for the exact extremal, so it is a success only
within ``constraint_tol`` (1e-6), the check every exact success passes. Measured
(on the obstacle slice and the tail benchmark's failures): the continuation stalls near 1e-4 and does not reach
1e-6, and it lies below the exact J (the penalty relaxes the constraint), so
such a fallback is status 2, reported with its violation, never a success.
"""

import math
import warnings

import pytest

from pontryagin_cov import solve_indirect
from pontryagin_cov.exceptions import CONSTRAINT_VIOLATED, PontryaginCovWarning
from pontryagin_cov.ocp import indirect
from pontryagin_cov.ocp.verify import dense_violation

from conftest import make_obstacle_slice

EXACT_J = 3.44362847  # the exact extremal of the obstacle slice (tests/test_indirect.py)


def test_a_penalty_fallback_at_1e_4_is_reported_not_a_success(monkeypatch):
    """The report's obstacle slice with every exact stage taken away: the fallback
    meets the disc to ~9e-5 only. It was a success at penalty_tol = 1e-4; it is
    now status 2 with that violation, which an independent grid confirms."""
    problem = make_obstacle_slice()
    monkeypatch.setattr(indirect._Route, "exact_from", lambda *a, **k: None)
    monkeypatch.setattr(indirect._Route, "exact_from_direct", lambda *a, **k: None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        res = solve_indirect(problem)
    assert res.method == "penalty" and res.seed == "penalty"
    assert not res.success and res.status == CONSTRAINT_VIOLATED
    assert 1e-6 < res.max_violation <= 1e-4  # it reached penalty_tol, not constraint_tol
    assert res.message.startswith(f"constraint violated by {res.max_violation:.3g} (> 1e-06)")
    measured = dense_violation(problem, res.sol, res.tf, n=20001)[0]
    assert measured == pytest.approx(res.max_violation, rel=1e-3)
    mu, viol = res.penalty_weight, res.penalty_history[-1][1]
    assert res.message == (f"constraint violated by {res.max_violation:.3g} (> 1e-06); "
                           f"penalty-only solution (mu = {mu:.3g}, violation {viol:.3g}, at its "
                           "target), since no exact stage verified")
    # the stages: the exact solves taken away, the lateral seed is built but solves nothing
    assert [stage for stage, _ in res.attempts] == ["free extremal", "lateral seed",
                                                    "penalty continuation", "penalty fallback"]
    assert res.attempts[0] == ("free extremal", "violates obstacle 0 by 0.075")
    assert res.attempts[2][1].startswith("a seed at mu = ")
    assert res.attempts[-1] == ("penalty fallback", res.message)
    assert res.cost < EXACT_J  # the relaxed problem's J lies below the exact one



def test_a_penalty_solution_asked_for_is_judged_at_penalty_tol():
    """The README's `slice --formulation penalty`: the continuation reaches penalty_tol
    (1e-4) at mu = 1e9 within the default time budget; the result is the penalty
    solution, infeasible by 9.3e-5 as any penalty solution is, and says at which
    tolerance it was judged. Its J lies below the exact one by nu * violation (nu,
    the exact touch multiplier, is dJ/d(offset) of the constraint), and its
    violation falls like mu^(-2/5) (derivation 2)."""
    problem = make_obstacle_slice()
    exact = solve_indirect(problem)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PontryaginCovWarning)
        res = solve_indirect(problem, formulation="penalty")
    assert res.method == "penalty" and res.success and res.status == 0
    assert res.violation_tol == 1e-4 and res.penalty_weight == pytest.approx(1e9)
    assert 1e-6 < res.max_violation <= 1e-4
    assert dense_violation(problem, res.sol, res.tf, n=20001)[0] == pytest.approx(
        res.max_violation, rel=1e-3)
    nu = [a.multiplier for a in exact.arcs if a.kind == "touch"][0]
    assert exact.cost == pytest.approx(EXACT_J, rel=1e-8)
    assert (exact.cost - res.cost) / (nu * res.max_violation) == pytest.approx(1.0, abs=2e-3)
    mu, viol = zip(*[(m, v) for m, v, _ in res.penalty_history])
    assert [round(math.log10(m)) for m in mu] == list(range(2, 10))
    for a, b in zip(viol[3:], viol[4:]):
        assert a / b == pytest.approx(10 ** 0.4, rel=1e-2)
