"""The figures a newcomer looks at: titled with the problem and mu, legends outside the
data, one colour per foot everywhere, the side view fitted to the walk, the top view's
colourbar as tall as its axes and its numbers apart."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba

from slipplan.pipeline import default_problem
from slipplan.planner import plan
from slipplan.plots.plan import all_figures
from slipplan.plots.style import FOOT_COLOURS, problem_title
from slipplan.plots.verify import utilisation_figure


@pytest.fixture(scope="module")
def planned():
    return plan(default_problem())


@pytest.fixture(scope="module")
def figures(planned):
    figs = all_figures(planned)
    for fig in figs.values():
        FigureCanvasAgg(fig).draw()  # lay out, so extents are final
    return figs


def _overlap(a, b) -> float:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


def test_problem_title_names_the_problem_and_its_mu() -> None:
    assert problem_title("flat_ice", [0.25, 0.25]) == "flat_ice, mu 0.25"
    assert problem_title("mixed", [0.9, 0.25, 0.5]) == "mixed, mu 0.25-0.9"
    assert problem_title(None) == "unnamed problem"


def test_every_plan_figure_is_titled_and_keeps_its_legend_off_the_data(figures) -> None:
    for stem, fig in figures.items():
        ax = fig.axes[0]
        assert ax.get_title().startswith("default_wood, mu 0.5:"), stem
        (legend,) = fig.legends
        renderer = fig.canvas.get_renderer()
        assert _overlap(legend.get_window_extent(renderer), ax.get_window_extent(renderer)) == 0


def test_feet_have_one_colour_in_every_figure(planned, figures) -> None:
    side = {line.get_label(): line for line in figures["side"].axes[0].get_lines()}
    assert to_rgba(side["left foothold"].get_markerfacecolor()) == to_rgba(FOOT_COLOURS["left"])
    assert to_rgba(side["right foothold"].get_markeredgecolor()) == to_rgba(FOOT_COLOURS["right"])
    # left and right footholds at the same x are told apart by marker and size
    assert side["left foothold"].get_marker() != side["right foothold"].get_marker()
    util = {line.get_label(): line for line in figures["utilisation"].axes[0].get_lines()}
    for foot in ("left", "right"):
        assert to_rgba(util[f"{foot} foot"].get_color()) == to_rgba(FOOT_COLOURS[foot])
    assert "|f_t| / (mu f_n)" in figures["utilisation"].axes[0].get_ylabel()


def test_the_verification_figure_uses_the_same_colours_and_names_the_problem(
    tmp_path, planned
) -> None:
    from slipplan.motion.ik import to_joints
    from slipplan.motion.targets import targets_from_plan
    from slipplan.verification.anchor import verification_anchor_m
    from slipplan.verification.verify import verify

    problem = planned.problem
    joints = to_joints(targets_from_plan(planned, terrain=problem.terrain))
    report = verify(
        joints,
        (problem.terrain, problem.friction),
        anchor_xy_m=verification_anchor_m(planned, joints.contacts)[:2],
    )
    fig = utilisation_figure(report, name=problem.name)
    top = fig.axes[0]
    assert top.get_title() == "default_wood, mu 0.5: verified from the joint angles (wrench model)"
    colours = {line.get_label(): to_rgba(line.get_color()) for line in top.get_lines()}
    for foot in ("left", "right"):
        assert colours[f"{foot} foot"] == to_rgba(FOOT_COLOURS[foot])
    assert "Flat" not in report.surface and report.surface == "flat, mu 0.5"


def test_side_view_spans_the_walk_and_marks_start_and_goal(planned, figures) -> None:
    ax = figures["side"].axes[0]
    goal_x = planned.problem.goal.position_m[0]  # the walk ends at it, within its tolerance
    xs = np.concatenate(
        [planned.com_m[:, 0], [f.position_m[0] for f in planned.footholds], [goal_x]]
    )
    lo, hi = ax.get_xlim()
    assert lo == pytest.approx(xs.min() - 0.05) and hi == pytest.approx(xs.max() + 0.05)
    labels = {line.get_label() for line in ax.get_lines()}
    assert {"start COM", "goal x"} <= labels


def test_top_view_colourbar_is_as_tall_as_the_axes_and_numbers_are_apart(planned, figures):
    fig = figures["top"]
    ax = fig.axes[0]
    (cax,) = ax.child_axes  # the colourbar, inset at the axes' full height
    renderer = fig.canvas.get_renderer()
    a, c = ax.get_window_extent(renderer), cax.get_window_extent(renderer)
    assert c.y0 == pytest.approx(a.y0, abs=1.0) and c.y1 == pytest.approx(a.y1, abs=1.0)
    boxes = [t.get_window_extent(renderer) for t in ax.texts if t.get_text()[0].isdigit()]
    numbers = [t.get_text() for t in ax.texts if t.get_text()[0].isdigit()]
    # every foothold is numbered once, and no two labels overlap
    listed = sorted(int(n) for text in numbers for n in text.split(", "))
    assert listed == list(range(len(planned.footholds)))
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert _overlap(boxes[i], boxes[j]) == 0, (numbers[i], numbers[j])
