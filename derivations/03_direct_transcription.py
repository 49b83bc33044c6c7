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
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.lgl import LGL
from pontryagin_cov.ocp.crosscheck import CROSS_CHECK_TOLERANCES, compare_solutions
from pontryagin_cov.teaching import Reference, document, fmt, one_minus_w, transcription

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
doc.eq(sp.Eq(sp.Function("P_3")(tau), PN))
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
# In general (any $N$) the entries are
# $D_{kj} = P_N(\tau_k) / (P_N(\tau_j)(\tau_k - \tau_j))$ for $k \ne j$,
# $D_{00} = -N(N + 1)/4$, $D_{NN} = +N(N + 1)/4$ and $D_{kk} = 0$ otherwise.
# SymPy builds them for $N = 3$ and checks them against the matrix above:

# %%
kk, jj, NN = sp.symbols("k j N", integer=True)
tk, tj = sp.symbols("tau_k tau_j", real=True)
P_f = sp.Function("P_N")
D_offdiag = P_f(tk) / (P_f(tj) * (tk - tj))
doc.eq(sp.Eq(sp.Symbol("D_{kj}"), D_offdiag), sp.Eq(sp.Symbol("D_{00}"), -NN * (NN + 1) / 4),
       sp.Eq(sp.Symbol("D_{NN}"), NN * (NN + 1) / 4))


def D_general(k, j):
    if k != j:
        return D_offdiag.subs({P_f(tk): PN.subs(tau, nodes[k]), P_f(tj): PN.subs(tau, nodes[j]),
                               tk: nodes[k], tj: nodes[j]})
    return {0: -sp.Rational(N * (N + 1), 4), N: sp.Rational(N * (N + 1), 4)}.get(k, 0)


assert sp.simplify(sp.Matrix(N + 1, N + 1, D_general) - D_exact) == sp.zeros(N + 1, N + 1)

# %% [markdown]
# With $W = \mathrm{diag}(\omega_k)$, the rule satisfies the
# summation-by-parts identity (the discrete
# $\int f g' + \int f' g = [f g]_{-1}^{1}$), exactly:

# %%
W = sp.diag(*weights)
WD = sp.simplify(W * D_exact)
doc.eq_named(r"W D + (W D)^T", sp.simplify(WD + WD.T))
B = sp.diag(-1, *([0] * (N - 1)), 1)
assert sp.simplify(WD + WD.T - B) == sp.zeros(N + 1, N + 1)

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
# With multipliers $\eta_{s,k}$ of the defects and $\kappa_c \ge 0$ of the
# obstacle rows (named apart from the jump multiplier $\nu$ and the penalty
# weight $\mu$ of document 2), the package writes the NLP's Lagrangian as
# $\mathcal{L} = J^N - \sum_{s,k} \eta_{s,k} c_{s,k} - \sum_c \kappa_c g_c$,
# where $c_{s,k}$ is the left-hand side of the defect equations above. This
# is the convention of the `multipliers` that SciPy's SLSQP returns (new in
# SciPy 1.16): $\mathcal{L} = f - \sum_i \lambda_i c_i$ over the equality and
# inequality constraints $c_i = 0$, $c_i \ge 0$, with $\lambda_i \ge 0$ for
# the inequalities. The tests `test_direct.py::test_rest_to_rest_closed_form`
# (covector costates against the closed form) and
# `test_multiarc.py::test_obstacle_slice_jump_matches_direct_multiplier`
# (the obstacle multipliers against $\nu$) pin this sign. The terms of
# $\mathcal{L}$ that hold $U_k$ are

# %%
doc.eq(sp.Eq(sp.Symbol(r"\mathcal{L}_k"), tr["lagrangian_node"]))
doc.md("and stationarity in $U_{1,k}$, $U_{2,k}$ gives")
doc.eq(*tr["stationarity"])
doc.eq(*[sp.Eq(k_, one_minus_w(sp.factor(v))) for k_, v in tr["nu_solution"].items()])

# %% [markdown]
# Dividing by $\omega_k$, $\eta_{3,k}/\omega_k = -2(1 - w) U_{1,k}$, which is
# the control law of document 1, $u_1 = -\lambda_3 / (2(1 - w))$, if
# $\lambda_3(\tau_k) = \eta_{3,k}/\omega_k$. The same mapping turns the
# stationarity in the states into the costate equations. $X_{3,j}$ appears in
# the defect $c_{1,j}$ (as $-\frac{t_f}{2} X_{3,j}$) and in every $c_{3,k}$
# (as $D_{kj} X_{3,j}$), and not in $J^N$, so (checked for $N = 3$ on the
# full Lagrangian):

# %%
eta_ = tr["nu"]
tf_ = nc.tf
stat_X3 = -sp.Sum(eta_[2][kk] * tr["D"][kk, jj], (kk, 0, NN)) + tf_ / 2 * eta_[0][jj]
doc.eq(sp.Eq(sp.Derivative(sp.Symbol(r"\mathcal{L}"), sp.Symbol("X_{3,j}")), stat_X3))
# The same on the full Lagrangian at N = 3, with the exact D and weights.
Xs = [[sp.Symbol(f"X{s_}_{k}") for k in range(N + 1)] for s_ in range(4)]
Us = [[sp.Symbol(f"U{i}_{k}") for k in range(N + 1)] for i in range(2)]
Es = [[sp.Symbol(f"E{s_}_{k}") for k in range(N + 1)] for s_ in range(4)]
Ls_ = [[sp.Symbol(f"l{s_}_{k}") for k in range(N + 1)] for s_ in range(4)]
f_at = lambda k: [Xs[2][k], Xs[3][k], Us[0][k], Us[1][k]]  # noqa: E731
lagr = tf_ / 2 * sum(weights[k] * nc.running_cost.subs({nc.u[0]: Us[0][k], nc.u[1]: Us[1][k]})
                     for k in range(N + 1))
lagr -= sum(Es[s_][k] * (sum(D_exact[k, j] * Xs[s_][j] for j in range(N + 1))
                         - tf_ / 2 * f_at(k)[s_]) for s_ in range(4) for k in range(N + 1))
for j in range(N + 1):
    d3 = lagr.diff(Xs[2][j])
    assert sp.simplify(d3 - (-sum(Es[2][k] * D_exact[k, j] for k in range(N + 1))
                             + tf_ / 2 * Es[0][j])) == 0
    # with eta = omega lambda and the identity above:
    mapped = d3.subs({Es[s_][k]: weights[k] * Ls_[s_][k] for s_ in range(4) for k in range(N + 1)})
    Dl3 = sum(D_exact[j, k] * Ls_[2][k] for k in range(N + 1))
    assert sp.simplify(mapped - (weights[j] * (Dl3 + tf_ / 2 * Ls_[0][j]) - B[j, j] * Ls_[2][j])) == 0

# %% [markdown]
# With $\eta_{s,k} = \omega_k \lambda_{s,k}$ and the identity
# $W D = -(W D)^T + \mathrm{diag}(-1, 0, \dots, 0, 1)$ this is
# $\omega_j \big((D\lambda_3)_j + \frac{t_f}{2}\lambda_{1,j}\big)
# - b_j \lambda_{3,j}$, with $b_0 = -1$, $b_N = 1$ and $b_j = 0$ otherwise.
# At an interior node ($b_j = 0$) its vanishing is
# $(D\lambda_3)_j = -\frac{t_f}{2}\lambda_{1,j}$: the costate equation
# $\dot\lambda_3 = -\lambda_1$ on $\tau \in [-1, 1]$, and likewise for the
# other states. At the end nodes $X_{s,0}$ and $X_{s,N}$ are fixed: their
# stationarity contains the multiplier of the fixed end state, which absorbs
# the boundary term $b_j \lambda_{s,j}$, so no costate equation is imposed
# there. This is the known closure-condition issue of the LGL covector mapping
# (Fahroo and Ross, 2001; Garg et al., 2010): the end-node values of
# $\eta/\omega$ need not satisfy the discrete costate equation in general. It
# causes no trouble here: every end state is fixed (there is no
# transversality condition on $\lambda$ to match), and the exact costates are
# polynomials of degree at most 1 on each arc, which the KKT system
# reproduces at every node, end nodes included (checked in the demos below).
# The covector mapping is then

# %%
doc.eq(*tr["covector"])
k_ = tr["k"]
for i in range(2):
    lam_est = tr["nu_solution"][tr["nu"][2 + i][k_]] / tr["omega"][k_]
    law = nc.control_law[nc.u[i]].subs(nc.lam[2 + i], lam_est)
    assert sp.simplify(law - tr["U"][i][k_]) == 0

# %% [markdown]
# The package returns these as `lam_nodes` ($\eta_k/\omega_k$) and, for the
# velocity costates, the control-based estimate `lam_control`
# ($-2(1 - w) U_k$).
#
# **The final time.** $t_f$ appears in $J^N$ and in every defect; its
# stationarity, with $\eta = \omega\lambda$, is the quadrature of $H$ (the
# discrete counterpart of $H \equiv 0$ of document 1):

# %%
lagr_sym = tr["cost"].rhs - sum(sp.Sum(eta_[s_][kk] * tr["defects"][s_].lhs.subs(tr["k"], kk),
                                       (kk, 0, tr["N"])) for s_ in range(4))
at_k = {**{xs: tr["X"][s_][kk] for s_, xs in enumerate(nc.x)},
        **{ui: tr["U"][i][kk] for i, ui in enumerate(nc.u)}}
f_k = nc.dynamics.subs(at_k)
d_tf = sp.Rational(1, 2) * sp.Sum(tr["omega"][kk] * nc.running_cost.subs(at_k)
                                  + sum(eta_[s_][kk] * f_k[s_] for s_ in range(4)), (kk, 0, tr["N"]))
assert sp.expand((lagr_sym.diff(tf_) - d_tf).subs(tr["N"], 3).doit()) == 0
doc.eq(sp.Eq(sp.Derivative(sp.Symbol(r"\mathcal{L}"), tf_), d_tf))
doc.md("which, with $\\eta_{s,k} = \\omega_k \\lambda_{s,k}$, is "
       "$\\frac{1}{2}\\sum_k \\omega_k H_k = 0$ with "
       "$H_k = L(U_k) + \\lambda_k^T f(X_k, U_k)$ (checked on the demo below).")

# %% [markdown]
# **The obstacle multipliers.** An obstacle row $g(X(\tau_c)) \ge 0$, with
# $X(\tau_c) = \sum_j \ell_j(\tau_c) X_j$ on the interpolating polynomial,
# adds $-\kappa_c \ell_j(\tau_c) \nabla g$ to the stationarity in $X_{1,j}$,
# $X_{2,j}$, so at interior nodes the discrete costate equation becomes
# $\omega_j (D\lambda_i)_j = \sum_c \kappa_c \ell_j(\tau_c)\,
# \partial g / \partial x_i$ for $i = 1, 2$ (the free parts $\dot\lambda_1 =
# \dot\lambda_2 = 0$). Sum these equations over the nodes (they already
# carry the weights $\omega_j$): the left side is the quadrature of
# $d\lambda_i/d\tau$, the change of $\lambda_i$ across the interval, and on
# the right the interpolation weights $\ell_j(\tau_c)$ of each row sum to 1.
# So
# $\Delta\lambda = \sum_c \kappa_c \nabla g$, the jump
# $\lambda(t_1^+) = \lambda(t_1^-) + \nu \nabla g$ of document 2 with the same
# sign, and for a single touch point $\sum_c \kappa_c$ estimates $\nu$
# (`constraint_multipliers`). It is an estimate: the end-node equations are
# not imposed, and the rows spread the jump over the nodes near the touch.
#
# ## What the cross-check compares
#
# `compare_solutions(a, b)` puts two solutions of the same slice (the indirect and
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
cc = compare_solutions(indirect, direct)
doc.check("cross-check: relative cost difference", cc.cost_rel_diff, 0.0, atol=1e-10, digits=2)
doc.check("cross-check: largest state difference", cc.max_state_diff, 0.0, atol=1e-8, digits=2)
doc.check("cross-check: largest costate difference", cc.max_costate_diff, 0.0, atol=1e-7, digits=2)
Xn, Un, Ln = direct.x_nodes, direct.u_nodes, direct.lam_nodes
H_nodes = 0.5 + 0.5 * (Un[0] ** 2 + Un[1] ** 2) + Ln[0] * Xn[2] + Ln[1] * Xn[3] + Ln[2] * Un[0] + Ln[3] * Un[1]
doc.check("t_f stationarity: sum of omega_k H_k over the nodes", LGL(20).w @ H_nodes, 0.0,
          atol=1e-7, digits=2)

# %% [markdown]
# ## Demo: 20 nodes, obstacle slice
#
# The obstacle slice of document 2 (closed form $J = 3.4436284742$,
# $\nu = 0.0708213860$), first on one LGL interval (`segments=1`). The touch
# point lies between nodes, so the direct solution is accurate but not exact,
# and the multipliers of the obstacle rows sum to an estimate of $\nu$. The
# costate difference is about half the jump, for a reason of symmetry: the
# problem is symmetric about $t_f/2$, so the one-polynomial estimate of
# $\lambda_2$ is odd about $t_f/2$ and is 0 at the touch, where the exact
# $\lambda_2$ is $\mp\nu/2$ on either side. The value 1/2 below is this
# expected value, not a closed form of the discretisation:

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
cc_o = compare_solutions(indirect_o, direct_o)
doc.check("J (direct, 20 nodes)", direct_o.cost, J_of(tf_touch), rtol=1e-5, digits=6)
doc.check("t_f (direct, 20 nodes)", direct_o.tf, tf_touch, rtol=1e-5, digits=6)
doc.check("sum of the obstacle multipliers kappa_c (estimate of nu)",
          direct_o.constraint_multipliers["obstacle 0"]["total"], nu_touch, rtol=2e-3, digits=4)
doc.check("largest violation of the direct path (dense check)", direct_o.max_violation, 0.0,
          atol=1e-6, digits=2)
doc.check("cross-check: largest costate difference / nu (about 1/2)",
          cc_o.max_costate_diff / nu_touch, Reference(0.5, "expected value"), atol=0.05, digits=2)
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
#
# Letting the controls jump is a relaxation: at an exact touch point the
# control is continuous (only $\lambda_1$, $\lambda_2$ jump; $\lambda_3$,
# $\lambda_4$ and so $u$ do not), and the solution does not use the freedom
# (checked below). The contact guess of the coarse solve is checked after
# each solve: a junction contact whose multiplier of $g = 0$ comes out
# negative is dropped, an obstacle row that is active away from a junction,
# or a dip of the interpolating polynomial into a disc between rows, becomes
# a new contact, and the segments are rebuilt and solved again until the
# contacts no longer change. The sum of the obstacle multipliers includes the
# multiplier of the junction's equality $g = 0$ (it carries the whole jump
# here), not that of the tangency $\dot g = 0$.

# %%
direct_s = solve_direct(obstacle, n_nodes=20)
cc_s = compare_solutions(indirect_o, direct_s)
doc.check("J (direct, segments at the touch)", direct_s.cost, J_of(tf_touch), rtol=1e-9, digits=9)
doc.check("segment break at the touch time t_f / 2", direct_s.breaks[0], tf_touch / 2,
          rtol=1e-6, digits=7)
doc.check("sum of the obstacle multipliers (estimate of nu)",
          direct_s.constraint_multipliers["obstacle 0"]["total"], nu_touch, rtol=1e-4, digits=6)
doc.check("cross-check: largest costate difference / nu", cc_s.max_costate_diff / nu_touch,
          0.0, atol=1e-2, digits=1)
jn = np.flatnonzero(np.diff(direct_s.t_nodes) == 0)
assert jn.size == 1
doc.check("jump of the controls at the junction (largest |U(t_1^+) - U(t_1^-)|)",
          np.max(np.abs(direct_s.u_nodes[:, jn + 1] - direct_s.u_nodes[:, jn])), 0.0,
          atol=1e-6, digits=2)
assert cc_s.agree
