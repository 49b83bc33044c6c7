# %% [markdown]
# # 7. A moving disc
#
# A disc that moves at a constant velocity, `Circle(x, y, r, velocity=(vx, vy))`:
# at the absolute time $\tau$ its centre is $(x + v_x \tau, y + v_y \tau)$, and
# a slice that starts at the absolute time $t_0$ (`SliceProblem(..., t0=t0)`)
# sees it at $c(t) = (a + v_a t, b + v_b t)$ in its own time $t$, with
# $(a, b)$ the centre at $t_0$. The state constraint now depends on time,
#
# $$g(x_1, x_2, t) = \frac{|p - c(t)|^2 - \rho^2}{2 \rho} \ge 0, \qquad p = (x_1, x_2),$$
#
# and with it the Hamiltonian. This document derives what changes in the
# necessary conditions of documents 1 and 2 (SymPy, through
# `pontryagin_cov.ocp.moving`), then solves a slice with a disc crossing the
# sweep and checks each condition on the solution, residual by residual.

# %%
import numpy as np
import sympy as sp

from pontryagin_cov import Circle, SliceProblem, free_extremal, necessary_conditions, solve_indirect
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.moving import moving_conditions
from pontryagin_cov.teaching import Reference, document, fmt, one_minus_w

doc = document()
mc = moving_conditions()
nc = necessary_conditions()
x, lam, t, nu, mu, w = mc.x, mc.lam, mc.t, mc.nu, mc.mu, mc.w
x1, x2, x3, x4 = x
g = mc.g(x1, x2, t)

# %% [markdown]
# ## The Hamiltonian depends on time
#
# The penalty formulation of document 2 with a generic $g(x_1, x_2, t)$:

# %%
eqs = mc.equations()
doc.eq(eqs["Hamiltonian"], *eqs["control law"])
doc.eq(eqs["costate equations"])

# %% [markdown]
# The control law and the state equations are unchanged; the costate
# equations are those of document 2 with $g$ evaluated at the time $t$. What
# changes is the rate of $H$. Along an extremal ($\dot x = H_\lambda$,
# $\dot\lambda = -H_x$, $H_u = 0$) SymPy computes
# $dH/dt = H_t + H_x \dot x + H_\lambda \dot\lambda$, and everything but the
# explicit part cancels (`MovingConditions` checks the cancellation and that
# the explicit part is not zero):

# %%
doc.eq(mc.hamiltonian_rate)
a, b, rho, va, vb = mc.circle_params
g_t_circle = -((x1 - a - va * t) * va + (x2 - b - vb * t) * vb) / rho
assert sp.simplify(mc.circle.diff(t) - g_t_circle) == 0
doc.md("For the moving circle $\\partial g / \\partial t = -\\nabla_x g \\cdot (v_a, v_b)$:")
doc.eq(eqs["moving circle"], sp.Eq(sp.Symbol(r"\frac{\partial g}{\partial t}"), g_t_circle))

# %% [markdown]
# So $H$ is no longer constant: with the penalty it changes wherever the path
# is inside a disc that moves, at the rate $\mu P'(g)\, \partial g/\partial t$.
# Off the discs, and on every arc of the exact (unpenalised, $\mu = 0$)
# solution, $P' = 0$ and $H$ is constant on that arc. The final time is still
# free, and no terminal condition depends on $t$, so the transversality
# condition is still

# %%
doc.eq(mc.free_time_condition)
doc.md("at $t_f$ only, not all along the path.")

# %% [markdown]
# ## The jumps at a touch point
#
# At a touch point $t_1$ the constraint is the interior point condition
# $N = g(x(t_1), t_1) = 0$, which now depends on $t_1$ itself. As in document 2
# (Bryson and Ho, *Applied Optimal Control*, secs. 3.5 and 3.11), adjoin
# $-\nu\, g(x(t_1), t_1)$ and integrate by parts on each arc; the terms of the
# first variation at $t_1$ are, with $dx$ the total variation of the state
# there and $dt_1$ that of the free $t_1$, the static ones plus
# $-\nu\, (\partial g/\partial t)\, dt_1$:

# %%
jc = mc.junction_conditions
lam_p = jc["costate"].lhs
lam_m = sp.Matrix([sp.Symbol(f"lambda{i}^-", real=True) for i in range(1, 5)])
Hp, Hm = sp.Symbol("H(t_1^+)"), sp.Symbol("H(t_1^-)")  # the package's symbols
shown = {Hp: sp.Function("H")(sp.Symbol("t_1^+")), Hm: sp.Function("H")(sp.Symbol("t_1^-"))}
show = lambda e: e.subs(shown)  # noqa: E731  (printed as H(t_1^+), H(t_1^-))
grad_g = sp.Matrix([g.diff(xi) for xi in x])
dx = sp.Matrix([sp.Symbol(rf"dx_{i + 1}") for i in range(4)])
dt1 = sp.Symbol("dt_1")
variation = ((lam_p - lam_m - nu * grad_g).T * dx)[0] + (Hm - Hp - nu * g.diff(t)) * dt1
doc.eq(sp.Eq(sp.Symbol(r"\delta J'|_{t_1}"), show(variation)))
costate_jump = sp.solve([variation.coeff(d) for d in dx], list(lam_p), dict=True)[0]
H_after = sp.solve(variation.coeff(dt1), Hp)[0]
assert all(sp.simplify(costate_jump[lam_p[i]] - jc["costate"].rhs[i]) == 0 for i in range(4))
assert sp.simplify(H_after - jc["hamiltonian"].rhs) == 0

# %% [markdown]
# Both coefficients vanish: the coefficient of $dx(t_1)$ gives the costate
# jump (the static one), the coefficient of $dt_1$ the **jump of $H$** (the
# package's conditions, `MovingConditions.junction_conditions`, are the
# solution of the two, checked above):

# %%
doc.eq(jc["constraint"], jc["costate"], show(jc["hamiltonian"]), jc["multiplier_sign"])

# %% [markdown]
# Bryson and Ho write the constraint as $S \le 0$ with the multiplier $\nu'$:
# $\lambda(t_1^+) = \lambda(t_1^-) - \nu' S_x$ and
# $H(t_1^+) = H(t_1^-) + \nu' S_t$; with $S = g$ that is $\nu' = -\nu$, and the
# package keeps $\nu \ge 0$ for $g \ge 0$, as in document 2.
#
# **The tangency is relative to the disc.** $H^*$ is linear in
# $\lambda_1, \lambda_2$, so the costate jump changes it by
# $\nu\, \nabla_x g \cdot v$; equating that with the jump of $H$ above gives
# $\nu\, dg/dt = 0$, with $dg/dt$ the total derivative along the path:

# %%
H_exact = mc.optimal_hamiltonian.subs(mu, 0)
H_from_jump = sp.expand(H_exact.subs(dict(zip(lam, jc["costate"].rhs)))
                        - H_exact.subs(dict(zip(lam, lam_m))))
doc.eq(show(sp.Eq(Hp - Hm, H_from_jump, evaluate=False)), jc["tangency"])
assert sp.simplify(H_from_jump - jc["hamiltonian"].rhs + Hm - nu * jc["tangency"].lhs) == 0
tangency_circle = sp.factor(mc.concrete(jc["tangency"].lhs))
relative = ((x1 - a - va * t) * (x3 - va) + (x2 - b - vb * t) * (x4 - vb)) / rho
assert sp.simplify(tangency_circle - relative) == 0
doc.md("For the moving circle the total derivative is the gradient times the "
       "velocity *relative to the disc*:")
doc.eq(sp.Eq(sp.Symbol("dg/dt"), relative))
doc.md("For $\\nu > 0$ the path meets the disc with its velocity relative to "
       "the disc tangent to the circle, and $H$ jumps by "
       "$-\\nu\\, \\partial g / \\partial t = \\nu\\, \\nabla_x g \\cdot (v_a, v_b)$: "
       "down where the disc moves towards the path's side of it, up where it "
       "moves away. The exact multi-arc solve imposes $g = 0$, the costate jump "
       "and the relative tangency at the junction time "
       "$t_1 = T_0$ (the duration of the first arc), with the disc where it is "
       "then; the verdict judges $H$ against the jumps these conditions predict.")

# %% [markdown]
# ## A disc crossing the sweep, solved
#
# The slice of documents 1 and 2, $x(0) = (0, 0.375, 1, 0)$,
# $x(t_f) = (10, 0.375, 1, 0)$, $w = 1/2$, corridor $0.125 \le x_2 \le 0.625$,
# with a disc of radius $0.15$ starting at $(5, 0.95)$ and moving down at
# speed $0.2$: it crosses the sweep line while the robot passes, and the
# robot goes over it.

# %%
disc = Circle(5, 0.95, 0.15, velocity=(0, -0.2))
problem = SliceProblem(x0=[0, 0.375, 1, 0], xf=[10, 0.375, 1, 0], w=0.5,
                       corridor=(0.125, 0.625), obstacles=[disc])
exact = solve_indirect(problem)
assert exact.success and exact.method == "indirect"
(k,) = [i for i, arc in enumerate(exact.arcs) if arc.kind == "touch"]
touch = exact.arcs[k]
t1, nu1 = touch.t_start, touch.multiplier
left, right = exact.sol.limits(k // 2)
assert left[1] > 0.95 - 0.2 * t1  # over the disc
con = problem.constraints[-1]
# the exact conditions' H at u* (mu = 0), lambdified from the package's expression
H_num = sp.lambdify([w, *x, *lam], mc.optimal_hamiltonian.subs(mu, 0), modules="numpy")
H_at = lambda y: H_num(problem.w, *y)  # noqa: E731
doc.md(f"`solve_indirect` finds one touch point, at $t_1 = {fmt(t1, 8)}$ with "
       f"$\\nu = {fmt(nu1, 6)}$; $t_f = {fmt(exact.tf, 9)}$, $J = {fmt(exact.cost, 9)}$. "
       f"The disc's centre is then at $(5, {fmt(0.95 - 0.2 * t1, 6)})$. A cold direct "
       "solve (80 LGL nodes, the disc's keep-out rows at each row's own time, $t_f$ "
       "free) finds the same touch and cost:")
direct = solve_direct(problem, n_nodes=80)
assert direct.success
doc.check("J, direct against indirect", direct.cost, Reference(exact.cost, "indirect value"),
          rtol=1e-6, digits=9)
doc.check("touch time, direct against indirect", direct.breaks[0],
          Reference(t1, "indirect value"), atol=1e-5, digits=6)
doc.check("nu, direct (its keep-out multipliers) against indirect",
          direct.constraint_multipliers["obstacle 0"]["total"],
          Reference(nu1, "indirect value"), rtol=1e-4, digits=5)

# %% [markdown]
# ### Each condition, residual by residual
#
# At the touch, with $y(t_1^\pm)$ the two limits of the multi-arc solution
# and $\nabla_x g$, $\partial g / \partial t$ the package's numeric functions
# of the moving circle (`MovingConditions.junction_functions`, lambdified
# from the SymPy $g$ above):

# %%
g_f, grad_f, _, g_t_f, _, _ = mc.junction_functions(con)
g1 = g_f(left[0], left[1], t1)
grad1 = grad_f(left[0], left[1], t1)
g_t1 = g_t_f(left[0], left[1], t1)
doc.check("g at the touch, g(x(t_1), t_1)", g1, 0.0, atol=1e-9)
doc.check("state continuous, max |x(t_1+) - x(t_1-)|", np.max(np.abs(right[:4] - left[:4])),
          0.0, atol=1e-9)
for i in range(4):
    jump_i = nu1 * grad1[i] if i < 2 else 0.0
    doc.check(f"costate jump, lambda_{i + 1}(t_1+) - lambda_{i + 1}(t_1-) - nu dg/dx_{i + 1}",
              right[4 + i] - left[4 + i] - jump_i, 0.0, atol=1e-8)
H_jump = H_at(right) - H_at(left)
doc.check("H jump, H(t_1+) - H(t_1-) + nu dg/dt", H_jump + nu1 * g_t1, 0.0, atol=1e-8)
doc.check("relative tangency, grad_x g . (v - v_disc)",
          grad1 @ (left[2:4] - np.array(disc.velocity)), 0.0, atol=1e-8)
doc.check("H(t_f)", H_at(exact.sol(np.array([exact.tf]))[:, 0]), 0.0, atol=1e-8)
assert nu1 > 0 and abs(H_jump) > 1e-2  # a real jump, not a rounding
doc.md(f"The jump of $H$ is itself ${fmt(H_jump, 4)}$ ($\\nu = {fmt(nu1, 4)}$ times "
       f"$\\partial g / \\partial t = {fmt(g_t1, 4)}$): $H$ is "
       f"${fmt(H_at(left), 4)}$ on the first arc and $0$ on the second.")

# %% [markdown]
# **$dH/dt$ on each arc.** On the exact solution $\mu = 0$: the formula gives
# $dH/dt = 0$ on each free arc, so $H$ must be constant there (at its own
# value on each arc). Over 399 interior times of each arc:

# %%
for arc in (a_ for a_ in exact.arcs if a_.kind == "free"):
    ts = np.linspace(arc.t_start, arc.t_end, 401)[1:-1]
    H_arc = H_at(exact.sol(ts))
    doc.check(f"arc [{arc.t_start:.4g}, {arc.t_end:.4g}], max |H(t) - H(t_start+)|",
              np.max(np.abs(H_arc - H_at(exact.sol(ts[:1])[:, 0]))), 0.0, atol=1e-9)

# %% [markdown]
# With the penalty the rate is not zero: on the penalty extremal of
# $\mu = 100$ (the start of the continuation, from the free extremal) the path
# enters the disc, and $H(t) - H(t_f)$ must equal
# $-\int_t^{t_f} \mu P'(g)\, \partial g/\partial t\, ds$. `penalty_hamiltonian`
# integrates the package's lambdified rate (Gauss-Legendre, 4 nodes on each of
# 4000 intervals); $H$ itself is evaluated independently, from the solution:

# %%
from types import SimpleNamespace  # noqa: E402

from pontryagin_cov.ocp.guess import initial_mesh  # noqa: E402
from pontryagin_cov.ocp.indirect import _penalty_start  # noqa: E402
from pontryagin_cov.ocp.moving import penalty_hamiltonian  # noqa: E402
from pontryagin_cov.ocp.penalty import MuSchedule, penalty_continuation  # noqa: E402
from pontryagin_cov.ocp.results import bvp_trajectory  # noqa: E402

tau0, y0, p0 = initial_mesh(problem, None)
ext = free_extremal(problem)
free = SimpleNamespace(x=tau0, y=y0, p=p0, sol=lambda s: ext(s * p0[0]))
cont = penalty_continuation(problem, _penalty_start(problem, free), target=0.0, tol=1e-7,
                            schedule=MuSchedule(mu0=1e2, mu_max=1e2), max_nodes=5000)
assert cont["res"].success and cont["num"].mu == 1e2
pen = bvp_trajectory(cont["res"])
H_pen, H_predicted = penalty_hamiltonian(cont["num"], pen)
ts = np.linspace(0.0, pen.tf, 2001)
H_t = H_pen(ts)
doc.check("penalty extremal, max |H(t) - H(t_f) - predicted|",
          np.max(np.abs(H_t - H_t[-1] - H_predicted(ts))), 0.0, atol=1e-6)
doc.check("penalty extremal, H(t_f)", H_t[-1], 0.0, atol=1e-8)
doc.md(f"Its $H$ varies by {fmt(np.ptp(H_t), 2)} along the path: not a constant.")

# %% [markdown]
# ## A reference known without the package
#
# A disc ahead of the robot on its line, moving along the sweep faster than
# the free extremal's top speed, is never met: the gap only grows, and the
# slice is the free slice of document 1. Its top speed is at $t_f / 2$,
# $v = 1 + 3 (\ell - t_f) / (2 t_f)$ (document 1, $\ell = 10$, speed 1 at both ends):

# %%
free_problem = SliceProblem(x0=[0, 0.375, 1, 0], xf=[10, 0.375, 1, 0], w=0.5,
                            corridor=(0.125, 0.625))
ext = free_extremal(free_problem)
top = 1 + 1.5 * (10 - ext.tf) / ext.tf
ts = np.linspace(0.0, ext.tf, 20001)
doc.check("the free extremal's top speed (20001 samples)", np.max(np.hypot(*ext(ts)[2:4])), top,
          rtol=1e-12, digits=10)
ahead = Circle(1.0, 0.375, 0.15, velocity=(top + 0.05, 0.0))
res_ahead = solve_indirect(SliceProblem(x0=[0, 0.375, 1, 0], xf=[10, 0.375, 1, 0], w=0.5,
                                        corridor=(0.125, 0.625), obstacles=[ahead]))
assert res_ahead.success and res_ahead.arcs == []
doc.check("t_f with the fast disc ahead", res_ahead.tf, ext.tf, rtol=1e-10, digits=10)
doc.check("J with the fast disc ahead", res_ahead.cost, ext.cost, rtol=1e-10, digits=10)

# %% [markdown]
# ## A boundary arc along a moving circle
#
# On a boundary arc $g = 0$ holds over an interval. As for a disc at rest
# (document 2, Bryson and Ho sec. 3.11), $g$ is of second order and
# $g'' = 0$ is adjoined as a control constraint with a multiplier
# $\eta \ge 0$, $H_b = L + \lambda^T f - \eta\, g''$, where now $g'$ and
# $g''$ are total time derivatives that include the disc's motion. SymPy
# derives them in the fixed frame, then prints them in the disc's frame:
# $\xi = p - c(t)$ and $\zeta = v - (v_a, v_b)$, the position and velocity
# relative to the disc (`MovingConditions.boundary_arc_conditions`):

# %%
ba = mc.boundary_arc_conditions
doc.eq(ba["g'"], ba["g''"], *ba["control"], ba["multiplier"], ba["multiplier_sign"])

# %% [markdown]
# At the entry the costate jumps along $\nabla_x g$ and $\nabla_x g'$ (the
# multipliers $\pi_0$, $\pi_1$ of $g = 0$ and $g' = 0$ adjoined at the entry
# time), and, both being time-dependent, $H$ jumps by
# $-(\pi_0\, \partial g / \partial t + \pi_1\, \partial g' / \partial t)$, the
# touch point's jump of $H$ for each of the two; at the exit both are
# continuous:

# %%
doc.eq(*[show(e) for e in ba["entry"] + ba["exit"]])

# %% [markdown]
# **The arc is the static one in the disc's frame.** The control is an
# acceleration, which the disc's uniform motion does not change, so the
# moving arc's control and multiplier, written in $(\xi, \zeta)$, are those of
# a disc at rest (document 2's `boundary_arc_conditions` with the circle's $g$)
# written in $(p - c, v)$. SymPy checks it:

# %%
static = nc.boundary_arc_conditions
a0, b0, rho0 = nc.constraint_params["circle"]
xi1, xi2, z1, z2 = sp.symbols("xi1 xi2 zeta1 zeta2", real=True)
circle_g = {nc.g(x1, x2): nc.constraint_kinds["circle"]}
to_rel = {x1: xi1 + a0, x2: xi2 + b0, x3: z1, x4: z2, rho0: rho}
static_u = [sp.simplify(e.rhs.subs(static["_eta"], sp.Symbol("eta", real=True)).subs(circle_g)
                        .doit().subs(to_rel)) for e in static["control"]]
static_eta = sp.simplify(static["multiplier"].rhs.subs(circle_g).doit().subs(to_rel))
assert all(sp.simplify(s - m.rhs) == 0 for s, m in zip(static_u, ba["control"]))
assert sp.simplify(static_eta - ba["multiplier"].rhs) == 0
doc.md("Equal, term by term (control and $\\eta$). The entry's jump of $H$ has "
       "no static counterpart: at rest $\\partial g / \\partial t = "
       "\\partial g' / \\partial t = 0$.")

# %% [markdown]
# **Solved in the disc's frame.** So the package solves a boundary arc on a
# moving disc as the static arc of a circle at the origin, with the arc's
# state held relative to the disc, $(\xi, \zeta)$, and the free arcs in the
# fixed frame (`MovingBoundaryArcBVP`, `pontryagin_cov.ocp.boundary`). Each
# junction's conditions are those above at its own time $t_j$ (the sum of
# the durations before it); $H$ is constant on each free arc, jumps at the
# entry by $-(\pi_0\, \partial g / \partial t + \pi_1\, \partial g' /
# \partial t)$, and on the arc, where $H = H_{\text{disc}}(\xi, \zeta,
# \lambda) + \lambda_p \cdot (v_a, v_b)$, changes at its explicit rate
# $\eta\, u \cdot (v_a, v_b) / \rho$; the verdict checks $H$ against that
# prediction.
#
# A check that needs none of it: with a fixed final time the cost of a
# control does not depend on the frame, so a U-turn round a disc at rest
# (fixed $t_f = 4$) seen from a frame moving at $-V$ is a slice with
# the disc moving at $V = (0.4, -0.3)$, the end states $p_0' = p_0$,
# $v_0' = v_0 + V$, $p_f' = p_f + V t_f$, $v_f' = v_f + V$, and the same
# optimum: the same $J$ and the same entry and exit times, the path
# $p'(t) = p(t) + V t$.

# %%
V = np.array([0.4, -0.3])
x0_u, xf_u = np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.0, 2.0, -1.0, 0.0])
at_rest = solve_indirect(SliceProblem(x0_u, xf_u, 0.5, obstacles=[Circle(0.3, 1.0, 0.9)], tf=4.0))
riding = solve_indirect(SliceProblem(x0_u + np.r_[0, 0, V], xf_u + np.r_[4.0 * V, V], 0.5,
                                     obstacles=[Circle(0.3, 1.0, 0.9, velocity=tuple(V))],
                                     tf=4.0))
assert at_rest.success and riding.success
(arc_rest,) = [a for a in at_rest.arcs if a.kind == "boundary"]
(arc_moving,) = [a for a in riding.arcs if a.kind == "boundary"]
doc.check("J riding the moving disc", riding.cost, Reference(at_rest.cost, "value at rest"),
          rtol=1e-8, digits=9)
doc.check("entry time", arc_moving.t_start, Reference(arc_rest.t_start, "value at rest"),
          atol=1e-6, digits=7)
doc.check("exit time", arc_moving.t_end, Reference(arc_rest.t_end, "value at rest"),
          atol=1e-6, digits=7)
tt = np.linspace(0.0, 4.0, 2001)
doc.check("max |p'(t) - p(t) - V t|",
          float(np.max(np.abs(riding.sol(tt)[:2] - at_rest.sol(tt)[:2] - V[:, None] * tt))),
          0.0, atol=1e-6)
H_entry, H_exit = riding.H_jumps
doc.md(f"The moving slice's $H$ jumps by {fmt(H_entry, 4)} at the entry (the disc's "
       f"motion; at rest it is continuous) and by {fmt(H_exit, 4)} at the exit.")