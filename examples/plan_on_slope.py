"""Plan NAO's footsteps and COM up (or down) a 10-degree slope with the friction cone as a
hard constraint, and compare surfaces: the lower mu, the more of the friction the same walk
uses, until no walk is left.

The slope's normal tilts every friction cone by 10 degrees, so on ice (arctan 0.25 = 14 deg) a
foot has only 4 degrees of lean left before it slips, while on carpet it has 32. What it prints
(7 steps to 0.25 m up the slope, the last one beside the other foot, NAO's default wrench
model): the same walk on carpet (mu 0.9), wood (0.5) and ice (0.25), longest step 39.7 mm (foot
to foot), mean COM 267 mm over the feet. With its soles this even walk needs mu 0.215-0.218
(tan 10 deg = 0.176 is the static minimum; ``slope_up_10deg.toml`` sets the required-mu weight
to 0; with the default weight 1 the planner steps 17 mm back first and lengthens the steps to
up to 67 mm to need 0.182), below mu / 1.05 on all three, so the share of the cone it uses is
about 0.218 / mu: 0.24 on carpet, 0.43 on wood, 0.86 on ice. Under the paper's leg-axis model
(``[model] friction = "leg_axis"``, COM 253 mm, longest step 64 mm) the walk uses 0.50 of the
cone on carpet and 0.91 on wood, and on ice the planner finds none ("no plan: infeasible ...
relaxing only friction_cone makes it feasible").

Run headless::

    python examples/plan_on_slope.py                     # up the slope, carpet / wood / ice
    python examples/plan_on_slope.py --problem problems/slope_down_10deg.toml -o out/slope
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from slipplan.errors import SlipplanError
from slipplan.planner import plan
from slipplan.plots.plan import all_figures
from slipplan.problem import load_problem
from slipplan.terrain import FrictionMap

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def main(argv: Sequence[str] | None = None) -> int:
    """Plan the slope on several surfaces; print steps, COM height and friction use."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default=str(PROBLEMS / "slope_up_10deg.toml"))
    parser.add_argument("--mu", type=float, nargs="+", default=[0.9, 0.5, 0.25])
    parser.add_argument("-o", "--out", default=None, help="folder for the figures (optional)")
    args = parser.parse_args(argv)

    base = load_problem(args.problem)
    print(f"{base.name}: {base.terrain!r}")
    print("| mu | longest step (mm) | mean COM height over feet (mm) | max utilisation |")
    print("| ---: | ---: | ---: | ---: |")
    for mu in args.mu:
        problem = dataclasses.replace(base, friction=FrictionMap(mu))
        try:
            result = plan(problem)
        except SlipplanError as exc:
            print(f"| {mu:.2f} | no plan: {exc} | | |")
            continue
        feet_z = base.terrain.height(result.com_m[:, 0], result.com_m[:, 1])
        height = float(np.mean(result.com_m[:, 2] - feet_z))
        longest = float(result.step_lengths_m().max())
        print(
            f"| {mu:.2f} | {longest * 1e3:.1f} | {height * 1e3:.1f} | "
            f"{result.max_utilisation:.3f} |"
        )
        if args.out:
            out = Path(args.out) / f"mu{mu:.2f}"
            out.mkdir(parents=True, exist_ok=True)
            for stem, fig in all_figures(result).items():
                fig.savefig(out / f"{stem}.png", dpi=110)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
