"""The total ground wrench a whole-body motion needs, from its centroidal momentum.

Newton-Euler for the whole robot (world frame, gravity ``g = (0, 0, -g)``): the sum of the
ground forces on the robot and the sum of their moments about the whole-body COM ``c`` are

    F = m (c'' - g)                       (linear momentum p = m c')
    M_G = dL_G/dt                         (angular momentum about the COM, L_G)

with the centroidal angular momentum of the rigid bodies k (mass m_k, COM c_k, rotation R_k,
rotational inertia I_k about c_k in the body frame, world angular velocity w_k)

    L_G = sum_k m_k (c_k - c) x c_k' + R_k I_k R_k^T w_k

(pinocchio's ``computeCentroidalMomentum``: ``data.hg.angular``). The orbital part
``sum_k m_k (c_k - c) x (c_k' - c')`` uses the finite-difference velocities of the bodies'
world COMs; as the differences are linear in the samples, it is formed from the bodies' mass
moments in the torso frame between neighbouring samples (no per-body world positions or
velocities, see :func:`_orbit`). The angular
velocities come from the joint rates along the tree, expressed in the torso frame,

    w_k = R_t (w_t + sum_{j moves k} a_j q_j'),          hat(w_t) = R_t^T R_t'

(a_j: joint j's axis in the torso frame, q_j': finite-difference joint rates, R_t: torso
rotation), so the spin part ``R_t sum_k R'_k I_k R'_k^T (w_t + ...)`` needs no derivative of
the bodies' rotations (R'_k: body rotation in the torso frame). ``M_G`` is the first
difference of ``L_G``; ``c''`` the second difference of ``c``.

All derivatives are the three-point finite differences of
:func:`slipplan.verification.differences.derivative` (exact for quadratics; the noise floor of
the COM acceleration applies to F, see
:data:`slipplan.verification.wrench.UNBALANCED_FRACTION`). The bodies' poses come from the
batched forward kinematics (:mod:`slipplan.robots.batched`, component arrays over all samples)
placed in the world by the torso poses of the odometry-like anchoring
(:mod:`slipplan.verification.kinematics`); the tests compare the result with pinocchio's
centroidal momentum (``computeCentroidalMomentum``) and its time variation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan.errors import ParameterError
from slipplan.model.robot import STANDARD_GRAVITY_MPS2
from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots import NaoModel
from slipplan.robots.batched import BatchedForwardKinematics, BodyKinematics
from slipplan.verification.differences import apply_stencil, stencil_weights
from slipplan.verification.kinematics import (
    TrajectoryKinematics,
    batched_kinematics,
    configurations,
    trajectory_kinematics,
)

__all__ = [
    "CentroidalWrench",
    "centroidal_wrench",
    "centroidal_wrench_from_bodies",
    "placed_wrench",
]


@dataclass(frozen=True)
class CentroidalWrench:
    """Whole-body momentum and the total ground wrench it needs, per sample (world frame).

    Attributes:
        times_s: Sample times (T,), s.
        com_m: Whole-body COM (T, 3), m.
        com_acc_mps2: COM acceleration (T, 3), m/s^2.
        angular_momentum: Centroidal angular momentum L_G (T, 3), kg m^2/s.
        force_n: Total ground force on the robot ``m (c'' - g)`` (T, 3), N.
        moment_nm: Total ground moment about the COM ``dL_G/dt`` (T, 3), N m.
    """

    times_s: NDArray
    com_m: NDArray
    com_acc_mps2: NDArray
    angular_momentum: NDArray
    force_n: NDArray
    moment_nm: NDArray


def centroidal_wrench(
    times_s: ArrayLike,
    torso_pose: ArrayLike,
    q: ArrayLike,
    nao: NaoModel,
    *,
    gravity_mps2: float = STANDARD_GRAVITY_MPS2,
) -> CentroidalWrench:
    """The total ground wrench of a motion given by torso poses and configurations.

    Args:
        times_s: Sample times (T,), s, increasing.
        torso_pose: Torso (free-flyer) poses in the world (T, 4, 4).
        q: pinocchio configurations (T, nq); the free-flyer part is ignored (the torso pose
            places the robot).
        nao: Loaded model.
        gravity_mps2: Magnitude of gravity (m/s^2), along -z.
    """
    t = np.asarray(times_s, dtype=float)
    pose = np.asarray(torso_pose, dtype=float)
    q = np.asarray(q, dtype=float)
    if pose.shape != (t.size, 4, 4) or q.ndim != 2 or q.shape[0] != t.size or t.size < 3:
        raise ParameterError(
            "torso_pose / q", f"<shapes {pose.shape}, {q.shape}>", "(T, 4, 4) and (T, nq), T >= 3"
        )
    batched = batched_kinematics(nao)
    _, _, bodies = batched.with_bodies(q)
    return centroidal_wrench_from_bodies(t, pose, q, bodies, batched, gravity_mps2)


def centroidal_wrench_from_bodies(
    times_s: NDArray,
    torso_pose: NDArray,
    q: NDArray,
    bodies: BodyKinematics,
    batched: BatchedForwardKinematics,
    gravity_mps2: float = STANDARD_GRAVITY_MPS2,
) -> CentroidalWrench:
    """:func:`centroidal_wrench` from the bodies of ``batched.with_bodies(q)`` (T >= 3).

    The orbital part is taken from mass moments in the torso frame (:func:`_orbit`): with
    ``c_k = R_t y_k + p_t`` and ``c = R_t y_c + p_t``, ``c_k - c = R_t z_k`` (``z_k = y_k -
    y_c``), and the differences are linear in the samples, so ``sum m_k (c_k - c) x (c_k' -
    c')`` needs only ``Z(t, s) = sum m_k z_k(t) z_k(s)^T`` of neighbouring samples (the
    torso's position drops out). The bodies still relative to the torso (``bodies.still``:
    NAO's arms and head where the IK holds them) add constant moments, and their spin is
    that of one rigid body with the torso (:func:`_rigid_sums`). The moving bodies' moments
    and spin are computed in blocks (:data:`_BLOCK_BODY_SAMPLES`) so that every temporary
    array stays small: cache-resident and reused by the allocator.
    """
    n = times_s.size
    slope, curvature = stencil_weights(times_s)
    rt_all = np.ascontiguousarray(np.moveaxis(torso_pose[:, :3, :3], 0, -1))  # (3, 3, T)
    rt_dot = apply_stencil(rt_all.reshape(9, n), slope).reshape(3, 3, n)
    w_torso = np.empty((3, n))  # torso angular velocity (torso frame): hat(w) = R_t^T R_t'
    for i in range(3):
        a, b = (i + 1) % 3, (i + 2) % 3  # w_i = (hat[b, a] - hat[a, b]) / 2
        w_torso[i] = 0.5 * np.sum(rt_all[:, b] * rt_dot[:, a] - rt_all[:, a] * rt_dot[:, b], 0)
    moving_joints = np.flatnonzero(~bodies.still_joints)
    rates = apply_stencil(np.ascontiguousarray(q[:, batched.q_columns[moving_joints]].T), slope)
    total = float(np.sum(batched.body_mass))
    first, second, spin_still = _rigid_sums(rt_all, w_torso, bodies, batched)
    moving = _Moving(bodies, batched, moving_joints, rates, total)
    moments = np.empty((3, n))  # sum_k m_k y_k (torso frame)
    pairs = np.empty((3, 3, n - 1))  # sum_k m_k y_k(t) y_k(t + 1)^T
    momentum = np.empty((3, n))
    block = max(16, _BLOCK_BODY_SAMPLES // max(moving.mass.size, 1))
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        if n - hi < 2:  # no block shorter than two samples at the end
            hi = n
        _block_moments(lo, hi, rt_all, w_torso, moving, spin_still, moments, pairs, momentum)
        if hi == n:
            break
    moments += first
    pairs += second
    y_com = moments / total
    momentum += _orbit(rt_all, y_com, pairs, moving, second, total, slope)
    com = np.einsum("ijt,jt->it", rt_all, y_com) + torso_pose[:, :3, 3].T
    moment = apply_stencil(momentum, slope)
    com_acc = apply_stencil(com, curvature)
    force = total * com_acc
    force[2] += total * gravity_mps2
    return CentroidalWrench(
        times_s=times_s,
        com_m=np.ascontiguousarray(com.T),
        com_acc_mps2=np.ascontiguousarray(com_acc.T),
        angular_momentum=np.ascontiguousarray(momentum.T),
        force_n=np.ascontiguousarray(force.T),
        moment_nm=np.ascontiguousarray(moment.T),
    )


#: Body-samples per block of :func:`centroidal_wrench_from_bodies`: a block holds
#: ``_BLOCK_BODY_SAMPLES // K`` samples of the K moving bodies (arrays of about 150 kB: 512
#: samples of NAO's 12 leg bodies, 256 of all 25). Measured on the 1001-sample bench walk (CPU
#: time, medians of 15): up to that size no minor page faults; twice that (one block of the
#: legs) took about 1,180 minor page faults per call on its fresh temporaries and was 15-20 %
#: slower.
_BLOCK_BODY_SAMPLES = 6400


def _rigid_sums(
    rt_all: NDArray, w_torso: NDArray, bodies: BodyKinematics, batched: BatchedForwardKinematics
) -> tuple[NDArray, NDArray, NDArray]:
    """The still bodies' mass moments in the torso frame, ``Y = sum m_k y_k`` (3, 1) and
    ``S = sum m_k y_k y_k^T`` (3, 3, 1), and their spin ``sum R_k I_k R_k^T w_k`` (world
    frame, (3, T)): their angular velocity is the torso's, so the spin is
    ``R_t (sum R'_k I_k R'_k^T) w_t``."""
    still = np.flatnonzero(bodies.still)
    mass = batched.body_mass[still]
    y = np.array([bodies.centre_m[k][:, 0] for k in still])  # (C, 3), torso frame
    r = np.array([[col[:, 0] for col in bodies.rotation[k]] for k in still])  # r[k, m, i]
    first = mass @ y
    second = np.einsum("k,ki,kj->ij", mass, y, y)
    inertia = np.einsum("kmi,kmn,knj->ij", r, batched.body_inertia[still], r)
    w = np.tensordot(inertia, w_torso, axes=([1], [0]))
    spin = np.sum(rt_all * w[None], axis=1)  # R_t (sum R'_k I_k R'_k^T) w_t
    return first[:, None], second[:, :, None], spin


def _orbit(
    rt_all: NDArray,
    y_com: NDArray,
    pairs: NDArray,
    moving: _Moving,
    second: NDArray,
    total: float,
    slope: tuple[NDArray, NDArray, NDArray],
) -> NDArray:
    """The orbital angular momentum ``sum m_k (c_k - c) x (c_k' - c')`` (world, (3, T)).

    With ``r_k(t) = R_t z_k(t)`` and the stencil ``c'(t) = sum_s w_s(t) c(s)`` (its own
    sample drops out: ``r x r = 0``), the sum is ``sum_s w_s(t) vee(P(t, s))`` with
    ``P(t, s) = R_t Z(t, s) R_s^T`` and ``vee(A)_i = eps_ijk A_jk``; ``Z(t, s) = S(t, s) -
    m y_c(t) y_c(s)^T`` from the pairs ``S(t, s) = sum m_k y_k(t) y_k(s)^T``. Inside,
    ``s = t +- 1`` (``P(t, t - 1) = P(t - 1, t)^T``); the end stencils also reach
    ``s = t +- 2``."""
    n = y_com.shape[1]
    wa, wb, wc = slope
    z = pairs - total * y_com[:, None, :-1] * y_com[None, :, 1:]  # Z(t, t + 1)
    near = _vee(rt_all[..., :-1], z, rt_all[..., 1:])  # vee P(t, t + 1), (3, T - 1)
    ends = []
    for t, s in ((0, 2), (n - 3, n - 1)):  # Z(t, t + 2) of the end stencils
        ys, yt = (np.array([c[:, k] for c in moving.centre]).reshape(-1, 3)
                  for k in (s, t))  # fmt: skip
        far = np.einsum("k,ki,kj->ij", moving.mass, yt, ys) + second[..., 0]
        far -= total * np.outer(y_com[:, t], y_com[:, s])
        ends.append(_vee(rt_all[..., t, None], far[..., None], rt_all[..., s, None])[:, 0])
    orbit = np.empty((3, n))
    orbit[:, 1:-1] = wc[1:-1] * near[:, 1:] - wa[1:-1] * near[:, :-1]
    orbit[:, 0] = wb[0] * near[:, 0] + wc[0] * ends[0]
    orbit[:, -1] = -wa[-1] * ends[1] - wb[-1] * near[:, -1]
    return orbit


def _vee(rt: NDArray, z: NDArray, rs: NDArray) -> NDArray:
    """``eps_ijk (R_t Z R_s^T)_jk`` per sample of contiguous (3, 3, T) arrays, (3, T)."""
    c = np.einsum("jmt,kmt->jkt", np.einsum("ijt,jmt->imt", rt, z), rs)  # R_t Z R_s^T
    return np.array([c[1, 2] - c[2, 1], c[2, 0] - c[0, 2], c[0, 1] - c[1, 0]])


class _Moving:
    """The moving bodies (those not still relative to the torso) and their joints."""

    def __init__(
        self,
        bodies: BodyKinematics,
        batched: BatchedForwardKinematics,
        joints: NDArray,
        rates: NDArray,
        total: float,
    ) -> None:
        self.index = np.flatnonzero(~bodies.still)
        self.mass = batched.body_mass[self.index]
        self.inertia = batched.body_inertia[self.index]
        self.centre = [bodies.centre_m[k] for k in self.index]
        self.rotation = [col for k in self.index for col in bodies.rotation[k]]
        self.axes = [bodies.axes[j] for j in joints]
        self.rates = rates  # (J_moving, T)
        self.total = total
        #: chain[k, j]: moving joint j turns moving body k (a still joint's rate is zero)
        self.chain = np.ascontiguousarray(batched.chain[np.ix_(self.index, joints)])


def _block_moments(
    lo: int,
    hi: int,
    rt_all: NDArray,
    w_torso: NDArray,
    moving: _Moving,
    spin_still: NDArray,
    moments_out: NDArray,
    pairs_out: NDArray,
    momentum_out: NDArray,
) -> None:
    """The moving bodies' moments ``sum m_k y_k`` of samples [lo, hi) and pairs ``sum m_k
    y_k(t) y_k(t + 1)^T`` of t in [lo, min(hi, T - 1)) (torso frame), and the spin of all
    bodies (world) into the output arrays: the moving bodies' arrays are (K, 3, samples)."""
    n = rt_all.shape[-1]
    mass, width, k_bodies = moving.mass, hi - lo, moving.mass.size
    b = min(hi + 1, n)  # the block and the next sample
    y = np.array([c[:, lo:b] for c in moving.centre]).reshape(k_bodies, 3, b - lo)
    my = y * mass[:, None, None]
    moments_out[:, lo:hi] = my[..., :width].sum(axis=0)
    e = min(hi, n - 1) - lo
    for i in range(3):
        pairs_out[i, :, lo : lo + e] = np.einsum("kt,kjt->jt", my[:, i, :e], y[..., 1 : e + 1])
    # each body's angular velocity (torso frame): the joint rates along the tree
    spin_axes = np.array([axis[:, lo:hi] for axis in moving.axes]).reshape(-1, 3, width)
    spin_axes *= moving.rates[:, None, lo:hi]
    w = (moving.chain @ spin_axes.reshape(-1, 3 * width)).reshape(k_bodies, 3, width)
    w += w_torso[:, lo:hi]  # (K, 3, m)
    r = np.array([col[:, lo:hi] for col in moving.rotation])
    r = r.reshape(k_bodies, 3, 3, width)  # r[k, m, i]: component i of column m
    u = np.einsum("kmit,kit->kmt", r, w)  # R'^T w, body frames
    v = np.einsum("kcd,kdt->kct", moving.inertia, u)  # I R'^T w
    spin_t = np.einsum("kmit,kmt->it", r, v)  # sum_k R' I R'^T w, torso frame
    spin = np.einsum("ijt,jt->it", rt_all[..., lo:hi], spin_t)
    momentum_out[:, lo:hi] = spin + spin_still[:, lo:hi]


def placed_wrench(
    trajectory: JointTrajectory,
    nao: NaoModel,
    *,
    gravity_mps2: float = STANDARD_GRAVITY_MPS2,
    **placement: Any,
) -> tuple[TrajectoryKinematics, CentroidalWrench]:
    """World kinematics (:func:`~slipplan.verification.kinematics.trajectory_kinematics`, keywords
    ``placement``) and the centroidal wrench of a joint trajectory, from one pass of forward
    kinematics. With fewer than three samples the robot is taken at rest (F = -m g, M = 0)."""
    q = configurations(trajectory, nao)
    batched = batched_kinematics(nao)
    com_rel, sole_rel, bodies = batched.with_bodies(q)
    kin = trajectory_kinematics(trajectory, nao=nao, relative=(com_rel, sole_rel), **placement)
    if trajectory.n_samples >= 3:
        return kin, centroidal_wrench_from_bodies(
            kin.times_s, kin.torso_pose, q, bodies, batched, gravity_mps2
        )
    n = trajectory.n_samples
    force = np.zeros((n, 3))
    force[:, 2] = batched.total_mass * gravity_mps2
    zeros = np.zeros((n, 3))
    return kin, CentroidalWrench(kin.times_s, kin.com_m, zeros, zeros, force, zeros.copy())
