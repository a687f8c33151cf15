"""Forward kinematics of a NAO joint trajectory, placed in the world from its joint angles alone.

A :class:`~slipplan.trajectory.JointTrajectory` holds joint angles only: no torso pose. The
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
non-uniform) sample times (:func:`derivative`): central inside, one-sided at both ends, exact
for quadratics. A sole's velocity while in contact is differenced within its contact run
(one-sided at touch-down and lift-off), so that the swing's motion does not leak into the
first and last samples on the ground. Velocities are second-order accurate everywhere;
accelerations second-order inside and first-order at the first and last samples. With
fewer than three samples, accelerations are zero and velocities the two-point slope.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import ParameterError
from slipplan.robots import NaoModel, load_nao
from slipplan.robots.batched import BatchedForwardKinematics
from slipplan.trajectory import JointTrajectory

__all__ = [
    "TrajectoryKinematics",
    "derivative",
    "relative_kinematics",
    "relative_kinematics_pinocchio",
    "surface_frame",
    "trajectory_kinematics",
]

SOLE_FRAMES = ("l_sole", "r_sole")
#: The other sole is below the terrain by more than this (m) when the anchor has lifted.
_SINK_M = 1e-6
#: Samples placed per look-ahead step of the anchor hand-over search.
_CHUNK = 64


class TerrainLike(Protocol):
    """Anything with vectorised ``height(x_m, y_m)`` (m) and ``normal(x_m, y_m)`` (..., 3)."""

    def height(self, x_m: Any, y_m: Any) -> Any: ...
    def normal(self, x_m: Any, y_m: Any) -> Any: ...


class FlatGround:
    """Level ground at height ``z_m`` (m): the default terrain."""

    def __init__(self, z_m: float = 0.0) -> None:
        self.z_m = check_scalar("z_m", z_m, unit="m")

    def height(self, x_m: Any, y_m: Any) -> NDArray:
        """Height ``z_m`` everywhere (m)."""
        return np.full(np.broadcast_shapes(np.shape(x_m), np.shape(y_m)), self.z_m)

    def normal(self, x_m: Any, y_m: Any) -> NDArray:
        """Normal (0, 0, 1) everywhere."""
        shape = np.broadcast_shapes(np.shape(x_m), np.shape(y_m))
        return np.broadcast_to(np.array([0.0, 0.0, 1.0]), (*shape, 3)).copy()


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
    q = np.tile(nao.neutral(), (trajectory.n_samples, 1))
    for j, name in enumerate(trajectory.joint_names):
        q[:, nao.q_index(name)] = trajectory.positions_rad[:, j]
    return q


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
    nao = load_nao() if nao is None else nao
    return _batched(nao)(configurations(trajectory, nao))


_LAST_BATCHED: list[tuple[NaoModel, BatchedForwardKinematics]] = []


def _batched(nao: NaoModel) -> BatchedForwardKinematics:
    """The batched kinematics of ``nao``, rebuilt only when another model is passed."""
    if not _LAST_BATCHED or _LAST_BATCHED[0][0] is not nao:
        _LAST_BATCHED[:] = [(nao, BatchedForwardKinematics(nao))]
    return _LAST_BATCHED[0][1]


def surface_frame(normal: Any, yaw_rad: float) -> NDArray:
    """Rotation (3, 3) with z along ``normal`` and x along the heading ``yaw_rad`` projected
    onto the surface."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    heading = np.array([math.cos(yaw_rad), math.sin(yaw_rad), 0.0])
    x = heading - (heading @ n) * n
    if np.linalg.norm(x) < 1e-9:
        raise ParameterError("normal", tuple(n), "a surface normal not horizontal")
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(n, x), n])


def derivative(values: Any, times_s: Any, order: int = 1) -> NDArray:
    """First or second time derivative of samples (T, ...) by finite differences.

    Three-point Lagrange formulas on non-uniform grids: central inside, one-sided at the ends,
    exact for quadratics (error O(dt^2), except O(dt) for order 2 at the two end samples).
    Fewer than three samples: the two-point slope (order 1) or zeros (order 2); a single
    sample: zeros.
    """
    y = np.asarray(values, dtype=float)
    t = np.asarray(times_s, dtype=float)
    if order not in (1, 2):
        raise ParameterError("order", order, "1 or 2")
    n = t.size
    if n < 2 or (n < 3 and order == 2):
        return np.zeros_like(y)
    if n == 2:
        return np.broadcast_to((y[1] - y[0]) / (t[1] - t[0]), y.shape).copy()
    # Lagrange weights for the stencil (t_a, t_b, t_c) evaluated at t_at.
    idx = np.arange(n)
    a = np.clip(idx - 1, 0, n - 3)
    b, c = a + 1, a + 2
    ta, tb, tc = t[a], t[b], t[c]
    x = t
    if order == 1:
        wa = ((x - tb) + (x - tc)) / ((ta - tb) * (ta - tc))
        wb = ((x - ta) + (x - tc)) / ((tb - ta) * (tb - tc))
        wc = ((x - ta) + (x - tb)) / ((tc - ta) * (tc - tb))
    else:
        wa = 2.0 / ((ta - tb) * (ta - tc))
        wb = 2.0 / ((tb - ta) * (tb - tc))
        wc = 2.0 / ((tc - ta) * (tc - tb))
    shape = (n,) + (1,) * (y.ndim - 1)
    return wa.reshape(shape) * y[a] + wb.reshape(shape) * y[b] + wc.reshape(shape) * y[c]


def _gaps(terrain: TerrainLike, points: NDArray) -> tuple[NDArray, NDArray]:
    """Gap along the normal (...,) and normal (..., 3) of points (..., 3) above a terrain."""
    x, y = points[..., 0], points[..., 1]
    h = np.asarray(terrain.height(x, y), dtype=float)
    n = np.asarray(terrain.normal(x, y), dtype=float).reshape((*points.shape[:-1], 3))
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return (points[..., 2] - h) * n[..., 2], n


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
    contacts: Any = None,
    terrain: TerrainLike | None = None,
    nao: NaoModel | None = None,
    anchor_xy_m: Any = (0.0, 0.0),
    anchor_yaw_rad: float = 0.0,
    gap_tol_m: float = 1e-3,
    velocity_tol_mps: float = 1e-2,
) -> TrajectoryKinematics:
    """World kinematics of ``trajectory`` (see the module docstring for the placement).

    Args:
        trajectory: Joint angles over time.
        contacts: Contact flags (T, 2) ``[left, right]``; default ``trajectory.contacts``;
            inferred when both are ``None``.
        terrain: Ground (``height``/``normal``); default level ground at z = 0.
        nao: Loaded model (default :func:`~slipplan.robots.load_nao`).
        anchor_xy_m: World (x, y) of the first anchor sole (m).
        anchor_yaw_rad: Heading of the first anchor sole (rad).
        gap_tol_m: Inference: largest gap (m) of a sole in contact.
        velocity_tol_mps: Inference: largest speed (m/s) of a sole in contact.
    """
    nao = load_nao() if nao is None else nao
    terrain = FlatGround() if terrain is None else terrain
    xy = as_float_array("anchor_xy_m", anchor_xy_m, shape=(2,))
    yaw = check_scalar("anchor_yaw_rad", anchor_yaw_rad, unit="rad")
    gap_tol = check_scalar("gap_tol_m", gap_tol_m, 0.0, None, unit="m")
    vel_tol = check_scalar("velocity_tol_mps", velocity_tol_mps, 0.0, None, unit="m/s")
    n = trajectory.n_samples
    if contacts is None:
        contacts = trajectory.contacts
    given = None
    if contacts is not None:
        given = np.asarray(contacts)
        if given.shape != (n, 2) or not np.all(np.isin(given, (0, 1))):
            raise ParameterError(
                "contacts", f"<array shape {given.shape}>", f"booleans of shape ({n}, 2)"
            )
        given = given.astype(bool)

    com_rel, sole_rel = relative_kinematics(trajectory, nao)
    times = trajectory.times_s
    first = 1 if given is not None and not given[0, 0] and given[0, 1] else 0
    start = np.array([xy[0], xy[1], 0.0])
    start[2] = float(np.asarray(terrain.height(xy[0], xy[1])))
    world_anchor = np.eye(4)
    world_anchor[:3, :3] = surface_frame(np.asarray(terrain.normal(xy[0], xy[1])).ravel(), yaw)
    world_anchor[:3, 3] = start

    if given is not None:
        anchor, torso = _place_given(given, sole_rel, world_anchor, first)
    else:
        anchor, torso = _place_inferred(terrain, sole_rel, world_anchor)

    sole_world = torso[:, None] @ sole_rel
    com = np.einsum("sij,sj->si", torso[:, :3, :3], com_rel) + torso[:, :3, 3]
    # One difference pass for the COM and both soles (same stencil).
    rates = derivative(np.concatenate([com, sole_world[..., :3, 3].reshape(n, 6)], axis=1), times)
    com_vel, sole_vel = rates[:, :3], rates[:, 3:].reshape(n, 2, 3)
    gap, normal = _gaps(terrain, sole_world[..., :3, 3])
    if given is None:
        speed = np.linalg.norm(sole_vel, axis=-1)
        inferred = (np.abs(gap) <= gap_tol) & (speed <= vel_tol)
        inferred[np.arange(n), anchor] = True
        used = inferred
    else:
        used = given
    sole_vel = _contact_velocities(sole_world[..., :3, 3], times, used, sole_vel)
    return TrajectoryKinematics(
        times_s=times,
        com_m=com,
        com_vel_mps=com_vel,
        com_acc_mps2=derivative(com, times, order=2),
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
    """Anchor per sample and torso poses when the contacts are known (vectorised)."""
    n = given.shape[0]
    anchor = np.empty(n, dtype=int)
    starts, anchors = [0], [first]
    k, current = 0, first
    while True:
        other = 1 - current
        leave = ~given[k + 1 :, current] & given[k + 1 :, other]
        if not np.any(leave):
            break
        k = k + 1 + int(np.argmax(leave))
        current = other
        starts.append(k)
        anchors.append(current)
    bounds = [*starts, n]
    inverse = _invert(sole_rel)  # torso pose in each sole's frame, (T, 2, 4, 4)
    worlds = np.empty((n, 4, 4))
    for s, (lo, hi) in enumerate(itertools.pairwise(bounds)):
        if s > 0:  # the new anchor, where it was at the previous sample
            world_anchor = (
                world_anchor @ inverse[lo - 1, anchors[s - 1]] @ sole_rel[lo - 1, anchors[s]]
            )
        anchor[lo:hi] = anchors[s]
        worlds[lo:hi] = world_anchor
    return anchor, worlds @ inverse[np.arange(n), anchor]


def _place_inferred(
    terrain: TerrainLike, sole_rel: NDArray, world_anchor: NDArray
) -> tuple[NDArray, NDArray]:
    """Anchor per sample and torso poses, handing over when the other sole would sink."""
    n = sole_rel.shape[0]
    anchor = np.empty(n, dtype=int)
    torso = np.empty((n, 4, 4))
    current, k, swapped_at_start = 0, 0, False
    while k < n:
        # Place samples k.. with the current anchor until the other sole sinks, looking ahead
        # in chunks so that the cost stays linear in the number of samples.
        other, switch, chunk = 1 - current, n, k
        while chunk < n:
            end = min(n, chunk + _CHUNK)
            torso_seg = world_anchor @ _invert(sole_rel[chunk:end, current])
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
            chunk = end
        if switch >= n:
            break
        if switch == 0:  # the other sole is the one on the ground at the start
            current, swapped_at_start = other, True
            continue
        world_anchor = torso[switch - 1] @ sole_rel[switch - 1, other]
        current, k = other, switch
    return anchor, torso


def _contact_velocities(
    positions: NDArray, times: NDArray, contacts: NDArray, velocities: NDArray
) -> NDArray:
    """Sole velocities with the differences of each contact run taken inside the run.

    A central difference at a touch-down or lift-off sample would mix the swing's motion
    into the first or last sample on the ground; at the first and last samples of a run of
    two or more samples in contact the differences are one-sided into the run instead
    (three points when the run has them, else two).
    """
    out = velocities.copy()
    n = times.size
    if n < 3:
        return out
    on = np.asarray(contacts, dtype=bool)
    prev = np.zeros_like(on)
    prev[1:] = on[1:] & on[:-1]
    nxt = np.zeros_like(on)
    nxt[:-1] = on[:-1] & on[1:]
    nxt2 = np.zeros_like(on)
    nxt2[:-1] = nxt[1:]
    prev2 = np.zeros_like(on)
    prev2[1:] = prev[:-1]
    start, end = on & ~prev & nxt, on & prev & ~nxt
    t, y = times, positions
    fwd, bwd = np.zeros_like(y), np.zeros_like(y)
    fwd[:-1] = (y[1:] - y[:-1]) / (t[1:] - t[:-1])[:, None, None]
    bwd[1:] = fwd[:-1]
    fwd3, bwd3 = np.zeros_like(y), np.zeros_like(y)
    fwd3[:-2] = _lagrange_end(y[:-2], y[1:-1], y[2:], t[:-2], t[1:-1], t[2:])
    bwd3[2:] = _lagrange_end(y[2:], y[1:-1], y[:-2], t[2:], t[1:-1], t[:-2])
    for mask, two, three, more in ((start, fwd, fwd3, nxt2), (end, bwd, bwd3, prev2)):
        out = np.where((mask & more)[..., None], three, np.where(mask[..., None], two, out))
    return out


def _lagrange_end(
    ya: NDArray, yb: NDArray, yc: NDArray, ta: NDArray, tb: NDArray, tc: NDArray
) -> NDArray:
    """Derivative at ``ta`` of the parabola through (ta, ya), (tb, yb), (tc, yc) (vectorised)."""
    shape = (-1,) + (1,) * (ya.ndim - 1)
    wa = (((ta - tb) + (ta - tc)) / ((ta - tb) * (ta - tc))).reshape(shape)
    wb = ((ta - tc) / ((tb - ta) * (tb - tc))).reshape(shape)
    wc = ((ta - tb) / ((tc - ta) * (tc - tb))).reshape(shape)
    return wa * ya + wb * yb + wc * yc
