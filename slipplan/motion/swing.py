"""Swing-foot trajectories and the rotation and spline maths the gait targets need.

A swing goes from one sole pose to the next in three quintic phases (zero velocity and
acceleration at every phase boundary): a vertical lift-off, a travel along the line between
the two footholds (so on a slope the foot follows the slope), raised by a smooth profile that
keeps the whole sole rectangle a clearance above the terrain (:func:`swing_raise_m`: the foot
rises further only where the sole passes over a stair edge or a bump), and a vertical
touch-down, so the foot cannot scuff the ground. When the phases happen is
:mod:`slipplan.motion.swing_timing`'s business.
Units: m, rad; rotations are 3x3 matrices, poses 4x4 homogeneous transforms.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array
from slipplan.errors import ParameterError
from slipplan.geometry import SIDES, surface_frame
from slipplan.motion.swing_timing import SwingTiming, choose_timing, smoothstep
from slipplan.robots.nao.params import (
    SOLE_CENTRE_X_M,
    SOLE_CENTRE_Y_OUT_M,
    SOLE_LENGTH_M,
    SOLE_WIDTH_M,
)

_TIME_TOL_S = 1e-9
#: Travel (m) over which a swing's raise changes (:func:`swing_raise_m`).
RAMP_M = 0.03
_PROBE_M = 0.001

#: NAO's left sole outline (x_min, x_max, y_min, y_max) in the ``l_sole`` frame (m): the
#: 160 x 88 mm sole box of :mod:`slipplan.robots.nao.params`, centred 20 mm ahead of the sole
#: frame and 3.4 mm outwards (the right sole is its mirror image).
NAO_FOOTPRINT_M = (
    SOLE_CENTRE_X_M - SOLE_LENGTH_M / 2,
    SOLE_CENTRE_X_M + SOLE_LENGTH_M / 2,
    SOLE_CENTRE_Y_OUT_M - SOLE_WIDTH_M / 2,
    SOLE_CENTRE_Y_OUT_M + SOLE_WIDTH_M / 2,
)


@dataclass(frozen=True)
class LandingTilt:
    """A tilt of a swinging sole's reference that a position-servoed leg needs to land flat.

    Under load the PD servos of the stance leg give way, and the swinging sole comes down
    rotated from its reference (in the MuJoCo replay of NAO, toe and outer edge first, see the
    README's ``slipplan simulate`` section). This tilt rotates the reference the other way:
    it grows from zero over the first half of each swing, is held to the touch-down and
    returns to zero over ``settle_s`` of the stance that follows (quintic blends, so poses,
    velocities and accelerations stay continuous). The rotation is about the sole frame's
    origin, so the foothold position is unchanged.

    Attributes:
        toe_up_rad: Rotation about the sole's y axis that lifts its toe (rad).
        outer_edge_up_rad: Rotation about the sole's x axis that lifts its outer edge (rad;
            +y for the left sole, -y for the right).
        settle_s: Time after the touch-down over which the tilt returns to zero (s, > 0).
    """

    toe_up_rad: float = 0.0
    outer_edge_up_rad: float = 0.0
    settle_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ("toe_up_rad", "outer_edge_up_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and abs(value) <= 0.05):
                raise ParameterError(name, value, "a tilt within [-0.05, 0.05] rad")
        if not (np.isfinite(self.settle_s) and 0.0 < self.settle_s <= 1.0):
            raise ParameterError("settle_s", self.settle_s, "(0, 1] s")

    def weights(self, spans: Sequence[tuple], times: NDArray) -> NDArray:
        """Share (T,) of the tilt at ``times`` for one side's contact spans (as
        :func:`side_spans` gives them)."""
        w = np.zeros(times.size)
        for (_, ta, _, _), (tb, _, _, _) in itertools.pairwise(spans):
            rise = (times > ta) & (times <= tb)
            w[rise] = np.maximum(w[rise], smoothstep((times[rise] - ta) / (0.5 * (tb - ta))))
            after = (times > tb) & (times < tb + self.settle_s)
            w[after] = np.maximum(w[after], 1.0 - smoothstep((times[after] - tb) / self.settle_s))
        return w

    def apply(self, poses: NDArray, spans: Sequence[tuple], side: str, times: NDArray) -> NDArray:
        """``poses`` (T, 4, 4) of ``side`` with the tilt applied (a new array)."""
        w = self.weights(spans, times)
        outward = 1.0 if side == "left" else -1.0
        rpy = np.zeros((times.size, 3))
        rpy[:, 0] = outward * self.outer_edge_up_rad * w
        rpy[:, 1] = -self.toe_up_rad * w
        out = poses.copy()
        out[:, :3, :3] = poses[:, :3, :3] @ rpy_to_matrix(rpy)
        return out


def rpy_to_matrix(rpy_rad: ArrayLike) -> NDArray:
    """Rotation matrices (..., 3, 3) R = Rz(yaw) Ry(pitch) Rx(roll) from (..., 3) angles (rad)."""
    rpy = np.asarray(rpy_rad, dtype=float)
    cr, cp, cy = np.cos(rpy[..., 0]), np.cos(rpy[..., 1]), np.cos(rpy[..., 2])
    sr, sp, sy = np.sin(rpy[..., 0]), np.sin(rpy[..., 1]), np.sin(rpy[..., 2])
    rows = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def footprint_points(box_m: ArrayLike, spacing_m: float = 0.01) -> NDArray:
    """Points (n, 3) covering a sole rectangle in its own frame (z = 0), edges included.

    Args:
        box_m: ``(x_min, x_max, y_min, y_max)`` of the sole outline in the sole frame (m).
        spacing_m: Largest distance between neighbouring points along x and y (m).
    """
    box = as_float_array("footprint_m", box_m, shape=(4,)).reshape(4)
    if not (box[0] <= box[1] and box[2] <= box[3]):
        raise ParameterError("footprint_m", tuple(box), "(x_min <= x_max, y_min <= y_max) in m")
    nx = max(2, int(np.ceil((box[1] - box[0]) / spacing_m)) + 1)
    ny = max(2, int(np.ceil((box[3] - box[2]) / spacing_m)) + 1)
    gx, gy = np.meshgrid(np.linspace(box[0], box[1], nx), np.linspace(box[2], box[3], ny))
    return np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])


def swing_raise_m(
    start: NDArray,
    end: NDArray,
    height: Callable[[NDArray, NDArray], ArrayLike],
    clearance_m: float,
    footprint: NDArray,
    ramp_m: float = RAMP_M,
) -> tuple[NDArray, NDArray]:
    """How high (m) above the line from ``start`` to ``end`` the sole travels, as a function of
    the travel share: ``(shares (n,), raise (n,))``, to be interpolated linearly.

    At each share the raise is at least the least one that keeps every point of ``footprint``
    ((k, 3) in the sole frame), carried by the sole along the line (tilted as it is there),
    ``clearance_m`` above ``height(x, y)``. The requirement is probed every millimetre of
    travel (plus the most the sole rises or turns between two probes, so that an edge crossed
    between probes is cleared as well), widened by ``ramp_m`` of travel on either side and
    smoothed by three moving averages (a cubic B-spline), so the raise changes smoothly over
    ``ramp_m`` and never falls below it: the foot rises only as much, and only where, the sole
    passes over something higher (a stair edge, a bump), and on a slope it follows the slope.
    A travel shorter than ``ramp_m`` keeps the largest requirement throughout.
    """
    delta = end[:3, 3] - start[:3, 3]
    rel = log_so3((start[:3, :3].T @ end[:3, :3])[None])[0]
    travel_m = float(np.linalg.norm(delta[:2]))
    n = max(33, int(np.ceil(travel_m / _PROBE_M)) + 1)
    u = np.linspace(0.0, 1.0, n)
    rot = start[:3, :3] @ exp_so3(u[:, None] * rel)
    probe = start[:3, 3] + u[:, None] * delta
    probe = probe[:, None, :] + np.einsum("nij,kj->nki", rot, footprint)
    need = np.max(height(probe[..., 0], probe[..., 1]) - probe[..., 2], axis=1)
    # Between two probes the sole moves up or down by at most this (its line's rise and its
    # turn): an edge crossed between probes needs at most this more than the next probe says.
    between = (abs(delta[2]) + float(np.linalg.norm(rel)) * _radius(footprint)) / (n - 1)
    need = np.maximum(need, 0.0) + clearance_m + between
    box = round(ramp_m / 3.0 / max(travel_m, 1e-12) * (n - 1)) // 2 * 2 + 1
    if travel_m <= ramp_m or box < 3:
        return u, np.full(n, float(need.max()))
    half = (box - 1) // 2
    reach = 3 * half + 1  # the averages look 3 * half probes away; widen by one more
    padded = np.pad(need, reach + 3 * half, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * reach + 1)
    out = windows.max(axis=1)
    kernel = np.full(box, 1.0 / box)
    for _ in range(3):
        out = np.convolve(out, kernel, mode="valid")
    return u, out


def _radius(footprint: NDArray) -> float:
    """Largest distance of a footprint point from the sole frame's origin (m)."""
    return float(np.max(np.linalg.norm(np.asarray(footprint, dtype=float), axis=1)))


def swing_poses(
    start: NDArray,
    end: NDArray,
    phase: NDArray,
    height: Callable[[NDArray, NDArray], ArrayLike],
    clearance_m: float,
    footprint: NDArray,
    timing: SwingTiming | float,
    hip_progress: NDArray | None = None,
    raise_profile: tuple[NDArray, NDArray] | None = None,
) -> NDArray:
    """Sole poses (n, 4, 4) of one swing at ``phase`` in [0, 1] between two sole poses.

    Lift vertically from ``start``, travel along the straight line from ``start`` to ``end``
    raised as :func:`swing_raise_m` says, then come down vertically onto ``end``, on the
    phases of ``timing`` (a :class:`SwingTiming`, or a vertical fraction for
    :meth:`SwingTiming.symmetric`), with ``hip_progress`` (n,) for a timing that follows the
    hip. ``raise_profile``: :func:`swing_raise_m` of these poses, if already computed. The
    rotation blends geodesically during the travel.
    """
    if not isinstance(timing, SwingTiming):
        timing = SwingTiming.symmetric(float(timing))
    lift, travel, drop = timing.profiles(phase, hip_progress)
    if raise_profile is None:
        raise_profile = swing_raise_m(start, end, height, clearance_m, footprint)
    shares, raises = raise_profile
    raise_m = np.interp(travel, shares, raises)
    rel = log_so3((start[:3, :3].T @ end[:3, :3])[None])[0]
    out = np.tile(np.eye(4), (travel.size, 1, 1))
    out[:, :3, 3] = start[:3, 3] + travel[:, None] * (end[:3, 3] - start[:3, 3])
    out[:, 2, 3] += raise_m * (lift - drop)
    out[:, :3, :3] = start[:3, :3] @ exp_so3(travel[:, None] * rel)
    return out


def natural_cubic(x: NDArray, y: NDArray, xq: NDArray) -> NDArray:
    """Natural cubic spline through (x, y) (y of shape (N, d)) evaluated at xq."""
    n = x.size
    h = np.diff(x)
    if n == 2:
        w = np.clip((xq - x[0]) / h[0], 0.0, 1.0)[:, None]
        return y[0] + w * (y[1] - y[0])
    # Second derivatives m (m_0 = m_{n-1} = 0): tridiagonal system, Thomas algorithm.
    rhs = 6.0 * (np.diff(y[1:], axis=0) / h[1:, None] - np.diff(y[:-1], axis=0) / h[:-1, None])
    diag = 2.0 * (h[:-1] + h[1:])
    off = h[1:-1]
    c = np.zeros(n - 2)
    d = np.zeros_like(rhs)
    for i in range(n - 2):
        denom = diag[i] - (off[i - 1] * c[i - 1] if i > 0 else 0.0)
        c[i] = off[i] / denom if i < n - 3 else 0.0
        d[i] = (rhs[i] - (off[i - 1] * d[i - 1] if i > 0 else 0.0)) / denom
    m = np.zeros_like(y)
    for i in range(n - 3, -1, -1):
        m[i + 1] = d[i] - (c[i] * m[i + 2] if i < n - 3 else 0.0)
    k = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, n - 2)
    t = (xq - x[k])[:, None]
    hk = h[k][:, None]
    b = (y[k + 1] - y[k]) / hk - hk * (2.0 * m[k] + m[k + 1]) / 6.0
    return y[k] + b * t + m[k] / 2.0 * t**2 + (m[k + 1] - m[k]) / (6.0 * hk) * t**3


def log_so3(rot: NDArray) -> NDArray:
    """Rotation vectors (n, 3) of rotation matrices (n, 3, 3)."""
    cos = np.clip((np.trace(rot, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos)
    vee = np.stack(
        [rot[:, 2, 1] - rot[:, 1, 2], rot[:, 0, 2] - rot[:, 2, 0], rot[:, 1, 0] - rot[:, 0, 1]],
        axis=1,
    )
    sin = np.sin(angle)
    scale = np.where(sin > 1e-9, angle / (2.0 * np.where(sin > 1e-9, sin, 1.0)), 0.5)
    out = vee * scale[:, None]
    near_pi = angle > np.pi - 1e-6
    if np.any(near_pi):
        for k in np.flatnonzero(near_pi):
            axis = np.sqrt(np.clip((np.diag(rot[k]) + 1.0) / 2.0, 0.0, None))
            out[k] = angle[k] * axis
    return out


def exp_so3(vec: NDArray) -> NDArray:
    """Rotation matrices (n, 3, 3) of rotation vectors (n, 3) (Rodrigues)."""
    angle = np.linalg.norm(vec, axis=1)
    safe = np.where(angle > 1e-12, angle, 1.0)
    axis = vec / safe[:, None]
    k = np.zeros((vec.shape[0], 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    s = np.sin(angle)[:, None, None]
    c = (1.0 - np.cos(angle))[:, None, None]
    return np.eye(3) + s * k + c * (k @ k)


def matrix_to_rpy(rot: ArrayLike) -> NDArray:
    """Roll, pitch, yaw (..., 3) of rotation matrices (..., 3, 3), inverse of
    :func:`rpy_to_matrix` for pitch in (-pi/2, pi/2)."""
    r = np.asarray(rot, dtype=float)
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    pitch = np.arcsin(np.clip(-r[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def side_spans(footholds: Sequence[Any], side: str, yaw: float) -> list[tuple]:
    """The contact spans of one side as (t_start_s, t_end_s, sole pose (4, 4), index), sorted.

    Raises:
        ParameterError: A foothold without the fields, on no side, ending before it starts,
            overlapping the previous one, or reached from elsewhere in zero time.
    """
    spans = []
    for i, fh in enumerate(footholds):
        try:
            fh_side, pos, normal = fh.side, fh.position_m, fh.normal
            t0, t1 = float(fh.t_start_s), float(fh.t_end_s)
        except (AttributeError, TypeError, ValueError) as exc:
            raise ParameterError(
                f"footholds[{i}]", fh, "side, position_m, normal, t_start_s, t_end_s"
            ) from exc
        if fh_side not in SIDES:
            raise ParameterError(f"footholds[{i}].side", fh_side, "'left' or 'right'")
        if fh_side != side:
            continue
        if not t1 >= t0:
            raise ParameterError(f"footholds[{i}].t_end_s", t1, f"a time >= t_start_s={t0:g} s")
        pose = np.eye(4)
        pose[:3, :3] = surface_frame(normal, yaw)
        pose[:3, 3] = as_float_array(f"footholds[{i}].position_m", pos, shape=(3,)).reshape(3)
        spans.append((t0, t1, pose, i))
    spans.sort(key=lambda s: s[0])
    for a, b in itertools.pairwise(spans):
        if b[0] < a[1] - _TIME_TOL_S:
            raise ParameterError(
                f"footholds[{b[3]}].t_start_s",
                b[0],
                f"a time after the previous {side} foothold ends ({a[1]:g} s)",
            )
        if b[0] - a[1] <= _TIME_TOL_S and np.abs(b[2] - a[2]).max() > 1e-9:
            raise ParameterError(
                f"footholds[{b[3]}].t_start_s",
                b[0],
                "a swing of non-zero duration before a foothold elsewhere",
            )
    return spans


def sole_track(  # type: ignore[no-untyped-def]
    spans, side, times, height, clearance, footprint, frac, reach=None, landing=None
) -> tuple[NDArray, NDArray]:
    """Sole poses (T, 4, 4) and contact flags (T,) of one side at ``times`` from its spans;
    ``footprint`` (k, 3): the sole's clearance points in its frame (see :func:`swing_poses`).

    Without ``reach`` every swing has the symmetric timing of the vertical fraction ``frac``;
    with a :class:`~slipplan.motion.swing_timing.LegReach`, the timing
    :func:`~slipplan.motion.swing_timing.choose_timing` picks. ``landing``: a
    :class:`LandingTilt` applied to the poses, or ``None``.

    Raises:
        ParameterError: Footholds that do not cover the first and last times.
    """
    if not spans or spans[0][0] > times[0] + _TIME_TOL_S or spans[-1][1] < times[-1] - _TIME_TOL_S:
        raise ParameterError(
            "footholds",
            f"{len(spans)} {side} footholds",
            f"{side} footholds covering the first and last times ({times[0]:g} s, {times[-1]:g} s)",
        )
    poses = np.tile(np.eye(4), (times.size, 1, 1))
    contact = np.zeros(times.size, dtype=bool)
    for t0, t1, pose, _ in spans:
        on = (times >= t0 - _TIME_TOL_S) & (times <= t1 + _TIME_TOL_S)
        poses[on] = pose
        contact[on] = True
    for (_, ta, pa, _), (tb, _, pb, _) in itertools.pairwise(spans):
        inside = (times > ta + _TIME_TOL_S) & (times < tb - _TIME_TOL_S)
        if not np.any(inside):
            continue
        phase = (times[inside] - ta) / (tb - ta)
        profile = swing_raise_m(pa, pb, height, clearance, footprint)
        make = functools.partial(
            swing_poses, pa, pb, phase, height, clearance, footprint, raise_profile=profile
        )
        if reach is None:
            poses[inside] = make(SwingTiming.symmetric(frac), None)
        else:
            poses[inside] = choose_timing(make, reach, np.flatnonzero(inside), pa, pb, frac)
    if landing is not None:
        poses = landing.apply(poses, spans, side, times)
    return poses, contact
