"""An unbounded inclined plane."""

from __future__ import annotations

import math

import casadi
import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import check_scalar
from slipplan.terrain.base import Box, Terrain, broadcast_xy


class Plane(Terrain):
    """An inclined plane rising with slope ``slope_rad`` towards ``direction_rad``.

    The height is ``z = z0_m + tan(slope) * (x cos(direction) + y sin(direction))``: it rises
    along the unit vector ``u = (cos(direction), sin(direction))`` of the xy plane (the uphill
    direction) and is level across it. The upward unit normal is constant,
    ``n = (-sin(slope) cos(direction), -sin(slope) sin(direction), cos(slope))``.

    Args:
        slope_rad: Inclination to the horizontal (rad), in ``[0, pi/2)``.
        direction_rad: Uphill direction in the xy plane, measured from +x towards +y (rad,
            finite). ``0`` rises along +x, ``pi`` falls along +x.
        z0_m: Height at the origin (m, finite).
    """

    name = "plane"

    def __init__(self, slope_rad: float, direction_rad: float = 0.0, z0_m: float = 0.0) -> None:
        self._slope_rad = check_scalar(
            "slope_rad", slope_rad, 0.0, math.pi / 2, high_inclusive=False, unit="rad"
        )
        self._direction_rad = check_scalar("direction_rad", direction_rad, unit="rad")
        self._z0_m = check_scalar("z0_m", z0_m, unit="m")
        grade = math.tan(self._slope_rad)
        self._gx = grade * math.cos(self._direction_rad)  # dz/dx
        self._gy = grade * math.sin(self._direction_rad)  # dz/dy
        s, c = math.sin(self._slope_rad), math.cos(self._slope_rad)
        self._n = np.array(
            [-s * math.cos(self._direction_rad), -s * math.sin(self._direction_rad), c]
        )

    @property
    def slope_rad(self) -> float:
        """Inclination to the horizontal (rad)."""
        return self._slope_rad

    @property
    def direction_rad(self) -> float:
        """Uphill direction in the xy plane (rad from +x)."""
        return self._direction_rad

    @property
    def z0_m(self) -> float:
        """Height at the origin (m)."""
        return self._z0_m

    def __repr__(self) -> str:
        return (
            f"Plane(slope_rad={self._slope_rad!r}, direction_rad={self._direction_rad!r}, "
            f"z0_m={self._z0_m!r})"
        )

    def height(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """Height of the plane (m), shape of the broadcast inputs."""
        x, y = broadcast_xy(x_m, y_m)
        return self._z0_m + self._gx * x + self._gy * y

    def normal(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """The constant upward unit normal, shape ``(..., 3)``."""
        x, _ = broadcast_xy(x_m, y_m)
        return np.broadcast_to(self._n, (*x.shape, 3)).copy()

    def bounds(self) -> tuple[float, float, float, float]:
        """Unbounded: ``(-inf, inf, -inf, inf)``."""
        return (-math.inf, math.inf, -math.inf, math.inf)

    def foothold_regions(self) -> list[Box]:
        """The whole plane (not level unless the slope is zero, so ``z_m`` is ``None``)."""
        z = self._z0_m if self._slope_rad == 0.0 else None
        return [Box(-math.inf, math.inf, -math.inf, math.inf, z)]

    def _height_sym(self, x: casadi.SX, y: casadi.SX) -> casadi.SX:
        return self._z0_m + self._gx * x + self._gy * y
