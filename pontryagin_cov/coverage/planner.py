"""The coverage planner: slices of a field, Algorithm 1, `plan_coverage`.

Pipeline
--------
1. Sweep direction ``theta*`` by MSA (`~pontryagin_cov.coverage.field.msa_direction`);
   ``theta`` is the direction of the sweep lines, the robot travels along them.
2. Sweep lines in the frame rotated by ``theta*``: at ``b_k = b_min + r + 2 r k``
   across the field while ``b_k <= b_max - r`` (50 sweeps for ``r = 0.1`` and 40
   for ``r = 0.125`` on the 10 x 10 square), each clipped to the polygon.
3. Each sweep becomes a `~pontryagin_cov.ocp.problem.SliceProblem` in its own frame
   (`SliceFrame`): origin at the sweep's start, ``x1`` along the direction of
   travel, ``x2 = 0`` on the sweep line. Its corridor is the band ``+-2r``
   around the line clipped to the field (the ``'report'`` preset raises the
   lower edge by 0.01, as the original code did); ``x1`` is bounded by the
   sweep's ends on the boundary; it gets the obstacles reaching into the
   corridor. End states: position at the ends, speed ``boundary_speed`` along
   the sweep (0: rest to rest, report eq. 14).
4. Algorithm 1: sweep ``k + 1`` starts where sweep ``k`` ended, moved by ``2r``
   along the sweep normal (and along the new sweep line onto the field
   boundary when the field is not a rectangle). Directions alternate (back and
   forth) by default; the ``'report'`` preset solves every sweep in the same
   direction, as the original code did, and only draws the alternating turns.
5. Slices that no path can cross (an obstacle or a chain of touching
   obstacles spanning the corridor, or an end inside an obstacle) are found
   geometrically, reported with the obstacles responsible, and marked
   ``status = 6``; the plan goes on.
6. Turns are recorded as straight connectors and counted, as in the report,
   or (``turns='optimal'``, alternating sweeps only) each solved as its own
   minimum time/energy problem between the two sweeps' end states.
"""

import csv
import io
import json
import logging
import math
import os
import tempfile
import time
import warnings
from dataclasses import dataclass, field as dc_field

import numpy as np
from scipy.optimize import OptimizeResult

from .field import Field, as_obstacles, check_obstacles, field_and_radius, msa_direction
from .metrics import coverage_metrics, path_length as path_length_of
from ..ocp.problem import Circle, SliceProblem
from ..ocp.results import SliceResult

__all__ = [
    "SliceFrame",
    "SweepSlice",
    "CoveragePlan",
    "make_slices",
    "plan_coverage",
    "atomic_write_text",
    "atomic_write_bytes",
    "INFEASIBLE",
]

logger = logging.getLogger(__name__)

#: ``status`` of a slice found infeasible before solving (SliceResult uses 0-5).
from ..ocp.results import INFEASIBLE  # noqa: E402  (re-exported)

_PRESETS = (None, "report")
_METHODS = ("indirect", "direct")
_REPORT_LOWER_LIFT = 0.01


# --------------------------------------------------------------------------- I/O
def atomic_write_bytes(path, data):
    """Write `data` to `path` atomically: a temporary file in the same folder, then `os.replace`."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.basename(path), dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        # mkstemp creates the file 0600; give it the usual umask-based mode.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path, text):
    """Write `text` (UTF-8) to `path` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


# ----------------------------------------------------------------------- frames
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


def _disc_groups(discs):
    """Connected groups of overlapping or touching discs (union-find), as lists of indices."""
    parent = list(range(len(discs)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(len(discs)):
        for j in range(i + 1, len(discs)):
            (xi, yi, ri), (xj, yj, rj) = discs[i], discs[j]
            if math.hypot(xi - xj, yi - yj) <= ri + rj:
                parent[find(i)] = find(j)
    groups = {}
    for i in range(len(discs)):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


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


def _check_feasible(sl, local_discs, ids, obstacles):
    """Set ``sl.infeasible``/``sl.blocking`` if the slice has no passage."""
    k = sl.index
    for name, pt in (("start", sl.start), ("end", sl.end)):
        for j in ids:
            ob = obstacles[j]
            if math.hypot(pt[0] - ob.x, pt[1] - ob.y) < ob.r:
                sl.infeasible = (
                    f"slice {k}: its {name} ({pt[0]:.6g}, {pt[1]:.6g}) lies inside obstacle {j} "
                    f"(centre ({ob.x:.6g}, {ob.y:.6g}), r = {ob.r:.6g})"
                )
                sl.blocking = (j,)
                return
    if not local_discs or _passage_exists(sl.length, sl.corridor, local_discs):
        return
    for group in _disc_groups(local_discs):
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
            return
    # Only several separate groups together block (e.g. staggered discs).
    sl.blocking = tuple(ids)
    sl.infeasible = (
        f"slice {k}: the obstacles {list(ids)} together leave no passage in its corridor "
        f"x2 in [{sl.corridor[0]:.6g}, {sl.corridor[1]:.6g}]"
    )


def make_slices(field, radius, obstacles=(), *, w=0.5, theta=None, boundary_speed=1.0,
                preset=None, alternate=None, x1_bounds=True):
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

    Returns
    -------
    slices : list of SweepSlice
    msa : MSAResult or None
        None when `theta` was given.
    """
    r = field_and_radius(field, radius)
    if preset not in _PRESETS:
        raise ValueError(f"`preset` must be one of {_PRESETS}, got {preset!r}.")
    v = float(boundary_speed)
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"`boundary_speed` must be finite and >= 0, got {boundary_speed!r}.")
    obstacles = check_obstacles(field, obstacles)
    msa = None
    if theta is None:
        msa = msa_direction(field, obstacles)
        theta = msa.theta
    theta = float(theta)
    if not math.isfinite(theta):
        raise ValueError(f"`theta` must be finite, got {theta!r}.")
    if alternate is None:
        alternate = preset != "report"
    lift = _REPORT_LOWER_LIFT if preset == "report" else 0.0

    ab = _rotate_points(field.vertices.T, theta)
    b_min, b_max = float(ab[1].min()), float(ab[1].max())
    if b_max - b_min < 2 * r * (1 - 1e-12):
        raise ValueError(
            f"`radius` {r} is too large: the field is only {b_max - b_min:.6g} wide across "
            "the sweeps, less than one swath 2r."
        )
    n_sweeps = int(math.floor((b_max - b_min - 2 * r) / (2 * r) + 1e-9)) + 1
    d = np.array([math.cos(theta), math.sin(theta)])
    nrm = np.array([-math.sin(theta), math.cos(theta)])
    centres = np.array([[o.x, o.y] for o in obstacles]).T if obstacles else np.zeros((2, 0))
    cab = _rotate_points(centres, theta)
    slices = []
    for k in range(n_sweeps):
        bk = b_min + r + 2 * r * k
        a_lo, a_hi = _clip_line(ab, bk)
        forward = (k % 2 == 0) or not alternate
        p_lo, p_hi = a_lo * d + bk * nrm, a_hi * d + bk * nrm
        start, end = (p_lo, p_hi) if forward else (p_hi, p_lo)
        frame = SliceFrame(origin=start, angle=theta if forward else theta + math.pi)
        lo_b = max(bk - 2 * r + lift, b_min)
        hi_b = min(bk + 2 * r, b_max)
        corridor = (lo_b - bk, hi_b - bk) if forward else (bk - hi_b, bk - lo_b)
        length = a_hi - a_lo
        ids, local = [], []
        for j, ob in enumerate(obstacles):
            a_c, b_c = cab[:, j]
            if b_c + ob.r > lo_b and b_c - ob.r < hi_b and a_c + ob.r > a_lo and a_c - ob.r < a_hi:
                ids.append(j)
                x1 = a_c - a_lo if forward else a_hi - a_c
                x2 = b_c - bk if forward else bk - b_c
                local.append((float(x1), float(x2), ob.r))
        sl = SweepSlice(index=k, offset=bk, frame=frame, start=start, end=end, length=length,
                        forward=forward, corridor=corridor, obstacle_ids=tuple(ids))
        _check_feasible(sl, local, ids, obstacles)
        if sl.infeasible is None:
            sl.problem = SliceProblem(
                [0.0, 0.0, v, 0.0], [length, 0.0, v, 0.0], w,
                corridor=corridor,
                obstacles=[Circle(*c) for c in local],
                x1_bounds=(0.0, length) if x1_bounds else None,
            )
        else:
            logger.warning("%s; the slice is marked infeasible and skipped", sl.infeasible)
        slices.append(sl)
    return slices, msa


def _connectors(slices, alternate):
    """Straight turn segments (2, 2) between consecutive sweeps, at the field edge."""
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


def _optimal_turns(geometry, w, connectors, n_samples=101):
    """Each turn solved as its own small optimal-control problem.

    A turn runs from the end state of one sweep to the start state of the
    next (both in the field frame): the same double integrator and running
    cost, free final time, and no constraint: a robot that reaches the field
    edge at speed ``v`` turns in the headland beyond it. Without constraints
    the optimum is the closed-form free extremal (`solve_indirect` confirms it
    in one Newton step). Where a sweep is infeasible, the straight connector
    is kept and that turn is not solved.

    Returns
    -------
    turns : list of SliceResult or None
    paths : list of ndarray, shape (2, m)
        The turn paths, or the straight connector where no turn was solved.
    """
    from ..ocp.indirect import solve_indirect

    turns, paths = [], []
    for k in range(len(geometry) - 1):
        a, b = geometry[k], geometry[k + 1]
        if a.problem is None or b.problem is None:
            turns.append(None)
            paths.append(connectors[k])
            continue
        xa = a.frame.state_to_field(a.problem.xf)[:, 0]
        xb = b.frame.state_to_field(b.problem.x0)[:, 0]
        res = solve_indirect(SliceProblem(xa, xb, w))
        turns.append(res)
        if res.success:
            t = np.linspace(0.0, res.tf, n_samples)
            paths.append(res.sol(t)[:2])
        else:  # reported in the result; the straight connector is drawn
            paths.append(connectors[k])
    return turns, paths


class _MappedGuess:
    """A previous slice's solution expressed in the next slice's frame (warm start).

    The path is moved across by the sweep spacing (Algorithm 1), so it runs at
    the same offset from the new sweep line; when the direction of travel
    reverses, time is reversed too: ``x(t) -> x(tf - t)``, velocities and the
    position costates change sign, the velocity costates (hence ``u``) do not,
    which keeps the state, costate and ``H`` equations satisfied.
    """

    def __init__(self, result, prev, cur):
        self._sol = result.sol
        self.tf = float(result.tf)
        self._reverse = prev.forward != cur.forward
        # The previous frame, shifted onto the current sweep line.
        shift = cur.offset - prev.offset
        nrm = np.array([-math.sin(cur.frame.angle), math.cos(cur.frame.angle)])
        if not cur.forward:
            nrm = -nrm
        origin = prev.frame.origin + shift * nrm
        self._prev = SliceFrame(origin=origin, angle=prev.frame.angle)
        self._cur = cur.frame

    def sol(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self._reverse:
            y = np.asarray(self._sol(self.tf - t), dtype=float)
            sign = np.array([1, 1, -1, -1, -1, -1, 1, 1], dtype=float)[:, None]
            y = y * sign
        else:
            y = np.asarray(self._sol(t), dtype=float)
        R = self._cur.rotation.T @ self._prev.rotation
        pos = self._cur.to_local(self._prev.to_field(y[0:2]))
        return np.vstack([pos, R @ y[2:4], R @ y[4:6], R @ y[6:8]])


def _infeasible_result(sl):
    nan = float("nan")
    return SliceResult(
        success=False, status=INFEASIBLE, message=sl.infeasible, method="none",
        t=np.array([0.0]), x=np.full((4, 1), nan), u=np.full((2, 1), nan),
        lam=np.full((4, 1), nan), tf=nan, cost=nan, energy=nan,
        hamiltonian=np.array([nan]), max_hamiltonian=nan, max_violation=nan,
        niter=0, n_nodes=0, continuation_steps=0, arcs=[], sol=None, solve_time=0.0,
        infeasible=True, blocking=sl.blocking,
    )


def _solver(method, cross_check):
    """The slice solver ``run(problem, guess, options)`` for `method`, and the cross-check mode."""
    from ..ocp.crosscheck import _cross_check_mode, solve_slice

    mode = _cross_check_mode(cross_check)
    if mode is not None:
        key = "indirect_options" if method == "indirect" else "direct_options"

        def run(problem, guess, options):
            return solve_slice(problem, method=method, cross_check=mode,
                               guess=guess if method == "indirect" else None, **{key: options})
        return run, mode
    if method == "indirect":
        from ..ocp.indirect import solve_indirect

        def run(problem, guess, options):
            return solve_indirect(problem, guess=guess, **options)
    else:
        from ..ocp.direct import solve_direct

        def run(problem, guess, options):
            return solve_direct(problem, **options)
    return run, None


def _sample(sl, res, n):
    """Field-frame samples of a solved slice: ``t`` (n,), ``x`` (4, n), ``u`` (2, n)."""
    t = np.linspace(0.0, float(res.tf), n)
    y = np.asarray(res.sol(t), dtype=float)
    x = sl.frame.state_to_field(y[:4])
    control = getattr(res.sol, "control", None)
    u_loc = control(t) if control is not None else -y[6:8] / (2.0 * (1.0 - sl.problem.w))
    return t, x, sl.frame.vector_to_field(u_loc)


class CoveragePlan(OptimizeResult):
    """A coverage plan (attribute access, like `scipy.optimize.OptimizeResult`).

    Attributes
    ----------
    field : Field
    radius, w, boundary_speed : float
    obstacles : tuple of Circle
    preset : str or None
    method : str
    theta : float
        Sweep-line direction in radians (MSA unless given).
    msa : MSAResult or None
    geometry : list of SweepSlice
        Every sweep, in order.
    slices : list of SliceResult
        The solve result of every sweep, in order; an infeasible sweep has
        ``status = 6`` (`INFEASIBLE`), ``infeasible = True`` and the blocking
        obstacles, and is never dropped.
    connectors : list of ndarray, shape (2, 2)
        The turns, field frame.
    metrics : CoverageMetrics
    n_solved, n_failed, n_infeasible : int
    success : bool
        Every feasible slice solved.
    status : int
        0 all solved; 1 some slice failed; 2 some slice infeasible (and none failed).
    message : str
    cross_check : {'warm', 'cold'} or None
        How the slices were cross-checked (`plan_coverage`), ``None`` when not.
    cross_check_disagree : list of int
        Slices whose two solutions disagree beyond the cross-check tolerances.
    cross_check_failed : list of int
        Slices where the cross-checking method itself failed (no verdict).
    field_exit : float
        Farthest any solved path leaves the field (a distance, >= 0).
    solve_time : float
        Wall time of the solves (s); ``wall_time`` includes geometry and metrics.
    """

    def paths(self):
        """Field-frame positions (2, m) of every solved slice, None elsewhere."""
        out = []
        for sl, res in zip(self.geometry, self.slices):
            out.append(sl.frame.to_field(res.x[:2]) if res.success else None)
        return out

    def to_dict(self, n_samples=101):
        """Inputs, totals and per-slice results as plain JSON-ready data."""
        m = self.metrics
        slices = []
        for sl, res in zip(self.geometry, self.slices):
            entry = {
                "index": sl.index,
                "status": int(res.status),
                "success": bool(res.success),
                "infeasible": bool(res.get("infeasible", False)),
                "message": res.message,
                "method": res.get("method"),
                "tf": _num(res.tf),
                "cost": _num(res.cost),
                "energy": _num(res.energy),
                "max_violation": _num(res.max_violation),
                "max_hamiltonian": _num(res.max_hamiltonian),
                "solve_time": _num(res.get("solve_time")),
                "start": sl.start.tolist(),
                "end": sl.end.tolist(),
                "length": sl.length,
                "obstacles": list(sl.obstacle_ids),
                "blocking": list(sl.blocking),
            }
            if res.get("sol") is not None and np.isfinite(res.tf):
                t, x, u = _sample(sl, res, n_samples)
                entry["trajectory"] = {"t": t.tolist(), "x": x.tolist(), "u": u.tolist()}
            cc = res.get("cross_check")
            if cc is not None:
                entry["cross_check"] = {k: _jsonable(v) for k, v in vars(cc).items()}
            slices.append(entry)
        return {
            "inputs": {
                "field": self.field.to_dict(),
                "radius": self.radius,
                "w": self.w,
                "boundary_speed": self.boundary_speed,
                "preset": self.preset,
                "method": self.method,
                "cross_check": self.cross_check,
                "warm_start": self.warm_start,
                "obstacles": [{"x": o.x, "y": o.y, "r": o.r} for o in self.obstacles],
                "theta": self.theta,
            },
            "sweep_direction_deg": math.degrees(self.theta),
            "msa_ties_deg": None if self.msa is None else np.degrees(self.msa.ties).tolist(),
            "totals": m.totals(),
            "counts": {"slices": len(self.slices), "solved": self.n_solved,
                       "failed": self.n_failed, "infeasible": self.n_infeasible,
                       "turns": m.n_turns},
            "success": bool(self.success),
            "message": self.message,
            "cross_check_disagree": list(self.cross_check_disagree),
            "cross_check_failed": list(self.get("cross_check_failed", [])),
            "field_exit": self.field_exit,
            "solve_time": self.solve_time,
            "cumulative": {k: v.tolist() for k, v in m.cumulative.items()},
            "connectors": [c.tolist() for c in self.connectors],
            "turn_totals": self.get("turn_totals"),
            "slices": slices,
        }

    def to_json(self, path, n_samples=101):
        """Write `to_dict` as JSON to `path`, atomically. Returns the path."""
        return atomic_write_text(path, json.dumps(self.to_dict(n_samples), indent=1,
                                                  allow_nan=True))

    def metrics_csv(self, path=None):
        """Per-slice numbers and cumulative curves as CSV text (written atomically to `path`)."""
        cum = self.metrics.cumulative
        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow(["slice", "status", "tf", "cost", "energy", "path_length", "area",
                     "cum_area", "cum_coverage_fraction", "cum_time", "cum_energy",
                     "cum_cost", "max_violation", "solve_time"])
        for k, res in enumerate(self.slices):
            plen = cum["path_length"][k] - (cum["path_length"][k - 1] if k else 0.0)
            wr.writerow([k, int(res.status), _num(res.tf), _num(res.cost), _num(res.energy),
                         plen, self.metrics.slice_area[k], cum["area"][k],
                         cum["coverage_fraction"][k], cum["time"][k], cum["energy"][k],
                         cum["cost"][k], _num(res.max_violation),
                         _num(res.get("solve_time"))])
        text = buf.getvalue()
        if path is not None:
            atomic_write_text(path, text)
        return text

    def plot(self, out_dir, formats=("png",), **kwargs):
        """Write every figure into `out_dir`; returns the written paths (see `plotting.save_figures`)."""
        from ..plotting import save_figures

        return save_figures(self, out_dir, formats=formats, **kwargs)


def _num(v):
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _jsonable(v):
    if isinstance(v, (np.floating, float)):
        return _num(v)
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (tuple, list, np.ndarray)):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    return v


def plan_coverage(field, radius, w=0.5, obstacles=(), boundary_speed=1.0, preset=None,
                  method="indirect", cross_check=None, *, theta=None, alternate=None,
                  warm_start=False, include_connectors=False, solver_options=None,
                  progress=None, x1_bounds=True, turns="straight"):
    """Plan the coverage of a field: MSA, slices, Algorithm 1, metrics.

    Parameters
    ----------
    field : Field
    radius : float
        Coverage radius ``r`` of the robot.
    w : float
        Time weight of the running cost ``w + (1 - w)|u|^2``, ``0 < w < 1``.
    obstacles : sequence of Circle (or dicts / triples)
        Circular obstacles inside the field.
    boundary_speed : float
        Speed along the sweep at both ends of every slice (0: rest to rest).
    preset : {None, 'report'}
        ``'report'``: the original code's corridor (lower edge ``y_k - 2r + 0.01``)
        and every sweep solved in the same direction.
    method : {'indirect', 'direct'}
        Slice solver: `~pontryagin_cov.ocp.indirect.solve_indirect` or the direct solver.
    cross_check : {'warm', 'cold'} or None
        Cross-check each slice against the other method through
        `~pontryagin_cov.ocp.crosscheck.solve_slice` (``True`` is ``'warm'``, ``False``
        is ``None``): ``'warm'``, the direct solve starts from the indirect
        solution with its breaks at the touch times; ``'cold'``, an
        independent direct solve from the closed form (what each proves:
        `~pontryagin_cov.ocp.crosscheck.solve_slice`, Notes).
    theta : float, optional
        Sweep-line direction (radians); default MSA.
    alternate : bool, optional
        Back and forth (default; False under ``preset='report'``).
    warm_start : {'auto', True, False}
        Seed each slice with the previous slice's solution mapped into its
        frame. ``'auto'`` does so only when the slice has obstacles and the
        previous one was solved with an obstacle in common. A guess seeds
        `solve_indirect`'s constrained solve with its contacts; a neighbour's
        contacts rarely are the slice's own, and the free extremal (closed
        form) seeds as well, so on the report's Case 2 the warm start gains
        nothing (benchmarks/bench_plan.py): off by default.
    include_connectors : bool
        Count the connectors' swaths as covered area (see `metrics`).
    x1_bounds : bool
        Bound ``x1`` by the sweep's ends (see `make_slices`).
    solver_options : dict, optional
        Passed to the slice solver (e.g. ``tol``, ``max_nodes``).
    progress : callable, optional
        ``progress(k, n, result)`` after each slice (the CLI's progress bar).
    turns : {'straight', 'optimal'}
        ``'straight'``: turns are straight connectors at the field edge, counted
        but not optimised (the report). ``'optimal'``: each turn is solved as
        its own minimum time/energy problem between the two sweeps' end states
        (`_optimal_turns`); ``plan.turns`` holds the results, the connectors
        become the turn paths, and ``plan.turn_totals`` their time, energy and
        cost (kept apart from the sweeps' totals).

    Returns
    -------
    CoveragePlan

    Examples
    --------
    >>> plan = plan_coverage(Field.rectangle(4, 4), 1.0)
    >>> len(plan.slices), round(plan.metrics.coverage_fraction, 9)
    (2, 1.0)
    """
    wall0 = time.perf_counter()
    if method not in _METHODS:
        raise ValueError(f"`method` must be one of {_METHODS}, got {method!r}.")
    if turns not in ("straight", "optimal"):
        raise ValueError(f"`turns` must be 'straight' or 'optimal', got {turns!r}.")
    if turns == "optimal" and (alternate is False or (alternate is None and preset == "report")):
        raise ValueError(
            "`turns`='optimal' needs alternating sweeps: with every sweep in the same "
            "direction (preset 'report') the move from one sweep's end to the next one's "
            "start crosses the field, which is no turn."
        )
    if warm_start not in ("auto", True, False):
        raise ValueError(f"`warm_start` must be 'auto', True or False, got {warm_start!r}.")
    obstacles = as_obstacles(obstacles)
    geometry, msa = make_slices(field, radius, obstacles, w=w, theta=theta,
                                boundary_speed=boundary_speed, preset=preset,
                                alternate=alternate, x1_bounds=x1_bounds)
    if alternate is None:
        alternate = preset != "report"
    run, checked = _solver(method, cross_check)
    options = dict(solver_options or {})
    results = []
    prev = None
    solve_time = 0.0
    n = len(geometry)
    for sl in geometry:
        if sl.problem is None:
            res = _infeasible_result(sl)
        else:
            guess = None
            if prev is not None and warm_start and method == "indirect":
                psl, pres = prev
                common = set(psl.obstacle_ids) & set(sl.obstacle_ids)
                if warm_start is True or (sl.obstacle_ids and common):
                    guess = _MappedGuess(pres, psl, sl)
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                # The planner reports failed slices itself, once, below.
                warnings.simplefilter("ignore", RuntimeWarning)
                res = run(sl.problem, guess, options)
            solve_time += time.perf_counter() - t0
            res["warm_started"] = guess is not None
            if res.success:
                prev = (sl, res)
            else:
                logger.warning("slice %d failed (status %d): %s", sl.index, res.status,
                               res.message)
        res["index"] = sl.index
        results.append(res)
        if progress is not None:
            progress(sl.index, n, res)

    connectors = _connectors(geometry, alternate)
    turn_results = []
    turn_totals = None
    if turns == "optimal":
        turn_results, connectors = _optimal_turns(geometry, w, connectors)
        solved = [r for r in turn_results if r is not None and r.success]
        turn_totals = {
            "n_solved": len(solved),
            "time": float(sum(r.tf for r in solved)),
            "energy": float(sum(r.energy for r in solved)),
            "cost": float(sum(r.cost for r in solved)),
            "path_length": float(sum(path_length_of(p) for p in connectors)),
        }
    paths = [sl.frame.to_field(res.x[:2]) if res.success else None
             for sl, res in zip(geometry, results)]
    ok = [res.success for res in results]
    metrics = coverage_metrics(
        field, radius, paths, obstacles,
        tf=[r.tf if r.success else None for r in results],
        energy=[r.energy if r.success else None for r in results],
        cost=[r.cost if r.success else None for r in results],
        connectors=connectors, include_connectors=include_connectors,
        reference_path_length=sum(sl.length for sl, s in zip(geometry, ok) if s),
    )
    checks = [(r["index"], r["cross_check"]) for r in results if r.get("cross_check") is not None]
    disagree = [k for k, cc in checks if all(cc.success) and not cc.agree]
    other_failed = [k for k, cc in checks if not all(cc.success)]
    if other_failed:
        logger.warning("cross-check: the other method failed on slices %s", other_failed)
    if disagree:
        logger.warning("cross-check disagrees on slices %s", disagree)
    exits = [float(np.max(-field.signed_distance(p[0], p[1]))) for p in paths if p is not None]
    field_exit = max(max(exits, default=0.0), 0.0)
    n_inf = sum(1 for r in results if r.status == INFEASIBLE)
    n_ok = sum(ok)
    n_fail = len(results) - n_ok - n_inf
    if n_fail:
        status = 1
        failed = [r["index"] for r in results if not r.success and r.status != INFEASIBLE]
        message = f"{n_fail} of {n} slices failed: {failed}"
        warnings.warn(f"coverage plan: {message}", RuntimeWarning, stacklevel=2)
    elif n_inf:
        status = 2
        message = (f"all feasible slices solved; {n_inf} infeasible: "
                   f"{[r['index'] for r in results if r.status == INFEASIBLE]}")
    else:
        status, message = 0, f"all {n} slices solved"
    logger.info("coverage plan: %s; coverage %.6g, time %.6g", message,
                metrics.coverage_fraction, metrics.time)
    return CoveragePlan(
        field=field, radius=float(radius), w=float(w), obstacles=obstacles,
        boundary_speed=float(boundary_speed), preset=preset, method=method,
        theta=msa.theta if msa is not None else float(theta),
        msa=msa, geometry=geometry, slices=results, connectors=connectors, metrics=metrics,
        n_solved=n_ok, n_failed=n_fail, n_infeasible=n_inf, success=n_fail == 0,
        status=status, message=message, cross_check=checked, warm_start=warm_start,
        alternate=bool(alternate), solve_time=solve_time, field_exit=field_exit,
        cross_check_disagree=disagree, cross_check_failed=other_failed, turns=turn_results, turn_totals=turn_totals,
        wall_time=time.perf_counter() - wall0,
    )
