"""Why friction-aware: placo's own walk generator on slippery floors.

placo's ``WalkPatternGenerator`` plans NAO walks on flat ground at a constant COM height with a
ZMP preview controller; friction is not part of its model. This script generates walks of a
few steps, from slow and short (4 cm steps) to NAOqi's limit (8 cm) with a shorter single
support, turns each into NAO joint angles with slipplan's IK, and verifies the joint angles
with slipplan's classifier on floors of decreasing friction (carpet 0.9 to ice 0.1). It prints
a Markdown table: per walk and mu, the share of stance samples that slip, the share whose
force lies outside the friction cone, and the worst friction utilisation (|f_t| / (mu f_n)).
With ``--plans`` it adds slipplan's own plans for the same floors (``problems/flat_wood.toml``
with each mu), through the same IK and verification, or the planner's reason for refusing.
``--model`` picks the verification model: ``leg_axis`` (the paper's, the default here: the
README's tables) or ``wrench`` (NAO's sole wrench cones; then "slip" counts tipping too).

Run headless::

    python examples/placo_walk_comparison.py --plans    # the README tables
    python examples/placo_walk_comparison.py --walks 4cm --mu 0.5 0.1 --steps 3
    python examples/placo_walk_comparison.py --model wrench --mu 0.5 0.25 0.1
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slipplan.errors import SlipplanError
from slipplan.model.contact import ContactState
from slipplan.motion.ik import to_joints
from slipplan.motion.ik_walk import WalkSpec, placo_walk_targets
from slipplan.verification.verify import verify

#: The walks of the comparison (name -> step length m, single / double support s).
WALKS = {
    "4cm": (0.04, 0.5, 0.25),
    "6cm": (0.06, 0.4, 0.2),
    "8cm": (0.08, 0.4, 0.2),
    "8cm-fast": (0.08, 0.3, 0.1),
}
#: Friction coefficients: carpet, wood, polished floor, wet floor, ice.
MUS = (0.9, 0.5, 0.25, 0.15, 0.1)


@dataclass(frozen=True)
class Row:
    """One walk verified on one surface (shares in [0, 1])."""

    walk: str
    step_length_m: float
    single_support_s: float
    double_support_s: float
    mu: float
    stance_samples: int
    slip_share: float
    over_cone_share: float
    worst_utilisation: float
    verified: bool


def compare(
    walks: Sequence[str] = tuple(WALKS),
    mus: Sequence[float] = MUS,
    *,
    n_steps: int = 4,
    rate_hz: float = 100.0,
    model: str = "leg_axis",
) -> list[Row]:
    """Generate, track and verify (``model``) every walk on every mu."""
    rows = []
    for name in walks:
        step, single, double = WALKS[name]
        spec = WalkSpec(name, step, n_steps, single, double)
        trajectory = to_joints(placo_walk_targets(spec, rate_hz=rate_hz))
        for mu in mus:
            report = verify(trajectory, float(mu), model=model)
            loaded = report.state != ContactState.SEPARATION
            stance = int(loaded.sum())
            rows.append(
                Row(
                    walk=name,
                    step_length_m=step,
                    single_support_s=single,
                    double_support_s=double,
                    mu=float(mu),
                    stance_samples=stance,
                    slip_share=float((report.slip | report.tip)[loaded].sum() / max(stance, 1)),
                    over_cone_share=float(
                        (report.utilisation[loaded] >= 1.0).sum() / max(stance, 1)
                    ),
                    worst_utilisation=report.max_utilisation,
                    verified=report.verified,
                )
            )
    return rows


#: slipplan's own plans: this problem, its mu replaced by each surface's. The planner plans
#: NAO's whole-body COM, so its plans go to the IK as they are (no COM offset).
PLAN_PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "flat_wood.toml"


@dataclass(frozen=True)
class PlanRow:
    """slipplan's plan for one surface, through the same IK and verification (shares in [0, 1]).

    ``outcome`` is ``"verified"``, ``"slip"``, or the name of the error that stopped it
    (``"PlanInfeasible"``, ``"IKFailed"``, ...), with the error's message in ``reason``; the
    figures are NaN / 0 when there is no trajectory.
    """

    mu: float
    outcome: str
    reason: str = ""
    longest_step_m: float = float("nan")
    single_support_s: float = float("nan")
    double_support_s: float = float("nan")
    stance_samples: int = 0
    slip_share: float = float("nan")
    over_cone_share: float = float("nan")
    worst_utilisation: float = float("nan")
    planned_utilisation: float = float("nan")

    @property
    def verified(self) -> bool:
        """A plan was returned and its joint trajectory sticks at every stance sample."""
        return self.outcome == "verified"


def plan_rows(
    mus: Sequence[float], problem_path: Path = PLAN_PROBLEM, *, model: str = "leg_axis"
) -> list[PlanRow]:
    """slipplan's plan for each mu, planned and verified with ``model`` (as the pipeline
    verifies a plan with its own model), turned into joints like placo's walks."""
    from slipplan.motion.targets import targets_from_plan
    from slipplan.planner import plan
    from slipplan.problem import load_problem

    base = load_problem(problem_path)
    if base.model.kind != model:  # NAO plans with its soles by default: ask for the model
        weights = dataclasses.replace(base.solver.weights, friction=None)  # its default
        base = dataclasses.replace(
            base,
            model=dataclasses.replace(base.model, kind=model),
            solver=dataclasses.replace(base.solver, weights=weights),
        )
    out = []
    for mu in mus:
        problem = dataclasses.replace(
            base, friction=dataclasses.replace(base.friction, default_mu=float(mu))
        )
        try:
            result = plan(problem)
            trajectory = to_joints(targets_from_plan(result, terrain=problem.terrain))
            # Anchor the verifier's forward kinematics at the first sole it anchors (the left
            # start foothold), as slipplan.pipeline does.
            left = next(f for f in result.footholds if f.side == "left")
            report = verify(
                trajectory,
                (problem.terrain, problem.friction),
                anchor_xy_m=left.position_m[:2],
                model=model,
            )
        except SlipplanError as exc:
            out.append(PlanRow(float(mu), type(exc).__name__, str(exc)))
            continue
        loaded = report.state != ContactState.SEPARATION
        stance = int(loaded.sum())
        timing = problem.timing
        out.append(
            PlanRow(
                mu=float(mu),
                outcome="verified" if report.verified else "slip",
                longest_step_m=float(result.step_lengths_m().max()),
                single_support_s=float(timing.single_support_s),
                double_support_s=float(timing.double_support_s),
                stance_samples=stance,
                slip_share=float((report.slip | report.tip)[loaded].sum() / max(stance, 1)),
                over_cone_share=float((report.utilisation[loaded] >= 1.0).sum() / max(stance, 1)),
                worst_utilisation=report.max_utilisation,
                planned_utilisation=float(result.max_utilisation),
            )
        )
    return out


def markdown_table(rows: Sequence[Row]) -> str:
    """The rows as a Markdown table (shares in %)."""
    lines = [
        "| walk | step | single / double support | mu | stance samples | slip | outside the "
        "cone | worst utilisation | verdict |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r.walk} | {r.step_length_m * 100:.0f} cm | {r.single_support_s:.2f} / "
            f"{r.double_support_s:.2f} s | {r.mu:g} | {r.stance_samples} | "
            f"{r.slip_share * 100:.1f} % | {r.over_cone_share * 100:.1f} % | "
            f"{r.worst_utilisation:.2f} | {'verified' if r.verified else 'slip'} |"
        )
    return "\n".join(lines)


def plan_table(rows: Sequence[PlanRow]) -> str:
    """slipplan's plan rows as a Markdown table (shares in %), refusals with their reason."""
    lines = [
        "| slipplan plan | longest step | single / double support | mu | stance samples | slip "
        "| outside the cone | worst utilisation (planned) | verdict |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        if r.stance_samples == 0:
            lines.append(
                f"| {PLAN_PROBLEM.stem} | - | - | {r.mu:g} | - | - | - | - | "
                f"{r.outcome}: {r.reason} |"
            )
            continue
        lines.append(
            f"| {PLAN_PROBLEM.stem} | {r.longest_step_m * 100:.1f} cm | "
            f"{r.single_support_s:.2f} / {r.double_support_s:.2f} s | {r.mu:g} | "
            f"{r.stance_samples} | {r.slip_share * 100:.1f} % | {r.over_cone_share * 100:.1f} % | "
            f"{r.worst_utilisation:.2f} ({r.planned_utilisation:.2f}) | {r.outcome} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the comparison table; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--walks", nargs="+", choices=tuple(WALKS), default=list(WALKS))
    parser.add_argument("--mu", nargs="+", type=float, default=list(MUS))
    parser.add_argument("--steps", type=int, default=4, help="footsteps per walk (>= 2)")
    parser.add_argument("--rate-hz", type=float, default=100.0, help="sampling rate (Hz)")
    parser.add_argument(
        "--plans", action="store_true", help=f"also run slipplan's plans of {PLAN_PROBLEM.name}"
    )
    parser.add_argument(
        "--model", choices=("leg_axis", "wrench"), default="leg_axis",
        help="verification model [leg_axis]",
    )  # fmt: skip
    args = parser.parse_args(argv)
    rows = compare(args.walks, args.mu, n_steps=args.steps, rate_hz=args.rate_hz, model=args.model)
    print(markdown_table(rows))
    if args.plans:
        print()
        print(plan_table(plan_rows(args.mu, model=args.model)))
    worst = max(rows, key=lambda r: r.slip_share)
    print(
        f"\nworst: {worst.walk} on mu={worst.mu:g}: {worst.slip_share * 100:.0f} % of the "
        f"stance samples slip (utilisation up to {worst.worst_utilisation:.2f})",
        file=sys.stdout,
    )
    return 0


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    sys.exit(main())
