"""The stance ankle's effort limit in verify (slipplan.verification.effort)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from postures import nao, standing

from slipplan.errors import ParameterError
from slipplan.verification.compliance import LEG_JOINTS
from slipplan.verification.effort import (
    ankle_geometry,
    ankle_tilt,
    ankle_torques,
    effort_utilisation,
    leg_efforts,
    leg_torques,
    may_exceed,
)
from slipplan.verification.kinematics import configurations
from slipplan.verification.verify import verify

G = 9.80665


def _single_support(com_x_m: float, n: int = 5):  # type: ignore[no-untyped-def]
    """NAO at rest on its left sole (the right one placed but not in contact), the COM
    ``com_x_m`` ahead of the sole point and over it sideways."""
    contacts = np.tile([True, False], (n, 1))
    return standing(
        (0.0, 0.05, 0.0), (0.0, -0.05, 0.0), (com_x_m, 0.045, 0.25), n=n, contacts=contacts
    )


def test_leg_efforts_are_the_urdf_limits() -> None:
    model = nao()
    effort = leg_efforts(model)
    for s, prefix in enumerate("LR"):
        for j, name in enumerate(LEG_JOINTS):
            jid = model.model.getJointId(prefix + name)
            assert effort[s, j] == model.model.effortLimit[model.model.joints[jid].idx_v]
    assert np.all(effort > 1.0) and np.all(effort < 10.0)  # NAO: 3.0-3.3 N m


@settings(max_examples=15, deadline=None)
@given(
    st.floats(-30.0, 30.0), st.floats(-30.0, 30.0), st.floats(5.0, 60.0),
    st.floats(-0.06, 0.1), st.floats(-0.04, 0.04), st.floats(-0.5, 0.5),
)  # fmt: skip
def test_leg_torques_are_the_moments_about_each_joint_axis(
    fx: float, fy: float, fz: float, cx: float, cy: float, yaw: float
) -> None:
    # independent reference: a revolute joint holds the wrench's moment about its own axis
    model = nao()
    trajectory = standing((0.0, 0.05, 0.0), (0.0, -0.05, 0.0), (0.01, 0.0, 0.27), n=1)
    q = configurations(trajectory, model)[0]
    torso = np.eye(4)
    torso[:3, 3] = (0.02, -0.01, 0.3)  # any torso pose: the torques do not depend on it
    rot = pin.rpy.rpyToMatrix(0.05, -0.1, 0.3)
    torso[:3, :3] = rot
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    sole = data.oMf[model.frame_id("l_sole")]
    cop_local = sole.translation + sole.rotation @ np.array([cx, cy, 0.0])
    normal_local = sole.rotation[:, 2]
    force_local = np.array([fx, fy, fz])
    force = np.zeros((1, 2, 3))
    cop = np.zeros((1, 2, 3))
    normal = np.zeros((1, 2, 3))
    force[0, 0] = rot @ force_local
    cop[0, 0] = rot @ cop_local + torso[:3, 3]
    normal[0, 0] = rot @ normal_local
    yaw_nm = np.array([[yaw, 0.0]])
    tau, axes = leg_torques(
        model, q[None], torso[None], np.array([[True, False]]), force, cop, yaw_nm, normal
    )
    assert np.all(np.isnan(tau[0, 1]))
    for j, name in enumerate(LEG_JOINTS):
        jid = model.model.getJointId("L" + name)
        joint = data.oMi[jid]
        # the axis by a finite turn of that joint alone (the sole turns about it)
        turned = q.copy()
        turned[model.model.joints[jid].idx_q] += 1e-6
        moved = model.model.createData()
        pin.framesForwardKinematics(model.model, moved, turned)
        turn = moved.oMf[model.frame_id("l_sole")].rotation @ sole.rotation.T
        axis = pin.log3(turn) / 1e-6
        moment = np.cross(cop_local - joint.translation, force_local) + normal_local * yaw
        assert tau[0, 0, j] == pytest.approx(axis @ moment, abs=1e-9)
    np.testing.assert_allclose(np.linalg.norm(axes[0, 0], axis=-1), 1.0, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_cheap_bound_misses_no_sample_over_the_limit(seed: int) -> None:
    model = nao()
    geometry = ankle_geometry(model)
    rng = np.random.default_rng(seed)
    n = 400
    pose = np.tile(np.eye(4), (n, 2, 1, 1))
    for s in (0, 1):
        for k in range(n):
            pose[k, s, :3, :3] = pin.rpy.rpyToMatrix(*rng.uniform(-0.3, 0.3, 3))
    pose[..., :3, 3] = rng.uniform(-0.2, 0.2, (n, 2, 3))
    force = rng.normal(size=(n, 2, 3)) * rng.uniform(1.0, 60.0, (n, 2, 1))
    cop = pose[..., :3, 3] + rng.uniform(-0.1, 0.1, (n, 2, 3))
    yaw = rng.normal(size=(n, 2))
    roll = rng.uniform(-0.4, 0.4, (n, 2))
    tau, _ = ankle_torques(geometry, pose, roll, force, cop, yaw, pose[..., :3, 2])
    over = np.any(np.abs(tau) > geometry.effort_nm[None], axis=-1)
    flagged = may_exceed(geometry, pose, force, cop, yaw)
    assert over.any() and not flagged.all()  # both kinds occur in the draw
    assert not np.any(over & ~flagged)


def test_ankle_tilt_closed_form() -> None:
    effort = np.full((2, 2), 3.0)
    normal = np.tile([0.0, 0.0, 1.0], (3, 2, 1))
    axes = np.tile(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]), (3, 2, 1, 1))
    tau = np.zeros((3, 2, 2))
    tau[0, 0, 0] = 4.5  # pitch 1.5 N m beyond its limit
    tau[1, 0, 0] = -2.9  # within it
    tau[2, 1, 1] = -3.6  # roll 0.6 N m beyond, the other sign
    height = np.full((3, 2), 0.25)
    tilt = ankle_tilt(tau, axes, effort, normal, height)
    # dF = (n x dM) / z: a pitch moment (about +y) tilts the force along -x
    np.testing.assert_allclose(tilt[0, 0], [-1.5 / 0.25, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(tilt[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(tilt[2, 1], [0.0, -0.6 / 0.25, 0.0], atol=1e-12)
    np.testing.assert_allclose(tilt[0, 1], 0.0, atol=1e-12)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-0.03, 0.03), st.floats(0.22, 0.27))
def test_ankle_torques_from_the_sole_poses_match_the_legs_jacobians(
    seed: int, com_y: float, com_z: float
) -> None:
    # the fast path (sole pose and roll angle only) against J^T W over the whole leg
    model = nao()
    rng = np.random.default_rng(seed)
    trajectory = standing((0.0, 0.05, 0.0), (0.02, -0.05, 0.0), (0.01, com_y, com_z), n=1)
    q = configurations(trajectory, model)[0]
    torso = np.eye(4)
    torso[:3, :3] = pin.rpy.rpyToMatrix(*rng.uniform(-0.2, 0.2, 3))
    torso[:3, 3] = rng.uniform(-0.1, 0.1, 3)
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    sole_pose = np.empty((1, 2, 4, 4))
    for s, frame in enumerate(("l_sole", "r_sole")):
        sole_pose[0, s] = torso @ data.oMf[model.frame_id(frame)].homogeneous
    force = rng.normal(size=(1, 2, 3)) * 10.0
    cop = sole_pose[:, :, :3, 3] + rng.uniform(-0.05, 0.05, (1, 2, 3))
    normal = sole_pose[:, :, :3, 2]
    yaw = rng.normal(size=(1, 2))
    contacts = np.array([[True, True]])
    full, _ = leg_torques(model, q[None], torso[None], contacts, force, cop, yaw, normal)
    index = {n: j for j, n in enumerate(trajectory.joint_names)}
    roll = trajectory.positions_rad[:, [index["LAnkleRoll"], index["RAnkleRoll"]]]
    tau, axes = ankle_torques(ankle_geometry(model), sole_pose, roll, force, cop, yaw, normal)
    np.testing.assert_allclose(tau, full[..., 4:6], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(axes, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(ankle_geometry(model).effort_nm, leg_efforts(model)[:, 4:6])


def test_effort_utilisation_only_in_single_support_with_a_deficit() -> None:
    normal = np.tile([0.0, 0.0, 1.0], (3, 2, 1))
    force = np.tile([3.0, 4.0, 50.0], (3, 2, 1))  # |F_t| 5 N on 50 N
    tilt = np.zeros((3, 2, 3))
    tilt[0, 0] = (0.0, 2.0, 0.0)
    tilt[1, 0] = (0.0, 2.0, 0.0)
    contacts = np.array([[True, False], [True, True], [True, False]])
    mu = np.full((3, 2), 0.2)
    out = effort_utilisation(tilt, force, normal, mu, contacts)
    assert out[0, 0] == pytest.approx((5.0 + 2.0) / (0.2 * 50.0))
    assert np.isnan(out[1]).all()  # double support: the other sole can take the deficit
    assert np.isnan(out[2]).all()  # no deficit
    assert np.isnan(out[0, 1])


def test_a_lean_beyond_the_ankles_limit_slips_where_the_default_verifies() -> None:
    # at rest on one sole, the CoP under the COM: the ankle holds m g (x_COM - x_ankle)
    model = nao()
    trajectory = _single_support(0.075)
    plain = verify(trajectory, 0.03, nao=model, effort_limits=False)
    limited = verify(trajectory, 0.03, nao=model)  # the default under the wrench model
    explicit = verify(trajectory, 0.03, nao=model, effort_limits=True)
    np.testing.assert_array_equal(explicit.utilisation, limited.utilisation)
    assert plain.verdict == "verified"
    assert plain.max_utilisation < 1e-6  # no tangential force at rest
    mass = plain.mass_kg
    q = configurations(trajectory, model)[0]
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    # the ankle's pitch axis in the sole's frame (which lies flat in the world), by a finite
    # turn of that joint alone; the leg leans sideways, so the axis is not horizontal
    sole = data.oMf[model.frame_id("l_sole")]
    jid = model.model.getJointId("LAnklePitch")
    turned = q.copy()
    turned[model.model.joints[jid].idx_q] += 1e-6
    moved = model.model.createData()
    pin.framesForwardKinematics(model.model, moved, turned)
    axis = (
        sole.rotation.T
        @ pin.log3(moved.oMf[model.frame_id("l_sole")].rotation @ sole.rotation.T)
        / 1e-6
    )
    ankle = sole.rotation.T @ (data.oMi[jid].translation - sole.translation)
    ankle_world = ankle + plain.sole_position_m[0, 0]
    weight = mass * G
    # a vertical weight at the CoP under the COM: moment about the ankle, along the axis
    moment = np.cross(plain.cop_m[0, 0] - ankle_world, [0.0, 0.0, weight])
    held = abs(axis @ moment)
    limit = leg_efforts(model)[0, 4]
    assert held > limit  # the posture needs more than NAO's ankle gives
    height = plain.com_m[0, 2] - plain.cop_m[0, 0, 2]
    tilt = np.hypot(axis[0], axis[1]) * (held - limit) / height  # |n x dM_t| / z
    assert limited.utilisation[0, 0] == pytest.approx(tilt / (0.03 * weight), rel=1e-6)
    assert limited.verdict == "slip found"
    assert np.nanmax(limited.effort_tilt_n) == pytest.approx(tilt, rel=1e-6)
    # within the limit (the COM over the ankle) nothing changes
    near = _single_support(0.02)
    a, b = verify(near, 0.03, nao=model, effort_limits=False), verify(near, 0.03, nao=model)
    assert b.verdict == a.verdict
    np.testing.assert_array_equal(b.utilisation, a.utilisation)
    np.testing.assert_allclose(np.nan_to_num(b.effort_tilt_n), 0.0)


def test_effort_limits_need_the_wrench_model() -> None:
    trajectory = _single_support(0.02)
    with pytest.raises(ParameterError, match="effort_limits"):
        verify(trajectory, 0.5, model="leg_axis", effort_limits=True)
    # the paper's model has no effort limits: its default judges the friction alone
    report = verify(trajectory, 0.5, model="leg_axis")
    assert report.effort_tilt_n is None


def test_cli_no_effort_limits(tmp_path: Path) -> None:
    from slipplan.cli import main

    joints = tmp_path / "lean.csv"
    _single_support(0.075).to_csv(joints)
    assert main(["verify", str(joints), "--mu", "0.03"]) == 1  # the ankle's limit: a slip
    assert main(["verify", str(joints), "--mu", "0.03", "--no-effort-limits"]) == 0
