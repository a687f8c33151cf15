"""The result of planning: :class:`Plan` (COM, footholds, forces, margins), sampling and JSON.

Between knots the COM follows the planner's model exactly: constant acceleration over each
interval (``com_acc_mps2[k]`` on ``[t_k, t_k+1]``), produced by the contact forces of knot ``k``
(``forces_n[side][k]``, also constant over the interval), so :meth:`Plan.sample` integrates it
in closed form. A foothold's contact interval ``[t_start_s, t_end_s]`` runs from its touch-down
knot to the end of the last interval over which it carries force: wherever
:meth:`Plan.sample` reports a foot out of contact its force is zero, and the acceleration is
the sum of the in-contact forces over the mass, less gravity. At ``t_end_s`` itself (lift-off)
the foot is still down and unloaded. Each loaded foot's force acts at its centre of pressure
(``cop_m``; the sole point itself under the leg-axis and cone models) with a moment
``yaw_moment_nm`` about the sole normal there (zero but under the wrench model), so the
moments about the COM, ``sum (cop - com) x f + yaw n``, vanish at every knot (the planner's
zero angular momentum). ``plan.json`` keeps every field but the problem itself
(it records the problem file's path, relative to plan.json where it can:
:mod:`~slipplan.planner.problem_file`) and the solver's raw solution.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slipplan._validate import as_float_array
from slipplan.errors import DataFileError
from slipplan.planner.problem_file import plan_problem, problem_file_entry
from slipplan.problem import SIDES, Problem

PLAN_FORMAT = "slipplan.plan/1"


@dataclass(frozen=True)
class Foothold:
    """One foot placement.

    Attributes:
        side: ``"left"`` or ``"right"``.
        position_m: (x, y, z) on the terrain (m).
        mu: Coefficient of friction of the surface there (the true mu at the position).
        normal: Unit surface normal there.
        t_start_s: Touch-down time (s): the foot carries force from here on.
        t_end_s: Lift-off time (s): the end of the last interval over which the foot carries
            force (the foot is down, unloaded, at this instant).
    """

    side: str
    position_m: tuple[float, float, float]
    mu: float
    normal: tuple[float, float, float]
    t_start_s: float
    t_end_s: float


@dataclass(frozen=True, eq=False)
class PlanSample:
    """The plan at given times (arrays with the shape of the times in front).

    Attributes:
        t_s: Times (s), clipped to the plan.
        com_m, com_vel_mps, com_acc_mps2: COM position (m), velocity (m/s), acceleration
            (m/s^2).
        contact: Per side, whether the foot is on the ground (bool).
        forces_n: Per side, the ground reaction on the robot acting at that time (N), zero
            where the foot is not in contact.
    """

    t_s: np.ndarray
    com_m: np.ndarray
    com_vel_mps: np.ndarray
    com_acc_mps2: np.ndarray
    contact: dict[str, np.ndarray]
    forces_n: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class SolverState:
    """The solver's raw primal-dual solution (for warm starts); not saved to JSON."""

    key: tuple
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray


@dataclass(frozen=True, eq=False)
class Plan:
    """A solved, re-checked plan.

    Attributes:
        times_s: Knot times (N,), s.
        com_m: COM positions (N, 3), m.
        com_vel_mps: COM velocities (N, 3), m/s.
        com_acc_mps2: COM acceleration on each interval, the last row the final one (N, 3).
        footholds: Foot placements in time order (the two start feet first).
        forces_n: Ground reaction on the robot per side, (N, 3), N, zero out of contact.
        utilisation: Friction utilisation ``|f_t| / (mu f_n)`` per side, (N,), with ``mu``
            the true mu under the foot; NaN out of contact.
        status: Solver return status.
        iterations: Solver iterations.
        timings: ``build_s`` (the NLP: symbolic build or cache read, plus numbers),
            ``solver_create_s`` (creating the solver; 0 when cached), ``cache_load_s`` (reading
            the structure and solver from the disk cache), ``cache_save_s`` (writing them),
            ``solve_s``, ``recheck_s`` (s).
        residuals: Largest violation per constraint block at the solution.
        objective: Objective value.
        goal_error_m: Horizontal distance of the final COM from the goal (m). With an exact
            step count the plan may stop short of the goal; :attr:`goal_reached` says whether it
            is within the goal's tolerance.
        goal_tolerance_m: The goal's tolerance (m).
        cop_m: Centre of pressure per side, (N, 3), world frame (m), where the foot carries
            force; NaN rows elsewhere.
        yaw_moment_nm: Moment of each side's contact about its sole normal at the CoP, (N,),
            N m (zero out of contact).
        required_mu: The friction the plan needs: the largest ``|f_t| / f_n`` over every loaded
            contact (dimensionless).
        model: The contact model it was planned with (``"leg_axis"``, ``"cone"``,
            ``"wrench"``).
        solver: Which solver produced the plan: ``name``, ``options`` (as given to casadi's
            ``nlpsol``), ``warm_start``, ``casadi_version`` and ``cache`` (``"memory"``,
            ``"disk"``, ``"miss"`` or ``"disabled"``; see
            :func:`slipplan.planner.api.solver_record`). Empty when unknown.
        problem: The problem (``None`` for a plan read from JSON whose file is gone).
        solver_state: Raw solution for warm starts (``None`` after JSON).
    """

    times_s: np.ndarray
    com_m: np.ndarray
    com_vel_mps: np.ndarray
    com_acc_mps2: np.ndarray
    footholds: tuple[Foothold, ...]
    forces_n: dict[str, np.ndarray]
    utilisation: dict[str, np.ndarray]
    status: str
    iterations: int
    timings: dict[str, float]
    residuals: dict[str, float]
    objective: float = math.nan
    goal_error_m: float = math.nan
    goal_tolerance_m: float = math.nan
    cop_m: dict[str, np.ndarray] = field(default_factory=dict)
    yaw_moment_nm: dict[str, np.ndarray] = field(default_factory=dict)
    required_mu: float = math.nan
    model: str = "leg_axis"
    solver: dict[str, Any] = field(default_factory=dict)
    problem: Problem | None = field(default=None, compare=False, repr=False)
    solver_state: SolverState | None = field(default=None, compare=False, repr=False)

    @property
    def duration_s(self) -> float:
        """Total duration (s)."""
        return float(self.times_s[-1])

    @property
    def goal_reached(self) -> bool:
        """Whether the final COM is within the goal's tolerance (False when unknown)."""
        return bool(self.goal_error_m <= self.goal_tolerance_m)

    @property
    def max_utilisation(self) -> float:
        """Largest friction utilisation over the plan."""
        values = np.concatenate([u[np.isfinite(u)] for u in self.utilisation.values()])
        return float(values.max()) if values.size else 0.0

    def step_lengths_m(self) -> np.ndarray:
        """Forward (x) distance of each placed foot ahead of the other foot when it lands (m)."""
        lengths = []
        current = {f.side: f for f in self.footholds[:2]}
        for f in self.footholds[2:]:
            other = current["right" if f.side == "left" else "left"]
            lengths.append(f.position_m[0] - other.position_m[0])
            current[f.side] = f
        return np.array(lengths)

    def in_contact(self, side: str, t_s: Any) -> np.ndarray:
        """Whether ``side`` stands on a foothold at times ``t_s``."""
        t = np.asarray(t_s, dtype=float)
        out = np.zeros(t.shape, dtype=bool)
        for f in self.footholds:
            if f.side == side:
                out |= (t >= f.t_start_s - 1e-12) & (t <= f.t_end_s + 1e-12)
        return out

    def sample(self, t_s: Any) -> PlanSample:
        """COM position, velocity, acceleration, contacts and contact forces at times ``t_s``
        (s, clipped to ``[0, duration]``), exact for the planner's piecewise-constant
        acceleration (the values of the interval ``[t_k, t_k+1)`` that holds each time)."""
        t = np.clip(as_float_array("t_s", t_s), 0.0, self.duration_s)
        k = np.clip(np.searchsorted(self.times_s, t, side="right") - 1, 0, len(self.times_s) - 2)
        tau = (t - self.times_s[k])[..., None]
        a = self.com_acc_mps2[k]
        v = self.com_vel_mps[k] + a * tau
        c = self.com_m[k] + self.com_vel_mps[k] * tau + 0.5 * a * tau**2
        contact = {side: self.in_contact(side, t) for side in SIDES}
        forces = {side: self.forces_n[side][k] for side in SIDES}
        return PlanSample(t, c, v, a, contact, forces)

    # --------------------------------------------------------------------- JSON
    def to_dict(self, folder: str | Path | None = None) -> dict[str, Any]:
        """A JSON-ready dictionary (lists of floats, SI units); ``problem_file`` is written
        relative to ``folder`` (the one plan.json goes into) where :func:`problem_file_entry`
        can, else absolute."""
        source = self.problem.source if self.problem is not None else None
        robot = self.problem.robot if self.problem is not None else None
        return {
            "format": PLAN_FORMAT,
            "problem_file": problem_file_entry(source, folder),
            "problem_name": self.problem.name if self.problem is not None else None,
            "times": self.times_s.tolist(),
            "com": self.com_m.tolist(),
            "com_vel": self.com_vel_mps.tolist(),
            "com_acc": self.com_acc_mps2.tolist(),
            "footholds": [
                {
                    "side": f.side,
                    "position": list(f.position_m),
                    "mu": f.mu,
                    "normal": list(f.normal),
                    "t_start": f.t_start_s,
                    "t_end": f.t_end_s,
                }
                for f in self.footholds
            ],
            "model": self.model,
            "robot": (
                {"name": robot.name, "mass_kg": robot.mass_kg, "gravity_mps2": robot.gravity_mps2}
                if robot is not None
                else None
            ),
            "cop_margin": self.problem.model.cop_margin_m if self.problem is not None else None,
            "forces": {side: self.forces_n[side].tolist() for side in SIDES},
            "cop": {
                side: [None if np.isnan(row).any() else row.tolist() for row in self.cop_m[side]]
                for side in self.cop_m
            },
            "yaw_moment": {side: self.yaw_moment_nm[side].tolist() for side in self.yaw_moment_nm},
            "required_mu": self.required_mu,
            "utilisation": {
                side: [None if not math.isfinite(u) else u for u in self.utilisation[side]]
                for side in SIDES
            },
            "status": self.status,
            "iterations": self.iterations,
            "timings": self.timings,
            "residuals": self.residuals,
            "objective": self.objective,
            "goal_error": self.goal_error_m,
            "goal_tolerance": self.goal_tolerance_m,
            "goal_reached": self.goal_reached,
            "solver": self.solver,
        }

    def to_json(self, path: str | Path, *, folder: str | Path | None = None) -> Path:
        """Write ``plan.json`` to ``path`` atomically (an existing file is replaced whole);
        returns the path. ``folder``: where the file will live, which its ``problem_file`` is
        relative to (default ``path``'s folder; a writer of a temporary folder that it then
        renames gives the final one).

        Raises:
            OutputError: The file cannot be written.
        """
        from slipplan._io import write_text

        folder = Path(path).parent if folder is None else folder
        text = json.dumps(self.to_dict(folder), indent=1) + "\n"
        return write_text(path, text, force=True)

    @classmethod
    def from_json(cls, path: str | Path) -> Plan:
        """Read a plan written by :meth:`to_json`. Its ``problem`` is the problem file that
        plan.json names (relative to plan.json's folder), else a ``problem.toml`` beside
        plan.json, if one of them gives the plan's footholds, else ``None``
        (:func:`~slipplan.planner.problem_file.plan_problem`).

        Raises:
            DataFileError: Unreadable file, not a plan, or malformed fields.
        """
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise DataFileError(str(path), f"cannot read a plan: {exc}") from exc
        if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
            raise DataFileError(str(path), f"not a slipplan plan (format {PLAN_FORMAT!r})")
        try:
            return cls._from_dict(data, path.parent)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise DataFileError(str(path), f"malformed plan field: {exc!r}") from exc

    @classmethod
    def _from_dict(cls, data: dict[str, Any], folder: Path) -> Plan:
        times = np.asarray(data["times"], dtype=float)
        n = len(times)
        if times.ndim != 1 or n < 2 or not np.all(np.isfinite(times)):
            raise ValueError("times must be at least two finite numbers")
        if not np.all(np.diff(times) > 0):
            raise ValueError("times must increase")

        def rows(value: Any) -> np.ndarray:
            arr = np.asarray(value, dtype=float)
            if arr.shape != (n, 3):
                raise ValueError(f"expected {n} x 3 values, got shape {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError("NaN or infinity where finite numbers are required")
            return arr

        def rows_in_contact(value: Any) -> np.ndarray:
            """Rows where ``null`` marks a knot out of contact (NaN); every other row finite."""
            present = [r is not None for r in value]
            arr = np.full((len(value), 3), math.nan)
            if any(present):
                arr[present] = np.asarray([r for r in value if r is not None], dtype=float)
            if arr.shape != (n, 3):
                raise ValueError(f"expected {n} x 3 values, got shape {arr.shape}")
            if not np.all(np.isfinite(arr[present])):
                raise ValueError("NaN or infinity where finite numbers are required")
            return arr

        footholds = tuple(
            Foothold(
                side=str(f["side"]),
                position_m=tuple(float(v) for v in f["position"]),  # type: ignore[arg-type]
                mu=float(f["mu"]),
                normal=tuple(float(v) for v in f["normal"]),  # type: ignore[arg-type]
                t_start_s=float(f["t_start"]),
                t_end_s=float(f["t_end"]),
            )
            for f in data["footholds"]
        )
        if any(f.side not in SIDES for f in footholds):
            raise ValueError("foothold side must be 'left' or 'right'")
        numbers = [v for f in footholds for v in (*f.position_m, *f.normal, f.t_start_s, f.t_end_s)]
        if not all(math.isfinite(v) for v in numbers) or not all(
            math.isfinite(f.mu) and f.mu > 0 for f in footholds
        ):
            raise ValueError("a foothold holds NaN, infinity or a mu <= 0")
        problem = plan_problem(data.get("problem_file"), folder, footholds)
        util = {
            side: np.array([math.nan if u is None else float(u) for u in data["utilisation"][side]])
            for side in SIDES
        }
        return cls(
            times_s=times,
            com_m=rows(data["com"]),
            com_vel_mps=rows(data["com_vel"]),
            com_acc_mps2=rows(data["com_acc"]),
            footholds=footholds,
            forces_n={side: rows(data["forces"][side]) for side in SIDES},
            utilisation=util,
            status=str(data["status"]),
            iterations=int(data["iterations"]),
            timings={k: float(v) for k, v in data["timings"].items()},
            residuals={k: float(v) for k, v in data["residuals"].items()},
            objective=float(data.get("objective", math.nan)),
            goal_error_m=float(data.get("goal_error", math.nan)),
            goal_tolerance_m=float(data.get("goal_tolerance", math.nan)),
            cop_m={side: rows_in_contact(data["cop"][side]) for side in data.get("cop", {})},
            yaw_moment_nm={
                side: np.asarray(data["yaw_moment"][side], dtype=float).reshape(n)
                for side in data.get("yaw_moment", {})
            },
            required_mu=float(data.get("required_mu", math.nan)),
            model=str(data.get("model", "leg_axis")),
            solver=dict(data.get("solver") or {}),
            problem=problem,
        )
