"""Maximum safe step per surface: closed forms on flat and sloped ground.

Two point feet stand on a plane of slope ``theta`` (rad), the rear foot at the origin and the
front foot a distance ``D`` (m) further along the slope, uphill (``direction="up"``) or
downhill (``"down"``). The hip (= the COM) is at height ``q`` above the plane along its normal
and ``s`` along it from the rear foot. A posture is *safe* (the model of
:mod:`slipplan.model.stance` and :mod:`slipplan.model.regions`, on the slope) when

1. both feet stick: each leg is inside the friction cone about the plane's normal,
   ``|s| < mu q`` and ``|D - s| < mu q`` (strict, eq. 15);
2. both legs are within ``[L_min, L_max]``: ``L_min^2 <= s^2 + q^2, (D - s)^2 + q^2 <= L_max^2``;
3. the COM is horizontally between the feet (the legs can carry the weight), which in plane
   coordinates reads ``0 <= s - q tan(theta') <= D`` with ``theta' = +-theta``.

Write ``phi = arctan(mu)`` (the friction angle) and ``a = tan(theta)``. No posture exists when
``theta >= phi``: the vertical weight would leave the cone of at least one foot
(:class:`~slipplan.errors.NoSafeStep`). Otherwise the largest step is:

**free** COM placement. Conditions 1 form a "V" whose lowest point is ``(D/2, D/(2 mu))``,
conditions 2 (upper part) a lens whose highest point is ``(D/2, sqrt(L_max^2 - D^2/4))``.
They meet iff ``D/(2 mu) < sqrt(L_max^2 - D^2/4)``, so

    D* = 2 L_max sin(phi) = 2 L_max mu / sqrt(1 + mu^2),

reached with the COM at ``s = D*/2``, ``q = L_max cos(phi)`` (both legs at ``L_max``, both on
the cone's edge: binding ``"friction+leg_length"``). Condition 3 holds there iff ``a <= mu``,
and ``L_min`` never binds. The slope does not change D*; it only tilts the posture.

**centred** COM (vertically above the middle of the feet, ``s = D/2 + q tan(theta')``). The
rear foot (uphill side of the COM) binds friction: ``D/2 < (mu - a) q``; the longer leg binds
``L_max``: ``(D/2 + a q)^2 + q^2 <= L_max^2``. Their intersection gives ``q = L_max cos(phi)``
and

    D* = 2 (mu - a) L_max cos(phi) = 2 L_max sin(phi - theta) / cos(theta)

(binding ``"friction+leg_length"``), provided the shorter leg, of length
``L_max cos(phi) sqrt((mu - 2a)^2 + 1)``, is at least ``L_min``. Otherwise (large mu on a
slope) the step is limited by the two leg limits together (binding ``"leg_length"``): the
point where ``(D/2 + a q)^2 + q^2 = L_max^2`` meets ``(D/2 - a q)^2 + q^2 = L_min^2``, i.e.
``(D/2) q = (L_max^2 - L_min^2) / (4a)`` with ``Q = q^2`` the root in ``(L_max^2 cos^2 phi,
L_max^2 / (1 + a^2))`` of ``(1 + a^2) Q^2 - (L_max^2 + L_min^2) Q / 2 + ((D/2) q)^2 = 0``.

Walking down is the mirror image of walking up (the feet swap roles), so D* does not depend on
``direction``; the COM position does. ``step_m`` is a supremum: every shorter step has a
sticking posture; the step itself puts a leg exactly on the cone's edge (limiting, counted as
slip). Positions are in the world frame (x forward along the walking direction, z up),
relative to the rear foot.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import check_range
from slipplan.errors import NoSafeStep, ParameterError
from slipplan.model.robot import RobotParams

__all__ = ["POLICIES", "SURFACES", "SafeStep", "SurfaceTable", "max_safe_step", "surface_table"]

#: Default named surfaces and their friction coefficients (the paper's three values).
SURFACES: Mapping[str, float] = MappingProxyType({"ice": 0.25, "wood": 0.5, "carpet": 0.9})
#: COM policies of :func:`max_safe_step`.
POLICIES = ("free", "centred")
DIRECTIONS = ("up", "down")


@dataclass(frozen=True)
class SafeStep:
    """Result of :func:`max_safe_step`; arrays broadcast over ``mu`` and ``slope``.

    Attributes:
        mu: Friction coefficients.
        slope_rad: Slopes (rad).
        policy: ``"free"`` or ``"centred"``.
        direction: ``"up"`` or ``"down"``.
        step_m: Largest distance between the feet along the slope (supremum), m; NaN where
            no safe step exists.
        horizontal_step_m: Its horizontal projection ``step_m cos(slope)``, m.
        com_m: COM reaching it, relative to the rear foot (x forward, y left, z up), (..., 3),
            m; NaN where infeasible.
        com_height_m: COM height above the plane along its normal, m.
        binding: ``"friction+leg_length"``, ``"leg_length"`` or ``"slope"`` (infeasible).
        feasible: A safe step exists.
        reason: Why not (``""`` where feasible).
    """

    mu: NDArray
    slope_rad: NDArray
    policy: str
    direction: str
    step_m: NDArray
    horizontal_step_m: NDArray
    com_m: NDArray
    com_height_m: NDArray
    binding: NDArray
    feasible: NDArray
    reason: NDArray


@dataclass(frozen=True)
class SurfaceTable:
    """Maximum safe steps of named surfaces: ``names[i]`` has ``steps.mu[i]``."""

    names: tuple[str, ...]
    steps: SafeStep

    def rows(self) -> list[dict[str, Any]]:
        """One plain dictionary per surface (SI units), e.g. for JSON."""
        s = self.steps
        out = []
        for i, name in enumerate(self.names):
            ok = bool(s.feasible[i])
            out.append(
                {
                    "surface": name,
                    "mu": float(s.mu[i]),
                    "slope_rad": float(s.slope_rad[i]),
                    "policy": s.policy,
                    "direction": s.direction,
                    "step_m": float(s.step_m[i]) if ok else None,
                    "horizontal_step_m": float(s.horizontal_step_m[i]) if ok else None,
                    "com_m": [float(v) for v in s.com_m[i]] if ok else None,
                    "binding": str(s.binding[i]),
                    "reason": str(s.reason[i]),
                }
            )
        return out


def max_safe_step(
    mu: ArrayLike,
    slope_deg: ArrayLike = 0.0,
    *,
    policy: str = "free",
    direction: str = "up",
    robot: RobotParams | None = None,
) -> SafeStep:
    """Largest step with a posture where both feet stick (closed forms in the module doc).

    Args:
        mu: Friction coefficient(s), > 0.
        slope_deg: Slope(s) of the ground, degrees in [0, 90) (like the paper's figures);
            broadcast against ``mu``.
        policy: ``"free"`` (best COM placement) or ``"centred"`` (COM above the middle of the
            feet).
        direction: ``"up"`` or ``"down"`` the slope.
        robot: Leg range; defaults to the paper's Table 1 (55-200 mm).

    Returns:
        A :class:`SafeStep`; fields are 0-d for scalar inputs.

    Raises:
        ParameterError: mu <= 0 or not finite, slope outside [0, 90) degrees, bad policy or
            direction.
        NoSafeStep: Scalar input whose slope is at or beyond the friction angle (array
            inputs give NaN with ``feasible`` False and a ``reason`` instead).
    """
    robot = RobotParams.paper() if robot is None else robot
    robot.require_point_legs("the safe-step closed forms")
    mu_arr = check_range("mu", mu, 0.0, None, low_inclusive=False)
    slope_arr = check_range("slope_deg", slope_deg, 0.0, 90.0, high_inclusive=False, unit="deg")
    if policy not in POLICIES:
        raise ParameterError("policy", policy, "one of " + ", ".join(POLICIES))
    if direction not in DIRECTIONS:
        raise ParameterError("direction", direction, "one of " + ", ".join(DIRECTIONS))
    try:
        mu_b, slope_b = np.broadcast_arrays(mu_arr, np.deg2rad(slope_arr))
    except ValueError as exc:
        raise ParameterError(
            "mu/slope_deg", f"shapes {mu_arr.shape}, {slope_arr.shape}", "shapes that broadcast"
        ) from exc
    a = np.tan(slope_b)
    phi = np.arctan(mu_b)
    feasible = slope_b < phi  # compared as angles: 45 deg with mu = 1 is the limit
    lmax, lmin = robot.leg_max_m, robot.leg_min_m
    q = lmax * np.cos(phi)
    binding = np.where(feasible, "friction+leg_length", "slope").astype(object)
    if policy == "free":
        half = lmax * np.sin(phi)
    else:
        half = np.maximum(mu_b - a, 0.0) * q
        short = np.sqrt((half - a * q) ** 2 + q**2)
        legs = feasible & (short < lmin)
        if np.any(legs):
            h2, q2 = _two_leg_limits(a[legs], q[legs], lmin, lmax)
            half = np.array(half, dtype=float)
            q = np.array(q, dtype=float)
            half[legs], q[legs] = h2, q2
            binding[legs] = "leg_length"
    sign = 1.0 if direction == "up" else -1.0
    tilt = sign * slope_b
    s = half if policy == "free" else half + q * np.tan(tilt)
    com = np.stack(
        [
            s * np.cos(tilt) - q * np.sin(tilt),
            np.zeros_like(s),
            s * np.sin(tilt) + q * np.cos(tilt),
        ],
        axis=-1,
    )
    step = np.where(feasible, 2.0 * half, np.nan)
    com = np.where(feasible[..., None], com, np.nan)
    reason = np.where(
        feasible,
        "",
        np.char.add(
            np.char.add("slope ", np.char.mod("%.3g", np.rad2deg(slope_b))),
            np.char.add(
                " deg is at or beyond the friction angle arctan(mu) = ",
                np.char.add(
                    np.char.mod("%.3g", np.rad2deg(phi)),
                    " deg: no posture keeps both feet sticking",
                ),
            ),
        ),
    )
    result = SafeStep(
        mu=mu_b[()],
        slope_rad=slope_b[()],
        policy=policy,
        direction=direction,
        step_m=step[()],
        horizontal_step_m=(step * np.cos(slope_b))[()],
        com_m=com,
        com_height_m=np.where(feasible, q, np.nan)[()],
        binding=binding.astype(str)[()],
        feasible=feasible[()],
        reason=np.asarray(reason, dtype=str)[()],
    )
    if mu_b.ndim == 0 and not feasible:
        raise NoSafeStep(float(mu_b), float(slope_b), str(result.reason))
    return result


def surface_table(
    surfaces: Mapping[str, float] | None = None,
    slope_deg: float = 0.0,
    *,
    policy: str = "free",
    direction: str = "up",
    robot: RobotParams | None = None,
) -> SurfaceTable:
    """Maximum safe steps for named surfaces (default :data:`SURFACES`), in name order given.

    Raises:
        ParameterError: A bad coefficient (named ``mu[<surface>]``) or slope.
    """
    table = dict(SURFACES if surfaces is None else surfaces)
    if not table:
        raise ParameterError("surfaces", "{}", "at least one named surface")
    for name, value in table.items():
        check_range(f"mu[{name}]", value, 0.0, None, low_inclusive=False)
    mus = np.array([float(v) for v in table.values()])
    steps = max_safe_step(
        mus, np.full(mus.shape, slope_deg), policy=policy, direction=direction, robot=robot
    )
    return SurfaceTable(tuple(table), steps)


def _two_leg_limits(
    a: NDArray, q_corner: NDArray, lmin: float, lmax: float
) -> tuple[NDArray, NDArray]:
    """Centred policy where ``L_min`` binds: meet of the ``L_max`` and ``L_min`` ellipses."""
    prod = (lmax**2 - lmin**2) / (4.0 * a)  # (D/2) * q
    ssum = (lmax**2 + lmin**2) / 2.0  # (D/2)^2 + (1 + a^2) q^2
    disc = np.sqrt(np.maximum(ssum**2 - 4.0 * (1.0 + a**2) * prod**2, 0.0))
    roots = np.stack([(ssum - disc), (ssum + disc)]) / (2.0 * (1.0 + a**2))
    upper = lmax**2 / (1.0 + a**2)
    inside = (roots >= q_corner**2) & (roots <= upper)
    q2 = np.where(inside[0], roots[0], roots[1])
    q = np.sqrt(q2)
    return prod / q, q
