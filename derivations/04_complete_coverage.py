# %% [markdown]
# # 4. Complete coverage: a sweep with interior-point constraints
#
# In `mode='complete'` (the default plan) each sweep that crosses a disc is
# the report's slice plus **interior-point constraints**: at the edges
# $s_i = x_c \mp (\rho + a)$ of a window around each disc (half-width
# $a = 4r$ beyond it) the state must be the state of the sweep's disc-free
# optimum $x^*$ there, at a free time $t_i$. This document derives what
# the constraints add to the necessary conditions of documents 1 and 2,
# shows that they split the sweep into independent slices, and checks the
# consequences numerically. Every equation is printed by SymPy.

# %%
import numpy as np
import sympy as sp

from pontryagin_cov import Circle, SliceProblem, SliceSolver, necessary_conditions, solve_indirect
from pontryagin_cov.coverage.complete import (reference_state, solve_complete_sweep,
                                              sweep_segments)
from pontryagin_cov.ocp.guess import FreeExtremal
from pontryagin_cov.teaching import Reference, document, fmt, one_minus_w

doc = document()
nc = necessary_conditions()
x, lam, u, w = nc.x, nc.lam, nc.u, nc.w
H = nc.hamiltonian

# %% [markdown]
# ## The stated problem
#
# With one interior point at $t_1$ (free), the problem of a sweep is
# $\min J = \int_0^{t_f} w + (1 - w)|u|^2\,dt$ with the double integrator,
# fixed $x(0)$, $x(t_f)$, free $t_f$, the corridor and the discs of
# document 2, and the interior-point constraint

# %%
t1, s1 = sp.symbols("t_1 s_1", positive=True)
v1 = sp.Symbol("v^*_1", positive=True)
xstar = sp.Matrix([s1, 0, v1, 0])
X1 = sp.Matrix(sp.symbols("x_1(t_1) x_2(t_1) x_3(t_1) x_4(t_1)", real=True))
N = X1 - xstar
doc.eq_named(r"N(x(t_1)) = x(t_1) - x^*(s_1)", N)
doc.md("$N = 0$ at a free time $t_1$,")
doc.md("where $v^*_1 = \\dot x_1^*$ is the speed of the disc-free optimum $x^*$ "
       "(the closed form of document 1: a straight line, $x_2 = x_4 = 0$) where "
       "it passes $x_1 = s_1$.")

# %% [markdown]
# ## The conditions at the interior point
#
# Adjoin $\pi^T N$ with a multiplier $\pi \in \mathbb{R}^4$. The first
# variation with respect to $x(t_1)$ and $t_1$ (Bryson and Ho, sec. 3.5)
# gives the costate jump and the continuity of $H$ ($N$ does not depend
# on $t_1$ explicitly):

# %%
pi = sp.Matrix(sp.symbols("pi1:5", real=True))
lam_minus = sp.Matrix([sp.Symbol(f"lambda_{i + 1}(t_1^-)") for i in range(4)])
lam_plus = sp.Matrix([sp.Symbol(f"lambda_{i + 1}(t_1^+)") for i in range(4)])
Phi = (pi.T * N)[0, 0]
jump = lam_minus - (lam_plus + sp.Matrix([Phi.diff(v) for v in X1]))
doc.eq(*[sp.Eq(lam_minus[i], lam_plus[i] + Phi.diff(X1[i])) for i in range(4)])
assert jump == lam_minus - lam_plus - pi
Hm, Hp = sp.symbols("H(t_1^-) H(t_1^+)")
doc.eq(sp.Eq(Hm, Hp - Phi.diff(t1)))
assert Phi.diff(t1) == 0

# %% [markdown]
# $N$ fixes all four states, so $\pi$ has one free component per state:
# the jump conditions only *define* $\pi$ and impose nothing on either
# side. What remains at $t_1$ is $x(t_1^-) = x(t_1^+) = x^*(s_1)$ and the
# continuity of $H$. On each side $H$ is constant (autonomous, document
# 1) and the free final time makes it zero after $t_1$, hence also before:
#
# **the sweep separates into independent slices** $[0, t_1]$ and
# $[t_1, t_f]$, each with fixed end states, free duration and $H = 0$:
# the problem `SliceProblem` states and `solve_indirect` solves (exact
# multi-arc where a disc or the corridor is active). The number of
# unknowns matches: four conditions of $N$, four free components of $\pi$,
# one condition $H(t_1^-) = H(t_1^+)$ for the free $t_1$.
#
# Between the costate equations of document 1 and these junctions, the
# control is continuous at $t_1$ only if $\pi_3 = \pi_4 = 0$: in general it
# jumps, the price of fixing the velocity at the waypoint.

# %%
lawp = {k: v.subs({lam[2]: lam_plus[2], lam[3]: lam_plus[3]})
        for k, v in nc.control_law.items()}
lawm = {k: v.subs({lam[2]: lam_minus[2], lam[3]: lam_minus[3]})
        for k, v in nc.control_law.items()}
du = sp.Matrix([sp.simplify(lawm[k] - lawp[k]).subs(
    {lam_minus[i]: lam_plus[i] + pi[i] for i in range(4)}) for k in nc.control_law])
doc.eq_named(r"u(t_1^-) - u(t_1^+)", one_minus_w(sp.simplify(du)))

# %% [markdown]
# ## Outside the windows the sweep is the report's
#
# Between two states of the disc-free optimum $x^*$ the optimum is the arc of
# $x^*$ itself (an arc of an optimum between two of its own states is
# optimal for them, with free duration). Checked on a 10-unit sweep at speed
# 1, $w = 0.5$: the segment from $x^*(3)$ to $x^*(7)$, solved by
# `solve_indirect`, takes the time $x^*$ takes between them and costs what it
# costs there.

# %%
full = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5)
ext = FreeExtremal(full.x0, full.xf, 0.5)
a_state, b_state = reference_state(full, 3.0), reference_state(full, 7.0)


def time_at(s):
    t = np.linspace(0.0, ext.tf, 200001)
    k = np.argmin(np.abs(ext(t)[0] - s))
    tt = t[k]
    for _ in range(20):
        y = ext(tt)[:, 0]
        tt -= (y[0] - s) / y[2]
    return float(tt)


ta, tb = time_at(3.0), time_at(7.0)
seg = solve_indirect(SliceProblem(a_state, b_state, 0.5))
tt = np.linspace(ta, tb, 20001)
uu = ext(tt)[6:8] / (-2 * (1 - 0.5))
cost_ref = 0.5 * (tb - ta) + 0.5 * float(np.trapezoid(np.sum(uu**2, axis=0), tt))
doc.check("waypoint speed v*(3)", a_state[2], ext(ta)[2, 0], rtol=1e-12)
doc.check("segment duration", seg.tf, tb - ta, rtol=1e-9)
doc.check("segment cost (quadrature of the closed form)", seg.cost,
          Reference(cost_ref, "expected value"), rtol=1e-8)

# %% [markdown]
# ## A windowed sweep
#
# The 10-unit sweep with a disc of radius 0.2 at $(5, 0.05)$, corridor
# $\pm 0.25$ ($r = 0.125$), window half-width $a = 4r = 0.5$: three
# segments, the middle one exact with a touch point. $H$ is zero on each
# side of both waypoints; the control jumps there.

# %%
p = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, corridor=(-0.25, 0.25),
                 obstacles=[Circle(5.0, 0.05, 0.2)], x1_bounds=(0, 10))


sweep = solve_complete_sweep(p, SliceSolver().exact(), half_width=0.5)
report = solve_indirect(p)
segs = sweep_segments(p, {0: 0.5})
doc.table(["segment", "x1 from", "x1 to", "t_f", "J", "arcs"],
          [[k, fmt(sp_.x0[0], 6), fmt(sp_.xf[0], 6), fmt(r.tf, 8), fmt(r.cost, 8),
            ", ".join(f"{a.kind} {a.constraint}" for a in r.arcs) or "free"]
           for k, ((sp_, _), r) in enumerate(zip(segs, sweep.segments))])
for k, tk in enumerate(sweep.waypoint_times):
    yl, yr = sweep.sol(np.array([tk - 1e-12]))[:, 0], sweep.sol(np.array([tk]))[:, 0]
    ul = -yl[6:8] / (2 * 0.5)
    ur = -yr[6:8] / (2 * 0.5)
    doc.md(f"Waypoint {k + 1} at $x_1 = {fmt(yr[0], 6)}$, $t = {fmt(tk, 8)}$: "
           f"$u(t^-) = ({fmt(ul[0], 6)}, {fmt(ul[1], 6)})$, "
           f"$u(t^+) = ({fmt(ur[0], 6)}, {fmt(ur[1], 6)})$.")
doc.check("max |H| over the segments", round(sweep.max_hamiltonian, 7), 0.0, atol=1e-7)
doc.check("windowed sweep: J = sum of the segments' J", sweep.cost,
          sum(r.cost for r in sweep.segments), rtol=1e-14)
doc.md(f"The report's sweep (no interior points) costs {fmt(report.cost, 8)} in "
       f"$t_f = {fmt(report.tf, 8)}$, the windowed one {fmt(sweep.cost, 8)} in "
       f"$t_f = {fmt(sweep.tf, 8)}$: the interior points can only add cost "
       f"(+{fmt(100 * (sweep.cost / report.cost - 1), 3)} %), the price of keeping the "
       f"detour inside its window.")
assert sweep.cost >= report.cost

# %% [markdown]
# ## Repair passes
#
# Sweeps $2r$ apart tile the field with no slack: the strip that a windowed
# detour opens beside its disc cannot be closed by bending a neighbour
# without opening another. The complete mode covers what is left by
# **repair passes** after the last sweep (`pontryagin_cov.coverage.repair`),
# added while the coverage is below the floor of 99.5 % (a time budget can
# add more). A residue piece is read in the sweep frame $(a, b)$ and cut into
# bands of height at most $1.8 r$; the pass of a band runs along its
# mid-line $b = b_m$. A point $(a, b)$ of the band left of the pass's start
# $a_s$ is within $r$ of the pass exactly when

# %%
a_, b_, bm, r_, a_s = sp.symbols("a b b_m r a_s", real=True)
cover = sp.Le((a_s - a_) ** 2 + (b_ - bm) ** 2, r_**2)
doc.eq(cover)
bound = sp.solve(sp.Eq((a_s - a_) ** 2 + (b_ - bm) ** 2, r_**2), a_s)
doc.eq(sp.Eq(a_s, sp.Max(*bound)))
assert sp.simplify(max(bound, key=lambda e: e.subs({a_: 0, b_: 0, bm: 0, r_: 1})) - a_
                   - sp.sqrt(r_**2 - (b_ - bm) ** 2)) == 0

# %% [markdown]
# so the pass starts at $a_s = \min (a + \sqrt{r^2 - (b - b_m)^2})$ over the
# band's piece and ends at $a_e = \max (a - \sqrt{r^2 - (b - b_m)^2})$ (the
# two swapped when $a_s > a_e$). Both are monotone in $a$, so their extrema
# over a polygon lie on its boundary: the piece's vertices give them, and the
# capsule of radius $r$ round the segment covers the band's piece.
#
# Each pass is the slice problem of document 2: fixed end states
# $(a_s, b_m)$, $(a_e, b_m)$ at the sweeps' end speed along the pass (or at
# rest, where a transfer could not otherwise reach it clear of the discs),
# free duration, the discs as keep-out, the corridor $|x_2| \le r$ in the
# pass's frame. A **transfer** joins the route's state to the next pass's
# start: the same problem in the field frame with the discs as keep-out and
# the field grown by the headland (the turns' region, width $2r$) as
# half-planes $n_j \cdot p \le n_j \cdot v_j + h$ of the edges it comes near;
# where its free extremal would enter a disc, it is stated with interior
# points beside that disc, whose conditions are those derived above (a free
# jump $\pi$ and $H(t_1^-) = H(t_1^+) = 0$). So the repair tour, too, is a
# chain of independent `SliceProblem`s. Where the free extremal of a
# segment clears every disc, the corridor and the headland, it *is* the constrained
# optimum (a feasible unconstrained minimum), and `solve_indirect`
# confirms it in one Newton step. On the one-disc test field (4 x 1,
# $r = 0.125$, a disc of radius 0.05 at $(2, 0.375)$) the windowed sweep
# leaves a strip above the disc, $x \in [1.45, 2.55]$,
# $y \in [0.45, 0.5]$; the tour is one transfer and one pass at
# $y = 0.475$:

# %%
import warnings  # noqa: E402

from pontryagin_cov import Field, plan_coverage  # noqa: E402

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    one = plan_coverage(Field.rectangle(4.0, 1.0), 0.125, [Circle(2.0, 0.375, 0.05)],
                        cross_check=None)
tour = one.repairs
doc.table(["segment", "kind", "from", "to", "t_f", "J", "method"],
          [[k, s.kind,
            f"({fmt(s.frame.state_to_field(s.problem.x0)[0, 0], 5)}, "
            f"{fmt(s.frame.state_to_field(s.problem.x0)[1, 0], 5)})",
            f"({fmt(s.frame.state_to_field(s.problem.xf)[0, 0], 5)}, "
            f"{fmt(s.frame.state_to_field(s.problem.xf)[1, 0], 5)})",
            fmt(s.result.tf, 8), fmt(s.result.cost, 8), s.result.method]
           for k, s in enumerate(tour.segments)])
pp = tour.segments[1]
doc.check("the pass's duration (the closed-form free extremal, document 1)",
          pp.result.tf, FreeExtremal(pp.problem.x0, pp.problem.xf, 0.5).tf, rtol=1e-9)
doc.check("the pass's mid-line y", pp.frame.state_to_field(pp.problem.x0)[1, 0],
          Reference(0.475, "expected value"), atol=2e-3)
doc.check("residue after the tour (shapely, area units)", one.metrics.residue_area,
          Reference(0.0, "expected value"), atol=1e-6)
doc.md(f"The tour adds {fmt(tour.time, 6)} to the sweeps' "
       f"{fmt(one.metrics.time - tour.time, 6)} (+{fmt(100 * tour.time / (one.metrics.time - tour.time), 3)} %): "
       "a strip parallel to the sweeps needs a pass along it and a way there, "
       "and on a field of four 4-unit sweeps that is a third of their time.")

# %% [markdown]
# ### Repair passes inside walls (plans by cells)
#
# A field planned by cells has walls the slice problem does not know: its
# boundary and holes are polygons, and neither the corridor nor the discs
# keep a segment inside them. The repair tour of such a plan
# (`pontryagin_cov.coverage.cell_repair`) therefore states its passes so
# that the stated problem itself stays inside. A pass is clipped to the
# field minus its holes (kept $10^{-3} r$ inside) and runs **rest to rest**:
# with $x(0) = (0, 0, 0, 0)$ and $x(t_f) = (L, 0, 0, 0)$ in its frame, the
# free extremal has $\lambda_{x_2} = \lambda_{v_2} = 0$, so $u_2 = 0$ and
# $x_2 \equiv 0$: the path is the segment itself, and its duration is that
# of document 1's rest-to-rest move, $t_f = (36 (1 - w) L^2 / w)^{1/4}$.
# Where a disc reaches into the pass, the constrained extremal bends, and
# the corridor bounds the bend: on each side it is $r$, or less, the least
# $|x_2|$ of the walls inside the rectangle $[0, L] \times [0, \pm r]$ of the
# pass's frame. The walls are polygonal, so that least value is at a vertex
# of their part inside the rectangle, and the corridor lies inside the field
# exactly. The transfers between passes run through the free region as
# those between cells do (waypoints on a shortest path inside it, each leg a
# fixed-end-state problem at a junction of the kind above). Every segment is
# then checked densely against the walls; one that leaves them by more than
# $10^{-9}$ is dropped and named.
