"""Per-foot labels of the wrench verification: stick, slip, tip or separation.

From the distribution of the total ground wrench (:func:`slipplan.verification.wrench.
distribute`) and the soles' kinematics: a foot declared in contact is **separation** when it
is more than ``gap_tol_m`` above the terrain or carries no normal force; **slip** when the
joints make it slide (speed above ``velocity_tol_mps``, whatever its force), or its force
leaves the friction cone (utilisation at or above 1) or its yaw moment the sole's torsional
capacity; **tip** when no distribution keeps the centres of pressure on the soles; otherwise
**stick**. The decision for the first three is that of the paper's classifier
(:func:`slipplan.model.contact.contact_states`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipplan.model.contact import contact_states
from slipplan.verification.centroidal import CentroidalWrench
from slipplan.verification.kinematics import TrajectoryKinematics
from slipplan.verification.sole import FootLabel
from slipplan.verification.wrench import Distribution, distribute

__all__ = ["WrenchLabels", "wrench_labels"]


@dataclass(frozen=True)
class WrenchLabels:
    """Labels and the distribution behind them (index 0 left, 1 right).

    Attributes:
        state: :class:`~slipplan.verification.sole.FootLabel` per foot (T, 2), int8.
        distribution: The :class:`~slipplan.verification.wrench.Distribution`.
        angle_margin_rad: ``arctan(mu) - angle(f, normal)`` per loaded foot (T, 2), rad; NaN
            unloaded.
    """

    state: NDArray
    distribution: Distribution
    angle_margin_rad: NDArray


def wrench_labels(
    kin: TrajectoryKinematics,
    wrench: CentroidalWrench,
    mu: NDArray,
    *,
    gap_tol_m: float,
    velocity_tol_mps: float,
) -> WrenchLabels:
    """Distribute ``wrench`` over the soles of ``kin`` in contact and label each foot.

    Args:
        kin: World kinematics of the trajectory.
        wrench: Its total ground wrench per sample.
        mu: Friction coefficient under each sole (T, 2).
        gap_tol_m: Largest gap of a sole in contact (m).
        velocity_tol_mps: Largest speed of a sole at rest (m/s).
    """
    normal = kin.normal  # unit (slipplan.verification.kinematics normalises the terrain's normals)
    on = kin.contacts
    dist = distribute(wrench.force_n, wrench.moment_nm, wrench.com_m, kin.sole_pose, normal, mu, on)
    f_n = np.einsum("tsi,tsi->ts", dist.force_n, normal)
    f_t = np.linalg.norm(dist.force_n - f_n[..., None] * normal, axis=-1)
    speed = np.linalg.norm(kin.sole_velocity_mps, axis=-1)
    at_rest = speed <= velocity_tol_mps
    with np.errstate(invalid="ignore"):
        inside = (dist.utilisation < 1.0) & (dist.yaw_utilisation <= 1.0)
    state = contact_states(kin.gap_m <= gap_tol_m, on & (f_n > 0.0), at_rest, inside)
    tipping = (state != FootLabel.SEPARATION) & at_rest & dist.tip[:, None]
    state = np.where(tipping, np.int8(FootLabel.TIP), state).astype(np.int8)
    loaded = on & (f_n > 0.0)
    margin = np.where(loaded, np.arctan(mu) - np.arctan2(f_t, np.where(loaded, f_n, 1.0)), np.nan)
    return WrenchLabels(state=state, distribution=dist, angle_margin_rad=margin)
