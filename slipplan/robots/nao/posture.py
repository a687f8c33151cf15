"""Stance postures of NAO by damped least squares with pinocchio (no placo).

:func:`stance_posture` finds leg joint angles and a torso pose that put both soles at given
world poses and the whole-body COM at a given point, with the torso upright as a secondary
goal, ``LHipYawPitch == RHipYawPitch`` (one motor on the robot) and the joint limits. Arms and
head stay at fixed angles (default: arms hanging, see :data:`ARMS_DOWN_RAD`). It serves tests
and benchmarks that need real NAO postures independently of :mod:`slipplan.motion.ik` (placo).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan.errors import IKFailed
from slipplan.robots import NaoModel, load_nao
from slipplan.robots.nao.params import LEFT_LEG, RIGHT_LEG, link_m

__all__ = ["ARMS_DOWN_RAD", "REST_POSTURE_RAD", "Posture", "stance_posture"]

#: Arms hanging beside the body (rad): shoulders pitched down, elbows almost straight.
ARMS_DOWN_RAD: dict[str, float] = {
    "LShoulderPitch": 1.5,
    "LShoulderRoll": 0.15,
    "LElbowRoll": -0.05,
    "RShoulderPitch": 1.5,
    "RShoulderRoll": -0.15,
    "RElbowRoll": 0.05,
}

#: NAO rest posture (rad; hands: open fraction), close to NAOqi's "StandInit": the whole-body
#: IK (:mod:`slipplan.motion.ik_problem`) holds the arms and head there.
REST_POSTURE_RAD: dict[str, float] = {
    "LShoulderPitch": 1.40, "LShoulderRoll": 0.30, "LElbowYaw": -1.39, "LElbowRoll": -1.00,
    "RShoulderPitch": 1.40, "RShoulderRoll": -0.30, "RElbowYaw": 1.39, "RElbowRoll": 1.00,
    "LHand": 0.25, "RHand": 0.25, "LHipPitch": -0.45, "LKneePitch": 0.70, "LAnklePitch": -0.35,
    "RHipPitch": -0.45, "RKneePitch": 0.70, "RAnklePitch": -0.35,
}  # fmt: skip

_TRUNK_WEIGHT = 0.3
#: Largest change of any coordinate per Gauss-Newton step (rad or m): keeps far starts stable.
_MAX_STEP = 0.15


@dataclass(frozen=True)
class Posture:
    """A whole-body configuration.

    Attributes:
        joints_rad: NAOqi joint name -> angle (rad), every joint of the model.
        q: pinocchio configuration (torso pose in the world, then the joints).
        iterations: Gauss-Newton iterations used.
        error: Largest remaining sole/COM error (m or rad).
    """

    joints_rad: dict[str, float]
    q: NDArray
    iterations: int
    error: float


def _pose(position: Any, rotation: Any = None) -> Any:
    import pinocchio as pin

    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    return pin.SE3(rot, np.asarray(position, dtype=float))


def stance_posture(
    left_sole_m: ArrayLike,
    right_sole_m: ArrayLike,
    com_m: ArrayLike,
    *,
    left_rotation: ArrayLike | None = None,
    right_rotation: ArrayLike | None = None,
    fixed_rad: dict[str, float] | None = None,
    nao: NaoModel | None = None,
    tol: float = 1e-10,
    max_iterations: int = 100,
) -> Posture:
    """Leg angles and torso pose for the given sole poses and COM position.

    Args:
        left_sole_m: World position of the ``l_sole`` frame (3,), m.
        right_sole_m: World position of the ``r_sole`` frame (3,), m.
        com_m: World COM (3,), m.
        left_rotation: World orientation of ``l_sole`` (3, 3); default identity (flat).
        right_rotation: World orientation of ``r_sole`` (3, 3); default identity.
        fixed_rad: Angles of the non-leg joints (default :data:`ARMS_DOWN_RAD`, others 0).
        nao: Loaded model (default :func:`~slipplan.robots.load_nao`).
        tol: Convergence tolerance on the sole and COM errors (m / rad).
        max_iterations: Gauss-Newton iteration limit.

    Raises:
        IKFailed: The targets are not reachable within ``tol`` (task and error named).
    """
    import pinocchio as pin

    nao = load_nao() if nao is None else nao
    model, data = nao.model, nao.data
    targets = {
        "l_sole": _pose(left_sole_m, left_rotation),
        "r_sole": _pose(right_sole_m, right_rotation),
    }
    com_target = np.asarray(com_m, dtype=float)
    upright = np.eye(3)

    # Reduced velocity: 6 base + one shared HipYawPitch + 5 per leg.
    v_index = {name: nao.q_index(name) - 1 for name in nao.joint_names}
    columns = [np.eye(model.nv)[:, i] for i in range(6)]
    hyp = np.zeros(model.nv)
    hyp[v_index["LHipYawPitch"]] = hyp[v_index["RHipYawPitch"]] = 1.0
    columns.append(hyp)
    for name in (*LEFT_LEG[1:], *RIGHT_LEG[1:]):
        columns.append(np.eye(model.nv)[:, v_index[name]])
    select = np.column_stack(columns)

    fixed = {**ARMS_DOWN_RAD, **(fixed_rad or {})}
    soles = (np.asarray(left_sole_m, dtype=float), np.asarray(right_sole_m, dtype=float))
    q = _initial_guess(nao, soles, com_target, fixed)
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    torso_id = nao.frame_id("torso")
    worst, task, iterations = np.inf, "com", 0
    for _ in range(max_iterations):
        iterations += 1
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rows, errors = [], []
        worst, task = 0.0, "com"
        for name, target in targets.items():
            fid = nao.frame_id(name)
            err = pin.log6(target.actInv(data.oMf[fid])).vector
            jac = pin.Jlog6(target.actInv(data.oMf[fid])) @ pin.getFrameJacobian(
                model, data, fid, pin.LOCAL
            )
            rows.append(jac)
            errors.append(err)
            if np.abs(err).max() > worst:
                worst, task = float(np.abs(err).max()), name
        com = pin.centerOfMass(model, data, q, False)
        com_err = com - com_target
        rows.append(pin.jacobianCenterOfMass(model, data, q, False))
        errors.append(com_err)
        if np.abs(com_err).max() > worst:
            worst, task = float(np.abs(com_err).max()), "com"
        if worst <= tol:
            break
        trunk_rot = data.oMf[torso_id].rotation
        rows.append(_TRUNK_WEIGHT * pin.getFrameJacobian(model, data, torso_id, pin.LOCAL)[3:])
        errors.append(_TRUNK_WEIGHT * pin.log3(upright.T @ trunk_rot))
        jac = np.vstack(rows) @ select
        err = np.concatenate(errors)
        # Hard tasks (soles, COM) first; the trunk rows only use the remaining freedom.
        # Joints at a limit that the step would push further are locked and the step redone.
        hard = jac.shape[0] - 3
        free = np.ones(select.shape[1], dtype=bool)
        for _attempt in range(select.shape[1]):
            step = np.zeros(select.shape[1])
            step[free] = _prioritised_step(
                jac[:hard, free], err[:hard], jac[hard:, free], err[hard:]
            )
            dq = select @ step
            moved = q[7:] + dq[6:]
            blocked = ((moved < lower[7:] - 1e-12) & (dq[6:] < 0.0)) | (
                (moved > upper[7:] + 1e-12) & (dq[6:] > 0.0)
            )
            at_limit = blocked & ((q[7:] <= lower[7:] + 1e-9) | (q[7:] >= upper[7:] - 1e-9))
            lock = free & (select[6:].T @ at_limit > 0)
            if not np.any(lock):
                break
            free &= ~lock
        dq *= min(1.0, _MAX_STEP / max(float(np.abs(dq).max()), 1e-300))
        q = pin.integrate(model, q, dq)
        q[7:] = np.clip(q[7:], lower[7:], upper[7:])
    else:
        raise IKFailed(0, 0.0, task, worst, tol)
    joints = {name: float(q[nao.q_index(name)]) for name in nao.joint_names}
    return Posture(joints_rad=joints, q=q, iterations=iterations, error=worst)


def _leg_angles(prefix: str, hip_to_ankle: NDArray) -> dict[str, float]:
    """Closed-form leg angles (HipYawPitch 0) putting the ankle at ``hip_to_ankle`` (torso
    frame, m) with the sole parallel to the torso: roll plane, then the knee triangle."""
    thigh, tibia = link_m("ThighLength"), link_m("TibiaLength")
    dx, dy, dz = hip_to_ankle
    roll = math.atan2(dy, -dz)
    down = math.hypot(dy, dz)
    length = min(math.hypot(dx, down), thigh + tibia)
    cos_knee = (length**2 - thigh**2 - tibia**2) / (2.0 * thigh * tibia)
    knee = math.acos(min(1.0, max(-1.0, cos_knee)))
    # Forward angle (from straight down) of the shank tip before and after the hip pitch.
    bent = math.atan2(-tibia * math.sin(knee), thigh + tibia * math.cos(knee))
    pitch = bent - math.atan2(dx, down)
    return {
        f"{prefix}HipYawPitch": 0.0,
        f"{prefix}HipRoll": roll,
        f"{prefix}HipPitch": pitch,
        f"{prefix}KneePitch": knee,
        f"{prefix}AnklePitch": -(pitch + knee),
        f"{prefix}AnkleRoll": -roll,
    }


def _initial_guess(
    nao: NaoModel, soles: tuple[NDArray, NDArray], com: NDArray, fixed: dict[str, float]
) -> NDArray:
    """Upright torso, flat soles: closed-form legs, torso position by Newton on the COM."""
    import pinocchio as pin

    ankle_up = np.array([0.0, 0.0, link_m("FootHeight")])
    hips = {
        "L": np.array([0.0, link_m("HipOffsetY"), -link_m("HipOffsetZ")]),
        "R": np.array([0.0, -link_m("HipOffsetY"), -link_m("HipOffsetZ")]),
    }

    def configuration(torso: NDArray) -> NDArray:
        angles = dict(fixed)
        for prefix, sole in zip(("L", "R"), soles, strict=True):
            angles.update(_leg_angles(prefix, sole + ankle_up - torso - hips[prefix]))
        return nao.configuration(angles, base_position_m=torso)

    def com_of(torso: NDArray) -> NDArray:
        return np.asarray(pin.centerOfMass(nao.model, nao.data, configuration(torso), False))

    torso = com.copy()
    for _ in range(20):
        error = com_of(torso) - com
        if np.abs(error).max() < 1e-12:
            break
        jac = np.column_stack([(com_of(torso + 1e-6 * e) - com - error) / 1e-6 for e in np.eye(3)])
        torso = torso - np.linalg.solve(jac, error)
    return configuration(torso)


def _prioritised_step(j1: NDArray, e1: NDArray, j2: NDArray, e2: NDArray) -> NDArray:
    """Gauss-Newton step solving ``j1 dx = -e1`` and, in its null space, ``j2 dx ~ -e2``."""
    pinv1 = np.linalg.pinv(j1, rcond=1e-10)
    dx1 = -pinv1 @ e1
    null = np.eye(j1.shape[1]) - pinv1 @ j1
    dx2 = np.linalg.pinv(j2 @ null, rcond=1e-8) @ (-e2 - j2 @ dx1)
    return dx1 + null @ dx2
