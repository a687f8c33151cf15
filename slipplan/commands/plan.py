"""``slipplan plan``: a TOML problem file -> plan.json and its figures."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "plan"
HELP = (
    "plan COM and footsteps for a problem file (TOML) with the friction cone as a hard constraint"
)

OUTPUT_FILES = ("plan.json", "side.png", "top.png", "utilisation.png")

_EPILOG = """\
PROBLEM is a TOML problem file (format in the README, section "Planning: problem files";
angles in degrees there, everything else SI). OUT is a folder; it receives plan.json (times s,
com m, footholds with side/position/mu/normal/t_start/t_end, forces N, centres of pressure m
and yaw moments N m per foot, required_mu = the largest |f_t| / f_n) and three PNG
figures: side.png (terrain, footholds, COM height), top.png (footholds coloured by mu) and
utilisation.png (friction utilisation per contact over time). Existing files there are never
overwritten without --force.

Exit status: 0 solved (and re-checked by the stick/slip classifier); 2 bad input, an
infeasible problem or a solver failure (one line saying why).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan plan``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("problem", metavar="PROBLEM", help="problem file (.toml)")
    parser.add_argument("-o", "--out", required=True, metavar="OUT", help="output folder")
    parser.add_argument("--force", action="store_true", help="overwrite existing output files")
    parser.add_argument(
        "--solver",
        choices=("ipopt", "fatrop"),
        default=None,
        help="NLP solver (default: the problem file's, else ipopt)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``slipplan plan``."""
    import dataclasses

    from slipplan.errors import OutputExists, ParameterError
    from slipplan.planner import plan
    from slipplan.plots.plan import all_figures
    from slipplan.problem import load_problem

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError("--out", str(out), "a folder (it exists as a file)")
    if not args.force:
        for name in OUTPUT_FILES:
            if (out / name).exists():
                raise OutputExists(str(out / name))
    problem = load_problem(args.problem)
    if args.solver is not None:
        problem = dataclasses.replace(
            problem, solver=dataclasses.replace(problem.solver, name=args.solver)
        )
    result = plan(problem)
    out.mkdir(parents=True, exist_ok=True)
    result.to_json(out / "plan.json")
    for stem, fig in all_figures(result).items():
        fig.savefig(out / f"{stem}.png", dpi=120)
    steps = result.step_lengths_m()
    print(
        f"{problem.name}: {result.status} in {result.iterations} iterations "
        f"({result.timings['solve_s'] * 1e3:.1f} ms); {len(steps)} steps, longest "
        f"{steps.max() * 1e3 if steps.size else 0.0:.1f} mm; final COM "
        f"({result.com_m[-1, 0]:.3f}, {result.com_m[-1, 1]:.3f}, {result.com_m[-1, 2]:.3f}) m; "
        f"goal {'reached' if result.goal_reached else 'NOT reached'} (error "
        f"{result.goal_error_m * 1e3:.1f} mm, tolerance {result.goal_tolerance_m * 1e3:.1f} mm); "
        f"max friction utilisation {result.max_utilisation:.3f}; required mu "
        f"{result.required_mu:.3f} ({result.model} model); wrote {out}/"
    )
    return 0
