"""Steps or stairs along x: level treads separated by vertical risers."""

from __future__ import annotations

import math

import casadi
import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import ParameterError
from slipplan.terrain.base import Box, Terrain, broadcast_xy, vertical_normals

#: Largest error (m) of the smoothed CasADi height on a tread, at least ``edge_margin_m`` away
#: from every edge (the contract asks for < 1e-9 m).
SMOOTHING_TOLERANCE_M = 1e-10


class Steps(Terrain):
    """Level treads along x, with risers at ``edges_x_m``; unbounded in y.

    Tread ``i`` (``0 <= i <= len(edges_x_m)``) spans ``edges_x_m[i-1] <= x < edges_x_m[i]``
    (the first and last treads extend to -inf / +inf) at height ``heights_m[i]``.

    Numerically the height is exact and piecewise constant (a point on an edge belongs to the
    tread after it) and the normal is ``(0, 0, 1)`` everywhere, the edges included (the risers
    are vertical and have no height-field normal).

    The CasADi height is smooth: a sum of logistic sigmoids, one per edge,
    ``h(x) = heights[0] + sum_i (heights[i+1] - heights[i]) * sigmoid((x - edges[i]) / w)``
    with the transition width ``w = edge_margin_m / ln(R / SMOOTHING_TOLERANCE_M)``, where ``R``
    is the total rise ``sum |heights[i+1] - heights[i]|``. At a distance of at least
    ``edge_margin_m`` from every edge the smoothed height is within
    ``R exp(-edge_margin_m / w) = SMOOTHING_TOLERANCE_M`` (1e-10 m) of the tread height, and its
    slope within ``SMOOTHING_TOLERANCE_M / w``. Footholds must stay in
    :meth:`foothold_regions` (the treads less the margin), where both forms agree.

    Args:
        edges_x_m: x of the edges (m), at least one, strictly increasing, finite.
        heights_m: Heights of the ``len(edges_x_m) + 1`` treads (m), finite.
        edge_margin_m: Distance kept between a foothold and an edge (m), > 0 and less than half
            of every inner tread's depth.
    """

    name = "steps"

    def __init__(
        self, edges_x_m: ArrayLike, heights_m: ArrayLike, edge_margin_m: float = 0.01
    ) -> None:
        edges = as_float_array("edges_x_m", edges_x_m)
        if edges.ndim != 1 or edges.size < 1:
            raise ParameterError("edges_x_m", edges_x_m, "a 1-D sequence of at least one x (m)")
        if np.any(np.diff(edges) <= 0):
            raise ParameterError("edges_x_m", edges.tolist(), "strictly increasing x values (m)")
        heights = as_float_array("heights_m", heights_m)
        if heights.shape != (edges.size + 1,):
            raise ParameterError(
                "heights_m",
                heights_m,
                f"{edges.size + 1} tread heights (one more than the {edges.size} edges), m",
            )
        depth = float(np.min(np.diff(edges))) if edges.size > 1 else math.inf
        margin = check_scalar(
            "edge_margin_m", edge_margin_m, 0.0, depth / 2, low_inclusive=False,
            high_inclusive=False, unit="m (less than half the shallowest inner tread)",
        )  # fmt: skip
        self._edges = edges
        self._heights = heights
        self._margin = margin
        rises = np.diff(heights)
        total_rise = float(np.sum(np.abs(rises)))
        if total_rise > SMOOTHING_TOLERANCE_M:
            self._width = margin / math.log(total_rise / SMOOTHING_TOLERANCE_M)
        else:
            self._width = margin  # level everywhere: any width is exact
        self._rises = rises

    @property
    def edges_x_m(self) -> NDArray:
        """x of the edges (m), a copy."""
        return self._edges.copy()

    @property
    def heights_m(self) -> NDArray:
        """Tread heights (m), a copy."""
        return self._heights.copy()

    @property
    def edge_margin_m(self) -> float:
        """Distance kept between a foothold and an edge (m)."""
        return self._margin

    @property
    def transition_width_m(self) -> float:
        """Width ``w`` of the sigmoids of the smoothed CasADi height (m)."""
        return self._width

    def __repr__(self) -> str:
        return (
            f"Steps(edges_x_m={self._edges.tolist()!r}, heights_m={self._heights.tolist()!r}, "
            f"edge_margin_m={self._margin!r})"
        )

    def tread_index(self, x_m: ArrayLike) -> NDArray[np.int_]:
        """Index of the tread under each x (vectorised); an edge belongs to the next tread."""
        x = as_float_array("x_m", x_m)
        return np.searchsorted(self._edges, x, side="right")

    def height(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """Exact, piecewise-constant tread height (m), shape of the broadcast inputs."""
        x, _ = broadcast_xy(x_m, y_m)
        return self._heights[self.tread_index(x)]

    def normal(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """``(0, 0, 1)`` everywhere (the treads are level), shape ``(..., 3)``."""
        return vertical_normals(x_m, y_m)

    def bounds(self) -> tuple[float, float, float, float]:
        """Unbounded: ``(-inf, inf, -inf, inf)``."""
        return (-math.inf, math.inf, -math.inf, math.inf)

    def foothold_regions(self) -> list[Box]:
        """Each tread less ``edge_margin_m`` at its edges, with its height, in x order."""
        lows = [-math.inf, *(self._edges + self._margin)]
        highs = [*(self._edges - self._margin), math.inf]
        return [
            Box(lo, hi, -math.inf, math.inf, float(z))
            for lo, hi, z in zip(lows, highs, self._heights, strict=True)
        ]

    def _height_sym(self, x: casadi.SX, y: casadi.SX) -> casadi.SX:
        z = casadi.SX(float(self._heights[0])) + 0 * y
        for edge, rise in zip(self._edges, self._rises, strict=True):
            if rise != 0.0:
                # logistic sigmoid written with tanh, which saturates without overflow
                z = z + float(rise) * 0.5 * (1 + casadi.tanh((x - float(edge)) / (2 * self._width)))
        return z
