"""``slipplan max-step``: the largest safe step on a surface (mu) and slope."""

from __future__ import annotations

import argparse

NAME = "max-step"
HELP = "largest step with both feet sticking, for a friction coefficient and a slope (degrees)"

_EPILOG = """\
The step is the distance between the feet along the slope (a supremum: any shorter step has a
posture with both feet sticking inside the leg range; the step itself is the limiting case).
The COM position is given relative to the rear foot (x forward, z up). Slopes are in degrees,
lengths are printed in mm; --json prints SI units (m, rad). Without --mu a table of named
surfaces is printed: ice 0.25, wood 0.5, carpet 0.9, or your own with --surface NAME=MU ...

--robot paper (the default) answers with the paper's closed forms for its point-leg robot
standing on two point feet (--leg-min-mm, --leg-max-mm, --policy apply). --robot nao asks the
planner with NAO's flat soles (the wrench contact model): the largest forward step (horizontal,
mm) of a walk from rest of three equal steps and one that closes, found by bisection to 1 mm
between 0 and NAO's step limit (80 mm, NAOqi's MaxStepX), and which limit binds just above it
(friction, leg reach, CoP, step limit). It runs the planner about ten times (seconds to
minutes); --time-budget-s bounds the whole command's wall time (default 300 s, shared by the
surfaces of a table): a search that runs out of it stops, prints "search stopped by the time
budget" with the longest step found walkable and the shortest found not walkable, and the
command exits 1.

Exit status: 0 ok; 1 a --robot nao search stopped by its time budget (the answer printed is
a bracket, not the maximum); 2 bad input or no safe step (slope at or beyond the friction
angle).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan max-step``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--mu", type=float, help="friction coefficient of the surface")
    which.add_argument(
        "--surface", nargs="+", metavar="NAME=MU", help="named surfaces for the table"
    )
    parser.add_argument(
        "--slope-deg",
        type=float,
        default=0.0,
        metavar="DEG",
        help="slope of the ground, in degrees, 0 <= slope < 90 [0]",
    )
    parser.add_argument(
        "--policy",
        choices=("free", "centred"),
        default="free",
        help="free: best COM placement; centred: COM above the middle of the feet [free]",
    )
    parser.add_argument(
        "--direction", choices=("up", "down"), default="up", help="walking up or down [up]"
    )
    parser.add_argument(
        "--leg-min-mm", type=float, default=55.0, metavar="MM", help="shortest leg, mm [55]"
    )
    parser.add_argument(
        "--leg-max-mm", type=float, default=200.0, metavar="MM", help="longest leg, mm [200]"
    )
    parser.add_argument(
        "--robot",
        choices=("paper", "nao"),
        default="paper",
        help="paper: closed forms for the paper's point-leg robot; nao: the planner with "
        "NAO's soles [paper]",
    )
    parser.add_argument(
        "--time-budget-s",
        type=float,
        default=None,
        metavar="S",
        help="--robot nao: wall-time budget of the whole command, s (> 0) [300]",
    )
    parser.add_argument("--json", action="store_true", help="print JSON (SI units)")
    parser.add_argument(
        "--atlas",
        metavar="OUT",
        help=(
            "answer from a `slipplan atlas` folder (NAO's verified gaits; only the replay-"
            "confirmed ones of an atlas run with --replay; needs --mu)"
        ),
    )


def run(args: argparse.Namespace) -> int:
    """Run ``slipplan max-step``."""
    import json

    from slipplan._validate import check_scalar
    from slipplan.errors import ParameterError
    from slipplan.model.robot import RobotParams
    from slipplan.model.safestep import max_safe_step, surface_table

    if args.atlas is not None:
        return _from_atlas(args)
    lmin = check_scalar("--leg-min-mm", args.leg_min_mm, 0.0, None, low_inclusive=False)
    lmax = check_scalar("--leg-max-mm", args.leg_max_mm, 0.0, None, low_inclusive=False)
    if not lmin < lmax:
        raise ParameterError("--leg-min-mm", lmin, f"a value below --leg-max-mm={lmax:g} mm")
    robot = RobotParams(leg_min_m=lmin * 1e-3, leg_max_m=lmax * 1e-3)
    slope = check_scalar("--slope-deg", args.slope_deg, 0.0, 90.0, high_inclusive=False, unit="deg")
    if args.robot == "nao":
        return _run_nao(args, slope)
    common = {"policy": args.policy, "direction": args.direction, "robot": robot}
    if args.mu is not None:
        mu = check_scalar("--mu", args.mu, 0.0, None, low_inclusive=False)
        table = surface_table({"surface": mu}, slope, **common)
        row = table.rows()[0]
        if row["step_m"] is None:
            max_safe_step(mu, slope, **common)  # raises NoSafeStep with the reason
        del row["surface"]
        if args.json:
            print(json.dumps(row, indent=2))
        else:
            print(_sentence(row))
        return 0
    surfaces = _parse_surfaces(args.surface) if args.surface else None
    table = surface_table(surfaces, slope, **common)
    rows = table.rows()
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(_table(rows, slope, args.policy, args.direction))
    return 0


def _run_nao(args: argparse.Namespace, slope_deg: float) -> int:
    import json
    import math
    import time
    from typing import Any

    from slipplan._validate import check_scalar
    from slipplan.errors import NoSafeStep
    from slipplan.model.safestep import SURFACES
    from slipplan.planner.max_step import TIME_BUDGET_S, max_walk_step

    budget = TIME_BUDGET_S if args.time_budget_s is None else args.time_budget_s
    check_scalar("--time-budget-s", budget, 0.0, None, low_inclusive=False, unit="s")
    deadline = time.monotonic() + budget
    if args.mu is not None:
        surfaces = {"surface": check_scalar("--mu", args.mu, 0.0, None, low_inclusive=False)}
    else:
        surfaces = _parse_surfaces(args.surface) if args.surface else dict(SURFACES)
    rows: list[dict[str, Any]] = []
    for mu in surfaces.values():
        check_scalar("--surface", mu, 0.0, None, low_inclusive=False)
        if math.degrees(math.atan(mu)) <= slope_deg:
            raise NoSafeStep(mu, math.radians(slope_deg), "the slope is at or beyond atan(mu)")
    for i, (name, mu) in enumerate(surfaces.items()):
        share = max(deadline - time.monotonic(), 1e-3) / (len(surfaces) - i)
        result = max_walk_step(mu, slope_deg, args.direction, time_budget_s=share)
        rows.append(
            {
                "surface": name,
                "mu": mu,
                "slope_rad": result.slope_rad,
                "direction": result.direction,
                "robot": "nao",
                "step_m": result.step_m,
                "failed_m": result.failed_m,
                "binding": result.binding,
                "required_mu": result.plan.required_mu if result.plan is not None else None,
                "complete": result.complete,
                "plan_found": result.plan is not None,
                "solves": result.solves,
                "wall_s": result.wall_s,
                "budget_s": result.budget_s,
            }
        )
    status = 0 if all(r["complete"] for r in rows) else 1
    if args.json:
        print(json.dumps(rows[0] if args.mu is not None else rows, indent=2))
        return status
    for r in rows:
        if not r["complete"]:
            walks = f"{1e3 * r['step_m']:.1f} mm walks" if r["plan_found"] else "no step walked yet"
            print(
                f"NAO, mu {r['mu']:g} on a {slope_deg:g} deg slope ({r['direction']}): search "
                f"stopped by the time budget ({r['budget_s']:.0f} s, {r['solves']} solves in "
                f"{r['wall_s']:.0f} s): {walks}, {1e3 * r['failed_m']:.1f} mm not shown to "
                "walk; the maximum is between them (raise --time-budget-s for the answer)"
            )
            continue
        above = (
            f"{1e3 * r['failed_m']:.1f} mm does not plan"
            if r["failed_m"] is not None
            else "NAO's step limit"
        )
        print(
            f"NAO, mu {r['mu']:g} on a {slope_deg:g} deg slope ({r['direction']}): max walking "
            f"step {1e3 * r['step_m']:.1f} mm forward ({above}); binding: {r['binding']} "
            f"({r['solves']} solves, {r['wall_s']:.0f} s)"
        )
    return status


def _from_atlas(args: argparse.Namespace) -> int:
    """The best verified gait of an atlas for --mu and the signed slope (down: negative); of an
    atlas whose gaits were replayed, the best replay-confirmed one."""
    import json

    from slipplan.atlas import lookup
    from slipplan.errors import ParameterError

    if args.mu is None:
        raise ParameterError("--mu", None, "a friction coefficient with --atlas")
    slope = args.slope_deg if args.direction == "up" else -args.slope_deg
    row = lookup(args.atlas, args.mu, slope_deg=slope)
    if args.json:
        print(json.dumps(row, indent=2))
        return 0
    if row.get("confirmed_by") == "replay":
        kind = "best replay-confirmed gait"
        judged = (
            f"; confirmed by a MuJoCo replay (walks, slide {1e3 * row['replay_slide_m']:+.2f} mm "
            f"beyond the control run's; only replay-confirmed gaits answer)"
        )
    else:
        kind = "best verified gait"
        judged = "; verified from the joints, not replayed (slipplan atlas --replay confirms)"
    print(
        f"mu {args.mu:g} on a {slope:+g} deg slope: the atlas's {kind} is "
        f"{row['best_job']} (cell mu {row['mu']:g}, {row['criterion']}): longest step "
        f"{1e3 * row['longest_step_m']:.1f} mm, {row['speed_mps']:.3f} m/s, required mu "
        f"{row['required_mu']:.3f}, friction margin {row['friction_margin']:.3f}{judged}; "
        f"outputs in {args.atlas}/jobs/{row['best_job']}"
    )
    return 0


def _parse_surfaces(items: list[str]) -> dict[str, float]:
    from slipplan.errors import ParameterError

    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            mu = float(value)
        except ValueError:
            mu = None
        if not sep or not name or mu is None:
            raise ParameterError("--surface", item, "NAME=MU, e.g. tile=0.4")
        out[name] = mu
    return out


def _sentence(row: dict) -> str:
    import math

    com = row["com_m"]
    return (
        f"mu {row['mu']:g} on a {math.degrees(row['slope_rad']):.3g} deg slope "
        f"({row['direction']}, COM {row['policy']}): max safe step "
        f"{1e3 * row['step_m']:.1f} mm (horizontal {1e3 * row['horizontal_step_m']:.1f} mm), "
        f"COM at x {1e3 * com[0]:.1f} mm, z {1e3 * com[2]:.1f} mm from the rear foot; "
        f"binding: {row['binding']}"
    )


def _table(rows: list[dict], slope_deg: float, policy: str, direction: str) -> str:
    head = ("surface", "mu", "step mm", "horiz. mm", "COM x mm", "COM z mm", "binding")
    lines = []
    for r in rows:
        if r["step_m"] is None:
            cells = (r["surface"], f"{r['mu']:g}", "none", "-", "-", "-", r["binding"])
        else:
            cells = (
                r["surface"],
                f"{r['mu']:g}",
                f"{1e3 * r['step_m']:.1f}",
                f"{1e3 * r['horizontal_step_m']:.1f}",
                f"{1e3 * r['com_m'][0]:.1f}",
                f"{1e3 * r['com_m'][2]:.1f}",
                r["binding"],
            )
        lines.append(cells)
    widths = [max(len(str(x)) for x in col) for col in zip(head, *lines, strict=True)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    out = [f"max safe step, slope {slope_deg:g} deg {direction}, COM {policy}"]
    out.append(fmt.format(*head).rstrip())
    out += [fmt.format(*cells).rstrip() for cells in lines]
    notes = {r["reason"] for r in rows if r["reason"]}
    out += [f"none: {note}" for note in sorted(notes)]
    return "\n".join(out)
