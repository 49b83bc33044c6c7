"""Property-based tests (hypothesis) over random slices, random fields and random junk.

* Only the documented exceptions are raised: `TypeError` and `ValueError`
  for bad input, nothing while solving (non-convergence is a result).
* Every returned success passes an independent dense verification
  (`verify_success`): end states, the dynamics, every constraint on a grid of
  20001 points to 1e-6 (a penalty fallback, ``method='penalty'``, too: it
  stands for the exact extremal), the reported ``max_violation`` never below
  the measured one, the cost by quadrature.
* Every failure or infeasible slice is reported, never dropped: a slice
  result for each sweep, in order, with a status from the one table.

Profiles: ``ci`` (the default, 410 cases in all, a few seconds each test) and
``large`` (10,000 slices, 10,000 fields and 3,500 junk inputs, by hand:
``PONTRYAGIN_COV_HYPOTHESIS=large python -m pytest tests/test_properties.py
--hypothesis-show-statistics``). Both are derandomised, so a run is
reproducible; ``PONTRYAGIN_COV_HYPOTHESIS=explore`` draws fresh cases.

For a long run by hand, ``PONTRYAGIN_COV_HYPOTHESIS_LOG=cases.jsonl`` appends
one JSON line per case as it ends (test, outcome, seconds, the case's repr, the
error of a failing case), so an interrupted run still has its counts, and
``PONTRYAGIN_COV_HYPOTHESIS_KEEP_GOING=1`` records a failing case in that log
and goes on to the next case instead of stopping to shrink it; the module then
fails at its end, listing every failure (a failure is never dropped).
"""

import collections
import functools
import json
import math
import os
import time
import traceback
import warnings

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

import pontryagin_cov as pc  # noqa: E402
from pontryagin_cov.exceptions import (INFEASIBLE, SLICE_MESSAGES,  # noqa: E402
                                       PontryaginCovWarning)

#: Cases per test in each profile: (free slices, obstacle slices, fields in report
#: mode, fields in complete mode, junk inputs).
PROFILES = {"ci": (120, 50, 30, 10, 200), "large": (5000, 5000, 8000, 2000, 3500),
            "explore": (120, 50, 30, 10, 200)}
PROFILE = os.environ.get("PONTRYAGIN_COV_HYPOTHESIS", "ci")
COUNTS = dict(zip(("free", "obstacle", "field", "complete", "junk"), PROFILES[PROFILE]))
COMMON = dict(deadline=None, database=None, derandomize=PROFILE != "explore",
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

#: What the cases gave, printed at the end of the module (``-s`` shows it).
OUTCOMES = collections.Counter()
LOG = os.environ.get("PONTRYAGIN_COV_HYPOTHESIS_LOG")
KEEP_GOING = os.environ.get("PONTRYAGIN_COV_HYPOTHESIS_KEEP_GOING") == "1"
FAILURES = []

N_CHECK = 20001
TOL = 1e-6


@pytest.fixture(scope="module", autouse=True)
def _print_outcomes():
    yield
    print(f"\nproperty cases ({PROFILE}):", dict(sorted(OUTCOMES.items())))
    assert not FAILURES, f"{len(FAILURES)} failing cases (kept going): {FAILURES}"


def logged(test):
    """Log each case of `test` (`LOG`), and with `KEEP_GOING` record a failing case
    and go on; placed under ``@given``, so it wraps one case."""
    @functools.wraps(test)
    def case(**kwargs):
        before, start, error = OUTCOMES.copy(), time.perf_counter(), None
        try:
            test(**kwargs)
        except hypothesis.errors.UnsatisfiedAssumption:
            raise
        except Exception as exc:
            error = "".join(traceback.format_exception_only(type(exc), exc)).strip()
            if not KEEP_GOING:
                raise
            FAILURES.append((test.__name__, repr(kwargs), error))
            OUTCOMES[f"FAILED {test.__name__}"] += 1
        finally:
            if LOG:
                row = dict(test=test.__name__, seconds=round(time.perf_counter() - start, 3),
                           outcome=dict(OUTCOMES - before), case=repr(kwargs), error=error)
                with open(LOG, "a") as f:
                    f.write(json.dumps(row) + "\n")
    return case


def _grids(res):
    """Uniform grids of about `N_CHECK` points in all, one per piece of the result's
    trajectory: the pieces meet at ``sol.junctions``, where the control may jump
    (a complete-mode sweep's window waypoints: the whole state is fixed there and
    the costates jump), so Simpson's rule is applied piece by piece; across a jump
    it would be off by ~h * jump (measured: 2.4e-6 relative on a cost whose
    piecewise quadrature agrees to 2.5e-7). A grid's last point is the left limit
    of its piece (the trajectory returns the right one at a junction)."""
    tf = float(res.tf)
    junctions = np.atleast_1d(getattr(res.sol, "junctions", np.zeros(0)))
    edges = np.concatenate([[0.0], np.sort(junctions[(junctions > 0) & (junctions < tf)]), [tf]])
    grids = []
    for a, b in zip(edges[:-1], edges[1:]):
        n = max(3, 2 * int(N_CHECK * (b - a) / tf / 2) + 1)
        t = np.linspace(a, b, n)
        sample = t.copy()
        if b < tf:
            sample[-1] = b - 1e-13 * tf
        grids.append((t, sample))
    return grids


def _samples(res, problem, sample):
    y = np.asarray(res.sol(sample), dtype=float)
    control = getattr(res.sol, "control", None)
    u = control(sample) if control is not None else -y[6:8] / (2 * (1 - problem.w))
    return y[:4], u


def verify_success(res, problem):
    """Check a successful result against the problem itself, not against the solver's
    own verdict: end states, x' = f(x, u) integrated, constraints, cost."""
    assert res.success and res.status == 0
    tf = float(res.tf)
    assert math.isfinite(tf) and tf > 0
    pieces = [(t,) + _samples(res, problem, sample) for t, sample in _grids(res)]
    x = np.hstack([p[1] for p in pieces])
    scale = 1.0 + float(np.max(np.abs(x)))
    np.testing.assert_allclose(x[:, 0], problem.x0, atol=TOL * scale)
    np.testing.assert_allclose(x[:, -1], problem.xf, atol=TOL * scale)

    def integral(f):  # Simpson on each piece (exact for the cubic arcs), summed
        return sum(_integral(t, f(xp, up)) for t, xp, up in pieces)

    # The dynamics: positions integrate velocities, velocities integrate u.
    for pos, vel in ((0, 2), (1, 3)):
        assert integral(lambda xp, up: xp[vel]) == pytest.approx(x[pos, -1] - x[pos, 0],
                                                                 abs=1e-5 * scale)
    for k in (0, 1):
        assert integral(lambda xp, up: up[k]) == pytest.approx(x[2 + k, -1] - x[2 + k, 0],
                                                               abs=1e-5 * scale)
    worst = _violation(problem, x[0], x[1])
    # Every success meets every constraint to 1e-6, a penalty fallback too
    # (until it was judged at constraint_tol, one passed at 7.4e-5 inside a disc).
    assert worst <= TOL
    assert worst <= float(res.max_violation) + 1e-9  # the result's own report is honest
    running = integral(lambda xp, up: problem.w + (1 - problem.w) * (up[0] ** 2 + up[1] ** 2))
    assert running == pytest.approx(float(res.cost), rel=1e-6, abs=1e-9)


def _integral(t, f):
    h = t[1] - t[0]
    return float(h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum()))


def _violation(problem, x1, x2):
    """The largest violation of any constraint over the samples (a distance, >= 0)."""
    worst = [0.0]
    if problem.corridor is not None:
        lo, hi = problem.corridor
        worst += [lo - x2.min()] if lo is not None else []
        worst += [x2.max() - hi] if hi is not None else []
    if problem.x1_bounds is not None:
        lo, hi = problem.x1_bounds
        worst += [lo - x1.min()] if lo is not None else []
        worst += [x1.max() - hi] if hi is not None else []
    worst += [ob.r - float(np.min(np.hypot(x1 - ob.x, x2 - ob.y))) for ob in problem.obstacles]
    return float(max(worst))


def check_reported(res):
    """A result that is not a success says so, with a status from the one table."""
    if res.success:
        return "solved"
    assert res.status in SLICE_MESSAGES and res.status != 0
    assert isinstance(res.message, str) and res.message
    return "infeasible" if res.status == INFEASIBLE else "failed"


def _solve(problem):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        res = pc.solve_indirect(problem)
    if res.success:
        verify_success(res, problem)
    kind = check_reported(res)
    OUTCOMES[f"slice {kind}"] += 1
    if res.method == "penalty":
        OUTCOMES[f"slice {kind} (penalty fallback)"] += 1
    return kind


speed = st.floats(-2.0, 2.0, allow_nan=False)
weight = st.floats(0.05, 0.95)


@settings(max_examples=COUNTS["free"], **COMMON)
@given(length=st.floats(0.5, 20.0), dy=st.floats(-2.0, 2.0), w=weight,
       v=st.tuples(speed, speed, speed, speed))
@logged
def test_random_free_slices(length, dy, w, v):
    problem = pc.SliceProblem([0.0, 0.0, v[0], v[1]], [length, dy, v[2], v[3]], w)
    assert _solve(problem) == "solved"  # unconstrained: the closed form always exists


@st.composite
def obstacle_slices(draw):
    half = draw(st.floats(0.3, 1.0))
    length = draw(st.floats(3.0, 12.0))
    v = draw(st.sampled_from([0.0, 1.0]) | st.floats(0.2, 2.0))
    discs = []
    for _ in range(draw(st.integers(1, 2))):
        r = draw(st.floats(0.05, 0.3 * half))
        discs.append(pc.Circle(draw(st.floats(1.0, length - 1.0)),
                               draw(st.floats(-0.8 * half, 0.8 * half)), r))
    if draw(st.integers(0, 2)) == 0:  # a disc across the corridor: often no passage
        discs.append(pc.Circle(length / 2, draw(st.floats(-0.5 * half, 0.5 * half)),
                               min(draw(st.floats(1.0, 1.8)) * half, length / 2 - 0.5)))
    bounds = (0.0, length) if draw(st.booleans()) else None
    return pc.SliceProblem([0.0, 0.0, v, 0.0], [length, 0.0, v, 0.0], draw(weight),
                           corridor=(-half, half), obstacles=discs, x1_bounds=bounds)


@settings(max_examples=COUNTS["obstacle"], **COMMON)
@given(problem=obstacle_slices())
@logged
def test_random_obstacle_slices(problem):
    hypothesis.note(repr(problem))
    kind = _solve(problem)
    assert kind in ("solved", "failed", "infeasible")
    # infeasible exactly when a chain of discs walls the corridor off (status 6)
    assert (kind == "infeasible") == bool(problem.blocking_obstacles())


@st.composite
def convex_fields(draw):
    """A rectangle, or the convex hull of 3 to 7 random points (area >= 4)."""
    if draw(st.booleans()):
        return pc.Field.rectangle(draw(st.floats(2.0, 6.0)), draw(st.floats(2.0, 6.0)))
    from shapely.geometry import MultiPoint

    points = draw(st.lists(st.tuples(st.floats(0.0, 6.0), st.floats(0.0, 6.0)),
                           min_size=3, max_size=7))
    hull = MultiPoint(points).convex_hull
    hypothesis.assume(hull.geom_type == "Polygon" and hull.area >= 4.0
                      and hull.minimum_rotated_rectangle.length / hull.area < 3.0)
    return pc.Field(list(hull.exterior.coords))


@st.composite
def fields(draw):
    field = draw(convex_fields())
    radius = draw(st.floats(0.3, 0.9))
    n = draw(st.integers(0, 3))
    seed = draw(st.integers(0, 2**16))
    try:
        obstacles = pc.random_obstacles(field, n, seed=seed,
                                        rad_scale=draw(st.sampled_from([0.04, 0.6])))
    except ValueError as exc:  # no room for a disc in a thin field: refused, naming `n`
        assert str(exc).startswith("`n`: could not place")
        hypothesis.assume(False)
    theta = draw(st.none() | st.floats(0.0, math.pi, exclude_max=True))
    return field, radius, obstacles, dict(
        w=draw(weight), boundary_speed=draw(st.sampled_from([0.0, 1.0]) | st.floats(0.2, 2.0)),
        theta=theta)


@settings(max_examples=COUNTS["field"], **COMMON)
@given(case=fields())
@logged
def test_random_fields_report_every_slice(case):
    _check_plan(case, "report")


@settings(max_examples=COUNTS["complete"], **COMMON)
@given(case=fields())
@logged
def test_random_fields_complete_mode(case):
    """Complete mode: a windowed sweep is checked as any slice, against the sweep's
    own SliceProblem (its ends, corridor, discs), piece by piece (`_grids`). A window
    whose solve fails is retried wider (up to three solves), so each solve gets a
    time budget of 2 s rather than 8: the property holds for any budget."""
    _check_plan(case, "complete", {"time_budget": 2.0})


def _check_plan(case, mode, solver_options=None):
    field, radius, obstacles, kwargs = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        try:
            plan = pc.plan_coverage(field, radius, obstacles, mode=mode,
                                    solver_options=solver_options, **kwargs)
        except ValueError as exc:  # a field narrower than one swath across the sweeps
            assert str(exc).startswith("`radius`") and "too large" in str(exc)
            OUTCOMES["field refused: radius too large"] += 1
            return
    n = len(plan.geometry)
    assert n >= 1 and [r["index"] for r in plan.slices] == list(range(n))
    kinds = [check_reported(r) for r in plan.slices]
    OUTCOMES[f"field ({mode})"] += 1
    OUTCOMES.update(f"field ({mode}) slice {k}" for k in kinds)
    OUTCOMES.update(f"field ({mode}) slice {k} (penalty fallback)"
                    for k, r in zip(kinds, plan.slices) if r.get("method") == "penalty")
    for sl, res, kind in zip(plan.geometry, plan.slices, kinds):
        if kind == "solved":
            verify_success(res, sl.problem)
        if kind == "infeasible":
            assert sl.problem is None and sl.blocking and res.get("blocking") == sl.blocking
    assert (plan.n_solved, plan.n_failed, plan.n_infeasible) == (
        kinds.count("solved"), kinds.count("failed"), kinds.count("infeasible"))
    data = plan.to_dict(n_samples=5)
    assert [s["index"] for s in data["slices"]] == list(range(n))
    assert data["counts"]["slices"] == n


junk = (st.none() | st.booleans() | st.text(max_size=4) | st.floats()
        | st.integers(-10**400, 10**400) | st.lists(st.floats(), max_size=5)
        | st.lists(st.text(max_size=2), min_size=4, max_size=4)
        | st.tuples(st.floats(), st.floats()) | st.tuples(st.integers(-10**400, 10**400),
                                                          st.floats())
        | st.just([0, 0, 0, 0]) | st.just(0.5) | st.just((None, 1.0)) | st.just({"a": 1})
        # rings: pairs mixing bools, strings, huge or non-finite numbers into valid ones
        | st.lists(st.tuples(st.booleans() | st.floats() | st.integers(-10**400, 10**400)
                             | st.text(max_size=2), st.floats(0, 4)), min_size=3, max_size=5)
        | st.just([(1, 1), (2, 1), (2, 2)]) | st.just([[(1, 1), (2, 1), (2, 2)]]))

VALID = {
    "problem": dict(x0=[0, 0.375, 1, 0], xf=[10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625),
                    obstacles=[pc.Circle(5, 0.3, 0.15)], x1_bounds=(0, 10)),
    "circle": dict(x=5, y=0.3, r=0.15),
    "rectangle": dict(width=4, height=4, origin=(0, 0)),
    "field": dict(vertices=[(0, 0), (4, 0), (4, 4), (0, 4)], holes=[[(1, 1), (2, 1), (2, 2)]]),
    "plan": dict(radius=1.0, obstacles=(), w=0.5, boundary_speed=1.0, theta=None,
                 solver_options=None, max_slices=1000, max_obstacles=1000),
}
CALLS = {"problem": lambda a: pc.SliceProblem(**a), "circle": lambda a: pc.Circle(**a),
         "rectangle": lambda a: pc.Field.rectangle(**a), "field": lambda a: pc.Field(**a),
         "plan": lambda a: pc.plan_coverage(pc.Field.rectangle(4, 4), **a)}
ARGUMENTS = [(k, name) for k, args in VALID.items() for name in args]


@settings(max_examples=COUNTS["junk"], **COMMON)
@given(target=st.sampled_from(ARGUMENTS), value=junk)
@logged
def test_junk_input_raises_only_the_documented_errors(target, value):
    """One argument junk, the others valid: a TypeError or ValueError naming it, or a
    valid object (a junk value may be valid: 0.5, a pair...)."""
    kind, name = target
    args = dict(VALID[kind], **{name: value})
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PontryaginCovWarning)
            CALLS[kind](args)
        OUTCOMES["junk accepted"] += 1
    except (TypeError, ValueError) as exc:
        OUTCOMES[f"junk {type(exc).__name__}"] += 1
        message = str(exc)
        assert message.startswith("`") and "`" in message[1:], message  # names the input
        assert "\n" not in message
