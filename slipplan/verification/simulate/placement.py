"""Placing the first posture of a replay on the terrain, and refusing one that does not stand.

The robot's first stance sole is put flat on the terrain at the anchor, with the heading's frame
of :func:`slipplan.geometry.surface_frame` (the one :func:`slipplan.verification.verify.verify`
places it with). The other stance sole must then stand too (within :data:`START_GAP_TOL_M` and
:data:`START_TILT_TOL_RAD`) and the COM must lie over the support polygon.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from slipplan.errors import ParameterError
from slipplan.geometry import SIDES, surface_frame
from slipplan.verification.simulate.model import SOLE_HALF_SIZE_M, SimModel

if TYPE_CHECKING:
    from mujoco import MjData

    from slipplan.terrain import Terrain

__all__ = ["START_GAP_TOL_M", "START_TILT_TOL_RAD", "place"]

#: A sole of the first posture counts as standing within this gap to the terrain (m) ...
START_GAP_TOL_M = 5e-3
#: ... and this tilt from the terrain's normal (rad, 3 degrees).
START_TILT_TOL_RAD = math.radians(3.0)


def _mat_to_quat(rot: NDArray) -> NDArray:
    import mujoco

    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    return quat


def place(
    sim: SimModel,
    data: MjData,
    q0: NDArray,
    stance: NDArray,
    terrain: Terrain,
    anchor_xy: NDArray,
    anchor_yaw: float,
) -> None:
    """Put the first posture ``q0`` on the terrain (the free joint's qpos of ``data``).

    Args:
        sim: The compiled model.
        data: MuJoCo data of ``sim.model``; its qpos is set.
        q0: Actuated joint angles of the first posture (rad), in ``sim.joint_names`` order.
        stance: Contact flags [left, right] of the first sample; the first stance sole is the
            anchor.
        terrain: The terrain (heights and normals).
        anchor_xy: World (x, y) of the anchor sole (m).
        anchor_yaw: Heading of the anchor sole (rad), its frame :func:`~slipplan.geometry.
            surface_frame` on the terrain's normal there.

    Raises:
        ParameterError: The posture does not stand: a stance sole more than
            :data:`START_GAP_TOL_M` from the terrain or tilted more than
            :data:`START_TILT_TOL_RAD`, or the COM outside the stance soles' support polygon.
    """
    import mujoco

    m = sim.model
    data.qpos[:] = 0.0
    data.qpos[3] = 1.0
    data.qpos[sim.qpos_adr] = q0
    mujoco.mj_kinematics(m, data)
    anchor = 0 if stance[0] else 1
    body = sim.sole_body[anchor]
    p_s, r_s = data.xpos[body].copy(), data.xmat[body].reshape(3, 3).copy()
    z = float(np.asarray(terrain.height(anchor_xy[0], anchor_xy[1])).ravel()[0])
    normal = np.asarray(terrain.normal(anchor_xy[0], anchor_xy[1]), dtype=float).reshape(3)
    r_target = surface_frame(normal, anchor_yaw)  # the verifier's frame of a sole
    r_base = r_target @ r_s.T
    p_base = np.array([anchor_xy[0], anchor_xy[1], z]) - r_base @ p_s
    data.qpos[0:3] = p_base
    data.qpos[3:7] = _mat_to_quat(r_base)
    mujoco.mj_kinematics(m, data)
    mujoco.mj_comPos(m, data)
    corners = []
    hx, hy = SOLE_HALF_SIZE_M
    for i in (0, 1):
        if not stance[i]:
            continue
        g = sim.sole_geom[i]
        centre, rot = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)
        for sx in (-1, 1):
            for sy in (-1, 1):
                corners.append((centre + rot @ np.array([sx * hx, sy * hy, 0.0]))[:2])
        sole = data.xpos[sim.sole_body[i]]
        ground = float(np.asarray(terrain.height(sole[0], sole[1])).ravel()[0])
        n_i = np.asarray(terrain.normal(sole[0], sole[1]), dtype=float).reshape(3)
        gap = float(sole[2] - ground)
        tilt = math.acos(min(1.0, float(data.xmat[sim.sole_body[i]].reshape(3, 3)[:, 2] @ n_i)))
        if abs(gap) > START_GAP_TOL_M or tilt > START_TILT_TOL_RAD:
            raise ParameterError(
                "trajectory (first posture)",
                f"{SIDES[i]} sole {gap * 1e3:+.1f} mm from the floor, tilted "
                f"{math.degrees(tilt):.1f} deg",
                f"a standing posture: every stance sole on the terrain within "
                f"{START_GAP_TOL_M * 1e3:g} mm and {math.degrees(START_TILT_TOL_RAD):g} deg",
            )
    com = data.subtree_com[m.body("torso").id][:2]
    if not _inside_hull(np.array(corners), com):
        raise ParameterError(
            "trajectory (first posture)",
            f"COM at ({com[0]:.3f}, {com[1]:.3f}) m",
            "a standing posture: the COM above the support polygon of the stance soles",
        )


def _inside_hull(points: NDArray, p: NDArray) -> bool:
    """Whether ``p`` lies in the convex hull of 2-D ``points`` (monotone chain)."""
    pts = sorted(map(tuple, points))

    def cross(o: Any, a: Any, b: Any) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[Any] = []
    upper: list[Any] = []
    for pt in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], pt) <= 0:
            lower.pop()
        lower.append(pt)
    for pt in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], pt) <= 0:
            upper.pop()
        upper.append(pt)
    hull = lower[:-1] + upper[:-1]
    return all(cross(hull[i], hull[(i + 1) % len(hull)], p) >= 0 for i in range(len(hull)))
