"""`disc_chains`, the one grouping of discs (the slice's walls, `classify_discs`' groups,
the chains a complete-mode sweep crosses), against an independent graph search."""

import math

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

from pontryagin_cov import Circle
from pontryagin_cov.coverage.complete import _crossing
from pontryagin_cov.coverage.decomposition import _disc_groups
from pontryagin_cov.ocp.problem import SliceProblem, disc_chains


def _components(discs, link):
    """Connected components of the graph `link(a, b)`, by scipy, as sorted index lists."""
    n = len(discs)
    adj = np.array([[i != j and link(discs[i], discs[j]) for j in range(n)] for i in range(n)])
    _, labels = connected_components(adj, directed=False)
    groups = {}
    for i, lab in enumerate(labels):
        groups.setdefault(lab, []).append(i)
    return sorted(groups.values())


def _random_discs(rng, n):
    discs = [Circle(*rng.uniform(0, 10, 2), rng.uniform(0.1, 1.0)) for _ in range(n)]
    # a pair exactly touching (distance == sum of radii in floating point), apart
    discs.append(Circle(discs[0].x + discs[0].r + 0.5, discs[0].y, 0.5))
    discs.append(Circle(20.0, 20.0, 1.0))
    discs.append(Circle(22.0, 20.0, 1.0))
    return discs


@pytest.mark.parametrize("seed", range(5))
def test_chains_are_the_components_of_the_overlap_graph(seed):
    rng = np.random.default_rng(seed)
    discs = _random_discs(rng, 25)
    dist = lambda a, b: math.hypot(a.x - b.x, a.y - b.y)  # noqa: E731
    assert disc_chains(discs) == _components(discs, lambda a, b: dist(a, b) <= a.r + b.r)
    assert disc_chains(discs, touching=False) == _components(
        discs, lambda a, b: dist(a, b) < a.r + b.r)
    # the exactly touching pair (26, 27): one chain, unless touching is excluded
    assert any({26, 27} <= set(c) for c in disc_chains(discs))
    assert not any({26, 27} <= set(c) for c in disc_chains(discs, touching=False))
    for gap in (0.3, 1.5):
        assert _disc_groups(discs, gap) == _components(
            discs, lambda a, b: dist(a, b) <= a.r + b.r + gap)


@pytest.mark.parametrize("seed", range(5))
def test_a_sweep_crosses_whole_chains(seed):
    """`_crossing`: the discs the line x2 = 0 crosses and every disc chained to them."""
    rng = np.random.default_rng(seed)
    discs = [Circle(rng.uniform(1, 19), rng.uniform(-3, 3), rng.uniform(0.1, 0.8))
             for _ in range(12)]
    problem = SliceProblem([0, 0, 1, 0], [20, 0, 1, 0], 0.5, obstacles=discs)
    dist = lambda a, b: math.hypot(a.x - b.x, a.y - b.y)  # noqa: E731
    comps = _components(discs, lambda a, b: dist(a, b) <= a.r + b.r)
    crossed = {i for i, d in enumerate(discs) if abs(d.y) < d.r}
    want = sorted(i for c in comps if crossed & set(c) for i in c)
    assert _crossing(problem) == want
    assert crossed <= set(want)
