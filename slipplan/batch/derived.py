"""The problem a batch or atlas job plans, written as a problem file of its own.

A sweep or atlas job plans its base problem file with other values (mu, slope, steps, goal,
step limit, phase durations), so the base file does not describe its plan. The job's folder
gets :data:`DERIVED_FILE`, a problem file that does, and the job plans the problem read back
from it, so ``plan.json``'s ``problem_file`` names a file that gives the plan's own terrain,
friction and footholds (by a relative name: the folder can be moved, and ``Plan.from_json``
also finds the file beside plan.json in a renamed one): ``slipplan simulate JOBDIR`` replays a
sloped job on its slope and ``slipplan plan JOBDIR/problem.toml`` plans it again.

:func:`derived_problem` writes the text from the base file's tables with the tables the values
change rewritten from the derived :class:`~slipplan.problem.Problem` (``[terrain]``,
``[friction]``'s mu, ``[goal]``, ``[steps]``, ``[timing]``, ``[limits]``, ``[model]``,
``[solver]``), reads it back with :func:`~slipplan.problem.load_problem` and checks that it
gives the same problem (terrain heights and normals within :data:`MATCH_TOL`, every other
part equal); a value that no problem file can hold is refused before the job runs.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tempfile
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from slipplan._io import relative_name
from slipplan.errors import ParameterError
from slipplan.planner.problem_file import BESIDE_PLAN

if TYPE_CHECKING:
    from slipplan.problem import Problem

__all__ = ["DERIVED_FILE", "MATCH_TOL", "derived_problem", "problem_toml"]

#: The derived problem file's name in a job folder (the one ``Plan.from_json`` looks for
#: beside plan.json when the file plan.json names is gone).
DERIVED_FILE = BESIDE_PLAN
#: How close the read-back terrain's heights (m) and normals (unit vector components) must be
#: (degrees in the file: a plane's angles round-trip within a few 1e-16).
MATCH_TOL = 1e-9
#: The Problem's parts compared for equality after reading the file back.
_COMPARED = ("friction", "start", "goal", "steps", "timing", "model", "solver", "robot", "limits")
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
#: Half-width of the square (m, about the origin, within the terrain's bounds) on which the
#: read-back terrain is compared: far beyond any walk a problem file allows.
_SAMPLE_HALF_WIDTH_M = 5.0


def derived_problem(
    problem: Problem, base_path: str | Path, final_path: str | Path
) -> tuple[Problem, str]:
    """The problem file of a job and the problem read back from it.

    Args:
        problem: The job's problem (its base file with the job's values applied).
        base_path: The base problem file (its other tables are copied; a height map's grid
            file is named relative to ``final_path``'s folder, so a tree holding both can be
            moved: :func:`problem_toml`).
        final_path: Where the job's folder will hold the file: the returned problem's
            ``source``, which ``plan.json`` records as its ``problem_file``.

    Returns:
        ``(problem, text)``: the problem read back from ``text`` (with ``source`` =
        ``final_path``, resolved) and the TOML text to write there.

    Raises:
        ProblemFileError: The base file is unreadable.
        ParameterError: The text does not load back (a value outside what a problem file
            accepts, e.g. a slope over 60 degrees) or loads back as another problem (naming
            the part that differs).
    """
    from slipplan.errors import ProblemFileError
    from slipplan.problem import load_problem

    final = Path(final_path).resolve()
    text = problem_toml(problem, base_path, final.parent)
    with tempfile.TemporaryDirectory(prefix="slipplan-derived-") as tmp:
        path = Path(tmp) / DERIVED_FILE
        # read back from a temporary folder: the text with the grid file named absolutely,
        # the one place where it differs from the text written (whose relative name gives
        # the same file from final_path's folder: _grid_name)
        path.write_text(problem_toml(problem, base_path), encoding="utf-8")
        try:
            loaded = load_problem(path)
        except ProblemFileError as exc:  # named by the job, not by the temporary file
            raise ParameterError(
                f"{problem.name}: {exc.key}",
                dict(problem.terrain_spec.parameters) if "terrain" in exc.key else None,
                f"values a problem file accepts ({exc.detail})",
            ) from exc
    for part in _COMPARED:
        if getattr(loaded, part) != getattr(problem, part):
            raise ParameterError(
                f"{problem.name}: {part}",
                getattr(problem, part),
                "a value a problem file can hold (the job's problem file reads back as "
                f"{getattr(loaded, part)!r})",
            )
    if loaded.com_height_m != problem.com_height_m or not _same_terrain(loaded, problem):
        raise ParameterError(
            f"{problem.name}: terrain", problem.terrain_spec, "a terrain a problem file can hold"
        )
    return dataclasses.replace(loaded, source=final), text


def problem_toml(problem: Problem, base_path: str | Path, folder: str | Path | None = None) -> str:
    """The TOML text of ``problem``: the base file's tables, with those a job's values can
    change written from ``problem`` (see the module).

    Args:
        problem: The job's problem.
        base_path: Its base problem file.
        folder: The folder the text will be written into: a height map's grid file is named
            relative to it (``/``-separated, as ``plan.json``'s ``problem_file``), absolute
            where no relative name exists (another drive) or without a folder.

    Raises:
        ProblemFileError: The base file cannot be read or is not TOML.
    """
    from slipplan.errors import ProblemFileError

    base = Path(base_path)
    try:
        data: dict[str, Any] = tomllib.loads(base.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ProblemFileError(str(base), "", f"cannot read the file: {exc.strerror}") from exc
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ProblemFileError(str(base), "", f"not valid TOML: {exc}") from exc
    data["name"] = problem.name
    terrain: dict[str, Any] = {"kind": problem.terrain_spec.kind}
    for key, value in problem.terrain_spec.parameters:
        if key == "file":  # a height map's grid, relative to the base file
            value = _grid_name((base.parent / value).resolve(), folder)
        terrain[key] = value
    data["terrain"] = terrain
    friction = dict(data.get("friction") or {})
    friction["mu"] = problem.friction.default_mu  # the patches stay the base file's
    data["friction"] = friction
    data["goal"] = {
        "position_m": list(problem.goal.position_m),
        "tolerance_m": problem.goal.tolerance_m,
    }
    steps = problem.steps
    data["steps"] = {
        **({"count": steps.count} if steps.count is not None else {"max": steps.max_count}),
        "first": steps.first_side,
    }
    data["timing"] = dataclasses.asdict(problem.timing)
    data["limits"] = dataclasses.asdict(problem.limits)
    model = problem.model
    data["model"] = {
        "friction": model.kind,
        "safety_factor": model.safety_factor,
        "cop_margin_m": model.cop_margin_m,
    }
    solver = {k: v for k, v in dataclasses.asdict(problem.solver).items() if v is not None}
    solver["weights"] = {k: v for k, v in solver["weights"].items() if v is not None}
    if problem.solver.max_time_s is None:
        solver["max_time_s"] = "none"
    data["solver"] = solver
    header = (
        f"# The problem a slipplan batch or atlas job planned: {base.name} with the job's\n"
        "# values applied (written by slipplan; plan.json's problem_file names this file).\n"
    )
    return header + dumps(data)


def _grid_name(grid: Path, folder: str | Path | None) -> str:
    """A grid file's name in a problem file written into ``folder`` (see :func:`problem_toml`)."""
    return str(grid) if folder is None else relative_name(grid, folder)


def dumps(data: Mapping[str, Any]) -> str:
    """TOML text of a mapping of strings, booleans, finite numbers, lists of them, tables and
    arrays of tables (what a problem file holds; :mod:`tomllib` reads it back equal).

    Raises:
        ParameterError: A value TOML cannot hold (None, NaN, infinity, another type).
    """
    lines: list[str] = []
    _table(lines, (), data)
    return "\n".join(lines).lstrip("\n") + "\n"


def _table(lines: list[str], where: tuple[str, ...], data: Mapping[str, Any]) -> None:
    nested: list[tuple[str, Any]] = []
    for key, value in data.items():
        tables = isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value)
        if isinstance(value, Mapping) or tables:
            nested.append((key, value))
        else:
            lines.append(f"{_key(key)} = {_value(value, (*where, key))}")
    for key, value in nested:
        path = ".".join(_key(k) for k in (*where, key))
        if isinstance(value, Mapping):
            lines.extend(["", f"[{path}]"])
            _table(lines, (*where, key), value)
        else:
            for item in value:
                lines.extend(["", f"[[{path}]]"])
                _table(lines, (*where, key), item)


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key)


def _value(value: Any, where: tuple[str, ...]) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating) and math.isfinite(value):
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string: JSON's escapes are TOML's
    if isinstance(value, list | tuple | np.ndarray):
        return "[" + ", ".join(_value(v, where) for v in value) + "]"
    raise ParameterError(".".join(where), value, "a string, boolean, finite number or a list")


def _same_terrain(a: Problem, b: Problem) -> bool:
    """Whether two problems' terrains give the same heights and normals (within
    :data:`MATCH_TOL`) on a grid over the first one's bounds."""
    x_min, x_max, y_min, y_max = a.terrain.bounds()
    w = _SAMPLE_HALF_WIDTH_M
    xs = np.linspace(max(x_min, -w), min(x_max, w), 41)
    ys = np.linspace(max(y_min, -w), min(y_max, w), 21)
    x, y = (g.ravel() for g in np.meshgrid(xs, ys))
    return bool(
        np.allclose(a.terrain.height(x, y), b.terrain.height(x, y), rtol=0.0, atol=MATCH_TOL)
        and np.allclose(
            np.asarray(a.terrain.normal(x, y)),
            np.asarray(b.terrain.normal(x, y)),
            rtol=0.0,
            atol=MATCH_TOL,
        )
    )
