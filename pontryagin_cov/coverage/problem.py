"""`CoverageProblem`: what a coverage plan is asked for, validated once.

`plan_coverage` builds one from its arguments and solves it; every stage of the
pipeline (`~pontryagin_cov.coverage.planner`) reads its inputs from it, never
from loose arguments, and checks nothing again. Making one refuses every bad
argument, naming it, before any geometry is built or any slice solved.
"""

import dataclasses
import math
from typing import Optional

from .._checks import MAX_OBSTACLES, MAX_SLICES, integer, real, weight
from ..ocp import SLICE_WARM_STARTS
from ..ocp.solvers import SliceSolver
from . import MODES, TURNS

__all__ = ["CoverageProblem", "PLAN_WARM_STARTS", "TURNS", "PRESETS", "HEADLAND_RADII"]

#: Values of ``warm_start``: the seeds of one slice (None is ``'analytic'``) and those of a
#: plan, the previous slice's solution (``'previous'``, or ``'auto'``: where the two slices
#: share an obstacle).
PLAN_WARM_STARTS = (None, *SLICE_WARM_STARTS, "previous", "auto")
#: Values of ``preset``: ``'report'``, the original code's corridor and sweep order.
PRESETS = (None, "report")

#: Default headland width, in coverage radii: one swath (``2r``) beyond the
#: field edge. Measured on Case 2 (the README, "Turns"): the turns between
#: the report's speed-1 sweeps touch its edge (the constraint is active) and
#: cost 27 % more than unconstrained ones, while a width ``r`` doubles their
#: cost and their planning time is five times as long.
HEADLAND_RADII = 2.0


#: The numpydoc entries of a plan's inputs: `CoverageProblem`'s parameters, and
#: `~pontryagin_cov.coverage.planner.plan_coverage`'s besides its run-time hooks.
PARAMETERS_DOC = """\
    field : Field
    radius : float
        Coverage radius ``r`` of the robot.
    obstacles : sequence of Circle (or dicts / triples)
        Circular obstacles: discs at rest inside the field, and moving discs
        (``Circle(..., velocity=(vx, vy))``, anywhere), whose centre at the
        plan's time ``t`` is ``(x + vx t, y + vy t)``. The sweep lines, the
        cells and the coverage see the discs at rest only; each piece of the
        plan (sweep, turn, repair segment) is solved in execution order,
        starting at its own time, against every moving disc where it is then.
        Straight turns refuse moving discs.
    w : float
        Time weight of the running cost ``w + (1 - w)|u|^2``, ``0 < w < 1``.
    boundary_speed : float, optional
        Speed along the sweep at both ends of every slice (0: rest to rest).
        Default 1 (the report's), or 0 when the turns are optimal and
        ``headland=0``: a sweep that reaches the field edge moving outwards
        cannot turn without leaving the field, so with no headland the
        sweeps end at rest (their normal speed at the edge must be 0, and the
        sweep meets the edge at an angle) and each turn is a rest-to-rest move
        inside the field; a positive ``boundary_speed`` with ``headland=0``
        is refused.
    preset : {None, 'report'}
        ``'report'``: the original code's corridor (lower edge ``y_k - 2r + 0.01``)
        and every sweep solved in the same direction.
    method : {'indirect', 'direct'}
        The slice solver: `~pontryagin_cov.ocp.indirect.solve_indirect` or
        `~pontryagin_cov.ocp.direct.solve_direct`.
    cross_check : {'warm', 'cold'} or None
        Solve each slice by the other method too and compare the two
        (`~pontryagin_cov.ocp.crosscheck.solve_slice`; ``True`` is ``'warm'``,
        ``False`` is None): ``'warm'``, the direct solve starts from the
        indirect solution with its breaks at the touch times; ``'cold'``, an
        independent direct solve from the closed form (what each proves:
        `~pontryagin_cov.ocp.crosscheck.solve_slice`, Notes). Each result then
        has its ``cross_check`` record.
    warm_start : {None, 'analytic', 'direct', 'previous', 'auto'}
        Seed of each indirect solve (see the module notes): ``'previous'``
        maps the previous slice's solution into the slice's frame, ``'auto'``
        does so only where the two slices share an obstacle. A guess seeds
        `solve_indirect`'s constrained solve with its contacts; a neighbour's
        contacts rarely are the slice's own, and the closed form seeds as
        well, so on the report's Case 2 the previous slice gains nothing
        (benchmarks/bench_plan.py): the default is None. Ignored by
        ``method='direct'``.
    theta : float, optional
        Sweep-line direction (radians); default MSA.
    alternate : bool, optional
        Back and forth (default; False under ``preset='report'``).
    include_connectors : bool
        Count the connectors' swaths as covered area (see `metrics`).
    solver_options : dict, optional
        Passed to the slice solver (e.g. ``tol``, ``max_nodes``).
    x1_bounds : bool
        Bound ``x1`` by the sweep's ends (see `make_slices`).
    turns : {'optimal', 'straight'}, optional
        ``'optimal'`` (the default with alternating sweeps): each turn between
        consecutive pieces is solved as its own minimum time/energy problem
        between the end state of one and the start state of the next, inside
        the headland and outside the discs (with every sweep in the same
        direction, ``preset='report'``, a turn crosses the field back, past
        the discs, and turns in the headland at both ends)
        (`~pontryagin_cov.coverage.turns`); ``plan.turns`` holds the
        results, the connectors become the turn paths, ``plan.turn_totals``
        their time, energy and cost, and `CoveragePlan.totals` the whole
        plan's with the sweep-only figures beside them. ``'straight'`` (the
        default under ``preset='report'``): straight connectors at the field
        edge, as in the report, counted but not optimised, and not executable
        (the velocity jumps at both ends).
    headland : float, optional
        Width ``h >= 0`` of the headland beyond the field edges that the
        optimal turns may use (``math.inf``: unbounded). Default ``2 r``
        (`HEADLAND_RADII`). ``0`` keeps the turns inside the field (the
        sweeps then end at rest: see ``boundary_speed``). In the complete
        mode a sweep's end lies at most ``h / 2`` outside the field (and at
        most ``r``: `~pontryagin_cov.coverage.complete.extend_ends`), and
        the repair passes are clipped to the field grown by ``h``.
    mode : {'complete', 'report'}, optional
        ``'complete'`` (the default): each detour around a disc is kept inside
        a window around the disc, so no band opens between sweeps
        (`~pontryagin_cov.coverage.complete`); ``'report'``: each sweep is
        the report's slice, optimised alone. ``preset='report'`` implies
        ``'report'``.
    compare : bool
        Also plan the same field in ``mode='report'`` and attach the price of
        completeness (`~pontryagin_cov.coverage.complete.price_of_completeness`)
        as ``plan.price_of_completeness`` and that plan as ``plan.report_plan``.
    max_slices : int
        Most sweeps accepted (default 1000): a plan with more is refused
        before any solve, with a message naming the count.
    max_obstacles : int
        Most obstacles accepted (default 1000).
    repair_floor : float or None
        Complete mode: repair passes after the last sweep
        (`~pontryagin_cov.coverage.repair`) are added while the coverage is
        below this fraction, whatever they cost. Default
        `~pontryagin_cov.coverage.repair.REPAIR_FLOOR` (0.995).
    repair_budget : float or None
        Complete mode: further repair passes beyond the floor, while the
        tour's time stays within this fraction of the sweeps' time (default
        0: none); None repairs every piece.
"""


@dataclasses.dataclass(frozen=True)
class CoverageProblem:
    """A coverage plan's inputs, checked and with every default resolved.

    ``method``, ``cross_check`` and ``solver_options`` become `solver`, a
    `~pontryagin_cov.ocp.solvers.SliceSolver`. After construction:

    - ``turns`` is ``'optimal'`` or ``'straight'`` (the default: optimal with
      alternating sweeps), ``alternate`` a bool, ``mode`` ``'complete'`` or
      ``'report'``;
    - ``headland`` is a float (``2 r`` by default; ``math.inf`` unbounded),
      ``boundary_speed`` a float (1, or 0 for optimal turns with no headland);
    - ``obstacles`` is a tuple of the discs at rest (`Circle`), each inside
      the field, and ``moving_obstacles`` the tuple of the moving ones (taken
      out of ``obstacles``; `moving` says whether there are any);
    - ``theta`` is the given sweep direction or None (MSA's, in the layout).

    Parameters
    ----------
{parameters}
    moving_obstacles : sequence of Circle
        Further moving discs (`plan_coverage` passes them in ``obstacles``):
        after construction, every moving disc of ``obstacles`` and these.

    Examples
    --------
    >>> from pontryagin_cov import Field
    >>> p = CoverageProblem(Field.rectangle(4, 4), 1.0)
    >>> p.mode, p.turns, p.headland, p.boundary_speed, p.solver.method
    ('complete', 'optimal', 2.0, 1.0, 'indirect')
    >>> p.report_mode().mode
    'report'
    """

    field: object
    radius: float
    obstacles: tuple = ()
    w: float = 0.5
    boundary_speed: Optional[float] = None
    preset: Optional[str] = None
    method: str = "indirect"
    cross_check: Optional[str] = None
    warm_start: Optional[str] = None
    theta: Optional[float] = None
    alternate: Optional[bool] = None
    include_connectors: bool = False
    solver_options: Optional[dict] = None
    x1_bounds: bool = True
    turns: Optional[str] = None
    headland: Optional[float] = None
    mode: Optional[str] = None
    compare: bool = False
    max_slices: int = MAX_SLICES
    max_obstacles: int = MAX_OBSTACLES
    repair_floor: Optional[float] = None
    repair_budget: Optional[float] = 0.0
    moving_obstacles: tuple = ()
    solver: SliceSolver = dataclasses.field(init=False, repr=False)

    __doc__ = __doc__.replace("{parameters}\n", PARAMETERS_DOC)

    def __post_init__(self):
        set_ = object.__setattr__.__get__(self)
        set_("turns", _turns(self.turns, self.alternate, self.preset))
        _check_names(self)
        set_("solver", SliceSolver(
            self.method, cross_check=self.cross_check,
            warm_start="direct" if self.warm_start == "direct" else "analytic",
            options=self.solver_options, options_name="solver_options"))
        set_("cross_check", self.solver.cross_check)
        set_("solver_options", dict(self.solver.options))
        _check_field(self, set_)
        _check_plan(self, set_)

    def report_mode(self):
        """The same problem in ``mode='report'`` (``compare``'s plan), without ``compare``."""
        return dataclasses.replace(self, mode="report", compare=False,
                                   solver_options=dict(self.solver_options))

    @property
    def moving(self):
        """Whether the plan has moving discs (its pieces are then solved in execution
        order, each at its own start time: `~pontryagin_cov.coverage.timeline`)."""
        return bool(self.moving_obstacles)

    @property
    def field_needs_cells(self):
        """Whether the field itself asks for cells (not convex, or with holes); discs wider
        than the corridor may ask for them too (`Layout.by_cells`: whether the plan is)."""
        return not self.field.convex


def _turns(turns, alternate, preset):
    """``turns`` given, or its default: straight for sweeps all in one direction."""
    if turns is not None:
        return turns
    one_way = alternate is False or (alternate is None and preset == "report")
    return "straight" if one_way else "optimal"


def _check_names(p):
    """The option values `plan_coverage` knows, each refused by name otherwise."""
    if not isinstance(p.method, str):
        raise ValueError(f"`method` must be one of ('indirect', 'direct'), got {p.method!r}.")
    if p.turns not in TURNS:
        raise ValueError(f"`turns` must be 'straight' or 'optimal', got {p.turns!r}.")
    if isinstance(p.warm_start, bool) or p.warm_start not in PLAN_WARM_STARTS:
        raise ValueError(f"`warm_start` must be one of {PLAN_WARM_STARTS}, "
                         f"got {p.warm_start!r}.")


def _check_field(p, set_):
    """The field, the radius, the headland and the boundary speed (in that order)."""
    from .field import field_and_radius

    set_("radius", field_and_radius(p.field, p.radius))
    if p.headland is None:
        set_("headland", HEADLAND_RADII * p.radius)
    elif not (isinstance(p.headland, float) and p.headland == math.inf):
        set_("headland", real("headland", p.headland, low=0.0))
    optimal_inside = p.turns == "optimal" and p.headland == 0.0
    if p.boundary_speed is None:
        set_("boundary_speed", 0.0 if optimal_inside else 1.0)
        return
    set_("boundary_speed", real("boundary_speed", p.boundary_speed, low=0.0))
    if optimal_inside and p.boundary_speed > 0.0:
        raise ValueError(
            f"`boundary_speed` {p.boundary_speed:g} with `headland` 0: a sweep that reaches "
            "the field edge moving outwards cannot turn inside the field; leave "
            "`boundary_speed` out (0, rest to rest) or give a positive `headland`.")


def _check_plan(p, set_):
    """The mode, the obstacles and the limits, the weight, the preset and the direction."""
    mode = p.mode
    if mode is None:
        mode = "report" if p.preset == "report" else "complete"
    elif mode not in MODES:
        raise ValueError(f"`mode` must be one of {MODES}, got {mode!r}.")
    set_("mode", mode)
    obstacles = p.obstacles
    if p.moving_obstacles:
        from .field import as_obstacles

        obstacles = as_obstacles(obstacles) + _moving(p.moving_obstacles)
    obstacles = _check_counts(p.field, obstacles, p.max_slices, p.max_obstacles)
    set_("obstacles", tuple(ob for ob in obstacles if not ob.moving))
    set_("moving_obstacles", tuple(ob for ob in obstacles if ob.moving))
    set_("max_slices", integer("max_slices", p.max_slices, low=1))
    set_("max_obstacles", integer("max_obstacles", p.max_obstacles, low=0))
    set_("w", weight(p.w))
    if p.preset not in PRESETS:
        raise ValueError(f"`preset` must be one of {PRESETS}, got {p.preset!r}.")
    if p.theta is not None:
        set_("theta", real("theta", p.theta))
    if p.alternate is not None and not isinstance(p.alternate, bool):
        import numpy as np

        if not isinstance(p.alternate, np.bool_):
            raise TypeError(f"`alternate` must be a bool or None, got {p.alternate!r}.")
    set_("alternate", bool(p.alternate) if p.alternate is not None else p.preset != "report")
    if p.field_needs_cells and (mode != "complete" or p.preset is not None):
        raise ValueError(
            "`field` is not convex or has holes: only mode='complete' (the default, without "
            "a preset) covers it, by cells.")
    if p.moving_obstacles and p.turns != "optimal":
        raise ValueError("`turns` 'straight' with moving discs in `obstacles`: a straight "
                         "connector takes no time a disc could be dodged in; use "
                         "turns='optimal' (the default with alternating sweeps).")
    if p.repair_floor is not None:
        set_("repair_floor", real("repair_floor", p.repair_floor, low=0.0, high=1.0))
    if p.repair_budget is not None:
        set_("repair_budget", real("repair_budget", p.repair_budget, low=0.0))


def _moving(discs):
    """``moving_obstacles`` checked: a tuple of moving `Circle` (those `_check_plan` took
    out of ``obstacles``, as `CoverageProblem.report_mode` passes them back)."""
    from ..ocp.problem import Circle

    discs = tuple(discs or ())
    for i, ob in enumerate(discs):
        if not (isinstance(ob, Circle) and ob.moving):
            raise TypeError(f"`moving_obstacles[{i}]` must be a moving Circle (a nonzero "
                            f"velocity), got {ob!r:.80}.")
    return discs


def _check_counts(field, obstacles, max_slices, max_obstacles):
    """The size limits, then the obstacles against the field (refused before any solve)."""
    max_slices = integer("max_slices", max_slices, low=1)
    max_obstacles = integer("max_obstacles", max_obstacles, low=0)
    if obstacles is not None and hasattr(obstacles, "__len__") and \
            len(obstacles) > max_obstacles:
        raise ValueError(
            f"`obstacles` holds {len(obstacles)} discs, more than `max_obstacles` = "
            f"{max_obstacles} (raise `max_obstacles`, --max-obstacles on the command line, "
            "to plan them anyway).")
    from .field import check_obstacles

    return check_obstacles(field, obstacles)
