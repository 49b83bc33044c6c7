"""The tail of the slice solver: 300 random slices, each with a time cap.

Cases come from `random_slices.random_slices` (its docstring states the
distribution). Each is solved by `solve_indirect` in a worker process; a case
that has not answered within ``--cap`` seconds is stopped and counted as
"no answer". Times are the worker's CPU time by default (``--clock cpu``:
the machine is shared, and CPU time does not count the other jobs' share of
it); ``--clock wall`` times and caps by the wall clock. Every success is checked independently of the solver's own
verdict: the end states, a dense grid of 20001 points against every
constraint (violation at most 1e-6), and ``max |H|`` at most 1e-4.

Each worker process first derives what a plan derives once: the necessary
conditions and the boundary-arc equations (its time is printed, and counted
in no case).

Reported: the counts (verified successes, walled off with status 6, other
failures, wrong successes, no answer), the time distribution (median, 90 %,
98 %, max), the share answered within 2 s, the longest failure and success message (in characters) and the most
attempts (``result.attempts``) of a case, and the slowest cases.

Run::

    python benchmarks/bench_tail.py [--n 300] [--seed 0] [--cap 10] [--cases tail|hard]

``--cases hard`` draws `random_slices.hard_slices` instead (ends anywhere in
the box, velocities in any direction); the direct solver's benchmark is
``--cases hard --n 400``. ``--json F`` writes each case's outcome to ``F``
(``compare_tail.py`` compares two such files case by case).
"""

import argparse
import multiprocessing as mp
import os
import signal
import time
import warnings

import numpy as np


class _OverCap(Exception):
    pass


def _over_cap(signum, frame):
    raise _OverCap


def _worker(conn, clock, cap):
    from random_slices import random_slices  # noqa: F401  (same sys.path as the parent)

    from pontryagin_cov import necessary_conditions, solve_indirect
    from pontryagin_cov.ocp.boundary import boundary_arc_equations

    warnings.simplefilter("ignore")
    now = time.process_time if clock == "cpu" else time.perf_counter
    # The derivations, once per process as in a plan: the necessary conditions
    # and the boundary-arc equations of both constraint kinds (these are lazy,
    # and 2.3 s of SymPy fell into the first case that tried a curved boundary arc).
    t0 = now()
    necessary_conditions()
    for kind in ("circle", "halfplane"):
        boundary_arc_equations(kind)
    derivation = now() - t0
    signal.signal(signal.SIGPROF, _over_cap)
    while True:
        item = conn.recv()
        if item is None:
            return
        k, p = item
        t0 = now()
        if clock == "cpu" and k >= 0:  # the CPU-time cap: SIGPROF after `cap` CPU seconds
            signal.setitimer(signal.ITIMER_PROF, cap)
        try:
            res = solve_indirect(p)
            signal.setitimer(signal.ITIMER_PROF, 0)
            out = _verdict(p, res)
        except _OverCap:
            out = {"kind": "no answer", "time": float(cap)}
        except Exception as exc:  # a raised exception is a finding, not a crash
            out = {"kind": "exception", "message": f"{type(exc).__name__}: {exc}"}
        finally:
            signal.setitimer(signal.ITIMER_PROF, 0)
        out["time"] = min(now() - t0, cap) if out["kind"] == "no answer" else now() - t0
        out["derivation"] = derivation
        conn.send((k, out))


def _verdict(p, res):
    if not res.success:
        kind = "walled off" if res.status == 6 else "failed"
        return {"kind": kind, "status": int(res.status), "message": str(res.message),
                "attempts": len(res.get("attempts", ()))}
    t = np.linspace(0.0, res.tf, 20001)
    y = np.asarray(res.sol(t))
    ends = max(np.max(np.abs(y[:4, 0] - p.x0)), np.max(np.abs(y[:4, -1] - p.xf)))
    viol = p.violation(y[0], y[1])
    ok = res.tf > 0 and ends < 1e-6 and viol <= 1e-6 and res.max_hamiltonian <= 1e-4
    return {"kind": "success" if ok else "wrong success", "cost": float(res.cost),
            "violation": float(viol), "ends": float(ends), "method": res.method,
            "message": str(res.message), "attempts": len(res.get("attempts", ()))}


def run(cases, cap, clock="cpu"):
    """Each case in a worker: ``{k: outcome}``. With ``clock='cpu'`` the cap is on the
    worker's CPU time (robust to a loaded machine), with a wall-clock guard of 5x."""
    ctx = mp.get_context("spawn")
    results, derivations = {}, []
    parent = worker = None
    wall_cap = cap if clock == "wall" else 5.0 * cap + 5.0
    for k, (label, p) in enumerate(cases):
        if worker is None:
            parent, child = ctx.Pipe()
            worker = ctx.Process(target=_worker, args=(child, clock, cap), daemon=True)
            worker.start()
            parent.send((-1, cases[0][1]))  # warm-up: the derivation is not a case's time
            derivations.append(parent.recv()[1]["derivation"])
        parent.send((k, p))
        if parent.poll(wall_cap):
            _, out = parent.recv()
        else:
            worker.kill()
            worker.join()
            worker = None
            out = {"kind": "no answer", "time": float(cap)}
        out["label"] = label
        results[k] = out
    if worker is not None:
        parent.send(None)
        worker.join()
    return results, derivations


def _print_messages(results):
    """The longest message of the failures and of the successes (a message is one
    sentence, its stages' log is ``result.attempts``), and the most attempts."""
    for what, kinds in (("failure", ("failed", "walled off")), ("success", ("success",))):
        outs = [(len(o.get("message", "")), k) for k, o in results.items() if o["kind"] in kinds]
        if outs:
            n, k = max(outs)
            print(f"longest {what} message: {n} characters (case {k}: "
                  f"{results[k]['message'][:120]!r}{'...' if n > 120 else ''})")
    most = max(results.values(), key=lambda o: o.get("attempts", 0))
    print(f"most attempts of a case: {most.get('attempts', 0)} ({most['label']})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cap", type=float, default=10.0, help="seconds per case (default 10)")
    ap.add_argument("--slowest", type=int, default=10)
    ap.add_argument("--cases", choices=("tail", "hard"), default="tail",
                    help="random_slices (the tail, default) or hard_slices (ends anywhere)")
    ap.add_argument("--json", help="write each case's outcome (kind, time, J) to this file")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="time and cap each case by its CPU time (default) or wall time")
    args = ap.parse_args()
    from random_slices import CASES

    cases = CASES[args.cases](args.n, args.seed)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
          f"{len(cases)} {args.cases} cases, seed {args.seed}, cap {args.cap:g} s of {args.clock} time")
    t0 = time.perf_counter()
    results, derivations = run(cases, args.cap, args.clock)
    wall = time.perf_counter() - t0
    print(f"derivation per worker process (not counted in any case): "
          f"{', '.join(f'{d:.2f} s' for d in derivations)}")
    kinds = {}
    for out in results.values():
        kinds[out["kind"]] = kinds.get(out["kind"], 0) + 1
    times = np.array([out["time"] for out in results.values()])
    answered = [o for o in results.values() if o["kind"] in ("success", "walled off")]
    fast = sum(o["time"] <= 2.0 for o in answered)
    print("counts: " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
    print(f"answered (verified success or status 6) within 2 s: {fast} of {len(cases)} "
          f"({100.0 * fast / len(cases):.1f} %)")
    print(f"time per case: median {1e3 * np.median(times):.1f} ms, 90 % {np.percentile(times, 90):.3f} s, "
          f"98 % {np.percentile(times, 98):.3f} s, max {times.max():.3f} s; over 10 s: "
          f"{int(np.sum(times >= 10.0))}; wall {wall:.1f} s")
    _print_messages(results)
    print("slowest:")
    for k in np.argsort(-times)[:args.slowest]:
        o = results[int(k)]
        print(f"  {o['time']:7.3f} s  {o['kind']:<13} {o['label']}"
              + (f"  [{o.get('message', '')[:90]}]" if o["kind"] != "success" else ""))
    if args.json:
        import json

        with open(args.json, "w") as fh:
            json.dump({str(k): {key: o.get(key) for key in ("kind", "time", "cost", "label")}
                       for k, o in results.items()}, fh, indent=0)
    bad = [o for o in results.values() if o["kind"] in ("wrong success", "exception")]
    for o in bad:
        print(f"  !! {o['kind']}: {o['label']}: {o}")


if __name__ == "__main__":
    main()
