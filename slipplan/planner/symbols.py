"""The NLP's variables and parameters section, and the symbolic quantities every other section
reads (internal): :class:`Symbols`.

Variables ``x`` (SI units): COM ``com`` (m) and velocity ``vel`` (m/s) at knots ``0..N``; with
fatrop's staged layout also, as states, ``foot_state`` (each foot's last foothold, m),
``target_state`` (each foot's next foothold from its lift-off on, m), ``acc_prev`` (the
previous knot's COM acceleration, m/s^2) and, when present, the global scalars; the contact
model's force variables at knots ``0..N-1``
(:mod:`slipplan.planner.contact_model`); the footholds (m); free phase durations (s); the
friction margin ``margin`` and the objective's required mu ``required_mu`` (dimensionless).
Parameters ``p``: every number of the problem the symbolic NLP does not fix.

The staged layout is the same NLP as the compact one, written so that every objective term and
constraint row of knot ``k`` reads stage ``k``'s variables only (the Lagrangian's Hessian is
block-diagonal by stage, as fatrop's interface assumes): the extra states are fixed by the
dynamics rows (``acc_prev[k+1] = a_k``, the feet and targets carried, a step's foothold a
control of the stage before its lift-off), so that the smoothness term reads
``|a_k+1 - acc_prev_k+1|^2`` and a swing leg's tilt is checked against its touch-down foothold
at every swing knot, as in the compact layout.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi
import numpy as np

from slipplan.planner.layout import Layout
from slipplan.planner.schedule import Schedule
from slipplan.problem import SIDES, Problem

#: Height of a swinging ankle above its foothold's ankle point in the ``leg_roll`` constraint
#: (m): the swing clearance of :func:`slipplan.motion.targets.targets_from_plan` (2 cm by default)
#: plus 1 cm, since a raised foot tilts the leg further for the same sideways offset.
SWING_LIFT_M = 0.03

#: Rows of the ``weights`` parameter, in order.
WEIGHT_NAMES = ("goal", "effort", "smoothness", "com_height", "margin", "friction")


@dataclass
class Symbols:
    """Variables, parameters and the per-knot geometry of one symbolic NLP.

    Attributes:
        problem: The problem the structure was built from (its numbers enter through ``p``).
        sched: The contact schedule.
        x, p: Variable and parameter layouts.
        staged: fatrop's layout (feet as states, stage-wise ordering).
        v: The variable symbols by name (``None`` when absent).
        dts: Interval durations (s), symbolic.
        landing: Step index -> knot where its foot lands.
    """

    problem: Problem
    sched: Schedule
    x: Layout
    p: Layout
    staged: bool
    v: dict[str, Any]
    dts: list[Any]
    landing: dict[int, int]
    feet: list[Any] = field(default_factory=list)
    normals: list[Any] = field(default_factory=list)

    # ------------------------------------------------------------------ schedule
    @property
    def n(self) -> int:
        """Number of intervals ``N``."""
        return self.sched.n_intervals

    def stance(self, k: int) -> list[tuple[int, int]]:
        """(side, foothold) of the feet carrying force over the interval of knot ``k``."""
        fh = self.sched.knot_foothold
        return [(s, int(fh[k, s])) for s in (0, 1) if fh[k, s] >= 0]

    def touching(self, k: int) -> list[tuple[int, int]]:
        """(side, foothold) of the feet on the ground at knot ``k`` (stance and lift-off)."""
        touched = self.sched.contact_foothold
        return [(s, int(touched[k, s])) for s in (0, 1) if touched[k, s] >= 0]

    def landing_sides(self, k: int) -> dict[int, int]:
        """Side -> step index of the feet landing at knot ``k``."""
        return {
            SIDES.index(self.sched.step_sides[j]): j for j in self.landing if self.landing[j] == k
        }

    # ------------------------------------------------------------------ geometry
    def par(self, name: str) -> Any:
        """Parameter ``name``."""
        return self.p.syms[name]

    def target(self, k: int, s: int) -> Any:
        """The foothold side ``s``'s foot lands on next, seen from its swing knot ``k`` (m; the
        target state when staged)."""
        state = self.v["target_state"]
        if state is not None:
            return state[3 * s : 3 * s + 3, k]
        after = self.sched.knot_foothold[k:, s]
        return self.feet[int(after[after >= 0][0])]

    def target_normal(self, k: int, s: int) -> Any:
        """Unit surface normal under :meth:`target`."""
        state = self.v["target_state"]
        if state is not None:
            return self.problem.terrain.normal_function()(state[3 * s, k], state[3 * s + 1, k])
        after = self.sched.knot_foothold[k:, s]
        return self.normals[int(after[after >= 0][0])]

    def lift_step(self, k: int) -> dict[int, int]:
        """Side -> step index of the feet whose swing starts at knot ``k`` (the lift-off knot:
        the foot carried force over interval ``k - 1`` and carries none over ``k``)."""
        return _lift_steps(self.sched, k)

    def foot(self, k: int, s: int) -> Any:
        """Sole point of side ``s``'s foot at knot ``k`` (m; the state when staged)."""
        state = self.v["foot_state"]
        if state is not None:
            return state[3 * s : 3 * s + 3, k]
        return self.feet[int(self.sched.contact_foothold[k, s])]

    def normal(self, k: int, s: int) -> Any:
        """Unit surface normal under side ``s``'s foot at knot ``k``."""
        state = self.v["foot_state"]
        if state is not None:
            return self.problem.terrain.normal_function()(state[3 * s, k], state[3 * s + 1, k])
        return self.normals[int(self.sched.contact_foothold[k, s])]

    def ankle(self, k: int, s: int) -> Any:
        """Ankle point of side ``s``'s (touching) foot at knot ``k`` (m)."""
        return self.foot(k, s) + self.par("ankle_height") * self.normal(k, s)

    def hip_offset(self, s: int) -> Any:
        """Hip offset of side ``s`` from the COM (m; the right one mirrored)."""
        hip = self.par("hip_offset")
        return hip if s == 0 else hip * casadi.DM([1.0, -1.0, 1.0])

    def legs_at(self, k: int) -> list[tuple[int, int, Any]]:
        """(side, foothold, ankle point) of both legs at knot ``k``: a stance leg's foothold; a
        swing leg's lift-off and touch-down footholds, raised by :data:`SWING_LIFT_M` (staged:
        the lift-off foothold is the foot's state, the touch-down one the target state)."""
        out = []
        fh_table = self.sched.knot_foothold
        ankle_height = self.par("ankle_height")
        lift = casadi.DM([0.0, 0.0, SWING_LIFT_M])
        state = self.v["foot_state"]
        for s in (0, 1):
            fh = int(fh_table[k, s])
            if fh >= 0:
                out.append((s, fh, self.foot(k, s) + ankle_height * self.normal(k, s)))
                continue
            before = fh_table[: k + 1, s]
            last = int(before[before >= 0][-1])
            if state is not None:
                lifted = state[3 * s : 3 * s + 3, k]
                n_lift = self.problem.terrain.normal_function()(
                    state[3 * s, k], state[3 * s + 1, k]
                )
            else:
                lifted, n_lift = self.feet[last], self.normals[last]
            out.append((s, last, lifted + ankle_height * n_lift + lift))
            after = fh_table[k:, s]
            nxt = int(after[after >= 0][0])
            # The straight swing path is a convex combination of the two footholds and the
            # tilt constraint is linear in the ankle: both ends bound the whole path.
            target = self.target(k, s) + ankle_height * self.target_normal(k, s) + lift
            out.append((s, nxt, target))
        return out

    def global_scalar(self, name: str, k: int) -> Any:
        """A global scalar variable (``margin``, ``required_mu``) as seen by knot ``k`` (one
        state per knot when staged, equal along the horizon by the dynamics rows)."""
        value = self.v[name]
        return value[0, k if self.staged else 0]

    @property
    def rho_only(self) -> bool:
        """One friction cone per contact, written for the required mu ``rho`` (bounded by
        ``mu / safety_factor`` in the variable bounds): with the required-mu objective on one
        friction everywhere and no margin variable, the cones for ``mu`` would repeat those for
        ``rho`` (and coincide with them where ``rho`` reaches ``mu``, a degenerate Jacobian)."""
        return (
            self.v["required_mu"] is not None
            and self.v["margin"] is None
            and not self.problem.friction.patches
        )

    def friction_bounds(self, k: int, fh: int) -> list[tuple[str, Any]]:
        """The (block, mu) of the friction cones of foothold ``fh`` at knot ``k``."""
        if self.rho_only:
            return [("friction_cone", self.global_scalar("required_mu", k))]
        out = [("friction_cone", self.mu_eff(k, fh))]
        if self.v["required_mu"] is not None:
            out.append(("required_mu", self.global_scalar("required_mu", k)))
        return out

    def mu_eff(self, k: int, fh: int) -> Any:
        """The mu the cones of foothold ``fh`` use at knot ``k``: ``mu / safety_factor``, times
        ``1 - margin`` when the friction margin is maximised."""
        value = self.par("mu")[fh] / self.par("safety_factor")
        if self.v["margin"] is not None:
            value = value * (1 - self.global_scalar("margin", k))
        return value


def make_symbols(problem: Problem, sched: Schedule, force_shapes: dict[str, int]) -> Symbols:
    """The variables and parameters section.

    Args:
        problem: The problem.
        sched: Its contact schedule.
        force_shapes: The contact model's per-knot variables (name -> rows), knots ``0..N-1``.
    """
    staged = problem.solver.name == "fatrop"
    n, n_steps = sched.n_intervals, sched.n_steps
    n_phase = len(sched.phase_kinds)
    landing = {}
    for j in range(n_steps):
        side = SIDES.index(sched.step_sides[j])
        landing[j] = int(np.flatnonzero(sched.knot_foothold[:, side] == 2 + j)[0])

    # ------------------------------------------------------------------ variables
    x = Layout("x")
    v: dict[str, Any] = {"com": x.add("com", 3, n + 1), "vel": x.add("vel", 3, n + 1)}
    for name, rows in (("foot_state", 6), ("target_state", 6), ("acc_prev", 3)):
        v[name] = x.add(name, rows, n + 1) if staged else None
    scalars = []
    if problem.solver.maximise_margin:
        scalars.append("margin")
    if (problem.solver.weights.friction or 0.0) > 0:
        scalars.append("required_mu")
    for name in ("margin", "required_mu"):
        v[name] = x.add(name, 1, n + 1 if staged else 1) if name in scalars else None
    for name, rows in force_shapes.items():
        v[name] = x.add(name, rows, n)  # knots 0..N-1: the last is at rest
    v["footholds"] = x.add("footholds", 3, n_steps)
    v["durations"] = x.add("durations", n_phase) if problem.timing.free else None
    if staged:
        order: list[tuple[str, int]] = []
        states = ["com", "vel", "foot_state", "target_state", "acc_prev", *scalars]
        lifting = {j: k for k in range(n + 1) for j in _lift_steps(sched, k).values()}
        for k in range(n + 1):
            order += [(name, k) for name in states]
            if k < n:
                order += [(name, k) for name in force_shapes]
                order += [("footholds", j) for j in lifting if lifting[j] == k + 1]
        x.reorder(order)

    # ----------------------------------------------------------------- parameters
    p = Layout("p")
    p.add("start_feet", 3, 2)
    p.add("start_normals", 3, 2)
    p.add("mu", sched.n_footholds)
    p.add("com0", 3)
    p.add("vel0", 3)
    p.add("goal", 2)
    p.add("weights", len(WEIGHT_NAMES))
    p.add("gravity", 1)
    p.add("hip_offset", 3)
    p.add("ankle_height", 1)
    p.add("leg_roll_tan", 1)
    p.add("leg_scale", 1)
    p.add("com_height", 1)
    p.add("safety_factor", 1)
    p.add("durations", n_phase)
    p.add("torsion_radius", 1)  # radius of the yaw-moment bound, m (wrench model)

    phase_s = v["durations"] if v["durations"] is not None else p.syms["durations"]
    dts = [
        phase_s[int(sched.knot_phase[k])] / sched.phase_knots[sched.knot_phase[k]] for k in range(n)
    ]
    sym = Symbols(problem, sched, x, p, staged, v, dts, landing)
    normal_fn = problem.terrain.normal_function()
    steps, start = v["footholds"], p.syms["start_feet"]
    sym.feet = [start[:, 0], start[:, 1]] + [steps[:, j] for j in range(n_steps)]
    sym.normals = [p.syms["start_normals"][:, 0], p.syms["start_normals"][:, 1]] + [
        normal_fn(steps[0, j], steps[1, j]) for j in range(n_steps)
    ]
    return sym


def _lift_steps(sched: Schedule, k: int) -> dict[int, int]:
    """Side -> step index of the swings starting at knot ``k`` (see :meth:`Symbols.lift_step`)."""
    fh = sched.knot_foothold
    out = {}
    if 0 < k < len(fh):
        for s in (0, 1):
            if fh[k, s] < 0 <= fh[k - 1, s]:
                after = fh[k:, s]
                out[s] = int(after[after >= 0][0]) - 2
    return out


def phase_durations(sym: Symbols) -> Any:
    """The phase durations (s): the variables when free, else the parameters."""
    return sym.v["durations"] if sym.v["durations"] is not None else sym.par("durations")
