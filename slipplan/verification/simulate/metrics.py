"""What a replay measured: slides per stance phase, falls, force ratios, CoP, torques.

Every figure is computed from a :class:`~slipplan.verification.simulate.replay.Replay` alone
(plus the plan's COM for the tracking error):

* **Stance phases** are the runs of the trajectory's contact flags per foot. A phase's
  **slide** is how far the sole slides on the floor: the in-plane (terrain tangent) velocity
  of the sole's material point at its centre of pressure, integrated over the phase's loaded
  samples (normal force above :data:`LOADED_FRACTION` of the weight), and the largest
  distance that displacement reaches from the phase's first loaded sample. A sole that tips
  about an edge does not slide there (its pivot stays put); its origin moves, which the
  phase's ``shift_m`` reports (the sole frame's in-plane displacement over the same samples).
* **Force ratio** ``|F_t| / F_n`` of each foot's total contact force (the sum over its MuJoCo
  contact points, so the friction the whole sole needs), at the samples where that foot
  carries more than :data:`LOADED_FRACTION` of the weight; single support (only that foot
  planned in contact) and double support apart.
* **CoP edge distance**: the centre of pressure of each loaded sole (normal forces of its
  contact points) to the nearest edge of its 160 x 88 mm box (0 at the edge).
* **Torques**: the servo torque per joint against the URDF effort limit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan.verification.simulate.model import SOLE_HALF_SIZE_M
from slipplan.verification.simulate.replay import Replay

__all__ = [
    "CONE_EDGE_FRACTION",
    "COP_NEAR_EDGE_M",
    "LOADED_FRACTION",
    "Metrics",
    "StancePhase",
    "measure",
]

#: A sole is loaded when its normal force exceeds this fraction of the robot's weight.
LOADED_FRACTION = 0.1
#: A loaded sole is at the cone's edge when ``|F_t| / F_n`` reaches this fraction of mu.
CONE_EDGE_FRACTION = 0.98
#: A loaded sole's CoP this close to its edge counts as near the edge (m).
COP_NEAR_EDGE_M = 5e-3
#: The sole box's centre in the sole frame (m; the URDF's collision origin, left foot; the
#: right one mirrored in y).
_BOX_CENTRE_M = (0.02, 0.0034)
FEET = ("left", "right")


@dataclass(frozen=True)
class StancePhase:
    """One planned stance phase of one foot.

    Attributes:
        foot: ``"left"`` or ``"right"``.
        t_start_s: First time of the phase (s).
        t_end_s: Last time of the phase (s).
        slide_m: Largest slide of the sole's loaded point during the phase (m); NaN if never
            loaded.
        shift_m: Largest in-plane displacement of the sole frame's origin (m; NaN if never
            loaded): the slide plus any tipping or rocking of the sole.
        mu: Lowest friction coefficient under the sole during the phase.
    """

    foot: str
    t_start_s: float
    t_end_s: float
    slide_m: float
    shift_m: float
    mu: float


@dataclass(frozen=True)
class Metrics:
    """The figures of one replay (see the module docstring).

    Attributes:
        phases: Stance phases of both feet in time order.
        fell_at_s: Trajectory time of the fall, or None.
        com_error_max_m: Largest distance of the COM from the plan's (m); NaN without a plan.
        com_error_rms_m: Its RMS over the play (m); NaN without a plan.
        ratio_single: Per foot, the largest ``|F_t|/F_n`` in single support (NaN if none).
        ratio_double: Per foot, the largest ``|F_t|/F_n`` in double support (NaN if none).
        ratio_single_p95: The 95th percentile of the single-support ratios, per foot.
        ratio_double_p95: The 95th percentile of the double-support ratios, per foot.
        cone_edge_share: Per foot, the share of its loaded samples at the friction cone's edge
            (``|F_t| >= CONE_EDGE_FRACTION * mu * F_n``: the sole slides there, however
            little); NaN when never loaded.
        cop_edge_min_m: Per foot, the smallest distance of the CoP to the sole's edge (m; 0
            at a touch-down on an edge, so see also ``cop_near_edge_share``).
        cop_near_edge_share: Per foot, the share of its loaded samples with the CoP within
            :data:`COP_NEAR_EDGE_M` of the sole's edge (the sole about to tip); NaN when never
            loaded.
        torque_ratio: Per joint, the peak ``|torque|`` / effort limit.
        torque_over_s: Time with some joint above its effort limit (s).
        max_tilt_rad: Largest trunk tilt (rad).
    """

    phases: tuple[StancePhase, ...]
    fell_at_s: float | None
    com_error_max_m: float
    com_error_rms_m: float
    ratio_single: tuple[float, float]
    ratio_double: tuple[float, float]
    ratio_single_p95: tuple[float, float]
    ratio_double_p95: tuple[float, float]
    cone_edge_share: tuple[float, float]
    cop_edge_min_m: tuple[float, float]
    cop_near_edge_share: tuple[float, float]
    torque_ratio: dict[str, float]
    torque_over_s: float
    max_tilt_rad: float

    @property
    def max_slide_m(self) -> float:
        """Largest slide of any stance phase (m; 0 with no loaded phase)."""
        slides = [p.slide_m for p in self.phases if math.isfinite(p.slide_m)]
        return max(slides, default=0.0)

    @property
    def max_shift_m(self) -> float:
        """Largest sole-origin shift of any stance phase (m; 0 with no loaded phase)."""
        return max((p.shift_m for p in self.phases if math.isfinite(p.shift_m)), default=0.0)


def _runs(flags: NDArray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.r_[0, flags.astype(int), 0]))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _stat(values: NDArray, fn: Any) -> float:
    return float(fn(values)) if values.size else math.nan


def measure(replay: Replay, plan_com: Callable[[NDArray], ArrayLike] | None = None) -> Metrics:
    """The :class:`Metrics` of ``replay``.

    Args:
        replay: A replay.
        plan_com: Callable ``t_s -> (N, 3) COM (m)`` of the plan, or None.
    """
    r = replay
    n_vec = r.sole_normal
    f_n = np.einsum("tij,tij->ti", r.force_n, n_vec)
    f_t = np.linalg.norm(r.force_n - f_n[..., None] * n_vec, axis=-1)
    loaded = f_n > LOADED_FRACTION * r.weight_n
    ratio = np.where(loaded, f_t / np.where(loaded, f_n, 1.0), np.nan)
    planned = r.planned_contacts
    single = planned.sum(axis=1) == 1
    dt = _dt(r)
    phases = []
    for i, foot in enumerate(FEET):
        for a, b in _runs(planned[:, i]):
            on = np.flatnonzero(loaded[a:b, i])
            mu = float(np.min(r.mu[a:b, i]))
            t_a, t_b = float(r.times_s[a]), float(r.times_s[b - 1])
            if on.size == 0:
                phases.append(StancePhase(foot, t_a, t_b, math.nan, math.nan, mu))
                continue
            k0 = a + int(on[0])
            nrm = n_vec[k0:b, i]
            d = r.sole_position_m[k0:b, i] - r.sole_position_m[k0, i]
            d = d - np.einsum("tj,tj->t", d, nrm)[:, None] * nrm
            shift = float(np.max(np.linalg.norm(d, axis=1)))
            v = np.where(loaded[k0:b, i, None], r.cop_velocity_mps[k0:b, i], 0.0)
            v = np.nan_to_num(v - np.einsum("tj,tj->t", v, nrm)[:, None] * nrm)
            path = np.cumsum(v, axis=0) * dt
            slide = float(np.max(np.linalg.norm(path, axis=1)))
            phases.append(StancePhase(foot, t_a, t_b, slide, shift, mu))
    phases.sort(key=lambda p: (p.t_start_s, p.foot))
    err_max = err_rms = math.nan
    if plan_com is not None:
        play = r.times_s <= r.duration_s
        err = np.linalg.norm(r.com_m[play] - np.asarray(plan_com(r.times_s[play])), axis=1)
        err_max, err_rms = float(err.max()), float(np.sqrt(np.mean(err**2)))
    hx, hy = SOLE_HALF_SIZE_M
    edge, near = [], []
    for i in (0, 1):
        cx, cy = _BOX_CENTRE_M[0], _BOX_CENTRE_M[1] * (1 if i == 0 else -1)
        cop = r.cop_m[loaded[:, i], i]
        dist = np.minimum(hx - np.abs(cop[:, 0] - cx), hy - np.abs(cop[:, 1] - cy))
        edge.append(_stat(dist, np.min))
        near.append(_stat(dist < COP_NEAR_EDGE_M, np.mean))
    torque = np.abs(r.torque_nm) / r.effort_nm
    return Metrics(
        phases=tuple(phases),
        fell_at_s=r.fell_at_s,
        com_error_max_m=err_max,
        com_error_rms_m=err_rms,
        ratio_single=tuple(_stat(ratio[single & loaded[:, i], i], np.max) for i in (0, 1)),  # type: ignore[arg-type]
        ratio_double=tuple(_stat(ratio[~single & loaded[:, i], i], np.max) for i in (0, 1)),  # type: ignore[arg-type]
        ratio_single_p95=tuple(  # type: ignore[arg-type]
            _stat(ratio[single & loaded[:, i], i], lambda v: np.percentile(v, 95)) for i in (0, 1)
        ),
        ratio_double_p95=tuple(  # type: ignore[arg-type]
            _stat(ratio[~single & loaded[:, i], i], lambda v: np.percentile(v, 95)) for i in (0, 1)
        ),
        cone_edge_share=tuple(  # type: ignore[arg-type]
            _stat(ratio[loaded[:, i], i] >= CONE_EDGE_FRACTION * r.mu[loaded[:, i], i], np.mean)
            for i in (0, 1)
        ),
        cop_edge_min_m=(edge[0], edge[1]),
        cop_near_edge_share=(near[0], near[1]),
        torque_ratio={n: float(v) for n, v in zip(r.joint_names, torque.max(axis=0), strict=True)},
        torque_over_s=float(np.any(torque > 1.0 + 1e-9, axis=1).sum() * _dt(r)),
        max_tilt_rad=float(np.max(r.trunk_tilt_rad)),
    )


def _dt(r: Replay) -> float:
    return float(r.times_s[1] - r.times_s[0]) if r.times_s.size > 1 else 0.0
