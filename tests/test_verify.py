"""Kinematics of joint trajectories and their leg-axis verification against the foundation's
classifier (the wrench model: test_wrench_verify.py)."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from matplotlib.figure import Figure
from postures import nao, standing

from slipplan.errors import IKFailed, OutputExists, ParameterError
from slipplan.geometry import surface_frame
from slipplan.model.contact import ContactState
from slipplan.model.critical_mu import critical_mu
from slipplan.model.robot import RobotParams
from slipplan.model.stance import check_stance
from slipplan.motion.trajectory import JointTrajectory
from slipplan.plots.verify import utilisation_figure
from slipplan.robots.nao.params import LEFT_LEG, RIGHT_LEG
from slipplan.robots.nao.posture import stance_posture
from slipplan.terrain import FrictionMap
from slipplan.verification.differences import derivative
from slipplan.verification.kinematics import (
    first_anchor,
    relative_kinematics,
    relative_kinematics_pinocchio,
    trajectory_kinematics,
)
from slipplan.verification.surface import Surface
from slipplan.verification.verify import verify as verify_any_model

HIP_Y_M = 0.05


def verify(*args, **kwargs):
    """The paper's leg-axis verification, which this file tests."""
    return verify_any_model(*args, model="leg_axis", **kwargs)


_nao = nao
_standing = standing


# --- finite differences -------------------------------------------------------------------


def test_derivative_is_exact_for_quadratics_on_uneven_grids() -> None:
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.005, 0.02, 30))
    y = 3.0 - 2.0 * t + 4.5 * t**2
    np.testing.assert_allclose(derivative(y, t), -2.0 + 9.0 * t, atol=1e-9)
    np.testing.assert_allclose(derivative(y, t, order=2), np.full_like(t, 9.0), atol=1e-6)
    # Second order inside (halving the step quarters the error), first order at the ends.
    inner, ends = [], []
    for dt in (0.02, 0.01):
        tt = np.arange(0.0, 1.0, dt)
        err = np.abs(derivative(np.sin(5 * tt), tt, 2) + 25 * np.sin(5 * tt))
        inner.append(err[1:-1].max())
        ends.append(err[[0, -1]].max())
    assert 3.5 < inner[0] / inner[1] < 4.5
    assert 1.5 < ends[0] / ends[1] < 2.5


# --- placement and kinematics ------------------------------------------------------------


def test_batched_forward_kinematics_matches_pinocchio() -> None:
    nao = _nao()
    rng = np.random.default_rng(4)
    lower, upper = nao.joint_limits()
    positions = rng.uniform(lower, upper, size=(40, len(nao.joint_names)))
    trajectory = JointTrajectory(np.arange(40) * 0.01, nao.joint_names, positions)
    com, soles = relative_kinematics(trajectory, nao)
    com_ref, soles_ref = relative_kinematics_pinocchio(trajectory, nao)
    np.testing.assert_allclose(com, com_ref, atol=1e-14)
    np.testing.assert_allclose(soles, soles_ref, atol=1e-14)


def test_placement_reproduces_the_posture_in_the_world() -> None:
    left, right = np.array([0.2, 0.3, 0.0]), np.array([0.28, 0.2, 0.0])
    com = 0.6 * left + 0.4 * right + np.array([0.0, 0.0, 0.25])
    trajectory = _standing(left, right, com)
    kin = trajectory_kinematics(trajectory, nao=_nao(), anchor_xy_m=left[:2])
    np.testing.assert_allclose(kin.com_m, np.tile(com, (4, 1)), atol=1e-9)
    np.testing.assert_allclose(kin.sole_position_m[:, 1], np.tile(right, (4, 1)), atol=1e-9)
    np.testing.assert_allclose(
        kin.sole_pose[:, :, :3, :3], np.broadcast_to(np.eye(3), (4, 2, 3, 3)), atol=1e-9
    )
    np.testing.assert_allclose(kin.com_acc_mps2, 0.0, atol=1e-9)
    # A heading turns the whole posture about the anchor sole.
    yaw = 0.7
    turned = trajectory_kinematics(trajectory, nao=_nao(), anchor_xy_m=left[:2], anchor_yaw_rad=yaw)
    rot = surface_frame((0.0, 0.0, 1.0), yaw)
    np.testing.assert_allclose(turned.com_m[0], left + rot @ (com - left), atol=1e-9)


def test_first_anchor_is_the_left_sole_unless_only_the_right_one_stands() -> None:
    assert first_anchor(None) == 0
    for row, expected in (((1, 1), 0), ((1, 0), 0), ((0, 1), 1), ((0, 0), 0)):
        assert first_anchor(np.array([row, (1, 1)], dtype=bool)) == expected
    # Standing on the right foot only: the right sole is put at anchor_xy_m.
    left, right = np.array([0.2, 0.3, 0.0]), np.array([0.28, 0.2, 0.0])
    flags = np.tile([False, True], (4, 1))
    trajectory = _standing(left, right, right + np.array([0.0, 0.0, 0.25]), contacts=flags)
    kin = trajectory_kinematics(trajectory, nao=_nao(), anchor_xy_m=right[:2])
    assert kin.anchor[0] == first_anchor(flags) == 1
    np.testing.assert_allclose(kin.sole_position_m[:, 1], np.tile(right, (4, 1)), atol=1e-9)
    np.testing.assert_allclose(kin.sole_position_m[:, 0], np.tile(left, (4, 1)), atol=1e-9)


def test_com_acceleration_and_sole_velocity_match_pinocchio() -> None:
    """Left sole anchored, the right leg and arms swing: finite differences vs pin's exact."""
    nao = _nao()
    base = stance_posture((0, HIP_Y_M, 0), (0, -HIP_Y_M, 0), (0, 0, 0.26), nao=nao).joints_rad
    t = np.arange(0.0, 0.5, 0.002)
    names = tuple(base)
    amp = {"RHipPitch": 0.3, "RKneePitch": 0.4, "RHipRoll": -0.1, "LShoulderPitch": 0.5}
    omega = 2.0 * math.pi * 2.0
    pos = np.array([[base[n] + amp.get(n, 0.0) * math.sin(omega * s) for n in names] for s in t])
    vel = np.array([[amp.get(n, 0.0) * omega * math.cos(omega * s) for n in names] for s in t])
    acc = np.array([[-amp.get(n, 0.0) * omega**2 * math.sin(omega * s) for n in names] for s in t])
    contacts = np.tile([True, False], (t.size, 1))
    kin = trajectory_kinematics(JointTrajectory(t, names, pos, contacts), nao=nao)
    np.testing.assert_allclose(
        kin.torso_pose, np.broadcast_to(kin.torso_pose[0], kin.torso_pose.shape), atol=1e-12
    )
    rot = kin.torso_pose[0, :3, :3]
    model, data = nao.model, nao.data
    frame = nao.frame_id("r_sole")
    inner = slice(2, -2)
    for k in range(t.size)[inner][::25]:
        q, v, a = (
            nao.configuration(dict(zip(names, x, strict=True))) for x in (pos[k], vel[k], acc[k])
        )
        v, a = v[1:], a[1:]  # tangent vectors: nv = nq - 1 (quaternion)
        v[:6] = a[:6] = 0.0
        pin.centerOfMass(model, data, q, v, a)
        np.testing.assert_allclose(kin.com_acc_mps2[k], rot @ data.acom[0], atol=2e-3)
        pin.forwardKinematics(model, data, q, v)
        sole_v = pin.getFrameVelocity(model, data, frame, pin.LOCAL_WORLD_ALIGNED).linear
        np.testing.assert_allclose(kin.sole_velocity_mps[k, 1], rot @ sole_v, rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(kin.sole_velocity_mps[:, 0], 0.0, atol=1e-12)  # the anchor


def test_anchor_hands_over_and_contacts_are_inferred() -> None:
    """Shift weight, lift the right foot, put it down, lift the left: both anchors used."""
    nao = _nao()
    left, right = np.array([0.0, HIP_Y_M, 0.0]), np.array([0.0, -HIP_Y_M, 0.0])
    keys = [  # (left sole, right sole, COM)
        (left, right, np.array([0.0, 0.0, 0.25])),
        (left, right + np.array([0, 0, 0.02]), np.array([0.0, HIP_Y_M, 0.25])),
        (left, right, np.array([0.0, 0.0, 0.25])),
        (left + np.array([0, 0, 0.02]), right, np.array([0.0, -HIP_Y_M, 0.25])),
    ]
    rows = []
    for lsole, rsole, com in keys:
        posture = stance_posture(lsole, rsole, com, nao=nao)
        rows += [posture.joints_rad] * 3
    names = tuple(rows[0])
    trajectory = JointTrajectory(
        np.arange(len(rows)) * 0.5, names, [[r[n] for n in names] for r in rows]
    )
    kin = trajectory_kinematics(trajectory, nao=nao, anchor_xy_m=left[:2], velocity_tol_mps=1.0)
    assert kin.contacts_inferred
    expected = np.repeat([[1, 1], [1, 0], [1, 1], [0, 1]], 3, axis=0).astype(bool)
    np.testing.assert_array_equal(kin.contacts, expected)
    assert kin.anchor[-1] == 1 and kin.anchor[0] == 0
    for k, (lsole, rsole, com) in enumerate(np.repeat(np.array(keys), 3, axis=0)):
        np.testing.assert_allclose(kin.sole_position_m[k], [lsole, rsole], atol=1e-9)
        np.testing.assert_allclose(kin.com_m[k], com, atol=1e-9)


# --- verification against the foundation --------------------------------------------------

STANCES = [(D, s, h) for D in (0.0, 0.06, 0.1) for s in (0.3, 0.5) for h in (0.22, 0.25)]


@pytest.mark.parametrize(("D", "s", "h"), STANCES)
def test_standing_verdict_is_check_stance_and_the_closed_form(D: float, s: float, h: float) -> None:
    left, right = np.array([0.0, HIP_Y_M, 0.0]), np.array([D, -HIP_Y_M, 0.0])
    com = left + s * (right - left) + np.array([0.0, 0.0, h])
    trajectory = _standing(left, right, com)
    offsets = np.hypot(
        com[0] - np.array([left[0], right[0]]), com[1] - np.array([left[1], right[1]])
    )
    robot = RobotParams.nao()
    for mu in sorted({0.12, 0.25, 0.4, *(offsets / h + 0.01), *(offsets / h - 0.01)} - {0.0}):
        if mu <= 0.0:
            continue
        report = verify(trajectory, mu, anchor_xy_m=left[:2])
        stance = check_stance(np.stack([left, right]), com, mu, robot=robot)
        closed_form = offsets < mu * h  # eq. 15: horizontal offset < mu * height
        for k in range(trajectory.n_samples):
            stick = report.state[k] == ContactState.STICK
            np.testing.assert_array_equal(stick, stance.stick)
            np.testing.assert_array_equal(stick, closed_form)
            np.testing.assert_array_equal(report.state[k] == ContactState.SLIP, ~closed_form)
        np.testing.assert_allclose(report.force_n[0], stance.force_n, atol=1e-7)
        np.testing.assert_allclose(report.utilisation[0], offsets / (mu * h), rtol=1e-8)
        assert report.verified == bool(np.all(closed_form))
        assert report.residual_n.max() < 1e-6


@pytest.mark.parametrize("D", [0.04, 0.08])
def test_tandem_stance_matches_the_region_chart(D: float) -> None:
    """Feet on one line (y = 0): the paper's 2D chart applies cell for cell."""
    res = 0.005
    robot = RobotParams(mass_kg=RobotParams.nao().mass_kg, leg_min_m=0.01, leg_max_m=1.0)
    chart = critical_mu(D, robot=robot, resolution_m=res, h_max_m=0.26)
    for j_h, k_x in ((44, len(chart.x_m) // 2), (48, 3), (46, len(chart.x_m) - 2)):
        x, h = chart.x_m[k_x], chart.h_m[j_h]
        trajectory = _standing((0.0, 0.0, 0.0), (D, 0.0, 0.0), (x, 0.0, h))
        crit = chart.critical_mu[j_h, k_x]
        for mu in (crit * 0.95, crit * 1.05):
            report = verify(trajectory, mu)
            label = chart.labels(mu)[j_h, k_x]
            assert report.verified == (label == 1), (x, h, mu)


def test_inferred_contacts_give_the_same_verdict() -> None:
    left, right = np.array([0.0, HIP_Y_M, 0.0]), np.array([0.08, -HIP_Y_M, 0.0])
    com = 0.5 * (left + right) + np.array([0.0, 0.0, 0.24])
    given = _standing(left, right, com)
    inferred = JointTrajectory(given.times_s, given.joint_names, given.positions_rad)
    for mu in (0.2, 0.3):
        a, b = verify(given, mu), verify(inferred, mu)
        assert b.contacts_inferred and not a.contacts_inferred
        np.testing.assert_array_equal(a.state, b.state)


def test_lifted_foot_separates_and_single_support_above_the_foot_sticks() -> None:
    left, right = np.array([0.0, HIP_Y_M, 0.0]), np.array([0.0, -HIP_Y_M, 0.03])
    trajectory = _standing(left, right, left + np.array([0.0, 0.0, 0.25]), contacts=None)
    report = verify(
        JointTrajectory(trajectory.times_s, trajectory.joint_names, trajectory.positions_rad), 0.1
    )
    assert np.all(report.state[:, 1] == ContactState.SEPARATION)
    assert np.all(report.state[:, 0] == ContactState.STICK)
    np.testing.assert_allclose(
        report.force_n[:, 0], [[0, 0, report.mass_kg * 9.80665]] * 4, atol=1e-6
    )
    assert report.verified


def test_sliding_stance_foot_is_a_slip_whatever_the_friction() -> None:
    """The joint angles spread the feet apart in double support: the right sole slides."""
    nao = _nao()
    rows = []
    for D in np.linspace(0.06, 0.065, 11):  # 5 mm in 0.1 s = 5 cm/s
        left, right = np.array([0.0, HIP_Y_M, 0.0]), np.array([D, -HIP_Y_M, 0.0])
        rows.append(
            stance_posture(left, right, 0.5 * (left + right) + [0, 0, 0.24], nao=nao).joints_rad
        )
    names = tuple(rows[0])
    trajectory = JointTrajectory(
        np.arange(11) * 0.01, names, [[r[n] for n in names] for r in rows], np.ones((11, 2), bool)
    )
    report = verify(trajectory, 2.0)
    assert np.all(report.state[:, 0] == ContactState.STICK)  # the anchor
    assert np.all(report.state[:, 1] == ContactState.SLIP)
    assert np.all(report.utilisation < 1.0)  # the force alone would stick
    np.testing.assert_allclose(report.sole_velocity_mps[:, 1, 0], 0.05, rtol=1e-3)


def test_friction_map_and_terrain_pairs() -> None:
    class Patchy:  # duck-typed FrictionMap: slippery for x > 0.04 m
        def mu(self, x_m, y_m):
            return np.where(np.asarray(x_m) > 0.04, 0.05, 1.0)

    class Level:
        def height(self, x_m, y_m):
            return np.zeros(np.broadcast_shapes(np.shape(x_m), np.shape(y_m)))

        def normal(self, x_m, y_m):
            shape = np.broadcast_shapes(np.shape(x_m), np.shape(y_m))
            return np.broadcast_to([0.0, 0.0, 1.0], (*shape, 3))

    left, right = np.array([0.0, HIP_Y_M, 0.0]), np.array([0.08, -HIP_Y_M, 0.0])
    trajectory = _standing(left, right, 0.5 * (left + right) + [0.0, 0.0, 0.24])
    for surface in (Patchy(), (Level(), Patchy())):
        report = verify(trajectory, surface, anchor_xy_m=left[:2])
        np.testing.assert_array_equal(report.mu[0], [1.0, 0.05])
        assert np.all(report.state[:, 0] == ContactState.STICK)
        assert np.all(report.state[:, 1] == ContactState.SLIP)
        assert report.worst.foot == "right" and report.verdict == "slip found"


def test_on_a_slope_the_verdict_uses_the_surface_normal() -> None:
    from slipplan.terrain import Plane

    slope = math.radians(8.0)
    plane = Plane(slope)
    rot = surface_frame(np.asarray(plane.normal(0.0, 0.0)).ravel(), 0.0)
    left = np.array([0.0, HIP_Y_M, 0.0])
    right = np.array([0.06, -HIP_Y_M, float(plane.height(0.06, -HIP_Y_M))])
    com = 0.5 * (left + right) + np.array([0.0, 0.0, 0.24])
    trajectory = _standing(left, right, com, left_rotation=rot, right_rotation=rot)
    normals = np.asarray(plane.normal(np.array([0.0, 0.06]), np.array([HIP_Y_M, -HIP_Y_M])))
    for mu in (0.2, 0.3, 0.45):
        report = verify(trajectory, (plane, mu), anchor_xy_m=left[:2])
        np.testing.assert_allclose(report.sole_position_m[0], [left, right], atol=1e-9)
        stance = check_stance(np.stack([left, right]), com, mu, normals, robot=RobotParams.nao())
        np.testing.assert_array_equal(report.state[0] == ContactState.STICK, stance.stick)
        np.testing.assert_allclose(report.angle_margin_rad[0], stance.angle_margin_rad, atol=1e-9)
        typed = verify(trajectory, Surface(plane, FrictionMap(mu)), anchor_xy_m=left[:2])
        np.testing.assert_array_equal(typed.state, report.state)
        np.testing.assert_array_equal(typed.angle_margin_rad, report.angle_margin_rad)


# --- report -----------------------------------------------------------------------------------


def test_report_json_summary_and_plot(tmp_path: Path) -> None:
    left, right = np.array([0.0, HIP_Y_M, 0.0]), np.array([0.08, -HIP_Y_M, 0.0])
    trajectory = _standing(left, right, 0.5 * (left + right) + [0.0, 0.0, 0.24])
    report = verify(trajectory, 0.2)
    out = report.to_json(tmp_path / "report.json")
    data = json.loads(out.read_text())
    assert data["verdict"] == "slip found" and data["verified"] is False
    assert data["worst"]["sample"] == report.worst.sample
    assert data["samples"]["state"][0] == ["slip", "slip"]
    assert math.isclose(data["worst"]["margin_rad"], report.worst.margin_rad)
    assert report.worst.margin_rad < 0.0
    with pytest.raises(OutputExists):
        report.to_json(out)
    report.to_json(out, force=True)
    assert "slip found" in report.summary() and "worst angle margin" in report.summary()
    figure = utilisation_figure(report)
    assert isinstance(figure, Figure) and len(figure.axes) == 2


def test_bad_input_is_a_parameter_error() -> None:
    from slipplan.robots.nao.params import NAOQI_JOINT_NAMES

    trajectory = JointTrajectory([0.0], NAOQI_JOINT_NAMES, [[0.0] * len(NAOQI_JOINT_NAMES)])
    with pytest.raises(ParameterError, match="surface"):
        verify(trajectory, "ice")
    with pytest.raises(ParameterError, match="mu"):
        verify(trajectory, -0.5)
    with pytest.raises(ParameterError, match="contacts"):
        verify(trajectory, 0.5, contacts=np.ones((2, 2), bool))

    class Frictionless:
        def mu(self, x_m, y_m):
            return np.full(np.shape(x_m), np.inf)

    with pytest.raises(ParameterError, match="surface mu"):
        verify(trajectory, Frictionless())


def test_surface_of_turns_the_old_forms_into_one_typed_value() -> None:
    from slipplan.terrain import Flat, FrictionPatch, Plane

    plane, wood = Plane(0.1), FrictionMap(0.5)
    level = Surface.of(0.7)
    assert isinstance(level.terrain, Flat) and level.terrain.z_m == 0.0
    np.testing.assert_array_equal(level.friction.mu([0.0, 3.0], [1.0, -2.0]), [0.7, 0.7])
    assert level.description == "flat, mu 0.7"
    pair = Surface.of((plane, wood))
    assert pair == Surface(plane, wood) and pair.description == "plane, mu 0.5"
    ice = FrictionMap(0.9, (FrictionPatch.rectangle("ice", 0.25, 0.1, 0.3, -1.0, 1.0),))
    assert Surface(plane, ice).description == "plane, mu 0.9 (1 patch: ice mu 0.25)"
    assert Surface.of(pair) is pair
    assert Surface.of((plane, 0.3)).friction.mu(0.0, 0.0) == 0.3
    assert isinstance(Surface.of(wood).terrain, Flat) and Surface.of(wood).friction is wood
    for bad, name in (
        ("ice", "surface"),
        ((wood, wood), "surface[0]"),
        ((plane, "x"), "surface[1]"),
    ):
        with pytest.raises(ParameterError, match=re.escape(name)):
            Surface.of(bad)
    with pytest.raises(ParameterError, match=r"surface\.friction"):
        Surface(plane, 0.5)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="mu"):
        Surface.of((plane, 0.0))


def test_missing_joints_are_reported() -> None:
    names = (*LEFT_LEG, *RIGHT_LEG)
    trajectory = JointTrajectory([0.0, 0.01], names, np.zeros((2, 12)))
    report = verify(trajectory, 0.5)
    assert "HeadYaw" in report.missing_joints and "LKneePitch" not in report.missing_joints
    assert "joints held at 0 rad" in report.summary()


# --- CLI ------------------------------------------------------------------------------------------


@cache
def _step_stance() -> JointTrajectory:
    """Feet 12 cm apart (6 cm across), COM 24 cm high in the middle: both legs lean by
    arctan(hypot(0.06, 0.03) / 0.24), so the feet stick for mu > 0.2795 and slip below."""
    left, right = np.array([0.0, 0.03, 0.0]), np.array([0.12, -0.03, 0.0])
    return _standing(left, right, 0.5 * (left + right) + np.array([0.0, 0.0, 0.24]))


def test_cli_exit_codes_and_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from slipplan.cli import main

    joints = _step_stance().to_csv(tmp_path / "joints.csv")
    assert main(["verify", "--model", "leg_axis", str(joints), "--mu", "0.5"]) == 0
    assert "verdict: verified" in capsys.readouterr().out
    report = tmp_path / "report.json"
    plot = tmp_path / "utilisation.png"
    assert (
        main(
            [
                "verify",
                "--model",
                "leg_axis",
                str(joints),
                "--mu",
                "0.2",
                "-o",
                str(report),
                "--plot",
                str(plot),
            ]
        )
        == 1
    )
    assert json.loads(report.read_text())["verdict"] == "slip found"
    assert plot.stat().st_size > 0
    before = report.read_text()
    assert (
        main(["verify", "--model", "leg_axis", str(joints), "--mu", "0.5", "-o", str(report)]) == 2
    )
    assert "exists" in capsys.readouterr().err and report.read_text() == before
    assert (
        main(
            [
                "verify",
                "--model",
                "leg_axis",
                str(joints),
                "--mu",
                "0.5",
                "-o",
                str(report),
                "--force",
            ]
        )
        == 0
    )
    assert json.loads(report.read_text())["verdict"] == "verified"
    # NAOqi JSON input, and contacts inferred instead of read: same verdicts.
    naoqi = _step_stance().to_naoqi_json(tmp_path / "joints.json")
    assert (
        main(["verify", "--model", "leg_axis", str(naoqi), "--mu", "0.2", "--infer-contacts"]) == 1
    )
    assert main(["verify", "--model", "leg_axis", str(naoqi), "--mu", "0.5"]) == 0


def test_cli_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from slipplan.cli import main

    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,Elbow\n0,1\n")
    joints = _step_stance().to_csv(tmp_path / "joints.csv")
    for argv in (
        ["verify", str(bad), "--mu", "0.5"],
        ["verify", str(tmp_path / "absent.csv"), "--mu", "0.5"],
        ["verify", str(joints), "--mu", "-1"],
        ["verify", str(tmp_path / "joints.txt"), "--mu", "0.5"],
        ["verify", str(joints), "--mu", "0.5", "-o", str(tmp_path / "no" / "r.json")],
    ):
        capsys.readouterr()
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("slipplan verify: error:") and "\n" not in err, err


def test_cli_problem_file_gives_terrain_and_friction(tmp_path: Path) -> None:
    from slipplan.cli import main

    problems = Path(__file__).resolve().parents[1] / "problems"
    wood, ice = problems / "flat_wood.toml", problems / "flat_ice.toml"
    if not (wood.is_file() and ice.is_file()):
        pytest.skip("problems/flat_wood.toml or flat_ice.toml not present")
    joints = _step_stance().to_csv(tmp_path / "joints.csv")
    assert (
        main(["verify", "--model", "leg_axis", str(joints), "--problem", str(wood)]) == 0
    )  # mu 0.5
    assert (
        main(["verify", "--model", "leg_axis", str(joints), "--problem", str(ice)]) == 1
    )  # mu 0.25


def test_touch_down_sample_is_at_rest_not_sliding() -> None:
    """The right sole comes straight down and stays: its first sample on the ground sticks."""
    nao = _nao()
    left = np.array([0.0, HIP_Y_M, 0.0])
    rows = []
    for z in (0.03, 0.02, 0.01, 0.0, 0.0, 0.0, 0.0):
        right = np.array([0.06, -HIP_Y_M, z])
        com = np.array([0.03, 0.0, 0.24])
        rows.append(stance_posture(left, right, com, nao=nao).joints_rad)
    names = tuple(rows[0])
    contacts = np.array([[True, z == 0.0] for z in (0.03, 0.02, 0.01, 0.0, 0.0, 0.0, 0.0)])
    trajectory = JointTrajectory(
        np.arange(7) * 0.01, names, [[r[n] for n in names] for r in rows], contacts
    )
    report = verify(trajectory, 1.0, anchor_xy_m=left[:2])
    np.testing.assert_allclose(report.sole_velocity_mps[3:, 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(report.sole_velocity_mps[1, 1], [0.0, 0.0, -1.0], atol=1e-6)
    assert np.all(report.state[3:, 1] == ContactState.STICK)
    assert np.all(report.state[:3, 1] == ContactState.SEPARATION)


def test_world_placement_of_an_ik_walk_returns_its_targets() -> None:
    """Odometry from the joint angles of a placo IK walk lands on the walk's own targets."""
    pytest.importorskip("placo")
    from slipplan.motion.ik import to_joints
    from slipplan.motion.walks import walk_targets

    targets = walk_targets(4, step_length_m=0.04, rate_hz=100.0)
    trajectory = to_joints(targets)
    start = np.asarray(targets.left_sole[0])
    yaw = math.atan2(start[1, 0], start[0, 0])
    kin = trajectory_kinematics(
        trajectory, nao=_nao(), anchor_xy_m=start[:2, 3], anchor_yaw_rad=yaw
    )
    assert set(kin.anchor) == {0, 1}  # both soles carried the odometry
    soles = np.stack([np.asarray(targets.left_sole), np.asarray(targets.right_sole)], axis=1)
    np.testing.assert_allclose(kin.sole_position_m, soles[..., :3, 3], atol=1e-3)
    np.testing.assert_allclose(kin.com_m, np.asarray(targets.com_m), atol=1e-3)
    report = verify(trajectory, 0.9, anchor_xy_m=start[:2, 3], anchor_yaw_rad=yaw)
    assert not np.any(report.slip)  # slipplan's own swing profile on carpet
    # ... but its hand-made COM is no leg-axis motion: in single support the COM accelerates
    # off the stance leg's axis (residuals up to 15 % of the weight at most samples), so the
    # paper's model cannot balance the walk and no verdict is given
    assert report.unbalanced_share > 0.5
    assert not report.matches and not report.verified
    assert report.verdict == "does not match the surface or the model"


def test_worst_margin_is_found_where_the_leg_leans_most() -> None:
    """The COM moves towards the right foot: the left leg leans more at every sample."""
    nao = _nao()
    left, right = np.array([0.0, HIP_Y_M, 0.0]), np.array([0.1, -HIP_Y_M, 0.0])
    h, mu = 0.24, 0.5
    shares = (0.5, 0.6, 0.7, 0.8)
    coms = [left + s * (right - left) + np.array([0.0, 0.0, h]) for s in shares]
    rows = [stance_posture(left, right, c, nao=nao).joints_rad for c in coms]
    names = tuple(rows[0])
    trajectory = JointTrajectory(
        np.arange(4) * 0.2, names, [[r[n] for n in names] for r in rows], np.ones((4, 2), bool)
    )
    report = verify(trajectory, mu, anchor_xy_m=left[:2])
    for k, com in enumerate(coms):
        for i, foot in enumerate((left, right)):
            offset = math.hypot(*(com[:2] - foot[:2]))
            expected = math.atan(mu) - math.atan2(offset, h)
            assert report.angle_margin_rad[k, i] == pytest.approx(expected, abs=1e-6)
    worst = report.worst
    assert (worst.sample, worst.foot, worst.time_s) == (3, "left", pytest.approx(0.6))
    assert worst.margin_rad == pytest.approx(np.nanmin(report.angle_margin_rad))


@settings(max_examples=30)
@given(st.floats(0.0, 0.1), st.floats(0.2, 0.8), st.floats(0.22, 0.25), st.floats(0.05, 0.6))
def test_random_stances_verify_as_equation_15(D: float, s: float, h: float, mu: float) -> None:
    left, right = np.array([0.0, HIP_Y_M, 0.0]), np.array([D, -HIP_Y_M, 0.0])
    com = left + s * (right - left) + np.array([0.0, 0.0, h])
    try:
        trajectory = _standing(left, right, com, n=2)
    except IKFailed:
        assume(False)
    offsets = np.hypot(com[0] - np.array([0.0, D]), com[1] - np.array([HIP_Y_M, -HIP_Y_M]))
    assume(np.all(np.abs(offsets - mu * h) > 1e-6))  # not on the cone's edge
    report = verify(trajectory, mu, anchor_xy_m=left[:2])
    np.testing.assert_array_equal(report.state[0] == ContactState.STICK, offsets < mu * h)
    assert report.verified == bool(np.all(offsets < mu * h))


# --- the fused verification against the straightforward composition ----------------------


def _reference_report(trajectory, surface_mu, terrain, *, gap_tol_m=1e-3, velocity_tol_mps=5e-3):
    """verify() spelt out with the public pieces, batch by batch: world kinematics, then
    check_stance on each double-support sample (both feet) and on each single-support sample
    (its stance foot), then classify_contact on every foot with the forces found."""
    from slipplan.model.contact import classify_contact

    nao = _nao()
    robot = dataclasses.replace(RobotParams.nao(), mass_kg=nao.mass_kg)
    kin = trajectory_kinematics(
        trajectory, terrain=terrain, nao=nao, gap_tol_m=gap_tol_m, velocity_tol_mps=velocity_tol_mps
    )
    n = trajectory.n_samples
    soles = kin.sole_position_m
    mu = np.broadcast_to(np.asarray(surface_mu(soles[..., 0], soles[..., 1]), dtype=float), (n, 2))
    force, residual = np.zeros((n, 2, 3)), np.zeros(n)
    util, margin, length = (np.full((n, 2), np.nan) for _ in range(3))
    for k in range(n):
        feet = np.flatnonzero(kin.contacts[k])
        if feet.size == 0:
            continue
        check = check_stance(
            soles[k, feet], kin.com_m[k], mu[k, feet], kin.normal[k, feet],
            robot=robot, com_acc_mps2=kin.com_acc_mps2[k],
        )  # fmt: skip
        force[k, feet] = check.force_n
        util[k, feet], margin[k, feet] = check.utilisation, check.angle_margin_rad
        length[k, feet], residual[k] = check.leg_length_m, check.residual_n
    state = classify_contact(
        kin.gap_m, kin.sole_velocity_mps, force, mu, kin.normal,
        gap_tol_m=gap_tol_m, velocity_tol_mps=velocity_tol_mps,
    ).state  # fmt: skip
    return kin, state, force, util, margin, length, residual


@settings(max_examples=20)
@given(st.integers(0, 2**31 - 1), st.sampled_from(["flat", "plane", "map"]))
def test_fused_verification_equals_the_sample_by_sample_composition(seed: int, kind: str) -> None:
    from slipplan.terrain import Plane
    from slipplan.terrain.friction import FrictionMap, FrictionPatch

    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 120))
    base = stance_posture((0, HIP_Y_M, 0), (0.03, -HIP_Y_M, 0), (0.01, 0, 0.25), nao=_nao())
    names = tuple(base.joints_rad)
    drift = np.cumsum(rng.normal(0.0, 0.004, (n, len(names))), axis=0)
    positions = np.array([base.joints_rad[name] for name in names]) + drift
    contacts = rng.random((n, 2)) < rng.uniform(0.4, 0.95)  # double, single and flight
    times = np.cumsum(rng.uniform(0.005, 0.02, n))
    trajectory = JointTrajectory(times, names, positions, contacts=contacts)
    mu = float(rng.uniform(0.05, 1.2))
    terrain = None if kind == "flat" else Plane(float(rng.uniform(0.0, 0.2)), 0.4)
    if kind == "map":
        patch = FrictionPatch("ice", 0.1, ((-1.0, -1.0), (1.0, -1.0), (1.0, 0.0), (-1.0, 0.0)))
        friction = FrictionMap(mu, (patch,))
        surface, surface_mu = (terrain, friction), friction.mu
    else:
        surface = mu if terrain is None else (terrain, mu)
        surface_mu = lambda x, y: np.full(np.shape(x), mu)  # noqa: E731
    report = verify(trajectory, surface, nao=_nao())
    kin, state, force, util, margin, length, residual = _reference_report(
        trajectory, surface_mu, terrain
    )
    np.testing.assert_array_equal(report.state, state)
    np.testing.assert_array_equal(report.contacts, kin.contacts)
    for got, want in (
        (report.force_n, force),
        (report.utilisation, util),
        (report.angle_margin_rad, margin),
        (report.leg_length_m, length),
        (report.residual_n, residual),
        (report.com_acc_mps2, kin.com_acc_mps2),
        (report.sole_velocity_mps, kin.sole_velocity_mps),
    ):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_verify_the_placement_and_the_cli_share_their_keyword_defaults() -> None:
    """verify passes its placement keywords to trajectory_kinematics: the same defaults, and
    the same again in 'slipplan verify' (they had drifted: 5e-3 against 1e-2 m/s)."""
    import argparse
    import inspect

    from slipplan.commands.verify import add_arguments

    mine = inspect.signature(verify_any_model).parameters
    theirs = inspect.signature(trajectory_kinematics).parameters
    shared = set(mine) & set(theirs) - {"trajectory"}
    assert shared == {"contacts", "nao", "anchor_xy_m", "anchor_yaw_rad", "gap_tol_m",
                      "velocity_tol_mps"}  # fmt: skip
    for name in shared:
        assert mine[name].default == theirs[name].default, name
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["joints.csv", "--mu", "0.5"])
    assert args.gap_tol_m == mine["gap_tol_m"].default
    assert args.velocity_tol_mps == mine["velocity_tol_mps"].default == 5e-3
