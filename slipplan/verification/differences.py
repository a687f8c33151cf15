"""Time derivatives of sampled trajectories by three-point finite differences.

Three-point Lagrange formulas over (possibly non-uniform) sample times: central inside,
one-sided at both ends, exact for quadratics (:func:`derivative`). The stencil weights
(:func:`stencil_weights`) are computed once per time grid and applied to many rows at once
(:func:`apply_stencil`). A sole's velocity while in contact is differenced within its
contact run (:func:`contact_velocities`), so the swing's motion does not leak into the first
and last samples on the ground.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan.errors import ParameterError

__all__ = ["apply_stencil", "contact_velocities", "derivative", "stencil_weights"]


def derivative(values: ArrayLike, times_s: ArrayLike, order: int = 1) -> NDArray:
    """First or second time derivative of samples (T, ...) by finite differences.

    Three-point Lagrange formulas on non-uniform grids: central inside, one-sided at the ends,
    exact for quadratics (error O(dt^2), except O(dt) for order 2 at the two end samples).
    Fewer than three samples: the two-point slope (order 1) or zeros (order 2); a single
    sample: zeros.
    """
    y = np.asarray(values, dtype=float)
    t = np.asarray(times_s, dtype=float)
    if order not in (1, 2):
        raise ParameterError("order", order, "1 or 2")
    n = t.size
    if n < 2 or (n < 3 and order == 2):
        return np.zeros_like(y)
    if n == 2:
        return np.broadcast_to((y[1] - y[0]) / (t[1] - t[0]), y.shape).copy()
    if y.ndim == 0 or y.shape[0] != n:
        raise ParameterError("values", f"<array shape {y.shape}>", f"{n} samples along axis 0")
    rows = np.ascontiguousarray(y.reshape(n, -1).T)  # one row per component: (m, T)
    return apply_stencil(rows, stencil_weights(t)[order - 1]).T.reshape(y.shape)


_LAST_WEIGHTS: list[tuple[NDArray, tuple[tuple[NDArray, NDArray, NDArray], ...]]] = []


def stencil_weights(t: NDArray) -> tuple[tuple[NDArray, NDArray, NDArray], ...]:
    """Lagrange weights (T,) of the stencil (t_a, t_b, t_c) of each sample (T >= 3), for the
    first and the second derivative (kept for the last time grid, compared by value; the
    weights are read-only)."""
    last = _LAST_WEIGHTS[0] if _LAST_WEIGHTS else None
    if last is not None and last[0].shape == t.shape and np.array_equal(last[0], t):
        return last[1]
    weights = _weights(t)
    for group in weights:
        for w in group:
            w.setflags(write=False)
    _LAST_WEIGHTS[:] = [(np.array(t, dtype=float), weights)]
    return weights


def _weights(t: NDArray) -> tuple[tuple[NDArray, NDArray, NDArray], ...]:
    n = t.size
    a = np.clip(np.arange(n) - 1, 0, n - 3)
    ta, tb, tc = t[a], t[a + 1], t[a + 2]
    da, db, dc = (ta - tb) * (ta - tc), (tb - ta) * (tb - tc), (tc - ta) * (tc - tb)
    x = t
    first = (((x - tb) + (x - tc)) / da, ((x - ta) + (x - tc)) / db, ((x - ta) + (x - tb)) / dc)
    return first, (2.0 / da, 2.0 / db, 2.0 / dc)


def apply_stencil(rows: NDArray, weights: tuple[NDArray, NDArray, NDArray]) -> NDArray:
    """Apply the stencil weights to samples laid out as rows (m, T): central inside, the
    stencils of the first and last samples shifted inwards."""
    wa, wb, wc = weights
    out = np.empty_like(rows)
    out[:, 1:-1] = wa[1:-1] * rows[:, :-2] + wb[1:-1] * rows[:, 1:-1] + wc[1:-1] * rows[:, 2:]
    out[:, 0] = wa[0] * rows[:, 0] + wb[0] * rows[:, 1] + wc[0] * rows[:, 2]
    out[:, -1] = wa[-1] * rows[:, -3] + wb[-1] * rows[:, -2] + wc[-1] * rows[:, -1]
    return out


def contact_velocities(
    positions: NDArray, times: NDArray, contacts: NDArray, velocities: NDArray
) -> NDArray:
    """Sole velocities with the differences of each contact run taken inside the run.

    A central difference at a touch-down or lift-off sample would mix the swing's motion
    into the first or last sample on the ground; at the first and last samples of a run of
    two or more samples in contact the differences are one-sided into the run instead
    (three points when the run has them, else two). Only those samples are recomputed.
    """
    out = velocities.copy()
    n = times.size
    if n < 3:
        return out
    on = np.asarray(contacts, dtype=bool)
    pair = on[1:] & on[:-1]  # samples k and k + 1 both in contact, (T-1, 2)
    prev = np.zeros_like(on)
    prev[1:] = pair
    nxt = np.zeros_like(on)
    nxt[:-1] = pair
    t, y = times, positions
    for mask, later, step in ((on & ~prev & nxt, nxt, 1), (on & prev & ~nxt, prev, -1)):
        k, foot = np.nonzero(mask)  # run starts (step 1) or ends (step -1)
        three = later[k + step, foot]  # the run has a third sample that way
        k2, f2 = k[~three], foot[~three]
        lo, hi = (k2, k2 + 1) if step > 0 else (k2 - 1, k2)
        out[k2, f2] = (y[hi, f2] - y[lo, f2]) / (t[hi] - t[lo])[:, None]
        k, foot = k[three], foot[three]
        k1, k2 = k + step, k + 2 * step
        out[k, foot] = _lagrange_end(y[k, foot], y[k1, foot], y[k2, foot], t[k], t[k1], t[k2])
    return out


def _lagrange_end(
    ya: NDArray, yb: NDArray, yc: NDArray, ta: NDArray, tb: NDArray, tc: NDArray
) -> NDArray:
    """Derivative at ``ta`` of the parabola through (ta, ya), (tb, yb), (tc, yc) (vectorised)."""
    shape = (-1,) + (1,) * (ya.ndim - 1)
    wa = (((ta - tb) + (ta - tc)) / ((ta - tb) * (ta - tc))).reshape(shape)
    wb = ((ta - tc) / ((tb - ta) * (tb - tc))).reshape(shape)
    wc = ((ta - tb) / ((tc - ta) * (tc - tb))).reshape(shape)
    return wa * ya + wb * yb + wc * yc
