"""The atlas's figure: maps of the best gait's step length and required mu over the cells."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from slipplan.atlas.spec import AtlasSpec

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Axis labels of the surface keys (the figure shows lengths in mm).
_LABELS = {"mu": "mu", "slope_deg": "slope (deg, + uphill)", "stair_height_m": "riser (mm)"}


def atlas_figure(spec: AtlasSpec, cells: Sequence[dict[str, Any]]) -> Figure:
    """Two maps over mu (x) and the slope or riser height (y): the best gait's longest step
    (mm) and its required mu, with each cell's value written in it (``-``: no verified gait).
    In an atlas whose gaits were replayed (the spec's ``replay``) the maps show the best
    replay-confirmed gait and a ``*`` marks the cells whose best verified gait did not walk.

    Returns:
        A matplotlib Figure (the caller saves and closes it).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np

    surface = dict(spec.surface)
    mus = list(surface["mu"])
    y_key = next((k for k in ("slope_deg", "stair_height_m") if k in surface), None)
    ys = list(surface[y_key]) if y_key else [0.0]
    step = np.full((len(ys), len(mus)), np.nan)
    need = np.full((len(ys), len(mus)), np.nan)
    moved = np.zeros((len(ys), len(mus)), dtype=bool)
    for cell in cells:
        i = ys.index(cell[y_key]) if y_key else 0
        j = mus.index(cell["mu"])
        step[i, j] = 1e3 * cell["longest_step_m"]
        need[i, j] = cell["required_mu"]
        moved[i, j] = spec.replay and cell["best_job"] != cell["best_verified_job"]
    figure, axes = plt.subplots(1, 2, figsize=(10, 1.2 + 0.55 * len(ys) + 2.2), squeeze=True)
    panels = (
        (axes[0], step, "longest step of the best gait (mm)", "viridis", "{:.0f}"),
        (axes[1], need, "its required mu", "magma_r", "{:.2f}"),
    )
    y_scale = 1e3 if y_key == "stair_height_m" else 1.0
    for ax, values, title, cmap, fmt in panels:
        masked = np.ma.masked_invalid(values)
        colours = plt.get_cmap(cmap).with_extremes(bad="0.85")
        image = ax.imshow(masked, origin="lower", aspect="auto", cmap=colours)
        figure.colorbar(image, ax=ax, shrink=0.85)
        for (i, j), value in np.ndenumerate(values):
            empty = math.isnan(value)
            text = ("-" if empty else fmt.format(value)) + ("*" if moved[i, j] else "")
            red, green, blue, _ = (0.85, 0.85, 0.85, 1.0) if empty else image.to_rgba(value)
            light = 0.299 * red + 0.587 * green + 0.114 * blue > 0.5  # perceived brightness
            colour = "black" if light else "white"
            ax.text(j, i, text, ha="center", va="center", fontsize=8, color=colour)
        ax.set_xticks(range(len(mus)), [f"{m:g}" for m in mus])
        ax.set_yticks(range(len(ys)), [f"{y * y_scale:g}" for y in ys])
        ax.set_xlabel("surface mu")
        ax.set_ylabel(_LABELS[y_key] if y_key else "")
        ax.set_title(title, fontsize=10)
    title = f"{spec.path.name}: best verified gait per surface ({spec.criterion})"
    if spec.replay:
        title = (
            f"{spec.path.name}: best verified gait that walks in the MuJoCo replay per surface "
            f"({spec.criterion}; *: verify's best slipped or fell there)"
        )
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    return figure
