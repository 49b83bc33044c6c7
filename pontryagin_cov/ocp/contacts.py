"""Active-constraint detection: which constraints a seed solution touches, and when.

A seed solution (the free extremal that cuts through an obstacle, a penalty
solution that dents it slightly, or a direct solution that rides on it) tells
which constraints are active and roughly where. `detect_contacts` turns it into
an arc structure for the exact multi-arc problem.

A contact is either an interior touch point (``g = 0`` at an isolated time) or a
boundary arc (``g = 0`` over an interval). The two are told apart by the time
the seed spends within ``band`` of the constraint boundary.
"""

from dataclasses import dataclass

import numpy as np

from .sampling import N_DENSE, dense_times, runs

__all__ = ["Contact", "detect_contacts"]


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


def detect_contacts(
    problem, sol, tf, *, band=1e-6, boundary_fraction=0.02, shallow=5e-3, n=N_DENSE
):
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
        (violations count always).
    boundary_fraction, shallow : float
        A run within the band longer than ``boundary_fraction * tf`` whose
        deepest violation is at most ``shallow`` is a boundary arc; anything
        else is a touch point at the deepest time of the run.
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
        d = c.distance(pos[0], pos[1])
        for a, b in runs(d < band):
            if (a == 0 or b == t.size - 1) and d[a if a == 0 else b] >= -band:
                # A run that only grazes a (feasible) end state on its boundary,
                # such as x1 >= 0 at the start, is no interior contact.
                k = a + int(np.argmin(d[a : b + 1]))
                if k in (0, t.size - 1) or d[k] >= 0:
                    continue
            k = a + int(np.argmin(d[a : b + 1]))
            span = t[b] - t[a]
            flat = -d[k] <= shallow
            kind = "boundary" if span > boundary_fraction * tf and flat else "touch"
            contacts.append(Contact(i, c.name, kind, float(t[k]), float(t[a]), float(t[b]), float(d[k])))
    contacts.sort(key=lambda c: c.t)
    return contacts
