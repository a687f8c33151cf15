"""Replaying a joint trajectory in MuJoCo: placement, settling, servo tracking, recording.

The robot starts in the trajectory's first posture with its first stance sole flat on the
terrain at ``anchor_xy_m`` (the heading ``anchor_yaw_rad``), the same placement as
:func:`slipplan.verification.verify.verify`. A first posture that does not stand - another
stance sole off the floor or tilted, or the COM outside the support polygon - is refused
(:mod:`~slipplan.verification.simulate.placement`). The servos then hold that posture for
``settle_s`` so that the contacts reach equilibrium, the trajectory plays (the servo
references interpolated linearly to every physics step, their velocities the trajectory's
finite differences) and the last posture is held for ``hold_s``. The replay stops early when
the robot falls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan.errors import ParameterError
from slipplan.motion.trajectory import JointTrajectory
from slipplan.terrain import Terrain
from slipplan.verification.simulate.model import SimModel
from slipplan.verification.simulate.placement import place

__all__ = [
    "FALL_COM_DROP_FRACTION",
    "FALL_TILT_RAD",
    "Replay",
    "replay",
]

#: The robot has fallen when its trunk leans more than this from vertical (rad, 30 degrees) ...
FALL_TILT_RAD = math.radians(30.0)
#: ... or its COM height above the terrain drops below this fraction of the settled height.
FALL_COM_DROP_FRACTION = 0.7
#: The friction of a patchy floor is updated every this many physics steps.
_FRICTION_UPDATE_STEPS = 10


@dataclass(frozen=True, eq=False)
class Replay:
    """What one replay recorded, one row per physics step of the play and the hold.

    Attributes:
        times_s: Trajectory time (s): 0 at the first sample, past its end during the hold.
        planned_contacts: Contact flags of the trajectory at each time (R, 2) [left, right].
        sole_position_m: World position of each sole frame (R, 2, 3), m.
        sole_yaw_rad: Heading of each sole (R, 2), rad.
        sole_normal: Terrain normal under each sole (R, 2, 3).
        force_n: Total contact force of the floor on each sole, world frame (R, 2, 3), N.
        cop_m: Centre of pressure in each sole's frame (R, 2, 2) [x forward, y left], m; NaN
            when the sole carries no load.
        cop_velocity_mps: World velocity of the sole's material point at its centre of
            pressure (R, 2, 3), m/s (NaN when unloaded): zero while that point sticks, even
            when the sole tips about it.
        com_m: Whole-body COM, world (R, 3), m.
        trunk_tilt_rad: Angle between the torso's z axis and the vertical (R,), rad.
        torque_nm: Servo torque per actuated joint (R, J), N m.
        joint_error_rad: Servo tracking error per joint (R, J), rad.
        mu: Friction coefficient under each sole (R, 2).
        joint_names: Actuated joints (J,).
        effort_nm: URDF effort limits (J,), N m.
        settled_com_height_m: COM height above the terrain after settling (m).
        fell_at_s: Trajectory time of the fall, or None.
        duration_s: Trajectory duration (s).
        weight_n: Robot weight (N).
        torque_limited: Whether the servos were clamped to the effort limits.
        missing_joints: Actuated joints the trajectory does not name (held at 0 rad).
    """

    times_s: NDArray
    planned_contacts: NDArray
    sole_position_m: NDArray
    sole_yaw_rad: NDArray
    sole_normal: NDArray
    force_n: NDArray
    cop_m: NDArray
    cop_velocity_mps: NDArray
    com_m: NDArray
    trunk_tilt_rad: NDArray
    torque_nm: NDArray
    joint_error_rad: NDArray
    mu: NDArray
    joint_names: tuple[str, ...]
    effort_nm: NDArray
    settled_com_height_m: float
    fell_at_s: float | None
    duration_s: float
    weight_n: float
    torque_limited: bool
    missing_joints: tuple[str, ...]


def _references(
    trajectory: JointTrajectory, sim: SimModel, times: NDArray
) -> tuple[NDArray, NDArray, tuple[str, ...]]:
    """Joint references and their velocities at ``times`` (clipped to the trajectory)."""
    t = trajectory.times_s
    index = {n: i for i, n in enumerate(trajectory.joint_names)}
    q = np.zeros((times.size, len(sim.joint_names)))
    qd = np.zeros_like(q)
    missing = []
    for j, name in enumerate(sim.joint_names):
        if name not in index:
            missing.append(name)
            continue
        column = trajectory.positions_rad[:, index[name]]
        q[:, j] = np.interp(times, t, column)
        if t.size > 1:
            qd[:, j] = np.interp(times, t, np.gradient(column, t))
    return q, qd, tuple(missing)


def _contacts(trajectory: JointTrajectory, times: NDArray) -> NDArray | None:
    if trajectory.contacts is None:
        return None
    idx = np.clip(np.searchsorted(trajectory.times_s, times, side="right") - 1, 0, None)
    return trajectory.contacts[idx]


def replay(
    sim: SimModel,
    trajectory: JointTrajectory,
    terrain: Terrain,
    *,
    anchor_xy_m: ArrayLike = (0.0, 0.0),
    anchor_yaw_rad: float = 0.0,
    settle_s: float = 0.5,
    hold_s: float = 0.5,
    max_duration_s: float = 60.0,
) -> Replay:
    """Replay ``trajectory`` on ``sim`` (see the module docstring).

    Args:
        sim: The compiled model (:func:`~slipplan.verification.simulate.model.build_model`).
        trajectory: NAO joint angles (rad); its contact flags mark the stance phases (inferred
            from the first posture's sole heights when it has none).
        terrain: The terrain the model was built on (placement and normals).
        anchor_xy_m: World (x, y) of the first stance sole (m).
        anchor_yaw_rad: Heading of the first stance sole (rad).
        settle_s: Time the first posture is held before the trajectory plays (s).
        hold_s: Time the last posture is held after it (s).
        max_duration_s: Longest trajectory accepted (s).

    Raises:
        ParameterError: A bad duration, or a first posture that does not stand.
    """
    import mujoco

    for name, value, high in (
        ("settle_s", settle_s, 10.0),
        ("hold_s", hold_s, 10.0),
        ("max_duration_s", max_duration_s, 3600.0),
    ):
        if not (math.isfinite(value) and 0.0 <= value <= high):
            raise ParameterError(name, value, f"[0, {high:g}] s")
    duration = float(trajectory.times_s[-1] - trajectory.times_s[0])
    if duration > max_duration_s:
        raise ParameterError(
            "trajectory duration", f"{duration:g} s", f"at most max_duration_s={max_duration_s:g} s"
        )
    m = sim.model
    dt = float(m.opt.timestep)
    t0 = float(trajectory.times_s[0])
    n_play = math.floor(duration / dt + 1e-9) + 1
    n_hold = round(hold_s / dt)
    times = np.arange(n_play + n_hold) * dt
    q_ref, qd_ref, missing = _references(trajectory, sim, t0 + np.minimum(times, duration))
    qd_ref[n_play:] = 0.0
    planned = _contacts(trajectory, t0 + np.minimum(times, duration))
    data = mujoco.MjData(m)
    anchor_xy = np.asarray(anchor_xy_m, dtype=float).reshape(2)
    if planned is None:
        planned = np.ones((times.size, 2), dtype=bool)
    stance0 = planned[0]
    if not stance0.any():
        raise ParameterError(
            "trajectory.contacts[0]", "no foot", "a first sample with a stance foot"
        )
    place(sim, data, q_ref[0], stance0, terrain, anchor_xy, anchor_yaw_rad)
    kp, kd = sim.settings.kp_nm_per_rad, sim.settings.kd_nms_per_rad
    lead = kd / kp
    torso = m.body("torso").id
    weight = float(m.body_subtreemass[torso] * -m.opt.gravity[2])
    if sim.variable_friction:
        mujoco.mj_kinematics(m, data)
        sim.update_friction(data)
    # Settle: hold the first posture.
    data.ctrl[:] = q_ref[0]
    for k in range(round(settle_s / dt)):
        if sim.variable_friction and k % _FRICTION_UPDATE_STEPS == 0:
            sim.update_friction(data)
        mujoco.mj_step(m, data)

    def com_height() -> float:
        com = data.subtree_com[torso]
        return float(com[2] - np.asarray(terrain.height(com[0], com[1])).ravel()[0])

    mujoco.mj_forward(m, data)
    settled = com_height()
    n = times.size
    rec = {
        "sole": np.full((n, 2, 3), np.nan),
        "yaw": np.full((n, 2), np.nan),
        "force": np.zeros((n, 2, 3)),
        "cop": np.full((n, 2, 2), np.nan),
        "cop_vel": np.full((n, 2, 3), np.nan),
        "com": np.full((n, 3), np.nan),
        "tilt": np.full(n, np.nan),
        "torque": np.zeros((n, len(sim.joint_names))),
        "error": np.zeros((n, len(sim.joint_names))),
        "mu": np.zeros((n, 2)),
    }
    mus = np.array(sim.sole_mu(data))
    fell_at = None
    last = n
    sole_bodies = list(sim.sole_body)
    sole_geoms = np.array(sim.sole_geom)
    body_obj = mujoco.mjtObj.mjOBJ_BODY
    rot = np.zeros((n, 2, 3, 3))
    twist = np.zeros((n, 2, 6))  # [angular, linear] at each sole frame's origin, world axes
    drop = FALL_COM_DROP_FRACTION * settled
    for k in range(n):
        data.ctrl[:] = q_ref[k] + lead * qd_ref[k]
        if sim.variable_friction and k % _FRICTION_UPDATE_STEPS == 0:
            mus = np.array(sim.update_friction(data))
        mujoco.mj_step(m, data)
        rec["mu"][k] = mus
        rec["sole"][k] = data.xpos[sole_bodies]
        rot[k] = data.xmat[sole_bodies].reshape(2, 3, 3)
        for i in (0, 1):
            mujoco.mj_objectVelocity(m, data, body_obj, sole_bodies[i], twist[k, i], 0)
        ncon = data.ncon
        if ncon:
            con = data.contact
            g1, g2 = con.geom1[:ncon], con.geom2[:ncon]
            # Elliptic cones: efc_force holds each contact's force in its frame (normal first).
            adr = con.efc_address[:ncon]
            local_f = data.efc_force[adr[:, None] + np.arange(3)]
            frames = con.frame[:ncon].reshape(ncon, 3, 3)
            f_world = np.einsum("cji,cj->ci", frames, local_f)
            pos = con.pos[:ncon]
            for i in (0, 1):
                # The frame's normal points from geom1 to geom2: the floor pushes the sole
                # out of it when the sole is geom1.
                first, second = g1 == sole_geoms[i], g2 == sole_geoms[i]
                mine = first | second
                if not mine.any():
                    continue
                sign = np.where(first[mine], -1.0, 1.0)
                rec["force"][k, i] = (sign[:, None] * f_world[mine]).sum(axis=0)
                fn = local_f[mine, 0]
                total = fn.sum()
                if total > 0.0:
                    local = (pos[mine] - rec["sole"][k, i]) @ rot[k, i]
                    rec["cop"][k, i] = (fn[:, None] * local[:, :2]).sum(axis=0) / total
        rec["com"][k] = data.subtree_com[torso]
        rec["tilt"][k] = math.acos(max(-1.0, min(1.0, float(data.xmat[torso][8]))))
        rec["torque"][k] = data.actuator_force
        rec["error"][k] = q_ref[k] - data.qpos[sim.qpos_adr]
        if rec["tilt"][k] > FALL_TILT_RAD or (
            k % _FRICTION_UPDATE_STEPS == 0 and com_height() < drop
        ):
            fell_at = float(times[k])
            last = k + 1
            break
    rec["yaw"] = np.arctan2(rot[..., 1, 0], rot[..., 0, 0])
    # Velocity of the sole's material point under the CoP: v + omega x (R cop).
    lever = np.einsum("tfij,tfj->tfi", rot[..., :2], rec["cop"])
    rec["cop_vel"] = twist[..., 3:] + np.cross(twist[..., :3], lever)
    normals = np.asarray(
        terrain.normal(rec["sole"][:last, :, 0], rec["sole"][:last, :, 1]), dtype=float
    ).reshape(last, 2, 3)
    return Replay(
        times_s=times[:last],
        planned_contacts=planned[:last],
        sole_position_m=rec["sole"][:last],
        sole_yaw_rad=rec["yaw"][:last],
        sole_normal=normals,
        force_n=rec["force"][:last],
        cop_m=rec["cop"][:last],
        cop_velocity_mps=rec["cop_vel"][:last],
        com_m=rec["com"][:last],
        trunk_tilt_rad=rec["tilt"][:last],
        torque_nm=rec["torque"][:last],
        joint_error_rad=rec["error"][:last],
        mu=rec["mu"][:last],
        joint_names=sim.joint_names,
        effort_nm=sim.effort_nm,
        settled_com_height_m=settled,
        fell_at_s=fell_at,
        duration_s=duration,
        weight_n=weight,
        torque_limited=bool(np.any(m.actuator_forcelimited)),
        missing_joints=missing,
    )
