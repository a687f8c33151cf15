"""Friction of a flat rectangular sole: the one bound on its force and yaw moment that the
planner and the verification share.

A sole pressing with the normal force ``f_n`` at its centre of pressure (CoP) exerts a
tangential force ``f_t`` and a yaw moment ``tau`` about the normal at the CoP. The bound is the
soft-finger condition

    |f_t| + |tau| / r <= mu f_n                    (r: a torsion radius of the sole at the CoP)

It is sufficient for any ``r`` that a pressure ``p`` on the sole, with that CoP and point-
symmetric about it, reaches as its mean distance from the CoP. Coulomb friction ``mu p`` along
one direction ``e`` gives the force ``mu f_n e`` and no moment about the CoP (the CoP is the
centroid of ``p``); friction ``mu p`` around the CoP gives no force (the symmetric points'
tractions cancel) and the moment ``mu f_n r``. Every point of the segment between the two
traction fields keeps each traction inside its own cone (the cone is convex), so every ``(f_t,
tau)`` of the diamond above is realisable. It is exact for pure sliding (eq. 4) and conservative
elsewhere (the exact contact wrench cone of a rectangle, Caron, Pham and Nakamura, ICRA 2015, is
larger).

The two sides use two radii of the same condition:

* the verification :func:`torsion_radius_m`, from equal loads at the corners of the largest
  rectangle centred on the CoP (a rigid sole on a rigid floor may press so; the simulation's
  box contact presses at the corners); :func:`torsion_bound_m` is the largest mean distance
  of any pressure with that CoP, above which no sole resists a twist;
* the planner a smooth, smaller one, :func:`disc_radius_m`: a CoP at least ``m`` inside every
  edge has a disc of radius ``m`` about it on the sole, and two point loads at the ends of its
  diameter reach the mean distance ``m`` (point-symmetric); so ``m <= torsion_radius_m``
  there and the planner's accepted wrenches are accepted by the verification.

Both functions here are plain arithmetic: :func:`soft_finger_rows` takes numpy arrays or
CasADi symbols alike.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "disc_radius_m",
    "soft_finger_rows",
    "soft_finger_utilisation",
    "torsion_bound_m",
    "torsion_radius_m",
]


def soft_finger_rows(normal_part: Any, tangential_sq: Any, mu: Any, torsion: Any) -> tuple:
    """The soft-finger bound ``|f_t| + |t| <= mu f_n`` as four smooth rows, all ``>= 0``
    exactly when it holds (numpy or CasADi).

    Args:
        normal_part: ``f_n`` (any force unit).
        tangential_sq: ``|f_t|^2`` (that unit squared).
        mu: Friction coefficient.
        torsion: ``t = tau / r``: the yaw moment over the torsion radius (the force unit).

    Returns:
        ``(linear, squared)``: ``(mu f_n - t, mu f_n + t)`` and their squares less
        ``|f_t|^2`` (the squared rows keep the gradients finite at ``f_t = 0``).
    """
    reach = (mu * normal_part - torsion, mu * normal_part + torsion)
    return reach, tuple(r * r - tangential_sq for r in reach)


def soft_finger_utilisation(
    tangential_n: Any, yaw_moment_nm: Any, normal_n: Any, mu: Any, radius_m: Any
) -> NDArray:
    """``(|f_t| + |tau| / r) / (mu f_n)``: below 1 the sole holds (vectorised; NaN where
    ``f_n <= 0``; infinite for a yaw moment with ``r = 0``, a CoP at a corner).

    Args:
        tangential_n: ``|f_t|`` (N).
        yaw_moment_nm: ``tau`` about the normal at the CoP (N m).
        normal_n: ``f_n`` (N).
        mu: Friction coefficient.
        radius_m: Torsion radius at the CoP (m).
    """
    f_t = np.abs(np.asarray(tangential_n, dtype=float))
    tau = np.abs(np.asarray(yaw_moment_nm, dtype=float))
    f_n = np.asarray(normal_n, dtype=float)
    radius = np.asarray(radius_m, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        twist = np.where(tau > 0.0, tau / radius, 0.0)
        return np.where(f_n > 0.0, (f_t + twist) / (mu * f_n), np.nan)


def disc_radius_m(cop_margin_m: float) -> float:
    """The planner's torsion radius: the CoP's margin to the sole edges (m), a lower bound of
    :func:`torsion_radius_m` for every CoP that far inside the sole (module docstring)."""
    return float(cop_margin_m)


def torsion_radius_m(offset_x_m: Any, offset_y_m: Any, half_x_m: float, half_y_m: float) -> NDArray:
    """The verification's torsion radius at a CoP ``(x, y)`` from the centre of a ``2 a x 2 b``
    sole (m), vectorised: ``sqrt((a - |x|)^2 + (b - |y|)^2)``, zero outside the sole.

    Equal loads at the corners of the largest rectangle centred on the CoP that fits on the
    sole (half sides ``a - |x|``, ``b - |y|``) have that mean distance from the CoP, and, being
    point-symmetric about it, their twist tractions sum to no force: the radius the module
    docstring's argument needs. ``sqrt(a^2 + b^2)`` at the centre, ``b`` at the middle of an end
    edge, ``a`` at the middle of a side, zero at a corner; at least the smallest edge margin
    times sqrt(2) (so at least :func:`disc_radius_m`), at most :func:`torsion_bound_m`.

    Args:
        offset_x_m: CoP offset from the sole centre along the sole's length (m).
        offset_y_m: CoP offset across it (m).
        half_x_m: Half the sole's length ``a`` (m).
        half_y_m: Half its width ``b`` (m).
    """
    dx = half_x_m - np.abs(np.asarray(offset_x_m, dtype=float))
    dy = half_y_m - np.abs(np.asarray(offset_y_m, dtype=float))
    return np.where((dx >= 0.0) & (dy >= 0.0), np.hypot(dx, dy), 0.0)


def torsion_bound_m(offset_x_m: Any, offset_y_m: Any, half_x_m: float, half_y_m: float) -> NDArray:
    """The largest mean distance from the CoP of a pressure on a ``2 a x 2 b`` sole with its
    centre of pressure at ``(x, y)`` from the sole centre (m), vectorised: no friction on the
    sole resists a yaw moment about the CoP above ``mu f_n`` times it (an upper bound; the
    twist tractions of an unsymmetric pressure also push, so it is not a radius of the
    sufficient bound).

    The mean distance is linear in the pressure, so its maximum over the distributions with
    that CoP is at one on the four corners (as a rigid sole on a rigid floor may press, and as
    the simulation's box contact does). With ``u = x / a``, ``v = y / b`` the corner weights are
    ``(1 +- u)(1 +- v) / 4 +- t`` and the mean distance is linear in ``t``: the maximum is at
    an end of the interval of ``t`` that keeps every weight non-negative. ``sqrt(a^2 + b^2)``
    at the centre, ``b`` at the middle of an end edge, zero at a corner and outside the sole.

    Args:
        offset_x_m: CoP offset from the sole centre along the sole's length (m).
        offset_y_m: CoP offset across it (m).
        half_x_m: Half the sole's length ``a`` (m).
        half_y_m: Half its width ``b`` (m).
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
