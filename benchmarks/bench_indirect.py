"""Timings of the indirect slice solver (not a test: run it by hand).

    python benchmarks/bench_indirect.py [--repeat 50]

Prints the median solve time of the free slice and of the corridor-and-obstacle
slice (exact multi-arc), the cold derivation (SymPy + lambdify, in a fresh
process) and the warm (cached) call, and the 40 random obstacle slices of
tests/test_multiarc.py with their outcome counts.
"""

import argparse
import statistics
import subprocess
import sys
import time
import warnings

import numpy as np

from pontryagin_cov import Circle, SliceProblem, necessary_conditions, solve_indirect

FREE = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], 0.5, corridor=(0.125, 0.625))
OBSTACLE = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], 0.5, corridor=(0.125, 0.625),
                        obstacles=[Circle(5, 0.30, 0.15)])


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def random_slices(n=40, seed=2026):
    """The 40 reproducible slices of tests/test_multiarc.py (same draws, same order)."""
    rng = np.random.default_rng(seed)
    r, y = 0.125, 0.375
    out = []
    while len(out) < n:
        obs = []
        for _ in range(rng.integers(1, 3)):
            rad = max(np.sqrt(0.06 * rng.uniform()), 0.02)
            obs.append(Circle(rng.uniform(1, 9), y + rng.uniform(-2 * r, 2 * r), rad))
        if all(abs(c.y - y) < c.r for c in obs):
            out.append(SliceProblem([0, y, 1, 0], [10, y, 1, 0], 0.5,
                                    corridor=(y - 2 * r + 0.01, y + 2 * r), obstacles=obs))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()
    cold = subprocess.run(
        [sys.executable, "-c",
         "import time; from pontryagin_cov.ocp.conditions import NecessaryConditions as N; "
         "t = time.perf_counter(); N(); print(time.perf_counter() - t)"],
        capture_output=True, text=True, check=True)
    necessary_conditions()
    warm = median_time(necessary_conditions, 1000)
    solve_indirect(OBSTACLE)  # first call imports scipy.interpolate lazily
    free = median_time(lambda: solve_indirect(FREE), args.repeat)
    obst = median_time(lambda: solve_indirect(OBSTACLE), args.repeat)
    res = solve_indirect(OBSTACLE)
    print(f"derivation cold (SymPy + lambdify)   {float(cold.stdout):.3f} s")
    print(f"derivation warm (cached)             {warm * 1e6:.2f} us")
    print(f"free slice            median {free * 1e3:7.2f} ms  (niter {solve_indirect(FREE).niter})")
    print(f"obstacle slice exact  median {obst * 1e3:7.2f} ms  J = {res.cost:.12f}, "
          f"violation {res.max_violation:.1e}, nodes {res.n_nodes}")
    counts, times = {}, []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for p in random_slices():
            t = time.perf_counter()
            r = solve_indirect(p)
            times.append(time.perf_counter() - t)
            key = f"{r.method}/{'ok' if r.success else 'failed'}/seed={r.seed}"
            counts[key] = counts.get(key, 0) + 1
    print(f"40 random obstacle slices: {counts}; median {statistics.median(times) * 1e3:.1f} ms, "
          f"max {max(times) * 1e3:.1f} ms, total {sum(times):.2f} s")


if __name__ == "__main__":
    main()
