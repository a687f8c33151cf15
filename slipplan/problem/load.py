"""Read a TOML problem file into a :class:`~slipplan.problem.Problem` (internal; the public
entry point is :func:`slipplan.problem.load_problem`).

Each table's keys are checked against its schema (unknown keys are refused), every value is
checked for type and range, and every error is a :class:`~slipplan.errors.ProblemFileError`
naming the file, the dotted key, the value and the valid range. Angles are in degrees in the
file (``slope_deg``, ``direction_deg``), like the paper; everything else is SI.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from pathlib import Path
from typing import Any

from slipplan.errors import DataFileError, ParameterError
from slipplan.model.robot import RobotParams
from slipplan.problem.solver_options import SOLVERS, SolverOptions, Weights
from slipplan.problem.spec import (
    FRICTION_MODELS,
    SIDES,
    FrictionModel,
    Goal,
    Problem,
    Stance,
    Steps,
    TerrainSpec,
    Timing,
)
from slipplan.problem.step_limits import StepLimits
from slipplan.problem.toml_reader import Reader
from slipplan.terrain import Flat, FrictionMap, FrictionPatch, HeightMap, Plane, Terrain
from slipplan.terrain import Steps as StepsTerrain


def _fields(cls: type) -> set[str]:
    """The keys of a TOML table that holds the fields of dataclass ``cls`` one to one."""
    return {f.name for f in dataclasses.fields(cls)}


#: Top-level tables and keys: the Problem's fields a file can set, and its description.
TOP_KEYS = (_fields(Problem) - {"com_height_m", "terrain_spec", "source"}) | {"description"}
TERRAIN_KEYS = {
    "flat": {"kind", "z_m"},
    "plane": {"kind", "slope_deg", "direction_deg", "z0_m"},
    "steps": {"kind", "edges_x_m", "heights_m", "edge_margin_m"},
    "heightmap": {"kind", "file", "resolution_m", "origin_m"},
}
ROBOT_KEYS = {
    "model",
    "mass_kg",
    "leg_min_m",
    "leg_max_m",
    "hip_offset_m",
    "ankle_height_m",
    "com_height_m",
}
LIMIT_KEYS = _fields(StepLimits)
TIMING_KEYS = _fields(Timing)
WEIGHT_KEYS = _fields(Weights)
SOLVER_KEYS = _fields(SolverOptions)


def load_problem(path: str | Path) -> Problem:
    """Read and validate a TOML problem file (see README, "Planning: problem files").

    Relative data paths inside (height maps) are resolved against the file's folder.

    Raises:
        ParameterError: ``path`` is not a path (str or os.PathLike).
        ProblemFileError: Unreadable file, bad TOML, unknown key, or a value out of range; the
            message names the file, the key, the value and the valid range.
    """
    if not isinstance(path, str | os.PathLike) or str(path) == "":
        raise ParameterError("path", path, "a problem file path (str or os.PathLike)")
    return load_problem_file(Path(path))


def load_problem_file(path: Path) -> Problem:
    """Read and validate ``path`` (see :func:`slipplan.problem.load_problem`)."""
    r = Reader(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise r.error("", f"cannot read the file: {exc.strerror or exc}") from exc
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise r.error("", f"not valid TOML: {exc}") from exc
    data = r.table(data, "", TOP_KEYS)
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise r.error("name", f"value {name!r} is invalid: expected a non-empty string")

    robot, com_height = _robot(r, r.table(data.get("robot", {}), "robot", ROBOT_KEYS))
    lim = r.table(data.get("limits", {}), "limits", LIMIT_KEYS)
    base_limits = StepLimits.for_robot(robot.name)
    # The heel may overhang a tread edge by at most the robot's heel (behind the sole point).
    high = {"heel_overhang_m": robot.foot_extent_m[0]}
    limits = r.wrap(
        "limits",
        lambda: StepLimits(
            **{
                k: r.num(lim, k, "limits", getattr(base_limits, k), low=0.0, high=high.get(k))
                for k in LIMIT_KEYS
            }
        ),
    )
    terrain, spec = _terrain(r, data.get("terrain", {"kind": "flat"}))
    friction = _friction(r, data.get("friction"))
    start = _start(r, data.get("start", {}), terrain)
    goal = _goal(r, data.get("goal"), start, terrain)
    steps = _steps(r, data.get("steps"))
    tim = r.table(data.get("timing", {}), "timing", TIMING_KEYS)
    timing = r.wrap(
        "",
        lambda: Timing(
            **{
                k: r.num(tim, k, "timing", getattr(Timing(), k), low=0.0, low_open=True)
                for k in TIMING_KEYS - {"free"}
            },
            free=r.flag(tim, "free", "timing", False),
        ),
    )
    mod = r.table(data.get("model", {}), "model", {"friction", "safety_factor", "cop_margin_m"})
    kind = (
        r.choice(mod, "friction", "model", FRICTION_MODELS[0], FRICTION_MODELS)
        if "friction" in mod
        else None
    )
    model = r.wrap(
        "model",
        lambda: FrictionModel(
            kind,
            r.num(mod, "safety_factor", "model", FrictionModel().safety_factor),
            r.num(mod, "cop_margin_m", "model", FrictionModel().cop_margin_m),
        ).for_robot(robot),
    )
    solver = _solver(r, data.get("solver", {}))
    return Problem(
        terrain=terrain,
        friction=friction,
        start=start,
        goal=goal,
        steps=steps,
        timing=timing,
        model=model,
        solver=solver,
        robot=robot,
        limits=limits,
        com_height_m=com_height,
        name=name,
        terrain_spec=spec,
        source=path.resolve(),
    )


def _robot(r: Reader, tbl: dict) -> tuple[RobotParams, float | None]:
    from slipplan.problem.spec import default_robot

    kind = r.choice(tbl, "model", "robot", "nao", ("nao", "paper"))
    base = default_robot() if kind == "nao" else RobotParams.paper()
    changes = {
        k: r.num(tbl, k, "robot", getattr(base, k), low=0.0, low_open=True)
        for k in ("mass_kg", "leg_min_m", "leg_max_m")
    }
    offset = r.vector(tbl, "hip_offset_m", "robot", 3, base.hip_offset_m)
    ankle = r.num(tbl, "ankle_height_m", "robot", base.ankle_height_m, low=0.0)
    robot = r.wrap(
        "robot",
        lambda: RobotParams(
            **changes,
            hip_offset_m=offset,
            ankle_height_m=ankle,
            leg_roll_max_rad=base.leg_roll_max_rad,
            com_speed_max_mps=base.com_speed_max_mps,
            foot_extent_m=base.foot_extent_m,
            foot_lateral_m=base.foot_lateral_m,
            name=kind,
        ),
    )
    height = r.number(tbl, "com_height_m", "robot", None, low=0.0, low_open=True)
    return robot, height


def _terrain(r: Reader, tbl: Any) -> tuple[Terrain, TerrainSpec]:
    if not isinstance(tbl, dict):
        raise r.error("terrain", f"value {tbl!r} is invalid: expected a table")
    kind = r.choice(tbl, "kind", "terrain", "flat", tuple(TERRAIN_KEYS))
    tbl = r.table(tbl, "terrain", TERRAIN_KEYS[kind])
    t = "terrain"
    if kind == "flat":
        params: dict[str, Any] = {"z_m": r.number(tbl, "z_m", t, 0.0)}
        terrain: Terrain = r.wrap(t, lambda: Flat(params["z_m"]))
    elif kind == "plane":
        params = {
            "slope_deg": r.number(tbl, "slope_deg", t, None, low=0.0, high=60.0),
            "direction_deg": r.number(tbl, "direction_deg", t, 0.0, low=-360.0, high=360.0),
            "z0_m": r.number(tbl, "z0_m", t, 0.0),
        }
        if params["slope_deg"] is None:
            raise r.error("terrain.slope_deg", "required for kind = 'plane' (degrees, in [0, 60))")
        terrain = r.wrap(
            t,
            lambda: Plane(
                math.radians(params["slope_deg"]),
                math.radians(params["direction_deg"]),
                params["z0_m"],
            ),
        )
    elif kind == "steps":
        params = {
            "edges_x_m": r.vector(tbl, "edges_x_m", t, None),
            "heights_m": r.vector(tbl, "heights_m", t, None),
            "edge_margin_m": r.number(tbl, "edge_margin_m", t, 0.01, low=0.0, low_open=True),
        }
        for key in ("edges_x_m", "heights_m"):
            if params[key] is None:
                raise r.error(f"terrain.{key}", "required for kind = 'steps' (list of numbers, m)")
        terrain = r.wrap(
            t,
            lambda: StepsTerrain(params["edges_x_m"], params["heights_m"], params["edge_margin_m"]),
        )
    else:
        file = tbl.get("file")
        if not isinstance(file, str) or not file:
            raise r.error(
                "terrain.file",
                f"value {file!r} is invalid: expected a file name "
                "(.csv or .npy, relative to the problem file)",
            )
        params = {
            "file": file,
            "resolution_m": r.number(tbl, "resolution_m", t, None, low=0.0, low_open=True),
            "origin_m": r.vector(tbl, "origin_m", t, 2, (0.0, 0.0)),
        }
        if params["resolution_m"] is None:
            raise r.error("terrain.resolution_m", "required for kind = 'heightmap' (m, > 0)")
        grid_path = (r.path.parent / file).resolve()
        try:
            terrain = r.wrap(
                t,
                lambda: HeightMap.from_file(grid_path, params["resolution_m"], params["origin_m"]),
            )
        except DataFileError as exc:
            raise r.error("terrain.file", f"{exc}") from exc
    return terrain, TerrainSpec(kind, tuple(params.items()))


def _friction(r: Reader, tbl: Any) -> FrictionMap:
    if tbl is None:
        raise r.error("friction.mu", "required: the default coefficient of friction (> 0)")
    tbl = r.table(tbl, "friction", {"mu", "patches"})
    mu = r.number(tbl, "mu", "friction", None, low=0.0, low_open=True)
    if mu is None:
        raise r.error("friction.mu", "required: the default coefficient of friction (> 0)")
    patches = []
    raw = tbl.get("patches", [])
    if not isinstance(raw, list):
        raise r.error("friction.patches", "expected an array of tables ([[friction.patches]])")
    for i, item in enumerate(raw):
        key = f"friction.patches[{i}]"
        item = r.table(item, key, {"name", "mu", "polygon_m", "box_m"})
        name = item.get("name", f"patch{i}")
        pmu = r.number(item, "mu", key, None, low=0.0, low_open=True)
        if pmu is None:
            raise r.error(f"{key}.mu", "required (> 0)")
        box = r.vector(item, "box_m", key, 4)
        polygon = item.get("polygon_m")
        if (box is None) == (polygon is None):
            raise r.error(
                key,
                "give exactly one of box_m = [x_min, x_max, y_min, y_max] (m) "
                "or polygon_m = [[x, y], ...] (m)",
            )
        if box is not None:
            patches.append(r.wrap(key, FrictionPatch.rectangle, name, pmu, *box))
        else:
            patches.append(r.wrap(key, FrictionPatch, name, pmu, polygon))
    return r.wrap("friction", lambda: FrictionMap(mu, tuple(patches)))


def _inside(r: Reader, terrain: Any, key: str, xy: tuple[float, ...]) -> None:
    x_min, x_max, y_min, y_max = terrain.bounds()
    if not (x_min <= xy[0] <= x_max and y_min <= xy[1] <= y_max):
        raise r.error(
            key,
            f"value {list(xy)!r} is off the terrain: expected x in "
            f"[{x_min:g}, {x_max:g}] m and y in [{y_min:g}, {y_max:g}] m",
        )


def _start(r: Reader, tbl: dict, terrain: Any) -> Stance:
    tbl = r.table(tbl, "start", {"left_m", "right_m", "com_m", "com_vel_mps"})
    default = Stance()
    left = r.vector(tbl, "left_m", "start", 2, default.left_m)
    right = r.vector(tbl, "right_m", "start", 2, default.right_m)
    com = r.vector(tbl, "com_m", "start", 3, None)
    vel = r.vector(tbl, "com_vel_mps", "start", 3, default.com_vel_mps)
    _inside(r, terrain, "start.left_m", left)
    _inside(r, terrain, "start.right_m", right)
    if left[1] <= right[1]:
        raise r.error(
            "start.left_m",
            f"value {list(left)!r} is invalid: expected the left foot "
            f"at a larger y than the right foot {list(right)!r}",
        )
    return r.wrap("", Stance, left, right, com, vel)


def _goal(r: Reader, tbl: Any, start: Stance, terrain: Any) -> Goal:
    if tbl is None:
        raise r.error("goal", "required: position_m = [x, y] or distance_m (m)")
    tbl = r.table(tbl, "goal", {"position_m", "distance_m", "tolerance_m"})
    position = r.vector(tbl, "position_m", "goal", 2)
    distance = r.number(tbl, "distance_m", "goal", None)
    if (position is None) == (distance is None):
        raise r.error(
            "goal",
            "give exactly one of position_m = [x, y] or distance_m (m, along +x "
            "from the start feet's midpoint)",
        )
    if distance is not None:
        mid_x, mid_y = start.midpoint_m
        position = (mid_x + distance, mid_y)
    key = "goal.position_m" if distance is None else "goal.distance_m"
    _inside(r, terrain, key, position)  # type: ignore[arg-type]
    tol = r.num(tbl, "tolerance_m", "goal", 0.01, low=0.0, low_open=True)
    return r.wrap("goal", lambda: Goal(position, tol))  # type: ignore[arg-type]


def _steps(r: Reader, tbl: Any) -> Steps:
    if tbl is None:
        raise r.error("steps", "required: count = N or max = N (integer in [1, 40])")
    tbl = r.table(tbl, "steps", {"count", "max", "first"})
    count = r.integer(tbl, "count", "steps", 1, 40)
    maximum = r.integer(tbl, "max", "steps", 1, 40)
    if (count is None) == (maximum is None):
        raise r.error(
            "steps.count", "give exactly one of count = N or max = N (integer in [1, 40])"
        )
    first = r.choice(tbl, "first", "steps", "left", SIDES)
    return Steps(count=count, max_count=maximum, first_side=first)


def _solver(r: Reader, tbl: Any) -> SolverOptions:
    tbl = r.table(tbl, "solver", SOLVER_KEYS)
    wt = r.table(tbl.get("weights", {}), "solver.weights", WEIGHT_KEYS)
    base = Weights()
    weights = r.wrap(
        "", lambda: Weights(**{k: r.num(wt, k, "solver.weights", getattr(base, k)) for k in wt})
    )
    default = SolverOptions()
    return r.wrap(
        "",
        lambda: SolverOptions(
            name=r.choice(tbl, "name", "solver", "ipopt", SOLVERS),
            max_iter=r.integer(tbl, "max_iter", "solver", 1, 100000) or default.max_iter,
            tol=r.num(tbl, "tol", "solver", default.tol),
            weights=weights,
            maximise_margin=r.flag(tbl, "maximise_margin", "solver", False),
            foothold_search_m=r.num(tbl, "foothold_search_m", "solver", default.foothold_search_m),
            max_time_s=_max_time(r, tbl, default.max_time_s),
            diagnose=r.flag(tbl, "diagnose", "solver", default.diagnose),
            diagnose_time_s=r.num(tbl, "diagnose_time_s", "solver", default.diagnose_time_s),
        ),
    )


def _max_time(r: Reader, tbl: Any, default: float | None) -> float | None:
    """``[solver] max_time_s``: seconds, or ``"none"`` to lift the limit."""
    if tbl.get("max_time_s") == "none":
        return None
    value = tbl.get("max_time_s")
    if isinstance(value, str):
        raise r.error(
            "solver.max_time_s", f'value {value!r} is invalid: expected seconds or "none"'
        )
    return r.number(tbl, "max_time_s", "solver", default)
