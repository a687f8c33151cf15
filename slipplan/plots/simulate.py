"""Figure of a :class:`~slipplan.verification.simulate.SimReport` (no pyplot state)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from slipplan.verification.simulate.report import SimReport

__all__ = ["report_figure"]

_COLOURS = {"left": "tab:blue", "right": "tab:orange"}


def report_figure(report: SimReport) -> Figure:
    """Three panels: slide per stance phase (replay, control, threshold), the force ratio
    ``|F_t|/F_n`` of each foot over time against mu, and the peak torque of each joint against
    its effort limit."""
    from slipplan.verification.simulate.report import SLIP_MARGIN_M

    fig = Figure(figsize=(9.0, 8.0), layout="constrained")
    ax_slide, ax_ratio, ax_torque = fig.subplots(3, 1)
    phases = report.metrics.phases
    x = np.arange(len(phases))
    slides = np.array([p.slide_m for p in phases]) * 1e3
    colours = [_COLOURS[p.foot] for p in phases]
    ax_slide.bar(x - 0.2, slides, 0.4, color=colours, label="replay")
    if report.control is not None:
        base = np.array([p.slide_m for p in report.control.phases][: len(phases)]) * 1e3
        base = np.pad(base, (0, len(phases) - base.size), constant_values=np.nan)
        ax_slide.bar(x + 0.2, base, 0.4, color="0.6", label=f"control, mu {report.control_mu:g}")
        ax_slide.plot(x, base + SLIP_MARGIN_M * 1e3, "k_", ms=14, label="slip threshold")
    ax_slide.set_xticks(x, [f"{p.foot[0].upper()} {p.t_start_s:.1f}s" for p in phases],
                        fontsize="x-small", rotation=45)  # fmt: skip
    ax_slide.set_ylabel("stance slide (mm)")
    ax_slide.set_title(f"simulation: {report.verdict} ({report.surface})")
    ax_slide.legend(fontsize="small")
    series = report.series or {}
    if series:
        t = np.asarray(series["times_s"])
        ratio, mu = np.asarray(series["ratio"]), np.asarray(series["mu"])
        for i, foot in enumerate(("left", "right")):
            ax_ratio.plot(t, ratio[:, i], color=_COLOURS[foot], label=f"{foot} |Ft|/Fn")
            ax_ratio.plot(t, mu[:, i], color=_COLOURS[foot], ls="--", lw=1.0)
        ax_ratio.set_xlabel("time (s)")
        ax_ratio.legend(fontsize="small", title="dashed: mu under the sole")
    ax_ratio.set_ylabel("|F_t| / F_n")
    names = list(report.metrics.torque_ratio)
    values = [report.metrics.torque_ratio[n] for n in names]
    ax_torque.bar(np.arange(len(names)), values, color="tab:green")
    ax_torque.axhline(1.0, color="k", ls="--", lw=1.0, label="URDF effort limit")
    ax_torque.set_xticks(np.arange(len(names)), names, rotation=90, fontsize="x-small")
    ax_torque.set_ylabel("peak |torque| / limit")
    ax_torque.legend(fontsize="small")
    return fig
