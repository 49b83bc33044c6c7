"""Property-based tests (hypothesis) over random slices, random fields and random junk.

* Only the documented exceptions are raised: `TypeError` and `ValueError`
  for bad input, nothing while solving (non-convergence is a result).
* Every returned success passes an independent dense verification
  (`verify_success`): end states, the dynamics, every constraint on a grid of
  20001 points to 1e-6 (1e-4 for the documented penalty fallback,
  ``method='penalty'``), the reported ``max_violation`` never below the
  measured one, the cost by quadrature.
* Every failure or infeasible slice is reported, never dropped: a slice
  result for each sweep, in order, with a status from the one table.

Profiles: ``ci`` (the default, 400 cases in all, a few seconds each test) and
``large`` (10,000 cases in all, by hand:
``PONTRYAGIN_COV_HYPOTHESIS=large python -m pytest tests/test_properties.py
--hypothesis-show-statistics``). Both are derandomised, so a run is
reproducible; ``PONTRYAGIN_COV_HYPOTHESIS=explore`` draws fresh cases.
"""

import collections
import math
import os
import warnings

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

import pontryagin_cov as pc  # noqa: E402
from pontryagin_cov.exceptions import (INFEASIBLE, SLICE_MESSAGES,  # noqa: E402
                                       PontryaginCovWarning)

#: Cases per test in each profile: (free slices, obstacle slices, fields, junk inputs).
PROFILES = {"ci": (120, 50, 30, 200), "large": (3500, 2500, 500, 3500),
            "explore": (120, 50, 30, 200)}
PROFILE = os.environ.get("PONTRYAGIN_COV_HYPOTHESIS", "ci")
COUNTS = dict(zip(("free", "obstacle", "field", "junk"), PROFILES[PROFILE]))
COMMON = dict(deadline=None, database=None, derandomize=PROFILE != "explore",
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

#: What the cases gave, printed at the end of the module (``-s`` shows it).
OUTCOMES = collections.Counter()

N_CHECK = 20001
TOL = 1e-6
PENALTY_TOL = 1e-4  # solve_indirect's penalty_tol: the penalty fallback's accuracy floor


@pytest.fixture(scope="module", autouse=True)
def _print_outcomes():
    yield
    print(f"\nproperty cases ({PROFILE}):", dict(sorted(OUTCOMES.items())))


def _samples(res, problem):
    t = np.linspace(0.0, float(res.tf), N_CHECK)
    y = np.asarray(res.sol(t), dtype=float)
    control = getattr(res.sol, "control", None)
    u = control(t) if control is not None else -y[6:8] / (2 * (1 - problem.w))
    return t, y[:4], u


def verify_success(res, problem):
    """Check a successful result against the problem itself, not against the solver's
    own verdict: end states, x' = f(x, u) integrated, constraints, cost."""
    assert res.success and res.status == 0
    tf = float(res.tf)
    assert math.isfinite(tf) and tf > 0
    t, x, u = _samples(res, problem)
    scale = 1.0 + float(np.max(np.abs(x)))
    np.testing.assert_allclose(x[:, 0], problem.x0, atol=TOL * scale)
    np.testing.assert_allclose(x[:, -1], problem.xf, atol=TOL * scale)
    # The dynamics: positions integrate velocities, velocities integrate u
    # (Simpson on the fine grid, exact for the cubic arcs).
    for pos, vel in ((0, 2), (1, 3)):
        assert _integral(t, x[vel]) == pytest.approx(x[pos, -1] - x[pos, 0], abs=1e-5 * scale)
    for k in (0, 1):
        assert _integral(t, u[k]) == pytest.approx(x[2 + k, -1] - x[2 + k, 0],
                                                   abs=1e-5 * scale)
    worst = _violation(problem, x[0], x[1])
    # An exact extremal meets every constraint to 1e-6; the penalty fallback
    # (method 'penalty', documented) is accepted up to its floor penalty_tol.
    assert worst <= (PENALTY_TOL if res.method == "penalty" else TOL)
    assert worst <= float(res.max_violation) + 1e-9  # the result's own report is honest
    running = problem.w + (1 - problem.w) * (u[0] ** 2 + u[1] ** 2)
    assert _integral(t, running) == pytest.approx(float(res.cost), rel=1e-6, abs=1e-9)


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
    return kind


speed = st.floats(-2.0, 2.0, allow_nan=False)
weight = st.floats(0.05, 0.95)


@settings(max_examples=COUNTS["free"], **COMMON)
@given(length=st.floats(0.5, 20.0), dy=st.floats(-2.0, 2.0), w=weight,
       v=st.tuples(speed, speed, speed, speed))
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
def test_random_fields_report_every_slice(case):
    field, radius, obstacles, kwargs = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        try:
            # mode 'report': each slice is its SliceProblem as posed, which the
            # independent check below measures ('complete' slices track a reference
            # with a cost of their own: tests/test_complete.py)
            plan = pc.plan_coverage(field, radius, obstacles, mode="report", **kwargs)
        except ValueError as exc:  # a field narrower than one swath across the sweeps
            assert str(exc).startswith("`radius`") and "too large" in str(exc)
            OUTCOMES["field refused: radius too large"] += 1
            return
    n = len(plan.geometry)
    assert n >= 1 and [r["index"] for r in plan.slices] == list(range(n))
    kinds = [check_reported(r) for r in plan.slices]
    OUTCOMES["field"] += 1
    OUTCOMES.update(f"field slice {k}" for k in kinds)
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
        | st.just([0, 0, 0, 0]) | st.just(0.5) | st.just((None, 1.0)) | st.just({"a": 1}))

VALID = {
    "problem": dict(x0=[0, 0.375, 1, 0], xf=[10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625),
                    obstacles=[pc.Circle(5, 0.3, 0.15)], x1_bounds=(0, 10)),
    "circle": dict(x=5, y=0.3, r=0.15),
    "rectangle": dict(width=4, height=4, origin=(0, 0)),
    "plan": dict(radius=1.0, obstacles=(), w=0.5, boundary_speed=1.0, theta=None,
                 solver_options=None, max_slices=1000, max_obstacles=1000),
}
CALLS = {"problem": lambda a: pc.SliceProblem(**a), "circle": lambda a: pc.Circle(**a),
         "rectangle": lambda a: pc.Field.rectangle(**a),
         "plan": lambda a: pc.plan_coverage(pc.Field.rectangle(4, 4), **a)}
ARGUMENTS = [(k, name) for k, args in VALID.items() for name in args]


@settings(max_examples=COUNTS["junk"], **COMMON)
@given(target=st.sampled_from(ARGUMENTS), value=junk)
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
