"""The smallest mu on which NAO walks 4 cm steps: the planner's answer, checked by the replay.

``slipplan.planner.max_step.min_walk_mu(0.04)`` plans three 4 cm steps from rest and one that
closes (NAO's sole wrench model, least-friction objective) and answers the smallest mu its
friction cones admit (the plan's required mu times the safety factor). That plan's joints
(slipplan's IK) are then replayed in MuJoCo with NAO's effort limits on level floors of that
mu and a few above it, against one control run at mu 2 for the noise floor (a stance phase
slips when its sole slides more than 1 mm beyond the control run's slide). Prints one
Markdown table.

Run headless (a few minutes on two loaded cores)::

    python examples/min_walk_mu_replay.py
    python examples/min_walk_mu_replay.py --step-m 0.04 --mu 0.092 0.095 0.1
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence

from slipplan.errors import SlipplanError

CONTROL_MU = 2.0
#: Floors replayed besides the planner's answer.
MUS = (0.09, 0.092, 0.095, 0.1)


def main(argv: Sequence[str] | None = None) -> int:
    """Find the planner's smallest mu, replay its joints on each floor, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--step-m", type=float, default=0.04, help="step length (m)")
    parser.add_argument("--mu", type=float, nargs="*", default=list(MUS),
                        help="floors replayed besides the planner's answer")  # fmt: skip
    args = parser.parse_args(argv)
    from slipplan.motion.ik import to_joints
    from slipplan.motion.targets import targets_from_plan
    from slipplan.planner.max_step import min_walk_mu
    from slipplan.verification.simulate import simulate

    try:
        mu, walk = min_walk_mu(args.step_m)
        trajectory = to_joints(targets_from_plan(walk))
        control = simulate(trajectory, CONTROL_MU, plan=walk, control_mu=None,
                           torque_limits=True)  # fmt: skip
        print(f"planner: smallest mu {mu:.4f} (required mu {walk.required_mu:.4f})")
        print("| floor mu | simulation | beyond the noise floor mm | knee torque / limit |")
        print("| ---: | --- | ---: | ---: |")
        for floor in sorted({round(mu, 4), *args.mu}):
            sim = simulate(trajectory, float(floor), plan=walk, control_mu=None,
                           torque_limits=True)  # fmt: skip
            sim = dataclasses.replace(sim, control=control.metrics, control_mu=CONTROL_MU)
            ratio = sim.metrics.torque_ratio
            knee = max(ratio.get("LKneePitch", 0.0), ratio.get("RKneePitch", 0.0))
            print(
                f"| {floor:g} | {sim.verdict} | {1e3 * sim.max_excess_slide_m:+.2f} | {knee:.2f} |",
                flush=True,
            )
    except SlipplanError as exc:
        print(f"min_walk_mu_replay: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
