"""Result types: `Trajectory`, `SliceResult`, `Arc`, `CrossCheck`.

Results mimic `scipy.optimize.OptimizeResult`: attribute access, ``success``,
``status`` and ``message``; non-convergence is reported, never hidden.

A slice result's ``message`` is one sentence of at most about
`MESSAGE_LIMIT` characters: what was found, or what failed and why. The log
of every stage its solver tried is ``attempts``, a list of ``(stage,
outcome)`` pairs of strings (`reasons_phrase` and `with_reason` keep both short).
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import OptimizeResult

__all__ = ["Trajectory", "SliceResult", "Arc", "CrossCheck", "bvp_trajectory", "MESSAGE_LIMIT",
           "reasons_phrase", "with_reason", "prefixed_attempts"]

#: A result's ``message`` stays within about this many characters (`with_reason`).
MESSAGE_LIMIT = 200


def reasons_phrase(reasons, shown=1):
    """Many failure reasons as one short phrase: the first ``shown`` distinct ones, counted.

    ``['a', 'b', 'a']`` -> ``'a (2 of 3), and 1 other reason'``; one reason
    once is itself, none is ``''``.

    Parameters
    ----------
    reasons : sequence of str
        In the order they arose (the first distinct ones are named).
    shown : int
        How many distinct reasons are named.

    Returns
    -------
    str
    """
    counts = {}
    for r in reasons:
        counts[r] = counts.get(r, 0) + 1
    total = sum(counts.values())
    parts = [r if n == total == 1 else f"{r} ({n} of {total})"
             for r, n in list(counts.items())[:shown]]
    rest = len(counts) - shown
    if rest > 0:
        parts.append(f"and {rest} other reason{'s' if rest > 1 else ''}")
    return ", ".join(parts)


def with_reason(head, reason, limit=MESSAGE_LIMIT):
    """``'head (reason)'`` if that fits in ``limit`` characters, else ``head``.

    A sentence keeps its reason only where it stays short; the reason is kept
    in full in the result's ``attempts`` anyway.

    Parameters
    ----------
    head : str
        What happened (kept in any case).
    reason : str
        Why (``''``: none).
    limit : int
        Largest length of the sentence with its reason.

    Returns
    -------
    str
    """
    full = f"{head} ({reason})" if reason else head
    return full if len(full) <= limit else head


def prefixed_attempts(results, names):
    """The ``attempts`` of several results as one list, each stage prefixed by its
    part's name (``'segment 2: lateral seed'``).

    Parameters
    ----------
    results : sequence of SliceResult
        The parts of a composite result (segments of a sweep, legs of a turn).
    names : sequence of str
        The name of each part.

    Returns
    -------
    list of (str, str)
    """
    return [(f"{name}: {stage}", outcome) for name, res in zip(names, results)
            for stage, outcome in res.get("attempts", ())]


class Trajectory:
    """A solution in physical time, stitched from pieces on ``[0, 1]``.

    Each piece ``k`` spans ``[starts[k], starts[k] + durations[k]]`` and is given by
    a callable ``piece(tau)`` returning the stacked state-costate ``y`` with
    shape (8, m) for ``tau`` in ``[0, 1]``. Calling the trajectory with times
    ``t`` (shape (m,)) returns ``y`` with shape (8, m); at a junction the right
    limit is returned.

    Parameters
    ----------
    pieces : list of callable
    durations : array_like, shape (k,)
    knots : list of ndarray, optional
        Mesh points of each piece in ``tau``, used for exact piecewise quadrature.
    control : callable, optional
        ``control(t)`` returning ``u`` with shape (2, m), for solutions whose
        control is not the optimal control law of the costates (direct ones).
    """

    def __init__(self, pieces, durations, knots=None, control=None):
        self.control = control
        self.pieces = list(pieces)
        self.durations = np.asarray(durations, dtype=float)
        self.starts = np.concatenate([[0.0], np.cumsum(self.durations)[:-1]])
        self.tf = float(np.sum(self.durations))
        if knots is None:
            knots = [np.array([0.0, 1.0])] * len(self.pieces)
        self.knots = [np.asarray(k, dtype=float) for k in knots]

    @property
    def junctions(self):
        """Times where one piece ends and the next begins, shape (k - 1,)."""
        return self.starts[1:].copy()

    @property
    def breaks(self):
        """All mesh points in physical time, sorted, including 0 and tf."""
        pts = [s + d * k for s, d, k in zip(self.starts, self.durations, self.knots)]
        return np.unique(np.concatenate(pts + [[0.0, self.tf]]))

    def piece_index(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = np.searchsorted(self.starts, t, side="right") - 1
        return np.clip(idx, 0, len(self.pieces) - 1)

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        idx = self.piece_index(t)
        out = np.empty((8, t.size))
        for k in np.unique(idx):
            sel = idx == k
            tau = (t[sel] - self.starts[k]) / self.durations[k]
            out[:, sel] = self.pieces[k](np.clip(tau, 0.0, 1.0))
        return out

    def limits(self, k):
        """``(y(t_k-), y(t_k+))`` at junction ``k`` (between piece k and k + 1)."""
        left = self.pieces[k](np.array([1.0]))[:, 0]
        right = self.pieces[k + 1](np.array([0.0]))[:, 0]
        return left, right


def bvp_trajectory(res):
    """The `Trajectory` of a one-arc `solve_bvp` solution with ``p = [tf]``.

    Parameters
    ----------
    res : scipy.integrate._bvp.BVPResult
    """
    return Trajectory([res.sol], [float(res.p[0])], knots=[res.x])


@dataclass
class Arc:
    """One arc or junction of a constrained extremal.

    Attributes
    ----------
    kind : {'free', 'touch', 'boundary'}
        An unconstrained arc, an interior touch point, or a boundary arc.
    t_start, t_end : float
        Times of the arc (equal for a touch point).
    constraint : str or None
        Name of the active constraint, e.g. ``'obstacle 0'``.
    multiplier : float or None
        The jump multiplier ``nu >= 0`` of a touch point:
        ``lam(t1+) = lam(t1-) + nu * grad g``.
    """

    kind: str
    t_start: float
    t_end: float
    constraint: object = None
    multiplier: object = None


class SliceResult(OptimizeResult):
    """Solution of one slice, indirect or direct.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Output times in seconds, from 0 to ``tf``.
    x : ndarray, shape (4, m)
        States at ``t``.
    u : ndarray, shape (2, m)
        Controls at ``t``.
    lam : ndarray, shape (4, m)
        Costates at ``t`` (estimates for the direct method).
    tf : float
        Final time.
    cost : float
        ``J = int w + (1 - w)|u|^2 dt`` of the original problem (no penalty).
    energy : float
        ``int |u|^2 dt``.
    hamiltonian : ndarray, shape (m,)
        H along ``t`` for the formulation that was solved.
    max_hamiltonian : float
        ``max |H|`` on a dense grid (free ``tf``: ``H = 0`` along the
        optimum), or ``max |H(t) - H(tf)|`` for a fixed ``tf`` (H constant).
    hamiltonian_level : float
        ``H(tf)``: 0 at a free-final-time optimum, the constant value of H
        for a fixed ``tf``.
    max_violation : float
        Largest constraint violation (a distance) on a dense grid of at least
        2000 points, refined near each minimum.
    success : bool
    status : int
        A code of `~pontryagin_cov.exceptions.SLICE_MESSAGES`: ``SUCCESS`` (0),
        ``NOT_CONVERGED`` (1), ``CONSTRAINT_VIOLATED`` (2), ``TIME_REVERSED``
        (3), ``HAMILTONIAN_FAILED`` (4), ``INFEASIBLE`` (6: no passage, found
        geometrically).
    message : str
        One sentence (at most about `MESSAGE_LIMIT` characters): what was
        found, or what failed and why.
    attempts : list of (str, str)
        Every stage the solver tried, in order, with its outcome in a short
        phrase: ``('lateral seed', '3 side choice(s) ...')``, ``('exact solve
        from the free seed', 'verified: exact multi-arc extremal')``. A
        success ends with the stage that verified; a failure that ran out of
        time with the stage it stopped in.
    method : str
        ``'indirect'`` (exact, possibly multi-arc), ``'penalty'``, or ``'direct'``.
    niter : int
        Newton iterations (summed over continuation steps).
    n_nodes : int
        Mesh nodes of the final solve.
    continuation_steps : int
        Penalty continuation steps taken (0 for an inactive constraint set).
    arcs : list of Arc
        Arc structure of an exact constrained solution (empty when free).
    sol : Trajectory or callable
        ``sol(t)`` returns ``y = (x, lam)``, shape (8, len(t)).
    solve_time : float
        Wall time in seconds.
    """

    def __repr__(self):
        # A short, always-printable form (OptimizeResult's repr would dump
        # every array and fails on empty dicts).
        def fmt(key):
            v = self.get(key)
            return f"{v:.10g}" if isinstance(v, float) else repr(v)

        keys = ("method", "success", "status", "tf", "cost", "max_violation", "max_hamiltonian")
        return "SliceResult(" + ", ".join(f"{k}={fmt(k)}" for k in keys) + ")"

    def summary(self):
        """The headline numbers as a plain dict (for printing and JSON)."""
        return {
            "method": self.get("method"),
            "success": bool(self.success),
            "status": int(self.status),
            "message": self.message,
            "attempts": [list(a) for a in self.get("attempts", ())],
            "tf": float(self.tf),
            "cost": float(self.cost),
            "energy": float(self.energy),
            "max_hamiltonian": float(self.max_hamiltonian),
            "max_violation": float(self.max_violation),
            "niter": int(self.get("niter", 0)),
            "n_nodes": int(self.get("n_nodes", 0)),
            "continuation_steps": int(self.get("continuation_steps", 0)),
            "solve_time": float(self.get("solve_time", float("nan"))),
            "arcs": [
                {
                    "kind": a.kind,
                    "t_start": a.t_start,
                    "t_end": a.t_end,
                    "constraint": a.constraint,
                    "multiplier": a.multiplier,
                }
                for a in self.get("arcs", [])
            ],
        }


@dataclass
class CrossCheck:
    """Agreement of two solutions of the same slice (indirect vs direct).

    Attributes
    ----------
    cost_rel_diff : float
        ``|J_a - J_b| / |J_a|``.
    tf_diff : float
        ``|tf_a - tf_b|``.
    max_state_diff, max_costate_diff : float
        Largest absolute difference on a common normalised time grid.
    max_hamiltonian : (float, float)
        ``max |H|`` of each solution.
    agree : bool
        Whether both solutions succeeded and every difference is within its
        tolerance.
    tolerances : dict
    success : (bool, bool)
        Whether each solution succeeded: a failed counterpart is reported as
        such, not as a disagreement of two solutions.
    mode : {'warm', 'cold'} or None
        How the counterpart was solved (`~pontryagin_cov.ocp.crosscheck.solve_slice`):
        ``'cold'``, independently from the closed form with its own search
        for the contacts; ``'warm'``, from the other solution with its
        segment breaks at that solution's contacts. ``None`` when the two
        solutions were compared as given (`~pontryagin_cov.ocp.crosscheck.compare_solutions`).
    """

    cost_rel_diff: float
    tf_diff: float
    max_state_diff: float
    max_costate_diff: float
    max_hamiltonian: tuple
    agree: bool
    tolerances: dict = field(default_factory=dict)
    success: tuple = (True, True)
    mode: object = None
