"""The kinematic limits of a step, relative to the stance foot (NAO's and the paper's).

Part of a :class:`~slipplan.problem.spec.Problem` (its ``[limits]`` table in a problem file,
read by :mod:`slipplan.problem.load`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from slipplan._validate import check_positive
from slipplan.errors import ParameterError


@dataclass(frozen=True)
class StepLimits:
    """Kinematic limits of a step, relative to the stance foot (m).

    The defaults are NAO's (:meth:`nao`): NAOqi's largest forward step (MaxStepX = 8 cm), a short
    step back, and feet (88 mm wide, hips 100 mm apart) 9 to 14 cm apart between sole frames so
    that they never overlap. :meth:`paper` gives the looser limits used with the paper's model.

    Attributes:
        length_max_m: Largest forward distance of the new foot ahead of the stance foot.
        length_back_m: Largest distance of the new foot behind the stance foot.
        width_min_m / width_max_m: Lateral distance between the feet (left foot on the left).
        height_max_m: Largest height difference between the feet.
        heel_overhang_m: How far the heel (the sole behind the sole point) may reach behind
            the back of a stair tread's foothold region (the tread less its edge margin), where
            the terrain there is nowhere higher than the tread (stairs up): it hangs over the
            edge itself by ``heel_overhang_m - edge_margin_m`` (m). 0 keeps the whole foot on
            the tread; at most the robot's heel extent (``foot_extent_m[0]``, checked by the
            problem file and the planner). The sole point stays in the region; the planner's
            contact is that point, so a heel over air carries nothing, and a swinging sole
            still clears every edge with its whole rectangle.
    """

    length_max_m: float = 0.08
    length_back_m: float = 0.04
    width_min_m: float = 0.09
    width_max_m: float = 0.14
    height_max_m: float = 0.04
    heel_overhang_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("length_max_m", "length_back_m", "width_min_m", "width_max_m"):
            check_positive(f"limits.{name}", getattr(self, name))
        check_positive("limits.height_max_m", self.height_max_m)
        overhang = float(self.heel_overhang_m)
        if not (math.isfinite(overhang) and overhang >= 0.0):
            raise ParameterError(
                "limits.heel_overhang_m", self.heel_overhang_m, "a finite value >= 0 (m)"
            )
        if self.width_min_m >= self.width_max_m:
            raise ParameterError("limits.width_min_m", self.width_min_m, "< limits.width_max_m")

    @classmethod
    def nao(cls) -> StepLimits:
        """NAO's limits (the defaults)."""
        return cls()

    @classmethod
    def paper(cls) -> StepLimits:
        """Looser limits for the paper's point-mass model (no feet to collide)."""
        return cls(
            length_max_m=0.14,
            length_back_m=0.05,
            width_min_m=0.04,
            width_max_m=0.12,
            height_max_m=0.05,
        )

    @classmethod
    def for_robot(cls, model: str) -> StepLimits:
        """The default limits of robot model ``"nao"`` or ``"paper"``."""
        return cls.paper() if model == "paper" else cls.nao()
