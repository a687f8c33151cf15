"""Build the planning NLP: ``build_nlp(problem) -> Nlp`` (pure; the symbolic part is cached).

The NLP is written in labelled sections (variables, objective, dynamics, path constraints,
boundary conditions, initial guess). Every number of the problem enters either through the
parameter vector ``p`` or through the bounds, so problems that share a structure (step count,
knots, friction model, terrain, options) share one solver: it is built once and re-solved.

Units and scalings: COM in m, velocities in m/s. Leg-axis forces are ``f_i = m w_i (c - foot_i)``
with ``w_i >= 0`` in 1/s^2; cone forces are ``f_i = m g u_i`` with ``u_i`` dimensionless. Objective
terms: goal ``|c_N,xy - goal|^2`` (m^2), effort ``sum dt |a|^2 / g^2``, smoothness
``sum |a_k+1 - a_k|^2 / g^2``, COM height ``sum dt ((z - z_feet - h_nom) / h_nom)^2``, margin
``-s``.
"""

from __future__ import annotations

import math
import time
from typing import Any

import casadi
import numpy as np

from slipplan.errors import ParameterError
from slipplan.planner import physics
from slipplan.planner.guess import initial_guess
from slipplan.planner.layout import Constraints, Layout
from slipplan.planner.schedule import make_schedule
from slipplan.planner.structure import Nlp, Structure
from slipplan.problem import SIDES, Problem

#: Constraint blocks, in report order.
BLOCKS = (
    "dynamics",
    "boundary",
    "leg_length",
    "leg_roll",
    "unilateral",
    "friction_cone",
    "moment",
    "step_limits",
    "terrain_contact",
    "foothold_regions",
)

#: Height of a swinging ankle above its foothold's ankle point in the ``leg_roll`` constraint
#: (m): the swing clearance of :func:`slipplan.targets.targets_from_plan` (2 cm by default)
#: plus 1 cm, since a raised foot tilts the leg further for the same sideways offset.
SWING_LIFT_M = 0.03


_CACHE: dict[tuple, Structure] = {}


def _terrain_key(terrain: Any) -> Any:
    """Terrains with value-like reprs are keyed by them, others by identity."""
    text = repr(terrain)
    return text if " at 0x" not in text else terrain


def structure_key(problem: Problem, n_steps: int) -> tuple:
    """What fixes the symbolic NLP of ``problem`` with ``n_steps`` steps."""
    t = problem.timing
    return (
        n_steps,
        problem.steps.first_side,
        round(t.single_support_s / t.knot_dt_s),
        round(t.double_support_s / t.knot_dt_s),
        t.free,
        problem.model.kind,
        problem.solver.maximise_margin,
        problem.solver.name == "fatrop",  # staged layout
        problem.robot.leg_roll_max_rad is not None,
        _terrain_key(problem.terrain),
    )


def build_nlp(problem: Problem, n_steps: int | None = None) -> Nlp:
    """The NLP of ``problem`` (``n_steps`` overrides the problem's step count)."""
    start = time.perf_counter()
    steps = int(n_steps or problem.steps.count or problem.steps.max_count or 1)
    key = structure_key(problem, int(steps))
    cached = key in _CACHE
    if not cached:
        _CACHE[key] = _build_structure(problem, int(steps), key)
    structure = _CACHE[key]
    numbers = initial_guess(problem, structure)
    lbg, ubg = structure.g.bounds(numbers.bounds)
    return Nlp(
        problem=problem,
        structure=structure,
        x0=numbers.x0,
        lbx=numbers.lbx,
        ubx=numbers.ubx,
        lbg=lbg,
        ubg=ubg,
        p=numbers.p,
        foothold_mu=numbers.foothold_mu,
        build_s=time.perf_counter() - start,
        cached=cached,
    )


def _build_structure(problem: Problem, n_steps: int, key: tuple) -> Structure:
    """The symbolic NLP. With ``staged`` (fatrop) the feet are carried as states (so every
    constraint of knot ``k`` depends on knot ``k``'s variables only), the variables are ordered
    ``x_0, u_0, x_1, u_1, ...`` and each stage's constraints start with its dynamics."""
    start = time.perf_counter()
    sched = make_schedule(n_steps, problem.steps.first_side, problem.timing)
    cone_model = problem.model.kind == "cone"
    staged = problem.solver.name == "fatrop"
    if staged and problem.timing.free:
        raise ParameterError("timing.free", True, "false with solver 'fatrop' (use ipopt)")
    n = sched.n_intervals
    n_fh = sched.n_footholds
    n_phase = len(sched.phase_kinds)
    landing = {}  # step index -> knot where its foot lands
    for j in range(n_steps):
        side = SIDES.index(sched.step_sides[j])
        landing[j] = int(np.flatnonzero(sched.knot_foothold[:, side] == 2 + j)[0])

    # ------------------------------------------------------------------ variables
    x = Layout("x")
    com = x.add("com", 3, n + 1)
    vel = x.add("vel", 3, n + 1)
    foot_state = x.add("foot_state", 6, n + 1) if staged else None
    margin = x.add("margin", 1, n + 1 if staged else 1) if problem.solver.maximise_margin else None
    force = x.add("force", 6 if cone_model else 2, n)  # knots 0..N-1: the last is at rest
    steps = x.add("footholds", 3, n_steps)
    durations = x.add("durations", n_phase) if problem.timing.free else None
    if staged:
        order: list[tuple[str, int]] = []
        for k in range(n + 1):
            order += [("com", k), ("vel", k), ("foot_state", k)]
            order += [("margin", k)] if margin is not None else []
            if k < n:
                order += [("force", k)] + [("footholds", j) for j in landing if landing[j] == k + 1]
        x.reorder(order)

    # ----------------------------------------------------------------- parameters
    p = Layout("p")
    start_feet = p.add("start_feet", 3, 2)
    start_normals = p.add("start_normals", 3, 2)
    mu = p.add("mu", n_fh)
    com0 = p.add("com0", 3)
    vel0 = p.add("vel0", 3)
    goal = p.add("goal", 2)
    weights = p.add("weights", 5)
    gravity = p.add("gravity", 1)
    hip = p.add("hip_offset", 3)
    ankle_height = p.add("ankle_height", 1)
    roll_tan = p.add("leg_roll_tan", 1)
    leg_scale = p.add("leg_scale", 1)
    h_nom = p.add("com_height", 1)
    safety = p.add("safety_factor", 1)
    fixed_durations = p.add("durations", n_phase)

    phase_s = durations if durations is not None else fixed_durations
    dts = [
        phase_s[int(sched.knot_phase[k])] / sched.phase_knots[sched.knot_phase[k]] for k in range(n)
    ]
    height = problem.terrain.height_function()
    normal_fn = problem.terrain.normal_function()
    feet = [start_feet[:, 0], start_feet[:, 1]] + [steps[:, j] for j in range(n_steps)]
    normals = [start_normals[:, 0], start_normals[:, 1]] + [
        normal_fn(steps[0, j], steps[1, j]) for j in range(n_steps)
    ]
    offsets = [hip, hip * casadi.DM([1.0, -1.0, 1.0])]
    ez = casadi.DM([0.0, 0.0, 1.0])

    touched = sched.contact_foothold  # knot_foothold plus the (unloaded) lift-off knots

    def stance(k: int) -> list[tuple[int, int]]:
        """(side, foothold) of the feet carrying force over the interval of knot ``k``."""
        return [
            (s, int(sched.knot_foothold[k, s])) for s in (0, 1) if sched.knot_foothold[k, s] >= 0
        ]

    def touching(k: int) -> list[tuple[int, int]]:
        """(side, foothold) of the feet on the ground at knot ``k`` (stance and lift-off)."""
        return [(s, int(touched[k, s])) for s in (0, 1) if touched[k, s] >= 0]

    def foot(k: int, s: int) -> casadi.SX:
        """Position of side ``s``'s foot at knot ``k`` (the state when staged)."""
        if foot_state is not None:
            return foot_state[3 * s : 3 * s + 3, k]
        return feet[int(touched[k, s])]

    def normal(k: int, s: int) -> casadi.SX:
        if foot_state is not None:
            return normal_fn(foot_state[3 * s, k], foot_state[3 * s + 1, k])
        return normals[int(touched[k, s])]

    def legs_at(k: int) -> list[tuple[int, int, casadi.SX]]:
        """(side, foothold, ankle point) of both legs at knot ``k``: a stance leg's foothold; a
        swing leg's lift-off and touch-down footholds (staged: the lift-off foothold is the
        foot's state, the touch-down one enters at the swing's last knot only)."""
        out = []
        for s in (0, 1):
            fh = int(sched.knot_foothold[k, s])
            if fh >= 0:
                out.append((s, fh, foot(k, s) + ankle_height * normal(k, s)))
                continue
            before = sched.knot_foothold[: k + 1, s]
            last = int(before[before >= 0][-1])
            if foot_state is not None:
                lifted = foot_state[3 * s : 3 * s + 3, k]
                n_lift = normal_fn(foot_state[3 * s, k], foot_state[3 * s + 1, k])
            else:
                lifted, n_lift = feet[last], normals[last]
            lift = casadi.DM([0.0, 0.0, SWING_LIFT_M])
            out.append((s, last, lifted + ankle_height * n_lift + lift))
            after = sched.knot_foothold[k:, s]
            nxt = int(after[after >= 0][0])
            # The straight swing path is a convex combination of the two footholds and the
            # tilt constraint is linear in the ankle: both ends bound the whole path. Staged
            # (fatrop), the touch-down foothold is a variable of the swing's last stage only.
            if foot_state is None or sched.knot_foothold[k + 1, s] >= 0:
                out.append((s, nxt, feet[nxt] + ankle_height * normals[nxt] + lift))
        return out

    def mu_eff(k: int, fh: int) -> casadi.SX:
        value = mu[fh] / safety
        if margin is not None:
            value = value * (1 - margin[0, k if staged else 0])
        return value

    def free_force(k: int) -> bool:
        """Cone model in double support: a free 3D force per foot (else along the leg)."""
        return cone_model and len(stance(k)) == 2

    def side_force(k: int, s: int) -> casadi.SX:
        """Force on the robot from side ``s`` at knot ``k`` divided by the mass (m/s^2).

        With one foot, zero moment about the COM makes the cone model's force lie along the
        leg, so it is written as in the leg-axis model (the three moment equations would be
        rank-deficient there).
        """
        if k == n:  # at rest over the last interval: the same forces and COM as knot N - 1
            return side_force(n - 1, s)
        if free_force(k):
            return gravity * force[3 * s : 3 * s + 3, k]
        return force[3 * s if cone_model else s, k] * (com[:, k] - foot(k, s))

    acc = [
        sum((side_force(k, s) for s, _ in stance(k)), casadi.SX.zeros(3)) - gravity * ez
        for k in range(n)
    ]
    acc.append(acc[n - 1])  # the plan ends at rest: zero acceleration on the last interval

    # ------------------------------------------------------------------ objective
    w_goal, w_effort, w_smooth, w_height, w_margin = (weights[i] for i in range(5))
    objective = w_goal * casadi.sumsqr(com[:2, n] - goal)
    for k in range(n):
        objective += w_effort * dts[k] * casadi.sumsqr(acc[k]) / gravity**2
        if free_force(k):
            objective += w_effort * dts[k] * casadi.sumsqr(force[:, k])
        z_feet = sum(foot(k, s)[2] for s, _ in stance(k)) / len(stance(k))
        objective += w_height * dts[k] * ((com[2, k] - z_feet - h_nom) / h_nom) ** 2
        if k + 1 < n:
            objective += w_smooth * casadi.sumsqr(acc[k + 1] - acc[k]) / gravity**2
    if margin is not None:
        objective -= w_margin * margin[0, 0]

    g = Constraints()
    step_fn = physics.dynamics_step()
    leg_fn, axis_fn, cone_fn, moment_fn = (
        physics.leg_length_sq(),
        physics.cone_leg_axis(),
        physics.cone_force(),
        physics.moment(),
    )
    for k in range(n + 1):
        # --------------------------------------------------------------- dynamics
        if k < n:
            c_next, v_next = step_fn(com[:, k], vel[:, k], acc[k], dts[k])
            rows = [com[:, k + 1] - c_next, vel[:, k + 1] - v_next]
            if foot_state is not None:
                for s in (0, 1):
                    new = [
                        j
                        for j in landing
                        if landing[j] == k + 1 and SIDES.index(sched.step_sides[j]) == s
                    ]
                    carried = steps[:, new[0]] if new else foot_state[3 * s : 3 * s + 3, k]
                    rows.append(foot_state[3 * s : 3 * s + 3, k + 1] - carried)
            if margin is not None and staged:
                rows.append(margin[0, k + 1] - margin[0, k])
            g.add("dynamics", casadi.vertcat(*rows), f"knot {k}", 0.0, 0.0)
        # ------------------------------------------------------- boundary conditions
        if k == 0:
            g.add("boundary", com[:, 0] - com0, "initial COM", 0.0, 0.0)
            g.add("boundary", vel[:, 0] - vel0, "initial velocity", 0.0, 0.0)
            if foot_state is not None:
                g.add("boundary", foot_state[:, 0] - casadi.vec(start_feet), "start feet", 0.0, 0.0)
        if k == n - 1:
            g.add("boundary", acc[n - 1], "final acceleration (at rest)", 0.0, 0.0)
        if k == n:
            g.add("boundary", vel[:, n], "final velocity", 0.0, 0.0)
        # ------------------------------------------------------- path constraints
        if problem.robot.leg_roll_max_rad is not None:
            for s, fh, ankle in legs_at(k):
                hip_ankle = com[:, k] + offsets[s] - ankle
                tilt = casadi.vertcat(hip_ankle[1], -hip_ankle[1]) - roll_tan * hip_ankle[2]
                label = f"knot {k} {SIDES[s]} leg (foothold {fh})"
                g.add("leg_roll", tilt / leg_scale, label, -math.inf, 0.0)
        for s, fh in touching(k):
            label = f"knot {k} {SIDES[s]} foot (foothold {fh})"
            ankle = foot(k, s) + ankle_height * normal(k, s)
            length_sq = leg_fn(com[:, k], offsets[s], ankle) / leg_scale**2
            g.add("leg_length", length_sq, label, ("leg_min_sq", 0), ("leg_max_sq", 0))
            if sched.knot_foothold[k, s] < 0:
                # Lift-off instant: the foot is still down, unloaded. Its leg stays within the
                # friction angle (the paper's geometric stick condition, as verification
                # checks it from the joint angles); a free (cone) force has no such geometry.
                if not cone_model:
                    along, cone = axis_fn(
                        com[:, k], foot(k, s), normal(k, s), mu_eff(k, fh), leg_scale
                    )
                    g.add("unilateral", along, label + " lift-off", 0.0, math.inf)
                    g.add("friction_cone", cone, label + " lift-off", 0.0, math.inf)
                continue
            if free_force(k) and k == n:
                continue  # the forces of knot N are those of knot N - 1, checked there
            if free_force(k):
                along, cone = cone_fn(force[3 * s : 3 * s + 3, k], normal(k, s), mu_eff(k, fh))
            else:
                along, cone = axis_fn(com[:, k], foot(k, s), normal(k, s), mu_eff(k, fh), leg_scale)
            # A free force keeps a minimum normal load: the squared cone's absolute tolerance
            # would otherwise admit any direction for a vanishing force.
            low = ("min_normal_force", 0) if free_force(k) else 0.0
            g.add("unilateral", along, label, low, math.inf)
            g.add("friction_cone", cone, label, 0.0, math.inf)
        if free_force(k) and k < n:
            total = sum(
                (
                    moment_fn(com[:, k], foot(k, s), force[3 * s : 3 * s + 3, k])
                    for s, _ in stance(k)
                ),
                casadi.SX.zeros(3),
            )
            g.add("moment", total, f"knot {k}", 0.0, 0.0)
        # ------------------------------------------- the steps landing at knot k + 1
        for j in (j for j in landing if landing[j] == k + 1):
            side = SIDES.index(sched.step_sides[j])
            d = steps[:, j] - foot(k, 1 - side)
            label = f"step {j + 1} ({SIDES[side]})"
            lateral = d[1] if side == 0 else -d[1]
            g.add("step_limits", d[0], label + " length", ("step_x_lo", 0), ("step_x_hi", 0))
            g.add("step_limits", lateral, label + " width", ("step_y_lo", 0), ("step_y_hi", 0))
            g.add("step_limits", d[2], label + " height", ("step_z_lo", 0), ("step_z_hi", 0))
            g.add(
                "terrain_contact", steps[2, j] - height(steps[0, j], steps[1, j]), label, 0.0, 0.0
            )
            g.add(
                "foothold_regions",
                steps[0, j],
                label + " x",
                ("region_x_lo", j),
                ("region_x_hi", j),
            )
            g.add(
                "foothold_regions",
                steps[1, j],
                label + " y",
                ("region_y_lo", j),
                ("region_y_hi", j),
            )

    # --------------------------------------------------------------- outputs
    xv, pv, gv = x.vector(), p.vector(), g.vector()
    mass_forces = [
        casadi.horzcat(
            *[
                (side_force(k, s) if sched.knot_foothold[k, s] >= 0 else casadi.SX.zeros(3))
                for k in range(n + 1)
            ]
        )
        for s in (0, 1)
    ]
    outputs = casadi.Function(
        "plan_outputs",
        [xv, pv],
        [
            com,
            vel,
            casadi.horzcat(*acc),
            mass_forces[0],
            mass_forces[1],
            casadi.horzcat(*feet),
            casadi.horzcat(*normals),
            casadi.vertcat(*[phase_s[i] for i in range(n_phase)]),
        ],
        ["x", "p"],
        [
            "com",
            "vel",
            "acc",
            "left_force_per_kg",
            "right_force_per_kg",
            "feet",
            "normals",
            "durations",
        ],
    )
    nlp = {"x": xv, "p": pv, "f": objective, "g": gv}
    g_function = casadi.Function("constraints", [xv, pv], [gv], ["x", "p"], ["g"])
    return Structure(key, sched, x, p, g, nlp, outputs, g_function, time.perf_counter() - start)
