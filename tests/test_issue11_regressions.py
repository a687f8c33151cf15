"""The cases of issue 11 (a hostile user's findings), one test each: bounded work, honest
verdicts, atomic outputs and type checks of the Python API."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from slipplan import (
    DataFileError,
    IKFailed,
    ParameterError,
    ProblemFileError,
    SolverFailed,
    load_problem,
    plan,
    verify,
)
from slipplan.cli import main
from slipplan.limits import MAX_IK_SAMPLES, MAX_KNOTS
from slipplan.motion.trajectory import JointTrajectory

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
WOOD = PROBLEMS / "flat_wood.toml"


def _tree(root: Path) -> dict[str, tuple[int, int]]:
    return {
        str(p.relative_to(root)): (p.stat().st_size if p.is_file() else 0, p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
    }


def _edited(tmp_path: Path, old: str, new: str, base: Path = WOOD) -> Path:
    text = base.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "edited.toml"
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def walks(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Finished runs of the default problem (level wood) and of the 10 degree slope."""
    root = tmp_path_factory.mktemp("walks")
    out = {"level": root / "level", "slope": root / "slope"}
    assert main(["run", "-o", str(out["level"]), "--quiet"]) == 0
    slope = str(PROBLEMS / "slope_up_10deg.toml")
    assert main(["run", slope, "-o", str(out["slope"]), "--quiet"]) == 0
    return out


# --- bounded work ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("[steps]\n", "[timing]\nknot_dt_s = 1e-6\n\n[steps]\n", "knot_dt_s"),
        ("[steps]\n", "[timing]\nknot_dt_s = 10.0\n\n[steps]\n", "knot_dt_s"),
        (
            "[steps]\n",
            "[timing]\nfree = true\ndouble_support_s = 1e5\ndouble_support_max_s = 1e5\n\n"
            "[steps]\n",
            "double_support_max_s",
        ),
        ("mu = 0.5", "mu = 1e9", "mu"),
    ],
    ids=["knot_dt_1e-6", "knot_dt_10", "free_1e5_s", "mu_1e9"],
)
def test_unbounded_problems_are_refused_when_read(
    tmp_path: Path, old: str, new: str, key: str
) -> None:
    start = time.perf_counter()
    with pytest.raises(ProblemFileError, match=key):
        load_problem(_edited(tmp_path, old, new))
    assert time.perf_counter() - start < 5.0  # refused, not tried


def test_an_nlp_past_the_knot_limit_is_refused_before_it_is_built() -> None:
    problem = load_problem(WOOD)
    many = dataclasses.replace(problem, steps=dataclasses.replace(problem.steps, count=40))
    start = time.perf_counter()
    with pytest.raises(ParameterError, match=f"at most {MAX_KNOTS} knots"):
        plan(many)
    assert time.perf_counter() - start < 1.0


def test_a_solve_that_hits_its_time_limit_names_the_limit() -> None:
    problem = load_problem(WOOD)
    assert problem.solver.max_time_s == 60.0  # the stated default
    hurried = dataclasses.replace(
        problem, solver=dataclasses.replace(problem.solver, max_time_s=0.01)
    )
    with pytest.raises(SolverFailed, match=r"max_time_s = 0\.01 s") as err:
        plan(hurried)
    assert err.value.status == "Maximum_WallTime_Exceeded"


def test_the_time_limit_is_lifted_with_none(tmp_path: Path) -> None:
    lifted = _edited(tmp_path, "[steps]\n", '[solver]\nmax_time_s = "none"\n\n[steps]\n')
    assert load_problem(lifted).solver.max_time_s is None
    with pytest.raises(ProblemFileError, match="max_time_s"):
        load_problem(_edited(tmp_path, "[steps]\n", '[solver]\nmax_time_s = "soon"\n\n[steps]\n'))


def test_ik_sample_count_and_time_are_bounded() -> None:
    from slipplan.motion.ik import to_joints
    from slipplan.motion.walks import standing_targets

    targets = standing_targets(duration_s=1.0, rate_hz=100.0)
    start = time.perf_counter()
    with pytest.raises(ParameterError, match=str(MAX_IK_SAMPLES)):
        to_joints(targets, rate_hz=1e6)  # ik --rate-hz 1e6 never answered
    assert time.perf_counter() - start < 1.0
    with pytest.raises(IKFailed, match="max_time_s") as err:
        to_joints(targets, max_time_s=1e-9)
    assert err.value.tolerance == 1e-9


# --- the Python API checks its argument types -------------------------------------------------


def test_public_functions_refuse_wrong_types() -> None:
    from slipplan.model.critical_mu import critical_mu_sweep

    problem = load_problem(WOOD)
    calls = [
        lambda: plan(None),  # type: ignore[arg-type]
        lambda: plan(str(WOOD)),  # type: ignore[arg-type]
        lambda: plan(problem, warm_start="earlier"),  # type: ignore[arg-type]
        lambda: load_problem(None),  # type: ignore[arg-type]
        lambda: verify(None, 0.5),  # type: ignore[arg-type]
        lambda: critical_mu_sweep([]),
    ]
    for call in calls:
        with pytest.raises(ParameterError):
            call()


def test_a_plan_file_with_nan_is_refused(walks: dict[str, Path], tmp_path: Path) -> None:
    from slipplan.planner.result import Plan

    data = json.loads((walks["level"] / "plan.json").read_text(encoding="utf-8"))
    data["com"][3][2] = math.nan
    bad = tmp_path / "plan.json"
    bad.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(DataFileError, match="NaN"):
        Plan.from_json(bad)


# --- honest verdicts --------------------------------------------------------------------------


def _edit_joints(src: Path, dst: Path, edit) -> Path:  # type: ignore[no-untyped-def]
    trajectory = JointTrajectory.from_csv(src)
    names, times, q = (
        list(trajectory.joint_names),
        trajectory.times_s.copy(),
        trajectory.positions_rad.copy(),
    )
    names, times, q = edit(names, times, q)
    JointTrajectory(times, tuple(names), q, contacts=trajectory.contacts).to_csv(dst)
    return dst


@pytest.mark.parametrize(
    ("joint", "value"),
    [("LHipRoll", 40.0), ("HeadYaw", 10.0), ("LShoulderPitch", 100.0)],
)
def test_verify_refuses_joints_beyond_their_limits(
    walks: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    joint: str,
    value: float,
) -> None:
    def edit(names, times, q):  # type: ignore[no-untyped-def]
        q[:, names.index(joint)] = value
        return names, times, q

    path = _edit_joints(walks["level"] / "joints.csv", tmp_path / "j.csv", edit)
    assert main(["verify", str(path), "--mu", "0.5"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and joint in err and "limits" in err


def test_verify_refuses_times_in_milliseconds(
    walks: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _edit_joints(
        walks["level"] / "joints.csv", tmp_path / "ms.csv", lambda n, t, q: (n, t * 1000.0, q)
    )
    assert main(["verify", str(path), "--mu", "0.5"]) == 2
    assert "milliseconds" in capsys.readouterr().err


def test_verify_refuses_a_missing_leg_joint(
    walks: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def drop(names, times, q):  # type: ignore[no-untyped-def]
        k = names.index("LKneePitch")
        return names[:k] + names[k + 1 :], times, np.delete(q, k, axis=1)

    path = _edit_joints(walks["level"] / "joints.csv", tmp_path / "knee.csv", drop)
    assert main(["verify", str(path), "--mu", "0.5"]) == 2  # not a slip (exit 1)
    assert "LKneePitch" in capsys.readouterr().err


def test_a_slope_walk_checked_as_level_ground_is_not_verified(
    walks: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    joints = str(walks["slope"] / "joints.csv")
    report = tmp_path / "r.json"
    leg_axis = ["--model", "leg_axis"]
    assert main(["verify", joints, "--mu", "0.9", "-o", str(report), *leg_axis]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2  # the warning, then the refusal
    assert "warning" in err[0] and "tilted" in err[0] and "--problem" in err[0]
    assert "does not match the surface or the leg_axis model" in err[1]
    assert not report.exists()
    # the wrench model balances the walk on level ground too (the whole robot tilted 10 deg
    # keeps its centre of pressure on the soles), so only the warning says it is misjudged
    main(["verify", joints, "--mu", "0.9"])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tilted" in err[0]
    # with its own terrain the model it was planned with (NAO's wrench default) verifies it
    # with no warning; the leg-axis model cannot balance a walk whose CoPs leave the sole
    # points on its own terrain either, and says that it does not match
    problem = str(PROBLEMS / "slope_up_10deg.toml")
    assert main(["verify", joints, "--problem", problem, "--model", "wrench"]) == 0
    assert capsys.readouterr().err == ""
    assert main(["verify", joints, "--problem", problem, "--model", "leg_axis"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not match the surface or the leg_axis model" in err[0]


def test_a_level_walk_gets_no_warning(
    walks: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["verify", str(walks["level"] / "joints.csv"), "--mu", "0.5"]) == 0
    assert capsys.readouterr().err == ""


# --- atomic outputs ---------------------------------------------------------------------------


def test_run_force_that_fails_in_the_ik_leaves_the_earlier_folder_whole(
    walks: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    shutil.copytree(walks["level"], out)
    before = _tree(tmp_path)
    # 5 cm of clearance is inside the stated range, but NAO's IK cannot track it here
    code = main(["run", str(PROBLEMS / "flat_carpet.toml"), "-o", str(out), "--force",
                 "--clearance-m", "0.05", "--quiet"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "IK failed" in err
    assert _tree(tmp_path) == before  # the old plan, joints and verdict, and nothing new


def test_run_force_replaces_the_folder_whole(walks: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    shutil.copytree(walks["level"], out)
    (out / "summary.txt").write_text("an earlier summary\n")
    assert (
        main(["run", str(PROBLEMS / "flat_carpet.toml"), "-o", str(out), "--force", "--quiet"]) == 0
    )
    assert "flat_carpet" in (out / "summary.txt").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary left


def test_a_failed_run_leaves_nothing(tmp_path: Path) -> None:
    out = tmp_path / "new" / "parents" / "steep"  # missing parents are created, then removed
    assert main(["run", str(PROBLEMS / "infeasible_steep_ice.toml"), "-o", str(out)]) == 2
    assert list(tmp_path.iterdir()) == []
