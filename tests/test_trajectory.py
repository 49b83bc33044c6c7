"""`CoveragePlan.trajectory`: the whole plan as one time series."""

import warnings

import numpy as np
import pytest

import pontryagin_cov as pc

ONE_DISC = pc.Circle(2.0, 0.33, 0.05)


@pytest.fixture(scope="module")
def turned():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return pc.plan_coverage(pc.Field.rectangle(4.0, 1.0), 0.125, [ONE_DISC], turns="optimal")


def _reintegrated(tr):
    """States rebuilt from the first one and the controls alone.

    Between samples the control is linear (every arc of an extremal is a cubic),
    so x' = v, v' = u integrates exactly: v+ = v + h (u0 + u1) / 2,
    p+ = p + h v + h^2 (2 u0 + u1) / 6. A piece boundary appears twice (h = 0).
    """
    X = np.vstack([tr.x, tr.y, tr.vx, tr.vy])
    U = np.vstack([tr.ux, tr.uy])
    x = X[:, 0].copy()
    worst = 0.0
    for i, h in enumerate(np.diff(tr.t)):
        x = np.concatenate([x[:2] + h * x[2:] + h * h * (2 * U[:, i] + U[:, i + 1]) / 6,
                            x[2:] + h * (U[:, i] + U[:, i + 1]) / 2])
        worst = max(worst, float(np.max(np.abs(x - X[:, i + 1]))))
    return worst


def test_optimal_turns_give_one_continuous_executable_trajectory(turned):
    tr = turned.trajectory()
    assert tr.executable and set(tr.kind) == {"sweep", "turn"}
    assert np.max(tr.jumps) <= 1e-9
    # 4 sweeps (sweep 1, windowed around the disc, is 3 segments) and 3 turns:
    # 9 pieces, 8 breaks
    assert [len(r.get("segments") or [r]) for r in turned.slices] == [1, 3, 1, 1]
    assert len(tr.breaks) == (4 + 2) + 3 - 1
    # each standard turn (speed 1 reversed, 2r = 0.25 across, w = 0.5) is the
    # closed-form free extremal: T = 3 / sqrt(2)
    for k in range(3):
        t = tr.t[(tr.kind == "turn") & (tr.index == k)]
        assert t[-1] - t[0] == pytest.approx(3 / np.sqrt(2), abs=1e-8)
    total = turned.metrics.time + sum(r.tf for r in turned.turns)
    assert tr.t[-1] == pytest.approx(total, rel=1e-12)


def test_states_are_reproduced_from_the_controls(turned):
    assert _reintegrated(turned.trajectory()) < 1e-9


def test_straight_connectors_are_marked_not_executable():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan = pc.plan_coverage(pc.Field.rectangle(4.0, 1.0), 0.125)
    tr = plan.trajectory()
    assert not tr.executable and "connector" in set(tr.kind)
    # speed 1 along +x at a sweep's end, speed 1 across on the connector
    assert np.max(tr.jumps) == pytest.approx(1.0, abs=1e-9)


def test_uniform_grid(turned):
    tr = turned.trajectory(dt=0.01)
    assert np.all(np.diff(tr.t) > 0)
    np.testing.assert_allclose(np.diff(tr.t), 0.01, atol=1e-9)
    assert tr.t[-1] <= turned.trajectory().t[-1] + 1e-12


@pytest.mark.parametrize("kwargs, name", [({"dt": 0.0}, "dt"), ({"dt": "0.1"}, "dt"),
                                          ({"samples": 1}, "samples"),
                                          ({"samples": 2.5}, "samples")])
def test_bad_arguments(turned, kwargs, name):
    with pytest.raises(ValueError, match=f"`{name}`"):
        turned.trajectory(**kwargs)
