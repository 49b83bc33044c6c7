"""Every figure of the package, one module per kind (matplotlib imported lazily, no pyplot).

* `common`: what they share: a pyplot-free figure, axes in full values
  (`no_offsets`), atomic saving, the formats and the modes' colours;
* `plan`: the figures of a coverage plan: coverage, cumulative totals,
  states and controls, costates and ``H(t)``, the cells (`save_figures`);
* `slice`: the figures of one slice: indirect against direct, the costate
  jumps of a constrained extremal;
* `modes`: both planner modes of one field side by side (``modes.png``);
* `study`: a parameter study in the layout of the report's Figs. 15-17;
* `animation`: the robot along a plan's trajectory (GIF or MP4).

Importing this package or any of its modules imports no matplotlib.
"""
