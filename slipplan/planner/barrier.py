"""The barrier pieces of the fastip interior point (internal): the finite bounds of
``v = (x, s)`` as one list (their distances, multipliers and rates of change as flat arrays,
so that each barrier quantity is one numpy operation), one primal-dual iterate, the
fraction-to-the-boundary rule and IPOPT's monotone barrier update
(:mod:`slipplan.planner.fastip` runs the iteration)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def fraction_to_boundary(dist: np.ndarray, step: np.ndarray, tau: float) -> float:
    """Largest ``alpha`` in (0, 1] with ``dist + alpha step >= (1 - tau) dist`` (``dist > 0``)."""
    if not dist.size:
        return 1.0
    worst = -float((step / dist).min())  # the fastest relative approach to a bound
    return 1.0 if worst <= tau else tau / worst


class Bounds:
    """The finite bounds of ``v = (x_free, s)``, lower ones first, as one list: bound ``k``
    sits on ``v[index[k]]`` at ``value[k]``, ``sign[k]`` +1 for a lower and -1 for an upper
    bound, so that its distance is ``sign (v[index] - value) > 0``."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray) -> None:
        self.lo, self.hi, self.size = lo, hi, lo.size
        has_lo, has_hi = np.flatnonzero(np.isfinite(lo)), np.flatnonzero(np.isfinite(hi))
        self.index = np.concatenate([has_lo, has_hi])
        self.sign = np.concatenate([np.ones(has_lo.size), -np.ones(has_hi.size)])
        self.value = np.concatenate([lo[has_lo], hi[has_hi]])

    def dist(self, v: np.ndarray) -> np.ndarray:
        """Each bound's distance ``v - lo`` or ``hi - v``."""
        return self.sign * (v[self.index] - self.value)

    def rate(self, dv: np.ndarray) -> np.ndarray:
        """Each distance's change along the step ``dv``."""
        return self.sign * dv[self.index]

    def total(self, w: np.ndarray) -> np.ndarray:
        """``w`` (one number per bound) summed onto ``v``."""
        return np.bincount(self.index, weights=w, minlength=self.size)

    def signed(self, z: np.ndarray) -> np.ndarray:
        """The bound multipliers ``z`` on ``v`` as ``z_hi - z_lo`` (casadi's sign convention)."""
        return self.total(-self.sign * z)

    def push(self, v: np.ndarray, push: float) -> np.ndarray:
        """``v`` moved inside its bounds by IPOPT's bound_push / bound_frac rule."""
        lo_f, hi_f = np.isfinite(self.lo), np.isfinite(self.hi)
        span = np.where(lo_f & hi_f, self.hi - self.lo, np.inf)
        p_lo = push * np.minimum(np.maximum(1.0, np.abs(np.where(lo_f, self.lo, 0.0))), span)
        p_hi = push * np.minimum(np.maximum(1.0, np.abs(np.where(hi_f, self.hi, 0.0))), span)
        out = np.maximum(v, np.where(lo_f, self.lo + p_lo, -np.inf))
        return np.minimum(out, np.where(hi_f, self.hi - p_hi, np.inf))


@dataclass
class Point:
    """One primal-dual iterate: ``v = (x_free, s)``, the full ``x``, ``f``, ``grad f``, ``g``
    (bounded rows), the row multipliers ``y``, the bound multipliers ``z`` and the bounds'
    distances ``d`` (one each per bound of :class:`Bounds`)."""

    v: np.ndarray
    x: np.ndarray
    f: float
    grad: np.ndarray
    g: np.ndarray
    y: np.ndarray
    z: np.ndarray
    d: np.ndarray

    def complementarity(self) -> np.ndarray:
        return self.d * self.z


def monotone_mu(mu: float, errors: tuple[float, float, float], pt: Point, tol: float) -> float:
    """IPOPT's monotone update: ``mu <- max(tol / 10, min(0.2 mu, mu^1.5))`` once the barrier
    problem's error (dual and primal infeasibility, complementarity about ``mu``) is within
    ``10 mu``."""
    if max(errors[0], errors[1], inf_norm(pt.complementarity() - mu)) <= 10.0 * mu:
        return max(tol / 10.0, min(0.2 * mu, mu**1.5))
    return mu


def inf_norm(a: np.ndarray) -> float:
    return float(np.abs(a).max()) if a.size else 0.0
