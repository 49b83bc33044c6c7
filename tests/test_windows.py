"""Direct seeds on windows of a long slice (`pontryagin_cov.ocp.windows`)."""

import numpy as np
import pytest

from conftest import StepClock

from pontryagin_cov import Circle, SliceProblem, solve_indirect
from pontryagin_cov.exceptions import ConvergenceWarning
from pontryagin_cov.ocp import budget, windows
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


# Slice 137 of the same field: a slalom in 1.5 length units (above a disc at
# x = 29.74, below one at 30.15 through a gap of 0.07 between them, above one at
# 31.24). From the free seed every touch-point solve fails, and the whole-slice
# direct seeds ran out of the 8 s budget; a segmented direct solve of the whole
# slice (25 s) gives J = 11.149198, above the exact one as a discretisation is.
SLALOM = SliceProblem([0.0, 0.0, 1.0, 0.0], [40.0, 0.0, 1.0, 0.0], 0.5, corridor=(-0.25, 0.25),
                      obstacles=[Circle(21.907931049094913, 0.32810420189640865, 0.17318703421809273),
                                 Circle(6.322434284014079, -0.09863807758868859, 0.029704853103864313),
                                 Circle(31.239551608560067, -0.24912204233456237, 0.231076033684221),
                                 Circle(20.356814501329143, -0.3717943019534289, 0.21573472434012494),
                                 Circle(30.145813610377, 0.058387516023444164, 0.2192145574466179),
                                 Circle(29.744559584748917, -0.22379733155558768, 0.20067148979704055)],
                      x1_bounds=(0.0, 40.0))


def test_the_windowed_seed_solves_a_slalom_the_whole_slice_seeds_do_not(monkeypatch):
    from pontryagin_cov.ocp import indirect

    found = []
    original = indirect._Route._exact_from_windows

    def spy(self, *args):
        result = original(self, *args)
        found.append(result is not None)
        return result

    monkeypatch.setattr(indirect._Route, "_exact_from_windows", spy)
    # the lateral seed (tried before the direct seeds) solves it too; without it:
    monkeypatch.setattr(indirect._Route, "exact_from_lateral", lambda self: None)
    res = solve_indirect(SLALOM)
    assert found == [True]  # the answer came from the windowed seed
    assert res.success and res.method == "indirect" and res.seed == "direct"
    assert res.max_violation <= 1e-9 and res.max_hamiltonian <= 1e-6
    assert res.cost == pytest.approx(11.148308809314262, abs=1e-8)
    assert res.cost < 11.149198  # the segmented direct solve's J
    # with no windowed seed the whole-slice seeds find nothing within a budget of 1 s
    # counted on a step clock (256 readings: the same work on every machine)
    monkeypatch.setattr(windows, "MAX_FRACTION", 0.0)
    monkeypatch.setattr(budget, "time", StepClock(2.0**-8))
    with pytest.warns(ConvergenceWarning, match="time budget of 1 s"):
        ref = solve_indirect(SLALOM, time_budget=1.0)
    assert found == [True, False]  # the windowed seed was asked and gave none
    assert not ref.success and ref.status == 1
    assert ref.message.startswith("time budget of 1 s (CPU) ran out in the ")
    assert ref.attempts[-1][1] == "the time budget ran out"
    assert not any(outcome.startswith("verified") for _, outcome in ref.attempts)


def test_a_short_slice_has_no_windowed_seed():
    p = SliceProblem([0.0, 0.0, 1.0, 0.0], [2.0, 0.0, 1.0, 0.0], 0.5, corridor=(-0.25, 0.25),
                     obstacles=[Circle(1.0, 0.05, 0.2)])
    seed, why = windows.windowed_seed(p, free_extremal(p), None)
    assert seed is None and "not a long slice" in why


def test_a_fixed_final_time_has_no_windowed_seed():
    fixed = SliceProblem(LONG.x0, LONG.xf, LONG.w, corridor=LONG.corridor, obstacles=LONG.obstacles,
                         x1_bounds=LONG.x1_bounds, tf=1.1 * free_extremal(LONG).tf)
    seed, why = windows.windowed_seed(fixed, free_extremal(fixed), None)
    assert seed is None and "fixed final time" in why
