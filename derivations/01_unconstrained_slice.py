# %% [markdown]
# # 1. The unconstrained slice
#
# One sweep of the robot (a *slice*) without obstacles: a point with the
# double-integrator dynamics moves from a fixed initial state to a fixed final
# state, in a free final time $t_f$, minimising a weighted sum of time and
# control energy. This document derives Pontryagin's necessary conditions of
# that problem, solves them in closed form and checks the closed form against
# the package's numerical solver. Every displayed equation below is printed by
# SymPy from the expressions the package itself solves
# (`pontryagin_cov.ocp.conditions`), or from expressions the script derives from
# them and checks, and every number is computed when the document is
# generated: those cannot drift from the code. The prose between them (which
# names symbols and quotes a few of the printed results) is written by hand.

# %%
import numpy as np
import sympy as sp

from pontryagin_cov import SliceProblem, necessary_conditions, solve_indirect
from pontryagin_cov.ocp.guess import FreeExtremal
from pontryagin_cov.teaching import ONE_MINUS_W, document, fmt, one_minus_w

doc = document()
nc = necessary_conditions()
x, lam, u, w, mu = nc.x, nc.lam, nc.u, nc.w, nc.mu
x1, x2, x3, x4 = x
l1, l2, l3, l4 = lam
free = {mu: 0}  # no constraint term in this document
xdot = sp.Matrix([sp.Symbol(rf"\dot{{x}}_{i + 1}") for i in range(4)])
lamdot = sp.Matrix([sp.Symbol(rf"\dot{{\lambda}}_{i + 1}") for i in range(4)])

# %% [markdown]
# ## The problem
#
# The state is position $(x_1, x_2)$ and velocity $(x_3, x_4)$; the control
# $(u_1, u_2)$ is the acceleration. The running cost $L$ weighs time by $w$
# and energy by $1 - w$, with $0 < w < 1$ (why the ends are excluded is shown
# below):

# %%
Lsym = sp.Symbol("L")
doc.eq(sp.Eq(Lsym, nc.running_cost), sp.Eq(xdot, nc.dynamics))

# %% [markdown]
# The cost is $J = \int_0^{t_f} L \, dt$, both end states $x(0)$ and $x(t_f)$
# are fixed and $t_f$ is free.
#
# ## The Hamiltonian
#
# With one costate $\lambda_i$ per state equation, $H = L + \lambda^T f$:

# %%
H = nc.hamiltonian.subs(free)
doc.eq(sp.Eq(sp.Symbol("H"), H))

# %% [markdown]
# ## The optimal control
#
# The controls are unbounded, so the minimum of $H$ over $u$ is where its
# gradient vanishes:

# %%
doc.eq(*[sp.Eq(H.diff(ui), 0) for ui in u])
doc.md("Solved for $u$ (SymPy's `solve`, checked against the package's control law):")
solution = sp.solve([H.diff(ui) for ui in u], list(u), dict=True)
assert len(solution) == 1
assert all(sp.simplify(solution[0][k] - v) == 0 for k, v in nc.control_law.items())
doc.eq(*[one_minus_w(sp.Eq(k, v)) for k, v in nc.control_law.items()])

# %% [markdown]
# This stationary point is the minimum of $H$ (not a maximum or a saddle)
# because the Hessian of $H$ in $u$ is positive definite:

# %%
doc.eq_named(r"\frac{\partial^2 H}{\partial u^2}", one_minus_w(nc.control_hessian))
doc.md("It is positive definite exactly when $w < 1$. At $w = 1$ (pure minimum "
       "time) $H$ is linear in $u$ and, with unbounded controls, has no minimum: "
       "the problem has no solution. At $w = 0$ (pure energy) the answer depends "
       "on the end speed $v$ (shown with the closed form below): at rest "
       "($v = 0$) the cost decreases for ever as $t_f$ grows, so $w > 0$ is "
       "needed for a bounded $t_f$; with $v \\ne 0$ at both ends, coasting at "
       "speed $v$ is a solution of zero cost. The package takes $0 < w < 1$.")
assert nc.control_hessian.subs(w, 1) == sp.zeros(2, 2)

# %% [markdown]
# ## State and costate equations
#
# $\dot x = \partial H / \partial \lambda$ gives back the dynamics, with the
# optimal control substituted; $\dot \lambda = -\partial H / \partial x$ gives
# the costate equations:

# %%
state_eqs = nc.state_equations.subs(free)
costate_eqs = nc.costate_equations.subs(free)
doc.eq(sp.Eq(xdot, one_minus_w(state_eqs)), sp.Eq(lamdot, costate_eqs))
doc.md("So $\\lambda_1$ and $\\lambda_2$ are constant, $\\lambda_3$ and $\\lambda_4$ "
       "are linear in $t$, the controls are linear in $t$ and the positions are "
       "cubics.")

# %% [markdown]
# ## The free final time: $H(t_f) = 0$
#
# Two facts give the missing boundary condition.
#
# **$H$ is constant along an extremal.** $H$ does not depend on $t$
# explicitly (it is *autonomous*), so along a solution of the state and
# costate equations
# $\frac{dH}{dt} = H_x \dot x + H_\lambda \dot\lambda + H_u \dot u$.
# The last term vanishes because $H_u = 0$ at $u = u^*$; with
# $\dot x = H_\lambda$ and $\dot\lambda = -H_x$ the first two cancel. SymPy
# confirms it for the optimal Hamiltonian
# $H^* = H(x, u^*(\lambda), \lambda)$:

# %%
H_star = nc.optimal_hamiltonian.subs(free)
Hx_xdot = sp.factor(sum(H_star.diff(x[i]) * state_eqs[i] for i in range(4)))
Hl_ldot = sp.factor(sum(H_star.diff(lam[i]) * costate_eqs[i] for i in range(4)))
dH_dt = Hx_xdot + Hl_ldot
doc.eq(sp.Eq(sp.Symbol("H^*"), one_minus_w(H_star)))
doc.md("Its two parts, $H^*_x \\dot x$ and $H^*_\\lambda \\dot\\lambda$, along the "
       "state and costate equations:")
doc.eq_named(r"H^*_x \, \dot x", one_minus_w(Hx_xdot))
doc.eq_named(r"H^*_\lambda \, \dot\lambda", one_minus_w(Hl_ldot))
assert sp.simplify(Hx_xdot + Hl_ldot) == 0
doc.eq(sp.Eq(sp.Symbol(r"\frac{dH^*}{dt}"), sp.simplify(dH_dt)))

# %% [markdown]
# **Transversality.** The general first-order condition at the final time
# (Bryson and Ho, *Applied Optimal Control*, ch. 2) is
# $\lambda^T(t_f)\,dx(t_f) - H(t_f)\,dt_f = 0$ for every admissible pair
# $(dx(t_f), dt_f)$, with no terminal cost. Here $dx(t_f)$ is the *total*
# variation of the final state (including the part $\dot x\,dt_f$ from
# moving the end time) and $dt_f$ the variation of the final time. The final
# state is fixed, so $dx(t_f) = 0$ and $\lambda(t_f)$ is left free by this
# condition; $t_f$ is free, so $dt_f$ is arbitrary and $H(t_f) = 0$. The count
# closes: 8 first-order equations (4 states, 4 costates) take the 8 boundary
# conditions $x(0)$, $x(t_f)$, and the extra unknown $t_f$ takes the extra
# condition $H(t_f) = 0$. With the previous fact, $H \equiv 0$ on the whole
# extremal:

# %%
doc.eq(one_minus_w(nc.free_time_condition.subs(free)))

# %% [markdown]
# ## The closed-form solution
#
# Integrate the costate equations, then the state equations, from $t = 0$.
# The constants of integration are the initial values: $c_i = \lambda_i(0)$
# and $k_i = x_i(0)$.

# %%
t, T = sp.symbols("t T", positive=True)
Ls = sp.Symbol("ell", positive=True)  # the sweep length (L is the running cost)
v, y0 = sp.symbols("v y_k", real=True)
c = sp.symbols("c1:5", real=True)
k = sp.symbols("k1:5", real=True)
lam_t = {l1: c[0], l2: c[1]}
lam_t[l3] = c[2] + sp.integrate(costate_eqs[2].subs(lam_t), (t, 0, t))
lam_t[l4] = c[3] + sp.integrate(costate_eqs[3].subs(lam_t), (t, 0, t))
x_t = {}
x_t[x3] = k[2] + sp.integrate(state_eqs[2].subs(lam_t), (t, 0, t))
x_t[x4] = k[3] + sp.integrate(state_eqs[3].subs(lam_t), (t, 0, t))
x_t[x1] = k[0] + sp.integrate(state_eqs[0].subs(x_t), (t, 0, t))
x_t[x2] = k[1] + sp.integrate(state_eqs[1].subs(x_t), (t, 0, t))
doc.eq(*[sp.Eq(li, lam_t[li]) for li in lam],
       *[sp.Eq(xi, one_minus_w(sp.collect(sp.expand(x_t[xi]), t))) for xi in x])

# %% [markdown]
# The slices of a sweep run along $x_1$ at a constant height $y_k$ (sweep
# $k$), from $x_1 = 0$ to $x_1 = \ell$ (the sweep length), with the same
# speed $v$ along the sweep at both ends and no transverse velocity. The
# eight end conditions at a trial final time $T$ fix the eight constants:

# %%
x_start = [0, y0, v, 0]
x_end = [Ls, y0, v, 0]
bcs = ([sp.Eq(x_t[x[i]].subs(t, 0), x_start[i]) for i in range(4)]
       + [sp.Eq(x_t[x[i]].subs(t, T), x_end[i]) for i in range(4)])
consts = sp.solve(bcs, list(c) + list(k), dict=True)[0]
doc.eq(*[sp.Eq(s_, one_minus_w(sp.factor(consts[s_]))) for s_ in list(c) + list(k)])

# %% [markdown]
# The transverse constants vanish ($c_2 = c_4 = 0$): $x_2 = y_k$ throughout.
# On this fixed-$T$ extremal the Hamiltonian and the cost are functions of $T$
# alone:

# %%
H_T = sp.factor(sp.simplify(H_star.subs(x_t).subs(lam_t).subs(consts)))
L_t = nc.running_cost.subs(nc.control_law).subs(lam_t).subs(consts)
J_T = sp.simplify(sp.integrate(L_t, (t, 0, T)))
J_form = w * T + 12 * (1 - w) * (T * v - Ls) ** 2 / T**3
assert sp.simplify(J_T - J_form) == 0
assert sp.simplify(J_T.diff(T) - H_T) == 0
# H(T) in factored form, checked against the one computed above.
H_fact = w - 12 * ONE_MINUS_W * (T * v - Ls) * (T * v - 3 * Ls) / T**4
assert sp.simplify(H_fact.subs(ONE_MINUS_W, 1 - w) - H_T) == 0
doc.eq(sp.Eq(sp.Symbol("H(T)"), H_fact), sp.Eq(sp.Symbol("J(T)"), one_minus_w(J_form)))
doc.md("SymPy checks that $dJ/dT = H(T)$: the condition $H(t_f) = 0$ is exactly "
       "the stationarity of the cost in the final time. (It is the "
       "Hamilton-Jacobi relation $\\partial J^*/\\partial t_f = H(t_f)$ for fixed "
       "end states.)")

# %% [markdown]
# **Pure energy** ($w = 0$). The numerator of $H(T)$ factors as

# %%
H_w0 = sp.factor(sp.numer(sp.together(H_T.subs(w, 0))))
assert sp.expand(H_w0 + 12 * (T * v - Ls) * (T * v - 3 * Ls)) == 0
doc.eq(sp.Eq(sp.Symbol(r"T^4 H(T)|_{w=0}"), H_w0))
doc.md("At rest ($v = 0$) it is $-36 \\ell^2 < 0$ for every $T$: the cost "
       "decreases for ever as $T$ grows and there is no optimal $t_f$, hence "
       "$w > 0$ for a bounded $t_f$. With $v \\ne 0$ at both ends it vanishes "
       "at $T = \\ell / v$ (with $v > 0$), where $J = 0$: the robot coasts at "
       "speed $v$ with $u = 0$, the cheapest possible motion, so $w = 0$ has a "
       "solution (the other root, $T = 3 \\ell / v$, is a maximum of $J$).")
assert J_form.subs({w: 0, T: Ls / v}) == 0

# %% [markdown]
# **Rest to rest** ($v = 0$), the case of the source report's eq. (2):
# $H(t_f) = 0$ has one positive root,

# %%
roots = [r for r in sp.solve(sp.Eq(H_T.subs(v, 0), 0), T) if r.subs({w: 0.5, Ls: 1}) > 0]
assert len(roots) == 1
tf_rest = sp.simplify(roots[0])
assert sp.simplify(tf_rest**4 - 36 * (1 - w) * Ls**2 / w) == 0
J_rest = sp.simplify(J_form.subs(v, 0).subs(T, tf_rest))
assert sp.simplify(J_rest - sp.Rational(4, 3) * w * tf_rest) == 0
doc.eq(sp.Eq(sp.Symbol("t_f^*"), tf_rest),
       sp.Eq(sp.Symbol("J^*"), sp.Eq(J_rest, sp.Rational(4, 3) * w * sp.Symbol("t_f^*"),
                                     evaluate=False)))

# %% [markdown]
# **Speed 1 at both ends** ($v = 1$), the end conditions of the original
# experiment's code: $H(t_f) = 0$ is a quartic in $t_f$, solved numerically
# below, after counting its positive roots.
#
# ## Numerical check
#
# `solve_indirect` solves the boundary-value problem of the state and
# costate equations with $H(t_f) = 0$ (SciPy's `solve_bvp`). On the report's
# rest-to-rest slice, $\ell = 10$, $w = 1/2$, the closed form gives
# $t_f^* = 3600^{1/4} = \sqrt{60}$ and $J^* = \frac{4}{3} w t_f^*$:

# %%
rest = SliceProblem(x0=[0, 0, 0, 0], xf=[10, 0, 0, 0], w=0.5)
res = solve_indirect(rest)
tf_exact = float(tf_rest.subs({w: 0.5, Ls: 10}))
doc.check("t_f from solve_indirect, rest to rest", res.tf, np.sqrt(60.0), rtol=1e-9)
doc.check("J from solve_indirect, rest to rest", res.cost, 4 / 3 * 0.5 * np.sqrt(60.0), rtol=1e-9)
c1 = float(consts[c[0]].subs({w: 0.5, Ls: 10, v: 0, T: tf_exact}))
doc.check("lambda_1 (constant) from solve_indirect", np.mean(res.lam[0]), c1, rtol=1e-8)
doc.check("max |H| along the solution", res.max_hamiltonian, 0.0, atol=1e-8, digits=2)

# %% [markdown]
# On a slice of the code's kind, $x(0) = (0, 0.375, 1, 0)$,
# $x(t_f) = (10, 0.375, 1, 0)$, $w = 1/2$ (sweep $k = 1$ of the original
# experiment's runs with coverage radius $r = 0.125$, at height
# $y_k = r + 2 r k = 0.375$), the positive root of the quartic $H(t_f) = 0$
# is the closed-form final time. Its coefficients change sign three times,
# so by Descartes' rule it has three or one positive roots; SymPy's exact
# real-root count (Sturm's method) settles it at one:

# %%
quartic = sp.Poly(sp.numer(sp.together(H_T.subs({w: sp.Rational(1, 2), Ls: 10, v: 1}))), T)
real_pos = [float(r) for r in quartic.nroots(n=30) if r.is_real and r > 0]
J_num = sp.lambdify(T, J_form.subs({w: sp.Rational(1, 2), Ls: 10, v: 1}))
tf_speed1 = min(real_pos, key=J_num)
speed1 = SliceProblem(x0=[0, 0.375, 1, 0], xf=[10, 0.375, 1, 0], w=0.5)
res1 = solve_indirect(speed1)
doc.md("The quartic (numerator of $H(T)$):")
doc.eq(sp.Eq(quartic.as_expr(), 0))
doc.check("number of positive real roots of the quartic (exact count)",
          quartic.count_roots(0, None), 1)
assert len(real_pos) == 1
doc.check("t_f from solve_indirect, speed 1 at both ends", res1.tf, tf_speed1, rtol=1e-9)
doc.check("J from solve_indirect, speed 1 at both ends", res1.cost, J_num(tf_speed1), rtol=1e-9)
doc.check("t_f of the package's closed form (guess.FreeExtremal)",
          FreeExtremal(speed1.x0, speed1.xf, 0.5).tf, tf_speed1, rtol=1e-12)
doc.check("largest |x2 - 0.375| (the path stays straight)",
          np.max(np.abs(res1.x[1] - 0.375)), 0.0, atol=1e-10)
