"""The NLP solvers behind the direct transcription (`pontryagin_cov.ocp.nlp`):
SLSQP and IPOPT give the same, exact, answers; the derivatives IPOPT gets are
the transcription's own; a missing CasADi is named; the verdict is the same."""

import sys

import numpy as np
import pytest

from pontryagin_cov.exceptions import MissingExtra, NOT_CONVERGED
from pontryagin_cov.ocp import nlp
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.guess import free_extremal
from pontryagin_cov.ocp.indirect import solve_indirect
from pontryagin_cov.ocp.problem import Circle, SliceProblem
from pontryagin_cov.ocp.transcription import DirectTranscription, Mesh
from conftest import make_obstacle_slice

casadi = pytest.importorskip("casadi", reason="the ipopt extra (CasADi) is not installed")

L = 10.0
SOLVERS = ["slsqp", "ipopt", "auto"]


@pytest.fixture(scope="module")
def obstacle_exact():
    res = solve_indirect(make_obstacle_slice())
    assert res.success and res.method == "indirect"
    return res


@pytest.mark.parametrize("solver", SOLVERS)
def test_free_slice_closed_form(solver):
    w = 0.5
    p = SliceProblem([0, 0, 0, 0], [L, 0, 0, 0], w=w)
    res = solve_direct(p, n_nodes=20, nlp=solver)
    assert res.success
    tf = (36 * (1 - w) * L**2 / w) ** 0.25
    assert res.tf == pytest.approx(tf, abs=1e-7)
    assert res.cost == pytest.approx(w * tf + (1 - w) * 12 * L**2 / tf**3, abs=1e-7)
    # the costates from the KKT multipliers: lam1 = -24 (1 - w) L / tf^3, lam_v = -2 (1 - w) u
    exact = free_extremal(p)(res.t_nodes)
    np.testing.assert_allclose(res.lam_nodes, exact[4:], atol=1e-5)
    np.testing.assert_allclose(res.lam_nodes[0], -24 * (1 - w) * L / tf**3, atol=1e-5)


@pytest.mark.parametrize("solver", SOLVERS)
def test_obstacle_slice_against_the_indirect_solution(solver, obstacle_exact):
    e = obstacle_exact
    d = solve_direct(make_obstacle_slice(), nlp=solver)
    assert d.success and d.n_segments == 2 and d.free_breaks
    assert d.cost == pytest.approx(e.cost, rel=1e-6)
    touch = [a for a in e.arcs if a.kind == "touch"][0]
    assert d.breaks == pytest.approx([touch.t_start], abs=1e-5)
    # IPOPT's multipliers, negated, in SLSQP's convention: the jump multiplier nu >= 0
    mu = d.constraint_multipliers["obstacle 0"]
    assert mu["total"] == pytest.approx(touch.multiplier, rel=1e-4)
    # costates at every node against the exact ones, on each side of the touch
    for k in range(d.n_segments):
        sl = slice(int(np.sum(d.segment_nodes[:k])), int(np.sum(d.segment_nodes[:k + 1])))
        t = np.clip(d.t_nodes[sl], e.tf * 1e-9, e.tf * (1 - 1e-9))
        t[np.isclose(t, touch.t_start)] = touch.t_start + (1e-9 if k else -1e-9)
        np.testing.assert_allclose(d.lam_nodes[:, sl], e.sol(t)[4:], atol=1e-5)


def report_slice_25():
    """Slice 25 of the report's field: two discs, four segments; 160 SLSQP iterations."""
    from pontryagin_cov import Field, make_slices, random_obstacles

    field = Field.rectangle(10, 10)
    slices, _ = make_slices(field, 0.125, random_obstacles(field, 10, seed=0), w=0.5)
    return slices[25].problem


def test_hard_report_slice_by_ipopt():
    p = report_slice_25()
    e = solve_indirect(p)
    d = solve_direct(p, nlp="auto")
    assert e.success and d.success
    assert d.cost == pytest.approx(e.cost, rel=1e-6)
    assert d.nlp.method == "ipopt"


def _transcription(tf=None, moving=False, free_breaks=True):
    """A two-segment transcription with a touch, free breaks, discs and corridor rows;
    ``moving``: both discs move (their rows at each row's own time)."""
    v = [(-1.0, 0.0), (0.1, -0.05)] if moving else [(0, 0), (0, 0)]
    p = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625),
                     obstacles=[Circle(9 if moving else 5, 0.30, 0.15, velocity=v[0]),
                                Circle(7, 0.5, 0.05, velocity=v[1])], tf=tf, t0=1.0)
    disc = [c for c in p.constraints if c.name == "obstacle 0"][0]
    return DirectTranscription(p, Mesh([8, 9], (0.45, 0.55), free_breaks=free_breaks), 1,
                               touches=[(1, disc)])


@pytest.mark.parametrize("tf, moving, free_breaks", [
    (None, False, True), (6.0, False, True),
    (None, True, True), (6.0, True, True), (None, True, False),  # rows depend on h (or tf)
])
def test_ipopt_rows_and_derivatives_are_the_transcriptions(tf, moving, free_breaks):
    tr = _transcription(tf, moving, free_breaks)
    assert tr.problem.moving == moving
    rng = np.random.default_rng(1)
    z = tr.guess_from(free_extremal(tr.problem), lambda t: free_extremal(tr.problem)(t)[6:] * -1.0,
                      np.array([2.7, 3.2])) + 0.01 * rng.standard_normal(tr.n_free)
    sc = 0.5 + rng.uniform(size=tr.n_free)
    problem, derivatives = nlp._ipopt_problem(casadi, tr, sc)
    zs = z / sc
    f, grad = derivatives["grad_f"](zs, [])
    g, jac = derivatives["jac_g"](zs, [])
    assert float(f) == pytest.approx(tr.cost(z), rel=1e-14)
    np.testing.assert_allclose(grad.full().ravel(), tr.cost_grad(z) * sc, rtol=1e-12, atol=1e-12)
    rows = np.concatenate([tr.equalities(z), tr.inequalities(z)])
    np.testing.assert_allclose(g.full().ravel(), rows, atol=1e-12)
    dense = np.vstack([tr.equalities_jac(z), tr.inequalities_jac(z)]) * sc
    np.testing.assert_allclose(jac.full(), dense, atol=1e-12)
    # the Hessian of the Lagrangian against differences of the analytic gradients
    lam = rng.standard_normal(rows.size)
    H = derivatives["hess_lag"](zs, [], 1.0, lam).full()
    H = H + np.triu(H, 1).T

    def grad_L(x):
        zz = sc * x
        J = np.vstack([tr.equalities_jac(zz), tr.inequalities_jac(zz)]) * sc
        return tr.cost_grad(zz) * sc + J.T @ lam

    eps = 1e-6
    fd = np.column_stack([(grad_L(zs + eps * e) - grad_L(zs - eps * e)) / (2 * eps)
                          for e in np.eye(zs.size)])
    np.testing.assert_allclose(H, fd, atol=1e-6)


@pytest.fixture(scope="module")
def oncoming_exact():
    """A disc coming head-on at speed 1, touched near t = 3.29 (`tests/test_moving.py`)."""
    p = SliceProblem([0, 0.375, 1, 0], [10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625),
                     obstacles=[Circle(9, 0.30, 0.15, velocity=(-1, 0))])
    res = solve_indirect(p)
    assert res.success and res.method == "indirect"
    return p, res


@pytest.mark.parametrize("solver", SOLVERS)
def test_moving_disc_slice_by_each_nlp_against_the_indirect_solution(solver, oncoming_exact):
    p, e = oncoming_exact
    d = solve_direct(p, nlp=solver)
    assert d.success and d.n_segments == 2
    assert d.nlp.method == ("slsqp" if solver == "auto" else solver)  # 40 nodes: a small NLP
    assert d.cost == pytest.approx(e.cost, rel=1e-6)
    (touch,) = [a for a in e.arcs if a.kind == "touch"]
    assert d.breaks == pytest.approx([touch.t_start], abs=1e-5)
    assert d.constraint_multipliers["obstacle 0"]["total"] == pytest.approx(touch.multiplier,
                                                                            rel=1e-4)
    # every node clears the disc where it is at that node's own time
    a, b, rho = 9.0 - d.t_nodes, 0.30, 0.15
    gap = np.hypot(d.x_nodes[0] - a, d.x_nodes[1] - b) - rho
    assert gap.min() > -1e-9
    assert gap.min() < 1e-6  # the touch node sits on the disc


def test_auto_sends_a_large_moving_disc_nlp_to_ipopt(oncoming_exact):
    p, e = oncoming_exact
    d = solve_direct(p, n_nodes=60, nlp="auto")
    assert d.success and d.nlp.method == "ipopt"
    assert d.cost == pytest.approx(e.cost, rel=1e-6)
    (touch,) = [a for a in e.arcs if a.kind == "touch"]
    assert d.breaks == pytest.approx([touch.t_start], abs=1e-5)


def test_unconverged_ipopt_is_reported_by_the_verdict():
    with pytest.warns(RuntimeWarning, match="direct"):
        res = solve_direct(make_obstacle_slice(), nlp="ipopt", max_iter=3, max_refine=0)
    assert not res.success and res.status == NOT_CONVERGED
    assert "IPOPT" in res.message and res.nlp.method == "ipopt"


def test_auto_picks_slsqp_for_small_nlps():
    res = solve_direct(SliceProblem([0, 0, 0, 0], [L, 0, 0, 0], w=0.5), n_nodes=20, nlp="auto")
    assert res.success and res.nlp.method == "slsqp"


def test_without_casadi(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi raises ImportError
    p = SliceProblem([0, 0, 0, 0], [L, 0, 0, 0], w=0.5)
    with pytest.raises(MissingExtra, match=r"pontryagin_cov\[ipopt\]"):
        solve_direct(p, nlp="ipopt")
    assert nlp.resolve_nlp("auto") == "slsqp"
    res = solve_direct(make_obstacle_slice(), nlp="auto")
    assert res.success and res.nlp.method == "slsqp"


@pytest.mark.parametrize("kwargs, name", [({"nlp": "newton"}, "nlp"),
                                          ({"nlp_options": ["tol"]}, "nlp_options")])
def test_bad_nlp_arguments(kwargs, name):
    with pytest.raises(ValueError, match=f"`{name}`"):
        solve_direct(SliceProblem([0, 0, 0, 0], [L, 0, 0, 0], w=0.5), **kwargs)
