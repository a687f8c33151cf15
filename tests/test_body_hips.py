"""Where NAO's whole body puts its hips (slipplan.motion.body_hips), against pinocchio.

The reference is independent of the module's fixed point: random leg postures (closed-form
angles for random ankle offsets, arms at the IK's rest posture) placed with a random torso
pose, their whole-body COM and soles by pinocchio's forward kinematics; the module, given only
that COM, those soles and the trunk rotation, must find pinocchio's hip-pitch axis points.
"""

from __future__ import annotations

import numpy as np
import pytest

from slipplan.errors import ParameterError
from slipplan.motion.body_hips import body_hips_m, hip_gains
from slipplan.motion.swing import rpy_to_matrix
from slipplan.motion.swing_timing import LegReach


def _postures(seed: int, count: int):
    """COM (n, 3), soles (n, 4, 4) x 2, trunk rotations (n, 3, 3) and hip-pitch points
    (2, n, 3) of ``count`` random whole-body postures, by pinocchio."""
    import pinocchio as pin

    from slipplan.motion.leg_reach import leg_angles_rad
    from slipplan.robots import load_nao
    from slipplan.robots.nao.posture import REST_POSTURE_RAD

    nao = load_nao()
    model, data = nao.model, nao.data
    rng = np.random.default_rng(seed)
    com, left, right, rots, hips = [], [], [], [], [[], []]
    for _ in range(count):
        angles = dict(REST_POSTURE_RAD)
        for side, y in (("left", 1.0), ("right", -1.0)):
            rel = (rng.uniform(-0.06, 0.06), y * rng.uniform(-0.01, 0.05), -rng.uniform(0.12, 0.17))
            angles.update({k: float(v) for k, v in leg_angles_rad(side, rel).items()})
        rpy = (rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-np.pi, np.pi))
        rot = rpy_to_matrix(np.array(rpy))
        quat = pin.Quaternion(rot).coeffs()
        q = nao.configuration(angles, rng.uniform(-1.0, 1.0, 3), quat)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        com.append(pin.centerOfMass(model, data, q).copy())
        left.append(data.oMf[nao.frame_id("l_sole")].homogeneous.copy())
        right.append(data.oMf[nao.frame_id("r_sole")].homogeneous.copy())
        rots.append(rot)
        for s, p in enumerate("LR"):
            hips[s].append(data.oMi[model.getJointId(f"{p}HipPitch")].translation.copy())
    return (np.array(com), np.array(left), np.array(right), np.array(rots), np.array(hips))


def test_body_hips_are_pinocchios_hips_for_the_postures_that_give_the_com():
    com, left, right, rots, hips = _postures(seed=7, count=40)
    found = body_hips_m(com, left, right, rots)
    np.testing.assert_allclose(found, hips, atol=1e-6)
    # The constant offset of the planner misses them by up to centimetres in these postures.
    from slipplan.model.robot import RobotParams

    offsets = np.einsum("tij,sj->sti", rots, RobotParams.nao().hip_offsets())
    assert np.abs(com[None] + offsets - hips).max() > 0.01


def test_hip_gains_predict_the_hips_of_a_moved_ankle_to_second_order():
    """``hip + gain @ d`` is the body's hip after the ankle moves by ``d`` (checked against a
    fresh solve), with an error that shrinks like |d|^2; the gain of a leg is negative, about
    the leg's share of the mass, and both hips share it (they move with the torso)."""
    com, left, right, rots, _ = _postures(seed=11, count=12)
    hips, gains = hip_gains(com, left, right, rots)
    np.testing.assert_allclose(hips, body_hips_m(com, left, right, rots), atol=1e-9)
    diagonal = np.diagonal(gains, axis1=2, axis2=3)
    assert np.all(diagonal < -0.05) and np.all(diagonal > -0.35)
    direction = np.random.default_rng(5).normal(size=(12, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    errors = []
    for size in (0.02, 0.01):
        move = size * direction
        moved = left.copy()
        moved[:, :3, 3] += move
        truth = body_hips_m(com, moved, right, rots)
        predicted = hips + np.einsum("tij,tj->ti", gains[0], move)
        np.testing.assert_allclose(truth[1] - truth[0], hips[1] - hips[0], atol=1e-12)
        errors.append(np.abs(truth - predicted).max())
        assert errors[-1] < 0.02 * size
    assert errors[1] < 0.35 * errors[0]


def test_hip_gains_only_where_wanted():
    com, left, right, rots, _ = _postures(seed=2, count=6)
    wanted = np.array([[True, False, True, False, False, True], [False] * 5 + [True]])
    _, full = hip_gains(com, left, right, rots)
    _, some = hip_gains(com, left, right, rots, wanted)
    np.testing.assert_allclose(some[wanted], full[wanted], atol=1e-4)
    assert np.all(some[~wanted] == 0.0)


def test_leg_reach_moves_the_hip_by_its_gain():
    """With a hip gain, a candidate ankle's hip is ``hips_m + gain @ (ankle - ankles_m)``:
    a half-gain hip that follows a foot moved 40 mm forward leaves the leg 20 mm longer."""
    times = np.arange(3) * 0.01
    hips = np.tile((0.0, 0.05, 0.2), (3, 1))
    ankles = np.tile((0.0, 0.05, 0.045 + 0.02), (3, 1))
    gain = np.tile(-0.5 * np.eye(3), (3, 1, 1))
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, 1, 3], poses[:, 2, 3] = 0.05, 0.02
    rows = np.arange(3)
    plain = LegReach(hips, 0.01, 0.2, 0.045)
    moving = LegReach(hips, 0.01, 0.2, 0.045, None, times, gain, ankles)
    np.testing.assert_allclose(moving.margins_m(poses, rows), plain.margins_m(poses, rows))
    poses[:, 0, 3] = 0.04
    length_plain = 0.2 - plain.margins_m(poses, rows)
    length_moving = 0.2 - moving.margins_m(poses, rows)
    np.testing.assert_allclose(length_plain, np.hypot(0.04, 0.135))
    np.testing.assert_allclose(length_moving, np.hypot(0.06, 0.135))


def test_bad_shapes_are_reported_by_name():
    com, left, right, rots, _ = _postures(seed=1, count=3)
    with pytest.raises(ParameterError, match="com_m"):
        body_hips_m(com[:, :2], left, right, rots)
    with pytest.raises(ParameterError, match="right_sole"):
        body_hips_m(com, left, right[:2], rots)
    with pytest.raises(ParameterError, match="trunk_rotation"):
        body_hips_m(com, left, right, rots[:, :2])
    with pytest.raises(ParameterError, match="max_passes"):
        body_hips_m(com, left, right, rots, max_passes=0)
    with pytest.raises(ParameterError, match="wanted"):
        hip_gains(com, left, right, rots, np.ones((2, 4), dtype=bool))
