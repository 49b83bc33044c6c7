"""Validated inputs of one sweep slice: `SliceProblem` and `Circle`.

A slice is the optimal-control problem

.. math::

    \\min J = \\int_0^{t_f} w + (1 - w)(u_1^2 + u_2^2)\\,dt

subject to the double integrator ``x1' = x3, x2' = x4, x3' = u1, x4' = u2``,
fixed end states ``x(0) = x0``, ``x(tf) = xf``, a free ``tf`` (or a fixed
one, ``SliceProblem(..., tf=T)``), and the state
constraints ``g_i(x1, x2) >= 0``: a corridor ``lo <= x2 <= hi``, optional
bounds ``x1_lo <= x1 <= x1_hi``, optional half-planes ``n1 x1 + n2 x2 >= c`` at
any angle, and circular keep-out regions.

Every state constraint is one of two kinds, each written ``g >= 0`` in length
units so that penalties and multipliers of different constraints compare:

* a half-plane ``g = n1 x1 + n2 x2 - c`` with ``|n| = 1`` (corridor edges,
  x1 bounds and the ``halfplanes`` of a problem);
* a circle ``g = ((x1 - a)^2 + (x2 - b)^2 - rho^2) / (2 rho)``, which equals the
  signed distance to the circle to first order at its boundary.
* a moving circle (kind ``'moving circle'``), the same ``g`` with the centre
  ``(a + va t, b + vb t)`` at the slice's time ``t``: ``g(x1, x2, t)``, whose
  conditions are derived in `~pontryagin_cov.ocp.moving`. Every check of it
  needs the time of each point; the code paths that take it test
  ``Constraint.moving`` (or ``kind == 'moving circle'``), the others never
  see one (the indirect route skips them and says so).

Adding an obstacle shape
------------------------
A new kind of constraint is a new ``Constraint.kind``: its ``g``, ``grad``
and ``distance`` here (and an obstacle class beside `Circle`, turned into
constraints in `SliceProblem._build_constraints`); its symbolic ``g`` in
`~pontryagin_cov.ocp.conditions.NecessaryConditions` (``constraint_kinds``
and ``constraint_params``), from which the penalty terms, the junction
conditions and the boundary-arc functions are derived, and the penalty
terms are summed numerically for every kind in ``constraint_kinds``
(`~pontryagin_cov.ocp.numeric.NumericConditions`). The places that treat
circles specially say so by ``kind == "circle"``: the side a path passes a
disc on and the lifting of a seed onto it (`~pontryagin_cov.ocp.multiarc`:
`_circle_sides`, `_circle_groups`, `_lift_seed`, `_group_sides`), the
keep-out rows of the direct transcription and the curvature term of its
tangency rows (`~pontryagin_cov.ocp.transcription`), the dense grid's
spacing (`~pontryagin_cov.ocp.sampling.dense_times`), the boundary arcs
(`~pontryagin_cov.ocp.boundary`), and the disc chains of
`SliceProblem.blocking_obstacles` and `disc_chains`. The coverage half takes
discs only: `~pontryagin_cov.coverage.field` (`as_obstacles`,
`check_obstacles`, the obstacle widths of MSA), `~pontryagin_cov.coverage.sweeps`
(the slices' obstacles, `check_feasible`), `~pontryagin_cov.coverage.metrics`
(`max_penetration`, the free area), `~pontryagin_cov.coverage.plan` (JSON),
`~pontryagin_cov.viz` and the CLI's ``--obstacle x y r``. A shape that
is not a disc also needs an orientation there: slice frames are rotated by
the sweep direction.
"""

from dataclasses import dataclass
import math

import numpy as np

from .._checks import real, reals, weight

__all__ = ["Circle", "SliceProblem", "Constraint", "disc_chains"]

#: Farthest a disc may reach from the origin (`~pontryagin_cov._checks.MAX_MAGNITUDE`).
_MAX_EXTENT = 2e6


def _finite(name, value):
    return real(name, value)


@dataclass(frozen=True, repr=False)
class Circle:
    """A circular obstacle (keep-out disc) of radius ``r``, at rest or moving.

    Its centre at absolute time ``tau`` is ``(x + vx tau, y + vy tau)``: a disc
    at rest (``velocity=(0, 0)``, the default) or in uniform straight motion.
    No other centre path is supported yet (piecewise-linear waypoints or a
    SymPy expression of ``t`` would be further ``Constraint`` kinds).

    Attributes
    ----------
    x, y : float
        Centre at absolute time 0.
    r : float
        Radius, ``> 0``.
    velocity : (float, float)
        Velocity ``(vx, vy)`` of the centre, default ``(0.0, 0.0)``.

    Examples
    --------
    >>> Circle(5, 0.3, 0.15, velocity=(1, 0)).centre(2.0)
    (7.0, 0.3)
    """

    x: float
    y: float
    r: float
    velocity: tuple = (0.0, 0.0)

    def __post_init__(self):
        for name in ("x", "y", "r"):
            object.__setattr__(self, name, _finite(f"Circle.{name}", getattr(self, name)))
        if self.r <= 0:
            raise ValueError(f"`Circle.r` must be positive, got {self.r!r}.")
        if math.hypot(self.x, self.y) + self.r > _MAX_EXTENT:
            raise ValueError(f"`Circle` ({self.x}, {self.y}, r = {self.r}) reaches beyond the "
                             f"supported magnitude {_MAX_EXTENT:g}.")
        vx, vy = (float(v) for v in reals("Circle.velocity", self.velocity, shape=(2,)))
        object.__setattr__(self, "velocity", (vx, vy))

    @property
    def moving(self):
        """Whether the disc moves (a nonzero ``velocity``)."""
        return self.velocity != (0.0, 0.0)

    def centre(self, tau):
        """The centre ``(x + vx tau, y + vy tau)`` at absolute time ``tau``.

        Parameters
        ----------
        tau : float or ndarray
            Absolute time.

        Returns
        -------
        (float, float) or (ndarray, ndarray)
        """
        vx, vy = self.velocity
        if not self.moving:
            return self.x, self.y
        return self.x + vx * tau, self.y + vy * tau

    def distance(self, x1, x2, tau=0.0):
        """Signed distance from the points ``(x1, x2)`` to the circle at absolute time
        ``tau`` (negative inside)."""
        a, b = self.centre(np.asarray(tau, dtype=float))
        return np.hypot(np.asarray(x1) - a, np.asarray(x2) - b) - self.r

    def __repr__(self):
        # a disc at rest prints as before (plans and logs record it)
        tail = f", velocity={self.velocity}" if self.moving else ""
        return f"Circle(x={self.x!r}, y={self.y!r}, r={self.r!r}{tail})"


@dataclass(frozen=True)
class Constraint:
    """One state constraint ``g(x1, x2, t) >= 0`` of a slice, ``t`` the slice's own time.

    Attributes
    ----------
    kind : {'circle', 'moving circle', 'halfplane'}
    params : tuple of float
        ``(a, b, rho)`` for a circle, ``(n1, n2, c)`` for a half-plane, and
        ``(a, b, rho, va, vb)`` for a moving circle: its centre at slice time
        ``t`` is ``(a + va t, b + vb t)`` (``(a, b)`` is the disc's centre at
        the slice's absolute start time ``t0``).
    name : str
        Human-readable label, e.g. ``'obstacle 0'`` or ``'corridor hi'``.
    """

    kind: str
    params: tuple
    name: str

    @property
    def moving(self):
        """Whether ``g`` depends on time (a moving circle)."""
        return self.kind == "moving circle"

    def centre(self, t):
        """Centre ``(a + va t, b + vb t)`` of a (moving) circle at slice time ``t``."""
        if self.kind == "circle":
            return self.params[0], self.params[1]
        if not self.moving:
            raise ValueError(f"{self.name} is a {self.kind}, which has no centre.")
        if t is None:
            raise ValueError(f"`t` (the slice time of each point) is required for the moving "
                             f"disc {self.name}.")
        a, b, _, va, vb = self.params
        t = np.asarray(t, dtype=float)
        return a + va * t, b + vb * t

    def g(self, x1, x2, t=None):
        """Constraint value ``g`` (>= 0 is feasible) at the points ``(x1, x2)`` and slice
        times ``t`` (required for a moving circle, ignored otherwise)."""
        x1 = np.asarray(x1, dtype=float)
        x2 = np.asarray(x2, dtype=float)
        if self.kind in ("circle", "moving circle"):
            a, b = self.centre(t)
            rho = self.params[2]
            return ((x1 - a) ** 2 + (x2 - b) ** 2 - rho**2) / (2 * rho)
        self._halfplane_only()
        n1, n2, c = self.params
        return n1 * x1 + n2 * x2 - c

    def grad(self, x1, x2, t=None):
        """Gradient ``(dg/dx1, dg/dx2)`` at the points (and slice times ``t``), shape (2, ...)."""
        x1 = np.asarray(x1, dtype=float)
        x2 = np.asarray(x2, dtype=float)
        if self.kind in ("circle", "moving circle"):
            a, b = self.centre(t)
            rho = self.params[2]
            return np.array([(x1 - a) / rho, (x2 - b) / rho])
        self._halfplane_only()
        n1, n2, _ = self.params
        return np.array([np.full_like(x1, n1), np.full_like(x2, n2)])

    def g_t(self, x1, x2, t=None):
        """Explicit time derivative ``dg/dt`` (partial) at the points: 0 unless moving.

        For a moving circle ``dg/dt = -grad g . (va, vb)``.
        """
        if not self.moving:
            return np.zeros(np.broadcast(np.asarray(x1), np.asarray(x2)).shape)
        g1, g2 = self.grad(x1, x2, t)
        return -(g1 * self.params[3] + g2 * self.params[4])

    def distance(self, x1, x2, t=None):
        """Signed Euclidean distance to the constraint boundary (negative = violated), at
        slice times ``t`` (required for a moving circle)."""
        if self.kind in ("circle", "moving circle"):
            a, b = self.centre(t)
            return np.hypot(np.asarray(x1) - a, np.asarray(x2) - b) - self.params[2]
        return self.g(x1, x2)

    def _halfplane_only(self):
        """An unknown kind is an error here, never the half-plane formula by default."""
        if self.kind != "halfplane":
            raise NotImplementedError(f"constraint kind {self.kind!r} has no g here; "
                                      "see 'Adding an obstacle shape' in this module")


def _state(name, value):
    arr = np.array(reals(name, value, shape=(4,)))
    arr.setflags(write=False)
    return arr


def _final_time(value):
    """A fixed final time: a real number, positive and finite (errors name `tf`)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                      np.floating)):
        raise TypeError(f"`tf` must be a number (a fixed final time) or None, got {value!r}.")
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"`tf` must be positive and finite, got {value!r}.")
    return value


def _halfplanes(value):
    """``halfplanes`` checked: a list or tuple of ``(n1, n2, c)``, ``n`` scaled to unit length."""
    if not isinstance(value, (list, tuple)):
        raise TypeError(f"`halfplanes` must be a list or tuple of (n1, n2, c), got "
                        f"{type(value).__name__}.")
    out = []
    for i, hp in enumerate(value):
        n1, n2, c = (float(v) for v in reals(f"halfplanes[{i}]", hp, shape=(3,)))
        norm = math.hypot(n1, n2)
        if not norm > 0:
            raise ValueError(f"`halfplanes[{i}]` must have a nonzero normal (n1, n2), got "
                             f"({n1}, {n2}).")
        out.append((n1 / norm, n2 / norm, c / norm))
    return tuple(out)


def _interval(name, value, one_sided=False):
    """A pair (lo, hi) with lo < hi; with ``one_sided``, either end may be open.

    An open end is given as ``None`` or an infinity of the right sign and is
    returned as ``None``: it adds no constraint, and nothing else is dropped.
    """
    try:
        lo, hi = value
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`{name}` must be a pair (lo, hi).") from exc
    ends = []
    for k, (v, open_value) in enumerate(((lo, -math.inf), (hi, math.inf))):
        if one_sided and (v is None or (isinstance(v, (float, np.floating)) and v == open_value)):
            ends.append(None)
            continue
        if v is None:
            raise ValueError(f"`{name}[{k}]` must be a number, got None.")
        ends.append(_finite(f"{name}[{k}]", v))
    lo, hi = ends
    if lo is None and hi is None:
        raise ValueError(f"`{name}` must bound at least one side, got ({value[0]}, {value[1]}).")
    if lo is not None and hi is not None and not lo < hi:
        raise ValueError(f"`{name}` must have lo < hi, got ({lo}, {hi}).")
    return lo, hi


class SliceProblem:
    """One sweep slice: end states, weight, corridor and obstacles.

    Parameters
    ----------
    x0, xf : array_like, shape (4,)
        Initial and final states ``(x1, x2, x3, x4)``: position then velocity.
    w : float
        Weight of time in the running cost ``w + (1 - w)|u|^2``, ``0 < w < 1``.
    corridor : (float, float), optional
        Bounds ``(lo, hi)`` on ``x2``. One side may be open (``None`` or an
        infinity): a one-sided corridor is one constraint, never none.
    obstacles : sequence of Circle, optional
        Keep-out discs.
    x1_bounds : (float, float), optional
        Bounds ``(lo, hi)`` on ``x1``; one side may be open, as for ``corridor``.
    halfplanes : sequence of (float, float, float), optional
        Further half-planes ``n1 x1 + n2 x2 >= c``, each ``(n1, n2, c)`` with
        ``n != 0`` (scaled to ``|n| = 1``): constraints at any angle (the
        headland of a slanted field edge, the side of a hole, seen from a turn).
    tf : float, optional
        A fixed final time, ``> 0`` and finite. Default None: ``tf`` is free
        and optimised (the condition ``H(tf) = 0``); a fixed ``tf`` replaces
        that condition (``H`` is then constant, at a value of its own). With a
        fixed ``tf`` the end states may be the same state at rest.
    t0 : float, optional
        The absolute time at the slice's start (default 0): a moving disc is
        where it is at absolute time ``t0 + t`` at the slice's time ``t``.
        Discs at rest do not depend on it.

    Raises
    ------
    TypeError
        Naming the argument: a string, bool or other non-number where a number
        is expected (never converted), obstacles that are not `Circle`.
    ValueError
        With the name of the offending argument, for any input that does not
        define a well-posed slice, and for coordinates or speeds beyond
        ``MAX_MAGNITUDE`` (1e6, `pontryagin_cov._checks`).
    """

    def __init__(self, x0, xf, w, corridor=None, obstacles=(), x1_bounds=None, tf=None,
                 halfplanes=(), t0=0.0):
        self.x0 = _state("x0", x0)
        self.t0 = _finite("t0", t0)
        self.tf = None if tf is None else _final_time(tf)
        self.xf = _state("xf", xf)
        self.w = weight(w)
        self.corridor = None if corridor is None else _interval("corridor", corridor, True)
        self.x1_bounds = None if x1_bounds is None else _interval("x1_bounds", x1_bounds, True)
        if isinstance(obstacles, Circle) or not isinstance(obstacles, (list, tuple)):
            raise TypeError(
                f"`obstacles` must be a list or tuple of Circle, got {type(obstacles).__name__}."
            )
        obstacles = tuple(obstacles)
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, Circle):
                raise TypeError(
                    f"`obstacles[{i}]` must be a Circle, got {type(ob).__name__}."
                )
        self.obstacles = obstacles
        self.halfplanes = _halfplanes(halfplanes)
        self.constraints = self._build_constraints()
        self._check_ends()
        if self.tf is None and np.allclose(self.x0[:2], self.xf[:2], rtol=0, atol=1e-12) and not (
            np.any(self.x0[2:]) or np.any(self.xf[2:])
        ):
            raise ValueError(
                "`x0` and `xf` are the same state at rest: the optimum is tf = 0."
            )

    def _check_ends(self):
        """Refuse end states inside a constraint or leaving it on its boundary.

        A moving disc is checked where it is at the end's time: at ``t = 0``
        for ``x0``, at a fixed ``tf`` for ``xf`` (with a free ``tf`` the time
        of arrival is not known beforehand; the solution's dense check covers it).
        """
        for name, x, sign, t in (("x0", self.x0, 1.0, 0.0), ("xf", self.xf, -1.0, self.tf)):
            for c in self.constraints:
                if c.moving and t is None:
                    continue
                d = c.distance(x[0], x[1], t)
                if d < -1e-12:
                    where = "inside" if c.kind != "halfplane" else "outside"
                    when = f" at t = {t:g}" if c.moving else ""
                    raise ValueError(
                        f"`{name}` position ({x[0]}, {x[1]}) lies {where} {c.name}{when}."
                    )
                # On the boundary, the velocity must not point out of the
                # feasible set (leaving it at the start, arriving from outside);
                # for a moving disc, the velocity relative to it.
                rate = float(c.grad(x[0], x[1], t) @ x[2:4] + c.g_t(x[0], x[1], t))
                if abs(d) <= 1e-12 and sign * rate < -1e-12:
                    motion = ("moves out of" if sign > 0 else "arrives from outside")
                    raise ValueError(
                        f"`{name}` lies on the boundary of {c.name} and its velocity "
                        f"({x[2]}, {x[3]}) {motion} the feasible set: no feasible path."
                    )

    def _build_constraints(self):
        cons = []
        for bounds, n, name in ((self.corridor, (0.0, 1.0), "corridor"),
                                (self.x1_bounds, (1.0, 0.0), "x1")):
            if bounds is None:
                continue
            lo, hi = bounds
            if lo is not None:
                cons.append(Constraint("halfplane", (n[0], n[1], lo), f"{name} lo"))
            if hi is not None:
                cons.append(Constraint("halfplane", (-n[0], -n[1], -hi), f"{name} hi"))
        for i, hp in enumerate(self.halfplanes):
            cons.append(Constraint("halfplane", hp, f"half-plane {i}"))
        for i, ob in enumerate(self.obstacles):
            if ob.moving:
                a, b = ob.centre(self.t0)
                cons.append(Constraint("moving circle", (a, b, ob.r) + ob.velocity,
                                       f"obstacle {i}"))
            else:
                cons.append(Constraint("circle", (ob.x, ob.y, ob.r), f"obstacle {i}"))
        return tuple(cons)

    def blocking_obstacles(self):
        """Obstacles that together wall off ``xf`` from ``x0`` inside the corridor.

        Discs that overlap (or touch) form chains. A chain that meets both
        corridor edges holds a curve from the lower edge to the upper one
        inside its discs: from the edge straight to the centre of a disc that
        meets it, from centre to centre of overlapping discs, and from the
        centre of a disc that meets the upper edge straight up to it. No path
        that avoids the discs crosses that curve, so ``x0`` and ``xf`` are
        walled off exactly when they lie on different sides of it: when a
        horizontal ray from each crosses it a different number of times
        (parity). The test is exact for any chain, also one that reaches past
        the slice's ends or bends back. Returns the indices (into
        ``obstacles``) of the first such chain, sorted, or an empty tuple.
        Without a two-sided corridor nothing blocks. Moving discs never count
        here (a wall they form is one of an instant): a slice they block is
        left to the solvers, whose verdict checks every instant.
        """
        if self.corridor is None or None in self.corridor or not self.obstacles:
            return ()
        lo, hi = self.corridor
        obs = self.obstacles
        # discs that reach into the corridor's open strip
        inside = [i for i, o in enumerate(obs)
                  if not o.moving and o.y - o.r < hi and o.y + o.r > lo]
        for members in disc_chains([obs[i] for i in inside]):
            members = [inside[k] for k in members]
            bottom = [i for i in members if obs[i].y - obs[i].r <= lo]
            top = {i for i in members if obs[i].y + obs[i].r >= hi}
            if not bottom or not top:
                continue
            route = _chain_route(obs, members, bottom, top)
            xy = ([(obs[route[0]].x, lo)] + [(obs[i].x, obs[i].y) for i in route]
                  + [(obs[route[-1]].x, hi)])
            if _ray_parity(xy, self.x0[:2]) != _ray_parity(xy, self.xf[:2]):
                return tuple(sorted(members))
        return ()

    @property
    def has_constraints(self):
        return bool(self.constraints)

    @property
    def moving(self):
        """Whether a constraint depends on time (a moving disc)."""
        return any(c.moving for c in self.constraints)

    def violation(self, x1, x2, t=None):
        """Largest constraint violation (a distance, >= 0) over the points.

        Parameters
        ----------
        x1, x2 : array_like
            Positions.
        t : array_like, optional
            The slice time of each point, required with a moving disc (each
            point is checked against the disc where it is at that time).
        """
        if not self.constraints:
            return 0.0
        if t is None and self.moving:
            raise ValueError("`t` (the slice time of each point) is required: the slice has "
                             "a moving disc.")
        worst = max(float(np.max(-c.distance(x1, x2, t))) for c in self.constraints)
        return max(worst, 0.0)

    def __repr__(self):
        return (
            f"SliceProblem(x0={self.x0.tolist()}, xf={self.xf.tolist()}, w={self.w}, "
            f"corridor={self.corridor}, obstacles={list(self.obstacles)}, "
            f"x1_bounds={self.x1_bounds}, halfplanes={list(self.halfplanes)}, tf={self.tf}"
            + (f", t0={self.t0}" if self.t0 else "") + ")"
        )

    @property
    def fixed_time(self):
        """Whether the final time is fixed (``tf`` given) rather than free."""
        return self.tf is not None


def disc_chains(discs, touching=True, gap=0.0):
    """Groups of discs that overlap or touch, transitively: lists of indices.

    Two discs belong to one chain when the distance of their centres is at
    most the sum of their radii (exact arithmetic on the given numbers, no
    polygon), or their radii and `gap`. Chains are listed by their smallest
    index, members sorted. The one grouping of discs in the package: the
    coverage half's (`classify_discs`' groups closer than ``min_gap``, the
    chains a sweep line crosses in `pontryagin_cov.coverage.complete`) call it.

    Parameters
    ----------
    discs : sequence of Circle
        Anything with ``x``, ``y`` and ``r``.
    touching : bool
        Whether discs that only touch (distance equal to the sum of the
        radii and `gap`) belong to one chain; False: closer discs only.
    gap : float
        Largest gap between two discs of one chain (``>= 0``; 0: overlapping
        or touching discs only).
    """
    n = len(discs)
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            a, b = discs[i], discs[j]
            d = math.hypot(a.x - b.x, a.y - b.y)
            if d < a.r + b.r + gap or (touching and d == a.r + b.r + gap):
                parent[find(i)] = find(j)
    chains = {}
    for i in range(n):
        chains.setdefault(find(i), []).append(i)
    return sorted(chains.values())


def _chain_route(discs, members, starts, goals):
    """Indices of overlapping discs leading from one of ``starts`` to one of ``goals`` (BFS)."""
    prev = {i: None for i in starts}
    queue = list(starts)
    for i in queue:
        if i in goals:
            route = [i]
            while prev[route[-1]] is not None:
                route.append(prev[route[-1]])
            return route[::-1]
        for j in members:
            if j not in prev and math.hypot(discs[i].x - discs[j].x,
                                            discs[i].y - discs[j].y) <= discs[i].r + discs[j].r:
                prev[j] = i
                queue.append(j)
    raise AssertionError("a chain is connected")  # pragma: no cover


def _ray_parity(polyline, point):
    """Parity of the crossings of the polyline by the ray from ``point`` towards +x1."""
    px, py = float(point[0]), float(point[1])
    crossings = 0
    for (xa, ya), (xb, yb) in zip(polyline[:-1], polyline[1:]):
        if (ya > py) != (yb > py):
            x = xa + (py - ya) * (xb - xa) / (yb - ya)
            if x > px:
                crossings += 1
    return crossings % 2
