r"""
The obstacle slice: indirect against direct
===========================================

**Objective**: min J = int_0^tf w + (1 - w)(u1^2 + u2^2) dt, tf free, w = 0.5.

**States**: x = (x1, x2, x3, x4), position then velocity.

**Inputs**: u = (u1, u2), the acceleration.

**Known parameters**: the sweep from (0, 0.375) to (10, 0.375) at speed 1
along it at both ends, in the corridor 0.125 <= x2 <= 0.625, with a disc of
radius 0.15 centred at (5, 0.30) under the sweep line.

The free extremal (the straight sweep) runs through the disc, so the
constraint g = (x1 - 5)^2 + (x2 - 0.3)^2 - 0.15^2 >= 0 is active. The
indirect method solves the exact constrained extremal: two free arcs joined
at a touch point t1, where the state is continuous, g = 0, the path is
tangent to the disc and the costate jumps, lam(t1+) = lam(t1-) + nu grad g
with nu >= 0. The direct method transcribes the same problem on
Legendre-Gauss-Lobatto nodes (one segment per arc, free break times) and
solves the NLP with SLSQP; its KKT multipliers estimate the costates and
the jump. Two independent methods, one answer.
"""

# %%
import os

from pontryagin_cov import Circle, SliceProblem, compare_solutions, solve_direct, solve_indirect

SMALL = os.environ.get("PONTRYAGIN_COV_EXAMPLES") == "small"  # the test suite's setting
# the folder of everything this example writes (the tests point it at a tmp dir)
OUT = os.environ.get("PONTRYAGIN_COV_EXAMPLE_OUT", "obstacle_slice-output")
os.makedirs(OUT, exist_ok=True)
n_nodes = 16 if SMALL else 40
problem = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], 0.5, corridor=(0.125, 0.625),
                       obstacles=[Circle(5, 0.30, 0.15)])

# %% The indirect solution: free arc, touch point, free arc
ind = solve_indirect(problem)
touch = [a for a in ind.arcs if a.kind == "touch"]
print(f"indirect: tf {ind.tf:.10f}, J {ind.cost:.10f}, max |H| {ind.max_hamiltonian:.1e}, "
      f"max violation {ind.max_violation:.1e}")
for a in touch:
    print(f"  touch of {a.constraint} at t1 = {a.t_start:.10f} (tf/2 = {ind.tf / 2:.10f}), "
          f"nu = {a.multiplier:.10f}")

# %% The direct solution on LGL nodes, and the comparison
dct = solve_direct(problem, n_nodes=n_nodes)
check = compare_solutions(ind, dct)
print(f"direct (N = {n_nodes}): tf {dct.tf:.10f}, J {dct.cost:.10f}")
print(f"relative J difference {check.cost_rel_diff:.2e}, tf difference {check.tf_diff:.2e}, "
      f"max state difference {check.max_state_diff:.2e}: {'agree' if check.agree else 'DISAGREE'}")
# the jump's estimate: the KKT multipliers of the keep-out rows around the touch
nu_direct = dct.constraint_multipliers["obstacle 0"]["total"]
print(f"jump nu: indirect {touch[0].multiplier:.8f}, direct (sum of the row multipliers) "
      f"{nu_direct:.8f}")

# %% One figure: states, controls, costates (with the jump) and H, both methods
from pontryagin_cov.viz.slice import plot_comparison  # noqa: E402

plot_comparison(ind, dct, os.path.join(OUT, "obstacle_slice.png"))
print("wrote", os.path.join(OUT, "obstacle_slice.png"))
