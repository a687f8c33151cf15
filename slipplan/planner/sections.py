"""The NLP's sections after the variables (internal): objective, dynamics, boundary
conditions, the path-constraint blocks and the outputs. Each constraint block is named where
its rows are added; the contact blocks (``unilateral``, ``friction_cone``, ``required_mu``,
``moment``) are the contact model's (:mod:`slipplan.planner.contact_model`).

Every function of a knot adds that knot's rows only, so that the caller can lay the rows out
stage by stage (fatrop: each stage's constraints start with its dynamics).
"""

from __future__ import annotations

import math
from typing import Any

import casadi

from slipplan.planner import physics
from slipplan.planner.contact_model import LegAxis
from slipplan.planner.layout import Constraints, Limit, Ref
from slipplan.planner.symbols import WEIGHT_NAMES, Symbols, phase_durations
from slipplan.problem import SIDES

_EZ = casadi.DM([0.0, 0.0, 1.0])


def accelerations(sym: Symbols, model: LegAxis) -> list[Any]:
    """COM acceleration of each knot (m/s^2): the stance forces over the mass less gravity;
    the plan ends at rest (knot ``N`` repeats knot ``N - 1``, whose acceleration is zero)."""
    acc = [
        sum((model.force(sym, k, s) for s, _ in sym.stance(k)), casadi.SX.zeros(3))
        - sym.par("gravity") * _EZ
        for k in range(sym.n)
    ]
    return [*acc, acc[-1]]


def objective(sym: Symbols, model: LegAxis, acc: list[Any]) -> Any:
    """Goal ``|c_N,xy - goal|^2`` (m^2), effort ``sum dt |a|^2 / g^2`` (plus the contact
    model's force terms), smoothness ``sum |a_k+1 - a_k|^2 / g^2``, COM height
    ``sum dt ((z - z_feet - h_nom) / h_nom)^2``, margin ``-s``, friction ``rho``."""
    weights = sym.par("weights")
    w = {name: weights[i] for i, name in enumerate(WEIGHT_NAMES)}
    com, gravity, h_nom = sym.v["com"], sym.par("gravity"), sym.par("com_height")
    n, dts = sym.n, sym.dts
    total = w["goal"] * casadi.sumsqr(com[:2, n] - sym.par("goal"))
    for k in range(n):
        total += w["effort"] * dts[k] * (casadi.sumsqr(acc[k]) / gravity**2 + model.effort(sym, k))
        z_feet = sum(sym.foot(k, s)[2] for s, _ in sym.stance(k)) / len(sym.stance(k))
        total += w["com_height"] * dts[k] * ((com[2, k] - z_feet - h_nom) / h_nom) ** 2
        if k + 1 < n:
            # staged: the previous acceleration is a state of knot k + 1 (stage-local term)
            before = acc[k] if sym.v["acc_prev"] is None else sym.v["acc_prev"][:, k + 1]
            total += w["smoothness"] * casadi.sumsqr(acc[k + 1] - before) / gravity**2
    if sym.v["margin"] is not None:
        total -= w["margin"] * sym.v["margin"][0, 0]
    if sym.v["required_mu"] is not None:
        total += w["friction"] * sym.v["required_mu"][0, 0]
    return total


def dynamics(sym: Symbols, g: Constraints, k: int, acc: list[Any]) -> None:
    """Block ``dynamics`` of interval ``k`` (exact constant-acceleration integration; staged:
    the feet carried, each landing foot taking its target; the target of a swing starting at
    knot ``k + 1`` is its step's foothold, else carried; ``acc_prev`` takes ``a_k``; the
    global scalars constant)."""
    if k >= sym.n:
        return
    com, vel, state = sym.v["com"], sym.v["vel"], sym.v["foot_state"]
    c_next, v_next = physics.dynamics_step()(com[:, k], vel[:, k], acc[k], sym.dts[k])
    rows = [com[:, k + 1] - c_next, vel[:, k + 1] - v_next]
    if state is not None:
        landing, lifting = sym.landing_sides(k + 1), sym.lift_step(k + 1)
        target = sym.v["target_state"]
        # rows in the order of the states (fatrop's structure detection reads them so)
        for s in (0, 1):
            here = slice(3 * s, 3 * s + 3)
            carried = target[here, k] if s in landing else state[here, k]
            rows.append(state[here, k + 1] - carried)
        for s in (0, 1):
            here = slice(3 * s, 3 * s + 3)
            aim = sym.v["footholds"][:, lifting[s]] if s in lifting else target[here, k]
            rows.append(target[here, k + 1] - aim)
        rows.append(sym.v["acc_prev"][:, k + 1] - acc[k])
    if sym.staged:
        for name in ("margin", "required_mu"):
            if sym.v[name] is not None:
                rows.append(sym.v[name][0, k + 1] - sym.v[name][0, k])
    g.add("dynamics", casadi.vertcat(*rows), f"knot {k}", 0.0, 0.0)


def boundary(sym: Symbols, g: Constraints, k: int, acc: list[Any]) -> None:
    """Block ``boundary``: start COM and velocity (and feet, staged), at rest at the end."""
    com, vel, n = sym.v["com"], sym.v["vel"], sym.n
    if k == 0:
        g.add("boundary", com[:, 0] - sym.par("com0"), "initial COM", 0.0, 0.0)
        g.add("boundary", vel[:, 0] - sym.par("vel0"), "initial velocity", 0.0, 0.0)
        if sym.v["foot_state"] is not None:
            start = casadi.vec(sym.par("start_feet"))
            g.add("boundary", sym.v["foot_state"][:, 0] - start, "start feet", 0.0, 0.0)
            g.add("boundary", sym.v["target_state"][:, 0] - start, "start targets", 0.0, 0.0)
            g.add("boundary", sym.v["acc_prev"][:, 0], "no acceleration before", 0.0, 0.0)
    if k == n - 1:
        g.add("boundary", acc[n - 1], "final acceleration (at rest)", 0.0, 0.0)
    if k == n:
        g.add("boundary", vel[:, n], "final velocity", 0.0, 0.0)


def leg_roll(sym: Symbols, g: Constraints, k: int) -> None:
    """Block ``leg_roll``: each leg's sideways tilt within the robot's limit (stance and swing
    legs; see :meth:`Symbols.legs_at`)."""
    if sym.problem.robot.leg_roll_max_rad is None:
        return
    com, roll_tan = sym.v["com"][:, k], sym.par("leg_roll_tan")
    for s, fh, ankle in sym.legs_at(k):
        hip_ankle = com + sym.hip_offset(s) - ankle
        tilt = casadi.vertcat(hip_ankle[1], -hip_ankle[1]) - roll_tan * hip_ankle[2]
        label = f"knot {k} {SIDES[s]} leg (foothold {fh})"
        g.add("leg_roll", tilt / sym.par("leg_scale"), label, -math.inf, 0.0)


def leg_length(sym: Symbols, g: Constraints, k: int) -> None:
    """Block ``leg_length``: hip -> ankle within the leg range, for every foot on the ground."""
    fn, scale = physics.leg_length_sq(), sym.par("leg_scale")
    for s, fh in sym.touching(k):
        label = f"knot {k} {SIDES[s]} foot (foothold {fh})"
        length_sq = fn(sym.v["com"][:, k], sym.hip_offset(s), sym.ankle(k, s)) / scale**2
        g.add("leg_length", length_sq, label, Ref(Limit.LEG_MIN_SQ), Ref(Limit.LEG_MAX_SQ))


def steps(sym: Symbols, g: Constraints, k: int) -> None:
    """Blocks ``step_limits``, ``terrain_contact``, ``foothold_regions`` (and, for the last
    step, ``final_stance``) of the steps landing at knot ``k + 1`` (relative to the other foot
    at knot ``k``; the foothold seen as the swing's target, the same variable staged or not)."""
    height = sym.problem.terrain.height_function()
    for side, j in sym.landing_sides(k + 1).items():
        foothold = sym.target(k, side)
        d = foothold - sym.foot(k, 1 - side)
        label = f"step {j + 1} ({SIDES[side]})"
        lateral = d[1] if side == 0 else -d[1]
        g.add("step_limits", d[0], label + " length", Ref(Limit.STEP_X_LO), Ref(Limit.STEP_X_HI))
        g.add("step_limits", lateral, label + " width", Ref(Limit.STEP_Y_LO), Ref(Limit.STEP_Y_HI))
        g.add("step_limits", d[2], label + " height", Ref(Limit.STEP_Z_LO), Ref(Limit.STEP_Z_HI))
        on_ground = foothold[2] - height(foothold[0], foothold[1])
        g.add("terrain_contact", on_ground, label, 0.0, 0.0)
        x_lo, x_hi = Ref(Limit.REGION_X_LO, j), Ref(Limit.REGION_X_HI, j)
        y_lo, y_hi = Ref(Limit.REGION_Y_LO, j), Ref(Limit.REGION_Y_HI, j)
        g.add("foothold_regions", foothold[0], label + " x", x_lo, x_hi)
        g.add("foothold_regions", foothold[1], label + " y", y_lo, y_hi)
        if j == sym.sched.n_steps - 1:
            final_stance(sym, g, j, d)


def final_stance(sym: Symbols, g: Constraints, j: int, d: Any) -> None:
    """Block ``final_stance``: the last step (``j``) lands beside the other foot, level with
    it along x (``d``: its foothold less the other foot, m), so every walk ends with the feet
    side by side (bounds from :func:`slipplan.planner.guess.final_stance_bounds`)."""
    label = f"step {j + 1} ({sym.sched.step_sides[j]}) beside the other foot"
    g.add("final_stance", d[0], label, Ref(Limit.FINAL_X_LO), Ref(Limit.FINAL_X_HI))


def outputs(sym: Symbols, model: LegAxis, acc: list[Any]) -> casadi.Function:
    """``plan_outputs(x, p)``: COM, velocity, acceleration, per side the force (per kg), the
    CoP (world, m) and the yaw moment (per kg) at every knot (zero where the foot carries
    nothing), the footholds and normals, the phase durations and the required mu."""
    n = sym.n
    per_side: list[Any] = []
    names: list[str] = []
    for s, side in enumerate(SIDES):
        on = [bool(sym.sched.knot_foothold[k, s] >= 0) for k in range(n + 1)]
        zero3, zero1 = casadi.SX.zeros(3), casadi.SX.zeros(1)
        per_side += [
            casadi.horzcat(*[model.force(sym, k, s) if on[k] else zero3 for k in range(n + 1)]),
            casadi.horzcat(*[model.cop(sym, k, s) if on[k] else zero3 for k in range(n + 1)]),
            casadi.horzcat(*[model.yaw(sym, k, s) if on[k] else zero1 for k in range(n + 1)]),
        ]
        names += [f"{side}_force_per_kg", f"{side}_cop", f"{side}_yaw_per_kg"]
    durations = phase_durations(sym)
    rho = sym.v["required_mu"]
    return casadi.Function(
        "plan_outputs",
        [sym.x.vector(), sym.p.vector()],
        [
            sym.v["com"],
            sym.v["vel"],
            casadi.horzcat(*acc),
            *per_side,
            casadi.horzcat(*sym.feet),
            casadi.horzcat(*sym.normals),
            casadi.vertcat(*[durations[i] for i in range(len(sym.sched.phase_kinds))]),
            rho[0, 0] if rho is not None else casadi.SX(math.nan),
        ],
        ["x", "p"],
        ["com", "vel", "acc", *names, "feet", "normals", "durations", "required_mu_bound"],
    )
