"""The MuJoCo replay: standing stays put, a walk on a near-frictionless floor slips, bad starts
are refused, forces balance the weight, and a missing extra is one line."""

from __future__ import annotations

import importlib.util
import json
from functools import cache

import numpy as np
import pytest

pytest.importorskip("mujoco")

from postures import nao, standing

from slipplan.cli import main
from slipplan.errors import MissingExtra, ParameterError
from slipplan.motion.trajectory import JointTrajectory
from slipplan.terrain import Flat, FrictionMap, FrictionPatch, HeightMap, Plane, Steps
from slipplan.verification.simulate import (
    NOISE_FLOOR_CAP_M,
    ContactSettings,
    Metrics,
    SimReport,
    StancePhase,
    simulate,
)
from slipplan.verification.simulate.model import build_model
from slipplan.verification.simulate.replay import replay

G = 9.81


_nao = nao


def _standing(duration_s=1.0, com=(0.0, 0.0, 0.25), rate_hz=100.0, **overrides) -> JointTrajectory:
    """Feet 10 cm apart, ``duration_s`` (s) standing still; ``overrides``: joint angles (rad)."""
    n = round(duration_s * rate_hz) + 1
    return standing([0, 0.05, 0], [0, -0.05, 0], com, n, rate_hz, overrides=overrides)


@cache
def _walk() -> JointTrajectory:
    """placo's walk generator, two 4 cm footsteps, through slipplan's IK (about 3 s)."""
    from slipplan.motion.ik import to_joints
    from slipplan.motion.ik_walk import WalkSpec, placo_walk_targets

    spec = WalkSpec("short", 0.04, n_steps=2, single_support_s=0.5, double_support_s=0.25)
    return to_joints(placo_walk_targets(spec))


def test_standing_posture_stays_put_on_a_floor_of_mu_0_1() -> None:
    report = simulate(_standing(), 0.1, control_mu=None)
    assert report.verdict == "walks"
    assert report.metrics.fell_at_s is None
    assert report.metrics.max_slide_m < 1e-4
    assert report.metrics.max_tilt_rad < 0.01
    # Standing symmetrically, each CoP stays near the sole's middle, far from its edges.
    assert max(report.metrics.cop_near_edge_share) == 0.0
    assert min(report.metrics.cop_edge_min_m) > 0.02


def test_standing_feet_carry_the_weight_and_the_torques_hold_the_posture() -> None:
    # Static equilibrium: the two soles' normal forces add up to m g; no tangential force
    # is needed standing symmetrically, so the force ratios stay near zero.
    sim = build_model(Flat(0.0), FrictionMap(0.5))
    r = replay(sim, _standing(0.5), Flat(0.0))
    mass = float(sim.model.body_subtreemass[sim.model.body("torso").id])
    assert mass == pytest.approx(5.305, abs=0.01)  # the URDF's mass, no geom-derived extras
    total = r.force_n.sum(axis=1)[-100:]
    np.testing.assert_allclose(total[:, 2], mass * G, rtol=0.01)
    assert np.max(np.abs(total[:, :2])) < 0.01 * mass * G
    # Symmetric stance: each foot about half the weight.
    np.testing.assert_allclose(r.force_n[-1, :, 2], 0.5 * mass * G, rtol=0.05)
    assert np.max(np.abs(r.joint_error_rad[-100:])) < 0.01


def test_walk_slips_on_a_floor_of_mu_0_02_and_not_on_wood() -> None:
    walk = _walk()
    slippery = simulate(walk, 0.02)
    assert slippery.verdict in ("slips", "falls")
    assert slippery.max_excess_slide_m > 1e-3
    wood = simulate(walk, 0.5)
    assert not wood.slipped
    assert wood.max_excess_slide_m < 1e-3
    # The control run is the same joints: its phases match, its slides are the noise floor.
    assert len(wood.control.phases) == len(wood.metrics.phases)
    assert wood.noise_floor_m < 2e-3


def test_first_posture_far_from_standing_is_refused() -> None:
    # The left knee bent by 0.6 rad: with the left sole placed flat on the floor, the right
    # one is tilted and off it while the contact flags say both feet stand.
    base = _standing(0.2)
    knee = _standing(0.2).joint_names.index("LKneePitch")
    bent = base.positions_rad.copy()
    bent[:, knee] += 0.6
    crouched = JointTrajectory(base.times_s, base.joint_names, bent, contacts=base.contacts)
    with pytest.raises(ParameterError, match=r"first posture.*right sole .* tilted"):
        simulate(crouched, 0.5, control_mu=None)


def test_com_outside_the_support_polygon_is_refused() -> None:
    # Both soles flat, the COM 0.12 m ahead of the sole points, 2 cm beyond the toes (the
    # boxes reach 0.10 m ahead): not a standing posture. 0.08 m ahead is one.
    leaning = _standing(0.2, com=(0.12, 0.0, 0.2))
    with pytest.raises(ParameterError, match="COM"):
        simulate(leaning, 0.5, control_mu=None, settle_s=0.0, hold_s=0.0)
    forward = simulate(_standing(0.1, com=(0.08, 0.0, 0.2)), 0.5, control_mu=None, hold_s=0.0)
    assert forward.metrics.fell_at_s is None


def test_each_sole_gets_the_friction_of_the_patch_under_it() -> None:
    friction = FrictionMap(0.5, (FrictionPatch.rectangle("ice", 0.05, -1, 1, 0.0, 1),))
    sim = build_model(Flat(0.0), friction)
    r = replay(sim, _standing(0.1), Flat(0.0))
    assert r.mu[-1, 0] == pytest.approx(0.05)  # left sole (y = +0.05) on the ice patch
    assert r.mu[-1, 1] == pytest.approx(0.5)
    assert sim.model.pair_friction[sim.pair_ids[0][0], 0] == pytest.approx(0.05)


def test_missing_mujoco_gives_one_line(monkeypatch, tmp_path, capsys) -> None:
    real = importlib.util.find_spec

    def find_spec(name, *args, **kwargs):
        return None if name == "mujoco" else real(name, *args, **kwargs)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    _standing(0.1).to_csv(tmp_path / "joints.csv")
    assert main(["simulate", str(tmp_path), "--mu", "0.5"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert 'pip install "slipplan[sim]"' in err
    with pytest.raises(MissingExtra):
        simulate(_standing(0.1), 0.5)


def test_cli_writes_outputs_and_never_overwrites(tmp_path, capsys) -> None:
    _standing(0.3).to_csv(tmp_path / "joints.csv")
    assert main(["simulate", str(tmp_path), "--mu", "0.3"]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("simulation: walks")
    assert (tmp_path / "sim.json").is_file() and (tmp_path / "sim.png").is_file()
    assert main(["simulate", str(tmp_path), "--mu", "0.3"]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["simulate", str(tmp_path), "--mu", "-1", "--force"]) == 2


@pytest.mark.parametrize(
    "terrain",
    [
        Plane(np.radians(10.0), np.radians(30.0), 0.1),
        Steps([0.2, 0.4], [0.0, 0.02, 0.04]),
        HeightMap(
            0.004 * np.sin(np.add.outer(np.arange(30) * 0.7, np.arange(40) * 0.3)),
            0.02,
            (-0.2, -0.3),
        ),
    ],
    ids=["plane", "steps", "heightmap"],
)
def test_floor_geometry_matches_the_terrain(terrain) -> None:
    # A vertical ray onto the compiled floor hits the terrain's own height: exactly on
    # planes and treads, within the spline-vs-bilinear difference on a height map.
    import mujoco

    sim = build_model(terrain, FrictionMap(0.5))
    data = mujoco.MjData(sim.model)
    mujoco.mj_forward(sim.model, data)
    hit = np.zeros(1, dtype=np.int32)
    for x, y in [(0.1, 0.0), (0.3, 0.2), (0.5, -0.1), (0.27, 0.13)]:
        dist = mujoco.mj_ray(
            sim.model, data, np.array([x, y, 5.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, hit
        )
        assert 5.0 - dist == pytest.approx(float(np.ravel(terrain.height(x, y))[0]), abs=3e-4)


def _metrics(slides_m, fell_at_s=None) -> Metrics:
    phases = tuple(
        StancePhase("left", float(k), k + 0.5, s, s, 0.5) for k, s in enumerate(slides_m)
    )
    nan, nan2 = float("nan"), (float("nan"), float("nan"))
    return Metrics(
        phases=phases,
        fell_at_s=fell_at_s,
        com_error_max_m=nan,
        com_error_rms_m=nan,
        ratio_single=nan2,
        ratio_double=nan2,
        ratio_single_p95=nan2,
        ratio_double_p95=nan2,
        cone_edge_share=nan2,
        cop_edge_min_m=nan2,
        cop_near_edge_share=nan2,
        torque_ratio={"LKneePitch": 0.5},
        torque_over_s=0.0,
        max_tilt_rad=0.0,
    )


def test_verdict_compares_each_phase_with_its_control_phase_up_to_the_cap() -> None:
    # Phase by phase: 1.5 - 0.2 = 1.3 mm beyond its noise floor slips; 2.5 mm against a control
    # that moved 3 mm is excused only up to the 2 mm cap (0.5 mm: no slip).
    settings = ContactSettings()

    def report(main, control):
        return SimReport(_metrics(main), _metrics(control), 2.0, "flat", False, settings, 1.0, 0.0)

    slips = report([0.5e-3, 1.5e-3], [0.4e-3, 0.2e-3])
    assert slips.excess_slides_m == pytest.approx([0.1e-3, 1.3e-3])
    assert slips.verdict == "slips"
    capped = report([2.5e-3], [3.0e-3])
    assert capped.excess_slides_m == pytest.approx([2.5e-3 - NOISE_FLOOR_CAP_M])
    assert capped.verdict == "walks"
    fallen = SimReport(_metrics([0.0], 0.3), None, None, "flat", False, settings, 1.0, 0.0)
    assert fallen.verdict == "falls"


def test_torque_limits_clamp_every_servo_to_its_effort() -> None:
    report = simulate(_standing(0.3), 0.5, control_mu=None, torque_limits=True)
    assert max(report.metrics.torque_ratio.values()) <= 1.0 + 1e-9
    assert report.metrics.torque_over_s == 0.0


@pytest.mark.parametrize("torque_limits", [False, True])
def test_a_servo_far_from_its_target_is_clamped_only_with_torque_limits(
    torque_limits: bool,
) -> None:
    """With ``torque_limits`` off the servos are ideal: a knee servo 0.5 rad from its target
    applies kp x 0.5 (500 N m, 165x NAO's 3.02 N m) to its joint. MuJoCo's URDF importer caps
    each joint at its effort by itself, which once clamped the "unclamped" replays unseen;
    with the limits on, actuator and joint both stop at the effort."""
    import mujoco

    sim = build_model(Flat(), FrictionMap(0.5), torque_limits=torque_limits)
    m = sim.model
    d = mujoco.MjData(m)
    k = sim.joint_names.index("LKneePitch")
    d.ctrl[k] = d.qpos[sim.qpos_adr[k]] + 0.5
    mujoco.mj_forward(m, d)
    applied = abs(float(d.qfrc_actuator[sim.dof_adr[k]]))
    effort = float(sim.effort_nm[k])
    if torque_limits:
        assert applied == pytest.approx(effort, rel=1e-9)
    else:
        kp = sim.settings.kp_nm_per_rad
        assert applied == pytest.approx(0.5 * kp, rel=1e-6)
        assert applied > 100.0 * effort


_STEPS_PROBLEM = """\
name = "platform_ahead"
[terrain]
kind = "steps"
edges_x_m = [0.5]
heights_m = [0.0, 0.02]
[friction]
mu = 0.7
[start]
left_m = [0.0, 0.05]
right_m = [0.0, -0.05]
[goal]
distance_m = 0.3
[steps]
count = 2
"""


def _standing_folder(tmp_path, problem_file, foot_z_m=0.0):
    """A run folder: 0.3 s of standing (joints.csv) and a plan.json naming ``problem_file``."""
    from slipplan.planner.result import Foothold, Plan
    from slipplan.problem import load_problem

    if not (tmp_path / "joints.csv").exists():
        _standing(0.3).to_csv(tmp_path / "joints.csv")
    times = np.array([0.0, 0.3])
    feet = tuple(
        Foothold(side, (0.0, y, foot_z_m), 0.7, (0.0, 0.0, 1.0), 0.0, 0.3)
        for side, y in (("left", 0.05), ("right", -0.05))
    )
    still = np.tile([0.0, 0.0, 0.25 + foot_z_m], (2, 1))
    half = {s: np.tile([0.0, 0.0, 0.5 * 5.3 * G], (2, 1)) for s in ("left", "right")}
    plan = Plan(
        times_s=times, com_m=still, com_vel_mps=0 * still, com_acc_mps2=0 * still,
        footholds=feet, forces_n=half, utilisation={s: np.zeros(2) for s in half},
        status="Solve_Succeeded", iterations=0, timings={}, residuals={},
        problem=load_problem(problem_file),
    )  # fmt: skip
    plan.to_json(tmp_path / "plan.json")
    return tmp_path


def test_simulate_without_a_floor_replays_on_the_plans_own_problem(tmp_path, capsys) -> None:
    problem_file = tmp_path / "platform_ahead.toml"
    problem_file.write_text(_STEPS_PROBLEM, encoding="utf-8")
    (tmp_path / "run").mkdir()
    folder = _standing_folder(tmp_path / "run", problem_file)
    assert main(["simulate", str(folder)]) == 0
    sim = json.loads((folder / "sim.json").read_text(encoding="utf-8"))
    assert sim["surface"] == "platform_ahead"  # the problem's stairs, not "flat, mu 0.7"
    # Its problem file gone, a plan whose footholds are off level ground asks for --problem.
    _standing_folder(folder, problem_file, foot_z_m=0.02)
    problem_file.unlink()
    assert main(["simulate", str(folder), "--force"]) == 2
    err = capsys.readouterr().err
    assert "--problem" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("coupled", [True, False])
def test_hip_yaw_pitch_joints_are_one_motor_when_coupled(coupled) -> None:
    """NAO's two HipYawPitch joints share one motor: coupled, the right joint follows the left
    through the equality constraint (equal angles, no torque of its own, the left servo
    carrying both); uncoupled, each servo holds its own joint."""
    trajectory = _standing(0.3, LHipYawPitch=-0.1, RHipYawPitch=-0.1)
    settings = ContactSettings(couple_hip_yaw_pitch=coupled)
    sim = build_model(Flat(0.0), FrictionMap(0.7), settings=settings)
    r = replay(sim, trajectory, Flat(0.0))
    left, right = (r.joint_names.index(n) for n in ("LHipYawPitch", "RHipYawPitch"))
    assert sim.model.neq == (1 if coupled else 0)
    q_left = -0.1 - r.joint_error_rad[:, left]
    q_right = -0.1 - r.joint_error_rad[:, right]
    assert np.max(np.abs(q_left - q_right)) < 1e-3
    torque_right = np.abs(r.torque_nm[:, right]).max()
    if coupled:
        assert torque_right == 0.0
        assert np.abs(r.torque_nm[:, left]).max() > 0.05  # the left motor drives both joints
    else:
        assert torque_right > 0.05
    with pytest.raises(ParameterError, match="couple_hip_yaw_pitch"):
        ContactSettings(couple_hip_yaw_pitch=1)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "rear_m", [-0.04, -0.02, 0.01], ids=["heel-4cm-over", "heel-2cm-over", "whole"]
)
def test_a_tilted_sole_on_a_tread_keeps_every_corner_of_its_overlap(rear_m) -> None:
    """Brute force over small tilts: a sole on a 2 cm tread, its rear ``rear_m`` from the
    tread's edge (negative: the heel over the drop), tilted by up to 3 mrad and pressed in so
    that every point of its overlap with the tread is 0.1-0.8 mm deep, touches the tread at
    both ends of that overlap and on both sides, so that its contacts carry a moment either
    way (MuJoCo's box-box collider reported one point for about half of these tilts, and a
    replayed foot on the stairs rocked on it)."""
    import mujoco

    edge, top = 0.12, 0.02
    sim = build_model(Steps([edge, 0.36], [0.0, top, 0.04]), FrictionMap(0.9))
    m, data = sim.model, mujoco.MjData(sim.model)
    geom = sim.sole_geom[0]
    data.qpos[:] = 0.0
    data.qpos[3] = 1.0
    mujoco.mj_kinematics(m, data)
    centre0, rot0 = data.geom_xpos[geom].copy(), data.geom_xmat[geom].reshape(3, 3).copy()
    hx, hy, hz = m.geom_size[geom]
    centre_xy = np.array([edge + rear_m + hx, 0.05])
    checked = 0
    for pitch in (-3e-3, -1e-3, 0.0, 1e-3, 3e-3):
        for roll in (-2e-3, 0.0, 2e-3):
            c, s = np.cos(pitch), np.sin(pitch)
            tilt = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
            c, s = np.cos(roll), np.sin(roll)
            tilt = tilt @ np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
            rot = tilt @ rot0
            # the sole's bottom face, sampled along both long edges, relative to its centre
            bottom = np.array(
                [rot @ [u, v, -hz] for u in np.linspace(-hx, hx, 81) for v in (-hy, hy)]
            )
            on = centre_xy[0] + bottom[:, 0] >= edge  # the overlap with the tread
            z_centre = top - 1e-4 - bottom[on, 2].max()
            assert top - (z_centre + bottom[on, 2].min()) <= 8e-4
            data.qpos[0:3] = np.array([*centre_xy, z_centre]) - tilt @ centre0
            mujoco.mju_mat2Quat(data.qpos[3:7], tilt.ravel())
            mujoco.mj_forward(m, data)
            mine = np.array(
                [
                    data.contact[k].pos
                    for k in range(data.ncon)
                    if geom in (data.contact[k].geom1, data.contact[k].geom2)
                ]
            )
            assert len(mine) >= 3, (pitch, roll, len(mine))
            overlap_x = centre_xy[0] + bottom[on, 0]
            assert mine[:, 0].min() <= overlap_x.min() + 2e-3
            assert mine[:, 0].max() >= overlap_x.max() - 2e-3
            assert np.ptp(mine[:, 1]) >= 2.0 * hy - 4e-3
            checked += 1
    assert checked == 15
