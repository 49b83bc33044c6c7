r"""
A disc crossing the sweep: indirect against direct
==================================================

**Objective**: min J = int_0^tf w + (1 - w)(u1^2 + u2^2) dt, tf free, w = 0.5.

**States**: x = (x1, x2, x3, x4), position then velocity.

**Inputs**: u = (u1, u2), the acceleration.

**Known parameters**: the sweep from (0, 0.375) to (10, 0.375) at speed 1
along it at both ends, in the corridor 0.125 <= x2 <= 0.625, and a disc of
radius 0.15 that starts at (5, 0.95) and moves down at speed 0.2, crossing
the sweep line while the robot passes: its centre at time t is
(5, 0.95 - 0.2 t).

The constraint ``g(x, t) = (|p - c(t)|^2 - rho^2) / (2 rho) >= 0`` depends
on time, and so does the Hamiltonian. At the touch point t1 the costate jumps,
lam(t1+) = lam(t1-) + nu grad_x g, and the Hamiltonian jumps too,
H(t1+) = H(t1-) - nu dg/dt; the path is tangent to the disc relative to the
disc's motion. H is constant on each free arc and H(tf) = 0 (tf free).
The indirect method solves the two-arc extremal exactly; a cold direct solve
(LGL nodes, the keep-out rows at each node's own time, tf free) finds the
same touch from the free extremal. Derivation 7 derives these conditions.
"""

# %%
import os

import numpy as np

from pontryagin_cov import Circle, SliceProblem, solve_direct, solve_indirect

SMALL = os.environ.get("PONTRYAGIN_COV_EXAMPLES") == "small"  # the test suite's setting
# the folder of everything this example writes (the tests point it at a tmp dir)
OUT = os.environ.get("PONTRYAGIN_COV_EXAMPLE_OUT", "moving_disc-output")
os.makedirs(OUT, exist_ok=True)
n_nodes = 40 if SMALL else 80
disc = Circle(5, 0.95, 0.15, velocity=(0, -0.2))
problem = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], 0.5, corridor=(0.125, 0.625),
                       obstacles=[disc])


def centre(t):
    """The disc's centre at the slice's time t (the slice starts at t0 = 0)."""
    return disc.centre(problem.t0 + np.asarray(t, dtype=float))


# %% The indirect solution: free arc, touch point, free arc
ind = solve_indirect(problem)
(k,) = [i for i, a in enumerate(ind.arcs) if a.kind == "touch"]
touch = ind.arcs[k]
print(f"indirect: success {ind.success}, tf {ind.tf:.10f}, J {ind.cost:.10f}, "
      f"touch at t1 = {touch.t_start:.8f}, nu = {touch.multiplier:.8f}")

# %% The jump of H at the touch against -nu dg/dt
left, right = ind.sol.limits(k // 2)
w = problem.w


def hamiltonian(y):
    """H at the optimal control, mu = 0: w + lam1 x3 + lam2 x4 - |lam_v|^2 / (4 (1 - w))."""
    return w + y[4] * y[2] + y[5] * y[3] - (y[6] ** 2 + y[7] ** 2) / (4 * (1 - w))


con = problem.constraints[-1]
g_t = float(con.g_t(left[0], left[1], touch.t_start))
H_jump = hamiltonian(right) - hamiltonian(left)
print(f"H jump {H_jump:.8f}, -nu dg/dt {-touch.multiplier * g_t:.8f}, "
      f"H(tf) {hamiltonian(ind.sol(np.array([ind.tf]))[:, 0]):.1e}")

# %% A cold direct solve: from the free extremal, the disc's rows at each node's own time
dct = solve_direct(problem, n_nodes=n_nodes)
nu_direct = dct.constraint_multipliers["obstacle 0"]["total"]
print(f"direct (N = {n_nodes}): success {dct.success}, tf {dct.tf:.10f}, J {dct.cost:.10f}, "
      f"touch at t1 = {dct.breaks[0]:.8f}, nu = {nu_direct:.8f}")
print(f"relative J difference {abs(dct.cost - ind.cost) / ind.cost:.1e}, "
      f"touch time difference {abs(dct.breaks[0] - touch.t_start):.1e}")
gap = np.hypot(*(dct.x_nodes[:2] - np.array(centre(dct.t_nodes)))) - disc.r
print(f"direct: smallest clearance of a node from the disc at its own time {gap.min():.1e}")

# %% The path with the disc at a few times, and H(t) with its jump
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

t = np.linspace(0.0, ind.tf, 2001)
y = ind.sol(t)
fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 8.5), height_ratios=(1.3, 1))
times = touch.t_start + np.array([-0.8, -0.4, 0.0, 0.4, 0.8])
shades = plt.cm.viridis(np.linspace(0.0, 0.85, len(times)))
th = np.linspace(0.0, 2.0 * np.pi, 200)
for tk, colour in zip(times, shades):
    cx, cy = centre(tk)
    px, py = ind.sol(np.array([tk]))[:2, 0]
    ax1.plot(cx + disc.r * np.cos(th), cy + disc.r * np.sin(th), color=colour, lw=1.2)
    ax1.plot(px, py, "o", color=colour, ms=6, zorder=3, label=f"t = {tk:.2f}")
ax1.plot(y[0], y[1], "k-", lw=1.2, label="indirect")
ax1.plot(dct.x_nodes[0], dct.x_nodes[1], "r.", ms=3, label=f"direct, {n_nodes} nodes")
for edge in problem.corridor:
    ax1.axhline(edge, color="0.6", lw=0.8, ls="--")
ax1.set(xlabel="x1", ylabel="x2", xlim=(3.6, 6.4), ylim=(0.0, 1.0),
        title="the path and the disc (and the robot) at a few times")
ax1.set_aspect("equal")
ax1.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
ax2.plot(t, hamiltonian(y), "k-", lw=1.2, label="indirect")
# the direct H from its states and the costates its KKT multipliers estimate
ax2.plot(dct.t_nodes, hamiltonian(np.vstack([dct.x_nodes, dct.lam_nodes])), "r.", ms=3,
         label="direct (costates from its multipliers)")
ax2.annotate(f"jump {H_jump:.4f} = -nu dg/dt", (touch.t_start, hamiltonian(right)),
             xytext=(touch.t_start + 0.4, 0.5 * hamiltonian(left)), fontsize=9,
             arrowprops={"arrowstyle": "->"})
ax2.axvline(touch.t_start, color="0.6", lw=0.8, ls=":")
ax2.set(xlabel="t", ylabel="H", title="H(t): constant on each arc, a jump at the touch, H(tf) = 0")
ax2.legend(fontsize=8)
fig.tight_layout()
fig.savefig(os.path.join(OUT, "moving_disc.png"), dpi=100, metadata={"Software": None})
plt.close(fig)
print("wrote", os.path.join(OUT, "moving_disc.png"))
