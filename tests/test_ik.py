"""Whole-body IK: the joints reproduce the targets (checked by pinocchio FK, independently of
placo), respect the joint limits, the velocity limits and the hip coupling, survive a CSV round
trip, and unreachable targets raise IKFailed naming the sample."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from slipplan.errors import IKFailed
from slipplan.motion.ik import TASKS, to_joints
from slipplan.motion.targets import GaitTargets, targets_from_footholds
from slipplan.motion.trajectory import JointTrajectory
from slipplan.motion.walks import standing_targets, walk_targets
from slipplan.robots import nao_urdf_path
from slipplan.robots.nao.params import NAOQI_JOINT_NAMES
from slipplan.terrain import Plane

TOL_M, TOL_RAD, TRUNK_TOL_RAD = 1e-3, 1e-2, 0.1


@pytest.fixture(scope="module")
def model():
    return pin.buildModelFromUrdf(str(nao_urdf_path()), pin.JointModelFreeFlyer())


@pytest.fixture(scope="module")
def walk():
    targets = walk_targets(3, step_length_m=0.04, com_height_m=0.25, rate_hz=100.0)
    return targets, to_joints(targets, tolerance_m=TOL_M, tolerance_rad=TOL_RAD)


def _relative_fk(model, names, positions):
    """Per sample: base->(l_sole, r_sole, torso) poses and base COM, base at the identity."""
    data = model.createData()
    ids = {f: model.getFrameId(f) for f in ("l_sole", "r_sole", "torso")}
    out = []
    for row in positions:
        q = pin.neutral(model)
        for name, value in zip(names, row, strict=True):
            q[model.joints[model.getJointId(name)].idx_q] = value
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        com = pin.centerOfMass(model, data, q).copy()
        out.append(({f: data.oMf[i].homogeneous.copy() for f, i in ids.items()}, com))
    return out


def _angle(a, b):
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)))


def _check_fk_reproduces(model, targets: GaitTargets, traj: JointTrajectory, slack=3.0):
    """Place the robot by a stance sole (joint angles carry no base pose) and compare the other
    sole, the COM and the trunk orientation with the targets."""
    fk = _relative_fk(model, traj.joint_names, traj.positions_rad)
    worst = {"sole": 0.0, "sole_rot": 0.0, "com": 0.0, "trunk": 0.0}
    for k, (frames, com) in enumerate(fk):
        anchor, other = ("l_sole", "r_sole") if targets.contacts[k, 0] else ("r_sole", "l_sole")
        goal = {"l_sole": targets.left_sole[k], "r_sole": targets.right_sole[k]}
        world_base = goal[anchor] @ np.linalg.inv(frames[anchor])
        placed = world_base @ frames[other]
        worst["sole"] = max(worst["sole"], np.linalg.norm(placed[:3, 3] - goal[other][:3, 3]))
        worst["sole_rot"] = max(worst["sole_rot"], _angle(placed[:3, :3], goal[other][:3, :3]))
        com_w = world_base[:3, :3] @ com + world_base[:3, 3]
        worst["com"] = max(worst["com"], np.linalg.norm(com_w - targets.com_m[k]))
        trunk = world_base @ frames["torso"]
        worst["trunk"] = max(worst["trunk"], _angle(trunk[:3, :3], targets.trunk_rotation()[k]))
    assert worst["sole"] < slack * TOL_M, worst
    assert worst["com"] < slack * TOL_M, worst
    assert worst["sole_rot"] < TOL_RAD and worst["trunk"] < TRUNK_TOL_RAD, worst
    return worst


def test_walk_joints_reproduce_targets_by_independent_fk(model, walk):
    targets, traj = walk
    assert traj.joint_names == NAOQI_JOINT_NAMES
    np.testing.assert_allclose(traj.times_s, targets.times_s)
    np.testing.assert_array_equal(traj.contacts, targets.contacts)
    assert set(traj.tracking_errors) == set(TASKS)
    for task, errors in traj.tracking_errors.items():
        tol = TOL_RAD if task.endswith(("orientation", "coupling", "limits")) else TOL_M
        tol = TRUNK_TOL_RAD if task == "trunk_orientation" else tol
        assert errors.max() <= tol, task
    _check_fk_reproduces(model, targets, traj)


def test_csv_round_tripped_joints_still_reproduce_targets(model, walk, tmp_path):
    targets, traj = walk
    back = JointTrajectory.from_csv(traj.to_csv(tmp_path / "joints.csv"))
    np.testing.assert_array_equal(back.positions_rad, traj.positions_rad)
    _check_fk_reproduces(model, targets, back)


def test_joint_limits_velocity_limits_and_hip_coupling_hold_at_every_sample(model, walk):
    _, traj = walk
    idx = [model.joints[model.getJointId(n)].idx_q for n in traj.joint_names]
    idx_v = [model.joints[model.getJointId(n)].idx_v for n in traj.joint_names]
    lower, upper = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
    assert np.all(traj.positions_rad >= lower - 1e-9)
    assert np.all(traj.positions_rad <= upper + 1e-9)
    speed = np.abs(np.diff(traj.positions_rad, axis=0)) / np.diff(traj.times_s)[:, None]
    assert np.all(speed <= model.velocityLimit[idx_v] * (1 + 1e-6))
    np.testing.assert_allclose(
        traj.position("LHipYawPitch"), traj.position("RHipYawPitch"), atol=1e-9
    )


def test_sloped_footholds_are_tracked_with_the_sole_on_the_surface(model):
    terrain = Plane(np.radians(3.0))

    class Span:
        def __init__(self, side, x, y, t0, t1):
            self.side, self.t_start_s, self.t_end_s = side, t0, t1
            self.position_m = (x, y, float(terrain.height(x, y)))
            self.normal = tuple(np.asarray(terrain.normal(x, y)).reshape(3))

    spans = [
        Span("left", 0.0, 0.05, 0.0, 0.3),
        Span("left", 0.04, 0.05, 0.7, 1.2),
        Span("right", 0.0, -0.05, 0.0, 1.2),
    ]
    z = lambda x: float(terrain.height(x, 0.0)) + 0.25  # noqa: E731
    times = np.array([0.0, 0.5, 1.2])
    com = np.array([[0.0, 0.0, z(0.0)], [0.0, -0.02, z(0.0)], [0.02, 0.0, z(0.02)]])
    targets = targets_from_footholds(times, com, spans, terrain=terrain, clearance_m=0.02)
    traj = to_joints(targets, tolerance_m=TOL_M, tolerance_rad=TOL_RAD)
    worst = _check_fk_reproduces(model, targets, traj)
    assert worst["sole_rot"] < TOL_RAD
    # The stance soles really are tilted with the slope (not flat).
    assert _angle(targets.left_sole[0, :3, :3], np.eye(3)) == pytest.approx(np.radians(3.0))


def test_resampling_rate(walk):
    targets, _ = walk
    traj = to_joints(targets.resample(50.0))
    assert np.allclose(np.diff(traj.times_s), 0.02)


def test_com_one_metre_high_raises_ikfailed_at_that_sample():
    targets = standing_targets(0.5, rate_hz=100.0, com_m=(0.0, 0.0, 0.25))
    com = np.array(targets.com_m)
    com[20:, 2] = 1.0
    bad = GaitTargets(
        targets.times_s,
        com,
        targets.left_sole,
        targets.right_sole,
        targets.trunk_rpy_rad,
        targets.contacts,
    )
    with pytest.raises(IKFailed) as info:
        to_joints(bad)
    assert info.value.sample == 20
    assert info.value.time_s == pytest.approx(0.2)
    assert info.value.task == "com"
    assert info.value.error > 0.5
    assert "sample 20" in str(info.value)
    # one unit per number: the COM error and its 1 mm tolerance in millimetres
    assert f"error {info.value.error * 1e3:.3g} mm exceeds tolerance 1 mm" in str(info.value)
    start_high = GaitTargets(
        targets.times_s,
        np.tile([0, 0, 1.0], (len(targets), 1)),
        targets.left_sole,
        targets.right_sole,
        targets.trunk_rpy_rad,
        targets.contacts,
    )
    with pytest.raises(IKFailed) as info:
        to_joints(start_high)
    assert info.value.sample == 0 and info.value.task.startswith("com")


def test_unreachable_foot_raises_ikfailed_naming_the_sole():
    targets = standing_targets(0.3, rate_hz=100.0, com_m=(0.0, 0.0, 0.25))
    left = np.array(targets.left_sole)
    left[10:, 0, 3] = 0.4  # 40 cm ahead: beyond the leg's reach
    bad = GaitTargets(
        targets.times_s,
        targets.com_m,
        left,
        targets.right_sole,
        targets.trunk_rpy_rad,
        targets.contacts,
    )
    with pytest.raises(IKFailed) as info:
        to_joints(bad)
    assert info.value.sample == 10
    assert info.value.task.startswith("left_sole")


def _yawed_stance(left_yaw, right_yaw):
    t = standing_targets(0.2, rate_hz=100.0, com_m=(0.0, 0.0, 0.25))
    soles = []
    for poses, yaw in ((t.left_sole, left_yaw), (t.right_sole, right_yaw)):
        out = np.array(poses)
        c, s = np.cos(yaw), np.sin(yaw)
        out[:, :3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
        soles.append(out)
    return GaitTargets(t.times_s, t.com_m, soles[0], soles[1], t.trunk_rpy_rad, t.contacts)


def test_coupled_hip_yaw_pitch_turns_the_feet_out_symmetrically(model):
    # Toes out by 0.15 rad each: only the (coupled) hip yaw-pitch joints can yaw the feet.
    targets = _yawed_stance(0.15, -0.15)
    traj = to_joints(targets)
    left, right = traj.position("LHipYawPitch"), traj.position("RHipYawPitch")
    np.testing.assert_allclose(left, right, atol=1e-9)
    assert np.all(np.abs(left) > 0.1)
    _check_fk_reproduces(model, targets, traj)


def test_both_feet_yawed_the_same_way_cannot_keep_the_trunk_straight():
    # Mirror-image hip joints driven by one motor yaw the feet in opposite directions: turning
    # both feet left needs the trunk to turn with them, so a straight trunk target fails.
    with pytest.raises(IKFailed) as info:
        to_joints(_yawed_stance(0.15, 0.15))
    assert info.value.task == "trunk_orientation" and info.value.sample == 0
    assert info.value.error == pytest.approx(0.15, abs=0.03)


def test_to_joints_reuses_one_ik_per_process_with_identical_results() -> None:
    # The shared problem is reset at every call: reusing it changes nothing, bit for bit,
    # compared with a freshly built one.
    from slipplan.motion.ik import _shared_ik, to_joints
    from slipplan.motion.ik_problem import build_ik
    from slipplan.motion.walks import walk_targets

    targets = walk_targets()
    first = to_joints(targets)
    again = to_joints(targets)
    fresh = to_joints(targets, ik=build_ik())
    assert _shared_ik(None) is _shared_ik(None)
    np.testing.assert_array_equal(first.positions_rad, again.positions_rad)
    np.testing.assert_array_equal(first.positions_rad, fresh.positions_rad)
