"""Benchmark of the default coverage plan (the report's Case 2).

The plan: 10 x 10 field, r = 0.125 (40 sweeps), w = 0.5, 10 random obstacles
(seed 0), speed 1 at both ends, indirect method. Measured:

* wall time of `plan_coverage` without cross-check (best of ``--repeat``), and
  per slice (median and max);
* the gain of warm starts (``warm_start=False`` / ``'auto'`` / ``True``);
* wall time with the cross-check (direct LGL + indirect), where available;
* optionally, the same 40 slices by CasADi/IPOPT trapezoidal collocation (the
  optional ``bench`` extra: ``pip install casadi``), and the ratio.

Run::

    python benchmarks/bench_plan.py [--repeat 3] [--no-casadi] [--no-cross-check]
"""

import argparse
import logging
import statistics
import sys
import time
import warnings

import numpy as np

from pontryagin_cov.ocp.conditions import necessary_conditions
from pontryagin_cov.coverage.field import Field, random_obstacles
from pontryagin_cov.exceptions import PontryaginCovWarning
from pontryagin_cov import make_slices, plan_coverage


def default_case(seed=0):
    return Field.rectangle(10.0, 10.0), 0.125, random_obstacles(Field.rectangle(10.0, 10.0), 10, seed=seed)


def time_plan(repeat, **kw):
    field, r, obs = default_case()
    best, plan = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PontryaginCovWarning)
            p = plan_coverage(field, r, obs, w=0.5, **kw)
        dt = time.perf_counter() - t0
        if dt < best:
            best, plan = dt, p
    return best, plan


def casadi_slice(problem, n_intervals=100, tf_guess=10.0):
    """One slice by trapezoidal collocation in CasADi/IPOPT; returns (tf, cost, ok)."""
    import casadi as ca

    N = n_intervals
    opti = ca.Opti()
    X = opti.variable(4, N + 1)
    U = opti.variable(2, N + 1)
    tf = opti.variable()
    h = tf / N
    w = problem.w
    L = (1 - w) * ca.sum1(U**2)
    opti.minimize(w * tf + h * (ca.sum2(L) - 0.5 * (L[0] + L[N])))
    f = ca.vertcat(X[2, :], X[3, :], U[0, :], U[1, :])
    opti.subject_to(X[:, 1:] == X[:, :-1] + 0.5 * h * (f[:, 1:] + f[:, :-1]))
    opti.subject_to(X[:, 0] == problem.x0)
    opti.subject_to(X[:, N] == problem.xf)
    opti.subject_to(opti.bounded(0.1, tf, 100.0))
    if problem.corridor is not None:
        opti.subject_to(opti.bounded(problem.corridor[0], X[1, :], problem.corridor[1]))
    for ob in problem.obstacles:
        opti.subject_to((X[0, :] - ob.x) ** 2 + (X[1, :] - ob.y) ** 2 >= ob.r**2)
    # The original experiment's guess: tf = 10, straight line, speed 1.
    s = np.linspace(0, 1, N + 1)
    opti.set_initial(tf, tf_guess)
    opti.set_initial(X[0, :], problem.x0[0] + s * (problem.xf[0] - problem.x0[0]))
    opti.set_initial(X[1, :], problem.x0[1] + s * (problem.xf[1] - problem.x0[1]))
    opti.set_initial(X[2, :], 1.0)
    opti.set_initial(X[3, :], 0.0)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    try:
        sol = opti.solve()
        return float(sol.value(tf)), float(sol.value(opti.f)), True
    except RuntimeError:
        return float(opti.debug.value(tf)), float(opti.debug.value(opti.f)), False


def time_casadi(n_intervals):
    try:
        import casadi  # noqa: F401
    except ImportError:
        return None
    field, r, obs = default_case()
    slices, _ = make_slices(field, r, obs, w=0.5)
    out = []
    t0 = time.perf_counter()
    for sl in slices:
        if sl.problem is None:
            out.append(None)
            continue
        out.append(casadi_slice(sl.problem, n_intervals))
    return time.perf_counter() - t0, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-casadi", action="store_true")
    ap.add_argument("--no-cross-check", action="store_true")
    ap.add_argument("--casadi-intervals", type=int, default=100)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)

    t0 = time.perf_counter()
    necessary_conditions()
    print(f"SymPy derivation (once per process): {time.perf_counter() - t0:.3f} s")

    wall, plan = time_plan(args.repeat, cross_check=False)
    per = [r.solve_time for r in plan.slices if r.status != 6]
    m = plan.metrics
    print(f"default plan, no cross-check: {wall:.3f} s wall (best of {args.repeat}), "
          f"{plan.solve_time:.3f} s in the solver; {plan.n_solved}/{len(plan.slices)} solved, "
          f"{plan.n_failed} failed, {plan.n_infeasible} infeasible")
    print(f"  per slice: median {statistics.median(per) * 1e3:.1f} ms, "
          f"max {max(per) * 1e3:.1f} ms (slice {int(np.argmax(per))})")
    print(f"  totals: time {m.time:.6f}, energy {m.energy:.6f}, cost {m.cost:.6f}, "
          f"coverage {m.coverage_fraction:.6f}, overlap {m.overlap:.6f}")

    for ws in (None, "auto", "previous"):
        w_wall, w_plan = time_plan(args.repeat, cross_check=False, warm_start=ws)
        n_ws = sum(bool(r.get("warm_started")) for r in w_plan.slices)
        print(f"  warm_start={ws!s:<5}: {w_wall:.3f} s wall, {n_ws} slices warm-started, "
              f"{w_plan.n_solved} solved, total niter "
              f"{sum(int(r.get('niter', 0)) for r in w_plan.slices)}")

    if not args.no_cross_check:
        try:
            import pontryagin_cov.ocp.crosscheck  # noqa: F401
        except ImportError:
            print("cross-check: pontryagin_cov.ocp.crosscheck not available, skipped")
        else:
            c_wall, c_plan = time_plan(1, cross_check=True)
            print(f"default plan, cross-check on: {c_wall:.3f} s wall; "
                  f"{len(c_plan.cross_check_disagree)} disagreements "
                  f"{c_plan.cross_check_disagree}")

    if not args.no_casadi:
        res = time_casadi(args.casadi_intervals)
        if res is None:
            print("CasADi/IPOPT: casadi is not installed (optional: pip install casadi "
                  "or the 'bench' extra); skipped")
        else:
            c_time, out = res
            ok = sum(1 for o in out if o is not None and o[2])
            diffs = [abs(o[1] - s.cost) / s.cost for o, s in zip(out, plan.slices)
                     if o is not None and o[2] and s.success]
            print(f"CasADi/IPOPT trapezoidal collocation ({args.casadi_intervals} intervals), "
                  f"same {len(out)} slices: {c_time:.3f} s, {ok} converged; "
                  f"max |J_casadi - J_indirect| / J = {max(diffs):.2e}")
            print(f"  ratio CasADi / indirect plan: {c_time / wall:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
