"""Dense sampling of a path and the scanners of its samples, shared by every check.

The verdict (`~pontryagin_cov.ocp.verify`), the contact detectors
(`~pontryagin_cov.ocp.contacts`) and the direct solver's refinement all look at
a path on the same dense grid (`N_DENSE` points at least, `dense_times`) and
scan the samples with the same two tools: the runs of a condition
(`runs`) and the local minima of a distance (`local_minima`,
`parabolic_minima`).
"""

import numpy as np

__all__ = ["N_DENSE", "MAX_DENSE", "dense_times", "runs", "local_minima", "parabolic_minima"]

#: Least number of points of a dense check of a path.
N_DENSE = 4001
#: The finest dense grid.
MAX_DENSE = 400_001


def dense_times(problem, x_of_t, tf, n=N_DENSE):
    """A sampling of ``[0, tf]`` fine enough for the problem's smallest obstacle.

    At least ``n`` points, and more where the path is fast or an obstacle
    small: the spacing keeps ``speed * h`` below a quarter of the smallest
    circle radius, so that no disc fits between two samples (up to
    `MAX_DENSE` points); with moving discs, ``speed`` is the path's plus the
    fastest disc's (the largest speed of the path relative to a disc).

    Parameters
    ----------
    problem : SliceProblem
    x_of_t : callable
        ``x_of_t(t)`` returns positions with shape (>= 2, m).
    tf : float
        Final time of the path.
    n : int
        Least number of points (at least 2000).

    Returns
    -------
    t : ndarray, shape (m,)
    pos : ndarray, shape (>= 2, m)
        ``x_of_t(t)``.
    h_speed : float
        The largest distance travelled between two samples (plus the
        fastest moving disc's, if any).
    """
    t = np.linspace(0.0, tf, max(int(n), 2000))
    pos = x_of_t(t)
    step = _step(pos, t, problem)
    radii = [c.params[2] for c in problem.constraints if c.kind in ("circle", "moving circle")]
    if radii and step > 0:
        needed = int(np.ceil(t.size * step / (0.25 * min(radii))))
        if needed > t.size:
            t = np.linspace(0.0, tf, min(needed, MAX_DENSE))
            pos = x_of_t(t)
            step = _step(pos, t, problem)
    return t, pos, step


def _step(pos, t, problem):
    """The largest distance travelled between two samples, relative to the fastest disc."""
    if t.size <= 1:
        return 0.0
    step = float(np.max(np.hypot(np.diff(pos[0]), np.diff(pos[1]))))
    speeds = [float(np.hypot(*c.params[3:5])) for c in problem.constraints if c.moving]
    if speeds:  # a moving disc closes in by at most its speed times the spacing
        step += max(speeds) * float(t[1] - t[0])
    return step


def runs(mask):
    """Start and end indices (inclusive) of the True runs of a boolean array.

    Parameters
    ----------
    mask : ndarray of bool, shape (m,)

    Returns
    -------
    list of (int, int)
    """
    m = np.concatenate([[False], mask, [False]]).astype(int)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1))


def local_minima(d, below):
    """Indices of the interior local minima of the samples ``d`` that lie below ``below``.

    Parameters
    ----------
    d : ndarray, shape (m,)
        Samples of a distance.
    below : float
        Only minima with ``d < below`` count.

    Returns
    -------
    ndarray of int
    """
    return np.flatnonzero((d[1:-1] <= d[:-2]) & (d[1:-1] <= d[2:]) & (d[1:-1] < below)) + 1


def parabolic_minima(t, d, below):
    """Times of the local minima of ``d(t)`` below ``below``, each at its parabola's vertex.

    Parameters
    ----------
    t : ndarray, shape (m,)
        Equally spaced times.
    d : ndarray, shape (m,)
        Samples of a distance at ``t``.
    below : float
        Only minima with ``d < below`` count.

    Returns
    -------
    ndarray, shape (k,)
    """
    k = local_minima(d, below)
    h = t[1] - t[0]
    out = []
    for i in k:
        den = d[i - 1] - 2.0 * d[i] + d[i + 1]
        off = 0.5 * (d[i - 1] - d[i + 1]) / den if den > 0 else 0.0
        out.append(t[i] + h * float(np.clip(off, -1.0, 1.0)))
    return np.asarray(out)
