"""The paper's leg model (section 3, eq. 7-15), in 3D and on sloped ground.

The robot is a point mass at the hip (the COM, as in the paper) standing on one or two point
feet. Each leg is telescopic, so each foot can only push along its leg axis, foot -> COM. The
axial leg forces ``lambda_i >= 0`` (N) solve the force balance

    sum_i lambda_i * u_i = m * (g_vec + a),      u_i = (com - foot_i) / |com - foot_i|,

where ``g_vec = (0, 0, g)`` is the support force that cancels gravity and ``a`` the COM
acceleration. Two unknowns and three equations: the balance is solved by non-negative least
squares (exact active-set enumeration) and its residual is reported; it is zero exactly when
the COM's horizontal projection lies on the segment between the feet (one foot: above it), as
the paper requires in its step 3.

Weight shares (lever rule). In the paper's 2D setting (feet at x = 0 and x = D, COM at x = d1,
height h, d2 = D - d1) the balance gives ``G1 = G * d2 / D`` and ``G2 = G * d1 / D``: the foot
*nearer* the COM carries *more* weight. The paper's eq. 8 writes ``G_{1,2} = G d_{1,2} / D``,
which swaps the indices; this module implements the correct statics (``weight_share_n`` is the
vertical component of each foot's reaction).

Stick condition (eq. 15 generalised). Because the reaction of foot i lies along its leg, its
tangential/normal ratio is the tangent of the angle between the leg and the surface normal
``n_i``, whatever the load. The foot sticks when that angle is below the friction angle
``arctan(mu)``; on flat ground this is the paper's ``arctan(1/mu) < alpha`` (alpha = the leg's
angle to the surface). With ``t`` = length of the leg's component in the surface plane and
``c = leg . n`` its normal component, the decision is made in product form

    stick  <=>  mu * c > t          (float64, strict),

and ``angle_margin_rad = atan2(mu*c - t, c + mu*t) = arctan(mu) - angle_to_normal`` has
exactly the sign of ``mu*c - t``. **Boundary:** a leg exactly on the cone's edge
(``mu * c == t``, margin 0, utilisation 1) is the limiting state between stick and slip and is
counted as SLIP, as the paper's strict ``<`` demands. A leg at or below the surface plane
(``c <= 0``) never sticks. A foot the balance leaves unloaded is still judged by its leg
direction (eq. 15 does not depend on the load); ``ratio`` is then the ratio it would have under
any load. A COM on a foot (zero leg) is degenerate: that foot carries nothing, is out of its
leg range and does not stick.

Hip offsets in :class:`~slipplan.robot.RobotParams` are not used here: the leg runs from the
foot to the COM, as in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan._validate import as_float_array, check_range
from slipplan.errors import ParameterError
from slipplan.robot import RobotParams

__all__ = ["StanceCheck", "check_stance", "unit_normals"]

#: Legs shorter than this (m) are degenerate: the COM sits on the foot.
_MIN_LEG_M = 1e-12
#: Gram determinant below which the two legs are treated as parallel in the force solve.
_PARALLEL_DET = 1e-14


@dataclass(frozen=True)
class StanceCheck:
    """Result of :func:`check_stance`; arrays broadcast over the leading dimensions ``...``.

    Attributes:
        leg_m: Leg vectors foot -> COM, (..., n, 3), m.
        leg_length_m: Leg lengths, (..., n), m.
        alpha_rad: Angle between each leg and the surface plane, (..., n), rad.
        angle_to_normal_rad: Angle between each leg and the surface normal, (..., n), rad.
        force_n: Ground reaction on the robot at each foot (along its leg), (..., n, 3), N.
        weight_share_n: Vertical component of each reaction (lever rule), (..., n), N.
        axial_force_n: Compressive leg force lambda_i, (..., n), N.
        normal_force_n: Reaction component along the surface normal, (..., n), N.
        tangential_force_n: Magnitude of the reaction in the surface plane, (..., n), N.
        ratio: Tangential/normal ratio of the leg direction, equal to f_t/f_n for a loaded
            foot; ``inf`` when the leg is at or below the surface plane, (..., n).
        utilisation: ``ratio / mu``; below 1 sticks, (..., n).
        angle_margin_rad: ``arctan(mu) - angle_to_normal`` (= ``alpha - arctan(1/mu)`` on
            flat ground); positive sticks, (..., n), rad.
        stick: ``angle_margin_rad > 0`` (strict; the cone edge counts as slip), (..., n).
        leg_in_range: ``leg_min_m <= leg_length_m <= leg_max_m`` (closed), (..., n).
        residual_n: Norm of the force-balance residual, (...), N.
        balanced: ``residual_n <= 1e-9 * m * |g + a|`` (the legs can carry the load), (...).
        all_stick: Every foot sticks, (...).
    """

    leg_m: NDArray
    leg_length_m: NDArray
    alpha_rad: NDArray
    angle_to_normal_rad: NDArray
    force_n: NDArray
    weight_share_n: NDArray
    axial_force_n: NDArray
    normal_force_n: NDArray
    tangential_force_n: NDArray
    ratio: NDArray
    utilisation: NDArray
    angle_margin_rad: NDArray
    stick: NDArray
    leg_in_range: NDArray
    residual_n: NDArray
    balanced: NDArray
    all_stick: NDArray


def unit_normals(name: str, normal: Any, shape: tuple[int, ...]) -> NDArray:
    """Validate surface normals, broadcast them to ``shape`` (..., 3) and normalise them.

    Raises:
        ParameterError: Not finite, wrong shape, not broadcastable, or of zero length.
    """
    arr = as_float_array(name, normal, shape=(3,))
    try:
        arr = np.broadcast_to(arr, shape)
    except ValueError as exc:
        raise ParameterError(
            name, f"<array shape {arr.shape}>", f"shape (3,) or broadcastable to {shape}"
        ) from exc
    norm = np.linalg.norm(arr, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise ParameterError(name, "a zero vector", "non-zero vectors (unit surface normals)")
    return arr / norm


def check_stance(
    feet_m: Any,
    com_m: Any,
    mu: Any,
    normal: Any = (0.0, 0.0, 1.0),
    *,
    robot: RobotParams | None = None,
    com_acc_mps2: Any = (0.0, 0.0, 0.0),
) -> StanceCheck:
    """Check a one- or two-foot stance with the paper's leg-axis model (eq. 7-15).

    Args:
        feet_m: Foot positions, (..., n_feet, 3) with n_feet 1 or 2, m (world frame, z up).
        com_m: COM (= hip) position, (..., 3), m.
        mu: Friction coefficient, > 0; scalar or (..., n_feet).
        normal: Surface normal under each foot, (3,) or (..., n_feet, 3); normalised here.
        robot: Mass, gravity and leg-length range; defaults to the paper's Table 1.
        com_acc_mps2: COM acceleration, (3,) or (..., 3), m/s^2 (zero: statics).

    Returns:
        A :class:`StanceCheck` with per-foot geometry, forces and margins.

    Raises:
        ParameterError: Non-finite input, wrong shapes or mu <= 0.
    """
    robot = RobotParams.paper() if robot is None else robot
    feet = as_float_array("feet_m", feet_m, shape=(None, 3))
    if feet.ndim < 2 or feet.shape[-2] not in (1, 2):
        raise ParameterError("feet_m", f"<array shape {feet.shape}>", "shape (..., 1 or 2, 3)")
    com = as_float_array("com_m", com_m, shape=(3,))
    acc = as_float_array("com_acc_mps2", com_acc_mps2, shape=(3,))
    mu_arr = check_range("mu", mu, 0.0, None, low_inclusive=False)
    n_feet = feet.shape[-2]
    nrm_in = as_float_array("normal", normal, shape=(3,))
    try:
        lead = np.broadcast_shapes(
            feet.shape[:-2],
            com.shape[:-1],
            acc.shape[:-1],
            mu_arr.shape[:-1],
            nrm_in.shape[:-2],
        )
        mu_b = np.broadcast_to(mu_arr, (*lead, n_feet))
    except ValueError as exc:
        raise ParameterError(
            "feet_m/com_m/mu/normal/com_acc_mps2",
            f"shapes {feet.shape}, {com.shape}, {mu_arr.shape}, {nrm_in.shape}, {acc.shape}",
            "leading dimensions that broadcast together (mu: scalar or (..., n_feet))",
        ) from exc
    leg = np.broadcast_to(com[..., None, :], (*lead, n_feet, 3)) - feet
    nrm = unit_normals("normal", nrm_in, leg.shape)
    length = np.sqrt(np.sum(leg * leg, axis=-1))
    degenerate = length < _MIN_LEG_M  # COM on the foot: no leg direction, no force

    # Geometry of each leg relative to its surface: normal part c, in-plane part t.
    c = np.sum(leg * nrm, axis=-1)
    tan_vec = leg - c[..., None] * nrm
    t = np.sqrt(np.sum(tan_vec * tan_vec, axis=-1))
    angle_to_normal = np.arctan2(t, c)
    margin = np.arctan2(mu_b * c - t, c + mu_b * t)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(c > 0.0, t / np.where(c > 0.0, c, 1.0), np.inf)

    # Force balance along the legs (non-negative least squares).
    load = robot.mass_kg * (acc + np.array([0.0, 0.0, robot.gravity_mps2]))
    load = np.broadcast_to(load, (*lead, 3))
    units = np.where(degenerate[..., None], 0.0, leg / np.where(degenerate, 1.0, length)[..., None])
    lam = _axial_forces(units, load)
    force = lam[..., None] * units
    residual = np.linalg.norm(load - np.sum(force, axis=-2), axis=-1)
    f_n = np.sum(force * nrm, axis=-1)
    f_t_vec = force - f_n[..., None] * nrm
    f_t = np.sqrt(np.sum(f_t_vec * f_t_vec, axis=-1))

    stick = margin > 0.0
    return StanceCheck(
        leg_m=leg,
        leg_length_m=length,
        alpha_rad=np.pi / 2 - angle_to_normal,
        angle_to_normal_rad=angle_to_normal,
        force_n=force,
        weight_share_n=force[..., 2],
        axial_force_n=lam,
        normal_force_n=f_n,
        tangential_force_n=f_t,
        ratio=ratio,
        utilisation=ratio / mu_b,
        angle_margin_rad=margin,
        stick=stick,
        leg_in_range=(length >= robot.leg_min_m) & (length <= robot.leg_max_m),
        residual_n=residual,
        balanced=residual <= 1e-9 * np.linalg.norm(load, axis=-1),
        all_stick=np.all(stick, axis=-1),
    )


def _axial_forces(units: NDArray, load: NDArray) -> NDArray:
    """Non-negative least squares ``min |load - sum_i lam_i u_i|, lam >= 0`` for 1 or 2 legs.

    Exact active-set enumeration: the unconstrained two-leg solution when both forces are
    non-negative (it is then optimal), otherwise the better single-leg solution
    ``lam_i = max(0, u_i . load)``.
    """
    proj = np.sum(units * load[..., None, :], axis=-1)  # u_i . load, (..., n)
    single = np.maximum(proj, 0.0)
    if units.shape[-2] == 1:
        return single
    u1, u2 = units[..., 0, :], units[..., 1, :]
    cos12 = np.sum(u1 * u2, axis=-1)
    det = 1.0 - cos12 * cos12
    ok = det > _PARALLEL_DET
    safe = np.where(ok, det, 1.0)
    lam1 = (proj[..., 0] - cos12 * proj[..., 1]) / safe
    lam2 = (proj[..., 1] - cos12 * proj[..., 0]) / safe
    pair_ok = ok & (lam1 >= 0.0) & (lam2 >= 0.0)
    res1 = np.linalg.norm(load - single[..., 0, None] * u1, axis=-1)
    res2 = np.linalg.norm(load - single[..., 1, None] * u2, axis=-1)
    use1 = res1 <= res2
    out = np.zeros(units.shape[:-1])
    out[..., 0] = np.where(pair_ok, lam1, np.where(use1, single[..., 0], 0.0))
    out[..., 1] = np.where(pair_ok, lam2, np.where(use1, 0.0, single[..., 1]))
    return out
