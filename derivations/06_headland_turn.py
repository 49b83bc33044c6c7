# %% [markdown]
# # 6. A turn in a headland
#
# Between two sweeps that end on a straight field edge at speed $v$, $2r$
# apart, the plan turns in a headland of width $h$ beyond the edge
# (`pontryagin_cov.coverage.turns`). In the turn's frame ($x_2$ along the
# edge's outward normal, $x_1$ along the edge) the turn is a slice:
#
# $$\min J = \int_0^T w + (1 - w)(u_1^2 + u_2^2)\,dt, \quad
#   x(0) = (0, 0, 0, v),\ x(T) = (2r, 0, 0, -v), \quad x_2 \le h,$$
#
# with a free final time $T$. This document derives its solution in closed
# form, up to one minimisation over $T$, and checks `solve_turn` against it.

# %%
import math

import numpy as np
import sympy as sp
from scipy.optimize import brentq

from pontryagin_cov import Field
from pontryagin_cov.coverage.turns import solve_turn, turn_space
from pontryagin_cov import teaching_bryson_denham as bd
from pontryagin_cov.teaching import document, fmt

doc = document()
T, r, h, v, w, s = sp.symbols("T r h v w s", positive=True)
a = sp.Symbol("a", positive=True)

# %% [markdown]
# ## The turn separates at a fixed $T$
#
# The running cost is $w$ plus a sum over the axes, the dynamics are two
# independent double integrators, and the constraint $x_2 \le h$ involves
# $x_2$ only. At a fixed $T$ the problem is therefore two problems:
#
# * $x_1$: rest to rest over $2r$ in the time $T$, the unconstrained cubic,
#   with $\int u_1^2 = 12 (2r)^2 / T^3$ (document 1);
# * $x_2$: from $0$ at speed $v$ back to $0$ at speed $-v$ under
#   $x_2 \le h$. With $x_2(t) = v T X(t / T)$ this is the Bryson-Denham
#   problem of document 5 for $X$ on $[0, 1]$ with the bound
#   $a = h / (v T)$, and $\int_0^T u_2^2\,dt = (v^2 / T) \int_0^1 X''^2\,ds
#   = (v^2 / T)\, 2 J_{BD}(a)$.
#
# The free final time then minimises
# $J(T) = w T + (1 - w)\left(48 r^2 / T^3 + 2 v^2 J_{BD}(h / (v T)) / T\right)$.

# %%
d = bd.derive()
E1 = 12 * (2 * r) ** 2 / T**3


def cost(J_bd):
    """J(T) for the Bryson-Denham cost J_bd(a), a = h / (v T)."""
    return w * T + (1 - w) * (E1 + 2 * v**2 * J_bd.subs(a, h / (v * T)) / T)


J_free = cost(sp.Integer(2) + 0 * a)
J_touch = sp.simplify(cost(d["touch"]["J"].subs(sp.Symbol("a", positive=True), a)))
J_arc = sp.simplify(cost(d["arc"]["J"].subs(sp.Symbol("a", positive=True), a)))
doc.eq(sp.Eq(sp.Symbol("J_{free}(T)"), J_free), sp.Eq(sp.Symbol("J_{touch}(T)"), J_touch),
       sp.Eq(sp.Symbol("J_{arc}(T)"), J_arc))

# %% [markdown]
# Unconstrained ($a \ge 1/4$: the headland is not reached) $dJ/dT = 0$ is a
# quadratic in $T^2$; with a boundary arc ($a \le 1/6$) the term of $x_2$,
# $8 v^3 (1 - w) / (9 h)$, does not depend on $T$ at all, so $T$ is the
# time of the $x_1$ motion alone:

# %%
T_free = sp.solve(sp.diff(J_free, T).subs({w: sp.Rational(1, 2), v: 1, r: sp.Rational(1, 8)}),
                  T)
T_arc = (144 * (1 - w) * r**2 / w) ** sp.Rational(1, 4)
assert sp.simplify(sp.diff(J_arc, T).subs(T, T_arc)) == 0   # the stationary point
T_free = [t_ for t_ in T_free if t_.is_positive]
doc.eq(sp.Eq(sp.Symbol("T_{free}"), T_free[0]), sp.Eq(sp.Symbol("T_{arc}"), T_arc))
doc.check("T_free at w = 1/2, v = 1, r = 1/8", float(T_free[0]), 3 / math.sqrt(2), atol=1e-14)
doc.md("The boundary arc is $x_2 = h$ on $[3 a T, T - 3 a T] = [3h/v, T - 3h/v]$ "
       "(document 5), valid while $h \\le v T / 6$.")

# %% [markdown]
# ## Checked against `solve_turn`
#
# The report's settings: $w = 1/2$, $v = 1$, $r = 0.125$, the turn at the
# right edge of the 10 x 10 field. Width $r$ lies in the boundary-arc regime,
# width $2r$ in the touch-point regime, an unbounded headland gives the free
# turn; each $T$ is the root of $dJ/dT$ (Brent's method), and the bound
# $a = h / (v T)$ there lies in the regime's range.

# %%
R, W, V = 0.125, 0.5, 1.0
field = Field.rectangle(10.0, 10.0)
xa, xb = np.array([10.0, R, V, 0.0]), np.array([10.0, 3 * R, -V, 0.0])
values = {r: R, w: W, v: V}
rows = []
for width, regime, J_T in ((math.inf, "free", J_free), (2 * R, "touch", J_touch),
                           (R, "arc", J_arc)):
    res = solve_turn(xa, xb, turn_space(field, W, [], width))
    J_h = J_T.subs(values).subs(h, width if math.isfinite(width) else 1.0)
    T_opt = brentq(sp.lambdify(T, sp.diff(J_h, T)), 0.5, 3.0, xtol=1e-15)   # dJ/dT = 0
    if math.isfinite(width):   # the regime's formula holds at its own optimum
        lo, hi = {"touch": (1 / 6, 1 / 4), "arc": (0.0, 1 / 6)}[regime]
        assert lo <= width / (V * T_opt) <= hi
    name = "unbounded" if not math.isfinite(width) else f"h = {fmt(width / R, 3)} r"
    doc.check(f"{name}: tf of solve_turn", res.tf, T_opt, rtol=1e-9)
    doc.check(f"{name}: J of solve_turn", res.cost, float(J_h.subs(T, T_opt)), rtol=1e-9)
    touches = [x.t_start for x in res.arcs if x.kind == "touch"]
    rows.append([name, regime, fmt(T_opt, 10), fmt(float(J_h.subs(T, T_opt)), 10),
                 ", ".join(fmt(t_, 6) for t_ in touches) or "-"])
doc.table(["headland", "regime", "T", "J", "touch times of solve_turn"], rows)
res = solve_turn(xa, xb, turn_space(field, W, [], R))
doc.check("h = r: T = (144 (1 - w) r^2 / w)^(1/4)", res.tf,
          float(T_arc.subs(values)), rtol=1e-8)
doc.check("h = r: entry of the boundary arc, 3h/v", min(x.t_start for x in res.arcs
                                                        if x.kind == "touch"), 3 * R, atol=1e-8)

# %% [markdown]
# ## Width 0
#
# With $h = 0$ the turn must stay inside the field, and a sweep that reaches
# the edge with an outward speed cannot: the sweeps then end at rest
# (`plan_coverage(..., headland=0)` sets `boundary_speed = 0`), and the turn
# is the rest-to-rest move along the edge, $T = (36 (1 - w) (2r)^2 / w)^{1/4}$.

# %%
rest = solve_turn(np.array([10.0, R, 0.0, 0.0]), np.array([10.0, 3 * R, 0.0, 0.0]),
                  turn_space(field, W, [], 0.0))
doc.check("h = 0: tf of the rest-to-rest turn", rest.tf, (36 * (1 - W) * (2 * R) ** 2 / W) ** 0.25,
          rtol=1e-9)
doc.check("h = 0: largest excursion beyond the edge", max(rest.headland_excess, 0.0), 0.0,
          atol=1e-12)
