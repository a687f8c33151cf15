"""Figures of a :class:`~slipplan.verification.verify.VerificationReport` (no pyplot state)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from slipplan.verification.verify import VerificationReport

__all__ = ["utilisation_figure"]

_COLOURS = {"left": "tab:blue", "right": "tab:orange"}


def utilisation_figure(report: VerificationReport) -> Figure:
    """Friction utilisation and angle margin of each foot over time.

    Top: ``|f_t| / (mu f_n)`` per foot while it is on the ground, the cone's edge at 1, slip
    samples marked with crosses. Bottom: the angle margin ``arctan(mu) - angle(leg, normal)``
    in degrees (negative slips). Gaps in a curve are samples out of contact.
    """
    from slipplan.model.contact import ContactState

    fig = Figure(figsize=(8.0, 5.0), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    t = report.times_s
    for i, foot in enumerate(("left", "right")):
        colour = _COLOURS[foot]
        top.plot(t, report.utilisation[:, i], color=colour, label=f"{foot} foot")
        bottom.plot(t, np.degrees(report.angle_margin_rad[:, i]), color=colour, label=foot)
        slip = report.state[:, i] == ContactState.SLIP
        if np.any(slip):
            top.plot(t[slip], report.utilisation[slip, i], "x", color=colour, ms=4)
    top.axhline(1.0, color="k", ls="--", lw=1.0, label="cone edge (slip above)")
    top.set_ylabel("utilisation |f_t| / (mu f_n)")
    top.set_title(f"{report.verdict}: {report.surface}")
    top.legend(loc="upper right", fontsize="small")
    bottom.axhline(0.0, color="k", ls="--", lw=1.0)
    bottom.set_ylabel("angle margin (deg)")
    bottom.set_xlabel("time (s)")
    return fig
