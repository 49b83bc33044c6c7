r"""
A free slice against its closed form
====================================

**Objective**: min J = int_0^tf w + (1 - w)(u1^2 + u2^2) dt, tf free.

**States**: x = (x1, x2, x3, x4), position then velocity.

**Inputs**: u = (u1, u2), the acceleration.

**Known parameters**: one sweep of the report's field, from (0, 0.375) to
(10, 0.375) at speed 1 along the sweep at both ends, no constraint active.

Without an active constraint the two axes separate. Across the sweep nothing
moves (x2 = 0.375, u2 = 0). Along it, for a fixed final time T, the
minimum-energy double integrator with x1(0) = 0, x1(T) = L, x3 = 1 at both
ends is the cubic x1(t) = t + 3 R t^2 / T^2 - 2 R t^3 / T^3 with R = L - T,
of energy E(T) = 12 R^2 / T^3. The free final time minimises
J(T) = w T + (1 - w) E(T): dJ/dT = 0 is the quartic::

    w T^4 = 12 (1 - w) (L - T) (3 L - T),

which is the transversality condition H(tf) = 0. This example solves the
slice by the indirect method (``solve_indirect``: SymPy's necessary
conditions, ``scipy.integrate.solve_bvp``) and compares it with that closed
form, written here from scratch, for several weights.
"""

# %%
import os

import numpy as np

from pontryagin_cov import SliceProblem, solve_indirect

SMALL = os.environ.get("PONTRYAGIN_COV_EXAMPLES") == "small"  # the test suite's setting
# the folder of everything this example writes (the tests point it at a tmp dir)
OUT = os.environ.get("PONTRYAGIN_COV_EXAMPLE_OUT", "free_slice-output")
os.makedirs(OUT, exist_ok=True)
L = 10.0
weights = (0.2, 0.5, 0.8) if SMALL else (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)


def closed_form(w):
    """The optimal T (the quartic's root in (0, L)), J and the cubic x1(t), u1(t)."""
    roots = np.roots([w, 0.0, -12 * (1 - w), 48 * (1 - w) * L, -36 * (1 - w) * L**2])
    T = min(r.real for r in roots if abs(r.imag) < 1e-9 and 0 < r.real < L)
    R = L - T
    J = w * T + (1 - w) * 12 * R**2 / T**3
    x1 = lambda t: t + 3 * R * t**2 / T**2 - 2 * R * t**3 / T**3  # noqa: E731
    u1 = lambda t: 6 * R / T**2 - 12 * R * t / T**3  # noqa: E731
    return T, J, x1, u1


# %% Solve each weight and compare
rows = []
for w in weights:
    res = solve_indirect(SliceProblem([0, 0.375, 1, 0], [L, 0.375, 1, 0], w))
    T, J, x1, u1 = closed_form(w)
    t = np.linspace(0, res.tf, 201)
    y = res.sol(t)
    u = -y[6:8] / (2 * (1 - w))
    rows.append((w, res.tf, T, res.cost, J, float(np.max(np.abs(y[0] - x1(t)))),
                 float(np.max(np.abs(u[0] - u1(t)))), res.max_hamiltonian))
    print(f"w = {w:.1f}: tf {res.tf:.10f} (closed form {T:.10f}), J {res.cost:.10f} "
          f"({J:.10f}), max |x1 - cubic| {rows[-1][5]:.1e}, max |H| {res.max_hamiltonian:.1e}")
rows = np.array(rows)

# %% The time/energy trade-off along the sweep
from matplotlib.figure import Figure  # noqa: E402

fig = Figure(figsize=(9, 3.2), layout="constrained")
ax1, ax2 = fig.subplots(1, 2)
for w in weights[:: max(1, len(weights) // 3)]:
    res = solve_indirect(SliceProblem([0, 0.375, 1, 0], [L, 0.375, 1, 0], w))
    t = np.linspace(0, res.tf, 200)
    ax1.plot(t, res.sol(t)[2], label=f"w = {w:.1f}")
    T, _, x1, u1 = closed_form(w)
    ax1.plot(t, 1 + 6 * (L - T) * t / T**2 - 6 * (L - T) * t**2 / T**3, "k:", lw=1)
ax1.set_xlabel("t")
ax1.set_ylabel("speed x3 (dotted: closed form)")
ax1.legend(fontsize=8)
ax2.plot(rows[:, 0], rows[:, 1], "o-", label="tf (indirect)")
ax2.plot(rows[:, 0], rows[:, 2], "k+", ms=10, label="tf (closed form)")
ax2.set_xlabel("w")
ax2.legend(fontsize=8)
fig.savefig(os.path.join(OUT, "free_slice.png"), dpi=110)
print("wrote", os.path.join(OUT, "free_slice.png"))
