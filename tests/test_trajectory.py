"""JointTrajectory: validation, CSV and NAOqi JSON round trips, malformed files, no overwrite."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.errors import DataFileError, OutputExists, ParameterError
from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots.nao.params import NAOQI_JOINT_NAMES

finite = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False, width=64)


@st.composite
def trajectories(draw) -> JointTrajectory:
    n = draw(st.integers(1, 12))
    names = tuple(draw(st.permutations(NAOQI_JOINT_NAMES))[: draw(st.integers(1, 26))])
    steps = draw(st.lists(st.floats(1e-4, 0.5), min_size=n - 1, max_size=n - 1))
    t0 = draw(st.floats(-5.0, 5.0))
    times = t0 + np.concatenate([[0.0], np.cumsum(steps)])
    if np.any(np.diff(times) <= 0.0):  # rounding on a large t0 can merge samples
        times = t0 + np.arange(n) * 0.01
    positions = np.array(draw(st.lists(finite, min_size=n * len(names), max_size=n * len(names))))
    contacts = draw(st.none() | st.lists(st.booleans(), min_size=2 * n, max_size=2 * n))
    tasks = draw(st.lists(st.sampled_from(["com", "left_sole", "trunk"]), unique=True))
    errors = {t: np.array(draw(st.lists(finite, min_size=n, max_size=n))) for t in tasks}
    return JointTrajectory(
        times_s=times,
        joint_names=names,
        positions_rad=positions.reshape(n, len(names)),
        contacts=None if contacts is None else np.array(contacts).reshape(n, 2),
        tracking_errors=errors,
    )


@settings(max_examples=40)
@given(trajectories())
def test_csv_round_trip_is_exact(tmp_path_factory, trajectory: JointTrajectory) -> None:
    path = tmp_path_factory.mktemp("csv") / "joints.csv"
    trajectory.to_csv(path)
    back = JointTrajectory.from_csv(path)
    assert back.same_as(trajectory)
    header = path.read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and tuple(header[1 : 1 + len(trajectory.joint_names)]) == (
        trajectory.joint_names
    )


@settings(max_examples=40)
@given(trajectories(), st.none() | st.floats(0.01, 2.0))
def test_naoqi_json_round_trip_and_shape(tmp_path_factory, trajectory, lead_s) -> None:
    path = tmp_path_factory.mktemp("json") / "joints.json"
    trajectory.to_naoqi_json(path, lead_s=lead_s)
    payload = json.loads(path.read_text())
    assert payload["names"] == list(trajectory.joint_names)
    assert len(payload["angleLists"]) == len(payload["timeLists"]) == len(trajectory.joint_names)
    for j, (angles, times) in enumerate(
        zip(payload["angleLists"], payload["timeLists"], strict=True)
    ):
        np.testing.assert_array_equal(angles, trajectory.positions_rad[:, j])
        assert times[0] > 0.0 and bool(np.all(np.diff(times) > 0.0))
        np.testing.assert_allclose(np.diff(times), np.diff(trajectory.times_s), atol=1e-9)
    assert JointTrajectory.from_naoqi_json(path).same_as(trajectory)


def test_json_from_another_tool_reads_with_its_times(tmp_path: Path) -> None:
    path = tmp_path / "naoqi.json"
    payload = {
        "names": ["HeadYaw", "LKneePitch"],
        "angleLists": [[0.1, 0.2, 0.3], [0.5, 0.6, 0.7]],
        "timeLists": [[0.5, 1.0, 1.5], [0.5, 1.0, 1.5]],
    }
    path.write_text(json.dumps(payload))
    trajectory = JointTrajectory.from_naoqi_json(path)
    np.testing.assert_array_equal(trajectory.times_s, [0.5, 1.0, 1.5])
    np.testing.assert_array_equal(trajectory.position("LKneePitch"), [0.5, 0.6, 0.7])
    assert trajectory.contacts is None and trajectory.tracking_errors == {}
    single = tmp_path / "single.json"
    single.write_text(json.dumps({"names": "HeadYaw", "angleLists": [0.1], "timeLists": [1.0]}))
    assert JointTrajectory.from_naoqi_json(single).joint_names == ("HeadYaw",)


def _good_csv() -> str:
    return "time_s,HeadYaw,LKneePitch\n0.0,0.1,0.2\n0.01,0.1,0.3\n"


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "header line"),
        ("time_s,HeadYaw\n", "header line"),
        ("t,HeadYaw\n0,0\n", "first column"),
        ("time_s,Elbow\n0,0\n", "'Elbow'"),
        ("time_s,HeadYaw\n0,abc\n", "not a number"),
        ("time_s,HeadYaw\n0,0,1\n", "3 fields"),
        ("time_s,HeadYaw\n0,nan\n", "finite"),
        ("time_s,HeadYaw\n0.1,0\n0.1,0\n", "strictly increasing"),
        ("time_s,HeadYaw,HeadYaw\n0,0,0\n", "each joint name once"),
        ("time_s,HeadYaw,contact_right,contact_left\n0,0,1,1\n", "contact columns"),
        ("time_s,HeadYaw,contact_left,contact_right\n0,0,2,1\n", "booleans"),
    ],
)
def test_malformed_csv_is_rejected(tmp_path: Path, text: str, fragment: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DataFileError, match=fragment) as info:
        JointTrajectory.from_csv(path)
    assert info.value.path == str(path)


@pytest.mark.parametrize(
    ("payload", "fragment"),
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "JSON object"),
        ('{"names": ["HeadYaw"], "angleLists": [[0.1]]}', "missing key"),
        ('{"names": ["HeadYaw"], "angleLists": [[0.1], [0.2]], "timeLists": [[1]]}', "same"),
        ('{"names": ["HeadYaw"], "angleLists": [["x"]], "timeLists": [[1]]}', "numbers"),
        ('{"names": ["HeadYaw"], "angleLists": [[0.1, 0.2]], "timeLists": [[1]]}', "equally"),
        (
            '{"names": ["HeadYaw", "HeadPitch"], "angleLists": [[0.1], [0.2]],'
            ' "timeLists": [[1.0], [2.0]]}',
            "own time list",
        ),
        ('{"names": ["Nose"], "angleLists": [[0.1]], "timeLists": [[1]]}', "'Nose'"),
        ('{"names": ["HeadYaw"], "angleLists": [[0.1, 0]], "timeLists": [[1, 1]]}', "increasing"),
        (
            '{"names": ["HeadYaw"], "angleLists": [[0.1]], "timeLists": [[1]],'
            ' "slipplan": {"times_s": [5.0, 6.0]}}',
            "disagrees",
        ),
    ],
)
def test_malformed_json_is_rejected(tmp_path: Path, payload: str, fragment: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(payload)
    with pytest.raises(DataFileError, match=fragment):
        JointTrajectory.from_naoqi_json(path)


def test_missing_file_is_a_data_file_error(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match="no such file"):
        JointTrajectory.from_csv(tmp_path / "absent.csv")


def test_writers_never_overwrite_without_force(tmp_path: Path) -> None:
    path = tmp_path / "joints.csv"
    path.write_text(_good_csv())
    trajectory = JointTrajectory.from_csv(path)
    shifted = JointTrajectory(
        trajectory.times_s, trajectory.joint_names, trajectory.positions_rad + 1.0
    )
    for write in (shifted.to_csv, shifted.to_naoqi_json):
        with pytest.raises(OutputExists):
            write(path)
        assert path.read_text() == _good_csv()  # untouched
    shifted.to_csv(path, force=True)
    assert JointTrajectory.from_csv(path).same_as(shifted)


def test_constructor_validates_and_freezes() -> None:
    with pytest.raises(ParameterError, match="positions_rad"):
        JointTrajectory([0.0, 1.0], ("HeadYaw",), np.zeros((3, 1)))
    with pytest.raises(ParameterError, match="contacts"):
        JointTrajectory([0.0], ("HeadYaw",), np.zeros((1, 1)), contacts=np.zeros((1, 3)))
    with pytest.raises(ParameterError, match="tracking_errors"):
        JointTrajectory([0.0], ("HeadYaw",), [[0.0]], tracking_errors={"com": [0.0, 1.0]})
    with pytest.raises(ParameterError, match="lead_s"):
        JointTrajectory([0.0], ("HeadYaw",), [[0.0]]).to_naoqi_json("unused.json", lead_s=0.0)
    trajectory = JointTrajectory([0.0, 0.5], ("HeadYaw",), [[0.0], [1.0]])
    with pytest.raises(ValueError, match="read-only"):
        trajectory.positions_rad[0, 0] = 3.0
    assert trajectory.duration_s == 0.5 and trajectory.n_samples == 2
