"""Shared geometry conventions: the two sides and the frame of a sole on a surface.

World frame x forward, y left, z up. Index 0 is always the left foot, 1 the right one
(:data:`SIDES`). A sole on a surface has its z axis along the surface normal and its x axis
along the heading projected onto the surface (:func:`surface_frame`); the planner's
footholds, the swing targets and the verifier's placement all use this one frame.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array
from slipplan.errors import ParameterError

__all__ = ["SIDES", "surface_frame"]

#: The feet, in index order: 0 left, 1 right.
SIDES = ("left", "right")

#: Smallest length of the heading projected onto the surface (and of the normal): below it
#: the frame's x axis is lost in rounding. 1e-6 (the swing's tolerance, not the verifier's
#: 1e-9): the projected heading is normalised, so its direction carries a relative error of
#: about 1e-16 / length, 1e-10 here; no foot stands on a surface that steep anyway.
FRAME_TOL = 1e-6


def surface_frame(normal: ArrayLike, yaw_rad: float = 0.0) -> NDArray:
    """Rotation (3, 3) of a sole on a surface: z along the unit ``normal``, x along the
    heading ``yaw_rad`` (rad, about the world z) projected onto the surface, y = z x x.

    Raises:
        ParameterError: ``normal`` is not 3 numbers, is zero, or is horizontal along the
            heading (the projected heading is shorter than :data:`FRAME_TOL`).
    """
    z = as_float_array("normal", normal, shape=(3,)).reshape(3)
    norm = float(np.linalg.norm(z))
    if norm < FRAME_TOL:
        raise ParameterError("normal", tuple(z), "a non-zero vector")
    z = z / norm
    heading = np.array([math.cos(yaw_rad), math.sin(yaw_rad), 0.0])
    x = heading - z * float(heading @ z)
    length = float(np.linalg.norm(x))
    if length < FRAME_TOL:
        raise ParameterError("normal", tuple(z), "a surface normal not horizontal")
    x /= length
    return np.column_stack([x, np.cross(z, x), z])
