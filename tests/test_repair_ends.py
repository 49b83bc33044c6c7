"""A repair pass's ends lie outside every disc, overlapping discs too (issue 14: found by the
10,000-case profile of tests/test_properties.py, where such an end made the repair
transfer's SliceProblem refuse its `xf` and plan_coverage raise a ValueError)."""

import math

import numpy as np
import pytest

from pontryagin_cov import Circle
from pontryagin_cov.coverage.repair import _outside


def _clear_of(point, discs):
    return min(math.hypot(point[0] - d.x, point[1] - d.y) - d.r for d in discs)


def test_an_end_moved_out_of_one_disc_is_moved_out_of_the_overlapping_one():
    # Checked in this order, the start leaves disc 1 at x = 0.601, inside disc 0.
    discs = [Circle(1.0, 0.0, 0.5), Circle(0.0, 0.0, 0.6), Circle(4.2, 0.0, 0.5),
             Circle(5.0, 0.0, 0.45)]
    p, q = _outside(np.array([0.0, 0.0]), np.array([5.0, 0.0]), discs)
    assert p[0] == pytest.approx(1.0 + 0.5 + 1e-3, abs=1e-12) and p[1] == 0.0  # past both
    assert q[0] == pytest.approx(4.2 - 0.5 - 1e-3, abs=1e-12) and q[1] == 0.0  # the far end
    assert _clear_of(p, discs) >= 1e-3 - 1e-12 and _clear_of(q, discs) >= 1e-3 - 1e-12


def test_a_pass_inside_a_chain_of_discs_is_dropped():
    discs = [Circle(0.0, 0.0, 0.6), Circle(1.0, 0.0, 0.6)]
    assert _outside(np.array([0.0, 0.0]), np.array([1.0, 0.0]), discs) is None
