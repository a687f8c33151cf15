"""How position-controlled legs share a double support: the servo-compliance split.

In double support the total ground wrench fixes the sum of the two soles' wrenches, not how
they share it: the tangential forces can carry any internal couple. The friction-optimal
split of :mod:`slipplan.verification.wrench` takes the one that loads the cones least. A
robot whose joints are position servos has no say in it: the split is set by the legs'
stiffness and by what they hold at the touch-down. This module is that model:

* **Legs.** Each leg's six joints are servos of one stiffness ``k`` (N m / rad; NAO's leg
  joints in ``slipplan simulate`` share one gain). With the leg's Jacobian ``J_s`` (6 x 6:
  the sole's twist in the torso frame at the torso origin per joint rate) a wrench ``W_s`` at
  the sole deflects the servos by ``J_s^T W_s / k``, the sole by ``J_s J_s^T W_s / k``: the
  leg's stiffness is ``K_s = k (J_s J_s^T)^-1`` (a common ``k`` cancels from the split).
* **Touch-down.** Before it, the trailing sole carries the whole wrench ``W_0``: the body sits
  deflected by ``d_0`` with ``W_0 = -K_t d_0``. The leading sole lands where its reference
  is, with that deflection, unloaded.
* **Double support.** Both soles stay where they are (no slip); the body deflects by ``d``
  from its reference and ``W_t = -K_t d``, ``W_l = K_l (d_0 - d)``, ``W_t + W_l = W`` (the
  total the motion needs, :mod:`slipplan.verification.centroidal`): ``d = (K_t + K_l)^-1
  (K_l d_0 - W)``. The stiffness follows the posture at each sample; ``d_0`` is the last
  single-support sample's.

What it neglects: the soft contact's own compliance, the servos' damping and the impact of
the landing (it is a static split of the wrench the joints need), the soles' unilateral
contact (a sole the model pulls is not judged) and where on the sole the force acts. On the
slope jobs of ``examples/wrench_vs_replay.py`` its trailing foot's forward force follows the
MuJoCo replay's (10-11.5 N up a 10-degree slope, 5-6 N backward down it, 2.5 N forward on
level ground), where the friction-optimal split gives the slope's share of the total only;
its normal split does not (README, "Where verify and the replay part").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from slipplan.robots import NaoModel
from slipplan.verification.kinematics import SOLE_FRAMES

__all__ = [
    "LEG_JOINTS",
    "compliance_split",
    "leg_stiffness",
    "share",
    "trailing_utilisation",
]

#: A leg's joints, hip to ankle (``L`` or ``R`` before each name).
LEG_JOINTS = ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll")


def leg_stiffness(nao: NaoModel, q: NDArray) -> NDArray:
    """Each leg's stiffness at its sole per unit servo stiffness, ``(J J^T)^-1`` (2, 6, 6).

    Args:
        nao: The loaded model (torso as the root at the origin, as
            :func:`~slipplan.verification.kinematics.configurations` gives it).
        q: One configuration (nq,).

    Returns:
        ``K[s]`` maps a sole twist (m, rad; torso frame, at the torso origin, linear first) to
        the wrench (N, N m; same frame and point, force first) that deflects leg ``s``
        (0 left, 1 right) by it, divided by the servo stiffness (N m / rad).
    """
    import pinocchio as pin

    model, data = nao.model, nao.data
    pin.computeJointJacobians(model, data, q)
    out = np.empty((2, 6, 6))
    for s, prefix in enumerate("LR"):
        columns = [model.joints[model.getJointId(prefix + j)].idx_v for j in LEG_JOINTS]
        jac = pin.getFrameJacobian(model, data, nao.frame_id(SOLE_FRAMES[s]), pin.WORLD)
        jac = jac[:, columns]
        out[s] = np.linalg.inv(jac @ jac.T)
    return out


def _torso_wrench(torso: NDArray, com: NDArray, force: NDArray, moment: NDArray) -> NDArray:
    """The world wrench (force, moment about the COM) in the torso frame at its origin (6,)."""
    rot, origin = torso[:3, :3], torso[:3, 3]
    return np.concatenate([rot.T @ force, rot.T @ (moment + np.cross(com - origin, force))])


def compliance_split(
    nao: NaoModel,
    q: NDArray,
    torso_pose: NDArray,
    com_m: NDArray,
    force_n: NDArray,
    moment_nm: NDArray,
    contacts: NDArray,
) -> NDArray:
    """The soles' forces in each double support that follows a single support (module
    docstring), NaN elsewhere (T, 2, 3), N, world.

    Args:
        nao: The loaded model.
        q: Configurations (T, nq), torso at the origin.
        torso_pose: Torso poses in the world (T, 4, 4).
        com_m: COM (T, 3), m, world.
        force_n: Total ground force on the robot (T, 3), N, world.
        moment_nm: Total ground moment about the COM (T, 3), N m, world.
        contacts: Soles in contact (T, 2) bool.
    """
    on = np.asarray(contacts, dtype=bool)
    out = np.full((on.shape[0], 2, 3), np.nan)
    both = on[:, 0] & on[:, 1]
    trailing, deflection = -1, np.zeros(6)
    for k in range(1, on.shape[0]):
        if not both[k]:
            trailing = -1
            continue
        if trailing < 0:
            if on[k - 1].sum() != 1:  # a double support from the start: no touch-down known
                continue
            trailing = 0 if on[k - 1, 0] else 1
            before = leg_stiffness(nao, q[k - 1])[trailing]
            total = _torso_wrench(torso_pose[k - 1], com_m[k - 1], force_n[k - 1], moment_nm[k - 1])
            deflection = -np.linalg.solve(before, total)
        stiff = leg_stiffness(nao, q[k])
        total = _torso_wrench(torso_pose[k], com_m[k], force_n[k], moment_nm[k])
        held, landed = share(stiff[trailing], stiff[1 - trailing], deflection, total)
        out[k, trailing] = torso_pose[k, :3, :3] @ held[:3]
        out[k, 1 - trailing] = torso_pose[k, :3, :3] @ landed[:3]
    return out


def share(
    trailing: NDArray, leading: NDArray, deflection: NDArray, total: NDArray
) -> tuple[NDArray, NDArray]:
    """The two soles' wrenches (6,) of a double support (module docstring): legs of
    stiffness ``trailing`` and ``leading`` (6, 6), the body's deflection ``deflection`` (6,)
    at the touch-down, the total wrench ``total`` (6,) now."""
    body = np.linalg.solve(trailing + leading, leading @ deflection - total)
    return -trailing @ body, leading @ (deflection - body)


def trailing_soles(contacts: NDArray) -> NDArray:
    """In each double support that follows a single support, the sole that carried that
    single support (the trailing sole), over the whole double support (T, 2) bool; False
    elsewhere (single supports, flights, and a double support after a flight or at the start).

    Args:
        contacts: Which soles are in contact (T, 2) bool.
    """
    on = np.asarray(contacts, dtype=bool)
    held = np.zeros(on.shape, dtype=bool)
    for k in range(1, on.shape[0]):
        if on[k, 0] and on[k, 1]:
            held[k] = held[k - 1] if (on[k - 1, 0] and on[k - 1, 1]) else on[k - 1]
    return held


def trailing_utilisation(
    nao: NaoModel,
    q: NDArray,
    torso_pose: NDArray,
    com_m: NDArray,
    force_n: NDArray,
    moment_nm: NDArray,
    contacts: NDArray,
    normal: NDArray,
    mu: NDArray,
) -> NDArray:
    """``|f_t| / (mu f_n)`` of the trailing sole under :func:`compliance_split` (T, 2): the
    sole that carried the single support before the touch-down, in each double support that
    follows one; NaN elsewhere and where the model pulls the sole (``f_n <= 0``).

    The landing sole is not judged: its share starts at zero, where the split's direction is
    that of the legs' stiffness coupling under a vanishing load, and the landing's impact,
    which the static model does not have, decides it (under the model its ratio reaches
    0.5-0.6 at 30 % of the load on level floors that the MuJoCo replay walks at mu 0.125).

    Args:
        nao, q, torso_pose, com_m, force_n, moment_nm, contacts: As
            :func:`compliance_split`.
        normal: Terrain normal under each sole (T, 2, 3), unit.
        mu: Friction coefficient under each sole (T, 2).
    """
    on = np.asarray(contacts, dtype=bool)
    forces = compliance_split(nao, q, torso_pose, com_m, force_n, moment_nm, on)
    held = trailing_soles(on)
    f_n = np.einsum("tsi,tsi->ts", forces, normal)
    f_t = np.linalg.norm(forces - f_n[..., None] * normal, axis=-1)
    judged = held & np.isfinite(f_n) & (f_n > 0.0)
    return np.where(judged, f_t / (mu * np.where(judged, f_n, 1.0)), np.nan)
