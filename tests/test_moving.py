"""Moving discs: ``Circle(..., velocity=(vx, vy))`` and ``SliceProblem(..., t0=T)``."""

import numpy as np
import pytest

from pontryagin_cov import Circle, SliceProblem, solve_indirect
from pontryagin_cov.ocp.verify import dense_violation

OBSTACLE_SLICE = dict(x0=[0, 0.375, 1, 0], xf=[10, 0.375, 1, 0], w=0.5, corridor=(0.125, 0.625))


def _fields(res):
    return (res.tf, res.cost, res.max_violation, res.message, res.x.tobytes(), res.lam.tobytes())


def test_circle_centre_moves_with_absolute_time():
    c = Circle(5, 0.3, 0.15, velocity=(2, -1))
    assert c.moving
    assert c.centre(1.5) == (8.0, -1.2)
    assert c.distance(8.0, -1.2 + 0.15, 1.5) == pytest.approx(0.0, abs=1e-15)
    assert not Circle(5, 0.3, 0.15).moving
    assert Circle(5, 0.3, 0.15).velocity == (0.0, 0.0)


@pytest.mark.parametrize("velocity, error", [("ab", TypeError), ((1,), ValueError),
                                             ((np.nan, 0), ValueError), ((True, 0), TypeError)])
def test_bad_velocity_names_the_argument(velocity, error):
    with pytest.raises(error, match="Circle.velocity"):
        Circle(1, 1, 1, velocity=velocity)


@pytest.mark.parametrize("t0, error", [("1", TypeError), (np.inf, ValueError), (None, TypeError)])
def test_bad_t0_names_the_argument(t0, error):
    with pytest.raises(error, match="t0"):
        SliceProblem(**OBSTACLE_SLICE, t0=t0)


def test_slice_sees_the_disc_where_it_is_at_t0():
    disc = Circle(1, 0.3, 0.15, velocity=(0.5, 0.0))
    p = SliceProblem(**OBSTACLE_SLICE, obstacles=[disc], t0=8.0)
    c = p.constraints[-1]
    assert c.kind == "moving circle"
    assert c.params == (5.0, 0.3, 0.15, 0.5, 0.0)   # the centre at t0 = 8, and the velocity
    assert c.centre(2.0) == (6.0, 0.3)
    # x0 inside the disc at the slice's start is refused, named
    with pytest.raises(ValueError, match="`x0`.*inside obstacle 0 at t = 0"):
        SliceProblem(**dict(OBSTACLE_SLICE, x0=[5, 0.3, 1, 0]), obstacles=[disc], t0=8.0)
    # with a fixed tf, xf inside the disc at tf is refused too
    with pytest.raises(ValueError, match="`xf`.*inside obstacle 0 at t = 4"):
        SliceProblem(**dict(OBSTACLE_SLICE, xf=[7, 0.3, 1, 0]), obstacles=[disc], t0=8.0, tf=4.0)


def test_violation_needs_the_time_of_each_point():
    p = SliceProblem(**OBSTACLE_SLICE, obstacles=[Circle(5, 0.3, 0.15, velocity=(1, 0))])
    with pytest.raises(ValueError, match="`t`"):
        p.violation([5.0], [0.3])
    # the point (6, 0.3) is the disc's centre at t = 1 only
    assert p.violation([6.0], [0.3], [1.0]) == pytest.approx(0.15, abs=1e-15)
    assert p.violation([6.0], [0.3], [0.0]) == 0.0


def test_velocity_zero_is_the_static_disc_byte_for_byte():
    static = solve_indirect(SliceProblem(**OBSTACLE_SLICE, obstacles=[Circle(5, 0.30, 0.15)]))
    zero = solve_indirect(SliceProblem(**OBSTACLE_SLICE, t0=3.0,
                                       obstacles=[Circle(5, 0.30, 0.15, velocity=(0, 0))]))
    assert _fields(zero) == _fields(static)
    assert static.tf == pytest.approx(5.88029829, abs=1e-8)
    assert repr(Circle(5, 0.30, 0.15, velocity=(0, 0))) == "Circle(x=5.0, y=0.3, r=0.15)"


def test_dense_check_measures_the_disc_at_each_instant():
    # a straight path x1 = t along x2 = 0.3, a disc on that line moving with it:
    # at rest it would be crossed; moving at speed 1 from x1 = 3 it stays 3 - 0.15 ahead
    p = SliceProblem(**OBSTACLE_SLICE, obstacles=[Circle(3, 0.3, 0.15, velocity=(1, 0))])
    path = lambda t: np.vstack([t, np.full_like(t, 0.3)])  # noqa: E731
    worst, per = dense_violation(p, path, 5.0)
    assert worst == 0.0
    assert per["obstacle 0"][0] == pytest.approx(3.0 - 0.15, abs=1e-12)
    q = SliceProblem(**OBSTACLE_SLICE, obstacles=[Circle(3, 0.3, 0.15)])
    assert dense_violation(q, path, 5.0)[0] == pytest.approx(0.15, abs=1e-9)


# --------------------------------------------------------------- solved slices
import warnings  # noqa: E402
from types import SimpleNamespace  # noqa: E402

from pontryagin_cov import free_extremal  # noqa: E402
from pontryagin_cov.exceptions import ConvergenceWarning  # noqa: E402
from pontryagin_cov.ocp.direct import solve_direct  # noqa: E402

ONCOMING = Circle(9, 0.30, 0.15, velocity=(-1, 0))  # meets the robot head-on, near t = 3.29


def _H(y, w):
    """The exact conditions' H at u*, written out: w + lam1 x3 + lam2 x4 - |lam_v|^2 / (4 (1 - w))."""
    return w + y[4] * y[2] + y[5] * y[3] - (y[6] ** 2 + y[7] ** 2) / (4 * (1 - w))


@pytest.fixture(scope="module")
def oncoming():
    p = SliceProblem(**OBSTACLE_SLICE, obstacles=[ONCOMING])
    return p, solve_indirect(p)


def test_a_disc_ahead_faster_than_the_robot_never_meets_it():
    """Ahead by 0.85 and faster than the free extremal's top speed: the gap only grows, so
    the slice is the free slice, the closed form, to the last bit."""
    free_problem = SliceProblem(**OBSTACLE_SLICE)
    ext = free_extremal(free_problem)
    t = np.linspace(0.0, ext.tf, 20001)
    top = float(np.max(np.hypot(*ext(t)[2:4])))
    # the closed form's top speed, at tf / 2: v(t) = 1 + 6 (L - T) t (T - t) / T^3
    assert top == pytest.approx(1 + 1.5 * (10 - ext.tf) / ext.tf, rel=1e-12)
    disc = Circle(1.0, 0.375, 0.15, velocity=(top + 0.05, 0.0))
    res = solve_indirect(SliceProblem(**OBSTACLE_SLICE, obstacles=[disc]))
    free = solve_indirect(free_problem)
    assert res.success and res.arcs == []
    assert _fields(res)[:2] == _fields(free)[:2] and res.x.tobytes() == free.x.tobytes()
    assert res.tf == pytest.approx(ext.tf, rel=1e-12) and res.cost == pytest.approx(ext.cost, rel=1e-10)
    assert res.constraint_distance["obstacle 0"][0] == pytest.approx(0.85, abs=1e-12)  # at t = 0


def test_galilean_frame_gives_the_static_slice():
    """Seen from a frame moving at V along the sweep, a disc at rest moves at -V and every
    state's velocity is shifted by -V; the corridor (horizontal) and the control (an
    acceleration) are unchanged, so at a fixed tf the moving-disc slice has the static
    slice's J, touch time and multiplier."""
    T, V = 6.0, 0.8
    static = solve_indirect(SliceProblem(**dict(OBSTACLE_SLICE, tf=T),
                                         obstacles=[Circle(5, 0.30, 0.15)]))
    frame = dict(OBSTACLE_SLICE, x0=[0, 0.375, 1 - V, 0], xf=[10 - V * T, 0.375, 1 - V, 0])
    moving = solve_indirect(SliceProblem(**frame, tf=T, t0=2.0,
                                         obstacles=[Circle(5 + 2.0 * V, 0.30, 0.15,
                                                           velocity=(-V, 0))]))
    assert static.success and moving.success
    assert moving.cost == pytest.approx(static.cost, rel=1e-9)
    (touch_s,), (touch_m,) = ([a for a in r.arcs if a.kind == "touch"] for r in (static, moving))
    assert touch_m.t_start == pytest.approx(touch_s.t_start, abs=1e-7)
    assert touch_m.multiplier == pytest.approx(touch_s.multiplier, rel=1e-6)


def test_indirect_and_a_cold_direct_solve_agree(oncoming):
    p, res = oncoming
    assert res.success and res.method == "indirect" and res.max_violation == 0.0
    direct = solve_direct(p, n_nodes=80)
    assert direct.success
    assert direct.cost == pytest.approx(res.cost, rel=1e-6)
    (touch,) = [a for a in res.arcs if a.kind == "touch"]
    assert touch.t_start == pytest.approx(3.2883153, abs=1e-6)
    assert direct.breaks[0] == pytest.approx(touch.t_start, abs=1e-5)


@pytest.mark.parametrize("disc, least_jump", [
    (ONCOMING, 2e-4),                                      # head-on: touched near its top
    (Circle(5, 0.9, 0.15, velocity=(0, -0.2)), 1e-2),      # coming down across the sweep
])
def test_the_hamiltonian_jumps_by_nu_dg_dt_at_each_touch(disc, least_jump):
    p = SliceProblem(**OBSTACLE_SLICE, obstacles=[disc])
    res = solve_indirect(p)
    assert res.success
    (k,) = [i for i, a in enumerate(res.arcs) if a.kind == "touch"]
    touch = res.arcs[k]
    left, right = res.sol.limits(k // 2)
    c = p.constraints[-1]
    g_t = float(c.g_t(left[0], left[1], touch.t_start))
    jump = _H(right, p.w) - _H(left, p.w)
    # H(t1+) = H(t1-) - nu g_t (Bryson and Ho's + nu' g_t with nu' = -nu)
    assert jump == pytest.approx(-touch.multiplier * g_t, abs=1e-8)
    assert abs(jump) > least_jump                         # a real jump, not a rounding
    assert touch.multiplier > 0
    assert _H(res.sol(np.array([res.tf]))[:, 0], p.w) == pytest.approx(0.0, abs=1e-8)  # H(tf) = 0
    # the touch is tangent relative to the disc: grad g . (v - v_disc) = 0
    v_rel = left[2:4] - np.array(disc.velocity)
    assert float(c.grad(left[0], left[1], touch.t_start) @ v_rel) == pytest.approx(0.0, abs=1e-8)


def test_dH_dt_on_each_arc_is_its_explicit_part(oncoming):
    """Exact extremal: on a free arc no constraint acts, dH/dt|explicit = 0, H constant.
    Penalty extremal: dH/dt = mu P'(g) dg/dt|explicit, integrated, against H itself."""
    from pontryagin_cov.ocp.moving import numeric_conditions, penalty_hamiltonian
    from pontryagin_cov.ocp.penalty import MuSchedule, penalty_continuation
    from pontryagin_cov.ocp.indirect import _penalty_start
    from pontryagin_cov.ocp.guess import initial_mesh
    from pontryagin_cov.ocp.results import bvp_trajectory

    p, res = oncoming
    for arc in (a for a in res.arcs if a.kind == "free"):
        t = np.linspace(arc.t_start, arc.t_end, 401)[1:-1]
        H = _H(res.sol(t), p.w)
        assert np.max(np.abs(H - H[0])) < 1e-9
    tau, y, pp = initial_mesh(p, None)
    ext = free_extremal(p)
    free = SimpleNamespace(x=tau, y=y, p=pp, sol=lambda s: ext(s * pp[0]))  # the route's mesh
    cont = penalty_continuation(p, _penalty_start(p, free), target=0.0, tol=1e-7,
                                schedule=MuSchedule(mu0=1e2, mu_max=1e2), max_nodes=5000)
    num, traj = cont["num"], bvp_trajectory(cont["res"])
    assert num.mu == 1e2 and cont["res"].success
    H_of_t, reference = penalty_hamiltonian(num, traj)
    t = np.linspace(0.0, traj.tf, 2001)
    H = H_of_t(t)
    assert np.ptp(H) > 1e-3                                   # H is not constant
    assert np.max(np.abs(H - H[-1] - reference(t))) < 1e-6
    assert H[-1] == pytest.approx(0.0, abs=1e-8)              # H(tf) = 0


def _independent_penetration(problem, discs, sol, tf, n=40001):
    """Deepest penetration of the discs, each at its own absolute time, on n samples."""
    t = np.linspace(0.0, tf, n)
    x = sol(t)[:2]
    worst = 0.0
    for d in discs:
        cx = d.x + d.velocity[0] * (problem.t0 + t)
        cy = d.y + d.velocity[1] * (problem.t0 + t)
        worst = max(worst, float(np.max(d.r - np.hypot(x[0] - cx, x[1] - cy))))
    return worst


def test_fuzz_no_success_penetrates_a_moving_disc():
    """Each disc is placed to meet the free extremal at a random time (near its path
    there), so that most slices have contacts."""
    rng = np.random.default_rng(7)
    ext = free_extremal(SliceProblem(**OBSTACLE_SLICE))
    outcomes, touched = [], 0
    for _ in range(16):
        discs, t0 = [], float(rng.uniform(0, 3))
        for _ in range(rng.integers(1, 4)):
            speed, angle = rng.uniform(0, 1), rng.uniform(0, 2 * np.pi)
            v = (speed * np.cos(angle), speed * np.sin(angle))
            tc = rng.uniform(0.15, 0.85) * ext.tf
            meet = ext(np.array([tc]))[:2, 0] + rng.uniform(-0.15, 0.15, size=2)
            discs.append(Circle(meet[0] - v[0] * (t0 + tc), meet[1] - v[1] * (t0 + tc),
                                rng.uniform(0.05, 0.2), velocity=v))
        try:
            p = SliceProblem(**OBSTACLE_SLICE, obstacles=discs, t0=t0)
        except ValueError:  # x0 inside a disc at t0: refused by name, as it must be
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            res = solve_indirect(p, time_budget=4.0)
        outcomes.append(res.success)
        touched += any(a.kind == "touch" for a in res.arcs)
        if res.success:
            assert _independent_penetration(p, discs, res.sol, res.tf) <= 1e-6
            assert res.max_hamiltonian <= 1e-6
        else:
            assert res.message and res.status != 0
    assert len(outcomes) >= 10 and sum(outcomes) >= 6 and touched >= 4
