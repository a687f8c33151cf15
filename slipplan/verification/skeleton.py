"""NAO's links in the world at chosen samples of a joint trajectory, for drawing the robot.

The world placement is :func:`slipplan.verification.kinematics.trajectory_kinematics`'s (the one the
verification uses: a sole in contact does not move and lies flat on the terrain); this module
only adds the points a stick-and-box figure needs: every joint origin, the soles and the
hands, from pinocchio's forward kinematics in the torso frame moved by that placement's torso
pose, and the corners of the torso and sole boxes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan.errors import ParameterError
from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots import NaoModel
from slipplan.robots.nao.params import (
    SOLE_CENTRE_X_M,
    SOLE_CENTRE_Y_OUT_M,
    SOLE_LENGTH_M,
    SOLE_WIDTH_M,
)
from slipplan.verification.kinematics import TrajectoryKinematics, configurations, default_nao

__all__ = ["Skeleton", "frame_samples", "skeleton"]

#: Fixed frames drawn as the ends of the limbs (the joints are drawn at their origins).
END_FRAMES = ("l_sole", "r_sole", "l_gripper", "r_gripper", "Head")
_END_PARENTS = ("LAnkleRoll", "RAnkleRoll", "LHand", "RHand", "HeadPitch")
#: Torso box in the torso frame (m): x, y, z ranges (hips 85 mm below, shoulders 100 mm above).
TORSO_BOX_M = ((-0.045, 0.045), (-0.055, 0.055), (-0.085, 0.11))
#: Height of the drawn foot box above the sole plane (m).
FOOT_BOX_HEIGHT_M = 0.03
#: Head drawn as a box around the head frame (m).
HEAD_BOX_M = ((-0.05, 0.06), (-0.06, 0.06), (-0.01, 0.1))


@dataclass(frozen=True, eq=False)
class Skeleton:
    """World points of NAO's links at F chosen samples.

    Attributes:
        samples: Indices of the chosen samples in the trajectory (F,).
        times_s: Their times (F,), s.
        names: Point names (P,): ``"torso"``, the joint names, then :data:`END_FRAMES`.
        points_m: World position of every point (F, P, 3), m.
        segments: Pairs of point indices drawn as links (parent, child).
        boxes_m: Box name -> corners (F, 8, 3), m: ``"torso"``, ``"head"``, ``"left_foot"``,
            ``"right_foot"`` (corner ``i`` has bits x, y, z of ``i`` for the high sides).
        com_m: Whole-body COM at the samples (F, 3), m.
        sole_position_m: Sole origins at the samples (F, 2, 3), m (left, right).
    """

    samples: NDArray
    times_s: NDArray
    names: tuple[str, ...]
    points_m: NDArray
    segments: tuple[tuple[int, int], ...]
    boxes_m: dict[str, NDArray]
    com_m: NDArray
    sole_position_m: NDArray


def frame_samples(times_s: ArrayLike, fps: float, max_frames: int) -> NDArray:
    """Sample indices for an animation at ``fps`` frames per second of walk time, at most
    ``max_frames`` of them (then spread evenly over the walk); the first and the last sample
    are always included.

    Raises:
        ParameterError: ``fps`` not in (0, 1000] or ``max_frames`` < 2.
    """
    if not (isinstance(fps, int | float) and 0.0 < fps <= 1000.0):
        raise ParameterError("fps", fps, "a frame rate in (0, 1000] frames per second")
    if not (isinstance(max_frames, int) and max_frames >= 2):
        raise ParameterError("max_frames", max_frames, "an integer >= 2")
    t = np.asarray(times_s, dtype=float)
    count = int(np.clip(round((t[-1] - t[0]) * fps) + 1, 2, max_frames))
    count = min(count, t.size)
    wanted = np.linspace(t[0], t[-1], count)
    after = np.clip(np.searchsorted(t, wanted), 1, t.size - 1)
    nearest = np.where(wanted - t[after - 1] <= t[after] - wanted, after - 1, after)
    return np.unique(nearest)


def _corners(ranges: tuple[tuple[float, float], ...]) -> NDArray:
    """The 8 corners (8, 4) of an axis-aligned box, homogeneous, corner i = bits (x, y, z)."""
    out = np.ones((8, 4))
    for i in range(8):
        for axis in range(3):
            out[i, axis] = ranges[axis][(i >> axis) & 1]
    return out


def _foot_ranges(side: int) -> tuple[tuple[float, float], ...]:
    y_out = SOLE_CENTRE_Y_OUT_M if side == 0 else -SOLE_CENTRE_Y_OUT_M
    return (
        (SOLE_CENTRE_X_M - SOLE_LENGTH_M / 2, SOLE_CENTRE_X_M + SOLE_LENGTH_M / 2),
        (y_out - SOLE_WIDTH_M / 2, y_out + SOLE_WIDTH_M / 2),
        (0.0, FOOT_BOX_HEIGHT_M),
    )


def skeleton(
    trajectory: JointTrajectory,
    kinematics: TrajectoryKinematics,
    samples: ArrayLike,
    *,
    nao: NaoModel | None = None,
) -> Skeleton:
    """The robot's links in the world at ``samples`` of ``trajectory``.

    Args:
        trajectory: The joint angles.
        kinematics: Its world kinematics (:func:`~slipplan.verification.kinematics.
            trajectory_kinematics` with the terrain and anchor the verification used), which
            places the torso.
        samples: Sample indices to draw.
        nao: Loaded model (default: the packaged one).

    Returns:
        A :class:`Skeleton`.

    Raises:
        ParameterError: A sample index outside the trajectory.
    """
    import pinocchio as pin

    nao = default_nao() if nao is None else nao
    idx = np.asarray(samples, dtype=np.intp).ravel()
    n = trajectory.n_samples
    if idx.size == 0 or idx.min() < 0 or idx.max() >= n:
        raise ParameterError("samples", f"<{idx.size} indices>", f"indices in [0, {n - 1}]")
    model, data = nao.model, pin.Data(nao.model)
    names = ("torso", *(model.names[j] for j in range(2, model.njoints)), *END_FRAMES)
    index = {name: i for i, name in enumerate(names)}
    segments = [(index["torso"], index[model.names[j]]) for j in range(2, model.njoints)]
    for j in range(2, model.njoints):
        parent = int(model.parents[j])
        if parent >= 2:
            segments[j - 2] = (index[model.names[parent]], index[model.names[j]])
    for end, end_parent in zip(END_FRAMES, _END_PARENTS, strict=True):
        segments.append((index[end_parent], index[end]))
    frames = [nao.frame_id(name) for name in END_FRAMES]
    q = configurations(trajectory, nao)[idx]
    torso = kinematics.torso_pose[idx]
    local = np.empty((idx.size, len(names), 4))
    local[..., 3] = 1.0
    head = np.empty((idx.size, 4, 4))
    for k in range(idx.size):
        pin.framesForwardKinematics(model, data, q[k])
        local[k, 0, :3] = data.oMi[1].translation
        for j in range(2, model.njoints):
            local[k, j - 1, :3] = data.oMi[j].translation
        for i, frame in enumerate(frames):
            local[k, model.njoints - 1 + i, :3] = data.oMf[frame].translation
        head[k] = data.oMf[frames[-1]].homogeneous
    # The free flyer stays at the identity: oMi are torso-frame poses; the placement moves them.
    points = np.einsum("fij,fpj->fpi", torso, local)[..., :3]
    soles = kinematics.sole_pose[idx]
    boxes = {
        "torso": np.einsum("fij,cj->fci", torso, _corners(TORSO_BOX_M))[..., :3],
        "head": np.einsum("fij,fjk,ck->fci", torso, head, _corners(HEAD_BOX_M))[..., :3],
        "left_foot": np.einsum("fij,cj->fci", soles[:, 0], _corners(_foot_ranges(0)))[..., :3],
        "right_foot": np.einsum("fij,cj->fci", soles[:, 1], _corners(_foot_ranges(1)))[..., :3],
    }
    return Skeleton(
        samples=idx,
        times_s=trajectory.times_s[idx],
        names=names,
        points_m=points,
        segments=tuple(segments),
        boxes_m=boxes,
        com_m=kinematics.com_m[idx],
        sole_position_m=kinematics.sole_position_m[idx],
    )
