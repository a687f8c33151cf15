"""Batch jobs: a problem file with optional overrides, and sweep files that expand to jobs."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from slipplan.errors import ParameterError, ProblemFileError

if TYPE_CHECKING:
    from slipplan.problem import Problem

_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]{0,99}$")
#: Names of the files a batch writes beside the job folders.
RESERVED_NAMES = frozenset({"summary.csv", "summary.md", "batch.json"})


@dataclasses.dataclass(frozen=True)
class Job:
    """One batch job: a problem file, optionally modified by overrides.

    Attributes:
        name: Folder name of the job (letters, digits and ``._+-``; unique within a batch).
        problem_path: The problem TOML file (the base problem of a sweep job).
        overrides: Sorted ``(key, value)`` pairs applied to the loaded problem: ``mu`` (friction
            coefficient of the surface), ``slope_deg`` (terrain slope, degrees), ``steps``.
            A mapping is accepted and normalised.
    """

    name: str
    problem_path: Path
    overrides: tuple[tuple[str, float | int], ...] = ()

    def __post_init__(self) -> None:
        if (
            not isinstance(self.name, str)
            or not _NAME_RE.match(self.name)
            or (self.name in RESERVED_NAMES)
        ):
            raise ParameterError(
                "name",
                self.name,
                "1-100 characters of A-Z a-z 0-9 . _ + -, not starting "
                f"with . _ + - and not one of {sorted(RESERVED_NAMES)}",
            )
        object.__setattr__(self, "problem_path", Path(self.problem_path))
        items = self.overrides.items() if isinstance(self.overrides, Mapping) else self.overrides
        object.__setattr__(self, "overrides", tuple(sorted((str(k), v) for k, v in items)))

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> Job:
        """A job for one problem file, named after the file's stem (unsafe characters -> ``_``)."""
        stem = re.sub(r"[^A-Za-z0-9._+-]", "_", Path(path).stem).lstrip("._+-") or "problem"
        return cls(stem[:100], Path(path))

    def load(self) -> Problem:
        """The problem of this job: the loaded file with the overrides applied.

        Raises:
            ProblemFileError: The file is unreadable or invalid.
            ParameterError: An override does not fit the problem (e.g. a slope on stairs).
        """
        from slipplan.problem import load_problem

        return apply_overrides(load_problem(self.problem_path), dict(self.overrides))

    def fingerprint(self) -> str:
        """SHA-256 of the problem file's bytes, the bytes of the data files it refers to (a
        height map's grid) and the overrides (identifies the job's input)."""
        digest = hashlib.sha256()
        try:
            raw = self.problem_path.read_bytes()
        except OSError as exc:
            digest.update(f"unreadable: {exc.strerror}".encode())
            raw = b""
        digest.update(raw)
        for data_file in _data_files(raw, self.problem_path.parent):
            digest.update(f"\0{data_file.name}\0".encode())
            try:
                digest.update(data_file.read_bytes())
            except OSError as exc:
                digest.update(f"unreadable: {exc.strerror}".encode())
        digest.update(json.dumps(self.overrides).encode())
        return digest.hexdigest()


def _data_files(raw: bytes, folder: Path) -> list[Path]:
    """Data files a problem file's text refers to (``terrain.file``), relative to ``folder``;
    none when the text does not parse (loading the problem reports that)."""
    try:
        terrain = tomllib.loads(raw.decode("utf-8")).get("terrain", {})
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        return []
    name = terrain.get("file") if isinstance(terrain, dict) else None
    return [folder / name] if isinstance(name, str) and name else []


#: Keys a sweep file may list values for, in the order they vary (outermost first).
SWEEP_KEYS = ("mu", "slope_deg", "steps")


def expand_sweep(path: str | os.PathLike[str]) -> list[Job]:
    """The jobs of a sweep file: the cartesian product of its value lists over a base problem.

    The file (TOML) holds ``base``, the problem file the sweep modifies (relative to the sweep
    file), and at least one non-empty list of distinct values among ``mu`` (friction coefficient,
    > 0), ``slope_deg`` (terrain slope in degrees, in (-90, 90); positive walks uphill along the
    base's walking direction) and ``steps`` (number of steps, integer >= 1). Jobs come in
    product order (``mu`` outermost, then ``slope_deg``, then ``steps``; each list in file
    order) and are named from their values, e.g. ``mu0.50_slope+10_steps8`` (only the swept
    keys appear in the name)::

        base = "../flat_wood.toml"
        mu = [0.5, 0.9]
        slope_deg = [0.0, 10.0]
        steps = [4]

    Raises:
        ProblemFileError: Unreadable file, bad TOML, an unknown key, a missing base, or a bad
            value (naming the file and the key).
    """
    import itertools
    import tomllib

    sweep_path = Path(path)
    try:
        with sweep_path.open("rb") as handle:
            data = tomllib.load(handle)
    except OSError as exc:
        detail = f"cannot read the sweep file: {exc.strerror}"
        raise ProblemFileError(str(sweep_path), "", detail) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(str(sweep_path), "", f"invalid TOML: {exc}") from exc
    for key in data:
        if key != "base" and key not in SWEEP_KEYS:
            valid = ", ".join(("base", *SWEEP_KEYS))
            raise ProblemFileError(str(sweep_path), key, f"unknown key (valid keys: {valid})")
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise ProblemFileError(str(sweep_path), "base", "required: the base problem file (text)")
    base_path = sweep_path.parent / base
    if not base_path.is_file():
        raise ProblemFileError(str(sweep_path), "base", f"no such problem file: {base_path}")
    lists = [(key, _sweep_values(sweep_path, key, data[key])) for key in SWEEP_KEYS if key in data]
    if not lists:
        raise ProblemFileError(
            str(sweep_path), "", f"a sweep needs at least one of {', '.join(SWEEP_KEYS)}"
        )
    jobs = []
    for combo in itertools.product(*(values for _, values in lists)):
        overrides = dict(zip((key for key, _ in lists), combo, strict=True))
        jobs.append(Job(_sweep_name(overrides), base_path, tuple(overrides.items())))
    return jobs


def _sweep_values(path: Path, key: str, values: Any) -> list[float | int]:
    if not isinstance(values, list) or not values:
        raise ProblemFileError(str(path), key, f"expected a non-empty list, got {values!r}")
    out: list[float | int] = []
    for i, value in enumerate(values):
        where = f"{key}[{i}]"
        if key == "steps":
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ProblemFileError(str(path), where, f"{value!r}: expected an integer >= 1")
            out.append(value)
            continue
        if isinstance(value, bool) or not isinstance(value, int | float) or value != value:
            raise ProblemFileError(str(path), where, f"{value!r}: expected a number")
        value = float(value) + 0.0  # -0.0 -> 0.0: one name per value
        if key == "mu" and not 0.0 < value < float("inf"):
            raise ProblemFileError(str(path), where, f"{value!r}: expected a finite mu > 0")
        if key == "slope_deg" and not -90.0 < value < 90.0:
            raise ProblemFileError(str(path), where, f"{value!r}: expected degrees in (-90, 90)")
        out.append(value)
    names = [_sweep_name({key: v}) for v in out]
    if len(set(names)) != len(names):
        dup = next(v for v, n in zip(out, names, strict=True) if names.count(n) > 1)
        raise ProblemFileError(str(path), key, f"value {dup!r} is listed twice")
    return out


def shortest_decimal(value: float, decimals: int) -> str:
    """Shortest decimal text with at least ``decimals`` decimals that reads back as ``value``
    (the job names of batch sweeps and atlas cells)."""
    for digits in range(decimals, 10):
        text = f"{value:.{digits}f}"
        if float(text) == value:
            return text
    return repr(value)


def _sweep_name(overrides: Mapping[str, float | int]) -> str:
    parts = []
    if "mu" in overrides:
        parts.append(f"mu{shortest_decimal(float(overrides['mu']), 2)}")
    if "slope_deg" in overrides:
        slope = float(overrides["slope_deg"])
        parts.append(f"slope{'-' if slope < 0 else '+'}{shortest_decimal(abs(slope), 0)}")
    if "steps" in overrides:
        parts.append(f"steps{int(overrides['steps'])}")
    return "_".join(parts)


def apply_overrides(problem: Problem, overrides: Mapping[str, float | int]) -> Problem:
    """A copy of a :class:`~slipplan.problem.Problem` with sweep overrides applied.

    Built with :func:`dataclasses.replace`; the base problem is unchanged.

    * ``mu``: the default coefficient of friction of the surface (friction patches are kept).
    * ``slope_deg``: the terrain becomes an inclined plane rising by ``slope_deg`` degrees along
      the walking direction (start midpoint -> goal; negative: downhill), passing through the
      base terrain's height at the start midpoint so the start stance stays on the ground. Only
      a flat or planar base terrain can be replaced (a slope on stairs or a height map has no
      single meaning).
    * ``steps``: the exact number of steps (replaces a count or a maximum).

    Raises:
        ParameterError: An unknown key, a bad value, or a slope on a non-planar base terrain.
    """
    from slipplan.problem import TerrainSpec
    from slipplan.terrain import Flat, Plane, Terrain

    unknown = sorted(set(overrides) - set(SWEEP_KEYS))
    if unknown:
        raise ParameterError("overrides", unknown, f"keys among {', '.join(SWEEP_KEYS)}")
    changes: dict[str, Any] = {}
    if "mu" in overrides:
        changes["friction"] = dataclasses.replace(problem.friction, default_mu=overrides["mu"])
    if "steps" in overrides:
        count = overrides["steps"]
        if isinstance(count, bool) or not isinstance(count, int):
            raise ParameterError("overrides.steps", count, "an integer step count >= 1")
        changes["steps"] = dataclasses.replace(problem.steps, count=count, max_count=None)
    if "slope_deg" in overrides:
        slope_deg = float(overrides["slope_deg"])
        if not -90.0 < slope_deg < 90.0:
            raise ParameterError("slope_deg", slope_deg, "degrees in (-90, 90)")
        if not isinstance(problem.terrain, Flat | Plane):
            raise ParameterError(
                "slope_deg",
                slope_deg,
                "a base problem on flat or planar terrain",
                hint=f"the base terrain is {type(problem.terrain).__name__}",
            )
        mid_x, mid_y = problem.start.midpoint_m
        direction = goal_heading_rad(problem)
        if slope_deg < 0:
            direction += math.pi
        z_mid = float(problem.terrain.height(mid_x, mid_y))
        slope = math.radians(abs(slope_deg))
        grade = math.tan(slope)
        z0 = z_mid - grade * (mid_x * math.cos(direction) + mid_y * math.sin(direction))
        terrain: Terrain = Flat(z_mid)
        params: tuple[tuple[str, float], ...] = (("z_m", z_mid),)
        if slope != 0.0:
            terrain = Plane(slope, direction, z0)
            # as a problem file writes it: degrees for the angles (see TerrainSpec)
            params = (
                ("slope_deg", abs(slope_deg)),
                ("direction_deg", math.degrees(direction)),
                ("z0_m", z0),
            )
        changes["terrain"] = terrain
        changes["terrain_spec"] = TerrainSpec("flat" if slope == 0.0 else "plane", params)
    text = ", ".join(f"{k}={v:g}" for k, v in sorted(overrides.items()))
    if text:
        changes["name"] = f"{problem.name} ({text})"
    return dataclasses.replace(problem, **changes)


def goal_heading_rad(problem: Problem) -> float:
    """Heading (rad, from +x) from the start feet's midpoint to the goal; 0 when they meet."""
    mid_x, mid_y = problem.start.midpoint_m
    goal_x, goal_y = problem.goal.position_m
    if (goal_x, goal_y) == (mid_x, mid_y):
        return 0.0
    return math.atan2(goal_y - mid_y, goal_x - mid_x)
