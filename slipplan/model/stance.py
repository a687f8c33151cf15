"""The paper's leg model (section 3, eq. 7-15), in 3D and on sloped ground.

The robot is a point mass at the hip (the COM, as in the paper) standing on one or two point
feet. Each leg is telescopic, so each foot can only push along its leg axis, foot -> COM. The
axial leg forces ``lambda_i >= 0`` (N) solve the force balance::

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

Hip offsets in :class:`~slipplan.model.robot.RobotParams` are not used here: the leg runs from the
foot to the COM, as in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array, check_range
from slipplan.errors import ParameterError
from slipplan.model.robot import RobotParams

__all__ = ["LegAxis", "StanceCheck", "check_stance", "leg_axis", "unit_normals"]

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


def unit_normals(name: str, normal: ArrayLike, shape: tuple[int, ...]) -> NDArray:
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
    feet_m: ArrayLike,
    com_m: ArrayLike,
    mu: ArrayLike,
    normal: ArrayLike = (0.0, 0.0, 1.0),
    *,
    robot: RobotParams | None = None,
    com_acc_mps2: ArrayLike = (0.0, 0.0, 0.0),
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
    load = robot.mass_kg * (acc + np.array([0.0, 0.0, robot.gravity_mps2]))
    load = np.broadcast_to(load, (*lead, 3))
    legs = leg_axis(_xyz(leg), _xyz(nrm), mu_b, _xyz(load))
    force = np.stack(legs.force_n, axis=-1)
    angle_to_normal = np.arctan2(legs.tangential_m, legs.normal_m)
    stick = legs.margin_rad > 0.0
    return StanceCheck(
        leg_m=leg,
        leg_length_m=legs.length_m,
        alpha_rad=np.pi / 2 - angle_to_normal,
        angle_to_normal_rad=angle_to_normal,
        force_n=force,
        weight_share_n=force[..., 2],
        axial_force_n=legs.axial_n,
        normal_force_n=legs.normal_force_n,
        tangential_force_n=legs.tangential_force_n,
        ratio=legs.ratio,
        utilisation=legs.ratio / mu_b,
        angle_margin_rad=legs.margin_rad,
        stick=stick,
        leg_in_range=(legs.length_m >= robot.leg_min_m) & (legs.length_m <= robot.leg_max_m),
        residual_n=legs.residual_n,
        balanced=legs.residual_n <= 1e-9 * np.linalg.norm(load, axis=-1),
        all_stick=np.all(stick, axis=-1),
    )


def _xyz(vectors: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    return vectors[..., 0], vectors[..., 1], vectors[..., 2]


class LegAxis(NamedTuple):
    """Per-foot figures of :func:`leg_axis`, shape (..., n) unless noted."""

    length_m: NDArray
    normal_m: NDArray  # leg . n
    tangential_m: NDArray  # length of the leg's part in the surface plane
    margin_rad: NDArray
    ratio: NDArray
    axial_n: NDArray
    force_n: tuple[NDArray, NDArray, NDArray]  # x, y, z components
    normal_force_n: NDArray
    tangential_force_n: NDArray
    residual_n: NDArray  # (...)


Vec3 = tuple[NDArray, NDArray, NDArray]


def leg_axis(
    leg_m: Vec3, normal: Vec3, mu: NDArray, load_n: Vec3, support: NDArray | None = None
) -> LegAxis:
    """The arithmetic of :func:`check_stance` on validated inputs, one array per coordinate.

    Args:
        leg_m: x, y, z of the foot -> COM vectors, (..., n) each (n = 1 or 2), m.
        normal: x, y, z of the unit surface normals, (..., n) each.
        mu: Friction coefficients, (..., n).
        load_n: x, y, z of ``m (g_vec + a)``, (...) each, N.
        support: Feet in the force balance (..., 2) (two feet only); default all. A foot
            outside it carries nothing (force +0) and a sample without one has residual 0.
    """
    lx, ly, lz = leg_m
    nx, ny, nz = normal
    length = np.sqrt(lx * lx + ly * ly + lz * lz)
    degenerate = length < _MIN_LEG_M  # COM on the foot: no leg direction, no force

    # Geometry of each leg relative to its surface: normal part c, in-plane part t.
    c = lx * nx + ly * ny + lz * nz
    tx, ty, tz = lx - c * nx, ly - c * ny, lz - c * nz
    t = np.sqrt(tx * tx + ty * ty + tz * tz)
    margin = np.arctan2(mu * c - t, c + mu * t)
    upward = c > 0.0
    if np.all(upward):  # the same numbers as the general branch, fewer array passes
        ratio = t / c
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(upward, t / np.where(upward, c, 1.0), np.inf)

    # Force balance along the legs (non-negative least squares).
    if np.any(degenerate):
        safe = np.where(degenerate, 1.0, length)
        units: Vec3 = (
            np.where(degenerate, 0.0, lx / safe),
            np.where(degenerate, 0.0, ly / safe),
            np.where(degenerate, 0.0, lz / safe),
        )
    else:
        units = (lx / length, ly / length, lz / length)
    lam = _axial_forces(units, load_n, support)
    force = tuple(lam * u for u in units)
    if support is not None:
        force = tuple(np.where(support, f, 0.0) for f in force)
    total = force if lam.shape[-1] == 1 else tuple(f[..., 0:1] + f[..., 1:2] for f in force)
    rx, ry, rz = (g - f[..., 0] for g, f in zip(load_n, total, strict=True))
    residual = np.sqrt(rx * rx + ry * ry + rz * rz)
    if support is not None:
        residual = np.where(support[..., 0] | support[..., 1], residual, 0.0)
    fx, fy, fz = force
    f_n = fx * nx + fy * ny + fz * nz
    ftx, fty, ftz = fx - f_n * nx, fy - f_n * ny, fz - f_n * nz
    f_t = np.sqrt(ftx * ftx + fty * fty + ftz * ftz)
    return LegAxis(length, c, t, margin, ratio, lam, force, f_n, f_t, residual)


def _axial_forces(units: Vec3, load: Vec3, support: NDArray | None) -> NDArray:
    """Non-negative least squares ``min |load - sum_i lam_i u_i|, lam >= 0`` for 1 or 2 legs.

    Exact active-set enumeration: the unconstrained two-leg solution when both forces are
    non-negative (it is then optimal), otherwise the better single-leg solution
    ``lam_i = max(0, u_i . load)``. With ``support``, a sample with one foot in it takes that
    foot's single-leg solution, and one with none carries nothing.
    """
    ux, uy, uz = units
    gx, gy, gz = (g[..., None] for g in load)
    proj = ux * gx + uy * gy + uz * gz  # u_i . load, (..., n)
    single = np.maximum(proj, 0.0)
    if ux.shape[-1] == 1:
        return single
    u1 = ux[..., 0], uy[..., 0], uz[..., 0]
    u2 = ux[..., 1], uy[..., 1], uz[..., 1]
    cos12 = u1[0] * u2[0] + u1[1] * u2[1] + u1[2] * u2[2]
    det = 1.0 - cos12 * cos12
    ok = det > _PARALLEL_DET
    safe = det if np.all(ok) else np.where(ok, det, 1.0)
    p1, p2 = proj[..., 0], proj[..., 1]
    s1, s2 = single[..., 0], single[..., 1]
    lam1 = (p1 - cos12 * p2) / safe
    lam2 = (p2 - cos12 * p1) / safe
    pair_ok = ok & (lam1 >= 0.0) & (lam2 >= 0.0)
    use1 = _norm3(load, s1, u1) <= _norm3(load, s2, u2)
    out = np.empty(ux.shape)
    out[..., 0] = np.where(pair_ok, lam1, np.where(use1, s1, 0.0))
    out[..., 1] = np.where(pair_ok, lam2, np.where(use1, 0.0, s2))
    if support is not None:
        both = support[..., 0] & support[..., 1]
        out = np.where(both[..., None], out, np.where(support, single, 0.0))
    return out


def _norm3(load: Vec3, lam: NDArray, unit: Vec3) -> NDArray:
    """``|load - lam * unit|``."""
    dx, dy, dz = (g - lam * u for g, u in zip(load, unit, strict=True))
    return np.sqrt(dx * dx + dy * dy + dz * dz)
