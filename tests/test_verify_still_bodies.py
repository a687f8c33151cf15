"""Joints held still over a whole trajectory (NAO's arms and head under slipplan's IK): the
batched kinematics places them once and the centroidal wrench sums the bodies still relative
to the torso as one rigid body. The answers must be those of every body moving: pinocchio's
centroidal momentum, and the verification of the same walk with the still joints nudged."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from postures import nao

from slipplan.errors import ParameterError
from slipplan.motion.ik import to_joints
from slipplan.motion.trajectory import JointTrajectory
from slipplan.motion.walks import walk_targets
from slipplan.robots.nao.posture import stance_posture
from slipplan.verification.centroidal import centroidal_wrench, placed_wrench
from slipplan.verification.kinematics import batched_kinematics, configurations
from slipplan.verification.verify import verify

G = 9.80665
#: Joints the tests hold still (the upper body; the IK does the same).
_UPPER = (
    "Head",
    "LShoulder",
    "RShoulder",
    "LElbow",
    "RElbow",
    "LWrist",
    "RWrist",
    "LHand",
    "RHand",
)


def _still_tangent_motion(seed: int):
    """q(t) = q0 (+) (v t), upper-body joint rates zero (exact for pinocchio's momentum)."""
    model = nao().model
    rng = np.random.default_rng(seed)
    v = np.concatenate([rng.normal(0.0, 0.2, 6), rng.normal(0.0, 0.6, model.nv - 6)])
    for j in range(2, model.njoints):
        if model.names[j].startswith(_UPPER):
            v[model.joints[j].idx_v] = 0.0
    posture = stance_posture(np.array([0, 0.05, 0.0]), np.array([0, -0.05, 0.0]),
                             np.array([0.01, 0.0, 0.25]), nao=nao())  # fmt: skip
    t = np.arange(41) * 0.005
    return t, np.array([pin.integrate(model, posture.q, v * tk) for tk in t]), v


@pytest.mark.parametrize("seed", [3, 4])
def test_still_upper_body_momentum_matches_pinocchio(seed: int) -> None:
    robot = nao()
    model, data = robot.model, robot.data
    t, qs, v = _still_tangent_motion(seed)
    _, _, bodies = batched_kinematics(robot).with_bodies(qs)
    assert 10 <= int(np.sum(bodies.still)) < bodies.still.size  # the rigid-sum path is used
    poses = []
    for q in qs:
        pin.forwardKinematics(model, data, q)
        poses.append(data.oMi[1].homogeneous.copy())
    cw = centroidal_wrench(t, np.array(poses), qs, robot)
    for k in range(2, t.size - 2):
        pin.computeCentroidalMomentumTimeVariation(model, data, qs[k], v, np.zeros(model.nv))
        np.testing.assert_allclose(cw.angular_momentum[k], data.hg.angular, atol=2e-5)
        np.testing.assert_allclose(cw.moment_nm[k], data.dhg.angular, atol=2e-3)
        weight = np.array([0.0, 0.0, robot.mass_kg * G])
        np.testing.assert_allclose(cw.force_n[k], data.dhg.linear + weight, atol=2e-3)
        np.testing.assert_allclose(cw.com_m[k], data.com[0], atol=1e-12)


@pytest.fixture(scope="module")
def walk() -> JointTrajectory:
    return to_joints(walk_targets(4, step_length_m=0.04, com_height_m=0.25))


def _nudged(trajectory: JointTrajectory) -> JointTrajectory:
    """The same walk with every still joint moved by 1e-13 rad at its last sample: no joint
    is still any more, so every body goes through the moving-body path."""
    positions = trajectory.positions_rad.copy()
    positions[-1] += 1e-13
    return dataclasses.replace(trajectory, positions_rad=positions)


def test_the_ik_walk_holds_its_upper_body_still(walk: JointTrajectory) -> None:
    robot = nao()
    _, _, bodies = batched_kinematics(robot).with_bodies(configurations(walk, robot))
    _, _, moved = batched_kinematics(robot).with_bodies(configurations(_nudged(walk), robot))
    assert int(np.sum(bodies.still)) >= 10 and not np.any(moved.still[1:])
    assert all(c.shape[1] == 1 for c, s in zip(bodies.centre_m, bodies.still, strict=True) if s)


def test_rigid_sums_give_the_moving_bodies_wrench(walk: JointTrajectory) -> None:
    robot = nao()
    kw = dict(contacts=None, terrain=None, anchor_xy_m=(0.0, 0.0), anchor_yaw_rad=0.0,
              gap_tol_m=1e-3, velocity_tol_mps=5e-3)  # fmt: skip
    kin, still = placed_wrench(walk, robot, **kw)
    kin_moved, moving = placed_wrench(_nudged(walk), robot, **kw)
    inner = slice(0, -4)  # the nudge's own (physical) effect reaches 3 samples back
    np.testing.assert_allclose(kin.com_m, kin_moved.com_m, rtol=0.0, atol=1e-12)
    for name, atol in (("force_n", 1e-9), ("moment_nm", 1e-12), ("angular_momentum", 1e-14)):
        x, y = getattr(still, name)[inner], getattr(moving, name)[inner]
        np.testing.assert_allclose(x, y, rtol=0.0, atol=atol, err_msg=name)


@pytest.mark.parametrize("mu", [0.5, 0.08])
def test_the_verification_is_that_of_every_body_moving(walk: JointTrajectory, mu: float) -> None:
    robot = nao()
    a, b = verify(walk, mu, nao=robot), verify(_nudged(walk), mu, nao=robot)
    assert a.verdict == b.verdict
    np.testing.assert_array_equal(a.state, b.state)
    exact = a.exact & b.exact
    for name in ("utilisation", "yaw_utilisation", "cop_margin_m", "angle_margin_rad"):
        x, y = getattr(a, name)[exact], getattr(b, name)[exact]
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9, equal_nan=True, err_msg=name)


def test_a_yaw_need_beyond_both_soles_is_shared_by_a_couple(walk: JointTrajectory) -> None:
    """Double support whose yaw need exceeds both soles' torsion (joint noise at mu 0.2):
    the couple branch balances the wrench (it used to raise a broadcasting ValueError)."""
    noise = np.random.default_rng(1).normal(0.0, 2e-3, walk.positions_rad.shape)
    noisy = dataclasses.replace(walk, positions_rad=walk.positions_rad + noise)
    report = verify(noisy, 0.2, nao=nao())
    couple = ~report.exact & report.contacts[:, 0] & report.contacts[:, 1]
    assert np.any(couple)
    weight = report.mass_kg * G
    assert np.all(report.residual_n[couple] < 1e-9 * weight)


def test_the_first_joint_outside_its_limits_is_named_with_its_first_sample(
    walk: JointTrajectory,
) -> None:
    positions = walk.positions_rad.copy()
    names = walk.joint_names
    knee, ankle = names.index("LKneePitch"), names.index("RAnklePitch")
    first, second = sorted((knee, ankle))
    positions[7, second] = 9.0
    positions[5, first], positions[3, first] = 9.0, -9.0
    with pytest.raises(ParameterError) as info:
        verify(dataclasses.replace(walk, positions_rad=positions), 0.5, nao=nao())
    assert f"joint {names[first]}" in str(info.value)
    assert f"t = {walk.times_s[3]:.3f} s" in str(info.value)
    opened = walk.positions_rad.copy()
    opened[:, names.index("LHand")] = 5.0  # an opening fraction: not checked
    assert verify(dataclasses.replace(walk, positions_rad=opened), 0.5, nao=nao()).verdict
