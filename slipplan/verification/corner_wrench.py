"""The exact friction test of rigid flat soles: the contact wrench as a sum of corner forces.

A rigid rectangular sole pressing on a rigid floor may carry any pressure on its rectangle,
and Coulomb friction holds point by point. A force ``f`` at a point ``p = sum_i w_i p_i`` of
the rectangle (``w`` convex weights of the corners ``p_i``) exerts the same wrench as the
forces ``w_i f`` at the corners, each in the same cone; so the sole's contact wrench cone is
exactly the sum of its corners' friction cones (Caron, Pham and Nakamura, ICRA 2015; the
MuJoCo replay's box-on-plane contact presses at the same four corners). Soles that lie in
one plane add their corners to one set. With the wrench written at its centre of pressure
``z`` in that plane (the ZMP: normal force ``N``, tangential force ``T``, yaw moment ``tau``
about the normal), the corner forces ``(n_i, t_i)`` at offsets ``r_i = p_i - z`` must satisfy::

    sum n_i = N,   sum n_i r_i = 0,   sum t_i = T,   sum r_i x t_i = tau,   |t_i| <= mu_i n_i

(the in-plane moments involve only the normal forces, the yaw only the tangential ones). The
tangential part scales: the wrench needs the utilisation ``u`` (every corner within ``u mu_i
n_i``) exactly when ``(T, tau) / u`` is feasible at ``mu``. So the smallest worst corner
utilisation is ``1 / lambda*`` of the convex program::

    maximise lambda   subject to the rows above with (lambda T, lambda tau)

Each corner's disc ``|t_i| <= mu_i n_i`` is replaced by the regular polygon of
:data:`FACETS` sides around it, which makes the program a linear one (HiGHS, through casadi,
a hard dependency; one solver per corner count, built once per process) and brackets the
answer: the polygon contains the disc, so ``1 / lambda`` is a lower bound of the exact
utilisation, and the corner forces the LP returns lie within ``1 / cos(pi / FACETS)`` of
their discs, so their largest disc utilisation is an upper bound (a distribution that holds
when it is below 1; within 0.5 % of the lower bound). Both are reported; the
verification's verdict takes the upper one. The soft-finger bound of
:mod:`slipplan.model.sole_friction` is a sufficient condition of this test (cheap, all
samples at once); the verification asks for this one only on the samples that bound fails.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "COPLANAR_M",
    "FACETS",
    "CornerForces",
    "corner_utilisation",
    "judge_soles",
    "rectangle_corners_m",
]

#: A utilisation below this is judged zero without a solve (and bounds the LP's lambda).
_NEGLIGIBLE = 1e-9
#: HiGHS's time limit per sample (s).
_MAX_TIME_S = 1.0
#: Sides of the polygon that replaces each corner's friction disc (1 - cos(pi / 32) = 0.48 %).
FACETS = 32


@dataclass(frozen=True)
class CornerForces:
    """The exact test's answer per sample (K samples, C corners).

    Attributes:
        utilisation: The largest ``|t_i| / (mu_i n_i)`` of the corner forces found (K,): an
            upper bound of the exact smallest worst utilisation (below 1 the soles hold);
            0 for no tangential force and yaw moment; infinite where the LP has no
            solution (a CoP that no corner weights reach).
        lower_bound: A lower bound of the same (K,) (the polygon relaxation's optimum).
        normal_n: Corner normal forces (K, C), N.
        tangential_n: Corner tangential forces in the plane's axes (K, C, 2), N.
        residual: The largest balance residual of those forces (K,): force over ``N`` and
            moment over ``N`` times the corners' extent (dimensionless).
    """

    utilisation: NDArray
    lower_bound: NDArray
    normal_n: NDArray
    tangential_n: NDArray
    residual: NDArray


def rectangle_corners_m(half_x_m: float, half_y_m: float) -> NDArray:
    """The corners of a ``2 a x 2 b`` rectangle about its centre (4, 2), m."""
    return np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0]]) * [half_x_m, half_y_m]


def _rows(c: int) -> tuple[NDArray, NDArray]:
    """The constant part of the LP's constraint matrix for ``c`` corners (variables: ``n``
    (c), ``s = t / mu`` (2 c) per corner, ``lambda``; rows: the six balances, then ``e_j . s_i
    <= n_i`` per corner and facet), and the facets' directions."""
    angle = np.arange(FACETS) * (2.0 * np.pi / FACETS)
    facets = np.stack([np.cos(angle), np.sin(angle)], axis=1)
    a = np.zeros((6 + c * FACETS, 3 * c + 1))
    a[0, :c] = 1.0
    for i in range(c):
        block = a[6 + i * FACETS : 6 + (i + 1) * FACETS]
        block[:, i] = -1.0
        block[:, c + 2 * i : c + 2 * i + 2] = facets
    return a, facets


@cache
def _pattern(c: int) -> Any:
    """The sparsity of every sample's LP matrix of :func:`_rows` (casadi)."""
    import casadi as ca

    a, _ = _rows(c)
    pattern = a.copy()
    pattern[1:6, :] = 1.0  # the balance rows' entries change per sample
    return ca.DM(pattern).sparsity()


def _solver(c: int) -> Any:
    """A fresh HiGHS on the LP of :func:`_rows` (about 0.5 ms to make).

    Made per sample, never reused: a casadi ``conic`` keeps one HiGHS instance, whose basis
    and run-time clock carry over between solves, so a reused solver made a sample's corner
    forces depend on the samples solved before it and, once the process had spent
    ``_MAX_TIME_S`` in HiGHS, failed every later solve (every such sample judged a slip).
    """
    import casadi as ca

    options: dict[str, Any] = {
        "print_time": False,
        "error_on_fail": False,  # a failed solve is judged as no distribution found
        "highs": {"output_flag": False, "log_to_console": False, "time_limit": _MAX_TIME_S},
    }
    return ca.conic("corner_wrench", "highs", {"a": _pattern(c)}, options)


def corner_utilisation(
    offsets_m: NDArray,
    mu: NDArray,
    normal_n: NDArray,
    tangential_n: NDArray,
    yaw_moment_nm: NDArray,
) -> CornerForces:
    """The smallest worst corner utilisation of each sample's wrench (module docstring).

    Args:
        offsets_m: Corner offsets from the centre of pressure in the contact plane (K, C, 2),
            m (the four corners of each sole in contact).
        mu: Friction coefficient at each corner (K, C).
        normal_n: Normal force (K,), N, positive.
        tangential_n: Tangential force in the plane's axes (K, 2), N.
        yaw_moment_nm: Moment about the plane's normal at the CoP (K,), N m.

    Returns:
        A :class:`CornerForces`.
    """
    import casadi as ca

    offsets = np.asarray(offsets_m, dtype=float)
    k_rows, c = offsets.shape[:2]
    mu = np.broadcast_to(np.asarray(mu, dtype=float), (k_rows, c))
    big_n = np.asarray(normal_n, dtype=float)
    tang = np.asarray(tangential_n, dtype=float)
    yaw = np.asarray(yaw_moment_nm, dtype=float)
    out = CornerForces(
        utilisation=np.full(k_rows, np.inf),
        lower_bound=np.full(k_rows, np.inf),
        normal_n=np.zeros((k_rows, c)),
        tangential_n=np.zeros((k_rows, c, 2)),
        residual=np.full(k_rows, np.inf),
    )
    if not k_rows:
        return out
    base, _ = _rows(c)
    cos_facet = np.cos(np.pi / FACETS)
    gradient = np.zeros(3 * c + 1)
    gradient[-1] = -1.0
    lba = np.concatenate([[1.0], np.zeros(5), np.full(c * FACETS, -np.inf)])
    uba = np.concatenate([[1.0], np.zeros(5 + c * FACETS)])
    lbx = np.concatenate([np.zeros(c), np.full(2 * c, -np.inf), [0.0]])
    for k in range(k_rows):
        if not big_n[k] > 0.0:
            continue
        extent = max(float(np.max(np.abs(offsets[k]))), 1e-9)
        r = offsets[k] / extent
        t_n, tau_n = tang[k] / big_n[k], yaw[k] / (big_n[k] * extent)
        # lambda is bounded by the sliding and the twisting limits of the polygons' sum
        slide = np.hypot(*t_n) / np.max(mu[k])
        twist = abs(tau_n) / (np.max(mu[k]) * np.max(np.hypot(r[:, 0], r[:, 1])))
        if not max(slide, twist) > _NEGLIGIBLE:  # no tangential force, no yaw moment
            out.utilisation[k] = out.lower_bound[k] = out.residual[k] = 0.0
            continue
        a = base.copy()
        a[1, :c], a[2, :c] = r[:, 0], r[:, 1]
        a[3, c : 3 * c : 2], a[4, c + 1 : 3 * c : 2] = mu[k], mu[k]
        a[5, c : 3 * c : 2], a[5, c + 1 : 3 * c : 2] = -r[:, 1] * mu[k], r[:, 0] * mu[k]
        scale = max(slide, twist)  # the LP sees the wrench at that scale: lambda <= 1 / cos
        a[3:6, -1] = [-t_n[0] / scale, -t_n[1] / scale, -tau_n / scale]
        ubx = np.concatenate([np.full(3 * c, np.inf), [1.0 / cos_facet]])
        solver = _solver(c)
        sol = solver(a=ca.DM(a), g=gradient, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
        if not solver.stats()["success"]:
            continue
        x = np.asarray(sol["x"], dtype=float).ravel()
        lam = x[-1] / scale  # for the wrench asked for
        if not x[-1] > _NEGLIGIBLE:
            continue
        n_i = np.maximum(x[:c], 0.0)
        # into the polygons' circumscribed discs (HiGHS's rows hold to its tolerance, which
        # matters at an unloaded corner), re-balanced, and scaled to the wrench asked for
        s_i = x[c : 3 * c].reshape(c, 2)
        size = np.hypot(s_i[:, 0], s_i[:, 1])
        reach = n_i / cos_facet
        s_i = s_i * np.where(size > reach, reach / np.maximum(size, 1e-300), 1.0)[:, None]
        t_i = _rebalance(mu[k, :, None] * s_i / lam, r, t_n, tau_n, mu[k] * n_i)
        size = np.hypot(t_i[:, 0], t_i[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(size > 0.0, size / (mu[k] * n_i), 0.0)
        balance = np.concatenate(
            [[np.sum(n_i) - 1.0], n_i @ r, np.sum(t_i, axis=0) - t_n,
             [np.sum(r[:, 0] * t_i[:, 1] - r[:, 1] * t_i[:, 0]) - tau_n]]
        )  # fmt: skip
        out.utilisation[k] = float(np.max(ratio))
        out.lower_bound[k] = 1.0 / lam
        out.normal_n[k] = n_i * big_n[k]
        out.tangential_n[k] = t_i * big_n[k]
        out.residual[k] = float(np.max(np.abs(balance)))
    return out


def _rebalance(t_i: NDArray, r: NDArray, t_n: NDArray, tau_n: float, room: NDArray) -> NDArray:
    """The tangential corner forces (C, 2) moved by the smallest change, weighted by each
    corner's friction limit ``room`` (an unloaded corner stays as it is), that makes their sum
    ``t_n`` and their yaw moment ``tau_n`` again."""
    a = np.zeros((3, 2 * len(r)))
    a[0, 0::2] = 1.0
    a[1, 1::2] = 1.0
    a[2, 0::2], a[2, 1::2] = -r[:, 1], r[:, 0]
    weighted = a * np.repeat(room, 2)
    flat = t_i.ravel()
    gap = np.array([t_n[0], t_n[1], tau_n]) - a @ flat
    step = np.linalg.lstsq(weighted @ a.T, gap, rcond=None)[0]
    return (flat + weighted.T @ step).reshape(-1, 2)


#: Soles whose heights along their common normal differ by more than this (m) are not in one
#: plane: their corner test is left to the soft-finger bound.
COPLANAR_M = 1e-3


def judge_soles(
    flagged: NDArray,
    frame: tuple[NDArray, NDArray, NDArray],
    centres_m: NDArray,
    com_m: NDArray,
    wrench: tuple[NDArray, NDArray],
    mu: NDArray,
    half_m: NDArray,
) -> tuple[NDArray, NDArray]:
    """The corner test on the samples ``flagged`` (R,) whose stance soles (slots: one or two)
    lie in one plane: each sole's largest corner utilisation.

    Args:
        flagged: Samples to judge (R,) bool.
        frame: The contact plane's normal ``n`` (R, 3) and each sole's in-plane axes along
            and across it (R, slots, 3) each, unit.
        centres_m: Sole rectangle centres (R, slots, 3), m.
        com_m: COM (R, 3), m.
        wrench: Total ground force (R, 3), N, and moment about the COM (R, 3), N m.
        mu: Friction coefficient under each sole (R, slots).
        half_m: Half length and half width of the sole rectangle (2,), m.

    Returns:
        ``(judged, utilisation)``: the samples judged (R,) bool (flagged, in one plane and
        with a positive normal force), and each sole's largest corner utilisation there
        (R, slots; NaN elsewhere).
    """
    nrm, axis_x, axis_y = frame
    slots = centres_m.shape[1]
    height = np.einsum("rsi,ri->rs", centres_m - com_m[:, None], nrm)  # negative below
    force, moment = wrench
    f_n = np.einsum("ri,ri->r", force, nrm)
    judged = flagged & (f_n > 0.0) & (np.ptp(height, axis=1) <= COPLANAR_M)
    util = np.full((len(flagged), slots), np.nan)
    rows = np.flatnonzero(judged)
    if not rows.size:
        return judged, util
    n_r, fn = nrm[rows], f_n[rows]
    f_t = force[rows] - fn[:, None] * n_r
    m_par = moment[rows] - np.einsum("ri,ri->r", moment[rows], n_r)[:, None] * n_r
    h = np.mean(height[rows], axis=1)
    # the ZMP z = c + h n + d (d in the plane) and the yaw moment about it
    d = (np.cross(n_r, m_par) + h[:, None] * f_t) / fn[:, None]
    zmp = com_m[rows] + h[:, None] * n_r + d
    yaw = np.einsum("ri,ri->r", moment[rows], n_r) - np.einsum("ri,ri->r", np.cross(d, f_t), n_r)
    ex, ey = axis_x[rows, 0], axis_y[rows, 0]  # the first sole's axes span the plane
    local = rectangle_corners_m(*half_m)  # (4, 2)
    corners = (
        centres_m[rows][:, :, None]
        + local[None, None, :, :1] * axis_x[rows][:, :, None]
        + local[None, None, :, 1:] * axis_y[rows][:, :, None]
    ).reshape(rows.size, 4 * slots, 3) - zmp[:, None]
    offsets = np.stack([np.einsum("rci,ri->rc", corners, e) for e in (ex, ey)], axis=-1)
    tang = np.stack([np.einsum("ri,ri->r", f_t, e) for e in (ex, ey)], axis=-1)
    found = corner_utilisation(offsets, np.repeat(mu[rows], 4, axis=1), fn, tang, yaw)
    with np.errstate(divide="ignore", invalid="ignore"):
        size = np.hypot(found.tangential_n[..., 0], found.tangential_n[..., 1])
        ratio = np.where(size > 0.0, size / (np.repeat(mu[rows], 4, axis=1) * found.normal_n), 0.0)
    ratio = np.where(np.isfinite(found.utilisation)[:, None], ratio, np.inf)
    util[rows] = np.max(ratio.reshape(rows.size, slots, 4), axis=2)
    return judged, util
