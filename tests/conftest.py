"""Shared fixtures: the report's obstacle slice, and a guard against the package's warnings."""

import contextlib
import warnings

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
