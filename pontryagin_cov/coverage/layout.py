"""The layout, a plan's first stage (`~pontryagin_cov.coverage.planner`): the sweep lines,
one `SliceProblem` per sweep, no solve.

A convex field whose discs the corridor absorbs is one cell: its sweeps are the
report's (`~pontryagin_cov.coverage.sweeps.sweep_slices`, MSA direction), with,
in the complete mode, their ends extended, blocked sweeps reopened and the
far-side sweep added (`~pontryagin_cov.coverage.complete.complete_geometry`).
Any other field of the complete mode is laid out by cells
(`~pontryagin_cov.coverage.cells.layout_cells`): one that is not convex or has
holes, one with a disc group 4r or wider across the sweeps or touching the
boundary (`~pontryagin_cov.coverage.cells.needs_cells`), or one whose discs wall
off some sweep.
"""

import dataclasses
import logging
from typing import Optional

__all__ = ["Layout", "lay_out"]

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Layout:
    """The layout of a plan (`lay_out`).

    Attributes
    ----------
    geometry : list of SweepSlice
        Every sweep, in the order the robot takes them.
    theta : float
        The global sweep direction (radians): MSA's unless the problem gives one.
    msa : MSAResult or None
        The MSA criterion's result (None when the direction was given).
    cells : CellLayout or None
        The cells of a plan by cells (None: the field is one cell).
    blocking : tuple of int
        The discs the corridor cannot absorb (a plan by cells).
    """

    geometry: list
    theta: float
    msa: Optional[object] = None
    cells: Optional[object] = None
    blocking: tuple = ()

    @property
    def by_cells(self):
        """Whether the plan is by cells."""
        return self.cells is not None

    def cell_of(self):
        """Sweep index -> its cell's position in `cells` (a plan by cells), else None."""
        if self.cells is None:
            return None
        return {k: i for i, c in enumerate(self.cells.cells) for k in c["sweeps"]}


def lay_out(problem):
    """The layout of a plan (see the module notes).

    Parameters
    ----------
    problem : CoverageProblem

    Returns
    -------
    Layout
    """
    from .sweeps import sweep_slices

    if problem.field_needs_cells:
        msa, theta = _direction(problem)
        return _by_cells(problem, theta, msa, _blocking(problem, theta))
    with _HeldLogs("pontryagin_cov.coverage.sweeps") as held:
        geometry, msa = sweep_slices(problem)
    theta = msa.theta if msa is not None else problem.theta
    if problem.mode != "complete":
        held.release()
        return Layout(geometry, theta, msa)
    walled = [sl.index for sl in geometry if sl.problem is None]
    blocking = _blocking(problem, theta)
    if (walled or blocking) and problem.preset is None:
        logger.info("discs %s are wider than the corridor (sweeps %s walled off): the "
                    "field is planned by cells", list(blocking), walled)
        walls = set(blocking) | {j for sl in geometry for j in sl.blocking}
        return _by_cells(problem, theta, msa, tuple(sorted(walls)))
    held.release()
    return Layout(_complete_geometry(problem, geometry, theta), theta, msa)


def _direction(problem):
    """``(msa, theta)``: the problem's sweep direction, MSA's when it gives none."""
    from .field import msa_direction

    if problem.theta is not None:
        return None, problem.theta
    msa = msa_direction(problem.field, problem.obstacles)
    return msa, msa.theta


def _blocking(problem, theta):
    """The discs the corridor cannot absorb along ``theta`` (`needs_cells`)."""
    from .cells import needs_cells

    return needs_cells(problem.field, problem.radius, problem.obstacles, theta)[1]


def _complete_geometry(problem, geometry, theta):
    """The complete mode's sweeps of a one-cell field (`complete_geometry`), their ends at
    most half the headland outside the field."""
    from .complete import complete_geometry

    return complete_geometry(geometry, problem, theta)


def _by_cells(problem, theta, msa, blocking):
    """The layout by cells (`layout_cells`); with optimal turns a sweep ending on a hole or
    a disc ends there at rest."""
    from .cells import layout_cells

    cells = layout_cells(problem, theta)
    return Layout(cells.geometry, float(theta), msa, cells, tuple(blocking))


class _HeldLogs:
    """Hold a logger's records back until `release` (dropped if never released): the
    sweeps' "walled off, skipped" warnings are not true of a field then planned by cells."""

    def __init__(self, name):
        self.logger = logging.getLogger(name)
        self.records = []

    def __enter__(self):
        self.filter = lambda record: self.records.append(record) and False
        self.logger.addFilter(self.filter)
        return self

    def __exit__(self, *exc):
        self.logger.removeFilter(self.filter)
        return False

    def release(self):
        for record in self.records:
            self.logger.handle(record)
        self.records = []
