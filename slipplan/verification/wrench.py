"""Distribution of a total ground wrench over NAO's stance soles, and the foot labels.

Each stance sole ``s`` exerts on the robot a force ``f_s`` at a centre of pressure (CoP)
``q_s`` on its 160 x 88 mm rectangle and a yaw moment ``tau_s`` about the surface normal at the
CoP (the sole rectangle: :data:`slipplan.verification.sole.SOLE_BOX_M`; 100 mm ahead of
and 60 mm behind the sole point). Given the total wrench the motion needs
(:mod:`slipplan.verification.centroidal`: force ``F`` and moment ``M`` about the COM ``c``),
the program is::

    minimise    max_s |f_s,t| / (mu_s f_s,n)                     (the worst utilisation)
    subject to  sum_s f_s = F,   sum_s (q_s - c) x f_s + tau_s n = M
                q_s on sole s,   |tau_s| <= mu_s f_s,n kappa_s

with ``kappa_s`` the torsion radius of the sole at its CoP
(:func:`slipplan.verification.sole.torsion_radius_m`: equal loads at the corners of the largest
rectangle centred on the CoP, ``sqrt((a - |x|)^2 + (b - |y|)^2)``; zero at a corner). A sole
holds when the soft-finger bound the planner uses too holds,
``|f_t| + |tau| / kappa <= mu f_n`` (:mod:`slipplan.model.sole_friction`: sufficient for a
rigid sole, exact for pure sliding; the planner takes the smaller radius ``cop_margin_m``); it
is reported per sole as ``friction_utilisation``. Where it fails with the ZMP on the soles,
the exact test of :mod:`slipplan.verification.corner_wrench` (the sole's wrench as corner
forces in their cones; soles in one plane pool their corners) replaces it: that sample's
``friction_utilisation`` is then each sole's largest corner utilisation.

It is solved in closed form, all samples at once. With ``n`` the mean normal of the stance
soles and the normal split ``lambda`` (share of ``F_n = F.n`` on the first sole):

* The in-plane moments fix the combined CoP (the ZMP) ``z(lambda) = c + n x M_par / F_n +
  h(lambda) F_t / F_n`` (``h`` the soles' mean height below the COM along n, weighted by the
  split; linear in lambda). Both CoPs are put at the same offset ``delta(lambda)`` from their
  sole's centre, ``delta`` linear in lambda; each sole's four edge margins are linear in
  lambda, and lambda maximises the smallest of them (a one-dimensional max-min of linear
  functions, exact over its breakpoints). ``tip`` when even that margin is negative by more
  than the noise floor: :data:`UNBALANCED_FRACTION` of the COM height (the 2 % rule applied
  to the moment: 2 % of the load acting at the COM height); the CoPs are then clamped to the
  soles and the moment residual reported. That is the instant's condition; whether the
  robot tips is decided over time from ``edge_excess_m``
  (:func:`slipplan.verification.labels.tip_lift_m`: a CoP beyond an edge for a few
  milliseconds only rocks the sole).
* The forces are parallel: ``f_s = lambda_s F`` (tangential parts weighted by ``mu_s
  lambda_s`` when the soles' mu differ, with lambda moved towards the higher mu). For equal
  cones this is the unique optimum: the utilisation of the sum bounds that of the parts.
* The moment about n that remains at the ZMP goes to the yaw moments, shared in proportion to
  each sole's capacity. Beyond the capacity, in double support, the soles add an internal
  tangential couple (the smallest worst utilisation over its free component, by a golden section
  search; under the soft-finger bound such a sole slips); that sample is then ``exact = False``
  (an upper bound of the optimum). In single support the distribution is unique: a yaw need
  beyond capacity slips.

Labels per stance foot: **stick** (a distribution exists inside the cones with the CoPs on the
soles), **slip** (none inside the cones: the soft-finger utilisation at or above 1 and the
corner test's too; or the joints make the sole slide), **tip** (none with the CoPs on the
soles for long enough to lift a sole edge, :mod:`slipplan.verification.labels`). The
construction is
exact (the global optimum) where the soles' normals agree, their headings agree (the common
CoP offset), and the yaw need fits; elsewhere it is a feasible distribution, checked by its
residuals. ``tests/test_wrench_verify.py`` compares it with a brute-force search.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipplan.model.sole_friction import soft_finger_utilisation, twist_radius_m
from slipplan.verification.corner_wrench import judge_soles
from slipplan.verification.share import add_couple, max_min, towards
from slipplan.verification.sole import SOLE_CENTRE_M, SOLE_HALF_M, torsion_radius_m

__all__ = ["UNBALANCED_FRACTION", "Distribution", "distribute"]

#: A force-balance residual above this fraction of m|g + a| counts as unbalanced (and, with
#: the COM height as lever, a moment residual or a CoP beyond a sole edge: tip). The COM
#: acceleration is a second difference of the forward-kinematics COM: at 100 Hz a 10 um
#: wiggle of an IK that tracks the COM within 1 mm already reads as 0.1 m/s^2, 1 % of g, so
#: the threshold sits above that noise floor (planned, tracked walks stay below 1 %).
UNBALANCED_FRACTION = 0.02


@dataclass(frozen=True)
class Distribution:
    """A distribution of the total wrench over the stance soles (index 0 left, 1 right).

    Attributes:
        force_n: Force on the robot at each sole (T, 2, 3), N; zero off the ground.
        cop_m: Centre of pressure (T, 2, 3), m, world; the sole centre off the ground.
        yaw_moment_nm: Yaw moment about the normal at the CoP (T, 2), N m.
        utilisation: ``|f_t| / (mu f_n)`` per sole, its own normal (T, 2); NaN unloaded.
        yaw_utilisation: ``|tau| / (mu f_n kappa)`` (T, 2); NaN unloaded.
        cop_margin_m: Distance of the CoP to the nearest sole edge (T, 2), m, negative
            outside (before clamping); NaN off the ground.
        tip: No distribution with the CoPs on the soles (beyond the noise floor) (T,).
        exact: The distribution is the program's optimum (see the module docstring) (T,).
        residual_n: ``|F - sum f_s|`` (T,), N (non-zero where F points out of the ground).
        moment_residual_nm: ``|M - sum moments|`` about the COM (T,), N m.
        tip_tolerance_m: The noise floor of the CoP margin at each sample (T,), m.
        friction_utilisation: The soft-finger bound shared with the planner,
            ``(|f_t| + |tau| / kappa) / (mu f_n)`` per sole
            (:func:`slipplan.model.sole_friction.soft_finger_utilisation`; at or above 1 the
            sole slips) (T, 2); NaN unloaded. Where that bound fails with the ZMP on the soles
            (in one plane): each sole's largest corner utilisation of the exact test
            (:func:`slipplan.verification.corner_wrench.judge_soles`), when smaller.
        edge_excess_m: How far the combined CoP the motion needs lies beyond the soles
            (T,), m: minus the largest smallest edge margin; negative inside, NaN where no
            sole is pushed.
        normal_force_n: Total normal force ``F . n`` (T,), N; 0 where no sole is pushed.
        com_height_m: Height of the COM above the stance soles along their normal (T,), m.
    """

    force_n: NDArray
    cop_m: NDArray
    yaw_moment_nm: NDArray
    utilisation: NDArray
    yaw_utilisation: NDArray
    cop_margin_m: NDArray
    tip: NDArray
    exact: NDArray
    residual_n: NDArray
    moment_residual_nm: NDArray
    tip_tolerance_m: NDArray
    friction_utilisation: NDArray
    edge_excess_m: NDArray
    normal_force_n: NDArray
    com_height_m: NDArray


def _unit(v: NDArray) -> NDArray:
    return v / np.sqrt(_dot(v, v))[..., None]


def _dot(a: NDArray, b: NDArray) -> NDArray:
    p = a * b  # the same sum, in the same order, as a[..., 0] * b[..., 0] + ...
    return p[..., 0] + p[..., 1] + p[..., 2]


def _cross(a: NDArray, b: NDArray) -> NDArray:
    out = np.empty(np.broadcast(a, b).shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _total(x: NDArray) -> NDArray:
    """``np.sum(x, axis=1)`` of one or two slots (R, slots), without a reduction's cost."""
    return x[:, 0] + x[:, 1] if x.shape[1] == 2 else x[:, 0]


def _either(x: NDArray) -> NDArray:
    """``np.any(x, axis=1)`` of one or two slots (R, slots) bool."""
    return x[:, 0] | x[:, 1] if x.shape[1] == 2 else x[:, 0]


def _smaller(x: NDArray) -> NDArray:
    """``np.min(x, axis=-1)`` of a last axis of two (NaN wins, as in the reduction)."""
    return np.minimum(x[..., 0], x[..., 1])


#: Half length and width of both soles side by side (the double-support margins' rows).
_HALF_2 = np.tile(SOLE_HALF_M, 2)


def distribute(
    force_n: NDArray,
    moment_nm: NDArray,
    com_m: NDArray,
    sole_pose: NDArray,
    normal: NDArray,
    mu: NDArray,
    on: NDArray,
) -> Distribution:
    """Distribute the total ground wrench over the soles in contact (see the module docstring).

    Args:
        force_n: Total ground force on the robot (T, 3), N.
        moment_nm: Total ground moment about the COM (T, 3), N m.
        com_m: COM (T, 3), m.
        sole_pose: Sole poses in the world (T, 2, 4, 4).
        normal: Terrain normal under each sole (T, 2, 3), unit.
        mu: Friction coefficient under each sole (T, 2).
        on: Soles in contact (T, 2) bool.

    Returns:
        A :class:`Distribution`.
    """
    n_samples = force_n.shape[0]
    on = np.asarray(on, dtype=bool)
    x_col, y_col = sole_pose[..., :3, 0], sole_pose[..., :3, 1]
    centre_w = sole_pose[..., :3, 3] + SOLE_CENTRE_M[:, :1] * x_col + SOLE_CENTRE_M[:, 1:] * y_col
    nan2 = np.full((n_samples, 2), np.nan)
    out = Distribution(
        force_n=np.zeros((n_samples, 2, 3)),
        cop_m=centre_w,
        yaw_moment_nm=np.zeros((n_samples, 2)),
        utilisation=nan2,
        yaw_utilisation=nan2.copy(),
        cop_margin_m=nan2.copy(),
        tip=np.zeros(n_samples, dtype=bool),
        exact=np.ones(n_samples, dtype=bool),
        residual_n=np.where(on[:, 0] | on[:, 1], 0.0, np.sqrt(_dot(force_n, force_n))),
        moment_residual_nm=np.zeros(n_samples),
        tip_tolerance_m=np.zeros(n_samples),
        friction_utilisation=nan2.copy(),
        edge_excess_m=np.full(n_samples, np.nan),
        normal_force_n=np.zeros(n_samples),
        com_height_m=np.zeros(n_samples),
    )
    double = np.flatnonzero(on[:, 0] & on[:, 1])
    single = np.flatnonzero(on[:, 0] ^ on[:, 1])
    # each support kind's (sample, sole) pairs as flat indices of the (T * 2, ...) arrays
    for rows, flat in (
        (double, (2 * double[:, None] + np.arange(2)).ravel()),
        (single, 2 * single + np.where(on[single, 0], 0, 1)),  # the one sole on the ground
    ):
        if rows.size:
            slots = flat.size // rows.size
            x_s, nrm_s, ctr = (
                a.reshape(-1, 3)[flat].reshape(rows.size, slots, 3)
                for a in (x_col, normal, centre_w)
            )
            wrench = (force_n[rows], moment_nm[rows], com_m[rows])
            mu_s = mu.reshape(-1)[flat].reshape(rows.size, slots)
            _solve(out, rows, flat, wrench, (x_s, nrm_s, ctr), mu_s)
    return out


def _put(array: NDArray, flat: NDArray, value: NDArray) -> None:
    """Write ``value`` (R, slots, ...) at the flat (sample, sole) indices of ``array``."""
    tail = array.shape[2:]
    array.reshape(-1, *tail)[flat] = value.reshape(-1, *tail)


def _solve(
    out: Distribution,
    rows: NDArray,
    flat: NDArray,
    wrench: tuple[NDArray, NDArray, NDArray],
    geometry: tuple[NDArray, NDArray, NDArray],
    mu_s: NDArray,
) -> None:
    """The distribution on the samples ``rows`` (R,) with one or two soles in contact (their
    flat (sample, sole) indices ``flat``, R x slots), written into ``out``. Arrays are (R,
    slots, ...); with two slots, ``lam`` is the first's share. With one slot the load is all
    on it (``lam = 1``): the terms of the second slot vanish and are not formed."""
    f_tot, m_tot, c = wrench
    x_s, nrm_s, ctr = geometry
    two = nrm_s.shape[1] == 2
    nbar = _unit(nrm_s[:, 0] + nrm_s[:, 1]) if two else nrm_s[:, 0]
    nbar_s = nbar[:, None]
    axis_x = _unit(x_s - _dot(x_s, nbar_s)[..., None] * nbar_s)
    axis_y = _cross(nbar_s, axis_x)
    f_n = _dot(f_tot, nbar)
    pushed = f_n > 0.0
    fn_safe = np.where(pushed, f_n, 1.0)[:, None]
    f_t = f_tot - f_n[:, None] * nbar
    lever = ctr - c[:, None]  # (R, slots, 3), sole centres from the COM
    height = _dot(lever, nbar_s)  # (R, slots), negative below the COM
    lever_par = lever - height[..., None] * nbar_s
    m_par = m_tot - _dot(m_tot, nbar)[:, None] * nbar
    # the ZMP from the COM, z(lam) = z0 + lam z1, and the common CoP offset d0 + lam d1
    z0 = (_cross(nbar, m_par) + height[:, -1, None] * f_t) / fn_safe
    d0 = (z0 - lever_par[:, -1])[:, None]
    # edge margins, linear in lam: alpha + beta lam (slot, axis, sign)
    p0 = np.stack([_dot(axis_x, d0), _dot(axis_y, d0)], axis=2).reshape(rows.size, -1)
    uneven = np.zeros(rows.size, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        if two:
            d1 = (
                ((height[:, 0] - height[:, -1])[:, None] * f_t) / fn_safe
                - lever_par[:, 0]
                + lever_par[:, -1]
            )[:, None]
            p1 = np.stack([_dot(axis_x, d1), _dot(axis_y, d1)], axis=2).reshape(rows.size, -1)
            alpha = np.concatenate([_HALF_2 - p0, _HALF_2 + p0], axis=1)
            beta = np.concatenate([-p1, p1], axis=1)
            lam, best = max_min(alpha, beta)
            shares = np.stack([lam, 1.0 - lam], axis=1)
            h_com = -(lam * height[:, 0] + (1.0 - lam) * height[:, -1])
            weights = shares
            uneven = np.abs(mu_s[:, 0] - mu_s[:, 1]) > 1e-12
            if np.any(uneven):  # the share towards the higher mu, at no worse margin
                lam = np.where(uneven, towards(alpha, beta, best, mu_s), lam)
                shares = np.stack([lam, 1.0 - lam], axis=1)
                cap_w = mu_s * shares
                weights = np.where(
                    uneven[:, None], cap_w / np.sum(cap_w, axis=1, keepdims=True), shares
                )
            # exact (module docstring): one normal, one heading, and one height or one mu
            apart = (
                (_dot(nrm_s[:, 0], nrm_s[:, 1]) < 1.0 - 1e-9)
                | (np.abs(_dot(axis_x[:, 0], axis_y[:, 1])) > 1e-6)
                | (uneven & (np.abs(height[:, 0] - height[:, 1]) > 1e-9))
            )
            out.exact[rows[apart]] = False
            delta = d0 + lam[:, None, None] * d1
            local = np.stack([_dot(axis_x, delta), _dot(axis_y, delta)], axis=2)
            margin = _smaller(SOLE_HALF_M - np.abs(local))
            normal_s = shares * f_n[:, None]
            forces = (
                shares[..., None] * (f_n[:, None] * nbar)[:, None]
                + weights[..., None] * f_t[:, None]
            )
        else:  # one sole: the whole load on it, its CoP the ZMP
            local = p0[:, None]
            margin = _smaller(SOLE_HALF_M - np.abs(local))
            best = margin[:, 0]
            lam = np.ones(rows.size)
            h_com = -height[:, 0]
            normal_s = f_n[:, None]
            forces = (f_n[:, None] * nbar + f_t)[:, None]
        tol = UNBALANCED_FRACTION * np.maximum(h_com, 0.0)
        local_c = np.clip(local, -SOLE_HALF_M, SOLE_HALF_M)
        cop = ctr + local_c[..., :1] * axis_x + local_c[..., 1:] * axis_y
        # the yaw moment left at the CoPs, and the soles' torsional capacities
        arm = cop - c[:, None]
        turn = _dot(_cross(arm, forces), nbar_s)
        tau_req = _dot(m_tot, nbar) - _total(turn)
        # each sole's tangential force about the mean normal (one sole: its own normal, so
        # that this is also its utilisation's, below, unless a couple is added)
        fn_own = _dot(forces, nbar_s)
        tangent = forces - fn_own[..., None] * nbar_s
        slide = np.sqrt(_dot(tangent, tangent))
        kappa = _radius(local_c, tau_req, slide, mu_s, normal_s, pushed)
        cap = (mu_s * shares * f_n[:, None] if two else mu_s * f_n[:, None]) * kappa
        cap_tot = _total(cap)
        fits = np.abs(tau_req) <= cap_tot
        yaw = np.where(fits[:, None], tau_req[:, None] * cap / cap_tot[:, None],
                       np.sign(tau_req)[:, None] * cap)  # fmt: skip
        yaw = np.where(np.isfinite(yaw), yaw, 0.0)
        yaw_u = np.abs(tau_req) / cap_tot
        need = np.where(np.isfinite(yaw_u)[:, None], tau_req[:, None] * cap / cap_tot[:, None], 0.0)
        couple = np.zeros(rows.size, dtype=bool)
        if two:
            # beyond the capacity the feet add a couple (an upper bound, not exact; under the
            # soft-finger bound a sole at its capacity has no friction left for it: slip); with
            # all the load on one sole (at the share the margins chose) that sole alone twists
            couple = ~fits & pushed & (lam > 0.0) & (lam < 1.0)
            yaw_u = np.where(couple, 1.0, yaw_u)
            out.exact[rows[~fits & ~couple]] = False
            if np.any(couple):
                limit = mu_s[couple] * shares[couple] * f_n[couple, None]
                beyond = tau_req[couple] - np.sum(yaw[couple], axis=1)
                forces[couple] = add_couple(
                    forces[couple], cop[couple], nbar[couple], limit, beyond
                )
                out.exact[rows[couple]] = False
        if two:  # each sole's utilisation with its own normal
            fn_own = _dot(forces, nrm_s)
            tangent = forces - fn_own[..., None] * nrm_s
            slide = np.sqrt(_dot(tangent, tangent))
        loaded = fn_own > 0.0
        util = np.where(loaded, slide / (mu_s * fn_own), np.nan)
    yaw_u = np.where(loaded, yaw_u[:, None], np.nan)
    forces[~pushed] = 0.0  # pulled away (F_n <= 0): no force, all of F is the residual
    yaw[~pushed] = 0.0
    gap_f = f_tot - _total(forces)
    moments = _cross(arm, forces) + yaw[..., None] * nbar_s
    gap_m = m_tot - _total(moments)
    gap_m[~pushed] = 0.0
    _put(out.force_n, flat, forces)
    _put(out.cop_m, flat, cop)
    _put(out.yaw_moment_nm, flat, yaw)
    _put(out.utilisation, flat, util)
    _put(out.yaw_utilisation, flat, yaw_u)
    _put(out.cop_margin_m, flat, margin)
    out.tip[rows] = pushed & (best < -tol)
    out.residual_n[rows] = np.sqrt(_dot(gap_f, gap_f))
    out.moment_residual_nm[rows] = np.sqrt(_dot(gap_m, gap_m))
    out.tip_tolerance_m[rows] = tol
    # the soft-finger bound shared with the planner: the yaw each sole needs (beyond the
    # capacity in single support: all of it), or what it carries beside a couple
    need = np.where((fits | couple)[:, None], yaw, need)
    soft = soft_finger_utilisation(slide, need, np.where(loaded, fn_own, 0.0), mu_s, kappa)
    # where that bound fails with the ZMP on the soles, the exact test: corner forces
    with np.errstate(invalid="ignore"):
        flagged = pushed & (best >= 0.0) & _either(soft >= 1.0) & ~_either(~(util < 1.0))
    if two:  # one plane: one normal (the heights are checked by the test)
        flagged &= _dot(nrm_s[:, 0], nrm_s[:, 1]) >= 1.0 - 1e-9
    if np.any(flagged):
        frame = (nbar, axis_x, axis_y)
        judged, corner = judge_soles(flagged, frame, ctr, c, (f_tot, m_tot), mu_s, SOLE_HALF_M)
        soft = np.where(judged[:, None] & loaded, np.minimum(soft, corner), soft)
    _put(out.friction_utilisation, flat, soft)
    out.edge_excess_m[rows] = np.where(pushed, -best, np.nan)
    out.normal_force_n[rows] = np.where(pushed, f_n, 0.0)
    out.com_height_m[rows] = h_com


def _radius(
    local: NDArray,
    tau_req: NDArray,
    tangential: NDArray,
    mu_s: NDArray,
    normal: NDArray,
    pushed: NDArray,
) -> NDArray:
    """Each sole's torsion radius (R, slots): the cheap one, and the exact one
    (:func:`~slipplan.model.sole_friction.twist_radius_m`) where the cheap one fails the
    soft-finger bound (the yaw need shared in proportion to the capacities). ``tangential``:
    each sole's tangential force about the mean normal (N), ``normal`` its normal share (N)."""
    kappa = torsion_radius_m(local[..., 0], local[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        capacity = mu_s * normal
        slide = tangential / capacity
        twist = np.abs(tau_req) / _total(capacity * kappa)
        short = pushed & (tau_req != 0.0) & _either(slide + twist[:, None] >= 1.0)
    if np.any(short):
        kappa[short] = twist_radius_m(local[short][..., 0], local[short][..., 1], *SOLE_HALF_M)
    return kappa
