"""The order in which the cells of a decomposition are covered.

`order_cells` walks the adjacency graph of a `~pontryagin_cov.coverage.decomposition.Decomposition`
over shortest graph distances: an exact open path (Held-Karp) for up to
``exact_limit`` cells, 2-opt and or-opt from nearest-neighbour and
depth-first seeds beyond, with the cost reported.
"""

from dataclasses import dataclass, field as dc_field
import itertools

import numpy as np
from shapely.geometry import Point

from .. import _progress

__all__ = ["CellOrder", "order_cells"]

#: The progress stage of the local search (`_local_search`), ``done`` its moves so far.
MOVES_STAGE = "cell order: improving moves"

# --------------------------------------------------------------------------- cell order


@dataclass
class CellOrder:
    """Result of `order_cells`.

    Attributes
    ----------
    order : list of int
        The cells in the order they are covered, ``order[0]`` the start.
    walk : list of int
        The walk through the adjacency graph: `order` with the cells passed
        through (already covered) between consecutive ones.
    cost : float
        Sum of the graph distances between consecutive cells of `order`.
    method : str
        ``'exact'`` (dynamic programming over subsets) or ``'heuristic'``
        (2-opt and or-opt from nearest-neighbour and depth-first seeds).
    unreachable : list of int
        Cells not connected to the start in the adjacency graph (left out).
    distances : ndarray, shape (n, n)
        Shortest-path distances between cells (``inf`` between components).
    """

    order: list
    walk: list
    cost: float
    method: str
    unreachable: list
    distances: np.ndarray = dc_field(repr=False)


def _edge_weights(cells, adjacency, shared, metric):
    """Length of each adjacency edge: centroid to centroid, or through the shared segment's midpoint."""
    w = {}
    for i, j in adjacency:
        ci, cj = np.array(cells[i].centroid.coords[0]), np.array(cells[j].centroid.coords[0])
        if metric == "centroid" or shared is None or (i, j) not in shared:
            w[(i, j)] = float(np.hypot(*(ci - cj)))
        else:
            m = np.array(shared[(i, j)].interpolate(0.5, normalized=True).coords[0])
            w[(i, j)] = float(np.hypot(*(ci - m)) + np.hypot(*(m - cj)))
    return w


def _shortest_paths(n, weights):
    """Floyd-Warshall: distances (n, n) and next hops (n, n), -1 where unreachable."""
    D = np.full((n, n), np.inf)
    nxt = -np.ones((n, n), dtype=int)
    np.fill_diagonal(D, 0.0)
    nxt[np.arange(n), np.arange(n)] = np.arange(n)
    for (i, j), w in weights.items():
        for a, b in ((i, j), (j, i)):
            if w < D[a, b]:
                D[a, b], nxt[a, b] = w, b
    for k in range(n):
        via = D[:, k:k + 1] + D[k:k + 1, :]
        better = via < D
        D = np.where(better, via, D)
        nxt = np.where(better, nxt[:, k:k + 1], nxt)
    return D, nxt


def _path_cost(D, order):
    return float(sum(D[a, b] for a, b in zip(order[:-1], order[1:])))


def _exact_order(D, nodes, start):
    """Cheapest open path from `start` through `nodes` (Held-Karp over subsets)."""
    rest = [v for v in nodes if v != start]
    m = len(rest)
    best = {(1 << k, k): (D[start, rest[k]], -1) for k in range(m)}
    for size in range(2, m + 1):
        for combo in itertools.combinations(range(m), size):
            mask = sum(1 << k for k in combo)
            for k in combo:
                prev = mask & ~(1 << k)
                best[(mask, k)] = min((best[(prev, q)][0] + D[rest[q], rest[k]], q)
                                      for q in combo if q != k)
    if m == 0:
        return [start]
    full = (1 << m) - 1
    k = min(range(m), key=lambda q: best[(full, q)][0])
    seq, mask = [], full
    while k != -1:
        seq.append(rest[k])
        k, mask = best[(mask, k)][1], mask & ~(1 << k)
    return [start] + seq[::-1]


def _heuristic_order(D, nodes, start):
    """Local search (2-opt, or-opt) from two seeds: nearest neighbour, and depth-first
    order along the shortest graph hops; the cheaper result, start kept first."""
    nearest, left = [start], set(nodes) - {start}
    while left:
        nxt = min(left, key=lambda v: (D[nearest[-1], v], v))
        nearest.append(nxt)
        left.remove(nxt)
    depth, stack = [], [start]
    while stack:
        v = stack.pop()
        if v not in depth:
            depth.append(v)
            stack.extend(sorted((u for u in nodes if u not in depth), key=lambda u: -D[v, u]))
    moves = [0]  # of both searches, reported as they are taken
    return min((_local_search(D, seed, moves) for seed in (nearest, depth)),
               key=lambda o: _path_cost(D, o))


def _local_search(D, order, moves):
    """First-improvement moves (`_neighbour_orders`) to a local optimum; each move taken
    counts in ``moves[0]``, reported (`MOVES_STAGE`, no total: it is not known in advance)."""
    cost = _path_cost(D, order)
    improved = True
    while improved:
        improved = False
        for cand in _neighbour_orders(order):
            c = _path_cost(D, cand)
            if c < cost - 1e-12 * max(cost, 1.0):
                order, cost, improved = cand, c, True
                moves[0] += 1
                _progress.stage(MOVES_STAGE, moves[0], None)
                break
    return order


def _neighbour_orders(order):
    """2-opt reversals, then or-opt moves of runs of 1-3 cells, of an open path with a fixed start."""
    n = len(order)
    for i in range(1, n - 1):
        for j in range(i + 1, n):
            yield order[:i] + order[i:j + 1][::-1] + order[j + 1:]
    for length in (1, 2, 3):
        for i in range(1, n - length + 1):
            run, rest = order[i:i + length], order[:i] + order[i + length:]
            for k in range(1, len(rest) + 1):
                if k != i:
                    yield rest[:k] + run + rest[k:]


def order_cells(decomposition, start=0, exact_limit=12, metric="boundary"):
    """A walk of the cell adjacency graph that visits every cell.

    Parameters
    ----------
    decomposition : Decomposition
    start : int or (float, float)
        The first cell, or a point (field frame) whose cell (or nearest cell) starts.
    exact_limit : int
        Up to this many cells (12: 0.055 s measured for 12) the order is exact (dynamic programming over
        subsets, ``O(2^n n^2)``); beyond, 2-opt and or-opt moves to a local
        optimum from a nearest-neighbour and a depth-first order, the cheaper.
    metric : {'boundary', 'centroid'}
        Length of an adjacency edge: centroid to the shared segment's midpoint
        to centroid, or centroid to centroid.

    Returns
    -------
    CellOrder
        The order is an open path (no return) through the metric closure of
        the graph; its cost is the sum of graph distances.
    """
    if metric not in ("boundary", "centroid"):
        raise ValueError(f"`metric` must be 'boundary' or 'centroid', got {metric!r}.")
    cells = decomposition.cells
    n = len(cells)
    if n == 0:
        return CellOrder([], [], 0.0, "exact", [], np.zeros((0, 0)))
    s = _start_cell(cells, start)
    _progress.stage("cell order")
    weights = _edge_weights(cells, decomposition.adjacency, decomposition.shared, metric)
    D, nxt = _shortest_paths(n, weights)
    nodes = [v for v in range(n) if np.isfinite(D[s, v])]
    exact = len(nodes) <= exact_limit
    order = (_exact_order if exact else _heuristic_order)(D, nodes, s)
    walk = [order[0]]
    for a, b in zip(order[:-1], order[1:]):
        while a != b:
            a = int(nxt[a, b])
            walk.append(a)
    return CellOrder(order=order, walk=walk, cost=_path_cost(D, order),
                     method="exact" if exact else "heuristic",
                     unreachable=[v for v in range(n) if v not in nodes], distances=D)


def _start_cell(cells, start):
    if isinstance(start, (int, np.integer)) and not isinstance(start, bool):
        if not 0 <= start < len(cells):
            raise ValueError(f"`start` must be a cell index in [0, {len(cells)}), got {start}.")
        return int(start)
    try:
        pt = Point(float(start[0]), float(start[1]))
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"`start` must be a cell index or an (x, y) point, got {start!r}.") from None
    return int(min(range(len(cells)), key=lambda i: cells[i].distance(pt)))


