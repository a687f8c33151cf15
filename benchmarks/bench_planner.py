"""Planner benchmark: solve time and iterations of every shipped problem, cold and warm, with
IPOPT and fatrop (or fastip), against a plain ``casadi.Opti`` + IPOPT formulation (MX symbols,
default options) of the flat problem under the leg-axis model, measured in the same run.

    .venv/bin/python benchmarks/bench_planner.py [--repeats 7] [--solvers ipopt fatrop fastip]
        [--knot-dt 0.04] [--problems flat_carpet flat_wood]

"cold" = a solve from the default initial guess with the solver already built (the build is
reported separately); "warm" = a re-solve of the problem with its goal moved by 1 cm, started
from the first solution's primal and dual values. Times are medians over ``--repeats`` runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

import casadi
import numpy as np

from slipplan.errors import SlipplanError
from slipplan.planner import build_nlp, solve
from slipplan.planner.build import SWING_LIFT_M
from slipplan.planner.cache import default_cache
from slipplan.planner.fastip import prepare
from slipplan.planner.solve import fast_cache, get_solver
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def median_ms(fn, repeats: int) -> tuple[float, object]:  # type: ignore[no-untyped-def]
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times), result


def median_plan(fn, repeats: int) -> tuple[float, float, object]:  # type: ignore[no-untyped-def]
    """Median wall time of ``fn()`` (solve + re-check + Plan, ms), median time of the NLP solver
    call alone (ms), and the last Plan."""
    walls, solver_s, plan = [], [], None
    for _ in range(repeats):
        start = time.perf_counter()
        plan = fn()
        walls.append(time.perf_counter() - start)
        solver_s.append(plan.timings["solve_s"])
    return 1e3 * statistics.median(walls), 1e3 * statistics.median(solver_s), plan


KNOT_DT_S: float | None = None  # --knot-dt: override every problem's knot spacing (s)


def load(path: Path):  # type: ignore[no-untyped-def]
    """The problem of ``path``, with ``--knot-dt`` applied."""
    problem = load_problem(path)
    if KNOT_DT_S is None:
        return problem
    return dataclasses.replace(
        problem, timing=dataclasses.replace(problem.timing, knot_dt_s=KNOT_DT_S)
    )


def leg_axis(problem):  # type: ignore[no-untyped-def]
    """``problem`` under the paper's leg-axis model with its objective (no friction term): the
    NLP that :func:`plain_opti` writes plainly."""
    weights = dataclasses.replace(problem.solver.weights, friction=None)
    return dataclasses.replace(
        problem,
        model=dataclasses.replace(problem.model, kind="leg_axis"),
        solver=dataclasses.replace(problem.solver, weights=weights),
    )


def bench_problem(
    path: Path, solver: str, repeats: int, model: str | None = None
) -> dict[str, object]:
    problem = load(path)
    if model == "leg_axis":
        problem = leg_axis(problem)
    problem = dataclasses.replace(problem, solver=dataclasses.replace(problem.solver, name=solver))
    default_cache().clear()
    start = time.perf_counter()
    nlp = build_nlp(problem)
    get_solver(nlp, warm=False)  # fastip: its IPOPT fallback
    if solver == "fastip":  # and its own casadi Functions
        prepare(fast_cache(nlp), nlp.structure.nlp)
    build_ms = 1e3 * (time.perf_counter() - start)
    row: dict[str, object] = {
        "problem": path.stem + (f" ({model})" if model else ""),
        "solver": solver,
        "build_ms": build_ms,
        "knots": nlp.schedule.n_intervals + 1,
    }
    try:
        cold_wall, cold_ms, first = median_plan(lambda: solve(nlp), repeats)
    except SlipplanError as exc:
        row["error"] = str(exc)
        return row
    moved = dataclasses.replace(
        problem,
        goal=dataclasses.replace(
            problem.goal, position_m=(problem.goal.position_m[0] + 0.01, problem.goal.position_m[1])
        ),
    )
    nlp2 = build_nlp(moved)
    get_solver(nlp2, warm=True)
    warm_wall, warm_ms, warm = median_plan(lambda: solve(nlp2, warm_start=first), repeats)
    row.update(
        cold_ms=cold_ms,
        cold_wall=cold_wall,
        cold_iter=first.iterations,  # type: ignore[attr-defined]
        warm_ms=warm_ms,
        warm_wall=warm_wall,
        warm_iter=warm.iterations,  # type: ignore[attr-defined]
        objective=first.objective,  # type: ignore[attr-defined]
    )
    return row


def plain_opti(path: Path, repeats: int) -> dict[str, object]:
    """The same leg-axis NLP written plainly with casadi.Opti (MX, default IPOPT options)."""
    opti, cost = plain_opti_problem(path)
    start = time.perf_counter()
    opti.solve()
    first_ms = 1e3 * (time.perf_counter() - start)
    ms, sol = median_ms(opti.solve, repeats)
    return {
        "first_ms": first_ms,
        "problem": path.stem + " (plain Opti, MX)",
        "solver": "ipopt",
        "cold_ms": ms,
        "cold_iter": sol.stats()["iter_count"],
        "objective": float(sol.value(cost)),
    }


def plain_opti_problem(path: Path) -> tuple[casadi.Opti, casadi.MX]:
    """The plain-Opti baseline's ``Opti`` (solver set, not yet solved) and its objective."""
    problem = leg_axis(load(path))
    nlp = build_nlp(problem)
    sched, xl, pl = nlp.schedule, nlp.structure.x, nlp.structure.p
    par = {name: pl.get(nlp.p, name) for name in pl.shapes}
    g0 = float(par["gravity"][0, 0])
    n, n_steps = sched.n_intervals, sched.n_steps
    opti = casadi.Opti()
    com, vel = opti.variable(3, n + 1), opti.variable(3, n + 1)
    w, steps = opti.variable(2, n), opti.variable(3, n_steps)
    feet = [casadi.MX(par["start_feet"][:, 0]), casadi.MX(par["start_feet"][:, 1])]
    feet += [steps[:, j] for j in range(n_steps)]
    dts = sched.phase_durations(problem.timing) / np.array(sched.phase_knots)
    dt = np.repeat(dts, sched.phase_knots)
    mu = par["mu"].ravel() / problem.model.safety_factor
    h_nom = problem.nominal_com_height_m
    wts = par["weights"].ravel()
    robot = problem.robot
    offsets = robot.hip_offsets()
    up = np.array([0.0, 0.0, robot.ankle_height_m])  # flat: the ankle straight above the sole
    lift = np.array([0.0, 0.0, SWING_LIFT_M])
    roll_tan = np.tan(robot.leg_roll_max_rad) if robot.leg_roll_max_rad is not None else None

    def tilt_ok(k: int, s: int, ankle: casadi.MX) -> None:
        hip_ankle = com[:, k] + offsets[s] - ankle
        opti.subject_to(hip_ankle[1] <= roll_tan * hip_ankle[2])
        opti.subject_to(-hip_ankle[1] <= roll_tan * hip_ankle[2])

    acc, cost = [], 0
    for k in range(n + 1):
        a = casadi.MX(np.array([0.0, 0.0, -g0]))
        stance = [
            (s, int(sched.knot_foothold[k, s])) for s in (0, 1) if sched.knot_foothold[k, s] >= 0
        ]
        for s, fh in stance:
            leg = com[:, k] - feet[fh]
            if k < n:
                a = a + w[s, k] * leg
                opti.subject_to(w[s, k] >= 0)
            hip_ankle = com[:, k] + offsets[s] - feet[fh] - up
            opti.subject_to(
                opti.bounded(robot.leg_min_m**2, casadi.sumsqr(hip_ankle), robot.leg_max_m**2)
            )
            if roll_tan is not None:
                tilt_ok(k, s, feet[fh] + up)
            opti.subject_to(leg[2] >= 0)
            opti.subject_to(mu[fh] ** 2 * leg[2] ** 2 - leg[0] ** 2 - leg[1] ** 2 >= 0)
        for s in (0, 1):
            if k < n and sched.knot_foothold[k, s] < 0:
                opti.subject_to(w[s, k] == 0)
            if roll_tan is not None and sched.knot_foothold[k, s] < 0:  # swing: both ends
                before, after = sched.knot_foothold[: k + 1, s], sched.knot_foothold[k:, s]
                tilt_ok(k, s, feet[int(before[before >= 0][-1])] + up + lift)
                tilt_ok(k, s, feet[int(after[after >= 0][0])] + up + lift)
        acc.append(a if k < n else acc[n - 1])
        if k < n:
            z_feet = sum(feet[fh][2] for _, fh in stance) / len(stance)
            cost += wts[1] * dt[k] * casadi.sumsqr(a) / g0**2
            cost += wts[3] * dt[k] * ((com[2, k] - z_feet - h_nom) / h_nom) ** 2
    for k in range(n):
        opti.subject_to(com[:, k + 1] == com[:, k] + vel[:, k] * dt[k] + acc[k] * dt[k] ** 2 / 2)
        opti.subject_to(vel[:, k + 1] == vel[:, k] + acc[k] * dt[k])
        if k + 1 < n:
            cost += wts[2] * casadi.sumsqr(acc[k + 1] - acc[k]) / g0**2
    lim = problem.limits
    for j in range(n_steps):
        side = 0 if sched.step_sides[j] == "left" else 1
        landing = int(np.flatnonzero(sched.knot_foothold[:, side] == 2 + j)[0])
        d = steps[:, j] - feet[int(sched.knot_foothold[landing, 1 - side])]
        opti.subject_to(opti.bounded(-lim.length_back_m, d[0], lim.length_max_m))
        opti.subject_to(
            opti.bounded(lim.width_min_m, d[1] if side == 0 else -d[1], lim.width_max_m)
        )
        opti.subject_to(steps[2, j] == 0.0)
        if j == n_steps - 1:  # final_stance (level ground): the feet end side by side
            opti.subject_to(d[0] == 0.0)
    if robot.com_speed_max_mps is not None:
        speed = np.asarray(robot.com_speed_max_mps)
        for i in range(3):
            opti.subject_to(opti.bounded(-speed[i], vel[i, :], speed[i]))
    opti.subject_to(com[:, 0] == par["com0"].ravel())
    opti.subject_to(vel[:, 0] == 0)
    opti.subject_to(vel[:, n] == 0)
    opti.subject_to(acc[n - 1] == 0)
    cost += wts[0] * casadi.sumsqr(com[:2, n] - par["goal"].ravel())
    opti.minimize(cost)
    for sym, name in ((com, "com"), (vel, "vel"), (w, "force"), (steps, "footholds")):
        opti.set_initial(sym, xl.get(nlp.x0, name))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    return opti, cost


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--solvers", nargs="+", default=["ipopt", "fatrop"])
    parser.add_argument("--knot-dt", type=float, default=None, help="knot spacing override (s)")
    parser.add_argument("--problems", nargs="+", default=None, help="problem stems (default all)")
    args = parser.parse_args()
    global KNOT_DT_S
    KNOT_DT_S = args.knot_dt
    paths = sorted(PROBLEMS.glob("*.toml"))  # the feasible ones; problems/infeasible/ apart
    if args.problems:
        paths = [p for p in paths if p.stem in args.problems]
    dt = "each problem's" if KNOT_DT_S is None else f"{KNOT_DT_S:g} s"
    print(f"casadi {casadi.__version__}; medians of {args.repeats} runs; knot_dt {dt}\n")
    print(
        "| problem | solver | knots | build ms | cold ms | cold iter | warm ms | warm iter "
        "| cold / warm ms incl. re-check |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for solver in args.solvers:
        for path in paths:
            r = bench_problem(path, solver, args.repeats)
            if "error" in r:
                print(
                    f"| {r['problem']} | {solver} | {r['knots']} | {r['build_ms']:.0f} | "
                    f"failed: {r['error'][:80]} | | | |"
                )
                continue
            print(
                f"| {r['problem']} | {solver} | {r['knots']} | {r['build_ms']:.0f} | "
                f"{r['cold_ms']:.1f} | {r['cold_iter']} | {r['warm_ms']:.1f} | "
                f"{r['warm_iter']} | {r['cold_wall']:.1f} / {r['warm_wall']:.1f} |"
            )
    # the baseline is the leg-axis NLP: slipplan's leg-axis solve of it, in the same run
    ours = bench_problem(PROBLEMS / "flat_carpet.toml", "ipopt", args.repeats, "leg_axis")
    print(
        f"| {ours['problem']} | ipopt | {ours['knots']} | {ours['build_ms']:.0f} | "
        f"{ours['cold_ms']:.1f} | {ours['cold_iter']} | {ours['warm_ms']:.1f} | "
        f"{ours['warm_iter']} | {ours['cold_wall']:.1f} / {ours['warm_wall']:.1f} |"
    )
    plain = plain_opti(PROBLEMS / "flat_carpet.toml", max(3, args.repeats // 2))
    print(
        f"| {plain['problem']} | ipopt | | {plain['first_ms']:.0f} (first solve) | "
        f"{plain['cold_ms']:.1f} | {plain['cold_iter']} | | | |"
    )
    flat_cold = float(ours["cold_ms"])  # type: ignore[arg-type]
    print(
        f"\nspeed-up of the cached SX formulation over plain Opti (flat_carpet, leg-axis, IPOPT, "
        f"cold solver call): {plain['cold_ms'] / flat_cold:.1f}x on repeated solves, "
        f"{plain['first_ms'] / flat_cold:.1f}x against Opti's first solve (which builds); "
        f"objectives {plain['objective']:.6g} (Opti) and {ours['objective']:.6g}"
    )


if __name__ == "__main__":
    main()
