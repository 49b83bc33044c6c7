"""A reproducible generator of random slices, for the tail benchmark and fuzzing.

``random_slices(n, seed)`` yields ``(label, SliceProblem)`` pairs drawn from
the distribution the tail benchmark is stated on:

* ends: ``x1`` of the start in [0, 3], of the end in [6, 10]; ``x2`` inside
  the corridor; speeds in [0, 1.5] at angles within 30 degrees of the sweep;
* ``w`` uniform in (0.05, 0.95);
* corridor: none, one-sided (either edge), two-sided (width 0.4-1.2) or
  narrow (width 0.08-0.3), each a quarter of the cases;
* 0-5 discs, each of one kind: tiny (radius 0.001-0.01), small (0.05-0.25),
  large (0.5-3, its centre off the corridor so that it reaches in),
  overlapping the previous disc, near an end, or tangent to the straight
  line between the ends.

Ends inside a disc are redrawn (the problem would be refused), so every
case is a valid `SliceProblem`; some are walled off (status 6 expected).

``hard_slices(n, seed)`` draws harder ones, for the direct solver's seed:

* ends anywhere in the 10 x 10 box (in any order, near or far apart),
  speeds in [0, 1.5] in any direction;
* the same ``w``, corridor kinds (a corridor's band holds both ends) and disc
  kinds, each disc placed along the segment between the ends, wherever it
  points.

Run ``python benchmarks/random_slices.py 5 [hard]`` to print five cases.
"""

import math
import sys

import numpy as np

from pontryagin_cov import Circle, SliceProblem

CORRIDORS = ("none", "one-sided", "two-sided", "narrow")
DISC_KINDS = ("tiny", "small", "large", "overlapping", "near-end", "tangent")


def _corridor(rng, kind, y0):
    if kind == "none":
        return None
    if kind == "one-sided":
        gap = rng.uniform(0.1, 0.6)
        return (y0 - gap, None) if rng.random() < 0.5 else (None, y0 + gap)
    width = rng.uniform(0.4, 1.2) if kind == "two-sided" else rng.uniform(0.08, 0.3)
    lo = y0 - rng.uniform(0.2, 0.8) * width
    return (lo, lo + width)


def _inside(corridor, y, margin):
    lo, hi = corridor if corridor is not None else (None, None)
    return (lo is None or y > lo + margin) and (hi is None or y < hi - margin)


def _disc(rng, kind, x0, xf, corridor, prev):
    lo, hi = corridor if corridor is not None else (None, None)
    mid = 0.5 * ((lo if lo is not None else x0[1] - 0.5) + (hi if hi is not None else x0[1] + 0.5))
    if kind == "tiny":
        return Circle(rng.uniform(x0[0] + 0.5, xf[0] - 0.5), mid + rng.uniform(-0.2, 0.2),
                      rng.uniform(0.001, 0.01))
    if kind == "small":
        return Circle(rng.uniform(x0[0] + 0.5, xf[0] - 0.5), mid + rng.uniform(-0.3, 0.3),
                      rng.uniform(0.05, 0.25))
    if kind == "large":
        r = rng.uniform(0.5, 3.0)
        side = 1.0 if rng.random() < 0.5 else -1.0
        # the centre beyond the corridor's middle by r less a reach into it
        return Circle(rng.uniform(x0[0] + 0.5, xf[0] - 0.5), mid + side * (r + rng.uniform(-0.3, 0.1)), r)
    if kind == "overlapping" and prev is not None:
        ang = rng.uniform(0, 2 * math.pi)
        r = rng.uniform(0.05, 0.3)
        d = rng.uniform(0.5, 1.0) * (prev.r + r)
        return Circle(prev.x + d * math.cos(ang), prev.y + d * math.sin(ang), r)
    if kind == "near-end":
        end = x0 if rng.random() < 0.5 else xf
        r = rng.uniform(0.05, 0.2)
        ang = rng.uniform(0, 2 * math.pi)
        d = r + rng.uniform(0.02, 0.3)
        return Circle(end[0] + d * math.cos(ang), end[1] + d * math.sin(ang), r)
    # tangent to the straight line between the ends (or overlapping without a previous disc)
    s = rng.uniform(0.2, 0.8)
    px, py = x0[0] + s * (xf[0] - x0[0]), x0[1] + s * (xf[1] - x0[1])
    nx, ny = -(xf[1] - x0[1]), xf[0] - x0[0]
    norm = math.hypot(nx, ny)
    r = rng.uniform(0.05, 0.3)
    side = 1.0 if rng.random() < 0.5 else -1.0
    return Circle(px + side * r * nx / norm, py + side * r * ny / norm, r)


def _ends(rng, corridor):
    lo, hi = corridor if corridor is not None else (None, None)
    a = lo if lo is not None else (hi - 1.0 if hi is not None else -0.5)
    b = hi if hi is not None else (lo + 1.0 if lo is not None else 0.5)
    out = []
    for x1 in (rng.uniform(0.0, 3.0), rng.uniform(6.0, 10.0)):
        y = rng.uniform(a + 0.1 * (b - a), b - 0.1 * (b - a))
        speed, ang = rng.uniform(0.0, 1.5), rng.uniform(-math.pi / 6, math.pi / 6)
        out.append([x1, y, speed * math.cos(ang), speed * math.sin(ang)])
    return out


def _discs(rng, make, x0, xf):
    """0-5 discs of random kinds, ``make(kind, prev)`` each; none holds an end."""
    discs, kinds, prev = [], [], None
    for _ in range(int(rng.integers(0, 6))):
        kind = DISC_KINDS[int(rng.integers(len(DISC_KINDS)))]
        d = make(kind, prev)
        if min(math.hypot(e[0] - d.x, e[1] - d.y) - d.r for e in (x0, xf)) <= 1e-3:
            continue  # an end inside (or on) the disc: the problem would be refused
        discs.append(d)
        kinds.append(kind)
        prev = d
    return discs, kinds


def random_slices(n=300, seed=0):
    """``n`` pairs ``(label, SliceProblem)``; the same ``seed`` gives the same cases."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        ckind = CORRIDORS[len(out) % len(CORRIDORS)]
        y0 = rng.uniform(0, 10)
        corridor = _corridor(rng, ckind, y0)
        x0, xf = _ends(rng, corridor)
        discs, kinds = _discs(rng, lambda kind, prev: _disc(rng, kind, x0, xf, corridor, prev),
                              x0, xf)
        try:
            p = SliceProblem(x0, xf, float(rng.uniform(0.05, 0.95)), corridor=corridor,
                             obstacles=discs)
        except ValueError:
            continue  # e.g. an end state leaving a boundary
        out.append((f"{len(out)}: {ckind}, {len(discs)} discs ({', '.join(kinds) or '-'})", p))
    return out


def _hard_band(rng, kind):
    """The corridor and the ends' ``x2`` for a hard case."""
    if kind in ("none", "one-sided"):
        ys = rng.uniform(0.0, 10.0, 2)
        if kind == "none":
            return None, ys
        gap = rng.uniform(0.1, 0.6)
        return ((ys.min() - gap, None) if rng.random() < 0.5 else (None, ys.max() + gap)), ys
    width = rng.uniform(0.4, 1.2) if kind == "two-sided" else rng.uniform(0.08, 0.3)
    lo = rng.uniform(0.0, 10.0 - width)
    return (lo, lo + width), rng.uniform(lo + 0.1 * width, lo + 0.9 * width, 2)


def _hard_disc(rng, kind, x0, xf, prev):
    """A disc of ``kind`` along the segment from ``x0`` to ``xf`` (any direction)."""
    p0, p1 = np.asarray(x0[:2]), np.asarray(xf[:2])
    chord = p1 - p0
    length = max(float(np.hypot(*chord)), 1e-9)
    normal = np.array([-chord[1], chord[0]]) / length
    at = p0 + rng.uniform(0.15, 0.85) * chord
    side = 1.0 if rng.random() < 0.5 else -1.0
    if kind == "overlapping" and prev is not None:
        ang, r = rng.uniform(0, 2 * math.pi), rng.uniform(0.05, 0.3)
        d = rng.uniform(0.5, 1.0) * (prev.r + r)
        return Circle(prev.x + d * math.cos(ang), prev.y + d * math.sin(ang), r)
    if kind == "near-end":
        end, r, ang = (p0 if rng.random() < 0.5 else p1), rng.uniform(0.05, 0.2), rng.uniform(0, 2 * math.pi)
        d = r + rng.uniform(0.02, 0.3)
        return Circle(end[0] + d * math.cos(ang), end[1] + d * math.sin(ang), r)
    r, offset = {"tiny": (rng.uniform(0.001, 0.01), rng.uniform(-0.2, 0.2)),
                 "small": (rng.uniform(0.05, 0.25), rng.uniform(-0.3, 0.3))}.get(kind, (None, None))
    if r is None:
        if kind == "large":
            r = rng.uniform(0.5, 3.0)
            offset = side * (r + rng.uniform(-0.3, 0.1))
        else:  # tangent to the chord (or overlapping without a previous disc)
            r = rng.uniform(0.05, 0.3)
            offset = side * r
    c = at + offset * normal
    return Circle(float(c[0]), float(c[1]), float(r))


def hard_slices(n=400, seed=0):
    """``n`` hard pairs ``(label, SliceProblem)`` (the module docstring's second kind)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        ckind = CORRIDORS[len(out) % len(CORRIDORS)]
        corridor, ys = _hard_band(rng, ckind)
        ends = []
        for y in ys:
            speed, ang = rng.uniform(0.0, 1.5), rng.uniform(0, 2 * math.pi)
            ends.append([float(rng.uniform(0.0, 10.0)), float(y), speed * math.cos(ang),
                         speed * math.sin(ang)])
        x0, xf = ends
        if math.hypot(xf[0] - x0[0], xf[1] - x0[1]) < 1e-3:
            continue
        discs, kinds = _discs(rng, lambda kind, prev: _hard_disc(rng, kind, x0, xf, prev), x0, xf)
        try:
            p = SliceProblem(x0, xf, float(rng.uniform(0.05, 0.95)), corridor=corridor,
                             obstacles=discs)
        except ValueError:
            continue
        out.append((f"{len(out)}: {ckind}, {len(discs)} discs ({', '.join(kinds) or '-'})", p))
    return out


CASES = {"tail": random_slices, "hard": hard_slices}


if __name__ == "__main__":
    make = CASES[sys.argv[2]] if len(sys.argv) > 2 else random_slices
    for label, p in make(int(sys.argv[1]) if len(sys.argv) > 1 else 5):
        print(label)
        print("   ", p)
