"""Colours and titles shared by every figure, so a foot or a quantity looks the same in all."""

from __future__ import annotations

__all__ = ["FOOT_COLOURS", "UTILISATION_CMAP", "problem_title"]

#: One colour per foot in every figure (colour-blind safe Tableau pair).
FOOT_COLOURS = {"left": "tab:blue", "right": "tab:orange"}
#: Colour map of friction utilisation ``|f_t| / (mu f_n)``: green sticks easily, red at the edge.
UTILISATION_CMAP = "RdYlGn_r"


def problem_title(name: str | None, mu_values: object = None) -> str:
    """``"<name>, mu 0.5"`` (or ``"mu 0.25-0.5"`` for several), the start of every title."""
    import numpy as np

    label = name or "unnamed problem"
    if mu_values is None:
        return label
    mu = np.asarray(mu_values, dtype=float).ravel()
    mu = mu[np.isfinite(mu)]
    if mu.size == 0:
        return label
    lo, hi = float(mu.min()), float(mu.max())
    text = f"mu {lo:g}" if np.isclose(lo, hi) else f"mu {lo:g}-{hi:g}"
    return f"{label}, {text}"
