"""Why friction-aware: slipplan's wrench planner against placo's walk generator, judged twice.

On floors of mu 0.5 (wood), 0.25 (polished), 0.15 (wet), 0.1 and 0.05 (ice):

* **slipplan**: ``problems/flat_wood.toml`` (eight steps towards a goal 0.4 m ahead) with that
  mu and ``[model] friction = "wrench"`` (NAO's soles), planned, turned into joints by
  slipplan's IK; the planner's refusal is a row too;
* **placo**: placo's ``WalkPatternGenerator`` (friction is not in its model) at 4 cm steps
  (0.5 / 0.25 s) and 8 cm steps (0.4 / 0.2 s), four footsteps, COM 0.25 m, the same IK.

Each walk's joints are judged on the floor by ``slipplan.verify`` (``model="wrench"``) and by
the MuJoCo replay ``slipplan.simulate`` (its control run at mu 2 gives the noise floor). Prints
one Markdown table; ``--json`` writes the rows.

Run headless (about 3 minutes on two cores)::

    python examples/friction_aware.py
    python examples/friction_aware.py --mu 0.25 0.1 --torque-limits
    python examples/friction_aware.py --mu 0.05 --no-placo --max-time-s 300
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from slipplan.errors import SlipplanError
from slipplan.motion.ik import to_joints
from slipplan.motion.ik_walk import WalkSpec, placo_walk_targets
from slipplan.motion.trajectory import JointTrajectory
from slipplan.planner.result import Plan
from slipplan.verification.simulate import SimReport, simulate
from slipplan.verification.verify import verify

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "flat_wood.toml"
#: Floors: wood, polished, wet, ice, ice at its worst.
MUS = (0.5, 0.25, 0.15, 0.1, 0.05)
#: placo's walks: name -> (step length m, single support s, double support s).
PLACO = {"placo 4cm": (0.04, 0.5, 0.25), "placo 8cm": (0.08, 0.4, 0.2)}
CONTROL_MU = 2.0


@dataclass(frozen=True)
class Row:
    """One walk on one floor (``outcome``: the planner's refusal, else "walk")."""

    walk: str
    mu: float
    outcome: str
    longest_step_m: float = math.nan
    distance_m: float = math.nan
    required_mu: float = math.nan
    verify_verdict: str = ""
    verify_utilisation: float = math.nan
    sim_verdict: str = ""
    excess_slide_m: float = math.nan
    torque_ratio_max: float = math.nan

    @property
    def verify_ok(self) -> bool:
        """verify passes the walk."""
        return self.verify_verdict == "verified"

    @property
    def sim_ok(self) -> bool:
        """The replay neither slips nor falls (torque limits aside)."""
        return self.sim_verdict not in ("slips", "falls", "")


def _judge(
    name: str,
    trajectory: JointTrajectory,
    mu: float,
    plan: Plan | None,
    control: SimReport,
    torque_limits: bool,
    anchor: tuple[float, float],
) -> tuple[str, float, SimReport]:
    report = verify(trajectory, float(mu), anchor_xy_m=anchor, model="wrench")
    sim = simulate(trajectory, float(mu), plan=plan, control_mu=None, torque_limits=torque_limits)
    sim = dataclasses.replace(sim, control=control.metrics, control_mu=CONTROL_MU)
    print(f"{name} mu {mu:g}: verify {report.verdict}, simulation {sim.verdict}", file=sys.stderr)
    return str(report.verdict), float(report.max_utilisation), sim


def slipplan_rows(
    mus: Sequence[float], torque_limits: bool, max_time_s: float | None = None
) -> list[Row]:
    """slipplan's wrench plan of ``flat_wood`` at each mu, judged by verify and the replay."""
    from slipplan.motion.targets import targets_from_plan
    from slipplan.planner import plan
    from slipplan.problem import load_problem

    base = load_problem(PROBLEM)
    rows = []
    for mu in mus:
        problem = dataclasses.replace(
            base,
            friction=dataclasses.replace(base.friction, default_mu=float(mu)),
            model=dataclasses.replace(base.model, kind="wrench"),
        )
        if max_time_s is not None:
            solver = dataclasses.replace(problem.solver, max_time_s=float(max_time_s))
            problem = dataclasses.replace(problem, solver=solver)
        try:
            result = plan(problem)
            trajectory = to_joints(targets_from_plan(result, terrain=problem.terrain))
        except SlipplanError as exc:
            print(f"slipplan mu {mu:g}: {type(exc).__name__}: {exc}", file=sys.stderr)
            rows.append(Row("slipplan", float(mu), f"{type(exc).__name__}"))
            continue
        left = next(f for f in result.footholds if f.side == "left")
        anchor = (float(left.position_m[0]), float(left.position_m[1]))
        control = simulate(trajectory, CONTROL_MU, plan=result, control_mu=None,
                           torque_limits=torque_limits)  # fmt: skip
        verdict, util, sim = _judge("slipplan", trajectory, mu, result, control,
                                    torque_limits, anchor)  # fmt: skip
        com = result.com_m
        rows.append(
            Row(
                "slipplan", float(mu), "walk",
                longest_step_m=float(result.step_lengths_m().max()),
                distance_m=float(com[-1, 0] - com[0, 0]),
                required_mu=float(result.required_mu),
                verify_verdict=verdict, verify_utilisation=util,
                sim_verdict=sim.verdict, excess_slide_m=sim.max_excess_slide_m,
                torque_ratio_max=max(sim.metrics.torque_ratio.values()),
            )
        )  # fmt: skip
    return rows


def placo_rows(mus: Sequence[float], torque_limits: bool) -> list[Row]:
    """placo's walks on every floor, judged by verify and the replay."""
    rows = []
    for name, (step, single, double) in PLACO.items():
        targets = placo_walk_targets(WalkSpec(name, step, 4, single, double))
        trajectory = to_joints(targets)
        control = simulate(trajectory, CONTROL_MU, control_mu=None, torque_limits=torque_limits)
        for mu in mus:
            verdict, util, sim = _judge(name, trajectory, mu, None, control, torque_limits,
                                        (0.0, 0.05))  # fmt: skip
            rows.append(
                Row(
                    name, float(mu), "walk", longest_step_m=step, distance_m=3 * step,
                    verify_verdict=verdict, verify_utilisation=util,
                    sim_verdict=sim.verdict, excess_slide_m=sim.max_excess_slide_m,
                    torque_ratio_max=max(sim.metrics.torque_ratio.values()),
                )
            )  # fmt: skip
    return rows


def markdown_table(rows: Sequence[Row]) -> str:
    """The rows by floor, slipplan first."""
    lines = [
        "| mu | walk | longest step | COM travel | required mu | verify (wrench) | worst "
        "utilisation | simulation | beyond the noise floor mm | peak torque / limit |",
        "| ---: | --- | ---: | ---: | ---: | --- | ---: | --- | ---: | ---: |",
    ]
    for r in sorted(rows, key=lambda r: (-r.mu, r.walk != "slipplan", r.walk)):
        if r.outcome != "walk":
            lines.append(f"| {r.mu:g} | {r.walk} | - | - | - | {r.outcome} | - | - | - | - |")
            continue
        need = "-" if math.isnan(r.required_mu) else f"{r.required_mu:.3f}"
        lines.append(
            f"| {r.mu:g} | {r.walk} | {r.longest_step_m * 100:.1f} cm | "
            f"{r.distance_m * 100:.1f} cm | {need} | {r.verify_verdict} | "
            f"{r.verify_utilisation:.2f} | {r.sim_verdict} | {r.excess_slide_m * 1e3:+.2f} | "
            f"{r.torque_ratio_max:.2f} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Plan, generate, judge and print the table; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mu", type=float, nargs="+", default=list(MUS))
    parser.add_argument(
        "--torque-limits", action="store_true",
        help="replay with the servos clamped to the URDF effort limits",
    )  # fmt: skip
    parser.add_argument("--no-slipplan", action="store_true", help="placo's walks only")
    parser.add_argument("--no-placo", action="store_true", help="slipplan's plans only")
    parser.add_argument("--max-time-s", type=float, help="wall-time limit of each plan's solve")
    parser.add_argument("--json", type=Path, help="write the rows as JSON")
    args = parser.parse_args(argv)
    try:
        rows = [] if args.no_slipplan else slipplan_rows(args.mu, args.torque_limits,
                                                         args.max_time_s)  # fmt: skip
        rows += [] if args.no_placo else placo_rows(args.mu, args.torque_limits)
    except SlipplanError as exc:
        print(f"friction_aware: error: {exc}", file=sys.stderr)
        return 2
    print(markdown_table(rows))
    if args.json:
        data = [dataclasses.asdict(r) for r in rows]
        args.json.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
