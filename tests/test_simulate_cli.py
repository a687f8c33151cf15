"""``slipplan simulate``'s command line: ``--couple-hip-yaw-pitch`` replays NAO's two
HipYawPitch joints as its one motor (the replay's physics of it: test_simulate)."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("mujoco")

from postures import standing

from slipplan.cli import build_parser, main


def test_couple_hip_yaw_pitch_flag_reaches_the_replay_and_its_report(tmp_path, capsys) -> None:
    # NAO standing 0.3 s with both HipYawPitch joints at -0.1 rad (equal: one motor can)
    trajectory = standing(
        [0, 0.05, 0], [0, -0.05, 0], [0.0, 0.0, 0.25], n=31,
        overrides={"LHipYawPitch": -0.1, "RHipYawPitch": -0.1},
    )  # fmt: skip
    for coupled in (False, True):
        folder = tmp_path / f"coupled_{coupled}"
        folder.mkdir()
        trajectory.to_csv(folder / "joints.csv")
        flag = ["--couple-hip-yaw-pitch"] if coupled else []
        assert main(["simulate", str(folder), "--mu", "0.5", *flag]) == 0, capsys.readouterr()
        sim = json.loads((folder / "sim.json").read_text(encoding="utf-8"))
        assert sim["settings"]["couple_hip_yaw_pitch"] is coupled


def test_the_help_says_what_the_coupling_does(capsys) -> None:
    with pytest.raises(SystemExit):
        build_parser("simulate").parse_args(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--couple-hip-yaw-pitch" in text and "one motor" in text
