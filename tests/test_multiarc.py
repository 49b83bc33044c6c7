"""Exact constrained extremals: touch points, mixed contacts, a flat boundary arc."""

import numpy as np
import pytest
from scipy.optimize import brentq

from pontryagin_cov import Circle, SliceProblem, solve_indirect
from pontryagin_cov.ocp import indirect, multiarc
from pontryagin_cov.ocp.contacts import detect_contacts
from pontryagin_cov.ocp.direct import solve_direct
from conftest import make_obstacle_slice

C = (0.125, 0.625)
X0, XF = [0, 0.375, 1, 0], [10, 0.375, 1, 0]


def verify_exact(res, problem):
    """Every check of an exact extremal, done again here from the solution itself."""
    assert res.success and res.method == "indirect"
    assert res.max_violation <= 1e-9
    assert res.max_hamiltonian <= 1e-6
    touches = [a for a in res.arcs if a.kind == "touch"]
    assert touches
    cons = {c.name: c for c in problem.constraints}
    for a in touches:
        assert a.multiplier > 0
        c = cons[a.constraint]
        y = res.sol(np.array([a.t_start]))[:, 0]
        assert abs(c.g(y[0], y[1])) <= 1e-9  # on the boundary
        assert abs(c.grad(y[0], y[1]) @ y[2:4]) <= 1e-8  # tangent to it
        # the costate jumps by nu * grad g, and H is continuous
        k = list(res.sol.junctions).index(a.t_start)
        left, right = res.sol.limits(k)
        jump = np.zeros(4)
        jump[:2] = a.multiplier * c.grad(left[0], left[1])
        np.testing.assert_allclose(right[4:] - left[4:], jump, atol=1e-8)
    return touches


def test_obstacle_slice_jump_matches_direct_multiplier():
    p = make_obstacle_slice()
    exact = solve_indirect(p)
    (touch,) = verify_exact(exact, p)
    direct = solve_direct(p, n_nodes=40)
    assert direct.success
    nu_direct = direct.constraint_multipliers["obstacle 0"]["total"]
    assert nu_direct == pytest.approx(touch.multiplier, abs=1e-4)
    assert abs(direct.cost - exact.cost) / exact.cost < 1e-5
    # the jump in lam2 itself
    k = list(exact.sol.junctions).index(touch.t_start)
    left, right = exact.sol.limits(k)
    assert right[5] - left[5] == pytest.approx(touch.multiplier * (0.45 - 0.30) / 0.15, rel=1e-9)


@pytest.mark.parametrize(
    "obstacles, n_touch",
    [
        ([Circle(3.2, 0.28, 0.15)], 1),  # off-centre: contact not at tf / 2
        ([Circle(3, 0.28, 0.15), Circle(6.5, 0.5, 0.12)], 2),  # two obstacles
    ],
)
def test_touch_points_cross_checked_against_direct(obstacles, n_touch):
    p = SliceProblem(X0, XF, 0.5, corridor=C, obstacles=obstacles)
    exact = solve_indirect(p)
    touches = verify_exact(exact, p)
    assert len(touches) == n_touch
    if n_touch == 1:
        assert abs(touches[0].t_start - exact.tf / 2) > 0.5
    direct = solve_direct(p, n_nodes=40, constraint_tol=1e-4)
    assert direct.success
    # The direct solution meets the keep-out only to its own tolerance, so it
    # may undercut the exact optimum by about that much, never more.
    assert abs(direct.cost - exact.cost) / exact.cost < 1e-5
    assert direct.cost >= exact.cost - 1e-6 - 10 * direct.max_violation
    for a in touches:
        est = direct.constraint_multipliers[a.constraint]["total"]
        assert est == pytest.approx(a.multiplier, rel=1e-3)


def test_obstacle_and_corridor_edge_mixed():
    """An upward start velocity carries the path over an obstacle and then
    against the lower corridor edge: two contacts of different kinds."""
    p = SliceProblem([0, 0.375, 1, 0.2003679156443463], XF, 0.5, corridor=C,
                     obstacles=[Circle(2.1445905110180172, 0.4472898583727596, 0.23699221883733007)])
    exact = solve_indirect(p)
    touches = verify_exact(exact, p)
    assert [a.constraint for a in touches] == ["obstacle 0", "corridor lo"]
    # The constrained optimum costs more than either single-constraint problem.
    only_obstacle = solve_indirect(SliceProblem(p.x0, p.xf, 0.5, obstacles=p.obstacles))
    assert exact.cost > only_obstacle.cost


def test_flat_boundary_arc_closed_form():
    """Bryson-Denham on the corridor edge: an upward start velocity of 1 and
    the edge 0.225 above the start give a boundary arc x2 = hi.

    Each end piece of x2 is a cubic from (0.375, +-1) to (hi, 0); it stays
    below hi only for a duration tau <= 3 L (L = hi - 0.375), and its energy
    12 (L - tau/2)^2 / tau^3 + 1 / tau decreases in tau, so tau = 3 L with
    energy 4 / (9 L) each. x1 is the free equal-speed profile, so
    J = min_T [w T + (1 - w) 12 (10 - T)^2 / T^3] + (1 - w) 8 / (9 L).
    """
    w, hi = 0.5, 0.6
    L = hi - 0.375
    p = SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], w, corridor=(0.125, hi))
    res = solve_indirect(p)
    touches = verify_exact(res, p)
    assert [a.constraint for a in touches] == ["corridor hi", "corridor hi"]

    def dJ(T):
        return w + (1 - w) * (-24 * (10 - T) / T**3 - 36 * (10 - T) ** 2 / T**4)

    T = brentq(dJ, 1, 9.99, xtol=1e-15, rtol=1e-15)
    J = w * T + (1 - w) * 12 * (10 - T) ** 2 / T**3 + (1 - w) * 8 / (9 * L)
    assert res.tf == pytest.approx(T, rel=1e-8)
    assert res.cost == pytest.approx(J, rel=1e-8)
    assert touches[0].t_start == pytest.approx(3 * L, rel=1e-8)
    assert touches[1].t_start == pytest.approx(T - 3 * L, rel=1e-8)
    # On the arc between them the path rides the edge with u2 = 0.
    t = np.linspace(touches[0].t_start, touches[1].t_start, 50)[1:-1]
    y = res.sol(t)
    np.testing.assert_allclose(y[1], hi, atol=1e-10)
    np.testing.assert_allclose(y[7], 0.0, atol=1e-9)  # lam4 = -2 (1 - w) u2


def test_detect_contacts_touch_and_boundary():
    """A deep chord through an obstacle and a short dent are touches; a long
    shallow run along an edge is a boundary arc."""
    p = SliceProblem(X0, XF, 0.5, corridor=C, obstacles=[Circle(2.0, 0.35, 0.1)])

    def seed(t):
        x2 = 0.375 + 0.0 * t  # crosses the obstacle around t = 2
        x2 = np.where(np.abs(t - 5) < 0.05, 0.124, x2)  # shallow, short
        x2 = np.where((t > 7) & (t < 9), 0.6251, x2)  # shallow, long
        return np.vstack([t, x2])

    contacts = detect_contacts(p, seed, 10.0, band=0.0)
    kinds = [(c.name, c.kind) for c in contacts]
    assert kinds == [("obstacle 0", "touch"), ("corridor lo", "touch"),
                     ("corridor hi", "boundary")]
    assert contacts[0].t == pytest.approx(2.0, abs=2e-3)
    assert contacts[0].depth == pytest.approx(-0.075, abs=1e-5)
    assert contacts[2].t_start == pytest.approx(7.0, abs=3e-3)
    assert contacts[2].t_end == pytest.approx(9.0, abs=3e-3)


def test_forty_random_obstacle_slices_all_exact():
    """40 reproducible slices with one or two obstacles cutting the sweep line."""
    rng = np.random.default_rng(2026)
    r, y = 0.125, 0.375
    outcomes = []
    while len(outcomes) < 40:
        obs = []
        for _ in range(rng.integers(1, 3)):
            rad = max(np.sqrt(0.06 * rng.uniform()), 0.02)
            obs.append(Circle(rng.uniform(1, 9), y + rng.uniform(-2 * r, 2 * r), rad))
        if not all(abs(c.y - y) < c.r for c in obs):
            continue  # keep slices whose free line cuts every obstacle
        p = SliceProblem([0, y, 1, 0], [10, y, 1, 0], 0.5, corridor=(y - 2 * r + 0.01, y + 2 * r),
                         obstacles=obs)
        res = solve_indirect(p)
        outcomes.append((res.method, res.success))
        if res.method == "indirect":
            verify_exact(res, p)
        else:
            assert "penalty-only" in res.message
    assert outcomes.count(("indirect", True)) == 40


def test_one_sided_corridor_is_enforced():
    """The flat boundary arc again, with only the upper edge given: same optimum."""
    both = solve_indirect(SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], 0.5,
                                       corridor=(0.125, 0.6)))
    upper = solve_indirect(SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], 0.5,
                                        corridor=(None, 0.6)))
    free = solve_indirect(SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], 0.5))
    assert upper.success and upper.max_violation <= 1e-9
    assert upper.cost == pytest.approx(both.cost, rel=1e-10)
    assert upper.cost - free.cost > 1.0  # the constraint really acts


def test_flat_boundary_arc_meets_the_boundary_arc_conditions():
    """The touch-pair representation of the corridor boundary arc satisfies the
    textbook boundary-arc conditions (derived by SymPy): between entry and exit
    the arc control law gives the solution's control, with multiplier eta = 0."""
    from pontryagin_cov.ocp.boundary import boundary_arc_functions

    p = SliceProblem([0, 0.375, 1, 1.0], [10, 0.375, 1, -1.0], 0.5, corridor=(0.125, 0.6))
    res = solve_indirect(p)
    entry, exit_ = [a.t_start for a in res.arcs if a.kind == "touch"]
    t = np.linspace(entry, exit_, 60)[1:-1]
    y = res.sol(t)
    edge = next(c for c in p.constraints if c.name == "corridor hi")
    eta, u_arc = boundary_arc_functions(edge)
    np.testing.assert_allclose(eta(y, p.w), 0.0, atol=1e-10)
    np.testing.assert_allclose(u_arc(y, p.w), -y[6:8] / (2 * (1 - p.w)), atol=1e-10)


def test_small_obstacle_between_dense_samples_is_not_missed():
    """A long slice (L = 1000) with a disc of radius 0.1 on the line: a fixed
    grid of 4001 samples steps 0.37 units and would step over it."""
    p = SliceProblem([0, 0, 1, 0], [1000, 0, 1, 0], 0.5, obstacles=[Circle(500.6, 0.0, 0.1)])
    res = solve_indirect(p)
    verify_exact(res, p)
    t = np.linspace(0, res.tf, 400001)
    y = res.sol(t)
    assert p.constraints[0].distance(y[0], y[1]).min() >= -1e-9


def test_cheaper_side_of_an_obstacle_is_chosen():
    """Disc A sits on the line; under it disc B squeezes the nearer (lower)
    side. Forcing the upper side with a third disc under A gives a path that
    is feasible for the two-disc slice, so the two-disc optimum can be no
    dearer than it; passing under A costs 3.50536 (measured) and is rejected."""
    A, B = Circle(5, 0.02, 0.3), Circle(4.0, -0.6, 0.4)
    res = solve_indirect(SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, obstacles=[A, B]))
    forced = solve_indirect(SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5,
                                         obstacles=[A, B, Circle(5, -0.4, 0.15)]))
    assert res.success and forced.success
    assert res.cost == pytest.approx(forced.cost, rel=1e-9)
    assert res.sol(np.array([res.tf / 2]))[1, 0] > 0.3  # over A


@pytest.mark.parametrize("corridor, above", [(None, True), ((-0.35, None), True)])
def test_overlapping_discs_passed_as_one(corridor, above):
    obstacles = ([Circle(5, 0.05, 0.3), Circle(5.4, -0.25, 0.3)] if corridor is None
                 else [Circle(5, 0.1, 0.3), Circle(5.2, -0.1, 0.3)])
    p = SliceProblem([0, 0, 1, 0], [10, 0, 1, 0], 0.5, corridor=corridor, obstacles=obstacles)
    res = solve_indirect(p)
    verify_exact(res, p)
    x2_at = res.sol(np.linspace(0, res.tf, 2001))
    k = np.argmin(np.abs(x2_at[0] - 5.0))
    assert (x2_at[1, k] > 0.34) == above


def test_direct_guess_seeds_the_exact_solve_with_x1_bounds():
    """Contacts of x1 >= 0 and x1 <= 10 at the end states are no interior contacts."""
    p = make_obstacle_slice(x1_bounds=(0.0, 10.0))
    guess = solve_direct(p, n_nodes=40, constraint_tol=1e-4)
    res = solve_indirect(p, guess=guess)
    assert res.seed == "guess"
    verify_exact(res, p)


def test_curved_boundary_arc_through_solve_indirect():
    """A U-turn around a disc rides on it over an interval: solve_indirect's
    route returns the exact extremal, not the penalty one and not touch points
    standing in for the arc (with Newton on log durations the free seed gave two
    touches of the disc with the cubic between them 1.9e-7 inside it and J 7e-8
    below the exact one: such touches seed the boundary-arc BVP);
    tests/test_boundary.py checks it against the direct solver."""
    p = SliceProblem([0, 0, 1, 0], [0, 2, -1, 0], 0.5, obstacles=[Circle(0.3, 1, 0.9)])
    res = solve_indirect(p)
    assert res.success and res.method == "indirect"
    kinds = [a.kind for a in res.arcs]
    assert kinds == ["free", "boundary", "free"]
    assert res.max_violation <= 1e-9
    a = res.arcs[1]
    t = np.linspace(a.t_start, a.t_end, 101)
    y = res.sol(t)
    np.testing.assert_allclose(p.constraints[0].distance(y[0], y[1]), 0.0, atol=1e-8)
    assert a.multiplier["eta_min"] >= -1e-12  # eta falls to 0 at the exit
    assert res.cost == pytest.approx(2.932724235, rel=1e-8)  # direct N = 60: 2.932724222


def test_wide_disc_across_the_free_extremal_is_no_boundary_arc(monkeypatch):
    """Issue reproducer: a disc of radius 2.7 lies across the free extremal, which
    crosses it over an interval. That is no curved boundary arc (the free path
    ignores the discs); the touch-point structure solves it, J = 2.09893026 as
    the direct-seeded solve found, each side of every disc group verified."""
    p = SliceProblem(
        [5.284911451702028, 7.63650239801926, 0.9350783010288213, 0.03068656560217109],
        [7.7933967239778745, 7.961133044600447, 0.284265013022603, -0.2742658593121683],
        0.6541487958243178, corridor=(5.954738510110243, 9.412218386740856),
        obstacles=[Circle(7.706270143157416, 5.182411419730465, 2.671885517825972),
                   Circle(5.365845360299845, 7.712389556317682, 0.07580140408000668),
                   Circle(6.890746267025431, 7.8439951549667795, 0.001),
                   Circle(6.4613369387627175, 6.598013588171939, 0.1962288780742938),
                   Circle(6.389932863216707, 6.321879887689972, 0.18093198449022607)])
    first = solve_indirect(p)  # the lateral seed comes first, and finds the same extremal
    assert first.success and first.seed == "lateral"
    assert first.cost == pytest.approx(2.09893026, abs=1e-8)
    monkeypatch.setattr(indirect._Route, "exact_from_lateral", lambda self: None)
    res = solve_indirect(p)
    assert res.success and res.method == "indirect" and res.seed == "free"
    assert res.cost == pytest.approx(2.09893026, abs=1e-8)
    assert res.max_violation <= 1e-9
    # the boundary-arc BVP was not entered: no mesh beyond the multi-arc cut
    assert res.n_nodes <= 300 * len(res.arcs)
    d = solve_direct(p)
    assert d.success and d.cost == pytest.approx(res.cost, rel=1e-6)


def test_end_state_on_a_boundary_by_rounding_is_no_contact(monkeypatch):
    """The start on x1 >= 0 is no contact even when the seed reads x1(0) = -1e-30.

    Measured: the free extremal of a 20 x 20 field's slice gave x1(0) = -1.7e-34,
    the start became a contact at t = 0 and the free seed failed ("contact times
    are not strictly inside"), so the slice went to the direct seeds (4 s
    instead of 0.04 s). Its exact extremal is the direct solution's
    (J = 5.676948071475, SLSQP on 5 segments).
    """
    p = SliceProblem([0.0, 0.0, 1.0, 0.0], [20.0, 0.0, 1.0, 0.0], 0.5, corridor=(-0.25, 0.25),
                     obstacles=[Circle(2.2644421684564655, -0.11267617279564135, 0.2340199449548335),
                                Circle(16.961158780604293, -0.07134313405548554, 0.012818346625399303),
                                Circle(3.3442454973181572, 0.1973063624543645, 0.2173152052878974)],
                     x1_bounds=(0.0, 20.0))

    def seed(t):
        t = np.atleast_1d(t)
        return np.vstack([t - 1e-30, 0.0 * t])

    contacts = detect_contacts(p, seed, 20.0, band=0.0)
    assert [c.name for c in contacts] == ["obstacle 0", "obstacle 2"]
    first = solve_indirect(p)  # the lateral seed comes first, and finds the same extremal
    assert first.success and first.seed == "lateral"
    assert first.cost == pytest.approx(5.676948071475, abs=1e-9)
    monkeypatch.setattr(indirect._Route, "exact_from_lateral", lambda self: None)
    res = solve_indirect(p)
    assert res.success and res.seed == "free"
    assert res.cost == pytest.approx(5.676948071475, abs=1e-9)
    verify_exact(res, p)


def _captured_structures(monkeypatch, problem):
    """The arguments of the solve_structures call of solve_indirect's free seed (the
    lateral seed, tried before it, taken away)."""
    calls = []
    real = multiarc.solve_structures

    def spy(problem, seed, tf, contacts, **kw):
        calls.append((seed, tf, contacts, kw))
        return real(problem, seed, tf, contacts, **kw)

    monkeypatch.setattr(indirect, "solve_structures", spy)
    monkeypatch.setattr(indirect._Route, "exact_from_lateral", lambda self: None)
    res = solve_indirect(problem)
    monkeypatch.undo()
    return res, calls[0]


@pytest.mark.parametrize("case", range(4))
def test_flips_from_the_base_extremal_are_the_flips_from_the_free_seed(monkeypatch, case):
    """Each group of discs on its other side, solved from the verified base
    extremal (`multiarc._solve_flip`) and from the free extremal lifted anew
    (`_solve_exact` with ``flips``): where both pass the groups as the base
    does with that group flipped, the same extremal (J to 1e-9); and
    solve_indirect returns none dearer than the cheapest of them (it also
    solves the lateral relaxation's sides, and above `SMALL_GROUPS` groups
    those instead of the flips: case 0 has six)."""
    rng = np.random.default_rng(case)
    k = 6 if case == 0 else int(rng.integers(2, 6))
    if case == 0:  # alternating discs, as in bench_scaling --part discs
        discs = [Circle(10 * (i + 0.5) / k, 0.5 + (0.1 if i % 2 == 0 else -0.1), 0.12)
                 for i in range(k)]
    else:
        discs = [Circle(x, 0.5 + rng.uniform(-0.1, 0.1), rng.uniform(0.05, 0.15))
                 for x in np.sort(rng.uniform(1, 9, k))]
    p = SliceProblem([0, 0.5, 1, 0], [10, 0.5, 1, 0], 0.5, corridor=(0.0, 1.0), obstacles=discs)
    res, (seed, tf, contacts, kw) = _captured_structures(monkeypatch, p)
    assert res.success and res.seed == "free"
    kw = {key: v for key, v in kw.items() if key != "quick"}
    structure = multiarc._structures(contacts, tf)[0]
    groups = multiarc._circle_groups(p)
    base, _ = multiarc._solve_exact(p, seed, tf, structure, kw)
    sides = multiarc._group_passes(p, base[2], groups)
    costs = [multiarc._extremal_cost(p, base)]
    agree = 0
    for g in sorted({groups[c.index] for c in structure if c.index in groups}):
        wanted = {**sides, g: "down" if sides[g] == "up" else "up"}
        warm, _ = multiarc._solve_flip(p, base, g, groups, kw)
        cold, _ = multiarc._solve_exact(p, seed, tf, structure, dict(kw, flips=(g,)))
        passes = [None if f is None else multiarc._group_passes(p, f[2], groups)
                  for f in (warm, cold)]
        costs += [multiarc._extremal_cost(p, f) for f in (warm, cold) if f is not None]
        if passes[0] == wanted and passes[1] == wanted:
            assert multiarc._extremal_cost(p, warm) == pytest.approx(
                multiarc._extremal_cost(p, cold), rel=1e-9)
            agree += 1
        if case == 0:
            assert passes[0] == wanted
    assert agree >= 1
    assert res.cost <= min(costs) * (1 + 1e-9)


def test_lateral_sides_find_an_extremal_the_one_group_flips_miss(monkeypatch):
    """Six discs alternating about the middle of a corridor (bench_scaling
    --part discs, k = 6): the sides of the lateral relaxation
    (`multiarc._lateral_choice`) lead to a verified extremal 0.4 % cheaper
    than the cheapest of the nearer sides and every group flipped on its own,
    which a cold direct solve finds too; the direct solve started from the
    new one agrees with it (cost to 1e-5, the cross-check's tolerance)."""
    from pontryagin_cov import solve_slice

    discs = [Circle(10 * (i + 0.5) / 6, 0.5 + (0.1 if i % 2 == 0 else -0.1), 0.12)
             for i in range(6)]
    p = SliceProblem([0, 0.5, 1, 0], [10, 0.5, 1, 0], 0.5, corridor=(0.0, 1.0), obstacles=discs)
    res = solve_indirect(p)
    assert res.success and "lateral relaxation" in res.message
    checked = solve_slice(p, cross_check="warm")
    assert checked.cross_check.agree and checked.cross_check.mode == "warm"
    assert checked.cross_check.cost_rel_diff <= 1e-5
    # The old search: each group flipped on its own, no lateral sides.
    monkeypatch.setattr(multiarc, "SMALL_GROUPS", 100)
    monkeypatch.setattr(multiarc, "_lateral_choice", lambda problem, groups: None)
    flips = solve_indirect(p)
    assert flips.success
    cold = solve_direct(p)
    assert cold.success and cold.cost == pytest.approx(flips.cost, rel=1e-5)
    assert res.cost < flips.cost * (1 - 3e-3)  # measured: 3.50650 against 3.52119


def test_the_lateral_relaxation_cost_is_exact_at_the_free_final_time():
    """`multiarc._lateral_choice` rests on J(f + d) = J(f) + (1 - w) int |d''|^2
    for the free extremal f and any d with d = d' = 0 at both ends (same tf):
    checked by quadrature for a quartic bump; and the programme's cubic
    (`_hermite`) and its energy (`_hermite_energy`) against the cubic's
    power form."""
    from pontryagin_cov.ocp.guess import FreeExtremal

    w = 0.3
    f = FreeExtremal([0.0, 0.5, 1.0, 0.2], [6.0, 1.5, 0.8, -0.1], w)
    T = f.tf
    x, wx = np.polynomial.legendre.leggauss(40)
    t, wq = 0.5 * T * (x + 1.0), 0.5 * T * wx
    c = np.array([0.3, -0.7])
    d2 = c[:, None] * (12 * t**2 - 12 * T * t + 2 * T**2)  # (t^2 (T - t)^2)''
    u = 2 * f.c2[:, None] + 6 * f.c3[:, None] * t
    J = w * T + (1 - w) * np.sum(wq * np.sum((u + d2) ** 2, axis=0))
    assert J == pytest.approx(f.cost + (1 - w) * np.sum(wq * np.sum(d2**2, axis=0)), rel=1e-12)
    h, y0, v0, y1, v1 = 1.7, 0.2, -0.4, -0.1, 0.9
    a2 = (3 * (y1 - y0) / h - 2 * v0 - v1) / h
    a3 = (2 * (y0 - y1) / h + v0 + v1) / h**2
    tau, wt = 0.5 * h * (x + 1.0), 0.5 * h * wx
    assert multiarc._hermite(h, y0, v0, y1, v1, tau / h) == pytest.approx(
        y0 + v0 * tau + a2 * tau**2 + a3 * tau**3, abs=1e-14)
    assert multiarc._hermite_energy(h, y0, v0, y1, v1) == pytest.approx(
        np.sum(wt * (2 * a2 + 6 * a3 * tau) ** 2), rel=1e-12)


# Case 135 of ``benchmarks/bench_tail.py --cases hard``: in a corridor 0.16 wide
# the path touches the upper edge once; a seed stays within 1e-4 of the edge for
# 0.03 s around the touch, which reads as a short boundary arc.
NARROW_TOUCH = SliceProblem(
    x0=[5.334206335656618, 9.601142485405513, -0.8067923936125035, -0.18930105279089204],
    xf=[4.035772655735114, 9.693216017259436, 0.04373578194516133, -0.2701209705082463],
    w=0.8463370255008502, corridor=(9.568462571756976, 9.727238491015019),
    obstacles=[Circle(4.577409159402746, 9.955336595822436, 0.2997759383214413),
               Circle(4.938020671165937, 9.820589888354013, 0.1908740952432691)])


def test_a_short_boundary_run_is_also_tried_as_a_touch_point():
    seed = solve_direct(NARROW_TOUCH, n_nodes=40, segments="auto")
    assert seed.success
    contacts = detect_contacts(NARROW_TOUCH, seed.sol, seed.tf, band=indirect.GUESS_BAND)
    assert [(c.name, c.kind) for c in contacts] == [("corridor hi", "boundary")]
    flat = {i for i, c in enumerate(NARROW_TOUCH.constraints) if c.kind == "halfplane"}
    assert multiarc._structures(contacts, seed.tf) == multiarc._structures(contacts, seed.tf)[:1]
    structures = multiarc._structures(contacts, seed.tf, flat=flat)
    # entry and exit of the short arc first, then the one touch point
    assert [[c.kind for c in s] for s in structures] == [["touch", "touch"], ["touch"]]
    assert structures[1][0].t == contacts[0].t
    res = solve_indirect(NARROW_TOUCH)
    assert res.success
    touches = [a for a in res.arcs if a.kind == "touch"]
    assert [a.constraint for a in touches] == ["corridor hi"]
    assert touches[0].t_start == pytest.approx(contacts[0].t, abs=1e-3)
    # the independent direct solve (segments at the contact) agrees in J
    assert res.cost == pytest.approx(seed.cost, rel=1e-6)
