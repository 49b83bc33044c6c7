"""The clock of a plan with moving discs: where each piece starts in absolute time.

A moving disc (`~pontryagin_cov.ocp.problem.Circle` with a velocity) is where
it is at the plan's absolute time ``t``, its centre ``(x + vx t, y + vy t)``;
the plan starts at ``t = 0``. Every piece of such a plan (a sweep, each
segment of a windowed sweep, a turn, each transfer leg and pass of the repair
tour) is solved in the order the robot executes it, as a
`~pontryagin_cov.ocp.problem.SliceProblem` that starts at the piece's own
absolute time ``t0``, the end of the piece before it. A `Clock` carries the
moving discs (field frame), that time and the frame of the piece: `Clock.pose`
adds the discs to a piece's problem, in its frame (centre and velocity
rotated into it), with ``t0`` set, and `Clock.solve` solves it. A piece that
cannot even be posed (its start inside a disc at its start time) is a failed
result that says so, never an exception.

The sweep lines, the corridors and the coverage are laid out from the discs at
rest only: a moving disc blocks no ground for good.
"""

import dataclasses
from typing import Optional

import numpy as np

from ..ocp.problem import Circle, SliceProblem

__all__ = ["Clock"]


@dataclasses.dataclass(frozen=True)
class Clock:
    """The moving discs of a plan, the absolute time a piece starts at, and its frame.

    Attributes
    ----------
    moving : tuple of Circle
        The plan's moving discs, field frame, their centres at absolute time 0.
    t : float
        The absolute time the next piece starts at.
    frame : SliceFrame or TurnFrame, optional
        The piece's frame (an ``origin`` and a rotation, ``rotation`` or ``R``):
        field point = ``R @`` local point ``+ origin``. None: the field frame.

    Examples
    --------
    >>> import math
    >>> from pontryagin_cov.coverage.sweeps import SliceFrame
    >>> clock = Clock((Circle(5.0, 1.0, 0.2, velocity=(0.0, 1.0)),), t=2.0)
    >>> frame = SliceFrame(origin=np.array([5.0, 0.0]), angle=math.pi / 2)
    >>> d = clock.in_frame(frame).local_discs()[0]
    >>> round(d.x, 12), round(d.y, 12), tuple(round(v, 12) for v in d.velocity)
    (1.0, 0.0, (1.0, 0.0))
    """

    moving: tuple = ()
    t: float = 0.0
    frame: Optional[object] = None

    def later(self, dt):
        """The clock ``dt`` later (the next piece's start), same frame."""
        return dataclasses.replace(self, t=self.t + float(dt))

    def in_frame(self, frame):
        """The same clock in another piece's frame."""
        return dataclasses.replace(self, frame=frame)

    def _axes(self):
        if self.frame is None:
            return np.zeros(2), np.eye(2)
        rot = getattr(self.frame, "rotation", None)
        rot = self.frame.R if rot is None else rot
        return np.asarray(self.frame.origin, dtype=float), np.asarray(rot, dtype=float)

    def local_discs(self):
        """The moving discs in the frame: centre ``R^T (c - origin)`` at absolute time 0,
        velocity ``R^T v``."""
        origin, rot = self._axes()
        out = []
        for ob in self.moving:
            c = rot.T @ (np.array([ob.x, ob.y]) - origin)
            v = rot.T @ np.asarray(ob.velocity, dtype=float)
            out.append(Circle(float(c[0]), float(c[1]), ob.r,
                              velocity=(float(v[0]), float(v[1]))))
        return out

    def pose(self, problem):
        """``problem`` (in the frame) with the moving discs added, starting at `t`.

        Raises
        ------
        ValueError
            When its start lies inside a moving disc at `t` (`SliceProblem`).
        """
        if not self.moving:
            return problem
        return SliceProblem(problem.x0, problem.xf, problem.w, corridor=problem.corridor,
                            obstacles=list(problem.obstacles) + self.local_discs(),
                            x1_bounds=problem.x1_bounds, tf=problem.tf,
                            halfplanes=problem.halfplanes, t0=self.t)

    def solve(self, solver, problem, seed=None):
        """``solver(pose(problem), seed)``, with ``t0`` recorded; a piece that cannot be
        posed is a failed result (status `~pontryagin_cov.exceptions.INFEASIBLE`) that
        says why."""
        try:
            posed = self.pose(problem)
        except ValueError as exc:
            return not_posed(exc, self.t)
        res = solver(posed, seed) if seed is not None else solver(posed)
        res["t0"] = self.t
        return res

    def bind(self, solver):
        """``solver`` with every problem it is given posed by this clock first (`solve`):
        a callable as `~pontryagin_cov.ocp.solvers.SliceSolver`, for pieces solved by
        code that knows nothing of time."""
        if not self.moving:
            return solver
        return lambda problem, seed=None: self.solve(solver, problem, seed)


def not_posed(exc, t):
    """The failed result of a piece whose start lies inside a moving disc at time ``t``."""
    from ..ocp.verify import infeasible_result

    res = infeasible_result(f"the piece starting at t = {t:.6g} is not posed: {exc}",
                            method="none", sol=None, niter=0, n_nodes=0,
                            continuation_steps=0, arcs=[], solve_time=0.0, stage="clock")
    res["t0"] = t
    return res


#: Sample spacing (s) of a plan's dense clearance check against its moving discs.
CHECK_DT = 0.01
#: Penetration of a moving disc (a distance) beyond which a plan says it failed.
CLEARANCE_TOL = 1e-6


def clearance(t, x, y, moving):
    """The least clearance of the samples ``(t, x, y)`` from the moving discs, each disc
    where it is at each sample's own absolute time.

    Parameters
    ----------
    t, x, y : ndarray, shape (m,)
        Absolute times and field positions (a plan's `trajectory`).
    moving : sequence of Circle

    Returns
    -------
    dict or None
        ``clearance`` (the least ``|p(t) - c(t)| - r``; negative: inside a
        disc), ``t`` (when), ``disc`` (which, an index into ``moving``); None
        without discs or samples.
    """
    t, x, y = (np.asarray(a, dtype=float) for a in (t, x, y))
    if not len(moving) or not t.size:
        return None
    d = np.array([np.hypot(x - (ob.x + ob.velocity[0] * t), y - (ob.y + ob.velocity[1] * t))
                  - ob.r for ob in moving])
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    return {"clearance": float(d[i, j]), "t": float(t[j]), "disc": int(i)}
