"""The default main job, phase by phase, as a new user runs it.

``pontryagin-cov plan --out DIR`` on the report's Case 2 (10 x 10 field,
r = 0.125, 40 sweeps, 10 discs, seed 0). Measured, each in one process:

* ``import pontryagin_cov`` and ``pontryagin-cov --help`` (fresh interpreters);
* the SymPy derivation, cold (SymPy + lambdify) and warm (cached);
* the report's plan (``mode='report'``) without cross-check, with the warm
  cross-check (the default) and with the cold one, and the cross-check's cost
  per slice in each mode; the default complete-mode plan with the warm check;
* the cold cross-check with BLAS left multi-threaded (``blas_threads=None``:
  what a machine without thread limiting ran before threadpoolctl became a
  core dependency);
* metrics (shapely) and the four figures;
* the whole CLI command, in a fresh interpreter.

Run::

    python benchmarks/bench_startup.py [--no-threads-study]

The machine is shared: compare the ratios within one run; the load average
is printed first.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings


def fresh(args, repeat=3):
    """Best wall time of a command in a fresh interpreter."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def plan(cross_check, mode="report", **kw):
    from pontryagin_cov.coverage.field import Field, random_obstacles
    from pontryagin_cov.coverage.planner import plan_coverage

    field = Field.rectangle(10.0, 10.0)
    obstacles = random_obstacles(field, 10, seed=0)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        p = plan_coverage(field, 0.125, obstacles, w=0.5, cross_check=cross_check, mode=mode,
                          **kw)
    return time.perf_counter() - t0, p


def check_times(p):
    """Per-slice wall time of the counterpart solves (the cross-check's cost)."""
    return [r.counterpart.solve_time for r in p.slices if r.get("counterpart") is not None]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-threads-study", action="store_true",
                    help="skip the cold cross-check with multi-threaded BLAS (slow)")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    exe = sys.executable
    print(f"import pontryagin_cov (fresh interpreter): {fresh([exe, '-c', 'import pontryagin_cov']):.3f} s")
    print(f"pontryagin-cov --help (fresh interpreter): "
          f"{fresh([exe, '-m', 'pontryagin_cov.cli', '--help']):.3f} s")

    from pontryagin_cov.ocp.conditions import necessary_conditions

    t0 = time.perf_counter()
    necessary_conditions()
    t1 = time.perf_counter()
    necessary_conditions()
    t2 = time.perf_counter()
    print(f"derivation: cold {t1 - t0:.3f} s, warm {1e6 * (t2 - t1):.1f} us")

    plan(None)  # lambdify and first-call costs out of the comparison
    rows = {}
    for mode in (None, "warm", "cold"):
        wall, p = plan(mode)
        rows[mode] = (wall, p)
        tot = p.metrics.totals()
        line = (f"plan, cross-check {str(mode):<4}: {wall:6.3f} s wall; {p.n_solved}/40 solved; "
                f"time {tot['time']:.6f}, cost {tot['cost']:.6f}, coverage {tot['coverage_fraction']:.6f}")
        if mode:
            ct = check_times(p)
            line += (f"; check per slice median {1e3 * statistics.median(ct):.1f} ms, "
                     f"max {1e3 * max(ct):.1f} ms, total {sum(ct):.3f} s; "
                     f"{len(p.cross_check_disagree)} disagree")
        print(line)
    for mode in ("complete",):
        wall, p = plan("warm", mode=mode)
        tot = p.metrics.totals()
        print(f"plan, mode {mode}, cross-check warm: {wall:6.3f} s wall; {p.n_solved}/40 solved; "
              f"time {tot['time']:.6f}, coverage {tot['coverage_fraction']:.6f}")
    base = rows[None][0]
    print(f"  ratios to no cross-check: warm {rows['warm'][0] / base:.2f}, cold {rows['cold'][0] / base:.2f}")
    if not args.no_threads_study:
        from pontryagin_cov.coverage.field import Field, random_obstacles
        from pontryagin_cov.coverage.sweeps import make_slices
        from pontryagin_cov.ocp.crosscheck import solve_slice

        field = Field.rectangle(10.0, 10.0)
        slices, _ = make_slices(field, 0.125, random_obstacles(field, 10, seed=0), w=0.5)
        for threads in (1, None):
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                for sl in slices:
                    solve_slice(sl.problem, cross_check="cold",
                                direct_options={"blas_threads": threads})
            print(f"40 slices, cold cross-check, blas_threads={threads}: "
                  f"{time.perf_counter() - t0:.3f} s")

    p = rows["warm"][1]
    from pontryagin_cov.coverage.metrics import coverage_metrics

    t0 = time.perf_counter()
    coverage_metrics(p.field, p.radius, p.paths(), p.obstacles)
    print(f"metrics (shapely): {time.perf_counter() - t0:.3f} s")
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        p.plot(d)
        t1 = time.perf_counter()
        p.plot(d)
        t2 = time.perf_counter()
        print(f"four figures: first {t1 - t0:.3f} s (matplotlib import included), "
              f"again {t2 - t1:.3f} s")
        out = os.path.join(d, "cli")
        t0 = time.perf_counter()
        subprocess.run([exe, "-m", "pontryagin_cov.cli", "plan", "--out", out], check=True,
                       capture_output=True)
        print(f"pontryagin-cov plan --out DIR (fresh interpreter, warm cross-check): "
              f"{time.perf_counter() - t0:.3f} s")


if __name__ == "__main__":
    main()
