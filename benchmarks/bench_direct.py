"""Benchmark of the direct LGL solver: solve times, BLAS threads, convergence in N.

Run from the repository root::

    python benchmarks/bench_direct.py [--repeat 7] [--no-figure]

Prints the median wall time of `solve_direct` on the free slice and on the
obstacle slice (target: obstacle slice under 0.3 s at 40 nodes), the same with
BLAS threads left alone, and the error in J against the number of nodes on the
obstacle slice (against the finest N), saved as
``benchmarks/direct_convergence.png``.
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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--no-figure", action="store_true")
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
