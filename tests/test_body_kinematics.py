"""The batched forward kinematics' body poses and joint axes (what the centroidal wrench
reads) against pinocchio's, and the centroidal momentum against the plain per-body sum of
its definition, for a trajectory that moves every joint and a moving torso."""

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


def test_the_body_poses_and_axes_are_pinocchios() -> None:
    robot = nao()
    model, data = robot.model, robot.data
    batched = batched_kinematics(robot)
    qs = _random_motion(2)
    com, _, bodies = batched.with_bodies(qs)
    assert not np.any(bodies.still[1:])  # every body below the root moves
    for s, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        root = data.oMi[1].inverse()
        np.testing.assert_allclose(com[s], root.act(pin.centerOfMass(model, data, q)), atol=1e-12)
        for k, joint in enumerate(batched.bodies):
            pose = root * data.oMi[joint]
            centre = pose.act(model.inertias[joint].lever)
            at = (slice(None), min(s, bodies.centre_m[k].shape[1] - 1))  # the root: (3, 1)
            np.testing.assert_allclose(bodies.centre_m[k][at], centre, atol=1e-12)
            columns = np.stack([c[at] for c in bodies.rotation[k]], axis=1)
            np.testing.assert_allclose(columns, pose.rotation, atol=1e-12)
        for j in range(len(batched.joints)):
            joint = model.joints[j + 2]
            kind = joint.shortname()
            axis = joint.extract().axis if "Unaligned" in kind else np.eye(3)["XYZ".index(kind[-1])]
            axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
            pose = root * data.oMi[j + 2]
            np.testing.assert_allclose(bodies.axes[j][:, s], pose.rotation @ axis, atol=1e-12)


@pytest.mark.parametrize("n", [12, 700])
def test_the_centroidal_momentum_is_the_sum_over_the_bodies(n: int) -> None:
    """L_G = sum_k m_k (c_k - c) x c_k' + R_k I_k R_k^T w_k, body by body in a plain loop,
    with the same finite differences (c_k' of the world COMs, w_k the joint rates along the
    tree added to the torso's), for a moving torso; 700 samples at uneven steps span
    several of the centroidal wrench's blocks (the mass moments of neighbouring samples
    across a block's edge, and the end stencils' samples two apart)."""
    robot = nao()
    model = robot.model
    batched = batched_kinematics(robot)
    qs = _random_motion(3, n=n)
    steps = np.random.default_rng(5).uniform(0.5, 1.5, n - 1) * (0.01 if n < 50 else 0.001)
    t = np.concatenate(([0.0], np.cumsum(steps)))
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
    # rounding of the positions (about 1e-16 m) over the finite differences' step
    atol = 1e-14 / float(np.min(np.diff(t)))
    np.testing.assert_allclose(cw.angular_momentum, orbit + spin, rtol=0.0, atol=atol)
