"""A slice solved as a chain of segments, one after another, as one `SliceResult`.

The complete mode solves a sweep that a disc crosses as segments through
interior points (its windows); the whole sweep is still one result of the
slice solver's kind, with the segments' own results inside it.
"""

import numpy as np

from . import METHODS
from .numeric import optimal_control
from .results import SliceResult, Trajectory, prefixed_attempts, with_reason

__all__ = ["chain_results"]

def _accepted(res):
    """A segment solved by an exact method (not the penalty fallback)."""
    return bool(res.success) and res.get("method") in METHODS


def _chain(results, w):
    """The `Trajectory` of a sweep made of segments solved one after another.

    Each segment's solution is a piece (``sol`` of its own time); the control
    is each segment's own, or the optimal control law of its costates.
    """
    def piece(res):
        return lambda tau: np.asarray(res.sol(tau * float(res.tf)), dtype=float)

    def control(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = chain.piece_index(t)
        out = np.empty((2, t.size))
        for k in np.unique(idx):
            sel = idx == k
            tk = np.clip(t[sel] - chain.starts[k], 0.0, chain.durations[k])
            sol = results[k].sol
            ctrl = getattr(sol, "control", None)
            out[:, sel] = ctrl(tk) if ctrl is not None else optimal_control(sol(tk), w)
        return out

    chain = Trajectory([piece(r) for r in results], [float(r.tf) for r in results],
                       control=control)
    return chain


def chain_results(results, w, name, detail, **extra):
    """One `SliceResult` of a slice solved as segments one after another.

    Parameters
    ----------
    results : list of SliceResult
        The segments' results, in order; each starts where the one before ends.
    w : float
        Time weight of the running cost (the control of a segment whose
        solution has none of its own is the optimal control law of its costates).
    name, detail : str
        What the chain is and how it is made: its message is ``'{name}: {detail}'``
        (e.g. ``'windowed sweep: 3 segments, 1 detour windows'``), its last
        attempt is ``name``'s.
    **extra
        Further fields of the result (kept as they are).

    Returns
    -------
    SliceResult
        ``sol`` chains the segments (a `Trajectory`); ``segments`` their own
        results, ``waypoint_times`` the times of the interior points; the
        totals summed, the worst violation and ``|H|`` kept; a success only if
        every segment is an accepted (indirect or direct) solution; the first
        failed segment's message; the segments' seed (``warm_start``) when they
        share one; the first failed, disagreeing or else first cross-check as
        ``cross_check``, with all of them as ``segment_cross_checks``.
    """
    from dataclasses import replace

    chain = _chain(results, w)
    t, x, u, lam, H, arcs = [], [], [], [], [], []
    for start, res in zip(chain.starts, results):
        t.append(np.asarray(res.t) + start)
        x.append(res.x)
        u.append(res.u)
        lam.append(res.lam)
        H.append(np.atleast_1d(res.hamiltonian))
        arcs += [replace(a, t_start=a.t_start + start, t_end=a.t_end + start)
                 for a in res.get("arcs", [])]
    bad = [k for k, r in enumerate(results) if not _accepted(r)]
    checks = [r.get("cross_check") for r in results if r.get("cross_check") is not None]
    failed_cc = [c for c in checks if not all(c.success)]
    disagree = [c for c in checks if all(c.success) and not c.agree]
    message = f"{name}: {detail}"
    if bad:
        message = with_reason(f"{message}; segment {bad[0]} failed", results[bad[0]].message)
    methods = {r.get("method") for r in results}
    out = SliceResult(
        success=not bad, status=0 if not bad else (int(results[bad[0]].status) or 1),
        message=message, method=methods.pop() if len(methods) == 1 else "mixed",
        t=np.concatenate(t), x=np.hstack(x), u=np.hstack(u), lam=np.hstack(lam),
        tf=chain.tf, cost=float(sum(r.cost for r in results)),
        energy=float(sum(r.energy for r in results)),
        hamiltonian=np.concatenate(H),
        max_hamiltonian=float(max(r.max_hamiltonian for r in results)),
        max_violation=float(max(r.max_violation for r in results)),
        niter=int(sum(r.get("niter", 0) for r in results)),
        n_nodes=int(sum(r.get("n_nodes", 0) for r in results)),
        continuation_steps=int(sum(r.get("continuation_steps", 0) for r in results)),
        arcs=arcs, sol=chain,
        solve_time=float(sum(r.get("solve_time", 0.0) for r in results)),
        segments=results, waypoint_times=chain.starts[1:].copy(),
        attempts=prefixed_attempts(results, [f"segment {k}" for k in range(len(results))])
        + [(name, message if bad else f"verified: {message}")],
        **extra,
    )
    seeds = {r.get("warm_start") for r in results}
    if len(seeds) == 1:
        out["warm_start"] = seeds.pop()
    if checks:
        out["cross_check"] = (failed_cc or disagree or checks)[0]
        out["segment_cross_checks"] = checks
    return out
