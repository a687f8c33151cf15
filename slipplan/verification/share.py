"""The two helpers of a double-support distribution (:mod:`slipplan.verification.wrench`): the
normal split that keeps both centres of pressure furthest inside their soles, and the internal
tangential couple that supplies a yaw moment beyond the soles' torsional capacities.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from numpy.typing import NDArray

__all__ = ["add_couple", "max_min", "towards"]

_GOLDEN_STEPS = 48


def _dot(a: NDArray, b: NDArray) -> NDArray:
    p = a * b  # the same sum, in the same order, as a[..., 0] * b[..., 0] + ...
    return p[..., 0] + p[..., 1] + p[..., 2]


def _cross(a: NDArray, b: NDArray) -> NDArray:
    a, b = np.broadcast_arrays(a, b)
    return np.cross(a, b)


def towards(alpha: NDArray, beta: NDArray, best: NDArray, mu_s: NDArray) -> NDArray:
    """The share of the first sole at the end of the interval where the smallest margin is
    no worse than ``min(best, 0)``, towards the sole of the higher mu."""
    level = np.minimum(best, 0.0)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = (level - alpha) / beta
    lo = np.clip(np.max(np.where(beta > 0, bound, -np.inf), axis=1), 0.0, 1.0)
    hi = np.clip(np.min(np.where(beta < 0, bound, np.inf), axis=1), 0.0, 1.0)
    return np.where(mu_s[:, 0] > mu_s[:, 1], hi, lo)


@cache
def _pairs(lines: int) -> tuple[NDArray, NDArray]:
    """The index pairs ``j < k`` of ``lines`` lines (built once per count)."""
    return np.triu_indices(lines, 1)


def max_min(alpha: NDArray, beta: NDArray) -> tuple[NDArray, NDArray]:
    """``argmax`` and ``max`` over ``lam`` in [0, 1] of ``min_j alpha_j + beta_j lam`` (rows
    of (S, L)): the optimum of a concave piecewise-linear function is at an end or at the
    crossing of two of its lines (the first candidate of the largest value: the ends, then
    the crossings in the order of :func:`numpy.triu_indices`)."""
    j, k = _pairs(alpha.shape[1])
    a_t, b_t = alpha.T.copy(), beta.T.copy()  # (L, S): each line's rows contiguous
    cand = np.empty((2 + j.size, alpha.shape[0]))  # (candidates, S)
    cand[0] = 0.0
    cand[1] = 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        cross = (a_t[k] - a_t[j]) / (b_t[j] - b_t[k])
    cand[2:] = np.where(np.isfinite(cross), cross, 0.0)
    np.clip(cand, 0.0, 1.0, out=cand)
    values = a_t[0] + b_t[0] * cand
    line_value = np.empty_like(values)
    for line in range(1, alpha.shape[1]):
        np.multiply(b_t[line], cand, out=line_value)
        line_value += a_t[line]
        np.minimum(values, line_value, out=values)
    pick = np.argmax(values, axis=0)
    rows = np.arange(alpha.shape[0])
    return cand[pick, rows], values[pick, rows]


def add_couple(
    forces: NDArray, cop: NDArray, nbar: NDArray, limit: NDArray, need: NDArray
) -> NDArray:
    """Add the internal tangential couple ``+-g`` that supplies the yaw moment ``need`` about
    the normal: ``g = need / |d| p + s d_hat`` (``d`` the CoP separation, ``p = n x d_hat``),
    ``s`` minimising the worse of the two utilisations ``|f_t,s +- g| / limit_s`` (convex in
    ``s``; golden section search)."""
    d = cop[:, 0] - cop[:, 1]
    d = d - _dot(d, nbar)[:, None] * nbar
    dist = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
    d_hat = d / dist[:, None]
    perp = _cross(nbar, d_hat)
    tang = forces - _dot(forces, nbar[:, None])[..., None] * nbar[:, None]
    base = (need / dist)[:, None] * perp

    def worst(s: NDArray) -> NDArray:
        g = base + s[:, None] * d_hat
        ua = np.linalg.norm(tang[:, 0] + g, axis=1) / limit[:, 0]
        ub = np.linalg.norm(tang[:, 1] - g, axis=1) / limit[:, 1]
        return np.maximum(ua, ub)

    span = np.linalg.norm(tang[:, 0], axis=1) + np.linalg.norm(tang[:, 1], axis=1)
    a, b = -span - 1e-9, span + 1e-9
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = b - ratio * (b - a), a + ratio * (b - a)
    f1, f2 = worst(x1), worst(x2)
    for _ in range(_GOLDEN_STEPS):
        left = f1 < f2
        b = np.where(left, x2, b)
        a = np.where(left, a, x1)
        x2n = np.where(left, x1, a + ratio * (b - a))
        x1n = np.where(left, b - ratio * (b - a), x2)
        x1, x2 = x1n, x2n
        new = worst(np.where(left, x1, x2))
        f1, f2 = np.where(left, new, f2), np.where(left, f1, new)
    s = 0.5 * (a + b)
    g = base + s[:, None] * d_hat
    out = forces.copy()
    out[:, 0] += g
    out[:, 1] -= g
    return out
