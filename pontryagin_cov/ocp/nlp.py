"""The NLP solvers behind the LGL transcription: SLSQP (dense) and IPOPT (sparse).

`solve_nlp` solves the nonlinear program of a
`~pontryagin_cov.ocp.transcription.DirectTranscription` and returns an
`OptimizeResult` of one shape whichever solver ran: ``x``, ``fun``,
``success``, ``message``, ``nit``, ``method`` and ``multipliers``, the KKT
multipliers of the equality rows then the inequality rows in SLSQP's
convention (``L = J - nu . c - mu . g``, ``mu >= 0``), from which
`~pontryagin_cov.ocp.direct` maps the costates. The result is the solver's
claim only: `~pontryagin_cov.ocp.verify.build_result` judges the path.

``'slsqp'``: `scipy.optimize.minimize` (SLSQP) with the transcription's
analytic Jacobians, on controls scaled so that the cost Hessian is the
identity. Dense: each iteration solves a least-squares problem in all ``n``
unknowns with every row, about ``n^2 m`` operations.

``'ipopt'``: IPOPT (interior point, sparse KKT factorisation by MUMPS)
through CasADi's ``nlpsol``. Its rows are the transcription's own, written
for CasADi as ``N(y)``, ``y = S z + y0``
(`~pontryagin_cov.ocp.transcription.DirectTranscription.linear_map` and
``nonlinear_rows``): CasADi's automatic differentiation of ``N``, whose
rows each read a few entries of ``y``, and the chain rule through the
sparse ``S`` give the exact sparse Jacobian and the exact Hessian of the
Lagrangian (`_ipopt_problem`). IPOPT's multipliers ``lam_g`` (``L = J + lam_g . g``)
are returned negated, in SLSQP's convention. CasADi is an optional extra
(``pip install "pontryagin_cov[ipopt]"``), imported on first use.

``'auto'``, the default of `~pontryagin_cov.ocp.direct.solve_direct`, picks
per NLP: SLSQP when ``n (m_eq + m_in)`` is at most `AUTO_SIZE`, IPOPT above
(`resolve_nlp`: SLSQP everywhere when CasADi is absent); an SLSQP solve that
stops unconverged on a segment along a half-plane's edge goes on with IPOPT
from its last iterate (`_has_edge_arc`). Measured on the 40
slices of the report's field (``benchmarks/bench_nlp.txt``): a dense SLSQP
iteration costs about ``n^2 m``, 1-4 ms on the 16-node coarse NLPs (89
unknowns, 1.5e4) and 20-25 ms on the segment NLPs next to discs (230-250
unknowns, 1e5-1.8e5), where SLSQP takes 16-160 iterations and IPOPT 20-60 at
3-8 ms; an IPOPT solve never takes fewer than about 8 iterations (its barrier
starts away from the bounds), where SLSQP finishes the free slices' segment
NLP (233 unknowns, 7.4e4), which starts at its solution, in 1-2. In the
recorded run: SLSQP everywhere 8.2 s for the 40 slices, IPOPT everywhere
6.8 s, ``'auto'`` 3.7 s (0.40x the peer's CasADi collocation), the same J
(2e-11 of the indirect one) and no failure. scipy's ``trust-constr`` with the
same exact sparse derivatives took 109 s (5 slices over a 5 s cap), IPOPT
with its L-BFGS Hessian 27 s.

IPOPT starts with a small barrier parameter (`IPOPT_OPTIONS`): every NLP of
the direct solver starts from a guess close to its solution (the free
extremal, the coarse solution, the previous round), which IPOPT's default
``mu_init = 0.1`` pushes away from its active rows first (measured with
IPOPT's tol at 1e-10, IPOPT on every NLP: 13.5 s with its defaults, 7.7 s
with these; ``'auto'``: 3.3 s and 2.7 s).
"""

import logging
import time
from typing import NamedTuple

import numpy as np
from scipy.optimize import OptimizeResult, minimize

from ..exceptions import MissingExtra
from .budget import budget_left, check_budget

__all__ = ["solve_nlp", "resolve_nlp", "NLP_METHODS", "NLPSettings", "IPOPT_HINT"]

logger = logging.getLogger(__name__)

NLP_METHODS = ("auto", "slsqp", "ipopt")
IPOPT_HINT = ('nlp="ipopt" needs CasADi, which ships IPOPT: '
              'pip install "pontryagin_cov[ipopt]" (or pip install casadi)')
# IPOPT's ``tol`` (a scaled KKT error) is IPOPT_TOL_SHARE of the requested
# ``tol`` (SLSQP's ``ftol``, a relative cost change), at least IPOPT_TOL_FLOOR.
# Its final barrier parameter is about a tenth of it, and the rows of a
# boundary arc, where the cost is nearly flat in x2, stand off the edge by
# about its square root (measured on the boundary arc of tests/test_direct.py:
# 1.5e-5 with IPOPT's tol at 1e-10, and 1.5e-6 at 1e-12, J 3e-12 from the
# closed form; `~pontryagin_cov.ocp.direct.ARC_G` tells a resolved arc).
IPOPT_TOL_SHARE = 1e-2
IPOPT_TOL_FLOOR = 1e-13
#: `'auto'`: NLPs with more than ``AUTO_SIZE = n (m_eq + m_in)`` go to IPOPT (see the notes).
AUTO_SIZE = 8e4
#: IPOPT's options beside ``tol`` and ``max_iter``: a warm start's small barrier (see the notes).
IPOPT_OPTIONS = {"mu_init": 1e-5, "bound_push": 1e-6, "bound_frac": 1e-6}


class NLPSettings(NamedTuple):
    """How to solve one NLP.

    Parameters
    ----------
    method : {'slsqp', 'ipopt', 'auto'}
        The solver (`resolve_nlp` gives it; ``'auto'``: chosen per NLP by size).
    tol : float
        The accuracy goal: SLSQP's ``ftol``; IPOPT's ``tol`` is `IPOPT_TOL_SHARE` of it.
    max_iter : int
        The iteration limit.
    options : tuple of (str, object)
        Further IPOPT options by name (after `IPOPT_OPTIONS`).
    """

    method: str
    tol: float
    max_iter: int
    options: tuple = ()


def _casadi():
    """CasADi, or `MissingExtra` naming the extra."""
    try:
        import casadi
    except ImportError as exc:
        raise MissingExtra(f"{IPOPT_HINT}; importing it failed: {exc}") from None
    return casadi


def ipopt_available():
    """Whether CasADi imports and has its IPOPT plugin."""
    try:
        return bool(_casadi().has_nlpsol("ipopt"))
    except MissingExtra:
        return False


def resolve_nlp(nlp):
    """The NLP solver that ``nlp`` names, checked.

    Checking loads CasADi's IPOPT plugin, and with it its BLAS, which
    `~pontryagin_cov._threads.blas_threads` can then limit.

    Parameters
    ----------
    nlp : {'auto', 'slsqp', 'ipopt'}
        ``'auto'`` stays ``'auto'`` (chosen per NLP by `solve_nlp`) when CasADi
        imports (`ipopt_available`), else it is ``'slsqp'``.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        An unknown name.
    MissingExtra
        ``'ipopt'`` without CasADi (or without its IPOPT plugin).
    """
    if nlp not in NLP_METHODS:
        raise ValueError(f"`nlp` must be one of {NLP_METHODS}, got {nlp!r}.")
    if nlp == "auto":
        return "auto" if ipopt_available() else "slsqp"
    if nlp == "ipopt" and not ipopt_available():
        _casadi()  # MissingExtra if CasADi is absent
        raise MissingExtra(f"{IPOPT_HINT}; this CasADi has no IPOPT plugin")
    return nlp


def solve_nlp(tr, z0, settings, scale=None):
    """Solve the NLP of transcription ``tr`` from ``z0``.

    Parameters
    ----------
    tr : DirectTranscription
    z0 : ndarray, shape (tr.n_free,)
    settings : NLPSettings
    scale : ndarray, shape (tr.n_free,), optional
        Solve on ``zs = z / scale`` (the multipliers are unaffected).

    Returns
    -------
    OptimizeResult
        ``x`` (unscaled), ``fun``, ``success``, ``message``, ``nit``,
        ``method``, ``multipliers`` (SLSQP's convention, see the module notes).

    Raises
    ------
    OutOfTime
        The time budget (`~pontryagin_cov.ocp.budget.time_budget`) ran out.
    """
    sc = np.ones(tr.n_free) if scale is None else np.asarray(scale, dtype=float)
    method = settings.method
    if method == "auto":
        size = tr.n_free * (tr.n_equalities + tr.n_inequalities)
        method = "ipopt" if size > AUTO_SIZE else "slsqp"
    auto = settings.method == "auto"
    settings = settings._replace(method=method)
    solver = _SOLVERS[settings.method]
    started = time.perf_counter()
    res = solver(tr, np.asarray(z0, dtype=float), settings, sc)
    res.method = settings.method
    if auto and method == "slsqp" and not res.success and _has_edge_arc(tr):
        logger.debug("slsqp on a segment along an edge: %s; IPOPT from its last iterate",
                     res.message)
        res = _ipopt(tr, res.x, settings._replace(method="ipopt"), sc)
        res.method = "ipopt"
    logger.debug("%s: %d unknowns, %d + %d rows, %d iterations, %.3f s: %s", res.method,
                 tr.n_free, tr.n_equalities, tr.n_inequalities, res.nit,
                 time.perf_counter() - started, res.message)
    return res


def _has_edge_arc(tr):
    """A segment on a half-plane's edge (between two junctions of that half-plane).

    Its rows are dependent (no LICQ): the edge's bound at every node of the
    segment, ``g = 0`` at both junctions, and the tangency ``dg/dt = 0`` there,
    which the bounds and the dynamics rows already imply. SLSQP's active-set
    subproblem can stall on them (500 iterations without converging, on the
    boundary-arc slice of ``benchmarks/bench_convergence.py`` at 16-20 nodes,
    where the J is right to 1e-10); IPOPT's barrier does not. ``'auto'`` then
    hands SLSQP's last iterate to IPOPT (where SLSQP converges, its answer
    stands: its arc junctions are the sharper ones).
    """
    seen = {(j, id(c)) for j, c in tr.touches if c.kind == "halfplane"}
    return any((j + 1, key) in seen for j, key in seen)


def _slsqp(tr, z0, settings, sc):
    """SLSQP on the scaled variables ``z = sc * zs``."""
    cons = [{"type": "eq", "fun": lambda zs: tr.equalities(sc * zs),
             "jac": lambda zs: tr.equalities_jac(sc * zs) * sc}]
    if tr.n_inequalities:
        cons.append({"type": "ineq", "fun": lambda zs: tr.inequalities(sc * zs),
                     "jac": lambda zs: tr.inequalities_jac(sc * zs) * sc})
    bounds = [(lo / s, hi / s) for (lo, hi), s in zip(tr.bounds(), sc)]
    res = minimize(lambda zs: tr.cost(sc * zs), z0 / sc, jac=lambda zs: tr.cost_grad(sc * zs) * sc,
                   method="SLSQP", bounds=bounds, constraints=cons,
                   options={"maxiter": int(settings.max_iter), "ftol": settings.tol},
                   callback=_check_time)
    res.x = sc * res.x
    return res


def _check_time(xk):
    """SLSQP's callback: stop the enclosing solve when its time budget has run out."""
    check_budget()


def _ipopt(tr, z0, settings, sc):
    """IPOPT (CasADi ``nlpsol``) on the scaled variables, exact sparse derivatives."""
    ca = _casadi()
    problem, n_eq, n_in = _ipopt_problem(ca, tr, sc), tr.n_equalities, tr.n_inequalities
    options = {"tol": max(IPOPT_TOL_SHARE * float(settings.tol), IPOPT_TOL_FLOOR),
               "max_iter": int(settings.max_iter), "print_level": 0, "sb": "yes"}
    left = budget_left()
    if left is not None:
        # IPOPT stops itself at the budget, which is checked again below
        options["max_cpu_time"] = max(left, 1e-3)
    options.update(IPOPT_OPTIONS)
    options.update(dict(settings.options))
    nlp, derivatives = problem
    solver = ca.nlpsol("direct", "ipopt", nlp, {"ipopt": options, "print_time": False,
                                                "error_on_fail": False, **derivatives})
    lo, hi = np.array(tr.bounds(), dtype=float).reshape(-1, 2).T
    sol = solver(x0=z0 / sc, lbx=lo / sc, ubx=hi / sc, lbg=np.zeros(n_eq + n_in),
                 ubg=np.concatenate([np.zeros(n_eq), np.full(n_in, np.inf)]))
    check_budget()
    stats = solver.stats()
    x = sc * sol["x"].full().ravel()
    lam = -sol["lam_g"].full().ravel()
    ok = bool(stats.get("success", False)) and bool(np.all(np.isfinite(x)))
    return OptimizeResult(x=x, fun=float(sol["f"]), success=ok,
                          status=0 if ok else 1, message=str(stats.get("return_status", "")),
                          nit=int(stats.get("iter_count", 0)), multipliers=lam)


def _ipopt_problem(ca, tr, sc):
    """The NLP of ``tr`` for ``nlpsol`` on ``zs = z / sc``, and its derivative functions.

    The rows are ``N(y)``, ``y = S z + y0`` (`DirectTranscription.linear_map`,
    `~DirectTranscription.nonlinear_rows`): CasADi differentiates ``N`` in
    ``y``, where each row depends on a few entries (cheap, exact), and the
    chain rule gives the Jacobian ``J_N S`` and the Hessian of the Lagrangian
    ``S^T H_N S`` as sparse products. Differentiating the rows in ``z``
    directly, through the dense LGL differentiation and interpolation
    matrices, took CasADi 0.2-0.6 s per NLP (measured on the report's slices),
    longer than IPOPT's solve.
    """
    S, y0 = tr.linear_map()
    S = (S @ _diag(sc)).tocsc()
    S.sum_duplicates()  # CasADi takes sorted compressed columns only
    S.sort_indices()
    S = ca.DM(S)
    y = ca.SX.sym("y", S.size1())
    cost, eq, ineq = tr.nonlinear_rows(y)
    g = ca.vertcat(eq, ineq)
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
    rows = ca.Function("rows", [y], [cost, ca.gradient(cost, y), g, ca.jacobian(g, y)])
    hess_y = ca.Function("hess_y", [y, lam_f, lam_g],
                         [ca.hessian(lam_f * cost + ca.dot(lam_g, g), y)[0]])
    zs, p = ca.MX.sym("z", S.size2()), ca.MX.sym("p", 0)
    lf, lg = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.numel())
    yz = ca.mtimes(S, zs) + ca.DM(y0)
    f_z, grad_y, g_z, jac_y = rows(yz)
    hess_z = ca.triu(ca.mtimes(S.T, ca.mtimes(hess_y(yz, lf, lg), S)))
    derivatives = {
        "grad_f": ca.Function("grad_f", [zs, p], [f_z, ca.mtimes(S.T, grad_y)]),
        "jac_g": ca.Function("jac_g", [zs, p], [g_z, ca.mtimes(jac_y, S)]),
        "hess_lag": ca.Function("hess_lag", [zs, p, lf, lg], [hess_z]),
    }
    return {"x": zs, "f": f_z, "g": g_z}, derivatives


_SOLVERS = {"slsqp": _slsqp, "ipopt": _ipopt}


def _diag(v):
    import scipy.sparse as sp

    return sp.diags(np.asarray(v, dtype=float), format="csc")
