"""Field polygons: input (JSON, GeoJSON), validation, and simple-polygon checks.

A field is given as an exterior ring and polygonal holes. `parse_polygon`
reads JSON text or parsed values (a bare list of vertices, ``{"vertices",
"holes"}``, or GeoJSON Polygon geometry, a Feature or a FeatureCollection
holding one Polygon); `ring_crossings` and `check_polygon` refuse
self-intersecting rings, naming the crossing edges.
"""

import json
import os

import numpy as np
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient
from shapely.validation import explain_validity  # `shapely.validation` is not loaded by `import shapely`

__all__ = ["ring_array", "exterior_array", "ring_crossings", "check_polygon", "parse_polygon",
           "load_polygon", "to_geojson", "cross"]

_TOL = 1e-12

# --------------------------------------------------------------------------- inputs


def ring_array(name, ring):
    """A ring as an open (n, 2) float array without consecutive duplicates.

    Parameters
    ----------
    name : str
        The argument's name in error messages.
    ring : array_like, shape (n, 2) or (n, 3)
        Vertices (a third coordinate is dropped); closed or open.

    Returns
    -------
    ndarray, shape (m, 2)
        At least 3 distinct vertices, finite.
    """
    try:
        v = np.array(ring, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`{name}` must be a sequence of (x, y) pairs.") from exc
    if v.ndim != 2 or v.shape[1] < 2:
        raise ValueError(f"`{name}` must have shape (n, 2): (x, y) pairs, got shape {v.shape}.")
    v = v[:, :2]
    if not np.all(np.isfinite(v)):
        raise ValueError(f"`{name}` must be finite.")
    keep = np.ones(len(v), dtype=bool)
    keep[1:] = np.any(v[1:] != v[:-1], axis=1)
    v = v[keep]
    if len(v) > 1 and np.all(v[0] == v[-1]):
        v = v[:-1]
    if len(v) < 3:
        raise ValueError(f"`{name}` needs at least 3 distinct vertices, got {len(v)}.")
    return v



def exterior_array(exterior):
    """The exterior ring of a `Field`, a shapely Polygon or an (n, 2) array.

    Parameters
    ----------
    exterior : Field, shapely Polygon or array_like, shape (n, 2)

    Returns
    -------
    ndarray, shape (m, 2)
        As `ring_array` returns it.
    """
    if hasattr(exterior, "vertices"):  # a Field
        return ring_array("exterior", exterior.vertices)
    if isinstance(exterior, Polygon):
        return ring_array("exterior", exterior.exterior.coords)
    return ring_array("exterior", exterior)


# --------------------------------------------------------------------------- simple polygons


def ring_crossings(ring):
    """Pairs of non-adjacent edges of a closed ring that cross or touch.

    Parameters
    ----------
    ring : array_like, shape (n, 2)
        Open or closed; edge ``i`` runs from vertex ``i`` to vertex ``i + 1 (mod n)``.

    Returns
    -------
    list of (int, int, (float, float))
        ``(i, j, point)`` with ``i < j``: edges ``i`` and ``j`` meet at ``point``
        (for overlapping collinear edges, a point they share). Adjacent edges
        that fold back onto each other are reported too.
    """
    v = ring_array("ring", ring)
    n = len(v)
    p, q = v, np.roll(v, -1, axis=0)
    d = q - p
    scale = max(float(np.ptp(v, axis=0).max()), 1.0)
    eps = 1e-12 * scale**2

    def orient3(a, b, c):
        return cross(b - a, c - a)

    i, j = np.triu_indices(n, k=1)
    out = []
    adjacent = (j == i + 1) | ((i == 0) & (j == n - 1))
    # Adjacent edges meet at their shared vertex only, unless they fold back.
    for a, b in zip(i[adjacent], j[adjacent]):
        e0, e1 = (a, b) if b == a + 1 else (b, a)
        if abs(cross(d[e0], d[e1])) <= eps and np.dot(d[e0], d[e1]) < 0:
            out.append((int(a), int(b), tuple(map(float, v[e1]))))
    i, j = i[~adjacent], j[~adjacent]
    o1, o2 = orient3(p[i], q[i], p[j]), orient3(p[i], q[i], q[j])
    o3, o4 = orient3(p[j], q[j], p[i]), orient3(p[j], q[j], q[i])
    proper = (o1 * o2 < -eps**2) & (o3 * o4 < -eps**2)
    for a, b in zip(i[proper], j[proper]):
        t = cross(p[b] - p[a], d[b]) / cross(d[a], d[b])
        out.append((int(a), int(b), tuple(map(float, p[a] + t * d[a]))))
    maybe = ~proper & (np.minimum(np.minimum(abs(o1), abs(o2)), np.minimum(abs(o3), abs(o4))) <= eps)
    for a, b in zip(i[maybe], j[maybe]):
        hit = LineString([p[a], q[a]]).intersection(LineString([p[b], q[b]]))
        if not hit.is_empty:
            pt = hit.representative_point() if hit.geom_type != "Point" else hit
            out.append((int(a), int(b), (float(pt.x), float(pt.y))))
    return sorted(out)


def cross(u, w):
    """The z component of the cross product of 2-vectors, shape ``u.shape[:-1]``.

    Parameters
    ----------
    u, w : ndarray, shape (..., 2)
    """
    return u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0]


def _check_ring(name, v):
    hits = ring_crossings(v)
    if hits:
        n = len(v)
        desc = "; ".join(
            f"edge {a} ({_fmt(v[a])} -> {_fmt(v[(a + 1) % n])}) and edge {b} "
            f"({_fmt(v[b])} -> {_fmt(v[(b + 1) % n])}) meet at {_fmt(pt)}"
            for a, b, pt in hits[:5])
        more = f" (and {len(hits) - 5} more)" if len(hits) > 5 else ""
        raise ValueError(f"`{name}` is not a simple polygon: {desc}{more}.")
    area2 = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
    if abs(area2) <= 1e-12 * max(float(np.ptp(v, axis=0).max()), 1.0) ** 2:
        raise ValueError(f"`{name}` spans no area.")


def _fmt(p):
    return f"({float(p[0]):.12g}, {float(p[1]):.12g})"


def check_polygon(ext, holes, ext_name, hole_names):
    """Refuse a non-simple exterior or hole, a hole outside the exterior, overlapping holes.

    Parameters
    ----------
    ext : ndarray, shape (n, 2)
        The exterior ring.
    holes : sequence of ndarray, shape (m, 2)
        The hole rings.
    ext_name : str
        The exterior's name in error messages.
    hole_names : sequence of str
        Each hole's name in error messages.

    Raises
    ------
    ValueError
        Naming the ring and, for a crossing, the edges that cross.
    """
    _check_ring(ext_name, ext)
    outer = Polygon(ext)
    hp = []
    for name, h in zip(hole_names, holes):
        _check_ring(name, h)
        ph = Polygon(h)
        if not outer.contains(ph):
            raise ValueError(f"`{name}` must lie inside `{ext_name}`: part of it is outside.")
        for other, pk in hp:
            if ph.intersection(pk).area > 0:
                raise ValueError(f"`{name}` overlaps `{other}`.")
        hp.append((name, ph))
    poly = Polygon(ext, holes)
    if not poly.is_valid:
        raise ValueError(f"`{ext_name}` with its holes is not a valid polygon: "
                         f"{explain_validity(poly)}.")


# --------------------------------------------------------------------------- field input


def parse_polygon(data):
    """A field polygon from JSON or GeoJSON: ``(exterior, holes)``.

    Parameters
    ----------
    data : str, dict or list
        JSON text or its parsed value, one of: a list of ``[x, y]`` vertices;
        ``{"vertices": [...], "holes": [[...], ...]}`` (the package's field
        JSON, holes optional); a GeoJSON Polygon ``{"type": "Polygon",
        "coordinates": [exterior, hole, ...]}``; a Feature holding one; a
        FeatureCollection holding exactly one Polygon feature (a MultiPolygon
        of one part passes too). Rings may be closed or open, in either
        orientation; positions may carry a third coordinate, which is dropped.

    Returns
    -------
    exterior : ndarray, shape (n, 2)
        Counter-clockwise, open (first vertex not repeated).
    holes : list of ndarray, shape (m_i, 2)
        Clockwise, open.

    Raises
    ------
    ValueError
        Naming `data` and the part at fault: malformed JSON, another geometry
        type, a ring with too few vertices, a self-intersecting ring (the
        crossing edges' indices and coordinates), a hole outside the exterior.

    Examples
    --------
    >>> bow_tie = {"type": "Polygon", "coordinates": [[[0, 0], [1, 1], [1, 0], [0, 1], [0, 0]]]}
    >>> parse_polygon(bow_tie)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: `data['coordinates'][0]` is not a simple polygon: edge 0 ((0, 0) -> (1, 1)) and ...
    """
    if isinstance(data, (str, bytes)):
        try:
            data = json.loads(data)
        except json.JSONDecodeError as exc:
            raise ValueError(f"`data` is not valid JSON: {exc}") from None
    rings, names = _rings_of(data)
    arrays = [ring_array(nm, rg) for nm, rg in zip(names, rings)]
    check_polygon(arrays[0], arrays[1:], names[0], names[1:])
    poly = orient(Polygon(arrays[0], arrays[1:]), 1.0)
    ext = np.array(poly.exterior.coords)[:-1]
    holes = [np.array(h.coords)[:-1] for h in poly.interiors]
    return ext, holes


def _ring_list(rings, where):
    if not isinstance(rings, list) or not rings:
        raise ValueError(f"`{where}` must be a non-empty list of rings.")
    return rings, [f"{where}[{k}]" for k in range(len(rings))]


def _rings_of(data, where="data"):
    """The rings (exterior first) held by a parsed JSON value, and their names in messages."""
    if isinstance(data, list):
        if data and isinstance(data[0], (list, tuple)) and data[0] and \
                isinstance(data[0][0], (int, float)):
            return [data], [where]
        raise ValueError(f"`{where}` as a list must hold [x, y] vertices.")
    if not isinstance(data, dict):
        raise ValueError(f"`{where}` must be a JSON object or list, got {type(data).__name__}.")
    kind = data.get("type")
    if kind is None:
        if "vertices" not in data:
            raise ValueError(f"`{where}` needs a 'vertices' key or a GeoJSON 'type'.")
        holes = data.get("holes", [])
        if not isinstance(holes, list):
            raise ValueError(f"`{where}['holes']` must be a list of rings.")
        return [data["vertices"], *holes], [f"{where}['vertices']"] + [
            f"{where}['holes'][{k}]" for k in range(len(holes))]
    if kind == "Polygon":
        return _ring_list(data.get("coordinates"), f"{where}['coordinates']")
    if kind == "MultiPolygon":
        parts = data.get("coordinates")
        if not isinstance(parts, list) or len(parts) != 1:
            n = len(parts) if isinstance(parts, list) else "no"
            raise ValueError(f"`{where}` is a MultiPolygon of {n} parts; a field is one polygon "
                             "(plan each part as its own field).")
        return _ring_list(parts[0], f"{where}['coordinates'][0]")
    if kind == "Feature":
        if not isinstance(data.get("geometry"), dict):
            raise ValueError(f"`{where}['geometry']` must be a GeoJSON geometry object.")
        return _rings_of(data["geometry"], f"{where}['geometry']")
    if kind == "FeatureCollection":
        feats = data.get("features")
        if not isinstance(feats, list) or len(feats) != 1:
            n = len(feats) if isinstance(feats, list) else "no"
            raise ValueError(f"`{where}['features']` must hold exactly one Polygon feature, "
                             f"got {n}.")
        return _rings_of(feats[0], f"{where}['features'][0]")
    raise ValueError(f"`{where}` has GeoJSON type {kind!r}; only Polygon (or a Feature or "
                     "FeatureCollection of one Polygon) is a field.")


def load_polygon(path):
    """`parse_polygon` of a JSON or GeoJSON file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    exterior : ndarray, shape (n, 2)
    holes : list of ndarray, shape (m_i, 2)
    """
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    try:
        return parse_polygon(text)
    except ValueError as exc:
        raise ValueError(f"`path` {os.fspath(path)!r}: {exc}") from None


def to_geojson(exterior, holes=(), feature=False, properties=None):
    """A GeoJSON Polygon (RFC 7946: closed rings, exterior counter-clockwise, holes clockwise).

    Parameters
    ----------
    exterior : array_like, shape (n, 2)
    holes : sequence of array_like, shape (m, 2)
    feature : bool
        Wrap the geometry in a Feature.
    properties : dict, optional
        The Feature's properties.

    Returns
    -------
    dict
    """
    poly = orient(Polygon(ring_array("exterior", exterior),
                          [ring_array(f"holes[{i}]", h) for i, h in enumerate(holes)]), 1.0)
    coords = [[list(map(float, c)) for c in poly.exterior.coords]]
    coords += [[list(map(float, c)) for c in h.coords] for h in poly.interiors]
    geom = {"type": "Polygon", "coordinates": coords}
    if not feature:
        return geom
    return {"type": "Feature", "geometry": geom, "properties": dict(properties or {})}


