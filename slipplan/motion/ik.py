"""Whole-body inverse kinematics of NAO: gait targets -> joint trajectory.

:func:`solve_ik` runs a built problem (:func:`slipplan.motion.ik_problem.build_ik`, placo)
over a whole :class:`~slipplan.motion.targets.GaitTargets`, sample by sample;
:func:`to_joints` builds (once per process) and runs it, and returns the NAOqi joint
trajectory.

The first sample is reached from the rest posture by iterating without velocity limits. After
solving, every task's error is measured by independent forward kinematics with pinocchio
(:func:`slipplan.motion.ik_errors.tracking_errors`); any error above tolerance raises
:class:`~slipplan.errors.IKFailed` naming the first failing sample, its time, the task and the
error.
"""

from __future__ import annotations

import functools
import math
import time
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from slipplan._validate import check_scalar
from slipplan.errors import IKFailed, ParameterError
from slipplan.limits import DEFAULT_IK_TIME_S, MAX_IK_SAMPLES
from slipplan.motion.ik_errors import TASKS, naoqi_columns, tracking_errors
from slipplan.motion.ik_problem import IKSample, WholeBodyIK, build_ik
from slipplan.motion.targets import GaitTargets
from slipplan.motion.trajectory import JointTrajectory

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
        ik: From :func:`~slipplan.motion.ik_problem.build_ik`.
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
                    if ik.converged(sample, 0.1 * tol_m, 0.1 * tol_rad):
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
    """NAO joint trajectory tracking ``targets`` (see :func:`solve_ik`).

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
        ik: A problem from :func:`~slipplan.motion.ik_problem.build_ik` to reuse;
            ``urdf_path`` is then ignored. By default one problem per URDF is built once per
            process and reused: solving resets it at the first sample, so the result is the
            same bit for bit, and placo's robot is not rebuilt (each ``placo.RobotWrapper``
            keeps about 1.5 MB of native memory that is never returned). Not thread-safe: give
            each thread its own ``build_ik()``.
        max_time_s: Wall-clock limit of the IK run (s), default
            :data:`~slipplan.limits.DEFAULT_IK_TIME_S`; ``None`` lifts it.

    Returns:
        A :class:`slipplan.motion.trajectory.JointTrajectory`: times (s), NAOqi joint names, angles
        (rad), the targets' contacts, and per-sample ``tracking_errors`` of every task in
        :data:`~slipplan.motion.ik_errors.TASKS` (m or rad).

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
    names, columns = naoqi_columns(ik.urdf_path)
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
