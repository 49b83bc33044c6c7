"""A slice result's message is one sentence; its ``attempts`` are the log (issue 24).

``message`` says what was found, or what failed and why, in at most
`MESSAGE_LIMIT` characters; ``attempts`` lists every stage the solver tried as
``(stage, outcome)`` pairs of strings, the last one the stage that gave the
result (that verified, or that the time budget stopped).
"""

import re
import warnings

import numpy as np
import pytest

from pontryagin_cov import Circle, SliceProblem, solve_direct, solve_indirect, solve_slice
from pontryagin_cov._text import plural
from pontryagin_cov.exceptions import INFEASIBLE, NOT_CONVERGED, PontryaginCovWarning
from pontryagin_cov.ocp import budget
from pontryagin_cov.ocp.guess import free_extremal
from pontryagin_cov.ocp.results import MESSAGE_LIMIT, reasons_phrase, with_reason

from conftest import StepClock, make_obstacle_slice
from test_budget import TAIL_80

#: The stages of `solve_indirect`'s route, in the order it tries them; the direct
#: seeds, each followed by the solves from it, are one place.
ROUTE = [r"passage check", r"free extremal", r"exact solve from the guess", r"lateral seed",
         r"exact solve from the lateral seed", r"exact solve from the free seed",
         r"windowed direct seed", r"exact solve from the windowed direct seed",
         r"(exact solve from the )?direct seed \(\d+ nodes, segments (1|auto)\)",
         r"penalty continuation", r"exact solve from the penalty seed", r"penalty fallback"]


def _route_positions(attempts):
    """The index in `ROUTE` of each attempt's stage (a stage outside it fails the match);
    a boundary-arc solve from a seed, or from the touch points of a solve from it,
    counts as that solve."""
    out = []
    for stage, _ in attempts:
        stage = re.sub(r"^boundary arc on obstacle \d+ from the (.*)'s touch points$",
                       r"exact solve from the \1", stage)
        stage = re.sub(r"^boundary arc from the ", "exact solve from the ", stage)
        hits = [i for i, pattern in enumerate(ROUTE) if re.fullmatch(pattern, stage)]
        assert hits, f"{stage!r} is no stage of the route"
        out.append(hits[0])
    return out


def _free_violation(problem):
    """Largest violation of the closed-form free extremal (20001 points), and its disc."""
    ext = free_extremal(problem)
    y = ext(np.linspace(0.0, ext.tf, 20001))
    depth = {f"obstacle {i}": float(np.max(o.r - np.hypot(y[0] - o.x, y[1] - o.y)))
             for i, o in enumerate(problem.obstacles)}
    name = max(depth, key=depth.get)
    return name, depth[name]


def test_a_failing_hard_slice_says_why_in_one_sentence_and_logs_its_stages(monkeypatch):
    """Tail case 80 (a detour round two large overlapping discs, which the default
    budget of 8 s does not find) on a budget of 1.5 s: one sentence naming the budget
    and the stage it stopped in; its attempts name every stage before, in route order,
    each with a short outcome (no arrays of durations, as the joined failures had). The
    budget is counted on a step clock (96 readings): the same stages on every machine."""
    monkeypatch.setattr(budget, "time", StepClock(2.0**-6))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        res = solve_indirect(TAIL_80, time_budget=1.5)
    assert not res.success and res.status == NOT_CONVERGED
    attempts = res.attempts
    assert len(res.message) <= MESSAGE_LIMIT
    assert all(isinstance(s, str) and isinstance(o, str) for s, o in attempts)
    stage, outcome = attempts[-1]
    assert outcome == "the time budget ran out"
    n = len(attempts) - 1
    assert res.message == (f"time budget of 1.5 s (CPU) ran out in the {stage}, after "
                           f"{plural(n, 'attempt')} without a verified extremal")
    positions = _route_positions(attempts)
    assert positions == sorted(positions)  # the route's order
    # the first stage, the free extremal, cuts into the disc its closed form cuts into most
    assert attempts[0][0] == "free extremal"
    name, depth = _free_violation(TAIL_80)
    m = re.match(rf"violates {name} by ([0-9.e-]+) \(and 1 more constraint\(s\)\)$",
                 attempts[0][1])
    assert m and float(m.group(1)) == pytest.approx(depth, rel=1e-2)
    # the lateral seed has no solution here (its QP), before any solve from a seed
    assert attempts[1] == ("lateral seed",
                           "no seed: the QP of the sides the free path is nearest to has no solution")
    for _, outcome in attempts:
        assert "[" not in outcome and len(outcome) <= 2 * MESSAGE_LIMIT


def test_a_penalty_solve_out_of_time_ends_its_sentence(monkeypatch):
    """The issue's slice (`pontryagin-cov slice ... --formulation penalty`): the message
    was cut off after '; ' (no exact stage had failed); the straight free extremal
    at x2 = 0.375 cuts 0.375 - (0.30 + 0.15) = 0.075 into the disc. The budget is
    counted on a step clock (32 readings), so that it runs out in the continuation
    on every machine (the continuation takes 0.5-0.9 s of CPU, about the budget)."""
    monkeypatch.setattr(budget, "time", StepClock(2.0**-6))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        res = solve_indirect(make_obstacle_slice(), formulation="penalty", time_budget=0.5)
    assert not res.success and res.status == NOT_CONVERGED
    assert res.message == ("time budget of 0.5 s (CPU) ran out in the penalty continuation, "
                           "after 1 attempt without a verified extremal")
    assert res.attempts == [("free extremal", "violates obstacle 0 by 0.075"),
                            ("penalty continuation", "the time budget ran out")]


def test_a_success_logs_the_stages_before_it_and_the_one_that_verified():
    """The report's obstacle slice: the lateral seed (one contact) verifies."""
    res = solve_indirect(make_obstacle_slice())
    assert res.success and len(res.message) <= MESSAGE_LIMIT
    assert res.message.startswith("exact multi-arc extremal")
    assert res.attempts[0] == ("free extremal", "violates obstacle 0 by 0.075")
    assert res.attempts[1][0] == "lateral seed"
    assert res.attempts[1][1].endswith(", 1 contact(s)")
    assert res.attempts[2:] == [("exact solve from the lateral seed", f"verified: {res.message}")]
    assert res.seed == "lateral"
    # with the direct warm start of `solve_slice`, that solve is the first stage
    warm = solve_slice(make_obstacle_slice(), warm_start="direct", cross_check=None)
    assert warm.success and warm.warm_start == "direct"
    assert [s for s, _ in warm.attempts] == ["direct warm start", "free extremal",
                                             "exact solve from the guess"]
    assert warm.attempts[-1][1] == f"verified: {warm.message}"


def test_a_free_slice_and_a_walled_off_one_have_one_attempt():
    free = solve_indirect(SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], w=0.5))
    assert free.success and free.message == "free extremal: no constraint active"
    assert free.attempts == [("free extremal", "verified: free extremal: no constraint active")]
    walled = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, corridor=(-0.5, 0.5),
                          obstacles=[Circle(5, -0.3, 0.4), Circle(5, 0.3, 0.4)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        for res in (solve_indirect(walled), solve_direct(walled)):
            assert res.status == INFEASIBLE
            assert res.message == ("no passage: obstacle 0, obstacle 1 wall off the corridor "
                                   "x2 in [-0.5, 0.5] between x0 and xf")
            assert res.attempts == [("passage check", res.message)]


def test_the_json_of_a_slice_carries_its_attempts(capsys):
    import json

    from pontryagin_cov.cli import main

    from test_cli import OBSTACLE_SLICE

    assert main(["slice", *OBSTACLE_SLICE, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["attempts"][0] == ["free extremal", "violates obstacle 0 by 0.075"]
    assert out["attempts"][-1] == ["exact solve from the lateral seed", f"verified: {out['message']}"]


def test_reasons_phrase_and_with_reason():
    assert reasons_phrase([]) == ""
    assert reasons_phrase(["a"]) == "a"
    assert reasons_phrase(["a", "b", "a"]) == "a (2 of 3), and 1 other reason"
    assert reasons_phrase(["a", "b", "c"], shown=2) == "a (1 of 3), b (1 of 3), and 1 other reason"
    assert with_reason("it failed", "why") == "it failed (why)"
    assert with_reason("it failed", "") == "it failed"
    assert with_reason("it failed", "x" * MESSAGE_LIMIT) == "it failed"
