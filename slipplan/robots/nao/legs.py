"""NAO's real leg-length range: hip-pitch axis to ankle-pitch axis over the knee's range.

The hip-pitch and knee axes are ThighLength apart, the knee and ankle-pitch axes TibiaLength
apart, all three parallel (pitch, y). With the knee at angle ``q`` (0 = straight leg) the leg
length is the third side of that triangle::

    L(q) = sqrt(T^2 + B^2 + 2 T B cos q)

It is largest at q = 0 (T + B = 202.9 mm, inside both knees' ranges) and smallest at the knee's
upper limit (121.04 degrees on the left, 121.47 degrees on the right). The hip-roll, hip-yaw-pitch
and ankle joints move the two axes together and do not change the distance. The paper's Table 1
uses 55-200 mm hip to foot; the real NAO's range is 99.9-202.9 mm between the axes (add
FootHeight = 45.19 mm for the ankle axis to the sole).
"""

from __future__ import annotations

import math

from slipplan.robots.nao import params

__all__ = ["leg_length_m", "leg_length_range_m", "total_mass_kg"]


def leg_length_m(knee_rad: float) -> float:
    """Hip-pitch-axis to ankle-pitch-axis distance (m) at knee angle ``knee_rad`` (rad)."""
    thigh = params.link_m("ThighLength")
    tibia = params.link_m("TibiaLength")
    return math.sqrt(thigh**2 + tibia**2 + 2.0 * thigh * tibia * math.cos(knee_rad))


def leg_length_range_m(side: str | None = None) -> tuple[float, float]:
    """(shortest, longest) leg length (m) over the knee's documented range.

    Args:
        side: ``"left"``, ``"right"``, or ``None`` for the range both legs reach (the larger
            of the two minima, the smaller of the two maxima).
    """
    joints = {j.name: j for j in params.JOINTS}
    sides = {"left": ("LKneePitch",), "right": ("RKneePitch",), None: ("LKneePitch", "RKneePitch")}
    if side not in sides:
        from slipplan.errors import ParameterError

        raise ParameterError("side", side, "'left', 'right' or None")
    lows, highs = [], []
    for name in sides[side]:
        knee = joints[name]
        lo, hi = knee.lower_rad, knee.upper_rad
        # L(q) decreases with |q| on [-pi, pi]: the longest is at the angle nearest to 0.
        nearest_zero = min(max(0.0, lo), hi)
        farthest = lo if abs(lo) > abs(hi) else hi
        lows.append(leg_length_m(farthest))
        highs.append(leg_length_m(nearest_zero))
    return max(lows), min(highs)


def total_mass_kg() -> float:
    """Total mass of the model (kg): the sum of the documented link masses."""
    return float(sum(mass for mass, _, _ in params.LINK_INERTIALS.values()))
