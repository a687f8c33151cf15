"""Verification of a NAO joint trajectory by the paper's stick/slip classifier.

From the joint angles alone (:mod:`slipplan.verification.kinematics`): pinocchio forward kinematics
gives the whole-body COM, the sole positions and velocities, and the COM acceleration (second finite
differences). Per sample, the feet in contact (given, or inferred from gap and speed) carry the
robot as in the paper's leg-axis model (:func:`slipplan.model.stance.check_stance`): each pushes
along sole -> COM, magnitudes by non-negative least squares of
``sum_i lambda_i u_i = m (g + a)`` (two feet: least squares, the residual is reported). The
contact classifier (:func:`slipplan.model.contact.classify_contact`) then labels each foot
SEPARATION / STICK / SLIP from its gap, its velocity and that reaction, with the surface's mu
and normal under it. The trajectory is **verified** when no foot slips at any sample.

Both feet of all samples are evaluated in one pass of array operations, one array per
coordinate (:func:`slipplan.model.stance.leg_axis`, the arithmetic of ``check_stance``, with the
feet in contact as its support; :func:`slipplan.model.contact.contact_states`, the decision of
``classify_contact``): the same numbers as calling those two per sample, without their
validation and broadcasting on every batch (``tests/test_verify.py`` compares them).

A stance foot that the joint angles make slide (speed above ``velocity_tol_mps``) is SLIP
whatever its force ratio; a foot declared in contact but more than ``gap_tol_m`` above the
terrain is SEPARATION.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan._io import write_new_text
from slipplan.errors import ParameterError
from slipplan.geometry import SIDES
from slipplan.model.contact import ContactState, contact_states
from slipplan.model.robot import RobotParams
from slipplan.model.stance import leg_axis
from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots import NaoModel
from slipplan.verification.inputs import MAX_UNBALANCED_SHARE, check_trajectory
from slipplan.verification.kinematics import (
    GAP_TOL_M,
    VELOCITY_TOL_MPS,
    default_nao,
    trajectory_kinematics,
)
from slipplan.verification.surface import FrictionLike, Surface, TerrainLike

__all__ = ["VerificationReport", "WorstContact", "verify"]

#: A force-balance residual above this fraction of m|g + a| counts as unbalanced. The COM
#: acceleration is a second difference of the forward-kinematics COM: at 100 Hz a 10 um
#: wiggle of an IK that tracks the COM within 1 mm already reads as 0.1 m/s^2, 1 % of g, so
#: the threshold sits above that noise floor (planned, tracked walks stay below 1 %).
UNBALANCED_FRACTION = 0.02


@dataclass(frozen=True)
class WorstContact:
    """Where the smallest angle margin occurs.

    Attributes:
        sample: Sample index.
        time_s: Its time (s).
        foot: ``"left"`` or ``"right"``.
        margin_rad: ``arctan(mu) - angle(leg, normal)`` there (rad; negative slips).
        utilisation: ``|f_t| / (mu f_n)`` there.
        state: Contact state there.
    """

    sample: int
    time_s: float
    foot: str
    margin_rad: float
    utilisation: float
    state: ContactState


@dataclass(frozen=True, eq=False)
class VerificationReport:
    """Per-contact, per-sample verification figures (index 0 = left foot, 1 = right foot).

    Attributes:
        times_s: Sample times (T,), s.
        contacts: Feet in contact (T, 2), given or inferred.
        contacts_inferred: Whether the contacts were inferred from the kinematics.
        state: :class:`~slipplan.model.contact.ContactState` per foot (T, 2), int8.
        utilisation: ``|f_t| / (mu f_n)`` of each foot's leg-axis reaction (T, 2); NaN out
            of contact; below 1 sticks.
        angle_margin_rad: ``arctan(mu) - angle(leg, normal)`` (T, 2), rad; NaN out of contact.
        force_n: Ground reaction on the robot at each foot (T, 2, 3), N (zero out of contact).
        mu: Friction coefficient under each foot (T, 2).
        normal: Terrain normal under each foot (T, 2, 3).
        gap_m: Sole height above the terrain along its normal (T, 2), m.
        sole_position_m: Sole origins (T, 2, 3), m.
        sole_velocity_mps: Sole origin velocities (T, 2, 3), m/s.
        com_m: Whole-body COM (T, 3), m.
        com_acc_mps2: COM acceleration (T, 3), m/s^2.
        leg_length_m: Sole -> COM distance (T, 2), m; NaN out of contact.
        residual_n: Force-balance residual of the leg-axis model (T,), N (0 in flight).
        unbalanced: Residual above :data:`UNBALANCED_FRACTION` of the load (T,).
        mass_kg: Robot mass used (kg).
        missing_joints: Model joints absent from the trajectory (held at 0 rad).
        surface: Description of the surface.
    """

    times_s: NDArray
    contacts: NDArray
    contacts_inferred: bool
    state: NDArray
    utilisation: NDArray
    angle_margin_rad: NDArray
    force_n: NDArray
    mu: NDArray
    normal: NDArray
    gap_m: NDArray
    sole_position_m: NDArray
    sole_velocity_mps: NDArray
    com_m: NDArray
    com_acc_mps2: NDArray
    leg_length_m: NDArray
    residual_n: NDArray
    unbalanced: NDArray
    mass_kg: float
    missing_joints: tuple[str, ...]
    surface: str

    @property
    def slip(self) -> NDArray:
        """Samples and feet that slip (T, 2) bool."""
        return self.state == ContactState.SLIP

    @property
    def verified(self) -> bool:
        """No foot slips at any sample, and the contact model balances the trajectory
        (:attr:`matches`): a verdict on a trajectory it cannot balance would not be true."""
        return self.matches and not bool(np.any(self.slip))

    @property
    def unbalanced_share(self) -> float:
        """Share of the samples with a foot on the ground that the contact model cannot
        balance (0 when no sample has a contact)."""
        loaded = np.any(self.contacts, axis=1)
        count = int(np.sum(loaded))
        return float(np.sum(self.unbalanced & loaded)) / count if count else 0.0

    @property
    def matches(self) -> bool:
        """At most :data:`~slipplan.verification.inputs.MAX_UNBALANCED_SHARE` of the loaded
        samples are unbalanced; beyond it the trajectory does not match the surface or the
        model and no verdict is given."""
        return self.unbalanced_share <= MAX_UNBALANCED_SHARE

    @property
    def mismatch(self) -> str:
        """Why no verdict is given (``""`` when :attr:`matches`)."""
        if self.matches:
            return ""
        loaded = int(np.sum(np.any(self.contacts, axis=1)))
        return (
            f"the trajectory does not match the surface or the model: "
            f"{int(np.sum(self.unbalanced))} of {loaded} samples with a foot on the ground "
            f"({100 * self.unbalanced_share:.0f} %, more than "
            f"{100 * MAX_UNBALANCED_SHARE:g} %) cannot be balanced (largest residual "
            f"{float(np.max(self.residual_n)):.3g} N); check the surface (a slope checked "
            "with --mu?), the time unit and the joints"
        )

    @property
    def verdict(self) -> str:
        """``"verified"``, ``"slip found"`` or, when the contact model cannot balance the
        trajectory, ``"does not match the surface or the model"``."""
        if not self.matches:
            return "does not match the surface or the model"
        return "verified" if self.verified else "slip found"

    @property
    def stance_samples(self) -> NDArray:
        """Samples where each foot is loaded on the ground (STICK or SLIP), (2,) counts."""
        return np.sum(self.state != ContactState.SEPARATION, axis=0)

    @property
    def slip_share(self) -> NDArray:
        """Share of each foot's stance samples that slip (2,); NaN without stance."""
        stance = self.stance_samples
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(stance > 0, np.sum(self.slip, axis=0) / np.maximum(stance, 1), np.nan)

    @property
    def max_utilisation(self) -> float:
        """Largest utilisation of a loaded foot (NaN when no foot is ever loaded)."""
        loaded = self.state != ContactState.SEPARATION
        return float(np.max(self.utilisation[loaded])) if np.any(loaded) else math.nan

    @property
    def worst(self) -> WorstContact | None:
        """The smallest angle margin of a loaded foot and where it occurs (None if none)."""
        loaded = self.state != ContactState.SEPARATION
        if not np.any(loaded):
            return None
        margins = np.where(loaded, self.angle_margin_rad, np.inf)
        k, i = np.unravel_index(int(np.argmin(margins)), margins.shape)
        return WorstContact(
            sample=int(k),
            time_s=float(self.times_s[k]),
            foot=SIDES[i],
            margin_rad=float(self.angle_margin_rad[k, i]),
            utilisation=float(self.utilisation[k, i]),
            state=ContactState(int(self.state[k, i])),
        )

    def summary(self) -> str:
        """A few lines of text: verdict, worst margin and where, slip shares."""
        lines = [
            f"verdict: {self.verdict} ({self.times_s.size} samples, "
            f"{self.times_s[-1] - self.times_s[0]:.3f} s, surface {self.surface})"
        ]
        worst = self.worst
        if worst is None:
            lines.append("no foot is loaded on the ground at any sample")
        else:
            lines.append(
                f"worst angle margin {math.degrees(worst.margin_rad):+.2f} deg "
                f"(utilisation {worst.utilisation:.3f}) at sample {worst.sample}, "
                f"t={worst.time_s:.3f} s, {worst.foot} foot ({worst.state.name.lower()})"
            )
        for i, foot in enumerate(SIDES):
            share = self.slip_share[i]
            text = "no stance" if math.isnan(share) else f"{100 * share:.1f}% slip"
            lines.append(f"{foot} foot: {int(self.stance_samples[i])} stance samples, {text}")
        if np.any(self.unbalanced):
            lines.append(
                f"{int(np.sum(self.unbalanced))} samples the leg-axis model cannot balance "
                f"(max residual {float(np.max(self.residual_n)):.3g} N)"
            )
        if self.contacts_inferred:
            lines.append("contacts inferred from sole gap and speed")
        if self.missing_joints:
            lines.append(f"joints held at 0 rad: {', '.join(self.missing_joints)}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (NaN and infinity become ``null``)."""
        worst = self.worst
        return {
            "verdict": self.verdict,
            "verified": self.verified,
            "surface": self.surface,
            "mass_kg": self.mass_kg,
            "contacts_inferred": self.contacts_inferred,
            "missing_joints": list(self.missing_joints),
            "max_utilisation": _clean(self.max_utilisation),
            "slip_share": {
                f: _clean(float(s)) for f, s in zip(SIDES, self.slip_share, strict=True)
            },
            "worst": None
            if worst is None
            else {
                "sample": worst.sample,
                "time_s": worst.time_s,
                "foot": worst.foot,
                "margin_rad": worst.margin_rad,
                "utilisation": _clean(worst.utilisation),
                "state": worst.state.name.lower(),
            },
            "samples": {
                "times_s": _clean(self.times_s),
                "contacts": self.contacts.tolist(),
                "state": [[ContactState(int(s)).name.lower() for s in row] for row in self.state],
                "utilisation": _clean(self.utilisation),
                "angle_margin_rad": _clean(self.angle_margin_rad),
                "force_n": _clean(self.force_n),
                "mu": _clean(self.mu),
                "gap_m": _clean(self.gap_m),
                "sole_position_m": _clean(self.sole_position_m),
                "sole_velocity_mps": _clean(self.sole_velocity_mps),
                "com_m": _clean(self.com_m),
                "com_acc_mps2": _clean(self.com_acc_mps2),
                "residual_n": _clean(self.residual_n),
            },
        }

    def to_json(self, path: str | Path, *, force: bool = False) -> Path:
        """Write :meth:`to_dict` as JSON; never overwrites without ``force``."""
        text = json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n"
        return write_new_text(path, text, force=force)


def _clean(value: Any) -> Any:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        v = float(arr)
        return v if math.isfinite(v) else None
    return [_clean(v) for v in arr]


def _unit_xyz(normal: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """x, y, z of ``normal / |normal|`` (..., 3), the normalisation of the classifier."""
    x, y, z = normal[..., 0], normal[..., 1], normal[..., 2]
    norm = np.sqrt(x * x + y * y + z * z)
    return x / norm, y / norm, z / norm


_LAST_ROBOT: list[tuple[NaoModel, RobotParams]] = []


def _default_robot(nao: NaoModel) -> RobotParams:
    """NAO's leg range with the loaded model's mass (kept for the last model)."""
    if not _LAST_ROBOT or _LAST_ROBOT[0][0] is not nao:
        _LAST_ROBOT[:] = [(nao, dataclasses.replace(RobotParams.nao(), mass_kg=nao.mass_kg))]
    return _LAST_ROBOT[0][1]


def verify(
    trajectory: JointTrajectory,
    surface: Surface | float | FrictionLike | tuple[TerrainLike, FrictionLike | float],
    contacts: Any = None,
    *,
    robot: RobotParams | None = None,
    nao: NaoModel | None = None,
    anchor_xy_m: Any = (0.0, 0.0),
    anchor_yaw_rad: float = 0.0,
    gap_tol_m: float = GAP_TOL_M,
    velocity_tol_mps: float = VELOCITY_TOL_MPS,
) -> VerificationReport:
    """Verify a joint trajectory against slipping, from its joint angles alone.

    Args:
        trajectory: NAO joint angles over time.
        surface: A :class:`~slipplan.verification.surface.Surface`, or what
            :meth:`Surface.of <slipplan.verification.surface.Surface.of>` turns into one: a
            friction coefficient (level ground at z = 0), a FrictionMap (level ground), or a
            ``(terrain, friction or mu)`` pair.
        contacts: Feet in contact (T, 2) ``[left, right]``; default ``trajectory.contacts``;
            inferred (gap and speed within the tolerances) when both are ``None``.
        robot: Mass and gravity for the forces; default :meth:`RobotParams.nao` with the mass
            of the loaded model.
        nao: Loaded model (default :func:`~slipplan.verification.kinematics.default_nao`, the
            packaged model loaded once per process).
        anchor_xy_m: World (x, y) of the first stance sole (m); matters on uneven terrain
            and friction maps.
        anchor_yaw_rad: Heading of the first stance sole (rad).
        gap_tol_m: Largest gap of a sole in contact (m).
        velocity_tol_mps: Largest speed of a sole at rest (m/s).

    Returns:
        A :class:`VerificationReport`.

    Raises:
        ParameterError: A bad surface, contacts of the wrong shape, a bad tolerance, or a
            trajectory that cannot be judged
            (:func:`~slipplan.verification.inputs.check_trajectory`: a missing leg joint, a
            joint outside its limits, times that are not seconds).
    """
    ground = Surface.of(surface)
    terrain, friction = ground.terrain, ground.friction
    nao = default_nao() if nao is None else nao
    check_trajectory(trajectory, nao)  # what cannot be judged is refused before any physics
    robot = _default_robot(nao) if robot is None else robot
    kin = trajectory_kinematics(
        trajectory,
        contacts=contacts,
        terrain=terrain,
        nao=nao,
        anchor_xy_m=anchor_xy_m,
        anchor_yaw_rad=anchor_yaw_rad,
        gap_tol_m=gap_tol_m,
        velocity_tol_mps=velocity_tol_mps,
    )
    n = trajectory.n_samples
    soles = kin.sole_position_m
    mu = np.asarray(friction.mu(soles[..., 0], soles[..., 1]), dtype=float).reshape(n, 2)
    bad = ~(np.isfinite(mu) & (mu > 0.0))
    if np.any(bad):
        raise ParameterError("surface mu", float(mu[bad].flat[0]), "finite mu > 0 everywhere")
    # One pass over both feet of every sample, one array per coordinate: the feet in contact
    # carry the robot (both: two-leg least squares; one: that leg alone), the others nothing.
    on = kin.contacts
    com, acc = kin.com_m, kin.com_acc_mps2
    ax, ay, az = acc[:, 0] + 0.0, acc[:, 1] + 0.0, acc[:, 2] + robot.gravity_mps2  # a + g
    load = (robot.mass_kg * ax, robot.mass_kg * ay, robot.mass_kg * az)
    nrm = _unit_xyz(kin.normal)
    for name, value in (("normal", kin.normal), ("gap_m", kin.gap_m)):  # from the terrain
        if not np.all(np.isfinite(value)):
            found = float(value[~np.isfinite(value)][0])
            raise ParameterError(name, found, "finite values (no NaN or infinity)")
    legs = leg_axis(
        tuple(com[:, i, None] - soles[..., i] for i in range(3)), nrm, mu, load, support=on
    )
    vel = kin.sole_velocity_mps
    speed = np.sqrt(
        vel[..., 0] * vel[..., 0] + vel[..., 1] * vel[..., 1] + vel[..., 2] * vel[..., 2]
    )
    state = contact_states(
        kin.gap_m <= gap_tol_m,
        legs.normal_force_n > 0.0,
        speed <= velocity_tol_mps,
        legs.tangential_force_n < mu * legs.normal_force_n,
    )
    utilisation = np.where(on, legs.ratio / mu, np.nan)
    flying = ~(on[:, 0] | on[:, 1])
    weight = robot.mass_kg * np.sqrt(ax * ax + ay * ay + az * az)
    return VerificationReport(
        times_s=kin.times_s,
        contacts=kin.contacts,
        contacts_inferred=kin.contacts_inferred,
        state=state,
        utilisation=utilisation,
        angle_margin_rad=np.where(on, legs.margin_rad, np.nan),
        force_n=np.stack(legs.force_n, axis=-1),
        mu=mu,
        normal=kin.normal,
        gap_m=kin.gap_m,
        sole_position_m=soles,
        sole_velocity_mps=kin.sole_velocity_mps,
        com_m=kin.com_m,
        com_acc_mps2=kin.com_acc_mps2,
        leg_length_m=np.where(on, legs.length_m, np.nan),
        residual_n=legs.residual_n,
        unbalanced=~flying & (legs.residual_n > UNBALANCED_FRACTION * weight),
        mass_kg=robot.mass_kg,
        missing_joints=tuple(j for j in nao.joint_names if j not in trajectory.joint_names),
        surface=ground.description,
    )
