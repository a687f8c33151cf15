"""How long a step is safe on this floor? Maximum safe steps for common surfaces and slopes.

For each surface (mu) and slope, the largest distance between NAO's feet at which a posture
with both feet sticking exists inside the leg-length range, with the COM placed freely or kept
centred above the feet, walking up or down the slope (closed forms of slipplan.model.safestep). A
slope steeper than the friction angle has no safe step at all.

Run headless::

    python examples/max_safe_step_table.py
    python examples/max_safe_step_table.py --slopes-deg 0 10 --leg-mm 99.9 202.9
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from slipplan.model.robot import RobotParams
from slipplan.model.safestep import SURFACES, surface_table

#: Common floors and their friction coefficients against NAO's rubber soles (approximate).
COMMON_SURFACES = {**SURFACES, "polished floor": 0.3, "wet tiles": 0.15, "rubber mat": 1.0}


def main(argv: Sequence[str] | None = None) -> int:
    """Print one Markdown table per slope."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slopes-deg", type=float, nargs="+", default=[0.0, 5.0, 10.0, 20.0])
    parser.add_argument(
        "--leg-mm",
        type=float,
        nargs=2,
        default=[55.0, 200.0],
        metavar=("MIN", "MAX"),
        help="leg-length range, hip to foot (mm; default the paper's Table 1, 55-200)",
    )
    args = parser.parse_args(argv)
    robot = RobotParams(leg_min_m=args.leg_mm[0] * 1e-3, leg_max_m=args.leg_mm[1] * 1e-3)

    print(f"point-leg robot, legs {robot.leg_min_m * 1e3:.1f}-{robot.leg_max_m * 1e3:.1f} mm")
    for slope in args.slopes_deg:
        print(f"\nslope {slope:g} deg (up; COM free / centred above the feet)\n")
        print("| surface | mu | free step (mm) | centred step (mm) | binding |")
        print("| --- | ---: | ---: | ---: | --- |")
        free = surface_table(COMMON_SURFACES, slope, policy="free", robot=robot).rows()
        centred = surface_table(COMMON_SURFACES, slope, policy="centred", robot=robot).rows()
        for f, c in zip(free, centred, strict=True):
            fs = f"{f['step_m'] * 1e3:.1f}" if f["step_m"] is not None else "none"
            cs = f"{c['step_m'] * 1e3:.1f}" if c["step_m"] is not None else "none"
            why = f["binding"] if f["step_m"] is not None else f["reason"]
            print(f"| {f['surface']} | {f['mu']:.2f} | {fs} | {cs} | {why} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
