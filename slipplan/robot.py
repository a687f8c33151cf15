"""Robot parameters used by the stick/slip model and the planner.

The paper models NAO as a point mass at the hip with two telescopic legs (Table 1): legs
55-200 mm long, a mass of 5.12 kg. :meth:`RobotParams.paper` gives exactly those values and is
the default everywhere the paper's model is reproduced. :meth:`RobotParams.nao` gives the
leg-length range of the real NAO V5 kinematics (hip-pitch axis to ankle-pitch axis over the
knee's range), computed from the model in :mod:`slipplan.robots`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import ParameterError

STANDARD_GRAVITY_MPS2 = 9.80665
"""Standard gravity (m/s^2)."""


@dataclass(frozen=True)
class RobotParams:
    """Point-mass robot with two telescopic legs.

    Attributes:
        mass_kg: Total mass (kg).
        leg_min_m: Shortest leg, hip to foot (m).
        leg_max_m: Longest leg, hip to foot (m).
        hip_offset_m: Offset of the *left* hip from the COM in the trunk frame (x forward,
            y left, z up), m; the right hip is its mirror image (y negated). Zero offsets put
            both hips at the COM and reproduce the paper's model.
        gravity_mps2: Magnitude of gravity (m/s^2), acting along -z.
        name: Label used in reports.
    """

    mass_kg: float = 5.12
    leg_min_m: float = 0.055
    leg_max_m: float = 0.200
    hip_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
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

    def hip_offsets(self) -> np.ndarray:
        """Offsets of the (left, right) hips from the COM, shape (2, 3), m."""
        left = np.asarray(self.hip_offset_m, dtype=float)
        right = left * np.array([1.0, -1.0, 1.0])
        return np.stack([left, right])

    @classmethod
    def paper(cls) -> RobotParams:
        """The paper's Table 1: legs 55-200 mm, 5.12 kg, hips at the COM."""
        return cls()

    @classmethod
    def nao(cls) -> RobotParams:
        """The real NAO H25 V5.0: leg range 99.9-202.9 mm (hip-pitch to ankle-pitch axis over
        the knee's range, both legs), mass 5.305 kg, both from :mod:`slipplan.robots.nao`.

        Hips stay at the COM (zero offsets) as in the paper's model; see
        :mod:`slipplan.robots.nao.legs` for the closed form and the comparison with Table 1.
        """
        from slipplan.robots.nao.legs import leg_length_range_m, total_mass_kg

        leg_min_m, leg_max_m = leg_length_range_m()
        return cls(mass_kg=total_mass_kg(), leg_min_m=leg_min_m, leg_max_m=leg_max_m, name="nao")
