"""The whole-body IK problem of NAO, built with placo: its robot, solver and tasks.

With its placo-baseline sibling :mod:`slipplan.motion.ik_walk`, the only module that imports
placo, always inside functions. :func:`build_ik` builds the problem once;
:meth:`WholeBodyIK.step` moves the robot one sample towards a set of targets
(:class:`IKSample`). :mod:`slipplan.motion.ik` runs it over a whole walk.

The QP solved at every sample (placo's ``KinematicsSolver``, one linearised step):

* **hard**: the left and right sole poses (equalities), the coupling
  LHipYawPitch = RHipYawPitch (NAO drives both with one motor), joint position limits, and
  joint velocity limits over the sample period;
* **soft**: the whole-body COM (weight ``com_weight`` per m^2), the trunk orientation (weight
  ``trunk_weight`` per rad^2, small: the COM comes first), and a posture regularisation of the
  leg joints;
* head and arms are held at a rest posture (masked), so the legs and the floating base carry the
  COM.

Why the trunk yields: with the soles fixed, the base and the 11 leg DOFs (the hip yaw-pitch
coupling removes one) leave 5 DOFs for 6 soft task coordinates. On flat ground the missing one
is the trunk yaw, which the feet fix anyway; on a slope, a sideways COM shift with an upright
trunk would need the two hips to yaw the same way, which the coupled joint cannot do, so the
trunk yaws or rolls a little instead. Its error has its own, looser tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan._validate import check_scalar
from slipplan.errors import IKFailed, ParameterError
from slipplan.motion.ik_errors import FRAMES
from slipplan.robots.nao.posture import REST_POSTURE_RAD

_LEG_PREFIXES = ("LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle")


@dataclass(frozen=True)
class IKSample:
    """Targets of one sample (world frame): COM (3,) m, soles (4, 4), trunk rotation (3, 3)."""

    com_m: NDArray
    left_sole: NDArray
    right_sole: NDArray
    trunk_rotation: NDArray


class WholeBodyIK:
    """A built IK problem (see :func:`build_ik`); holds placo's robot, solver and tasks."""

    def __init__(self, robot: Any, solver: Any, tasks: dict[str, Any], urdf_path: Path) -> None:
        self._robot = robot
        self._solver = solver
        self._tasks = tasks
        self.urdf_path = urdf_path
        self.joint_names: tuple[str, ...] = tuple(str(n) for n in robot.joint_names())

    def reset(self, sample: IKSample) -> None:
        """Put the robot in the rest posture with its soles' mid-point under the targets'."""
        robot = self._robot
        lower, upper = self.joint_limits()
        for name, lo, hi in zip(self.joint_names, lower, upper, strict=True):
            robot.set_joint(name, float(np.clip(REST_POSTURE_RAD.get(name, 0.0), lo, hi)))
        robot.set_T_world_fbase(np.eye(4))
        robot.update_kinematics()
        mid_now = 0.5 * (self._pose("left")[:3, 3] + self._pose("right")[:3, 3])
        mid_goal = 0.5 * (sample.left_sole[:3, 3] + sample.right_sole[:3, 3])
        base = np.eye(4)
        base[:3, :3] = sample.trunk_rotation
        base[:3, 3] = mid_goal - sample.trunk_rotation @ mid_now
        robot.set_T_world_fbase(base)
        robot.update_kinematics()

    def step(self, sample: IKSample, *, dt_s: float | None, iterations: int = 1) -> None:
        """Move towards ``sample`` by ``iterations`` QP steps; ``dt_s=None``: no velocity limits.

        Raises:
            IKFailed: The QP is infeasible (a hard task conflicts with the joint limits); the
                sample index and time are filled in by the caller (-1 and NaN here).
        """
        tasks = self._tasks
        tasks["left"].T_world_frame = sample.left_sole
        tasks["right"].T_world_frame = sample.right_sole
        tasks["com"].target_world = sample.com_m
        tasks["trunk"].R_world_frame = sample.trunk_rotation
        solver = self._solver
        solver.enable_velocity_limits(dt_s is not None)
        solver.dt = (dt_s / iterations) if dt_s is not None else 0.0
        for _ in range(iterations):
            self._robot.update_kinematics()
            try:
                solver.solve(True)
            except RuntimeError as exc:  # placo raises QPError as RuntimeError
                self._robot.update_kinematics()
                task, error = max(self._position_errors(sample).items(), key=lambda kv: kv[1])
                raise IKFailed(
                    -1, float("nan"), f"{task} (QP infeasible: {exc})", error, 0.0
                ) from exc
        self._robot.update_kinematics()

    def configuration(self) -> NDArray:
        """Current pinocchio configuration (torso position, quaternion xyzw, joint angles)."""
        return np.array(self._robot.state.q, dtype=float)

    def joint_limits(self) -> tuple[NDArray, NDArray]:
        """(lower, upper) position limits of :attr:`joint_names` (rad)."""
        limits = np.array([self._robot.get_joint_limits(n) for n in self.joint_names])
        return limits[:, 0], limits[:, 1]

    def _pose(self, side: str) -> NDArray:
        return np.asarray(self._robot.get_T_world_frame(FRAMES[side]))

    def _position_errors(self, sample: IKSample) -> dict[str, float]:
        """Distances (m) of the COM and the soles from their targets, now."""
        now = {"com": np.asarray(self._robot.com_world()), "left_sole": self._pose("left")[:3, 3],
               "right_sole": self._pose("right")[:3, 3]}  # fmt: skip
        goal = {"com": sample.com_m, "left_sole": sample.left_sole[:3, 3],
                "right_sole": sample.right_sole[:3, 3]}  # fmt: skip
        return {task: float(np.linalg.norm(now[task] - goal[task])) for task in now}

    def converged(self, sample: IKSample, tol_m: float, tol_rad: float) -> bool:
        """Whether the COM is within ``tol_m`` (m) and the trunk within ``tol_rad`` (rad) of
        ``sample``."""
        com = np.asarray(self._robot.com_world())
        trunk = self._tasks["trunk"].error_norm()
        return bool(np.linalg.norm(com - sample.com_m) < tol_m and trunk < tol_rad)


def build_ik(
    urdf_path: str | Path | None = None,
    *,
    com_weight: float = 1.0,
    trunk_weight: float = 1e-4,
    posture_weight: float = 1e-8,
) -> WholeBodyIK:
    """Build the whole-body IK problem for NAO (see the module docstring for the tasks).

    Args:
        urdf_path: NAO URDF with frames ``l_sole``, ``r_sole`` and ``torso``; default the
            packaged model (:func:`slipplan.robots.nao_urdf_path`).
        com_weight: Weight of the COM task (per m^2).
        trunk_weight: Weight of the trunk orientation task (per rad^2).
        posture_weight: Weight of the leg-posture regularisation (per rad^2).
    """
    import placo

    from slipplan.robots import nao_urdf_path

    path = Path(urdf_path) if urdf_path is not None else nao_urdf_path()
    if not path.is_file():
        raise ParameterError("urdf_path", str(path), "an existing URDF file")
    weights = {name: check_scalar(name, value, 0.0, None, low_inclusive=False)
               for name, value in (("com_weight", com_weight), ("trunk_weight", trunk_weight),
                                   ("posture_weight", posture_weight))}  # fmt: skip
    robot = placo.RobotWrapper(str(path))
    names = [str(n) for n in robot.joint_names()]
    for needed in ("LHipYawPitch", "RHipYawPitch", *FRAMES.values()):
        if needed not in names and needed not in list(robot.frame_names()):
            raise ParameterError("urdf_path", str(path), f"a NAO model with '{needed}'")
    solver = placo.KinematicsSolver(robot)
    tasks: dict[str, Any] = {}
    for side in ("left", "right"):
        tasks[side] = solver.add_frame_task(FRAMES[side], np.eye(4))
        tasks[side].configure(f"{side}_sole", "hard", 1.0, 1.0)
    tasks["com"] = solver.add_com_task(np.zeros(3))
    tasks["com"].configure("com", "soft", weights["com_weight"])
    tasks["trunk"] = solver.add_orientation_task(FRAMES["trunk"], np.eye(3))
    tasks["trunk"].configure("trunk_orientation", "soft", weights["trunk_weight"])
    tasks["coupling"] = solver.add_gear_task()
    tasks["coupling"].set_gear("RHipYawPitch", "LHipYawPitch", 1.0)
    tasks["coupling"].configure("hip_coupling", "hard", 1.0)
    legs = {n: REST_POSTURE_RAD.get(n, 0.0) for n in names if n.startswith(_LEG_PREFIXES)}
    tasks["posture"] = solver.add_joints_task()
    tasks["posture"].set_joints(legs)
    tasks["posture"].configure("posture", "soft", weights["posture_weight"])
    for name in names:
        if name not in legs:
            solver.mask_dof(name)
    solver.enable_joint_limits(True)
    return WholeBodyIK(robot, solver, tasks, path)
