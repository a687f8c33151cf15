"""Level ground at a constant height."""

from __future__ import annotations

import math

import casadi
import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import check_scalar
from slipplan.terrain.base import Box, Terrain, broadcast_xy, vertical_normals


class Flat(Terrain):
    """Unbounded level ground ``z = z_m``; the normal is ``(0, 0, 1)`` everywhere.

    Args:
        z_m: Height of the ground (m, finite).
    """

    name = "flat"

    def __init__(self, z_m: float = 0.0) -> None:
        self._z_m = check_scalar("z_m", z_m, unit="m")

    @property
    def z_m(self) -> float:
        """Height of the ground (m)."""
        return self._z_m

    def __repr__(self) -> str:
        return f"Flat(z_m={self._z_m!r})"

    def height(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """Height ``z_m`` at every point (m), shape of the broadcast inputs."""
        x, _ = broadcast_xy(x_m, y_m)
        return np.full(x.shape, self._z_m)

    def normal(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """The vertical unit normal ``(0, 0, 1)`` at every point, shape ``(..., 3)``."""
        return vertical_normals(x_m, y_m)

    def bounds(self) -> tuple[float, float, float, float]:
        """Unbounded: ``(-inf, inf, -inf, inf)``."""
        return (-math.inf, math.inf, -math.inf, math.inf)

    def foothold_regions(self) -> list[Box]:
        """The whole plane, at height ``z_m``."""
        return [Box(-math.inf, math.inf, -math.inf, math.inf, self._z_m)]

    def _height_sym(self, x: casadi.SX, y: casadi.SX) -> casadi.SX:
        return casadi.SX(self._z_m) + 0 * x + 0 * y
