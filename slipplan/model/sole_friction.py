"""Friction of a flat rectangular sole: the one bound on its force and yaw moment that the
planner and the verification share.

A sole pressing with the normal force ``f_n`` at its centre of pressure (CoP) exerts a
tangential force ``f_t`` and a yaw moment ``tau`` about the normal at the CoP. The bound is the
soft-finger condition::

    |f_t| + |tau| / r <= mu f_n                    (r: a torsion radius of the sole at the CoP)

It is sufficient for any ``r`` that some pressure ``p`` on the sole with that CoP reaches as the
moment of a twist with no net force, over ``mu f_n``. Coulomb friction ``mu p`` along one
direction ``e`` gives the force ``mu f_n e`` and no moment about the CoP (the CoP is the
centroid of ``p``); the twist gives no force and the moment ``mu f_n r``. Every point of the
segment between the two traction fields keeps each traction inside its own cone (the cone is
convex), so every ``(f_t, tau)`` of the diamond above is realisable. A pressure point-symmetric
about the CoP twists about the CoP with its mean distance as ``r``; in general the twist turns
about the pressure's weighted geometric median. The bound is exact for pure sliding (eq. 4)
and pure twisting (with :func:`twist_radius_m`) and conservative between them (the exact
contact wrench cone of a rectangle, Caron, Pham and Nakamura, ICRA 2015, is larger).

The two sides use two radii of the same condition:

* the verification the exact one, :func:`twist_radius_m` (the largest twist friction resists
  with no net force, for a rigid sole: pressure at the corners, turning about their weighted
  geometric median), computed only where the cheap :func:`torsion_radius_m` (equal loads at
  the corners of the largest rectangle centred on the CoP; exact at the centre and the middles
  of the edges) does not already pass the sole; :func:`torsion_bound_m`, the largest mean
  distance of any pressure with that CoP, bounds every radius from above;
* the planner a smooth, smaller one, :func:`disc_radius_m`: a CoP at least ``m`` inside every
  edge has a disc of radius ``m`` about it on the sole, and two point loads at the ends of its
  diameter reach the mean distance ``m`` (point-symmetric); so ``m <= torsion_radius_m``
  there and the planner's accepted wrenches are accepted by the verification.

:func:`soft_finger_rows` is plain arithmetic: it takes numpy arrays or CasADi symbols alike.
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
    "twist_radius_m",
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


def twist_radius_m(offset_x_m: Any, offset_y_m: Any, half_x_m: float, half_y_m: float) -> NDArray:
    """The exact torsion radius of a rigid ``2 a x 2 b`` sole at a CoP ``(x, y)`` from its
    centre (m), vectorised: the largest yaw moment friction resists with no tangential force,
    over ``mu f_n``.

    For a pressure ``p`` the twist with no net force turns about the weighted geometric median
    ``c`` of ``p`` (where the unit tractions balance) and resists ``mu min_c sum p |x - c|``;
    the largest over the pressures with that CoP is at corner pressures (``|x - c|`` is convex,
    so its largest mean with a given centroid is at the rectangle's vertices; minimax over
    ``c``), which form one family ``(1 +- u)(1 +- v) / 4 +- t``. So the radius is ``max_t
    min_c sum_i w_i(t) |x_i - c|``: concave in ``t`` (a golden-section search) and
    convex in ``c`` (Weiszfeld's iteration, warm-started). Each value is certified from below
    by the dual of the median (unit-bounded tractions summing to zero), so the radius never
    exceeds the exact one. At least :func:`torsion_radius_m` and at most
    :func:`torsion_bound_m`; costly (about 300 array passes whatever the number of CoPs), so
    the verification asks for it only where the cheaper radius would not do.

    Args:
        offset_x_m: CoP offset from the sole centre along the sole's length (m).
        offset_y_m: CoP offset across it (m).
        half_x_m: Half the sole's length ``a`` (m).
        half_y_m: Half its width ``b`` (m).
    """
    x = np.atleast_1d(np.asarray(offset_x_m, dtype=float))
    y = np.atleast_1d(np.asarray(offset_y_m, dtype=float))
    x, y = np.broadcast_arrays(x, y)
    shape = np.shape(np.broadcast_arrays(np.asarray(offset_x_m), np.asarray(offset_y_m))[0])
    u = np.clip(x.ravel() / half_x_m, -1.0, 1.0)
    v = np.clip(y.ravel() / half_y_m, -1.0, 1.0)
    corners = np.array([[1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0]]) * [half_x_m, half_y_m]
    base = (
        np.stack([(1 + u) * (1 + v), (1 - u) * (1 - v), (1 + u) * (1 - v), (1 - u) * (1 + v)], 1)
        / 4
    )
    sign = np.array([1.0, 1.0, -1.0, -1.0])
    cop = np.stack([u * half_x_m, v * half_y_m], axis=1)

    start = cop.copy()  # Weiszfeld's start, warmed by the last evaluation
    gaps = np.linalg.norm(corners[:, None] - corners[None], axis=2)  # (4, 4) corner to corner
    unit_to = (corners[None] - corners[:, None]) / np.maximum(gaps, 1e-300)[..., None]

    def median_cost(t: NDArray, steps: int) -> NDArray:
        """A lower bound of ``min_c sum w |x_i - c|`` (certified: for unit-bounded ``e_i``
        with ``sum w_i e_i = 0``, ``sum w_i |x_i - c| >= sum w_i e_i . x_i`` for every c)."""
        w = np.maximum(base + t[:, None] * sign, 0.0)  # (S, 4)
        c = start
        for _ in range(steps):
            d = np.maximum(np.linalg.norm(corners[None] - c[:, None], axis=2), 1e-12)
            k = w / d
            c = (k @ corners) / np.sum(k, axis=1, keepdims=True)
        start[:] = c
        gap = corners[None] - c[:, None]  # (S, 4, 2)
        d = np.linalg.norm(gap, axis=2)
        e = np.where(d[..., None] > 1e-9, gap / np.maximum(d, 1e-9)[..., None], 0.0)
        g = np.einsum("si,sij->sj", w, e) / np.sum(w, axis=1, keepdims=True)
        e = (e - g[:, None]) / (1.0 + np.linalg.norm(g, axis=1))[:, None, None]
        bound = np.einsum("si,sij,ij->s", w, e, corners)
        # the median at corner j: unit tractions towards the other corners, corner j's own
        # balancing them (exact when it is the median, scaled into the unit disc otherwise)
        for j in range(4):
            pull = w @ unit_to[j]  # (S, 2): sum_i w_i e_i, i != j
            scale = np.maximum(1.0, np.linalg.norm(pull, axis=1) / np.maximum(w[:, j], 1e-300))
            bound = np.maximum(bound, (w @ gaps[j]) / scale)
        return bound

    lo = np.maximum(-base[:, 0], -base[:, 1])
    hi = np.minimum(base[:, 2], base[:, 3])
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    f1, f2 = median_cost(x1, _WEISZFELD_STEPS), median_cost(x2, _WEISZFELD_STEPS)
    best = np.maximum(f1, f2)
    for _ in range(_GOLDEN_STEPS):
        left = f1 > f2  # maximising: keep the better side
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x1n = np.where(left, hi - ratio * (hi - lo), x2)
        x2n = np.where(left, x1, lo + ratio * (hi - lo))
        new = median_cost(np.where(left, x1n, x2n), _WARM_STEPS)
        best = np.maximum(best, new)
        f1, f2 = np.where(left, new, f2), np.where(left, f1, new)
        x1, x2 = x1n, x2n
    # every evaluated value is a certified radius of its pressure; the cheap one is one too
    radius = np.maximum(best, torsion_radius_m(cop[:, 0], cop[:, 1], half_x_m, half_y_m))
    inside = (np.abs(x.ravel()) <= half_x_m) & (np.abs(y.ravel()) <= half_y_m)
    return np.where(inside, radius, 0.0).reshape(shape)


#: Golden-section steps over the corner-weight parameter (the bracket shrinks 0.618^30,
#: to 5e-7 of its width), Weiszfeld steps from the CoP and from the last evaluation.
_GOLDEN_STEPS = 30
_WEISZFELD_STEPS = 40
_WARM_STEPS = 8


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
