"""Atlas spec files: a grid of surface cells x gait candidates over one base problem.

An atlas spec (TOML) is written like a sweep file (:func:`slipplan.batch.expand_sweep`): a
``base`` problem and value lists, plus the ``criterion`` that picks each cell's best gait::

    base = "../flat_wood.toml"
    criterion = "longest_step"       # or "fastest", "largest_margin"
    mu = [0.3, 0.5, 0.9]             # surface
    slope_deg = [-10.0, 0.0, 10.0]   # surface (or stair_height_m, not both)
    steps = [4]                      # gait
    step_length_m = [0.06, 0.08]     # gait
    single_support_s = [0.7]         # gait
    diagnose = false                 # the default
    replay = false                   # the default: true confirms each cell's best by MuJoCo
    replay_time_s = 120.0            # wall-time limit of one replay (s)

Surface keys (:data:`SURFACE_KEYS`) make the cells, gait keys (:data:`GAIT_KEYS`) the
candidates tried in every cell; the jobs are their cartesian product, in key order (outermost
first) and file order within a list, named from the values, e.g.
``mu0.50_slope+10_steps4_len0.080``.

``diagnose`` (default false) decides whether an infeasible job runs the elastic diagnosis of
:mod:`slipplan.planner.diagnose` (up to ``[solver] diagnose_time_s`` each, whatever the base
problem's ``[solver] diagnose``): no atlas column depends on it (an infeasible job's reason
then names the block the solver's last iterate violated most, the diagnosis' blocks with
``diagnose = true``), so an atlas skips it unless its spec asks.

``replay`` (default false) confirms each cell's best verified gait by a MuJoCo replay and falls
back to the next best when it does not walk (:mod:`slipplan.atlas.confirm`; needs the ``sim``
extra); ``replay_time_s`` (default :data:`REPLAY_TIME_S`) bounds each replay's wall time.
Neither is part of a job's fingerprint: turning replays on replays the finished jobs.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from slipplan.batch import SWEEP_KEYS, Job, apply_overrides
from slipplan.batch.jobs import goal_heading_rad, shortest_decimal
from slipplan.errors import ParameterError, ProblemFileError
from slipplan.problem import Problem

#: How the best gait of a cell is chosen among its verified candidates (see ``table``).
CRITERIA = ("longest_step", "fastest", "largest_margin")
#: Keys that make the surface cells, outermost first.
SURFACE_KEYS = ("mu", "slope_deg", "stair_height_m")
#: Keys that make the gait candidates of each cell, outermost first.
GAIT_KEYS = ("steps", "step_length_m", "single_support_s", "double_support_s")
#: (short name in job names, decimals) per key.
_NAMES = {
    "mu": ("mu", 2),
    "slope_deg": ("slope", 0),
    "stair_height_m": ("stair", 3),
    "steps": ("steps", 0),
    "step_length_m": ("len", 3),
    "single_support_s": ("ss", 2),
    "double_support_s": ("ds", 2),
}
#: Valid ranges per numeric key: (low, high, text); the low bound is exclusive.
_RANGES = {
    "mu": (0.0, math.inf, "a finite mu > 0"),
    "slope_deg": (-90.0, 90.0, "degrees in (-90, 90)"),
    "stair_height_m": (-0.1, 0.1, "a riser height in m, |h| < 0.1 (negative: down)"),
    "step_length_m": (0.0, 0.3, "a step length in m, 0 < length <= 0.3"),
    "single_support_s": (0.0, 5.0, "seconds, 0 < duration <= 5"),
    "double_support_s": (0.0, 5.0, "seconds, 0 < duration <= 5"),
}
#: Default wall-time limit of one replay and its control run (s): a replay of an atlas job took
#: 3-13 s here, a 60 s trajectory (simulate's longest) about 60 s.
REPLAY_TIME_S = 120.0
#: Longest ``replay_time_s`` a spec may ask for (s).
REPLAY_TIME_MAX_S = 3600.0
#: Keys whose high bound is inclusive.
_INCLUSIVE_HIGH = frozenset({"step_length_m", "single_support_s", "double_support_s"})


@dataclasses.dataclass(frozen=True)
class AtlasJob(Job):
    """One atlas job: a batch :class:`~slipplan.batch.Job` whose overrides hold a surface cell
    and a gait candidate.

    Attributes:
        cell: The surface values ``(key, value)`` of this job's cell (a part of ``overrides``).
    """

    cell: tuple[tuple[str, float], ...] = ()
    diagnose: bool = False

    def load(self) -> Problem:
        """The problem: the base file with the surface and gait values applied, and
        ``[solver] diagnose`` set to :attr:`diagnose`.

        Raises:
            ProblemFileError: The base file is bad.
            ParameterError: A value does not fit the base problem (a slope on stairs...).
        """
        from slipplan.problem import load_problem

        return self.derive(load_problem(self.problem_path))

    def derive(self, base: Problem) -> Problem:
        """:meth:`load` from the base problem already loaded (the base is unchanged).

        Raises:
            ParameterError: A value does not fit the base problem.
        """
        problem = apply_atlas_overrides(base, dict(self.overrides))
        solver = dataclasses.replace(problem.solver, diagnose=self.diagnose)
        return dataclasses.replace(problem, solver=solver)


@dataclasses.dataclass(frozen=True)
class AtlasSpec:
    """A parsed atlas spec file.

    Attributes:
        path: The spec file.
        base: The base problem file (resolved against the spec file's folder).
        criterion: One of :data:`CRITERIA`.
        surface: ``(key, values)`` per surface key given, in :data:`SURFACE_KEYS` order.
        gait: ``(key, values)`` per gait key given, in :data:`GAIT_KEYS` order.
        diagnose: Whether infeasible jobs are diagnosed (the module docstring).
        replay: Whether each cell's best gait is confirmed by a MuJoCo replay.
        replay_time_s: Wall-time limit of one replay (s).
    """

    path: Path
    base: Path
    criterion: str
    surface: tuple[tuple[str, tuple[float, ...]], ...]
    gait: tuple[tuple[str, tuple[float | int, ...]], ...]
    diagnose: bool = False
    replay: bool = False
    replay_time_s: float = REPLAY_TIME_S

    def cells(self) -> list[dict[str, float]]:
        """The surface cells, in product order."""
        return _product(self.surface)

    def jobs(self) -> list[AtlasJob]:
        """Every (cell, gait candidate) job, cells outermost."""
        out = []
        for cell in self.cells():
            for gait in _product(self.gait):
                values = {**cell, **gait}
                out.append(
                    AtlasJob(
                        job_name(values),
                        self.base,
                        tuple(values.items()),
                        tuple(cell.items()),
                        self.diagnose,
                    )
                )
        return out


def _product(lists: tuple[tuple[str, tuple[Any, ...]], ...]) -> list[dict[str, Any]]:
    keys = [key for key, _ in lists]
    return [
        dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(v for _, v in lists))
    ]


def job_name(values: Mapping[str, float | int]) -> str:
    """Name of a job from its values, keys in :data:`SURFACE_KEYS` + :data:`GAIT_KEYS` order."""
    parts = []
    for key in (*SURFACE_KEYS, *GAIT_KEYS):
        if key not in values:
            continue
        short, decimals = _NAMES[key]
        value = values[key]
        if key == "steps":
            parts.append(f"{short}{int(value)}")
        elif key in ("slope_deg", "stair_height_m"):
            sign = "-" if value < 0 else "+"
            parts.append(f"{short}{sign}{shortest_decimal(abs(float(value)), decimals)}")
        else:
            parts.append(f"{short}{shortest_decimal(float(value), decimals)}")
    return "_".join(parts)


def load_atlas_spec(path: str | os.PathLike[str]) -> AtlasSpec:
    """Read and check an atlas spec file (see the module docstring).

    Raises:
        ProblemFileError: Unreadable file, bad TOML, an unknown key, a missing base, a bad
            criterion, a bad or repeated value, ``slope_deg`` together with
            ``stair_height_m``, or no ``mu`` list (naming the file and the key).
    """
    spec_path = Path(path)
    where = str(spec_path)
    try:
        with spec_path.open("rb") as handle:
            data = tomllib.load(handle)
    except OSError as exc:
        raise ProblemFileError(where, "", f"cannot read the atlas spec: {exc.strerror}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(where, "", f"invalid TOML: {exc}") from exc
    known = ("base", "criterion", "diagnose", "replay", "replay_time_s", *SURFACE_KEYS, *GAIT_KEYS)
    for key in data:
        if key not in known:
            raise ProblemFileError(where, key, f"unknown key (valid keys: {', '.join(known)})")
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise ProblemFileError(where, "base", "required: the base problem file (text)")
    base_path = spec_path.parent / base
    if not base_path.is_file():
        raise ProblemFileError(where, "base", f"no such problem file: {base_path}")
    criterion = data.get("criterion", "longest_step")
    if criterion not in CRITERIA:
        raise ProblemFileError(where, "criterion", f"{criterion!r}: expected one of {CRITERIA}")
    diagnose = data.get("diagnose", False)
    if not isinstance(diagnose, bool):
        raise ProblemFileError(where, "diagnose", f"{diagnose!r}: expected true or false")
    replay = data.get("replay", False)
    if not isinstance(replay, bool):
        raise ProblemFileError(where, "replay", f"{replay!r}: expected true or false")
    replay_time = data.get("replay_time_s", REPLAY_TIME_S)
    if (
        isinstance(replay_time, bool)
        or not isinstance(replay_time, int | float)
        or not 0.0 < replay_time <= REPLAY_TIME_MAX_S
    ):
        detail = f"{replay_time!r}: expected seconds, 0 < s <= {REPLAY_TIME_MAX_S:g}"
        raise ProblemFileError(where, "replay_time_s", detail)
    if "mu" not in data:
        raise ProblemFileError(where, "mu", "required: a list of friction coefficients")
    if "slope_deg" in data and "stair_height_m" in data:
        detail = "slope_deg or stair_height_m, not both (a slope needs a flat base, stairs steps)"
        raise ProblemFileError(where, "stair_height_m", detail)
    surface = tuple(
        (key, tuple(_values(where, key, data[key]))) for key in SURFACE_KEYS if key in data
    )
    gait = tuple((key, tuple(_values(where, key, data[key]))) for key in GAIT_KEYS if key in data)
    spec = AtlasSpec(
        spec_path,
        base_path,
        str(criterion),
        surface,
        gait,  # type: ignore[arg-type]
        diagnose,
        replay,
        float(replay_time),
    )
    return spec


def _values(where: str, key: str, values: Any) -> list[Any]:
    if not isinstance(values, list) or not values:
        raise ProblemFileError(where, key, f"expected a non-empty list, got {values!r}")
    out: list[Any] = []
    for i, value in enumerate(values):
        at = f"{key}[{i}]"
        if key == "steps":
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ProblemFileError(where, at, f"{value!r}: expected an integer >= 1")
            out.append(value)
            continue
        low, high, text = _RANGES[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or value != value:
            raise ProblemFileError(where, at, f"{value!r}: expected a number")
        value = float(value) + 0.0  # -0.0 -> 0.0: one name per value
        if not (low < value < high or (key in _INCLUSIVE_HIGH and value == high)):
            raise ProblemFileError(where, at, f"{value!r}: expected {text}")
        out.append(value)
    names = [job_name({key: v}) for v in out]
    for v, name in zip(out, names, strict=True):
        if names.count(name) > 1:
            raise ProblemFileError(where, key, f"value {v!r} is listed twice")
    return out


def apply_atlas_overrides(problem: Problem, overrides: Mapping[str, float | int]) -> Problem:
    """A copy of a problem with atlas values applied (the base problem is unchanged).

    * ``mu``, ``slope_deg``, ``steps``: as in :func:`slipplan.batch.apply_overrides`.
    * ``stair_height_m``: every riser of a ``steps`` base terrain becomes this height (m),
      keeping its direction; the treads and edges stay.
    * ``step_length_m``: the longest forward step allowed (``limits.length_max_m``, m), and the
      goal moves along the base's walking direction to where the feet stand at the end of
      the longest walk those steps allow: every step ``step_length_m`` ahead of the other
      foot and the last one closing beside it (``final_stance``), ``(steps - 1) x
      step_length_m`` from the start midpoint (``(steps - 1/2) x step_length_m`` on treads,
      where the last step may land a step ahead). A goal beyond that reach made the plan end
      leaning its COM over the toes (69 mm ahead of the ankles, the CoP on the sole's margin
      for the whole last single support): four 8 cm steps then needed NAO's ankle-pitch,
      knee and hip-pitch servos at their effort limits and the replay fell, at mu 2 too.
      (The longest step, the distance and the speed are measured on the plan.)
    * ``single_support_s``, ``double_support_s``: the phase durations (s); a free timing's
      bounds are widened to hold them.

    Raises:
        ParameterError: An unknown key, a bad value, or a value the base problem cannot take.
    """
    unknown = sorted(set(overrides) - set(SURFACE_KEYS) - set(GAIT_KEYS))
    if unknown:
        raise ParameterError("overrides", unknown, f"keys among {SURFACE_KEYS + GAIT_KEYS}")
    problem = apply_overrides(problem, {k: v for k, v in overrides.items() if k in SWEEP_KEYS})
    changes: dict[str, Any] = {}
    if "stair_height_m" in overrides:
        changes.update(_stairs(problem, float(overrides["stair_height_m"])))
    if "step_length_m" in overrides:
        length = float(overrides["step_length_m"])
        steps = problem.steps
        count = steps.count if steps.count is not None else (steps.max_count or 0)
        mid_x, mid_y = problem.start.midpoint_m
        heading = goal_heading_rad(problem)
        limits = dataclasses.replace(problem.limits, length_max_m=length)
        reach = reach_m(dataclasses.replace(problem, limits=limits), int(count), length)
        goal = (mid_x + reach * math.cos(heading), mid_y + reach * math.sin(heading))
        changes["goal"] = dataclasses.replace(problem.goal, position_m=goal)
        changes["limits"] = dataclasses.replace(problem.limits, length_max_m=length)
    timing = {
        k: float(overrides[k]) for k in ("single_support_s", "double_support_s") if k in overrides
    }
    if timing:
        old = problem.timing
        bounds = {}
        for key, value in timing.items():
            kind = key[: -len("_s")]
            bounds[f"{kind}_min_s"] = min(getattr(old, f"{kind}_min_s"), value)
            bounds[f"{kind}_max_s"] = max(getattr(old, f"{kind}_max_s"), value)
        values: dict[str, Any] = {**timing, **bounds}
        changes["timing"] = dataclasses.replace(old, **values)
    if overrides and changes:
        text = ", ".join(f"{k}={v:g}" for k, v in sorted(overrides.items()))
        base_name = problem.name.split(" (")[0]
        changes["name"] = f"{base_name} ({text})"
    return dataclasses.replace(problem, **changes)


def reach_m(problem: Problem, steps: int, length_m: float) -> float:
    """How far ahead of the start midpoint the feet's midpoint is after ``steps`` steps,
    each ``length_m`` ahead of the other foot, the last one landing as far ahead as
    ``final_stance`` allows (level with the other foot, or up to a step ahead on treads) (m)."""
    from slipplan.planner.guess import final_stance_bounds
    from slipplan.planner.layout import Limit

    last_ahead = float(final_stance_bounds(problem)[Limit.FINAL_X_HI][0])
    return (steps - 1) * length_m + 0.5 * last_ahead


def _stairs(problem: Any, height_m: float) -> dict[str, Any]:
    from slipplan.problem import TerrainSpec
    from slipplan.terrain import Steps

    terrain = problem.terrain
    if not isinstance(terrain, Steps):
        raise ParameterError(
            "stair_height_m",
            height_m,
            "a base problem on steps terrain",
            hint=f"the base terrain is {type(terrain).__name__}",
        )
    heights = terrain.heights_m
    signs = [1.0 if b >= a else -1.0 for a, b in itertools.pairwise(heights.tolist())]
    new = [float(heights[0])]
    for sign in signs:
        new.append(new[-1] + sign * height_m)
    margin = terrain.edge_margin_m
    steps = Steps(terrain.edges_x_m, new, margin)
    params = (
        ("edges_x_m", terrain.edges_x_m.tolist()),
        ("heights_m", new),
        ("edge_margin_m", margin),
    )
    return {"terrain": steps, "terrain_spec": TerrainSpec("steps", params)}
