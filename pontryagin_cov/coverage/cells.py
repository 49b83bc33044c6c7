"""Coverage of a field by cells: non-convex fields, holes, discs wider than the corridor.

When `plan_coverage` (``mode='complete'``) meets a field that is not convex,
has holes, or has discs the corridor cannot absorb
(`~pontryagin_cov.coverage.decomposition.classify_discs`), it plans here:

1. the free space (`~pontryagin_cov.coverage.decomposition.free_space`:
   blocking discs are walls, small ones stay inside the cells) and its
   boustrophedon cells (`~pontryagin_cov.coverage.decomposition.decompose`,
   cells lower than one swath ``2 r`` merged where the union stays
   monotone), along the global sweep direction (the field's MSA unless given);
2. the pockets walled off from the start
   (`~pontryagin_cov.coverage.decomposition.coverable_area`, the centre kept
   out of the discs as the slices keep it) and the order of the cells of the
   start's region (`~pontryagin_cov.coverage.cell_order.order_cells`);
3. each cell's sweeps (`cell_sweeps`), in the cell's own direction (its MSA or
   the global one, whichever costs less: `~pontryagin_cov.coverage.decomposition.cell_direction`):
   sweeps ``2 r`` apart from ``b_min + r``, one more at ``b_max - r`` where
   they stop short, one at mid-height in a cell lower than ``2 r``; each a
   `~pontryagin_cov.ocp.problem.SliceProblem` with the corridor ``+-2 r``
   clipped to the cell's extent across its sweeps and every disc reaching
   into it (blocking discs too) as a keep-out constraint; its end states on
   the cell's boundary. The first sweep of a cell starts at rest and its
   last one ends at rest, so that the transfers start and end at rest (a
   robot cannot turn in a disc or a hole); inside a cell the sweeps end at
   ``boundary_speed``, except at an end on a hole or a disc (with optimal
   turns: at rest there, no room beyond it). Of the four ways into a cell
   (from its bottom or top, first sweep either way) the one starting
   nearest to where the previous cell ended is taken;
4. the sweeps solved by the complete mode's sweep solver (windows around the
   small discs on a sweep's line, `~pontryagin_cov.coverage.complete`);
5. between consecutive cells a transfer (`~pontryagin_cov.coverage.transfers`),
   routed through the shared cut segments of the walk; inside a cell the
   planner joins consecutive sweeps by optimal turns
   (`~pontryagin_cov.coverage.turns`: the exterior's headland, out of the
   holes and discs, the next cell's free space beyond a cut), or by the
   report's straight connectors with ``turns='straight'``.
"""

import logging
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .. import _progress
from ..ocp.problem import Circle, SliceProblem
from .sweeps import SliceFrame, SweepSlice, _clip_line, _rotate_points

__all__ = ["needs_cells", "cell_sweeps", "CellEntry", "CellLayout", "layout_cells", "walk_segments",
           "cell_transfers", "cell_report"]

logger = logging.getLogger(__name__)

#: Sweep ends are kept this far (relative to the cell's size) inside the cell.
_END_INSET = 1e-9
#: How far (in coverage radii) a sweep ending on a disc stops short of it.
DISC_INSET = 0.05


def needs_cells(field, radius, obstacles, theta):
    """Whether the field is planned by cells, and the blocking discs.

    Parameters
    ----------
    field : Field
    radius : float
    obstacles : sequence of Circle
    theta : float
        The global sweep direction.

    Returns
    -------
    needed : bool
        The field is not convex, has holes, or has a blocking disc.
    blocking : tuple of int
        Indices of the blocking discs.
    """
    from .decomposition import classify_discs

    blocking = ()
    if obstacles:
        blocking, _, _ = classify_discs(obstacles, radius, theta, field.polygon().boundary)
    return (not field.convex) or bool(blocking), tuple(blocking)


def _offsets(b_min, b_max, r, tol=1e-9):
    """Sweep offsets across a cell from ``b_min`` to ``b_max`` (module notes, step 3)."""
    height = b_max - b_min
    if height < 2 * r * (1 - 1e-12):
        return [0.5 * (b_min + b_max)]
    n = int(math.floor((height - 2 * r) / (2 * r) + 1e-9)) + 1
    out = [b_min + r + 2 * r * k for k in range(n)]
    if (b_max - r) - out[-1] > tol * max(1.0, height):
        out.append(b_max - r)
    return out


class CellEntry(NamedTuple):
    """How the sweeps of a cell are entered (`cell_sweeps`).

    Attributes
    ----------
    from_top : bool
        Start at the cell's far side across the sweeps.
    first_forward : bool
        Direction of the first sweep (along ``+theta`` or against it); they alternate.
    first_index : int
        Index of the first sweep in the plan.
    start_rest, end_rest : bool
        The first sweep starts, the last one ends, at rest.
    """

    from_top: bool = False
    first_forward: bool = True
    first_index: int = 0
    start_rest: bool = True
    end_rest: bool = True


class _CellFrame(NamedTuple):
    """A cell in its sweep direction ``theta``: its vertices ``ab`` in the rotated frame,
    the direction ``d`` and normal ``nrm`` of its sweeps, the end ``inset`` and the extent
    ``(b_min, b_max)`` across them."""

    theta: float
    ab: np.ndarray
    d: np.ndarray
    nrm: np.ndarray
    inset: float
    extent: tuple


def cell_sweeps(cell, problem, theta, entry=CellEntry(), outer=None, walls=None):
    """The sweeps of one cell as `SweepSlice`s with their problems (infeasible ones marked).

    Parameters
    ----------
    cell : shapely Polygon
        Monotone across sweeps of direction `theta` (each sweep line meets it in one interval).
    problem : CoverageProblem
        The plan's problem: radius, every disc of the field (field frame), the
        time weight, the boundary speed and ``x1_bounds``.
    theta : float
        The cell's sweep direction.
    entry : CellEntry
        Where the sweeps start, their first direction and index, and the rests.
    outer : (float, float), optional
        The field's extent ``(b_min, b_max)`` across sweeps of direction `theta`:
        where discs wall off a sweep's corridor clipped to the cell, it is
        widened to ``+-2 r`` and then ``+-4 r`` clipped to this.
    walls : shapely geometry, optional
        The field's holes and its discs (with optimal turns): a sweep end on
        one of them is at rest (a turn there has no room beyond the end, as
        with a headland of width 0); an end on the field's exterior or on a cut
        between cells keeps ``boundary_speed``. None: every end keeps it.

    Returns
    -------
    list of SweepSlice
    """
    r, obstacles = problem.radius, problem.obstacles
    cf = _cell_frame(cell, theta, r, obstacles)
    offsets = _offsets(*cf.extent, r)
    if entry.from_top:
        offsets = offsets[::-1]
    v = float(problem.boundary_speed)
    # how near a wall an end lies: its inset along the sweep, or a disc's DISC_INSET
    wall_tol = 4.0 * cf.inset + 1.5 * DISC_INSET * r
    out = []
    for k, bk in enumerate(offsets):
        span = _sweep_span(cf, bk, r, obstacles)
        if span is None:
            continue
        forward = entry.first_forward if k % 2 == 0 else not entry.first_forward
        sl, local = _corridor_sweep(cf, (bk, span, forward), problem, outer,
                                    entry.first_index + len(out))
        v0 = 0.0 if (entry.start_rest and not out) or _on_wall(walls, sl.start, wall_tol) \
            else v
        vf = 0.0 if _on_wall(walls, sl.end, wall_tol) else v
        sl.problem = None if sl.infeasible is not None else (v0, vf, local)
        out.append(sl)
    return _posed(out, problem, entry.end_rest)


def _cell_frame(cell, theta, r, obstacles):
    """The cell in its sweep direction (`_CellFrame`)."""
    ab = _rotate_points(np.asarray(cell.exterior.coords)[:-1].T, theta)
    # Off the cell's boundary by more than the disc polygons lie off their circles
    # (7.5e-5 rho): a sweep ending on a disc is not walled off by it.
    inset = (_END_INSET * max(1.0, float(np.ptp(ab[0]))) + 1e-3 * r
             + 2e-4 * max([ob.r for ob in obstacles], default=0.0))
    return _CellFrame(theta, ab, np.array([math.cos(theta), math.sin(theta)]),
                      np.array([-math.sin(theta), math.cos(theta)]), inset,
                      (float(ab[1].min()), float(ab[1].max())))


def _sweep_span(cf, bk, r, obstacles):
    """``(a_lo, a_hi)``: where the sweep line ``b = bk`` runs in the cell, inset from its
    boundary and a little off any disc its ends lie on; None if too short."""
    hit = _clip_line(cf.ab, bk)
    if hit is None or hit[1] - hit[0] <= 2 * cf.inset:
        return None
    a_lo, a_hi = hit[0] + cf.inset, hit[1] - cf.inset
    # An end on a disc is kept a little off it (DISC_INSET r): the sweep then does not
    # arrive touching the disc, where the exact solver finds its contact at t = tf.
    for sign in (1.0, -1.0):
        a_end = a_lo if sign > 0 else a_hi
        p_end = a_end * cf.d + bk * cf.nrm
        if any(math.hypot(p_end[0] - ob.x, p_end[1] - ob.y) - ob.r < 1e-2 * r
               for ob in obstacles):
            if sign > 0:
                a_lo += DISC_INSET * r
            else:
                a_hi -= DISC_INSET * r
    if a_hi - a_lo <= 2 * cf.inset:
        return None
    return a_lo, a_hi


def _corridor_sweep(cf, line, problem, outer, index):
    """The sweep on ``line = (bk, (a_lo, a_hi), forward)`` and its discs in its frame: the
    corridor +-2r clipped to the cell; where discs wall that off, +-2r and then +-4r clipped
    to the field (the neighbouring cells are free space too)."""
    bk, (a_lo, a_hi), forward = line
    r, obstacles = problem.radius, problem.obstacles
    p_lo, p_hi = a_lo * cf.d + bk * cf.nrm, a_hi * cf.d + bk * cf.nrm
    start, end = (p_lo, p_hi) if forward else (p_hi, p_lo)
    frame = SliceFrame(origin=start, angle=cf.theta if forward else cf.theta + math.pi)
    length = a_hi - a_lo
    b_min, b_max = cf.extent
    bands = [(max(bk - 2 * r, b_min), min(bk + 2 * r, b_max))]
    if outer is not None:
        bands += [(max(bk - h * r, outer[0]), min(bk + h * r, outer[1])) for h in (2.0, 4.0)]
    for lo_b, hi_b in bands:
        corridor = (lo_b - bk, hi_b - bk) if forward else (bk - hi_b, bk - lo_b)
        ids, local = [], []
        for j, ob in enumerate(obstacles):
            c = frame.to_local([[ob.x], [ob.y]])[:, 0]
            if (c[1] + ob.r > corridor[0] and c[1] - ob.r < corridor[1]
                    and c[0] + ob.r > 0 and c[0] - ob.r < length):
                ids.append(j)
                local.append((float(c[0]), float(c[1]), ob.r))
        sl = SweepSlice(index=index, offset=bk, frame=frame, start=start, end=end,
                        length=length, forward=forward, corridor=corridor,
                        obstacle_ids=tuple(ids))
        _check_exact(sl, local, obstacles, problem.w)
        if sl.reason != "walled off":
            break
    return sl, local


def _posed(out, problem, end_rest):
    """Each feasible sweep's `SliceProblem`, once the last sweep's end speed is known."""
    w = problem.w
    for i, sl in enumerate(out):
        if sl.problem is None:
            continue
        v0, vf, local = sl.problem
        if end_rest and i == len(out) - 1:
            vf = 0.0
        if v0 != vf and _runs_up(sl.length, v0, vf, w):
            # too short to reach the speed inside the sweep (its optimum would take a
            # run-up beyond the sweep's end, against its x1 bounds): rest to rest
            v0 = vf = 0.0
        sl.problem = SliceProblem([0.0, 0.0, v0, 0.0], [sl.length, 0.0, vf, 0.0], w,
                                  corridor=sl.corridor, obstacles=[Circle(*c) for c in local],
                                  x1_bounds=(0.0, sl.length) if problem.x1_bounds else None)
    return out


@dataclass
class CellLayout:
    """The cells of a field and their sweeps, before any solve (`layout_cells`).

    Attributes
    ----------
    free : FreeSpace
    decomposition : Decomposition
    order : CellOrder
        Over the cells of the start's region.
    coverable : Coverable
        The start's region and the walled-off pockets.
    cells : list of dict
        One per covered cell, in visiting order: ``cell`` (index into
        ``decomposition.cells``), ``theta``, ``source`` ('msa' or 'global'),
        ``sweeps`` (indices into `geometry`), ``area``.
    geometry : list of SweepSlice
        Every sweep of the plan, cell after cell.
    pocket_cells : list of int
        Cells outside the start's region (not covered).
    pockets : list of float
        Areas of the walled-off parts of the free space (components other than
        the start's; a footprint from the start may still reach into their edges).
    walks : list of list of int
        For each transfer, the cells walked through from one covered cell to the next.
    """

    free: object
    decomposition: object
    order: object
    coverable: object
    cells: list
    geometry: list
    pocket_cells: list
    walks: list
    pockets: list


def layout_cells(problem, theta, start=None, min_gap=0.0):
    """Steps 1-3 of the module notes: cells, order, sweeps (no solve).

    Parameters
    ----------
    problem : CoverageProblem
        The plan's problem: field, radius, discs, the sweeps' time weight,
        boundary speed and ``x1_bounds``, ``max_slices`` (refused before any
        solve), and its turns (optimal: a sweep that ends on a hole or a disc
        ends there at rest, ``walls`` of `cell_sweeps`).
    theta : float
        Global sweep direction.
    start : (float, float), optional
        Where the robot starts; default the lowest cell of the largest free region.
    min_gap : float
        Narrowest passage beside a disc group that keeps it small
        (`~pontryagin_cov.coverage.decomposition.classify_discs`).
    Returns
    -------
    CellLayout
    """
    from .cell_order import order_cells
    from .decomposition import coverable_area, decompose, free_space

    field, r, obstacles = problem.field, problem.radius, problem.obstacles
    _progress.stage("decomposition")
    fs = free_space(field.vertices, [np.asarray(h) for h in field.holes], obstacles,
                    radius=r, theta=theta, min_gap=min_gap)
    dec = decompose(fs, theta)
    if not dec.cells:
        raise ValueError("`field`: no free space is left once the discs are removed.")
    _progress.stage("coverable area")
    cov = coverable_area(fs, r, start, clearance=0.0)
    region = cov.region
    grown = region.buffer(1e-9)  # once: buffering it per cell took 29 s for 955 cells
    inside = [i for i, c in enumerate(dec.cells)
              if c.representative_point().within(grown)
              or c.intersection(region).area > 0.5 * c.area]
    first = inside[0] if start is None else start
    route = order_cells(dec, start=first)
    order = [i for i in route.order if i not in route.unreachable]
    walls = _walls(field, obstacles) if problem.turns == "optimal" else None
    cells, geometry, walks = _cells_in_order(problem, dec, (route, order), walls, start)
    from .decomposition import _polygons

    seed = dec.cells[first].intersection(fs.polygon).representative_point()
    pockets = sorted((float(g.area) for g in _polygons(fs.polygon)
                      if g.distance(seed) > 1e-9 and g.area > 1e-12 * fs.polygon.area),
                     reverse=True)
    return CellLayout(free=fs, decomposition=dec, order=route, coverable=cov, cells=cells,
                      geometry=geometry,
                      pocket_cells=[i for i in range(len(dec.cells)) if i not in order],
                      walks=walks, pockets=pockets)


def _cells_in_order(problem, dec, visit, walls, start):
    """The sweeps of each cell in the order ``visit = (route, order)``, each cell entered
    where it starts nearest the previous one's end: ``(cells, geometry, walks)``."""
    from .decomposition import cell_direction

    route, order = visit
    pieces = _walk_pieces(route)
    cells, geometry, walks, last_pos = [], [], [], None
    here = None if start is None else np.asarray(start, float)
    for pos, ci in enumerate(order):
        _progress.stage("cells", pos, len(order))
        cell = dec.cells[ci]
        cd = cell_direction(cell, problem.radius, dec.theta)
        sweeps = _nearest_entry(problem, (cell, cd.theta), len(geometry), here, walls)
        if sweeps is None:
            logger.warning("cell %d holds no sweep line", ci)
            cells.append({"cell": ci, "theta": cd.theta, "source": cd.source, "sweeps": [],
                          "area": float(cell.area)})
            continue
        for sl in sweeps:
            if sl.infeasible is not None:
                logger.warning("%s; the slice is marked infeasible and skipped", sl.infeasible)
        if last_pos is not None:
            walks.append(_walk(pieces, last_pos, pos))
        last_pos = pos
        cells.append({"cell": ci, "theta": float(cd.theta), "source": cd.source,
                      "sweeps": [s.index for s in sweeps], "area": float(cell.area)})
        geometry.extend(sweeps)
        here = sweeps[-1].end
        if len(geometry) > problem.max_slices:
            raise ValueError(
                f"`radius` {problem.radius:g} gives more than `max_slices` = "
                f"{problem.max_slices} sweeps over the cells of this field (raise "
                "`max_slices`, --max-slices on the command line).")
    _progress.stage("cells", len(order), len(order))
    return cells, geometry, walks


def _nearest_entry(problem, cell_theta, first_index, here, walls):
    """Of the four ways into a cell (from its bottom or top, first sweep either way), the
    sweeps of the one starting nearest ``here``; None if the cell holds no sweep line.

    The ways are ranked by where their first sweep starts (`_first_start`, the
    sweep lines' geometry alone), and only the nearest one's sweeps are built:
    building all four had been 85 % of the layout of a 40 x 40 field
    (``benchmarks/bench_scaling.py --part fields``, 2.4 of 2.9 s)."""
    cell, theta = cell_theta
    best = None
    for from_top in (False, True):
        for forward in (True, False):
            entry = CellEntry(from_top, forward, first_index)
            start = _first_start(cell, problem, theta, entry)
            if start is None:
                continue
            cost = 0.0 if here is None else float(np.hypot(*(start - here)))
            if best is None or cost < best[0] - 1e-12:
                best = (cost, entry)
    if best is None:
        return None
    return cell_sweeps(cell, problem, theta, best[1], _extent(problem.field, theta), walls)


def _first_start(cell, problem, theta, entry):
    """Where the first sweep of `cell_sweeps` with ``entry`` starts (field frame), or
    None if the cell holds no sweep line: the same lines, spans and directions."""
    r, obstacles = problem.radius, problem.obstacles
    cf = _cell_frame(cell, theta, r, obstacles)
    offsets = _offsets(*cf.extent, r)
    if entry.from_top:
        offsets = offsets[::-1]
    for k, bk in enumerate(offsets):
        span = _sweep_span(cf, bk, r, obstacles)
        if span is None:
            continue
        forward = entry.first_forward if k % 2 == 0 else not entry.first_forward
        return span[0] * cf.d + bk * cf.nrm if forward else span[1] * cf.d + bk * cf.nrm
    return None


def _on_wall(walls, p, tol):
    """Whether the point ``p`` lies within ``tol`` of ``walls`` (holes and discs)."""
    if walls is None or walls.is_empty:
        return False
    from shapely.geometry import Point

    return bool(walls.distance(Point(float(p[0]), float(p[1]))) <= tol)


def _runs_up(length, v0, vf, w):
    """Whether the free extremal from speed `v0` to `vf` over `length` leaves ``[0, length]``."""
    from ..ocp.guess import FreeExtremal

    ext = FreeExtremal([0.0, 0.0, v0, 0.0], [length, 0.0, vf, 0.0], w)
    x1 = ext(np.linspace(0.0, ext.tf, 401))[0]
    tol = 1e-9 * max(length, 1.0)
    return bool(x1.min() < -tol or x1.max() > length + tol)


def _check_exact(sl, local, obstacles, w):
    """`~pontryagin_cov.coverage.sweeps.check_feasible` on the true circles.

    A cell's sweep ends on its boundary, which may be a disc: the polygon test
    of `check_feasible` (circumscribed polygons) can wall off such an end where
    the sweep line meets the disc at a grazing angle. Here an end inside a disc
    is tested on the circle, and the passage by the exact chain test
    `SliceProblem.blocking_obstacles`.
    """
    for name, pt in (("start", sl.start), ("end", sl.end)):
        for j in sl.obstacle_ids:
            ob = obstacles[j]
            if math.hypot(pt[0] - ob.x, pt[1] - ob.y) < ob.r:
                sl.infeasible = (f"slice {sl.index}: its {name} ({pt[0]:.6g}, {pt[1]:.6g}) lies "
                                 f"inside obstacle {j} (centre ({ob.x:.6g}, {ob.y:.6g}), "
                                 f"r = {ob.r:.6g})")
                sl.blocking, sl.reason = (j,), "end in disc"
                return
    probe = SliceProblem([0.0, 0.0, 1.0, 0.0], [sl.length, 0.0, 1.0, 0.0], w,
                         corridor=sl.corridor, obstacles=[Circle(*c) for c in local])
    chain = probe.blocking_obstacles()
    if chain:
        blockers = tuple(sl.obstacle_ids[g] for g in chain)
        sl.infeasible = (f"slice {sl.index}: the obstacles {list(blockers)} span its corridor "
                         f"x2 in [{sl.corridor[0]:.6g}, {sl.corridor[1]:.6g}]: no passage")
        sl.blocking, sl.reason = blockers, "walled off"


def _walls(field, obstacles):
    """The field's holes and its discs (true circles' polygons) as one shapely geometry."""
    import shapely
    from shapely.geometry import LinearRing, Point

    parts = [LinearRing(np.asarray(h)) for h in field.holes]
    parts += [Point(o.x, o.y).buffer(o.r, quad_segs=64).exterior for o in obstacles]
    return shapely.union_all(parts) if parts else None


def _extent(field, theta):
    """``(b_min, b_max)`` of the field across sweeps of direction `theta`."""
    b = _rotate_points(np.asarray(field.vertices).T, theta)[1]
    return float(b.min()), float(b.max())


def _walk_pieces(route):
    """The order's walk cut into pieces: piece ``m`` runs from ``order[m]`` to ``order[m + 1]``."""
    walk, order = list(route.walk), list(route.order)
    pieces, pos = [], 0
    for m in range(len(order) - 1):
        j = walk.index(order[m + 1], pos + 1)
        pieces.append(walk[pos:j + 1])
        pos = j
    return pieces


def _walk(pieces, ma, mb):
    """The walk from order position `ma` to `mb` (pieces joined)."""
    out = [pieces[ma][0]]
    for m in range(ma, mb):
        out.extend(pieces[m][1:])
    return out


def walk_segments(dec, walk):
    """The shared cut segments between consecutive cells of a walk.

    Parameters
    ----------
    dec : Decomposition
        The cells and their cuts.
    walk : sequence of int
        The cells walked through, in order.

    Returns
    -------
    list of shapely LineString
    """
    segs = []
    for a, b in zip(walk[:-1], walk[1:]):
        seg = dec.shared.get((min(a, b), max(a, b)))
        if seg is not None:
            if seg.geom_type == "MultiLineString":
                seg = max(seg.geoms, key=lambda g: g.length)
            segs.append(seg)
    return segs


def cell_transfers(problem, layout, solver):
    """The transfers between consecutive covered cells (`~pontryagin_cov.coverage.transfers`).

    A transfer whose end sweep is infeasible is not solved (its cell's sweeps
    say why).

    Parameters
    ----------
    problem : CoverageProblem
        The plan's problem (its discs, time weight, field and radius).
    layout : CellLayout
    solver : SliceSolver
        The slice solver of the legs.

    Returns
    -------
    dict
        The index of the last sweep of a cell -> `TransferResult` to the first
        sweep of the next cell.
    """
    out = {}
    pairs = transfer_pairs(layout)
    for k, pair in enumerate(pairs):
        _progress.stage("transfers", k, len(pairs))
        res = cell_transfer(problem, layout, pair, solver)
        if res is not None:
            out[pair[1][0]["sweeps"][-1]] = res
    _progress.stage("transfers", len(pairs), len(pairs))
    return out


def transfer_pairs(layout):
    """``(walk, (cell a, cell b))`` of each pair of consecutive covered cells, in order."""
    covered = [c for c in layout.cells if c["sweeps"]]
    return list(zip(layout.walks, zip(covered[:-1], covered[1:])))


def cell_transfer(problem, layout, pair, solver, clock=None):
    """The transfer of one pair of `transfer_pairs` from the last sweep of its first cell to
    the first sweep of the next (None when either sweep is infeasible).

    Parameters
    ----------
    problem : CoverageProblem
    layout : CellLayout
    pair : (walk, (dict, dict))
    solver : SliceSolver
    clock : Clock, optional
        A plan with moving discs: the transfer's start time (`Passage.clock`).

    Returns
    -------
    TransferResult or None
    """
    from .transfers import Passage, solve_transfer

    walk, (ca, cb) = pair
    ka, kb = ca["sweeps"][-1], cb["sweeps"][0]
    sa, sb = layout.geometry[ka], layout.geometry[kb]
    if sa.problem is None or sb.problem is None:
        return None
    xa = sa.frame.state_to_field(sa.problem.xf)[:, 0]
    xb = sb.frame.state_to_field(sb.problem.x0)[:, 0]
    passage = Passage(layout.free.region, walk_segments(layout.decomposition, walk),
                      0.5 * problem.radius, problem.field, clock=clock)
    res = solve_transfer(xa, xb, problem.w, problem.obstacles, solver, passage)
    res["walk"] = list(walk)
    res["from_sweep"], res["to_sweep"] = ka, kb
    return res


def cell_report(layout, covered_region):
    """Per-cell numbers: area, direction, sweeps, the covered share of the cell.

    Parameters
    ----------
    layout : CellLayout
    covered_region : shapely geometry or None
        The plan's covered region (`CoverageMetrics.covered_region`).

    Returns
    -------
    list of dict
        One per cell of ``layout.cells``, with ``covered`` (area) and ``fraction``.
    """
    rows = []
    for c in layout.cells:
        poly = layout.decomposition.cells[c["cell"]]
        got = poly.intersection(covered_region).area if covered_region is not None else 0.0
        rows.append(dict(c, covered=float(got), fraction=float(got / poly.area) if poly.area else 1.0))
    return rows
