"""The direct Legendre-Gauss-Lobatto (LGL) pseudospectral solver of a slice.

The slice is transcribed on LGL nodes ``tau_k`` of ``[-1, 1]`` into a
nonlinear program, solved with exact derivatives by SLSQP
(`scipy.optimize.minimize`, dense) or IPOPT (through CasADi, sparse), each
NLP by the one that is faster at its size (`~pontryagin_cov.ocp.nlp`). It serves two purposes: a warm start for the
indirect solver and an independent check of it.

By default (``segments='auto'``) the time interval is split into LGL
segments: a coarse single-interval solve finds the contacts, and one segment
runs between consecutive contacts, with free break times, the state shared at
each junction, the controls free to jump, and ``g = 0``, ``dg/dt = 0`` at a
contact junction. A boundary arc of a half-plane (a corridor edge, an ``x1``
bound) is two contact junctions, its entry and exit, with one segment on the
edge between them (``x2`` constant, ``u2 = 0``, as in the exact structure of
`pontryagin_cov.ocp.multiarc`). Every arc of the exact extremal is a cubic, which a segment
represents exactly, so the solution converges to the exact one at any node
count; on one interval (``segments=1``, the source report's transcription,
described below) the touch point lies between nodes and ``J`` converges only
algebraically (about ``N^-3.3``), the costate estimates, one polynomial
through the jump, like ``N^-0.56`` (``benchmarks/bench_convergence.py``).

Notes
-----
Decision vector: the states ``X`` (4, n) at the nodes (the end nodes are fixed
by the boundary conditions and eliminated), the controls ``U`` (2, n) at the
nodes, and ``tf``. The NLP is

.. math::

    \\min\\; J^N = \\frac{t_f}{2} \\sum_k w_k \\left[w + (1 - w)|U_k|^2\\right]

    \\text{s.t.}\\quad \\sum_j D_{kj} X_j - \\frac{t_f}{2} f(X_k, U_k) = 0,
    \\qquad X_0 = x_0,\\; X_{N} = x_f,

    g_i\\big(X(\\tau_c)\\big) \\ge 0 \\text{ at the nodes and check points } \\tau_c,

with the weights of eq. (1) of the source report (its eq. (11) swaps them).
A fixed final time (``SliceProblem(..., tf=T)``) adds the equality
``sum_k h_k = T`` (one interval: ``t_f = T``).
Corridor and ``x1`` bounds are variable bounds at the nodes and linear rows at
the check points; a keep-out disc is a row ``g = (|p - c|^2 - rho^2) / (2 rho)``
at every node and at ``check_points`` points between consecutive nodes,
evaluated on the interpolating polynomial ``X(tau_c) = P X``: with rows at the
nodes only, a path may pass straight through a disc smaller than the node
spacing.

Costates (covector mapping). With the Lagrangian of the NLP written
``L = J^N - sum_k nu_k . c_k - sum_c mu_c g_c`` (the convention of SLSQP's
``multipliers``, ``mu_c >= 0``; IPOPT's ``lam_g`` are the same negated,
`~pontryagin_cov.ocp.nlp`), the summation-by-parts identity
``w_i D_ij + w_j D_ji = B_ij`` of the LGL rule turns the KKT conditions into
the discrete costate equations for

.. math::

    \\lambda(\\tau_k) = \\nu_k / w_k ,

and the stationarity in ``U_k`` into ``lam_v = -2 (1 - w) U_k``: the second,
control-based estimate, returned as ``lam_control``. A keep-out row adds
``mu_c grad g`` to the discrete costate equation, so the jump of ``lam`` at a
touch point, ``lam(t1+) = lam(t1-) + nu grad g`` (``nu >= 0``, ``g`` in length
units as in `~pontryagin_cov.ocp.problem.Constraint`), is approximated by the sum
of the ``mu_c`` of the rows around the touch: ``constraint_multipliers``.

Rows near the path. SLSQP is dense: each iteration solves a least-squares
problem in all ``n`` unknowns with every row and bound, about ``n^2 m``
operations. A keep-out row of every disc at every node and check point (and
at the 10 rows clustered on each side of every contact junction) made ``m``
grow like the number of discs times the number of contacts (measured on the
discs benchmark at k = 16, 9 segments: 4536 inequality rows, 223 ms per
iteration). On the segments at the contacts, whose guess (the coarse
solution, or an exact one) is close to the solution, a disc's rows are kept
only where that guess passes within two radii plus 2 % of its arc length of
the disc (`_near_path`), and not among the rows clustered at another
constraint's junction (with the 4-node segments below: 233 unknowns and 696
rows instead of 311 and 4536, 24 ms per iteration, the same J). A
solution that enters a disc where it has no rows dips into it, and the
refinement round after it is built on that solution, whose intervals then
hold the dip. The one-interval solves (the coarse one, ``segments=1``, the
fallback) keep every row: they start from the free extremal, far from their
solution (measured: pruned, the coarse solve of random slice 22 found
another contact, and the segments from there failed). Each segment gets at
least 4 nodes, which hold its cubic exactly (6 next to a half-plane boundary
arc), and ``n_nodes`` is spread over the segments in proportion to their
durations, so ``n`` grows like ``max(n_nodes, 4 K)``. The number of contacts
is not limited. Beyond ``n_nodes / 4`` segments an iteration still costs
about ``K^3`` (dense SLSQP; measured: the warm check at k = 16, 17 segments,
353 unknowns, 110 ms per iteration, against 16 ms at k = 8); IPOPT, on the
sparse KKT system, takes those large NLPs when CasADi is installed
(``nlp='auto'``, `~pontryagin_cov.ocp.nlp`).

BLAS threads. SLSQP works with dense matrices of a few hundred rows through
BLAS/LAPACK calls, IPOPT's MUMPS with small dense blocks, and the verdict's
dense checks with small matrix products; on such small problems a
multi-threaded BLAS spends more time synchronising threads than computing.
`solve_direct` therefore limits BLAS (numpy's and CasADi's) to one thread
for the duration of the solve and its verdict (``blas_threads=1``, the
default; ``None`` leaves BLAS alone), through `threadpoolctl`, a core
dependency: no environment variable is needed.

References
----------
.. [1] F. Fahroo, I. M. Ross, "Costate estimation by a Legendre pseudospectral
   method", J. Guidance, Control, and Dynamics 24 (2001) 270-277.
.. [2] A. E. Bryson, Y.-C. Ho, "Applied Optimal Control", 1975, sec. 3.11.
"""

import logging
import time
from dataclasses import dataclass, replace
from typing import Callable, NamedTuple

import numpy as np

from .._threads import blas_threads as _blas_threads
from .budget import check_budget
from ..exceptions import INFEASIBLE
from .conditions import necessary_conditions
from .contacts import guess_contacts, merge_contacts, path_contacts
from .guess import free_extremal, guess_functions
from .nlp import NLPSettings, resolve_nlp, solve_nlp
from .sampling import N_DENSE, parabolic_minima
from .results import Trajectory
from .transcription import DirectTranscription, Mesh, trajectory_of
from .verify import FailureReport, SolverOutput, Tolerances, build_result, no_passage_message

__all__ = ["solve_direct", "DirectTranscription"]

logger = logging.getLogger(__name__)

# Segments at the contacts (``segments='auto'``).
COARSE_NODES = 16  # nodes of the single-interval solve that locates the contacts
CONTACT_EPS = 1e-3  # a constraint this close to the coarse path is a contact
ARC_MIN = 0.05  # a half-plane contact longer than ARC_MIN * tf is a boundary arc
BREAK_GAP = 0.01  # contacts (and breaks) at least BREAK_GAP * tf apart and from the ends
# The same for contacts read off an exact guess (``contacts='guess'``): their
# times are exact, and on a long slice two discs touched 0.0083 tf apart are
# two contacts (measured: slice 118 of the 40 x 40 field; with BREAK_GAP one
# of them was merged away, every round dipped into it and the solve failed).
GUESS_GAP = 1e-3
WINDOW = 2e-3  # a refined break time stays within WINDOW * tf of its contact
# ... and the window is WINDOW_GROWTH times wider after each round that ended
# with a break at its window's edge (measured: the discs benchmark at k = 16,
# where the breaks drift by about 1.5e-3 tf per round: with a fixed window the
# 7 rounds ran out with J 2.6e-4 above the settled one, reported as converged)
WINDOW_GROWTH = 4.0
# Least nodes of a segment: 4 hold its cubic exactly; 6 next to a boundary
# arc of a half-plane, whose entry and exit are double roots of dV/db that
# SLSQP resolves less well on 4 nodes (measured: the breaks 1.9e-3 off,
# against 1.7e-5 with 6, on the boundary arc of tests/test_direct.py).
MIN_SEGMENT_NODES = 4
MIN_ARC_NODES = 6
# Rows near the path (`_near_path`): a disc's keep-out rows are kept where the
# guess passes within NEAR_RADII radii plus NEAR_LENGTH of the guess's arc
# length of its boundary, widened by NEAR_TIME tf on each side.
NEAR_RADII = 2.0
NEAR_LENGTH = 0.02
NEAR_TIME = 0.02
NEAR_SAMPLES = 2001
POLISH_TOL = 1e-12  # SLSQP ftol of the fixed-break solves of `_polish_breaks`
POLISH_COST = 1e-9  # largest relative cost increase `_polish_breaks` accepts
# Active rows of an NLP solution (SLSQP meets them to rounding; IPOPT, at its
# tol of 1e-12, to about 1e-6 on a boundary arc, where ARC_G tells them).
ACTIVE_G = 1e-7
# A segment with every node within ARC_G of a half-plane lies on a boundary
# arc: on it the NLP optimum is degenerate in x2 (measured: SLSQP's nodes up to
# 7e-8 inside the edge with tol=1e-10; IPOPT's, stopped at its acceptable
# level, up to 1.01e-5 on the long middle segment of the boundary-arc slice of
# benchmarks/bench_convergence.py at N = 80, where ARC_G = 1e-5 kept the two
# junctions inside the arc: 5 segments, costate estimates 100 % off), so the
# test is looser than ACTIVE_G.
ARC_G = 1e-4


_NLP_NAMES = {"slsqp": "SLSQP", "ipopt": "IPOPT"}


class _Start(NamedTuple):
    """Where an NLP solve starts: the segment durations ``h`` and the guess's
    ``y_of_t`` and ``u_of_t`` (states and controls in physical time)."""

    h: np.ndarray
    y_of_t: Callable
    u_of_t: Callable


class _FinalSolve(NamedTuple):
    """What the stages of `solve_direct` produced: the final ``transcription``
    and its NLP result ``res``, whether its contacts ``settled``
    (`_mesh_loop`), and the NLP iterations and refinement rounds of all stages."""

    transcription: DirectTranscription
    res: object
    settled: bool
    niter: int
    refinements: int
    fallback: str = ""  # why ``segments='auto'`` fell back to one interval, if it did


def _stages(n_nodes):
    """The node counts of the stages of `solve_direct` (``n_nodes``), or a ValueError."""
    try:
        stages = [int(n_nodes)] if np.ndim(n_nodes) == 0 else [int(k) for k in n_nodes]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`n_nodes` must be an integer or a sequence of integers, got {n_nodes!r}.") from exc
    if not stages or any(k < 4 or k > 400 for k in stages) or np.any(np.diff(stages) <= 0):
        raise ValueError(
            f"`n_nodes` must be an integer in [4, 400] or an increasing sequence of them, "
            f"got {n_nodes!r}."
        )
    return stages


def _check_numbers(tol, max_iter, check_points, max_refine, blas_threads):
    """Refuse bad numeric options of `solve_direct`, naming them."""
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"`tol` must be positive and finite, got {tol!r}.")
    if int(max_iter) < 1:
        raise ValueError(f"`max_iter` must be a positive integer, got {max_iter!r}.")
    if isinstance(check_points, bool) or int(check_points) != check_points or check_points < 0:
        raise ValueError(f"`check_points` must be a non-negative integer, got {check_points!r}.")
    if isinstance(max_refine, bool) or int(max_refine) != max_refine or max_refine < 0:
        raise ValueError(f"`max_refine` must be a non-negative integer, got {max_refine!r}.")
    if blas_threads is not None and int(blas_threads) < 1:
        raise ValueError(f"`blas_threads` must be None or a positive integer, got {blas_threads!r}.")


def _check_segments(segments, n_first):
    """Refuse a bad ``segments`` of `solve_direct` (``n_first``: the first stage's nodes)."""
    if isinstance(segments, str):
        if segments != "auto":
            raise ValueError(f"`segments` must be 'auto' or a positive integer, got {segments!r}.")
    elif (isinstance(segments, bool) or not isinstance(segments, (int, np.integer))
          or segments < 1 or 4 * segments > n_first):
        raise ValueError(
            f"`segments` must be 'auto' or a positive integer with at least 4 nodes per "
            f"segment (n_nodes = {n_first}), got {segments!r}."
        )


def _solve_from(tr, start, settings, scaled):
    """One NLP solve of transcription ``tr`` from ``start`` (a `_Start`) with
    ``settings`` (an `~pontryagin_cov.ocp.nlp.NLPSettings`): ``(res, X, U, h, trajectory)``."""
    z0 = tr.guess_from(start.y_of_t, start.u_of_t, start.h)
    res = solve_nlp(tr, z0, settings, tr.scale(z0) if scaled else None)
    X, U, h = tr.unpack(res.x)
    return res, X, U, h, trajectory_of(tr, X, U, h)


def _dipping_points(tr, traj, depth):
    """Local minima of the interpolant deeper than ``depth`` in a constraint.

    Returns ``(t, constraints)``: the times and the constraint of each dip.
    """
    times, which = [], []
    for k in range(tr.K):
        tau = np.linspace(-1.0, 1.0, max(201, int(N_DENSE * traj.durations[k] / traj.tf)))
        pos = traj.pieces[k]((tau + 1.0) / 2.0)
        t = traj.starts[k] + traj.durations[k] * (tau + 1.0) / 2.0
        for c in tr.problem.constraints:
            found = parabolic_minima(tau, c.distance(pos[0], pos[1], t), -depth)
            times.extend((traj.starts[k] + traj.durations[k] * (found + 1.0) / 2.0).tolist())
            which.extend([c] * found.size)
    order = np.argsort(times)
    return np.asarray(times, dtype=float)[order], [which[i] for i in order]


def _next_contacts(tr, res, dips, gap=BREAK_GAP):
    """The contacts of the next solve, and whether they differ from this one's.

    A junction contact stays if its interior point multiplier is not negative
    (a negative one says the path wants to leave the boundary there). A row of
    a constraint with ``g < ACTIVE_G`` (SLSQP meets active rows to rounding)
    that is not at a junction is a new contact: a touch at its row (the row of
    least ``g`` of a group), or, for a half-plane active over more than
    ``ARC_MIN tf``, a boundary arc with contacts at its first and last rows (a
    segment with all its nodes within ``ARC_G`` of the boundary is a resolved
    arc; a junction contact between two such segments of its half-plane is
    dropped, merging them). Dips of the
    interpolant between rows (``dips``, from `_dipping_points`) are new
    contacts too.
    """
    X, _, h = tr.unpack(res.x)
    tf = float(np.sum(h))
    breaks = np.cumsum(h)[:-1]
    mult = np.asarray(getattr(res, "multipliers", np.zeros(tr.n_equalities)), dtype=float)
    eta = mult[tr.touch_rows][::2]
    t_rows = tr.row_times(h)
    p1, p2 = tr.P_keepout @ X[0], tr.P_keepout @ X[1]
    # Segments with every node on a half-plane: resolved boundary arcs (the
    # node rows come first in the row order, so row i is node i).
    arc_segs = {}
    for c in tr.problem.constraints:
        if c.kind == "halfplane":
            on = c.g(p1[:tr.M], p2[:tr.M]) < ARC_G
            arc_segs[id(c)] = np.array([np.all(on[tr.off[k]:tr.off[k] + tr.nodes[k]])
                                        for k in range(tr.K)])
    # A junction contact stays if its multiplier is not negative, and it is
    # not inside a boundary arc of its half-plane (both neighbours on it):
    # such a junction splits the arc for nothing and is dropped.
    # A negative multiplier does not say so while the constraint is also
    # active at rows beside the junction: the jump is then split between the
    # junction's row and theirs, and its sign is theirs together (measured:
    # slice 68 of the 40 x 40 field, a corridor touch with eta = -1.49 at the
    # junction and active rows 0.005 and 0.022 beside it, where the exact jump
    # is +2.75; dropped, the contact was re-placed every round and SLSQP
    # stalled for 16 s).
    def split(j, c):
        beside = (np.abs(t_rows - breaks[j - 1]) < BREAK_GAP * tf) & (np.arange(t_rows.size)
                                                                      != tr.off[j])
        return bool(np.any(c.g(p1[beside], p2[beside], t_rows[beside]) < ACTIVE_G))

    kept = [(float(breaks[j - 1]), c) for (j, c), e in zip(tr.touches, eta)
            if (not e < -1e-9 or split(j, c))
            and not (id(c) in arc_segs and arc_segs[id(c)][j - 1] and arc_segs[id(c)][j])]
    changed = len(kept) != len(tr.touches)
    junction = np.zeros(t_rows.size, dtype=bool)
    junction[tr.off[1:]] = True
    new = list(zip(*dips)) if len(dips[0]) else []
    for c in tr.problem.constraints:
        active = c.g(p1, p2, t_rows) < ACTIVE_G
        for t_k, c_k in kept:
            if c_k is c:  # rows next to a junction contact belong to it
                active &= np.abs(t_rows - t_k) > BREAK_GAP * tf
        arc_seg = arc_segs.get(id(c), np.zeros(tr.K, dtype=bool))
        idx = np.flatnonzero(active & ~junction & ~arc_seg[tr.row_seg])
        if idx.size == 0:
            continue
        idx = idx[np.argsort(t_rows[idx])]
        for grp in np.split(idx, np.flatnonzero(np.diff(t_rows[idx]) > ARC_MIN * tf) + 1):
            ta, tb = t_rows[grp[0]], t_rows[grp[-1]]
            if c.kind == "halfplane" and tb - ta > ARC_MIN * tf:
                new.extend([(float(ta), c), (float(tb), c)])
            else:
                new.append((float(t_rows[grp[np.argmin(c.g(p1[grp], p2[grp], t_rows[grp]))]]), c))
    # a new contact replaces a kept one of the same constraint close by: the
    # kept junction is then not where the path meets the boundary
    near = BREAK_GAP * tf
    kept = [(t, c) for t, c in kept if not any(cn is c and abs(tn - t) < near for tn, cn in new)]
    merged = merge_contacts(kept + new, tf, gap * tf)
    changed = changed or [t for t, _ in merged] != [t for t, _ in kept]
    return merged, changed


def _near_path(problem, y_of_t, tf):
    """Per disc, the intervals of ``sigma = t / tf`` where the guess ``y_of_t`` passes near it.

    Near: within ``NEAR_RADII rho + NEAR_LENGTH s`` (``s`` the guess's arc length) of the disc's
    boundary, the intervals widened by ``NEAR_TIME`` on each side. Only
    those rows of a disc enter the NLP (`DirectTranscription`'s ``near``).
    A solution that moves into a disc where it has no rows dips into it,
    and the refinement round after it is built on that solution, whose
    intervals then hold the dip: the rows are never the judge of
    feasibility, the dense check of `build_result` is.
    """
    sigma = np.linspace(0.0, 1.0, NEAR_SAMPLES)
    pos = np.asarray(y_of_t(sigma * tf), dtype=float)
    length = float(np.sum(np.hypot(np.diff(pos[0]), np.diff(pos[1]))))
    out = []
    for c in problem.constraints:
        if c.kind not in ("circle", "moving circle"):
            continue
        near = (c.distance(pos[0], pos[1], sigma * tf)
                < NEAR_RADII * c.params[2] + NEAR_LENGTH * length)
        idx = np.flatnonzero(near)
        if idx.size == 0:
            out.append(np.zeros((0, 2)))
            continue
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        out.append(np.array([(sigma[r[0]] - NEAR_TIME, sigma[r[-1]] + NEAR_TIME) for r in runs]))
    return out


def _allocate(n_total, durations, n_min):
    """Nodes per segment: about ``n_total`` in all, in proportion to the durations,
    at least ``n_min`` (an int or one per segment)."""
    h = np.asarray(durations, dtype=float)
    n = np.maximum(n_min, np.round(n_total * h / h.sum()).astype(int))
    return [int(k) for k in n]


def _least_nodes(contacts, K):
    """`MIN_SEGMENT_NODES` per segment, `MIN_ARC_NODES` on a half-plane boundary
    arc (a segment between two junctions of one half-plane) and its neighbours."""
    n_min = np.full(K, MIN_SEGMENT_NODES)
    for i, ((_, c0), (_, c1)) in enumerate(zip(contacts[:-1], contacts[1:])):
        if c0 is c1 and c0.kind == "halfplane":  # segment i + 1 is on the edge
            n_min[max(i, 0):min(i + 3, K)] = MIN_ARC_NODES
    return n_min


def _to_segments(sigma, h):
    """Normalised times ``sigma = t / tf`` -> one array of local ``tau`` per segment."""
    h = np.asarray(h, dtype=float)
    edges = np.concatenate([[0.0], np.cumsum(h)]) / np.sum(h)
    out = [[] for _ in h]
    for s in np.asarray(sigma, dtype=float):
        k = int(np.clip(np.searchsorted(edges, s, side="right") - 1, 0, h.size - 1))
        tau = 2.0 * (s - edges[k]) / (edges[k + 1] - edges[k]) - 1.0
        if -1.0 < tau < 1.0:
            out[k].append(tau)
    return [np.asarray(o) for o in out]


def _costates(tr, res):
    """Covector-mapped costates ``nu / w`` per segment (each (4, n_k)), and the
    keep-out multipliers: disc name -> (row times, multipliers)."""
    n_mult = tr.n_equalities + tr.n_inequalities
    mult = np.asarray(getattr(res, "multipliers", np.full(n_mult, np.nan)), dtype=float)
    lam = []
    for k, q in enumerate(tr.rules):
        r0 = 4 * tr.coff[k]
        nu = mult[r0:r0 + 4 * q.n].reshape(4, q.n)
        lam.append(nu / q.w[None, :])
    _, _, h = tr.unpack(res.x)
    t_rows = tr.row_times(h)
    eta = mult[tr.touch_rows][::2]
    mu = mult[tr.n_equalities:tr.n_equalities + tr.n_keepout]
    out, start = {}, 0
    for i, c in enumerate(tr.circles):
        rows = tr.keepout_rows(i)
        t_c, mu_c = [t_rows[rows]], [mu[start:start + rows.size]]
        start += rows.size
        for ((_, ct), node), e in zip(zip(tr.touches, tr.touch_nodes), eta):
            if ct is c:  # the interior point constraint at a junction
                t_c.append([t_rows[node]])
                mu_c.append([e])
        t_c, mu_c = np.concatenate(t_c), np.concatenate(mu_c)
        order = np.argsort(t_c, kind="stable")
        out[c.name] = (t_c[order], mu_c[order])
    return lam, out


def solve_direct(problem, n_nodes=40, *, guess=None, segments="auto", contacts="coarse",
                 tol=1e-10, max_iter=500, check_points=1, max_refine=6, constraint_tol=1e-6,
                 scaled=True, hamiltonian_tol=None, blas_threads=1, raise_on_failure=False,
                 nlp="auto", nlp_options=None):
    """Solve one slice by the direct LGL pseudospectral method.

    Parameters
    ----------
    problem : SliceProblem
    n_nodes : int or sequence of int
        Number of LGL nodes (``N + 1``, 4 to 400), in all segments together
        (each segment gets a share in proportion to its duration, at least 4,
        and 6 on and next to a half-plane boundary arc). An increasing sequence, e.g.
        ``(16, 40)``, is a mesh continuation: each solve starts from the
        interpolated solution of the previous one.
    segments : 'auto' or int
        ``'auto'`` (default): a coarse single-interval solve (16 nodes, or the
        first of a sequence) locates the contacts with the constraints; the
        final solve has one LGL segment between consecutive contacts, with
        free segment durations, the interior point conditions ``g = 0`` and
        ``dg/dt = 0`` (touch and tangency) at each contact junction, and
        state continuity across junctions (the controls may jump). A
        half-plane within ``1e-3`` of the coarse path over more than
        ``0.05 tf`` is a boundary arc: junctions at its entry and exit, a
        segment on the edge between them (junctions that fall inside an arc
        are dropped). The coarse solve gets rows at its dips first, so that a
        disc smaller than its row spacing is not passed through. The exact
        extremal is then a cubic on every segment, which the transcription
        represents exactly. Contacts that move off their junctions are
        re-placed (up to ``max_refine`` rounds); if this fails, the solve
        falls back to one interval, and its message says so. Without
        constraints: one interval. An int ``K``: ``K`` segments of fixed
        equal duration.
    contacts : {'coarse', 'guess'}
        Where ``segments='auto'`` finds the contacts: ``'coarse'`` (default)
        by the coarse single-interval solve from ``guess``, an independent
        cold solve; ``'guess'`` on ``guess`` itself (it must be given), with
        no coarse solve: the segment breaks start at the guess's contacts,
        e.g. the touch times of an exact indirect solution (the warm
        cross-check of `~pontryagin_cov.ocp.crosscheck.solve_slice`). The breaks stay
        free and contacts that move off their junctions are re-placed as
        with ``'coarse'``.
    guess : SliceResult or object with ``sol(t)`` and ``tf``, optional
        Initial guess: ``sol(t)`` returns ``y = (x, lam)`` with shape (8, m);
        the control is ``sol.control(t)`` when it exists, else
        ``-lam_v / (2 (1 - w))``. A callable with a ``tf`` attribute (such as
        `~pontryagin_cov.ocp.guess.FreeExtremal`) is accepted too. Default: the
        closed-form free extremal (constraints ignored).
    tol : float
        NLP accuracy goal: SLSQP's ``ftol``; IPOPT's ``tol`` is a hundredth
        of it (`~pontryagin_cov.ocp.nlp`).
    max_iter : int
        NLP iteration limit per solve.
    check_points : int
        Keep-out and corridor check points between consecutive nodes, on the
        interpolating polynomial.
    max_refine : int
        Rounds of check-point refinement: after each NLP solve, a row is added
        at every local minimum where the interpolant violates a constraint by
        more than ``constraint_tol / 10`` on a grid of 4001 points, and the NLP
        is solved again from the last solution.
    constraint_tol : float
        Accepted violation on the dense interpolant (a distance).
    scaled : bool
        Solve on controls rescaled so that the cost Hessian is the identity
        (measured: about 3x fewer SLSQP iterations).
    hamiltonian_tol : float, optional
        Accepted ``max |H|`` of the costate estimates; ``None`` (default)
        reports ``max_hamiltonian`` without judging it. The costate estimate
        of a solution with a touch point is a polynomial through a jump, so its
        ``H`` is not small near the touch even when the primal is accurate.
    blas_threads : int or None
        BLAS threads during the solve (see the module notes). ``None``
        leaves BLAS alone.
    raise_on_failure : bool
        Raise `~pontryagin_cov.exceptions.SliceFailure` instead of returning
        ``success=False``.
    nlp : {'auto', 'slsqp', 'ipopt'}
        The NLP solver behind the transcription (`~pontryagin_cov.ocp.nlp`):
        ``'slsqp'``, scipy's dense SLSQP; ``'ipopt'``, IPOPT through CasADi
        with exact sparse derivatives (the optional extra ``ipopt``:
        ``pip install "pontryagin_cov[ipopt]"``;
        `~pontryagin_cov.exceptions.MissingExtra` without it); ``'auto'``
        (default): SLSQP on small NLPs (the coarse solve, a free slice) and
        IPOPT on large ones when CasADi is installed (and after an SLSQP
        solve that stalled on a segment along an edge), SLSQP everywhere when
        it is not. Either way the result is judged by the same verdict.
    nlp_options : dict, optional
        Further options of IPOPT, by name (e.g.
        ``{'hessian_approximation': 'limited-memory'}``); SLSQP takes none.

    Returns
    -------
    SliceResult
        With ``method='direct'``, measured and judged by
        `~pontryagin_cov.ocp.verify.build_result`; ``sol(t)`` returns the state
        interpolant and the KKT costate estimates, ``sol.control(t)`` the
        control interpolant. Extra attributes:

        ``t_nodes`` : ndarray, shape (n,)
            Node times, segment by segment (a junction appears twice: the
            end of one segment and the start of the next).
        ``x_nodes``, ``u_nodes`` : ndarray, shape (4, n), (2, n)
            States and controls at the nodes.
        ``lam_nodes`` : ndarray, shape (4, n)
            Costates ``nu_k / w_k`` from the dynamics multipliers (per
            segment, so the jump at a contact junction is resolved).
        ``n_segments``, ``segment_nodes``, ``breaks``, ``free_breaks``
            Number of segments, nodes of each, interior break times, and
            whether the breaks were free.
        ``lam_control`` : ndarray, shape (2, n)
            Velocity costates ``-2 (1 - w) U_k`` from the control.
        ``constraint_multipliers`` : dict
            Disc name -> dict with ``t`` (row times), ``mu`` (row multipliers,
            ``>= 0``, including the interior point condition of a contact
            junction) and ``total`` (their sum, the estimate of the jump
            multiplier ``nu`` of a single touch point).
        ``refinements`` : int
            Check-point refinement rounds taken (summed over stages).
        ``nlp`` : OptimizeResult
            The NLP result of the final stage (``nlp.method``: the solver
            that ran, ``'slsqp'`` or ``'ipopt'``).

    Examples
    --------
    >>> from pontryagin_cov import SliceProblem
    >>> from pontryagin_cov.ocp.direct import solve_direct
    >>> res = solve_direct(SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], w=0.5), n_nodes=20)
    >>> round(res.tf, 6)   # (36 (1 - w) L^2 / w)^(1/4) = 60^(1/2)
    7.745967
    """
    stages = _stages(n_nodes)
    _check_numbers(tol, max_iter, check_points, max_refine, blas_threads)
    _check_segments(segments, stages[0])
    if contacts not in ("coarse", "guess"):
        raise ValueError(f"`contacts` must be 'coarse' or 'guess', got {contacts!r}.")
    if contacts == "guess" and guess is None:
        raise ValueError("`contacts='guess'` needs a `guess` to take the contacts from.")
    if hamiltonian_tol is not None and not (np.isfinite(hamiltonian_tol) and hamiltonian_tol > 0):
        raise ValueError(f"`hamiltonian_tol` must be None or positive, got {hamiltonian_tol!r}.")
    if not (np.isfinite(constraint_tol) and constraint_tol > 0):
        raise ValueError(f"`constraint_tol` must be positive and finite, got {constraint_tol!r}.")
    nlp = resolve_nlp(nlp)
    nlp_options = _nlp_options(nlp_options)
    started = time.perf_counter()
    if problem.blocking_obstacles():
        return _walled_off(problem, raise_on_failure)
    y_of_t, u_of_t, tf0 = guess_functions(problem, guess)
    opts = _Settings(problem, tol, max_iter, check_points, max_refine, constraint_tol, scaled,
                     nlp=nlp, nlp_options=nlp_options)
    auto = segments == "auto" and problem.has_constraints
    if segments == "auto":
        h = np.array([tf0])
    else:
        h = np.full(int(segments), tf0 / int(segments))
    tols = Tolerances(hamiltonian=np.inf if hamiltonian_tol is None else hamiltonian_tol,
                      constraint=constraint_tol)
    # the verdict's dense checks are small matrix products too (see the module notes)
    with _blas_threads(blas_threads):
        final = _solve_stages(opts, stages, _Start(h, y_of_t, u_of_t), auto, segments,
                              guess if contacts == "guess" else None)
        return _direct_result(problem, final, tols, started, raise_on_failure)


def _nlp_options(nlp_options):
    """``nlp_options`` of `solve_direct` as ``(name, value)`` pairs, or a ValueError."""
    if nlp_options is None:
        return ()
    if not isinstance(nlp_options, dict) or not all(isinstance(k, str) for k in nlp_options):
        raise ValueError(f"`nlp_options` must be a dict of IPOPT options by name, "
                         f"got {nlp_options!r}.")
    return tuple(nlp_options.items())


def _walled_off(problem, raise_on_failure):
    """The `INFEASIBLE` result of a corridor walled off by discs, as `solve_indirect` gives it.

    No path joins the end states for any final time, free or fixed, so no
    NLP is solved (it could only report a violated or unconverged path).
    """
    ext = free_extremal(problem)
    output = SolverOutput(Trajectory([lambda tau: ext(tau * ext.tf)], [ext.tf]), "direct",
                          converged=False, status=INFEASIBLE,
                          message=no_passage_message(problem, problem.blocking_obstacles()),
                          stage="passage check")
    return build_result(problem, output, report=FailureReport(raise_on_failure))


@dataclass(frozen=True)
class _Settings:
    """The options of one `solve_direct` call that every stage reads.

    ``gap``: the least gap between contacts, a fraction of tf (`BREAK_GAP`,
    or `GUESS_GAP` for contacts read off a guess); ``nlp``: the NLP solver,
    resolved (`~pontryagin_cov.ocp.nlp.resolve_nlp`), with its ``nlp_options``.
    """

    problem: object
    tol: float
    max_iter: int
    check_points: int
    max_refine: int
    constraint_tol: float
    scaled: bool
    gap: float = BREAK_GAP
    nlp: str = "slsqp"
    nlp_options: tuple = ()

    def settings(self, tol=None):
        """The `~pontryagin_cov.ocp.nlp.NLPSettings` of a solve (at ``tol``, default `tol`)."""
        return NLPSettings(self.nlp, self.tol if tol is None else tol, self.max_iter,
                           self.nlp_options)

    def solve(self, tr, start):
        """One NLP solve of ``tr`` from ``start`` (a `_Start`): ``(res, X, U, h, trajectory)``."""
        return _solve_from(tr, start, self.settings(), self.scaled)


def _solve_stages(opts, stages, start, auto, segments, contact_guess=None):
    """The coarse solve (``auto``), the segments at its contacts, or one interval.

    ``start``: the guess (a `_Start`). With ``contact_guess`` (``contacts='guess'``)
    the guess's own contacts place the breaks and there is no coarse solve.
    Returns the final solve, a `_FinalSolve` (``settled`` as `_segment_trials`
    gives it; True on one interval).
    """
    h, y_of_t, u_of_t = start
    niter = refinements = 0
    contacts = []
    settled = True
    fallback = ""
    if auto and contact_guess is not None:
        tf0 = float(np.sum(h))
        contacts = merge_contacts(guess_contacts(opts.problem, contact_guess, y_of_t, tf0,
                                                 ARC_MIN * tf0), tf0, GUESS_GAP * tf0)
        opts = replace(opts, gap=GUESS_GAP)
        h = np.diff(np.concatenate([[0.0], [t for t, _ in contacts], [tf0]]))
        if len(stages) > 1:
            stages = stages[1:]
    elif auto:
        # A coarse single-interval solve locates the contacts; the segment
        # breaks go there (free), where the exact control has its kinks.
        if len(stages) > 1:
            n_coarse, stages = stages[0], stages[1:]
        else:
            n_coarse = min(COARSE_NODES, stages[0])
        tr, res, traj, h, niter, refinements = _coarse_solve(opts, n_coarse,
                                                             _Start(h, y_of_t, u_of_t))
        tf = traj.tf
        contacts = merge_contacts(path_contacts(opts.problem, traj, CONTACT_EPS, ARC_MIN * tf,
                                                tr.state_times(h)), tf, BREAK_GAP * tf)
        logger.debug("direct coarse n=%d: %s; contacts at %s", n_coarse, res.message,
                     [(round(t, 6), c.name) for t, c in contacts])
        h = np.diff(np.concatenate([[0.0], [t for t, _ in contacts], [tf]]))
        y_of_t, u_of_t = traj, traj.control
    coarse = _Start(h, y_of_t, u_of_t)
    if auto:
        tr, res, auto, settled, nit, nref = _segment_trials(opts, stages, coarse, contacts)
        niter, refinements = niter + nit, refinements + nref
        if auto and opts.problem.tf is not None and tr.K > 1:
            tr, res, nit = _polish_breaks(opts, tr, res)
            niter += nit
        if not auto:
            settled = True
            why = "it dipped into a constraint between its rows" if res.success else res.message
            fallback = f"the segments at the contacts failed: {why}"
            logger.info("direct: %s", fallback)
    if not auto:
        h, y_of_t, u_of_t = coarse
        if segments == "auto":
            h = np.array([np.sum(h)])
        tr, res, t_dip, nit, nref, contacts, _ = _mesh_loop(opts, stages,
                                                            _Start(h, y_of_t, u_of_t), [], False)
        niter, refinements = niter + nit, refinements + nref
    return _FinalSolve(tr, res, settled, niter, refinements, fallback)


def _segment_trials(opts, stages, coarse, contacts):
    """Segments at the contacts; if that fails, once more with arcs made touches.

    Returns ``(transcription, result, solved, settled, niter, refinements)``;
    ``solved``: a segmented solve converged without dips; ``settled``: its
    contacts settled too (`_mesh_loop`). A solved trial that did not settle
    is kept, and returned unsettled if no trial settles.
    """
    _, y_of_t, u_of_t = coarse
    tf = float(np.sum(coarse[0]))
    niter = refinements = 0
    trials = [contacts, _touches_for_arcs(contacts)]
    if trials[1] is not None and _pushes_on_edges(opts.problem, contacts, u_of_t, tf):
        trials.reverse()
    unsettled = None
    for trial in trials:
        if trial is None:
            continue
        h = np.diff(np.concatenate([[0.0], [t for t, _ in trial], [tf]]))
        tr, res, t_dip, nit, nref, found, settled = _mesh_loop(
            opts, stages, _Start(h, y_of_t, u_of_t), trial, True)
        niter, refinements = niter + nit, refinements + nref
        if res.success and t_dip.size == 0:
            if settled:
                return tr, res, True, True, niter, refinements
            unsettled = unsettled or (tr, res)
    if unsettled is not None:
        return (*unsettled, True, False, niter, refinements)
    return tr, res, False, False, niter, refinements


def _break_gradient(tr, res):
    """``dV/db``: the optimal cost's derivative in the interior break times (envelope theorem).

    With the breaks fixed, ``V(b)`` is the NLP's optimum; only the dynamics
    rows ``D X - (h_k / 2) f`` and the cost depend on the durations ``h``, so
    ``dV/dh_k = dJ/dh_k + sum_r nu_r f_r / 2`` over the rows of segment ``k``
    (SLSQP's multipliers ``nu``, ``L = J - nu . c``), and ``h = diff(0, b, tf)``.
    """
    X, U, h = tr.unpack(res.x)
    f = tr.full(res.x)
    nu = np.asarray(res.multipliers, dtype=float)[:tr.n_defects]
    per = 0.5 * np.bincount(tr._cseg, weights=tr._wq * tr._running(U), minlength=tr.K)
    per += 0.5 * np.bincount(tr._fseg, weights=nu[tr._frow] * f[tr._fcol], minlength=tr.K)
    return per[:-1] - per[1:]


def _arc_junctions(tr):
    """``{break index: (control column, normal)}`` of the entries and exits of
    half-plane boundary arcs (a segment between two junctions of one half-plane):
    the control node on the free side of the junction, and the edge's normal."""
    pairs = [(j, id(c)) for j, c in tr.touches]
    out = {}
    for j, c in tr.touches:
        if c.kind != "halfplane":
            continue
        n = np.asarray(c.params[:2], dtype=float)
        if (j + 1, id(c)) in pairs:  # entry: segment j lies on the edge
            out[j - 1] = (tr.coff[j - 1] + tr.nodes[j - 1] - 1, n)
        elif (j - 1, id(c)) in pairs:  # exit: segment j - 1 lies on the edge
            out[j - 1] = (tr.coff[j], n)
    return out


def _break_residual(tr, res):
    """The stationarity condition of each interior break: zero at the optimal breaks.

    At a touch junction ``dV/db`` (`_break_gradient`). At the entry or exit
    of a half-plane boundary arc (`_arc_junctions`) ``dV/db = (1 - w) (n . u)^2``
    has a double root, which SLSQP's multipliers resolve only to ~3e-6 in
    ``b`` (measured); its simple root, the continuity of the control
    ``n . u = 0`` on the free side (the entry condition of a second-order
    constraint), is used instead.
    """
    g = _break_gradient(tr, res)
    _, U, _ = tr.unpack(res.x)
    for k, (col, n) in _arc_junctions(tr).items():
        g[k] = n @ U[:, col]
    return g


def _polish_breaks(opts, tr, res, max_steps=8, eps=1e-5):
    """Newton's method on `_break_residual` over the interior break times of a fixed-tf solve.

    SLSQP stops (``ftol``) where the cost is flat in the breaks: measured on
    Bryson-Denham at ``a = 0.1``, the entry of the boundary arc at 0.29983
    instead of 0.3 with the cost only 1e-9 high. Each step solves the NLP
    with the breaks fixed, at ``b`` and at ``b + eps e_j`` (the Jacobian).
    Returns ``(tr, res, niter)``: the polished solve (its breaks fixed, at
    ``POLISH_TOL``) if its residual is no larger than at SLSQP's breaks and it
    does not cost more (with a boundary arc: at most
    `POLISH_COST` relative more, as a late entry overshoots the edge below
    SLSQP's feasibility tolerance, which lowers the cost by ~1e-10), else
    the input.
    """
    problem, niter = opts.problem, 0
    b = np.cumsum(tr.unpack(res.x)[2])[:-1]
    traj = trajectory_of(tr, *tr.unpack(res.x))

    def solve_at(breaks):
        h = np.diff(np.concatenate([[0.0], breaks, [problem.tf]]))
        fixed = tr.with_fractions(h / h.sum())
        out = _solve_from(fixed, _Start(h, traj, traj.control), opts.settings(POLISH_TOL),
                          opts.scaled)
        return (fixed, out[0]), int(out[0].nit)

    best, niter = solve_at(b)
    first = np.linalg.norm(_break_residual(*best))  # the breaks as SLSQP left them
    for _ in range(max_steps):
        r = _break_residual(*best)
        J = np.empty((b.size, b.size))
        for j in range(b.size):
            trial, nit = solve_at(b + eps * np.eye(b.size)[j])
            niter += nit
            J[:, j] = (_break_residual(*trial) - r) / eps
        step = -np.linalg.solve(J, r)
        if not np.all(np.isfinite(step)) or np.any(np.diff(np.concatenate(
                [[0.0], b + step, [problem.tf]])) <= 0):
            break
        nxt, nit = solve_at(b + step)
        niter += nit
        if not nxt[1].success or np.linalg.norm(_break_residual(*nxt)) >= np.linalg.norm(r):
            break
        b, best = b + step, nxt
        if np.max(np.abs(step)) < 1e-12 * problem.tf:
            break
    slack = POLISH_COST if _arc_junctions(tr) else 1e-12
    ok = (best[1].success and best[1].fun <= res.fun + slack * abs(res.fun)
          and np.linalg.norm(_break_residual(*best)) <= first)
    return (best[0], best[1], niter) if ok else (tr, res, niter)


def _pushes_on_edges(problem, contacts, u_of_t, tf, share=0.25):
    """Whether the coarse control pushes against the edge inside every half-plane arc.

    On a boundary arc of a corridor edge the normal control vanishes; a
    coarse path that rides on the edge where the exact one only touches it
    accelerates away from the edge there (Bryson-Denham at ``a = 0.2``:
    the touch point's ``|u|`` is 2/3 of its largest). True when ``|n . u|``
    at the middle of each arc pair exceeds ``share`` of ``max |u|``: the
    touches are then tried first (measured: 8.5 s -> 0.18 s at ``a = 0.2``).
    """
    u_max = float(np.max(np.linalg.norm(u_of_t(np.linspace(0.0, tf, 201)), axis=0)))
    pairs = [(t0, t1, c) for (t0, c), (t1, c1) in zip(contacts[:-1], contacts[1:])
             if c.kind == "halfplane" and c1 is c]
    mids = [abs(float(np.asarray(c.params[:2]) @ u_of_t(np.array([(t0 + t1) / 2]))[:, 0]))
            for t0, t1, c in pairs]
    return bool(mids) and min(mids) > share * u_max


def _touches_for_arcs(contacts):
    """The contacts with each half-plane boundary arc (entry and exit) made one touch point.

    A coarse solve rides along a corridor edge between its nodes where the
    exact path only touches it (measured: Bryson-Denham at ``a = 0.2``, a
    touch at ``t = 1/2`` seen as an arc on ``[0.454, 0.546]``); a segment
    pinned to the edge at both ends then shrinks towards zero length and
    SLSQP stops at its iteration limit. Returns None if there is no such pair.
    """
    out, merged, k = [], False, 0
    while k < len(contacts):
        t, c = contacts[k]
        if (k + 1 < len(contacts) and c.kind == "halfplane"
                and contacts[k + 1][1] is c):
            out.append((0.5 * (t + contacts[k + 1][0]), c))
            merged, k = True, k + 2
            continue
        out.append((t, c))
        k += 1
    return out if merged else None


def _coarse_solve(opts, n_coarse, start):
    """The single-interval solve that locates the contacts, with rows at its dips,
    from ``start`` (a `_Start`).

    A path through a disc smaller than the coarse row spacing is feasible at
    the rows: rows at the dips deeper than CONTACT_EPS, and solve again, so
    that the contacts are found on a path that goes round the disc (measured:
    random slice #14 of the benchmark, 0.066 deep in its disc at 16 nodes; the
    segment solve from there did not converge).
    """
    h, y_of_t, u_of_t = start
    niter = refinements = 0
    extra = np.zeros(0)
    for _ in range(int(opts.max_refine) + 1):
        tr = DirectTranscription(opts.problem, Mesh(n_coarse), opts.check_points, extra)
        res, X, U, h, traj = opts.solve(tr, _Start(h, y_of_t, u_of_t))
        niter += int(res.nit)
        y_of_t, u_of_t = traj, traj.control
        t_dip, _ = _dipping_points(tr, traj, CONTACT_EPS)
        if not res.success or t_dip.size == 0:
            break
        refinements += 1
        extra = np.unique(np.concatenate([extra, 2.0 * t_dip / traj.tf - 1.0]))
    return tr, res, traj, h, niter, refinements


def _mesh_loop(opts, stages, start, contacts, auto):
    """The NLP solves of every stage with their refinement rounds, from ``start`` (a `_Start`).

    Returns ``(transcription, result, dips, niter, refinements, contacts,
    settled)``; ``settled``: the last solve converged, and (``auto``) its
    contacts stayed on their junctions with no dips and no break at the edge
    of its window (else the rounds ran out first: the NLP's breaks are not
    free at its solution, so it is no optimum of the direct problem).
    """
    h, y_of_t, u_of_t = start
    nit = refinements = 0
    free_breaks = auto
    extra_sigma = np.zeros(0)
    refined_contacts = False
    settled = False
    edge_rounds = 0  # rounds so far that ended with a break at its window's edge
    for n in stages:
        for _ in range(int(opts.max_refine) + 1):
            nodes = (_allocate(n, h, _least_nodes(contacts, h.size)) if h.size > 1 else [n])
            # an extra row next to a junction would duplicate its node row
            cut = np.cumsum(h)[:-1] / np.sum(h)
            extra_sigma = np.array([e for e in extra_sigma
                                    if np.min(np.abs(cut - e), initial=np.inf) > 0.25 * opts.gap])
            win = None
            if free_breaks and refined_contacts:
                delta = WINDOW * WINDOW_GROWTH**edge_rounds * np.sum(h)
                win = [(t - delta, t + delta) for t in np.cumsum(h)[:-1]]
            # rows near the path on the segments at the contacts, whose guess is
            # close to the solution; one interval (`segments=1`, the fallback)
            # keeps them all: it starts from a guess far from its solution
            near = _near_path(opts.problem, y_of_t, np.sum(h)) if free_breaks else None
            tr = DirectTranscription(opts.problem, Mesh(nodes, h / h.sum(), free_breaks, win),
                                     opts.check_points, _to_segments(extra_sigma, h),
                                     touches=[(j + 1, c) for j, (_, c) in enumerate(contacts)],
                                     near=near)
            res, X, U, h, traj = opts.solve(tr, _Start(h, y_of_t, u_of_t))
            nit += int(res.nit)
            y_of_t, u_of_t = traj, traj.control
            t_dip, c_dip = _dipping_points(tr, traj, 0.1 * opts.constraint_tol)
            settled = False
            if not res.success:
                break
            if auto:
                contacts, changed = _next_contacts(tr, res, (t_dip, c_dip), opts.gap)
                logger.debug("direct n=%s: J=%.12g, breaks %s, dips %s -> contacts %s",
                             tr.nodes, res.fun, np.round(np.cumsum(h)[:-1], 6),
                             np.round(t_dip, 6), [(round(t, 6), c.name) for t, c in contacts])
                at_edge = win is not None and any(
                    min(abs(b - lo), abs(hi - b)) < 1e-9 * traj.tf
                    for b, (lo, hi) in zip(np.cumsum(h)[:-1], win))
                if not changed and t_dip.size == 0 and not at_edge:
                    settled = True
                    break
                edge_rounds += bool(at_edge)
                refined_contacts = True
                extra_sigma = np.concatenate([extra_sigma, t_dip / traj.tf])
                if changed:
                    h = np.diff(np.concatenate([[0.0], [t for t, _ in contacts], [traj.tf]]))
            elif t_dip.size == 0:
                settled = True
                break
            else:
                extra_sigma = np.concatenate([extra_sigma, t_dip / traj.tf])
            refinements += 1
        logger.debug("direct n=%s: %s (nit=%d, J=%.12g, %d extra rows)",
                     tr.nodes, res.message, res.nit, res.fun, extra_sigma.size)
    return tr, res, t_dip, nit, refinements, contacts, settled


def _direct_result(problem, final, tols, started, raise_on_failure):
    """The final solve (a `_FinalSolve`) measured and judged (`build_result`) at
    tolerances ``tols``, with the costate estimates.

    ``final.settled=False``: the segments' contacts did not settle within
    ``max_refine`` rounds; the result is then not converged, whatever SLSQP says.
    """
    tr, res, settled, niter, refinements, fallback = final
    X, U, h = tr.unpack(res.x)
    lam, mu = _costates(tr, res)
    multipliers = {name: {"t": t_c, "mu": mu_c, "total": float(np.sum(mu_c))}
                   for name, (t_c, mu_c) in mu.items()}
    traj = trajectory_of(tr, X, U, h, lam)
    X_seg = np.hstack([tr.segment(k, X, U)[0] for k in range(tr.K)])
    num0 = necessary_conditions().numeric(problem, mu=0.0)
    layout = f"n={tr.n_ctrl}, {tr.K} segment{'s' if tr.K > 1 else ''}"
    if fallback:  # one interval where segments were asked for: a solve that says so
        layout += f", as {fallback}"
    message = f"{_NLP_NAMES.get(getattr(res, 'method', ''), 'NLP')} ({layout}): {res.message}"
    if not settled:
        message += ("; but the contacts did not settle on their junctions within max_refine "
                    "rounds (a break at its window's edge, or contacts re-placed)")
    return build_result(
        problem, SolverOutput(traj, "direct", bool(res.success) and settled, message,
                              H_of_y=num0.H),
        tolerances=tols, report=FailureReport(raise_on_failure),
        niter=niter, n_nodes=tr.n_ctrl, refinements=refinements,
        solve_time=time.perf_counter() - started,
        t_nodes=tr.control_times(h), x_nodes=X_seg, u_nodes=U, lam_nodes=np.hstack(lam),
        lam_control=-2.0 * (1.0 - problem.w) * U, constraint_multipliers=multipliers,
        n_segments=tr.K, segment_nodes=list(tr.nodes), breaks=np.cumsum(h)[:-1],
        free_breaks=tr.free_breaks, nlp=res,
    )
