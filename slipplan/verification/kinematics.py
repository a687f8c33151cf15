"""Forward kinematics of a NAO joint trajectory, placed in the world from its joint angles alone.

A :class:`~slipplan.motion.trajectory.JointTrajectory` holds joint angles only: no torso pose. The
world placement is reconstructed the way a robot's odometry does it, under one assumption -
**a sole in contact does not move and lies flat on the terrain** (its z axis along the surface
normal):

1. forward kinematics of the pinocchio model gives, per sample, the COM and both sole poses
   relative to the torso (:func:`relative_kinematics`, all samples at once with
   :class:`~slipplan.robots.batched.BatchedForwardKinematics`; checked against pinocchio's
   own per-sample forward kinematics, :func:`relative_kinematics_pinocchio`);
2. one sole is the *anchor*. The first anchor (the left sole, or the right one when only it is
   in contact at the first sample) is put on the terrain at ``anchor_xy_m`` with heading
   ``anchor_yaw_rad``; the torso pose follows from the anchor's relative pose, and from it the
   COM and the other sole;
3. when the anchor leaves the ground, the other sole - in contact - becomes the anchor, at the
   world pose it had at the previous sample.

Contacts come from the caller (``contacts``, e.g. the IK's) or are inferred: a sole is in
contact when its gap to the terrain is within ``gap_tol_m`` and it moves slower than
``velocity_tol_mps``; the anchor is handed over when the other sole would sink more than
``_SINK_M`` below the terrain (which is what the kinematics shows when the anchor lifts).

Velocities and accelerations are three-point finite differences over the (possibly
non-uniform) sample times (:mod:`~slipplan.verification.differences`): central inside,
one-sided at both ends, exact for quadratics. A sole's velocity while in contact is
differenced within its contact run (one-sided at touch-down and lift-off), so that the
swing's motion does not leak into the first and last samples on the ground. Velocities are
second-order accurate everywhere; accelerations second-order inside and first-order at the
first and last samples. With fewer than three samples, accelerations are zero and
velocities the two-point slope.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import ParameterError
from slipplan.geometry import surface_frame
from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots import NaoModel, load_nao
from slipplan.robots.batched import BatchedForwardKinematics
from slipplan.terrain import Flat
from slipplan.verification.differences import (
    apply_stencil,
    contact_velocities,
    derivative,
    stencil_weights,
)
from slipplan.verification.surface import FLAT, TerrainLike

__all__ = [
    "TrajectoryKinematics",
    "batched_kinematics",
    "first_anchor",
    "relative_kinematics",
    "relative_kinematics_pinocchio",
    "trajectory_kinematics",
]

SOLE_FRAMES = ("l_sole", "r_sole")
#: The other sole is below the terrain by more than this (m) when the anchor has lifted.
_SINK_M = 1e-6
#: Defaults of the contact tolerances, shared by :func:`trajectory_kinematics`,
#: :func:`~slipplan.verification.verify.verify` and ``slipplan verify``: a sole in contact is
#: within GAP_TOL_M (m) of the terrain and, at rest, slower than VELOCITY_TOL_MPS (m/s).
GAP_TOL_M = 1e-3
VELOCITY_TOL_MPS = 5e-3
#: Samples placed per look-ahead step of the anchor hand-over search.
_CHUNK = 64


def first_anchor(contacts: ArrayLike | None) -> int:
    """The sole the world placement anchors first: 0 (left) unless only the right sole is in
    contact at the first sample (1). ``contacts`` is (T, 2) ``[left, right]`` or None (left).

    The one statement of the anchor rule: the pipeline and ``slipplan verify`` put the
    first anchor where this sole starts (``anchor_xy_m``).
    """
    if contacts is None:
        return 0
    first = np.asarray(contacts)[0]
    return 1 if not first[0] and first[1] else 0


def scalar(name: str, value: Any, low: float | None, unit: str) -> float:
    """:func:`~slipplan._validate.check_scalar` (finite, ``>= low``), without its array work
    for a plain float."""
    if type(value) is float and math.isfinite(value) and (low is None or value >= low):
        return value
    return check_scalar(name, value, low, None, unit=unit)


@dataclass(frozen=True)
class TrajectoryKinematics:
    """World kinematics of a joint trajectory (index 0 = left sole, 1 = right sole).

    Attributes:
        times_s: Sample times (T,), s.
        com_m: Whole-body COM (T, 3), m.
        com_vel_mps: COM velocity (T, 3), m/s (finite differences).
        com_acc_mps2: COM acceleration (T, 3), m/s^2 (second finite differences).
        torso_pose: Torso pose in the world (T, 4, 4).
        sole_pose: Sole poses in the world (T, 2, 4, 4).
        sole_velocity_mps: Sole origin velocities (T, 2, 3), m/s (finite differences).
        gap_m: Sole origin height above the terrain along its normal (T, 2), m.
        normal: Terrain normal under each sole (T, 2, 3).
        contacts: Contact flags used (T, 2), given or inferred.
        contacts_inferred: Whether ``contacts`` were inferred.
        anchor: Index of the anchor sole per sample (T,).
    """

    times_s: NDArray
    com_m: NDArray
    com_vel_mps: NDArray
    com_acc_mps2: NDArray
    torso_pose: NDArray
    sole_pose: NDArray
    sole_velocity_mps: NDArray
    gap_m: NDArray
    normal: NDArray
    contacts: NDArray
    contacts_inferred: bool
    anchor: NDArray

    @property
    def sole_position_m(self) -> NDArray:
        """Sole origins in the world (T, 2, 3), m."""
        return self.sole_pose[..., :3, 3]


def configurations(trajectory: JointTrajectory, nao: NaoModel) -> NDArray:
    """pinocchio configurations (T, nq), torso at the origin; absent joints stay at 0 rad."""
    neutral, target, order = _q_layout(nao, trajectory.joint_names)
    q = np.empty((trajectory.n_samples, neutral.size))
    q[:] = neutral
    q[:, target] = trajectory.positions_rad if order is None else trajectory.positions_rad[:, order]
    return q


_LAST_LAYOUT: list[tuple[NaoModel, tuple[str, ...], Any]] = []


def _q_layout(nao: NaoModel, names: tuple[str, ...]) -> Any:
    """Neutral configuration, the q columns of the joints (a slice when they are consecutive)
    and the order of the trajectory's columns into them (None: as they are); cached for the
    last model and names."""
    if not _LAST_LAYOUT or _LAST_LAYOUT[0][0] is not nao or _LAST_LAYOUT[0][1] != names:
        index = np.array([nao.q_index(name) for name in names], dtype=np.intp)
        layout: tuple[NDArray, Any, Any] = (nao.neutral(), index, None)
        order = np.argsort(index)
        if index.size and np.array_equal(index[order], np.arange(index.min(), index.max() + 1)):
            columns = slice(int(index.min()), int(index.max()) + 1)
            same = np.array_equal(order, np.arange(index.size))
            layout = (layout[0], columns, None if same else order)
        _LAST_LAYOUT[:] = [(nao, names, layout)]
    return _LAST_LAYOUT[0][2]


@cache
def default_nao() -> NaoModel:
    """The packaged NAO model, loaded once per process (its pinocchio ``data`` is not used by
    the batched kinematics, so sharing it is safe)."""
    return load_nao()


def relative_kinematics_pinocchio(
    trajectory: JointTrajectory, nao: NaoModel | None = None
) -> tuple[NDArray, NDArray]:
    """COM (T, 3) and sole poses (T, 2, 4, 4) in the torso frame, one pinocchio call per
    sample (the reference :func:`relative_kinematics` is checked against)."""
    import pinocchio as pin

    nao = load_nao() if nao is None else nao
    model, data = nao.model, nao.data
    frames = [nao.frame_id(name) for name in SOLE_FRAMES]
    q = configurations(trajectory, nao)
    com = np.empty((trajectory.n_samples, 3))
    soles = np.empty((trajectory.n_samples, 2, 4, 4))
    for k in range(trajectory.n_samples):
        com[k] = pin.centerOfMass(model, data, q[k], False)  # also runs forward kinematics
        for i, frame in enumerate(frames):
            soles[k, i] = pin.updateFramePlacement(model, data, frame).homogeneous
    return com, soles


def relative_kinematics(
    trajectory: JointTrajectory, nao: NaoModel | None = None
) -> tuple[NDArray, NDArray]:
    """COM (T, 3) and sole poses (T, 2, 4, 4) in the torso frame, all samples at once."""
    nao = default_nao() if nao is None else nao
    return _batched(nao)(configurations(trajectory, nao))


_LAST_BATCHED: list[tuple[NaoModel, BatchedForwardKinematics]] = []


def batched_kinematics(nao: NaoModel) -> BatchedForwardKinematics:
    """The batched forward kinematics of ``nao`` (built once for the last model passed)."""
    return _batched(nao)


def _batched(nao: NaoModel) -> BatchedForwardKinematics:
    """The batched kinematics of ``nao``, rebuilt only when another model is passed."""
    if not _LAST_BATCHED or _LAST_BATCHED[0][0] is not nao:
        _LAST_BATCHED[:] = [(nao, BatchedForwardKinematics(nao))]
    return _LAST_BATCHED[0][1]


def _gaps(terrain: TerrainLike, points: NDArray) -> tuple[NDArray, NDArray]:
    """Gap along the normal (...,) and normal (..., 3) of points (..., 3) above a terrain."""
    if isinstance(terrain, Flat):  # normal exactly (0, 0, 1): the same numbers, no calls
        normal = np.zeros(points.shape)
        normal[..., 2] = 1.0
        return points[..., 2] - terrain.z_m, normal
    x, y = points[..., 0], points[..., 1]
    h = np.asarray(terrain.height(x, y), dtype=float)
    n = np.asarray(terrain.normal(x, y), dtype=float).reshape((*points.shape[:-1], 3))
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return (points[..., 2] - h) * n[..., 2], n


_LAST_ANCHOR: list[tuple[tuple[float, float, float, float], NDArray]] = []


def _anchor_pose(terrain: TerrainLike, x: float, y: float, yaw: float) -> NDArray:
    """World pose (4, 4) of the first anchor sole: at (x, y) on the terrain, z along its
    normal, heading ``yaw`` (rad); on level ground kept for the last height, place and yaw."""
    key = (terrain.z_m, x, y, yaw) if isinstance(terrain, Flat) else None
    if key is not None and _LAST_ANCHOR and _LAST_ANCHOR[0][0] == key:
        return _LAST_ANCHOR[0][1].copy()
    pose = np.eye(4)
    pose[:3, :3] = surface_frame(np.asarray(terrain.normal(x, y)).ravel(), yaw)
    pose[:3, 3] = (x, y, float(np.asarray(terrain.height(x, y))))
    if key is not None:
        _LAST_ANCHOR[:] = [(key, pose.copy())]
    return pose


def _invert(poses: NDArray) -> NDArray:
    inv = np.zeros_like(poses)
    rot_t = np.swapaxes(poses[..., :3, :3], -1, -2)
    inv[..., :3, :3] = rot_t
    inv[..., :3, 3] = -np.einsum("...ij,...j->...i", rot_t, poses[..., :3, 3])
    inv[..., 3, 3] = 1.0
    return inv


def trajectory_kinematics(
    trajectory: JointTrajectory,
    *,
    contacts: ArrayLike | None = None,
    terrain: TerrainLike | None = None,
    nao: NaoModel | None = None,
    anchor_xy_m: ArrayLike = (0.0, 0.0),
    anchor_yaw_rad: float = 0.0,
    gap_tol_m: float = GAP_TOL_M,
    velocity_tol_mps: float = VELOCITY_TOL_MPS,
    relative: tuple[NDArray, NDArray] | None = None,
) -> TrajectoryKinematics:
    """World kinematics of ``trajectory`` (see the module docstring for the placement).

    Args:
        trajectory: Joint angles over time.
        contacts: Contact flags (T, 2) ``[left, right]``; default ``trajectory.contacts``;
            inferred when both are ``None``.
        terrain: Ground (``height``/``normal``); default level ground at z = 0.
        nao: Loaded model (default :func:`default_nao`, the packaged model loaded once).
        anchor_xy_m: World (x, y) of the first anchor sole (m).
        anchor_yaw_rad: Heading of the first anchor sole (rad).
        gap_tol_m: Inference: largest gap (m) of a sole in contact.
        velocity_tol_mps: Inference: largest speed (m/s) of a sole in contact.
        relative: :func:`relative_kinematics` of ``trajectory`` when already computed.
    """
    nao = default_nao() if nao is None else nao
    terrain = FLAT if terrain is None else terrain
    xy = as_float_array("anchor_xy_m", anchor_xy_m, shape=(2,))
    yaw = scalar("anchor_yaw_rad", anchor_yaw_rad, None, "rad")
    gap_tol = scalar("gap_tol_m", gap_tol_m, 0.0, "m")
    vel_tol = scalar("velocity_tol_mps", velocity_tol_mps, 0.0, "m/s")
    n = trajectory.n_samples
    if contacts is None:
        contacts = trajectory.contacts
    given = None
    if contacts is not None:
        given = np.asarray(contacts)
        if given.shape != (n, 2) or (given.dtype != bool and not np.all(np.isin(given, (0, 1)))):
            raise ParameterError(
                "contacts", f"<array shape {given.shape}>", f"booleans of shape ({n}, 2)"
            )
        given = given.astype(bool)

    com_rel, sole_rel = relative_kinematics(trajectory, nao) if relative is None else relative
    times = trajectory.times_s
    first = first_anchor(given)
    world_anchor = _anchor_pose(terrain, float(xy[0]), float(xy[1]), yaw)

    if given is not None:
        anchor, torso = _place_given(given, sole_rel, world_anchor, first)
    else:
        anchor, torso = _place_inferred(terrain, sole_rel, world_anchor)

    sole_world = np.empty(sole_rel.shape)  # one matmul per sole, written in place
    for side in range(sole_rel.shape[1]):
        np.matmul(torso, sole_rel[:, side], out=sole_world[:, side])
    com = np.einsum("sij,sj->si", torso[:, :3, :3], com_rel) + torso[:, :3, 3]
    # One difference pass for the COM and both soles (same stencil), one row per coordinate.
    rows = np.empty((9, n))
    rows[:3] = com.T
    rows[3:] = sole_world[..., :3, 3].reshape(n, 6).T
    if n >= 3:
        slope, curvature = stencil_weights(times)
        rates = apply_stencil(rows, slope).T
        com_acc = np.ascontiguousarray(apply_stencil(rows[:3], curvature).T)
    else:
        rates, com_acc = derivative(rows.T, times), derivative(com, times, order=2)
    com_vel = np.ascontiguousarray(rates[:, :3])
    sole_vel = np.ascontiguousarray(rates[:, 3:]).reshape(n, 2, 3)
    gap, normal = _gaps(terrain, sole_world[..., :3, 3])
    if given is None:
        speed = np.linalg.norm(sole_vel, axis=-1)
        inferred = (np.abs(gap) <= gap_tol) & (speed <= vel_tol)
        inferred[np.arange(n), anchor] = True
        used = inferred
    else:
        used = given
    sole_vel = contact_velocities(sole_world[..., :3, 3], times, used, sole_vel)
    return TrajectoryKinematics(
        times_s=times,
        com_m=com,
        com_vel_mps=com_vel,
        com_acc_mps2=com_acc,
        torso_pose=torso,
        sole_pose=sole_world,
        sole_velocity_mps=sole_vel,
        gap_m=gap,
        normal=normal,
        contacts=used,
        contacts_inferred=given is None,
        anchor=anchor,
    )


def _place_given(
    given: NDArray, sole_rel: NDArray, world_anchor: NDArray, first: int
) -> tuple[NDArray, NDArray]:
    """Anchor per sample and torso poses when the contacts are known (vectorised).

    A hand-over candidate is a sample (after the first) where one sole is off the ground and
    the other on it; the anchor passes at a candidate whose lifted sole is the anchor, i.e.
    at every candidate whose lifted sole differs from the previous candidate's (the first
    anchor counts as following a lift of the other sole).
    """
    n = given.shape[0]
    lifted = given[1:] < given[1:, ::-1]  # (T-1, 2): this sole off, the other on
    events = np.flatnonzero(lifted[:, 0] | lifted[:, 1])
    kinds = lifted[events, 1].astype(np.intp)  # which sole lifts
    handover = kinds != np.concatenate(([1 - first], kinds[:-1]))
    starts = np.concatenate(([0], events[handover] + 1))
    anchors = np.concatenate(([first], 1 - kinds[handover]))
    counts = np.diff(np.append(starts, n))
    anchor = np.repeat(anchors, counts)
    inverse = _invert(sole_rel[np.arange(n), anchor])  # torso pose in the anchor's frame
    worlds = [world_anchor]
    for lo, new in zip(starts[1:].tolist(), anchors[1:].tolist(), strict=True):
        # the new anchor, where it was at the previous sample
        worlds.append(worlds[-1] @ inverse[lo - 1] @ sole_rel[lo - 1, new])
    return anchor, np.repeat(np.stack(worlds), counts, axis=0) @ inverse


def _place_inferred(
    terrain: TerrainLike, sole_rel: NDArray, world_anchor: NDArray
) -> tuple[NDArray, NDArray]:
    """Anchor per sample and torso poses, handing over when the other sole would sink."""
    n = sole_rel.shape[0]
    inverse = _invert(sole_rel)  # torso pose in each sole's frame, (T, 2, 4, 4)
    anchor = np.empty(n, dtype=int)
    torso = np.empty((n, 4, 4))
    current, k, swapped_at_start = 0, 0, False
    while k < n:
        # Place samples k.. with the current anchor until the other sole sinks, looking ahead
        # in chunks (doubling) so that the cost stays linear in the number of samples.
        other, switch, chunk, size = 1 - current, n, k, _CHUNK
        while chunk < n:
            end = min(n, chunk + size)
            torso_seg = world_anchor @ inverse[chunk:end, current]
            other_pos = np.einsum("sij,sj->si", torso_seg, sole_rel[chunk:end, other, :, 3])
            leave = _gaps(terrain, other_pos[:, :3])[0] < -_SINK_M
            if chunk == k and (k > 0 or swapped_at_start):
                leave[0] = False  # a new anchor keeps at least its first sample
            stop = int(np.argmax(leave)) if np.any(leave) else end - chunk
            anchor[chunk : chunk + stop] = current
            torso[chunk : chunk + stop] = torso_seg[:stop]
            if chunk + stop < end:
                switch = chunk + stop
                break
            chunk, size = end, 2 * size
        if switch >= n:
            break
        if switch == 0:  # the other sole is the one on the ground at the start
            current, swapped_at_start = other, True
            continue
        world_anchor = torso[switch - 1] @ sole_rel[switch - 1, other]
        current, k = other, switch
    return anchor, torso
