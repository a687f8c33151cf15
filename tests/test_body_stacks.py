"""The batched forward kinematics' stacks of the moving bodies (what the centroidal wrench
reads in blocks): the same memory as the per-body arrays, pinocchio's body poses, and a
centroidal momentum that is the plain per-body sum of its definition."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from postures import nao

from slipplan.verification.centroidal import centroidal_wrench
from slipplan.verification.differences import derivative
from slipplan.verification.kinematics import batched_kinematics


def _random_motion(seed: int, n: int = 9, still: tuple[str, ...] = ()) -> np.ndarray:
    """Configurations (n, nq) along a random joint-space line, torso at the origin; the joints
    whose names start with ``still`` keep their first angle."""
    model = nao().model
    rng = np.random.default_rng(seed)
    q0 = pin.neutral(model)
    rate = np.zeros(model.nq)
    for j in range(2, model.njoints):
        lo, hi = (
            model.lowerPositionLimit[model.idx_qs[j]],
            model.upperPositionLimit[model.idx_qs[j]],
        )
        q0[model.idx_qs[j]] = rng.uniform(0.7 * lo + 0.3 * hi, 0.3 * lo + 0.7 * hi)
        if not model.names[j].startswith(still or ("-",)):
            rate[model.idx_qs[j]] = rng.normal(0.0, 0.8)
    t = np.arange(n) * 0.01
    return q0 + t[:, None] * rate


@pytest.mark.parametrize("still", [(), ("Head", "LShoulder", "LElbow", "LWrist", "LHand")])
def test_the_stacks_are_the_moving_bodies_arrays(still: tuple[str, ...]) -> None:
    batched = batched_kinematics(nao())
    _, _, bodies = batched.with_bodies(_random_motion(1, still=still))
    moving = np.flatnonzero(~bodies.still)
    joints = np.flatnonzero(~bodies.still_joints)
    assert bodies.moving_centre_m.shape[0] == moving.size == bodies.moving_rotation.shape[0]
    assert bodies.moving_axes.shape[0] == joints.size
    assert (moving.size < bodies.still.size - 1) == bool(still)  # the root is always still
    for k, body in enumerate(moving.tolist()):
        assert np.shares_memory(bodies.moving_centre_m[k], bodies.centre_m[body])
        np.testing.assert_array_equal(bodies.moving_centre_m[k], bodies.centre_m[body])
        for m in range(3):
            np.testing.assert_array_equal(bodies.moving_rotation[k, m], bodies.rotation[body][m])
    for r, joint in enumerate(joints.tolist()):
        np.testing.assert_array_equal(bodies.moving_axes[r], bodies.axes[joint])


def test_the_stacked_bodies_are_pinocchios() -> None:
    robot = nao()
    model, data = robot.model, robot.data
    batched = batched_kinematics(robot)
    qs = _random_motion(2)
    com, _, bodies = batched.with_bodies(qs)
    moving = np.flatnonzero(~bodies.still)
    for s, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        root = data.oMi[1].inverse()
        np.testing.assert_allclose(com[s], root.act(pin.centerOfMass(model, data, q)), atol=1e-12)
        for k, body in enumerate(moving.tolist()):
            joint = batched.bodies[body]
            pose = root * data.oMi[joint]
            centre = pose.act(model.inertias[joint].lever)
            np.testing.assert_allclose(bodies.moving_centre_m[k][:, s], centre, atol=1e-12)
            np.testing.assert_allclose(bodies.moving_rotation[k][..., s].T, pose.rotation,
                                       atol=1e-12)  # fmt: skip
        for r, j in enumerate(np.flatnonzero(~bodies.still_joints).tolist()):
            joint = model.joints[j + 2]
            kind = joint.shortname()
            axis = joint.extract().axis if "Unaligned" in kind else np.eye(3)["XYZ".index(kind[-1])]
            axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
            pose = root * data.oMi[j + 2]
            np.testing.assert_allclose(
                bodies.moving_axes[r][:, s], pose.rotation @ axis, atol=1e-12
            )


def test_the_centroidal_momentum_is_the_sum_over_the_bodies() -> None:
    """L_G = sum_k m_k (c_k - c) x c_k' + R_k I_k R_k^T w_k, body by body in a plain loop,
    with the same finite differences (c_k' of the world COMs, w_k the joint rates along the
    tree added to the torso's), for a moving torso."""
    robot = nao()
    model = robot.model
    batched = batched_kinematics(robot)
    qs = _random_motion(3, n=12)
    t = np.arange(qs.shape[0]) * 0.01
    rng = np.random.default_rng(4)
    twist = rng.normal(0.0, 0.5, 6)
    torso = np.array([pin.exp6(pin.Motion(twist * tk)).homogeneous for tk in t])
    torso[:, :3, 3] += (0.1, -0.2, 0.3)
    cw = centroidal_wrench(t, torso, qs, robot)
    _, _, bodies = batched.with_bodies(qs)
    rot_t, p_t = torso[:, :3, :3], torso[:, :3, 3]
    rt_dot = derivative(rot_t, t)
    hat = np.einsum("tji,tjk->tik", rot_t, rt_dot)  # R^T R', skew up to the differences
    w_torso = 0.5 * np.stack([hat[:, 2, 1] - hat[:, 1, 2], hat[:, 0, 2] - hat[:, 2, 0],
                              hat[:, 1, 0] - hat[:, 0, 1]], axis=1)  # fmt: skip
    rates = derivative(qs, t)
    n = t.size
    centres, orbit, spin = [], np.zeros((n, 3)), np.zeros((n, 3))
    for k, joint in enumerate(batched.bodies):
        y = np.broadcast_to(bodies.centre_m[k], (3, n)).T
        rot = np.stack([np.broadcast_to(c, (3, n)).T for c in bodies.rotation[k]], axis=2)
        centre = np.einsum("tij,tj->ti", rot_t, y) + p_t
        centres.append(centre)
        w = w_torso.copy()
        j = joint
        while j > 1:
            axis = np.broadcast_to(bodies.axes[j - 2], (3, n)).T
            w += axis * rates[:, model.idx_qs[j], None]
            j = int(model.parents[j])
        inertia = np.einsum("tim,mn,tjn->tij", rot, batched.body_inertia[k], rot)
        spin += np.einsum("tij,tjk,tk->ti", rot_t, inertia, w)
        orbit += batched.body_mass[k] * np.cross(centre, derivative(centre, t))
    com = np.einsum("k,kti->ti", batched.body_mass, np.array(centres)) / batched.total_mass
    orbit -= batched.total_mass * np.cross(com, derivative(com, t))
    np.testing.assert_allclose(cw.com_m, com, rtol=0.0, atol=1e-14)
    np.testing.assert_allclose(cw.angular_momentum, orbit + spin, rtol=0.0, atol=1e-12)
