"""A validated planning problem: frozen dataclasses (the TOML reader is
:mod:`~slipplan.problem.load`).

A :class:`Problem` holds everything the planner needs: the robot, the terrain and its friction
map, the start stance, the goal, the step count, the phase durations, the friction model, the
solver options (:mod:`~slipplan.problem.solver_options`) and the step limits
(:mod:`~slipplan.problem.step_limits`). :func:`~slipplan.problem.load.load_problem` reads one
from a TOML file (format in the README, section "Planning: problem files"); every error names
the file, the dotted key, the value and the valid range
(:class:`~slipplan.errors.ProblemFileError`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from slipplan._validate import as_float_array, check_positive
from slipplan.errors import ParameterError
from slipplan.geometry import SIDES
from slipplan.limits import MAX_PHASE_S, MIN_KNOT_DT_S
from slipplan.model.robot import RobotParams
from slipplan.problem.solver_options import SolverOptions
from slipplan.problem.step_limits import StepLimits
from slipplan.terrain import FrictionMap, Terrain

FRICTION_MODELS = ("leg_axis", "cone", "wrench")
#: The default contact model of a robot without (False) and with (True) soles of an area: the
#: paper's point-leg robot keeps its leg-axis model; NAO plans with its soles (``wrench``),
#: whose plans walk in the MuJoCo replay (``slipplan simulate``) with NAO's effort limits.
DEFAULT_FRICTION_MODEL = {False: "leg_axis", True: "wrench"}
#: The default weight of the required mu in the objective, per contact model.
DEFAULT_FRICTION_WEIGHT = {"leg_axis": 0.0, "cone": 0.0, "wrench": 1.0}
#: Default ``[model] cop_margin_m`` (m): how far inside the sole's edges the wrench model keeps
#: each centre of pressure. 30 mm of NAO's 160 x 88 mm sole: the point mass leaves out the
#: swing leg's angular momentum, and the joints' own centroidal wrench (verification) needed
#: the CoP up to 30 mm beyond the planned one at a lift-off (a 10 ms tip on flat_wood with
#: 20 mm; with 30 mm the smallest margin left is 13 mm).
COP_MARGIN_M = 0.03
#: The nominal leg (hip to ankle), as a fraction of the longest leg, that sets the nominal COM
#: height when the problem gives none (the leg-axis and cone models: the paper's robot, and
#: NAO planned with the paper's model, whose plans raise the COM on slippery floors).
NOMINAL_LEG_FRACTION = 0.9
#: The same under the wrench model (NAO's soles, its default): 0.98 of the planner's longest
#: leg (which is 12 mm short of the straight knee), COM 0.268 m for NAO. With 0.9 (COM 0.253 m)
#: the IK bends NAO's stance knee to about 1.2 rad and the MuJoCo replay of the flat walks
#: needs the knees at 2.3-2.5x their effort limit (with 0.95: 1.05x; with 0.98 none over).
WRENCH_NOMINAL_LEG_FRACTION = 0.98


@dataclass(frozen=True)
class TerrainSpec:
    """The terrain as written in the problem file (kept for reports and JSON).

    Attributes:
        kind: ``"flat"``, ``"plane"``, ``"steps"`` or ``"heightmap"``.
        parameters: The other keys of the ``[terrain]`` table, as read (SI units).
    """

    kind: str = "flat"
    parameters: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class Stance:
    """The start stance: both feet on the terrain, and the COM's position and velocity.

    A control pipeline re-plans from the robot's measured state: the feet in contact, the COM
    and its velocity (the robot need not be at rest).

    Attributes:
        left_m: (x, y) of the left foot (m); z is the terrain height there.
        right_m: (x, y) of the right foot (m).
        com_m: Initial COM (x, y, z) in m, or ``None`` for "above the midpoint of the feet at the
            nominal height".
        com_vel_mps: Initial COM velocity (x, y, z) in m/s; (0, 0, 0) starts at rest.
    """

    left_m: tuple[float, float] = (0.0, 0.05)
    right_m: tuple[float, float] = (0.0, -0.05)
    com_m: tuple[float, float, float] | None = None
    com_vel_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name, size in (("left_m", 2), ("right_m", 2), ("com_m", 3), ("com_vel_mps", 3)):
            value = getattr(self, name)
            if value is None and name == "com_m":
                continue
            arr = as_float_array(f"start.{name}", value, shape=(size,))
            if arr.ndim != 1:
                raise ParameterError(f"start.{name}", value, f"{size} finite numbers")
            object.__setattr__(self, name, tuple(float(v) for v in arr))

    @property
    def midpoint_m(self) -> tuple[float, float]:
        """(x, y) of the midpoint of the two feet (m): where a goal distance and the walking
        direction start from."""
        return (
            0.5 * (self.left_m[0] + self.right_m[0]),
            0.5 * (self.left_m[1] + self.right_m[1]),
        )


@dataclass(frozen=True)
class Goal:
    """Where the COM should end, at rest.

    Attributes:
        position_m: Goal (x, y) of the COM (m).
        tolerance_m: Distance (m) under which the goal counts as reached (used to choose the step
            count when only a maximum is given).
    """

    position_m: tuple[float, float] = (0.5, 0.0)
    tolerance_m: float = 0.01

    def __post_init__(self) -> None:
        check_positive("goal.tolerance_m", self.tolerance_m)


@dataclass(frozen=True)
class Steps:
    """The contact schedule: steps alternate sides, starting with ``first_side``.

    Attributes:
        count: Exact number of steps, or ``None`` when ``max_count`` is given.
        max_count: Largest number of steps; the planner uses the fewest steps that reach the goal.
        first_side: Side of the first swing foot, ``"left"`` or ``"right"``.
    """

    count: int | None = 6
    max_count: int | None = None
    first_side: str = "left"

    def __post_init__(self) -> None:
        if (self.count is None) == (self.max_count is None):
            raise ParameterError("steps", (self.count, self.max_count), "count or max, not both")
        for name, value in (("steps.count", self.count), ("steps.max", self.max_count)):
            if value is not None and not (isinstance(value, int) and 1 <= value <= 40):
                raise ParameterError(name, value, "an integer in [1, 40]")
        if self.first_side not in SIDES:
            raise ParameterError("steps.first", self.first_side, "'left' or 'right'")


@dataclass(frozen=True)
class Timing:
    """Phase durations and the knot spacing.

    The defaults suit NAO: with a single support of 0.6 s a swing of two 8 cm steps (16 cm) keeps
    the swing leg's hip and ankle pitch joints at their velocity limits (6.4 rad/s) for a few
    samples at most, so the whole-body IK still tracks the COM and soles; at 0.3 s they
    saturate for a third of the swing and the COM cannot be tracked.

    Attributes:
        single_support_s: Duration of each single-support phase (s).
        double_support_s: Duration of each double-support phase, the first and last included (s).
        knot_dt_s: Target knot spacing (s); each phase gets ``round(duration / knot_dt_s)`` knots.
            In [:data:`~slipplan.limits.MIN_KNOT_DT_S`, the shortest phase].
        free: When true, each phase's duration is a variable within the bounds below.
        single_support_min_s / single_support_max_s: Bounds of a free single support (s).
        double_support_min_s / double_support_max_s: Bounds of a free double support (s).
            No phase may last more than :data:`~slipplan.limits.MAX_PHASE_S`.
    """

    single_support_s: float = 0.7
    double_support_s: float = 0.2
    knot_dt_s: float = 0.02
    free: bool = False
    single_support_min_s: float = 0.3
    single_support_max_s: float = 1.0
    double_support_min_s: float = 0.1
    double_support_max_s: float = 0.4

    def __post_init__(self) -> None:
        for name in ("single_support_s", "double_support_s", "knot_dt_s"):
            check_positive(f"timing.{name}", getattr(self, name))
        for kind in ("single_support", "double_support"):
            lo, hi = getattr(self, f"{kind}_min_s"), getattr(self, f"{kind}_max_s")
            check_positive(f"timing.{kind}_min_s", lo)
            if not hi <= MAX_PHASE_S:
                valid = f"at most {MAX_PHASE_S:g} s (slipplan.limits.MAX_PHASE_S)"
                raise ParameterError(f"timing.{kind}_max_s", hi, valid)
            if not lo <= getattr(self, f"{kind}_s") <= hi:
                raise ParameterError(
                    f"timing.{kind}_s", getattr(self, f"{kind}_s"), f"a value in [{lo}, {hi}] s"
                )
        shortest = min(self.single_support_s, self.double_support_s)
        if not MIN_KNOT_DT_S <= self.knot_dt_s <= shortest:
            raise ParameterError(
                "timing.knot_dt_s",
                self.knot_dt_s,
                f"a value in [{MIN_KNOT_DT_S:g}, {shortest:g}] s (at least one knot per "
                "phase; slipplan.limits.MIN_KNOT_DT_S below)",
            )


@dataclass(frozen=True)
class FrictionModel:
    """How contact forces are modelled.

    Attributes:
        kind: ``"leg_axis"`` (eq. 15, the paper's model: each foot pushes along foot -> COM),
            ``"cone"`` (eq. 4: a free 3D force per foot with ``|f_t| <= mu f_n`` and zero total
            moment about the COM) or ``"wrench"`` (flat soles: each foot's force inside its
            cone acts at a centre of pressure anywhere on the sole rectangle less
            ``cop_margin_m``, with a bounded yaw moment; the moments about the COM balance;
            see :mod:`slipplan.planner.contact_model`). ``None`` (the default) is the robot's
            own: ``"wrench"`` for feet with an area (NAO), ``"leg_axis"`` for point feet (the
            paper's robot); :class:`Problem` resolves it.
        safety_factor: The NLP uses ``mu / safety_factor`` (>= 1); above 1 keeps every contact
            strictly inside the cone, as the paper's strict stick condition asks.
        cop_margin_m: Wrench model: the centre of pressure stays this far inside every edge
            of the sole (m, >= 0, less than half the sole's smaller side); it is also the
            radius of the yaw-moment bound (see the contact model).
    """

    kind: str | None = None
    safety_factor: float = 1.05
    cop_margin_m: float = COP_MARGIN_M

    def __post_init__(self) -> None:
        if self.kind is not None and self.kind not in FRICTION_MODELS:
            raise ParameterError("model.friction", self.kind, "'leg_axis', 'cone' or 'wrench'")
        if not (math.isfinite(self.safety_factor) and 1.0 <= self.safety_factor <= 10.0):
            raise ParameterError("model.safety_factor", self.safety_factor, "a value in [1, 10]")
        margin = float(self.cop_margin_m)
        if not (math.isfinite(margin) and margin >= 0.0):
            raise ParameterError("model.cop_margin_m", self.cop_margin_m, "a finite value >= 0 (m)")

    def for_robot(self, robot: RobotParams) -> FrictionModel:
        """This model with ``kind`` resolved for ``robot``, checked against its soles.

        Raises:
            ParameterError: ``"wrench"`` for point feet, or a CoP margin that leaves no sole.
        """
        kind = self.kind or DEFAULT_FRICTION_MODEL[robot.has_soles]
        if kind == "wrench":
            if not robot.has_soles:
                raise ParameterError(
                    "model.friction",
                    kind,
                    f"'leg_axis' or 'cone' for robot {robot.name!r}, whose feet are points "
                    "(the wrench model needs a sole rectangle)",
                )
            x_min, x_max, y_min, y_max = robot.sole_box_m("left")
            half = min(x_max - x_min, y_max - y_min) / 2.0
            if self.cop_margin_m >= half:
                raise ParameterError(
                    "model.cop_margin_m",
                    self.cop_margin_m,
                    f"[0, {half:g}) m (half the sole's smaller side)",
                )
        return self if kind == self.kind else dataclasses.replace(self, kind=kind)


def default_robot() -> RobotParams:
    """NAO when the NAO model provides its parameters, else the paper's Table 1."""
    nao = getattr(RobotParams, "nao", None)
    return nao() if callable(nao) else RobotParams.paper()


@dataclass(frozen=True)
class Problem:
    """A complete, validated planning problem (SI units).

    Attributes:
        name: Label used in reports.
        terrain: The terrain (:mod:`slipplan.terrain`).
        friction: Friction over the terrain.
        start: Start stance.
        goal: Goal of the COM.
        steps: Contact schedule.
        timing: Phase durations.
        model: Friction model and safety factor.
        solver: Solver options.
        robot: Robot parameters (mass, leg range, hip offsets).
        limits: Kinematic step limits.
        com_height_m: Nominal COM height above the mean height of the stance feet (m); ``None``
            = the geometry's: ``-hip_offset_z + ankle_height_m + 0.9 * leg_max_m``.
        terrain_spec: The terrain as written in the file.
        source: The problem file, when loaded from one.
    """

    terrain: Terrain
    friction: FrictionMap
    start: Stance = field(default_factory=Stance)
    goal: Goal = field(default_factory=Goal)
    steps: Steps = field(default_factory=Steps)
    timing: Timing = field(default_factory=Timing)
    model: FrictionModel = field(default_factory=FrictionModel)
    solver: SolverOptions = field(default_factory=SolverOptions)
    robot: RobotParams = field(default_factory=default_robot)
    limits: StepLimits = field(default_factory=StepLimits)
    com_height_m: float | None = None
    name: str = "problem"
    terrain_spec: TerrainSpec = field(default_factory=TerrainSpec)
    source: Path | None = None

    def __post_init__(self) -> None:
        model = self.model.for_robot(self.robot)
        object.__setattr__(self, "model", model)
        weights = self.solver.weights
        if weights.friction is None:
            friction = DEFAULT_FRICTION_WEIGHT[str(model.kind)]
            weights = dataclasses.replace(weights, friction=friction)
            object.__setattr__(self, "solver", dataclasses.replace(self.solver, weights=weights))

    @property
    def nominal_com_height_m(self) -> float:
        """The nominal COM height above the stance feet (m)."""
        if self.com_height_m is not None:
            return float(self.com_height_m)
        robot = self.robot
        wrench = self.model.kind == "wrench"
        fraction = WRENCH_NOMINAL_LEG_FRACTION if wrench else NOMINAL_LEG_FRACTION
        return -robot.hip_offset_m[2] + robot.ankle_height_m + fraction * robot.leg_max_m
