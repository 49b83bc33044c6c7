"""The field to cover, its circular obstacles, and the MSA sweep direction.

A `Field` is a simple polygon, convex or not, with optional polygonal holes
(``Field(vertices, holes=[...])``). A convex field without holes is swept
directly (`~pontryagin_cov.coverage.sweeps.make_slices`); any other is
decomposed into cells first (`~pontryagin_cov.coverage.cells`). Obstacles are `~pontryagin_cov.ocp.problem.Circle`
keep-out discs lying inside it; they come from a list, a JSON file
(``[{"x": .., "y": .., "r": ..}, ...]``) or a seeded random draw with the
distribution of the original experiment.

Sweep-direction convention
--------------------------
Throughout the package ``theta`` is the direction of the **sweep lines**, i.e.
the direction in which the robot travels along a slice, measured from the
field's x axis, in ``[0, pi)``. The sweeps advance across the field along the
normal ``n(theta) = (-sin theta, cos theta)``; the number of sweeps (and of
turns) is proportional to the width of the field measured along that normal,

.. math::

    d(\\theta) = \\max_v n(\\theta) \\cdot v - \\min_v n(\\theta) \\cdot v .

The MSA criterion (report eq. 17, after Huang) picks

.. math::

    \\theta^* = \\arg\\min S(\\theta), \\qquad
    S(\\theta) = d_B(\\theta) + \\sum_i d_{H_i}(\\theta),

where ``B`` is the boundary and ``H_i`` are the obstacles. A circle of radius
``rho`` has the constant width ``2 rho``, so circular obstacles shift ``S`` but
not ``theta*``; the formula keeps them anyway.

Notes
-----
Between two consecutive edge-parallel directions the width of a polygon is
``(v_i - v_j) . n(theta)`` for a fixed antipodal pair of vertices: a positive
sinusoid on an interval shorter than ``pi``, hence concave. A sum of concave
functions is concave, so the minimum of ``S`` over ``[0, pi)`` is attained at
one of the breakpoints, which are the directions parallel to an edge. The
minimisation over those finitely many candidates is therefore exact.
"""

import json
import logging
import math
import os

import numpy as np
from scipy.optimize import OptimizeResult

from .._checks import integer, real, reals
from ..ocp.problem import Circle
from .polygons import _rings_of, check_polygon, ring_array, ring_crossings

__all__ = [
    "Field",
    "MSAResult",
    "width",
    "msa_cost",
    "msa_direction",
    "as_obstacles",
    "load_obstacles",
    "random_obstacles",
    "check_obstacles",
    "field_and_radius",
]

logger = logging.getLogger(__name__)

_REL_TOL = 1e-9

#: Largest refused ring searched for crossing edges (the search is quadratic).
_MAX_CROSSING_SEARCH = 2000

#: Most obstacles `random_obstacles` draws (each draw is checked against the field).
MAX_RANDOM_OBSTACLES = 100_000


def _as_vertices(name, vertices):
    return np.array(reals(name, vertices, shape=(-1, 2)))


def _refuse(name, ring, message):
    """The error for a ring that is no convex polygon: its crossing edges if it has any
    (`ring_crossings`, a bow tie), else `message`. Only refused rings pay for the search."""
    hits = ring_crossings(ring) if 4 <= len(ring) <= _MAX_CROSSING_SEARCH else []
    if not hits:
        return ValueError(message)
    n = len(ring)
    a, b, pt = hits[0]
    fmt = lambda p: f"({float(p[0]):.12g}, {float(p[1]):.12g})"  # noqa: E731
    return ValueError(
        f"`{name}` is self-intersecting: edge {a} ({fmt(ring[a])} -> {fmt(ring[(a + 1) % n])}) "
        f"and edge {b} ({fmt(ring[b])} -> {fmt(ring[(b + 1) % n])}) meet at {fmt(pt)}"
        + (f" (and {len(hits) - 1} more crossings)." if len(hits) > 1 else "."))


class Field:
    """A polygonal field: a simple polygon, convex or not, with optional polygonal holes.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        The corners of the exterior as ``(x, y)`` pairs, in either orientation;
        ``n >= 3``. Repeated closing vertices and collinear vertices are removed.
    holes : sequence of array_like, shape (m, 2), optional
        Polygonal holes (ponds, buildings): simple rings inside the exterior,
        not overlapping each other.

    Attributes
    ----------
    vertices : ndarray, shape (n, 2)
        The exterior's corners, counter-clockwise, without collinear points.
    holes : tuple of ndarray, shape (m, 2)
        The holes' corners, clockwise.
    convex : bool
        A convex exterior and no holes: the field is swept without a cellular
        decomposition.
    area : float
        The exterior's area minus the holes'.
    bounds : (float, float, float, float)
        ``(xmin, ymin, xmax, ymax)``.

    Raises
    ------
    ValueError
        Naming `vertices` (or ``holes[i]``): fewer than three distinct corners,
        zero area, a self-intersecting ring (the crossing edges named), a hole
        outside the exterior or overlapping another.

    Examples
    --------
    >>> Field.rectangle(10, 10).area
    100.0
    >>> Field([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]).convex   # an L
    False
    """

    def __init__(self, vertices, holes=()):
        v = _as_vertices("vertices", vertices)
        # Drop consecutive duplicates, including a repeated closing vertex.
        keep = np.ones(len(v), dtype=bool)
        scale = max(float(np.ptp(v, axis=0).max()) if len(v) else 0.0, 1.0)
        for i in range(len(v)):
            if np.allclose(v[i], v[i - 1], rtol=0, atol=_REL_TOL * scale) and i != 0:
                keep[i] = False
        v = v[keep]
        if len(v) > 1 and np.allclose(v[0], v[-1], rtol=0, atol=_REL_TOL * scale):
            v = v[:-1]
        if len(v) < 3:
            raise ValueError(f"`vertices` must have at least 3 distinct corners, got {len(v)}.")
        ring = v
        area2 = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
        if abs(area2) <= _REL_TOL * scale**2:
            if np.linalg.matrix_rank(v - v[0], tol=_REL_TOL * scale) < 2:
                raise ValueError("`vertices` span no area (all corners collinear).")
            raise _refuse("vertices", ring, "`vertices` span no area.")
        if area2 < 0:
            v = v[::-1].copy()
        # Remove collinear corners.
        while True:
            e_in = v - np.roll(v, 1, axis=0)
            e_out = np.roll(v, -1, axis=0) - v
            cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
            flat = np.abs(cross) <= _REL_TOL * scale**2
            if not flat.any() or len(v) <= 3:
                break
            v = v[~flat]
        ang = np.arctan2(e_out[:, 1], e_out[:, 0]) - np.arctan2(e_in[:, 1], e_in[:, 0])
        turning = float(np.sum(np.mod(ang + np.pi, 2 * np.pi) - np.pi))
        convex = not np.any(cross < -_REL_TOL * scale**2) and abs(turning - 2 * np.pi) <= 1e-6
        if not isinstance(holes, (list, tuple)):
            raise TypeError(f"`holes` must be a list of rings, got {type(holes).__name__}.")
        # Holes pass the exterior's type checks (strings and bools refused, magnitudes
        # capped: `reals`) before `ring_array` (found: string holes were converted).
        hole_rings = [ring_array(f"holes[{i}]", reals(f"holes[{i}]", h))
                      for i, h in enumerate(holes)]
        if not convex or hole_rings:
            # A general field: a simple exterior (else the crossing edges are named),
            # simple holes inside it, not overlapping.
            if not convex:
                err = _refuse("vertices", ring, "")
                if str(err):
                    raise err
            check_polygon(v, hole_rings, "vertices", [f"holes[{i}]" for i in range(len(hole_rings))])
        hole_rings = [h if _area2(h) < 0 else h[::-1].copy() for h in hole_rings]
        for h in hole_rings:
            h.setflags(write=False)
        v.setflags(write=False)
        self.vertices = v
        self.holes = tuple(hole_rings)
        self.convex = bool(convex and not hole_rings)
        self.area = abs(area2) / 2.0 - sum(abs(_area2(h)) / 2.0 for h in hole_rings)
        self.bounds = (
            float(v[:, 0].min()), float(v[:, 1].min()), float(v[:, 0].max()), float(v[:, 1].max())
        )

    @classmethod
    def rectangle(cls, width, height, origin=(0.0, 0.0)):
        """The axis-aligned rectangle ``[x0, x0 + width] x [y0, y0 + height]``.

        Raises
        ------
        ValueError
            Naming `width` or `height` when not positive and finite.
        """
        w = real("width", width, low=0.0, low_open=True)
        h = real("height", height, low=0.0, low_open=True)
        x0, y0 = reals("origin", origin, shape=(2,))
        return cls([(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)])

    @classmethod
    def from_json(cls, path):
        """Read a field from a JSON file: ``{"vertices": [[x, y], ...], "holes": [...]}``,
        a bare list of vertices, or GeoJSON Polygon geometry (exterior ring and
        holes; also a Feature or a FeatureCollection of one Polygon)."""
        data = _read_json(path)
        if isinstance(data, dict) and "vertices" not in data and "type" not in data \
                and "coordinates" not in data:
            raise ValueError(f"`path` {path!r}: a field object needs a 'vertices' key.")
        rings, _ = _rings_of(data)  # validated by Field itself, its messages naming the ring
        return cls(rings[0], holes=[list(h) for h in rings[1:]])

    def to_dict(self):
        out = {"vertices": self.vertices.tolist()}
        if self.holes:
            out["holes"] = [h.tolist() for h in self.holes]
        return out

    @property
    def edges(self):
        """Edge vectors ``v[i+1] - v[i]``, shape (n, 2)."""
        return np.roll(self.vertices, -1, axis=0) - self.vertices

    def polygon(self):
        """The field as a `shapely.geometry.Polygon`."""
        from shapely.geometry import Polygon

        return Polygon(self.vertices, [np.asarray(h) for h in self.holes])

    def width(self, theta):
        """Width across sweep lines of direction `theta` (see the module notes)."""
        return width(self.vertices, theta)

    def signed_distance(self, x, y):
        """Distance from the points to the boundary: positive inside, negative outside."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if not self.convex:
            import shapely

            poly = self.polygon()
            xx, yy = np.broadcast_arrays(x, y)
            d = shapely.distance(poly.boundary, shapely.points(xx, yy))
            inside = shapely.contains_xy(poly, xx, yy)
            out = np.where(inside, d, -d)
            return float(out) if out.ndim == 0 else out
        v = self.vertices
        e = self.edges
        L = np.hypot(e[:, 0], e[:, 1])
        # Inward normal of a counter-clockwise polygon: rotate the edge by +90 degrees.
        nx, ny = -e[:, 1] / L, e[:, 0] / L
        d = (x[..., None] - v[:, 0]) * nx + (y[..., None] - v[:, 1]) * ny
        return d.min(axis=-1)

    def __repr__(self):
        holes = f", holes={[h.tolist() for h in self.holes]}" if self.holes else ""
        return f"Field(vertices={self.vertices.tolist()}{holes})"


def _area2(v):
    """Twice the signed area of a ring (positive counter-clockwise)."""
    return float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))


def width(vertices, theta):
    """Width of a point set across sweep lines of direction `theta`.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
    theta : float or array_like, shape (k,)
        Sweep-line direction(s) in radians.

    Returns
    -------
    float or ndarray, shape (k,)
        ``max n.v - min n.v`` with ``n = (-sin theta, cos theta)``.
    """
    v = np.asarray(vertices, dtype=float)
    th = np.asarray(theta, dtype=float)
    proj = -np.sin(th)[..., None] * v[:, 0] + np.cos(th)[..., None] * v[:, 1]
    out = proj.max(axis=-1) - proj.min(axis=-1)
    return float(out) if out.ndim == 0 else out


def msa_cost(field, obstacles, theta):
    """The MSA cost ``S(theta) = d_B(theta) + sum_i d_Hi(theta)`` (report eq. 17).

    Parameters
    ----------
    field : Field
    obstacles : sequence of Circle
        Each contributes its constant width ``2 r``.
    theta : float or array_like
        Sweep-line direction(s) in radians.
    """
    holes = sum(2.0 * ob.r for ob in obstacles)
    return field.width(theta) + holes


class MSAResult(OptimizeResult):
    """Result of `msa_direction`.

    Attributes
    ----------
    theta : float
        The chosen sweep-line direction in radians, in ``[0, pi)``; among tied
        minima the smallest angle.
    theta_deg : float
    S : float
        ``S(theta)``.
    ties : ndarray, shape (k,)
        Every direction (radians, ascending) whose cost is within the
        tolerance of the minimum, ``theta`` included.
    candidates : ndarray, shape (c,)
        The edge-parallel directions examined.
    candidate_costs : ndarray, shape (c,)
    normal : ndarray, shape (2,)
        ``(-sin theta, cos theta)``: the direction in which the sweeps advance.
    """


def msa_direction(field, obstacles=(), rtol=1e-9):
    """Sweep-line direction minimising the sum of altitudes (MSA, report eq. 17).

    Parameters
    ----------
    field : Field
    obstacles : sequence of Circle, optional
    rtol : float, optional
        Relative tolerance under which two candidate costs count as a tie.

    Returns
    -------
    MSAResult

    Notes
    -----
    Exact: the minimum of ``S`` lies at an edge-parallel direction (module
    notes), so only those are evaluated. The square has the tie 0 and 90 degrees.

    Examples
    --------
    >>> res = msa_direction(Field.rectangle(10, 10))
    >>> [round(float(np.degrees(t)), 6) for t in res.ties]
    [0.0, 90.0]
    """
    if not isinstance(field, Field):
        raise TypeError(f"`field` must be a Field, got {type(field).__name__}.")
    obstacles = as_obstacles(obstacles)
    e = field.edges
    cand = np.mod(np.arctan2(e[:, 1], e[:, 0]), np.pi)
    # Angles within rounding of pi are the same direction as 0.
    cand[np.isclose(cand, np.pi, rtol=0, atol=1e-12)] = 0.0
    cand = np.sort(cand)
    # Parallel edges give the same direction up to rounding: keep one of each.
    cand = cand[np.concatenate([[True], np.diff(cand) > 1e-12])]
    costs = msa_cost(field, obstacles, cand)
    cmin = float(costs.min())
    tie = costs <= cmin + rtol * max(abs(cmin), 1.0)
    ties = cand[tie]
    theta = float(ties[0])
    logger.debug("MSA: theta* = %.6g deg, S = %.6g, ties %s", np.degrees(theta), cmin, np.degrees(ties))
    return MSAResult(
        theta=theta,
        theta_deg=float(np.degrees(theta)),
        S=float(msa_cost(field, obstacles, theta)),
        ties=ties,
        candidates=cand,
        candidate_costs=costs,
        normal=np.array([-math.sin(theta), math.cos(theta)]),
    )


def _circle(name, item):
    if isinstance(item, Circle):
        return item
    try:
        if isinstance(item, dict):
            missing = {"x", "y", "r"} - set(item)
            if missing:
                raise ValueError(f"`{name}` lacks the key(s) {sorted(missing)}.")
            return Circle(item["x"], item["y"], item["r"], velocity=_velocity(name, item))
        x, y, r = item
        return Circle(x, y, r)
    except ValueError as exc:
        msg = str(exc)
        if not msg.startswith(f"`{name}"):
            msg = f"`{name}`: {msg}"
        raise ValueError(msg) from None
    except TypeError as exc:
        if str(exc).startswith(f"`{name}"):
            raise
        if str(exc).startswith("`Circle."):  # a circle of strings: say which entry
            raise TypeError(f"`{name}`: {exc}") from None
        raise ValueError(
            f"`{name}` must be a Circle, a dict with x, y, r, or an (x, y, r) triple."
        ) from None


def _velocity(name, item):
    """The ``velocity`` of an obstacle's dict, ``[vx, vy]`` (default at rest), checked by name."""
    from .._checks import reals

    v = item.get("velocity", (0.0, 0.0))
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__len__") or len(v) != 2:
        raise ValueError(f"`{name}['velocity']` must be a pair [vx, vy] of numbers, got {v!r}.")
    return tuple(float(c) for c in reals(f"{name}['velocity']", v, shape=(2,)))


def as_obstacles(obstacles, name="obstacles"):
    """Normalise obstacles to a tuple of `Circle`.

    Parameters
    ----------
    obstacles : sequence of Circle, dict or (x, y, r), or None
        A dict may carry ``"velocity": [vx, vy]``, a moving disc (`Circle`).
    name : str
        Argument name used in error messages.

    Raises
    ------
    ValueError
        Naming ``obstacles[i]`` for an entry that is not a circle with ``r > 0``.
    """
    if obstacles is None:
        return ()
    if isinstance(obstacles, (str, bytes, os.PathLike)):
        raise ValueError(f"`{name}` must be a sequence of circles; use load_obstacles(path) for a file.")
    if isinstance(obstacles, dict) or not hasattr(obstacles, "__iter__"):
        raise TypeError(f"`{name}` must be a sequence of circles, got "
                        f"{type(obstacles).__name__} {obstacles!r:.60}.")
    return tuple(_circle(f"{name}[{i}]", ob) for i, ob in enumerate(obstacles))


def field_and_radius(field, radius):
    """Validate a planner's ``field`` (a `Field`) and coverage ``radius`` (> 0).

    Returns the radius as a float; raises TypeError/ValueError naming the argument.

    Parameters
    ----------
    field : Field
    radius : float
        Coverage radius, positive and finite.
    """
    if not isinstance(field, Field):
        raise TypeError(f"`field` must be a Field, got {type(field).__name__}.")
    return real("radius", radius, low=0.0, low_open=True)


def _read_json(path):
    """The parsed JSON of a file; a ValueError naming the file and the line for bad JSON."""
    with open(path, encoding="utf-8") as fh:
        try:
            return json.load(fh)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{os.fspath(path)!r} is not valid JSON: {exc}") from None
        except UnicodeDecodeError as exc:
            raise ValueError(f"{os.fspath(path)!r} is not UTF-8 text: {exc.reason}") from None


def load_obstacles(path):
    """Read circular obstacles from a JSON file ``[{"x": .., "y": .., "r": ..}, ...]``.

    A top-level object with an ``"obstacles"`` key is accepted as well. An
    entry with ``"velocity": [vx, vy]`` is a moving disc, its centre
    ``(x + vx t, y + vy t)`` at the plan's time ``t`` (`Circle`). So is a
    GeoJSON FeatureCollection of Point features, each the centre of a disc
    with the properties ``"r"`` (its radius) and, for a moving disc,
    ``"velocity"``::

        {"type": "FeatureCollection", "features": [
          {"type": "Feature", "geometry": {"type": "Point", "coordinates": [3, 4]},
           "properties": {"r": 0.3, "velocity": [0.05, 0]}}]}

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    tuple of Circle
    """
    data = _read_json(path)
    if isinstance(data, dict) and data.get("type") == "FeatureCollection":
        return _geojson_obstacles(data)
    if isinstance(data, dict):
        data = data.get("obstacles")
    if not isinstance(data, list):
        raise ValueError(f"`path` {os.fspath(path)!r} must hold a JSON list of {{x, y, r}} objects.")
    return as_obstacles(data)


def _geojson_obstacles(data):
    """The discs of a GeoJSON FeatureCollection of Point features (`load_obstacles`)."""
    feats = data.get("features")
    if not isinstance(feats, list):
        raise ValueError("`obstacles['features']` must be a list of Point features.")
    out = []
    for i, feat in enumerate(feats):
        name = f"obstacles['features'][{i}]"
        geom = feat.get("geometry") if isinstance(feat, dict) else None
        coords = geom.get("coordinates") if isinstance(geom, dict) else None
        if not (isinstance(geom, dict) and geom.get("type") == "Point"
                and isinstance(coords, list) and len(coords) in (2, 3)):
            raise ValueError(f"`{name}` must be a Feature with Point geometry (a disc's "
                             "centre [x, y]).")
        props = feat.get("properties") or {}
        if not isinstance(props, dict) or "r" not in props:
            raise ValueError(f"`{name}['properties']` must hold 'r', the disc's radius.")
        item = {"x": coords[0], "y": coords[1], "r": props["r"]}
        if "velocity" in props:
            item["velocity"] = props["velocity"]
        out.append(_circle(f"{name}['properties']", item))
    return tuple(out)


def random_obstacles(field, n, seed=None, *, margin=0.1, rad_scale=0.06, radius=None,
                     max_tries=1000):
    """Circular obstacles drawn at random inside a field, by default as in the original experiment.

    Parameters
    ----------
    field : Field
        The field (the original experiment's is ``Field.rectangle(10, 10)``).
    n : int
        Number of obstacles, ``>= 0``.
    seed : int or numpy.random.Generator, optional
    margin : float, optional
        Centres are uniform in the field's bounding box shrunk by this fraction
        of its extent on each side: ``[1, 9]^2`` for the 10 x 10 square. Draws
        whose disc leaves the field are redrawn.
    rad_scale : float, optional
        Squared radius ``rad_scale * U(0, 1)``, i.e. ``r = sqrt(rad_scale U)``
        (the original code's ``rad`` is the squared radius): ``r <= 0.245``.
    radius : float, optional
        A fixed radius for every obstacle instead (the obstacle-size study).
    max_tries : int, optional
        Draws per obstacle before giving up with a ValueError.

    Returns
    -------
    tuple of Circle
    """
    n = integer("n", n, low=0, high=MAX_RANDOM_OBSTACLES)
    margin = real("margin", margin, low=0.0, high=0.5, high_open=True)
    if radius is None:
        rad_scale = real("rad_scale", rad_scale, low=0.0, low_open=True)
    else:
        radius = real("radius", radius, low=0.0, low_open=True)
    max_tries = integer("max_tries", max_tries, low=1)
    if seed is not None and not isinstance(seed, np.random.Generator):
        seed = integer("seed", seed, low=0)
    if not isinstance(field, Field):
        raise TypeError(f"`field` must be a Field, got {type(field).__name__}.")
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = field.bounds
    dx, dy = xmax - xmin, ymax - ymin
    lo = np.array([xmin + margin * dx, ymin + margin * dy])
    hi = np.array([xmax - margin * dx, ymax - margin * dy])
    out = []
    for i in range(int(n)):
        for _ in range(max_tries):
            x, y = rng.uniform(lo, hi)
            r = float(radius) if radius is not None else math.sqrt(rad_scale * rng.uniform())
            if r > 0 and field.signed_distance(x, y) >= r:
                out.append(Circle(float(x), float(y), r))
                break
        else:
            raise ValueError(
                f"`n`: could not place obstacle {i} inside the field in {max_tries} draws."
            )
    return tuple(out)


def check_obstacles(field, obstacles, tol=1e-9):
    """Validate obstacles against a field.

    Parameters
    ----------
    field : Field
    obstacles : sequence of Circle or of (x, y, r)
    tol : float
        Slack allowed at the field boundary.

    Raises
    ------
    ValueError
        Naming ``obstacles[i]`` when a disc at rest is not entirely inside the
        field (touching the boundary is allowed, as in the report's
        assumption). A moving disc may start anywhere (it may cross the field
        from outside it): it is not checked against the field.
    """
    obstacles = as_obstacles(obstacles)
    for i, ob in enumerate(obstacles):
        if ob.moving:
            continue
        d = float(field.signed_distance(ob.x, ob.y))
        if d < 0:
            raise ValueError(
                f"`obstacles[{i}]` centre ({ob.x}, {ob.y}) lies outside the field."
            )
        if d < ob.r - tol * max(1.0, ob.r):
            raise ValueError(
                f"`obstacles[{i}]` (centre ({ob.x}, {ob.y}), r = {ob.r}) reaches outside "
                f"the field: its centre is {d:.6g} from the boundary."
            )
    return obstacles
