"""The Bryson-Denham problem: the textbook test of a state constraint, in closed form.

.. math::

    \\min\\; J = \\tfrac12 \\int_0^1 u^2\\,dt, \\qquad x'' = u, \\qquad
    x(0) = 0,\\; x'(0) = 1,\\; x(1) = 0,\\; x'(1) = -1, \\qquad x(t) \\le a .

Its solution changes structure with ``a`` [1]_:

* ``a >= 1/4``: the constraint is inactive, ``x = t - t^2``, ``J = 2``;
* ``1/6 <= a <= 1/4``: one touch point at ``t = 1/2``;
* ``a <= 1/6``: a boundary arc ``x = a`` on ``[3a, 1 - 3a]``, ``J = 4 / (9a)``.

`derive` obtains each regime from its conditions by SymPy, not from the
book's results: the arcs are cubics (``u`` is linear where the constraint is
inactive, since ``lam_v' = -lam_x`` and ``lam_x`` is constant); their
coefficients and the junction times solve the boundary, junction and
tangency conditions (and, at the entry of a boundary arc of this
second-order constraint, continuity of the control, ``u(t1-) = 0``). The
costates follow from ``H = u^2 / 2 + lam_x v + lam_v u``: ``u = -lam_v`` and
``lam_x = -lam_v'``. At a junction the costate jumps as in the package's
convention (``g = a - x >= 0``, ``lam(t1+) = lam(t1-) + nu grad g``, so
``lam_x`` falls by ``nu``); on a boundary arc ``u = 0`` and both costates
vanish (the arc is a free arc between two contact junctions, as the
package solves a corridor boundary arc).

It embeds in a slice exactly: ``x2`` is the Bryson-Denham ``x`` under the
one-sided corridor ``x2 <= a``, with ``x1`` at rest. With the slice cost
``w + (1 - w)|u|^2`` on the fixed final time ``tf = 1``, the slice's cost is
``w + 2 (1 - w) J`` and its costates are ``2 (1 - w)`` times these
(`slice_cost`, `slice_problem_data`).

References
----------
.. [1] A. E. Bryson, Y.-C. Ho, "Applied Optimal Control", 1975, sec. 3.11,
   example 3.
"""

import functools

import numpy as np
import sympy as sp

__all__ = ["derive", "regime", "solution", "slice_cost", "slice_problem_data",
           "TOUCH_LIMIT", "ARC_LIMIT"]

#: Above this bound the constraint is inactive (the free path peaks at 1/4).
TOUCH_LIMIT = sp.Rational(1, 4)
#: Below this bound the touch point becomes a boundary arc.
ARC_LIMIT = sp.Rational(1, 6)

t, a = sp.symbols("t a", positive=True)


def _cubic(name):
    c = sp.symbols(f"{name}0:4", real=True)
    return c, c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3


def _costates(x):
    """``(u, lam_x, lam_v)`` of an unconstrained arc ``x(t)``."""
    u = sp.diff(x, t, 2)
    lam_v = -u
    lam_x = -sp.diff(lam_v, t)
    return sp.simplify(u), sp.simplify(lam_x), sp.simplify(lam_v)


@functools.lru_cache(maxsize=None)
def derive():
    """The three regimes, derived by SymPy.

    Returns
    -------
    dict
        ``'free'``, ``'touch'`` and ``'arc'``, each a dict of SymPy
        expressions in ``t`` and ``a``: ``x``, ``u``, ``lam_x``, ``lam_v`` on
        the first arc (``[0, t1]``; the path is symmetric about ``t = 1/2``,
        ``x``, ``u`` and ``lam_v = -u`` even, ``lam_x`` odd), the junction time ``t1`` (``None``
        for the free path), the cost ``J``, the jump ``nu`` of ``lam_x`` at each
        junction, and ``conditions``, the equations that were solved.
    """
    out = {}
    # free: x(0) = 0, x'(0) = 1, x(1) = 0, x'(1) = -1
    c, x = _cubic("c")
    v = sp.diff(x, t)
    conds = [sp.Eq(x.subs(t, 0), 0), sp.Eq(v.subs(t, 0), 1),
             sp.Eq(x.subs(t, 1), 0), sp.Eq(v.subs(t, 1), -1)]
    x_free = x.subs(sp.solve(conds, c, dict=True)[0])
    u, lam_x, lam_v = _costates(x_free)
    out["free"] = dict(x=sp.expand(x_free), u=u, lam_x=lam_x, lam_v=lam_v, t1=None,
                       J=sp.integrate(u**2 / 2, (t, 0, 1)), nu=sp.Integer(0), conditions=conds)

    # touch at t1 = 1/2 (symmetry): x(t1) = a, x'(t1) = 0 (tangency)
    c, x = _cubic("d")
    v = sp.diff(x, t)
    half = sp.Rational(1, 2)
    conds = [sp.Eq(x.subs(t, 0), 0), sp.Eq(v.subs(t, 0), 1),
             sp.Eq(x.subs(t, half), a), sp.Eq(v.subs(t, half), 0)]
    x_touch = x.subs(sp.solve(conds, c, dict=True)[0])
    u, lam_x, lam_v = _costates(x_touch)
    # lam_x is odd about 1/2: it jumps from lam_x to -lam_x, a fall of nu = 2 lam_x
    out["touch"] = dict(x=sp.expand(x_touch), u=sp.expand(u), lam_x=sp.expand(lam_x),
                        lam_v=sp.expand(lam_v), t1=half,
                        J=sp.factor(2 * sp.integrate(u**2 / 2, (t, 0, half))),
                        nu=sp.expand(2 * lam_x), conditions=conds)

    # boundary arc from t1: x(t1) = a, x'(t1) = 0, u(t1-) = 0 (control continuity)
    c, x = _cubic("e")
    t1 = sp.Symbol("t_1", positive=True)
    v = sp.diff(x, t)
    conds = [sp.Eq(x.subs(t, 0), 0), sp.Eq(v.subs(t, 0), 1), sp.Eq(x.subs(t, t1), a),
             sp.Eq(v.subs(t, t1), 0), sp.Eq(sp.diff(x, t, 2).subs(t, t1), 0)]
    sol = [s for s in sp.solve(conds, list(c) + [t1], dict=True) if s[t1].is_positive is not False]
    (sol,) = sol
    x_arc = sp.factor(x.subs(sol))
    u, lam_x, lam_v = _costates(x_arc)
    out["arc"] = dict(x=x_arc, u=sp.factor(u), lam_x=sp.factor(lam_x), lam_v=sp.factor(lam_v),
                      t1=sol[t1], J=sp.factor(2 * sp.integrate(u**2 / 2, (t, 0, sol[t1]))),
                      nu=sp.factor(lam_x), conditions=conds)
    return out


def regime(a_value):
    """The structure of the solution for the bound ``a``.

    Parameters
    ----------
    a_value : float
        The bound ``a > 0``.

    Returns
    -------
    str
        ``'free'`` for ``a >= 1/4``, ``'touch'`` for ``1/6 <= a < 1/4``,
        ``'arc'`` below.
    """
    a_value = float(a_value)
    if not np.isfinite(a_value) or a_value <= 0:
        raise ValueError(f"`a` must be positive and finite, got {a_value!r}.")
    if a_value >= float(TOUCH_LIMIT):
        return "free"
    return "touch" if a_value >= float(ARC_LIMIT) else "arc"


def solution(a_value, times):
    """The optimal ``x``, ``v``, ``u``, ``lam_x``, ``lam_v`` at ``times`` for bound ``a``.

    Parameters
    ----------
    a_value : float
        The bound ``a > 0``.
    times : array_like, shape (m,)
        Times in ``[0, 1]``.

    Returns
    -------
    dict
        ``regime``, ``J``, ``t1`` (junction times: ``()``, ``(1/2,)`` or
        ``(3a, 1 - 3a)``), ``nu`` (jump of ``lam_x`` at each junction) and the
        arrays ``x``, ``v``, ``u``, ``lam_x``, ``lam_v``, shape (m,). At a
        junction the left limit of a costate is returned.
    """
    kind = regime(a_value)
    r = derive()[kind]
    s = np.atleast_1d(np.asarray(times, dtype=float))
    if np.any((s < 0) | (s > 1)):
        raise ValueError("`times` must lie in [0, 1].")
    sub = {a: a_value}
    t1 = 0.5 if r["t1"] is None else float(r["t1"].subs(sub))
    fns = {k: sp.lambdify(t, r[k].subs(sub), "numpy") for k in ("x", "u", "lam_x", "lam_v")}
    fns["v"] = sp.lambdify(t, sp.diff(r["x"], t).subs(sub), "numpy")
    parity = {"x": 1, "v": -1, "u": 1, "lam_x": -1, "lam_v": 1}  # lam_v = -u is even
    out = {k: np.zeros_like(s) for k in parity}
    first, last = s <= t1, s > 1 - t1
    for k, f in fns.items():
        out[k][first] = np.broadcast_to(f(s[first]), s[first].shape)
        out[k][last] = parity[k] * np.broadcast_to(f(1 - s[last]), s[last].shape)
    if kind == "arc":
        mid = ~first & ~last
        out["x"][mid] = a_value  # on the arc: x = a, v = u = 0, costates 0
    out.update(regime=kind, J=float(r["J"].subs(sub)), nu=float(r["nu"].subs(sub).subs(t, t1)),
               t1=() if kind == "free" else ((t1,) if kind == "touch" else (t1, 1 - t1)))
    return out


def slice_cost(a_value, w):
    """The slice cost ``w tf + 2 (1 - w) J`` of the embedded problem (``tf = 1``).

    Parameters
    ----------
    a_value : float
        The bound ``a > 0``.
    w : float
        The slice's time weight, ``0 < w < 1``.

    Returns
    -------
    float
    """
    return float(w) + 2.0 * (1.0 - float(w)) * solution(a_value, [0.0])["J"]


def slice_problem_data(a_value, x1=0.0):
    """``(x0, xf, corridor)`` of the slice that embeds the problem with bound ``a``.

    Parameters
    ----------
    a_value : float
        The bound ``a > 0``.
    x1 : float
        Where ``x1`` rests.

    Returns
    -------
    x0, xf : list of float
        End states: ``x2`` is the Bryson-Denham ``x``, ``x4`` its rate.
    corridor : tuple
        ``(None, a)``: the one-sided corridor ``x2 <= a``.
    """
    return [x1, 0.0, 0.0, 1.0], [x1, 0.0, 0.0, -1.0], (None, float(a_value))
