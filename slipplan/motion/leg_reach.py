"""Where NAO's swing leg can put its ankle: closed-form leg angles against the joint limits.

With the trunk upright and the sole parallel to it (as the gait targets hold a swinging sole
over level treads), the leg's joints follow from the ankle's position relative to the hip
(the hip-pitch axis point, which the hip yaw-pitch and roll axes share) in closed form: the
hip roll tilts the leg's plane sideways, the knee closes the thigh-shank triangle to the
hip -> ankle distance, the hip pitch aims it forward or back, and the ankle pitch and roll
keep the sole flat. :func:`joint_margin_rad` tells how far each of those angles is from its
limit, so a swing that reaches too far forward (ankle pitch), back (hip pitch), sideways
(hip and ankle roll) or simply too far (knee straight) is seen before the IK meets it.
Frames: x forward, y left, z up (m); angles in rad; the hip yaw-pitch joint is left at 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan.errors import ParameterError
from slipplan.robots.nao.params import JOINTS, LEFT_LEG, RIGHT_LEG, link_m

__all__ = ["joint_margin_rad", "joint_speed_ratio", "leg_angles_rad"]

_LIMITS = {j.name: (j.lower_rad, j.upper_rad) for j in JOINTS}
_SPEEDS = {j.name: j.velocity_radps for j in JOINTS}


def leg_angles_rad(side: str, hip_to_ankle_m: ArrayLike) -> dict[str, NDArray]:
    """Leg joint angles (rad) putting the ankle at ``hip_to_ankle_m`` (..., 3) from the hip,
    trunk upright, sole parallel to the trunk, hip yaw-pitch 0.

    Beyond the straight leg the knee is taken straight (0) and the leg aimed at the point; the
    knee-pitch entry is then ``-(excess length) / thigh length``, so a point out of reach
    shows as the knee past its straight limit.

    Args:
        side: ``"left"`` or ``"right"``.
        hip_to_ankle_m: Ankle minus hip (..., 3), m, in the trunk frame.

    Returns:
        NAOqi leg joint name -> angles (...,), rad.
    """
    if side not in ("left", "right"):
        raise ParameterError("side", side, "'left' or 'right'")
    names = LEFT_LEG if side == "left" else RIGHT_LEG
    thigh, tibia = link_m("ThighLength"), link_m("TibiaLength")
    rel = np.asarray(hip_to_ankle_m, dtype=float)
    dx, dy, dz = rel[..., 0], rel[..., 1], rel[..., 2]
    roll = np.arctan2(dy, -dz)
    down = np.hypot(dy, dz)
    length = np.hypot(dx, down)
    reach = np.minimum(length, thigh + tibia)
    cos_knee = (reach**2 - thigh**2 - tibia**2) / (2.0 * thigh * tibia)
    knee = np.arccos(np.clip(cos_knee, -1.0, 1.0))
    knee = np.where(length > thigh + tibia, -(length - thigh - tibia) / thigh, knee)
    bent = np.arctan2(-tibia * np.sin(np.maximum(knee, 0.0)), thigh + tibia * np.cos(knee))
    pitch = bent - np.arctan2(dx, down)
    angles = (np.zeros_like(roll), roll, pitch, knee, -(pitch + np.maximum(knee, 0.0)), -roll)
    return dict(zip(names, angles, strict=True))


def joint_margin_rad(side: str, hip_to_ankle_m: ArrayLike) -> NDArray:
    """Smallest distance (rad) of any leg angle of :func:`leg_angles_rad` from its limit,
    (...,); negative where a joint would have to pass its limit."""
    margins = [
        np.minimum(angle - _LIMITS[name][0], _LIMITS[name][1] - angle)
        for name, angle in leg_angles_rad(side, hip_to_ankle_m).items()
    ]
    return np.min(np.stack(margins), axis=0)


def joint_speed_ratio(side: str, hip_to_ankle_m: ArrayLike, times_s: ArrayLike) -> float:
    """Largest leg joint speed along a path of ankle offsets (n, 3) sampled at ``times_s``
    (n,), as a fraction of that joint's velocity limit (finite differences of
    :func:`leg_angles_rad`); above 1 the leg cannot follow. 0 for fewer than two samples."""
    times = np.asarray(times_s, dtype=float)
    if times.size < 2:
        return 0.0
    dt = np.diff(times)
    ratios = [
        float(np.max(np.abs(np.diff(angle)) / (dt * _SPEEDS[name])))
        for name, angle in leg_angles_rad(side, hip_to_ankle_m).items()
    ]
    return max(ratios)
