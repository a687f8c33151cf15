"""Every example runs headless and says what it is for (small options keep them quick)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_figure6_example(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "f6.png"
    args = ["-o", str(out), "--d-mm", "5", "140", "--mu", "0.25", "0.9", "--resolution-mm", "2"]
    assert load("figure6").main(args) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = capsys.readouterr().out.splitlines()
    # The paper's observation: at D = 140 mm the stick share grows with mu.
    share = {
        " ".join(line.split(":")[0].split()): float(line.split(":")[1].split("%")[0])
        for line in lines[:-1]
    }
    assert share["D = 5.0 mm, mu = 0.25"] == 100.0  # feet together: every reachable hip sticks
    assert share["D = 140.0 mm, mu = 0.25"] == 0.0  # the paper: no stick region at all
    assert 0.0 < share["D = 140.0 mm, mu = 0.90"] < 100.0


def test_max_safe_step_table_example(capsys: pytest.CaptureFixture[str]) -> None:
    assert load("max_safe_step_table").main(["--slopes-deg", "0", "20"]) == 0
    text = capsys.readouterr().out
    assert "| ice | 0.25 | 97.0 | 97.0 |" in text  # 2 * 200 mm * sin(atan 0.25)
    assert "| ice | 0.25 | none | none |" in text  # 20 deg is beyond ice's 14 deg


def test_plan_on_slope_example(capsys: pytest.CaptureFixture[str]) -> None:
    assert load("plan_on_slope").main(["--mu", "0.9", "0.5"]) == 0
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| 0.")]
    assert len(rows) == 2
    utilisation = [float(r.split("|")[4]) for r in rows]
    assert all(0.0 < u < 1.0 for u in utilisation)
    # What its docstring says it prints: the same steps on both surfaces (the step limits, the
    # goal and the least required mu set them, not the surface), so the share of the cone used
    # scales as 1 / mu, within the planned limit 1 / 1.05.
    longest = [float(r.split("|")[2]) for r in rows]
    assert abs(longest[0] - longest[1]) < 2.0
    assert utilisation[1] == pytest.approx(utilisation[0] * 0.9 / 0.5, rel=0.02)
    assert utilisation[1] <= 1.0 / 1.05 + 1e-3


def test_full_pipeline_example_writes_naoqi_json(tmp_path: Path) -> None:
    out = tmp_path / "pipeline"
    assert load("full_pipeline_naoqi").main(["-o", str(out)]) == 0
    data = json.loads((out / "joints_naoqi.json").read_text(encoding="utf-8"))
    assert set(data) >= {"names", "angleLists", "timeLists"}
    assert all(len(a) == len(t) for a, t in zip(data["angleLists"], data["timeLists"], strict=True))


def test_verify_vs_simulate_example(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # One walk of the labelled set (placo, 4 cm steps) on its three floors: on wood the
    # simulation and both verify models agree that it holds (the wrench model called its
    # lift-offs tip before tipping was judged over time); a table per model and the counts
    # cover every floor.
    pytest.importorskip("mujoco")
    example = load("verify_vs_simulate")
    args = ["--walks", "placo 4cm", "--cache", str(tmp_path), "--json", str(tmp_path / "r.json")]
    assert example.main(args) == 0
    rows = json.loads((tmp_path / "r.json").read_text(encoding="utf-8"))["default"]
    assert [r["mu"] for r in rows] == [0.5, 0.25, 0.1]
    wood = rows[0]
    assert wood["verdicts"]["leg_axis"][0] == "verified" and wood["sim_verdict"] != "slips"
    assert wood["verdicts"]["wrench"][0] == "verified"
    assert wood["excess_slide_m"] < 1e-3
    # Less friction never makes the replay's sole slide less (beyond the noise floor).
    assert rows[2]["excess_slide_m"] > wood["excess_slide_m"]
    out = capsys.readouterr().out
    assert out.count("| placo 4cm |") == 6
    assert "confusion" in out
    with pytest.raises(SystemExit):
        example.main(["--verify-model"])
    assert example.main(["--walks", "placo 4cm", "--cache", str(tmp_path),
                         "--verify-model", "nonsense"]) == 2  # fmt: skip


def test_wrench_vs_replay_example(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The atlas job verify passes but the replay slips (mu 0.25, 10 degrees up), four steps:
    # in single support, where the split is unique, the ground force the joints need agrees
    # with the replay's on average; in double support the control replay's trailing foot
    # keeps the slope's tangential load, nearer the position-controlled model than the
    # friction-optimal split verify takes (up this slope; down one it lies between them).
    pytest.importorskip("mujoco")
    example = load("wrench_vs_replay")
    assert example.main(["--out", str(tmp_path / "job"), "--steps", "4"]) == 0
    lines = capsys.readouterr().out.splitlines()
    single = [r.split("|") for r in lines if r.startswith(("| left |", "| right |"))]
    assert len(single) == 2
    for row in single:
        verify_mean, replay_mean = (float(row[k].split("/")[0]) for k in (2, 3))
        assert abs(verify_mean - replay_mean) < 0.02
    cells = [[c.strip() for c in r.split("|")] for r in lines if r.startswith("|")]
    double = [c for c in cells if len(c) == 7 and c[2] in ("left", "right")]
    assert len(double) >= 3
    for row in double:
        measured, optimal, position = (float(c) for c in row[3:6])
        assert abs(position - measured) < abs(optimal - measured)
        assert optimal < position  # the trailing foot keeps more than its friction-optimal share
    # the trailing foot's force ratio: the control replay's above verify's split, which is
    # below the plan's mu (0.187 here), and the position-controlled split above both
    ratios = [c for c in cells if len(c) == 8 and "/" in c[5]]
    assert len(ratios) == len(double)
    for row in ratios:
        measured, optimal, position = (float(c) for c in row[2:5])
        assert optimal < 0.2 < measured < position
    # the servo-compliance split's forward force on the trailing foot is the control
    # replay's within 2 N in the double supports between the first and the last step
    ahead = [[float(x) for x in row[6].split("/")] for row in ratios[1:-1]]
    assert ahead and all(abs(a - b) < 2.0 and a > 5.0 for a, b in ahead)
    # verify passes the walk; with the servo-compliance split of the double supports it
    # finds the trailing foot's slip that the replay shows
    from slipplan.atlas.spec import apply_atlas_overrides
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.planner.result import Plan
    from slipplan.problem import load_problem
    from slipplan.verification.anchor import verification_anchor_m
    from slipplan.verification.verify import verify

    overrides = {"mu": 0.25, "slope_deg": 10.0, "steps": 4, "step_length_m": 0.09}
    problem = apply_atlas_overrides(load_problem(example.ROOT / "problems/flat_wood.toml"),
                                    overrides)  # fmt: skip
    joints = JointTrajectory.from_csv(tmp_path / "job" / "joints.csv")
    anchor = verification_anchor_m(Plan.from_json(tmp_path / "job" / "plan.json"), joints.contacts)
    surface = (problem.terrain, problem.friction)
    assert verify(joints, surface, anchor_xy_m=anchor[:2]).verdict == "verified"
    servo = verify(joints, surface, anchor_xy_m=anchor[:2], double_support="compliance")
    assert servo.verdict == "slip found"
    # the trailing sole's slide: the replay's beyond its control run is positive in the
    # double supports between the first and the last step, the estimate from the servo
    # split's excess over the cone is positive too but stays below the replay's 1 mm margin
    # (the stiff legs: the false negative it does not catch)
    slides = [[float(x) for x in c[3:5]] for c in cells
              if len(c) == 6 and c[2] in ("left", "right")]  # fmt: skip
    assert len(slides) == len(double)
    assert all(replay > 0.0 and 0.1 < estimate < 1.0 for replay, estimate in slides[1:-1])
    slid = verify(joints, surface, anchor_xy_m=anchor[:2], double_support="slide")
    assert slid.verdict == "verified" and slid.slide_m is not None
    assert 0.1e-3 < np.nanmax(slid.slide_m) < 1e-3
    assert example.main(["--out", str(tmp_path / "bad"), "--mu", "-1"]) == 2


def test_landing_profiles_example(capsys: pytest.CaptureFixture[str]) -> None:
    # flat_wood's swinging soles land early on their toe's outer corner (the PD servos give
    # way under the stance load); the landing tilt puts the first contact nearer the sole's
    # middle (NAO's sole centre: x 20 mm, y +-3.4 mm), and verify still verifies the joints
    pytest.importorskip("mujoco")
    example = load("landing_profiles")
    assert example.main([]) == 0
    out = capsys.readouterr().out
    assert out.count("verify: verified; replay: walks") == 2
    blocks = out.split("LandingTilt(")
    assert len(blocks) == 2

    def first_contacts(block: str) -> list[tuple[float, float, float]]:
        rows = []
        for line in block.splitlines():
            if "touch-down" in line:
                early = float(line.split("touch-down")[1].split("ms")[0])
                x, y = (float(v) for v in line.split("(")[1].split(")")[0].split(","))
                rows.append((early, x, y))
        return rows

    plain, tilted = first_contacts(blocks[0]), first_contacts(blocks[1])
    assert len(plain) == len(tilted) >= 6
    assert all(early > 20.0 for early, _, _ in plain)  # early: the sole sags below its reference
    assert sum(x >= 95.0 and abs(y) >= 40.0 for _, x, y in plain) >= len(plain) - 1  # toe corner

    def corner_distance(rows: list[tuple[float, float, float]]) -> float:
        return float(sum(abs(x - 20.0) / 80.0 + abs(abs(y) - 3.4) / 44.0 for _, x, y in rows))

    assert corner_distance(tilted) < 0.6 * corner_distance(plain)
    assert example.main(["--toe-up-mrad", "100"]) == 2


def test_friction_aware_example(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # placo's two walks on wood: verify (wrench) passes both and the replay holds (within the
    # 1 mm threshold beyond its control run); one table row per walk, slipplan left out
    pytest.importorskip("mujoco")
    example = load("friction_aware")
    out_json = tmp_path / "rows.json"
    assert example.main(["--no-slipplan", "--mu", "0.5", "--json", str(out_json)]) == 0
    rows = json.loads(out_json.read_text(encoding="utf-8"))
    assert [r["walk"] for r in rows] == ["placo 4cm", "placo 8cm"]
    for r in rows:
        assert r["verify_verdict"] == "verified" and r["sim_verdict"] not in ("slips", "falls")
        assert r["excess_slide_m"] < 1e-3
    out = capsys.readouterr().out
    assert out.count("| 0.5 | placo") == 2
