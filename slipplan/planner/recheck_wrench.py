"""The re-check of the contact wrenches (internal; every model): from a plan's numbers alone,
not the NLP's rows, with the true mu under each foot.

* moment balance: ``sum_i (p_i - c) x f_i + tau_i n_i = 0`` about the COM at every knot
  (zero angular momentum; for the leg-axis and cone models ``p_i`` is the sole point and
  ``tau_i = 0``);
* wrench model: each loaded CoP inside its sole rectangle less ``cop_margin_m``, in the sole
  frame (x along the world x axis projected on the surface, y = n x x), and each contact's
  force with its yaw moment within ``|f_t| + |tau| / r <= mu f_n`` (``r = cop_margin_m``);
* the required mu: the largest ``|f_t| / f_n`` over the loaded contacts.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from slipplan.errors import SolverFailed
from slipplan.problem import SIDES

#: Moment balance tolerance, as a lever arm (m) times the weight.
MOMENT_TOL_M = 1e-5
#: CoP-in-sole tolerance (m).
COP_TOL_M = 1e-6
#: Relative tolerance of the friction-with-yaw check.
CONE_RTOL = 1e-6
#: A contact counts as loaded (for the required mu) above this fraction of the weight.
LOADED_FRACTION = 1e-6


def sole_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sole x and y axes (..., 3) on surfaces of unit normals ``normal`` (..., 3)."""
    n = np.asarray(normal, dtype=float)
    ex = np.array([1.0, 0.0, 0.0])
    tx = ex - n * (n @ ex)[..., None]
    tx /= np.linalg.norm(tx, axis=-1, keepdims=True)
    return tx, np.cross(n, tx)


def check_wrenches(
    problem: Any,
    sched: Any,
    times: np.ndarray,
    com: np.ndarray,
    feet: np.ndarray,
    normals: np.ndarray,
    mu: np.ndarray,
    forces: dict[str, np.ndarray],
    cops: dict[str, np.ndarray],
    yaws: dict[str, np.ndarray],
) -> float:
    """Check the plan's contact wrenches; returns the required mu.

    Raises:
        SolverFailed: ``recheck_failed`` naming the block (``moment``, ``cop``,
            ``friction_cone``) and the time.
    """
    weight = problem.robot.weight_n
    total = np.zeros_like(com)
    required = 0.0
    wrench = problem.model.kind == "wrench"
    radius = problem.model.cop_margin_m
    for s, side in enumerate(SIDES):
        knots = np.flatnonzero(sched.knot_foothold[:, s] >= 0)
        fh = sched.knot_foothold[knots, s]
        f, p, tau, n = forces[side][knots], cops[side][knots], yaws[side][knots], normals[fh]
        total[knots] += np.cross(p - com[knots], f) + tau[:, None] * n
        f_n = np.einsum("ij,ij->i", f, n)
        f_t = np.linalg.norm(f - f_n[:, None] * n, axis=1)
        loaded = f_n > LOADED_FRACTION * weight
        if loaded.any():
            required = max(required, float(np.max(f_t[loaded] / f_n[loaded])))
        if not wrench:
            continue
        tx, ty = sole_axes(n)
        local = p - feet[fh]
        a, b = np.einsum("ij,ij->i", local, tx), np.einsum("ij,ij->i", local, ty)
        x_min, x_max, y_min, y_max = problem.robot.sole_box_m(side)
        m = radius - COP_TOL_M
        outside = (a < x_min + m) | (a > x_max - m) | (b < y_min + m) | (b > y_max - m)
        off_plane = np.abs(np.einsum("ij,ij->i", local, n)) > COP_TOL_M
        if np.any(outside | off_plane):
            k = int(knots[np.flatnonzero(outside | off_plane)[0]])
            raise SolverFailed(
                "recheck_failed",
                "cop",
                f"{side} CoP off the sole less its {radius:g} m margin at t={times[k]:.3f} s",
            )
        torsion = np.abs(tau) / radius if radius > 0 else np.where(tau != 0, np.inf, 0.0)
        excess = f_t + torsion - mu[fh] * f_n
        if np.any(excess > CONE_RTOL * weight):
            k = int(knots[np.argmax(excess)])
            raise SolverFailed(
                "recheck_failed",
                "friction_cone",
                f"{side} foot: |f_t| + |tau| / r exceeds mu f_n at t={times[k]:.3f} s",
            )
    worst = np.linalg.norm(total, axis=1)
    if np.max(worst) > MOMENT_TOL_M * weight:
        k = int(np.argmax(worst))
        raise SolverFailed(
            "recheck_failed",
            "moment",
            f"the contact moments about the COM do not balance at t={times[k]:.3f} s "
            f"({worst[k]:.3g} N m)",
        )
    return required
