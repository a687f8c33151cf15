"""The numbers of one problem's NLP: initial guess, bounds, parameters, foothold regions and mu.

Initial guess: footholds along the line from the start stance to the goal, keeping each side's
lateral offset: the steps share the distance evenly, each no longer than a safe stride for the
lowest mu near it (the paper's conclusion: shorter steps on lower mu), the first step stays
level with the other foot (it starts the motion) and the last step closes the stance side by
side; on the terrain, moved into the nearest foothold region; the COM moves
linearly in time from its start to the goal at the nominal height above the stance feet; the
forces carry the weight, shared by the stance feet.

Foothold regions and mu (conservative, documented in the README): each foothold must stay in
the square of half-size ``solver.foothold_search_m`` around its guess, intersected with the
terrain's foothold region (stair tread) nearest to that guess. Its mu is the friction map's
:meth:`~slipplan.terrain.FrictionMap.min_mu_within` over the disc that covers that square, so
wherever the foothold lands inside its square the true mu is at least the one planned with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from slipplan.errors import ParameterError, PlanInfeasible
from slipplan.model.sole_friction import disc_radius_m
from slipplan.planner.contact_model import UNBOUNDED, contact_model
from slipplan.planner.layout import Limit
from slipplan.planner.symbols import WEIGHT_NAMES
from slipplan.problem import Problem

if TYPE_CHECKING:
    from slipplan.planner.structure import Structure

#: How far inside a bounded foothold region the NLP keeps a foothold (m).
_INSIDE_M = 1e-6

#: Least normal force of a free (cone-model) contact force, as a fraction of the weight. With
#: it, the squared cone at tolerance ``tol`` bounds the utilisation by
#: ``sqrt(1 + tol / (mu * MIN_NORMAL_FORCE)**2) / safety_factor``, below 1 for tol <= 1e-6.
MIN_NORMAL_FORCE = 0.02


@dataclass(frozen=True)
class Numbers:
    """Numeric data of one NLP."""

    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    p: np.ndarray
    bounds: dict[Limit, np.ndarray]
    foothold_mu: np.ndarray


def start_feet(problem: Problem) -> np.ndarray:
    """Start feet (x, y, z), shape (2, 3) (left, right), m."""
    xy = np.array([problem.start.left_m, problem.start.right_m], dtype=float)
    z = problem.terrain.height(xy[:, 0], xy[:, 1])
    return np.column_stack([xy, z])


def start_com(problem: Problem) -> np.ndarray:
    """Initial COM (m): given, or above the feet's midpoint at the nominal height."""
    if problem.start.com_m is not None:
        return np.asarray(problem.start.com_m, dtype=float)
    mid = start_feet(problem).mean(axis=0)
    return mid + np.array([0.0, 0.0, problem.nominal_com_height_m])


def _region_box(problem: Problem, x: float, y: float) -> tuple[float, ...]:
    """Search box (x_lo, x_hi, y_lo, y_hi) around the guess ``(x, y)`` moved into the nearest
    foothold region, clipped to that region, and the moved guess (gx, gy)."""
    best: tuple[float, float, float, Any] | None = None
    for box in problem.terrain.foothold_regions():
        cx = min(max(x, box.x_min_m), box.x_max_m)
        cy = min(max(y, box.y_min_m), box.y_max_m)
        dist = math.hypot(cx - x, cy - y)
        if best is None or dist < best[0]:
            best = (dist, cx, cy, box)
    if best is None:
        raise PlanInfeasible("precheck", "foothold_regions", "the terrain has no foothold region")
    _, gx, gy, box = best
    # The whole foot stays on a bounded region (a stair tread): its heel behind, its toe ahead
    # of the sole point; a hair inside, so the re-check's closed boxes contain the bound. Up to
    # limits.heel_overhang_m of the heel may hang over the back edge where the terrain behind
    # the region is nowhere higher than the tread (stairs up; down stairs' risers are solid).
    heel, toe = problem.robot.foot_extent_m
    overhang = problem.limits.heel_overhang_m
    if overhang > heel:
        raise ParameterError("limits.heel_overhang_m", overhang, f"[0, {heel:g}] m (the heel)")
    if overhang > 0.0 and math.isfinite(box.x_min_m):
        # sampled every 0.5 mm or closer, ends included (treads are >= 2 edge margins deep)
        behind = np.linspace(box.x_min_m - overhang, box.x_min_m, math.ceil(overhang / 5e-4) + 1)
        if box.z_m is None or np.max(problem.terrain.height(behind, gy)) > box.z_m:
            overhang = 0.0
    box_lo = (
        box.x_min_m + heel - overhang + _INSIDE_M if math.isfinite(box.x_min_m) else box.x_min_m
    )
    box_hi = box.x_max_m - toe - _INSIDE_M if math.isfinite(box.x_max_m) else box.x_max_m
    if box_lo > box_hi:
        raise PlanInfeasible(
            "precheck",
            "foothold_regions",
            f"the foothold region x in [{box.x_min_m:g}, {box.x_max_m:g}] m is shorter than "
            f"the foot on it ({heel - overhang + toe:g} m)",
        )
    gx = min(max(gx, box_lo), box_hi)
    y_lo_box = box.y_min_m + _INSIDE_M if math.isfinite(box.y_min_m) else box.y_min_m
    y_hi_box = box.y_max_m - _INSIDE_M if math.isfinite(box.y_max_m) else box.y_max_m
    half = problem.solver.foothold_search_m if problem.friction.patches else math.inf
    x_lo, x_hi = max(gx - half, box_lo), min(gx + half, box_hi)
    y_lo, y_hi = max(gy - half, y_lo_box), min(gy + half, y_hi_box)
    return x_lo, x_hi, y_lo, y_hi, gx, gy


def safe_stride_m(problem: Problem, xy_m: np.ndarray) -> float:
    """A step length (m) for the guess near ``xy_m``: within the step limits and, from the
    paper's conclusion, short enough for the lowest mu within 0.1 m (double support with the
    COM midway at its nominal height h above the soles: reach ``2 h mu / safety``, less the
    stance width)."""
    feet0 = start_feet(problem)
    mu = float(problem.friction.min_mu_within(xy_m[0], xy_m[1], 0.1))
    h = problem.nominal_com_height_m
    width = float(abs(feet0[0, 1] - feet0[1, 1]))
    reach = 2.0 * h * mu / problem.model.safety_factor
    length = math.sqrt(max(reach**2 - width**2, 0.0))
    return max(min(0.8 * problem.limits.length_max_m, 0.8 * length), 0.01)


def _progress(problem: Problem, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each step's foothold along the start -> goal line (m), and that line's unit
    vector. The first step (of three or more) stays level with the other foot, the next ones
    share the distance evenly, each no longer than the safe stride where it lands, and the last
    step closes the stance side by side."""
    feet0 = start_feet(problem)
    mid0 = feet0[:, :2].mean(axis=0)
    travel = np.asarray(problem.goal.position_m, dtype=float) - mid0
    total = float(np.linalg.norm(travel))
    unit = travel / total if total > 0 else np.array([1.0, 0.0])
    s = np.zeros(n_steps)
    done = 0.0
    for j in range(n_steps):
        left = n_steps - 1 - j  # steps still to come after this one
        if j == 0 and n_steps >= 3:
            # At rest above point feet that push along the legs, the COM can only start moving
            # forward once a foot is behind it: the first step stays beside the other foot.
            continue
        if left == 0:
            s[j] = done
            break
        share = (total - done) / left
        s[j] = done + min(share, safe_stride_m(problem, mid0 + unit * (done + 0.5 * share)))
        done = s[j]
    return s, unit


def initial_guess(problem: Problem, structure: Structure) -> Numbers:
    """Initial guess, bounds and parameters of ``problem`` for ``structure``."""
    sched = structure.schedule
    xl, pl = structure.x, structure.p
    n = sched.n_intervals
    robot = problem.robot
    g0 = robot.gravity_mps2
    h_nom = problem.nominal_com_height_m
    feet0 = start_feet(problem)
    com0 = start_com(problem)
    goal = np.asarray(problem.goal.position_m, dtype=float)
    n_steps = sched.n_steps

    # --------------------------------------------------------------- footholds
    progress, unit = _progress(problem, n_steps)
    feet = np.zeros((sched.n_footholds, 3))
    feet[:2] = feet0
    boxes = np.zeros((n_steps, 4))
    for j in range(n_steps):
        side = 0 if sched.step_sides[j] == "left" else 1
        x, y = feet0[side, :2] + progress[j] * unit
        x_lo, x_hi, y_lo, y_hi, gx, gy = _region_box(problem, float(x), float(y))
        boxes[j] = (x_lo, x_hi, y_lo, y_hi)
        feet[2 + j, :2] = (gx, gy)
    feet[2:, 2] = problem.terrain.height(feet[2:, 0], feet[2:, 1])
    radius = problem.solver.foothold_search_m * math.sqrt(2.0)
    mu = np.empty(sched.n_footholds)
    mu[:2] = problem.friction.min_mu_within(feet0[:, 0], feet0[:, 1], 0.0)
    if n_steps:
        mu[2:] = problem.friction.min_mu_within(feet[2:, 0], feet[2:, 1], radius)

    # ------------------------------------------------------------- COM and forces
    durations = sched.phase_durations(problem.timing)
    times = sched.knot_times(durations)
    frac_t = times / times[-1]
    com = np.zeros((3, n + 1))
    target = feet[-2:, :2].mean(axis=0) if n_steps else goal
    com[:2] = com0[:2, None] + frac_t[None, :] * (target - com0[:2])[:, None]
    stance_z = np.array(
        [feet[[fh for fh in sched.knot_foothold[k] if fh >= 0], 2].mean() for k in range(n + 1)]
    )
    com[2] = stance_z + h_nom
    com[2, 0] = com0[2]
    vel = np.zeros((3, n + 1))
    vel[:, 1:-1] = (com[:, 2:] - com[:, :-2]) / (times[2:] - times[:-2])
    vel[:, 0] = problem.start.com_vel_mps
    x0, lbx, ubx = xl.zeros(), xl.zeros() - UNBOUNDED, xl.zeros() + UNBOUNDED
    xl.set(x0, "com", com)
    xl.set(x0, "vel", vel)
    if robot.com_speed_max_mps is not None:
        speed = np.asarray(robot.com_speed_max_mps)[:, None]
        xl.set(lbx, "vel", np.broadcast_to(-speed, (3, n + 1)))
        xl.set(ubx, "vel", np.broadcast_to(speed, (3, n + 1)))
    model = contact_model(str(problem.model.kind))
    for name, (value, lo, hi) in model.guess(problem, sched).items():
        xl.set(x0, name, value)
        xl.set(lbx, name, lo)
        xl.set(ubx, name, hi)
    if n_steps:
        xl.set(x0, "footholds", feet[2:].T)
    if xl.has("durations"):
        t = problem.timing
        kinds = sched.phase_kinds
        xl.set(x0, "durations", durations)
        xl.set(lbx, "durations", [getattr(t, f"{_kind(k)}_min_s") for k in kinds])
        xl.set(ubx, "durations", [getattr(t, f"{_kind(k)}_max_s") for k in kinds])
    if xl.has("foot_state"):  # staged layout: each foot's last foothold, carried in the air
        carried = np.maximum.accumulate(
            np.where(sched.knot_foothold >= 0, sched.knot_foothold, 0), axis=0
        )
        xl.set(x0, "foot_state", np.vstack([feet[carried[:, 0]].T, feet[carried[:, 1]].T]))
        # the foothold at or after each knot (indices grow along a side): the current one in
        # stance, the next one in a swing
        later = np.where(sched.knot_foothold >= 0, sched.knot_foothold, sched.n_footholds)
        aim = np.minimum.accumulate(later[::-1], axis=0)[::-1]
        xl.set(x0, "target_state", np.vstack([feet[aim[:, 0]].T, feet[aim[:, 1]].T]))
    if xl.has("margin"):
        xl.set(x0, "margin", 0.0)
        xl.set(lbx, "margin", 0.0)
        xl.set(ubx, "margin", 0.99)
    if xl.has("required_mu"):  # the friction the plan needs, at most what the cones allow
        xl.set(x0, "required_mu", float(mu.max()) / problem.model.safety_factor)
        xl.set(lbx, "required_mu", 0.0)
        if not problem.friction.patches and not xl.has("margin"):  # Symbols.rho_only
            xl.set(ubx, "required_mu", float(mu.max()) / problem.model.safety_factor)

    # -------------------------------------------------------------- parameters
    p = pl.zeros()
    w = problem.solver.weights
    pl.set(p, "start_feet", feet0.T)
    pl.set(p, "start_normals", problem.terrain.normal(feet0[:, 0], feet0[:, 1]).T)
    pl.set(p, "mu", mu)
    pl.set(p, "com0", com0)
    pl.set(p, "vel0", np.asarray(problem.start.com_vel_mps, dtype=float))
    pl.set(p, "goal", goal)
    pl.set(p, "weights", [getattr(w, name) for name in WEIGHT_NAMES])
    pl.set(p, "gravity", g0)
    pl.set(p, "hip_offset", np.asarray(robot.hip_offset_m))
    pl.set(p, "ankle_height", robot.ankle_height_m)
    roll = robot.leg_roll_max_rad
    pl.set(p, "leg_roll_tan", math.tan(roll) if roll is not None else 0.0)
    pl.set(p, "leg_scale", robot.leg_max_m)
    pl.set(p, "com_height", h_nom)
    pl.set(p, "safety_factor", problem.model.safety_factor)
    pl.set(p, "durations", durations)
    pl.set(p, "torsion_radius", disc_radius_m(problem.model.cop_margin_m))

    lim = problem.limits
    bounds = {
        Limit.LEG_MIN_SQ: np.array([(robot.leg_min_m / robot.leg_max_m) ** 2]),
        Limit.LEG_MAX_SQ: np.array([1.0]),
        Limit.MIN_NORMAL_FORCE: np.array([MIN_NORMAL_FORCE]),
        Limit.STEP_X_LO: np.array([-lim.length_back_m]),
        Limit.STEP_X_HI: np.array([lim.length_max_m]),
        Limit.STEP_Y_LO: np.array([lim.width_min_m]),
        Limit.STEP_Y_HI: np.array([lim.width_max_m]),
        Limit.STEP_Z_LO: np.array([-lim.height_max_m]),
        Limit.STEP_Z_HI: np.array([lim.height_max_m]),
        Limit.REGION_X_LO: boxes[:, 0],
        Limit.REGION_X_HI: boxes[:, 1],
        Limit.REGION_Y_LO: boxes[:, 2],
        Limit.REGION_Y_HI: boxes[:, 3],
        **final_stance_bounds(problem),
    }
    return Numbers(x0, lbx, ubx, p, bounds, mu)


def final_stance_bounds(problem: Problem) -> dict[Limit, np.ndarray]:
    """Where the last step may land along x relative to the other foot (m): level with it
    (the feet side by side), but on terrain with bounded foothold regions (stair treads),
    where each step's tread is fixed by the guess, within the step limits: ending side by
    side there made the leg-axis walk of ``stairs_2cm`` (whose first and last steps stay in
    place) land the second foot 12 cm ahead of the first on the top tread, a 25 cm swing past
    NAO's swing reach."""
    regions = problem.terrain.foothold_regions()
    # treads: more than one region (a height map's single region is only its domain)
    bounded = len(regions) > 1 and any(
        math.isfinite(box.x_min_m) or math.isfinite(box.x_max_m) for box in regions
    )
    lim = problem.limits
    lo, hi = (-lim.length_back_m, lim.length_max_m) if bounded else (0.0, 0.0)
    return {Limit.FINAL_X_LO: np.array([lo]), Limit.FINAL_X_HI: np.array([hi])}


def _kind(kind: str) -> str:
    return "single_support" if kind == "ss" else "double_support"
