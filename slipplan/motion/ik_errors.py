"""The IK's tracking errors, measured by independent forward kinematics (pinocchio).

:func:`tracking_errors` measures, for every sample of a solved IK run, how far each task of
:data:`TASKS` is from its target; :func:`slipplan.motion.ik.solve_ik` refuses a run whose
error exceeds a tolerance. The measurement uses pinocchio on the URDF, not placo's own task
errors, so a placo bug cannot hide an error. :func:`naoqi_columns` maps the model's
configuration columns to NAOqi's joint order.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from slipplan.motion.targets import GaitTargets
from slipplan.robots import NaoModel, load_nao

#: Tasks whose tracking error is measured; suffix tells the unit (m or rad).
TASKS = (
    "com", "left_sole_position", "left_sole_orientation", "right_sole_position",
    "right_sole_orientation", "trunk_orientation", "hip_coupling", "joint_limits",
)  # fmt: skip
#: The URDF frames the IK places: the soles and the trunk.
FRAMES = {"left": "l_sole", "right": "r_sole", "trunk": "torso"}


def tracking_errors(q: NDArray, targets: GaitTargets, urdf_path: str | Path) -> dict[str, NDArray]:
    """Per-sample error of every task in :data:`TASKS`, by pinocchio forward kinematics.

    Args:
        q: Configurations (T, nq) (torso position, quaternion xyzw, joints in model order).
        targets: The targets they should reach.
        urdf_path: The URDF the configurations belong to.

    Returns:
        Task name -> (T,) errors: distances (m) for the COM and sole positions, geodesic
        angles (rad) for orientations, ``|LHipYawPitch - RHipYawPitch|`` (rad) and the largest
        joint-limit violation (rad, 0 inside the limits).
    """
    import pinocchio as pin

    nao = nao_model(str(urdf_path))
    model, data = nao.model, nao.data
    frames = {side: nao.frame_id(frame) for side, frame in FRAMES.items()}
    count = len(targets)
    com = np.empty((count, 3))
    rot = {side: np.empty((count, 3, 3)) for side in FRAMES}
    pos = {side: np.empty((count, 3)) for side in FRAMES}
    for k in range(count):
        com[k] = pin.centerOfMass(model, data, q[k])  # also runs the forward kinematics
        for side, frame in frames.items():
            pose = pin.updateFramePlacement(model, data, frame)
            rot[side][k], pos[side][k] = pose.rotation, pose.translation
    out = {"com": np.linalg.norm(com - targets.com_m, axis=1)}
    for side in ("left", "right"):
        goal = targets.sole(side)
        out[f"{side}_sole_position"] = np.linalg.norm(pos[side] - goal[:, :3, 3], axis=1)
        out[f"{side}_sole_orientation"] = _angles(rot[side], goal[:, :3, :3])
    out["trunk_orientation"] = _angles(rot["trunk"], targets.trunk_rotation())
    il, ir = nao.q_index("LHipYawPitch"), nao.q_index("RHipYawPitch")
    out["hip_coupling"] = np.abs(q[:, il] - q[:, ir])
    joints = q[:, 7:]
    below = model.lowerPositionLimit[7:] - joints
    above = joints - model.upperPositionLimit[7:]
    out["joint_limits"] = np.maximum(0.0, np.maximum(below, above).max(axis=1))
    return {task: out[task] for task in TASKS}


def _angles(a: NDArray, b: NDArray) -> NDArray:
    """Geodesic angles (rad) between rotation stacks a and b, (T, 3, 3) each."""
    cos = (np.einsum("tij,tij->t", a, b) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


@functools.lru_cache(maxsize=4)
def nao_model(urdf_path: str) -> NaoModel:
    """The pinocchio model of ``urdf_path`` (cached: loading parses the URDF)."""
    return load_nao(urdf_path)


def naoqi_columns(urdf_path: Path) -> tuple[tuple[str, ...], list[int]]:
    """NAOqi joint names present in the model, in NAOqi order, and their q columns."""
    from slipplan.robots.nao.params import NAOQI_JOINT_NAMES

    nao = nao_model(str(urdf_path))
    names = tuple(n for n in NAOQI_JOINT_NAMES if n in nao.joint_names)
    return names, [nao.q_index(n) for n in names]
