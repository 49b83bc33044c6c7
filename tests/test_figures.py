"""Properties of the figures: what a reader needs to read them, measured on the figures.

The per-slice overlays carry a colour scale by sweep and a title; the cells'
numbers stay off the discs and off each other; every path drawn with discs
is on equal axes, so a disc is round; the texts count in the right number.
Small plans (a 4 x 4 field, and the holed 10 x 10 field at r = 0.5, no
cross-check) keep this fast.
"""

import pytest
from shapely.geometry import Point, box

import pontryagin_cov as pc
from pontryagin_cov._text import plural
from pontryagin_cov.ocp.problem import Circle
from pontryagin_cov.viz.plan import (LABEL_REACH, cell_label_points, plot_cells,
                                     plot_costates_hamiltonian, plot_coverage,
                                     plot_states_controls)
from pontryagin_cov.viz.slice import plot_costate_jumps
from conftest import no_package_warning

SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]
HOLE = [(3.5, 3.5), (6.5, 3.5), (6.5, 6.5), (3.5, 6.5)]
#: The holed field of tests/test_cells.py; disc 1 sits where the second cell's
#: number used to be written (its representative point).
HOLED_DISCS = [Circle(1.7, 2.2, 0.2), Circle(8.2, 5.1, 0.2), Circle(5.3, 8.4, 0.15)]


@pytest.fixture(scope="module")
def small_plan():
    with no_package_warning():
        return pc.plan_coverage(pc.Field.rectangle(4, 4), 0.5, [Circle(2.0, 1.4, 0.2)],
                                cross_check=None)


@pytest.fixture(scope="module")
def cells_plan():
    with no_package_warning():
        return pc.plan_coverage(pc.Field(SQUARE, holes=[HOLE]), 0.5, HOLED_DISCS,
                                cross_check=None)


def _drawn(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    return fig


@pytest.mark.parametrize("plot, what", [(plot_states_controls, "states and controls"),
                                        (plot_costates_hamiltonian, "costates")])
def test_slice_overlays_have_a_sweep_colour_scale_and_a_title(small_plan, plot, what):
    from matplotlib.collections import LineCollection

    fig = _drawn(plot(small_plan))
    assert fig._suptitle.get_text().startswith(f"{what}")
    assert "of 4 sweeps" in fig._suptitle.get_text()
    bars = [ax for ax in fig.axes if ax.get_ylabel() == "sweep"]
    assert len(bars) == 1
    # every panel's lines carry their sweep numbers, 1..4, mapped to distinct colours
    panels = [ax for ax in fig.axes if ax.get_visible() and ax is not bars[0]]
    for ax in panels:
        (lines,) = [c for c in ax.collections if isinstance(c, LineCollection)]
        assert list(lines.get_array()) == [1, 2, 3, 4]
        colours = lines.get_colors()
        assert len({tuple(c) for c in colours}) == 4
    ticks = [float(t.get_text().replace("\N{MINUS SIGN}", "-"))
             for t in bars[0].get_yticklabels() if t.get_text()]
    assert ticks and all(t == int(t) for t in ticks)


def test_overlay_of_chosen_slices_says_how_many_of_all(small_plan):
    fig = plot_states_controls(small_plan, slices=[1])
    assert "of 1 of 4 sweeps" in fig._suptitle.get_text()


def test_cell_labels_avoid_the_discs_and_each_other(cells_plan):
    fig = plot_cells(cells_plan)
    (ax,) = fig.axes
    labels = sorted((t for t in ax.texts if t.get_text().isdigit()),
                    key=lambda t: int(t.get_text()))
    reach = LABEL_REACH * 10.0
    cells = [cells_plan.layout.decomposition.cells[c["cell"]] for c in cells_plan.cells]
    assert len(labels) == len(cells) == 4
    points = [Point(*t.get_position()) for t in labels]
    for cell, p in zip(cells, points):
        assert cell.contains(p)
        for d in cells_plan.obstacles:
            # the number and its arrow (half-length reach) clear every disc
            assert p.distance(Point(d.x, d.y)) > d.r + reach * (1 - 1e-3)
    for i, p in enumerate(points):
        for q in points[:i]:
            assert p.distance(q) >= 2 * reach * (1 - 1e-3)
    # the second cell's representative point, where its number was, is on a disc
    assert cells[1].representative_point().distance(Point(8.2, 5.1)) < 0.2 + reach


def test_cell_label_point_gives_up_margins_before_leaving_its_cell():
    cell = box(0, 0, 2, 1)
    # a disc on the centre: the label goes to the free end, clear of the disc
    (p,) = cell_label_points([cell], [Circle(0.6, 0.5, 0.2)], 0.3)
    assert cell.contains(p) and p.distance(Point(0.6, 0.5)) > 0.5 and p.x > 1.0
    # a disc that fills the cell but for its corners, and a second label on the first one:
    # each point still lies inside its cell, and off the disc where the cell has room
    tight = cell_label_points([box(0, 0, 1, 1), box(0, 0, 1, 1)], [Circle(0.5, 0.5, 0.6)], 0.3)
    for p in tight:
        assert box(0, 0, 1, 1).contains(p) and p.distance(Point(0.5, 0.5)) > 0.6
    (p,) = cell_label_points([box(0, 0, 1, 1)], [Circle(0.5, 0.5, 2.0)], 0.3)
    assert box(0, 0, 1, 1).contains(p)  # covered by the disc: the cell's own pole


def test_path_panels_are_on_equal_axes_so_a_disc_is_round(obstacle_slice, small_plan):
    from matplotlib.patches import Circle as CirclePatch

    from pontryagin_cov.ocp.indirect import solve_indirect

    with no_package_warning():
        exact = solve_indirect(obstacle_slice)
    fig = _drawn(plot_costate_jumps(exact, None, obstacle_slice))
    ax = fig.axes[0]
    assert ax.get_title().startswith("path") and ax.get_aspect() == 1.0
    (disc,) = [p for p in ax.patches if isinstance(p, CirclePatch)]
    extent = disc.get_window_extent()
    assert extent.width == pytest.approx(extent.height, rel=0.02)
    assert extent.height > 20  # pixels: a disc, not a dot
    x0, x1 = ax.get_xlim()
    assert x0 <= 0 and x1 >= 10  # the whole path
    for fig in (plot_coverage(small_plan), plot_cells(pc.plan_coverage(
            pc.Field([(0, 0), (6, 0), (6, 3), (3, 3), (3, 6), (0, 6)]), 0.5, cross_check=None))):
        assert fig.axes[0].get_aspect() == 1.0


def test_figure_texts_count_in_the_right_number(small_plan, cells_plan):
    assert [plural(n, "seed") for n in (0, 1, 2)] == ["0 seeds", "1 seed", "2 seeds"]
    assert plural(1, "child", "children") == "1 child" and plural(3, "child", "children") == \
        "3 children"
    assert plot_coverage(small_plan).axes[0].get_title().startswith("4 sweeps, 1 obstacle:")
    assert plot_cells(cells_plan).axes[0].get_title().startswith(
        "4 cells (exact order), 3 transfers:")


def test_saved_figures_have_no_axis_offset(tmp_path):
    from matplotlib.figure import Figure

    from pontryagin_cov.viz.common import no_offsets, save_figure

    fig = Figure()
    ax = fig.add_subplot()
    ax.plot([0, 1, 2], [99.251, 99.252, 99.253])
    _drawn(fig)
    assert ax.yaxis.get_offset_text().get_text() != ""  # matplotlib's default: "+9.925e1"
    save_figure(fig, tmp_path / "f.png", "png")
    assert ax.yaxis.get_offset_text().get_text() == ""
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert any(lab.startswith("99.25") for lab in labels), labels
    assert no_offsets(fig) is fig
