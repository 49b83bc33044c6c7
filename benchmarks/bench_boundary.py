"""The exact boundary-arc extremal of the U-turn around a disc (not a test: run by hand).

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_boundary.py [--direct 30 60] [--auto]

Prints the route a boundary-arc solve would take inside `solve_indirect`
(free extremal, penalty seed to a 5e-3 violation, `detect_contacts`,
`solve_boundary_arc`) with its times, the touch-point structures' failure on
the same seed (`_solve_structures`), J of penalty solutions at growing mu, and
J of direct solutions; with ``--auto`` also `solve_indirect`'s whole route
(which reaches this module through its penalty seed).
"""

import argparse
import time
import warnings

from scipy.integrate import solve_bvp

from pontryagin_cov import Circle, SliceProblem, necessary_conditions, solve_indirect
from pontryagin_cov.ocp.contacts import detect_contacts
from pontryagin_cov.ocp.boundary import boundary_arc_equations, solve_boundary_arc
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.guess import initial_mesh
from pontryagin_cov.ocp.multiarc import solve_structures
from pontryagin_cov.ocp.penalty import penalty_continuation
from pontryagin_cov.ocp.results import bvp_trajectory
from pontryagin_cov.ocp.verify import FailureReport, SolverOutput, Tolerances, build_result

UTURN = SliceProblem([0, 0, 1, 0], [0, 2, -1, 0], 0.5, obstacles=[Circle(0.3, 1, 0.9)])
MIXED = SliceProblem([0, 0, 1, 0], [0, 2, -1, 0], 0.5,
                     obstacles=[Circle(0.3, 1, 0.9), Circle(0.75, 0.12, 0.08)])


def route(problem, name):
    nc = necessary_conditions()
    t0 = time.perf_counter()
    num = nc.numeric(problem, mu=0.0)
    tau, y, p = initial_mesh(problem, None)
    res = solve_bvp(num.fun, num.bc, tau, y, p, fun_jac=num.fun_jac, bc_jac=num.bc_jac,
                    tol=1e-8)
    cont = penalty_continuation(problem, (res.x, res.y, res.p), target=5e-3, tol=1e-4,
                                max_nodes=5000, mu_max=1e6)
    seed = bvp_trajectory(cont["res"])
    contacts = detect_contacts(problem, seed, seed.tf, band=1e-3)
    t1 = time.perf_counter()
    exact = solve_boundary_arc(problem, seed, contacts)
    t2 = time.perf_counter()
    print(f"{name}: free + penalty seed (mu = {cont['mu']:.3g}) + contacts {t1 - t0:.3f} s, "
          f"solve_boundary_arc {t2 - t1:.3f} s")
    print(f"  {exact!r}\n  {exact.message}; {exact.n_nodes} nodes, {exact.niter} Newton "
          f"iterations, H jumps {exact.H_jumps}")
    for a in exact.arcs:
        print(f"  {a.kind:8s} {a.t_start:.6f} .. {a.t_end:.6f} {a.constraint or ''} "
              f"{a.multiplier if a.multiplier is not None else ''}")
    t3 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found, why = solve_structures(problem, seed, seed.tf, contacts, tol=1e-8,
                                       max_nodes=20000, tolerances=Tolerances())
    print(f"  touch-point structures on the same seed: "
          f"{'verified' if found else 'failed'} in {time.perf_counter() - t3:.3f} s ({why})")
    return exact


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--direct", type=int, nargs="*", default=[30])
    ap.add_argument("--auto", action="store_true")
    args = ap.parse_args()
    t = time.perf_counter()
    necessary_conditions()
    boundary_arc_equations("circle")
    print(f"derivation (cold: SymPy + lambdify, incl. boundary arc) {time.perf_counter() - t:.2f} s")
    exact = route(UTURN, "U-turn")
    route(MIXED, "U-turn + small disc")

    nc = necessary_conditions()
    num = nc.numeric(UTURN, mu=0.0)
    tau, y, p = initial_mesh(UTURN, None)
    res = solve_bvp(num.fun, num.bc, tau, y, p, fun_jac=num.fun_jac, bc_jac=num.bc_jac, tol=1e-8)
    print("\npenalty J (below the exact J; gap / violation)")
    for target in (5e-3, 1e-3, 2e-4):
        t = time.perf_counter()
        cont = penalty_continuation(UTURN, (res.x, res.y, res.p), target=target, tol=1e-6,
                                    max_nodes=50000)
        pen = build_result(UTURN, SolverOutput(bvp_trajectory(cont["res"]), "penalty",
                                               converged=True, message=""),
                           report=FailureReport(warn=False))
        gap = exact.cost - pen.cost
        print(f"  mu = {cont['mu']:9.3g}: J = {pen.cost:.9f}, violation {cont['violation']:.3g}, "
              f"J_exact - J = {gap:.3g} ({gap / cont['violation']:.3f}), "
              f"{cont['res'].x.size} nodes, {time.perf_counter() - t:.2f} s")
    print(f"  exact:          J = {exact.cost:.9f}, tf = {exact.tf:.9f}")
    print("\ndirect J")
    for n in args.direct:
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            d = solve_direct(UTURN, n_nodes=n, constraint_tol=1e-4)
        print(f"  n = {n}: J = {d.cost:.9f} (J - J_exact = {d.cost - exact.cost:.2g}), "
              f"tf = {d.tf:.9f}, violation {d.max_violation:.2g}, "
              f"{time.perf_counter() - t:.2f} s")
    if args.auto:
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = solve_indirect(UTURN)
        print(f"\nsolve_indirect: {r!r} in {time.perf_counter() - t:.2f} s\n  {r.message}")


if __name__ == "__main__":
    main()
