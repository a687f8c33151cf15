"""``slipplan chart``: the paper's Figure 6 (stick/slip regions of the hip) as a PNG."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

NAME = "chart"
HELP = "draw the paper's Figure 6: stick/slip regions of the hip per feet distance D and mu"

_EPILOG = """\
One panel per (D, mu): rows are the feet distances, columns the friction coefficients.
Light grey: the COM cannot be there (a leg shorter than 55 mm or longer than 200 mm, or the
COM not between the feet); dark grey: both feet stick; black: a foot slips. Distances are in
millimetres like the paper (--d-mm, --resolution-mm); the legs are the paper's Table 1.
--data also writes the label grids (npz: D_m, mu, h_m, and x_m_<i>_<j>, labels_<i>_<j> for
distance i and mu j; labels 0 unreachable, 1 stick, 2 slip). Existing files are never
overwritten without --force.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan chart``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument(
        "-o",
        "--output",
        default="figure6.png",
        metavar="FILE",
        help="output image (PNG by default; .pdf/.svg also work) [figure6.png]",
    )
    parser.add_argument(
        "--d-mm",
        type=float,
        nargs="+",
        default=[5.0, 70.0, 140.0],
        metavar="MM",
        help="distances between the feet, in mm [5 70 140]",
    )
    parser.add_argument(
        "--mu",
        type=float,
        nargs="+",
        default=[0.25, 0.5, 0.9],
        metavar="MU",
        help="friction coefficients [0.25 0.5 0.9]",
    )
    parser.add_argument(
        "--resolution-mm",
        type=float,
        default=1.0,
        metavar="MM",
        help="hip grid spacing, in mm [1]",
    )
    parser.add_argument("--data", metavar="FILE.npz", help="also write the label grids (npz)")
    parser.add_argument("--force", action="store_true", help="overwrite existing output files")


def run(args: argparse.Namespace) -> int:
    """Run ``slipplan chart``."""
    import numpy as np

    from slipplan._io import check_image_file, check_output_file, write_files
    from slipplan._validate import check_range, check_scalar
    from slipplan.errors import ParameterError
    from slipplan.model.regions import region_map
    from slipplan.plots.regions import figure6, shared_margins_m

    d_m = check_range("--d-mm", args.d_mm, 0.0, None, low_inclusive=False, unit="mm") * 1e-3
    mus = check_range("--mu", args.mu, 0.0, None, low_inclusive=False)
    res_m = 1e-3 * check_scalar("--resolution-mm", args.resolution_mm, 0.1, 50.0, unit="mm")
    outputs = [check_image_file("--output", args.output, force=args.force)]
    if args.data is not None:
        outputs.append(check_output_file("--data", args.data, force=args.force, suffixes=[".npz"]))
        if outputs[1].resolve() == outputs[0].resolve():
            raise ParameterError("--data", args.data, "a file other than --output")

    margins = shared_margins_m(d_m)
    maps = [
        [region_map(d, mu, resolution_m=res_m, x_margin_m=pad) for mu in mus]
        for d, pad in zip(d_m, margins, strict=True)
    ]
    fig = figure6(maps)
    files: list[tuple[Path, Callable[[Path], object]]] = [
        (outputs[0], lambda tmp: fig.savefig(tmp, format=outputs[0].suffix[1:].lower(), dpi=150))
    ]
    if args.data:
        arrays: dict[str, np.ndarray] = {"D_m": d_m, "mu": mus, "h_m": maps[0][0].h_m}
        for i, row in enumerate(maps):
            for j, m in enumerate(row):
                arrays[f"x_m_{i}_{j}"] = m.x_m
                arrays[f"labels_{i}_{j}"] = m.labels

        def write_npz(tmp: Path) -> None:
            with tmp.open("wb") as handle:
                np.savez_compressed(handle, allow_pickle=False, **arrays)  # type: ignore[arg-type]

        files.append((outputs[1], write_npz))
    write_files(files, force=args.force)  # both or neither
    print(f"wrote {outputs[0]} ({len(d_m)} x {len(mus)} panels)")
    if args.data:
        print(f"wrote {outputs[1]}")
    return 0
