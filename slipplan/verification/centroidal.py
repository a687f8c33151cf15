"""The total ground wrench a whole-body motion needs, from its centroidal momentum.

Newton-Euler for the whole robot (world frame, gravity ``g = (0, 0, -g)``): the sum of the
ground forces on the robot and the sum of their moments about the whole-body COM ``c`` are

    F = m (c'' - g)                       (linear momentum p = m c')
    M_G = dL_G/dt                         (angular momentum about the COM, L_G)

with the centroidal angular momentum of the rigid bodies k (mass m_k, COM c_k, rotation R_k,
rotational inertia I_k about c_k in the body frame, world angular velocity w_k)

    L_G = sum_k m_k (c_k - c) x c_k' + R_k I_k R_k^T w_k

(pinocchio's ``computeCentroidalMomentum``: ``data.hg.angular``). The orbital part
``sum_k m_k c_k x c_k' - c x m c'`` uses the finite-difference velocities of the bodies'
world COMs (``sum_k m_k c_k' = m c'`` holds to rounding by linearity). The angular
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

    The bodies still relative to the torso (``bodies.still``: NAO's arms and head where the
    IK holds them) move as one rigid body with it: their sums are taken from their constant
    mass moments (:func:`_rigid_sums`, the same sums by linearity of the differences). The
    moving bodies' momentum is computed in blocks (:data:`_BLOCK_BODY_SAMPLES`) (with one sample
    of overlap for the differences, the same stencils as over the whole trajectory), so that
    every temporary array stays small: cache-resident and reused by the allocator.
    """
    n = times_s.size
    slope, curvature = stencil_weights(times_s)
    rt_all = np.moveaxis(torso_pose[:, :3, :3], 0, -1)  # (3, 3, T)
    rt_dot = apply_stencil(rt_all.reshape(9, n), slope).reshape(3, 3, n)
    w_torso = np.empty((3, n))  # torso angular velocity (torso frame): hat(w) = R_t^T R_t'
    for i in range(3):
        a, b = (i + 1) % 3, (i + 2) % 3  # w_i = (hat[b, a] - hat[a, b]) / 2
        w_torso[i] = 0.5 * np.sum(rt_all[:, b] * rt_dot[:, a] - rt_all[:, a] * rt_dot[:, b], 0)
    moving_joints = np.flatnonzero(~bodies.still_joints)
    rates = apply_stencil(np.ascontiguousarray(q[:, batched.q_columns[moving_joints]].T), slope)
    total = float(np.sum(batched.body_mass))
    rigid = _rigid_sums(torso_pose, rt_all, rt_dot, w_torso, bodies, batched, slope)
    moving = _Moving(bodies, batched, moving_joints, rates, total)
    com = np.empty((3, n))
    com_vel = np.empty((3, n))
    momentum = np.empty((3, n))
    block = max(16, _BLOCK_BODY_SAMPLES // max(moving.mass.size, 1))
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        if n - hi < 2:  # no block shorter than two samples at the end
            hi = n
        _block_momentum(lo, hi, times_s, torso_pose, rt_all, w_torso, moving, rigid, slope,
                        com, com_vel, momentum)  # fmt: skip
        if hi == n:
            break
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
    torso_pose: NDArray,
    rt_all: NDArray,
    rt_dot: NDArray,
    w_torso: NDArray,
    bodies: BodyKinematics,
    batched: BatchedForwardKinematics,
    slope: tuple[NDArray, NDArray, NDArray],
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The still bodies' ``sum m_k c_k``, ``sum m_k c_k'``, ``sum m_k c_k x c_k'`` and spin
    ``sum R_k I_k R_k^T w_k`` (world frame, (3, T) each).

    With ``c_k = R_t y_k + p_t`` (``y_k`` constant in the torso frame) the differences are
    ``c_k' = R_t' y_k + p_t'`` (the stencil is linear), so the sums need only the mass
    moments ``m``, ``Y = sum m_k y_k``, ``S = sum m_k y_k y_k^T``:
    ``sum m_k c_k x c_k' = eps : (R_t S R_t'^T) + R_t Y x p_t' + p_t x R_t' Y + m p_t x p_t'``;
    their angular velocity is the torso's, so the spin is ``R_t (sum R'_k I_k R'_k^T) w_t``.
    """
    still = np.flatnonzero(bodies.still)
    mass = batched.body_mass[still]
    y = np.array([bodies.centre_m[k][:, 0] for k in still])  # (C, 3), torso frame
    r = np.array([[col[:, 0] for col in bodies.rotation[k]] for k in still])  # r[k, m, i]
    first = mass @ y
    second = np.einsum("k,ki,kj->ij", mass, y, y)
    inertia = np.einsum("kmi,kmn,knj->ij", r, batched.body_inertia[still], r)
    pt = np.ascontiguousarray(torso_pose[:, :3, 3].T)
    pt_dot = apply_stencil(pt, slope)
    ry = np.tensordot(first, rt_all, axes=([0], [1]))  # R_t Y, (3, T)
    ry_dot = np.tensordot(first, rt_dot, axes=([0], [1]))
    m_c = float(np.sum(mass))
    com_sum = m_c * pt + ry
    vel_sum = m_c * pt_dot + ry_dot
    rs = np.tensordot(second, rt_all, axes=([0], [1]))  # rs[j, b] = (R_t S)[b, j]
    cross = _cross3(ry, pt_dot) + _cross3(pt, ry_dot) + m_c * _cross3(pt, pt_dot)
    for i in range(3):  # + eps : (R_t S R_t'^T)
        j, k = (i + 1) % 3, (i + 2) % 3
        cross[i] += np.sum(rs[:, j] * rt_dot[k] - rs[:, k] * rt_dot[j], axis=0)
    w = np.tensordot(inertia, w_torso, axes=([1], [0]))
    spin = np.sum(rt_all * w[None], axis=1)  # R_t (sum R'_k I_k R'_k^T) w_t
    return com_sum, vel_sum, cross, spin


def _cross3(a: NDArray, b: NDArray) -> NDArray:
    """Cross products of (3, T) rows."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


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
        self.n_joints = len(batched.joints)
        self.body_joints = np.array(batched.bodies, dtype=np.intp)[self.index]
        self.still_ids = np.flatnonzero(bodies.still_joints) + 2
        self.levels = _moving_levels(batched, bodies.still_joints)


_MOVING_LEVELS: list[tuple[BatchedForwardKinematics, bytes, list[Any]]] = []


def _moving_levels(batched: BatchedForwardKinematics, still_joints: NDArray) -> list[Any]:
    """The moving joints by depth (pinocchio ids), with their parents' ids and their rows
    among the moving joints (kept for the last model and still pattern)."""
    key = still_joints.tobytes()
    if _MOVING_LEVELS and _MOVING_LEVELS[0][0] is batched and _MOVING_LEVELS[0][1] == key:
        return _MOVING_LEVELS[0][2]
    row = {int(j) + 2: r for r, j in enumerate(np.flatnonzero(~still_joints))}
    levels = []
    for child, parent in _levels(batched):
        keep = [r for r, c in enumerate(child.tolist()) if c in row]
        if keep:
            ids = child[keep]
            levels.append((ids, parent[keep], np.array([row[c] for c in ids.tolist()])))
    _MOVING_LEVELS[:] = [(batched, key, levels)]
    return levels


def _block_momentum(
    lo: int,
    hi: int,
    times_s: NDArray,
    torso_pose: NDArray,
    rt_all: NDArray,
    w_torso: NDArray,
    moving: _Moving,
    rigid: tuple[NDArray, NDArray, NDArray, NDArray],
    slope: tuple[NDArray, NDArray, NDArray],
    com_out: NDArray,
    com_vel_out: NDArray,
    momentum_out: NDArray,
) -> None:
    """COM, COM velocity and L_G of samples [lo, hi) into the output arrays (3, T): the
    moving bodies' arrays are (K, 3, samples), the still ones' sums ``rigid`` are added."""
    n = times_s.size
    a, b = max(lo - 1, 0), min(hi + 1, n)  # the block with its neighbours
    if hi == n:
        a = min(a, n - 3)  # the last sample's stencil reaches two back
    if lo == 0:
        b = max(b, 3)
    mass, total, width = moving.mass, moving.total, hi - lo
    com_sum, vel_sum, cross_sum, spin_still = (part[:, lo:hi] for part in rigid)
    rt, pt = np.ascontiguousarray(rt_all[..., a:b]), torso_pose[a:b, :3, 3].T
    k_bodies = mass.size
    y = np.array([c[:, a:b] for c in moving.centre]).reshape(k_bodies, 3, b - a)
    world = np.einsum("ijt,kjt->kit", rt, y)
    world += pt
    vel = _block_rates(world, lo, hi, a, slope, n)  # (K, 3, hi - lo)
    inner = world[..., lo - a : hi - a]
    com = ((mass @ inner.reshape(k_bodies, 3 * width)).reshape(3, width) + com_sum) / total
    com_vel = ((mass @ vel.reshape(k_bodies, 3 * width)).reshape(3, width) + vel_sum) / total
    orbit = np.empty((3, width))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        orbit[i] = mass @ (inner[:, j] * vel[:, k] - inner[:, k] * vel[:, j]) + cross_sum[i]
        orbit[i] -= total * (com[j] * com_vel[k] - com[k] * com_vel[j])
    # each body's angular velocity (torso frame): the joint rates along the tree
    spin_axes = np.array([axis[:, lo:hi] for axis in moving.axes]).reshape(-1, 3, width)
    spin_axes *= moving.rates[:, None, lo:hi]
    joint_w = np.empty((moving.n_joints + 2, 3, width))  # by pinocchio joint id
    joint_w[1] = w_torso[:, lo:hi]
    joint_w[moving.still_ids] = w_torso[:, lo:hi]
    for child, parent, rows in moving.levels:
        joint_w[child] = joint_w[parent] + spin_axes[rows]
    w = joint_w[moving.body_joints]  # (K, 3, m)
    r = np.array([col[:, lo:hi] for col in moving.rotation])
    r = r.reshape(k_bodies, 3, 3, width)  # r[k, m, i]: component i of column m
    u = np.einsum("kmit,kit->kmt", r, w)  # R'^T w, body frames
    v = np.einsum("kcd,kdt->kct", moving.inertia, u)  # I R'^T w
    spin_t = np.einsum("kmit,kmt->it", r, v)  # sum_k R' I R'^T w, torso frame
    spin = np.einsum("ijt,jt->it", rt[..., lo - a : hi - a], spin_t)
    com_out[:, lo:hi] = com
    com_vel_out[:, lo:hi] = com_vel
    momentum_out[:, lo:hi] = orbit + spin + spin_still


_LEVELS: dict[int, tuple[BatchedForwardKinematics, list[tuple[NDArray, NDArray]]]] = {}


def _levels(batched: BatchedForwardKinematics) -> list[tuple[NDArray, NDArray]]:
    """The joints (pinocchio ids) by depth below the root, with their parents' ids (kept for
    the last model)."""
    cached = _LEVELS.get(id(batched))
    if cached is not None and cached[0] is batched:
        return cached[1]
    depth = {1: 0}
    for j, item in enumerate(batched.joints, 2):
        depth[j] = depth[item[1]] + 1
    levels = []
    for d in range(1, max(depth.values()) + 1):
        ids = [j for j in depth if depth[j] == d]
        parents = [batched.joints[j - 2][1] for j in ids]
        levels.append((np.array(ids, dtype=np.intp), np.array(parents, dtype=np.intp)))
    _LEVELS.clear()
    _LEVELS[id(batched)] = (batched, levels)
    return levels


def _block_rates(
    x: NDArray, lo: int, hi: int, a: int, slope: tuple[NDArray, NDArray, NDArray], n: int
) -> NDArray:
    """First differences of samples [lo, hi) of ``x`` (..., m), whose column 0 is sample
    ``a``, with the whole trajectory's stencils (central inside, one-sided at its ends)."""
    wa, wb, wc = slope
    out = np.empty((*x.shape[:-1], hi - lo))
    first, last = max(lo, 1), min(hi, n - 1)
    k = slice(first - a, last - a)
    out[..., first - lo : last - lo] = (
        wa[first:last] * x[..., first - a - 1 : last - a - 1]
        + wb[first:last] * x[..., k]
        + wc[first:last] * x[..., first - a + 1 : last - a + 1]
    )
    if lo == 0:
        out[..., 0] = wa[0] * x[..., -a] + wb[0] * x[..., 1 - a] + wc[0] * x[..., 2 - a]
    if hi == n:
        end = n - 1 - a
        out[..., -1] = wa[-1] * x[..., end - 2] + wb[-1] * x[..., end - 1] + wc[-1] * x[..., end]
    return out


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
