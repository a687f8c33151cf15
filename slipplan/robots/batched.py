"""Forward kinematics of many configurations at once (numpy), from a pinocchio model.

Used by :mod:`slipplan.verification.kinematics` to place whole joint trajectories: one pass of array
operations per joint for all samples instead of one pinocchio call per sample.
"""

from __future__ import annotations

import threading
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

    The moving bodies' and joints' arrays are also given stacked (the same memory: the tuples'
    (3, T) arrays of a moving body are views of its stack), so that a consumer slices all of
    them at once instead of gathering them one by one.

    Attributes:
        centre_m: Each body's COM, (3, T) or (3, 1) arrays, m.
        rotation: Each body's rotation as its three columns, (3, T) or (3, 1) arrays each.
        axes: Each joint's axis, (3, T) or (3, 1) arrays of unit vectors.
        still: Per body, whether it is still relative to the root (K,) bool.
        still_joints: Per joint, whether it and its ancestors keep their angles (J,) bool.
        moving_centre_m: The moving bodies' COMs (K_moving, 3, T), m, in body order.
        moving_rotation: Their rotations (K_moving, 3, 3, T): ``[k, m, i]`` is component i
            of column m.
        moving_axes: The moving joints' axes (J_moving, 3, T), in joint order.
    """

    centre_m: tuple[NDArray, ...]
    rotation: tuple[tuple[NDArray, NDArray, NDArray], ...]
    axes: tuple[NDArray, ...]
    still: NDArray
    still_joints: NDArray
    moving_centre_m: NDArray
    moving_rotation: NDArray
    moving_axes: NDArray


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
        self._workspace = threading.local()  # with_bodies(scratch=True): per thread
        #: Each joint's body COM in its frame (J, 3), m, and its mass (J,), kg.
        self._lever = np.array([item[5] for item in self.joints]).reshape(-1, 3)
        self._mass = np.array([item[6] for item in self.joints])
        self.frames = []
        for name in frames:
            frame = model.frames[nao.frame_id(name)]
            self.frames.append((int(frame.parentJoint), frame.placement.homogeneous.copy()))

    def __call__(self, q: NDArray) -> tuple[NDArray, NDArray]:
        """COM (T, 3) and frame poses (T, F, 4, 4) in the root frame for configurations q."""
        com, soles, _, _, _, _ = self._tree(q)
        return com, soles

    def with_bodies(
        self, q: NDArray, *, scratch: bool = False
    ) -> tuple[NDArray, NDArray, BodyKinematics]:
        """:meth:`__call__` and the :class:`BodyKinematics` of the same pass.

        With ``scratch`` the moving bodies' arrays are written into this object's workspace
        of the calling thread, reused from one call to the next of the same shape (so the
        next such call in that thread overwrites them): for a caller that is done with the
        bodies before it calls again (:func:`slipplan.verification.centroidal.placed_wrench`).
        The COM and frame poses are new arrays either way. Reusing the few MB of the stacks
        saves their fresh pages: after the IK a verification of every joint moving took
        about 1,000 minor page faults per call with new stacks, none with the workspace.
        """
        com, soles, cols, centres, still, stacks = self._tree(q, scratch)
        n = q.shape[0]

        def full(x: NDArray, keep: bool) -> NDArray:  # a moving body's (3, 1) part: a view
            return x if keep or x.shape[1] == n else np.broadcast_to(x, (3, n))

        body_still = np.array([still[joint] for joint in self.bodies], dtype=bool)
        centre = tuple(full(centres[j], still[j]) for j in self.bodies)
        rotation = tuple(
            (full(cols[j][0], still[j]), full(cols[j][1], still[j]), full(cols[j][2], still[j]))
            for j in self.bodies
        )
        joints_still = np.array([still[j] for j in range(2, len(self.joints) + 2)], dtype=bool)
        rot, cen, slots = stacks
        moving = np.flatnonzero(~joints_still)
        axis_ids = np.array([self.joints[j][2] for j in moving], dtype=np.intp)
        moving_axes = self._buffer(scratch, "axes", (moving.size, 3, n))
        flat = rot.reshape(-1, 3, n)  # (slot, column) rows
        np.take(flat, 3 * slots[moving] + np.maximum(axis_ids, 0), axis=0, out=moving_axes)
        for r in np.flatnonzero(axis_ids < 0).tolist():  # an unaligned axis: R a
            j = int(moving[r]) + 2
            unaligned = self._axes[j - 2]
            if unaligned is not None:
                moving_axes[r] = _combine(cols[j], unaligned)
        axes = tuple(
            moving_axes[r]
            if not still[j + 2]
            else (cols[j + 2][item[2]] if axis is None else _combine(cols[j + 2], axis))
            for j, (item, axis, r) in enumerate(
                zip(self.joints, self._axes, np.cumsum(~joints_still) - 1, strict=True)
            )
        )
        n_bodies = int(np.sum(~body_still))  # the moving massive joints fill the first slots
        return (
            com,
            soles,
            BodyKinematics(
                centre,
                rotation,
                axes,
                body_still,
                joints_still,
                cen[:n_bodies],
                rot[:n_bodies],
                moving_axes,
            ),
        )

    def _tree(
        self, q: NDArray, scratch: bool = False
    ) -> tuple[NDArray, NDArray, dict, dict, dict, tuple[Any, ...]]:
        """COM, frame poses, every joint's rotation columns and each massive body's COM, as
        (3, T) arrays, and which joints are still relative to the root (their arrays and
        those of their bodies are (3, 1), read-only: computed once for the last still
        configuration, :meth:`_still_part`, and broadcast where they meet moving ones).
        Last, the moving joints' stacks: rotations (M, 3, 3, T), the massive ones' COMs
        (M_massive, 3, T) and each joint's slot in them (J,) (the massive joints first, in
        joint order; the dicts' moving arrays are views of these)."""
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
        # the moving joints' rotations and COMs written into stacks: the massive ones first
        massive = [j for j in moving if self.joints[j][-1] > 0.0]
        slots = np.zeros(len(self.joints), dtype=np.intp)
        slots[massive + [j for j in moving if self.joints[j][-1] <= 0.0]] = np.arange(len(moving))
        rot = self._buffer(scratch, "rotation", (len(moving), 3, 3, n))
        origin = self._buffer(scratch, "origin", (len(moving), 3, n))
        cen = self._buffer(scratch, "centre", (len(massive), 3, n))
        if moving:
            rows = np.ascontiguousarray(angles[:, moving].T)
            cosines, sines = np.cos(rows), np.sin(rows)
            for r, j in enumerate(moving):
                s = int(slots[j])
                self._joint(j + 2, cosines[r], sines[r], cols, pos, centres, rot[s], origin[s])
        # the moving bodies' COMs, origin + R lever, all at once, and their mass moment
        np.einsum("kmit,km->kit", rot[: len(massive)], self._lever[massive], out=cen)
        cen += origin[: len(massive)]
        for k, j in enumerate(massive):  # the COM sum in joint order, as ever
            centres[j + 2] = cen[k]
            com += self._mass[j] * cen[k]
        soles = np.zeros((n, len(self.frames), 4, 4))
        for f, (joint, placement) in enumerate(self.frames):
            c = cols[joint]
            for m in range(3):
                soles[:, f, :3, m] = _combine(c, placement[:3, m]).T
            soles[:, f, :3, 3] = (pos[joint] + _combine(c, placement[:3, 3])).T
            soles[:, f, 3, 3] = 1.0
        return (com / self.total_mass).T, soles, cols, centres, still, (rot, cen, slots)

    def _buffer(self, scratch: bool, name: str, shape: tuple[int, ...]) -> NDArray:
        """A new array of ``shape``, or with ``scratch`` this thread's workspace array
        ``name`` (reused while its shape stays the same)."""
        if not scratch:
            return np.empty(shape)
        space = self._workspace.__dict__
        array = space.get(name)
        if array is None or array.shape != shape:
            array = space[name] = np.empty(shape)
        return array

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
        self,
        j: int,
        cq: NDArray,
        sq: NDArray,
        cols: dict,
        pos: dict,
        centres: dict,
        rot: NDArray | None = None,
        origin: NDArray | None = None,
    ) -> None:
        """Joint ``j``'s rotation columns, origin and body COM (pinocchio id ``j``) from its
        parent's, with ``cos q`` and ``sin q`` (T,) or (1,), into the dicts; with ``rot``
        (3, 3, T) and ``origin`` (3, T) the columns and the origin are written into them and
        the COM is left to the caller."""
        _, parent, axis_id, k1, offset, lever, mass = self.joints[j - 2]
        c_par, p_par = cols[parent], pos[parent]
        if axis_id >= 0:  # R @ rot_axis(q): the two other columns turn
            a, b = (axis_id + 1) % 3, (axis_id + 2) % 3
            if rot is None:
                new = list(c_par)
                new[a] = cq * c_par[a] + sq * c_par[b]
                new[b] = cq * c_par[b] - sq * c_par[a]
            else:
                new = [rot[0], rot[1], rot[2]]
                new[axis_id][...] = c_par[axis_id]
                np.multiply(cq, c_par[a], out=new[a])
                new[a] += sq * c_par[b]
                np.multiply(cq, c_par[b], out=new[b])
                new[b] -= sq * c_par[a]
        else:  # Rodrigues: R M with M = I + s K + (1 - c) K^2, (3, 3, T)
            turn = _EYE[:, :, None] + k1[:, :, None] * sq + (k1 @ k1)[:, :, None] * (1.0 - cq)
            new = [
                c_par[0] * turn[0, m] + c_par[1] * turn[1, m] + c_par[2] * turn[2, m]
                for m in range(3)
            ]
            if rot is not None:
                rot[...] = new
                new = [rot[0], rot[1], rot[2]]
        cols[j] = new
        if origin is not None:
            pos[j] = np.add(p_par, _combine(c_par, offset), out=origin)
            return
        pos[j] = p_par + _combine(c_par, offset)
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
