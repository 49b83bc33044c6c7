r"""
The Bryson-Denham problem: x(t) for several bounds a
====================================================

**Objective**: reproduce the book's figure of the optimal x(t) of::

    min 1/2 int_0^1 u^2 dt,  x'' = u,  x(0) = 0, x'(0) = 1,  x(1) = 0, x'(1) = -1,  x <= a

(Bryson & Ho, "Applied Optimal Control", sec. 3.11) for several a: the free
parabola for a >= 1/4, one touch point at t = 1/2 for 1/6 <= a <= 1/4, a
boundary arc on [3a, 1 - 3a] for a < 1/6.

**States**: the slice's x = (x1, x2, x3, x4); x2 is the book's x, x4 its
velocity, x1 rests at 0.

**Inputs**: u = (u1, u2), the acceleration (u1 = 0).

**Known parameters**: a fixed final time tf = 1 (``SliceProblem(..., tf=1)``),
the one-sided corridor x2 <= a, w = 0.5 (the slice's cost is
w + 2 (1 - w) J and its costates 2 (1 - w) times the book's).

Each bound is solved by the indirect method (``solve_indirect``, the exact
multi-arc extremal) and compared with the closed form of
``pontryagin_cov.teaching_bryson_denham``.
"""

# %%
import os
import sys

import numpy as np

from pontryagin_cov import SliceProblem, solve_indirect
from pontryagin_cov import teaching_bryson_denham as bd

# the folder of everything this example writes (the tests point it at a tmp dir)
OUT = os.environ.get("PONTRYAGIN_COV_EXAMPLE_OUT", "bryson_denham-output")
os.makedirs(OUT, exist_ok=True)
W = 0.5
bounds = [0.3, 0.25, 0.2, 1 / 6, 0.125, 0.1, 0.075, 0.05]
if len(sys.argv) > 1:  # e.g. `python bryson_denham.py 3`: fewer bounds
    bounds = list(np.round(np.linspace(0.3, 0.05, int(sys.argv[1])), 6))

results = {}
for a in bounds:
    x0, xf, corridor = bd.slice_problem_data(a)
    res = solve_indirect(SliceProblem(x0, xf, W, corridor=corridor, tf=1.0))
    results[a] = res
    J_book = (res.cost - W) / (2 * (1 - W))  # the book's J from the slice cost
    junctions = ", ".join(f"{arc.t_start:.6f}" for arc in res.arcs if arc.kind == "touch")
    print(f"a = {a:.4f} ({bd.regime(a):>5}): J = {J_book:.10f} "
          f"(closed form {bd.solution(a, [0.0])['J']:.10f}), max x = {np.max(res.x[1]):.6f}, "
          f"junctions [{junctions}]")

# %% The book's figure: x(t) for each a
from matplotlib.figure import Figure  # noqa: E402

fig = Figure(figsize=(7, 4.2), layout="constrained")
ax = fig.subplots()
t = np.linspace(0.0, 1.0, 1001)
for a, res in results.items():
    line, = ax.plot(t, res.sol(t)[1], label=f"a = {a:.3g} ({bd.regime(a)})")
    ax.axhline(a, color=line.get_color(), ls=":", lw=0.8)
ax.set_xlabel("t")
ax.set_ylabel("x(t)")
ax.set_title("Bryson-Denham: the optimal x(t) under x <= a (tf = 1)")
ax.legend(fontsize=8)
ax.grid(alpha=0.3)
fig.savefig(os.path.join(OUT, "bryson_denham.png"), dpi=120)
print("wrote", os.path.join(OUT, "bryson_denham.png"))
