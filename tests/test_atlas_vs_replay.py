"""examples/atlas_vs_replay.py: its replay figures, agreement words and resuming (no replay)."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path
from types import ModuleType

import pytest

from slipplan.verification.simulate import ContactSettings, Metrics, SimReport, StancePhase

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "atlas_vs_replay.py"


@pytest.fixture(scope="module")
def example() -> ModuleType:
    spec = importlib.util.spec_from_file_location("example_atlas_vs_replay", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _metrics(slides_m: list[float], ratio: tuple[float, float]) -> Metrics:
    phases = tuple(
        StancePhase(("left", "right")[k % 2], 0.9 * k, 0.9 * k + 1.2, s, s, 0.4)
        for k, s in enumerate(slides_m)
    )
    nan2 = (math.nan, math.nan)
    p95 = (0.5 * ratio[0], math.nan)  # the right foot's percentile missing
    return Metrics(phases, None, math.nan, math.nan, ratio, nan2, p95, nan2, nan2, nan2, nan2,
                   {"LKneePitch": 0.8, "RHipRoll": 1.0}, 0.0, 0.01)  # fmt: skip


def test_replay_figures_take_the_slide_beyond_the_capped_control(example: ModuleType) -> None:
    # phase 1 slides 2.9 mm where the control slid 2.5 mm: the allowance stops at the 2 mm cap,
    # so 0.9 mm beyond; phase 2 slides 1.6 mm against 0.3 mm: 1.3 mm beyond, the worst
    report = SimReport(
        _metrics([0.4e-3, 2.9e-3, 1.6e-3], (0.21, 0.4)),
        _metrics([0.3e-3, 2.5e-3, 0.3e-3], (0.2, 0.2)),
        2.0, "plane", True, ContactSettings(), 5.6, 1.0,
    )  # fmt: skip
    figures = example.replay_figures(json.loads(json.dumps(report.to_dict())))
    assert figures["verdict"] == "slips" == report.verdict
    assert figures["beyond_noise_mm"] == pytest.approx(1.3)
    assert figures["max_slide_mm"] == pytest.approx(2.9)
    assert figures["noise_floor_mm"] == pytest.approx(2.5)
    assert figures["single_ratio"] == pytest.approx(0.4)
    assert figures["single_ratio_p95"] == pytest.approx(0.105)
    assert figures["worst_phase"] == "left 1.80-3.00 s"
    assert figures["peak_torque_ratio"] == pytest.approx(1.0)


def _row(verdict: str, replay: str, beyond_mm: float) -> dict:
    judged = {"verdict": verdict, "max_utilisation": 0.5}
    sim = {"verdict": replay, "beyond_noise_mm": beyond_mm, "noise_floor_mm": 0.4,
           "single_ratio": 0.2, "single_ratio_p95": 0.1, "worst_phase": "left",
           "max_slide_mm": 1.0}  # fmt: skip
    return {"job": "j", "verify": judged, "compliance": dict(judged), "replay": sim}


@pytest.mark.parametrize(
    ("verdict", "replay", "beyond_mm", "word"),
    [
        ("verified", "walks", 0.1, "agrees"),
        ("verified", "slips", 5.0, "false negative"),
        ("verified", "slips", 1.07, "false negative (near)"),
        ("slip found", "walks", 0.2, "false positive"),
        ("slip found", "slips", 1.2, "agrees (near)"),
        ("slip found", "falls", 0.0, "agrees"),
        ("tip found", "walks", 0.75, "false positive (near)"),
    ],
)
def test_agreement_words(
    example: ModuleType, verdict: str, replay: str, beyond_mm: float, word: str
) -> None:
    assert example.agreement(_row(verdict, replay, beyond_mm), "verify") == word


def _atlas(tmp_path: Path, example: ModuleType) -> Path:
    for name in ("a", "b"):
        job = tmp_path / "jobs" / name
        job.mkdir(parents=True)
        for f in example.INPUTS:
            (job / f).write_text(f"{name} {f}\n")
    (tmp_path / "jobs" / "no_joints").mkdir()
    return tmp_path


def test_resume_reads_matching_records_and_judges_no_stale_one_past_the_budget(
    tmp_path: Path, example: ModuleType, capsys: pytest.CaptureFixture[str]
) -> None:
    atlas = _atlas(tmp_path, example)
    a, b = atlas / "jobs" / "a", atlas / "jobs" / "b"
    assert example.job_folders(atlas) == [a, b]
    row = _row("verified", "walks", 0.1) | {"job": "a", "fingerprint": example.fingerprint(a)}
    (a / example.RECORD).write_text(json.dumps(row))
    stale = _row("verified", "slips", 3.0) | {"job": "b", "fingerprint": example.fingerprint(a)}
    (b / example.RECORD).write_text(json.dumps(stale))
    table_file = tmp_path / "t.md"
    assert example.main([str(atlas), "--max-jobs", "0", "--table", str(table_file)]) == 0
    out = capsys.readouterr()
    assert "b: not judged (budget)" in out.err
    assert "| a | verified | 0.50 |" in out.out and "| b |" not in out.out
    assert "verify: agrees with the replay on 1 of 1 jobs" in table_file.read_text()
    # an edited input changes the fingerprint: the record no longer counts
    before = example.fingerprint(a)
    (a / "plan.json").write_text("edited\n")
    assert example.fingerprint(a) != before


def test_a_folder_without_jobs_is_bad_input(
    tmp_path: Path, example: ModuleType, capsys: pytest.CaptureFixture[str]
) -> None:
    assert example.main([str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("error: ")


def test_matrix_puts_each_job_in_its_slope_length_line_and_mu_column(
    tmp_path: Path, example: ModuleType
) -> None:
    jobs_csv = tmp_path / "jobs.csv"
    jobs_csv.write_text(
        "job,mu,slope_deg,step_length_m\nup,0.25,10,0.09\nflat,0.9,0,0.12\ndown,0.25,-10,0.12\n"
    )
    rows = [
        _row("verified", "slips", 2.2) | {"job": "up"},
        _row("verified", "walks", 0.1) | {"job": "flat"},
        _row("slip found", "slips", 5.0) | {"job": "down"},
    ]
    lines = example.matrix(rows, jobs_csv).splitlines()
    assert lines[0] == "| slope, step limit | mu 0.25 | mu 0.90 |"
    assert lines[2] == "| 10 deg up, 9 cm | **v 0.50 / v 0.50 / slips +2.20 (0.40)** | - |"
    assert lines[3] == "| level, 12 cm | - | v 0.50 / v 0.50 / walks +0.10 (0.40) |"
    assert lines[4] == "| 10 deg down, 12 cm | S 0.50 / S 0.50 / slips +5.00 (0.40) | - |"
    assert example.matrix(rows, tmp_path / "missing.csv") == ""


def test_a_sensitivity_study_decides_what_is_near_the_threshold(example: ModuleType) -> None:
    # far from the threshold by its slide, but one setting's replay walks: not clear
    row = _row("verified", "slips", 5.0)
    assert example.disagrees(row)
    row["sensitivity"] = {"gains x2": {"verdict": "walks"}, "dt x0.5": {"verdict": "slips"}}
    assert example.agreement(row, "verify") == "false negative (near)"
    assert example._cell(row).endswith(", 1 of 2 flip**")
    # on the threshold by its slide, but no setting flips it: clear
    row = _row("verified", "slips", 1.05)
    row["sensitivity"] = {"gains x2": {"verdict": "slips"}, "dt x0.5": {"verdict": "falls"}}
    assert example.agreement(row, "verify") == "false negative"
    assert not example.disagrees(_row("verified", "walks", 0.5))


def test_sensitivity_settings_halve_and_double_each_knob(example: ModuleType) -> None:
    base = ContactSettings()
    settings = example.sensitivity_settings()
    assert len(settings) == 6
    assert settings["gains x0.5"].kp_nm_per_rad == 0.5 * base.kp_nm_per_rad
    assert settings["gains x2"].kd_nms_per_rad == 2.0 * base.kd_nms_per_rad
    assert settings["dt x0.5"].timestep_s == 0.5 * base.timestep_s
    assert settings["contact x2"].solref_timeconst_s == 2.0 * base.solref_timeconst_s
    assert settings["dt x2"].kp_nm_per_rad == base.kp_nm_per_rad
