"""Property-based fuzzing of the two user inputs: problem files and joint files.

Problem files (hypothesis mutates a small, valid one: numbers inside and far outside their
ranges, NaN and infinity, wrong types, unknown keys): loading and planning each ends within
its time bound, either with a plan whose physics an independent re-check accepts (Newton's law
at every knot, every foot force inside its friction cone) or with a SlipplanError. Nothing
else escapes.

Joint files (hypothesis mutates a valid CSV of NAO standing still, its COM above the middle of
its feet: times in milliseconds,
missing or extra columns, joints far past their limits, unparsable cells): `slipplan verify`
exits 0, 1 or 2, a refusal is one line on stderr, and the inputs the verification must not
judge are refused (exit 2).

The regression cases of issue 11 are listed explicitly below the properties.
"""

from __future__ import annotations

import math
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from plan_checks import assert_dynamics_and_newton

from slipplan import SlipplanError, load_problem, plan
from slipplan.cli import main
from slipplan.limits import DEFAULT_SOLVE_TIME_S
from slipplan.robots.nao.params import NAOQI_JOINT_NAMES

#: The fixtures used are per test, not per example; each example makes its own folder.
FIXTURE_OK = [HealthCheck.function_scoped_fixture]
#: The wall time (s) a fuzzed solve may take: its solver limit, plus building and re-checking.
SOLVE_LIMIT_S = 20.0
BOUND_S = SOLVE_LIMIT_S + 40.0

BASE = {
    "name": "fuzz",
    "terrain": {"kind": "flat"},
    "friction": {"mu": 0.5},
    "goal": {"distance_m": 0.06},
    "steps": {"count": 2},
    "solver": {"max_time_s": SOLVE_LIMIT_S},
}

#: Values hypothesis draws for a key: in range, out of range, not finite, of the wrong type.
NUMBERS = st.one_of(
    st.floats(-2.0, 2.0),
    st.sampled_from([0.0, -1.0, 1e-9, 1e-6, 10.0, 1e5, 1e9, math.inf, -math.inf, math.nan]),
)
VALUES = st.one_of(
    NUMBERS,
    st.integers(-5, 5),
    st.booleans(),
    st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=4),
    st.just([1.0, 2.0]),
)
KEYS = st.sampled_from(
    [
        ("friction", "mu"),
        ("goal", "distance_m"),
        ("steps", "count"),
        ("timing", "knot_dt_s"),
        ("timing", "single_support_s"),
        ("timing", "double_support_s"),
        ("timing", "free"),
        ("terrain", "slope_deg"),
        ("terrain", "kind"),
        ("terrain", "z_m"),
        ("solver", "max_iter"),
        ("solver", "max_time_s"),
        ("solver", "foothold_search_m"),
        ("robot", "mass_kg"),
        ("start", "left_m"),
        ("limits", "length_max_m"),
        ("frobnicate", "x"),
    ]
)


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return '"' + str(value).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _toml(tables: dict[str, object]) -> str:
    lines = []
    for key, value in tables.items():
        if not isinstance(value, dict):
            lines.append(f"{key} = {_toml_value(value)}")
    for key, value in tables.items():
        if isinstance(value, dict):
            lines.append(f"[{key}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in value.items()]
    return "\n".join(lines) + "\n"


def _recheck(p: object) -> None:
    """Newton at every knot, and every loaded foot's force inside its friction cone."""
    assert_dynamics_and_newton(p)  # type: ignore[arg-type]
    for foothold in p.footholds:  # type: ignore[attr-defined]
        inside = (p.times_s >= foothold.t_start_s - 1e-9) & (p.times_s <= foothold.t_end_s + 1e-9)  # type: ignore[attr-defined]
        force = p.forces_n[foothold.side][inside]  # type: ignore[attr-defined]
        normal = np.asarray(foothold.normal) / np.linalg.norm(foothold.normal)
        f_n = force @ normal
        f_t = np.linalg.norm(force - f_n[:, None] * normal, axis=1)
        assert np.all(f_n >= -1e-6)
        assert np.all(f_t <= foothold.mu * f_n + 1e-6)


def _plan_file(path: Path) -> str:
    start = time.perf_counter()
    try:
        problem = load_problem(path)
        result = plan(problem)
    except SlipplanError:
        outcome = "error"
    else:
        _recheck(result)
        outcome = "plan"
    elapsed = time.perf_counter() - start
    assert elapsed < BOUND_S, f"{elapsed:.1f} s"
    return outcome


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(changes=st.lists(st.tuples(KEYS, VALUES), max_size=3))
@example(changes=[(("timing", "knot_dt_s"), 1e-6)])
@example(changes=[(("timing", "knot_dt_s"), 10.0)])
@example(changes=[(("friction", "mu"), 1e9)])
@example(changes=[])
def test_a_problem_file_ends_in_a_rechecked_plan_or_an_error(
    tmp_path_factory: pytest.TempPathFactory, changes: list[tuple[tuple[str, str], object]]
) -> None:
    tables = {k: dict(v) if isinstance(v, dict) else v for k, v in BASE.items()}
    for (table, key), value in changes:
        tables.setdefault(table, {})[key] = value  # type: ignore[index]
    path = tmp_path_factory.mktemp("fuzz") / "problem.toml"
    path.write_text(_toml(tables))
    tomllib.loads(path.read_text())  # the generator writes valid TOML
    outcome = _plan_file(path)
    if not changes:
        assert outcome == "plan"


@settings(max_examples=8, deadline=None, suppress_health_check=FIXTURE_OK)
@given(
    mu=st.floats(0.2, 1.2),
    distance_m=st.floats(0.0, 0.12),
    count=st.integers(1, 3),
    single_support_s=st.floats(0.6, 0.9),
    slope_deg=st.floats(0.0, 8.0),
    direction_deg=st.sampled_from([0.0, 90.0, 180.0]),
)
def test_a_valid_problem_file_is_planned_within_its_bound(
    tmp_path_factory: pytest.TempPathFactory,
    mu: float,
    distance_m: float,
    count: int,
    single_support_s: float,
    slope_deg: float,
    direction_deg: float,
) -> None:
    tables = {k: dict(v) if isinstance(v, dict) else v for k, v in BASE.items()}
    tables["friction"] = {"mu": mu}
    tables["goal"] = {"distance_m": distance_m}
    tables["steps"] = {"count": count}
    tables["timing"] = {"single_support_s": single_support_s}
    tables["terrain"] = {"kind": "plane", "slope_deg": slope_deg, "direction_deg": direction_deg}
    path = tmp_path_factory.mktemp("valid") / "problem.toml"
    path.write_text(_toml(tables))
    load_problem(path)  # valid by construction: any refusal is a bug
    _plan_file(path)  # a re-checked plan, or an infeasible/failed solve reported as such


# --- joint files ---------------------------------------------------------------------------


def _standing_csv(rate_hz: float = 100.0, duration_s: float = 1.0) -> list[list[str]]:
    """NAO standing still with its whole-body COM 26 cm above the middle of its feet (the
    analytic stance posture), both feet on the ground: a trajectory the verification must
    accept (each leg carries half the weight along its axis; every other joint at 0 rad)."""
    from slipplan.robots.nao.posture import stance_posture

    posture = stance_posture((0.0, 0.05, 0.0), (0.0, -0.05, 0.0), (0.0, 0.0, 0.26))
    angles = {name: posture.joints_rad.get(name, 0.0) for name in NAOQI_JOINT_NAMES}
    n = round(duration_s * rate_hz) + 1
    header = ["time_s", *NAOQI_JOINT_NAMES, "contact_left", "contact_right"]
    rows = [header]
    for k in range(n):
        rows.append([f"{k / rate_hz:.6f}", *(repr(angles[j]) for j in NAOQI_JOINT_NAMES), "1", "1"])
    return rows


def _write_csv(path: Path, rows: list[list[str]]) -> None:
    path.write_text("\n".join(",".join(r) for r in rows) + "\n")


MUTATIONS = st.sampled_from(
    ["none", "milliseconds", "drop_leg", "drop_arm", "far_joint", "near_joint", "nan", "word"]
)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    mutation=MUTATIONS,
    joint=st.sampled_from(NAOQI_JOINT_NAMES),
    value=st.floats(-200.0, 200.0, allow_nan=False),
    mu=st.sampled_from(["0.5", "0.05", "1.0"]),
)
def test_a_joint_file_is_judged_or_refused_in_one_line(
    tmp_path_factory: pytest.TempPathFactory,
    capsys: pytest.CaptureFixture[str],
    mutation: str,
    joint: str,
    value: float,
    mu: str,
) -> None:
    rows = _standing_csv()
    col = rows[0].index(joint)
    if mutation == "milliseconds":
        for row in rows[1:]:
            row[0] = f"{float(row[0]) * 1000.0:.3f}"
    elif mutation in ("drop_leg", "drop_arm"):
        drop = "LKneePitch" if mutation == "drop_leg" else "LElbowRoll"
        k = rows[0].index(drop)
        rows = [r[:k] + r[k + 1 :] for r in rows]
    elif mutation == "far_joint":  # 10 rad or more from any limit of any NAO joint
        for row in rows[1:]:
            row[col] = repr(math.copysign(10.0 + abs(value), value))
    elif mutation == "near_joint":  # up to 0.2 rad: within or just past a limit
        for row in rows[1:]:
            row[col] = repr(float(row[col]) + value / 1000.0)
    elif mutation == "nan":
        rows[5][col] = "nan"
    elif mutation == "word":
        rows[5][col] = "wood"
    path = tmp_path_factory.mktemp("joints") / "joints.csv"
    _write_csv(path, rows)
    capsys.readouterr()
    code = main(["verify", str(path), "--mu", mu, "--model", "leg_axis"])
    err = capsys.readouterr().err
    assert code in (0, 1, 2)
    assert "Traceback" not in err
    if code == 2:
        assert len([line for line in err.splitlines() if "error" in line]) == 1, err
    if mutation in ("milliseconds", "drop_leg", "far_joint", "nan", "word"):
        assert code == 2, err  # cannot be judged: refused
    if mutation == "none":
        # each leg leans atan(0.05 / 0.26) from the vertical (feet 10 cm apart, COM 26 cm
        # above their middle): it sticks exactly when mu exceeds 0.05 / 0.26 = 0.192
        assert code == (0 if float(mu) > 0.05 / 0.26 else 1), err


# --- issue 11's cases, one by one --------------------------------------------------------


def test_the_default_solve_time_limit_is_stated_and_finite() -> None:
    problem = load_problem(Path(__file__).resolve().parents[1] / "problems" / "flat_wood.toml")
    assert problem.solver.max_time_s == DEFAULT_SOLVE_TIME_S
    assert math.isfinite(DEFAULT_SOLVE_TIME_S) and DEFAULT_SOLVE_TIME_S > 0
