"""Figures of a :class:`~slipplan.planner.result.Plan`: side view, top view, friction utilisation.

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (no global
state, no backend switch); save it with ``fig.savefig(path)``. Titles start with the problem's
name and mu; legends sit outside the data; each foot has its colour of
:data:`~slipplan.plots.style.FOOT_COLOURS` in every figure.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from slipplan.plots.style import FOOT_COLOURS, problem_title

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from slipplan.planner.result import Plan

__all__ = ["all_figures", "side_view", "top_view", "utilisation"]

#: Foothold markers: left a filled triangle, right a larger hollow circle, so that both show
#: where the two feet stand at the same x (or at the same place, in an in-place step).
_MARKERS: dict[str, dict[str, Any]] = {
    "left": {"marker": "^", "ms": 7, "mfc": FOOT_COLOURS["left"], "mec": FOOT_COLOURS["left"]},
    "right": {"marker": "o", "ms": 11, "mfc": "none", "mec": FOOT_COLOURS["right"], "mew": 2},
}
#: Margin around the walk in the side and top views (m).
_PAD_M = 0.05


def _title(plan: Plan) -> str:
    name = plan.problem.name if plan.problem is not None else "plan"
    return problem_title(name, [f.mu for f in plan.footholds])


def _goal_xy(plan: Plan) -> tuple[float, float] | None:
    return None if plan.problem is None else tuple(plan.problem.goal.position_m)  # type: ignore[return-value]


def _walk_x_range(plan: Plan) -> tuple[float, float]:
    xs = [plan.com_m[:, 0], np.array([f.position_m[0] for f in plan.footholds])]
    goal = _goal_xy(plan)
    if goal is not None:
        xs.append(np.array([goal[0]]))
    x = np.concatenate(xs)
    return float(x.min()) - _PAD_M, float(x.max()) + _PAD_M


def _start_goal(ax: Axes, plan: Plan, view: str) -> None:
    """Start (the first COM) and goal markers; in the side view the goal is a vertical line."""
    start = plan.com_m[0]
    if view == "side":
        ax.plot(start[0], start[2], "o", mfc="w", mec="k", mew=1.5, ms=8, label="start COM")
    else:
        ax.plot(start[0], start[1], "o", mfc="w", mec="k", mew=1.5, ms=8, label="start COM")
    goal = _goal_xy(plan)
    if goal is None:
        return
    if view == "side":
        ax.axvline(goal[0], color="tab:green", ls="--", lw=1.2, label="goal x")
    else:
        ax.plot(*goal, "*", color="tab:green", ms=13, mec="k", mew=0.5, label="goal")
        ax.add_patch(
            _circle(goal, plan.problem.goal.tolerance_m)  # type: ignore[union-attr]
        )


def _circle(centre: tuple[float, float], radius: float):  # type: ignore[no-untyped-def]
    from matplotlib.patches import Circle

    return Circle(centre, radius, fill=False, ec="tab:green", lw=1, ls=":")


def side_view(plan: Plan) -> Figure:
    """Terrain profile (at the path's mean y), footholds and COM height against x, with the
    start COM and the goal; x spans the walk (axes not to the same scale)."""
    fig = Figure(figsize=(8, 3.5), layout="constrained")
    ax = fig.add_subplot()
    com = plan.com_m
    feet = np.array([f.position_m for f in plan.footholds])
    x_lo, x_hi = _walk_x_range(plan)
    if plan.problem is not None:
        xs = np.linspace(x_lo, x_hi, 400)
        y = float(np.mean(com[:, 1]))
        x_min, x_max, y_min, y_max = plan.problem.terrain.bounds()
        xs = xs[(xs >= x_min) & (xs <= x_max)]
        zs = plan.problem.terrain.height(xs, np.full_like(xs, min(max(y, y_min), y_max)))
        ax.fill_between(xs, zs, zs.min() - 0.02, color="0.85", label="terrain")
        ax.plot(xs, zs, color="0.4", lw=1)
    ax.plot(com[:, 0], com[:, 2], color="k", lw=1.5, label="COM")
    for side, style in _MARKERS.items():
        pts = feet[[f.side == side for f in plan.footholds]]
        ax.plot(pts[:, 0], pts[:, 2], ls="", label=f"{side} foothold", **style)
    _start_goal(ax, plan, "side")
    ax.set_xlim(x_lo, x_hi)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"{_title(plan)}: side view, COM height and footholds", fontsize=10)
    fig.legend(loc="outside right upper", fontsize=8)
    return fig


def _labels_by_place(plan: Plan, tol_m: float = 0.02) -> list[tuple[np.ndarray, str, str]]:
    """One label per place where footholds coincide: (position, "0, 2", side)."""
    groups: list[tuple[np.ndarray, list[int], str]] = []
    for i, f in enumerate(plan.footholds):
        p = np.asarray(f.position_m[:2])
        for pos, members, side in groups:
            if side == f.side and np.linalg.norm(pos - p) < tol_m:
                members.append(i)
                break
        else:
            groups.append((p, [i], f.side))
    return [(pos, ", ".join(map(str, m)), side) for pos, m, side in groups]


def top_view(plan: Plan) -> Figure:
    """Footholds seen from above, coloured by the mu under them and numbered in order, with
    the COM path, the start, the goal and the friction patches."""
    feet = np.array([f.position_m for f in plan.footholds])
    mu = np.array([f.mu for f in plan.footholds])
    pts = np.vstack([feet[:, :2], plan.com_m[:, :2]])
    goal = _goal_xy(plan)
    if goal is not None:
        pts = np.vstack([pts, goal])
    lo, hi = pts.min(axis=0) - _PAD_M, pts.max(axis=0) + _PAD_M
    # Sized to the walk at one scale (x and y alike), plus room for the colourbar and legend.
    height_in = 4.0
    width_in = float(np.clip(height_in * (hi[0] - lo[0]) / (hi[1] - lo[1]), 3.0, 10.0)) + 3.0
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    ax = fig.add_subplot()
    norm = Normalize(vmin=min(mu.min(), 0.2), vmax=max(mu.max(), 1.0))
    if plan.problem is not None:
        for patch in plan.problem.friction.patches:
            v = np.array((*patch.polygon_m, patch.polygon_m[0]))
            ax.fill(v[:, 0], v[:, 1], color="lightsteelblue", alpha=0.5)
            ax.plot(v[:, 0], v[:, 1], color="steelblue", lw=1)
            inside = v[:-1][np.argmin(np.abs(v[:-1, 1] - feet[:, 1].min()))]
            ax.annotate(
                f"{patch.name} (mu {patch.mu:g})",
                (inside[0], feet[:, 1].min() - 0.03),
                fontsize=8,
                color="steelblue",
            )
    ax.plot(plan.com_m[:, 0], plan.com_m[:, 1], color="k", lw=1, label="COM")
    arts = []
    for side, marker in (("left", "^"), ("right", "v")):
        sel = np.array([f.side == side for f in plan.footholds])
        art = ax.scatter(
            feet[sel, 0],
            feet[sel, 1],
            c=mu[sel],
            cmap="viridis",
            norm=norm,
            marker=marker,
            s=80,
            edgecolors=FOOT_COLOURS[side],
            linewidths=1.8,
            label=f"{side} foothold",
        )
        arts.append(art)
    for pos, text, side in _labels_by_place(plan):
        up = side == "left"  # left labels above the foot, right ones below
        ax.annotate(
            text,
            (float(pos[0]), float(pos[1])),
            textcoords="offset points",
            xytext=(0, 8 if up else -9),
            ha="center",
            va="bottom" if up else "top",
            fontsize=7,
        )
    _start_goal(ax, plan, "top")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    cax = ax.inset_axes((1.03, 0.0, 0.035, 1.0))  # exactly the axes' height
    fig.colorbar(arts[-1], cax=cax, label="mu under the foot")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{_title(plan)}: top view, footholds in order, coloured by mu", fontsize=10)
    fig.legend(loc="outside right upper", fontsize=8)
    return fig


def utilisation(plan: Plan) -> Figure:
    """Friction utilisation ``|f_t| / (mu f_n)`` of each foot over time (1 = slip)."""
    fig = Figure(figsize=(8, 3), layout="constrained")
    ax = fig.add_subplot()
    for side, colour in FOOT_COLOURS.items():
        ax.plot(plan.times_s, plan.utilisation[side], color=colour, lw=1.5, label=f"{side} foot")
    ax.axhline(1.0, color="k", ls="--", lw=1, label="slip (utilisation 1)")
    if plan.problem is not None:
        limit = 1.0 / plan.problem.model.safety_factor
        ax.axhline(limit, color="0.5", ls=":", lw=1, label=f"planned limit {limit:.3g}")
    ax.set_ylim(0.0, 1.1)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("utilisation |f_t| / (mu f_n)")
    ax.set_title(f"{_title(plan)}: planned friction utilisation per foot", fontsize=10)
    fig.legend(loc="outside right upper", fontsize=8)
    return fig


def all_figures(plan: Plan) -> dict[str, Figure]:
    """The plan's figures by file stem: ``side``, ``top``, ``utilisation``."""
    return {"side": side_view(plan), "top": top_view(plan), "utilisation": utilisation(plan)}
