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

Exit status: 0 ok; 2 bad input or no safe step (slope at or beyond the friction angle).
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
    parser.add_argument("--json", action="store_true", help="print JSON (SI units)")
    parser.add_argument(
        "--atlas",
        metavar="OUT",
        help="answer from a `slipplan atlas` folder (NAO's verified gaits; needs --mu)",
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


def _from_atlas(args: argparse.Namespace) -> int:
    """The best verified gait of an atlas for --mu and the signed slope (down: negative)."""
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
    print(
        f"mu {args.mu:g} on a {slope:+g} deg slope: the atlas's best verified gait is "
        f"{row['best_job']} (cell mu {row['mu']:g}, {row['criterion']}): longest step "
        f"{1e3 * row['longest_step_m']:.1f} mm, {row['speed_mps']:.3f} m/s, required mu "
        f"{row['required_mu']:.3f}, friction margin {row['friction_margin']:.3f}; outputs in "
        f"{args.atlas}/jobs/{row['best_job']}"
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
