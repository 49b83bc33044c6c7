"""Free space, boustrophedon cells and their sweep directions.

The cells' order is `~pontryagin_cov.coverage.cell_order`; field polygons
(JSON, GeoJSON, simple-polygon checks) are `~pontryagin_cov.coverage.polygons`.

Geometry only (shapely and numpy): no slice is solved here.

Sweep frame
-----------
As everywhere in the package, ``theta`` is the direction of the sweep lines.
Rotating the field by ``-theta`` makes them horizontal: the sweep frame has
``a = d . p`` along the sweeps and ``b = n . p`` across them, with
``d = (cos theta, sin theta)`` and ``n = (-sin theta, cos theta)``. Sweeps lie
``2 r`` apart and each slice's corridor is ``b_k +- 2 r`` (`sweeps.make_slices`).

Blocking and small discs
------------------------
A disc, or a group of discs that overlap or touch, spans ``[b_lo, b_hi]``
across the sweeps, of width ``W = b_hi - b_lo`` (``2 rho`` for one disc). A
sweep at ``b_k`` can pass it above if ``b_hi < b_k + 2 r`` and below if
``b_lo > b_k - 2 r``; it can do neither iff ``b_k - 2 r >= b_lo`` and
``b_k + 2 r <= b_hi``, which needs ``W >= 4 r``. So a group narrower than the
corridor (``W < 4 r``, one disc: ``rho < 2 r``) leaves every sweep a passage
whatever the sweeps' offset, of width at least ``2 r - W / 2`` on its better
side. A group that is not is *blocking*: from ``W >= 6 r`` on some sweep of
every lattice is walled off, and between ``4 r`` and ``6 r`` it depends on the
offset, which a cell boundary changes; so the criterion is the offset-free one.
A group touching the field boundary or a hole is blocking too: its passage on
the wall's side is closed, and at a corner of the wall no passage is left. With
``min_gap > 0`` a passage must be wider than ``min_gap``: groups closer than
``min_gap`` merge, and the width test reads ``2 r - W / 2 <= min_gap``.
Checked against the planner's own slices (`sweeps.make_slices`, r = 0.25, 25 disc
positions each): no slice is walled off for ``rho`` = 0.3 or 0.499, zero or
one for 0.6, one at every position for 0.75 (``W = 6 r``) and two for 1.0.
The argument assumes the corridor's full band; near a wall slanted to the
sweeps a small group may still leave some slice no passage, which the
planner's own passage check reports (status 6).

Circles as polygons
-------------------
Each disc is the regular ``4 q``-gon *circumscribed* about its circle
(``q = quad_segs``), with a flat edge tangent at its top and bottom in the
sweep frame: the polygonal free space lies inside the true one (no cell holds
a point of a disc), and the critical lines at a disc's top and bottom are its
true tangents. The free area given up is ``4 q tan(pi / (4 q)) / pi - 1`` of
each disc's area (`circle_area_loss`). Measured at the default ``q = 64``
(256-gons): the circumscribed polygon adds 5.020e-5 of the circle's area
(6.31e-4 area units for a disc of radius 2), where shapely's inscribed buffer
would miss 1.004e-4 of it; no point of the polygon lies farther than 7.53e-5
``rho`` from the circle. On the report's size study (10 x 10 field, 10 discs,
seeds 0 and 1) the polygonal free area is below the true one, measured against
16384-gons, by 1.6e-7 of it at ``rho = 0.1``, 1.7e-5 at ``rho = 1`` and 5.5e-5
at ``rho = 2``.

Boustrophedon cells (Choset and Pignon)
---------------------------------------
A line along ``theta`` swept across the free space changes the number of its
intervals only at *critical points*: vertices (or flat runs of vertices)
where the boundary has a local extremum across the sweeps and the free space's
interior angle is reflex (tops and bottoms of holes and blocking discs, reflex
extrema of a non-convex field). Each critical point's cut is the interval of
its line through the free space that contains it. Splitting the free space by
every cut leaves cells that every sweep line meets in one interval.

Pipeline
--------
>>> r = 0.25
>>> fs = free_space([(0, 0), (10, 0), (10, 10), (0, 10)], holes=[[(3, 3), (6, 3), (6, 6), (3, 6)]],
...                 discs=[(8, 8, 1.0), (1.5, 1.5, 0.2)], radius=r)
>>> dec = decompose(fs, min_height=2 * r)        # cells, adjacency, cuts, small discs per cell
>>> from pontryagin_cov.coverage.cell_order import order_cells
>>> route = order_cells(dec, start=(0.0, 0.0))   # visiting order, walk, cost
>>> dirs = [cell_direction(c, r, dec.theta) for c in dec.cells]
>>> cov = coverable_area(fs, r, (0.0, 0.0))       # coverable region, pockets
>>> fs.blocking, fs.small, len(dec.cells), route.method, round(cov.fraction, 4)
((0,), (1,), 7, 'exact', 0.9994)
"""

from dataclasses import dataclass, field as dc_field
import logging
import math

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, MultiLineString, Point, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import linemerge, polygonize

from .. import _progress
from ..ocp.problem import Circle, disc_chains
from .polygons import check_polygon, cross, exterior_array, ring_array

__all__ = [
    "FreeSpace",
    "free_space",
    "classify_discs",
    "circle_polygon",
    "circle_area_loss",
    "Decomposition",
    "decompose",
    "critical_points",
    "sweep_intervals",
    "is_monotone",
    "CellDirection",
    "sweep_cost",
    "sweep_direction",
    "cell_direction",
    "polygon_width",
    "Coverable",
    "coverable_area",
]

logger = logging.getLogger(__name__)

#: Default ``quad_segs``: a 256-gon per disc.
QUAD_SEGS = 64
_TOL = 1e-12


# --------------------------------------------------------------------------- inputs

def _as_discs(discs):
    out = []
    for i, d in enumerate(discs):
        if isinstance(d, Circle):
            out.append(d)
            continue
        try:
            out.append(Circle(*d))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"`discs[{i}]` must be a Circle or an (x, y, r) triple: {exc}") from None
    return tuple(out)


# --------------------------------------------------------------------------- circles


def circle_polygon(x, y, rho, quad_segs=QUAD_SEGS, theta=0.0, circumscribed=True):
    """A regular ``4 quad_segs``-gon for the circle of centre ``(x, y)``, radius `rho`.

    Parameters
    ----------
    x, y, rho : float
    quad_segs : int
        Edges per quarter circle.
    theta : float
        Sweep direction: an edge is tangent to the circle at its top and bottom
        across sweeps of this direction.
    circumscribed : bool
        Circumscribed (edges tangent to the circle, the default) or inscribed
        (vertices on the circle).

    Returns
    -------
    shapely.geometry.Polygon
    """
    n = 4 * int(quad_segs)
    if n < 4:
        raise ValueError(f"`quad_segs` must be a positive integer, got {quad_segs!r}.")
    R = rho / math.cos(math.pi / n) if circumscribed else rho
    ang = theta + math.pi / 2 + math.pi / n + 2 * math.pi * np.arange(n) / n
    return Polygon(np.column_stack([x + R * np.cos(ang), y + R * np.sin(ang)]))


def circle_area_loss(quad_segs=QUAD_SEGS, rho=1.0):
    """Area of the polygonal circles against ``pi rho^2``, measured by shapely.

    Parameters
    ----------
    quad_segs : int
    rho : float

    Returns
    -------
    dict
        ``n_vertices``; ``inscribed_loss``: relative area an inscribed polygon
        misses (shapely's ``Point.buffer`` at this `quad_segs`);
        ``circumscribed_excess``: relative area the circumscribed polygon (the
        one `free_space` uses) adds, i.e. the free area given up per disc;
        ``radial_gap``: the largest distance between either polygon and the
        circle over `rho`.
    """
    true = math.pi * rho**2
    ins = Point(0.0, 0.0).buffer(rho, quad_segs=quad_segs).area
    out = circle_polygon(0.0, 0.0, rho, quad_segs).area
    n = 4 * quad_segs
    return {
        "n_vertices": n,
        "inscribed_loss": 1.0 - ins / true,
        "circumscribed_excess": out / true - 1.0,
        "radial_gap": max(1.0 / math.cos(math.pi / n) - 1.0, 1.0 - math.cos(math.pi / n)),
    }


# --------------------------------------------------------------------------- free space


def _disc_groups(discs, min_gap):
    """Groups (lists of indices) of discs closer than `min_gap` to each other (`disc_chains`)."""
    return disc_chains(discs, gap=min_gap)


def classify_discs(discs, radius, theta=0.0, walls=None, min_gap=0.0):
    """Which discs a sweep cannot bend around (module notes, *Blocking and small discs*).

    Parameters
    ----------
    discs : sequence of Circle or (x, y, r)
    radius : float
        Coverage radius ``r``: sweeps ``2 r`` apart, corridors ``+- 2 r``.
    theta : float
        Sweep direction (radians).
    walls : shapely geometry, optional
        Field boundary and holes (e.g. ``field_polygon.boundary``).
    min_gap : float
        Narrowest passage that counts, ``>= 0``.

    Returns
    -------
    blocking, small : tuple of int
        Indices into `discs`.
    widths : ndarray, shape (len(discs),)
        Width ``W`` across the sweeps of each disc's group.
    """
    r = float(radius)
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"`radius` must be positive and finite, got {radius!r}.")
    if not min_gap >= 0:
        raise ValueError(f"`min_gap` must be >= 0, got {min_gap!r}.")
    discs = _as_discs(discs)
    s, c = math.sin(theta), math.cos(theta)
    widths = np.zeros(len(discs))
    blocking = set()
    for group in _disc_groups(discs, min_gap):
        b = np.array([-discs[i].x * s + discs[i].y * c for i in group])
        rho = np.array([discs[i].r for i in group])
        W = float(np.max(b + rho) - np.min(b - rho))
        widths[group] = W
        walled = walls is not None and any(
            walls.distance(Point(discs[i].x, discs[i].y)) - discs[i].r <= min_gap + _TOL * r
            for i in group)
        if 2 * r - W / 2 <= min_gap or walled:
            blocking.update(group)
    small = tuple(i for i in range(len(discs)) if i not in blocking)
    return tuple(sorted(blocking)), small, widths


@dataclass
class FreeSpace:
    """Result of `free_space`.

    Attributes
    ----------
    polygon : shapely Polygon or MultiPolygon
        Field minus holes minus every disc (polygonal, inside the true free space).
    region : shapely Polygon or MultiPolygon
        Field minus holes minus the blocking discs: the space `decompose` splits;
        small discs stay inside its cells.
    field : shapely Polygon
        Field minus holes.
    discs : tuple of Circle
    disc_polygons : list of shapely Polygon
        Circumscribed ``4 quad_segs``-gons, one per disc.
    blocking, small : tuple of int
        Indices into `discs` (all blocking when no radius was given).
    theta : float
    quad_segs : int
        `QUAD_SEGS`: each disc polygon has ``4 quad_segs`` edges.
    disc_area_excess : float
        Area of the disc polygons beyond ``sum pi rho^2`` (free area given up).
    """

    polygon: object
    region: object
    field: object
    discs: tuple
    disc_polygons: list
    blocking: tuple
    small: tuple
    theta: float
    quad_segs: int
    disc_area_excess: float


def free_space(exterior, holes=(), discs=(), *, radius=None, theta=0.0, min_gap=0.0):
    """The free space of a field with polygonal holes and circular discs.

    Parameters
    ----------
    exterior : Field, shapely Polygon or array_like, shape (n, 2)
        A simple polygon, convex or not.
    holes : sequence of array_like, shape (m, 2)
    discs : sequence of Circle or (x, y, r)
        Each one's polygon has ``4 QUAD_SEGS`` edges (module notes).
    radius : float, optional
        Coverage radius, to tell blocking from small discs (`classify_discs`);
        without it every disc is blocking.
    theta : float
        Sweep direction: blocking is judged across it, and each disc polygon
        has an edge tangent to its circle at the top and bottom across it.
    min_gap : float
        Narrowest passage that counts (`classify_discs`).

    Returns
    -------
    FreeSpace

    Raises
    ------
    ValueError
        Naming `exterior` or ``holes[i]`` (`ring_crossings`) for a bad polygon.

    Examples
    --------
    >>> fs = free_space([(0, 0), (10, 0), (10, 10), (0, 10)], discs=[(5, 5, 1.0), (2, 2, 0.1)],
    ...                 radius=0.25)
    >>> fs.blocking, fs.small
    ((0,), (1,))
    """
    ext = exterior_array(exterior)
    hole_arrays = [ring_array(f"holes[{i}]", h) for i, h in enumerate(holes)]
    check_polygon(ext, hole_arrays, "exterior", [f"holes[{i}]" for i in range(len(hole_arrays))])
    fld = orient(Polygon(ext, hole_arrays), 1.0)
    discs = _as_discs(discs)
    polys = [circle_polygon(d.x, d.y, d.r, QUAD_SEGS, theta) for d in discs]
    if radius is None:
        blocking, small = tuple(range(len(discs))), ()
    else:
        blocking, small, _ = classify_discs(discs, radius, theta, fld.boundary, min_gap)
    union = shapely.union_all(polys) if polys else Polygon()
    block = shapely.union_all([polys[i] for i in blocking]) if blocking else Polygon()
    excess = sum(p.area - math.pi * d.r**2 for p, d in zip(polys, discs))
    return FreeSpace(
        polygon=_orient_all(fld.difference(union)), region=_orient_all(fld.difference(block)),
        field=fld, discs=discs, disc_polygons=polys, blocking=blocking, small=small,
        theta=float(theta), quad_segs=QUAD_SEGS, disc_area_excess=float(excess))


def _orient_all(geom):
    """`shapely.geometry.polygon.orient` (exterior counter-clockwise) of every polygon in `geom`."""
    return shapely.MultiPolygon([orient(p, 1.0) for p in _polygons(geom)]) \
        if geom.geom_type == "MultiPolygon" else orient(geom, 1.0)


def _polygons(geom):
    if geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if g.geom_type == "Polygon" and not g.is_empty]


# --------------------------------------------------------------------------- critical points


def _to_sweep(geom, theta):
    return affinity.rotate(geom, -theta, origin=(0.0, 0.0), use_radians=True)


def _from_sweep(geom, theta):
    return affinity.rotate(geom, theta, origin=(0.0, 0.0), use_radians=True)


def _runs(coords, tol):
    """Cyclic runs of consecutive vertices at one height (within `tol`), as index lists."""
    y = coords[:, 1]
    n = len(coords)
    flat = np.abs(y - np.roll(y, -1)) <= tol  # vertex i and i + 1 at one height
    if flat.all():
        return [list(range(n))]
    first = int(np.argmax(~np.roll(flat, 1)))  # a vertex that starts a run
    runs, cur = [], [first]
    for k in range(1, n):
        i, prev = (first + k) % n, (first + k - 1) % n
        if flat[prev]:
            cur.append(i)
        else:
            runs.append(cur)
            cur = [i]
    runs.append(cur)
    return runs


def _snap(poly, tol):
    """`poly` with each flat run of vertices put at exactly its first vertex's height.

    Rotation leaves an edge that is parallel to the sweeps ``1e-16`` off; the
    cut through it must run along it, not beside it.
    """
    rings = []
    for ring in _rings(orient(poly, 1.0)):
        ring = ring.copy()
        for run in _runs(ring, _TOL * _scale(poly)):
            ring[run, 1] = ring[run[0], 1]
        rings.append(ring)
    return Polygon(rings[0], rings[1:])


def _extremal_runs(coords, tol):
    """Local extrema across the sweeps of one ring, interior on its left.

    Parameters
    ----------
    coords : ndarray, shape (n, 2)
        Open ring in the sweep frame.
    tol : float
        Heights closer than this are one flat run.

    Returns
    -------
    list of (str, float, float, float, bool)
        ``(kind, b, a_first, a_last, reflex)``, kind ``'min'`` or ``'max'``.
    """
    y = coords[:, 1]
    runs = _runs(coords, tol)
    if len(runs) == 1:
        return []
    out = []
    for m, run in enumerate(runs):
        before, after = runs[m - 1][-1], runs[(m + 1) % len(runs)][0]
        y0 = y[run[0]]
        if y[before] > y0 and y[after] > y0:
            kind = "min"
        elif y[before] < y0 and y[after] < y0:
            kind = "max"
        else:
            continue
        a, b = coords[run[0]], coords[run[-1]]
        if abs(b[0] - a[0]) > tol:
            # Along a flat run the interior lies on the left: below for a run
            # going -a at a minimum (a hole's bottom), above going +a at a maximum.
            reflex = (b[0] < a[0]) if kind == "min" else (b[0] > a[0])
        else:
            reflex = cross(a - coords[before], coords[after] - a) < 0
        out.append((kind, float(y0), float(a[0]), float(b[0]), bool(reflex)))
    return out


def _rings(poly):
    return [np.asarray(poly.exterior.coords)[:-1]] + [np.asarray(r.coords)[:-1] for r in poly.interiors]


def _scale(geom):
    x0, y0, x1, y1 = geom.bounds
    return max(x1 - x0, y1 - y0, 1e-300)


def critical_points(geom, theta=0.0):
    """The critical points of a free space for sweep lines of direction `theta`.

    Parameters
    ----------
    geom : shapely Polygon or MultiPolygon
        In the field frame.
    theta : float

    Returns
    -------
    list of dict
        One per critical point (a vertex, or a flat run of vertices), in the
        sweep frame: ``kind`` (``'split'``: the free space below a bottom
        splits into two as the line rises; ``'merge'``: two intervals join
        above a top), ``b`` (height across the sweeps), ``a`` (the run's ends
        along the sweeps), ``polygon`` and ``ring`` (0 the exterior, ``k`` hole
        ``k - 1``) it lies on. Sorted by ``b``.
    """
    sw = _to_sweep(geom, theta)
    tol = _TOL * _scale(sw)
    out = []
    for p, poly in enumerate(_polygons(sw)):
        for k, ring in enumerate(_rings(_snap(poly, tol))):
            for kind, b, a0, a1, reflex in _extremal_runs(ring, tol):
                if reflex:
                    out.append({"kind": "split" if kind == "min" else "merge", "b": b,
                                "a": (min(a0, a1), max(a0, a1)), "polygon": p, "ring": k})
    return sorted(out, key=lambda c: (c["b"], c["a"]))


def _cut(poly, point, tol):
    """The interval of the horizontal line through `point` in `poly` that holds it, overshot by `tol`."""
    a, b = point
    x0, _, x1, _ = poly.bounds
    hit = poly.intersection(LineString([(x0 - 1.0, b), (x1 + 1.0, b)]))
    parts = [g for g in getattr(hit, "geoms", [hit]) if g.geom_type == "LineString" and g.length > 0]
    if hit.geom_type == "MultiLineString":
        parts = list(hit.geoms)
    if not parts:
        return None
    merged = linemerge(MultiLineString(parts)) if len(parts) > 1 else parts[0]
    pt = Point(a, b)
    for seg in getattr(merged, "geoms", [merged]):
        if seg.distance(pt) <= 10 * tol:
            xs = [c[0] for c in seg.coords]
            return LineString([(min(xs) - tol, b), (max(xs) + tol, b)])
    return None


# --------------------------------------------------------------------------- cells


@dataclass
class Decomposition:
    """Result of `decompose`: boustrophedon cells and their adjacency.

    Attributes
    ----------
    cells : list of shapely Polygon
        In the field frame, sorted by their lowest point across the sweeps.
    adjacency : list of (int, int)
        Pairs ``i < j`` of cells sharing a segment of a cut.
    shared : dict
        ``(i, j) -> LineString``: the shared segment (field frame).
    critical : list of dict
        `critical_points` of the region.
    cuts : list of shapely LineString
        The cut segments (field frame).
    small_discs : list of tuple of int
        For each cell, the small discs (indices into ``FreeSpace.discs``) reaching into it.
    theta : float
    area : float
        Area of the region decomposed.
    heights : ndarray, shape (len(cells),)
        Each cell's extent across the sweeps. Cells lower than one swath
        ``2 r`` occur (slivers between a disc and a wall or another disc
        meeting at a critical height); the slice planner decides what to do
        with them.
    """

    cells: list
    adjacency: list
    shared: dict
    critical: list
    cuts: list
    small_discs: list
    theta: float
    area: float
    heights: np.ndarray = dc_field(default_factory=lambda: np.zeros(0))

    def neighbours(self, i):
        """Indices of the cells adjacent to cell `i`."""
        return sorted({b for a, b in self.adjacency if a == i} | {a for a, b in self.adjacency if b == i})


def decompose(free, theta=None, min_height=0.0):
    """Boustrophedon cellular decomposition (Choset and Pignon) for sweeps along `theta`.

    Parameters
    ----------
    free : FreeSpace or shapely Polygon or MultiPolygon
        For a `FreeSpace` its ``region`` (blocking discs removed, small ones
        kept inside the cells) is decomposed.
    theta : float, optional
        Sweep direction; default ``free.theta`` (0 for a bare polygon). Another
        direction decomposes the same region, whose blocking discs were chosen
        for ``free.theta``.
    min_height : float
        Cells lower than this across the sweeps (e.g. ``2 r``, one swath) are
        merged into a neighbour wherever the union still meets every sweep
        line in one interval, thinnest first, across the longest shared
        segment; 0 (the default) keeps the plain boustrophedon cells.

    Returns
    -------
    Decomposition
        Every line along `theta` meets each cell in one interval (module notes).

    Examples
    --------
    A 10 x 10 field with a 3 x 3 square hole: below, left, right and above it.

    >>> dec = decompose(free_space([(0, 0), (10, 0), (10, 10), (0, 10)],
    ...                            holes=[[(3, 3), (6, 3), (6, 6), (3, 6)]]), theta=0.0)
    >>> [round(c.area, 9) for c in dec.cells], dec.adjacency
    ([30.0, 9.0, 12.0, 40.0], [(0, 1), (0, 2), (1, 3), (2, 3)])
    """
    region = free.region if isinstance(free, FreeSpace) else free
    if theta is None:
        theta = free.theta if isinstance(free, FreeSpace) else 0.0
    theta = float(theta)
    sw = _to_sweep(region, theta)
    tol = 1e-9 * _scale(sw)
    crit = critical_points(region, theta)
    polys = [_snap(p, _TOL * _scale(sw)) for p in _polygons(sw)]
    if not polys:
        return Decomposition([], [], {}, [], [], [], theta, 0.0)
    sw = shapely.union_all(polys) if len(polys) > 1 else polys[0]
    cuts = []
    for k, c in enumerate(crit):  # a cut through each critical point
        _progress.stage("decomposition", k, len(crit))
        cut = _cut(polys[c["polygon"]], (0.5 * (c["a"][0] + c["a"][1]), c["b"]), tol)
        if cut is None:
            logger.warning("no cut through the critical point at b = %.12g, a = %s", c["b"], c["a"])
        else:
            cuts.append(cut)
    _progress.stage("decomposition", len(crit), len(crit))
    lines = [p.boundary for p in polys] + cuts
    faces = [orient(f, 1.0) for f in polygonize(shapely.union_all(lines))]
    tiny = 1e-15 * sw.area  # rounding slivers of the noding, not cells
    faces = [f for f in faces if f.area > tiny and sw.contains(f.representative_point())]
    faces.sort(key=lambda f: (round(f.bounds[1] / tol), f.bounds[0]))
    if min_height > 0:
        faces = _merge_thin(faces, float(min_height), tol)
    adjacency, shared = _adjacency(faces, tol)
    cells = [_from_sweep(f, theta) for f in faces]
    small = _small_per_cell(free, cells)
    return Decomposition(
        cells=cells, adjacency=adjacency,
        shared={k: _from_sweep(v, theta) for k, v in shared.items()}, critical=crit,
        cuts=[_from_sweep(c, theta) for c in cuts], small_discs=small, theta=theta,
        area=float(region.area), heights=np.array([f.bounds[3] - f.bounds[1] for f in faces]))


def _height(f):
    return f.bounds[3] - f.bounds[1]


def _merge_thin(faces, min_height, tol):
    """Merge cells lower than `min_height` into neighbours while the union stays monotone (sweep frame)."""
    faces = list(faces)
    while True:
        _, shared = _adjacency(faces, tol)
        for i in sorted(range(len(faces)), key=lambda k: _height(faces[k])):
            if _height(faces[i]) >= min_height:
                return faces
            nbrs = sorted(((seg.length, b if a == i else a) for (a, b), seg in shared.items() if i in (a, b)),
                          reverse=True)
            union = None
            for _, j in nbrs:
                u = shapely.union_all([faces[i], faces[j]])
                if u.geom_type == "Polygon" and not u.interiors and \
                        len(_extremal_runs(np.asarray(orient(u, 1.0).exterior.coords)[:-1], tol)) == 2:
                    union = orient(u, 1.0)
                    break
            if union is not None:
                faces = [f for k, f in enumerate(faces) if k not in (i, j)] + [union]
                faces.sort(key=lambda f: (round(f.bounds[1] / tol), f.bounds[0]))
                break
        else:
            return faces


def _adjacency(faces, tol):
    tree = shapely.STRtree(faces)
    adjacency, shared = [], {}
    for i, f in enumerate(faces):
        for j in tree.query(f):
            j = int(j)
            if j <= i:
                continue
            common = f.intersection(faces[j])
            segs = [g for g in getattr(common, "geoms", [common]) if g.geom_type in
                    ("LineString", "MultiLineString")]
            length = sum(g.length for g in segs)
            if length > tol:
                adjacency.append((i, j))
                shared[(i, j)] = linemerge(segs) if len(segs) > 1 else segs[0]
    return sorted(adjacency), dict(sorted(shared.items()))


def _small_per_cell(free, cells):
    if not isinstance(free, FreeSpace) or not free.small:
        return [() for _ in cells]
    return [tuple(i for i in free.small if free.disc_polygons[i].intersection(c).area > 0)
            for c in cells]


def sweep_intervals(geom, theta, offsets):
    """How many intervals each sweep line meets in `geom`.

    Parameters
    ----------
    geom : shapely geometry
        In the field frame.
    theta : float
    offsets : array_like, shape (k,)
        Heights ``b`` of the lines across the sweeps (``b = n(theta) . p``).

    Returns
    -------
    ndarray of int, shape (k,)
        Connected pieces of positive length of each line inside `geom`.
    """
    sw = _to_sweep(geom, theta)
    x0, _, x1, _ = sw.bounds
    counts = []
    for b in np.asarray(offsets, dtype=float):
        hit = sw.intersection(LineString([(x0 - 1.0, b), (x1 + 1.0, b)]))
        parts = [g for g in getattr(hit, "geoms", [hit]) if g.geom_type == "LineString" and g.length > 0]
        if len(parts) > 1:  # pieces meeting at a vertex are one interval
            merged = linemerge(MultiLineString(parts))
            parts = list(getattr(merged, "geoms", [merged]))
        counts.append(len(parts))
    return np.array(counts, dtype=int)


def is_monotone(polygon, theta):
    """Whether every line along `theta` meets `polygon` in at most one interval.

    Parameters
    ----------
    polygon : shapely Polygon
        In the field frame; one with holes (or a MultiPolygon) is not monotone.
    theta : float
        Sweep direction.

    Returns
    -------
    bool

    Notes
    -----
    Exact: a simple polygon without holes is monotone across the sweeps iff its
    boundary has one local minimum and one local maximum (flat runs counted once).
    """
    if polygon.geom_type != "Polygon" or len(polygon.interiors):
        return False
    sw = orient(_to_sweep(polygon, theta), 1.0)
    ring = np.asarray(sw.exterior.coords)[:-1]
    return len(_extremal_runs(ring, _TOL * _scale(sw))) == 2


# --------------------------------------------------------------------------- directions


def polygon_width(geom, theta):
    """Width of `geom` across sweep lines of direction `theta`.

    Parameters
    ----------
    geom : shapely geometry
    theta : float or array_like, shape (k,)

    Returns
    -------
    float or ndarray, shape (k,)
        ``max n . p - min n . p`` over the vertices, ``n = (-sin theta, cos theta)``.
    """
    v = np.asarray(geom.convex_hull.exterior.coords)
    th = np.asarray(theta, dtype=float)
    proj = -np.sin(th)[..., None] * v[:, 0] + np.cos(th)[..., None] * v[:, 1]
    out = proj.max(axis=-1) - proj.min(axis=-1)
    return float(out) if out.ndim == 0 else out


def _msa_candidates(geom):
    """Directions of the convex hull's edges in [0, pi), sorted by the width across them."""
    v = np.asarray(geom.convex_hull.exterior.coords)
    e = np.diff(v, axis=0)
    cand = np.unique(np.round(np.mod(np.arctan2(e[:, 1], e[:, 0]), np.pi), 14) % np.pi)
    widths = polygon_width(geom, cand)
    idx = np.lexsort((cand, np.round(widths / max(widths.max(), 1e-300), 12)))
    return cand[idx], widths[idx]


def sweep_cost(cell, radius, theta, turn_length=None):
    """Sweeps of one cell along `theta`: count, total length and cost.

    Parameters
    ----------
    cell : shapely Polygon
    radius : float
        Sweeps at ``b_min + r + 2 r k`` while ``<= b_max - r`` (`sweeps.make_slices`);
        one sweep at mid-height in a cell narrower than ``2 r``.
    theta : float
    turn_length : float, optional
        Length charged per turn; default ``pi r`` (a half circle between
        sweeps ``2 r`` apart).

    Returns
    -------
    dict
        ``n_sweeps``, ``length`` (sum of the sweep lines inside the cell),
        ``turns`` (``n_sweeps - 1``), ``cost`` (``length + turns * turn_length``).
    """
    r = float(radius)
    turn = math.pi * r if turn_length is None else float(turn_length)
    sw = _to_sweep(cell, theta)
    x0, b_min, x1, b_max = sw.bounds
    if b_max - b_min < 2 * r:
        offsets = np.array([0.5 * (b_min + b_max)])
    else:
        n = int(math.floor((b_max - b_min - 2 * r) / (2 * r) + 1e-9)) + 1
        offsets = b_min + r + 2 * r * np.arange(n)
    length = sum(sw.intersection(LineString([(x0 - 1, b), (x1 + 1, b)])).length for b in offsets)
    n = len(offsets)
    return {"n_sweeps": n, "length": float(length), "turns": n - 1,
            "cost": float(length + (n - 1) * turn)}


@dataclass
class CellDirection:
    """Result of `cell_direction`.

    Attributes
    ----------
    theta : float
        The chosen sweep direction.
    source : str
        ``'msa'`` or ``'global'``.
    theta_msa, theta_global : float
    msa, global_ : dict
        `sweep_cost` of each direction.
    msa_monotone : bool
        Whether the cell is monotone across the MSA direction (if not, the
        best monotone hull-edge direction stands in for it, or the global one).
    """

    theta: float
    source: str
    theta_msa: float
    theta_global: float
    msa: dict
    global_: dict
    msa_monotone: bool


def cell_direction(cell, radius, theta_global, turn_length=None):
    """The cell's MSA direction or the global one, whichever costs less to sweep.

    Parameters
    ----------
    cell : shapely Polygon
    radius : float
    theta_global : float
        The decomposition's direction (the cell is monotone across it).
    turn_length : float, optional
        See `sweep_cost`.

    Returns
    -------
    CellDirection
        The MSA direction minimises the cell's width (small discs add a
        constant ``2 rho`` each and do not move it); only directions across
        which the cell is monotone are admissible. Ties go to the global direction.
    """
    cand, _ = _msa_candidates(cell)
    first = next((t for t in cand if is_monotone(cell, t)), None)  # narrowest admissible
    theta_msa = float(theta_global) if first is None else float(first)
    cost_g = sweep_cost(cell, radius, theta_global, turn_length)
    cost_m = sweep_cost(cell, radius, theta_msa, turn_length)
    use_msa = cost_m["cost"] < cost_g["cost"] * (1 - 1e-12)
    return CellDirection(theta=theta_msa if use_msa else float(theta_global),
                         source="msa" if use_msa else "global", theta_msa=theta_msa,
                         theta_global=float(theta_global), msa=cost_m, global_=cost_g,
                         msa_monotone=first is not None and bool(np.isclose(first, cand[0])))


def sweep_direction(free, candidates=None, rtol=1e-9):
    """The global sweep direction by Huang's criterion over the cells (MSA).

    Parameters
    ----------
    free : FreeSpace or shapely Polygon or MultiPolygon
    candidates : array_like, shape (k,), optional
        Directions to try; default the directions of the field's edges (exterior
        and holes; circles have a constant width and add none).
    rtol : float
        Costs within this relative tolerance of the minimum tie; the smallest
        angle among ties wins.

    Returns
    -------
    theta : float
    table : ndarray, shape (k, 3)
        Rows ``(theta, S, n_cells)``, ``S`` the sum over the cells of their
        altitudes across the sweeps (Huang's sum of altitudes: the turns of a
        boustrophedon path grow with it), ascending in ``theta``.

    Notes
    -----
    Each candidate needs one decomposition. For a convex field without
    blocking discs this is `field.msa_direction` (one cell, its width).
    """
    if candidates is None:
        field = free.field if isinstance(free, FreeSpace) else free
        angles = []
        for poly in _polygons(field):
            for ring in _rings(poly):
                e = np.roll(ring, -1, axis=0) - ring
                angles.extend(np.mod(np.arctan2(e[:, 1], e[:, 0]), np.pi))
        angles = np.sort(np.where(np.isclose(angles, np.pi, rtol=0, atol=1e-12), 0.0, angles))
        candidates = angles[np.concatenate([[True], np.diff(angles) > 1e-12])]
    rows = []
    for th in np.sort(np.asarray(candidates, dtype=float)):
        dec = decompose(free, float(th))
        rows.append((float(th), float(sum(polygon_width(c, th) for c in dec.cells)), len(dec.cells)))
    table = np.array(rows)
    best = table[:, 1].min()
    tie = table[:, 1] <= best + rtol * max(abs(best), 1.0)
    return float(table[tie, 0][0]), table


# --------------------------------------------------------------------------- coverable area


@dataclass
class Coverable:
    """Result of `coverable_area`.

    Attributes
    ----------
    region : shapely geometry
        The part of the free space the footprint covers from the start.
    area, free_area : float
    fraction : float
        ``area / free_area``.
    pockets : list of (shapely Polygon, float)
        Walled-off pockets: the other components of the eroded free space,
        each dilated back by ``r`` (within the free space), with its area.
    pocket_area : float
    unreachable : shapely geometry
        Free space no footprint position covers at all (corners, slits).
    unreachable_area : float
    start_distance : float
        Distance from the start to the footprint positions it was snapped to
        (0 when the start itself is one).
    """

    region: object
    area: float
    free_area: float
    fraction: float
    pockets: list
    pocket_area: float
    unreachable: object
    unreachable_area: float
    start_distance: float


def coverable_area(free, radius, start, clearance=None, quad_segs=QUAD_SEGS, min_area=1e-12):
    """The free space the footprint reaches from the start, and the pockets it cannot.

    Parameters
    ----------
    free : FreeSpace or shapely geometry
        For a `FreeSpace`, its ``polygon`` (every disc removed).
    radius : float
        Footprint radius ``r``.
    start : (float, float) or None
        Where the robot starts; snapped to the nearest footprint position.
        None: in the largest region of footprint positions.
    clearance : float, optional
        How far the footprint's centre must stay from obstacles and the field
        boundary: the free space is eroded by it. Default `radius` (the footprint
        fits); ``0`` is the slice planner's model (the centre keeps out of the
        discs, the footprint may overhang them).
    quad_segs : int
        Resolution of the buffers.
    min_area : float
        Pieces smaller than ``min_area * free_area`` are dropped.

    Returns
    -------
    Coverable
    """
    poly = free.polygon if isinstance(free, FreeSpace) else free
    r = float(radius)
    c = r if clearance is None else float(clearance)
    if not (math.isfinite(r) and r > 0) or not (math.isfinite(c) and c >= 0):
        raise ValueError(f"`radius` must be positive and `clearance` >= 0, got {radius!r}, {clearance!r}.")
    eroded = _polygons(poly.buffer(-c, quad_segs=quad_segs)) if c > 0 else _polygons(poly)
    if not eroded:
        raise ValueError(f"`radius`: no footprint position exists (the free space is narrower than 2 x {c}).")
    if start is None:
        k = max(range(len(eroded)), key=lambda i: eroded[i].area)
        pt = eroded[k].representative_point()
    else:
        pt = Point(float(start[0]), float(start[1]))
        k = min(range(len(eroded)), key=lambda i: eroded[i].distance(pt))
    tiny = min_area * poly.area

    def grow(g):
        return g.buffer(r, quad_segs=quad_segs).intersection(poly)

    region = grow(eroded[k])
    pockets = [(p, p.area) for p in (grow(g) for i, g in enumerate(eroded) if i != k) if p.area > tiny]
    reached = shapely.union_all([region] + [p for p, _ in pockets])
    rest = poly.difference(reached)
    rest = shapely.MultiPolygon([g for g in _polygons(rest) if g.area > tiny]) if not rest.is_empty else rest
    return Coverable(region=region, area=float(region.area), free_area=float(poly.area),
                     fraction=float(region.area / poly.area), pockets=pockets,
                     pocket_area=float(sum(a for _, a in pockets)), unreachable=rest,
                     unreachable_area=float(rest.area), start_distance=float(eroded[k].distance(pt)))
