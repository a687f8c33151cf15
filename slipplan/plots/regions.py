"""Figure 6 of the paper: stick/slip regions of the hip, one panel per (D, mu).

Light grey: the COM cannot be placed there (leg length, or not between the feet); dark grey:
both feet stick; black: at least one foot slips. Axes in mm, foot 1 at x = 0. The figure is a
:class:`matplotlib.figure.Figure` built without pyplot; save it with ``fig.savefig(path)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from slipplan.model.regions import Region, RegionMap

#: Colours of UNREACHABLE, STICK and SLIP (the paper's light grey, dark grey, black).
REGION_COLOURS = ("#d4d4d4", "#5a5a5a", "#000000")
REGION_NAMES = (
    "unreachable (leg length / COM not between the feet)",
    "stick (both feet)",
    "slip (a foot slips)",
)


def figure6(maps: Sequence[Sequence[RegionMap]], *, panel_size_in: float = 2.6) -> Figure:
    """Draw region maps as a grid of panels: ``maps[row][col]``, e.g. rows = mu, cols = D.

    Args:
        maps: Rows of :class:`~slipplan.model.regions.RegionMap`, all rows of equal length.
        panel_size_in: Width of one panel (inches).

    Returns:
        The figure, with a title per panel and a legend.
    """
    n_rows = len(maps)
    n_cols = len(maps[0]) if n_rows else 0
    if n_rows == 0 or n_cols == 0 or any(len(row) != n_cols for row in maps):
        from slipplan.errors import ParameterError

        raise ParameterError("maps", f"{n_rows} rows", "a non-empty rectangular grid of maps")
    cmap = ListedColormap(REGION_COLOURS)
    fig = Figure(
        figsize=(panel_size_in * n_cols + 0.4, panel_size_in * 1.15 * n_rows + 0.8),
        constrained_layout=True,
    )
    axes = fig.subplots(n_rows, n_cols, squeeze=False, sharey=True)
    for r, row in enumerate(maps):
        for c, m in enumerate(row):
            ax = axes[r][c]
            step_mm = 1e3 * (m.h_m[1] - m.h_m[0]) if m.h_m.size > 1 else 1.0
            extent = (
                1e3 * m.x_m[0] - step_mm / 2,
                1e3 * m.x_m[-1] + step_mm / 2,
                1e3 * m.h_m[0] - step_mm / 2,
                1e3 * m.h_m[-1] + step_mm / 2,
            )
            ax.imshow(
                m.labels,
                origin="lower",
                extent=extent,
                cmap=cmap,
                vmin=-0.5,
                vmax=2.5,
                interpolation="nearest",
                aspect="equal",
            )
            ax.plot([0.0, 1e3 * m.D_m], [0.0, 0.0], "v", color="tab:red", ms=5, clip_on=False)
            ax.set_title(f"D = {1e3 * m.D_m:g} mm, \u03bc = {m.mu:g}", fontsize=9)
            if r == n_rows - 1:
                ax.set_xlabel("hip x (mm), feet at 0 and D")
            if c == 0:
                ax.set_ylabel("hip height h (mm)")
            ax.tick_params(labelsize=7)
    handles = [
        Patch(facecolor=REGION_COLOURS[int(k)], edgecolor="0.3", label=REGION_NAMES[int(k)])
        for k in Region
    ]
    handles.append(
        ax.plot([], [], "v", color="tab:red", ms=5, label="feet")[0]  # legend entry only
    )
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    fig.suptitle("Stick/slip regions of the hip (paper's Figure 6, Algorithm 1)", fontsize=11)
    return fig


def shared_margins_m(D_values_m: Sequence[float] | np.ndarray, pad_m: float = 0.01) -> list[float]:
    """Grid margins that give every panel the same x span (the widest D plus ``pad_m``)."""
    widest = float(np.max(D_values_m))
    return [(widest - float(d)) / 2.0 + pad_m for d in D_values_m]
