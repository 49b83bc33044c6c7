"""Shared fixtures: the report's obstacle slice, a guard against the package's warnings,
and the reintegration of a sampled trajectory from its controls."""

import contextlib
import warnings

import numpy as np
import pytest

from pontryagin_cov.exceptions import PontryaginCovWarning
from pontryagin_cov.ocp.problem import Circle, SliceProblem

#: The obstacle slice of the README and the derivations: a sweep at speed 1
#: along x2 = 0.375, its corridor, and one disc under the sweep line.
X0 = (0, 0.375, 1, 0)
XF = (10, 0.375, 1, 0)
CORRIDOR = (0.125, 0.625)
OBSTACLE = Circle(5, 0.30, 0.15)


def make_obstacle_slice(w=0.5, *, corridor=CORRIDOR, obstacles=(OBSTACLE,), **kwargs):
    """The obstacle slice (a fresh `SliceProblem`), with any argument overridden."""
    return SliceProblem(X0, XF, w, corridor=corridor, obstacles=list(obstacles), **kwargs)


@pytest.fixture
def obstacle_slice():
    """The obstacle slice, ``J = 3.44362847`` (tests/test_indirect.py)."""
    return make_obstacle_slice()


@contextlib.contextmanager
def no_package_warning():
    """Fail on any of the package's own warnings inside the block (others pass)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", PontryaginCovWarning)
        yield


def reintegrated(t, X, U):
    """States rebuilt from the first one and the controls alone; the largest error.

    Between samples the control is linear (every arc of an extremal is a cubic,
    and the samples hold every junction and break), so x' = v, v' = u
    integrates exactly: v+ = v + h (u0 + u1) / 2, p+ = p + h v + h^2 (2 u0 + u1) / 6.
    A break appears twice (h = 0).
    """
    x = X[:, 0].copy()
    worst = 0.0
    for i, h in enumerate(np.diff(t)):
        x = np.concatenate([x[:2] + h * x[2:] + h * h * (2 * U[:, i] + U[:, i + 1]) / 6,
                            x[2:] + h * (U[:, i] + U[:, i + 1]) / 2])
        worst = max(worst, float(np.max(np.abs(x - X[:, i + 1]))))
    return worst


class StepClock:
    """A CPU clock that advances ``step`` seconds at each reading: a time budget
    measured on it (``monkeypatch.setattr(budget, "time", StepClock(...))``) runs out
    after the same work on every machine."""

    def __init__(self, step):
        self.step, self.readings = step, 0

    def process_time(self):
        self.readings += 1
        return self.readings * self.step
