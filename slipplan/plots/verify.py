"""Figures of a :class:`~slipplan.verification.verify.VerificationReport` (no pyplot state)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from slipplan.plots.style import FOOT_COLOURS, problem_title

if TYPE_CHECKING:
    from slipplan.verification.verify import VerificationReport

__all__ = ["utilisation_figure"]


def utilisation_figure(report: VerificationReport, *, name: str | None = None) -> Figure:
    """Friction utilisation and angle margin of each foot over time (and, for the wrench
    model, the CoP margin to the sole edge).

    Top: ``|f_t| / (mu f_n)`` per foot while it is on the ground, the cone's edge at 1, slip
    samples marked with crosses. Middle: the angle margin ``arctan(mu) - angle(force,
    normal)`` in degrees (negative slips). Bottom (wrench model): the distance of each foot's
    centre of pressure to its sole edge in mm, tip samples marked with circles. Gaps in a
    curve are samples out of contact.

    Args:
        report: The verification.
        name: Problem name for the title (default: the report's surface).
    """
    from slipplan.model.contact import ContactState

    cop_margin = report.cop_margin_m if report.model == "wrench" else None
    wrench = cop_margin is not None
    fig = Figure(figsize=(8.0, 7.0 if wrench else 5.0), layout="constrained")
    axes = fig.subplots(3 if wrench else 2, 1, sharex=True)
    top, middle = axes[0], axes[1]
    t = report.times_s
    for i, foot in enumerate(("left", "right")):
        colour = FOOT_COLOURS[foot]
        top.plot(t, report.utilisation[:, i], color=colour, label=f"{foot} foot")
        middle.plot(t, np.degrees(report.angle_margin_rad[:, i]), color=colour, label=foot)
        slip = report.state[:, i] == ContactState.SLIP
        if np.any(slip):
            top.plot(t[slip], report.utilisation[slip, i], "x", color=colour, ms=4)
        if cop_margin is not None:
            margin_mm = 1e3 * cop_margin[:, i]
            axes[2].plot(t, margin_mm, color=colour, label=foot)
            tip = report.tip[:, i]
            if np.any(tip):
                axes[2].plot(t[tip], margin_mm[tip], "o", color=colour, ms=3, mfc="none")
    top.axhline(1.0, color="k", ls="--", lw=1.0, label="cone edge (slip above)")
    top.set_ylabel("utilisation |f_t| / (mu f_n)")
    head = problem_title(name, report.mu) if name else report.surface
    top.set_title(
        f"{head}: {report.verdict} from the joint angles ({report.model} model)", fontsize=10
    )
    top.set_ylim(0.0, max(1.1, float(np.nanmax(report.utilisation, initial=0.0)) + 0.05))
    middle.axhline(0.0, color="k", ls="--", lw=1.0)
    middle.set_ylabel("angle margin (deg)")
    if wrench:
        axes[2].axhline(0.0, color="k", ls="--", lw=1.0)
        axes[2].set_ylabel("CoP margin to sole edge (mm)")
    axes[-1].set_xlabel("time (s)")
    fig.legend(*top.get_legend_handles_labels(), loc="outside right upper", fontsize="small")
    return fig
