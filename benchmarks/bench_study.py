"""Study throughput: serial, a local process pool and a Dask LocalCluster; the scheduler's
overhead per task; the derivation once per worker against once per task.

    python benchmarks/bench_study.py > benchmarks/bench_study.txt

The study: `study w` at w = 0.3 and 0.7 with 4 seeds (8 plans of the
report's 10 x 10 field, 7 discs, r = 0.125, 40 sweeps each, default mode
'complete', every slice cross-checked warm: the CLI's defaults), in a fresh
output folder each time. Throughput counts plans and sweeps (slices) per
second of wall time, start-up of the pool or cluster included and, apart,
the runs alone. The overhead per task is measured twice: by 200 tasks that do
nothing, and on the study itself as (wall time x workers - the sum of the
runs' own wall times) / runs. Requires the dask extra.
"""

import concurrent.futures
import os
import shutil
import sys
import tempfile
import time

import numpy as np

from pontryagin_cov.studies import executors, worker
from pontryagin_cov.studies.runner import run_study
from pontryagin_cov.studies.spec import study_spec

SPEC = study_spec("w", values=(0.3, 0.7), seeds=4)
WORKERS = 2


def _same(a, b):
    """Two rows equal but for their timing columns, NaN equal to NaN."""
    keys = [k for k in a if k not in worker.TIMING_COLUMNS]
    return all(a[k] == b[k] or (a[k] != a[k] and b[k] != b[k]) for k in keys)


def nothing(i):
    return i


def fresh_derivation(spec, key):
    """A task that derives the conditions itself (what a worker without cached state does)."""
    from pontryagin_cov.ocp.conditions import necessary_conditions

    necessary_conditions.cache_clear()  # a new derivation: new lambdified functions too
    return worker.run_plan(spec, key)


def study(label, **kw):
    out = tempfile.mkdtemp(prefix="bench-study-")
    t0 = time.perf_counter()
    res = run_study(SPEC, out, figure=False, force=True, **kw)
    wall = time.perf_counter() - t0
    shutil.rmtree(out, ignore_errors=True)
    runs = sum(r["wall_time"] for r in res.runs)
    slices = sum(r["n_slices"] for r in res.runs)
    workers = 1 if res.executor == "serial" else WORKERS
    overhead = (wall * workers - runs) / len(res.runs)
    print(f"{label:<34} {wall:7.2f} s  {len(res.runs) / wall:6.3f} plans/s  "
          f"{slices / wall:6.2f} slices/s   runs' own time {runs:6.2f} s   "
          f"(wall x workers - runs) / run {overhead * 1e3:7.1f} ms   derived in a task: "
          f"{sum(r['derived'] for r in res.runs)}")
    return res, wall


def noop_overhead(label, executor, n=200):
    executor.submit(nothing, -1).result()
    t0 = time.perf_counter()
    futures = [executor.submit(nothing, i) for i in range(n)]
    assert [f.result() for f in futures] == list(range(n))
    per = (time.perf_counter() - t0) / n
    print(f"{label:<34} {per * 1e3:7.3f} ms per task (200 tasks that do nothing)")
    return per


def main():
    import dask
    import distributed

    print(f"python {sys.version.split()[0]}, dask {dask.__version__}, {os.cpu_count()} cores; "
          f"load average at start {os.getloadavg()[0]:.2f}")
    print(f"study: {len(SPEC.runs())} plans ('w' at {SPEC.values}, {SPEC.seeds} seeds, "
          f"cross-check {SPEC.cross_check}), {WORKERS} workers where parallel\n")
    print("throughput (wall time of run_study, start-up of the pool or cluster included)")
    serial, t_serial = study("serial (this process)", workers=1)
    pool, t_pool = study(f"process pool, {WORKERS} workers", workers=WORKERS)
    t0 = time.perf_counter()
    with distributed.LocalCluster(n_workers=WORKERS, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        up = time.perf_counter() - t0
        dsk, t_dask = study(f"dask LocalCluster, {WORKERS} workers", client=client)
        print(f"  (the cluster itself started in {up:.2f} s, before run_study)")
        print("\nscheduler overhead")
        per_dask = noop_overhead("dask (client.get_executor)", client.get_executor(pure=False))
    with concurrent.futures.ProcessPoolExecutor(WORKERS) as pool_exec:
        per_pool = noop_overhead("process pool", pool_exec)
    per_serial = noop_overhead("serial", executors.SerialExecutor())
    plan_time = float(np.median([r["wall_time"] for r in serial.runs]))
    print(f"median plan (serial) {plan_time:.3f} s: the overhead per task is "
          f"{per_pool / plan_time:.2%} of it on the pool, {per_dask / plan_time:.2%} on Dask")
    same = all(_same(a, b) for res in (pool, dsk) for a, b in zip(serial.runs, res.runs))
    print(f"rows identical to the serial ones (timing columns aside): {same}")
    print(f"speed-up over serial: pool {t_serial / t_pool:.2f}, dask {t_serial / t_dask:.2f}")

    print("\nthe derivation: once per worker (initializer, cached module state) or once per task")
    t0 = time.perf_counter()
    info = worker.init_worker(quiet=False)
    print(f"init_worker in this process: {time.perf_counter() - t0:.2f} s "
          f"(derived here: {info['derived']})")
    from pontryagin_cov.ocp.conditions import necessary_conditions

    necessary_conditions.cache_clear()
    t0 = time.perf_counter()
    worker._warm()
    print(f"a cold derivation (SymPy + lambdify + one warm-up slice): "
          f"{time.perf_counter() - t0:.2f} s")
    keys = SPEC.runs()
    for label, fn, init in (("initializer, then cached", worker.run_plan, worker.init_worker),
                            ("no initializer, cached", worker.run_plan, None),
                            ("derived in every task", fresh_derivation, None)):
        # forked workers would inherit this process's derivation: none to inherit
        necessary_conditions.cache_clear()
        with concurrent.futures.ProcessPoolExecutor(WORKERS, initializer=init) as ex:
            t0 = time.perf_counter()
            rows = list(ex.map(fn, [SPEC] * len(keys), keys))
            wall = time.perf_counter() - t0
        print(f"pool, {label:<26} {wall:7.2f} s for {len(rows)} plans; tasks that derived: "
              f"{sum(r['derived'] for r in rows)} (workers {len({r['worker'] for r in rows})}); "
              f"median task {np.median([r['wall_time'] for r in rows]):.3f} s")


if __name__ == "__main__":
    main()
