"""Turn a solver solution into a :class:`~slipplan.planner.result.Plan`; re-check it independently.

The re-check does not trust the NLP's constraints: it recomputes, from the plan's numbers and
the problem, the dynamics (exact integration), the footholds' heights and regions, the leg
lengths and sideways tilts (hip = COM + hip offset, ankle = foothold + ankle height along the
normal), and every
contact with the foundation's classifier
(:func:`slipplan.model.stance.check_stance` for the leg-axis model,
:func:`slipplan.model.contact.classify_contact` for the forces of both models), using the **true**
mu and normal of the terrain under each foot. Any failure raises
:class:`~slipplan.errors.SolverFailed` naming the block; a Plan that slips is never returned.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from slipplan.errors import SolverFailed
from slipplan.model.contact import ContactState, classify_contact
from slipplan.model.stance import check_stance
from slipplan.planner.guess import start_com
from slipplan.planner.result import Foothold, Plan, SolverState
from slipplan.problem import SIDES

#: Absolute tolerances of the re-check (m, m/s, and relative force balance).
POSITION_TOL_M = 1e-5
VELOCITY_TOL_MPS = 1e-4
FORCE_RTOL = 1e-6
#: A residual of an NLP block above this fails the plan (the solver's own tolerance is finer).
BLOCK_TOL = 1e-4


def _fail(block: str, detail: str) -> SolverFailed:
    return SolverFailed("recheck_failed", block, detail)


def assemble_plan(nlp: Any, state: SolverState, **fields: Any) -> Plan:
    """Build the plan of ``nlp`` at ``state.x`` and re-check it (raises on any failure)."""
    start = time.perf_counter()
    problem = nlp.problem
    sched = nlp.schedule
    # The outputs by their names in build.py's plan_outputs function, not their positions.
    out = nlp.structure.outputs(x=state.x, p=nlp.p)
    com, vel, acc = (np.asarray(out[name]).T for name in ("com", "vel", "acc"))
    per_kg = [np.asarray(out[f"{side}_force_per_kg"]).T for side in SIDES]
    feet = np.asarray(out["feet"]).T
    durations = np.asarray(out["durations"]).ravel()
    times = sched.knot_times(durations)
    mass = problem.robot.mass_kg
    forces = {side: mass * per_kg[s] for s, side in enumerate(SIDES)}

    bad = {b: r for b, r in fields["residuals"].items() if r > BLOCK_TOL}
    if bad:
        block = max(bad, key=bad.__getitem__)
        raise _fail(block, f"residual {bad[block]:.3g} at the solver's solution")

    # Footholds on the terrain, in its regions; true mu and normal.
    true_z = problem.terrain.height(feet[:, 0], feet[:, 1])
    if np.max(np.abs(true_z - feet[:, 2])) > POSITION_TOL_M:
        raise _fail("terrain_contact", "a foothold is off the terrain surface")
    inside = np.zeros(len(feet), dtype=bool)
    for box in problem.terrain.foothold_regions():
        inside |= box.contains(feet[:, 0], feet[:, 1])
    if not inside[2:].all():
        j = int(np.flatnonzero(~inside[2:])[0])
        raise _fail("foothold_regions", f"step {j + 1} lands outside every foothold region")
    mu = problem.friction.mu(feet[:, 0], feet[:, 1])
    normals = problem.terrain.normal(feet[:, 0], feet[:, 1])
    if np.any(nlp.foothold_mu > mu + 1e-12):
        raise _fail("friction_cone", "a foothold left the region its mu was taken from")

    # Dynamics: exact integration of the piecewise-constant acceleration.
    dt = np.diff(times)[:, None]
    c_pred = com[:-1] + vel[:-1] * dt + 0.5 * acc[:-1] * dt**2
    v_pred = vel[:-1] + acc[:-1] * dt
    if (
        np.max(np.abs(c_pred - com[1:])) > POSITION_TOL_M
        or np.max(np.abs(v_pred - vel[1:])) > VELOCITY_TOL_MPS
    ):
        raise _fail("dynamics", "the COM does not follow its accelerations")
    initial = (start_com(problem), np.asarray(problem.start.com_vel_mps, dtype=float))
    if np.max(np.abs(com[0] - initial[0])) > POSITION_TOL_M or (
        np.max(np.abs(vel[0] - initial[1])) > VELOCITY_TOL_MPS
    ):
        raise _fail("boundary", "the plan does not start at the start COM and velocity")
    total = forces["left"] + forces["right"]
    weight = mass * problem.robot.gravity_mps2
    newton = total - mass * (acc + np.array([0.0, 0.0, problem.robot.gravity_mps2]))
    if np.max(np.abs(newton)) > FORCE_RTOL * weight:
        raise _fail("dynamics", "the contact forces do not produce the COM acceleration")

    utilisation = {side: np.full(len(times), np.nan) for side in SIDES}
    robot = problem.robot
    offsets = robot.hip_offsets()
    touched = sched.contact_foothold  # the feet on the ground, lift-off instants included
    for s, side in enumerate(SIDES):
        knots = np.flatnonzero(touched[:, s] >= 0)
        fh = touched[knots, s]
        hip = com[knots] + offsets[s]
        ankle = feet[fh] + robot.ankle_height_m * normals[fh]
        length = np.linalg.norm(hip - ankle, axis=1)
        if np.any(length < robot.leg_min_m - POSITION_TOL_M) or np.any(
            length > robot.leg_max_m + POSITION_TOL_M
        ):
            k = int(
                knots[np.argmax(np.abs(length - length.clip(robot.leg_min_m, robot.leg_max_m)))]
            )
            raise _fail("leg_length", f"{side} leg out of range at t={times[k]:.3f} s")
        if robot.leg_roll_max_rad is not None:
            tilt = np.abs(hip[:, 1] - ankle[:, 1]) - np.tan(robot.leg_roll_max_rad) * (
                hip[:, 2] - ankle[:, 2]
            )
            if np.any(tilt > POSITION_TOL_M):
                k = int(knots[np.argmax(tilt)])
                raise _fail("leg_roll", f"{side} leg tilted sideways too far at t={times[k]:.3f} s")
        contact = classify_contact(
            np.zeros(len(knots)),
            np.zeros((len(knots), 3)),
            forces[side][knots],
            mu[fh],
            normals[fh],
        )
        if np.any(contact.state == ContactState.SLIP):
            k = int(knots[np.flatnonzero(contact.state == ContactState.SLIP)[0]])
            raise _fail("friction_cone", f"{side} foot slips at t={times[k]:.3f} s (classifier)")
        loaded = np.linalg.norm(forces[side][knots], axis=1) > FORCE_RTOL * weight
        utilisation[side][knots] = np.where(loaded, contact.utilisation, 0.0)

    if problem.model.kind == "leg_axis":
        _check_leg_axis(problem, sched, com, acc, feet, mu, normals, forces, utilisation, times)

    footholds = tuple(
        Foothold(
            side=sched.foothold_side(i),
            position_m=tuple(float(v) for v in feet[i]),  # type: ignore[arg-type]
            mu=float(mu[i]),
            normal=tuple(float(v) for v in normals[i]),  # type: ignore[arg-type]
            t_start_s=sched.contact_interval(i, times)[0],
            t_end_s=sched.contact_interval(i, times)[1],
        )
        for i in range(sched.n_footholds)
    )
    timings = dict(fields.pop("timings"), recheck_s=time.perf_counter() - start)
    goal_error = float(np.linalg.norm(com[-1, :2] - np.asarray(problem.goal.position_m)))
    return Plan(
        goal_error_m=goal_error,
        goal_tolerance_m=float(problem.goal.tolerance_m),
        times_s=times,
        com_m=com,
        com_vel_mps=vel,
        com_acc_mps2=acc,
        footholds=footholds,
        forces_n=forces,
        utilisation=utilisation,
        timings=timings,
        problem=problem,
        solver_state=state,
        **fields,
    )


def _check_leg_axis(
    problem: Any,
    sched: Any,
    com: np.ndarray,
    acc: np.ndarray,
    feet: np.ndarray,
    mu: np.ndarray,
    normals: np.ndarray,
    forces: dict[str, np.ndarray],
    utilisation: dict[str, np.ndarray],
    times: np.ndarray,
) -> None:
    """The paper's stick condition (eq. 15) with check_stance at every knot, both stances, with
    the feet on the ground (a foot at its lift-off instant is down and carries nothing)."""
    weight = problem.robot.weight_n
    touched = sched.contact_foothold
    for count in (1, 2):
        knots = np.flatnonzero((touched >= 0).sum(axis=1) == count)
        if knots.size == 0:
            continue
        cols = [s for s in (0, 1)]
        fh = touched[knots]
        sides = np.array([[s for s in cols if row[s] >= 0] for row in fh])
        idx = np.take_along_axis(fh, sides, axis=1)
        check = check_stance(
            feet[idx],
            com[knots],
            mu[idx],
            normals[idx],
            robot=problem.robot,
            com_acc_mps2=acc[knots],
        )
        if not np.all(check.stick):
            r, c = np.argwhere(~check.stick)[0]
            raise _fail(
                "friction_cone",
                f"{SIDES[sides[r, c]]} foot slips at t={times[knots[r]]:.3f} s (check_stance: "
                f"leg {np.degrees(check.angle_to_normal_rad[r, c]):.2f} deg from the normal, "
                f"friction angle {np.degrees(np.arctan(mu[idx[r, c]])):.2f} deg)",
            )
        if np.max(check.residual_n) > FORCE_RTOL * weight * 10:
            raise _fail("unilateral", "the legs cannot carry the load along their axes")
        ours = np.stack(
            [forces[SIDES[s]][k] for k, row in zip(knots, sides, strict=True) for s in row]
        )
        if np.max(np.abs(ours - check.force_n.reshape(-1, 3))) > 1e-4 * weight:
            raise _fail("unilateral", "leg forces differ from check_stance's force balance")
        for r, k in enumerate(knots):
            for c, s in enumerate(sides[r]):
                utilisation[SIDES[s]][k] = check.utilisation[r, c]
