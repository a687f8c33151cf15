"""Whole-body inverse kinematics of NAO with placo: gait targets -> joint trajectory.

The only module (with its placo-baseline sibling :mod:`slipplan.motion.ik_walk`) that imports placo,
always inside functions. :func:`build_ik` builds the problem once; :meth:`WholeBodyIK.step`
moves the robot one sample towards a set of targets; :func:`solve_ik` runs a whole
:class:`~slipplan.motion.targets.GaitTargets`; :func:`to_joints` does both.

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

The first sample is reached from the rest posture by iterating without velocity limits. After
solving, every task's error is measured by independent forward kinematics with pinocchio
(:func:`tracking_errors`); any error above tolerance raises :class:`~slipplan.errors.IKFailed`
naming the first failing sample, its time, the task and the error.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan._validate import check_scalar
from slipplan.errors import IKFailed, ParameterError
from slipplan.limits import DEFAULT_IK_TIME_S, MAX_IK_SAMPLES
from slipplan.motion.targets import GaitTargets
from slipplan.motion.trajectory import JointTrajectory

#: NAO rest posture (rad; hands: open fraction), close to NAOqi's "StandInit".
REST_POSTURE_RAD: dict[str, float] = {
    "LShoulderPitch": 1.40, "LShoulderRoll": 0.30, "LElbowYaw": -1.39, "LElbowRoll": -1.00,
    "RShoulderPitch": 1.40, "RShoulderRoll": -0.30, "RElbowYaw": 1.39, "RElbowRoll": 1.00,
    "LHand": 0.25, "RHand": 0.25, "LHipPitch": -0.45, "LKneePitch": 0.70, "LAnklePitch": -0.35,
    "RHipPitch": -0.45, "RKneePitch": 0.70, "RAnklePitch": -0.35,
}  # fmt: skip

#: Tasks whose tracking error is measured; suffix tells the unit (m or rad).
TASKS = (
    "com", "left_sole_position", "left_sole_orientation", "right_sole_position",
    "right_sole_orientation", "trunk_orientation", "hip_coupling", "joint_limits",
)  # fmt: skip
#: Longest sample period the IK tracks directly (s). Sparser targets are tracked at
#: ``m`` times their rate (``m = ceil(period / this)``; the targets interpolated in between,
#: soles along the geodesic) and every ``m``-th sample is returned: one linearised QP step over
#: 20 ms misses a swinging sole by up to 1 mm and loses the trunk on the stairs (0.2 rad),
#: two over 10 ms each track like 100 Hz.
MAX_QP_STEP_S = 0.01
#: Lowest joint-trajectory rate (Hz): the planner's knots are 20 ms apart by default, and
#: verification differentiates the COM twice over the samples, so fewer samples than knots
#: would skip the plan's own resolution.
MIN_RATE_HZ = 50.0
_LEG_PREFIXES = ("LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle")
_FRAMES = {"left": "l_sole", "right": "r_sole", "trunk": "torso"}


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
        return np.asarray(self._robot.get_T_world_frame(_FRAMES[side]))

    def _position_errors(self, sample: IKSample) -> dict[str, float]:
        """Distances (m) of the COM and the soles from their targets, now."""
        now = {"com": np.asarray(self._robot.com_world()), "left_sole": self._pose("left")[:3, 3],
               "right_sole": self._pose("right")[:3, 3]}  # fmt: skip
        goal = {"com": sample.com_m, "left_sole": sample.left_sole[:3, 3],
                "right_sole": sample.right_sole[:3, 3]}  # fmt: skip
        return {task: float(np.linalg.norm(now[task] - goal[task])) for task in now}

    def _converged(self, sample: IKSample, tol_m: float, tol_rad: float) -> bool:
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
    for needed in ("LHipYawPitch", "RHipYawPitch", *_FRAMES.values()):
        if needed not in names and needed not in list(robot.frame_names()):
            raise ParameterError("urdf_path", str(path), f"a NAO model with '{needed}'")
    solver = placo.KinematicsSolver(robot)
    tasks: dict[str, Any] = {}
    for side in ("left", "right"):
        tasks[side] = solver.add_frame_task(_FRAMES[side], np.eye(4))
        tasks[side].configure(f"{side}_sole", "hard", 1.0, 1.0)
    tasks["com"] = solver.add_com_task(np.zeros(3))
    tasks["com"].configure("com", "soft", weights["com_weight"])
    tasks["trunk"] = solver.add_orientation_task(_FRAMES["trunk"], np.eye(3))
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


def solve_ik(
    ik: WholeBodyIK,
    targets: GaitTargets,
    *,
    tolerance_m: float = 1e-3,
    tolerance_rad: float = 1e-2,
    trunk_tolerance_rad: float = 0.1,
    iterations: int = 1,
    warmup_iterations: int = 200,
    max_time_s: float | None = DEFAULT_IK_TIME_S,
) -> tuple[NDArray, dict[str, NDArray]]:
    """Track ``targets`` sample by sample; returns configurations (T, nq) and task errors.

    Args:
        ik: From :func:`build_ik`.
        targets: The targets; their sample times set the velocity-limit horizon.
        tolerance_m: Largest accepted COM / sole position error (m).
        tolerance_rad: Largest accepted sole orientation and hip coupling error (rad).
        trunk_tolerance_rad: Largest accepted trunk orientation error (rad).
        iterations: QP steps per sample (velocity limits are split over them).
        warmup_iterations: Most QP steps to reach the first sample from the rest posture.
        max_time_s: Wall-clock limit of the run (s); ``None`` lifts it.

    Raises:
        ParameterError: More than :data:`~slipplan.limits.MAX_IK_SAMPLES` samples, or a bad
            tolerance, iteration count or time limit.
        IKFailed: The first sample whose error exceeds its tolerance, or whose QP is
            infeasible, or the sample reached when the time limit ran out (task
            ``"wall time (max_time_s)"``, error and tolerance in s).
    """
    tol_m = check_scalar("tolerance_m", tolerance_m, 0.0, None, low_inclusive=False, unit="m")
    tol_rad = check_scalar("tolerance_rad", tolerance_rad, 0.0, None, low_inclusive=False)
    tol_trunk = check_scalar(
        "trunk_tolerance_rad", trunk_tolerance_rad, 0.0, None, low_inclusive=False
    )
    if not isinstance(iterations, int) or iterations < 1:
        raise ParameterError("iterations", iterations, "an integer >= 1")
    check_sample_count(len(targets))
    limit_s = None
    if max_time_s is not None:
        limit_s = check_scalar("max_time_s", max_time_s, 0.0, None, low_inclusive=False, unit="s")
    trunk = targets.trunk_rotation()
    qs = []
    start = time.perf_counter()
    for k in range(len(targets)):
        elapsed = time.perf_counter() - start
        if limit_s is not None and elapsed > limit_s:
            raise IKFailed(k, float(targets.times_s[k]), _TIME_TASK, elapsed, limit_s)
        sample = IKSample(targets.com_m[k], targets.left_sole[k], targets.right_sole[k], trunk[k])
        try:
            if k == 0:
                ik.reset(sample)
                for _ in range(warmup_iterations // 10):
                    ik.step(sample, dt_s=None, iterations=10)
                    if ik._converged(sample, 0.1 * tol_m, 0.1 * tol_rad):
                        break
            else:
                dt = float(targets.times_s[k] - targets.times_s[k - 1])
                ik.step(sample, dt_s=dt, iterations=iterations)
        except IKFailed as exc:
            raise IKFailed(k, float(targets.times_s[k]), exc.task, exc.error, tol_m) from exc
        qs.append(ik.configuration())
    q = np.array(qs)
    errors = tracking_errors(q, targets, ik.urdf_path)
    tols = np.array([tol_trunk if task == "trunk_orientation" else
                     tol_m if task == "com" or task.endswith("position") else tol_rad
                     for task in TASKS])  # fmt: skip
    table = np.column_stack([errors[task] for task in TASKS])  # (T, tasks)
    bad = table > tols
    if np.any(bad):
        k = int(np.argmax(bad.any(axis=1)))
        j = int(np.argmax(bad[k]))
        raise IKFailed(k, float(targets.times_s[k]), TASKS[j], float(table[k, j]), float(tols[j]))
    return q, errors


def to_joints(
    targets: GaitTargets,
    *,
    rate_hz: float | None = None,
    tolerance_m: float = 1e-3,
    tolerance_rad: float = 1e-2,
    trunk_tolerance_rad: float = 0.1,
    urdf_path: str | Path | None = None,
    iterations: int = 1,
    ik: WholeBodyIK | None = None,
    max_time_s: float | None = DEFAULT_IK_TIME_S,
) -> JointTrajectory:
    """NAO joint trajectory tracking ``targets`` (see :func:`build_ik` and :func:`solve_ik`).

    Args:
        targets: COM, sole poses, trunk orientation and contacts over time.
        rate_hz: Resample the targets at this rate first (Hz, at least :data:`MIN_RATE_HZ`);
            ``None`` keeps their samples.
        tolerance_m: Largest accepted COM / sole position error (m).
        tolerance_rad: Largest accepted sole orientation / hip coupling error (rad).
        trunk_tolerance_rad: Largest accepted trunk orientation error (rad).
        urdf_path: NAO URDF; default the packaged model.
        iterations: QP steps per tracked sample. Targets sampled more sparsely than
            :data:`MAX_QP_STEP_S` (e.g. 50 Hz) are tracked at a multiple of their rate and
            returned at theirs.
        ik: A problem from :func:`build_ik` to reuse; ``urdf_path`` is then ignored. By
            default one problem per URDF is built once per process and reused: solving resets
            it at the first sample, so the result is the same bit for bit, and placo's robot
            is not rebuilt (each ``placo.RobotWrapper`` keeps about 1.5 MB of native memory
            that is never returned). Not thread-safe: give each thread its own ``build_ik()``.
        max_time_s: Wall-clock limit of the IK run (s), default
            :data:`~slipplan.limits.DEFAULT_IK_TIME_S`; ``None`` lifts it.

    Returns:
        A :class:`slipplan.motion.trajectory.JointTrajectory`: times (s), NAOqi joint names, angles
        (rad), the targets' contacts, and per-sample ``tracking_errors`` of every task in
        :data:`TASKS` (m or rad).

    Raises:
        ParameterError: Not GaitTargets, ``rate_hz`` below :data:`MIN_RATE_HZ`, targets
            sampled more sparsely than that, or more than
            :data:`~slipplan.limits.MAX_IK_SAMPLES` samples (checked before resampling).
        IKFailed: A target cannot be tracked within tolerance (sample, time, task, error), or
            the time limit ran out.
    """

    if not isinstance(targets, GaitTargets):
        raise ParameterError("targets", targets, "slipplan.GaitTargets")
    if rate_hz is not None:
        rate = check_scalar("rate_hz", rate_hz, MIN_RATE_HZ, None, unit="Hz")
        span = float(targets.times_s[-1] - targets.times_s[0])
        check_sample_count(int(np.floor(span * rate + 1e-6)) + 1)  # before resampling
        targets = targets.resample(rate)
    if len(targets) > 1:
        period = float(np.max(np.diff(targets.times_s)))
        if period > 1.0 / MIN_RATE_HZ + 1e-9:
            raise ParameterError(
                "targets sample period", f"{period:g} s", f"at most 1/{MIN_RATE_HZ:g} Hz"
            )
    ik = _shared_ik(str(urdf_path) if urdf_path is not None else None) if ik is None else ik
    tracked, every = _tracked_targets(targets)
    q, errors = solve_ik(
        ik,
        tracked,
        tolerance_m=tolerance_m,
        tolerance_rad=tolerance_rad,
        trunk_tolerance_rad=trunk_tolerance_rad,
        iterations=iterations,
        max_time_s=max_time_s,
    )
    if every > 1:
        q = q[::every][: len(targets)]
        errors = tracking_errors(q, targets, ik.urdf_path)
    names, columns = _naoqi_columns(ik.urdf_path)
    return JointTrajectory(
        times_s=np.array(targets.times_s),
        joint_names=names,
        positions_rad=q[:, columns],
        contacts=np.array(targets.contacts),
        tracking_errors=errors,
    )


#: Task name of an IKFailed raised by the time limit.
_TIME_TASK = "wall time (max_time_s)"


def check_sample_count(count: int) -> None:
    """Refuse an IK run of more than :data:`~slipplan.limits.MAX_IK_SAMPLES` samples.

    Raises:
        ParameterError: Naming the count and the limit.
    """
    if count > MAX_IK_SAMPLES:
        raise ParameterError(
            "targets",
            f"{count} samples",
            f"at most {MAX_IK_SAMPLES} IK samples (slipplan.limits.MAX_IK_SAMPLES)",
            hint="a lower rate_hz or a shorter walk",
        )


def _tracked_targets(targets: GaitTargets) -> tuple[GaitTargets, int]:
    """The targets the IK tracks and which of their samples are ``targets``' (every m-th).

    Uniformly sampled targets sparser than :data:`MAX_QP_STEP_S` are interpolated at ``m``
    times their rate; other targets are tracked as they are.
    """
    if len(targets) < 2:
        return targets, 1
    period = np.diff(targets.times_s)
    every = math.ceil(float(period.max()) / MAX_QP_STEP_S - 1e-9)
    if every <= 1 or not np.allclose(period, period[0], rtol=1e-9, atol=1e-12):
        return targets, 1
    fine = targets.resample(every / float(period[0]))
    if len(fine) < every * (len(targets) - 1) + 1 or not np.allclose(
        fine.times_s[::every][: len(targets)], targets.times_s, rtol=0, atol=1e-9
    ):
        return targets, 1
    return fine, every


@functools.lru_cache(maxsize=4)
def _shared_ik(urdf_path: str | None) -> WholeBodyIK:
    """The process-wide IK problem with the default weights for one URDF (see to_joints)."""
    return build_ik(urdf_path)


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

    nao = _nao(str(urdf_path))
    model, data = nao.model, nao.data
    frames = {side: nao.frame_id(frame) for side, frame in _FRAMES.items()}
    count = len(targets)
    com = np.empty((count, 3))
    rot = {side: np.empty((count, 3, 3)) for side in _FRAMES}
    pos = {side: np.empty((count, 3)) for side in _FRAMES}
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
def _nao(urdf_path: str) -> Any:
    """The pinocchio model of ``urdf_path`` (cached: loading parses the URDF)."""
    from slipplan.robots import load_nao

    return load_nao(urdf_path)


def _naoqi_columns(urdf_path: Path) -> tuple[tuple[str, ...], list[int]]:
    """NAOqi joint names present in the model, in NAOqi order, and their q columns."""
    from slipplan.robots.nao.params import NAOQI_JOINT_NAMES

    nao = _nao(str(urdf_path))
    names = tuple(n for n in NAOQI_JOINT_NAMES if n in nao.joint_names)
    return names, [nao.q_index(n) for n in names]
