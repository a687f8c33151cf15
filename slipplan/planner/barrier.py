"""The barrier pieces of the fastip interior point (internal): the bounds of ``v = (x, s)``
and their distances, one primal-dual iterate, the fraction-to-the-boundary rule and IPOPT's
monotone barrier update (:mod:`slipplan.planner.fastip` runs the iteration)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def fraction_to_boundary(dist: np.ndarray, step: np.ndarray, tau: float) -> float:
    """Largest ``alpha`` in (0, 1] with ``dist + alpha step >= (1 - tau) dist``."""
    shrinking = step < 0
    if not shrinking.any():
        return 1.0
    return float(min(1.0, np.min(-tau * dist[shrinking] / step[shrinking])))


class Bounds:
    """The finite bounds of ``v = (x_free, s)``: distances ``v - lo`` and ``hi - v``."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray) -> None:
        self.lo, self.hi = lo, hi
        self.has_lo = np.flatnonzero(np.isfinite(lo))
        self.has_hi = np.flatnonzero(np.isfinite(hi))

    def dist(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return v[self.has_lo] - self.lo[self.has_lo], self.hi[self.has_hi] - v[self.has_hi]

    def push(self, v: np.ndarray, push: float) -> np.ndarray:
        """``v`` moved inside its bounds by IPOPT's bound_push / bound_frac rule."""
        lo_f, hi_f = np.isfinite(self.lo), np.isfinite(self.hi)
        span = np.where(lo_f & hi_f, self.hi - self.lo, np.inf)
        p_lo = push * np.minimum(np.maximum(1.0, np.abs(np.where(lo_f, self.lo, 0.0))), span)
        p_hi = push * np.minimum(np.maximum(1.0, np.abs(np.where(hi_f, self.hi, 0.0))), span)
        out = np.maximum(v, np.where(lo_f, self.lo + p_lo, -np.inf))
        return np.minimum(out, np.where(hi_f, self.hi - p_hi, np.inf))

    def signed(self, z_lo: np.ndarray, z_hi: np.ndarray, size: int) -> np.ndarray:
        """``z_hi - z_lo`` on ``v`` (casadi's sign convention of bound multipliers)."""
        out = np.zeros(size)
        out[self.has_lo] -= z_lo
        out[self.has_hi] += z_hi
        return out


@dataclass
class Point:
    """One primal-dual iterate: ``v = (x_free, s)``, the full ``x``, ``f``, ``grad f``, ``g``
    (bounded rows), the multipliers ``y`` and the bound multipliers with their distances."""

    v: np.ndarray
    x: np.ndarray
    f: float
    grad: np.ndarray
    g: np.ndarray
    y: np.ndarray
    z_lo: np.ndarray
    z_hi: np.ndarray
    d_lo: np.ndarray
    d_hi: np.ndarray


def monotone_mu(mu: float, errors: tuple[float, float, float], pt: Point, tol: float) -> float:
    """IPOPT's monotone update: ``mu <- max(tol / 10, min(0.2 mu, mu^1.5))`` once the barrier
    problem's error (dual and primal infeasibility, complementarity about ``mu``) is within
    ``10 mu``."""
    compl = np.concatenate([pt.d_lo * pt.z_lo, pt.d_hi * pt.z_hi]) - mu
    if max(errors[0], errors[1], inf_norm(compl)) <= 10.0 * mu:
        return max(tol / 10.0, min(0.2 * mu, mu**1.5))
    return mu


def inf_norm(a: np.ndarray) -> float:
    return float(np.abs(a).max()) if a.size else 0.0
