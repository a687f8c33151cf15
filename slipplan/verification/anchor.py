"""Where the joints of a plan stand in the world: the verifier's first anchor sole.

The verification and the simulation place a joint trajectory by one sole: the first stance
sole (:func:`~slipplan.verification.kinematics.first_anchor` of its contact flags) stands
where the plan's foothold of that side stands at the plan's start.
:func:`verification_anchor_m` is that rule, used by ``slipplan run``, ``slipplan animate``
and the pipeline's figures.
"""

from __future__ import annotations

from numpy.typing import NDArray

from slipplan.errors import ParameterError
from slipplan.geometry import SIDES
from slipplan.planner.result import Plan
from slipplan.verification.kinematics import first_anchor

__all__ = ["verification_anchor_m"]


def verification_anchor_m(planned: Plan, contacts: NDArray | None) -> tuple[float, float, float]:
    """World position (x, y, z) of the sole the verification of ``planned``'s joints anchors
    first (:func:`~slipplan.verification.kinematics.first_anchor` of their ``contacts``)."""
    return _foothold_at_start(planned, SIDES[first_anchor(contacts)])


def _foothold_at_start(planned: Plan, side: str) -> tuple[float, float, float]:
    """World position of the ``side`` foothold at the plan's start: where the verifier's first
    anchor sole (:func:`~slipplan.verification.kinematics.first_anchor`) stands."""
    first = planned.times_s[0]
    for foothold in planned.footholds:
        if foothold.side == side and foothold.t_start_s <= first <= foothold.t_end_s:
            return foothold.position_m
    raise ParameterError("plan.footholds", "no foothold at the start", "a stance at t = 0")
