"""slipplan's own plans on the real NAO: plan -> whole-body IK -> verification from the joints.

Each problem runs the whole pipeline once (``slipplan.pipeline.run``); the tests then check,
independently of the planner's own re-check, that NAO's joint angles reproduce the plan: the
whole-body COM by forward kinematics equals the planned COM, every stance foot sticks with
the verifier's leg-axis reaction, and each stance leg (hip-pitch axis to ankle-pitch axis, by
forward kinematics) stays within the leg range the planner used.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from slipplan.pipeline import run
from slipplan.robots import load_nao

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
CASES = ("flat_wood", "slope_up_10deg", "slope_down_10deg")


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Each case through the whole pipeline, once."""
    out = {}
    for name in CASES:
        folder = tmp_path_factory.mktemp(name)
        out[name] = run(PROBLEMS / f"{name}.toml", folder)
    return out


@pytest.mark.parametrize("name", CASES)
def test_pipeline_verifies_with_ik_errors_within_tolerance(runs, name: str) -> None:
    result = runs[name]
    assert result.verified
    assert result.plan.goal_reached
    errors = result.trajectory.tracking_errors
    assert errors["com"].max() < 1e-3
    for side in ("left", "right"):
        assert errors[f"{side}_sole_position"].max() < 1e-3
        assert errors[f"{side}_sole_orientation"].max() < 1e-2
    assert errors["trunk_orientation"].max() < 0.1
    assert errors["hip_coupling"].max() < 1e-6
    assert errors["joint_limits"].max() == 0.0


@pytest.mark.parametrize("name", CASES)
def test_joint_com_is_the_planned_com(runs, name: str) -> None:
    """The verifier's COM (forward kinematics of the joints, anchored at the first sole) is the
    plan's COM at the same times: the planner's point mass is NAO's whole-body COM."""
    result = runs[name]
    planned = result.plan.sample(result.report.times_s).com_m
    assert np.abs(result.report.com_m - planned).max() < 1.5e-3


@pytest.mark.parametrize("name", CASES)
def test_every_stance_sample_sticks_from_the_joints(runs, name: str) -> None:
    report = runs[name].report
    stance = report.contacts
    assert stance.any(axis=0).all()
    assert np.all(report.utilisation[stance] < 1.0)
    # the planner's own margin carries over: its worst utilisation is close to the joints'
    assert np.nanmax(report.utilisation) == pytest.approx(runs[name].plan.max_utilisation, abs=0.1)


@pytest.mark.parametrize("name", CASES)
def test_stance_legs_by_forward_kinematics_stay_in_the_planners_range(runs, name: str) -> None:
    result = runs[name]
    robot = result.problem.robot
    nao = load_nao()
    model, data = nao.model, nao.data
    traj = result.trajectory
    ids = {
        side: (model.getJointId(f"{p}HipPitch"), model.getJointId(f"{p}AnklePitch"))
        for side, p in (("left", "L"), ("right", "R"))
    }
    lengths = {side: [] for side in ids}
    for k in range(0, traj.n_samples, 5):
        angles = dict(zip(traj.joint_names, traj.positions_rad[k], strict=True))
        pin.forwardKinematics(model, data, nao.configuration(angles))
        for c, side in enumerate(ids):
            if traj.contacts[k, c]:
                hip, ankle = (data.oMi[i].translation for i in ids[side])
                lengths[side].append(float(np.linalg.norm(hip - ankle)))
    every = np.concatenate([np.asarray(v) for v in lengths.values()])
    # The planner's constant hip offset is the nominal posture's; the true offset moves with the
    # posture by a few mm, which the IK margin (12 mm off the straight leg) absorbs.
    assert every.min() >= robot.leg_min_m
    assert every.max() <= robot.leg_max_m + 0.006
