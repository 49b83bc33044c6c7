"""One interface to the slice solvers: ``solver(problem, seed=None) -> SliceResult``.

In the manner of `scipy.integrate.solve_ivp`'s ``method=``, a `SliceSolver`
names its method from the table `SOLVERS` and carries everything else a solve
needs: the cross-check, the seed of an indirect solve and the solver's keyword
options, all checked once, when it is made. Whoever solves slices (the
coverage planner, its turns, transfers and repair passes) holds one
`SliceSolver` and calls it, one hop from the solve itself::

    solver = SliceSolver("indirect", options={"tol": 1e-8})
    result = solver(problem)              # the closed-form seed
    result = solver(problem, seed=other)  # seeded by another solution
    exact = solver.exact()                # no penalty fallback

A solver never raises on a slice it cannot solve: a `ValueError` inside the
solve (a degenerate seed of an exact structure, say) is a failed result that
says so.
"""

import dataclasses
from types import MappingProxyType
from typing import Mapping, Optional

from . import METHODS, SLICE_WARM_STARTS

__all__ = ["SOLVERS", "SliceSolver"]

#: The slice solvers by ``method``: their functions (module, name) and the keyword
#: options each takes (its signature less ``problem``, ``guess`` and ``raise_on_failure``;
#: `tests/test_solvers.py` holds the two to each other).
SOLVERS = MappingProxyType({
    "indirect": (("indirect", "solve_indirect"),
                 ("formulation", "tol", "max_nodes", "constraint_tol", "hamiltonian_tol",
                  "penalty_tol", "time_budget")),
    "direct": (("direct", "solve_direct"),
               ("n_nodes", "segments", "contacts", "tol", "max_iter", "check_points",
                "max_refine", "constraint_tol", "scaled", "hamiltonian_tol", "blas_threads",
                "nlp", "nlp_options")),
})


def _function(method):
    """The solver function of ``method`` (imported on first use)."""
    import importlib

    (module, name), _ = SOLVERS[method]
    return getattr(importlib.import_module(f".{module}", __package__), name)


@dataclasses.dataclass(frozen=True)
class SliceSolver:
    """A slice solver with its settings: call it as ``solver(problem, seed=None)``.

    Parameters
    ----------
    method : {'indirect', 'direct'}
        The solver (`SOLVERS`): `~pontryagin_cov.ocp.indirect.solve_indirect`
        or `~pontryagin_cov.ocp.direct.solve_direct`.
    cross_check : {'warm', 'cold'} or None
        Also solve by the other method and compare
        (`~pontryagin_cov.ocp.crosscheck.solve_slice`; ``True`` is ``'warm'``).
    warm_start : {'analytic', 'direct'}
        Seed of an indirect solve given no ``seed``: the closed form, or the
        slice's own cold direct solution (`solve_slice`).
    options : mapping
        Keyword options of the solver of ``method``; their names are checked
        against `SOLVERS` (the argument is named ``options_name`` in errors).
    options_name : str
        The name of ``options`` in error messages (the planner's is
        ``'solver_options'``).
    """

    method: str = "indirect"
    cross_check: Optional[str] = None
    warm_start: str = "analytic"
    options: Mapping = dataclasses.field(default_factory=dict)
    options_name: str = dataclasses.field(default="options", compare=False)

    def __post_init__(self):
        from .._checks import options as checked_options
        from .crosscheck import _cross_check_mode

        if not isinstance(self.method, str) or self.method not in METHODS:
            raise ValueError(f"`method` must be one of {METHODS}, got {self.method!r}.")
        if self.warm_start not in SLICE_WARM_STARTS:
            raise ValueError(f"`warm_start` must be one of {SLICE_WARM_STARTS}, "
                             f"got {self.warm_start!r}.")
        object.__setattr__(self, "cross_check", _cross_check_mode(self.cross_check))
        opts = checked_options(self.options_name, self.options, set(SOLVERS[self.method][1]))
        object.__setattr__(self, "options", dict(opts))  # a copy: the caller's dict may change

    def exact(self):
        """This solver asked for the exact extremal only (``formulation='exact'`` unless
        given): a slice without a verified exact extremal fails fast, never answered by a
        penalty solution. The direct solver is itself."""
        if self.method != "indirect" or "formulation" in self.options:
            return self
        return dataclasses.replace(self, options={**self.options, "formulation": "exact"})

    def __call__(self, problem, seed=None):
        """Solve ``problem``; ``seed`` (a solution with ``sol(t)`` and ``tf``) seeds an
        indirect solve with the closed-form warm start. The result's ``warm_start`` says
        what the indirect solve started from (``'analytic'``, ``'guess'`` or ``'direct'``)."""
        try:
            return self._solve(problem, seed)
        except ValueError as exc:
            from .verify import infeasible_result

            res = infeasible_result(f"the solver raised {type(exc).__name__}: {exc}",
                                    method="none", sol=None, niter=0, n_nodes=0,
                                    continuation_steps=0, arcs=[], solve_time=0.0,
                                    stage="slice solver")
            res["status"] = 1
            return res

    def _solve(self, problem, seed):
        options = dict(self.options)
        if self.cross_check is not None or self.warm_start == "direct":
            from .crosscheck import solve_slice

            if self.method != "indirect" or self.warm_start == "direct":
                seed = None  # the direct solve makes its own start
            key = "indirect_options" if self.method == "indirect" else "direct_options"
            return solve_slice(problem, method=self.method, cross_check=self.cross_check,
                               warm_start=self.warm_start, guess=seed, **{key: options})
        if self.method == "direct":
            return _function("direct")(problem, **options)
        res = _function("indirect")(problem, guess=seed, **options)
        res["warm_start"] = "analytic" if seed is None else "guess"
        return res
