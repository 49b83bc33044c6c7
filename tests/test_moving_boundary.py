"""Boundary arcs on moving discs, solved exactly (`MovingBoundaryArcBVP`).

The reference values come from outside the moving solve: a Galilean
transform of a static-disc slice (fixed tf), a cold direct solve, and the
jump conditions, the clearance and ``eta`` recomputed here from the state
and costate with the disc's centre computed here.
"""

import copy

import numpy as np
import pytest
import sympy as sp

from pontryagin_cov import Circle, SliceProblem, solve_indirect
from pontryagin_cov.ocp.boundary import solve_boundary_arc
from pontryagin_cov.ocp.contacts import detect_contacts
from pontryagin_cov.ocp.direct import solve_direct
from pontryagin_cov.ocp.moving import moving_conditions
from pontryagin_cov.ocp.problem import Constraint

W = 0.5
X0, XF = np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.0, 2.0, -1.0, 0.0])
DISC = (0.3, 1.0, 0.9)  # a U-turn round it rides it over an interval
T_FIXED = 4.0
V_GALILEO = np.array([0.4, -0.3])
V_FREE = (0.2, 0.1)  # free tf: it rides the disc, then touches it again as it moves up


def arcs_of(res, kind):
    return [a for a in res.arcs if a.kind == kind]


@pytest.fixture(scope="module")
def galilean():
    static = solve_indirect(SliceProblem(X0, XF, W, obstacles=[Circle(*DISC)], tf=T_FIXED))
    V = V_GALILEO
    moved = SliceProblem(X0 + np.r_[0, 0, V], XF + np.r_[V * T_FIXED, V], W,
                         obstacles=[Circle(*DISC, velocity=tuple(V))], tf=T_FIXED)
    return static, moved, solve_indirect(moved)


@pytest.fixture(scope="module")
def free_tf():
    problem = SliceProblem(X0, XF, W, obstacles=[Circle(*DISC, velocity=V_FREE)])
    return problem, solve_indirect(problem)


def test_galilean_transform_of_a_static_boundary_arc(galilean):
    """In the frame moving at V the moved slice is the static one: same u, J and junctions,
    and p'(t) = p(t) + V t (fixed tf: the cost of u is frame-independent)."""
    static, moved, res = galilean
    assert static.success and res.success, res.message
    assert "1 boundary arc(s)" in res.message
    assert res.cost == pytest.approx(static.cost, rel=1e-8)
    (b0,), (b1,) = arcs_of(static, "boundary"), arcs_of(res, "boundary")
    assert b1.t_start == pytest.approx(b0.t_start, abs=1e-6)
    assert b1.t_end == pytest.approx(b0.t_end, abs=1e-6)
    assert 1.0 < b0.t_start < b0.t_end < 3.0  # a ride of 1.42 s, not a touch
    t = np.linspace(0.0, T_FIXED, 4001)
    x0, x1 = static.sol(t), res.sol(t)
    assert np.max(np.abs(x1[:2] - (x0[:2] + V_GALILEO[:, None] * t))) < 1e-6
    assert np.max(np.abs(x1[2:4] - (x0[2:4] + V_GALILEO[:, None]))) < 1e-6
    assert np.max(np.abs(res.sol.control(t) - static.sol.control(t))) < 1e-5
    assert res.max_violation < 1e-8 and res.max_hamiltonian < 1e-6


def test_free_tf_against_a_cold_direct_solve(free_tf):
    """J and tf against a 120-node LGL solve from scratch, on one interval by IPOPT
    (the direct solver places no break at a circle's entry or exit, and its search
    for segments there ended unsettled on another BLAS kernel); the junctions within its
    contact runs. Measured: J rel. 4.7e-7, tf rel. 1.5e-6; its 1e-6 contact run
    starts 0.018 before the entry and ends 0.037 after the exit (the run of a cubic
    approach within a band), the touch 2.4e-4 from the exact one."""
    pytest.importorskip("casadi", reason="the ipopt extra (CasADi) is not installed")
    problem, res = free_tf
    assert res.success, res.message
    assert "1 boundary arc(s), 1 touch point(s)" in res.message
    direct = solve_direct(problem, n_nodes=120, segments=1, nlp="ipopt")
    assert direct.success, direct.message
    assert direct.cost == pytest.approx(res.cost, rel=1e-6)
    assert direct.tf == pytest.approx(res.tf, rel=1e-5)
    (b,), (touch,) = arcs_of(res, "boundary"), arcs_of(res, "touch")
    runs = detect_contacts(problem, direct.sol, direct.tf, band=1e-6)
    ride = [c for c in runs if c.kind == "boundary"]
    touches = [c for c in runs if c.kind == "touch"]
    assert len(ride) == 1 and len(touches) == 1
    assert ride[0].t_start < b.t_start < ride[0].t_start + 0.05
    assert ride[0].t_end - 0.08 < b.t_end < ride[0].t_end
    assert touches[0].t == pytest.approx(touch.t_start, abs=2e-3)
    t = np.linspace(0.0, min(res.tf, direct.tf), 2001)
    assert np.max(np.abs(direct.sol(t)[:2] - res.sol(t)[:2])) < 1e-3


def _relative(y, t, V):
    """``(q, z)``: position and velocity relative to the disc, its centre computed here."""
    centre = np.array(DISC[:2])[:, None] + np.asarray(V, dtype=float)[:, None] * t
    return y[:2] - centre, y[2:4] - np.asarray(V, dtype=float)[:, None]


def _H_free(y):
    return W + y[4] * y[2] + y[5] * y[3] - (y[6] ** 2 + y[7] ** 2) / (4 * (1 - W))


def _arc_control(y, t, V):
    """``(u, eta)`` on the arc: g'' = 0 (|z|^2 + q . u = 0) and dH_b/du = 0, by hand."""
    rho = DISC[2]
    q, z = _relative(y, t, V)
    lv = y[6:8]
    eta = rho * (np.sum(q * lv, axis=0) - 2 * (1 - W) * np.sum(z * z, axis=0)) / np.sum(q * q, axis=0)
    u = (-lv + eta * q / rho) / (2 * (1 - W))
    return u, eta


def _H_arc(y, t, V):
    u, _ = _arc_control(y, t, V)
    return (W + (1 - W) * np.sum(u * u, axis=0) + y[4] * y[2] + y[5] * y[3]
            + np.sum(y[6:8] * u, axis=0))


def _predicted_jumps():
    """The derivation's jumps of H (`MovingConditions.boundary_arc_conditions` and the
    touch point's), as functions of (x, t, multipliers)."""
    mc = moving_conditions()
    x, t = list(mc.x), mc.t
    a, b, rho, va, vb = mc.circle_params
    pi0, pi1 = sp.symbols("pi0 pi1", real=True)
    entry_H = mc.boundary_arc_conditions["entry"][1]
    xi1, xi2, z1, z2 = sp.symbols("xi1 xi2 zeta1 zeta2", real=True)
    back = {xi1: x[0] - a - va * t, xi2: x[1] - b - vb * t, z1: x[2] - va, z2: x[3] - vb}
    entry = sp.expand(entry_H.rhs - sp.Symbol("H(t_1^-)")).subs(back)
    touch = mc.concrete(mc.hamiltonian_jump)
    params = (a, b, rho, va, vb)
    return (sp.lambdify([x, t, params, pi0, pi1], entry),
            sp.lambdify([x, t, params, mc.nu], touch))


def test_hamiltonian_jumps_are_the_derived_ones(free_tf):
    problem, res = free_tf
    assert res.success, res.message
    V = V_FREE
    params = DISC + V
    entry_jump, touch_jump = _predicted_jumps()
    traj = res.sol
    (b,), (touch,) = arcs_of(res, "boundary"), arcs_of(res, "touch")
    kinds = {b.t_start: "entry", b.t_end: "exit", touch.t_start: "touch"}
    assert len(traj.junctions) == 3
    for k, tj in enumerate(traj.junctions):
        kind = kinds[min(kinds, key=lambda s: abs(s - tj))]
        left, right = (y[:, None] for y in traj.limits(k))
        tt = np.array([tj])
        if kind == "entry":
            actual = _H_arc(right, tt, V)[0] - _H_free(left)[0]
            predicted = entry_jump(left[:4, 0], tj, params, b.multiplier["pi0"],
                                   b.multiplier["pi1"])
            assert abs(predicted) > 1e-3  # the disc's motion makes H jump
        elif kind == "exit":
            actual, predicted = _H_free(right)[0] - _H_arc(left, tt, V)[0], 0.0
        else:
            actual = _H_free(right)[0] - _H_free(left)[0]
            predicted = touch_jump(left[:4, 0], tj, params, touch.multiplier)
            assert abs(predicted) > 1e-4
        assert actual == pytest.approx(predicted, abs=1e-8), kind
        assert res.H_jumps[k] == pytest.approx(actual, abs=1e-10)
    assert _H_free(res.sol(np.array([res.tf])))[0] == pytest.approx(0.0, abs=1e-8)
    # H is constant on each free arc
    edges = np.concatenate([[0.0], traj.junctions, [res.tf]])
    for i in (0, 2, 3):
        H = _H_free(traj(np.linspace(edges[i], edges[i + 1], 201)[1:-1]))
        assert np.ptp(H) < 1e-8


def test_eta_and_clearance_at_each_instant(free_tf):
    problem, res = free_tf
    (b,) = arcs_of(res, "boundary")
    t = np.linspace(b.t_start, b.t_end, 4001)[1:-1]
    _, eta = _arc_control(res.sol(t), t, V_FREE)
    assert np.min(eta) >= 0.0 and np.max(eta) > 0.1
    assert b.multiplier["eta_min"] >= -1e-9
    assert b.multiplier["eta_exit"] == pytest.approx(0.0, abs=1e-8)
    q, z = _relative(res.sol(t), t, V_FREE)
    assert np.max(np.abs(np.hypot(*q) - DISC[2])) < 1e-8  # rides the moving circle
    assert np.max(np.abs(np.sum(q * z, axis=0))) < 1e-7  # tangent relative velocity
    t = np.linspace(0.0, res.tf, 40001)
    q, _ = _relative(res.sol(t), t, V_FREE)
    assert np.min(np.hypot(*q)) >= DISC[2] - 1e-9


def test_zero_velocity_is_the_static_solve():
    """A 'moving circle' at velocity 0 through the moving BVP gives the static solve."""
    static = SliceProblem(X0, XF, W, obstacles=[Circle(*DISC)], tf=T_FIXED)
    seed = solve_indirect(static)
    contacts = detect_contacts(static, seed.sol, seed.tf, band=1e-3)
    assert [c.kind for c in contacts] == ["boundary"]
    still = copy.copy(static)
    c = static.constraints[-1]
    still.constraints = static.constraints[:-1] + (
        Constraint("moving circle", tuple(c.params) + (0.0, 0.0), c.name),)
    assert still.moving
    r0 = solve_boundary_arc(static, seed, contacts)
    r1 = solve_boundary_arc(still, seed, contacts)
    assert r0.success and r1.success, r1.message
    assert r1.cost == pytest.approx(r0.cost, rel=1e-13)
    assert [a.kind for a in r1.arcs] == [a.kind for a in r0.arcs] == ["free", "boundary", "free"]
    for a0, a1 in zip(r0.arcs, r1.arcs):
        assert (a1.t_start, a1.t_end) == pytest.approx((a0.t_start, a0.t_end), abs=1e-12)
    assert np.max(np.abs(r1.x - r0.x)) < 1e-12 and np.max(np.abs(r1.lam - r0.lam)) < 1e-12


def test_the_slice_start_time_places_the_disc():
    """The disc at (a, b) at the slice's start t0 = 3 is the t0 = 0 slice's: the same ride."""
    V = np.array(V_FREE)
    early = SliceProblem(X0, XF, W, obstacles=[Circle(*DISC, velocity=V_FREE)])
    late = SliceProblem(X0, XF, W, obstacles=[Circle(*(np.array(DISC[:2]) - 3.0 * V), DISC[2],
                                                     velocity=V_FREE)], t0=3.0)
    r0, r1 = solve_indirect(early), solve_indirect(late)
    assert r0.success and r1.success, r1.message
    assert r1.cost == pytest.approx(r0.cost, rel=1e-10)
    (b0,), (b1,) = arcs_of(r0, "boundary"), arcs_of(r1, "boundary")
    assert (b1.t_start, b1.t_end) == pytest.approx((b0.t_start, b0.t_end), abs=1e-8)


def test_junction_jacobian_matches_finite_differences(free_tf):
    """`bc_jac` of the moving BVP (the frame change, the durations' columns) against
    central differences of `bc`, at the solution and off it."""
    from pontryagin_cov.ocp.boundary import MovingBoundaryArcBVP

    problem, res = free_tf
    structure = [("boundary", 0), ("touch", 0)]
    bvp = MovingBoundaryArcBVP(problem, structure)
    bvp.check_square()
    assert bvp.frames == [None, 0, None, None]
    rng = np.random.default_rng(3)
    T = np.diff(np.concatenate([[0.0], res.sol.junctions, [res.tf]]))
    p = np.concatenate([T, [0.9, 0.3, 2.4]]) + 0.01 * rng.normal(size=7)
    ya, yb = rng.normal(size=32), rng.normal(size=32)
    ya[8:10] *= 0.1  # relative positions near the disc
    dya, dyb, dp = bvp.bc_jac(ya, yb, p)
    h = 1e-6
    for arg, jac in ((0, dya), (1, dyb), (2, dp)):
        base = [ya, yb, p]
        for col in range(jac.shape[1]):
            plus, minus = [v.copy() for v in base], [v.copy() for v in base]
            plus[arg][col] += h
            minus[arg][col] -= h
            fd = (bvp.bc(*plus) - bvp.bc(*minus)) / (2 * h)
            assert np.max(np.abs(fd - jac[:, col])) < 1e-6 * max(1.0, np.max(np.abs(fd))), \
                (arg, col)
