"""Robot parameters used by the stick/slip model and the planner.

The paper models NAO as a point mass at the hip with two telescopic legs (Table 1): legs
55-200 mm long, a mass of 5.12 kg. :meth:`RobotParams.paper` gives exactly those values (hips at
the COM, legs to the sole point) and is the default everywhere the paper's model is reproduced.
:meth:`RobotParams.nao` gives the real NAO V5 geometry from the model in :mod:`slipplan.robots`:
the point mass is the whole-body COM, each leg runs from its hip-pitch axis (``com +
hip_offset``) to its ankle-pitch axis (``ankle_height_m`` above the sole along the sole normal),
and its length range is the knee's (less a margin for the IK).

The hip and ankle only enter the leg-length (reach) constraint. The sole rectangle
(:attr:`RobotParams.foot_extent_m`, :attr:`RobotParams.foot_lateral_m`; zero for the paper's
point feet) is where the ``wrench`` contact model may put each foot's centre of pressure.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import ParameterError

STANDARD_GRAVITY_MPS2 = 9.80665
"""Standard gravity (m/s^2)."""


@dataclass(frozen=True)
class RobotParams:
    """Point-mass robot with two telescopic legs.

    Attributes:
        mass_kg: Total mass (kg).
        leg_min_m: Shortest leg, hip to ankle (m).
        leg_max_m: Longest leg, hip to ankle (m).
        hip_offset_m: Offset of the *left* hip from the COM in the trunk frame (x forward,
            y left, z up), m; the right hip is its mirror image (y negated). Zero offsets put
            both hips at the COM and reproduce the paper's model.
        ankle_height_m: Distance from the sole (the foothold) to the ankle, the leg's lower
            end, along the sole normal (m); 0 (the paper) ends the leg at the sole.
        leg_roll_max_rad: Largest sideways tilt of a leg (hip -> ankle, in the frontal y-z
            plane, from the vertical) with the sole flat and the trunk upright (rad); ``None``
            (the paper's telescopic legs) sets no limit.
        foot_extent_m: How far the foot reaches behind and ahead of the sole point (m): the
            planner keeps the whole foot on a stair tread (0 for the paper's point feet).
        foot_lateral_m: How far the *left* sole reaches inwards (towards -y) and outwards
            (towards +y) of its sole point (m); the right sole is its mirror image. With
            :attr:`foot_extent_m` it is the sole rectangle the ``wrench`` contact model keeps
            the centre of pressure in (0, 0 for the paper's point feet).
        com_speed_max_mps: Largest COM speed along (x, y, z) (m/s), from the joint velocity
            limits; ``None`` (the paper's point mass) sets no limit.
        gravity_mps2: Magnitude of gravity (m/s^2), acting along -z.
        name: Label used in reports.
    """

    mass_kg: float = 5.12
    leg_min_m: float = 0.055
    leg_max_m: float = 0.200
    hip_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ankle_height_m: float = 0.0
    leg_roll_max_rad: float | None = None
    com_speed_max_mps: tuple[float, float, float] | None = None
    foot_extent_m: tuple[float, float] = (0.0, 0.0)
    foot_lateral_m: tuple[float, float] = (0.0, 0.0)
    gravity_mps2: float = STANDARD_GRAVITY_MPS2
    name: str = field(default="paper", compare=False)

    def __post_init__(self) -> None:
        check_scalar("mass_kg", self.mass_kg, 0.0, None, low_inclusive=False, unit="kg")
        check_scalar("leg_min_m", self.leg_min_m, 0.0, None, low_inclusive=False, unit="m")
        check_scalar("leg_max_m", self.leg_max_m, 0.0, None, low_inclusive=False, unit="m")
        if not self.leg_min_m < self.leg_max_m:
            raise ParameterError(
                "leg_min_m", self.leg_min_m, f"a value below leg_max_m={self.leg_max_m:g} m"
            )
        check_scalar("ankle_height_m", self.ankle_height_m, 0.0, None, unit="m")
        extent = as_float_array("foot_extent_m", self.foot_extent_m, shape=(2,))
        if extent.ndim != 1 or not np.all(extent >= 0):
            raise ParameterError("foot_extent_m", self.foot_extent_m, "two lengths >= 0 (m)")
        object.__setattr__(self, "foot_extent_m", tuple(float(v) for v in extent))
        lateral = as_float_array("foot_lateral_m", self.foot_lateral_m, shape=(2,))
        if lateral.ndim != 1 or not np.all(lateral >= 0):
            raise ParameterError("foot_lateral_m", self.foot_lateral_m, "two lengths >= 0 (m)")
        object.__setattr__(self, "foot_lateral_m", tuple(float(v) for v in lateral))
        if self.com_speed_max_mps is not None:
            speed = as_float_array("com_speed_max_mps", self.com_speed_max_mps, shape=(3,))
            if speed.ndim != 1 or not np.all(speed > 0):
                raise ParameterError(
                    "com_speed_max_mps", self.com_speed_max_mps, "three speeds > 0 (m/s)"
                )
            object.__setattr__(self, "com_speed_max_mps", tuple(float(v) for v in speed))
        if self.leg_roll_max_rad is not None:
            check_scalar(
                "leg_roll_max_rad",
                self.leg_roll_max_rad,
                0.0,
                1.5,
                low_inclusive=False,
                unit="rad",
            )
        check_scalar(
            "gravity_mps2", self.gravity_mps2, 0.0, None, low_inclusive=False, unit="m/s^2"
        )
        offset = as_float_array("hip_offset_m", self.hip_offset_m, shape=(3,))
        if offset.ndim != 1:
            raise ParameterError("hip_offset_m", self.hip_offset_m, "three numbers (x, y, z) m")
        object.__setattr__(self, "hip_offset_m", tuple(float(v) for v in offset))

    @property
    def weight_n(self) -> float:
        """Weight m*g (N)."""
        return self.mass_kg * self.gravity_mps2

    @property
    def point_legs(self) -> bool:
        """True when the legs run from the COM to the sole point (the paper's model): zero hip
        offsets and zero ankle height. The paper's closed forms (regions, safe steps) need it."""
        return not any(self.hip_offset_m) and self.ankle_height_m == 0.0

    @property
    def has_soles(self) -> bool:
        """True when the feet have an area (both sole extents non-zero): the ``wrench`` contact
        model applies, and is this robot's default."""
        return sum(self.foot_extent_m) > 0.0 and sum(self.foot_lateral_m) > 0.0

    def sole_box_m(self, side: str) -> tuple[float, float, float, float]:
        """The sole rectangle ``(x_min, x_max, y_min, y_max)`` of ``side`` (``"left"`` or
        ``"right"``) in its sole frame (x forward, y left, origin at the sole point), m."""
        heel, toe = self.foot_extent_m
        inward, outward = self.foot_lateral_m
        if side == "left":
            return (-heel, toe, -inward, outward)
        if side == "right":
            return (-heel, toe, -outward, inward)
        raise ParameterError("side", side, "'left' or 'right'")

    def require_point_legs(self, what: str) -> None:
        """Raise :class:`ParameterError` unless :attr:`point_legs` (``what`` names the caller)."""
        if not self.point_legs:
            raise ParameterError(
                "robot",
                self.name,
                f"a point-leg robot for {what} (hip_offset_m = 0 and ankle_height_m = 0, as in "
                "the paper's model, e.g. RobotParams(leg_min_m=..., leg_max_m=...)); the "
                "planner handles hip offsets and ankle heights",
            )

    def hip_offsets(self) -> np.ndarray:
        """Offsets of the (left, right) hips from the COM, shape (2, 3), m."""
        left = np.asarray(self.hip_offset_m, dtype=float)
        right = left * np.array([1.0, -1.0, 1.0])
        return np.stack([left, right])

    def leg_lengths_m(
        self, com_m: ArrayLike, feet_m: ArrayLike, normals: ArrayLike = (0.0, 0.0, 1.0)
    ) -> np.ndarray:
        """Hip -> ankle distances (m) of the (left, right) legs.

        Args:
            com_m: COM (..., 3), m.
            feet_m: Sole points (..., 2, 3), m, left then right.
            normals: Unit sole normals, (3,) or (..., 2, 3).

        Returns:
            ``|com + hip_offset(side) - (foot + ankle_height_m * normal)|``, shape (..., 2).
        """
        com = np.asarray(com_m, dtype=float)[..., None, :]
        ankle = np.asarray(feet_m, dtype=float) + self.ankle_height_m * np.asarray(normals)
        return np.linalg.norm(com + self.hip_offsets() - ankle, axis=-1)

    @classmethod
    def paper(cls) -> RobotParams:
        """The paper's Table 1: legs 55-200 mm, 5.12 kg, hips at the COM, legs to the sole."""
        return cls()

    @classmethod
    def nao(cls) -> RobotParams:
        """The real NAO H25 V5.0, from :mod:`slipplan.robots.nao`: mass 5.305 kg; legs from the
        hip-pitch axis to the ankle-pitch axis, 99.9 mm up to 202.9 mm less an IK margin of
        12 mm (:data:`~slipplan.robots.nao.legs.IK_MARGIN_M`); the left hip-pitch axis at
        (-11.9, 50.0, -35.6) mm from the whole-body COM, as in the nominal standing posture
        (:func:`~slipplan.robots.nao.legs.nominal_hip_offset_m`); the ankle FootHeight =
        45.19 mm above the sole; legs tilted sideways by at most 0.30 rad
        (:data:`~slipplan.robots.nao.legs.LEG_ROLL_MAX_RAD`); the COM no faster than
        (0.5, 0.5, 0.1) m/s (:data:`~slipplan.robots.nao.legs.COM_SPEED_MAX_MPS`); the foot
        60 mm behind and 100 mm ahead of the sole point, 40.6 mm inwards and 47.4 mm outwards
        of it (the 160 x 88 mm sole box, centred 3.4 mm outwards). See
        :mod:`slipplan.robots.nao.legs` for the procedure.
        """
        from slipplan.robots.nao.legs import (
            COM_SPEED_MAX_MPS,
            IK_MARGIN_M,
            LEG_ROLL_MAX_RAD,
            NOMINAL_HIP_OFFSET_M,
            leg_length_range_m,
            total_mass_kg,
        )
        from slipplan.robots.nao.params import (
            SOLE_CENTRE_X_M,
            SOLE_CENTRE_Y_OUT_M,
            SOLE_LENGTH_M,
            SOLE_WIDTH_M,
            link_m,
        )

        leg_min_m, leg_max_m = leg_length_range_m()
        return cls(
            mass_kg=total_mass_kg(),
            leg_min_m=leg_min_m,
            leg_max_m=leg_max_m - IK_MARGIN_M,
            hip_offset_m=NOMINAL_HIP_OFFSET_M,
            ankle_height_m=link_m("FootHeight"),
            leg_roll_max_rad=LEG_ROLL_MAX_RAD,
            com_speed_max_mps=COM_SPEED_MAX_MPS,
            foot_extent_m=(
                SOLE_LENGTH_M / 2 - SOLE_CENTRE_X_M,
                SOLE_LENGTH_M / 2 + SOLE_CENTRE_X_M,
            ),
            foot_lateral_m=(
                SOLE_WIDTH_M / 2 - SOLE_CENTRE_Y_OUT_M,
                SOLE_WIDTH_M / 2 + SOLE_CENTRE_Y_OUT_M,
            ),
            name="nao",
        )
