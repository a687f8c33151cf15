"""What the stance ankle's effort limit does to a single-support sole's force.

verify's wrench model takes the ground wrench the joint angles need (centroidal momentum) and
asks whether the soles' friction cones and rectangles can carry it. NAO's servos have effort
limits (the URDF's ``effort``, 3.0-3.3 N m at the ankle), and the MuJoCo replay holds every
joint to them. Where the single-support ankle would need more than its limit, the sole cannot
give the wrench the joints need, and the ground force is not verify's:

* **Torques.** The stance leg carries the sole's wrench to the torso; its joints hold
  ``tau = J^T W`` (``J`` the sole's Jacobian over the leg's six joints, ``W`` the sole's ground
  wrench: the force at the centre of pressure and the yaw moment). Beyond the ankle lies only
  the foot (0.17 kg), so for the two ankle joints this is their torque to within the foot's
  weight and inertia.
* **Deficit.** An ankle joint that needs ``|tau_j| > tau_max_j`` gives ``tau_max_j``; the
  moment the sole does not get is ``dM = sum_j sign(tau_j) (|tau_j| - tau_max_j) a_j``
  (``a_j`` the joint's axis, world).
* **Tilt.** The centre of pressure stays where the ankle can hold it, ``(n x dM) / F_n``
  short of where the joints need it (``n`` the ground's normal, ``F_n`` the normal force).
  Over a centre of pressure the body is an inverted pendulum, ``F_t / F_n = (c_COM - c_CoP) /
  z`` (``z`` the COM's height over the CoP along ``n``), so the tangential force changes by
  ``dF = (n x dM_t) / z``.
* **Both ways.** The body's lean that ``dF`` starts is taken back by the position servos
  once the ankle is below its limit again: the COM returns to its reference, so the
  acceleration that pushed it off is followed by one as large that brings it back (a
  displacement that ends where it began has zero mean acceleration). The sole thus meets
  ``dF`` in either direction, and the bound it must carry is ``|F_t| + |dF|``.

:func:`effort_utilisation` gives ``(|F_t| + |dF|) / (mu F_n)`` on the single-support samples
whose ankle exceeds its limit; ``verify(..., effort_limits=True)`` labels a stance sole that
reaches 1 there a slip (README, "Where verify and the replay part"). What it neglects: the
body's rotational inertia (it makes ``dF`` smaller), the knee's and hip's limits (they move the
body, not the centre of pressure), the double supports (the other sole can take the deficit)
and the servos' own ringing.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from slipplan.robots import NaoModel
from slipplan.verification.compliance import LEG_JOINTS
from slipplan.verification.kinematics import SOLE_FRAMES

__all__ = [
    "ANKLE_JOINTS",
    "ankle_tilt",
    "effort_utilisation",
    "leg_efforts",
    "leg_torques",
]

#: The joints that set a sole's centre of pressure (indices 4 and 5 of
#: :data:`~slipplan.verification.compliance.LEG_JOINTS`).
ANKLE_JOINTS = ("AnklePitch", "AnkleRoll")
_ANKLES = slice(4, 6)


def _columns(nao: NaoModel, side: int) -> list[int]:
    model = nao.model
    return [model.joints[model.getJointId("LR"[side] + j)].idx_v for j in LEG_JOINTS]


def leg_efforts(nao: NaoModel) -> NDArray:
    """Each leg's URDF effort limits, :data:`LEG_JOINTS` order (2, 6), N m."""
    return np.stack([np.asarray(nao.model.effortLimit)[_columns(nao, s)] for s in (0, 1)])


def leg_torques(
    nao: NaoModel,
    q: NDArray,
    torso_pose: NDArray,
    contacts: NDArray,
    force_n: NDArray,
    cop_m: NDArray,
    yaw_moment_nm: NDArray,
    normal: NDArray,
) -> tuple[NDArray, NDArray]:
    """The stance legs' joint torques that hold their soles' ground wrenches, and the ankle
    joints' axes.

    Args:
        nao: The loaded model (torso as the root at the origin).
        q: Configurations (T, nq), torso at the origin.
        torso_pose: Torso poses in the world (T, 4, 4).
        contacts: Soles in contact (T, 2) bool.
        force_n: Each sole's ground force (T, 2, 3), N, world.
        cop_m: Each sole's centre of pressure (T, 2, 3), m, world.
        yaw_moment_nm: Each sole's moment about its normal at the CoP (T, 2), N m.
        normal: The ground's unit normal under each sole (T, 2, 3).

    Returns:
        ``tau`` (T, 2, 6), N m, :data:`LEG_JOINTS` order, ``J^T W`` (the sign as pinocchio's
        joint axes), NaN where the sole is not in contact; and the world axes of
        :data:`ANKLE_JOINTS` (T, 2, 2, 3), NaN likewise.
    """
    import pinocchio as pin

    model, data = nao.model, nao.data
    on = np.asarray(contacts, dtype=bool)
    n = on.shape[0]
    tau = np.full((n, 2, 6), np.nan)
    axes = np.full((n, 2, 2, 3), np.nan)
    columns = [_columns(nao, s) for s in (0, 1)]
    frames = [nao.frame_id(SOLE_FRAMES[s]) for s in (0, 1)]
    for k in np.flatnonzero(on.any(axis=1)):
        pin.computeJointJacobians(model, data, q[k])
        pin.updateFramePlacements(model, data)
        rot, origin = torso_pose[k, :3, :3], torso_pose[k, :3, 3]
        for s in np.flatnonzero(on[k]):
            force = rot.T @ force_n[k, s]
            moment = np.cross(rot.T @ (cop_m[k, s] - origin), force)
            moment = moment + rot.T @ (normal[k, s] * yaw_moment_nm[k, s])
            jac = pin.getFrameJacobian(model, data, frames[s], pin.WORLD)[:, columns[s]]
            tau[k, s] = jac.T @ np.concatenate([force, moment])
            axes[k, s] = (rot @ jac[3:, _ANKLES]).T
    return tau, axes


def ankle_tilt(
    tau: NDArray, axes: NDArray, effort: NDArray, normal: NDArray, height_m: NDArray
) -> NDArray:
    """The change of each sole's tangential ground force that its ankle's deficit makes (T, 2,
    3), N, world (module docstring); zero where no ankle joint exceeds its limit.

    Args:
        tau: Leg torques (T, 2, 6), N m (:func:`leg_torques`; NaN out of contact).
        axes: The ankle joints' world axes (T, 2, 2, 3).
        effort: Effort limits (2, 6), N m (:func:`leg_efforts`).
        normal: Ground normals (T, 2, 3).
        height_m: The COM's height over each sole's CoP along its normal (T, 2), m (> 0).
    """
    ankle = np.nan_to_num(tau[..., _ANKLES])
    excess = np.sign(ankle) * np.maximum(np.abs(ankle) - effort[None, :, _ANKLES], 0.0)
    deficit = np.einsum("tsa,tsak->tsk", excess, np.nan_to_num(axes))
    along = np.einsum("tsk,tsk->ts", deficit, normal)
    tangential = deficit - along[..., None] * normal
    safe = np.where(height_m > 0.0, height_m, np.inf)
    return np.cross(normal, tangential) / safe[..., None]


def effort_utilisation(
    tilt_n: NDArray, force_n: NDArray, normal: NDArray, mu: NDArray, contacts: NDArray
) -> NDArray:
    """``(|F_t| + |dF|) / (mu F_n)`` on the single-support samples where the tilt ``dF`` is
    not zero, NaN elsewhere (T, 2).

    Args:
        tilt_n: :func:`ankle_tilt` (T, 2, 3), N.
        force_n: Each sole's ground force (T, 2, 3), N, world.
        normal: Ground normals (T, 2, 3).
        mu: Friction coefficient under each sole (T, 2).
        contacts: Soles in contact (T, 2) bool.
    """
    on = np.asarray(contacts, dtype=bool)
    single = on & (on.sum(axis=1) == 1)[:, None]
    fn = np.einsum("tsk,tsk->ts", force_n, normal)
    ft = np.linalg.norm(force_n - fn[..., None] * normal, axis=-1)
    extra = np.linalg.norm(tilt_n, axis=-1)
    judged = single & (extra > 0.0) & (fn > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(judged, (ft + extra) / (mu * fn), np.nan)
