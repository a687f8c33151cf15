"""First plan of a fresh process: ``slipplan plan problems/flat_wood.toml`` end to end, today's
path (``--no-cache``: build the NLP and create the solver) against a warm on-disk solver cache,
interleaved in one run.

    .venv/bin/python benchmarks/bench_first_plan.py [--repeats 7] [--problem PATH]
        [--baseline-src DIR]

Each run is a new ``python -m slipplan plan`` subprocess (imports, problem file, NLP, solver,
solve, re-check and plan.json; with ``--figures`` the three figures too), timed from the
parent. The baseline source runs as given, with its defaults (a source from before
``--figures`` drew the figures by default; its compiled library stays off). The cache lives
in a temporary folder (``SLIPPLAN_CACHE_DIR``); one untimed run fills it first (its time,
with the cache write and the compile of its library, if ``SLIPPLAN_CACHE_COMPILE`` is on, is
reported as "first run"; ``--fastip``: one more for fastip's). Besides the wall and CPU
times, the medians of the plan.json timers say where the time goes;
``python -c "import slipplan.planner"`` and a bare interpreter are measured alongside as the
start-up floor (numpy, casadi and the planner's modules).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TIMERS = ("build_s", "cache_load_s", "solver_create_s", "solve_s", "recheck_s")


_cpu: list[float] = []  # CPU time (user + system, s) of each run_plan process, in order


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_plan(
    problem: Path, out: Path, env: dict[str, str], flags: tuple[str, ...]
) -> tuple[float, dict]:
    """Wall time (s) of one fresh ``slipplan plan`` process, and its plan.json (its CPU time
    is appended to ``_cpu``)."""
    cmd = [sys.executable, "-m", "slipplan", "plan", str(problem), "-o", str(out), "--force"]
    cpu = _children_cpu()
    start = time.perf_counter()
    # run outside the checkout, so that PYTHONPATH (--baseline-src) decides which code runs
    subprocess.run([*cmd, *flags], env=env, check=True, capture_output=True, cwd=out.parent)
    wall = time.perf_counter() - start
    _cpu.append(_children_cpu() - cpu)
    return wall, json.loads((out / "plan.json").read_text())


def _largest_gap(a: object, b: object) -> float:
    """The largest absolute difference between the numbers of two plan.json trees (inf where
    their shapes or other fields differ)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return math.inf
        return max((_largest_gap(a[k], b[k]) for k in a), default=0.0)
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return math.inf
        return max((_largest_gap(x, y) for x, y in zip(a, b, strict=True)), default=0.0)
    numeric = (int, float)
    if isinstance(a, numeric) and isinstance(b, numeric) and not isinstance(a, bool):
        return abs(float(a) - float(b))
    return 0.0 if a == b else math.inf


def run_python(code: str, env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], env=env, check=True, cwd=tempfile.gettempdir())
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--problem", type=Path, default=ROOT / "problems" / "flat_wood.toml")
    parser.add_argument(
        "--baseline-src",
        type=Path,
        default=None,
        help="a source tree of the code before the cache (e.g. `git archive` of main), run "
        "with PYTHONPATH=it as one more mode",
    )
    parser.add_argument(
        "--fastip",
        action="store_true",
        help="two more modes: --solver fastip with --no-cache and with its Functions cached",
    )
    args = parser.parse_args()
    args.problem = args.problem.resolve()
    modes: dict[str, tuple[tuple[str, ...], str | None]] = {}
    if args.baseline_src is not None:
        modes["baseline source, its warm cache"] = ((), None)
    modes["--no-cache"] = (("--no-cache",), "disabled")
    modes["warm cache"] = ((), "disk")
    modes["--figures --no-cache"] = (("--figures", "--no-cache"), "disabled")
    modes["--figures, warm cache"] = (("--figures",), "disk")
    if args.fastip:
        modes["--solver fastip --no-cache"] = (("--solver", "fastip", "--no-cache"), "disabled")
        modes["--solver fastip, warm cache"] = (("--solver", "fastip"), "disk")
    with tempfile.TemporaryDirectory(prefix="slipplan-bench-") as tmp:
        env = {
            **os.environ,
            "SLIPPLAN_CACHE": "on",
            "SLIPPLAN_CACHE_COMPILE": os.environ.get("SLIPPLAN_CACHE_COMPILE", "on"),
            "SLIPPLAN_CACHE_DIR": str(Path(tmp) / "c"),
        }
        # after the first run on a machine Python's bytecode cache exists (an installed
        # package ships it): a PYTHONDONTWRITEBYTECODE environment would recompile every
        # module in every process
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        # the baseline as a user ran it: its defaults (no compiled library)
        base_env = {**env, "PYTHONPATH": str(args.baseline_src or ""),
                    "SLIPPLAN_CACHE_COMPILE": "off"}  # fmt: skip
        out = Path(tmp) / "out"
        first, first_plan = run_plan(args.problem, out, env, ())
        assert first_plan["solver"]["cache"] == "miss", first_plan["solver"]
        if args.baseline_src is not None:  # fill the baseline's own cache file (untimed)
            run_plan(args.problem, out, base_env, ())
        fast_first: dict = {}
        if args.fastip:  # fill fastip's file (untimed in the table; reported below)
            _, fast_first = run_plan(args.problem, out, env, ("--solver", "fastip"))
        walls: dict[str, list[float]] = {k: [] for k in modes}
        cpus: dict[str, list[float]] = {k: [] for k in modes}
        timers: dict[str, dict[str, list[float]]] = {k: {t: [] for t in TIMERS} for k in modes}
        floors: dict[str, list[float]] = {"python -c pass": [], "import slipplan.planner": []}
        plans: dict[str, dict] = {}
        for _ in range(args.repeats):
            for mode, (flags, expected) in modes.items():
                wall, data = run_plan(args.problem, out, env if expected else base_env, flags)
                if expected is not None:
                    assert data["solver"]["cache"] == expected, data["solver"]
                    data["solver"].pop("cache")
                    data["solver"].pop("compiled", None)
                walls[mode].append(wall)
                cpus[mode].append(_cpu[-1])
                for t in TIMERS:
                    timers[mode][t].append(float(data["timings"].get(t, 0.0)))
                data.pop("timings")
                data.pop("solver", None)
                plans[mode] = data
            floors["python -c pass"].append(run_python("pass", env))
            floors["import slipplan.planner"].append(run_python("import slipplan.planner", env))
        same = all(
            p == plans["--no-cache"]
            for m, p in plans.items()
            if "fastip" not in m and not m.startswith("baseline")
        )
        baseline_gap = (
            _largest_gap(plans["baseline source, its warm cache"], plans["--no-cache"])
            if args.baseline_src is not None
            else None
        )
        same_fast = plans.get("--solver fastip --no-cache") == plans.get(
            "--solver fastip, warm cache"
        )
    load = os.getloadavg()[0]
    print(f"problem: {args.problem.name}; {args.repeats} interleaved repeats (medians); "
          f"load average {load:.2f}")  # fmt: skip
    saved = first_plan["timings"]
    print(f"first run (fills the cache, includes writing and compiling it): {first:.3f} s "
          f"(cache_save_s {saved['cache_save_s']:.3f} s, cache_compile_s "
          f"{saved.get('cache_compile_s', 0.0):.3f} s)")  # fmt: skip
    print(f"first run's CPU time (user + system): {_cpu[0]:.3f} s")
    if fast_first:
        saved = fast_first["timings"]
        print(f"fastip's first run: CPU {_cpu[2 if args.baseline_src else 1]:.3f} s, "
              f"cache_save_s {saved['cache_save_s']:.3f} s, cache_compile_s "
              f"{saved.get('cache_compile_s', 0.0):.3f} s")  # fmt: skip
    print("| mode | wall s | CPU s | " + " | ".join(TIMERS) + " |")
    print("| --- | ---: | ---: |" + " ---: |" * len(TIMERS))
    for mode, values in walls.items():
        cells = " | ".join(f"{statistics.median(timers[mode][t]):.3f}" for t in TIMERS)
        cpu = statistics.median(cpus[mode])
        print(f"| {mode} | {statistics.median(values):.3f} | {cpu:.3f} | {cells} |")
    for name, values in floors.items():
        print(f"| {name} | {statistics.median(values):.3f} | |" + " |" * len(TIMERS))
    reference = "baseline source, its warm cache" if args.baseline_src else "--no-cache"
    today = statistics.median(walls[reference])
    for mode in ("warm cache", "--figures, warm cache", "--solver fastip, warm cache"):
        if mode not in walls:
            continue
        warm = statistics.median(walls[mode])
        verdict = "met" if warm <= 0.6 else "not met"
        cpu = statistics.median(cpus[mode])
        print(f"{mode} / {reference}: {warm / today:.2f} ({today / warm:.1f}x faster); "
              f"target <= 0.6 s: {verdict} (wall {warm:.3f} s, CPU {cpu:.3f} s)")  # fmt: skip
    print(f"identical plan.json numbers in every IPOPT mode of this source: {same}")
    if baseline_gap is not None:
        print(f"largest difference of any plan.json number from the baseline source's plan: "
              f"{baseline_gap:.3g}")  # fmt: skip
    if args.fastip:
        print(f"identical plan.json numbers in both fastip modes: {same_fast}")


if __name__ == "__main__":
    main()
