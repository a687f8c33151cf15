"""``slipplan ik``: targets .npz / plan.json -> joints CSV or NAOqi JSON, exit codes 0 / 2."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from slipplan.cli import main
from slipplan.motion.ik import to_joints
from slipplan.motion.targets import GaitTargets
from slipplan.motion.trajectory import JointTrajectory
from slipplan.motion.walks import standing_targets, walk_targets
from slipplan.robots import nao_urdf_path


@pytest.fixture(scope="module")
def walk():
    return walk_targets(2, rate_hz=100.0, com_height_m=0.25)


def test_npz_targets_to_csv_equals_the_python_api(tmp_path, walk, capsys):
    src = walk.to_npz(tmp_path / "t.npz")
    out = tmp_path / "joints.csv"
    assert main(["ik", str(src), "-o", str(out)]) == 0
    assert "samples" in capsys.readouterr().out
    got = JointTrajectory.from_csv(out)
    assert got.same_as(to_joints(walk), atol=0.0)


def test_minimal_plan_json_and_naoqi_output(tmp_path):
    plan = {
        "times": [0.0, 0.6, 1.2],
        "com": [[0.0, 0.0, 0.25], [0.0, -0.02, 0.25], [0.0, 0.0, 0.25]],
        "footholds": [
            {"side": "left", "position": [0, 0.05, 0], "normal": [0, 0, 1], "mu": 0.5,
             "t_start": 0.0, "t_end": 0.4},
            {"side": "right", "position": [0, -0.05, 0], "normal": [0, 0, 1], "mu": 0.5,
             "t_start": 0.0, "t_end": 1.2},
            {"side": "left", "position": [0.03, 0.05, 0], "normal": [0, 0, 1], "mu": 0.5,
             "t_start": 0.8, "t_end": 1.2},
        ],
    }  # fmt: skip
    src = tmp_path / "plan.json"
    src.write_text(json.dumps(plan))
    out = tmp_path / "joints.json"
    assert main(["ik", str(src), "-o", str(out), "--rate-hz", "50", "--com-offset-m", "0.01"]) == 0
    traj = JointTrajectory.from_naoqi_json(out)
    # The COM offset reached the joints: pinocchio FK puts the COM 0.26 m above the right sole.
    model = pin.buildModelFromUrdf(str(nao_urdf_path()), pin.JointModelFreeFlyer())
    data = model.createData()
    q = pin.neutral(model)
    for name, value in zip(traj.joint_names, traj.positions_rad[0], strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = value
    com = pin.centerOfMass(model, data, q)
    sole = pin.updateFramePlacement(model, data, model.getFrameId("r_sole"))
    assert (sole.rotation.T @ (com - sole.translation))[2] == pytest.approx(0.26, abs=1e-3)
    np.testing.assert_allclose(np.diff(traj.times_s), 0.02)
    left_down = (traj.times_s <= 0.4 + 1e-9) | (traj.times_s >= 0.8 - 1e-9)
    np.testing.assert_array_equal(traj.contacts[:, 0], left_down)
    assert traj.contacts[:, 1].all()


def test_existing_output_is_kept_without_force(tmp_path, walk, capsys):
    src = walk.to_npz(tmp_path / "t.npz")
    out = tmp_path / "joints.csv"
    out.write_text("precious\n")
    assert main(["ik", str(src), "-o", str(out)]) == 2
    assert out.read_text() == "precious\n"
    assert "exists" in capsys.readouterr().err
    assert main(["ik", str(src), "-o", str(out), "--force"]) == 0
    assert out.read_text().startswith("time_s,")


def test_untrackable_targets_exit_2_naming_the_sample(tmp_path, capsys):
    t = standing_targets(0.3, com_m=(0.0, 0.0, 0.25))
    com = np.array(t.com_m)
    com[15:, 2] = 1.0
    bad = GaitTargets(t.times_s, com, t.left_sole, t.right_sole, t.trunk_rpy_rad, t.contacts)
    src = bad.to_npz(tmp_path / "bad.npz")
    out = tmp_path / "joints.csv"
    assert main(["ik", str(src), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "sample 15" in err and "'com'" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    ("content", "name", "out"),
    [
        (None, "missing.npz", "j.csv"),
        ("{not json", "plan.json", "j.csv"),
        ('{"times": [0, 1]}', "plan.json", "j.csv"),
        (b"garbage", "t.npz", "j.csv"),
        ('{"times": [0, 1]}', "plan.json", "j.txt"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, content, name, out):
    src = tmp_path / name
    if isinstance(content, bytes):
        src.write_bytes(content)
    elif content is not None:
        src.write_text(content)
    assert main(["ik", str(src), "-o", str(tmp_path / out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("slipplan ik: error:") and len(err.strip().splitlines()) == 1


def test_a_shipped_plan_tracks_at_the_documented_minimum_rate(tmp_path, capsys):
    # 50 Hz (slipplan.motion.ik.MIN_RATE_HZ) is tracked like 100 Hz: the IK runs at 100 Hz on the
    # interpolated targets and returns every second sample; below 50 Hz is refused.
    from slipplan.motion.ik import MIN_RATE_HZ
    from slipplan.pipeline import default_problem
    from slipplan.planner import plan

    assert MIN_RATE_HZ == 50.0
    src = plan(default_problem()).to_json(tmp_path / "plan.json")
    runs = {}
    for rate in (50, 100):
        out = tmp_path / f"joints{rate}.csv"
        assert main(["ik", str(src), "-o", str(out), "--rate-hz", str(rate)]) == 0
        runs[rate] = JointTrajectory.from_csv(out)
    slow, fast = runs[50], runs[100]
    np.testing.assert_allclose(slow.times_s, fast.times_s[::2], atol=1e-9)
    for task in ("com", "left_sole_position", "right_sole_position"):
        assert slow.tracking_errors[task].max() < 0.5e-3, task
    # The same walk: the joints at the common instants agree within 0.01 rad.
    assert np.abs(slow.positions_rad - fast.positions_rad[::2]).max() < 0.01
    capsys.readouterr()
    assert main(["ik", str(src), "-o", str(tmp_path / "j40.csv"), "--rate-hz", "40"]) == 2
    err = capsys.readouterr().err
    assert "rate_hz" in err and ">= 50 Hz" in err and "Traceback" not in err
