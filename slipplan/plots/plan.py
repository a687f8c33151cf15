"""Figures of a :class:`~slipplan.planner.result.Plan`: side view, top view, friction utilisation.

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (no global
state, no backend switch); save it with ``fig.savefig(path)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from slipplan.planner.result import Plan

SIDE_COLOURS = {"left": "tab:blue", "right": "tab:red"}


def side_view(plan: Plan) -> Figure:
    """Terrain profile (at the path's mean y), footholds and COM height against x."""
    fig = Figure(figsize=(8, 3.5), constrained_layout=True)
    ax = fig.add_subplot()
    com = plan.com_m
    feet = np.array([f.position_m for f in plan.footholds])
    x_lo = min(com[:, 0].min(), feet[:, 0].min()) - 0.05
    x_hi = max(com[:, 0].max(), feet[:, 0].max()) + 0.05
    if plan.problem is not None:
        xs = np.linspace(x_lo, x_hi, 400)
        y = float(np.mean(com[:, 1]))
        x_min, x_max, y_min, y_max = plan.problem.terrain.bounds()
        xs = xs[(xs >= x_min) & (xs <= x_max)]
        zs = plan.problem.terrain.height(xs, np.full_like(xs, min(max(y, y_min), y_max)))
        ax.fill_between(xs, zs, zs.min() - 0.02, color="0.85", label="terrain")
        ax.plot(xs, zs, color="0.4", lw=1)
    ax.plot(com[:, 0], com[:, 2], color="k", lw=1.5, label="COM")
    for side, colour in SIDE_COLOURS.items():
        pts = feet[[f.side == side for f in plan.footholds]]
        ax.plot(pts[:, 0], pts[:, 2], "v", color=colour, ms=7, label=f"{side} foothold")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title("Side view: COM height and footholds")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="lower right", fontsize=8)
    return fig


def top_view(plan: Plan) -> Figure:
    """Footholds seen from above, coloured by the mu under them, with the COM path and the
    friction patches."""
    fig = Figure(figsize=(8, 4), constrained_layout=True)
    ax = fig.add_subplot()
    feet = np.array([f.position_m for f in plan.footholds])
    mu = np.array([f.mu for f in plan.footholds])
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
    for side, marker in (("left", "^"), ("right", "v")):
        sel = np.array([f.side == side for f in plan.footholds])
        art = ax.scatter(
            feet[sel, 0],
            feet[sel, 1],
            c=mu[sel],
            cmap="viridis",
            norm=norm,
            marker=marker,
            s=70,
            edgecolors="k",
            label=f"{side} foothold",
        )
    for i, f in enumerate(plan.footholds):
        ax.annotate(str(i), f.position_m[:2], textcoords="offset points", xytext=(4, 4), fontsize=7)
    fig.colorbar(art, ax=ax, label="mu under the foot")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Top view: footholds coloured by mu")
    pts = np.vstack([feet[:, :2], plan.com_m[:, :2]])
    ax.set_xlim(pts[:, 0].min() - 0.05, pts[:, 0].max() + 0.05)
    ax.set_ylim(pts[:, 1].min() - 0.05, pts[:, 1].max() + 0.05)
    ax.set_aspect("equal", adjustable="box")
    ax.legend(loc="upper right", fontsize=8)
    return fig


def utilisation(plan: Plan) -> Figure:
    """Friction utilisation ``|f_t| / (mu f_n)`` of each foot over time (1 = slip)."""
    fig = Figure(figsize=(8, 3), constrained_layout=True)
    ax = fig.add_subplot()
    for side, colour in SIDE_COLOURS.items():
        ax.plot(plan.times_s, plan.utilisation[side], color=colour, lw=1.5, label=side)
    ax.axhline(1.0, color="k", ls="--", lw=1, label="slip (utilisation 1)")
    if plan.problem is not None:
        limit = 1.0 / plan.problem.model.safety_factor
        ax.axhline(limit, color="0.5", ls=":", lw=1, label=f"planned limit {limit:.3g}")
    ax.set_ylim(0.0, 1.1)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("friction utilisation")
    ax.set_title("Friction utilisation per contact")
    ax.legend(loc="lower right", fontsize=8)
    return fig


def all_figures(plan: Plan) -> dict[str, Figure]:
    """The plan's figures by file stem: ``side``, ``top``, ``utilisation``."""
    return {"side": side_view(plan), "top": top_view(plan), "utilisation": utilisation(plan)}
