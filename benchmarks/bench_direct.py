"""Benchmark of the direct LGL solver: solve times, BLAS threads, convergence in N.

Run from the repository root::

    python benchmarks/bench_direct.py [--repeat 7]

Prints the median wall time of `solve_direct` on the free slice and on the
obstacle slice (target: obstacle slice under 0.3 s at 40 nodes), the same with
BLAS threads left alone; the planner slice (two touch points) with segments at
the contacts and on one interval, with its cross-check against the exact
indirect solution; a warm-start study on 20 random reproducible obstacle
slices (how many pass the 1e-6 keep-out check, how often the indirect solver
reaches the exact extremal from the direct guess and from the analytic one,
and how fast), for both transcriptions; the boundary-arc slice (a corridor edge,
two-sided and one-sided, against its closed form) with 'auto', one interval
and four fixed segments; and the error in J against the number
of nodes on the obstacle slice against its closed form, for one interval, four
fixed segments and segments at the contact (a table; the figure of the
convergence, J and the costate estimates on this slice and on the boundary
arc, is ``benchmarks/bench_convergence.py``'s ``direct_convergence.png``).
"""

import argparse
import pathlib
import statistics
import time
import warnings

import numpy as np

from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.problem import Circle, SliceProblem

HERE = pathlib.Path(__file__).resolve().parent

FREE = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625))
OBSTACLE = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625),
                        obstacles=[Circle(5, 0.30, 0.15)])
# A slice of the default plan: touches obstacle 0 at t = 0.8923 and obstacle 2 at t = 1.6623.
PLANNER = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], w=0.5, corridor=(-0.25, 0.25),
                       obstacles=[Circle(1.1322210842282328, -0.11883808639782067, 0.2340199449548335),
                                  Circle(8.480579390302147, -0.09817156702774277, 0.012818346625399303),
                                  Circle(2.405244964820472, 0.28043137879909263, 0.1802433721803537)])
J_PLANNER = 3.51882139589243  # exact indirect (solve_indirect)
# Bryson-Denham on the corridor edge: a boundary arc x2 = 0.6 on [3 ell, T - 3 ell],
# ell = 0.225; J = min_T [w T + (1 - w) 12 (10 - T)^2 / T^3] + (1 - w) 8 / (9 ell).
ARC = SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], 0.5, corridor=(0.125, 0.6))
ARC_ONE_SIDED = SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], 0.5, corridor=(None, 0.6))
T_ARC, J_ARC = 5.877484899694811, 5.416279407362271


def median_time(problem, repeat, **kwargs):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = solve_direct(problem, **kwargs)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), res


def random_obstacle_slices(count, seed=20170809):
    """Reproducible obstacle slices on the sweep y = 0.375 (r = 0.125) of the original setup."""
    rng = np.random.default_rng(seed)
    y, r = 0.375, 0.125
    lo, hi = y - 2 * r + 0.01, y + 2 * r
    out = []
    while len(out) < count:
        rho = np.sqrt(0.06 * rng.uniform())
        a, b = rng.uniform(2.0, 8.0), y + rng.uniform(-0.2, 0.2)
        if rho < 0.03 or max(hi - (b + rho), (b - rho) - lo) < 0.03:
            continue  # too small to matter, or no room to pass
        if abs(b - y) >= rho:
            continue  # the straight sweep misses the disc: nothing to solve
        out.append(SliceProblem([0, y, 1, 0], [10, y, 1, 0], w=0.5, corridor=(lo, hi),
                                obstacles=[Circle(a, b, rho)]))
    return out


def warm_start_study(count, segments):
    from pontryagin_cov.ocp.indirect import solve_indirect

    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for prob in random_obstacle_slices(count):
            t0 = time.perf_counter()
            d = solve_direct(prob, n_nodes=40, segments=segments)
            t1 = time.perf_counter()
            wd = solve_indirect(prob, guess=d if d.success else None)
            t2 = time.perf_counter()
            an = solve_indirect(prob)
            t3 = time.perf_counter()
            rows.append((d.success, wd.success and wd.method == "indirect",
                         an.success and an.method == "indirect", t1 - t0, t2 - t1, t3 - t2,
                         abs(d.cost - wd.cost) / wd.cost if wd.success else np.nan,
                         d.max_violation))
    rows = np.array(rows, dtype=float)
    print(f"\nwarm-start study: {count} random obstacle slices (seed 20170809), segments={segments!r}")
    print(f"  direct N=40 passed the 1e-6 keep-out check: {int(rows[:, 0].sum())}/{count}, "
          f"median {np.median(rows[:, 3]):.3f} s, max {np.max(rows[:, 3]):.3f} s, "
          f"worst violation {np.max(rows[:, 7]):.2e}")
    print(f"  indirect from the direct guess:     {int(rows[:, 1].sum())}/{count} exact, "
          f"median {np.median(rows[:, 4]):.3f} s (+ the direct solve)")
    print(f"  indirect from the analytic guess:   {int(rows[:, 2].sum())}/{count} exact, "
          f"median {np.median(rows[:, 5]):.3f} s")
    print(f"  max rel |J_direct - J_indirect|:    {np.nanmax(rows[:, 6]):.3e}, "
          f"median {np.nanmedian(rows[:, 6]):.3e}")


def planner_slice(repeat):
    from pontryagin_cov.ocp.crosscheck import solve_slice

    print(f"\nplanner slice (exact J = {J_PLANNER:.14f})")
    print(f"{'N':>4s} {'segments':>9s} {'median s':>9s} {'rel err J':>10s} {'ok':>3s} "
          f"{'cross-check':>11s} {'max dx':>9s}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for n in (40, 60):
            for seg in ("auto", 1):
                med, r = median_time(PLANNER, repeat if seg == "auto" else 1, n_nodes=n, segments=seg)
                cc = solve_slice(PLANNER, n_nodes=n, direct_options={"segments": seg}).cross_check
                print(f"{n:4d} {seg!s:>9s} {med:9.3f} {abs(r.cost - J_PLANNER) / J_PLANNER:10.2e} "
                      f"{str(r.success)[0]:>3s} {str(cc.agree):>11s} {cc.max_state_diff:9.2e}")


def boundary_arc_slice():
    print(f"\nboundary-arc slice (closed form J = {J_ARC:.15f}, entry {3 * 0.225:.4f}, "
          f"exit {T_ARC - 3 * 0.225:.4f})")
    print(f"{'corridor':>12s} {'N':>4s} {'segments':>9s} {'s':>7s} {'rel err J':>10s} {'ok':>3s} "
          f"{'K':>2s}  breaks")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for prob in (ARC, ARC_ONE_SIDED):
            for n in (20, 40, 80):
                for seg in ("auto", 1, 4):
                    r = solve_direct(prob, n_nodes=n, segments=seg)
                    print(f"{str(prob.corridor):>12s} {n:4d} {seg!s:>9s} {r.solve_time:7.3f} "
                          f"{abs(r.cost - J_ARC) / J_ARC:10.2e} {str(r.success)[0]:>3s} "
                          f"{r.n_segments:2d}  {np.round(r.breaks, 6) if seg == 'auto' else ''}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--warm-start", type=int, default=20, metavar="COUNT",
                    help="random obstacle slices of the warm-start study (0: skip)")
    args = ap.parse_args(argv)

    solve_direct(FREE, n_nodes=20)  # warm-up: SymPy derivation, imports
    try:
        import threadpoolctl

        print(f"threadpoolctl {threadpoolctl.__version__}: BLAS limited to 1 thread in solve_direct")
    except ImportError:
        print("threadpoolctl not importable: BLAS threads are not limited")

    print(f"\n{'slice':10s} {'N':>4s} {'blas':>6s} {'median s':>9s} {'nit':>5s} {'J':>16s} {'tf':>12s}")
    for name, prob in (("free", FREE), ("obstacle", OBSTACLE)):
        for threads in (1, None):
            med, res = median_time(prob, args.repeat, n_nodes=40, blas_threads=threads)
            tag = "1" if threads else "any"
            print(f"{name:10s} {40:4d} {tag:>6s} {med:9.3f} {res.niter:5d} {res.cost:16.12f} {res.tf:12.8f}")

    planner_slice(args.repeat)
    boundary_arc_slice()
    if args.warm_start:
        warm_start_study(args.warm_start, "auto")
        warm_start_study(args.warm_start, 1)

    # Convergence in N on the obstacle slice, against its closed form.
    J_exact = 3.443628474247708  # derivations/02: the closed form, the root of dJ/dT to double precision
    Ns = [16, 20, 24, 32, 40, 48, 64, 80]
    curves = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for label, seg in (("one interval", 1), ("4 fixed segments (a break at tf/2: the touch of this symmetric slice)", 4), ("segments at the contact", "auto")):
            runs = [solve_direct(OBSTACLE, n_nodes=n, segments=seg) for n in Ns]
            curves[label] = (np.array([abs(r.cost - J_exact) / J_exact for r in runs]), runs)
    print(f"\nconvergence on the obstacle slice (closed form J = {J_exact})")
    print(f"{'N':>4s} " + " ".join(f"{k:>24s}" for k in curves))
    for i, n in enumerate(Ns):
        print(f"{n:4d} " + " ".join(f"{e[i]:11.3e} ({r[i].solve_time:6.3f} s)".rjust(24)
                                    for e, r in curves.values()))
    slopes = {}
    for k, (e, _) in curves.items():
        sel = e[1:] > 1e-9
        if sel.sum() >= 2:
            slopes[k] = np.polyfit(np.log(np.array(Ns[1:])[sel]), np.log(e[1:][sel]), 1)[0]
            print(f"fitted rate ({k}): rel err J ~ N^{slopes[k]:.2f} (N >= {Ns[1]})")
        else:
            print(f"{k}: rel err J at the NLP tolerance for every N >= {Ns[1]} (max {e[1:].max():.1e})")


if __name__ == "__main__":
    main()
