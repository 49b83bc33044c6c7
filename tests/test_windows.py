"""Direct seeds on windows of a long slice (`pontryagin_cov.ocp.windows`)."""

import numpy as np
import pytest

from pontryagin_cov import Circle, SliceProblem, solve_indirect
from pontryagin_cov.ocp import windows
from pontryagin_cov.ocp.guess import free_extremal

# Slice 77 of the 40 x 40 field of `benchmarks/bench_scaling.py --part fields`: a
# sweep of length 40 in a corridor of width 0.5; the free extremal (the straight
# line) cuts one disc, of radius 0.244 at x = 29.86, which leaves a gap of 0.03 at
# the top, with discs close by on both sides.
LONG = SliceProblem([0.0, 0.0, 1.0, 0.0], [40.0, 0.0, 1.0, 0.0], 0.5, corridor=(-0.25, 0.25),
                    obstacles=[Circle(30.315962481378254, -0.26538643814937046, 0.11807783525437038),
                               Circle(6.312488496956057, 0.3741303570757921, 0.2112956430146133),
                               Circle(24.290239339118184, 0.26529420156329664, 0.09905859362916888),
                               Circle(29.86037605803418, 0.018073156136317436, 0.2435605058339081),
                               Circle(33.242805365541216, -0.38829369699990224, 0.22765582458137348),
                               Circle(6.3597124287297895, -0.3876571770561412, 0.1603507919798821)],
                    x1_bounds=(0.0, 40.0))


def test_a_window_is_the_run_inside_a_disc_grown_by_three_corridor_widths():
    free = free_extremal(LONG)
    (a, b), = windows.violation_windows(LONG, free)
    # the free extremal is the straight line x2 = 0: it is inside the disc for
    # |x1 - 29.86| < sqrt(r^2 - 0.018^2), and the window reaches 3 x 0.5 beyond
    c = LONG.obstacles[3]
    half = np.sqrt(c.r**2 - c.y**2)
    x = free(np.array([a, b]))[0]
    np.testing.assert_allclose(x, [c.x - half - 1.5, c.x + half + 1.5], atol=2 * 40 / 4000)


def test_the_windowed_seed_gives_the_whole_slice_direct_seeds_extremal(monkeypatch):
    res = solve_indirect(LONG)
    assert res.success and res.method == "indirect" and res.seed == "direct"
    # the same slice with no windowed seed: the whole-slice direct seeds (2.7 s)
    monkeypatch.setattr(windows, "MAX_FRACTION", 0.0)
    ref = solve_indirect(LONG)
    assert ref.success and ref.seed == "direct"
    assert res.cost == pytest.approx(ref.cost, abs=1e-9)
    assert res.cost == pytest.approx(9.370688194379865, abs=1e-9)
    assert res.max_violation <= 1e-9 and res.max_hamiltonian <= 1e-6


def test_a_short_slice_has_no_windowed_seed():
    p = SliceProblem([0.0, 0.0, 1.0, 0.0], [2.0, 0.0, 1.0, 0.0], 0.5, corridor=(-0.25, 0.25),
                     obstacles=[Circle(1.0, 0.05, 0.2)])
    seed, why = windows.windowed_seed(p, free_extremal(p), None)
    assert seed is None and "not a long slice" in why
