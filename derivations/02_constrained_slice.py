# %% [markdown]
# # 2. The constrained slice
#
# A slice with a circular keep-out region (an obstacle) and a corridor
# between the neighbouring sweeps. The state constraints are written
# $g(x_1, x_2) \ge 0$. This document starts from the source report's
# formulation (an augmented state with a constant multiplier and indicator
# functions), shows why Newton's method cannot use it, derives the penalty
# formulation the package uses and the exact touch-point conditions, and
# compares the two on one obstacle slice. The last section lists the errata
# of the report. As in document 1, every equation is printed by SymPy from
# the package's own expressions.

# %%
import numpy as np
import sympy as sp

from pontryagin_cov import Circle, SliceProblem, necessary_conditions, solve_indirect
from pontryagin_cov.conditions import penalty, penalty_d1, penalty_d2
from pontryagin_cov.teaching import (Indicator, augmented_state, document, fmt,
                                     junction_display, penalty_path, report_eq5,
                                     transcription)

doc = document()
nc = necessary_conditions()
x, lam, u, w, mu = nc.x, nc.lam, nc.u, nc.w, nc.mu
x1, x2, x3, x4 = x
lamdot = sp.Matrix([sp.Symbol(rf"\dot{{\lambda}}_{i + 1}") for i in range(4)])

# %% [markdown]
# ## The report's formulation: an augmented state (its eq. (5))
#
# The report adds to the Hamiltonian a multiplier $\lambda_5$ times the sum of
# the squared violations of the field bounds and of the obstacle
# $(x_1 - x_o)^2 + (x_2 - y_o)^2 \ge r_o^2$, each switched on by an indicator
# $\mathbb{1}(z)$ (1 for $z > 0$, else 0). Written out correctly (the errata
# below list what the printed eq. (5) gets wrong):

# %%
eq5 = report_eq5()
doc.eq(sp.Eq(sp.Symbol("H_5"), eq5["H"]))

# %% [markdown]
# The multiplier belongs to an *augmented state* $x_5$ that accumulates the
# squared violations and must start and end at zero; $\lambda_5$ is its
# costate, constant because $H$ does not depend on $x_5$:

# %%
aug = augmented_state(eq5)
doc.eq(aug["rate"], *aug["boundary"], aug["costate"])

# %% [markdown]
# Since $\dot x_5 \ge 0$, the two end conditions force $\dot x_5 \equiv 0$:
# no violation anywhere. The idea is sound as a statement of the constraint;
# it fails as a set of necessary conditions to solve.
#
# ## Why the indicators defeat Newton's method
#
# The derivative of an indicator is a Dirac delta, zero wherever it exists:

# %%
z = sp.Symbol("z", real=True)
doc.eq(sp.Eq(sp.Derivative(Indicator(z), z), Indicator(z).diff(z)))

# %% [markdown]
# The obstacle's contribution to the costate equation
# $\dot\lambda_2 = -\partial H_5 / \partial x_2$ is

# %%
xo, yo, ro = eq5["obstacle"]
obstacle_term = eq5["violations"][-1]
d_obst = -eq5["lam5"] * obstacle_term.diff(x2)
doc.eq(sp.Eq(sp.Symbol(r"\dot{\lambda}_2^{\mathrm{obstacle}}"), d_obst))

# %% [markdown]
# Every term carries an indicator or a delta multiplied by the violation,
# which is zero where the delta lives. So at every feasible point (outside
# the disc, where $\mathbb{1} = 0$) the contribution vanishes: along any
# feasible trajectory the costate equations are those of the free slice, and
# they receive **no information** about the obstacle. A path that touches the
# disc needs a kick in $\lambda$ there (see the touch-point conditions below),
# which this formulation cannot produce. In addition the end condition
# $x_5(t_f) = 0$ does not depend on $\lambda_5$ at a feasible solution (its
# derivative with respect to $\lambda_5$ is the integral of the same vanishing
# terms), so the Newton matrix of the boundary-value problem is singular and
# $\lambda_5$ is undetermined. Checked at a feasible point:

# %%
feasible = {x1: xo, x2: yo + 2 * ro}  # above the disc, outside it
val = d_obst.subs(feasible).replace(
    lambda e: isinstance(e, (Indicator, sp.DiracDelta)), lambda e: e.func(sp.expand(e.args[0])))
doc.eq(sp.Eq(sp.Symbol(r"\dot{\lambda}_2^{\mathrm{obstacle}}(x_o,\, y_o + 2 r_o)"), val))
assert val == 0

# %% [markdown]
# Inside the disc the term is nonzero, but its derivative (the Jacobian entry
# Newton's method needs) jumps at the boundary: the squared violation times an
# indicator is only once continuously differentiable. An indicator must
# therefore be smoothed before Newton's method can be applied, and a smoothed
# one is an exterior penalty: the package's formulation.
#
# ## The penalty formulation
#
# The package moves each constraint into the Hamiltonian as
# $\mu P(g)$ with a weight $\mu > 0$ and the exterior penalty
# $P(g) = \max(0, -g)^3$, zero where the constraint holds and twice
# continuously differentiable ($C^2$), so that $P'$ and $P''$ (the Jacobian of
# the costate equations) are continuous:

# %%
gs = sp.Symbol("g", real=True)
P_pw = sp.Piecewise((-(gs**3), gs < 0), (0, True))
doc.eq(sp.Eq(sp.Function("P")(gs), P_pw), sp.Eq(sp.Function("P'")(gs), sp.diff(P_pw, gs)),
       sp.Eq(sp.Function("P''")(gs), sp.diff(P_pw, gs, 2)))
grid = np.linspace(-0.3, 0.3, 13)
for expr, numeric in ((P_pw, penalty), (sp.diff(P_pw, gs), penalty_d1),
                      (sp.diff(P_pw, gs, 2), penalty_d2)):
    f = sp.lambdify(gs, expr, modules="numpy")
    assert np.allclose(f(grid), numeric(grid), atol=1e-15, rtol=0)

# %% [markdown]
# With a generic constraint $g$ the package's Hamiltonian and costate
# equations read (the control law and state equations are those of document 1):

# %%
doc.eq(sp.Eq(sp.Symbol("H"), nc.hamiltonian),
       sp.Eq(lamdot, nc.costate_equations))

# %% [markdown]
# For an obstacle of centre $(a, b)$ and radius $\rho$ the package writes
# $g$ in length units, equal to the signed distance to first order at the
# circle, and the penalty acts on $\dot\lambda_1, \dot\lambda_2$ only:

# %%
g_circle = nc.constraint_kinds["circle"]
doc.eq(sp.Eq(sp.Symbol("g"), g_circle))
circle_costate = nc.costate_equations.subs(nc.g(x1, x2), g_circle).doit()
doc.eq(sp.Eq(lamdot[1], sp.simplify(circle_costate[1])))

# %% [markdown]
# For a finite $\mu$ the solution violates the constraint a little (the
# penalty is zero at $g = 0$ and must be paid to push back), and the
# violation shrinks as $\mu$ grows: the solution approaches the constrained
# optimum from the infeasible side, with a cost below the constrained one.
#
# ## The exact touch-point conditions
#
# The obstacle constraint is of second order: $g$ depends on the position,
# its first time derivative on the velocity and only its second on the
# control. For such a constraint an optimal path typically touches the
# boundary at isolated points $t_1$ rather than following it. At a touch point
# the state is continuous, the costate **jumps** along the gradient of $g$
# with a multiplier $\nu \ge 0$, and $H$ is continuous:

# %%
jd = junction_display()
doc.eq(jd["state"], jd["constraint"], jd["costate"], jd["multiplier_sign"], jd["hamiltonian"])

# %% [markdown]
# Because $H^*$ is linear in $\lambda_1, \lambda_2$ and the jump touches
# only those, the continuity of $H$ reduces to a condition on the velocity.
# SymPy computes the jump of $H$ from the package's expressions:

# %%
lm = sp.symbols("lm1:5", real=True)
jump = {lam[i]: lm[i] + (nc.nu * nc.g(x1, x2).diff(x[i]) if i < 2 else 0) for i in range(4)}
H_jump = sp.simplify(nc.optimal_hamiltonian.subs(jump)
                     - nc.optimal_hamiltonian.subs(dict(zip(lam, lm))))
dg_dt = nc.g(x1, x2).diff(x1) * x3 + nc.g(x1, x2).diff(x2) * x4
assert sp.simplify(H_jump - nc.nu * dg_dt) == 0
Hf = sp.Function("H")
doc.eq(sp.Eq(Hf(sp.Symbol("t_1^+")) - Hf(sp.Symbol("t_1^-")), H_jump, evaluate=False))
doc.md("That is $\\nu \\, dg/dt$. For $\\nu > 0$ the continuity of $H$ is "
       "the tangency of the path to the boundary:")
doc.eq(jd["tangency"])
doc.md("The package's exact solver (`MultiArcBVP`) imposes tangency instead of "
       "the continuity of $H$: with $\\nu = 0$ the continuity of $H$ would also hold "
       "where the path simply crosses the boundary, a spurious solution. The "
       "continuity of $H$ is then verified on the result.")

# %% [markdown]
# ## The obstacle slice, exactly
#
# Sweep from $x(0) = (0, 0.375, 1, 0)$ to $x(t_f) = (10, 0.375, 1, 0)$ with
# $w = 1/2$, corridor $0.125 \le x_2 \le 0.625$ and the obstacle
# $(a, b, \rho) = (5, 0.30, 0.15)$, whose top $(5, 0.45)$ sticks $h = 0.075$
# into the straight path. By symmetry the optimal path touches the top at
# $t_1 = t_f/2$ with zero transverse velocity. The $x_1$ axis is then the
# free axis of document 1 ($L = 10$, speed 1 at both ends), and the $x_2$ axis
# is two rest-to-rest moves of height $h$ and duration $T/2$, each with energy
# $12 h^2 / (T/2)^3$:

# %%
T = sp.Symbol("T", positive=True)
h, Lx, wv = sp.Rational(3, 40), 10, sp.Rational(1, 2)
J_T = wv * T + (1 - wv) * (12 * (Lx - T) ** 2 + 2 * 12 * h**2 * 8) / T**3
doc.eq(sp.Eq(sp.Symbol("J(T)"), J_T))
stationary = sp.Poly(sp.numer(sp.together(J_T.diff(T))), T)
cands = [float(r) for r in stationary.nroots(n=30) if r.is_real and r > 0]
J_of = sp.lambdify(T, J_T)
tf_touch = min(cands, key=J_of)
J_touch = J_of(tf_touch)
doc.eq(sp.Eq(stationary.as_expr(), 0))

# %% [markdown]
# On each half $\lambda_2$ is constant (document 1, with $L = \mp h$, $v = 0$,
# duration $T/2$): $\lambda_2 = \mp 24 (1 - w) h / (T/2)^3$. At the top,
# $\nabla g = (0, 1)$, so the jump of $\lambda_2$ is the multiplier:

# %%
nu_T = 2 * 24 * (1 - wv) * h / (T / 2) ** 3
doc.eq(sp.Eq(sp.Symbol("nu"), nu_T))
nu_touch = float(nu_T.subs(T, tf_touch))

problem = SliceProblem(x0=[0, 0.375, 1, 0], xf=[10, 0.375, 1, 0], w=0.5,
                       corridor=(0.125, 0.625), obstacles=[Circle(5, 0.30, 0.15)])
exact = solve_indirect(problem)
touch = [a for a in exact.arcs if a.kind == "touch"]
assert len(touch) == 1
y_touch = exact.sol(np.array([touch[0].t_start]))[:, 0]
doc.md("The package's exact solver against the closed form:")
doc.check("t_f", exact.tf, tf_touch, rtol=1e-8)
doc.check("J", exact.cost, J_touch, rtol=1e-8)
doc.check("touch time t_1 / t_f", touch[0].t_start / exact.tf, 0.5, atol=1e-8)
doc.check("touch point x_1", y_touch[0], 5.0, atol=1e-7)
doc.check("touch point x_2", y_touch[1], 0.45, atol=1e-7)
doc.check("jump multiplier nu", touch[0].multiplier, nu_touch, rtol=1e-6)
doc.check("max |H| on both arcs", exact.max_hamiltonian, 0.0, atol=1e-6, digits=2)

# %% [markdown]
# ## The penalty solution approaches it
#
# `penalty_path` solves the penalty problem for growing $\mu$, each solve
# warm-started from the last (the continuation `penalty_continuation` of the
# package). Columns: the largest violation (a distance), the cost
# $J = \int L\,dt$ without the penalty term, its gap to the exact optimum, and
# the change of $\lambda_2$ between $t_f/4$ and $3 t_f/4$ (the exact solution
# jumps by $\nu$ there and is constant otherwise):

# %%
rows = penalty_path(problem, [1e2, 1e3, 1e4, 1e5, 1e6, 1e7])
table = []
for r in rows:
    tr = r["trajectory"]
    y = tr(np.array([0.25 * tr.tf, 0.75 * tr.tf]))
    r["lam2_jump"] = float(y[5, 1] - y[5, 0])
    table.append([f"{r['mu']:.0e}", fmt(r["violation"], 4), fmt(r["tf"], 8), fmt(r["cost"], 8),
                  fmt(J_touch - r["cost"], 3), fmt(r["lam2_jump"], 4)])
doc.table(["mu", "violation", "t_f", "J", "J_exact - J", "lambda_2 jump"], table)
assert all(r["cost"] < J_touch for r in rows)
assert all(a["violation"] > b["violation"] for a, b in zip(rows, rows[1:]))

# %% [markdown]
# The violation falls as $\mu^{-2/5}$. Near the touch the penalised path
# dips below the top of the disc by $\delta$ over a time $\tau$ with
# $\delta \propto \tau^2$ (the relative curvature of path and circle); the
# penalty force $3 \mu \delta^2$ acting over $\tau$ must supply the same
# impulse $\nu$ as the exact jump, so $\mu \delta^{5/2} \propto \nu$, i.e.
# $\delta \propto \mu^{-2/5}$. The measured slope over the last decade:

# %%
slope = np.log10(rows[-2]["violation"] / rows[-1]["violation"])
doc.check("slope of log(violation) per decade of mu", slope, 0.4, atol=2e-3, digits=4)
doc.check("lambda_2 jump of the penalty solution at mu = 1e7 (exact: nu)",
          rows[-1]["lam2_jump"], nu_touch, rtol=1e-2, digits=4)
doc.check("J of the penalty solution at mu = 1e7", rows[-1]["cost"], J_touch, rtol=2e-5,
          digits=8)

# %% [markdown]
# The costate $\lambda_2$ of the exact solution jumps at the touch point;
# the penalty solution replaces the jump by a steep smooth ramp, which steepens
# as $\mu$ grows:

# %%
def draw_costate_jump(path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(7, 8.5))
    t = np.linspace(0.0, exact.tf, 4001)
    ye = exact.sol(t)
    zoom = np.linspace(exact.tf / 2 - 0.4, exact.tf / 2 + 0.4, 2001)
    yz = exact.sol(zoom)
    for r, style in zip(rows[1::2], (":", "-.", "--")):
        tr = r["trajectory"]
        yp = tr(t * tr.tf / exact.tf)
        label = f"penalty, mu = {r['mu']:.0e}"
        ax1.plot(t * tr.tf / exact.tf, yp[5], style, label=label)
        ax2.plot(zoom, tr(zoom)[5], style)
        ax3.plot(yp[0], yp[1], style)
    ax1.plot(t, ye[5], "k-", lw=1.2, label="exact (touch point)")
    ax2.plot(zoom, yz[5], "k-", lw=1.2)
    ax3.plot(ye[0], ye[1], "k-", lw=1.2)
    th = np.linspace(0.0, 2.0 * np.pi, 400)
    ax3.fill(5 + 0.15 * np.cos(th), 0.30 + 0.15 * np.sin(th), color="0.8")
    ax1.set(xlabel="t", ylabel="lambda_2", title="costate lambda_2")
    ax1.legend(fontsize=8)
    ax2.set(xlabel="t", ylabel="lambda_2", title="near the touch point t_f / 2")
    ax3.set(xlabel="x_1", ylabel="x_2", title="path and obstacle", xlim=(3.5, 6.5),
            ylim=(0.3, 0.47))
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


doc.figure("figures/costate_jump.png", draw_costate_jump,
           "lambda_2 and x_2 of the exact and penalty solutions on the obstacle slice")

# %% [markdown]
# ## Errata of the source report
#
# Equation numbers are the report's. Each item gives the corrected form.
#
# 1. **Eq. (1), $0 \le w \le 1$.** Must be $0 < w < 1$: at $w = 1$ the
#    Hessian $\partial^2 H / \partial u^2 = 2(1 - w) I$ vanishes and the
#    problem has no solution with unbounded controls; at $w = 0$,
#    $t_f^* = (36 (1 - w) L^2 / w)^{1/4}$ is infinite (document 1).
# 2. **Eq. (2) and eq. (14), rest to rest at $x_2 = 0$.** The code sweeps
#    along $y_k$ with speed 1 at both ends:
#    $x(0) = (0, y_k, 1, 0)$, $x(t_f) = (10, y_k, 1, 0)$. The two give
#    different slices ($t_f = \sqrt{60} = 7.746$ at rest, $5.877$ at speed 1,
#    for $w = 1/2$; document 1).
# 3. **Eqs. (3) and (15), $0 \le x_2 \le 2r$.** The code's corridor of sweep
#    $k$ is $y_k - 2r + 0.01 \le x_2 \le y_k + 2r$ (with $0 \le x_1 \le 10$). Eq.
#    (3) also repeats the bounds on $x_1$ and then bounds $x_2$ by the field,
#    $0 \le x_2 \le 10$, which is what eq. (5) penalises: eqs. (3) and (5)
#    disagree with each other as well as with the code.
# 4. **Eq. (5), the obstacle term.** The printed bracket closes before the
#    indicator, leaving the indicator outside the $\lambda_5[\dots]$ term and
#    an unmatched bracket; the indicator's argument is printed
#    $r_o^2 - (x_1 - x_0)^2 + (x_2 - y_0)^2$ without the parentheses. Correct:
#    $\lambda_5 [\dots + \{(x_1 - x_0)^2 + (x_2 - y_0)^2 - r_o^2\}^2\,
#    \mathbb{1}\{r_o^2 - ((x_1 - x_0)^2 + (x_2 - y_0)^2)\}]$, as printed from
#    `report_eq5` above.
# 5. **Eq. (5), the constant multiplier $\lambda_5$.** A constant times a
#    penalty in $H$ is not how an inequality state constraint enters the
#    necessary conditions: along a feasible path its contribution to the
#    costate equations vanishes (shown above). For this second-order
#    constraint the costate jumps at each touch point,
#    $\lambda(t_1^+) = \lambda(t_1^-) + \nu \nabla g$ with $\nu \ge 0$, $H$ is
#    continuous, and the path is tangent to the boundary there (the conditions
#    above); the exact solution of the obstacle slice has $\nu = 0.0708$.
# 6. **Eqs. (6) and (7), the augmented state.** Eq. (7) gives
#    $\dot\lambda_5 = 0$, but eq. (6) has no equation for the state $x_5$ that
#    $\lambda_5$ belongs to, and the boundary conditions $x_5(0) = x_5(t_f) = 0$
#    are missing. With them the count of conditions is right, but $\lambda_5$ is
#    still undetermined (the Newton matrix is singular at every feasible
#    solution).
# 7. **Before eq. (9): "since the final time $t_f$ is not free".** Must read
#    "free": $H(t_f) = 0$ is the transversality condition of a free final
#    time (document 1). With a fixed $t_f$, $H$ would be a nonzero constant.
# 8. **Eq. (11), the discrete cost.** It swaps the weights of eq. (1) (the
#    code uses eq. (1)) and omits the quadrature weights $\omega_k$ and the time
#    scale $t_f/2$ of the map $t = t_f (\tau + 1)/2$. Correct (document 3):

# %%
tr_sym = transcription()
doc.eq(tr_sym["cost"])

# %% [markdown]
# 9. **Eqs. (12) and (13), the discrete dynamics.** The differentiation
#    matrix acts on $\tau \in [-1, 1]$, so the right-hand sides need the
#    factor $t_f/2$: $\sum_j D_{kj} X_{1,j} = \frac{t_f}{2} X_{3,k}$ and so on.
#    Correct (document 3):

# %%
doc.eq(*tr_sym["defects"])

# %% [markdown]
# 10. **Eqs. (4) and (16), the obstacle radius.** In the code the obstacle
#     parameter `rad` is already the *squared* radius: the constraint is
#     $(x_1 - x_c)^2 + (x_2 - y_c)^2 \ge \mathrm{rad}$, so $r_o = \sqrt{\mathrm{rad}}$.
#     Eq. (16) holds at the nodes only (the code checked 300 evenly spaced
#     times): a path may pass through a disc smaller than the node spacing
#     between two nodes. The package's direct solver adds check points between
#     the nodes for this reason.
