# %% [markdown]
# # 5. A fixed final time: the Bryson-Denham problem
#
# The textbook test of an indirect method with a state constraint
# (Bryson & Ho, sec. 3.11):
#
# $$\min J = \tfrac12 \int_0^1 u^2\,dt, \quad x'' = u, \quad x(0) = 0,\ x'(0) = 1,\
#   x(1) = 0,\ x'(1) = -1, \quad x(t) \le a .$$
#
# Its final time is fixed. This document shows what changes in the
# necessary conditions when $t_f$ is fixed, derives the three regimes of the
# solution in closed form (SymPy, `pontryagin_cov.teaching_bryson_denham`), and solves
# the problem with the package's indirect and direct solvers, posed as a
# slice: $x_2$ is the book's $x$ under the one-sided corridor $x_2 \le a$,
# $x_1$ at rest, `SliceProblem(..., tf=1)`.

# %%
import numpy as np
import sympy as sp

from pontryagin_cov import SliceProblem, necessary_conditions, solve_indirect
from pontryagin_cov import teaching_bryson_denham as bd
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.teaching import document, fmt

doc = document()
nc = necessary_conditions()
t, a = sp.symbols("t a", positive=True)
W = 0.5  # the slice's time weight: its cost is w + 2 (1 - w) J, its costates 2 (1 - w) times the book's

# %% [markdown]
# ## Fixed $t_f$: no transversality, $H$ constant
#
# With a free final time the transversality condition is $H(t_f) = 0$
# (document 1). With $t_f$ given there is no such condition: the boundary
# value problem closes with $t_f = T$ instead (in the stacked multi-arc
# problem: the arc durations sum to $T$). What remains is the constancy of
# $H$, because $H$ does not depend on $t$ explicitly. SymPy computes
# $dH/dt = H_t + H_x x' + H_\lambda \lambda'$ along an extremal
# ($x' = H_\lambda$, $\lambda' = -H_x$, $H_u = 0$):

# %%
eq_fixed, why_fixed = nc.final_time_condition(fixed=True)
eq_free, why_free = nc.final_time_condition(fixed=False)
doc.eq(sp.Eq(sp.Symbol(r"\frac{dH}{dt}"), nc.hamiltonian_rate), eq_fixed)
doc.md("Free $t_f$: " + why_free + ".")
doc.md("Fixed $t_f$: " + why_fixed + ".")

# %% [markdown]
# The slice's $H$ is $w + 2(1 - w) H_{book}$ with
# $H_{book} = u^2/2 + \lambda_x v + \lambda_v u$: a fixed $t_f$ leaves it at a
# value of its own, which the solver reports as `hamiltonian_level`, and
# `max_hamiltonian` measures $\max |H(t) - H(t_f)|$.

# %% [markdown]
# ## The three regimes
#
# Where the constraint is inactive, $\lambda_x' = -H_x = 0$ and
# $\lambda_v' = -\lambda_x$, so $u = -\lambda_v$ is linear and every arc is a
# cubic. `teaching_bryson_denham.derive` solves, for each regime, the boundary
# conditions and the junction conditions of the first arc (the path is
# symmetric about $t = 1/2$):

# %%
d = bd.derive()
names = {"free": "unconstrained, $a \\ge 1/4$", "touch": "one touch point, $1/6 \\le a \\le 1/4$",
         "arc": "a boundary arc, $a \\le 1/6$"}
for kind in ("free", "touch", "arc"):
    r = d[kind]
    doc.md(f"**{names[kind]}**: the conditions solved")
    doc.eq(*r["conditions"])
    doc.md("give, on the first arc $[0, t_1]$,")
    doc.eq(sp.Eq(sp.Symbol("x"), r["x"]), sp.Eq(sp.Symbol("u"), r["u"]),
           sp.Eq(sp.Symbol(r"\lambda_x"), r["lam_x"]), sp.Eq(sp.Symbol(r"\lambda_v"), r["lam_v"]))
    rhs = [sp.Eq(sp.Symbol("J"), r["J"])]
    if r["t1"] is not None:
        rhs = [sp.Eq(sp.Symbol("t_1"), r["t1"])] + rhs + [sp.Eq(sp.Symbol(r"\nu"), r["nu"])]
    doc.eq(*rhs)

# %% [markdown]
# At a junction the costate jumps by $\nu \nabla g$ with $g = a - x \ge 0$:
# $\lambda_x$ falls by $\nu$. At the touch point $\lambda_x$ is odd about
# $t = 1/2$, so $\nu = 2 \lambda_x$; on the boundary arc $x = a$, $u = 0$ and
# both costates vanish, so $\lambda_x$ falls to 0 at the entry and from 0 at
# the exit. The structure changes where the touch appears ($\nu = 0$ at
# $a = 1/4$) and where $u(t_1) = 0$ is reached at the touch ($a = 1/6$); the
# cost is continuous at both:

# %%
doc.eq(sp.Eq(sp.Symbol("J_{touch}(1/4)"), d["touch"]["J"].subs(a, bd.TOUCH_LIMIT)),
       sp.Eq(sp.Symbol("J_{touch}(1/6)"), d["touch"]["J"].subs(a, bd.ARC_LIMIT)),
       sp.Eq(sp.Symbol("J_{arc}(1/6)"), d["arc"]["J"].subs(a, bd.ARC_LIMIT)))

# %% [markdown]
# ## Indirect and direct, side by side
#
# The slice `SliceProblem([0, 0, 0, 1], [0, 0, 0, -1], w=0.5,
# corridor=(None, a), tf=1)`, solved by `solve_indirect` (exact multi-arc
# extremal: the boundary arc of the corridor edge is two touch points
# enclosing a free arc on the edge) and by `solve_direct` (LGL segments
# broken at the contacts, SLSQP; for a fixed $t_f$ the break times are
# polished by Newton's method, see below). The
# slice cost is $w + 2(1 - w) J$.

# %%
A_SHOWN = (0.3, 0.2, 0.1)
solved = {}
rows = []
for av in A_SHOWN:
    x0, xf, corridor = bd.slice_problem_data(av)
    p = SliceProblem(x0, xf, W, corridor=corridor, tf=1.0)
    ind, dct = solve_indirect(p), solve_direct(p)
    ref = bd.solution(av, [0.0])
    solved[av] = (ind, dct, ref)
    t_ind = [arc.t_start for arc in ind.arcs if arc.kind == "touch"]
    rows.append([fmt(av, 3), ref["regime"], fmt(bd.slice_cost(av, W), 10), fmt(ind.cost, 10),
                 fmt(dct.cost, 8), ", ".join(fmt(x, 6) for x in ref["t1"]) or "-",
                 ", ".join(fmt(x, 10) for x in t_ind) or "-",
                 ", ".join(fmt(x, 7) for x in dct.breaks) or "-"])
doc.table(["a", "regime", "J closed form", "J indirect", "J direct", "t1 closed form",
           "t1 indirect", "t1 direct"], rows)

# %%
for av in A_SHOWN:
    ind, dct, ref = solved[av]
    J = bd.slice_cost(av, W)
    doc.check(f"a = {av}: indirect cost", ind.cost, J, atol=1e-8)
    doc.check(f"a = {av}: direct cost", dct.cost, J, atol=1e-8)
    nus = [arc.multiplier for arc in ind.arcs if arc.kind == "touch"]
    for k, (t1, nu) in enumerate(zip(ref["t1"], nus)):
        touch = [arc for arc in ind.arcs if arc.kind == "touch"][k]
        doc.check(f"a = {av}: indirect junction {k + 1}", touch.t_start, t1, atol=1e-6)
        doc.check(f"a = {av}: jump of lambda_2 at junction {k + 1} (2 (1 - w) nu)", nu,
                  2 * (1 - W) * ref["nu"], rtol=1e-8)
    for k, t1 in enumerate(ref["t1"]):
        doc.check(f"a = {av}: direct junction {k + 1}", dct.breaks[k], t1, atol=1e-6, digits=7)

# %% [markdown]
# The direct solver's break times are polished for a fixed $t_f$: with the
# breaks fixed, the NLP's optimum is the exact piecewise cubic, and Newton's
# method finds the breaks where it is stationary: $dV/db = 0$ at a touch
# point (the envelope gradient from the KKT multipliers), and the
# continuity of the control, $u(t_1^-) = 0$, at the entry and exit of a
# boundary arc. There $dV/db = (1 - w)\,u(t_1^-)^2$ has a double root, and an
# entry later than $3a$ lowers the cost (by about $10^{-10}$) while the arc
# before it overshoots $x = a$ only below SLSQP's feasibility tolerance
# (measured: $1.2 \cdot 10^{-10}$ at $b_1 = 0.3002$): without the polish the
# entry at $a = 0.1$ was $1.7 \cdot 10^{-4}$ early.
#
# ## The costate jump and the boundary-arc multiplier

# %%
def draw_jumps(path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(11, 6), sharex=True)
    tt = np.linspace(0.0, 1.0, 2001)
    for col, av in enumerate(A_SHOWN):
        ind, dct, ref = solved[av]
        s = bd.solution(av, tt)
        ax = axes[0, col]
        ax.plot(tt, s["x"], "k-", lw=2.5, alpha=0.3, label="closed form")
        ax.plot(tt, ind.sol(tt)[1], "b-", lw=1, label="indirect")
        ax.plot(dct.t_nodes, dct.x_nodes[1], "r.", ms=4, label="direct (nodes)")
        ax.axhline(av, color="0.5", ls=":")
        ax.set(title=f"a = {av} ({ref['regime']})", ylabel="x_2 = x")
        ax = axes[1, col]
        ax.plot(tt, 2 * (1 - W) * s["lam_x"], "k-", lw=2.5, alpha=0.3, label="2(1-w) lambda_x")
        ax.plot(tt, ind.sol(tt)[5], "b-", lw=1, label="indirect lambda_2")
        ax.plot(dct.t_nodes, dct.lam_nodes[1], "r.", ms=4, label="direct lambda_2 (KKT)")
        for arc in ind.arcs:
            if arc.kind == "touch":  # the jump nu at a junction, from the left limit down
                left = float(ind.sol(np.array([arc.t_start - 1e-9]))[5, 0])
                ax.vlines(arc.t_start, left, left - arc.multiplier, color="g", lw=2)
        if ref["regime"] == "arc":  # on the arc: eta = -lambda_4 = 0
            on = (tt > ref["t1"][0]) & (tt < ref["t1"][1])
            ax.plot(tt[on], -ind.sol(tt[on])[7], "g-", lw=2, label="eta on the arc")
        ax.set(xlabel="t", ylabel="lambda_2")
        if ref["regime"] == "free":
            ax.set_ylim(-1, 1)
    axes[0, 0].legend(fontsize=7)
    axes[1, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


doc.figure("figures/bryson_denham_solutions.png", draw_jumps,
           "Bryson-Denham at a = 0.3, 0.2, 0.1: x and lambda_2, indirect and direct")
doc.md("Top: the path; bottom: $\\lambda_2 = 2(1 - w)\\lambda_x$ with the jump "
       "multipliers $\\nu$ drawn as green stems from the left limit (downwards: "
       "$\\lambda_2$ falls by $\\nu$ at each junction) and, on the boundary arc, its multiplier "
       "$\\eta = -\\lambda_4$, which is zero: the constraint acts only through "
       "the jumps at the entry and the exit.")

# %% [markdown]
# ## The cost as a function of $a$

# %%
A_CURVE = np.round(np.linspace(0.05, 0.3, 11), 6)
J_indirect = []
for av in A_CURVE:
    x0, xf, corridor = bd.slice_problem_data(av)
    J_indirect.append(solve_indirect(SliceProblem(x0, xf, W, corridor=corridor, tf=1.0)).cost)
J_closed = np.array([bd.slice_cost(av, W) for av in A_CURVE])
doc.check("largest |J indirect - J closed form| over the 11 values of a",
          np.max(np.abs(np.array(J_indirect) - J_closed)), 0.0, atol=1e-8)
doc.table(["a", "regime", "J closed form", "J indirect"],
          [[fmt(av, 4), bd.regime(av), fmt(jc, 10), fmt(ji, 10)]
           for av, jc, ji in zip(A_CURVE, J_closed, J_indirect)])


def draw_cost(path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    aa = np.linspace(0.05, 0.3, 501)
    ax.plot(aa, [bd.slice_cost(v, W) for v in aa], "k-", label="closed form w + 2(1-w) J(a)")
    ax.plot(A_CURVE, J_indirect, "bo", ms=5, label="solve_indirect, tf = 1")
    for lim, name in ((bd.ARC_LIMIT, "a = 1/6: touch -> boundary arc"),
                      (bd.TOUCH_LIMIT, "a = 1/4: free -> touch")):
        ax.axvline(float(lim), color="0.5", ls="--")
        ax.text(float(lim) + 0.003, ax.get_ylim()[1] * 0.9, name, fontsize=8, rotation=90,
                va="top")
    ax.set(xlabel="a", ylabel="slice cost", title="Bryson-Denham: cost against the bound a")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


doc.figure("figures/bryson_denham_cost.png", draw_cost,
           "Bryson-Denham: the cost against a, with both structure changes marked")
doc.md("The cost is $w + 2(1 - w) \\cdot 2 = 2.5$ above $a = 1/4$, rises along "
       "the touch-point branch, and follows $w + 2(1 - w) \\cdot 4/(9a)$ below "
       "$a = 1/6$; it is continuous at both changes of structure.")
