"""One call per slice: the solution, its warm start and its cross-check.

`solve_slice` solves a slice by one method and, by default, by the other too,
and records how well the two agree (`compare_solutions`): the direct LGL
solution (`~pontryagin_cov.ocp.direct.solve_direct`) is an independent check of
the exact indirect one (`~pontryagin_cov.ocp.indirect.solve_indirect`), and a
warm start for it.

Vocabulary
----------
The same words mean the same thing across the package (`solve_slice`,
`~pontryagin_cov.coverage.planner.plan_coverage`, the CLI):

``method``
    The solver of a slice: ``'indirect'`` (Pontryagin's conditions,
    `solve_indirect`) or ``'direct'`` (LGL transcription, `solve_direct`). A
    result's ``method`` names what produced it: ``'indirect'``, ``'direct'``,
    or ``'penalty'`` (the indirect solver's penalty fallback). Which problem
    the indirect solver poses where a constraint is active (exact or penalty)
    is its ``formulation``, not a method.
``warm_start``
    The seed of the indirect solve: ``'analytic'`` (the closed-form free
    extremal, or a ``guess`` given by the caller), ``'direct'`` (the slice's
    own cold direct solution), ``'previous'`` (the previous slice's solution,
    planner only) or ``'auto'`` (planner: ``'previous'`` where two slices
    share an obstacle). A result's ``warm_start`` says which seed it actually
    got (``'analytic'``, ``'direct'``, ``'guess'``; ``'previous'`` in a plan).
``cross_check``
    As an argument: how to solve the slice by the other method too and
    compare, ``'warm'`` (the direct solve starts from the indirect solution,
    its breaks at the touch times), ``'cold'`` (an independent direct solve)
    or None (no check; ``True`` is ``'warm'``, ``False`` None). As a result
    field: that comparison, a `~pontryagin_cov.ocp.results.CrossCheck` whose
    ``mode`` says how it was made (or None). The comparison itself is
    `compare_solutions`; a plan's ``cross_check`` is the mode it used.
"""

import logging
import warnings

import numpy as np

from ..exceptions import CrossCheckWarning
from . import CROSS_CHECKS, METHODS, SLICE_WARM_STARTS
from .direct import solve_direct
from .indirect import solve_indirect
from .results import CrossCheck

__all__ = ["solve_slice", "compare_solutions", "exact_costates_at_nodes",
           "CROSS_CHECK_TOLERANCES"]

logger = logging.getLogger(__name__)

#: Default agreement thresholds of `compare_solutions`. The costate difference is
#: reported but not judged by default (``inf``): the direct costate estimate of
#: a slice with a touch point is one polynomial through the jump of ``lam``,
#: which oscillates (Gibbs) by a fraction of the jump.
CROSS_CHECK_TOLERANCES = {
    "cost_rtol": 1e-5,
    "tf_atol": 1e-3,
    "state_atol": 1e-3,
    "costate_atol": np.inf,
}

#: LGL nodes of a warm cross-check (see `solve_slice`, ``n_nodes``).
WARM_NODES = 16



#: Grid points of `compare_solutions` this close to a junction (in ``s = t / tf``) are left
#: out of the costate difference.
JUMP_BAND = 1e-6


def compare_solutions(a, b, *, n=1001, tolerances=None):
    """Agreement of two solutions of the same slice.

    Parameters
    ----------
    a, b : SliceResult
        Solutions with ``sol(t)`` returning ``y = (x, lam)``, shape (8, m),
        ``tf``, ``cost`` and ``max_hamiltonian``; ``a`` is the reference of
        the relative cost difference.
    n : int
        Points of the common normalised time grid ``s = t / tf`` in ``[0, 1]``.
    tolerances : dict, optional
        Overrides of `CROSS_CHECK_TOLERANCES` (keys ``cost_rtol``, ``tf_atol``,
        ``state_atol``, ``costate_atol``).

    Returns
    -------
    CrossCheck
        ``cost_rel_diff = |J_a - J_b| / |J_a|``, ``tf_diff = |tf_a - tf_b|``,
        the largest state and costate differences on the grid
        ``y_a(s tf_a) - y_b(s tf_b)``, both ``max |H|``, and ``agree``.

    Notes
    -----
    The grid is normalised so that solutions with slightly different final
    times are compared at the same phase of the sweep: a difference in ``tf``
    is reported once, in ``tf_diff``, not again in every state. The costates
    are compared away from the junctions (by more than `JUMP_BAND`), where
    they are continuous; a jump in the wrong place still shows where a grid
    point lies between the two junctions (not for junctions closer than the
    grid's spacing).
    """
    tol = dict(CROSS_CHECK_TOLERANCES)
    if tolerances is not None:
        unknown = set(tolerances) - set(tol)
        if unknown:
            raise ValueError(f"`tolerances` has unknown keys {sorted(unknown)}; "
                             f"expected some of {sorted(tol)}.")
        tol.update({k: float(v) for k, v in tolerances.items()})
    if int(n) < 2:
        raise ValueError(f"`n` must be at least 2, got {n!r}.")
    for name, r in (("a", a), ("b", b)):
        if not callable(getattr(r, "sol", None)) or getattr(r, "tf", None) is None:
            raise ValueError(f"`{name}` must be a solution with `sol(t)` and `tf`.")
    s = np.linspace(0.0, 1.0, int(n))
    ya = np.asarray(a.sol(s * a.tf), dtype=float)
    yb = np.asarray(b.sol(s * b.tf), dtype=float)
    cost_a, cost_b = float(a.cost), float(b.cost)
    cost_rel = abs(cost_a - cost_b) / abs(cost_a) if cost_a != 0 else abs(cost_b)
    tf_diff = abs(float(a.tf) - float(b.tf))
    dx = float(np.max(np.abs(ya[:4] - yb[:4])))
    # The costates jump at touch points: at a grid point within JUMP_BAND of a junction
    # of either solution the two may be read on opposite sides of one jump (measured: the
    # obstacle slice's touch at s = 0.5 + 2e-12 read the jump nu as a costate difference).
    smooth = np.ones(s.size, dtype=bool)
    for r in (a, b):
        for j in getattr(r.sol, "junctions", ()):
            smooth &= np.abs(s - j / float(r.tf)) > JUMP_BAND
    dlam = float(np.max(np.abs(ya[4:, smooth] - yb[4:, smooth]))) if smooth.any() else 0.0
    diffs = {"cost_rtol": cost_rel, "tf_atol": tf_diff, "state_atol": dx, "costate_atol": dlam}
    # NaN (a failed measurement) never agrees, nor does a failed solution.
    success = (bool(a.get("success", True)), bool(b.get("success", True)))
    agree = all(diffs[k] <= tol[k] for k in diffs) and all(success)
    return CrossCheck(
        cost_rel_diff=cost_rel,
        tf_diff=tf_diff,
        max_state_diff=dx,
        max_costate_diff=dlam,
        max_hamiltonian=(float(a.max_hamiltonian), float(b.max_hamiltonian)),
        agree=bool(agree),
        tolerances=tol,
        success=success,
    )


def exact_costates_at_nodes(direct, exact):
    """The costates of ``exact`` at the nodes of a direct solution, side by side with its estimates.

    Parameters
    ----------
    direct : SliceResult
        A `~pontryagin_cov.ocp.direct.solve_direct` result (``t_nodes``,
        ``segment_nodes``, ``lam_nodes``).
    exact : SliceResult
        The reference, e.g. `~pontryagin_cov.ocp.indirect.solve_indirect`'s
        exact solution, whose ``sol`` is a `~pontryagin_cov.ocp.results.Trajectory`
        with one piece per arc between contacts.

    Returns
    -------
    ndarray, shape (4, n)
        ``lam`` of ``exact`` at the times ``t_k tf_exact / tf_direct`` of the
        ``n`` nodes (the same phase ``s = t / tf`` of the sweep, as in
        `compare_solutions`), to compare with ``direct.lam_nodes``.

    Notes
    -----
    The costates jump at a contact, where a segmented direct solution has
    two nodes, the end of one segment and the start of the next. When the
    direct solution has as many segments as ``exact`` has pieces (the same
    contacts), the nodes of segment ``k`` are read on piece ``k`` of
    ``exact``, clipped to it: the end node of a segment gets the left limit,
    the start node of the next the right one, even if the direct break and
    the exact contact differ by a little. Otherwise (one interval, say) each
    node is read where its time falls, the right limit at a junction.
    """
    s = np.asarray(direct.t_nodes, dtype=float) / float(direct.tf)
    t = s * float(exact.tf)
    sol = exact.sol
    nodes = list(direct.get("segment_nodes", [s.size]))
    pieces = getattr(sol, "pieces", None)
    if pieces is None or len(nodes) != len(pieces) or len(nodes) == 1:
        return np.asarray(sol(t), dtype=float)[4:]
    seg = np.repeat(np.arange(len(nodes)), nodes)
    tau = np.clip((t - sol.starts[seg]) / sol.durations[seg], 0.0, 1.0)
    out = np.empty((4, s.size))
    for k, piece in enumerate(pieces):
        out[:, seg == k] = np.asarray(piece(tau[seg == k]), dtype=float)[4:]
    return out


def solve_slice(problem, method="indirect", *, warm_start="analytic", cross_check="warm",
                guess=None, n_nodes=None, direct_options=None, indirect_options=None,
                cross_check_tolerances=None, raise_on_failure=False):
    """Solve one slice and cross-check it with the other method.

    Parameters
    ----------
    problem : SliceProblem
    method : {'indirect', 'direct'}
        The solution returned.
    warm_start : {'analytic', 'direct'}
        Guess of the indirect solve: ``'analytic'`` (default), the indirect
        solver's own start (the closed-form free extremal, or ``guess``);
        ``'direct'``, a cold direct LGL solution solved first (when it
        succeeded), which is then also the counterpart of a cold cross-check.
        Ignored when ``method='direct'``.
    cross_check : {'warm', 'cold'} or None
        Solve by the other method too and attach the comparison as
        ``result.cross_check``. ``'warm'`` (default): the direct solve starts
        from the indirect solution, with its segment breaks at the indirect
        touch times (``solve_direct(..., contacts='guess')``); ``'cold'``:
        the direct solve starts from the closed form and finds the contacts by
        its own coarse solve, independently of the indirect one. ``None`` (or
        ``False``): no cross-check; ``True`` is ``'warm'``. With ``warm_start='direct'`` or
        ``method='direct'`` the direct solve is cold whatever the mode, and
        the indirect check of a direct solution starts from it. See Notes.
    guess : SliceResult or object with ``sol(t)`` and ``tf``, optional
        Initial guess of the indirect solve with ``warm_start='analytic'``
        (e.g. the previous sweep's solution mapped into this slice's frame).
    n_nodes : int or sequence of int, optional
        LGL nodes of the direct solve. Default: 40 for a cold solve, 16 for
        a warm one. Every arc of the exact extremal is a cubic, which an LGL
        segment holds exactly, and a warm solve has its segments at the
        contacts from the start: its nodes only carry the keep-out rows
        (measured on the 40 slices of the report's Case 2: 16 nodes agree
        with the indirect solutions to the same 8e-12 in J as 40, in a
        quarter of the time; `benchmarks/bench_plan.py`).
    direct_options, indirect_options : dict, optional
        Further keyword arguments of `solve_direct` and `solve_indirect`.
    cross_check_tolerances : dict, optional
        Overrides of `CROSS_CHECK_TOLERANCES`.
    raise_on_failure : bool
        Raise `~pontryagin_cov.exceptions.SliceFailure` if the returned solution
        failed (the auxiliary one only reports).

    Returns
    -------
    SliceResult
        The solution by ``method``, with ``warm_start`` (``'direct'``,
        ``'guess'`` or ``'analytic'``: what the indirect solve started from),
        ``cross_check`` (a `CrossCheck` whose ``mode`` says how the
        counterpart was solved, or ``None``) and ``counterpart`` (the other
        method's `SliceResult`, or ``None``).

    Warns
    -----
    CrossCheckWarning
        When the two solutions disagree beyond the tolerances, or one failed.

    Notes
    -----
    What the two modes prove. A **warm** check solves the LGL transcription,
    an independent discretisation with its own KKT multipliers, from the
    indirect solution: it agrees only if that solution is feasible at every
    node and check point and no feasible descent direction of the NLP exists
    there, i.e. the indirect extremal is a local optimum of the direct problem
    with the same contact structure (breaks free, contacts that move off
    their junctions re-placed). A **cold** check also proves that an
    independent search, which knows nothing of the indirect solution, finds
    the same contacts on the same sides of the discs, the same local
    optimum. A warm check cannot detect an indirect extremal that is a local
    optimum of another contact structure, e.g. a costlier side of a disc.

    Examples
    --------
    >>> from pontryagin_cov import SliceProblem
    >>> from pontryagin_cov import solve_slice
    >>> res = solve_slice(SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], w=0.5), n_nodes=20)
    >>> res.method, res.cross_check.mode, res.cross_check.agree
    ('indirect', 'warm', True)
    """
    if method not in METHODS:
        raise ValueError(f"`method` must be one of {METHODS}, got {method!r}.")
    if warm_start not in SLICE_WARM_STARTS:
        raise ValueError(f"`warm_start` must be one of {SLICE_WARM_STARTS}, got {warm_start!r}.")
    cross_check = _cross_check_mode(cross_check)
    if guess is not None and (warm_start == "direct" or method == "direct"):
        raise ValueError("`guess` seeds the indirect solve of method='indirect' with "
                         "warm_start='analytic'; the direct warm start makes its own.")
    for name, opts in (("direct_options", direct_options), ("indirect_options", indirect_options)):
        if opts is not None and not isinstance(opts, dict):
            raise ValueError(f"`{name}` must be a dict of keyword arguments, got {opts!r}.")
        if opts and ({"raise_on_failure", "guess", "contacts"} & set(opts)):
            raise ValueError(f"`{name}` must not set `raise_on_failure`, `guess` or `contacts`.")
    dopts = dict(direct_options or {})
    iopts = dict(indirect_options or {})

    mode = cross_check
    cold_nodes = 40 if n_nodes is None else n_nodes
    if method == "direct":
        main = solve_direct(problem, cold_nodes, raise_on_failure=raise_on_failure, **dopts)
        other = None
        if cross_check:
            mode = "cold"
            other = solve_indirect(problem, guess=main if main.success else None, **iopts)
    else:
        direct = None
        if warm_start == "direct":
            direct = solve_direct(problem, cold_nodes, **dopts)
            if direct.success:
                guess = direct
            else:
                logger.info("direct warm start failed (%s); indirect from the closed form",
                            direct.message)
        main = solve_indirect(problem, guess=guess, raise_on_failure=raise_on_failure, **iopts)
        main["warm_start"] = ("direct" if direct is not None and guess is direct
                              else "guess" if guess is not None else "analytic")
        if direct is not None:  # the direct warm start was this solve's first stage
            main["attempts"] = ([("direct warm start", direct.attempts[-1][1])]
                                + list(main.get("attempts", ())))
        other = direct
        if cross_check and direct is not None:
            mode = "cold"
        elif cross_check == "warm" and main.success:
            other = solve_direct(problem, WARM_NODES if n_nodes is None else n_nodes,
                                 guess=main, contacts="guess", **dopts)
        elif cross_check:
            # a failed indirect solution knows nothing worth starting from
            mode = "cold"
            other = solve_direct(problem, cold_nodes, **dopts)

    main["counterpart"] = other if cross_check else None
    main["cross_check"] = None
    if cross_check:
        cc = compare_solutions(main, other, tolerances=cross_check_tolerances)
        cc.mode = mode
        main["cross_check"] = cc
        _warn_if_disagree(main, other, cc)
    return main


def _cross_check_mode(value):
    """``'warm'``, ``'cold'`` or ``None`` from a `cross_check` argument (``True`` is ``'warm'``)."""
    if value is True:
        return "warm"
    if value is False or value is None:
        return None
    if value not in CROSS_CHECKS:
        raise ValueError(f"`cross_check` must be 'warm', 'cold', None, True or False, got {value!r}.")
    return value


def _warn_if_disagree(main, other, cc):
    """A `CrossCheckWarning` when a cross-check has no verdict or disagrees."""
    if not all(cc.success):
        failed = [r for r in (main, other) if not r.success]
        warnings.warn(
            "no cross-check verdict: the " + " and the ".join(
                f"{r.method} solve failed ({r.message})" for r in failed),
            CrossCheckWarning,
            stacklevel=3,
        )
    elif not cc.agree:
        warnings.warn(
            f"{main.method} and {other.method} solutions disagree ({cc.mode} check): "
            f"rel. dJ = {cc.cost_rel_diff:.3g}, dtf = {cc.tf_diff:.3g}, "
            f"max dx = {cc.max_state_diff:.3g}, max dlam = {cc.max_costate_diff:.3g} "
            f"(tolerances {cc.tolerances})",
            CrossCheckWarning,
            stacklevel=3,
        )
