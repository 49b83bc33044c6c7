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
from pontryagin_cov.ocp.conditions import penalty, penalty_d1, penalty_d2
from pontryagin_cov.teaching import (Indicator, Reference, augmented_state, document, fmt,
                                     junction_display, one_minus_w, penalty_path, report_eq5,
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
# indicator is only once continuously differentiable. The report's term is
# thus already an exterior penalty, of class $C^1$; the augmented-state
# construction with $\dot x_5$ the sum of squared violations is the one of
# Kirk (*Optimal Control Theory*, sec. 5.5). The package changes two things:
# (a) it replaces the unknown constant $\lambda_5$ and the end condition
# $x_5(t_f) = 0$ by a fixed weight $\mu$ that is driven towards infinity
# (nothing is left undetermined, and the constraint holds in the limit), and
# (b) it uses the cube of the violation instead of its square, which makes
# the penalty $C^2$.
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
doc.eq(sp.Eq(lamdot[1], sp.factor_terms(circle_costate[1])))

# %% [markdown]
# For a finite $\mu$ the solution violates the constraint a little (the
# penalty is zero at $g = 0$ and must be paid to push back), and the
# violation shrinks as $\mu$ grows: the solution approaches the constrained
# optimum from the infeasible side, with a cost $J = \int L\,dt$ below the
# constrained one. The reason: the exact solution is feasible for the penalty
# problem, where its penalty term is zero, so the penalty optimum satisfies
# $J_{\mathrm{pen}} \le J_{\mathrm{pen}} + \mu \int P\,dt \le J_{\mathrm{exact}}$.
#
# ## The exact touch-point conditions
#
# The obstacle constraint is of second order: $g$ depends on the position,
# its first time derivative on the velocity and only its second on the
# control. An optimal path can meet such a boundary at isolated *touch
# points* or follow it along *boundary arcs* (both occur for second-order
# constraints: Jacobson, Lele and Speyer, 1971). Which one arises depends on
# the geometry; on the obstacle slice below a curvature argument settles it,
# and a boundary arc of a corridor edge is treated in its own section. This
# section derives the conditions at a touch point $t_1$ (Bryson and Ho,
# *Applied Optimal Control*, secs. 3.5 and 3.11).
#
# **Derivation.** Treat $g(x(t_1)) \ge 0$ as an interior-point constraint:
# adjoin $-\nu\, g(x(t_1))$ to $J$, together with
# $\int \lambda^T (f - \dot x)\,dt$ on each of the two arcs $[0, t_1]$ and
# $[t_1, t_f]$, and integrate $-\int \lambda^T \dot x\,dt$ by parts on each
# arc. Besides the integrals (which give the costate equations of each arc),
# the first variation keeps these terms at $t_1$, with $dx = dx(t_1)$ the
# total variation of the state there and $dt_1$ that of the free time $t_1$:

# %%
jd = junction_display()
t1m, t1p = sp.Symbol("t_1^-"), sp.Symbol("t_1^+")
lam_m = sp.Matrix([sp.Function(f"lambda_{i + 1}")(t1m) for i in range(4)])
lam_p = sp.Matrix([sp.Function(f"lambda_{i + 1}")(t1p) for i in range(4)])
grad_g = sp.Matrix([nc.g(x1, x2).diff(xi) for xi in x])
dx = sp.Matrix([sp.Symbol(rf"dx_{i + 1}") for i in range(4)])
dt1 = sp.Symbol("dt_1")
Hf = sp.Function("H")
variation = ((lam_p - lam_m - nc.nu * grad_g).T * dx)[0] + (Hf(t1m) - Hf(t1p)) * dt1
doc.eq(sp.Eq(sp.Symbol(r"\delta J'|_{t_1}"), variation))
coef = sp.solve([variation.coeff(d) for d in dx], list(lam_p), dict=True)[0]
assert all(sp.simplify(coef[lam_p[i]] - jd["costate"].rhs[i]) == 0 for i in range(4))
assert list(jd["costate"].lhs) == list(lam_p)

# %% [markdown]
# Both must vanish for every $dx(t_1)$ and $dt_1$. The coefficient of
# $dx(t_1)$ gives the **jump** of the costate along $\nabla g$; the coefficient
# of $dt_1$ gives the continuity of $H$ (the time $t_1$ is free, and neither
# $H$ nor $g$ depends on $t$ explicitly); $\nu \ge 0$ because the constraint
# is an inequality $g \ge 0$ (moving the boundary into the feasible side can
# only raise the optimal cost). Bryson and Ho write the constraint as
# $S \le 0$ and the jump as $\lambda(t_1^-) = \lambda(t_1^+) + \nu\, S_x$;
# with $g = -S$ that is the jump below. The value of $\nu$ depends on how
# $g$ is scaled (multiplying $g$ by $c > 0$ divides $\nu$ by $c$); the package
# writes $g$ in length units, with $|\nabla g| = 1$ on a circle, so $\nu$ is
# the jump of the costate component normal to the boundary. With the state
# continuous and $g = 0$ at $t_1$, the exact (unpenalised, $\mu = 0$)
# conditions are:

# %%
doc.eq(jd["state"], jd["constraint"], jd["costate"], jd["multiplier_sign"],
       one_minus_w(jd["hamiltonian"].subs(mu, 0)))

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
doc.md("The signs are not imposed in the boundary-value problem itself, which "
       "solves for a given set of touch points with $\\nu$ an unknown of either "
       "sign. They are enforced by the active-set loop around it "
       "(`solve_indirect`): a touch point whose multiplier comes out negative is "
       "dropped and the problem solved again, and a dense check of $g$ along "
       "every arc adds a touch point where the path violates a constraint. A "
       "solution is returned as exact only when $\\nu \\ge 0$ at every touch, "
       "$g \\ge 0$ on every arc and $H$ is continuous and zero.")

# %% [markdown]
# ## The obstacle slice, exactly
#
# Sweep from $x(0) = (0, 0.375, 1, 0)$ to $x(t_f) = (10, 0.375, 1, 0)$ with
# $w = 1/2$ (the slice of document 1), the corridor $0.125 \le x_2 \le 0.625$
# and the obstacle $(a, b, \rho) = (5, 0.30, 0.15)$, whose top $(5, 0.45)$
# sticks $h = 0.075$ into the straight path. The corridor is the symmetric one,
# $y_k \pm 2r$ with $r = 0.125$; the original code's lower edge is
# $y_k - 2r + 0.01 = 0.135$ (erratum 3), which changes nothing here since no
# path below comes near either edge.
#
# **A candidate.** The problem is symmetric about $x_1 = 5$; a path that
# touches the top at $t_1 = t_f/2$ with zero transverse velocity respects the
# symmetry. At the top the gradient of $g$ has no $x_1$ component:

# %%
a_, b_, rho_ = nc.constraint_params["circle"]
g_sym = g_circle
grad_top = sp.Matrix([g_sym.diff(x1), g_sym.diff(x2)]).subs({x1: a_, x2: b_ + rho_})
doc.eq_named(r"\nabla g(a, b + \rho)", sp.simplify(grad_top).T)
assert sp.simplify(grad_top - sp.Matrix([0, 1])) == sp.zeros(2, 1)

# %% [markdown]
# so $\lambda_1$ does not jump, and the two axes decouple: the $x_1$ axis is
# the free axis of document 1 (length $\ell = 10$, speed 1 at both ends), and
# the $x_2$ axis is two rest-to-rest moves of height $h$ and duration $T/2$,
# each with $\int u_2^2\,dt = 12 h^2 / (T/2)^3$ (document 1 with $v = 0$),
# weighted by $1 - w$ in $J$:

# %%
T = sp.Symbol("T", positive=True)
hs = sp.Symbol("h", positive=True)
J_T_sym = w * T + (1 - w) * (12 * (10 - T) ** 2 / T**3 + 2 * 12 * hs**2 / (T / 2) ** 3)
doc.eq(sp.Eq(sp.Symbol("J(T)"), one_minus_w(J_T_sym)))
h, Lx, wv = sp.Rational(3, 40), 10, sp.Rational(1, 2)
J_T = J_T_sym.subs({w: wv, hs: h})
stationary = sp.Poly(sp.numer(sp.together(J_T.diff(T))), T)
cands = [float(r) for r in stationary.nroots(n=30) if r.is_real and r > 0]
J_of = sp.lambdify(T, J_T)
tf_touch = min(cands, key=J_of)
J_touch = J_of(tf_touch)
doc.md(f"With $w = 1/2$, $h = 3/40$, $dJ/dT = 0$ reads")
doc.eq(sp.Eq(stationary.as_expr(), 0))

# %% [markdown]
# On each half $\lambda_2$ is constant: document 1's $c_1$ with the length
# $\ell = +h$ (the first half climbs to the top) or $-h$ (the second half
# descends), $v = 0$ and the duration $T/2$. Since $\nabla g = (0, 1)$ at the
# top, the jump of $\lambda_2$ is the multiplier $\nu$:

# %%
lam2_half = lambda ell: 24 * (1 - w) * (0 - ell) / (T / 2) ** 3  # c_1 of document 1, v = 0
lam2m, lam2p = lam2_half(hs), lam2_half(-hs)
nu_T_sym = sp.simplify(lam2p - lam2m)
doc.eq(sp.Eq(sp.Function("lambda_2")(sp.Symbol("t_1^-")), one_minus_w(lam2m)),
       sp.Eq(sp.Function("lambda_2")(sp.Symbol("t_1^+")), one_minus_w(lam2p)),
       sp.Eq(sp.Symbol("nu"), one_minus_w(nu_T_sym)))
nu_T = nu_T_sym.subs({w: wv, hs: h})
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
# **Touch, not boundary arc.** To follow the circle the path would need
# $g'' = 0$ on the arc. At the top ($x_4 = 0$) SymPy gives

# %%
g1_c = g_sym.diff(x1) * x3 + g_sym.diff(x2) * x4
g2_c = sp.expand(g1_c.diff(x1) * x3 + g1_c.diff(x2) * x4 + g1_c.diff(x3) * u[0]
                 + g1_c.diff(x4) * u[1])
g2_top = sp.simplify(g2_c.subs({x1: a_, x2: b_ + rho_, x4: 0}))
doc.eq(sp.Eq(sp.Symbol("g''(a, b + \\rho)"), g2_top))
t_s = sp.Symbol("t", positive=True)
ys = sp.Symbol("y_0", real=True)


def slice_path(T_, h_):
    """x1(t) and the first half of x2(t) of the symmetric candidate: cubics
    (document 1) from speed 1 to speed 1 over 10 in T_, and from rest at y_0
    to rest at y_0 + h_ in T_/2."""
    s1, s2 = t_s / T_, t_s / (T_ / 2)
    x1_t = t_s + (10 - T_) * (3 * s1**2 - 2 * s1**3)
    x2_t = ys + h_ * (3 * s2**2 - 2 * s2**3)
    ends = [x1_t.subs(t_s, 0), x1_t.diff(t_s).subs(t_s, 0) - 1, x1_t.subs(t_s, T_) - 10,
            x1_t.diff(t_s).subs(t_s, T_) - 1, x2_t.subs(t_s, 0) - ys, x2_t.diff(t_s).subs(t_s, 0),
            x2_t.subs(t_s, T_ / 2) - ys - h_, x2_t.diff(t_s).subs(t_s, T_ / 2)]
    assert all(abs(sp.N(sp.simplify(e).subs({T: 7, hs: 1}))) < 1e-12 for e in ends)
    return x1_t, x2_t


x1_t, x2_t = slice_path(T, hs)
kappa_T = sp.simplify(sp.Abs(x2_t.diff(t_s, 2)) / x1_t.diff(t_s) ** 2).subs(t_s, T / 2)
kappa_T = sp.simplify(kappa_T)
doc.md("so a boundary arc on the circle bends the path with curvature "
       "$|u_2| / x_3^2 = 1/\\rho$ = " + fmt(1 / 0.15, 3) + ". The candidate curves far "
       "less where it meets the disc; its curvature $|\\ddot x_2| / \\dot x_1^2$ at "
       "$t_1 = T/2$ is")
doc.eq_named(r"\kappa(t_1)", kappa_T)
kappa_num = abs(exact.sol(np.array([touch[0].t_start]))[7, 0] / (2 * (1 - 0.5))) / y_touch[2] ** 2
doc.check("path curvature |u_2| / x_3^2 of the exact solution at the touch point", kappa_num,
          float(kappa_T.subs({hs: h, T: tf_touch})), rtol=1e-6, digits=3)
doc.md("about 1/500 of the circle's, so the path leaves the circle at once on "
       "both sides: no boundary arc. The same holds on the report's geometries, "
       "where the path's curvature at a touch stays far below $1/\\rho$.")

# %% [markdown]
# **Passing under.** The symmetric candidate is not the only one: the path
# may pass under the disc, touching its bottom $(5, 0.15)$ with a descent of
# $h' = 0.375 - 0.15 = 0.225$, inside the corridor ($x_2 \ge 0.15 > 0.125$
# on the monotone cubics). Its cost is the same $J(T)$ with $h'$ for $h$.
# SymPy's cubics above, evaluated densely, confirm that it clears the disc
# and the corridor, and it costs more than passing over:

# %%
h_under = sp.Rational(9, 40)
J_under_T = J_T_sym.subs({w: wv, hs: h_under})
st_u = sp.Poly(sp.numer(sp.together(J_under_T.diff(T))), T)
cand_u = [float(r) for r in st_u.nroots(n=30) if r.is_real and r > 0]
J_under_of = sp.lambdify(T, J_under_T)
tf_under = min(cand_u, key=J_under_of)
x1_u, x2_u = slice_path(tf_under, -h_under)
t_grid = np.linspace(0.0, tf_under / 2, 20001)
p1 = sp.lambdify(t_s, x1_u)(t_grid)
p2 = sp.lambdify(t_s, x2_u.subs(ys, sp.Rational(3, 8)))(t_grid)
g_of = sp.lambdify((x1, x2), g_circle.subs({a_: 5, b_: sp.Rational(3, 10), rho_: sp.Rational(3, 20)}))
assert np.min(g_of(p1, p2)) > -1e-12 and np.min(p2) >= 0.125
doc.table(["candidate", "t_f", "J"],
          [["over the disc (touch at the top)", fmt(tf_touch, 8), fmt(J_of(tf_touch), 8)],
           ["under the disc (touch at the bottom)", fmt(tf_under, 8), fmt(J_under_of(tf_under), 8)]])
assert J_under_of(tf_under) > J_of(tf_touch)
doc.md("The package's solver, started from its default guess, converges to the "
       "cheaper one. This compares the two symmetric candidates; it is not a "
       "proof that no other extremal is cheaper.")
# %% [markdown]
# ## How the stacked system is solved
#
# With $K$ touch points the exact extremal has $K + 1$ free arcs, and
# `MultiArcBVP` stacks them into one boundary-value problem: arc $i$ has its
# own 8 states on $\tau \in [0, 1]$, obeys $dy_i/d\tau = T_i A y_i$ and
# depends on no other arc and, among the parameters
# $p = (T_0, \dots, T_K, \nu_1, \dots, \nu_K)$, on its duration $T_i$ only.
# The arcs meet only in the boundary conditions (the junctions above). So
# $\partial f / \partial y$ is block diagonal, $K + 1$ blocks of $8 \times 8$,
# and $\partial f / \partial p$ has one column per arc.
#
# `scipy.integrate.solve_bvp` takes $\partial f / \partial y$ as a dense
# $n \times n$ matrix per node ($n = 8 (K + 1)$), forms the collocation
# Jacobian's $n \times n$ blocks by dense products ($n^3$ per node) and gives
# the sparse LU every entry of them, zeros included: a Newton step costs about
# $K^3$. `pontryagin_cov.ocp.collocation.solve_bvp_blocks` is the same method
# step for step (the 4th-order Lobatto IIIA collocation, the damped Newton
# iteration on $\|J^{-1} r\|^2$, the residual estimate and the mesh refinement
# of Kierzenka and Shampine, with scipy's constants) with the Jacobian
# assembled from the per-arc blocks, so that the LU sees the true structure
# and a step costs about $K$. One step differs for these free arcs: each is a
# cubic, which the collocation represents exactly on any mesh, so a residual
# above the tolerance means an unconverged Newton iteration, not a coarse
# mesh; the multi-arc solve keeps its mesh and solves again on it
# (`refine=False`) where `solve_bvp` would add nodes (measured on the tail
# benchmark's slowest cases: a failing solve refined to 271 nodes in
# 0.1-0.4 s, on the kept 11 nodes it fails in 0.07-0.1 s). The boundary-arc
# BVP, whose arc on the circle is not a cubic, refines as `solve_bvp` does.
#
# The boundary-arc BVP runs Newton on the logarithms of its durations
# (`pontryagin_cov.ocp.multiarc.LogDurations`): the same equations and the
# same root, with the duration columns of the Jacobians scaled by $T_i$ (the
# chain rule), and no step can reach $T_i \le 0$. The touch-point solve keeps
# $T$ itself: there, log durations solved one more of the tail benchmark's
# 300 slices but led the free seed of two long sweeps to verified extremals
# 40 % dearer than the ones the route finds when that solve fails.
#
# A free arc is a cubic, which meets a circle only at points. When the path
# should ride on a disc, touch points of it can still satisfy every condition
# above while the cubics between them dip slightly into the disc (measured, from
# the free seed with Newton on log durations:
# $1.9 \cdot 10^{-7}$ for the U-turn round a disc, with $J$ $7 \cdot 10^{-8}$
# below the exact one). The solver treats two or more touches of one circle
# with the path inside it between them (deeper than $10^{-9}$) as a boundary
# arc: they seed the boundary-arc BVP, and the touch points are kept, named
# as such in the message, only if that fails.
# The entries of the collocation Jacobian on the
# initial mesh of 11 nodes, per number of touch points (discs of radius 0.12
# along a corridor, as in `benchmarks/bench_scaling.py --part discs`):

# %%
from scipy.integrate import solve_bvp

from pontryagin_cov.ocp.collocation import BVP, _global_jac, _Layout, solve_bvp_blocks
from pontryagin_cov.ocp.multiarc import MultiArcBVP

rows = []
for K in (1, 2, 4, 8, 16):
    discs = [Circle(10.0 * (i + 0.5) / K, 0.5 + (0.1 if i % 2 == 0 else -0.1), 0.12)
             for i in range(K)]
    chain = SliceProblem([0.0, 0.5, 1.0, 0.0], [10.0, 0.5, 1.0, 0.0], 0.5, corridor=(0.0, 1.0),
                         obstacles=discs)
    bvp_K = MultiArcBVP(chain, [i for i, c in enumerate(chain.constraints) if c.kind == "circle"])
    tau_K = np.linspace(0.0, 1.0, 11)
    p_K = np.concatenate([np.full(K + 1, 10.0 / (K + 1)), np.ones(K)])
    Y_K = np.ones((8 * (K + 1), tau_K.size))
    n_K, k_K, m_K = Y_K.shape[0], p_K.size, tau_K.size
    dense = 2 * (m_K - 1) * n_K**2 + 2 * (n_K + k_K) * n_K + (m_K - 1) * n_K * k_K + (n_K + k_K) * k_K
    h_K = np.diff(tau_K)
    blk, blk_p = bvp_K.fun_jac_blocks(tau_K, Y_K, p_K)
    blk_m, blk_pm = bvp_K.fun_jac_blocks(tau_K[:-1] + h_K / 2, Y_K[:, :-1], p_K)
    J_K = _global_jac(_Layout(K + 1, 8, m_K, k_K, bvp_K.block_params), h_K, (blk, blk_p),
                      (blk_m, blk_pm), bvp_K.bc_jac(Y_K[:, 0], Y_K[:, -1], p_K))
    rows.append([str(K), str(n_K), str(dense), str(J_K.nnz)])
doc.table(["touch points K", "states n", "entries given to the LU by solve_bvp",
           "by solve_bvp_blocks"], rows)
# K from 1 to 16 multiplies the states by 8.5: the block count by about that, solve_bvp's by its square
assert int(rows[-1][3]) < 10 * int(rows[0][3]) and int(rows[-1][2]) > 50 * int(rows[0][2])

# %% [markdown]
# On the obstacle slice, from a guess of the exact solution with a final time 3 % too long
# (so that Newton's method has work to do), both solvers take the same steps:

# %%
bvp1 = MultiArcBVP(problem, [i for i, c in enumerate(problem.constraints)
                             if c.name == touch[0].constraint])
tau1, Y1, p1_ = bvp1.initial_guess(exact.sol, exact.tf * 1.03, np.array([touch[0].t_start]),
                                   [touch[0].multiplier])
ref1 = solve_bvp(bvp1.fun, bvp1.bc, tau1, Y1, p1_, fun_jac=bvp1.fun_jac, bc_jac=bvp1.bc_jac,
                 tol=1e-8, max_nodes=300)
blk1 = solve_bvp_blocks(BVP(bvp1.fun, bvp1.bc, bvp1.fun_jac_blocks, bvp1.bc_jac,
                            bvp1.block_params), (tau1, Y1, p1_), block_size=8,
                        tol=1e-8, max_nodes=300)
assert ref1.success and blk1.success and np.array_equal(ref1.x, blk1.x)
assert ref1.niter == blk1.niter
doc.check("nodes of the final mesh of the block collocation", blk1.x.size,
          Reference(ref1.x.size, "solve_bvp's value"))
doc.check("t_f = T_0 + T_1 by the block collocation", blk1.p[0] + blk1.p[1],
          Reference(ref1.p[0] + ref1.p[1], "solve_bvp's value"), atol=1e-12, digits=12)
doc.check("nu by the block collocation", blk1.p[2],
          Reference(ref1.p[2], "solve_bvp's value"), atol=1e-12, digits=10)
doc.check("and against the closed form, t_f", blk1.p[0] + blk1.p[1], tf_touch, rtol=1e-8)

# %% [markdown]
# ## Boundary arcs of a corridor edge
#
# A corridor edge is flat, and a boundary arc on it is cheap: riding the edge
# needs no control. With an upward start velocity, $x(0) = (0, 0.375, 1, 1)$,
# $x(t_f) = (10, 0.375, 1, -1)$, $w = 1/2$ and the upper edge at
# $x_2 = 0.6$, a height $d = 0.225$ above the start, the optimal path rides
# the edge. The package's boundary-arc conditions (the constraint $g'' = 0$
# adjoined with a multiplier $\eta \ge 0$, Bryson and Ho sec. 3.11), for the
# upper edge $g = 0.6 - x_2$:

# %%
ba = nc.boundary_arc_conditions
g_edge = nc.constraint_kinds["halfplane"].subs(dict(zip(nc.constraint_params["halfplane"],
                                                       (0, -1, sp.Rational(-3, 5)))))
edge = {nc.g(x1, x2): g_edge}
doc.eq(sp.Eq(sp.Symbol("g"), g_edge), sp.Eq(ba["g''"].lhs, ba["g''"].rhs.subs(edge).doit()),
       *[one_minus_w(e.subs(ba["_eta"], ba["_eta_value"]).subs(edge).doit())
         for e in ba["control"]],
       sp.Eq(ba["multiplier"].lhs, ba["multiplier"].rhs.subs(edge).doit()))

# %% [markdown]
# On the arc $u_2 = 0$, and $\eta = -\lambda_4$. The package represents such
# an arc exactly by two touch points of the edge (entry and exit) enclosing a
# free arc that lies on the edge ($x_2$ constant, $u_2 = 0$, so
# $\lambda_4 = 0$ and $\eta = 0$ there). Each end piece of $x_2$ is a
# minimum-energy cubic from $(x_2, x_4) = (0.375, \pm 1)$ to $(0.6, 0)$ of
# duration $\tau$; its energy $E(\tau) = \int u_2^2\,dt$ and the acceleration
# $\ddot x_2$ at its arrival on the edge ($t = \tau$) are:

# %%
tau_s, d_s = sp.symbols("tau d", positive=True)
c2_, c3_ = sp.symbols("c2 c3", real=True)
piece = t_s + c2_ * t_s**2 + c3_ * t_s**3  # x2 - 0.375, leaving at speed 1
sol_p = sp.solve([piece.subs(t_s, tau_s) - d_s, piece.diff(t_s).subs(t_s, tau_s)], [c2_, c3_])
piece = piece.subs(sol_p)
E_tau = sp.factor(sp.integrate(piece.diff(t_s, 2) ** 2, (t_s, 0, tau_s)))
doc.eq(sp.Eq(sp.Symbol(r"E(\tau)"), E_tau),
       sp.Eq(sp.Symbol(r"\frac{dE}{d\tau}"), sp.factor(E_tau.diff(tau_s))),
       sp.Eq(sp.Symbol(r"\ddot{x}_2"), sp.factor(piece.diff(t_s, 2).subs(t_s, tau_s))))
assert sp.simplify(E_tau.subs(tau_s, 3 * d_s) - sp.Rational(4, 9) / d_s) == 0

# %% [markdown]
# The piece arrives on the edge from below only if $\ddot x_2(\tau) \le 0$,
# i.e. $\tau \le 3 d$; its energy decreases in $\tau$, so $\tau = 3 d$, with
# $E = 4/(9 d)$ and $u_2 = 0$ at the entry (the control is continuous). The
# $x_1$ axis is again document 1's free axis, so the entry is at $3 d$, the
# exit at $T - 3 d$ and

# %%
J_arc_T = w * T + (1 - w) * (12 * (10 - T) ** 2 / T**3 + 2 * E_tau.subs(tau_s, 3 * d_s))
doc.eq(sp.Eq(sp.Symbol("J(T)"), one_minus_w(J_arc_T)))
d_val = sp.Rational(9, 40)
J_arc = J_arc_T.subs({w: wv, d_s: d_val})
st_a = sp.Poly(sp.numer(sp.together(J_arc.diff(T))), T)
tf_arc = [float(r) for r in st_a.nroots(n=30) if r.is_real and r > 0]
assert len(tf_arc) == 1
tf_arc = tf_arc[0]
arc_problem = SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], 0.5, corridor=(0.125, 0.6))
arc_res = solve_indirect(arc_problem)
arc_touch = [a for a in arc_res.arcs if a.kind == "touch"]
assert [a.constraint for a in arc_touch] == ["corridor hi", "corridor hi"]
on_edge = arc_res.sol(np.linspace(arc_touch[0].t_start, arc_touch[1].t_start, 50)[1:-1])
doc.md("`solve_indirect` on this slice against the closed form:")
doc.check("t_f", arc_res.tf, tf_arc, rtol=1e-8)
doc.check("J", arc_res.cost, float(J_arc.subs(T, tf_arc)), rtol=1e-8)
doc.check("entry time (3 d)", arc_touch[0].t_start, 3 * float(d_val), rtol=1e-8)
doc.check("exit time (T - 3 d)", arc_touch[1].t_start, tf_arc - 3 * float(d_val), rtol=1e-8)
doc.check("largest |x_2 - 0.6| between entry and exit", np.max(np.abs(on_edge[1] - 0.6)),
          0.0, atol=1e-9, digits=2)
doc.check("largest |lambda_4| (so u_2 = 0 and eta = 0) between them",
          np.max(np.abs(on_edge[7])), 0.0, atol=1e-8, digits=2)

# %% [markdown]
# Curved boundary arcs (on a circle) are not solved exactly by the package:
# such a seed is classified as a boundary contact, entry and exit junctions
# are tried, and if no exact solution verifies, the penalty solution is
# returned, marked `method='penalty'`. On the report's geometries none arises:
# the path's curvature at a touch stays far below $1/\rho$, as on the
# obstacle slice above.
#
# ## The penalty solution approaches it
#
# `penalty_path` solves the penalty problem for growing $\mu$, each solve
# warm-started from the last (the continuation `penalty_continuation` of the
# package). Columns: the largest violation (a distance), the cost
# $J = \int L\,dt$ without the penalty term, its gap to the exact optimum,
# $\nu$ times the violation (the first-order estimate of that gap: moving the
# boundary by $\delta$ changes the optimal cost by $\nu\,\delta$, with $g$ in
# length units), and the change of $\lambda_2$ between $t_f/4$ and $3 t_f/4$
# (the exact solution jumps by $\nu$ there and is constant otherwise):

# %%
rows = penalty_path(problem, [1e2, 1e3, 1e4, 1e5, 1e6, 1e7])
table = []
for r in rows:
    tr = r["trajectory"]
    y = tr(np.array([0.25 * tr.tf, 0.75 * tr.tf]))
    r["lam2_jump"] = float(y[5, 1] - y[5, 0])
    table.append([f"{r['mu']:.0e}", fmt(r["violation"], 4), fmt(r["tf"], 8), fmt(r["cost"], 8),
                  fmt(J_touch - r["cost"], 3), fmt(nu_touch * r["violation"], 3),
                  fmt(r["lam2_jump"], 4)])
doc.table(["mu", "violation", "t_f", "J", "J_exact - J", "nu * violation", "lambda_2 jump"],
          table)
assert all(r["cost"] < J_touch for r in rows)
assert all(a["violation"] > b["violation"] for a, b in zip(rows, rows[1:]))

# %% [markdown]
# The violation falls as $\mu^{-2/5}$. Near the touch the penalised path
# dips below the top of the disc by $\delta$ over a time $\tau$ with
# $\delta \propto \tau^2$ (the relative curvature of path and circle); the
# penalty force $3 \mu \delta^2$ acting over $\tau$ must supply the same
# impulse $\nu$ as the exact jump, so $\mu \delta^{5/2} \propto \nu$, i.e.
# $\delta \propto \mu^{-2/5}$. This scaling argument gives the expected
# values below (asymptotic, not closed forms); the measured slope is over
# the last decade:

# %%
slope = np.log10(rows[-1]["violation"] / rows[-2]["violation"])
doc.check("slope of log10(violation) per decade of mu", slope,
          Reference(-0.4, "expected value"), atol=2e-3, digits=4)
doc.check("(J_exact - J) / (nu * violation) at mu = 1e7", (J_touch - rows[-1]["cost"])
          / (nu_touch * rows[-1]["violation"]), Reference(1.0, "expected value"), atol=1e-2,
          digits=3)
doc.check("lambda_2 jump of the penalty solution at mu = 1e7 (limit: nu)",
          rows[-1]["lam2_jump"], Reference(nu_touch, "expected value"), rtol=1e-2, digits=4)
doc.check("J of the penalty solution at mu = 1e7 (limit: the exact J)", rows[-1]["cost"],
          Reference(J_touch, "expected value"), rtol=2e-5, digits=8)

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
    ax3.set(xlabel="x_1", ylabel="x_2", title="path x_2 against x_1 near the obstacle (equal scales)",
            xlim=(4.4, 5.6), ylim=(0.28, 0.5))
    ax3.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


doc.figure("figures/costate_jump.png", draw_costate_jump,
           "lambda_2 and x_2 of the exact and penalty solutions on the obstacle slice")
doc.md("Top: $\\lambda_2(t)$; middle: the same near $t_f/2$; bottom: the path, "
       "$x_2$ against $x_1$, near the obstacle, with equal axis scales (the "
       "disc is drawn grey). At $\\mu = 10^7$ the penalty curves cannot be told "
       "from the exact ones at this scale (the violation is "
       + fmt(rows[-1]["violation"], 2) + ").")

# %% [markdown]
# ## Errata of the source report
#
# Equation numbers are the report's. Each item gives the corrected form.
#
# 1. **Eq. (1), $0 \le w \le 1$.** Must be $w < 1$: at $w = 1$ the
#    Hessian $\partial^2 H / \partial u^2 = 2(1 - w) I$ vanishes and the
#    problem has no solution with unbounded controls. The end $w = 0$ depends
#    on the end speed (document 1): rest to rest (the report's eq. (2)) it has
#    no optimal $t_f$ (the cost decreases for ever as $t_f$ grows), so
#    $w > 0$ is needed there; with speed $v \ne 0$ at both ends (the code's
#    slices) coasting at speed $v$, $t_f = \ell / v$, is a solution of zero
#    cost. The package takes $0 < w < 1$.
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
#    time (document 1). With a fixed $t_f$, $H$ would still be constant (it is
#    autonomous), but an unknown constant, not zero in general.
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
# 10. **Eqs. (10)-(16), the transcription.** They describe an LGL
#     pseudospectral method, but the runs used PROPT's 'fem1s' spline
#     collocation with 1000 points (main runs) or 10 points (the three
#     parameter studies); the LGL transcription of document 3 is the package's,
#     not the one the report's numbers come from.
# 11. **The reported "energy".** The obstacle-free run's energy 20.0007, and the
#     "$\|u_1^2 + u_2^2\|^2$" of the weight study, are 0.1 times a trapezoid sum
#     of $|u|$ over the sample indices, not $\int (u_1^2 + u_2^2)\,dt$: they
#     cannot be compared with the energy term of eq. (1).
# 12. **Eq. (3), $r = 0.1$.** That is the coverage radius of the obstacle-free
#     run only; the obstacle runs used $r = 0.125$ (10 obstacles, weight study)
#     and $r = 0.25$ (obstacle number and size studies), with the corridors of
#     erratum 3.
#
# ## Notes on the original code
#
# - **The obstacle radius.** In the code the obstacle parameter `rad` is the
#   *squared* radius: the constraint is
#   $(x_1 - x_c)^2 + (x_2 - y_c)^2 \ge \mathrm{rad}$, so $r_o = \sqrt{\mathrm{rad}}$.
#   The report's eqs. (4) and (16), written with $r_o^2$, agree with this.
# - **Where the keep-out constraint holds.** Eq. (16) holds at the nodes only
#   (the code checked 300 evenly spaced times): a path may pass through a
#   disc smaller than the node spacing between two nodes. The package's
#   direct solver adds check points between the nodes for this reason.
