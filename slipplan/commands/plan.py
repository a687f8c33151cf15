"""``slipplan plan``: a TOML problem file -> plan.json (and its figures with ``--figures``)."""

from __future__ import annotations

import argparse

NAME = "plan"
HELP = (
    "plan COM and footsteps for a problem file (TOML) with the friction cone as a hard constraint"
)

OUTPUT_FILES = ("plan.json", "side.png", "top.png", "utilisation.png")

_EPILOG = """\
PROBLEM is a TOML problem file (format in the README, section "Planning: problem files";
angles in degrees there, everything else SI). OUT is a folder; it receives plan.json (times s,
com m, footholds with side/position/mu/normal/t_start/t_end, forces N, centres of pressure m
and yaw moments N m per foot, required_mu = the largest |f_t| / f_n). With --figures it also
receives three PNG figures: side.png (terrain, footholds, COM height), top.png (footholds
coloured by mu) and utilisation.png (friction utilisation per contact over time). By default
plan.json alone is written and matplotlib is never imported: drawing the figures adds about
two thirds to a cached plan's CPU time (benchmarks/RESULTS.md); `slipplan run` draws them.
Files are moved into OUT only when all are written; an OUT that holds files is refused unless
--force, which replaces it whole (only when it holds nothing but these files). Built solvers
are kept on disk (in SLIPPLAN_CACHE_DIR, else ~/.cache/slipplan) for the next run; with
SLIPPLAN_CACHE_COMPILE=on and a C compiler (CC, else cc or gcc) the first run of a structure
also compiles its IPOPT (or fastip) functions into a library there (minutes, once): later
runs make the solver from it in milliseconds. --no-cache bypasses the cache.

Exit status: 0 solved (and re-checked by the stick/slip classifier); 2 bad input, an
infeasible problem, a solver failure or an output that cannot be written (one line saying why;
nothing is written).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan plan``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("problem", metavar="PROBLEM", help="problem file (.toml)")
    parser.add_argument("-o", "--out", required=True, metavar="OUT", help="output folder")
    parser.add_argument("--force", action="store_true", help="replace an earlier plan's OUT whole")
    parser.add_argument(
        "--solver",
        choices=("ipopt", "fatrop", "fastip"),
        default=None,
        help="NLP solver (default: the problem file's, else ipopt)",
    )
    figures = parser.add_mutually_exclusive_group()
    figures.add_argument(
        "--figures",
        action="store_true",
        help="also write side.png, top.png and utilisation.png (imports matplotlib)",
    )
    figures.add_argument(
        "--no-figures",
        action="store_true",
        help="write plan.json only (the default; kept for scripts written before --figures)",
    )
    parser.add_argument(
        "--no-cache",
        action="store_true",
        help="build the planner's solver afresh: neither read nor write the on-disk solver "
        "cache (SLIPPLAN_CACHE_DIR, else ~/.cache/slipplan)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``slipplan plan``."""
    import dataclasses

    if args.no_cache:
        from slipplan.planner.cache import disable_disk_cache

        disable_disk_cache()

    from slipplan._io import check_output_folder, output_folder, save_figure
    from slipplan.planner import plan
    from slipplan.problem import load_problem

    out = check_output_folder("--out", args.out, force=args.force, replaceable=OUTPUT_FILES)
    problem = load_problem(args.problem)
    if args.solver is not None:
        problem = dataclasses.replace(
            problem, solver=dataclasses.replace(problem.solver, name=args.solver)
        )
    with output_folder("--out", out, force=args.force, replaceable=OUTPUT_FILES) as tmp:
        result = plan(problem)
        result.to_json(tmp / "plan.json")
        if args.figures:
            from slipplan.plots.plan import all_figures  # matplotlib: only for the figures

            for stem, fig in all_figures(result).items():
                save_figure(fig, tmp / f"{stem}.png")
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
