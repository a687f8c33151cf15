"""Look up a surface in an atlas table: the best verified gait that is safe there (in an atlas
whose gaits a MuJoCo replay confirmed, the best replay-confirmed one)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from slipplan.errors import NoSafeStep, ParameterError

#: Slopes (degrees) and riser heights (m) closer than this to a grid value match it.
GRID_TOLERANCE = 1e-9


def lookup(
    atlas: str | Path | Sequence[dict[str, Any]],
    mu: float,
    *,
    slope_deg: float | None = None,
    stair_height_m: float | None = None,
) -> dict[str, Any]:
    """The atlas row to use on a surface of friction ``mu`` and the given slope or riser.

    A gait verified on a cell's mu also sticks on any surface with more friction, so every cell
    whose mu is at most ``mu`` and whose slope (or riser) is the given one is safe; of those
    cells' best gaits the one with the largest value of the atlas's criterion is returned
    (ties: the larger mu). Slopes and risers are not interpolated: they must be grid values.
    When the table's gaits were confirmed by a replay (:func:`replay_confirmed`), only cells
    whose best gait the replay confirmed answer; the row's ``confirmed_by`` says which.

    Args:
        atlas: An atlas folder, an ``atlas.parquet`` file, or rows from
            :func:`~slipplan.atlas.table.read_atlas`.
        mu: Friction coefficient of the surface (> 0).
        slope_deg: Slope in degrees (positive uphill), when the atlas has a slope axis
            (default 0).
        stair_height_m: Riser height (m), when the atlas has a riser axis.

    Raises:
        ParameterError: A bad mu, a slope or riser that is not on the grid, or mu below the
            atlas's smallest.
        NoSafeStep: No cell that applies has a verified (or, in a replayed atlas, a
            replay-confirmed) gait.
        DataFileError: The table cannot be read.
    """
    from slipplan.atlas.table import CRITERION_COLUMN, read_atlas

    rows = read_atlas(atlas) if isinstance(atlas, str | Path) else list(atlas)
    if isinstance(mu, bool) or not isinstance(mu, int | float) or not 0.0 < mu < math.inf:
        raise ParameterError("mu", mu, "a finite friction coefficient > 0")
    if not rows:
        raise ParameterError("atlas", "empty", "an atlas table with at least one cell")
    key, value = "slope_deg", slope_deg
    if "stair_height_m" in rows[0]:
        key, value = "stair_height_m", stair_height_m
        if slope_deg not in (None, 0.0):
            raise ParameterError("slope_deg", slope_deg, "none: this atlas is over riser heights")
    elif stair_height_m is not None:
        raise ParameterError("stair_height_m", stair_height_m, "none: this atlas has no risers")
    if key in rows[0]:
        value = 0.0 if value is None else float(value)
        grid = sorted({float(r[key]) for r in rows})
        if not any(abs(g - value) <= GRID_TOLERANCE for g in grid):
            raise ParameterError(key, value, f"one of the atlas's values {grid}")
        rows = [r for r in rows if abs(float(r[key]) - value) <= GRID_TOLERANCE]
    elif value not in (None, 0.0):
        raise ParameterError(key, value, "0: this atlas is for level ground only")
    lowest = min(float(r["mu"]) for r in rows)
    if mu < lowest:
        raise ParameterError("mu", mu, f"at least the atlas's smallest mu, {lowest:g}")
    replayed = replay_confirmed(rows)
    safe = [
        r
        for r in rows
        if float(r["mu"]) <= mu
        and r["best_job"]
        and (not replayed or r["replay_verdict"] == "walks")
    ]
    if not safe:
        slope = math.radians(float(value)) if key == "slope_deg" and value else 0.0
        kind = "replay-confirmed" if replayed else "verified"
        raise NoSafeStep(mu, slope, f"the atlas has no {kind} gait for mu <= {mu:g} here")
    column = CRITERION_COLUMN[str(safe[0]["criterion"])]
    return max(safe, key=lambda r: (round(float(r[column]) / 1e-6), float(r["mu"])))


def replay_confirmed(rows: Sequence[dict[str, Any]]) -> bool:
    """Whether an atlas table's best gaits were confirmed by a MuJoCo replay (its spec's
    ``replay``); False for a table written before the atlas could replay."""
    return any(r.get("confirmed_by") == "replay" for r in rows)
