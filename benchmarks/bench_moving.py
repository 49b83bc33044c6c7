"""Fuzzing slices with moving discs: random slices, 1-3 discs each at speeds up to 1.

The cases (``moving_slices(n, seed)``, reproducible): ends as in
`random_slices` (``x1`` of the start in [0, 3], of the end in [6, 10],
``x2`` inside the corridor, speeds in [0, 1.5] within 30 degrees of the
sweep), ``w`` in (0.05, 0.95), a corridor of the four kinds of
`random_slices`, a start time ``t0`` in [0, 5], and 1-3 discs, each moving
at a speed uniform in [0, 1] in a uniform direction, of one kind:

* ``meet``: radius 0.05-0.25, placed to be near the free extremal's position
  at a random time of it (within 0.15), so that most slices have contacts;
* ``tiny``: radius 0.001-0.01, placed the same way;
* ``large``: radius 0.5-1.5, meeting the free extremal with its edge;
* ``crossing``: radius 0.05-0.25, moving across the sweep (within 30 degrees
  of the normal) and crossing the free extremal's path at a random time.

Ends inside a disc at their time are refused by `SliceProblem` (the start at
``t0``) and redrawn: every case is a valid problem. Each case is solved by
`solve_indirect` (a CPU-time budget of ``--budget`` s) and by a cold
`solve_direct` (``nlp='auto'``), and every success of either is checked here,
independently of the package's verdict: the end states, and on 20001 times
the distance to every disc where this benchmark places it at that absolute
time (``x + vx (t0 + t)``, from the `Circle`'s own fields), each disc's
closest sample then refined by a bounded scalar minimisation between its two
neighbours, and the corridor. A success that penetrates a disc or leaves the
corridor by more than 1e-6 is a "wrong success". A raised exception is
caught and counted (it is a finding, not a crash).

Run::

    python benchmarks/bench_moving.py [--n 200] [--seed 0] [--budget 8]
"""

import argparse
import math
import os
import sys
import time
import traceback
import warnings

import numpy as np
from scipy.optimize import minimize_scalar

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from pontryagin_cov import Circle, SliceProblem, free_extremal  # noqa: E402

from random_slices import CORRIDORS, _corridor, _inside  # noqa: E402

DISC_KINDS = ("meet", "tiny", "large", "crossing")
TOL = 1e-6


def _ends(rng, corridor_kind):
    y0 = rng.uniform(-1.0, 1.0)
    corridor = _corridor(rng, corridor_kind, y0)
    ends = []
    for x_lo, x_hi in ((0.0, 3.0), (6.0, 10.0)):
        y = y0 + rng.uniform(-0.1, 0.1)
        while not _inside(corridor, y, 0.02):
            y = y0 + rng.uniform(-0.1, 0.1)
        speed, ang = rng.uniform(0.0, 1.5), rng.uniform(-math.pi / 6, math.pi / 6)
        ends.append([rng.uniform(x_lo, x_hi), y, speed * math.cos(ang), speed * math.sin(ang)])
    return ends[0], ends[1], corridor


def _disc(rng, kind, ext, t0):
    """A disc of ``kind`` placed against the free extremal ``ext`` of the slice."""
    tc = rng.uniform(0.1, 0.9) * ext.tf
    at = ext(np.array([tc]))[:, 0]
    speed = rng.uniform(0.0, 1.0)
    if kind == "crossing":  # across the path's direction at tc, either way
        heading = math.atan2(at[3], at[2]) + math.pi / 2 + rng.uniform(-math.pi / 6, math.pi / 6)
        heading += math.pi if rng.random() < 0.5 else 0.0
    else:
        heading = rng.uniform(0.0, 2.0 * math.pi)
    v = (speed * math.cos(heading), speed * math.sin(heading))
    r = {"meet": (0.05, 0.25), "tiny": (0.001, 0.01), "large": (0.5, 1.5),
         "crossing": (0.05, 0.25)}[kind]
    r = rng.uniform(*r)
    if kind == "large":  # its edge on the path at tc, the centre off to a side
        side = 1.0 if rng.random() < 0.5 else -1.0
        meet = at[:2] + side * np.array([0.0, r + rng.uniform(-0.15, 0.05)])
    elif kind == "crossing":
        meet = at[:2] + rng.uniform(-0.05, 0.05, size=2)
    else:
        meet = at[:2] + rng.uniform(-0.15, 0.15, size=2)
    # where it is at the slice's time tc, i.e. the absolute time t0 + tc
    return Circle(meet[0] - v[0] * (t0 + tc), meet[1] - v[1] * (t0 + tc), r, velocity=v)


def moving_slices(n, seed=0):
    """``n`` cases ``(label, SliceProblem)``, reproducible from ``seed``; the number of
    redraws (ends inside a disc, refused by the problem) is returned too."""
    rng = np.random.default_rng(seed)
    cases, redraws = [], 0
    while len(cases) < n:
        ck = CORRIDORS[int(rng.integers(len(CORRIDORS)))]
        x0, xf, corridor = _ends(rng, ck)
        w, t0 = rng.uniform(0.05, 0.95), rng.uniform(0.0, 5.0)
        ext = free_extremal(SliceProblem(x0, xf, w, corridor=corridor))
        kinds = [DISC_KINDS[int(rng.integers(len(DISC_KINDS)))]
                 for _ in range(int(rng.integers(1, 4)))]
        discs = [_disc(rng, k, ext, t0) for k in kinds]
        try:
            p = SliceProblem(x0, xf, w, corridor=corridor, obstacles=discs, t0=t0)
        except ValueError:
            redraws += 1
            continue
        speeds = ", ".join(f"{math.hypot(*d.velocity):.2f}" for d in discs)
        cases.append((f"{len(cases)}: {ck}, {len(discs)} discs ({', '.join(kinds)}; "
                      f"speeds {speeds})", p))
    return cases, redraws


def penetration(problem, sol, tf, n=20001):
    """Deepest penetration of any disc (>0: inside) and of the corridor, independently:
    each disc where it is at each sample's absolute time, its closest sample refined."""
    t = np.linspace(0.0, tf, n)
    y = np.asarray(sol(t), dtype=float)
    worst = 0.0
    for d in problem.obstacles:
        def dist(s, d=d):
            p = np.asarray(sol(np.atleast_1d(s)), dtype=float)[:2, 0]
            tau = problem.t0 + s
            return math.hypot(p[0] - (d.x + d.velocity[0] * tau), p[1] - (d.y + d.velocity[1] * tau))

        tau = problem.t0 + t
        gaps = np.hypot(y[0] - (d.x + d.velocity[0] * tau), y[1] - (d.y + d.velocity[1] * tau))
        k = int(np.argmin(gaps))
        lo, hi = t[max(k - 1, 0)], t[min(k + 1, n - 1)]
        best = gaps[k]
        if hi > lo:
            best = min(best, minimize_scalar(dist, bounds=(lo, hi), method="bounded",
                                             options={"xatol": 1e-12}).fun)
        worst = max(worst, d.r - best)
    lo, hi = problem.corridor if problem.corridor is not None else (None, None)
    if lo is not None:
        worst = max(worst, float(np.max(lo - y[1])))
    if hi is not None:
        worst = max(worst, float(np.max(y[1] - hi)))
    ends = max(float(np.max(np.abs(y[:4, 0] - problem.x0))),
               float(np.max(np.abs(y[:4, -1] - problem.xf))))
    return worst, ends


def verdict(problem, res, sol, tf):
    """``{'kind', ...}`` of one solve: success (checked here), wrong success, walled off,
    failed."""
    if not res.success:
        kind = "walled off" if res.status == 6 else "failed"
        return {"kind": kind, "status": int(res.status), "message": str(res.message)}
    depth, ends = penetration(problem, sol, tf)
    ok = tf > 0 and depth <= TOL and ends <= TOL
    return {"kind": "success" if ok else "wrong success", "depth": depth, "ends": ends,
            "method": res.method, "touches": sum(a.kind == "touch" for a in res.get("arcs", []))}


def solve_case(p, budget):
    from pontryagin_cov import solve_direct, solve_indirect

    out = {}
    for name, solve in (("indirect", lambda: solve_indirect(p, time_budget=budget)),
                        ("direct", lambda: solve_direct(p, nlp="auto"))):
        t0 = time.process_time()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = solve()
            out[name] = verdict(p, res, res.sol, float(res.tf))
        except Exception as exc:  # counted, with its traceback
            out[name] = {"kind": "exception", "message": f"{type(exc).__name__}: {exc}",
                         "traceback": traceback.format_exc()}
        out[name]["time"] = time.process_time() - t0
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", type=float, default=8.0,
                    help="CPU seconds of each indirect solve (its time_budget)")
    args = ap.parse_args()
    cases, redraws = moving_slices(args.n, args.seed)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {len(cases)} cases "
          f"(seed {args.seed}; {redraws} redrawn: an end inside a disc), indirect budget "
          f"{args.budget:g} s of CPU time")
    wall = time.perf_counter()
    results = [(label, solve_case(p, args.budget)) for label, p in cases]
    wall = time.perf_counter() - wall
    for name in ("indirect", "direct"):
        kinds = {}
        for _, out in results:
            kinds[out[name]["kind"]] = kinds.get(out[name]["kind"], 0) + 1
        times = np.array([out[name]["time"] for _, out in results])
        touched = sum(out[name].get("touches", 0) > 0 for _, out in results)
        depths = [out[name]["depth"] for _, out in results if out[name]["kind"] == "success"]
        print(f"{name}: " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items()))
              + (f"; successes with a touch point {touched}" if name == "indirect" else "")
              + f"; deepest penetration of a success {max(depths, default=0.0):.1e}"
              + f"; CPU per case median {1e3 * np.median(times):.0f} ms, max {times.max():.2f} s")
    both = sum(out["indirect"]["kind"] == out["direct"]["kind"] == "success" for _, out in results)
    print(f"both succeeded: {both}; wall {wall:.0f} s")
    for label, out in results:
        for name in ("indirect", "direct"):
            o = out[name]
            if o["kind"] in ("wrong success", "exception"):
                print(f"  !! {name} {o['kind']}: {label}: {o.get('message', o)}")
                if "traceback" in o:
                    print(o["traceback"])
            elif o["kind"] == "failed":
                print(f"  {name} failed: {label}: {o['message'][:150]}")


if __name__ == "__main__":
    main()
