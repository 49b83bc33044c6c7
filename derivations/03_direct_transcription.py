# %% [markdown]
# # 3. The direct transcription
#
# The direct method discretises the slice first and optimises second: the
# states and controls at a set of nodes become the unknowns of a nonlinear
# program (NLP). The package uses it as a warm start for the indirect solver
# and as an independent check of it. This document builds the
# Legendre-Gauss-Lobatto (LGL) rule, writes the discretised problem (the
# source report's eqs. (10)-(16), with the weights of its eq. (1)), derives
# how the NLP's multipliers estimate the costates of documents 1 and 2, and
# runs the cross-check at $N + 1 = 20$ nodes. Equations are printed by SymPy
# from the package's expressions.

# %%
import numpy as np
import sympy as sp

from pontryagin_cov import Circle, SliceProblem, necessary_conditions, solve_indirect
from pontryagin_cov.direct import solve_direct
from pontryagin_cov.lgl import LGL
from pontryagin_cov.slice import CROSS_CHECK_TOLERANCES, cross_check
from pontryagin_cov.teaching import document, fmt, transcription

doc = document()
nc = necessary_conditions()
w = nc.w

# %% [markdown]
# ## LGL nodes, weights and differentiation matrix
#
# Time is mapped to $\tau \in [-1, 1]$ by $t = t_f (\tau + 1)/2$. The
# $N + 1$ LGL nodes are $\pm 1$ and the roots of $P_N'$, the derivative of
# the Legendre polynomial of degree $N$; the quadrature weights are
# $\omega_k = 2 / (N (N + 1) P_N(\tau_k)^2)$, and the rule integrates
# polynomials of degree up to $2N - 1$ exactly. For $N = 3$, exactly:

# %%
tau = sp.Symbol("tau", real=True)
N = 3
PN = sp.legendre(N, tau)
nodes = sorted([sp.Integer(-1)] + sp.solve(sp.diff(PN, tau), tau) + [sp.Integer(1)],
               key=lambda r: float(r))
weights = [sp.nsimplify(sp.simplify(2 / (N * (N + 1) * PN.subs(tau, r) ** 2))) for r in nodes]
doc.eq(sp.Eq(sp.Symbol("P_3(tau)"), PN))
doc.eq_named(r"\tau_k", sp.Matrix([nodes]))
doc.eq_named(r"\omega_k", sp.Matrix([weights]))
rule = LGL(N + 1)
assert np.allclose(rule.x, [float(r) for r in nodes], atol=1e-15, rtol=0)
assert np.allclose(rule.w, [float(r) for r in weights], atol=1e-15, rtol=0)

# %% [markdown]
# The differentiation matrix maps nodal values $f_j$ to the derivative of
# their interpolating polynomial at the nodes, $D_{kj} = \ell_j'(\tau_k)$
# with $\ell_j$ the Lagrange basis:

# %%
basis = [sp.prod([(tau - nodes[m]) / (nodes[j] - nodes[m]) for m in range(N + 1) if m != j])
         for j in range(N + 1)]
D_exact = sp.Matrix(N + 1, N + 1, lambda k, j: sp.nsimplify(
    sp.simplify(sp.diff(basis[j], tau).subs(tau, nodes[k]))))
doc.eq_named("D", D_exact)
assert np.allclose(rule.D, np.array(D_exact, dtype=float), atol=1e-13, rtol=0)

# %% [markdown]
# The package's `lgl.LGL` (Newton iteration on the Legendre recurrence,
# barycentric weights) agrees with these exact values. At 20 nodes ($N = 19$)
# its quadrature integrates $\tau^{36}$ exactly (degree $\le 2N - 1 = 37$)
# and its $D$ differentiates $\tau^{19}$ (degree $N$) exactly:

# %%
q = LGL(20)
s_ = q.x
doc.check("LGL(20), N = 19: sum of omega_k tau_k^36 (exact 2/37)", q.w @ s_**36, 2 / 37,
          rtol=1e-13)
doc.check("LGL(20): largest error of D applied to tau^19", np.max(np.abs(q.D @ s_**19 - 19 * s_**18)),
          0.0, atol=1e-9, digits=2)

# %% [markdown]
# ## The discretised problem
#
# The unknowns are the nodal states $X_{s,k}$ and controls $U_{i,k}$ and the
# final time $t_f$. The cost is the LGL quadrature of eq. (1)'s running cost
# (the report's eq. (11) swaps the weights and drops $\omega_k$ and $t_f/2$):

# %%
tr = transcription()
doc.eq(tr["cost"])

# %% [markdown]
# The dynamics hold at every node $k = 0, \dots, N$ (the report's eqs. (12)
# and (13), with the factor $t_f/2$ of the time map):

# %%
doc.eq(*tr["defects"])

# %% [markdown]
# The end states are fixed, $X_{s,0} = x_s(0)$ and $X_{s,N} = x_s(t_f)$
# (eq. (14), with the code's end states), the corridor bounds $X_{2,k}$
# (eq. (15), with the code's corridor), and each obstacle is a row
# $g(X(\tau_c)) \ge 0$ (eq. (16)) at every node and at check points
# $\tau_c$ between the nodes, evaluated on the interpolating polynomial, so
# that a path cannot slip through a small disc between two nodes.
#
# ## Costates from the KKT multipliers
#
# With multipliers $\nu_{s,k}$ of the defects and $\mu_c \ge 0$ of the
# obstacle rows, the package writes the NLP's Lagrangian as
# $\mathcal{L} = J^N - \sum_{s,k} \nu_{s,k} c_{s,k} - \sum_c \mu_c g_c$,
# where $c_{s,k}$ is the left-hand side of the defect equations above (the
# convention of SciPy's SLSQP multipliers). The terms of $\mathcal{L}$ that
# hold $U_k$ are

# %%
doc.eq(sp.Eq(sp.Symbol(r"\mathcal{L}_k"), tr["lagrangian_node"]))
doc.md("and stationarity in $U_{1,k}$, $U_{2,k}$ gives")
doc.eq(*tr["stationarity"])
doc.eq(*[sp.Eq(k_, sp.factor(v)) for k_, v in tr["nu_solution"].items()])

# %% [markdown]
# Dividing by $\omega_k$, $\nu_{3,k}/\omega_k = -2(1 - w) U_{1,k}$, which is
# the control law of document 1, $u_1 = -\lambda_3 / (2(1 - w))$, if
# $\lambda_3(\tau_k) = \nu_{3,k}/\omega_k$. The same holds for all four
# costates: the stationarity in $X_k$, with the summation-by-parts identity
# $\omega_k D_{kj} + \omega_j D_{jk} = 0$ (except at the two end nodes) of the
# LGL rule, is the discrete costate equation $\dot\lambda = -\partial H /
# \partial x$ for

# %%
doc.eq(*tr["covector"])
k_ = tr["k"]
for i in range(2):
    lam_est = tr["nu_solution"][tr["nu"][2 + i][k_]] / tr["omega"][k_]
    law = nc.control_law[nc.u[i]].subs(nc.lam[2 + i], lam_est)
    assert sp.simplify(law - tr["U"][i][k_]) == 0

# %% [markdown]
# The package returns these as `lam_nodes` ($\nu_k/\omega_k$) and, for the
# velocity costates, the control-based estimate `lam_control`
# ($-2(1 - w) U_k$). An obstacle row adds $\mu_c \nabla g$ to the discrete
# costate equation, so the sum of the $\mu_c$ around a touch point estimates
# the jump multiplier $\nu$ of document 2 (`constraint_multipliers`).
#
# ## What the cross-check compares
#
# `cross_check(a, b)` puts two solutions of the same slice (the indirect and
# the direct one) on a common normalised time grid $s = t/t_f \in [0, 1]$ and
# reports the relative cost difference, $|t_{f,a} - t_{f,b}|$, the largest
# state difference and the largest costate difference. The default
# tolerances judge the first three; the costate difference is reported but
# not judged, because the direct costate is one polynomial through the jump
# of $\lambda$ at a touch point and oscillates there:

# %%
doc.table(["quantity", "default tolerance"],
          [[name, fmt(v, 3) if np.isfinite(v) else "not judged"]
           for name, v in CROSS_CHECK_TOLERANCES.items()])

# %% [markdown]
# ## Demo: 20 nodes, free slice
#
# The rest-to-rest slice of document 1 ($L = 10$, $w = 1/2$). Its solution is
# a cubic, which a polynomial of degree 19 represents exactly, so the direct
# solution is exact up to the NLP's tolerance:

# %%
free = SliceProblem(x0=[0, 0, 0, 0], xf=[10, 0, 0, 0], w=0.5)
direct = solve_direct(free, n_nodes=20)
indirect = solve_indirect(free)
tf_star = np.sqrt(60.0)
doc.check("t_f (direct, 20 nodes)", direct.tf, tf_star, rtol=1e-9)
doc.check("J (direct, 20 nodes)", direct.cost, 4 / 3 * 0.5 * tf_star, rtol=1e-9)
lam1_exact = -24 * 0.5 * 10 / tf_star**3  # c_1 of document 1 with v = 0
doc.check("lambda_1 = nu_1k / omega_k, largest deviation from its closed form",
          np.max(np.abs(direct.lam_nodes[0] - lam1_exact)), 0.0, atol=1e-8, digits=2)
doc.check("lambda_3: covector estimate vs control estimate, largest difference",
          np.max(np.abs(direct.lam_nodes[2] - direct.lam_control[0])), 0.0, atol=1e-8, digits=2)
cc = cross_check(indirect, direct)
doc.check("cross-check: relative cost difference", cc.cost_rel_diff, 0.0, atol=1e-10, digits=2)
doc.check("cross-check: largest state difference", cc.max_state_diff, 0.0, atol=1e-8, digits=2)
doc.check("cross-check: largest costate difference", cc.max_costate_diff, 0.0, atol=1e-7, digits=2)

# %% [markdown]
# ## Demo: 20 nodes, obstacle slice
#
# The obstacle slice of document 2 (closed form $J = 3.4436284742$,
# $\nu = 0.0708213860$), first on one LGL interval (`segments=1`). The touch
# point lies between nodes, so the direct solution is accurate but not exact;
# the multipliers of the obstacle rows sum to an estimate of $\nu$, and the
# costate difference is of the order of half the jump, the oscillation of one
# polynomial through a step:

# %%
T = sp.Symbol("T", positive=True)
J_T = (T / 2 + (12 * (10 - T) ** 2 + 2 * 12 * sp.Rational(3, 40) ** 2 * 8) / (2 * T**3))
roots = [float(r) for r in sp.Poly(sp.numer(sp.together(J_T.diff(T))), T).nroots(n=30)
         if r.is_real and r > 0]
J_of = sp.lambdify(T, J_T)
tf_touch = min(roots, key=J_of)
nu_touch = 384 * 0.5 * 0.075 / tf_touch**3
obstacle = SliceProblem(x0=[0, 0.375, 1, 0], xf=[10, 0.375, 1, 0], w=0.5,
                        corridor=(0.125, 0.625), obstacles=[Circle(5, 0.30, 0.15)])
direct_o = solve_direct(obstacle, n_nodes=20, segments=1)
indirect_o = solve_indirect(obstacle)
cc_o = cross_check(indirect_o, direct_o)
doc.check("J (direct, 20 nodes)", direct_o.cost, J_of(tf_touch), rtol=1e-5, digits=6)
doc.check("t_f (direct, 20 nodes)", direct_o.tf, tf_touch, rtol=1e-5, digits=6)
doc.check("sum of the obstacle multipliers mu_c (estimate of nu)",
          direct_o.constraint_multipliers["obstacle 0"]["total"], nu_touch, rtol=2e-3, digits=4)
doc.check("largest violation of the direct path (dense check)", direct_o.max_violation, 0.0,
          atol=1e-6, digits=2)
doc.check("cross-check: largest costate difference / nu (about 1/2)",
          cc_o.max_costate_diff / nu_touch, 0.5, atol=0.05, digits=2)
assert cc_o.agree

# %% [markdown]
# ## Demo: segments that break at the touch point
#
# The default transcription (`segments='auto'`) first finds the contacts with
# a coarse solve, then places one LGL segment between consecutive contacts.
# The state is shared at each segment junction, the controls may jump there,
# and a contact junction carries the two conditions $g = 0$ and
# $\dot g = 0$ (touch and tangency, as in the indirect junction of document
# 2). Each arc of the exact solution is a cubic, so every segment represents
# it exactly, and the costate estimate may jump at the junction: the direct
# solution now agrees with the exact one to the NLP's tolerance, costates
# included.

# %%
direct_s = solve_direct(obstacle, n_nodes=20)
cc_s = cross_check(indirect_o, direct_s)
doc.check("J (direct, segments at the touch)", direct_s.cost, J_of(tf_touch), rtol=1e-9, digits=9)
doc.check("segment break at the touch time t_f / 2", direct_s.breaks[0], tf_touch / 2,
          rtol=1e-6, digits=7)
doc.check("sum of the obstacle multipliers (estimate of nu)",
          direct_s.constraint_multipliers["obstacle 0"]["total"], nu_touch, rtol=1e-4, digits=6)
doc.check("cross-check: largest costate difference / nu", cc_s.max_costate_diff / nu_touch,
          0.0, atol=1e-2, digits=1)
assert cc_s.agree
