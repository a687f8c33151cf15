"""slipplan's own plans on the real NAO: plan -> whole-body IK -> verification from the joints.

Each problem runs the whole pipeline once (``slipplan.pipeline.run``); the tests then check,
independently of the planner's own re-check, that NAO's joint angles reproduce the plan: the
whole-body COM by forward kinematics equals the planned COM, every stance foot sticks under
the verification of the plan's model (NAO's sole wrench model by default), and each stance
leg (hip-pitch axis to ankle-pitch axis, by forward kinematics) stays within the leg range the
planner used.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from slipplan.pipeline import run
from slipplan.robots import load_nao

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
CASES = ("flat_wood", "slope_up_10deg", "slope_down_10deg", "stairs_2cm")


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Each case through the whole pipeline, once."""
    out = {}
    for name in CASES:
        folder = tmp_path_factory.mktemp(name)
        out[name] = run(PROBLEMS / f"{name}.toml", folder)
    return out


@pytest.mark.parametrize("name", CASES)
def test_pipeline_verifies(runs, name: str) -> None:
    """The pipeline's verification (the plan's model, wrench for NAO) passes the joints."""
    assert runs[name].verified


def test_the_stairs_walk_walks_in_the_replay_as_verify_says(runs) -> None:
    """Physics agrees with verify on the stairs: the joints replayed in MuJoCo on the stairs
    with NAO's effort limits neither fall nor slide beyond the noise floor of the mu-2 control
    run (until the treads were convex meshes, MuJoCo's box-box contact rocked the foot on one
    point over the first edge and it 'slid' 5.4 mm)."""
    pytest.importorskip("mujoco")
    from slipplan.verification.simulate import simulate

    result = runs["stairs_2cm"]
    sim = simulate(result.trajectory, result.problem, plan=result.plan, torque_limits=True)
    assert sim.verdict == "walks", sim.summary()
    assert sim.metrics.fell_at_s is None and sim.control.fell_at_s is None
    assert sim.metrics.max_tilt_rad < 0.1


@pytest.mark.parametrize("name", CASES)
def test_no_leg_joint_of_the_ik_runs_at_its_velocity_limit(runs, name: str) -> None:
    """The swing timing leaves every leg joint room under its URDF velocity limit, so the IK
    never has to clip one (a swing timed at 98 % of a hip's limit by the closed-form leg drove
    the stairs' IK into it: 6.4 rad/s at two lift-offs, a 0.11 kg m^2/s roll momentum swing
    that put the joints' CoP 108 mm off the sole)."""
    from slipplan.robots.nao.params import JOINTS

    traj = runs[name].trajectory
    limits = {j.name: j.velocity_radps for j in JOINTS}
    speeds = np.abs(np.diff(traj.positions_rad, axis=0)) / np.diff(traj.times_s)[:, None]
    for j, joint in enumerate(traj.joint_names):
        if joint[1:4] in ("Hip", "Kne", "Ank"):
            assert speeds[:, j].max() < 0.97 * limits[joint], joint


@pytest.mark.parametrize("name", CASES)
def test_pipeline_ik_errors_within_tolerance(runs, name: str) -> None:
    result = runs[name]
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


@pytest.mark.parametrize("name", CASES)
def test_swing_legs_by_forward_kinematics_stay_within_their_reach(runs, name: str) -> None:
    """The swinging leg (hip-pitch to ankle-pitch axis, by forward kinematics of the joints) is
    never asked past the swing reach the targets were built for (the planner's longest leg
    plus :data:`~slipplan.motion.swing_timing.SWING_REACH_SLACK_M`), nor folded below the
    shortest. On ``stairs_2cm`` this holds because the swing timing places the hips where the
    whole body puts them (:mod:`slipplan.motion.body_hips`): with the COM plus the planner's
    constant hip offset the right leg reached 198.6 mm, against 196.9 mm."""
    from slipplan.motion.swing_timing import SWING_REACH_SLACK_M

    result = runs[name]
    robot = result.problem.robot
    nao = load_nao()
    model, data = nao.model, nao.data
    traj = result.trajectory
    ids = [(model.getJointId(f"{p}HipPitch"), model.getJointId(f"{p}AnklePitch")) for p in "LR"]
    lengths = []
    for k in range(0, traj.n_samples, 2):
        if traj.contacts[k].all():
            continue
        angles = dict(zip(traj.joint_names, traj.positions_rad[k], strict=True))
        pin.forwardKinematics(model, data, nao.configuration(angles))
        for c, (hip, ankle) in enumerate(ids):
            if not traj.contacts[k, c]:
                lengths.append(
                    np.linalg.norm(data.oMi[hip].translation - data.oMi[ankle].translation)
                )
    assert len(lengths) > 100
    assert min(lengths) >= robot.leg_min_m
    assert max(lengths) <= robot.leg_max_m + SWING_REACH_SLACK_M


@pytest.mark.parametrize("name", CASES)
def test_every_swing_sole_clears_the_terrain_with_the_true_sole_rectangle(runs, name: str) -> None:
    """Brute force over NAO's 160 x 88 mm sole: once a swinging sole has left the spot above its
    foothold, every point of it is the clearance (2 cm) above the terrain; above its footholds
    (vertical lift-off and touch-down) it never dips into them. The IK tracks these soles
    within 1 mm (test above)."""
    from slipplan.motion.swing import NAO_FOOTPRINT_M

    result = runs[name]
    targets, terrain = result.targets, result.problem.terrain
    x0, x1, y0, y1 = NAO_FOOTPRINT_M
    gx, gy = np.meshgrid(np.linspace(x0, x1, 33), np.linspace(y0, y1, 19))
    for c, side in enumerate(("left", "right")):
        air = ~targets.contacts[:, c]
        poses = targets.sole(side)[air]
        mirror = 1.0 if side == "left" else -1.0
        pts = np.column_stack([gx.ravel(), mirror * gy.ravel(), 0 * gx.ravel(), 1 + 0 * gx.ravel()])
        world = np.einsum("tij,kj->tki", poses, pts)[..., :3]
        gap = world[..., 2] - terrain.height(world[..., 0], world[..., 1])
        spots = np.array([f.position_m[:2] for f in result.plan.footholds if f.side == side])
        above = np.min(np.linalg.norm(poses[:, None, :2, 3] - spots[None], axis=2), axis=1) < 1e-9
        assert (~above).sum() > 50
        assert gap[~above].min() >= 0.02 - 1e-9
        assert gap[above].min() >= -1e-9


@pytest.mark.parametrize("name", CASES)
def test_joints_also_verify_under_the_wrench_model(runs, name: str) -> None:
    """The same joints judged with NAO's sole wrench cones (the centroidal wrench from the
    joints, distributed over the soles): no foot slips or tips, the CoPs stay on the soles
    within the noise floor, and the total wrench is balanced."""
    from slipplan.verification.verify import verify

    result = runs[name]
    planned = result.report
    report = verify(
        result.trajectory,
        (result.problem.terrain, result.problem.friction),
        anchor_xy_m=planned.sole_position_m[0, 0, :2],
        model="wrench",
    )
    assert report.verified, report.summary()
    assert not report.unbalanced.any()
    stance = report.state != 0
    # the point feet's reaction needs more friction than the soles' (their special case)
    assert np.nanmax(report.utilisation[stance]) <= np.nanmax(planned.utilisation) + 1e-9
    assert report.cop_margin_m[stance].min() > -5e-3
