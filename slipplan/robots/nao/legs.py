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

**The planner's NAO geometry** (:meth:`slipplan.model.robot.RobotParams.nao`). The planner's point
mass is NAO's whole-body COM; each leg runs from its hip-pitch axis point, ``com + hip offset``, to
its ankle-pitch axis point, FootHeight above the sole along the sole normal. The hip offset is
measured in a **nominal standing posture** (:func:`nominal_hip_offset_m`): soles flat at
``(0, +-NOMINAL_FEET_Y_M, 0)``, the COM above their midpoint, arms hanging
(:data:`slipplan.robots.nao.posture.ARMS_DOWN_RAD`), torso upright, the COM height chosen so that
the hip-pitch to ankle-pitch distance is ``NOMINAL_LEG_FRACTION`` of the longest leg. There the
COM is 0.257 m above the soles and the left hip-pitch axis sits 12 mm behind, 50 mm left of and
36 mm below it (:data:`NOMINAL_HIP_OFFSET_M`, kept as constants so that loading a problem needs
no pinocchio; a test recomputes them from the model). The offset is not constant over postures:
a lower COM folds the legs and raises their mass (at a COM height of 0.22 m the hip is 48 mm
below the COM, at 0.275 m 30 mm), so with the constant offset the true leg differs from the
planned one by about 0.35 mm per mm of COM height away from the nominal. :data:`IK_MARGIN_M`
is taken off the longest leg for the planner, so that a plan at the planner's longest leg still
leaves the knee bent (about 0.5 rad) for the whole-body IK.
"""

from __future__ import annotations

import math

from slipplan.robots.nao import params

__all__ = [
    "COM_SPEED_MAX_MPS",
    "IK_MARGIN_M",
    "LEG_ROLL_MAX_RAD",
    "NOMINAL_FEET_Y_M",
    "NOMINAL_HIP_OFFSET_M",
    "NOMINAL_LEG_FRACTION",
    "leg_length_m",
    "leg_length_range_m",
    "nominal_hip_offset_m",
    "total_mass_kg",
]

#: Lateral position of the soles in the nominal standing posture (m): +-HipOffsetY.
NOMINAL_FEET_Y_M = 0.05
#: Hip-pitch to ankle-pitch distance of the nominal posture, as a fraction of the longest leg.
NOMINAL_LEG_FRACTION = 0.87
#: Left hip-pitch axis point minus the whole-body COM in the nominal posture (m, x forward,
#: y left, z up), rounded to 0.1 mm; recomputed from the model by :func:`nominal_hip_offset_m`.
NOMINAL_HIP_OFFSET_M = (-0.0119, 0.0500, -0.0356)
#: COM height above the soles in the nominal posture (m), from the same computation.
NOMINAL_COM_HEIGHT_M = 0.2569
#: Taken off the longest leg for the planner (m): the true leg, with the posture-dependent
#: offset, stays about 5 mm below straight at the planner's longest leg.
IK_MARGIN_M = 0.012
#: Largest sideways tilt of a leg (hip-pitch -> ankle-pitch axis points, frontal plane) the
#: planner allows (rad). With the sole flat and the trunk upright the tilt is taken up by hip
#: roll and ankle roll together; the tighter of their inward limits is the hip roll's 21.74 deg
#: (0.379 rad), the ankle roll's is 22.79 deg. 0.30 rad leaves room for the swing foot's lift
#: (2 cm over a 17 cm leg raises the tangent by about 12 %) and for the IK.
LEG_ROLL_MAX_RAD = 0.30
#: Largest COM speed along x, y, z the planner allows (m/s). The leg joints turn at most
#: 6.4 rad/s (4.2 rad/s for the rolls) and a leg is about 0.17 m long; the swing leg and the
#: hip roll need most of that budget, so the COM may move 0.5 m/s sideways or forwards but
#: only 0.1 m/s up or down (a vertical move bends both knees at once, near singular when the
#: legs are long).
COM_SPEED_MAX_MPS = (0.5, 0.5, 0.1)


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


def nominal_hip_offset_m(
    leg_fraction: float = NOMINAL_LEG_FRACTION, feet_y_m: float = NOMINAL_FEET_Y_M
) -> tuple[tuple[float, float, float], float]:
    """Left hip-pitch axis point minus the whole-body COM (m), and the COM height (m), in the
    nominal standing posture (see the module docstring), computed with pinocchio.

    The COM height is found by bisection so that the hip-pitch to ankle-pitch distance is
    ``leg_fraction`` of the longest leg (:func:`leg_length_range_m`).
    """
    import pinocchio as pin

    from slipplan.robots import load_nao
    from slipplan.robots.nao.posture import stance_posture

    nao = load_nao()
    model, data = nao.model, nao.data
    hip_id, ankle_id = model.getJointId("LHipPitch"), model.getJointId("LAnklePitch")
    target = leg_fraction * leg_length_range_m()[1]

    def measure(height_m: float) -> tuple[tuple[float, float, float], float]:
        posture = stance_posture(
            (0.0, feet_y_m, 0.0), (0.0, -feet_y_m, 0.0), (0.0, 0.0, height_m), nao=nao
        )
        pin.forwardKinematics(model, data, posture.q)
        com = pin.centerOfMass(model, data, posture.q)
        hip = data.oMi[hip_id].translation.copy()
        x, y, z = (float(v) for v in hip - com)
        return (x, y, z), float(math.dist(hip, data.oMi[ankle_id].translation))

    low, high = 0.20, 0.28  # COM heights (m) the posture reaches
    for _ in range(40):
        mid = 0.5 * (low + high)
        if measure(mid)[1] < target:
            low = mid
        else:
            high = mid
    offset, _ = measure(mid)
    return offset, mid
