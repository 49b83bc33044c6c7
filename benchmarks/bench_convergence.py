"""Convergence of the direct LGL solver to the exact solution as N grows: J and the costate estimates.

Run from the repository root::

    python benchmarks/bench_convergence.py [--nodes 8 12 16 ...] [--nlp slsqp ipopt] [--no-figure]

Two slices, each solved exactly once (`solve_indirect`), then by
`solve_direct` for every node count ``N`` (``n_nodes``, all segments
together), with ``segments=1`` (one LGL interval) and ``segments='auto'``
(segments at the contacts), by each NLP solver given (IPOPT only if CasADi
imports):

(a) the obstacle slice: a touch point at ``tf / 2``, where ``lambda_2``
    jumps by the multiplier ``nu``;
(b) the corridor-edge slice of ``bench_direct.py``: a boundary arc
    ``x2 = 0.6`` on ``[3 ell, T - 3 ell]`` (Bryson-Denham on the x2 axis).

Both have closed forms: ``J``, ``tf``, the touch time or the arc's entry and
exit, and ``nu`` are measured against them. The costate estimates
``lam_nodes`` are measured against the indirect costates at the same phase
of the sweep: node ``t_k`` is compared with the exact solution at
``t_k tf_exact / tf_direct``, and with segments each segment against its own
arc (`exact_costates_at_nodes`: the end node of a segment gets the left
limit of the jump, the start of the next the right one). The error is the
largest over the four costates and all nodes, over ``max |lambda|`` of the
exact solution; a second column leaves out the two end nodes, where the LGL
covector mapping imposes no costate equation (derivations/03). Per row:
relative errors in J and tf, both costate errors, the error of the touch
time (a) or the larger of the entry and exit errors (b), in time units (s), the relative error
of ``nu``, and the solve time. The estimates of the contacts: with segments,
the breaks, and ``nu`` from ``constraint_multipliers`` (a) or the jump of
``lambda_2`` between the two nodes at the entry (b); on one interval, the
multiplier-weighted mean time of the keep-out rows and their sum (a), and
none for (b): that path comes near the edge (3e-5 below it at N = 40) but
never rides it at a node, and the corridor bounds' multipliers are not
returned. A rate is fitted in log-log over the points with N >= 16 (with
segments, those whose solve kept them) above a floor (1e-9 in J and the
contact times, 1e-7 in the costates and nu: about the NLP tolerance) where
the error falls by at least 1.5 from the first of them to the last;
otherwise the error is "flat" (the NLP's tolerance, not the
discretisation, sets it), "below" the floor, or "no fit" (fewer than three
points above it). Each prints the errors at both ends. The
figure, ``benchmarks/direct_convergence.png``, has the J error and the
costate error against N (this script is its only writer).
"""

import argparse
import pathlib
import time
import warnings

import numpy as np
from scipy.optimize import brentq

from pontryagin_cov.ocp.crosscheck import exact_costates_at_nodes
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.indirect import solve_indirect
from pontryagin_cov.ocp.problem import Circle, SliceProblem

HERE = pathlib.Path(__file__).resolve().parent
NODES = (8, 12, 16, 20, 24, 32, 40, 48, 64, 80)
FLOOR = {"J": 1e-9, "t1": 1e-9, "lam": 1e-7}
W = 0.5

OBSTACLE = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], w=W, corridor=(0.125, 0.625),
                        obstacles=[Circle(5, 0.30, 0.15)])
ARC = SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], W, corridor=(0.125, 0.6))
ELL = 0.6 - 0.375  # the edge's height above the sweep line


def _x1_axis(T):
    """Document 1's x1 axis, length 10, speed 1 at both ends: (cost, dcost/dT) of ``T``."""
    return W * T + (1 - W) * 12 * (10 - T) ** 2 / T**3, \
        W + (1 - W) * (-24 * (10 - T) / T**3 - 36 * (10 - T) ** 2 / T**4)


def closed_forms():
    """The closed forms of both slices (derivations/02 and the Bryson-Denham arc)."""
    h = 0.075  # the disc's top sticks h into the straight path
    # (a) the x2 axis is two rest-to-rest moves of height h in T / 2: 24 h^2 / (T / 2)^3
    dJa = lambda T: _x1_axis(T)[1] - (1 - W) * 3 * 24 * h**2 * 8 / T**4
    Ta = brentq(dJa, 3.0, 8.0, xtol=1e-15)
    a = {"J": _x1_axis(Ta)[0] + (1 - W) * 24 * h**2 / (Ta / 2) ** 3, "tf": Ta,
         "contacts": (Ta / 2,), "nu": 2 * 24 * (1 - W) * h / (Ta / 2) ** 3}
    # (b) Bryson-Denham on x2: entry at 3 ell, exit at T - 3 ell, J adds (1 - w) 8 / (9 ell)
    Tb = brentq(lambda T: _x1_axis(T)[1], 3.0, 8.0, xtol=1e-15)
    b = {"J": _x1_axis(Tb)[0] + (1 - W) * 8 / (9 * ELL), "tf": Tb,
         "contacts": (3 * ELL, Tb - 3 * ELL), "nu": 4 * (1 - W) / (9 * ELL**2)}
    return {"obstacle": a, "arc": b}


def contact_estimates(case, d):
    """The direct solution's contact times and ``nu`` (None: no estimate), see the module notes."""
    if d.n_segments > 1:
        times = tuple(d.breaks)
        if case == "obstacle":
            return times, d.constraint_multipliers["obstacle 0"]["total"]
        end = d.segment_nodes[0] - 1  # the entry: last node of segment 0, first of segment 1
        return times, float(d.lam_nodes[1, end] - d.lam_nodes[1, end + 1])
    if case == "obstacle":
        m = d.constraint_multipliers["obstacle 0"]
        return (float(np.sum(m["mu"] * m["t"]) / np.sum(m["mu"])),), m["total"]
    return (np.nan, np.nan), None  # the one-interval path nears the edge, never rides it


def measure(case, problem, exact, ref, n, segments, nlp):
    """One direct solve, measured: a dict of the row's numbers."""
    t0 = time.perf_counter()
    d = solve_direct(problem, n_nodes=n, segments=segments, nlp=nlp)
    seconds = time.perf_counter() - t0
    err = np.abs(d.lam_nodes - exact_costates_at_nodes(d, exact)) / np.abs(exact.lam).max()
    times, nu = contact_estimates(case, d)
    dt = (np.max(np.abs(np.subtract(times, ref["contacts"])))
          if len(times) == len(ref["contacts"]) else np.nan)
    return {"n": n, "K": d.n_segments, "ok": bool(d.success),
            "J": abs(d.cost - ref["J"]) / ref["J"], "tf": abs(d.tf - ref["tf"]) / ref["tf"],
            "lam": float(err.max()), "lam_in": float(err[:, 1:-1].max()), "t1": dt,
            "nu": np.nan if nu is None else abs(nu - ref["nu"]) / ref["nu"], "s": seconds}


def rate(ns, errs, floor):
    """The fitted exponent p of err ~ N^p over the points above ``floor``, or a word:
    'floor' (fewer than 3 above it), 'flat' (no fall by 1.5 from the first to the last)."""
    ns, errs = np.asarray(ns, float), np.asarray(errs, float)
    sel = np.isfinite(errs) & (errs > floor)
    if sel.sum() < 3:
        return "floor"
    if errs[sel][0] < 1.5 * errs[sel][-1]:
        return "flat"
    return float(np.polyfit(np.log(ns[sel]), np.log(errs[sel]), 1)[0])


def print_table(label, rows, segmented):
    print(f"\n{label}")
    print(f"{'N':>4s} {'K':>2s} {'ok':>2s} {'rel err J':>10s} {'rel err tf':>10s} "
          f"{'lam err':>9s} {'(inner)':>9s} {'contact t':>9s} {'rel nu':>9s} {'s':>7s}")

    def f(v):
        return f"{v:9.2e}" if np.isfinite(v) else f"{'-':>9s}"

    for r in rows:
        print(f"{r['n']:4d} {r['K']:2d} {str(r['ok'])[0]:>2s} {r['J']:10.2e} {r['tf']:10.2e} "
              f"{f(r['lam'])} {f(r['lam_in'])} {f(r['t1'])} {f(r['nu'])} {r['s']:7.3f}")
    # the fit: N >= 16, and with segments only the solves that kept them (K > 1)
    used = [r for r in rows if r["n"] >= 16 and (not segmented or r["K"] > 1)]
    ns = [r["n"] for r in used]
    if len(used) < len(rows) - sum(r["n"] < 16 for r in rows):
        print(f"  N = {', '.join(str(r['n']) for r in rows if r['n'] >= 16 and r not in used)}: "
              "fell back to one interval, left out of the fit")
    parts = []
    for key, name in (("J", "J"), ("lam", "lam"), ("lam_in", "lam inner"), ("t1", "contact t"),
                      ("nu", "nu")):
        errs = [r[key] for r in used]
        if not used or not np.all(np.isfinite(errs)):
            continue
        floor = FLOOR.get(key, FLOOR["lam"])
        p = rate(ns, errs, floor)
        span = f"{errs[0]:.1e} at N = {ns[0]}, {errs[-1]:.1e} at N = {ns[-1]}"
        if not isinstance(p, str):
            parts.append(f"{name} ~ N^{p:.2f} ({span})")
        elif p == "flat" or any(e > floor for e in errs):
            parts.append(f"{name} {'flat' if p == 'flat' else 'no fit'} ({span})")
        else:
            parts.append(f"{name} below {floor:.0e} (max {max(errs):.1e})")
    print("  fitted (N >= 16): " + "; ".join(parts))


def nlp_solvers(requested):
    try:
        import casadi  # noqa: F401
    except ImportError:
        if "ipopt" in requested:
            print("CasADi does not import: IPOPT left out")
        return [s for s in requested if s != "ipopt"]
    return list(requested)


def figure(curves, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8), sharex=True)
    colours = {"obstacle": "C0", "arc": "C3"}
    for (case, seg, nlp), rows in curves.items():
        ns = [r["n"] for r in rows]
        style = dict(color=colours[case], ls="-" if seg == "auto" else "--",
                     marker="o" if nlp == "slsqp" else "s", mfc="none" if nlp == "ipopt" else None,
                     ms=4)
        name = {"obstacle": "(a) touch", "arc": "(b) boundary arc"}[case]
        label = f"{name}, {'segments at the contacts' if seg == 'auto' else 'one interval'}, {nlp}"
        fell = [r for r in rows if seg == "auto" and r["K"] == 1]
        for ax, key in zip(axes, ("J", "lam")):
            ax.loglog(ns, np.maximum([r[key] for r in rows], 1e-16), label=label, **style)
            if fell:
                ax.loglog([r["n"] for r in fell], [max(r[key], 1e-16) for r in fell], "kx", ms=8,
                          label="fell back to one interval" if ax is axes[0] else None)
    axes[0].set_ylabel("|J_N - J| / J")
    axes[0].set_title("Error in J (closed form)")
    axes[1].set_ylabel("max over nodes |lam_N - lam| / max |lam|")
    axes[1].set_title("Error of the costate estimates (indirect costates)")
    for ax in axes:
        ax.set_xlabel("LGL nodes N (all segments)")
        ax.set_xticks(NODES)
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="major", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    keep = dict(zip(labels, handles))  # one "fell back" entry
    fig.legend(keep.values(), keep.keys(), loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    fig.savefig(out, dpi=120)
    print(f"saved {out.relative_to(HERE.parent)}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, nargs="+", default=list(NODES))
    ap.add_argument("--nlp", nargs="+", default=["slsqp", "ipopt"], choices=["slsqp", "ipopt", "auto"])
    ap.add_argument("--no-figure", action="store_true")
    args = ap.parse_args(argv)
    refs = closed_forms()
    curves = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for case, problem in (("obstacle", OBSTACLE), ("arc", ARC)):
            ref = refs[case]
            exact = solve_indirect(problem)
            scale = np.abs(exact.lam).max()
            print(f"\n=== ({'a' if case == 'obstacle' else 'b'}) {case} slice: closed form "
                  f"J = {ref['J']:.13f}, tf = {ref['tf']:.13f}, contacts "
                  f"{', '.join(f'{t:.10f}' for t in ref['contacts'])}, nu = {ref['nu']:.11f}")
            times = [a.t_start for a in exact.arcs if a.kind == "touch"]
            nus = [a.multiplier for a in exact.arcs if a.kind == "touch"]
            print(f"indirect ({exact.method}, {exact.message}): rel err J {abs(exact.cost - ref['J']) / ref['J']:.1e}, "
                  f"tf {abs(exact.tf - ref['tf']) / ref['tf']:.1e}, contacts "
                  f"{np.max(np.abs(np.subtract(times, ref['contacts']))):.1e}, "
                  f"nu {abs(nus[0] - ref['nu']) / ref['nu']:.1e}; max |lam| = {scale:.6f}")
            for nlp in nlp_solvers(args.nlp):
                for seg in ("auto", 1):
                    rows = [measure(case, problem, exact, ref, n, seg, nlp) for n in args.nodes]
                    curves[(case, seg, nlp)] = rows
                    print_table(f"{case}, segments={seg!r}, nlp={nlp!r}", rows, seg == "auto")
    if not args.no_figure:
        figure(curves, HERE / "direct_convergence.png")


if __name__ == "__main__":
    main()
