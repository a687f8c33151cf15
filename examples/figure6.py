"""The paper's Figure 6: where NAO's hip may stand with both feet sticking.

For each feet distance D and friction coefficient mu, every hip position of a 1 mm grid is
labelled unreachable (light grey: a leg outside 55-200 mm, or the COM not between the feet),
stick (dark grey) or slip (black), by Algorithm 1 with the stick condition of eq. 15.

Run headless::

    python examples/figure6.py -o figure6.png
    python examples/figure6.py -o small.png --d-mm 70 --mu 0.5 --resolution-mm 2
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from slipplan.model.regions import Region, region_map
from slipplan.plots.regions import figure6, shared_margins_m


def main(argv: Sequence[str] | None = None) -> int:
    """Draw the figure and print the share of reachable hip positions that stick."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", default="figure6.png", help="PNG file to write")
    parser.add_argument("--d-mm", type=float, nargs="+", default=[5.0, 70.0, 140.0])
    parser.add_argument("--mu", type=float, nargs="+", default=[0.25, 0.5, 0.9])
    parser.add_argument("--resolution-mm", type=float, default=1.0)
    args = parser.parse_args(argv)

    d_m = [d * 1e-3 for d in args.d_mm]
    margins = shared_margins_m(d_m)
    maps = [
        [
            region_map(d, mu, resolution_m=args.resolution_mm * 1e-3, x_margin_m=pad)
            for mu in args.mu
        ]
        for d, pad in zip(d_m, margins, strict=True)
    ]
    for row in maps:
        for m in row:
            reachable = (m.labels != Region.UNREACHABLE).sum()
            stick = (m.labels == Region.STICK).sum()
            share = stick / reachable if reachable else 0.0
            print(
                f"D = {m.D_m * 1e3:5.1f} mm, mu = {m.mu:.2f}: {share:6.1%} of reachable hips stick"
            )
    figure6(maps).savefig(args.output, dpi=150)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
