"""The main job: ``slipplan run`` on the built-in default, end to end, and its promises."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from slipplan.cli import main
from slipplan.model.contact import ContactState
from slipplan.motion.trajectory import JointTrajectory
from slipplan.pipeline import OUTPUT_FILES, RunResult, run

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[RunResult, Path]:
    out = tmp_path_factory.mktemp("run") / "out"
    stages: list[str] = []
    result = run(None, out, progress=lambda stage, seconds: stages.append(stage))
    assert stages == ["plan", "targets", "ik", "verify", "write"]
    return result, out


def test_default_run_verifies_and_writes_every_output(default_run) -> None:
    result, out = default_run
    assert result.verified and result.status == "verified"
    for name in OUTPUT_FILES:
        assert (out / name).is_file(), name
    assert "verdict: verified" in (out / "summary.txt").read_text(encoding="utf-8")


def test_written_joints_reproduce_the_trajectory_and_the_naoqi_file(default_run) -> None:
    result, out = default_run
    csv = JointTrajectory.from_csv(out / "joints.csv")
    np.testing.assert_array_equal(csv.positions_rad, result.trajectory.positions_rad)
    naoqi = json.loads((out / "joints_naoqi.json").read_text(encoding="utf-8"))
    assert naoqi["names"] == list(result.trajectory.joint_names)
    assert len(naoqi["angleLists"]) == len(naoqi["timeLists"]) == len(naoqi["names"])


def test_verification_from_joints_agrees_with_the_plan(default_run) -> None:
    # The COM the joints produce (pinocchio FK) is the planned COM, and every loaded foot
    # sticks with utilisation below 1 on the true surface.
    result, _ = default_run
    report, planned = result.report, result.plan
    np.testing.assert_allclose(report.com_m, planned.sample(report.times_s).com_m, atol=2e-3)
    loaded = report.state != ContactState.SEPARATION
    assert np.all(report.state[loaded] == ContactState.STICK)
    assert np.nanmax(report.utilisation[loaded]) < 1.0
    # The joints' COM dynamics are the plan's: the leg-axis forces balance m (g + a) at every
    # sample to within the finite-difference noise floor (2 % of the weight).
    assert not report.unbalanced.any()
    assert report.residual_n.max() < 0.02 * report.mass_kg * 9.80665
    verification = json.loads(Path(result.outputs["verification.json"]).read_text("utf-8"))
    assert verification["verdict"] == "verified"


def test_run_refuses_an_output_folder_it_would_overwrite(default_run) -> None:
    _, out = default_run
    before = (out / "plan.json").read_bytes()
    assert main(["run", "-o", str(out), "--quiet"]) == 2
    assert (out / "plan.json").read_bytes() == before


def test_cli_run_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(PROBLEMS / "flat_carpet.toml"), "-o", str(tmp_path / "c")]) == 0
    captured = capsys.readouterr()
    assert "verdict: verified" in captured.out
    assert "slipplan run: plan" in captured.err  # progress per stage on stderr
    code = main(["run", str(PROBLEMS / "infeasible" / "steep_ice.toml"), "-o", str(tmp_path / "i")])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "infeasible" in err[0] and "Traceback" not in err[0]
    assert main(["run", str(tmp_path / "missing.toml"), "-o", str(tmp_path / "m")]) == 2
