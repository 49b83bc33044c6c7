"""What a parameter study is: its kind, points, modes, seeds and fixed settings.

The report's three studies (the facts of the original experiment,
``shared/reference/original-experiment.md``) are the defaults of
`study_spec`:

* ``'w'``: w = 0.10, 0.15, ..., 0.90 on fields of 7 discs with squared radius
  0.06 U(0, 1), r = 0.125 (40 sweeps) (Fig. 15);
* ``'n-obstacles'``: 2, 4, ..., 20 discs with squared radius 0.22 U(0, 1),
  r = 0.25 (20 sweeps), w = 0.5 (Fig. 16);
* ``'obstacle-radius'``: 10 equal discs of radius 0.1, 0.2, ..., 2.0,
  r = 0.25, w = 0.5, in ``mode='report'`` and in the default mode (Fig. 17).

Beyond the report, ``'obstacle-speed'``: the 10 discs of each field (squared
radius 0.06 U(0, 1), r = 0.25, w = 0.5, optimal turns) moving at the speeds
0, 0.1, ..., 1.0, each in a direction drawn once per disc from the seed
(`run_inputs`): the same fields and directions at every speed, at rest at 0.

Every point runs the same seeds 0, 1, ..., seeds - 1: seed ``s`` is the field
`~pontryagin_cov.coverage.field.random_obstacles` draws with that seed, so
the weight study compares every w on the same fields, and in the
obstacle-number study the field of n discs holds the first n discs of the
same draw as the field of n + 2.
"""

import dataclasses

from .._checks import integer, real, weight
from ..coverage import TURNS
from ..ocp import CROSS_CHECKS
from . import KINDS, MODES

__all__ = ["KINDS", "MODES", "StudySpec", "RunKey", "study_spec", "run_inputs"]

#: Most runs of one study (points x modes x seeds), refused beyond.
MAX_RUNS = 100_000


def _grid(start, stop, step, digits):
    n = int(round((stop - start) / step))
    return tuple(round(start + k * step, digits) for k in range(n + 1))


#: The report's settings of each study (facts file), in `StudySpec`'s terms.
DEFAULTS = {
    "w": dict(values=_grid(0.10, 0.90, 0.05, 2), modes=("complete",), radius=0.125,
              n_obstacles=7, rad_scale=0.06),
    "n-obstacles": dict(values=tuple(range(2, 21, 2)), modes=("complete",), radius=0.25,
                        rad_scale=0.22, w=0.5),
    "obstacle-radius": dict(values=_grid(0.1, 2.0, 0.1, 1), modes=("report", "complete"),
                            radius=0.25, n_obstacles=10, w=0.5),
    "obstacle-speed": dict(values=_grid(0.0, 1.0, 0.1, 1), modes=("complete",), radius=0.25,
                           n_obstacles=10, rad_scale=0.06, w=0.5, turns="optimal"),
}

#: The name of each kind's varied quantity (the x axis, a column of the runs CSV).
VARIED = {"w": "w", "n-obstacles": "n_obstacles", "obstacle-radius": "obstacle_radius",
          "obstacle-speed": "obstacle_speed"}


@dataclasses.dataclass(frozen=True)
class RunKey:
    """One run of a study: a point (its index and value), a planner mode and a seed.

    Parameters
    ----------
    point : int
        Index of the point in `StudySpec.values`.
    value : float or int
        The varied quantity at that point.
    mode : str
        The planner mode.
    seed : int
        The seed of the random field.
    """

    point: int
    value: object
    mode: str
    seed: int

    @property
    def id(self):
        """``'mode/point/seed'``: the key of the run in the runs CSV."""
        return f"{self.mode}/{self.point}/{self.seed}"


@dataclasses.dataclass(frozen=True)
class StudySpec:
    """A parameter study: one varied quantity, its points, and everything held fixed.

    Parameters
    ----------
    kind : {'w', 'n-obstacles', 'obstacle-radius', 'obstacle-speed'}
        The varied quantity.
    values : tuple
        Its points (weights, disc counts, disc radii or disc speeds).
    modes : tuple of str
        The planner modes each point runs in (`MODES`).
    seeds : int
        Random fields per point and mode (seeds 0, ..., seeds - 1).
    radius : float
        Coverage radius r of the robot.
    w : float
        Time weight (held fixed unless ``kind='w'``).
    n_obstacles : int
        Number of discs (unless ``kind='n-obstacles'``).
    rad_scale : float
        Squared disc radius ``rad_scale * U(0, 1)`` (unless ``kind='obstacle-radius'``).
    field_size : tuple of float
        Width and height of the rectangular field (the report's 10 x 10).
    cross_check : {'warm', 'cold', None}
        How every slice is also solved by the direct method (`plan_coverage`).
    boundary_speed : float
        Speed along the sweep at both ends of a slice.
    turns : {'straight', 'optimal'}
        The turns between sweeps (`plan_coverage`'s ``turns``): straight
        connectors by default, as in the report, whose studies count the
        sweeps alone (the totals of a plan never include its turns);
        ``'optimal'`` for ``'obstacle-speed'`` (moving discs need them).
    """

    kind: str
    values: tuple
    modes: tuple
    seeds: int = 10
    radius: float = 0.25
    w: float = 0.5
    n_obstacles: int = 10
    rad_scale: float = 0.06
    field_size: tuple = (10.0, 10.0)
    cross_check: object = "warm"
    boundary_speed: float = 1.0
    turns: str = "straight"

    @property
    def varied(self):
        """The name of the varied quantity (a column of the runs CSV)."""
        return VARIED[self.kind]

    def runs(self):
        """Every run of the study, point by point, mode by mode, seed by seed.

        Returns
        -------
        list of RunKey
        """
        return [RunKey(i, v, m, s) for i, v in enumerate(self.values) for m in self.modes
                for s in range(self.seeds)]

    def identity(self):
        """The study without its seed count: what ``resume`` must find unchanged.

        Returns
        -------
        dict
        """
        d = dataclasses.asdict(self)
        del d["seeds"]
        d["values"], d["modes"] = list(self.values), list(self.modes)
        d["field_size"] = list(self.field_size)
        return d

    def to_dict(self):
        """The study as JSON data (`identity` and the seed count).

        Returns
        -------
        dict
        """
        return {**self.identity(), "seeds": self.seeds}


def study_spec(kind, *, values=None, modes=None, seeds=10, **settings):
    """A `StudySpec` with the report's settings of `kind`, any of them overridden, checked.

    Parameters
    ----------
    kind : {'w', 'n-obstacles', 'obstacle-radius', 'obstacle-speed'}
        The study.
    values : sequence, optional
        Its points (default: the report's range).
    modes : sequence of str, optional
        Planner modes (default: ``('complete',)``; ``('report', 'complete')``
        for ``'obstacle-radius'``).
    seeds : int
        Random fields per point and mode.
    **settings
        Any other field of `StudySpec` (``radius``, ``w``, ``n_obstacles``,
        ``rad_scale``, ``field_size``, ``cross_check``, ``boundary_speed``, ``turns``).

    Returns
    -------
    StudySpec

    Raises
    ------
    ValueError, TypeError
        A bad argument, named, before any solving.
    """
    if kind not in KINDS:
        raise ValueError(f"`kind` must be one of {KINDS}, got {kind!r}.")
    known = {f.name for f in dataclasses.fields(StudySpec)} - {"kind", "values", "modes", "seeds"}
    unknown = sorted(set(settings) - known)
    if unknown:
        raise TypeError(f"study_spec() got unknown setting(s) {unknown}; known: {sorted(known)}.")
    merged = {**DEFAULTS[kind], **{k: v for k, v in settings.items() if v is not None}}
    if values is not None:
        merged["values"] = values
    if modes is not None:
        merged["modes"] = modes
    spec = StudySpec(kind=kind, seeds=seeds, **merged)
    return _checked(spec)


def _checked(spec):
    """`spec` with every setting checked and normalised (tuples, floats, ints)."""
    seeds = integer("seeds", spec.seeds, low=1, high=MAX_RUNS)
    modes = tuple(spec.modes) if not isinstance(spec.modes, str) else (spec.modes,)
    if not modes or any(m not in MODES for m in modes) or len(set(modes)) != len(modes):
        raise ValueError(f"`modes` must be distinct names from {MODES}, got {spec.modes!r}.")
    if isinstance(spec.values, (str, bytes)) or not hasattr(spec.values, "__len__") \
            or len(spec.values) == 0:
        raise ValueError(f"`values` must be a non-empty sequence, got {spec.values!r}.")
    check = {"w": lambda k, v: weight(v, name=k),
             "n-obstacles": lambda k, v: integer(k, v, low=0, high=1000),
             "obstacle-radius": lambda k, v: real(k, v, low=0.0, low_open=True),
             "obstacle-speed": lambda k, v: real(k, v, low=0.0)}[spec.kind]
    values = tuple(check(f"values[{i}]", v) for i, v in enumerate(spec.values))
    if len(set(values)) != len(values):
        raise ValueError(f"`values` must be distinct, got {list(values)!r}.")
    width, height = (real(f"field_size[{i}]", v, low=0.0, low_open=True)
                     for i, v in enumerate(_pair("field_size", spec.field_size)))
    if spec.turns not in TURNS:
        raise ValueError(f"`turns` must be 'straight' or 'optimal', got {spec.turns!r}.")
    if spec.kind == "obstacle-speed" and spec.turns != "optimal":
        raise ValueError(f"`turns` must be 'optimal' in study 'obstacle-speed' (moving discs "
                         f"take no straight connectors), got {spec.turns!r}.")
    if spec.cross_check not in CROSS_CHECKS:
        raise ValueError(f"`cross_check` must be one of {CROSS_CHECKS}, got {spec.cross_check!r}.")
    out = dataclasses.replace(
        spec, values=values, modes=modes, seeds=seeds,
        radius=real("radius", spec.radius, low=0.0, low_open=True),
        w=weight(spec.w), n_obstacles=integer("n_obstacles", spec.n_obstacles, low=0, high=1000),
        rad_scale=real("rad_scale", spec.rad_scale, low=0.0, low_open=True),
        field_size=(width, height),
        boundary_speed=real("boundary_speed", spec.boundary_speed, low=0.0))
    n = len(values) * len(modes) * seeds
    if n > MAX_RUNS:
        raise ValueError(f"the study has {n} runs, more than {MAX_RUNS}: fewer `seeds` or `values`.")
    return out


def _pair(name, value):
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"`{name}` must be (width, height), got {value!r}.")
    return value


def moving_discs(discs, speed, seed):
    """The discs moving at ``speed``, each in its own direction, drawn from ``seed``.

    The directions are uniform on the circle, one per disc, from the generator
    ``numpy.random.default_rng([seed, 1])`` (a stream apart from the field's
    draw): the same field has the same directions at every speed, and at
    speed 0 its discs are at rest.

    Parameters
    ----------
    discs : sequence of Circle
        At rest (the field's draw).
    speed : float
        ``>= 0``.
    seed : int

    Returns
    -------
    tuple of Circle
    """
    import math

    import numpy as np

    from ..ocp.problem import Circle

    angles = np.random.default_rng([int(seed), 1]).uniform(0.0, 2 * math.pi, len(discs))
    return tuple(Circle(d.x, d.y, d.r, velocity=(speed * math.cos(a), speed * math.sin(a)))
                 for d, a in zip(discs, angles))


def run_inputs(spec, key):
    """The inputs of one run: the keyword arguments of `plan_coverage` and the field.

    Parameters
    ----------
    spec : StudySpec
    key : RunKey

    Returns
    -------
    dict
        ``field``, ``radius``, ``obstacles`` and ``w``, ``mode``,
        ``cross_check``, ``boundary_speed``, ``turns``.

    Raises
    ------
    ValueError
        The discs of this run cannot be placed in the field (a radius too
        large for it), named.
    """
    from ..coverage.field import Field, random_obstacles

    field = Field.rectangle(*spec.field_size)
    w, n = spec.w, spec.n_obstacles
    draw = {"rad_scale": spec.rad_scale}
    if spec.kind == "w":
        w = key.value
    elif spec.kind == "n-obstacles":
        n = key.value
    elif spec.kind == "obstacle-radius":
        draw = {"radius": key.value}
    try:
        obstacles = random_obstacles(field, n, seed=key.seed, **draw)
    except ValueError as exc:
        raise ValueError(f"`values[{key.point}]` = {key.value!r}, seed {key.seed}: {exc}") from None
    if spec.kind == "obstacle-speed":
        obstacles = moving_discs(obstacles, key.value, key.seed)
    return {"field": field, "radius": spec.radius, "obstacles": obstacles, "w": w,
            "mode": key.mode, "cross_check": spec.cross_check,
            "boundary_speed": spec.boundary_speed, "turns": spec.turns}
