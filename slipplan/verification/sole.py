"""NAO's sole as a contact: its rectangle, the distance of a point to its edge, its torsional
friction radius, and the labels of a foot on the ground.

The rectangle is the sole's collision box of :mod:`slipplan.robots.nao.params` (160 x 88 mm,
its centre 20 mm ahead of the sole point and 3.4 mm outwards): 100 mm of sole ahead of the
sole point, 60 mm behind it.
"""

from __future__ import annotations

import enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan.model import sole_friction
from slipplan.robots.nao.params import (
    SOLE_CENTRE_X_M,
    SOLE_CENTRE_Y_OUT_M,
    SOLE_LENGTH_M,
    SOLE_WIDTH_M,
)

__all__ = [
    "SOLE_BOX_M",
    "SOLE_CENTRE_M",
    "SOLE_HALF_M",
    "FootLabel",
    "sole_margin_m",
    "torsion_radius_m",
]

#: Sole rectangles in their sole frames, ``(x_min, x_max, y_min, y_max)`` (m), left then
#: right (mirrored): 100 mm ahead of the sole point, 60 mm behind it.
SOLE_BOX_M = (
    (
        SOLE_CENTRE_X_M - SOLE_LENGTH_M / 2,
        SOLE_CENTRE_X_M + SOLE_LENGTH_M / 2,
        SOLE_CENTRE_Y_OUT_M - SOLE_WIDTH_M / 2,
        SOLE_CENTRE_Y_OUT_M + SOLE_WIDTH_M / 2,
    ),
    (
        SOLE_CENTRE_X_M - SOLE_LENGTH_M / 2,
        SOLE_CENTRE_X_M + SOLE_LENGTH_M / 2,
        -SOLE_CENTRE_Y_OUT_M - SOLE_WIDTH_M / 2,
        -SOLE_CENTRE_Y_OUT_M + SOLE_WIDTH_M / 2,
    ),
)
#: Half length and half width of the sole (m).
SOLE_HALF_M = np.array([SOLE_LENGTH_M / 2, SOLE_WIDTH_M / 2])
#: Centres of the left and right sole rectangles in their sole frames (x, y), m.
SOLE_CENTRE_M = np.array(
    [[SOLE_CENTRE_X_M, SOLE_CENTRE_Y_OUT_M], [SOLE_CENTRE_X_M, -SOLE_CENTRE_Y_OUT_M]]
)


class FootLabel(enum.IntEnum):
    """Label of a foot at a sample (the first three values are those of ContactState)."""

    SEPARATION = 0
    STICK = 1
    SLIP = 2
    TIP = 3


def torsion_radius_m(
    offset_x_m: ArrayLike,
    offset_y_m: ArrayLike,
    half_x_m: float = SOLE_LENGTH_M / 2,
    half_y_m: float = SOLE_WIDTH_M / 2,
) -> NDArray:
    """NAO's sole's torsion radius at a CoP ``(x, y)`` from the sole centre (m), vectorised:
    :func:`slipplan.model.sole_friction.torsion_radius_m` with the 160 x 88 mm sole
    (``sqrt(80^2 + 44^2)`` mm at the centre, zero at a corner)."""
    return sole_friction.torsion_radius_m(offset_x_m, offset_y_m, half_x_m, half_y_m)


def sole_margin_m(local_xy_m: ArrayLike, side: int) -> NDArray:
    """Distance of points (..., 2) in a sole frame to the nearest edge of the sole rectangle
    (m; negative outside). ``side``: 0 left, 1 right."""
    offset = np.abs(np.asarray(local_xy_m, dtype=float) - SOLE_CENTRE_M[side])
    return np.min(SOLE_HALF_M - offset, axis=-1)
