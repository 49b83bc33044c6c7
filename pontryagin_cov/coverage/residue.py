"""The residue of a plan: the free area that no swath covers (shapely).

``residue = free region - union of the swaths``: its area, the number of its
pieces (connected polygons) and the area of the largest one. Pieces below
``min_area`` are polygon-overlay slivers (two swaths that only touch leave
one of zero width) and are not counted; their area is still in ``area``.
"""

__all__ = ["residue_metrics", "residue_region", "residue_pieces", "RESIDUE_STYLE"]

#: How the figures fill the residue (matplotlib patch keywords).
RESIDUE_STYLE = dict(facecolor="tab:red", edgecolor="none", zorder=2)
#: Pieces smaller than this (area units) are overlay slivers, not residue.
MIN_PIECE_AREA = 1e-9


def residue_region(free_region, covered_region):
    """The uncovered free area, a shapely geometry (empty when all is covered).

    Parameters
    ----------
    free_region : shapely geometry
        The field minus the obstacle discs.
    covered_region : shapely geometry or None
        The union of the swaths (None or empty: nothing covered).

    Returns
    -------
    shapely geometry
        ``free_region - covered_region``.
    """
    if covered_region is None or covered_region.is_empty:
        return free_region
    return free_region.difference(covered_region)


def residue_pieces(geom, min_area=MIN_PIECE_AREA):
    """The pieces (polygons) of a residue geometry larger than ``min_area``.

    Parameters
    ----------
    geom : shapely geometry
        A residue, as `residue_region` returns it (single or multi-part).
    min_area : float
        Pieces of at most this area are left out (slivers).

    Returns
    -------
    list of shapely geometry
        The polygonal parts of ``geom`` with area above ``min_area``.
    """
    parts = list(getattr(geom, "geoms", [geom]))
    return [g for g in parts if g.geom_type in ("Polygon", "MultiPolygon") and g.area > min_area]


def residue_metrics(free_region, covered_region, min_area=MIN_PIECE_AREA):
    """``{'residue_area', 'residue_pieces', 'residue_largest', 'residue'}`` of a plan.

    Parameters
    ----------
    free_region : shapely geometry
        The field minus the obstacle discs.
    covered_region : shapely geometry or None
        The union of the swaths (None: nothing covered).
    min_area : float
        Pieces of at most this area are not counted (slivers).

    Returns
    -------
    dict
        ``residue_area`` (float), ``residue_pieces`` (int), ``residue_largest``
        (float, 0 without pieces) and ``residue`` (the geometry).

    Examples
    --------
    >>> from shapely.geometry import box
    >>> m = residue_metrics(box(0, 0, 4, 1), box(0, 0, 1, 1).union(box(2, 0, 3, 1)))
    >>> round(m["residue_area"], 12), m["residue_pieces"], round(m["residue_largest"], 12)
    (2.0, 2, 1.0)
    """
    res = residue_region(free_region, covered_region)
    pieces = residue_pieces(res, min_area)
    return {
        "residue_area": float(res.area),
        "residue_pieces": len(pieces),
        "residue_largest": float(max((g.area for g in pieces), default=0.0)),
        "residue": res,
    }
