"""Per-foot labels of the wrench verification: stick, slip, tip or separation.

From the distribution of the total ground wrench (:func:`slipplan.verification.wrench.
distribute`) and the soles' kinematics: a foot declared in contact is **separation** when it
is more than ``gap_tol_m`` above the terrain or carries no normal force; **slip** when the
joints make it slide (speed above ``velocity_tol_mps``, whatever its force), or its force
leaves the friction cone (utilisation at or above 1) or its yaw moment the sole's torsional
capacity (the soft-finger bound of :mod:`slipplan.model.sole_friction`, and where that
fails the exact corner test of :mod:`slipplan.verification.corner_wrench`); **tip** when the
centre of pressure the motion needs lies beyond the soles long enough to lift a sole edge off
the floor by more than ``gap_tol_m`` (:func:`tip_lift_m`); otherwise **stick**. The decision
for the first three is that of the paper's classifier
(:func:`slipplan.model.contact.contact_states`).

Why over time: the ZMP of a joint trajectory may leave the sole for a sample or two, at a
lift-off where the swing leg's momentum changes within one sample interval. While it is out
the robot pivots about the sole's edge, ``I theta'' = F_n e`` (``e``: how far the needed CoP
lies beyond the edge); once it is back inside by ``d`` the pivoting robot's CoP sits on the
edge and the same equation with ``e = -d`` stops it. For 10 mm out over 20 ms and as far back
that is a rotation of ``g e T^2 / h^2`` = 0.6 mrad (the far edge of the sole lifts 0.1 mm; a
COM 25 cm up): the sole rocks, the robot does not tip,
and the MuJoCo replay of such walks agrees. An instant's test cannot tell that from a COM
beyond the toe, which pivots for good.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from slipplan.model.contact import contact_states
from slipplan.robots.nao.params import SOLE_LENGTH_M
from slipplan.verification.centroidal import CentroidalWrench
from slipplan.verification.kinematics import TrajectoryKinematics
from slipplan.verification.sole import FootLabel
from slipplan.verification.wrench import Distribution, distribute

__all__ = ["WrenchLabels", "tip_lift_m", "wrench_labels"]


@dataclass(frozen=True)
class WrenchLabels:
    """Labels and the distribution behind them (index 0 left, 1 right).

    Attributes:
        state: :class:`~slipplan.verification.sole.FootLabel` per foot (T, 2), int8.
        distribution: The :class:`~slipplan.verification.wrench.Distribution`.
        angle_margin_rad: ``arctan(mu) - angle(f, normal)`` per loaded foot (T, 2), rad; NaN
            unloaded.
        tip_lift_m: Lift of a sole's far edge by pivoting (T,), m (:func:`tip_lift_m`).
    """

    state: NDArray
    distribution: Distribution
    angle_margin_rad: NDArray
    tip_lift_m: NDArray


def wrench_labels(
    kin: TrajectoryKinematics,
    wrench: CentroidalWrench,
    mu: NDArray,
    *,
    gap_tol_m: float,
    velocity_tol_mps: float,
    mass_kg: float,
) -> WrenchLabels:
    """Distribute ``wrench`` over the soles of ``kin`` in contact and label each foot.

    Args:
        kin: World kinematics of the trajectory.
        wrench: Its total ground wrench per sample.
        mu: Friction coefficient under each sole (T, 2).
        gap_tol_m: Largest gap of a sole in contact (m).
        velocity_tol_mps: Largest speed of a sole at rest (m/s).
        mass_kg: The robot's mass (kg), for its inertia about a sole edge.
    """
    normal = kin.normal  # unit (slipplan.verification.kinematics normalises the terrain's normals)
    on = kin.contacts
    dist = distribute(wrench.force_n, wrench.moment_nm, wrench.com_m, kin.sole_pose, normal, mu, on)
    f_n = np.einsum("tsi,tsi->ts", dist.force_n, normal)
    f_t = np.linalg.norm(dist.force_n - f_n[..., None] * normal, axis=-1)
    speed = np.linalg.norm(kin.sole_velocity_mps, axis=-1)
    at_rest = speed <= velocity_tol_mps
    with np.errstate(invalid="ignore"):
        inside = dist.friction_utilisation < 1.0
    state = contact_states(kin.gap_m <= gap_tol_m, on & (f_n > 0.0), at_rest, inside)
    lift = tip_lift_m(kin.times_s, dist, mass_kg)
    tipping = (state != FootLabel.SEPARATION) & at_rest & (lift > gap_tol_m)[:, None]
    state = np.where(tipping, np.int8(FootLabel.TIP), state).astype(np.int8)
    loaded = on & (f_n > 0.0)
    margin = np.where(loaded, np.arctan(mu) - np.arctan2(f_t, np.where(loaded, f_n, 1.0)), np.nan)
    return WrenchLabels(state=state, distribution=dist, angle_margin_rad=margin, tip_lift_m=lift)


def tip_lift_m(times_s: NDArray, dist: Distribution, mass_kg: float) -> NDArray:
    """How far the robot pivoting about a sole edge lifts the far edge of the sole (T,), m:
    per episode of the needed CoP beyond the soles (``dist.edge_excess_m > 0``), the largest
    lift of that episode, at each of its samples (0 elsewhere).

    The episode integrates ``theta'' = F_n e / (m h^2)`` (semi-implicit Euler on the sample
    times; ``h`` the COM height above the soles, so ``m h^2`` is at most the robot's inertia
    about the edge: the rotation is overestimated) from rest until the rotation is back at
    zero; a sample with no sole pushed ends it. One still rotating at the last sample is
    continued with that sample held (the posture held after the trajectory): back to zero
    when its CoP is inside, without end (infinite lift) when it is not. The lift is
    ``theta`` times the sole's length (160 mm, its largest extent from an edge: also an
    overestimate for the 88 mm roll).

    Args:
        times_s: Sample times (T,), s.
        dist: The distribution (its ``edge_excess_m``, ``normal_force_n``, ``com_height_m``).
        mass_kg: The robot's mass (kg).
    """
    excess = dist.edge_excess_m
    out = np.zeros(excess.shape)
    starts = np.flatnonzero(excess > 0.0)
    if not starts.size:
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        accel = dist.normal_force_n * excess / (mass_kg * dist.com_height_m**2)
    accel = np.where(np.isfinite(accel) & (dist.com_height_m > 0.0), accel, np.nan)
    step = np.diff(times_s, append=2 * times_s[-1] - times_s[-2] if times_s.size > 1 else 0.0)
    # the episodes are few and short: a plain loop over Python floats, from start to start
    acc, dts, last = accel.tolist(), step.tolist(), excess.size - 1
    k = -1
    for first in starts.tolist():
        if first <= k:  # inside the previous episode
            continue
        k, theta, omega, peak = first, 0.0, 0.0, 0.0
        while k <= last and acc[k] == acc[k]:  # a NaN (no sole pushed) ends it
            omega += acc[k] * dts[k]
            theta += omega * dts[k]
            if theta <= 0.0:
                break
            peak = max(peak, theta)
            k += 1
        if k > last and (omega > 0.0 or acc[last] > 0.0):  # still pivoting at the end
            held = acc[last]
            peak = np.inf if not held < 0.0 else max(peak, theta + omega**2 / (-2.0 * held))
        out[first:k] = peak * SOLE_LENGTH_M
    return out
