"""Forward kinematics of many configurations at once (numpy), from a pinocchio model.

Used by :mod:`slipplan.verification.kinematics` to place whole joint trajectories: one pass of array
operations per joint for all samples instead of one pinocchio call per sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan.errors import ParameterError
from slipplan.robots import NaoModel

__all__ = ["BatchedForwardKinematics", "BodyKinematics"]


@dataclass(frozen=True)
class BodyKinematics:
    """Poses of the massive bodies and the joint axes in the root frame, as the forward
    kinematics' own (3, T) arrays (no copies; bodies in the order of
    ``BatchedForwardKinematics.bodies``, joints in that of ``.joints``).

    A body that does not move relative to the root (every joint from the root to it keeps
    its angle at all samples: ``still``) has (3, 1) arrays, the same numbers at every sample;
    the arrays of a moving body and the axes of a moving joint are (3, T).

    Attributes:
        centre_m: Each body's COM, (3, T) or (3, 1) arrays, m.
        rotation: Each body's rotation as its three columns, (3, T) or (3, 1) arrays each.
        axes: Each joint's axis, (3, T) or (3, 1) arrays of unit vectors.
        still: Per body, whether it is still relative to the root (K,) bool.
        still_joints: Per joint, whether it and its ancestors keep their angles (J,) bool.
    """

    centre_m: tuple[NDArray, ...]
    rotation: tuple[tuple[NDArray, NDArray, NDArray], ...]
    axes: tuple[NDArray, ...]
    still: NDArray
    still_joints: NDArray


_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


class BatchedForwardKinematics:
    """Forward kinematics of every sample at once (numpy), from a pinocchio model.

    The joint tree, placements, axes, masses and centres of mass are read from the
    ``pinocchio.Model``. Orientations are kept as three column arrays (3, T) each; a joint
    about x, y or z mixes two columns with ``cos q`` and ``sin q``, any other axis uses
    Rodrigues' formula, so all T samples cost a few array operations per joint instead of T
    pinocchio calls. The free-flyer root stays at the identity (torso frame). Tests check the
    result against pinocchio's own forward kinematics.
    """

    def __init__(self, nao: NaoModel, frames: tuple[str, ...] = ("l_sole", "r_sole")) -> None:
        model = nao.model
        self.joints: list[tuple[int, int, int, NDArray, NDArray, NDArray, float]] = []
        self.root_mass = float(model.inertias[1].mass)
        self.root_lever = np.array(model.inertias[1].lever)
        for j in range(2, model.njoints):
            joint = model.joints[j]
            kind = joint.shortname()
            placement = model.jointPlacements[j]
            if not np.allclose(placement.rotation, np.eye(3), atol=1e-15):
                raise ParameterError("joint placement", model.names[j], "no rotation (rpy 0 0 0)")
            if kind in _AXES:
                axis_id, cross = _AXES[kind], np.zeros((3, 3))
            elif kind == "JointModelRevoluteUnaligned":
                axis_id = -1
                axis = np.array(joint.extract().axis, dtype=float)
                cross = _cross_matrix(axis / np.linalg.norm(axis))
            else:
                raise ParameterError("joint type", kind, "revolute joints below the free flyer")
            self.joints.append(
                (
                    int(joint.idx_q),
                    int(model.parents[j]),
                    axis_id,
                    cross,
                    np.array(placement.translation),
                    np.array(model.inertias[j].lever),
                    float(model.inertias[j].mass),
                )
            )
        self.total_mass = self.root_mass + sum(item[-1] for item in self.joints)
        #: Joints carrying mass (pinocchio joint ids, the root first), their masses (K,) and
        #: rotational inertias about their COM in the joint frame (K, 3, 3), kg and kg m^2.
        self.bodies = [1] + [j for j, item in enumerate(self.joints, 2) if item[-1] > 0.0]
        self.body_mass = np.array([float(model.inertias[j].mass) for j in self.bodies])
        self.body_inertia = np.array([np.array(model.inertias[j].inertia) for j in self.bodies])
        #: chain[k, i]: joint i (order of :attr:`joints`) moves body k (K, J); the q columns
        #: of the joints (J,).
        self.chain = np.zeros((len(self.bodies), len(self.joints)))
        for k, body in enumerate(self.bodies):
            j = body
            while j > 1:
                self.chain[k, j - 2] = 1.0
                j = int(model.parents[j])
        self.q_columns = np.array([item[0] for item in self.joints], dtype=np.intp)
        self._axes = [
            np.array(model.joints[j].extract().axis, dtype=float)
            / np.linalg.norm(model.joints[j].extract().axis)
            if item[2] < 0
            else None
            for j, item in enumerate(self.joints, 2)
        ]
        self._last_still: tuple[Any, tuple[Any, ...]] | None = None
        self.frames = []
        for name in frames:
            frame = model.frames[nao.frame_id(name)]
            self.frames.append((int(frame.parentJoint), frame.placement.homogeneous.copy()))

    def __call__(self, q: NDArray) -> tuple[NDArray, NDArray]:
        """COM (T, 3) and frame poses (T, F, 4, 4) in the root frame for configurations q."""
        com, soles, _, _, _ = self._tree(q)
        return com, soles

    def with_bodies(self, q: NDArray) -> tuple[NDArray, NDArray, BodyKinematics]:
        """:meth:`__call__` and the :class:`BodyKinematics` of the same pass."""
        com, soles, cols, centres, still = self._tree(q)
        n = q.shape[0]

        def full(x: NDArray, keep: bool) -> NDArray:  # a moving body's (3, 1) part: a view
            return x if keep or x.shape[1] == n else np.broadcast_to(x, (3, n))

        body_still = np.array([still[joint] for joint in self.bodies], dtype=bool)
        centre = tuple(full(centres[j], still[j]) for j in self.bodies)
        rotation = tuple(
            (full(cols[j][0], still[j]), full(cols[j][1], still[j]), full(cols[j][2], still[j]))
            for j in self.bodies
        )
        axes = tuple(
            full(
                cols[j + 2][item[2]] if axis is None else _combine(cols[j + 2], axis), still[j + 2]
            )
            for j, (item, axis) in enumerate(zip(self.joints, self._axes, strict=True))
        )
        joints_still = np.array([still[j] for j in range(2, len(self.joints) + 2)], dtype=bool)
        return com, soles, BodyKinematics(centre, rotation, axes, body_still, joints_still)

    def _tree(self, q: NDArray) -> tuple[NDArray, NDArray, dict, dict, dict]:
        """COM, frame poses, every joint's rotation columns and each massive body's COM, as
        (3, T) arrays, and which joints are still relative to the root (their arrays and
        those of their bodies are (3, 1), read-only: computed once for the last still
        configuration, :meth:`_still_part`, and broadcast where they meet moving ones)."""
        n = q.shape[0]
        angles = q[:, self.q_columns]  # (T, J)
        constant = np.all(angles == angles[:1], axis=0).tolist()
        still = {1: True}
        for j, item in enumerate(self.joints, 2):  # still: this joint and its ancestors
            still[j] = still[item[1]] and constant[j - 2]
        fixed = self._still_part(still, angles[0])
        cols, pos, centres = dict(fixed[0]), dict(fixed[1]), dict(fixed[2])
        com = np.repeat(fixed[3], n, axis=1)
        moving = [j for j in range(len(self.joints)) if not still[j + 2]]
        if moving:
            rows = np.ascontiguousarray(angles[:, moving].T)
            cosines, sines = np.cos(rows), np.sin(rows)
            for r, j in enumerate(moving):
                self._joint(j + 2, cosines[r], sines[r], cols, pos, centres)
                mass = self.joints[j][-1]
                if mass > 0.0:
                    com += mass * centres[j + 2]
        soles = np.zeros((n, len(self.frames), 4, 4))
        for f, (joint, placement) in enumerate(self.frames):
            c = cols[joint]
            for m in range(3):
                soles[:, f, :3, m] = _combine(c, placement[:3, m]).T
            soles[:, f, :3, 3] = (pos[joint] + _combine(c, placement[:3, 3])).T
            soles[:, f, 3, 3] = 1.0
        return (com / self.total_mass).T, soles, cols, centres, still

    def _still_part(self, still: dict[int, bool], angles: NDArray) -> tuple[Any, ...]:
        """Rotation columns, origins and body COMs (3, 1) of the root and the still joints,
        and their mass-weighted COM sum (3, 1), for the joint angles ``angles`` (J,) (rad);
        kept for the last still joints and angles (the IK holds NAO's arms and head the same
        way in every walk)."""
        ids = [j for j in range(2, len(self.joints) + 2) if still[j]]
        values = angles[[j - 2 for j in ids]]
        key = (tuple(ids), values.tobytes())
        if self._last_still is not None and self._last_still[0] == key:
            return self._last_still[1]
        cols: dict[int, list[NDArray]] = {1: [e[:, None].copy() for e in np.eye(3)]}
        pos: dict[int, NDArray] = {1: np.zeros((3, 1))}
        centres = {1: self.root_lever[:, None].copy()}
        com = (self.root_mass * self.root_lever)[:, None]
        cosines, sines = np.cos(values)[:, None], np.sin(values)[:, None]
        for r, j in enumerate(ids):
            self._joint(j, cosines[r], sines[r], cols, pos, centres)
            mass = self.joints[j - 2][-1]
            if mass > 0.0:
                com = com + mass * centres[j]
        for array in [*pos.values(), *centres.values(), *(c for v in cols.values() for c in v)]:
            array.setflags(write=False)
        part = (cols, pos, centres, com)
        self._last_still = (key, part)
        return part

    def _joint(
        self, j: int, cq: NDArray, sq: NDArray, cols: dict, pos: dict, centres: dict
    ) -> None:
        """Joint ``j``'s rotation columns, origin and body COM (pinocchio id ``j``) from its
        parent's, with ``cos q`` and ``sin q`` (T,) or (1,), into the dicts."""
        _, parent, axis_id, k1, offset, lever, mass = self.joints[j - 2]
        c_par, p_par = cols[parent], pos[parent]
        if axis_id >= 0:  # R @ rot_axis(q): the two other columns turn
            a, b = (axis_id + 1) % 3, (axis_id + 2) % 3
            new = list(c_par)
            new[a] = cq * c_par[a] + sq * c_par[b]
            new[b] = cq * c_par[b] - sq * c_par[a]
        else:  # Rodrigues: R M with M = I + s K + (1 - c) K^2, (3, 3, T)
            turn = _EYE[:, :, None] + k1[:, :, None] * sq + (k1 @ k1)[:, :, None] * (1.0 - cq)
            new = [
                c_par[0] * turn[0, m] + c_par[1] * turn[1, m] + c_par[2] * turn[2, m]
                for m in range(3)
            ]
        cols[j] = new
        # a joint at its parent's origin shares the parent's (read-only) origin array
        pos[j] = p_par + _combine(c_par, offset) if offset.any() else p_par
        if mass > 0.0:
            centres[j] = pos[j] + _combine(new, lever)


_EYE = np.eye(3)


def _cross_matrix(v: NDArray) -> NDArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _combine(columns: list[NDArray], weights: NDArray) -> NDArray:
    """``sum_m weights[m] * columns[m]`` over the non-zero weights, (3, T)."""
    terms = [weights[m] * columns[m] for m in range(3) if weights[m] != 0.0]
    if not terms:
        return np.zeros_like(columns[0])
    out = terms[0]
    for term in terms[1:]:
        if out.shape == term.shape or term.shape[1] == 1:
            out += term
        else:  # a still (3, 1) column and a moving (3, T) one
            out = out + term
    return out
