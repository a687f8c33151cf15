"""Verification of a NAO joint trajectory against slipping and tipping, from its joint angles.

Two models (``model``):

* ``"wrench"`` (the default: NAO's feet are 160 x 88 mm soles): the whole-body centroidal
  momentum gives the total ground wrench at each sample
  (:mod:`slipplan.verification.centroidal`: ``F = m (c'' - g)``, ``M_G = dL_G/dt``); it is
  distributed over the stance soles by the smallest worst utilisation with each sole's CoP on
  its rectangle and its force in its cone (:mod:`slipplan.verification.wrench`), and each
  foot is labelled stick, slip or tip (:mod:`slipplan.verification.labels`). The trajectory
  is verified when no foot slips or tips at any sample.
* ``"leg_axis"`` (the paper's model), as follows.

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
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan.errors import ParameterError
from slipplan.model.contact import contact_states
from slipplan.model.robot import RobotParams
from slipplan.model.stance import leg_axis
from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots import NaoModel
from slipplan.verification.centroidal import placed_wrench
from slipplan.verification.inputs import JOINT_LIMIT_TOLERANCE_RAD, check_trajectory
from slipplan.verification.kinematics import (
    GAP_TOL_M,
    VELOCITY_TOL_MPS,
    batched_kinematics,
    configurations,
    default_nao,
    trajectory_kinematics,
)
from slipplan.verification.labels import wrench_labels
from slipplan.verification.report import VerificationReport, WorstContact
from slipplan.verification.sole import FootLabel, sole_margin_m
from slipplan.verification.surface import FrictionLike, Surface, TerrainLike
from slipplan.verification.wrench import UNBALANCED_FRACTION

__all__ = [
    "DOUBLE_SUPPORT",
    "MODELS",
    "UNBALANCED_FRACTION",
    "VerificationReport",
    "WorstContact",
    "verify",
]

#: The verification models: NAO's sole wrench cones (the default) and the paper's leg axis.
MODELS = ("wrench", "leg_axis")
#: How the wrench model splits a double support: the friction-optimal split (the default),
#: also the servo-compliance split's trailing sole in its cone
#: (:mod:`slipplan.verification.compliance`), or that sole's estimated slide within
#: :data:`~slipplan.verification.slide.SLIP_MARGIN_M` (:mod:`slipplan.verification.slide`).
DOUBLE_SUPPORT = ("friction_optimal", "compliance", "slide")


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
    contacts: ArrayLike | None = None,
    *,
    robot: RobotParams | None = None,
    nao: NaoModel | None = None,
    anchor_xy_m: ArrayLike = (0.0, 0.0),
    anchor_yaw_rad: float = 0.0,
    gap_tol_m: float = GAP_TOL_M,
    velocity_tol_mps: float = VELOCITY_TOL_MPS,
    model: str = "wrench",
    joint_limit_tol_rad: float | None = JOINT_LIMIT_TOLERANCE_RAD,
    double_support: str = "friction_optimal",
    effort_limits: bool | None = None,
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
        model: ``"wrench"`` (soles with area, the default) or ``"leg_axis"`` (the paper's).
        joint_limit_tol_rad: How far past its URDF limits a joint may be (rad); ``None``
            lifts the check (analytic postures beyond NAO's range).
        double_support: Wrench model: ``"friction_optimal"`` (the default) judges a double
            support by the split that loads the cones least; ``"compliance"`` also requires
            the trailing sole's force under the position-controlled legs' split inside its
            cone (:func:`slipplan.verification.compliance.trailing_utilisation`; measured
            against the MuJoCo replay in the README, "Where verify and the replay part");
            ``"slide"`` instead requires that sole's estimated slide where the split leaves
            its cone to stay within 1 mm (:func:`slipplan.verification.slide.
            trailing_slides`, the replay's own margin; the report's ``slide_m``).
        effort_limits: Wrench model: also judge each single-support sole by what its
            ankle's URDF effort limit leaves of the wrench: where the ankle would need more,
            the sole must carry ``|F_t| + |dF|``, ``dF`` the force tilt of the moment it
            does not get (:mod:`slipplan.verification.effort`; the report's
            ``effort_tilt_n``). ``None`` (the default): on under the wrench model, off under
            ``leg_axis`` (the paper's robot has no such limit); ``True`` needs the wrench
            model; ``False`` gives the friction test alone.

    Returns:
        A :class:`VerificationReport`.

    Raises:
        ParameterError: A bad surface, contacts of the wrong shape, a bad tolerance, or a
            trajectory that cannot be judged
            (:func:`~slipplan.verification.inputs.check_trajectory`: a missing leg joint, a
            joint outside its limits, times that are not seconds).
    """
    if model not in MODELS:
        raise ParameterError("model", model, "'wrench' or 'leg_axis'")
    if double_support not in DOUBLE_SUPPORT:
        raise ParameterError(
            "double_support", double_support, "'friction_optimal', 'compliance' or 'slide'"
        )
    if effort_limits and model != "wrench":
        raise ParameterError("effort_limits", effort_limits, "False or None under 'leg_axis'")
    ground = Surface.of(surface)
    terrain, friction = ground.terrain, ground.friction
    nao = default_nao() if nao is None else nao
    # what cannot be judged is refused before any physics
    check_trajectory(trajectory, nao, joint_limit_tol_rad)
    robot = _default_robot(nao) if robot is None else robot
    placement: dict[str, Any] = dict(
        contacts=contacts,
        terrain=terrain,
        anchor_xy_m=anchor_xy_m,
        anchor_yaw_rad=anchor_yaw_rad,
        gap_tol_m=gap_tol_m,
        velocity_tol_mps=velocity_tol_mps,
    )
    if model == "wrench":
        kin, wrench = placed_wrench(trajectory, nao, gravity_mps2=robot.gravity_mps2, **placement)
    else:
        kin = trajectory_kinematics(trajectory, nao=nao, **placement)
    n = trajectory.n_samples
    soles = kin.sole_position_m
    mu = np.asarray(friction.mu(soles[..., 0], soles[..., 1]), dtype=float).reshape(n, 2)
    bad = ~(np.isfinite(mu) & (mu > 0.0))
    if np.any(bad):
        raise ParameterError("surface mu", float(mu[bad].flat[0]), "finite mu > 0 everywhere")
    for name, value in (("normal", kin.normal), ("gap_m", kin.gap_m)):  # from the terrain
        if not np.all(np.isfinite(value)):
            found = float(value[~np.isfinite(value)][0])
            raise ParameterError(name, found, "finite values (no NaN or infinity)")
    if model == "wrench":
        report = _wrench_report(
            trajectory, kin, wrench, mu, robot, nao, ground.description, placement
        )
        if double_support == "compliance":
            report = _servo_split(report, trajectory, kin, wrench, nao)
        elif double_support == "slide":
            report = _servo_slide(report, trajectory, kin, wrench, nao)
        if effort_limits is False:
            return report
        from slipplan.verification.effort import effort_limited

        return effort_limited(report, trajectory, kin, nao)
    # One pass over both feet of every sample, one array per coordinate: the feet in contact
    # carry the robot (both: two-leg least squares; one: that leg alone), the others nothing.
    on = kin.contacts
    com, acc = kin.com_m, kin.com_acc_mps2
    ax, ay, az = acc[:, 0] + 0.0, acc[:, 1] + 0.0, acc[:, 2] + robot.gravity_mps2  # a + g
    load = (robot.mass_kg * ax, robot.mass_kg * ay, robot.mass_kg * az)
    nrm = _unit_xyz(kin.normal)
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
        cop_m=soles,
        cop_margin_m=np.where(on, _origin_margin(kin.sole_pose), np.nan),
    )


def _servo_split(
    report: VerificationReport, trajectory: JointTrajectory, kin: Any, wrench: Any, nao: NaoModel
) -> VerificationReport:
    """``report`` with the compliance split's trailing-sole utilisation where it is the
    larger, and such a sole slipping where that utilisation reaches 1."""
    from slipplan.verification.compliance import trailing_utilisation

    servo = trailing_utilisation(
        nao, configurations(trajectory, nao), kin.torso_pose, kin.com_m, wrench.force_n,
        wrench.moment_nm, kin.contacts, kin.normal, report.mu,
    )  # fmt: skip
    return report.stricter(servo)


def _servo_slide(
    report: VerificationReport, trajectory: JointTrajectory, kin: Any, wrench: Any, nao: NaoModel
) -> VerificationReport:
    """``report`` with the trailing soles' estimated slides (tangential forces of the
    servo-compliance split, friction limits from the normal forces of ``report``'s split),
    and such a sole slipping from
    the sample its slide passes :data:`~slipplan.verification.slide.SLIP_MARGIN_M` to the
    end of its double support."""
    from slipplan.verification.slide import SLIP_MARGIN_M, trailing_slides

    slides = trailing_slides(
        nao, configurations(trajectory, nao), kin.times_s, kin.torso_pose, kin.com_m,
        wrench.force_n, wrench.moment_nm, kin.contacts, kin.normal, report.mu,
        normal_force_n=np.einsum("tsi,tsi->ts", report.force_n, report.normal),
    )  # fmt: skip
    slips = (slides.slide_m > SLIP_MARGIN_M) & (report.state == FootLabel.STICK)
    return dataclasses.replace(
        report,
        state=np.where(slips, np.int8(FootLabel.SLIP), report.state).astype(np.int8),
        slide_m=slides.slide_m,
    )


def _origin_margin(sole_pose: NDArray) -> NDArray:
    """The sole points' distance to their sole edges (T, 2), m (the leg-axis CoP)."""
    zero = np.zeros((sole_pose.shape[0], 2))
    return np.stack([sole_margin_m(zero, side) for side in (0, 1)], axis=1)


def _wrench_report(
    trajectory: JointTrajectory,
    kin: Any,
    wrench: Any,
    mu: NDArray,
    robot: RobotParams,
    nao: NaoModel,
    description: str,
    placement: dict[str, Any],
) -> VerificationReport:
    """The report of the wrench model (see :mod:`slipplan.verification.labels`)."""
    scale = robot.mass_kg / float(
        np.sum(batched_kinematics(nao).body_mass)
    )  # a robot of another mass
    force, moment = scale * wrench.force_n, scale * wrench.moment_nm
    wrench = dataclasses.replace(wrench, force_n=force, moment_nm=moment)
    labels = wrench_labels(
        kin,
        wrench,
        mu,
        gap_tol_m=placement["gap_tol_m"],
        velocity_tol_mps=placement["velocity_tol_mps"],
        mass_kg=robot.mass_kg,
    )
    dist = labels.distribution
    on = kin.contacts
    flying = ~(on[:, 0] | on[:, 1])
    weight = np.linalg.norm(force, axis=1)
    height = np.maximum(dist.tip_tolerance_m / UNBALANCED_FRACTION, 0.0)
    unbalanced = ~flying & (
        (dist.residual_n > UNBALANCED_FRACTION * weight)
        # a moment residual with the CoP beyond the soles is the pivoting moment, judged as
        # tip (labels.tip_lift_m), not a wrench the contacts cannot explain
        | ((dist.moment_residual_nm > UNBALANCED_FRACTION * weight * height) & ~dist.tip)
    )
    leg = np.linalg.norm(kin.com_m[:, None] - kin.sole_position_m, axis=-1)
    return VerificationReport(
        times_s=kin.times_s,
        contacts=on,
        contacts_inferred=kin.contacts_inferred,
        state=labels.state,
        utilisation=np.where(on, dist.utilisation, np.nan),
        angle_margin_rad=labels.angle_margin_rad,
        force_n=dist.force_n,
        mu=mu,
        normal=kin.normal,
        gap_m=kin.gap_m,
        sole_position_m=kin.sole_position_m,
        sole_velocity_mps=kin.sole_velocity_mps,
        com_m=kin.com_m,
        com_acc_mps2=kin.com_acc_mps2,
        leg_length_m=np.where(on, leg, np.nan),
        residual_n=dist.residual_n,
        unbalanced=unbalanced,
        mass_kg=robot.mass_kg,
        missing_joints=tuple(j for j in nao.joint_names if j not in trajectory.joint_names),
        surface=description,
        model="wrench",
        cop_m=dist.cop_m,
        cop_margin_m=dist.cop_margin_m,
        yaw_moment_nm=dist.yaw_moment_nm,
        yaw_utilisation=dist.yaw_utilisation,
        moment_nm=moment,
        moment_residual_nm=dist.moment_residual_nm,
        exact=dist.exact,
    )
