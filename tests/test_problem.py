"""Problem files: every shipped problem loads; bad files give errors naming file, key and range."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from slipplan.errors import ParameterError, ProblemFileError
from slipplan.problem import Goal, Problem, Stance, StepLimits, Steps, Timing, load_problem
from slipplan.terrain import Flat, HeightMap, Plane
from slipplan.terrain import Steps as StepsTerrain

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
SHIPPED = sorted([*PROBLEMS.glob("*.toml"), *PROBLEMS.glob("infeasible/*.toml")])

MINIMAL = """
[terrain]
kind = "flat"
[friction]
mu = 0.5
[goal]
distance_m = 0.3
[steps]
count = 4
"""


def write(tmp_path: Path, text: str, name: str = "p.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_all_nine_problems_are_shipped() -> None:
    names = {p.stem for p in SHIPPED}
    assert {
        "flat_carpet",
        "flat_wood",
        "flat_ice",
        "slope_up_10deg",
        "slope_down_10deg",
        "stairs_2cm",
        "rough",
        "mixed_ice_patch",
        "steep_ice",
    } <= names


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_problem_loads(path: Path) -> None:
    problem = load_problem(path)
    assert isinstance(problem, Problem)
    assert problem.source == path.resolve()
    assert problem.name == path.stem
    # the start feet and the goal are on the terrain
    x_min, x_max, y_min, y_max = problem.terrain.bounds()
    for xy in (problem.start.left_m, problem.start.right_m, problem.goal.position_m):
        assert x_min <= xy[0] <= x_max and y_min <= xy[1] <= y_max


def test_shipped_terrains_and_mu_are_what_their_names_say() -> None:
    mu = {p.stem: load_problem(p).friction.default_mu for p in SHIPPED}
    assert (mu["flat_carpet"], mu["flat_wood"], mu["flat_ice"]) == (0.9, 0.5, 0.25)
    up = load_problem(PROBLEMS / "slope_up_10deg.toml").terrain
    down = load_problem(PROBLEMS / "slope_down_10deg.toml").terrain
    assert isinstance(up, Plane) and isinstance(down, Plane)
    # 10 degrees, rising along +x for "up", falling for "down"
    assert float(up.height(1.0, 0.0)) == pytest.approx(np.tan(np.radians(10.0)))
    assert float(down.height(1.0, 0.0)) == pytest.approx(-np.tan(np.radians(10.0)))
    stairs = load_problem(PROBLEMS / "stairs_2cm.toml").terrain
    assert isinstance(stairs, StepsTerrain)
    assert np.allclose(np.diff(stairs.heights_m), 0.02)
    ice = load_problem(PROBLEMS / "mixed_ice_patch.toml").friction
    assert float(ice.mu(0.35, 0.0)) == 0.25 and float(ice.mu(0.1, 0.0)) == 0.9


def test_heightmap_path_is_resolved_against_the_problem_folder(tmp_path: Path) -> None:
    shutil.copy(PROBLEMS / "rough.toml", tmp_path / "rough.toml")
    shutil.copy(PROBLEMS / "rough_heightmap.csv", tmp_path / "rough_heightmap.csv")
    problem = load_problem(tmp_path / "rough.toml")
    assert isinstance(problem.terrain, HeightMap)
    (tmp_path / "rough_heightmap.csv").unlink()
    with pytest.raises(ProblemFileError) as err:
        load_problem(tmp_path / "rough.toml")
    assert err.value.key == "terrain.file"


def test_distance_goal_is_measured_from_the_start_midpoint(tmp_path: Path) -> None:
    text = MINIMAL + "[start]\nleft_m = [0.1, 0.05]\nright_m = [0.2, -0.03]\n"
    problem = load_problem(write(tmp_path, text))
    assert problem.goal.position_m == pytest.approx((0.15 + 0.3, 0.01))
    assert isinstance(problem.terrain, Flat)


@pytest.mark.parametrize(
    ("text", "key", "fragment"),
    [
        ("colour = 'red'\n" + MINIMAL, "colour", "unknown key"),
        (MINIMAL.replace("count = 4", "count = 4\nspeed = 2"), "steps.speed", "unknown key"),
        (MINIMAL.replace("mu = 0.5", "mu = 0.0"), "friction.mu", "(0, inf]"),
        (MINIMAL.replace("mu = 0.5", "mu = -0.3"), "friction.mu", "-0.3"),
        (MINIMAL.replace("mu = 0.5", "mu = 'ice'"), "friction.mu", "a number"),
        (MINIMAL.replace("count = 4", ""), "steps.count", "count = N or max = N"),
        (MINIMAL.replace("count = 4", "count = 0"), "steps.count", "[1, 40]"),
        (MINIMAL.replace("[steps]\ncount = 4", ""), "steps", "required"),
        (MINIMAL.replace('kind = "flat"', 'kind = "lava"'), "terrain.kind", "'flat'"),
        (MINIMAL + "[model]\nfriction = 'magic'\n", "model.friction", "'leg_axis'"),
        (MINIMAL + "[model]\nsafety_factor = 0.5\n", "model.safety_factor", "[1, 10]"),
        (MINIMAL + "[timing]\nsingle_support_s = -1\n", "timing.single_support_s", "(0, inf]"),
        (MINIMAL + "[solver]\nname = 'snopt'\n", "solver.name", "'ipopt' or 'fatrop' or 'fastip'"),
        (MINIMAL + "[solver]\nmax_time_s = 0\n", "solver.max_time_s", "a finite value > 0"),
        (
            MINIMAL + "[solver]\nname = 'fatrop'\nmax_time_s = 1.0\n",
            "solver.max_time_s",
            "ipopt only",
        ),
        (MINIMAL + "[start]\nleft_m = [0.0]\n", "start.left_m", "2 numbers"),
        (MINIMAL + "[start]\ncom_vel_mps = [0.1, 0.0]\n", "start.com_vel_mps", "3 numbers"),
        (MINIMAL + "[start]\ncom_vel_mps = [0.1, 'x', 0]\n", "start.com_vel_mps", "3 numbers"),
        (MINIMAL + "[robot]\nleg_min_m = 0.3\n", "robot.leg_min_m", "leg_max_m"),
        # NAO's heel reaches 60 mm behind the sole point: at most that much can overhang
        # ranges the dataclasses check, reported with the file and the key
        (MINIMAL + "[solver]\ntol = 0.5\n", "solver.tol", "(0, 0.1]"),
        (MINIMAL + "[solver]\ntol = 'x'\n", "solver.tol", "a number"),
        (MINIMAL + "[solver]\nfoothold_search_m = 0\n", "solver.foothold_search_m", "> 0"),
        (MINIMAL + "[solver.weights]\ngoal = -1\n", "solver.weights.goal", ">= 0"),
        (MINIMAL + "[model]\nsafety_factor = 0.5\n", "model.safety_factor", "[1, 10]"),
        (MINIMAL + "[limits]\nheel_overhang_m = 0.07\n", "limits.heel_overhang_m", "[0, 0.06]"),
        (MINIMAL + "[limits]\nheel_overhang_m = -0.01\n", "limits.heel_overhang_m", "[0, 0.06]"),
        (MINIMAL + "[limits]\nheel_overhang_m = 'x'\n", "limits.heel_overhang_m", "a number"),
        # the paper's point feet have no heel
        (
            MINIMAL + "[robot]\nmodel = 'paper'\n[limits]\nheel_overhang_m = 0.01\n",
            "limits.heel_overhang_m",
            "[0, 0]",
        ),
        (
            MINIMAL + "[[friction.patches]]\nmu = -1\nbox_m = [0, 1, 0, 1]\n",
            "friction.patches[0].mu",
            "(0, inf]",
        ),
    ],
)
def test_bad_values_name_the_key_and_the_valid_range(
    tmp_path: Path, text: str, key: str, fragment: str
) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ProblemFileError) as err:
        load_problem(path)
    assert err.value.key == key
    message = str(err.value)
    assert str(path) in message and key in message and fragment in message


def test_goal_off_the_terrain_is_refused(tmp_path: Path) -> None:
    text = (PROBLEMS / "rough.toml").read_text().replace("distance_m = 0.4", "distance_m = 5.0")
    shutil.copy(PROBLEMS / "rough_heightmap.csv", tmp_path / "rough_heightmap.csv")
    with pytest.raises(ProblemFileError) as err:
        load_problem(write(tmp_path, text))
    assert err.value.key == "goal.distance_m"
    assert "off the terrain" in str(err.value) and "[0, 2] m" in str(err.value)


def test_unreadable_and_malformed_files(tmp_path: Path) -> None:
    with pytest.raises(ProblemFileError, match="cannot read"):
        load_problem(tmp_path / "missing.toml")
    with pytest.raises(ProblemFileError, match="not valid TOML"):
        load_problem(write(tmp_path, "[terrain\nkind = 1"))


def test_dataclasses_validate_their_own_fields() -> None:
    with pytest.raises(ParameterError, match="steps"):
        Steps(count=None, max_count=None)
    with pytest.raises(ParameterError, match="first"):
        Steps(count=3, first_side="middle")
    with pytest.raises(ParameterError, match="tolerance"):
        Goal((1.0, 0.0), tolerance_m=0.0)
    with pytest.raises(ParameterError, match="single_support_s"):
        Timing(single_support_s=0.1, single_support_min_s=0.2)


def test_start_velocity_is_read_and_defaults_to_rest(tmp_path: Path) -> None:
    assert load_problem(write(tmp_path, MINIMAL)).start.com_vel_mps == (0.0, 0.0, 0.0)
    text = MINIMAL + "[start]\ncom_vel_mps = [0.12, -0.03, 0]\n"
    assert load_problem(write(tmp_path, text)).start.com_vel_mps == (0.12, -0.03, 0.0)
    with pytest.raises(ParameterError, match=r"start\.com_vel_mps"):
        Stance(com_vel_mps=(0.1, float("nan"), 0.0))
    with pytest.raises(ParameterError, match=r"start\.com_m"):
        Stance(com_m=(0.0, 0.25))


def test_heel_overhang_is_read_and_defaults_to_the_whole_foot_on_the_tread(tmp_path: Path) -> None:
    assert load_problem(write(tmp_path, MINIMAL)).limits.heel_overhang_m == 0.0
    text = MINIMAL + "[limits]\nheel_overhang_m = 0.045\n"
    assert load_problem(write(tmp_path, text)).limits.heel_overhang_m == 0.045
    with pytest.raises(ParameterError, match="heel_overhang_m"):
        StepLimits(heel_overhang_m=-0.01)
    with pytest.raises(ParameterError, match="heel_overhang_m"):
        StepLimits(heel_overhang_m=float("nan"))
