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
    """The largest mean distance from the CoP of a pressure on a ``2 a x 2 b`` sole with its
    centre of pressure at ``(x, y)`` from the sole centre (m), vectorised: ``mu f_n`` times it
    is the largest yaw moment about the CoP that friction on the sole resists.

    The mean distance is linear in the pressure, so its maximum over the distributions with
    that CoP is at one on the four corners (as a rigid sole on a rigid floor may press, and as
    the simulation's box contact does). With ``u = x / a``, ``v = y / b`` the corner weights are
    ``(1 +- u)(1 +- v) / 4 +- t`` and the mean distance is linear in ``t``: the maximum is at
    an end of the interval of ``t`` that keeps every weight non-negative. ``sqrt(a^2 + b^2)``
    at the centre, ``b`` at the middle of an end edge, zero at a corner and outside the sole.
    """
    x = np.asarray(offset_x_m, dtype=float)
    y = np.asarray(offset_y_m, dtype=float)
    u, v = np.clip(x / half_x_m, -1.0, 1.0), np.clip(y / half_y_m, -1.0, 1.0)
    base = ((1 + u) * (1 + v), (1 - u) * (1 - v), (1 + u) * (1 - v), (1 - u) * (1 + v))
    corners = ((1, 1), (-1, -1), (1, -1), (-1, 1))
    dist = [np.hypot(cx * half_x_m - x, cy * half_y_m - y) for cx, cy in corners]
    mean = sum(w / 4 * d for w, d in zip(base, dist, strict=True))
    slope = dist[0] + dist[1] - dist[2] - dist[3]  # d mean / d t
    t_lo = np.maximum(-base[0], -base[1]) / 4
    t_hi = np.minimum(base[2], base[3]) / 4
    kappa = mean + np.maximum(slope * t_lo, slope * t_hi)
    inside = (np.abs(x) <= half_x_m) & (np.abs(y) <= half_y_m)
    return np.where(inside, np.maximum(kappa, 0.0), 0.0)


def sole_margin_m(local_xy_m: ArrayLike, side: int) -> NDArray:
    """Distance of points (..., 2) in a sole frame to the nearest edge of the sole rectangle
    (m; negative outside). ``side``: 0 left, 1 right."""
    offset = np.abs(np.asarray(local_xy_m, dtype=float) - SOLE_CENTRE_M[side])
    return np.min(SOLE_HALF_M - offset, axis=-1)
