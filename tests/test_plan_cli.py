"""``slipplan plan``: outputs, exit codes, no overwrite without --force."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from slipplan.cli import main
from slipplan.commands.plan import OUTPUT_FILES
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


@pytest.fixture(scope="module")
def solved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plan") / "wood"
    assert main(["plan", str(PROBLEMS / "flat_wood.toml"), "-o", str(out), "--figures"]) == 0
    return out


def test_plan_writes_plan_json_alone_by_default_without_matplotlib(tmp_path: Path) -> None:
    """The default writes plan.json only, and the process never imports matplotlib."""
    import subprocess
    import sys

    out = tmp_path / "wood"
    code = (
        "import sys; from slipplan.cli import main; "
        "rc = main(['plan', sys.argv[1], '-o', sys.argv[2]]); "
        "print(rc, 'matplotlib' in sys.modules)"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(PROBLEMS / "flat_wood.toml"), str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert done.stdout.splitlines()[-1].split() == ["0", "False"], done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["plan.json"]
    with pytest.raises(SystemExit) as exc:  # argparse: the two are exclusive
        main(["plan", str(PROBLEMS / "flat_wood.toml"), "-o", str(out), "--figures", "--no-fig"])
    assert exc.value.code == 2


def test_plan_writes_plan_json_and_three_figures(solved: Path) -> None:
    for name in OUTPUT_FILES:
        assert (solved / name).stat().st_size > 0
    assert all((solved / n).read_bytes()[:4] == b"\x89PNG" for n in OUTPUT_FILES[1:])
    data = json.loads((solved / "plan.json").read_text())
    n = len(data["times"])
    assert np.all(np.diff(data["times"]) > 0)
    assert np.asarray(data["com"]).shape == (n, 3)
    for side in ("left", "right"):
        assert np.asarray(data["forces"][side]).shape == (n, 3)
    keys = {"side", "position", "mu", "normal", "t_start", "t_end"}
    assert all(keys <= set(f) for f in data["footholds"])
    assert {f["side"] for f in data["footholds"]} == {"left", "right"}
    assert all(f["mu"] == 0.5 for f in data["footholds"])
    # the plan ends at rest: the feet carry exactly the weight
    total = np.asarray(data["forces"]["left"])[-1] + np.asarray(data["forces"]["right"])[-1]
    weight = load_problem(PROBLEMS / "flat_wood.toml").robot.weight_n
    assert total == pytest.approx([0.0, 0.0, weight], abs=1e-4)


def test_existing_outputs_are_never_overwritten_without_force(
    solved: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = {n: (solved / n).read_bytes() for n in OUTPUT_FILES}
    assert main(["plan", str(PROBLEMS / "flat_wood.toml"), "-o", str(solved)]) == 2
    err = capsys.readouterr().err.strip()
    assert "exists" in err and "--force" in err and len(err.splitlines()) == 1
    assert {n: (solved / n).read_bytes() for n in OUTPUT_FILES} == before
    assert main(["plan", str(PROBLEMS / "flat_ice.toml"), "-o", str(solved), "--force"]) == 0
    assert json.loads((solved / "plan.json").read_text())["footholds"][0]["mu"] == 0.25
    # --force replaces OUT whole: no figure of the earlier plan is left beside the new plan.json
    assert sorted(p.name for p in solved.iterdir()) == ["plan.json"]


def test_infeasible_problem_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "steep"
    code = main(["plan", str(PROBLEMS / "infeasible" / "steep_ice.toml"), "-o", str(out)])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "infeasible" in err[0] and "friction angle" in err[0]
    assert not out.exists()


def test_bad_problem_file_exits_2_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text((PROBLEMS / "flat_wood.toml").read_text().replace("mu = 0.5", "mu = -1"))
    assert main(["plan", str(bad), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "friction.mu" in err and "Traceback" not in err


def test_out_must_not_be_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "file.txt"
    target.write_text("mine")
    assert main(["plan", str(PROBLEMS / "flat_wood.toml"), "-o", str(target)]) == 2
    assert target.read_text() == "mine"
    assert "--out" in capsys.readouterr().err


def test_solver_option_selects_fatrop(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fatrop"
    assert (
        main(["plan", str(PROBLEMS / "flat_wood.toml"), "-o", str(out), "--solver", "fatrop"]) == 0
    )
    printed = capsys.readouterr().out
    # fatrop's return code 0 is printed and recorded by name, like IPOPT's statuses.
    assert "flat_wood: Solve_Succeeded in" in printed
    assert json.loads((out / "plan.json").read_text())["status"] == "Solve_Succeeded"


def test_solver_statuses_are_names() -> None:
    from slipplan.planner.solve import status_name

    assert status_name(0) == "Solve_Succeeded"
    assert status_name(1) == "Maximum_Iterations_Exceeded"
    assert status_name(7) == "Fatrop_Error_7"
    assert status_name("Infeasible_Problem_Detected") == "Infeasible_Problem_Detected"
