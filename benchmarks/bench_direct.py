"""Benchmark of the direct LGL solver: solve times, BLAS threads, convergence in N.

Run from the repository root::

    python benchmarks/bench_direct.py [--repeat 7] [--no-figure]

Prints the median wall time of `solve_direct` on the free slice and on the
obstacle slice (target: obstacle slice under 0.3 s at 40 nodes), the same with
BLAS threads left alone, and the error in J against the number of nodes on the
obstacle slice (against the finest N), saved as
``benchmarks/direct_convergence.png``; and a warm-start study: on random
reproducible obstacle slices, how often the indirect solver reaches the exact
extremal from the direct guess and from the analytic one, and how fast.
"""

import argparse
import pathlib
import statistics
import time
import warnings

import numpy as np

from pontryagin_cov.direct import solve_direct
from pontryagin_cov.problem import Circle, SliceProblem

HERE = pathlib.Path(__file__).resolve().parent

FREE = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625))
OBSTACLE = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625),
                        obstacles=[Circle(5, 0.30, 0.15)])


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


def warm_start_study(count):
    from pontryagin_cov.indirect import solve_indirect

    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for prob in random_obstacle_slices(count):
            t0 = time.perf_counter()
            d = solve_direct(prob, n_nodes=40)
            t1 = time.perf_counter()
            wd = solve_indirect(prob, guess=d if d.success else None)
            t2 = time.perf_counter()
            an = solve_indirect(prob)
            t3 = time.perf_counter()
            rows.append((d.success, wd.success and wd.method == "indirect",
                         an.success and an.method == "indirect", t1 - t0, t2 - t1, t3 - t2,
                         abs(d.cost - wd.cost) / wd.cost if wd.success else np.nan))
    rows = np.array(rows, dtype=float)
    print(f"\nwarm-start study: {count} random obstacle slices (seed 20170809)")
    print(f"  direct N=40 succeeded:              {int(rows[:, 0].sum())}/{count}, "
          f"median {np.median(rows[:, 3]):.3f} s")
    print(f"  indirect from the direct guess:     {int(rows[:, 1].sum())}/{count} exact, "
          f"median {np.median(rows[:, 4]):.3f} s (+ the direct solve)")
    print(f"  indirect from the analytic guess:   {int(rows[:, 2].sum())}/{count} exact, "
          f"median {np.median(rows[:, 5]):.3f} s")
    print(f"  max rel |J_direct - J_indirect|:    {np.nanmax(rows[:, 6]):.3e}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--no-figure", action="store_true")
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

    if args.warm_start:
        warm_start_study(args.warm_start)

    # Convergence in N on the obstacle slice.
    Ns = [12, 16, 20, 24, 32, 40, 48, 64, 80]
    N_ref = 100
    ref = solve_direct(OBSTACLE, n_nodes=N_ref)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        runs = [solve_direct(OBSTACLE, n_nodes=n) for n in Ns]
    errs = np.array([abs(r.cost - ref.cost) / ref.cost for r in runs])
    print(f"\nconvergence on the obstacle slice (reference N = {N_ref}, J = {ref.cost:.12f}, "
          f"success = {ref.success})")
    print(f"{'N':>4s} {'rel err J':>11s} {'|tf - tf_ref|':>14s} {'nu (touch)':>12s} {'time s':>7s} ok")
    for n, r, e in zip(Ns, runs, errs):
        nu = r.constraint_multipliers["obstacle 0"]["total"]
        print(f"{n:4d} {e:11.3e} {abs(r.tf - ref.tf):14.3e} {nu:12.8f} {r.solve_time:7.3f} {r.success}")
    slope = np.polyfit(np.log(Ns[2:]), np.log(errs[2:]), 1)[0]
    print(f"fitted rate: rel err J ~ N^{slope:.2f} (N >= {Ns[2]})")

    if not args.no_figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5, 3.6))
        ax.loglog(Ns, errs, "o-", label="direct LGL")
        ax.loglog(Ns, errs[2] * (np.array(Ns) / Ns[2]) ** slope, "k--", lw=0.8,
                  label=f"N^{slope:.2f}")
        ax.set_xlabel("number of LGL nodes N")
        ax.set_ylabel(f"|J_N - J_{N_ref}| / J_{N_ref}")
        ax.set_title("Obstacle slice: error in J (touch point)")
        ax.legend()
        fig.tight_layout()
        out = HERE / "direct_convergence.png"
        fig.savefig(out, dpi=120)
        print(f"saved {out}")


if __name__ == "__main__":
    main()
