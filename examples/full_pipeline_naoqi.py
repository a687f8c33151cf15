"""The full pipeline to NAOqi: plan a problem, map it to NAO joints, verify them from the
joint angles alone, and write the angles in the shape ``ALMotion.angleInterpolation`` takes.

On a robot (NAOqi 2.1, Python 2 SDK), the written file plays back with::

    import json, qi
    session = qi.Session(); session.connect("tcp://nao.local:9559")
    motion = session.service("ALMotion")
    data = json.load(open("joints_naoqi.json"))
    motion.angleInterpolation(data["names"], data["angleLists"], data["timeLists"], True)

Run headless (no robot needed)::

    python examples/full_pipeline_naoqi.py -o out/pipeline --force
    python examples/full_pipeline_naoqi.py problems/flat_carpet.toml -o out/carpet
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from slipplan.errors import SlipplanError
from slipplan.pipeline import run


def main(argv: Sequence[str] | None = None) -> int:
    """Run the pipeline; exit 0 verified, 1 slip found, 2 error."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problem", nargs="?", default=None, help="problem file (default: wood)")
    parser.add_argument("-o", "--out", default="out/pipeline", help="output folder")
    parser.add_argument("--force", action="store_true", help="overwrite earlier outputs")
    args = parser.parse_args(argv)

    def progress(stage: str, seconds: float) -> None:
        print(f"  {stage:<8} {seconds * 1e3:8.1f} ms", file=sys.stderr)

    try:
        result = run(args.problem, args.out, force=args.force, progress=progress)
    except SlipplanError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    naoqi = json.loads(result.outputs["joints_naoqi.json"].read_text(encoding="utf-8"))
    print(result.summary(), end="")
    print(
        f"NAOqi file: {result.outputs['joints_naoqi.json']} ({len(naoqi['names'])} joints, "
        f"{len(naoqi['timeLists'][0])} keys each, last at {naoqi['timeLists'][0][-1]:.2f} s)"
    )
    return 0 if result.verified else 1


if __name__ == "__main__":
    raise SystemExit(main())
