"""The phases of the default job under the API before the warm cross-check.

Runs against any installed version of the package (the cross-check is
``cross_check=True``, which was the independent direct solve then), so that
the same phases can be timed before and after a change in one run of the
machine. Used for the "before" column of `bench_startup.txt`:

    python -m venv /tmp/venv-old && /tmp/venv-old/bin/pip install <old checkout>
    /tmp/venv-old/bin/python benchmarks/bench_startup_before.py
"""

import os
import subprocess
import sys
import tempfile
import time
import warnings


def main():
    exe = sys.executable
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for label, args in (("import pontryagin_cov", [exe, "-c", "import pontryagin_cov"]),
                        ("pontryagin-cov --help", [exe, "-m", "pontryagin_cov.cli", "--help"])):
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run(args, check=True, capture_output=True)
            best = min(best, time.perf_counter() - t0)
        print(f"{label} (fresh interpreter): {best:.3f} s")
    t0 = time.perf_counter()
    from pontryagin_cov.conditions import necessary_conditions
    necessary_conditions()
    print(f"import + derivation, cold: {time.perf_counter() - t0:.3f} s")
    from pontryagin_cov.field import Field, random_obstacles
    from pontryagin_cov.planner import plan_coverage

    field = Field.rectangle(10.0, 10.0)
    obstacles = random_obstacles(10, seed=0, field=field)
    for cc in (False, True):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            plan = plan_coverage(field, 0.125, 0.5, obstacles=obstacles, cross_check=cc)
        print(f"plan, cross_check={cc}: {time.perf_counter() - t0:.3f} s wall")
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        plan.plot(d)
        t1 = time.perf_counter()
        plan.plot(d)
        print(f"four figures: first {t1 - t0:.3f} s, again {time.perf_counter() - t1:.3f} s")


if __name__ == "__main__":
    main()
