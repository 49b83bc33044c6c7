"""The NLP solver behind the direct LGL transcription: candidates on the report's 40 slices.

The slices: the report's field (``Field.rectangle(10, 10)``, 10 random discs
with seed 0, r = 0.125, ``make_slices``), 40 sweeps. Each candidate solves
every slice cold (``solve_direct(problem)``, default 40 nodes, segments at
the contacts), in this process, one after another; the time is the wall time
of the call, verdict included. J is compared with the exact indirect solution
(``solve_indirect``). A failure is a result the package's verdict
(`~pontryagin_cov.ocp.verify.build_result`) did not grant.

Candidates (the transcription is always the package's own,
`~pontryagin_cov.ocp.transcription.DirectTranscription`):

* ``slsqp``: scipy's dense SLSQP, the transcription's analytic Jacobians
  (the solver before issue 27);
* ``ipopt``: IPOPT through CasADi's ``nlpsol``, exact sparse Jacobian and
  exact Hessian of the Lagrangian (CasADi AD of the transcription's rows,
  `~pontryagin_cov.ocp.nlp`), on every NLP;
* ``ipopt-lbfgs``: the same with IPOPT's limited-memory Hessian;
* ``auto``: the package's default: SLSQP on small NLPs, IPOPT on the others
  (`~pontryagin_cov.ocp.nlp.AUTO_SIZE`);
* ``trust-constr``: scipy's ``trust-constr`` with the same exact sparse
  Jacobians and Hessians (CasADi functions, scipy sparse matrices), plugged
  in where SLSQP sits; ``trust-constr-bfgs``: with scipy's (dense)
  quasi-Newton ``BFGS`` Hessians instead;
* ``cyipopt``: only if it imports (PyPI has no wheel for this platform);
* the peer, ``casadi-legendre``: what a CasADi user writes for one slice:
  Legendre collocation, 60 intervals of degree 3, piecewise-constant
  controls, free ``tf``, the keep-out and corridor constraints at every
  collocation point, IPOPT's defaults, a straight-line guess at speed 1 with
  ``tf = 10`` (as the source report's experiment); its J error is that of
  its discretisation (about 4e-5).

Run from the repository root (the machine is shared: compare within one run)::

    python benchmarks/bench_nlp.py [--candidates slsqp,ipopt,auto,...]

A direct candidate that spends more than `CAP` CPU seconds on a slice is
stopped there (the package's time budget) and counted as failed ("capped").

Target (issue 27): the 40 cold solves in at most 0.5x the peer's time, no
failed slice, J within 1e-6 relative of the indirect solution on every slice.
"""

import argparse
import datetime
import os
import subprocess
import sys
import time
import warnings
from unittest import mock

import numpy as np

from pontryagin_cov import Field, make_slices, random_obstacles
from pontryagin_cov.exceptions import PontryaginCovWarning
from pontryagin_cov.ocp import nlp as nlp_module
from pontryagin_cov.ocp.budget import OutOfTime, check_budget, time_budget
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.indirect import solve_indirect

#: CPU seconds a candidate may spend on one slice (the slow trust-constr ones reach it).
CAP = 5.0
CANDIDATES = ("slsqp", "ipopt", "ipopt-lbfgs", "auto", "trust-constr", "trust-constr-bfgs",
              "cyipopt", "casadi-legendre")


def report_slices():
    """The 40 slice problems of the report's field."""
    field = Field.rectangle(10, 10)
    slices, _ = make_slices(field, 0.125, random_obstacles(field, 10, seed=0), w=0.5)
    return [sl.problem for sl in slices]


def _collocation_matrices(degree):
    """Legendre collocation: the points, the derivative, continuity and quadrature weights."""
    import casadi as ca

    tau = np.append(0.0, ca.collocation_points(degree, "legendre"))
    C, D, B = np.zeros((degree + 1, degree + 1)), np.zeros(degree + 1), np.zeros(degree + 1)
    for j in range(degree + 1):
        p = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j], B[j] = p(1.0), np.polyint(p)(1.0)
        C[j] = np.polyder(p)(tau)
    return tau, C, D, B


def peer_collocation(problem, intervals=60, degree=3):
    """The peer: one slice by Legendre collocation in CasADi/IPOPT; ``(success, J, iterations)``."""
    import casadi as ca

    tau, C, D, B = _collocation_matrices(degree)
    opti = ca.Opti()
    tf = opti.variable()
    h = tf / intervals
    Xk = opti.variable(4, intervals + 1)
    U = opti.variable(2, intervals)
    Xc = [opti.variable(4, intervals) for _ in range(degree)]
    xs = [Xk[:, :-1]] + Xc
    J = h * ca.sum2(problem.w + (1 - problem.w) * ca.sum1(U**2)) * float(np.sum(B[1:]))
    for j in range(1, degree + 1):
        opti.subject_to(h * ca.vertcat(xs[j][2, :], xs[j][3, :], U)
                        == sum(C[r, j] * xs[r] for r in range(degree + 1)))
    opti.subject_to(Xk[:, 1:] == sum(D[j] * xs[j] for j in range(degree + 1)))
    P = ca.horzcat(Xk, *Xc)
    for c in problem.constraints:
        a, b, rho = c.params
        if c.kind == "circle":
            opti.subject_to((P[0, :] - a) ** 2 + (P[1, :] - b) ** 2 >= rho**2)
        else:
            opti.subject_to(a * P[0, :] + b * P[1, :] >= rho)
    opti.subject_to(Xk[:, 0] == problem.x0)
    opti.subject_to(Xk[:, -1] == problem.xf)
    if problem.tf is not None:
        opti.subject_to(tf == problem.tf)
    else:
        opti.subject_to(opti.bounded(0.1, tf, 100.0))
    opti.minimize(J)
    x0, xf = np.asarray(problem.x0, float), np.asarray(problem.xf, float)
    line = x0[:2, None] + (xf - x0)[:2, None] * np.linspace(0, 1, intervals + 1)[None, :]
    opti.set_initial(tf, 10.0)
    opti.set_initial(Xk[:2, :], line)
    opti.set_initial(Xk[2, :], 1.0)
    for j in range(degree):
        opti.set_initial(Xc[j][:2, :], line[:, :-1] + tau[j + 1] * np.diff(line, axis=1))
        opti.set_initial(Xc[j][2, :], 1.0)
    opti.solver("ipopt", {"print_time": False, "expand": True}, {"print_level": 0, "sb": "yes"})
    try:
        sol = opti.solve()
        return True, float(sol.value(J)), int(sol.stats()["iter_count"])
    except RuntimeError:
        return False, float(opti.debug.value(J)), int(opti.stats()["iter_count"])


def _sparse(M):
    """A CasADi matrix as a scipy CSR matrix."""
    import casadi as ca
    import scipy.sparse as sp

    M = ca.DM(M)
    r, c = M.sparsity().get_triplet()
    return sp.csr_matrix((np.array(M.nonzeros()), (r, c)), shape=M.shape)


def trust_constr(tr, z0, settings, sc, exact=True):
    """scipy ``trust-constr`` on the NLP of ``tr``: the `~pontryagin_cov.ocp.nlp` solver shape.

    The derivatives are the IPOPT path's CasADi functions (exact sparse
    Jacobian; exact Hessian of the Lagrangian, or scipy's ``BFGS``).
    """
    import casadi as ca
    import scipy.sparse as sp
    from scipy.optimize import BFGS, Bounds, NonlinearConstraint, OptimizeResult, minimize

    _, der = nlp_module._ipopt_problem(ca, tr, sc)
    ne, ni = tr.n_equalities, tr.n_inequalities
    jac, hl, gf = der["jac_g"], der["hess_lag"], der["grad_f"]

    def full(H):  # IPOPT takes the upper triangle
        H = _sparse(H)
        return H + H.T - sp.diags(H.diagonal())

    def hess(lam_f, sel):
        if not exact:
            return BFGS()
        return lambda x, v=None: full(hl(x, [], lam_f, np.zeros(ne + ni) if v is None
                                         else np.r_[v, np.zeros(ni)] if sel == "eq"
                                         else np.r_[np.zeros(ne), v]))

    def rows(x):
        return jac(x, [])[0].full().ravel()

    cons = [NonlinearConstraint(lambda x: rows(x)[:ne], 0, 0,
                                jac=lambda x: _sparse(jac(x, [])[1])[:ne], hess=hess(0, "eq"))]
    if ni:
        cons.append(NonlinearConstraint(lambda x: rows(x)[ne:], 0, np.inf,
                                        jac=lambda x: _sparse(jac(x, [])[1])[ne:],
                                        hess=hess(0, "in")))
    lo, hi = np.array(tr.bounds(), dtype=float).reshape(-1, 2).T
    res = minimize(lambda x: float(gf(x, [])[0]), z0 / sc,
                   jac=lambda x: gf(x, [])[1].full().ravel(), hess=hess(1, None),
                   method="trust-constr", constraints=cons, bounds=Bounds(lo / sc, hi / sc),
                   options={"maxiter": 20 * settings.max_iter, "gtol": 1e-9, "xtol": 1e-12},
                   callback=lambda x, state: check_budget())
    lam = np.concatenate([np.asarray(v, dtype=float) for v in res.v])
    return OptimizeResult(x=sc * res.x, fun=float(res.fun), nit=int(res.nit),
                          success=res.status in (1, 2) and res.constr_violation < 1e-8,
                          message=f"trust-constr: {res.message}", multipliers=-lam)


def _solver_of(candidate):
    """``(solve, patch)``: one slice's cold solve by ``candidate``, and the NLP solvers it plugs in."""
    patch, nlp, options = {}, candidate, None
    if candidate == "casadi-legendre":
        return peer_collocation, patch
    if candidate == "ipopt-lbfgs":
        nlp, options = "ipopt", {"hessian_approximation": "limited-memory"}
    elif candidate.startswith("trust-constr"):
        exact = candidate == "trust-constr"
        patch, nlp = {"slsqp": lambda *a: trust_constr(*a, exact=exact)}, "slsqp"

    def solve(problem):
        try:
            with time_budget(CAP):
                res = solve_direct(problem, nlp=nlp, nlp_options=options)
        except OutOfTime:
            return False, np.nan, -1
        return res.success, res.cost, res.niter

    return solve, patch


def run(problems, candidates):
    """Every slice by every candidate, interleaved slice by slice (the machine is shared:
    a load that comes and goes then weighs on every candidate alike).

    Returns candidate -> rows ``(s, iterations, J, success)``, one per slice.
    """
    solvers = {c: _solver_of(c) for c in candidates}
    rows = {c: [] for c in candidates}
    for problem in problems:
        for c, (solve, patch) in solvers.items():
            with mock.patch.dict(nlp_module._SOLVERS, patch):
                t0 = time.perf_counter()
                ok, J, nit = solve(problem)
                rows[c].append((time.perf_counter() - t0, nit, J, ok))
    return rows


def _available(candidate):
    if candidate == "cyipopt":
        try:
            import cyipopt  # noqa: F401
        except ImportError:
            return ("not installed: PyPI has no cyipopt wheel for this platform "
                    "(pip install --only-binary=:all: cyipopt finds none; the sdist needs IPOPT)")
        return "installed, but not wired in"
    if candidate == "slsqp":
        return None
    return None if nlp_module.ipopt_available() else "CasADi is not installed"


def _header(argv):
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    print(f"command: python benchmarks/bench_nlp.py {' '.join(argv)}".rstrip())
    print(f"date: {datetime.datetime.now().isoformat(timespec='seconds')}")
    print(f"uptime: {load}  ({os.cpu_count()} cores)")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--candidates", default=",".join(CANDIDATES))
    args = ap.parse_args(argv)
    _header(argv)
    problems = report_slices()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PontryaginCovWarning)
        # scipy's BFGS update on the linear rows says so once per NLP
        warnings.filterwarnings("ignore", "delta_grad == 0.0", UserWarning)
        J_exact = np.array([solve_indirect(p).cost for p in problems])
        solve_direct(problems[0], nlp="slsqp")  # imports and derivations, counted nowhere
        if nlp_module.ipopt_available():
            solve_direct(problems[0], nlp="ipopt")
            peer_collocation(problems[0])
        print(f"\n{len(problems)} slices, cold, the candidates interleaved slice by slice; "
              f"J against solve_indirect\n")
        candidates = []
        for cand in args.candidates.split(","):
            why = _available(cand)
            if why is None:
                candidates.append(cand)
            else:
                print(f"{cand:<18s} {why}")
        rows = run(problems, candidates)
    print(f"{'candidate':<18s} {'total s':>8s} {'median':>7s} {'max s':>6s} {'slice':>5s} "
          f"{'iter':>6s} {'failed':>6s} {'capped':>6s} {'max rel dJ':>10s} {'median':>8s}")
    totals = {}
    for cand in candidates:
        t, nit, J, ok = (np.array(c) for c in zip(*rows[cand]))
        totals[cand] = t.sum()
        dJ = np.abs(J - J_exact) / J_exact
        print(f"{cand:<18s} {t.sum():8.2f} {np.median(t):7.3f} {t.max():6.2f} "
              f"{int(np.argmax(t)):5d} {int(nit[nit >= 0].sum()):6d} "
              f"{int((~ok.astype(bool)).sum()):6d} {int((nit < 0).sum()):6d} "
              f"{np.nanmax(dJ) if np.any(np.isfinite(dJ)) else np.nan:10.1e} "
              f"{np.nanmedian(dJ) if np.any(np.isfinite(dJ)) else np.nan:8.1e}")
    print("\nper slice, s (the slice's discs in brackets):")
    print("slice  " + " ".join(f"{c:>17s}" for c in candidates))
    for i, problem in enumerate(problems):
        print(f"{i:3d}({len(problem.obstacles)}) "
              + " ".join(f"{rows[c][i][0]:17.3f}" for c in candidates))
    if "casadi-legendre" in totals:
        print("\nratio to the peer (casadi-legendre):",
              ", ".join(f"{c} {t / totals['casadi-legendre']:.2f}" for c, t in totals.items()
                        if c != "casadi-legendre"))
    print(f"uptime at the end: {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
