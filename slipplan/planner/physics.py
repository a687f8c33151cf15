"""Reusable physics of the planner as named :class:`casadi.Function` objects (SX).

* ``dynamics_step``: exact integration of a point mass over one interval with a constant
  acceleration: ``c+ = c + v dt + a dt^2 / 2``, ``v+ = v + a dt``.
* ``leg_length_sq``: squared distance hip -> ankle, the hip being ``com + hip_offset`` and the
  ankle ``foot + ankle_height * n`` (the caller passes the ankle point).
* ``cone_leg_axis``: the leg-axis friction cone (eq. 15 generalised to a slope): the force
  along ``l = com - foot`` sticks when the angle between ``l`` and the surface normal ``n`` is
  below ``arctan(mu)``; in squared form ``mu^2 (l.n)^2 - |l - (l.n) n|^2 >= 0`` with
  ``l.n >= 0``, normalised by ``scale^2``.
* ``cone_force``: the Coulomb cone of eq. 4 on a free force ``f``:
  ``mu^2 (f.n)^2 - |f - (f.n) n|^2 >= 0`` with ``f.n >= 0``.
* ``moment``: the moment of a force ``f`` applied at ``foot`` about the COM, ``(foot - com) x f``.
* ``sole_point``: a point of a sole given in the sole's frame, ``foot + a t_x + b t_y``, where
  ``t_x`` is the world x axis projected on the surface (the heading of the soles, as
  :func:`slipplan.geometry.surface_frame` with yaw 0) and ``t_y = n x t_x``.
* ``wrench_moment``: the moment about the COM of a contact wrench, a force ``f`` at the centre
  of pressure ``p`` and a moment ``tau`` about the sole normal there:
  ``(p - com) x f + tau n``.
* ``torsion_cone``: friction with a yaw moment (the wrench model's bound, see
  :mod:`slipplan.planner.contact_model`): ``|f_t| + |t| <= mu f_n`` written as the smooth
  rows ``mu f_n - t >= 0``, ``mu f_n + t >= 0``, ``(mu f_n - t)^2 - |f_t|^2 >= 0`` and
  ``(mu f_n + t)^2 - |f_t|^2 >= 0``; with ``t = 0`` it is ``cone_force``.

The squared forms keep the gradients finite where the tangential force is zero (the plain norm
``|f_t|`` has a NaN gradient there).
"""

from __future__ import annotations

from functools import cache

import casadi

from slipplan.model.sole_friction import soft_finger_rows


@cache
def dynamics_step() -> casadi.Function:
    """``(c, v, a, dt) -> (c_next, v_next)``, 3-vectors in m, m/s, m/s^2 and dt in s."""
    c, v, a = (casadi.SX.sym(n, 3) for n in ("c", "v", "a"))
    dt = casadi.SX.sym("dt")
    return casadi.Function(
        "dynamics_step",
        [c, v, a, dt],
        [c + v * dt + a * (dt**2 / 2), v + a * dt],
        ["c_m", "v_mps", "a_mps2", "dt_s"],
        ["c_next_m", "v_next_mps"],
    )


@cache
def leg_length_sq() -> casadi.Function:
    """``(com, hip_offset, ankle) -> |com + hip_offset - ankle|^2`` (m^2)."""
    com, offset, ankle = (casadi.SX.sym(n, 3) for n in ("com", "offset", "ankle"))
    d = com + offset - ankle
    return casadi.Function(
        "leg_length_sq",
        [com, offset, ankle],
        [casadi.dot(d, d)],
        ["com_m", "hip_offset_m", "ankle_m"],
        ["length_sq_m2"],
    )


def _cone(vector: casadi.SX, normal: casadi.SX, mu: casadi.SX) -> tuple[casadi.SX, casadi.SX]:
    along = casadi.dot(vector, normal)
    tangential_sq = casadi.dot(vector, vector) - along**2
    return along, mu**2 * along**2 - tangential_sq


@cache
def cone_leg_axis() -> casadi.Function:
    """``(com, foot, n, mu, scale) -> (l.n / scale, cone / scale^2)``; both must be >= 0."""
    com, foot, n = (casadi.SX.sym(k, 3) for k in ("com", "foot", "n"))
    mu, scale = casadi.SX.sym("mu"), casadi.SX.sym("scale")
    along, cone = _cone(com - foot, n, mu)
    return casadi.Function(
        "cone_leg_axis",
        [com, foot, n, mu, scale],
        [along / scale, cone / scale**2],
        ["com_m", "foot_m", "normal", "mu", "scale_m"],
        ["normal_part", "cone"],
    )


@cache
def cone_force() -> casadi.Function:
    """``(f, n, mu) -> (f.n, cone)`` for a (normalised) force ``f``; both must be >= 0."""
    f, n = casadi.SX.sym("f", 3), casadi.SX.sym("n", 3)
    mu = casadi.SX.sym("mu")
    along, cone = _cone(f, n, mu)
    return casadi.Function(
        "cone_force", [f, n, mu], [along, cone], ["force", "normal", "mu"], ["normal_part", "cone"]
    )


@cache
def moment() -> casadi.Function:
    """``(com, foot, f) -> (foot - com) x f``."""
    com, foot, f = (casadi.SX.sym(k, 3) for k in ("com", "foot", "f"))
    return casadi.Function(
        "moment",
        [com, foot, f],
        [casadi.cross(foot - com, f)],
        ["com_m", "foot_m", "force"],
        ["moment"],
    )


@cache
def sole_point() -> casadi.Function:
    """``(foot, n, a, b) -> foot + a t_x + b t_y`` (m): the point ``(a, b)`` of the sole frame
    (x along the world x axis projected on the surface of unit normal ``n``, y = n x x)."""
    foot, n = casadi.SX.sym("foot", 3), casadi.SX.sym("n", 3)
    a, b = casadi.SX.sym("a"), casadi.SX.sym("b")
    ex = casadi.DM([1.0, 0.0, 0.0])
    tx = ex - n * casadi.dot(ex, n)
    tx = tx / casadi.norm_2(tx)
    ty = casadi.cross(n, tx)
    return casadi.Function(
        "sole_point",
        [foot, n, a, b],
        [foot + a * tx + b * ty],
        ["foot_m", "normal", "x_m", "y_m"],
        ["point_m"],
    )


@cache
def wrench_moment() -> casadi.Function:
    """``(com, cop, n, f, tau) -> (cop - com) x f + tau n``: the moment about the COM of a
    force ``f`` at the centre of pressure ``cop`` with the moment ``tau`` about the normal."""
    com, cop, n, f = (casadi.SX.sym(k, 3) for k in ("com", "cop", "n", "f"))
    tau = casadi.SX.sym("tau")
    return casadi.Function(
        "wrench_moment",
        [com, cop, n, f, tau],
        [casadi.cross(cop - com, f) + tau * n],
        ["com_m", "cop_m", "normal", "force", "yaw_moment"],
        ["moment"],
    )


@cache
def torsion_cone() -> casadi.Function:
    """``(f, n, mu, t) -> (f.n, linear rows (2), squared rows (2))``, all >= 0 exactly when
    ``|f_t| + |t| <= mu f_n`` (``t``: the yaw moment over the bound's radius, in the units of
    ``f``): the soft-finger bound shared with the verification,
    :func:`slipplan.model.sole_friction.soft_finger_rows`."""
    f, n = casadi.SX.sym("f", 3), casadi.SX.sym("n", 3)
    mu, t = casadi.SX.sym("mu"), casadi.SX.sym("t")
    along = casadi.dot(f, n)
    reach, squared = soft_finger_rows(along, casadi.dot(f, f) - along**2, mu, t)
    return casadi.Function(
        "torsion_cone",
        [f, n, mu, t],
        [along, casadi.vertcat(*reach), casadi.vertcat(*squared)],
        ["force", "normal", "mu", "torsion"],
        ["normal_part", "linear", "cone"],
    )
