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
whose ankle exceeds its limit; :func:`effort_limited` is what ``verify`` does with it by
default (``effort_limits=False`` turns it off): a stance sole that reaches 1 there is a slip
(README, "Where verify and the replay part"). What it neglects: the
body's rotational inertia (it makes ``dF`` smaller), the knee's and hip's limits (they move the
body, not the centre of pressure), the double supports (the other sole can take the deficit)
and the servos' own ringing.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan.errors import ParameterError
from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots import NaoModel
from slipplan.verification.compliance import LEG_JOINTS
from slipplan.verification.kinematics import SOLE_FRAMES
from slipplan.verification.report import VerificationReport

__all__ = [
    "ANKLE_JOINTS",
    "AnkleGeometry",
    "ankle_geometry",
    "ankle_tilt",
    "ankle_torques",
    "effort_limited",
    "effort_utilisation",
    "leg_efforts",
    "leg_torques",
    "may_exceed",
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


@dataclass(frozen=True)
class AnkleGeometry:
    """Where each ankle's joints lie in its sole's frame (the foot is rigid below them).

    Attributes:
        roll_origin_m: The roll joint's origin (2, 3), m, sole frame.
        roll_axis: The roll joint's unit axis (2, 3), sole frame (fixed in the foot).
        pitch_origin_m: The pitch joint's origin at zero roll (2, 3), m, sole frame.
        pitch_axis: The pitch joint's unit axis at zero roll (2, 3), sole frame; a roll of
            ``q`` turns it (and that origin) by ``-q`` about the roll axis.
        effort_nm: The [pitch, roll] effort limits (2, 2), N m.
    """

    roll_origin_m: NDArray
    roll_axis: NDArray
    pitch_origin_m: NDArray
    pitch_axis: NDArray
    effort_nm: NDArray


def ankle_geometry(nao: NaoModel) -> AnkleGeometry:
    """:class:`AnkleGeometry` of the loaded model, from its zero configuration (built once
    for the last model passed)."""
    if not _LAST_GEOMETRY or _LAST_GEOMETRY[0][0] is not nao:
        _LAST_GEOMETRY[:] = [(nao, _geometry(nao))]
    return _LAST_GEOMETRY[0][1]


_LAST_GEOMETRY: list[tuple[NaoModel, AnkleGeometry]] = []


def _geometry(nao: NaoModel) -> AnkleGeometry:
    import pinocchio as pin

    model = nao.model
    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    out: dict[str, list[NDArray]] = {k: [] for k in ("ro", "ra", "po", "pa")}
    for s, prefix in enumerate("LR"):
        sole = data.oMf[nao.frame_id(SOLE_FRAMES[s])]
        for key, name in (("r", "AnkleRoll"), ("p", "AnklePitch")):
            jid = model.getJointId(prefix + name)
            local = pin.getJointJacobian(model, data, jid, pin.LOCAL)[3:, model.joints[jid].idx_v]
            axis = sole.rotation.T @ data.oMi[jid].rotation @ local
            out[key + "a"].append(axis / np.linalg.norm(axis))
            out[key + "o"].append(sole.rotation.T @ (data.oMi[jid].translation - sole.translation))
    effort = leg_efforts(nao)[:, _ANKLES]
    return AnkleGeometry(
        roll_origin_m=np.array(out["ro"]),
        roll_axis=np.array(out["ra"]),
        pitch_origin_m=np.array(out["po"]),
        pitch_axis=np.array(out["pa"]),
        effort_nm=effort,
    )


def _turn(axis: NDArray, angle: NDArray, v: NDArray) -> NDArray:
    """``v`` (3,) turned by ``angle`` (T,) about the unit ``axis`` (3,) (Rodrigues) (T, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    k = axis
    kxv = np.array(
        [k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]]
    )
    return np.multiply.outer(c, v - k * (k @ v)) + np.multiply.outer(s, kxv) + k * (k @ v)


def _triple(a: NDArray, r: NDArray, f: NDArray) -> NDArray:
    """``a . (r x f)`` row by row (T,) for (T, 3) or (3,) arrays."""
    return (
        a[..., 0] * (r[..., 1] * f[..., 2] - r[..., 2] * f[..., 1])
        + a[..., 1] * (r[..., 2] * f[..., 0] - r[..., 0] * f[..., 2])
        + a[..., 2] * (r[..., 0] * f[..., 1] - r[..., 1] * f[..., 0])
    )


def ankle_torques(
    geometry: AnkleGeometry,
    sole_pose: NDArray,
    roll_rad: NDArray,
    force_n: NDArray,
    cop_m: NDArray,
    yaw_moment_nm: NDArray,
    normal: NDArray,
) -> tuple[NDArray, NDArray]:
    """The ankle joints' torques that hold each sole's ground wrench, from the sole poses and
    the roll angles alone (:func:`leg_torques`' ankle columns, without a pass of the model).

    Args:
        geometry: :func:`ankle_geometry`.
        sole_pose: Sole poses in the world (T, 2, 4, 4).
        roll_rad: The ankle roll angles (T, 2), rad.
        force_n: Each sole's ground force (T, 2, 3), N, world.
        cop_m: Each sole's centre of pressure (T, 2, 3), m, world.
        yaw_moment_nm: Each sole's moment about its normal at the CoP (T, 2), N m.
        normal: The ground's unit normal under each sole (T, 2, 3).

    Returns:
        [pitch, roll] torques (T, 2, 2), N m (signs as :func:`leg_torques`), and the joints'
        world axes (T, 2, 2, 3).
    """
    n = sole_pose.shape[0]
    tau = np.empty((n, 2, 2))
    axes = np.empty((n, 2, 2, 3))
    for s in (0, 1):
        rot, origin = sole_pose[:, s, :3, :3], sole_pose[:, s, :3, 3]
        # the wrench in the sole's frame
        force = np.einsum("tji,tj->ti", rot, force_n[:, s])
        cop = np.einsum("tji,tj->ti", rot, cop_m[:, s] - origin)
        yaw = np.einsum("tji,tj->ti", rot, normal[:, s]) * yaw_moment_nm[:, s, None]
        ra, ro = geometry.roll_axis[s], geometry.roll_origin_m[s]
        pa = _turn(ra, -roll_rad[:, s], geometry.pitch_axis[s])
        po = ro + _turn(ra, -roll_rad[:, s], geometry.pitch_origin_m[s] - ro)
        tau[:, s, 0] = _triple(pa, cop - po, force) + np.einsum("ti,ti->t", pa, yaw)
        tau[:, s, 1] = _triple(ra, cop - ro, force) + yaw @ ra
        axes[:, s, 0] = np.einsum("tij,tj->ti", rot, pa)
        axes[:, s, 1] = rot @ ra
    return tau, axes


def may_exceed(
    geometry: AnkleGeometry,
    sole_pose: NDArray,
    force_n: NDArray,
    cop_m: NDArray,
    yaw_moment_nm: NDArray,
) -> NDArray:
    """Where an ankle joint may need more than its limit (T, 2) bool: a cheap bound on the
    moment about the ankle, ``|c - o| |F| + |d_n| |F_t| + |d_t| |F| + |yaw|`` (``o`` the
    sole point, ``d`` the farthest joint origin from it in the sole frame, split along and
    across the sole's normal, ``F_t`` the force across that normal), below the smaller limit
    everywhere else. Arguments as :func:`ankle_torques`, or one sole per sample (the
    ``(T, 2)`` axes as ``(T,)``)."""
    origins = np.concatenate([geometry.roll_origin_m, geometry.pitch_origin_m])
    reach = np.linalg.norm(geometry.pitch_origin_m - geometry.roll_origin_m, axis=1).max()
    d_n = np.abs(origins[:, 2]).max() + reach
    d_t = np.hypot(origins[:, 0], origins[:, 1]).max() + reach
    arm = np.linalg.norm(cop_m - sole_pose[..., :3, 3], axis=-1)
    force = np.linalg.norm(force_n, axis=-1)
    along = np.einsum("...k,...k->...", force_n, sole_pose[..., :3, 2])
    across = np.sqrt(np.maximum(force * force - along * along, 0.0))
    bound = arm * force + d_n * across + d_t * force + np.abs(yaw_moment_nm)
    return ~(bound < geometry.effort_nm.min())


def ankle_tilt(
    tau: NDArray, axes: NDArray, effort: NDArray, normal: NDArray, height_m: NDArray
) -> NDArray:
    """The change of each sole's tangential ground force that its ankle's deficit makes (T, 2,
    3), N, world (module docstring); zero where no ankle joint exceeds its limit.

    Args:
        tau: The ankles' [pitch, roll] torques (T, 2, 2), N m (:func:`ankle_torques`; NaN
            counts as none).
        axes: Those joints' world axes (T, 2, 2, 3).
        effort: Their effort limits (2, 2), N m (:attr:`AnkleGeometry.effort_nm`).
        normal: Ground normals (T, 2, 3).
        height_m: The COM's height over each sole's CoP along its normal (T, 2), m (> 0).
    """
    ankle = np.nan_to_num(tau)
    excess = np.sign(ankle) * np.maximum(np.abs(ankle) - effort[None], 0.0)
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


def effort_limited(
    report: VerificationReport, trajectory: JointTrajectory, kin: Any, nao: NaoModel
) -> VerificationReport:
    """``report`` (the wrench model's) with the single-support soles' utilisation under their
    ankles' effort limits where it is the larger, such a sole slipping where it reaches 1, and
    ``effort_tilt_n``; ``kin`` the trajectory's world kinematics (its ``sole_pose``)."""
    if report.cop_m is None or report.yaw_moment_nm is None:  # not the wrench model's report
        raise ParameterError("effort_limits", True, "False under model 'leg_axis'")
    on = report.contacts
    geometry = ankle_geometry(nao)
    rows = np.flatnonzero(on[:, 0] != on[:, 1])  # only single supports are judged
    side = np.where(on[rows, 0], 0, 1)
    near = may_exceed(
        geometry, kin.sole_pose[rows, side], report.force_n[rows, side],
        report.cop_m[rows, side], report.yaw_moment_nm[rows, side],
    )  # fmt: skip
    single = rows[near]
    if single.size == 0:  # no ankle near its limit: the friction test's report stands
        return dataclasses.replace(report, effort_tilt_n=np.where(on, 0.0, np.nan))
    index = {name: j for j, name in enumerate(trajectory.joint_names)}
    roll = trajectory.positions_rad[single][:, [index["LAnkleRoll"], index["RAnkleRoll"]]]
    normal = report.normal[single]
    tau, axes = ankle_torques(
        geometry, kin.sole_pose[single], roll, report.force_n[single],
        np.nan_to_num(report.cop_m[single]), np.nan_to_num(report.yaw_moment_nm[single]),
        normal,
    )  # fmt: skip
    height = np.einsum("tk,tsk->ts", report.com_m[single], normal) - np.einsum(
        "tsk,tsk->ts", np.nan_to_num(report.cop_m[single]), normal
    )
    tilt = np.zeros(report.force_n.shape)
    tilt[single] = ankle_tilt(tau, axes, geometry.effort_nm, normal, height)
    tilt[single, 1 - side[near]] = 0.0  # the swing sole's (out of contact) is no tilt
    limited = effort_utilisation(tilt, report.force_n, report.normal, report.mu, report.contacts)
    return report.stricter(
        limited, effort_tilt_n=np.where(report.contacts, np.linalg.norm(tilt, axis=-1), np.nan)
    )
