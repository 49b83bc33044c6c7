"""`solve_indirect`: a slice solved by the indirect method with `solve_bvp`.

The route, for a slice with constraints:

0. with a guess (a direct solution, say), the exact solve seeded by the
   guess's contacts;
1. the free (unconstrained) extremal, from the closed-form guess; if it
   violates no constraint on a dense grid, it is the answer, with no
   continuation at all;
2. otherwise the exact constrained extremal: the trajectory is split at the
   touch points into arcs, each mapped onto ``[0, 1]`` and stacked into one
   `solve_bvp` system with the arc durations and the jump multipliers as
   unknown parameters (`~pontryagin_cov.ocp.multiarc.MultiArcBVP`). Its
   contacts and its initial mesh come first from the lateral seed (the free
   extremal bent round the discs by a spline QP, `~pontryagin_cov.ocp.lateral`;
   its contacts are the QP's active bounds), then from the free extremal
   itself (where it cuts into a constraint most deeply,
   `~pontryagin_cov.ocp.contacts.detect_contacts`),
   and the active set is updated until the solution is verified: every
   multiplier ``nu >= 0``, no constraint violated anywhere (dense check),
   ``H = 0`` on every arc;
3. if that fails, a cold direct LGL solve (`~pontryagin_cov.ocp.direct`,
   two contact refinement rounds) seeds the multi-arc problem, and where it
   rides on a circle over an interval, the boundary-arc problem of
   `pontryagin_cov.ocp.boundary` (`_Route.exact_from_direct`); on a long
   slice whose discs lie in short stretches, first a direct solve on those
   stretches only (`~pontryagin_cov.ocp.windows`); a direct seed whose
   iterates run away from the free extremal is solved again from the
   lateral seed, where there is one;
4. if that fails, the penalty formulation (`NumericConditions` with
   ``mu > 0``) is solved by continuation on ``mu`` (`~pontryagin_cov.ocp.penalty`,
   stopped when it stalls); its solution seeds the exact problem again;
5. if that fails too, the penalty solution itself is returned (carried on to
   ``penalty_tol`` on at most `PENALTY_MAX_NODES` nodes), marked
   ``method='penalty'``, with its measured violation, and judged as an exact
   result would be: a success only within ``constraint_tol``, otherwise
   status 2 (measured: the continuation stalls near 1e-4 and never reaches
   1e-6, so such a fallback is a reported failure, never a success).

The stages are `_Route.free_extremal`, `_Route.exact_from`,
`_Route.exact_from_direct` and `_penalty_route`; every result of the route
is judged by `~pontryagin_cov.ocp.verify.build_result` (`_Route.result`).
Each stage, a seed or a solve from one, leaves its outcome in the route's
``attempts`` (`_Route.tried`), which the result carries: its ``message`` is
one sentence (what was found, or what failed and why), ``attempts`` the log.
"""

import logging
import time
import warnings
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_bvp

from .._text import plural
from ..exceptions import INFEASIBLE, SLICE_MESSAGES, ConvergenceWarning
from . import budget
from .conditions import necessary_conditions
from .contacts import detect_contacts
from .guess import free_extremal, guess_trajectory, initial_mesh
from .multiarc import MultiArcBVP, solve_structures
from .penalty import MuSchedule, penalty_continuation
from .problem import SliceProblem
from .results import Trajectory, bvp_trajectory, with_reason
from .verify import (FailureReport, SolverOutput, Tolerances, attempt_outcome, build_result,
                     dense_violation, no_passage_message, report_failure)

__all__ = ["solve_indirect", "MultiArcBVP", "penalty_continuation", "FORMULATIONS"]

logger = logging.getLogger(__name__)

#: Values of `solve_indirect`'s ``formulation``.
FORMULATIONS = ("auto", "exact", "penalty")
SEED_VIOLATION = 5e-3  # penalty continuation stops here when it only seeds the exact solve
GUESS_BAND = 1e-4  # a guess's constraint counts as touched within this distance
PENALTY_MAX_NODES = 5000  # mesh limit of the penalty fallback (`_continue_penalty`)
#: `solve_bvp` tolerance of the steps of a penalty solution asked for (``formulation='penalty'``).
#: Measured on the obstacle slice: at every mu from 1e2 to 1e10 its J (to 10 digits) and its
#: violation (to 4) are those of steps at 1e-5 and 1e-6, on 5-8 times fewer nodes (mu = 1e8:
#: 1673 nodes against 13737 at 1e-6, where mu = 1e9 overran the 20000-node mesh limit, so a
#: solve at 1e-6 stopped at 1.3e-4 > penalty_tol after 17 s); max |H| stays below 1e-10.
PENALTY_STEP_TOL = 1e-4
DIRECT_SEED_REFINE = 2  # contact refinement rounds of the direct seed (`_Route.exact_from_direct`)
#: The direct seeds of `_Route.exact_from_direct`, cheapest first.
DIRECT_SEEDS = ({"n_nodes": 16, "segments": 1}, {"n_nodes": 40, "segments": 1},
                {"n_nodes": 40, "segments": "auto"})
DIRECT_SEED_ITER = 150  # SLSQP iterations per NLP of a direct seed
#: The direct seeds of `_Route.exact_from_geometric`, each started from the geometric seed.
GEOMETRIC_SEEDS = ({"n_nodes": 24, "segments": 1}, {"n_nodes": 40, "segments": "auto"},
                   {"n_nodes": 40, "segments": 1})
GEOMETRIC_BUDGET = 3.0  # CPU seconds of `_Route.exact_from_geometric`, within the solve's own
#: How many of the cold `DIRECT_SEEDS` come before the geometric ones: fewer
#: where the free extremal turns back along its chord
#: (`~pontryagin_cov.ocp.geometric.turns_back`), a poor seed for a whole-path
#: solve. Measured on the hard and tail slices of ``benchmarks/bench_tail.py``
#: (the 33 cases above 0.4 s, one process, CPU time): the geometric stage after
#: the first cold seed (16 nodes) everywhere, 34.6 s in all and 4 cases above
#: 2 s; after the second everywhere, 51.2 s and 10 above 2 s. Before the first,
#: it found dearer extremals where the 16-node seed verifies (hard case 117: J
#: 5.1433 against 4.2505). After the first, where the 40-node cold seed verifies
#: it ran first and cost more (tail case 273, whose free extremal does not turn
#: back: 1.7 s -> 6.3 s, the same J).
GEOMETRIC_AFTER = {"turns back": 1, "goes on": 2}
SEED_COST_RATIO = 100.0  # a direct seed's J above this times the free extremal's: a runaway iterate
SEED_TF_RATIO = 20.0  # a direct seed's tf off the free extremal's by more than this factor: the same
EXACT_DIP = 1e-9  # a touch-point extremal entering a touched circle deeper than this needs a boundary arc
BOUNDARY_MAX_NODES = 600  # mesh limit of the boundary-arc BVP (a verified one needs ~200; measured: with
# 600 instead of 2000 the 300 tail cases and the 40 x 40 field's slices keep every verdict and J, and a failing
# solve that grew to 2000 nodes, 0.5 s of tail case 98, stops sooner)
TIME_BUDGET = 8.0  # default CPU seconds of one `solve_indirect` (see `pontryagin_cov.ocp.budget`)


def _closed_form_trajectory(problem):
    ext = free_extremal(problem)
    return Trajectory([lambda tau: ext(tau * ext.tf)], [ext.tf])


def solve_indirect(problem, guess=None, *, formulation="auto", tol=1e-8, max_nodes=20000,
                   constraint_tol=1e-6, hamiltonian_tol=1e-6, penalty_tol=1e-4,
                   time_budget=TIME_BUDGET, raise_on_failure=False):
    """Solve one slice by the indirect method.

    Parameters
    ----------
    problem : SliceProblem
    guess : SliceResult or object with ``sol(t)`` and ``tf``, optional
        A solution of the same slice (a direct one, say) that seeds the
        constrained solve: its contacts (constraints within ``1e-4``) give
        the arc structure and its states and costates the initial mesh. The
        free extremal itself always starts from its closed form, with which
        it converges in one Newton iteration; where the guess's structure
        does not verify, the route goes on as without a guess.
    formulation : {'auto', 'exact', 'penalty'}
        Which problem is solved where a constraint is active. ``'auto'`` and
        ``'exact'`` return the exact (multi-arc) extremal; ``'auto'`` falls
        back to the penalty solution, marked ``method='penalty'``, where the
        exact solve fails, ``'exact'`` then reports failure. ``'penalty'``
        returns the penalty solution (for comparison and teaching).
    tol : float
        `solve_bvp` residual tolerance of the free and the exact solves
        (the penalty continuation's steps use ``1e-4``, `PENALTY_STEP_TOL`;
        those of the fallback of ``'auto'`` carried on to ``penalty_tol``, ``1e-6``).
    max_nodes : int
        `solve_bvp` mesh limit.
    constraint_tol : float
        Accepted violation of the exact solution (a distance).
    hamiltonian_tol : float
        Accepted ``max |H|``.
    penalty_tol : float
        Violation the penalty continuation aims at, and the accepted one of a
        penalty solution asked for (``formulation='penalty'``): a penalty
        solution is infeasible by nature (its violation falls like
        ``mu^(-2/5)``, and its J lies below the exact one by about
        ``nu * violation``), so it is judged at this tolerance of its own,
        and its result says so (``max_violation``, ``violation_tol``, the
        tolerance it was judged at, ``penalty_weight``, ``penalty_history``
        of ``(mu, violation, nodes)``). Measured on the obstacle slice: ``mu = 1e9``,
        violation 9.3e-5, J 3.44362191 against the exact 3.44362847, in
        eight steps. The fallback of ``'auto'`` is judged at
        ``constraint_tol``, as an exact result.
    time_budget : float or None
        CPU seconds (of the process) the solve may take, 8 by default;
        when they run out the solve stops and returns a failure (status 1)
        whose message names the budget and the stage it stopped in (its
        ``attempts`` end with that stage), so that
        a slice that cannot be answered fails fast instead of running on.
        ``None``: no budget. Each `solve_bvp` also has a deterministic work
        budget (`pontryagin_cov.ocp.budget`), independent of this one.
    raise_on_failure : bool
        Raise `~pontryagin_cov.exceptions.SliceFailure` instead of returning
        ``success=False``.

    Returns
    -------
    SliceResult
        ``method`` is ``'indirect'`` for an exact extremal (``arcs`` lists its
        touch points and multipliers, empty when no constraint is active) or
        ``'penalty'``. ``seed`` tells what seeded the exact solve.
        ``message`` is one sentence; ``attempts`` lists every stage tried
        with its outcome, ``(stage, outcome)``, the last one the stage that
        gave the result.

    Examples
    --------
    >>> from pontryagin_cov import SliceProblem, solve_indirect
    >>> res = solve_indirect(SliceProblem([0, 0, 0, 0], [10, 0, 0, 0], w=0.5))
    >>> round(res.tf, 6)   # (36 (1 - w) L^2 / w)^(1/4) = 60^(1/2)
    7.745967
    """
    _check_args(problem, formulation, {"tol": tol, "constraint_tol": constraint_tol,
                                       "hamiltonian_tol": hamiltonian_tol,
                                       "penalty_tol": penalty_tol}, max_nodes, time_budget)
    route = _Route(problem, tol, max_nodes, Tolerances(hamiltonian=hamiltonian_tol,
                                                       constraint=constraint_tol),
                   raise_on_failure)
    with budget.time_budget(time_budget):
        try:
            return _solve_route(route, problem, guess, formulation, penalty_tol,
                                hamiltonian_tol)
        except budget.OutOfTime:
            pass
    message = (f"time budget of {time_budget:g} s (CPU) ran out in the "
               f"{route.stage}{route.after_attempts()}")
    return route.result(SolverOutput(_closed_form_trajectory(problem), "indirect", False, message),
                        _Bookkeeping(n_nodes=0), outcome="the time budget ran out")


def _solve_route(route, problem, guess, formulation, penalty_tol, hamiltonian_tol):
    """The stages of `solve_indirect`, in order (see the module notes)."""
    blocking = problem.blocking_obstacles()
    if blocking:
        route.stage = "passage check"
        return route.result(SolverOutput(_closed_form_trajectory(problem), "indirect", False,
                                         no_passage_message(problem, blocking), INFEASIBLE),
                            _Bookkeeping(n_nodes=0))
    # The free extremal always starts from its closed form: the free problem's
    # H = 0 condition has several roots (tf < 0 among them), and the closed
    # form picks the optimal one. A guess seeds the constrained solve instead.
    seed_guess = guess_trajectory(guess) if guess is not None else None
    res, free = route.free_extremal()
    if not res.success or res.p[0] <= 0:
        return route.result(SolverOutput(free, "indirect", res.success,
                                         f"free extremal: {res.message}"),
                            _Bookkeeping(n_nodes=res.x.size))
    checked = dense_violation(problem, free, free.tf)
    if checked[0] <= route.tolerances.constraint and formulation != "penalty":
        return route.result(SolverOutput(free, "indirect", True,
                                         "free extremal: no constraint active", violation=checked),
                            _Bookkeeping(n_nodes=res.x.size))
    route.tried(_violated(checked))
    if formulation != "penalty":
        if seed_guess is not None:
            found = route.exact_from("guess", seed_guess, GUESS_BAND, label="guess")
            if found is not None:
                return found
        found = route.exact_from_lateral()
        if found is not None:
            return found
        found = route.exact_from("free", free, 0.0)
        if found is not None:
            return found
        found = route.exact_from_direct()
        if found is not None:
            return found
    return _penalty_route(route, res, free, formulation, penalty_tol, hamiltonian_tol)


def _violated(checked):
    """The free extremal's outcome: the constraint it violates most, and by how much."""
    bad = sorted((d, name) for name, (d, _) in checked[1].items() if d < 0)
    if not bad:
        return "violates no constraint"
    more = f" (and {len(bad) - 1} more constraint(s))" if len(bad) > 1 else ""
    return f"violates {bad[0][1]} by {-bad[0][0]:.3g}{more}"


def _check_args(problem, formulation, tolerances, max_nodes, time_budget):
    """Refuse bad arguments of `solve_indirect`, naming them (``tolerances``: name -> value,
    each a positive finite number)."""
    if not isinstance(problem, SliceProblem):
        raise TypeError(f"`problem` must be a SliceProblem, got {type(problem).__name__}.")
    if formulation not in FORMULATIONS:
        raise ValueError(f"`formulation` must be one of {FORMULATIONS}, got {formulation!r}.")
    for name, v in tolerances.items():
        if not isinstance(v, (int, float, np.floating, np.integer)) or isinstance(v, bool):
            raise TypeError(f"`{name}` must be a number, got {v!r}.")
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"`{name}` must be positive and finite, got {v!r}.")
    if not isinstance(max_nodes, (int, np.integer)) or isinstance(max_nodes, bool):
        raise TypeError(f"`max_nodes` must be an integer, got {max_nodes!r}.")
    if max_nodes < 41:
        raise ValueError(f"`max_nodes` must be at least 41 (the initial mesh), got {max_nodes}.")
    if time_budget is not None:
        if not isinstance(time_budget, (int, float, np.floating, np.integer)) or isinstance(
                time_budget, bool):
            raise TypeError(f"`time_budget` must be a number or None, got {time_budget!r}.")
        if not (np.isfinite(time_budget) and time_budget > 0):
            raise ValueError(f"`time_budget` must be positive and finite, got {time_budget!r}.")


class _Bookkeeping(NamedTuple):
    """The fields every result of a `_Route` records: the final mesh's ``n_nodes``,
    ``niter`` (None: the route's count so far), ``continuation_steps``,
    the ``arcs`` of an exact extremal, and its ``seed``."""

    n_nodes: int
    niter: int = None
    continuation_steps: int = 0
    arcs: tuple = ()
    seed: str = "none"


class _Route:
    """One indirect solve in progress: what every result of the route shares.

    ``niter`` sums the Newton iterations of every stage so far; ``attempts``
    logs each stage tried with its outcome, ``(stage, outcome)`` (`tried`),
    and ``stage`` names the one in progress (where a time budget that runs
    out stops it). Every result of the route carries the log (`finish`).
    """

    def __init__(self, problem, tol, max_nodes, tolerances, raise_on_failure):
        self.problem = problem
        self.nc = necessary_conditions()  # derived once per process, not part of the solve time
        self.started = time.perf_counter()
        self.num0 = self.nc.numeric(problem, mu=0.0)
        self.tol, self.max_nodes = tol, max_nodes
        self.tolerances = tolerances
        self.raise_on_failure = raise_on_failure
        self.niter = 0
        self.attempts = []
        self.free = None  # the free extremal's trajectory, once solved
        self.lateral = None  # the lateral seed, once found (`exact_from_lateral`)
        self.stage = "free extremal"

    def tried(self, outcome):
        """Log the outcome of the stage in progress, a short phrase, in ``attempts``."""
        self.attempts.append((self.stage, outcome))

    def after_attempts(self):
        """``', after N attempts without a verified extremal'`` (``''`` before any)."""
        n = len(self.attempts)
        return f", after {plural(n, 'attempt')} without a verified extremal" if n else ""

    def result(self, output, kept, *, tolerances=None, outcome=None, log=True, **extra):
        """`build_result` of ``output`` (a `SolverOutput`; one without a Hamiltonian of
        its own is judged by the free problem's) with the route's shared fields
        (``kept``, a `_Bookkeeping`), at the route's tolerances unless
        ``tolerances``; finished by `finish` (``outcome``, ``log``: see there)."""
        if output.H_of_y is None:
            output = output._replace(H_of_y=self.num0.H)
        res = build_result(
            self.problem, output, tolerances=tolerances or self.tolerances,
            report=FailureReport(warn=False),
            niter=self.niter if kept.niter is None else kept.niter, n_nodes=kept.n_nodes,
            continuation_steps=kept.continuation_steps, arcs=list(kept.arcs), seed=kept.seed,
            solve_time=time.perf_counter() - self.started, attempts=[], **extra)
        return self.finish(res, output.message, outcome, log)

    def finish(self, res, note, outcome=None, log=True):
        """A result of the route: the stage in progress logged (``log``) with ``outcome``
        (default ``'verified: note'``, or the failure's message), the log kept as
        ``res.attempts``, and a failure reported (raised or warned, `report_failure`)."""
        if log:
            self.tried(outcome or attempt_outcome(res.status, note, res.message))
        res["attempts"] = list(self.attempts)
        return report_failure(res, raise_on_failure=self.raise_on_failure, stacklevel=5)

    def free_extremal(self):
        """Stage 1: the free extremal from its closed form; ``(solve_bvp result, trajectory)``."""
        num0 = self.num0
        self.stage = "free extremal"
        tau, y, p = initial_mesh(self.problem, None)
        with budget.quiet_iterates():
            res = budget.finite_or_failed(solve_bvp(
                num0.fun, num0.bc, tau, y, p, fun_jac=num0.fun_jac, bc_jac=num0.bc_jac,
                tol=self.tol, max_nodes=self.max_nodes))
        self.niter += res.niter
        self.free = bvp_trajectory(res)
        return res, self.free

    def exact_from(self, name, seed, band, steps=0, contacts=None, label=None):
        """Stage 2: the verified exact extremal seeded by ``seed``, as a result, or None.

        ``contacts``: the seed's own contacts, if it knows them; otherwise
        they are read from it within ``band`` (`detect_contacts`). ``label``
        names the seed in the stages of ``attempts`` (default ``'{name} seed'``):
        ``'exact solve from the {label}'``, and its boundary-arc solves.
        """
        problem = self.problem
        label = label or f"{name} seed"
        stage = self.stage = f"exact solve from the {label}"
        if contacts is None:
            contacts = detect_contacts(problem, seed, seed.tf, band=band)
        if not contacts:
            self.tried("it touches no constraint")
            return None
        # The free extremal ignores the constraints: an interval of it near a
        # circle crosses the disc and never rides on it, so a curved boundary
        # arc is sought from a constrained seed only (measured: a disc of
        # radius 2.7 across a free extremal sent the boundary-arc BVP to
        # 20000 nodes for 17 s before the touch-point structure, 0.2 s, was tried).
        if name != "free" and any(c.kind == "boundary"
                                  and problem.constraints[c.index].kind in ("circle",
                                                                             "moving circle")
                                  for c in contacts):
            found = self._boundary_arc(name, seed, contacts, steps, f"boundary arc from the {label}")
            if found is not None:
                return found
            self.stage = stage
        found, why = solve_structures(problem, seed, seed.tf, contacts, tol=self.tol,
                                      max_nodes=self.max_nodes, tolerances=self.tolerances,
                                      quick=name == "guess")
        if found is None:
            self.tried(why)
            return None
        r, bvp, traj, n_exact, checked_exact = found
        dipped = _dipped_circle(problem, bvp, checked_exact[1])
        if dipped is not None:
            # Touch points of one circle with the path dipping into it between
            # them stand in for a boundary arc on it: solve that structure,
            # seeded by them, and keep the touch points only if it fails.
            depth = -checked_exact[1][dipped][0]
            contacts = detect_contacts(problem, traj, traj.tf, band=GUESS_BAND)
            if any(c.kind == "boundary" and c.name == dipped for c in contacts):
                found_b = self._boundary_arc(name, traj, contacts, steps,
                                             f"boundary arc on {dipped} from the {label}'s touch points")
                if found_b is not None:
                    return found_b
                self.stage = stage
            why = with_reason(why, f"its touch points of {dipped} stand in for a boundary arc: "
                              f"the path dips {depth:.2g} into it, within constraint_tol")
        return self.result(SolverOutput(traj, "indirect", True, why, violation=checked_exact,
                                        H_reference=bvp.hamiltonian_reference(r)),
                           _Bookkeeping(r.x.size, self.niter + n_exact, steps, bvp.arcs(r), name))

    def exact_from_lateral(self):
        """Stage 2b: the exact extremal seeded by the lateral seed (`pontryagin_cov.ocp.lateral`), or None."""
        from .lateral import lateral_seed

        if self.free is None:
            return None
        self.stage = "lateral seed"
        if self.problem.moving:  # its spline QP keeps discs at rest only
            self.tried("no seed: the lateral seed takes no moving disc")
            return None
        try:
            seed, contacts, why = lateral_seed(self.problem, self.free)
        except (ValueError, np.linalg.LinAlgError) as exc:  # a seed never stops the route
            self.tried(f"no seed: {type(exc).__name__}: {exc}")
            return None
        if seed is None:
            self.tried(f"no seed: {why}")
            return None
        self.tried(why)
        self.lateral = seed
        return self.exact_from("lateral", seed, GUESS_BAND, contacts=contacts)

    def exact_from_geometric(self):
        """Stage 2c: the exact extremal seeded by a direct solve from the geometric
        seed (`pontryagin_cov.ocp.geometric`), or None.

        The free extremal of a hard slice runs deep through large or
        overlapping discs, or turns back along its chord, and a direct solve
        started there must push the path out of them (measured on the hard
        slices of ``benchmarks/bench_tail.py --cases hard``: its iterates
        stalled inside, ran away, or spent the 8 s budget). Started from the
        shortest path round the grown discs, timed by free extremals between
        its corners, the same direct solve needs 0.2-1.5 s there. The stage
        has a budget of its own (`GEOMETRIC_BUDGET`, `~pontryagin_cov.ocp.budget.stage_budget`),
        so that a seed that does not help leaves the later stages their time.
        """
        from .direct import solve_direct
        from .geometric import geometric_seed

        if self.free is None:
            return None
        self.stage = "geometric seed"
        seed, why = geometric_seed(self.problem)
        if seed is None:
            self.tried(f"no seed: {why}")
            return None
        self.tried(why)
        try:
            with budget.stage_budget(GEOMETRIC_BUDGET):
                return self._from_geometric(solve_direct, seed)
        except budget.OutOfTime:
            budget.check_budget()  # the whole solve's budget: out of the route
            self.tried(f"its budget of {GEOMETRIC_BUDGET:g} s (CPU) ran out")
        return None

    def _from_geometric(self, solve_direct, geometric):
        """The direct seeds of `exact_from_geometric`, each seeding the exact solve."""
        for kw in GEOMETRIC_SEEDS:
            label = self.stage = ("direct seed ({n_nodes} nodes, segments {segments}, "
                                  "from the geometric seed)").format(**kw)
            seed = self._direct_seed(solve_direct, kw, guess=geometric)
            if seed is None:
                continue
            self.tried(f"a seed with J = {seed.cost:.6g}, tf = {seed.tf:.6g}"
                       + ("" if seed.success else f" ({SLICE_MESSAGES[seed.status]})"))
            found = self.exact_from("direct", guess_trajectory(seed), GUESS_BAND, label=label)
            if found is not None:
                return found
        return None

    def exact_from_direct(self, steps=0):
        """Stage 3: the exact extremal seeded by a cold direct solve, or None.

        Where neither the free extremal nor the penalty continuation leads to
        the contacts (narrow corridors, overlapping discs that hold a penalty
        path between them), the direct LGL solution, found by its own coarse
        search, does: measured on the three slowest of the tail benchmark's
        first 60 cases, a direct seed then solved the exact problem in 20-60 ms
        where the penalty route ran past 10 s. Its contacts are read within
        ``GUESS_BAND``, as a caller's guess's would be.

        The seeds are tried cheapest first (`DIRECT_SEEDS`): a seed needs the
        contact structure, not the last digit, and the exact solve verifies
        whatever it is given. One interval of 16 and then 40 nodes costs
        0.1-2 s; the segmented solve at the contacts, whose SLSQP iterations
        cost ~13 ms each at 250 unknowns, took 7-38 s on large discs (tail
        benchmark cases 102, 179, 189, 211, 273), so it comes last, with its
        iterations capped at `DIRECT_SEED_ITER` per NLP. Each starts from the
        free extremal; one that gives no seed from there (its iterates ran
        away) is solved again from the lateral seed, if the route has one.
        """
        from .direct import solve_direct

        found = self._exact_from_windows(solve_direct, steps)
        if found is not None:
            return found
        after = GEOMETRIC_AFTER["goes on"]
        if self.free is not None:
            from .geometric import turns_back

            after = GEOMETRIC_AFTER["turns back" if turns_back(self.problem, self.free) else "goes on"]
        for n_seed, kw in enumerate(DIRECT_SEEDS):
            if n_seed == after:
                found = self.exact_from_geometric()
                if found is not None:
                    return found
            label = self.stage = "direct seed ({n_nodes} nodes, segments {segments})".format(**kw)
            seed = self._direct_seed(solve_direct, kw)
            if seed is None and self.lateral is not None:
                # Started from the free extremal, where it runs through a disc near the
                # disc's centre, the SLSQP iterates ran away (measured on the 20 x 20
                # field, seed 0, sweep 32's window: tf = 6e-8, 1e-8, then J = 3e14, 3.7 s;
                # the window was widened): the same seed from the lateral seed, a path
                # round the discs (there: J 15.70, its boundary arc verified in 0.3 s).
                label = self.stage = label[:-1] + ", from the lateral seed)"
                seed = self._direct_seed(solve_direct, kw, guess=self.lateral)
            if seed is None:
                continue
            self.tried(f"a seed with J = {seed.cost:.6g}, tf = {seed.tf:.6g}"
                       + ("" if seed.success else f" ({SLICE_MESSAGES[seed.status]})"))
            found = self.exact_from("direct", guess_trajectory(seed), GUESS_BAND, steps=steps,
                                    label=label)
            if found is not None:
                return found
        return None

    def _direct_seed(self, solve_direct, kw, guess=None):
        """One direct seed of `exact_from_direct` (``kw``: one of `DIRECT_SEEDS`), started
        from ``guess`` (None: the free extremal's closed form); None, logged, if it is no seed."""
        with warnings.catch_warnings():  # a seed is judged by the exact solve it seeds
            warnings.simplefilter("ignore", ConvergenceWarning)
            seed = solve_direct(self.problem, guess=guess, max_refine=DIRECT_SEED_REFINE,
                                max_iter=DIRECT_SEED_ITER, **kw)
        self.niter += int(seed.get("niter", 0))
        if seed.sol is None or not np.isfinite(seed.tf):
            self.tried(f"no seed: {seed.message}")
            return None
        runaway = _runaway(self.problem, seed)
        if runaway:
            self.tried(f"no seed: a runaway iterate ({runaway})")
            return None
        return seed

    def _exact_from_windows(self, solve_direct, steps):
        """Stage 3, first on a long slice: the direct seed solved on windows only
        (`pontryagin_cov.ocp.windows`), or None."""
        from .windows import windowed_seed

        free = self.free
        if free is None:
            return None
        self.stage = "windowed direct seed"
        if self.problem.moving:  # windows are cut round discs at rest only
            self.tried("no seed: windows take no moving disc")
            return None
        with warnings.catch_warnings():  # a seed is judged by the exact solve it seeds
            warnings.simplefilter("ignore", ConvergenceWarning)
            seed, why = windowed_seed(self.problem, free, solve_direct, max_iter=DIRECT_SEED_ITER)
        if seed is None:
            self.tried(f"no seed: {why}")
            return None
        self.tried(f"a seed with {why}")
        return self.exact_from("direct", seed, GUESS_BAND, steps=steps,
                               label="windowed direct seed")

    def _boundary_arc(self, name, seed, contacts, steps, stage):
        """A curved boundary arc: its own stacked BVP (`pontryagin_cov.ocp.boundary`),
        logged as ``stage``; the verified result, or None."""
        from .boundary import BoundarySettings, junction_times_valid, solve_boundary_arc

        self.stage = stage
        if not junction_times_valid(self.problem, seed, contacts):
            # measured: a 16-node direct seed of tail case 179 gave two junctions
            # at one time, which `initial_guess` refuses with a ValueError (a touch
            # inside a half-plane contact is ordered right by `arc_structure` since)
            self.tried("its junction times are not increasing")
            return None
        settings = BoundarySettings(self.tol, min(self.max_nodes, BOUNDARY_MAX_NODES),
                                    self.tolerances, warn=False)
        res_b = solve_boundary_arc(self.problem, seed, contacts, settings, seed_name=name)
        if res_b.success:
            res_b["niter"] = res_b.get("niter", 0) + self.niter
            res_b["continuation_steps"] = steps
            res_b["solve_time"] = time.perf_counter() - self.started
            return self.finish(res_b, res_b.message)
        self.tried(res_b.message)
        return None


def _runaway(problem, seed):
    """Why a direct seed is no seed (a runaway SLSQP iterate), or "".

    The free extremal's J is a lower bound of every feasible path's (it drops
    every constraint); a seed above `SEED_COST_RATIO` times it, or with a
    final time off the free one's by more than `SEED_TF_RATIO`, is an iterate
    that ran away, not a path near an optimum (measured on the tail
    benchmark: J = 1.2e9 at tf = 98.6 against the free extremal's 3.15 at
    4.42, whose exact solve then failed in 0.38 s; the optima found there lie
    within 4x of the free J and 3x of its final time).
    """
    free = free_extremal(problem)
    if seed.cost > SEED_COST_RATIO * free.cost:
        return f"J = {seed.cost:.3g} against the free extremal's {free.cost:.3g}"
    if problem.tf is None and not 1.0 / SEED_TF_RATIO < seed.tf / free.tf < SEED_TF_RATIO:
        return f"tf = {seed.tf:.3g} against the free extremal's {free.tf:.3g}"
    return ""


def _dipped_circle(problem, bvp, per):
    """The circle touched at two or more junctions that the path still enters, or None.

    Between touch points the arcs are cubics, which can lie on a circle only
    at points: where two touches of one circle hold the path below it
    (deeper than `EXACT_DIP`, a rounding level), the optimal structure is a
    boundary arc on it.
    """
    names = [problem.constraints[i].name for i in bvp.indices
             if problem.constraints[i].kind in ("circle", "moving circle")]
    dips = {n: per[n][0] for n in set(names) if names.count(n) >= 2 and per[n][0] < -EXACT_DIP}
    return min(dips, key=dips.get) if dips else None


def _penalty_route(route, res, free, formulation, penalty_tol, hamiltonian_tol):
    """Stages 4 and 5: penalty continuation, the exact solve from it, or the penalty result."""
    problem, max_nodes = route.problem, route.max_nodes
    route.stage = "penalty continuation"
    start = _penalty_start(problem, res)
    # As a seed the penalty solution needs the contact structure only, not accuracy.
    if formulation == "penalty":
        cont = penalty_continuation(problem, start, target=penalty_tol,
                                    tol=PENALTY_STEP_TOL, max_nodes=max_nodes)
    else:
        cont = penalty_continuation(problem, start, target=SEED_VIOLATION,
                                    tol=1e-4, max_nodes=min(max_nodes, 5000),
                                    schedule=MuSchedule(mu_max=1e6))
    route.niter += cont["niter"]
    if cont["res"] is None:
        return route.result(SolverOutput(free, "penalty", False,
                                         "penalty continuation failed at its first step"),
                            _Bookkeeping(n_nodes=res.x.size))
    pen = bvp_trajectory(cont["res"])
    if formulation != "penalty":
        route.tried(f"a seed at {_penalty_state(cont)}")
        found = route.exact_from("penalty", pen, 10 * penalty_tol, steps=cont["steps"])
        if found is not None:
            return found
        if formulation == "exact":
            stage, why = route.attempts[-1]
            message = with_reason("exact solve failed: no stage verified an extremal",
                                  f"the last, {stage}: {why}")
            return route.result(SolverOutput(pen, "penalty", False, message,
                                             **_penalty_hamiltonian(cont, pen)),
                                _Bookkeeping(cont["res"].x.size, continuation_steps=cont["steps"],
                                             seed="penalty"), log=False)
        route.stage = "penalty fallback"
        if cont["violation"] > penalty_tol:
            cont, pen = _continue_penalty(route, cont, pen, penalty_tol)
    note = f"penalty-only solution ({_penalty_state(cont)})"
    if formulation != "penalty":
        note += ", since no exact stage verified"
    # Asked for (formulation 'penalty'), the penalty solution is judged at its own
    # accuracy, penalty_tol; as the fallback of 'auto' it stands for the exact
    # extremal and is judged as one, at constraint_tol: a fallback at 1e-4 is status 2.
    accepted = penalty_tol if formulation == "penalty" else route.tolerances.constraint
    return route.result(SolverOutput(pen, "penalty", cont["res"] is not None, note,
                                     **_penalty_hamiltonian(cont, pen)),
                        _Bookkeeping(pen.breaks.size, continuation_steps=cont["steps"],
                                     seed="penalty"),
                        tolerances=Tolerances(hamiltonian=hamiltonian_tol, constraint=accepted),
                        penalty_weight=cont.get("mu"), penalty_history=cont["history"],
                        violation_tol=accepted)


def _penalty_start(problem, res):
    """The mesh the penalty continuation starts from: the free extremal's own, or, with
    a moving disc, the free extremal resampled so that no disc passes between nodes.

    A moving disc's penalty acts only while the path and the disc overlap, a
    short time (the chord over the relative speed: 0.05 s on a slice of 5.9 s,
    measured): on the free extremal's 11 nodes no collocation point saw it, and
    every step returned the free extremal. The spacing keeps the relative
    motion between nodes below a quarter of the smallest radius (at most
    `PENALTY_MAX_NODES` nodes).
    """
    if not problem.moving:
        return res.x, res.y, res.p
    tf = float(res.p[0])
    speed = float(np.max(np.hypot(res.y[2], res.y[3])))
    speed += max(float(np.hypot(*c.params[3:5])) for c in problem.constraints if c.moving)
    rho = min(c.params[2] for c in problem.constraints if c.kind in ("circle", "moving circle"))
    n = int(np.clip(np.ceil(tf * speed / (0.25 * rho)), 41, PENALTY_MAX_NODES))
    tau = np.linspace(0.0, 1.0, n)
    return tau, res.sol(tau), res.p


def _penalty_hamiltonian(cont, pen):
    """The Hamiltonian fields of a penalty result's `SolverOutput`: ``H_of_y`` of its
    formulation, or with moving discs (``H`` depends on t) ``H_of_t`` and the
    ``H_reference`` that ``dH/dt = dH/dt|explicit`` predicts
    (`~pontryagin_cov.ocp.moving.penalty_hamiltonian`)."""
    if not cont["num"].problem.moving:
        return {"H_of_y": cont["num"].H}
    from .moving import penalty_hamiltonian

    H_of_t, reference = penalty_hamiltonian(cont["num"], pen)
    return {"H_of_t": H_of_t, "H_reference": reference}


def _penalty_state(cont):
    """Where a penalty continuation stopped, and why: ``'mu = .., violation .., stalled'``."""
    why = {"target": "at its target", "mu_max": "at its largest mu"}.get(cont["stop"], cont["stop"])
    return f"mu = {cont.get('mu', np.nan):.3g}, violation {cont['violation']:.3g}, {why}"


def _continue_penalty(route, cont, pen, penalty_tol):
    """The seeding continuation carried on to the penalty solution's own accuracy.

    Its mesh is held to `PENALTY_MAX_NODES`: the fallback of a slice whose
    exact solves all failed is worth a bounded effort, not 18477 nodes and
    40 s (measured on a tail-benchmark slice held between two discs).
    """
    route.stage = "penalty fallback"
    more = penalty_continuation(route.problem, (cont["res"].x, cont["res"].y, cont["res"].p),
                                target=penalty_tol, schedule=MuSchedule(mu0=cont["mu"] * 10),
                                max_nodes=min(route.max_nodes, PENALTY_MAX_NODES))
    route.niter += more["niter"]
    if more["res"] is None:
        return cont, pen
    more["steps"] += cont["steps"]
    more["history"] = cont["history"] + more["history"]
    return more, bvp_trajectory(more["res"])
