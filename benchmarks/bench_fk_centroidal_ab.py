"""Benchmark: the batched forward kinematics with the body poses, the world placement and the
centroidal wrench, this tree against another checkout's, interleaved in one process (an A/B).

Under a loaded machine two runs of ``bench_verify.py`` (one per tree) differ by more than
a change of a few per cent; here both versions run alternately in the same process on the
same inputs, so that both see the same load. The other tree's
``slipplan/robots/batched.py``, ``slipplan/verification/centroidal.py`` and
``slipplan/verification/kinematics.py`` (``trajectory_kinematics``) are loaded from
``--baseline`` (a checkout or ``git archive`` of the older commit); everything else is this
tree's. Both walks of ``bench_verify.py``: the bench walk (NAO's arms and head still) and
the same walk with every joint nudged by 1e-13 rad at its last sample (every joint moving).
The script reports the largest differences between both versions' wrenches and
placements (0 when bit for bit the same). Timed: CPU time of the process
(``time.process_time``), medians over the pairs.

Run: ``python benchmarks/bench_fk_centroidal_ab.py --baseline ../old-tree --pairs 100``.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import os
import statistics
import sys
import time
import types
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from _common import benchmark_walk

import slipplan.robots.batched as new_batched
import slipplan.verification.centroidal as new_centroidal
from slipplan.motion.ik import to_joints
from slipplan.robots import load_nao
from slipplan.verification.kinematics import configurations, trajectory_kinematics


def _load(name: str, path: Path, replace: tuple[tuple[str, str], ...] = ()) -> Any:
    """A module from ``path`` under ``name`` (its source with ``replace`` applied)."""
    source = path.read_text()
    for old, new in replace:
        source = source.replace(old, new)
    module = types.ModuleType(name)
    module.__file__ = str(path)
    sys.modules[name] = module
    exec(compile(source, str(path), "exec"), module.__dict__)
    return module


def _version(batched: Any, centroidal: Any, nao: Any) -> tuple[Any, Any, dict]:
    """A tree's FK object, its centroidal module and the keywords ``placed_wrench`` passes
    to ``with_bodies`` there (``scratch=True`` where the tree has the stacks' workspace,
    as at commit b0b20f9)."""
    fk = batched.BatchedForwardKinematics(nao)
    scratch = "scratch" in inspect.signature(fk.with_bodies).parameters
    return fk, centroidal, {"scratch": True} if scratch else {}


def _run(
    version: tuple[Any, Any, dict], q: Any, kin: Any, walk: Any, place: Any, nao: Any
) -> tuple[float, float, float, Any, Any]:
    """CPU seconds of one version's FK with the bodies, of its placement
    (``trajectory_kinematics`` from that FK's relative poses) and of its centroidal wrench,
    and the wrench and the placement."""
    fk, centroidal, keywords = version
    start = time.process_time()
    com, soles, bodies = fk.with_bodies(q, **keywords)
    middle = time.process_time()
    placed = place(walk, nao=nao, relative=(com, soles))
    placed_s = time.process_time()
    wrench = centroidal.centroidal_wrench_from_bodies(kin.times_s, kin.torso_pose, q, bodies, fk)
    return middle - start, placed_s - middle, time.process_time() - placed_s, wrench, placed


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True, help="the other tree")
    parser.add_argument("--pairs", type=int, default=100)
    args = parser.parse_args(argv)
    old_batched = _load("baseline_batched", args.baseline / "slipplan" / "robots" / "batched.py")
    old_centroidal = _load(
        "baseline_centroidal",
        args.baseline / "slipplan" / "verification" / "centroidal.py",
        (("from slipplan.robots.batched import", "from baseline_batched import"),),
    )
    old_kinematics = _load(
        "baseline_kinematics",
        args.baseline / "slipplan" / "verification" / "kinematics.py",
        (("from slipplan.robots.batched import", "from baseline_batched import"),),
    )
    places = {
        "baseline": old_kinematics.trajectory_kinematics,
        "this tree": trajectory_kinematics,
    }
    trajectory = to_joints(benchmark_walk())
    nudged = trajectory.positions_rad.copy()
    nudged[-1] += 1e-13
    moving = dataclasses.replace(trajectory, positions_rad=nudged)
    walks = {"bench walk": trajectory, "every joint moving": moving}
    nao = load_nao()
    print(f"{args.pairs} interleaved pairs, CPU time, medians (ms); baseline {args.baseline}")
    print("| walk | tree | FK + body poses | placement | centroidal wrench | all three |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for label, walk in walks.items():
        q = configurations(walk, nao)
        kin = trajectory_kinematics(walk, nao=nao)
        versions = {
            "baseline": _version(old_batched, old_centroidal, nao),
            "this tree": _version(new_batched, new_centroidal, nao),
        }
        first, second = (_run(versions[v], q, kin, walk, places[v], nao) for v in versions)
        fields = ("com_m", "force_n", "moment_nm", "angular_momentum")
        wrench_diff = max(
            np.max(np.abs(getattr(first[3], f) - getattr(second[3], f))) for f in fields
        )
        placed = ("torso_pose", "sole_pose", "com_m", "com_acc_mps2", "sole_velocity_mps")
        place_diff = max(
            np.max(np.abs(getattr(first[4], f) - getattr(second[4], f))) for f in placed
        )
        times: dict[str, list[tuple[float, float, float]]] = {name: [] for name in versions}
        for i in range(args.pairs):
            for version in ("baseline", "this tree") if i % 2 else ("this tree", "baseline"):
                run = _run(versions[version], q, kin, walk, places[version], nao)
                times[version].append(run[:3])
        for version, runs in times.items():
            parts = [statistics.median(r[i] for r in runs) * 1e3 for i in range(3)]
            all_ms = statistics.median(sum(r) for r in runs) * 1e3
            print(f"| {label} | {version} | {parts[0]:.3f} | {parts[1]:.3f} | {parts[2]:.3f} | "
                  f"{all_ms:.3f} |")  # fmt: skip
        print(f"| {label} | largest difference (wrench, placement) | {wrench_diff:.1e} | "
              f"{place_diff:.1e} | | |")  # fmt: skip
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
