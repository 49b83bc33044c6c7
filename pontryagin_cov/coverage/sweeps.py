"""The sweeps of a field: their frames, their slice problems, and which are feasible.

1. Sweep direction ``theta*`` by MSA (`~pontryagin_cov.coverage.field.msa_direction`);
   ``theta`` is the direction of the sweep lines, the robot travels along them.
2. Sweep lines in the frame rotated by ``theta*``: at ``b_k = b_min + r + 2 r k``
   across the field while ``b_k <= b_max - r`` (50 sweeps for ``r = 0.1`` and 40
   for ``r = 0.125`` on the 10 x 10 square), each clipped to the polygon.
3. Each sweep becomes a `~pontryagin_cov.ocp.problem.SliceProblem` in its own frame
   (`SliceFrame`): origin at the sweep's start, ``x1`` along the direction of
   travel, ``x2 = 0`` on the sweep line. Its corridor is set in `_SweepLines.corridor`:
   the band ``+-2r`` around the line clipped to the field (the ``'report'``
   preset raises the lower edge by 0.01, as the original code did); ``x1`` is
   bounded by the sweep's ends on the boundary; it gets the obstacles reaching
   into the corridor. End states: position at the ends, speed
   ``boundary_speed`` along the sweep (0: rest to rest, report eq. 14).
4. Algorithm 1: sweep ``k + 1`` starts where sweep ``k`` ended, moved by ``2r``
   along the sweep normal (and along the new sweep line onto the field
   boundary when the field is not a rectangle). Directions alternate (back and
   forth) by default; the ``'report'`` preset solves every sweep in the same
   direction, as the original code did, and only draws the alternating turns.
5. Slices that no path can cross (an obstacle or a chain of touching
   obstacles spanning the corridor, or an end inside an obstacle) are found
   geometrically (`check_feasible`), reported with the obstacles responsible,
   and marked ``status = INFEASIBLE``; the plan goes on.
"""

import logging
import math
from dataclasses import dataclass, field as dc_field

import numpy as np

from .. import _progress
from .._checks import MAX_OBSTACLES, MAX_SLICES
from ..ocp.problem import Circle, SliceProblem, disc_chains
from .field import msa_direction

__all__ = ["SliceFrame", "SweepSlice", "make_slices", "check_feasible", "connectors",
           "MAX_SLICES", "MAX_OBSTACLES", "sweep_slices"]

logger = logging.getLogger(__name__)

#: Values of ``preset``: None, or ``'report'`` (the original code's corridor and directions).
_REPORT_LOWER_LIFT = 0.01


@dataclass(frozen=True)
class SliceFrame:
    """The frame of one slice: origin at its start, ``x1`` along the direction of travel.

    Parameters
    ----------
    origin : ndarray, shape (2,)
        The slice's start in the field frame.
    angle : float
        Direction of travel (the ``x1`` axis) from the field's x axis, radians.
    """

    origin: np.ndarray
    angle: float

    @property
    def rotation(self):
        """``R`` with columns ``e1, e2``: field vector = ``R @`` local vector."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    def to_local(self, xy):
        """Field points ``xy`` (2, m) to slice coordinates (2, m)."""
        xy = np.asarray(xy, dtype=float).reshape(2, -1)
        return self.rotation.T @ (xy - self.origin[:, None])

    def to_field(self, x12):
        """Slice points (2, m) to field coordinates (2, m)."""
        x12 = np.asarray(x12, dtype=float).reshape(2, -1)
        return self.rotation @ x12 + self.origin[:, None]

    def vector_to_field(self, v):
        """Slice vectors (velocities, controls, costates) (2, m) to the field frame."""
        return self.rotation @ np.asarray(v, dtype=float).reshape(2, -1)

    def state_to_field(self, x):
        """Slice states ``(x1, x2, x3, x4)`` (4, m) to field states (4, m)."""
        x = np.asarray(x, dtype=float).reshape(4, -1)
        return np.vstack([self.to_field(x[:2]), self.vector_to_field(x[2:])])


@dataclass
class SweepSlice:
    """Geometry of one sweep and the slice problem built from it.

    Attributes
    ----------
    index : int
    offset : float
        ``b_k``, the sweep line's coordinate along the sweep normal.
    frame : SliceFrame
    start, end : ndarray, shape (2,)
        Ends of the sweep on the field boundary (field frame).
    length : float
    forward : bool
        Whether the robot travels along ``+d(theta)``.
    corridor : (float, float)
        Bounds on ``x2`` in the slice frame.
    obstacle_ids : tuple of int
        Indices (into the plan's obstacles) of the obstacles given to the slice.
    problem : SliceProblem or None
        None for an infeasible slice.
    infeasible : str or None
        Why no path exists, or None.
    blocking : tuple of int
        Obstacles responsible for the infeasibility.
    reason : {None, 'end in disc', 'walled off'}
        Why the slice is infeasible, as a value to test (``infeasible`` is
        the message): an end inside a disc, or discs that leave no passage.
    """

    index: int
    offset: float
    frame: SliceFrame
    start: np.ndarray
    end: np.ndarray
    length: float
    forward: bool
    corridor: tuple
    obstacle_ids: tuple
    problem: object = None
    infeasible: object = None
    blocking: tuple = dc_field(default_factory=tuple)
    reason: object = None


def _rotate_points(xy, theta):
    """Field points (2, m) to the sweep frame: ``(a, b) = (d . p, n . p)``."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, s], [-s, c]]) @ np.asarray(xy, dtype=float).reshape(2, -1)


def _clip_line(field_ab, b):
    """``(a_lo, a_hi)`` of the line ``b = const`` inside a convex polygon (sweep frame), or None."""
    v = field_ab
    w = np.roll(v, -1, axis=1)
    hits = []
    for (a0, b0), (a1, b1) in zip(v.T, w.T):
        if (b0 - b) * (b1 - b) <= 0 and b0 != b1:
            s = (b - b0) / (b1 - b0)
            hits.append(a0 + s * (a1 - a0))
        elif b0 == b1 == b:
            hits.extend([a0, a1])
    if not hits:
        return None
    return min(hits), max(hits)


def _passage_exists(length, corridor, discs, quad_segs=64):
    """Whether the band ``[0, length] x corridor`` minus the discs connects its two ends' centres."""
    import shapely
    from shapely.geometry import Point, box

    lo, hi = corridor
    band = box(0.0, lo, length, hi)
    # Circumscribed polygons: an inscribed one (shapely's buffer) opens gaps of
    # up to r (1 - cos(pi / (4 quad_segs))) where two discs barely overlap.
    grow = 1.0 / math.cos(math.pi / (4 * quad_segs))
    holes = shapely.union_all([Point(x, y).buffer(r * grow, quad_segs=quad_segs)
                               for x, y, r in discs])
    free = band.difference(holes)
    if free.is_empty:
        return False
    a, b = Point(0.0, 0.0), Point(length, 0.0)
    parts = list(getattr(free, "geoms", [free]))
    tol = 1e-9 * max(length, 1.0)
    ia = [k for k, g in enumerate(parts) if g.distance(a) <= tol]
    ib = [k for k, g in enumerate(parts) if g.distance(b) <= tol]
    return bool(set(ia) & set(ib))


def check_feasible(sl, local_discs, obstacles):
    """Set ``sl.infeasible`` and ``sl.blocking`` if the slice has no passage (step 5).

    Parameters
    ----------
    sl : SweepSlice
        The sweep, with ``obstacle_ids`` (indices into ``obstacles``).
    local_discs : list of (float, float, float)
        The same discs in the slice frame, ``(x1, x2, r)``.
    obstacles : sequence of Circle
        The plan's obstacles (field frame).
    """
    k, ids = sl.index, sl.obstacle_ids
    for name, pt in (("start", sl.start), ("end", sl.end)):
        for j in ids:
            ob = obstacles[j]
            if math.hypot(pt[0] - ob.x, pt[1] - ob.y) < ob.r:
                sl.infeasible = (
                    f"slice {k}: its {name} ({pt[0]:.6g}, {pt[1]:.6g}) lies inside obstacle {j} "
                    f"(centre ({ob.x:.6g}, {ob.y:.6g}), r = {ob.r:.6g})"
                )
                sl.blocking = (j,)
                sl.reason = "end in disc"
                return
    if not local_discs or _passage_exists(sl.length, sl.corridor, local_discs):
        return
    for group in disc_chains([Circle(*d) for d in local_discs]):
        if not _passage_exists(sl.length, sl.corridor, [local_discs[g] for g in group]):
            blockers = tuple(ids[g] for g in group)
            desc = ", ".join(
                f"obstacle {j} (centre ({obstacles[j].x:.6g}, {obstacles[j].y:.6g}), "
                f"r = {obstacles[j].r:.6g})"
                for j in blockers
            )
            sl.infeasible = (
                f"slice {k}: {desc} span{'s' if len(blockers) == 1 else ''} its corridor "
                f"x2 in [{sl.corridor[0]:.6g}, {sl.corridor[1]:.6g}]: no passage"
            )
            sl.blocking = blockers
            sl.reason = "walled off"
            return
    # Only several separate groups together block (e.g. staggered discs).
    sl.blocking = tuple(ids)
    sl.reason = "walled off"
    sl.infeasible = (
        f"slice {k}: the obstacles {list(ids)} together leave no passage in its corridor "
        f"x2 in [{sl.corridor[0]:.6g}, {sl.corridor[1]:.6g}]"
    )


def make_slices(field, radius, obstacles=(), *, w=0.5, theta=None, boundary_speed=1.0,
                preset=None, alternate=None, x1_bounds=True, max_slices=MAX_SLICES,
                max_obstacles=MAX_OBSTACLES):
    """The sweep slices of a field (steps 1-5 of the module notes), not solved.

    Parameters
    ----------
    field : Field
    radius : float
        Coverage radius ``r``; sweeps are ``2r`` apart, corridors ``+-2r``.
    obstacles : sequence of Circle
    w : float
        Time weight of every slice, ``0 < w < 1``.
    theta : float, optional
        Sweep-line direction in radians; default: MSA.
    boundary_speed : float
        Speed along the sweep at both ends, ``>= 0``.
    preset : {None, 'report'}
    alternate : bool, optional
        Back and forth (default) or all in the same direction (``'report'``).
    x1_bounds : bool
        Bound ``x1`` by the sweep's ends (the field edges), as the report does
        (default). They are touched at both end points (``g = 0`` at ``t = 0``
        and ``tf``) and, with ``x3 > 0`` there, inactive in between; the plan
        also measures how far any path leaves the field (``field_exit``).
    max_slices : int
        Most sweeps accepted (default `MAX_SLICES`, 1000): a radius tiny
        against the field is refused before any slice is built.
    max_obstacles : int
        Most obstacles accepted (default `MAX_OBSTACLES`, 1000).

    Returns
    -------
    slices : list of SweepSlice
    msa : MSAResult or None
        None when `theta` was given.
    """
    from .field import Field
    from .problem import CoverageProblem

    if isinstance(field, Field) and not field.convex:
        raise ValueError("`field` is not convex or has holes: its sweeps come from its cells "
                         "(plan_coverage, mode='complete').")
    problem = CoverageProblem(field, radius, obstacles, w=w, theta=theta,
                              boundary_speed=boundary_speed, preset=preset,
                              alternate=alternate, x1_bounds=x1_bounds, mode="report",
                              turns="straight", max_slices=max_slices,
                              max_obstacles=max_obstacles)
    return sweep_slices(problem)


def sweep_slices(problem):
    """`make_slices` of a checked problem: the sweeps of its direction (MSA's when it gives
    none), each built and marked infeasible where no passage is left.

    Parameters
    ----------
    problem : CoverageProblem
        A convex field's plan (`~pontryagin_cov.coverage.problem.CoverageProblem`).

    Returns
    -------
    slices : list of SweepSlice
    msa : MSAResult or None
        None when the problem gives the direction.
    """
    field, r, obstacles, v = problem.field, problem.radius, problem.obstacles, problem.boundary_speed
    msa, theta = None, problem.theta
    if theta is None:
        msa = msa_direction(field, obstacles)
        theta = msa.theta
    lines = _SweepLines(field, r, theta, obstacles)
    if lines.n_sweeps > problem.max_slices:
        raise ValueError(
            f"`radius` {r:g} gives {lines.n_sweeps} sweeps across this field, more than "
            f"`max_slices` = {problem.max_slices} (raise `max_slices`, --max-slices on the "
            "command line, to plan it anyway).")
    lift = _REPORT_LOWER_LIFT if problem.preset == "report" else 0.0
    slices = []
    for k in range(lines.n_sweeps):  # every input checked: the geometry stage begins
        _progress.stage("geometry", k, lines.n_sweeps)
        sl, local = lines.sweep(k, forward=(k % 2 == 0) or not problem.alternate, lift=lift)
        check_feasible(sl, local, obstacles)
        if sl.infeasible is None:
            sl.problem = SliceProblem(
                [0.0, 0.0, v, 0.0], [sl.length, 0.0, v, 0.0], problem.w,
                corridor=sl.corridor,
                obstacles=[Circle(*c) for c in local],
                x1_bounds=(0.0, sl.length) if problem.x1_bounds else None,
            )
        else:
            logger.warning("%s; the slice is marked infeasible and skipped", sl.infeasible)
        slices.append(sl)
    _progress.stage("geometry", lines.n_sweeps, lines.n_sweeps)
    return slices, msa


class _SweepLines:
    """The sweep lines of a field in the frame rotated by ``theta`` (steps 2-3 of the notes).

    In that frame a field point is ``(a, b) = (d . p, n . p)``: ``a`` along the
    sweeps, ``b`` across them; sweep ``k`` is the line ``b = b_min + r + 2 r k``.
    """

    def __init__(self, field, r, theta, obstacles):
        self.field = field
        self.r = r
        self.theta = theta
        self.obstacles = obstacles
        self.ab = _rotate_points(field.vertices.T, theta)
        self.b_min, self.b_max = float(self.ab[1].min()), float(self.ab[1].max())
        if self.b_max - self.b_min < 2 * r * (1 - 1e-12):
            raise ValueError(
                f"`radius` {r} is too large: the field is only {self.b_max - self.b_min:.6g} "
                "wide across the sweeps, less than one swath 2r."
            )
        self.n_sweeps = int(math.floor((self.b_max - self.b_min - 2 * r) / (2 * r) + 1e-9)) + 1
        self.d = np.array([math.cos(theta), math.sin(theta)])
        self.nrm = np.array([-math.sin(theta), math.cos(theta)])
        centres = (np.array([[o.x, o.y] for o in obstacles]).T if obstacles
                   else np.zeros((2, 0)))
        self.cab = _rotate_points(centres, theta)

    def corridor(self, bk, forward, lift):
        """The corridor of the sweep at ``b = bk``: the band ``+-2r`` clipped to the field.

        Returns the band's edges ``(lo_b, hi_b)`` across the sweeps (field
        frame) and the corridor ``(lo, hi)`` on ``x2`` in the slice's frame,
        whose ``x2`` points to the left of the direction of travel.
        """
        r = self.r
        lo_b = max(bk - 2 * r + lift, self.b_min)
        hi_b = min(bk + 2 * r, self.b_max)
        corridor = (lo_b - bk, hi_b - bk) if forward else (bk - hi_b, bk - lo_b)
        return (lo_b, hi_b), corridor

    def band_extent(self, bk, reach=math.inf):
        """``(a_lo, a_hi)`` of the field inside the band ``|b - bk| <= r`` (sweep frame).

        The swath of a straight sweep from ``a_lo`` to ``a_hi`` covers the
        whole band; where a field edge is slanted these ends lie beyond the
        line's own ends, at most ``r`` from the field. ``reach`` caps that
        distance (the headland: with ``reach`` 0 the ends are the line's own,
        on the field edge); a capped end leaves part of the band's corner to
        the repair tour.
        """
        lo, hi = max(bk - self.r, self.b_min), min(bk + self.r, self.b_max)
        a = [self.ab[0, j] for j in range(self.ab.shape[1]) if lo <= self.ab[1, j] <= hi]
        for b in (lo, hi, bk):
            hit = _clip_line(self.ab, b)
            if hit is not None:
                a.extend(hit)
        a_lo, a_hi = float(min(a)), float(max(a))
        line = _clip_line(self.ab, bk)
        if reach >= self.r or line is None:
            return a_lo, a_hi
        return (self._capped(bk, line[0], a_lo, reach), self._capped(bk, line[1], a_hi, reach))

    def _capped(self, bk, a_in, a_out, reach):
        """The ``a`` between the line's end ``a_in`` (on the field edge) and ``a_out``
        (beyond it) farthest out at distance at most ``reach`` from the (convex)
        field: that distance is convex along the line and 0 at ``a_in``, so
        bisection finds it."""
        def outside(a):
            p = a * self.d + bk * self.nrm
            return -float(self.field.signed_distance(p[0], p[1]))

        if outside(a_out) <= reach:
            return a_out
        ok, bad = a_in, a_out
        for _ in range(60):
            mid = 0.5 * (ok + bad)
            ok, bad = (mid, bad) if outside(mid) <= reach else (ok, mid)
        return ok

    def sweep(self, k, forward, lift, extend=False, reach=math.inf):
        """Sweep ``k`` as a `SweepSlice` (no problem yet) and its discs in the slice frame.

        ``extend``: the sweep runs over the band's extent (`band_extent`),
        not only the line's, its ends at most ``reach`` outside the field.
        """
        bk = self.b_min + self.r + 2 * self.r * k
        a_lo, a_hi = self.band_extent(bk, reach) if extend else _clip_line(self.ab, bk)
        p_lo, p_hi = a_lo * self.d + bk * self.nrm, a_hi * self.d + bk * self.nrm
        start, end = (p_lo, p_hi) if forward else (p_hi, p_lo)
        frame = SliceFrame(origin=start, angle=self.theta if forward else self.theta + math.pi)
        (lo_b, hi_b), corridor = self.corridor(bk, forward, lift)
        ids, local = [], []
        for j, ob in enumerate(self.obstacles):
            a_c, b_c = self.cab[:, j]
            if b_c + ob.r > lo_b and b_c - ob.r < hi_b and a_c + ob.r > a_lo and a_c - ob.r < a_hi:
                ids.append(j)
                x1 = a_c - a_lo if forward else a_hi - a_c
                x2 = b_c - bk if forward else bk - b_c
                local.append((float(x1), float(x2), ob.r))
        sl = SweepSlice(index=k, offset=bk, frame=frame, start=start, end=end,
                        length=a_hi - a_lo, forward=forward, corridor=corridor,
                        obstacle_ids=tuple(ids))
        return sl, local


def connectors(slices, alternate):
    """Straight turn segments between consecutive sweeps, at the field edge.

    Parameters
    ----------
    slices : list of SweepSlice
    alternate : bool
        Whether the sweeps run back and forth (else all the same way).

    Returns
    -------
    list of ndarray, shape (2, 2)
        Each connector's two points as columns (field frame).
    """
    out = []
    for k in range(len(slices) - 1):
        a, b = slices[k], slices[k + 1]
        if alternate:
            p, q = a.end, b.start
        else:
            # Every sweep runs the same way: draw the boustrophedon turns, on the
            # far edge after even sweeps and on the near edge after odd ones.
            p, q = (a.end, b.end) if k % 2 == 0 else (a.start, b.start)
        out.append(np.column_stack([p, q]))
    return out
