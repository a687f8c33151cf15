"""A plan's folder keeps its problem: plan.json names the problem file relative to itself where
it can, ``Plan.from_json`` finds it (or the problem.toml beside plan.json) after the folder is
moved or renamed, and ``slipplan verify|ik FOLDER`` take the floor and the plan from it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from postures import standing

from slipplan.cli import main
from slipplan.planner.problem_file import BESIDE_PLAN, problem_file_entry
from slipplan.planner.result import Foothold, Plan
from slipplan.problem import load_problem

G = 9.81
#: Feet 12 cm apart along x and 6 cm across, COM 24 cm above their middle: under the leg-axis
#: model both feet lean by arctan(hypot(0.06, 0.03) / 0.24), so they stick for mu > 0.2795
#: and slip below (the closed form of tests/test_verify.py's step stance).
LEFT, RIGHT = np.array([0.0, 0.03, 0.0]), np.array([0.12, -0.03, 0.0])


def _problem_text(mu: float, name: str = "wood") -> str:
    return (
        f'name = "{name}"\n[terrain]\nkind = "flat"\n[friction]\nmu = {mu}\n'
        f"[start]\nleft_m = [{LEFT[0]}, {LEFT[1]}]\nright_m = [{RIGHT[0]}, {RIGHT[1]}]\n"
        "[goal]\ndistance_m = 0.3\n[steps]\ncount = 2\n"
    )


def _plan(problem_path: Path, mu: float) -> Plan:
    """A plan of 0.3 s standing on the step stance, made from the problem at ``problem_path``."""
    feet = tuple(
        Foothold(side, tuple(p), mu, (0.0, 0.0, 1.0), 0.0, 0.3)  # type: ignore[arg-type]
        for side, p in (("left", LEFT), ("right", RIGHT))
    )
    com = 0.5 * (LEFT + RIGHT) + np.array([0.0, 0.0, 0.24])
    still = np.tile(com, (2, 1))
    half = {s: np.tile([0.0, 0.0, 0.5 * 5.3 * G], (2, 1)) for s in ("left", "right")}
    return Plan(
        times_s=np.array([0.0, 0.3]), com_m=still, com_vel_mps=0 * still,
        com_acc_mps2=0 * still, footholds=feet, forces_n=half,
        utilisation={s: np.zeros(2) for s in half}, status="Solve_Succeeded", iterations=0,
        timings={}, residuals={}, problem=load_problem(problem_path),
    )  # fmt: skip


def _job_folder(folder: Path, mu: float) -> Path:
    """A job folder: problem.toml (mu), plan.json made from it, joints.csv of the stance."""
    folder.mkdir(parents=True)
    (folder / BESIDE_PLAN).write_text(_problem_text(mu), encoding="utf-8")
    _plan(folder / BESIDE_PLAN, mu).to_json(folder / "plan.json")
    com = 0.5 * (LEFT + RIGHT) + np.array([0.0, 0.0, 0.24])
    standing(LEFT, RIGHT, com, n=31).to_csv(folder / "joints.csv")
    return folder


def _entry(folder: Path) -> str:
    return json.loads((folder / "plan.json").read_text(encoding="utf-8"))["problem_file"]


def test_the_entry_is_relative_to_plan_json(tmp_path: Path) -> None:
    root = tmp_path / "a" / "b"
    plans = root / "out" / "job"
    assert problem_file_entry(plans / "problem.toml", plans) == "problem.toml"
    assert problem_file_entry(plans / "in" / "p.toml", plans) == "in/p.toml"
    assert problem_file_entry(root / "out" / "other" / "p.toml", plans) == "../other/p.toml"
    far = root / "problems" / "p.toml"
    assert problem_file_entry(far, plans) == "../../problems/p.toml"
    assert (plans / "../../problems/p.toml").resolve() == far.resolve()
    assert problem_file_entry(far, None) == str(far.resolve())  # no folder: no relative name
    assert problem_file_entry(None, plans) is None
    # a job's problem.toml, not written yet (an atlas worker writes plan.json elsewhere first)
    assert problem_file_entry(tmp_path / "atlas" / "jobs" / "j" / BESIDE_PLAN, plans) == BESIDE_PLAN


def test_a_tree_moved_whole_keeps_a_run_folders_problem(tmp_path: Path) -> None:
    """``slipplan run problems/x.toml -o out/x`` in a checkout that is then moved (or cloned
    elsewhere): the relative name still finds the problem."""
    tree = tmp_path / "checkout"
    (tree / "problems").mkdir(parents=True)
    (tree / "problems" / "x.toml").write_text(_problem_text(0.5, "x"), encoding="utf-8")
    (tree / "out" / "x").mkdir(parents=True)
    _plan(tree / "problems" / "x.toml", 0.5).to_json(tree / "out" / "x" / "plan.json")
    assert _entry(tree / "out" / "x") == "../../problems/x.toml"
    shutil.move(tree, tmp_path / "moved")
    problem = Plan.from_json(tmp_path / "moved" / "out" / "x" / "plan.json").problem
    assert problem is not None and problem.name == "x"


def test_a_moved_job_folder_keeps_its_problem(tmp_path: Path) -> None:
    job = _job_folder(tmp_path / "atlas" / "jobs" / "mu0.50", 0.5)
    assert _entry(job) == "problem.toml"
    moved = tmp_path / "elsewhere" / "renamed"
    moved.parent.mkdir()
    shutil.move(job, moved)
    problem = Plan.from_json(moved / "plan.json").problem
    assert problem is not None and problem.source == (moved / BESIDE_PLAN).resolve()
    assert problem.friction.default_mu == 0.5


def test_a_plan_written_beside_its_final_folder_finds_its_problem_after_a_rename(
    tmp_path: Path,
) -> None:
    """Jobs write plan.json into a temporary folder beside the job folder and rename it: the
    entry climbs into the sibling ("../job/problem.toml"); renamed later, the folder's
    problem.toml beside plan.json is the one found."""
    job, tmp = tmp_path / "job", tmp_path / ".job-tmp"
    job.mkdir()
    tmp.mkdir()
    (job / BESIDE_PLAN).write_text(_problem_text(0.5), encoding="utf-8")
    _plan(job / BESIDE_PLAN, 0.5).to_json(tmp / "plan.json")
    assert _entry(tmp) == "../job/problem.toml"
    (tmp / "plan.json").rename(job / "plan.json")
    assert Plan.from_json(job / "plan.json").problem is not None
    job.rename(tmp_path / "renamed")
    problem = Plan.from_json(tmp_path / "renamed" / "plan.json").problem
    assert problem is not None and problem.source == (tmp_path / "renamed" / BESIDE_PLAN).resolve()


def test_the_named_file_comes_first_and_neither_counts_unless_it_gives_the_footholds(
    tmp_path: Path,
) -> None:
    folder = tmp_path / "run"
    folder.mkdir()
    (tmp_path / "named.toml").write_text(_problem_text(0.5, "named"), encoding="utf-8")
    (folder / BESIDE_PLAN).write_text(_problem_text(0.5, "beside"), encoding="utf-8")
    _plan(tmp_path / "named.toml", 0.5).to_json(folder / "plan.json")
    assert _entry(folder) == "../named.toml"
    found = Plan.from_json(folder / "plan.json").problem
    assert found is not None and found.name == "named"
    # The named file edited (another mu): the one beside that still gives the footholds.
    (tmp_path / "named.toml").write_text(_problem_text(0.6, "named"), encoding="utf-8")
    found = Plan.from_json(folder / "plan.json").problem
    assert found is not None and found.name == "beside"
    # Neither gives them (the beside file no problem file at all): no problem, still a plan.
    (folder / BESIDE_PLAN).write_text("not = [toml", encoding="utf-8")
    plan = Plan.from_json(folder / "plan.json")
    assert plan.problem is None and len(plan.footholds) == 2


def test_verify_a_folder_takes_its_floor_from_the_plans_problem(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The step stance sticks at mu 0.5 and slips at mu 0.25 (leg axis, closed form): the
    folder's own problem decides, also after the folder is moved, and --mu still overrides."""
    wood = _job_folder(tmp_path / "wood", 0.5)
    ice = _job_folder(tmp_path / "ice", 0.25)
    shutil.move(ice, tmp_path / "moved_ice")
    ice = tmp_path / "moved_ice"
    assert main(["verify", "--model", "leg_axis", str(wood)]) == 0
    assert main(["verify", "--model", "leg_axis", str(ice)]) == 1
    assert main(["verify", "--model", "leg_axis", str(ice), "--mu", "0.5"]) == 0
    capsys.readouterr()
    (ice / BESIDE_PLAN).unlink()  # no floor left to find: one line naming the flags
    assert main(["verify", "--model", "leg_axis", str(ice)]) == 2
    err = capsys.readouterr().err
    assert "--mu / --problem" in err and len(err.strip().splitlines()) == 1
    (ice / "joints.csv").unlink()
    assert main(["verify", str(ice), "--mu", "0.5"]) == 2
    assert "joints.csv" in capsys.readouterr().err


def test_ik_of_a_folder_is_ik_of_its_plan_json(tmp_path: Path) -> None:
    folder = _job_folder(tmp_path / "job", 0.5)
    from_folder, from_file = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["ik", str(folder), "-o", str(from_folder)]) == 0
    assert main(["ik", str(folder / "plan.json"), "-o", str(from_file)]) == 0
    assert from_folder.read_text(encoding="utf-8") == from_file.read_text(encoding="utf-8")
    assert main(["ik", str(tmp_path), "-o", str(tmp_path / "c.csv")]) == 2  # no plan.json
