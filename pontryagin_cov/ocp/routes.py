"""Shortest paths in the plane round discs: a visibility graph searched by Dijkstra.

Plane geometry that both halves of the package need: the coverage plan's
transfers and repair tours route round the field's discs with it, and the
slice solver's geometric seed (`~pontryagin_cov.ocp.geometric`) bends a
slice's first guess round its discs with it. It knows points, segments and
discs, not the optimal-control problem.
"""

import math

import numpy as np

__all__ = ["shortest_polyline", "segment_distances", "DiscRoutes", "ROUTE_SIDES"]


def shortest_polyline(nodes, visible):
    """The shortest polyline from ``nodes[0]`` to ``nodes[1]`` over the visible pairs.

    The one shortest-path core of the package's routes (the transfers between
    cells through a polygon's corners, `~pontryagin_cov.coverage.transfers.route`,
    the repair tour's routes and the slice solver's geometric seed round the
    discs, `DiscRoutes`): a visibility graph whose
    edges are the straight segments ``visible`` accepts, weighted by their
    length, searched by Dijkstra's algorithm
    (`scipy.sparse.csgraph.dijkstra`), so the path is the shortest polyline
    through the nodes, not a greedy or a recursive guess.

    Parameters
    ----------
    nodes : ndarray, shape (n, 2)
        Start, goal, then the corners a path may bend at.
    visible : callable
        ``visible(i, j)`` -> bool array: whether the segments
        ``nodes[i] -> nodes[j]`` (index arrays, ``i < j``) are free, all
        pairs tested at once.

    Returns
    -------
    list of int or None
        Node indices from 0 to 1; None when the goal is not reached.

    Examples
    --------
    >>> import numpy as np
    >>> nodes = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 1.0], [1.0, -3.0]])
    >>> shortest_polyline(nodes, lambda i, j: ~((i == 0) & (j == 1)))
    [0, 2, 1]
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    nodes = np.asarray(nodes, dtype=float)
    n = len(nodes)
    i, j = np.triu_indices(n, 1)
    ok = np.asarray(visible(i, j), dtype=bool) if i.size else np.zeros(0, dtype=bool)
    i, j = i[ok], j[ok]
    # a zero-length edge (a repeated node) is kept as a tiny one: csgraph drops zeros
    length = np.maximum(np.hypot(*(nodes[i] - nodes[j]).T), 1e-300)
    graph = csr_matrix((length, (i, j)), shape=(n, n))
    dist, prev = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if n < 2 or not np.isfinite(dist[1]):
        return None
    path = [1]
    while path[-1] != 0:
        path.append(int(prev[path[-1]]))
    return path[::-1]


#: Corners of the polygon of a disc grown by the clearance (`DiscRoutes`), the
#: visibility graph's nodes. With 16 the polygon's edges lie within
#: ``1 - cos(pi / 16)`` = 1.9 % of the grown radius inside its circle, and a path round
#: one disc is at most 1.9 % of the grown radius closer to it than the
#: tangent-arc-tangent path round the grown circle.
ROUTE_SIDES = 16


def segment_distances(a, b, q):
    """Distances (m, k) from the points ``q`` (2, k) to the segments ``a[j] -> b[j]`` (m, 2).

    Every pair at once (the visibility tests of `DiscRoutes`, the turns'
    nearest edges): the foot of each point on each segment, clipped to it.

    Parameters
    ----------
    a, b : ndarray, shape (m, 2)
        The segments' ends.
    q : ndarray, shape (2, k)
        The points.
    """
    d = b - a                                               # (m, 2)
    L2 = np.maximum(np.sum(d * d, axis=1), 1e-300)[:, None]
    rel = q[None, :, :] - a[:, :, None]                     # (m, 2, k)
    s = np.clip(np.einsum("mi,mik->mk", d, rel) / L2, 0.0, 1.0)
    foot = a[:, :, None] + d[:, :, None] * s[:, None, :]
    return np.hypot(q[None, 0] - foot[:, 0], q[None, 1] - foot[:, 1])


class DiscRoutes:
    """Shortest paths in the plane round discs grown by a clearance: a visibility graph.

    A transfer of the repair tour is a fixed-end-state problem with the discs
    as keep-out; where its closed-form free extremal runs into a disc, it is
    stated through waypoints round the discs (each leg its own exact
    problem). Where those waypoints go is a shortest-path question of plane
    geometry, answered here exactly for the polygonised discs, in a time
    set by the few discs near the path, not by a search over every disc.

    Parameters
    ----------
    obstacles : sequence of Circle
        The discs (field frame).
    clearance : float
        How far the path keeps from the discs' edges (``delta >= 0``).
    keep : shapely Polygon, optional
        Where the path must stay (the tour's region): corners outside it are
        no nodes, and in a region that is not convex each segment is tested
        too (a goal that only a route round its concave corners reaches is
        then unreachable).
    sides : int
        Corners of a grown disc's polygon.

    Notes
    -----
    Each disc (centre ``c``, radius ``rho``) grown by the clearance ``delta``
    is the regular polygon of ``sides`` corners on the circle of radius
    ``rho + delta`` (shapely's ``Point(c).buffer(rho + delta, quad_segs=sides // 4)``).
    Its edges are tangent to the circle of radius ``(rho + delta) cos(pi / sides)``,
    the keep-out a segment is tested against: a segment is free where its
    distance to each centre is at least that (numpy, every segment and disc
    at once), so the polygons' own edges are free and a path lies outside
    every grown disc but for the polygonisation. The ends of a query may lie
    nearer a disc (a repair pass starts ``1e-3`` off a disc's edge): a
    segment from an end inside a disc's keep-out may come as near that disc
    as the end is; where that leaves no way out (an end in a gap narrower
    than the clearance, where every way out nears one of the two discs), the
    search is made again with such a segment allowed to pass the disc at its
    edge (``1e-3`` of its radius off it, the free extremals' clearance
    test), never into it. The graph's nodes are the
    two ends and the corners outside the other grown discs (and inside
    ``keep``); its edges are the free segments; the path is Dijkstra's
    (`shortest_polyline`).

    Only the discs that matter are in the graph: first those the straight
    segment crosses, then each one that the shortest path so far crosses,
    until it crosses none. That path is the shortest round every disc: the
    shortest round a subset of them, and clear of all (more discs can only
    lengthen a path); a goal unreachable round the subset is unreachable.
    """

    def __init__(self, obstacles, clearance, keep=None, sides=ROUTE_SIDES):
        import shapely

        self.centres = np.array([[o.x, o.y] for o in obstacles], dtype=float).reshape(-1, 2)
        self.radii = np.array([o.r for o in obstacles], dtype=float)
        grown = self.radii + float(clearance)
        self.inner = grown * math.cos(math.pi / sides) * (1.0 - 1e-9)
        ang = 2.0 * math.pi * np.arange(sides) / sides
        unit = np.column_stack([np.cos(ang), np.sin(ang)])
        self.corners = self.centres[:, None, :] + grown[:, None, None] * unit[None]
        self.keep = keep
        self.kept = np.ones(self.corners.shape[:2], dtype=bool)
        if keep is not None and self.corners.size:
            self.kept = shapely.contains_xy(keep, self.corners[..., 0], self.corners[..., 1])
        self._convex = keep is None or keep.convex_hull.area <= keep.area * (1.0 + 1e-9)
        self._edge_ends = False

    def hits(self, a, b, ids, ends, limit=None):
        """Whether each segment ``a[i] -> b[i]`` (m, 2) comes too near each disc ``ids``:
        (m, len(ids)) bool. ``ends`` (m, 2) bool: whether ``a[i]`` / ``b[i]`` is a
        query's end (see the class notes: a disc whose keep-out holds it may then
        be passed as near as the end is, or at its edge while ``_edge_ends``).
        ``limit``: the nearest a segment may come to each centre (default the
        circle each grown polygon holds)."""
        c = self.centres[ids]
        dist = segment_distances(a, b, c.T)
        limit = self.inner if limit is None else limit
        lim = np.broadcast_to(limit[ids], dist.shape).copy()
        edge = self.radii[ids] * (1.0 + 1e-3) + 1e-6     # the free extremals' clearance
        for pts, is_end in ((a, ends[:, 0]), (b, ends[:, 1])):
            if is_end.any():
                own = np.hypot(*(pts[is_end][:, None, :] - c[None, :, :]).transpose(2, 0, 1))
                near = own * (1.0 - 1e-9)
                if self._edge_ends:
                    near = np.minimum(near, edge)
                lim[is_end] = np.where(own < lim[is_end], near, lim[is_end])
        return dist < np.maximum(lim, self.radii[ids] * (1.0 + 1e-9))

    def _free(self, nodes, i, j, ids):
        """Whether the segments ``nodes[i] -> nodes[j]`` are free of the discs ``ids``
        (and inside a keep-in that is not convex), in chunks of bounded memory."""
        import shapely

        out = np.ones(i.size, dtype=bool)
        step = max(1, 400_000 // max(ids.size, 1))
        for s in range(0, i.size, step):
            a, b = i[s:s + step], j[s:s + step]
            ends = np.column_stack([a < 2, b < 2])
            if ids.size:
                out[s:s + step] = ~self.hits(nodes[a], nodes[b], ids, ends).any(axis=1)
        if not self._convex and out.any():
            k = np.flatnonzero(out)
            lines = shapely.linestrings(np.stack([nodes[i[k]], nodes[j[k]]], axis=1))
            out[k] = shapely.covers(self.keep, lines)
        return out

    def _nodes(self, ends, ids):
        """The ends, then the corners of the discs ``ids`` outside the others' grown discs."""
        corners = self.corners[ids].reshape(-1, 2)
        ok = self.kept[ids].reshape(-1)
        if ids.size:
            ok &= np.all(np.hypot(*(corners[:, None, :] - self.centres[ids][None]).transpose(
                2, 0, 1)) >= self.inner[ids][None, :], axis=1)
        return np.vstack([ends, corners[ok]])

    def pulled(self, pts, margin):
        """``pts`` with the corners it can do without: each kept segment is the longest
        from its start that keeps ``margin`` off every disc's edge (a string pulled
        taut round the discs grown by ``margin``, below the clearance).

        Why: round one disc the shortest path bends at every corner of its
        polygon, a fixed state each for the transfer; with the corners a
        tighter keep-out allows dropped, a transfer has a leg per disc it
        passes, not per corner, and each leg still keeps ``margin`` off the
        discs along its chord.
        """
        pts = np.asarray(pts, dtype=float)
        every = np.arange(self.radii.size)
        if len(pts) <= 2 or not every.size:
            return list(pts)
        limit = self.radii + float(margin)
        out, i, n = [0], 0, len(pts)
        while i < n - 1:
            js = np.arange(n - 1, i, -1)                 # farthest first
            a = np.repeat(pts[i][None, :], js.size, axis=0)
            ends = np.column_stack([np.full(js.size, i == 0), js == n - 1])
            ok = ~self.hits(a, pts[js], every, ends, limit).any(axis=1)
            ok[-1] = True                                  # the route's own segment
            i = int(js[np.argmax(ok)])
            out.append(i)
        return list(pts[out])

    def path(self, p, q):
        """The shortest path from ``p`` to ``q`` round the grown discs (see the class notes).

        Parameters
        ----------
        p, q : array_like, shape (2,)

        Returns
        -------
        list of ndarray, shape (2,), or None
            ``p``, the corners it bends at, ``q``; None when ``q`` is not reachable.
        """
        for edge in (False, True):      # at the ends' own distance first, then at the edge
            self._edge_ends = edge
            try:
                found = self._path(p, q)
            finally:
                self._edge_ends = False
            if found is not None:
                return found
        return None

    def _path(self, p, q):
        """`path` with the ends' allowance of ``_edge_ends``."""
        ends = np.array([np.asarray(p, dtype=float)[:2], np.asarray(q, dtype=float)[:2]])
        every = np.arange(self.radii.size)
        both = np.array([[True, True]])
        ids = every[self.hits(ends[:1], ends[1:], every, both)[0]] if every.size else every
        while True:
            nodes = self._nodes(ends, ids)
            found = shortest_polyline(nodes, lambda i, j: self._free(nodes, i, j, ids))
            if found is None:
                return None
            idx = np.asarray(found)
            pts = nodes[idx]
            if not every.size:
                return list(pts)
            crossed = self.hits(pts[:-1], pts[1:], every,
                                np.column_stack([idx[:-1] < 2, idx[1:] < 2])).any(axis=0)
            new = np.setdiff1d(every[crossed], ids)
            if not new.size:
                return list(pts)
            ids = np.union1d(ids, new)
