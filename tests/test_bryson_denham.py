"""The Bryson-Denham closed forms, derived by SymPy, against the book and themselves."""

import numpy as np
import pytest
import sympy as sp

from pontryagin_cov.teaching_bryson_denham import ARC_LIMIT, TOUCH_LIMIT, derive, regime, slice_cost, solution

t, a = sp.symbols("t a", positive=True)


def test_book_values():
    d = derive()
    assert d["free"]["x"] == t - t**2 and d["free"]["J"] == 2
    # Bryson & Ho: a boundary arc on [3a, 1 - 3a] and J = 4 / (9 a)
    assert d["arc"]["t1"] == 3 * a and sp.simplify(d["arc"]["J"] - 4 / (9 * a)) == 0
    assert d["touch"]["t1"] == sp.Rational(1, 2)


@pytest.mark.parametrize("kind", ["free", "touch", "arc"])
def test_each_regime_meets_its_conditions(kind):
    r = derive()[kind]
    x = r["x"]
    v = sp.diff(x, t)
    assert x.subs(t, 0) == 0 and v.subs(t, 0) == 1
    # the costate equations of H = u^2 / 2 + lam_x v + lam_v u, and u = -lam_v
    assert sp.simplify(sp.diff(x, t, 2) - r["u"]) == 0
    assert sp.simplify(r["u"] + r["lam_v"]) == 0
    assert sp.simplify(sp.diff(r["lam_v"], t) + r["lam_x"]) == 0
    assert sp.diff(r["lam_x"], t) == 0
    # the junction conditions that were solved hold on the result
    t1 = sp.Rational(1, 2) if r["t1"] is None else r["t1"]
    assert sp.simplify(v.subs(t, t1)) == (0 if kind != "free" else 0)
    if kind != "free":
        assert sp.simplify(x.subs(t, t1) - a) == 0
    if kind == "arc":
        assert sp.simplify(r["u"].subs(t, t1)) == 0


def test_costs_are_continuous_across_the_structure_changes():
    d = derive()
    assert sp.simplify(d["touch"]["J"].subs(a, TOUCH_LIMIT) - d["free"]["J"]) == 0
    assert sp.simplify(d["touch"]["J"].subs(a, ARC_LIMIT) - d["arc"]["J"].subs(a, ARC_LIMIT)) == 0
    # the jump vanishes where the touch appears
    assert d["touch"]["nu"].subs(a, TOUCH_LIMIT) == 0


@pytest.mark.parametrize("a_value, kind", [(0.3, "free"), (0.25, "free"), (0.2, "touch"),
                                           (1 / 6, "touch"), (0.1, "arc"), (0.05, "arc")])
def test_numeric_solution(a_value, kind):
    s = np.linspace(0, 1, 20001)
    sol = solution(a_value, s)
    assert sol["regime"] == kind == regime(a_value)
    assert np.max(sol["x"]) <= a_value + 1e-12
    assert sol["x"][[0, -1]] == pytest.approx([0, 0], abs=1e-12)
    assert sol["v"][[0, -1]] == pytest.approx([1, -1], abs=1e-12)
    # J by quadrature of the sampled control against the closed form
    u = sol["u"]
    J = 0.5 * np.sum(0.5 * (u[1:] ** 2 + u[:-1] ** 2) * np.diff(s))
    assert J == pytest.approx(sol["J"], rel=1e-7)
    if kind != "free":
        assert np.max(sol["x"]) == pytest.approx(a_value, abs=1e-9)
        assert sol["nu"] > 0
    if kind == "arc":
        assert sol["t1"] == pytest.approx((3 * a_value, 1 - 3 * a_value), abs=1e-12)
        assert sol["J"] == pytest.approx(4 / (9 * a_value), rel=1e-12)


def test_slice_cost_of_the_embedding():
    # J_slice = w tf + 2 (1 - w) J with tf = 1
    assert slice_cost(0.1, 0.5) == pytest.approx(0.5 + 4 / 0.9, rel=1e-12)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_bound(bad):
    with pytest.raises(ValueError, match="`a`"):
        regime(bad)
