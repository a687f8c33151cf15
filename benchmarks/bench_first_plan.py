"""First plan of a fresh process: ``slipplan plan problems/flat_wood.toml`` end to end, today's
path (``--no-cache``: build the NLP and create the solver) against a warm on-disk solver cache,
interleaved in one run.

    .venv/bin/python benchmarks/bench_first_plan.py [--repeats 7] [--problem PATH]

Each run is a new ``python -m slipplan plan`` subprocess (imports, problem file, NLP, solver,
solve, re-check, plan.json and the three figures), timed from the parent. The cache lives in a
temporary folder (``SLIPPLAN_CACHE_DIR``); one untimed run fills it first (its time, with the
cache write, is reported as "first run"). Besides the wall times, the medians of the
plan.json timers say where the time goes; ``python -c "import slipplan.commands.plan"`` and
a bare interpreter are measured alongside as the start-up floor.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TIMERS = ("build_s", "cache_load_s", "solver_create_s", "cache_save_s", "solve_s", "recheck_s")


def run_plan(problem: Path, out: Path, env: dict[str, str], no_cache: bool) -> tuple[float, dict]:
    """Wall time (s) of one fresh ``slipplan plan`` process, and its plan.json."""
    cmd = [sys.executable, "-m", "slipplan", "plan", str(problem), "-o", str(out), "--force"]
    if no_cache:
        cmd.append("--no-cache")
    start = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    wall = time.perf_counter() - start
    return wall, json.loads((out / "plan.json").read_text())


def run_python(code: str, env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], env=env, check=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--problem", type=Path, default=ROOT / "problems" / "flat_wood.toml")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="slipplan-bench-") as tmp:
        env = {**os.environ, "SLIPPLAN_CACHE": "on", "SLIPPLAN_CACHE_DIR": str(Path(tmp) / "c")}
        out = Path(tmp) / "out"
        first, first_plan = run_plan(args.problem, out, env, no_cache=False)
        assert first_plan["solver"]["cache"] == "miss", first_plan["solver"]
        walls: dict[str, list[float]] = {"today (--no-cache)": [], "warm cache": []}
        timers: dict[str, dict[str, list[float]]] = {k: {t: [] for t in TIMERS} for k in walls}
        floors: dict[str, list[float]] = {"python -c pass": [], "import slipplan.commands.plan": []}
        plans: dict[str, dict] = {}
        for _ in range(args.repeats):
            for mode in walls:
                wall, data = run_plan(args.problem, out, env, no_cache=mode.startswith("today"))
                expected = "disabled" if mode.startswith("today") else "disk"
                assert data["solver"]["cache"] == expected, data["solver"]
                walls[mode].append(wall)
                for t in TIMERS:
                    timers[mode][t].append(float(data["timings"].get(t, 0.0)))
                data.pop("timings")
                data["solver"].pop("cache")
                plans[mode] = data
            floors["python -c pass"].append(run_python("pass", env))
            floors["import slipplan.commands.plan"].append(
                run_python("import slipplan.commands.plan", env)
            )
        same = plans["today (--no-cache)"] == plans["warm cache"]
    load = os.getloadavg()[0]
    print(f"problem: {args.problem.name}; {args.repeats} interleaved repeats (medians); "
          f"load average {load:.2f}")  # fmt: skip
    print(f"first run (fills the cache, includes writing it): {first:.3f} s "
          f"(cache_save_s {first_plan['timings']['cache_save_s']:.3f} s)")  # fmt: skip
    print("| mode | wall s | " + " | ".join(TIMERS) + " |")
    print("| --- | ---: |" + " ---: |" * len(TIMERS))
    for mode, values in walls.items():
        cells = " | ".join(f"{statistics.median(timers[mode][t]):.3f}" for t in TIMERS)
        print(f"| {mode} | {statistics.median(values):.3f} | {cells} |")
    for name, values in floors.items():
        print(f"| {name} | {statistics.median(values):.3f} |" + " |" * len(TIMERS))
    today = statistics.median(walls["today (--no-cache)"])
    warm = statistics.median(walls["warm cache"])
    verdict = "met" if warm <= 0.6 else "not met"
    print(f"warm / today: {warm / today:.2f} ({today / warm:.1f}x faster); target warm <= 0.6 s: "
          f"{verdict}; identical plan.json numbers: {same}")  # fmt: skip


if __name__ == "__main__":
    main()
