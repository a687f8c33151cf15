"""Where NAO's whole body puts its hips for a COM, two sole poses and a trunk orientation.

The planner's point mass is NAO's whole-body COM and its hips are that COM plus a constant
offset (:data:`slipplan.robots.nao.legs.NOMINAL_HIP_OFFSET_M`, measured in one standing
posture). The whole body does not keep that offset: a leg that swings forward, folds or
trails carries about a fifth of NAO's mass with it, and the torso (with the hips fixed to it)
moves the other way so that the COM stays where the plan put it. On ``stairs_2cm`` the true
hips are up to 19 mm from the constant offset's, which made a swinging leg reach 4 mm
further than the swing timing thought.

:func:`body_hips_m` finds the torso position that gives the COM. The trunk is at its target
orientation; each leg's joints follow from its ankle's position relative to its hip in closed
form (:func:`slipplan.motion.leg_reach.leg_angles_rad`: sole parallel to the trunk, hip
yaw-pitch 0); the arms and head are at the whole-body IK's rest posture
(:data:`slipplan.robots.nao.posture.REST_POSTURE_RAD`). The whole-body COM of that
configuration follows by forward kinematics of all samples at once
(:class:`slipplan.robots.batched.BatchedForwardKinematics`); the torso is moved by the COM's
error and the legs re-solved until the torso stops moving (measured: the error shrinks by a
factor 3-4 per pass). The IK's own hips (forward kinematics of its joints) are these within
0.04 mm on ``stairs_2cm``.
Units: m; frames: world, x forward, y left, z up.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import ParameterError
from slipplan.geometry import SIDES
from slipplan.motion.swing_timing import LegReach
from slipplan.robots.nao.params import link_m

__all__ = [
    "BODY_HIP_MAX_PASSES",
    "BODY_HIP_TOL_M",
    "GAIN_STEP_M",
    "body_hips_m",
    "body_reaches",
    "hip_gains",
    "hip_points_m",
]

#: Most torso updates :func:`body_hips_m` makes (each one batched forward kinematics pass).
BODY_HIP_MAX_PASSES = 30
#: :func:`body_hips_m` stops when no sample's torso moved more than this in a pass (m).
BODY_HIP_TOL_M = 1e-7
#: Finite-difference step (m) of an ankle for :func:`hip_gains`.
GAIN_STEP_M = 1e-3


def hip_points_m() -> NDArray:
    """The left and right hip-pitch axis points in the torso frame (2, 3), m (the hip
    yaw-pitch, roll and pitch axes meet there)."""
    y, z = link_m("HipOffsetY"), link_m("HipOffsetZ")
    return np.array([[0.0, y, -z], [0.0, -y, -z]])


@functools.cache
def _kinematics() -> tuple[Any, Any, NDArray, dict[str, int]]:
    """NAO's model, its batched forward kinematics, the rest configuration in the torso frame
    and each joint's configuration column (built once per process)."""
    from slipplan.robots import load_nao
    from slipplan.robots.batched import BatchedForwardKinematics
    from slipplan.robots.nao.posture import REST_POSTURE_RAD

    nao = load_nao()
    rest = nao.configuration(REST_POSTURE_RAD)  # the leg joints are overwritten
    columns = {name: nao.q_index(name) for name in nao.joint_names}
    return nao, BatchedForwardKinematics(nao, frames=()), rest, columns


def body_hips_m(
    com_m: ArrayLike,
    left_sole: ArrayLike,
    right_sole: ArrayLike,
    trunk_rotation: ArrayLike,
    *,
    max_passes: int = BODY_HIP_MAX_PASSES,
    tol_m: float = BODY_HIP_TOL_M,
) -> NDArray:
    """The hip-pitch axis points (2, T, 3), m (``[left, right]``), of NAO's whole body with
    its COM at ``com_m``, its soles at ``left_sole`` / ``right_sole`` and its trunk at
    ``trunk_rotation``, with the legs in closed form and the arms at the IK's rest posture
    (see the module docstring).

    Args:
        com_m: Whole-body COM (T, 3), m, world frame.
        left_sole: World poses of the left sole frame (T, 4, 4).
        right_sole: World poses of the right sole frame (T, 4, 4).
        trunk_rotation: Trunk (torso) rotations (T, 3, 3) or one (3, 3).
        max_passes: Most torso updates (each one forward kinematics of all samples).
        tol_m: Stop when no sample's torso moved more than this in a pass (m); after
            ``max_passes`` passes the last pass's hips are returned (each pass shrinks the
            error 3-4 fold, so 30 passes take a 0.1 m start below 1e-15 m).

    Raises:
        ParameterError: Arrays of the wrong shapes, or a bad pass count or tolerance.
    """
    com = as_float_array("com_m", com_m)
    if com.ndim != 2 or com.shape[1] != 3:
        raise ParameterError("com_m", f"<array shape {com.shape}>", "an array of shape (T, 3)")
    n = com.shape[0]
    soles = []
    for name, value in (("left_sole", left_sole), ("right_sole", right_sole)):
        pose = as_float_array(name, value)
        if pose.shape != (n, 4, 4):
            raise ParameterError(
                name, f"<array shape {pose.shape}>", f"an array of shape {(n, 4, 4)}"
            )
        soles.append(pose)
    rot = as_float_array("trunk_rotation", trunk_rotation)
    rot = np.broadcast_to(rot, (n, 3, 3)) if rot.shape == (3, 3) else rot
    if rot.shape != (n, 3, 3):
        raise ParameterError(
            "trunk_rotation",
            f"<array shape {rot.shape}>",
            f"an array of shape {(n, 3, 3)} or (3, 3)",
        )
    if not isinstance(max_passes, int) or max_passes < 1:
        raise ParameterError("max_passes", max_passes, "an integer >= 1")
    tol = check_scalar("tol_m", tol_m, 0.0, None, low_inclusive=False, unit="m")

    from slipplan.motion.leg_reach import leg_angles_rad

    _, fk, rest, columns = _kinematics()
    q = np.tile(rest, (n, 1))
    hips_local = hip_points_m()
    foot = link_m("FootHeight")
    ankles = [pose[:, :3, 3] + foot * pose[:, :3, 2] for pose in soles]
    torso = com.copy()
    for _ in range(max_passes):
        for s, side in enumerate(SIDES):
            hip = torso + rot @ hips_local[s]
            rel = np.einsum("tji,tj->ti", rot, ankles[s] - hip)
            for name, angle in leg_angles_rad(side, rel).items():
                q[:, columns[name]] = angle
        com_local, _ = fk(q)
        moved = com - np.einsum("tij,tj->ti", rot, com_local) - torso
        torso += moved
        if np.abs(moved).max() <= tol:
            break
    return np.stack([torso + rot @ hips_local[s] for s in range(2)])


def hip_gains(
    com_m: ArrayLike,
    left_sole: ArrayLike,
    right_sole: ArrayLike,
    trunk_rotation: ArrayLike,
    wanted: ArrayLike | None = None,
) -> tuple[NDArray, NDArray]:
    """:func:`body_hips_m` (2, T, 3) and how each side's hip moves with that side's ankle,
    ``d hip / d ankle`` (2, T, 3, 3), by forward differences of :data:`GAIN_STEP_M` (one
    :func:`body_hips_m` solve of the samples and their variants, stacked). Both hips move
    with the torso, so a side's gain is also the other hip's; a swinging leg's is about the
    leg's share of the mass, negative (the torso moves against the foot).

    Args:
        com_m: Whole-body COM (T, 3), m, world frame.
        left_sole: World poses of the left sole frame (T, 4, 4).
        right_sole: World poses of the right sole frame (T, 4, 4).
        trunk_rotation: Trunk (torso) rotations (T, 3, 3) or one (3, 3).
        wanted: Where each side's gain is wanted (2, T) bool, e.g. where it swings; the
            others are left 0. Default: everywhere.
    """
    com = as_float_array("com_m", com_m)
    n = com.shape[0]
    soles = [as_float_array("left_sole", left_sole), as_float_array("right_sole", right_sole)]
    rot = np.broadcast_to(as_float_array("trunk_rotation", trunk_rotation), (n, 3, 3))
    mask = np.ones((2, n), dtype=bool) if wanted is None else np.asarray(wanted, dtype=bool)
    if mask.shape != (2, n):
        raise ParameterError("wanted", f"<array shape {mask.shape}>", f"an array of shape {(2, n)}")
    rows = [np.arange(n)]
    variants = [(soles[0], soles[1])]
    for s in range(2):
        idx = np.flatnonzero(mask[s])
        for k in range(3):
            moved = soles[s][idx].copy()
            moved[:, k, 3] += GAIN_STEP_M
            rows.append(idx)
            variants.append((moved, soles[1][idx]) if s == 0 else (soles[0][idx], moved))
    every = np.concatenate(rows)
    stacked = body_hips_m(
        com[every],
        np.concatenate([v[0] for v in variants]),
        np.concatenate([v[1] for v in variants]),
        rot[every],
    )
    hips = stacked[:, :n]
    gains = np.zeros((2, n, 3, 3))
    start = n
    for s in range(2):
        idx = rows[1 + 3 * s]
        for k in range(3):
            part = stacked[s, start : start + idx.size]
            gains[s, idx, :, k] = (part - hips[s, idx]) / GAIN_STEP_M
            start += idx.size
    return hips, gains


def body_reaches(
    robot: Any,
    com_m: NDArray,
    poses: list[NDArray],
    contacts: list[NDArray],
    trunk_rotation: NDArray,
    times_s: NDArray,
) -> list[LegReach]:
    """Each leg's swing reach (:meth:`LegReach.of`) with its hip where NAO's whole body puts
    it for the sole ``poses`` ``[left, right]`` (T, 4, 4) and the COM ``com_m`` (T, 3), m,
    and moving with that leg's ankle by :func:`hip_gains` (computed where ``contacts``
    ``[left, right]`` (T,) say the leg swings), so that a swing timing that moves the foot
    moves the hip the whole body's way, to first order. A travel that follows the hip
    follows the COM plus the robot's constant hip offset (the body's progress without the
    foot's own)."""
    hips, gains = hip_gains(com_m, poses[0], poses[1], trunk_rotation, ~np.stack(contacts))
    offsets = np.einsum("ij,sj->si", trunk_rotation, robot.hip_offsets())
    foot = robot.ankle_height_m
    return [
        LegReach.of(
            robot,
            hips[s],
            side,
            times_s,
            gains[s],
            poses[s][:, :3, 3] + foot * poses[s][:, :3, 2],
            com_m + offsets[s],
        )
        for s, side in enumerate(SIDES)
    ]
