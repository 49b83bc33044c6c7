"""Active-constraint detection: which constraints a path touches, and when (both solvers).

A seed solution (the free extremal that cuts through an obstacle, a penalty
solution that dents it slightly, or a direct solution that rides on it) tells
which constraints are active and roughly where. `detect_contacts` turns it into
an arc structure for the exact multi-arc problem.

A contact is either an interior touch point (``g = 0`` at an isolated time) or a
boundary arc (``g = 0`` over an interval). The two are told apart by the time
the seed spends within ``band`` of the constraint boundary.

The indirect solver reads a seed's contacts as `Contact` records
(`detect_contacts`); the direct solver places its segment junctions at the
contacts of a coarse solution (`path_contacts`, `merge_contacts`) or of a
guess (`guess_contacts`: an exact solution's own junctions). Both scan
the same dense grid (`~pontryagin_cov.ocp.sampling`).
"""

from dataclasses import dataclass

import numpy as np

from .sampling import N_DENSE, dense_times, parabolic_minima, runs

__all__ = ["Contact", "detect_contacts", "path_contacts", "guess_contacts", "merge_contacts"]

#: An end state on a constraint's boundary may read as outside by rounding (measured: a free
#: extremal's x1(0) = -1.7e-34 against x1 >= 0, which made the start a contact at t = 0 and
#: sent 3 of the 20 x 20 field's slices to the direct seeds, 7 of its 11 s).
END_ROUNDOFF = 1e-12
#: A run within the band longer than ``BOUNDARY_FRACTION * tf`` whose deepest violation is
#: at most ``SHALLOW`` is a boundary arc (`detect_contacts`); any other run is a touch point.
BOUNDARY_FRACTION = 0.02
SHALLOW = 5e-3


@dataclass
class Contact:
    """One active constraint of a seed solution.

    Attributes
    ----------
    index : int
        Index into ``problem.constraints``.
    name : str
    kind : {'touch', 'boundary'}
    t : float
        Estimated time of the contact (the deepest point for a touch).
    t_start, t_end : float
        Time interval the seed spends within the detection band.
    depth : float
        Signed distance at the deepest point (negative: the seed violates).
    """

    index: int
    name: str
    kind: str
    t: float
    t_start: float
    t_end: float
    depth: float


def detect_contacts(problem, sol, tf, *, band=1e-6, n=N_DENSE):
    """Contacts of a seed solution with the problem's constraints.

    Parameters
    ----------
    problem : SliceProblem
    sol : callable
        ``sol(t)`` returning states (at least x1, x2 in rows 0 and 1), shape (>= 2, m).
    tf : float
        Final time of the seed.
    band : float
        A constraint counts as active where its distance is below ``band``
        (violations count always). A run within the band longer than
        ``BOUNDARY_FRACTION * tf`` whose deepest violation is at most
        `SHALLOW` is a boundary arc; anything else is a touch point at the
        deepest time of the run.
    n : int
        Least number of grid points (more for small obstacles, as in
        `~pontryagin_cov.ocp.sampling.dense_times`).

    Returns
    -------
    list of Contact
        Sorted by time.

    Notes
    -----
    A run of violation around a touch point of a penalty solution spans a short
    time; a free extremal through an obstacle spans a long chord, but it is
    still one touch point of the exact solution: its distance is far below
    zero, so it is not flat on the boundary and is classified ``'touch'``.
    """
    if band < 0:
        raise ValueError(f"`band` must be non-negative, got {band!r}.")
    t, pos, _ = dense_times(problem, sol, tf, n)
    contacts = []
    for i, c in enumerate(problem.constraints):
        d = c.distance(pos[0], pos[1], t)  # a moving disc where it is at each sample's time
        for a, b in runs(d < band):
            if (a == 0 or b == t.size - 1) and d[a if a == 0 else b] >= -max(band, END_ROUNDOFF):
                # A run that only grazes a (feasible) end state on its boundary,
                # such as x1 >= 0 at the start, is no interior contact.
                k = a + int(np.argmin(d[a : b + 1]))
                if k in (0, t.size - 1) or d[k] >= 0:
                    continue
            k = a + int(np.argmin(d[a : b + 1]))
            span = t[b] - t[a]
            flat = -d[k] <= SHALLOW
            kind = "boundary" if span > BOUNDARY_FRACTION * tf and flat else "touch"
            contacts.append(Contact(i, c.name, kind, float(t[k]), float(t[a]), float(t[b]), float(d[k])))
    contacts.sort(key=lambda c: c.t)
    return contacts


def path_contacts(problem, traj, eps, arc_min, t_nodes=None):
    """Contacts of a (coarse direct) path: ``[(t, constraint), ...]`` sorted by time.

    A local minimum of a constraint's distance below ``eps`` is a touch point;
    a half-plane (corridor) distance below ``eps`` over a stretch longer than
    ``arc_min`` is a boundary arc, contributing its two ends (its entry and
    exit junctions). With the node times ``t_nodes`` of the path, the whole
    interval between two consecutive nodes within ``eps`` of a half-plane
    counts as near it: on a boundary arc of a coarse solve the nodes sit on
    the edge, but the interpolant between them may bulge away by more than
    ``eps`` (measured: up to 4e-3 at 16 nodes), which would split the arc.

    Parameters
    ----------
    problem : SliceProblem
    traj : Trajectory
        The path, callable in physical time, with ``tf``.
    eps : float
        A constraint closer than ``eps`` counts as touched.
    arc_min : float
        Least duration of a half-plane contact that is a boundary arc.
    t_nodes : ndarray, optional
        Node times of the path (see above).
    """
    t = np.linspace(0.0, traj.tf, N_DENSE)
    pos = traj(t)
    if t_nodes is not None:
        t_nodes = np.asarray(t_nodes, dtype=float)
        pos_nodes = traj(t_nodes)
    found = []
    for c in problem.constraints:
        d = c.distance(pos[0], pos[1], t)
        near = d < eps
        if c.kind == "halfplane" and t_nodes is not None:
            on = c.distance(pos_nodes[0], pos_nodes[1]) < eps
            for k in np.flatnonzero(on[:-1] & on[1:]):
                near |= (t >= t_nodes[k]) & (t <= t_nodes[k + 1])
        if not np.any(near):
            continue
        for a, last in runs(near):
            if c.kind == "halfplane" and t[last] - t[a] > arc_min:
                found.extend([(float(t[a]), c), (float(t[last]), c)])
            else:
                i = a + int(np.argmin(d[a:last + 1]))
                tm = parabolic_minima(t[i - 1:i + 2], d[i - 1:i + 2], np.inf) if 0 < i < t.size - 1 else []
                found.append((float(tm[0]) if len(tm) else float(t[i]), c))
    return sorted(found, key=lambda tc: tc[0])


def merge_contacts(contacts, tf, gap):
    """Contacts sorted, none closer than ``gap`` to another or to 0 and ``tf`` (first kept).

    Parameters
    ----------
    contacts : list of (float, Constraint)
    tf : float
    gap : float
    """
    out = []
    for t, c in sorted(contacts, key=lambda tc: tc[0]):
        if gap <= t <= tf - gap and (not out or t - out[-1][0] >= gap):
            out.append((float(t), c))
    return out


class _Timed:
    """A guess ``y_of_t`` with its final time, in the shape `path_contacts` takes."""

    def __init__(self, y_of_t, tf):
        self.y_of_t, self.tf = y_of_t, float(tf)

    def __call__(self, t):
        return np.asarray(self.y_of_t(t), dtype=float)


def guess_contacts(problem, guess, y_of_t, tf, arc_min):
    """Contacts ``[(t, constraint), ...]`` of a guess (the direct solver's ``contacts='guess'``).

    An exact solution lists its junctions (``guess.arcs``): every touch point
    is a contact, a boundary arc its entry and exit. A guess without arcs is
    scanned like a coarse path, at a depth of ``1e-7``: an exact path touches
    its boundary tangentially and stays within the coarse band (1e-3) of it
    over a long stretch (a touch of a corridor edge with curvature 0.012 is
    within 1e-3 over 0.8 s), which would read as a boundary arc.

    Parameters
    ----------
    problem : SliceProblem
    guess : SliceResult or object with ``sol(t)`` and ``tf``
        The guess, with ``arcs`` if it is an exact solution.
    y_of_t : callable
        ``y_of_t(t)`` returns the guess's ``y`` (8, m).
    tf : float
        Final time of the guess.
    arc_min : float
        Least duration of a half-plane contact that is a boundary arc.
    """
    arcs = getattr(guess, "arcs", None)
    if not arcs:
        return path_contacts(problem, _Timed(y_of_t, tf), 1e-7, arc_min)
    by_name = {c.name: c for c in problem.constraints}
    found = []
    for arc in arcs:
        if arc.kind == "touch":
            found.append((float(arc.t_start), by_name[arc.constraint]))
        elif arc.kind == "boundary":
            c = by_name[arc.constraint]
            found.extend([(float(arc.t_start), c), (float(arc.t_end), c)])
    return sorted(found, key=lambda tc: tc[0])
