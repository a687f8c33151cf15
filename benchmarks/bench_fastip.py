"""The fast solve path (``[solver] name = "fastip"``) against IPOPT, fatrop and the plain
``casadi.Opti`` baseline, all measured in the same run (issue 14, item 3).

    .venv/bin/python benchmarks/bench_fastip.py [--repeats 7] [--problems flat_wood ...]
        [--solvers ipopt fastip fatrop] [--no-opti] [--profile]

For each problem (as shipped: its own knots and contact model) and solver: "cold" = the solve
from the default initial guess with everything built beforehand (IPOPT/fatrop: the nlpsol;
fastip: its casadi Functions and KKT pattern, built by one untimed solve); "warm" = a re-solve
with the goal moved 1 cm from that cold plan (its primal-dual solution). Times are the
solver's own (``Plan.timings["solve_s"]``, fastip's fallback included when it runs), medians of
``--repeats`` interleaved rounds (each round: every row's cold solve and warm re-solve, then
one solve of the baseline), so that a change of this shared machine's load hits every row
alike; "fallback" says whether IPOPT had to finish the solve. Plan quality: the goal error, the
largest friction utilisation the re-check finds (the margin is one minus it), the objective.
The plain-Opti baseline is ``bench_planner.plain_opti_problem`` on flat_wood, the paper's
leg-axis NLP written plainly (MX symbols, default IPOPT options; its objective agrees with
slipplan's leg-axis flat_wood to about 1e-4): the ratios are given for flat_wood as shipped
(NAO's wrench default, a larger NLP) and under leg-axis (the script's NLP), same run.
``--profile``: where fastip's cold solves
of the first problem spend their time, per iteration (cProfile, so every share is a little
inflated by the profiler), instead of the tables.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import pstats
import statistics
import time
from pathlib import Path

import casadi
from bench_planner import leg_axis, plain_opti_problem

from slipplan.planner import Plan, build_nlp, solve
from slipplan.planner.solve import get_solver
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _named(problem, solver: str):  # type: ignore[no-untyped-def]
    return dataclasses.replace(problem, solver=dataclasses.replace(problem.solver, name=solver))


def _moved(problem):  # type: ignore[no-untyped-def]
    x, y = problem.goal.position_m
    return dataclasses.replace(
        problem, goal=dataclasses.replace(problem.goal, position_m=(x + 0.01, y))
    )


class Job:
    """One problem and solver, built and solved once untimed; :meth:`round` times one cold
    solve and one warm re-solve (the goal moved 1 cm, from this round's cold plan)."""

    def __init__(self, path: Path, solver: str, legaxis: bool = False) -> None:
        problem = _named(load_problem(path), solver)
        if legaxis:
            problem = leg_axis(problem)
        self.name = path.stem + (" (leg-axis)" if legaxis else "")
        self.solver = solver
        self.nlp, self.moved = build_nlp(problem), build_nlp(_moved(problem))
        if solver == "fastip":
            solve(self.nlp)  # generates its Functions and KKT pattern (once per structure)
        else:
            get_solver(self.nlp, warm=False)
            get_solver(self.moved, warm=True)
        self.cold: list[Plan] = []
        self.warm: list[Plan] = []

    def round(self) -> None:
        self.cold.append(solve(self.nlp))
        self.warm.append(solve(self.moved, warm_start=self.cold[-1]))

    def row(self) -> dict[str, object]:
        first, warm = self.cold[-1], self.warm[-1]
        return {
            "problem": self.name,
            "solver": self.solver,
            "knots": self.nlp.schedule.n_intervals + 1,
            "cold_ms": 1e3 * statistics.median(p.timings["solve_s"] for p in self.cold),
            "cold_iter": first.iterations,
            "warm_ms": 1e3 * statistics.median(p.timings["solve_s"] for p in self.warm),
            "warm_iter": warm.iterations,
            "fallback": "yes" if "fallback_ipopt_s" in first.timings else "no",
            "warm_fallback": "yes" if "fallback_ipopt_s" in warm.timings else "no",
            "goal_mm": 1e3 * first.goal_error_m,
            "util": first.max_utilisation,
            "objective": first.objective,
        }


class Baseline:
    """The plain-Opti script on flat_wood, built and solved once untimed."""

    def __init__(self) -> None:
        self.opti, self.cost = plain_opti_problem(PROBLEMS / "flat_wood.toml")
        start = time.perf_counter()
        self.opti.solve()
        self.first_ms = 1e3 * (time.perf_counter() - start)
        self.times: list[float] = []

    def round(self) -> None:
        start = time.perf_counter()
        self.sol = self.opti.solve()
        self.times.append(1e3 * (time.perf_counter() - start))


#: fastip's parts by the profiled function they run in (substrings of cProfile's names).
PARTS = (
    ("qdldl numeric factorisation", "qdldl.update", "tottime"),
    ("inertia: reading qdldl's pivots", "qdldl.factors", "cumtime"),
    ("qdldl solves (2 a step)", "qdldl.solve", "tottime"),
    ("J and W (one casadi call)", "(jh)", "tottime"),
    ("f, grad f, g (start, trial points)", "(fg)", "tottime"),
    ("KKT data scattered in place", "(matrix)", "cumtime"),
)


def profile(path: Path, repeats: int) -> None:
    """Print where fastip's cold solves of ``path`` spend their time, per iteration."""
    nlp = build_nlp(_named(load_problem(path), "fastip"))
    solve(nlp)  # builds the Functions and the KKT pattern
    profiler = cProfile.Profile()
    profiler.enable()
    plans = [solve(nlp) for _ in range(repeats)]
    profiler.disable()
    iterations = sum(p.iterations for p in plans)
    times: dict[str, float] = {}
    for (file, _, name), (_, _, tt, ct, _) in pstats.Stats(profiler).stats.items():  # type: ignore[attr-defined]
        label = f"{Path(file).name}:({name})" if file != "~" else name
        for part, key, kind in (*PARTS, ("solve_fast", "(solve_fast)", "cumtime")):
            if key in label:
                times[part] = times.get(part, 0.0) + (tt if kind == "tottime" else ct)
    total = times.pop("solve_fast")
    times["the rest (numpy and Python in fastip)"] = total - sum(times.values())
    print(f"{path.stem}, fastip cold, {repeats} solves, {iterations / repeats:.0f} iterations each")
    print(f"{1e3 * total / iterations:.2f} ms an iteration under cProfile\n")
    print("| part | ms an iteration | share |\n| --- | ---: | ---: |")
    for part, t in times.items():
        print(f"| {part} | {1e3 * t / iterations:.2f} | {100 * t / total:.0f} % |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--problems", nargs="+", default=["flat_wood"])
    parser.add_argument("--solvers", nargs="+", default=["ipopt", "fastip", "fatrop"])
    parser.add_argument("--no-opti", action="store_true", help="skip the plain-Opti baseline")
    parser.add_argument("--profile", action="store_true", help="fastip's time per iteration")
    args = parser.parse_args()
    if args.profile:
        profile(PROBLEMS / f"{args.problems[0]}.toml", args.repeats)
        return
    jobs = [Job(PROBLEMS / f"{name}.toml", s) for name in args.problems for s in args.solvers]
    if not args.no_opti:  # the like-for-like NLP of the plain-Opti baseline
        jobs += [Job(PROBLEMS / "flat_wood.toml", s, True) for s in args.solvers if s != "fatrop"]
    baseline = None if args.no_opti else Baseline()
    for _ in range(args.repeats):  # interleaved: a change of load hits every row alike
        for job in jobs:
            job.round()
        if baseline is not None:
            baseline.round()
    print(f"casadi {casadi.__version__}; medians of {args.repeats} interleaved rounds\n")
    print(
        "| problem | solver | knots | cold ms | iter | warm ms | iter | fallback cold / warm "
        "| goal error mm | max utilisation | objective |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |")
    rows = [job.row() for job in jobs]
    for r in rows:
        print(
            f"| {r['problem']} | {r['solver']} | {r['knots']} | {r['cold_ms']:.1f} | "
            f"{r['cold_iter']} | {r['warm_ms']:.1f} | {r['warm_iter']} | "
            f"{r['fallback']} / {r['warm_fallback']} | {r['goal_mm']:.2f} | "
            f"{r['util']:.4f} | {r['objective']:.6g} |"
        )
    if baseline is None:
        return
    base = baseline
    opti_ms = statistics.median(base.times)
    print(
        f"| flat_wood (leg-axis, plain Opti, MX) | ipopt | | {opti_ms:.1f} "
        f"(first {base.first_ms:.0f}) | {base.sol.stats()['iter_count']} | | | | | | "
        f"{float(base.sol.value(base.cost)):.6g} |\n"
    )
    for r in rows:
        if str(r["problem"]).startswith("flat_wood"):
            same = "the script's NLP" if "leg-axis" in str(r["problem"]) else "as shipped"
            print(
                f"{r['problem']} {r['solver']}: {opti_ms / r['cold_ms']:.1f}x the plain "
                f"Opti baseline cold, {opti_ms / r['warm_ms']:.1f}x warm ({same})"
            )


if __name__ == "__main__":
    main()
