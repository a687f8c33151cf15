"""What a solver-cache file holds and what reading it costs: each section's size, each IPOPT
function's instructions, size and deserialisation CPU time (the whole solver from a Python
string and from a file, as the cache reads it), and the same for a solver built
on the NLP with casadi's common-subexpression elimination (``cse``), in the same run.

    .venv/bin/python benchmarks/bench_cache_file.py [--problem PATH] [--repeats 3]

The file is written into a temporary folder by a cold :func:`slipplan.planner.plan`. CPU
times are this process's (user + system), the fastest of ``--repeats``. The ``cse`` solver is
``nlpsol`` on ``nlp`` rebuilt as an SX Function with ``{"cse": True}`` (casadi's nlpsol does
not pass ``cse`` to the functions it derives: its ``common_options`` refuse it); its cold
solve is compared with the default solver's (iterations, largest difference in x).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi
import numpy as np

from slipplan.planner import build_nlp, plan
from slipplan.planner.cache import SolverCache
from slipplan.planner.solve import solver_options
from slipplan.problem import load_problem

ROOT = Path(__file__).resolve().parents[1]
FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")


def cpu(call, repeats: int) -> float:  # type: ignore[no-untyped-def]
    """The fastest CPU time (s) of ``call()`` over ``repeats``."""
    best = float("inf")
    for _ in range(repeats):
        start = time.process_time()
        call()
        best = min(best, time.process_time() - start)
    return best


def describe(label: str, solver: casadi.Function, repeats: int) -> None:
    text = solver.serialize()
    whole = cpu(lambda: casadi.Function.deserialize(text), repeats)
    total = 0
    for name in FUNCTIONS:
        fn = solver.get_function(name)
        piece = fn.serialize()
        total += fn.n_instructions()
        load = cpu(lambda piece=piece: casadi.Function.deserialize(piece), repeats)
        print(f"| {label} | {name} | {fn.n_instructions()} | {len(piece) / 1e6:.2f} | "
              f"{load:.3f} |")  # fmt: skip
    print(f"| {label} | whole solver | {total} | {len(text) / 1e6:.2f} | {whole:.3f} |")
    with tempfile.TemporaryDirectory(prefix="slipplan-bench-") as tmp:
        target = Path(tmp) / "solver"
        solver.save(str(target))  # how the cache file's solver file is written (and read)
        (Path(tmp) / "text").write_text(text, encoding="latin-1")
        read = cpu(lambda: casadi.FileDeserializer(str(target)).unpack(), repeats)
        size = target.stat().st_size
        fresh = fresh_reads(Path(tmp), repeats)
    print(f"| {label} | whole solver, from a file | {total} | {size / 1e6:.2f} | {read:.3f} |")
    print(f"| {label} | whole solver, fresh processes (medians): from a string / from a file "
          f"| {total} | | {fresh[0]:.3f} / {fresh[1]:.3f} |")  # fmt: skip


#: One read of the solver in a new process (as a first plan reads it), its CPU time printed:
#: from the text as a Python string (the cache before format 3) or from its own file.
READ = {
    "string": "text = open('text', encoding='latin-1').read()\n"
    "t = time.process_time(); casadi.Function.deserialize(text)",
    "file": "t = time.process_time(); casadi.FileDeserializer('solver').unpack()",
}


def fresh_reads(folder: Path, repeats: int) -> tuple[float, float]:
    """Median CPU time (s) of deserialising the solver in a fresh process, from a string and
    from a file, the two interleaved ``repeats`` times (at least 3)."""
    times: dict[str, list[float]] = {"string": [], "file": []}
    for _ in range(max(3, repeats)):
        for how, code in READ.items():
            script = f"import time, casadi\n{code}\nprint(time.process_time() - t)"
            run = subprocess.run([sys.executable, "-c", script], cwd=folder, check=True,
                                 capture_output=True, text=True)  # fmt: skip
            times[how].append(float(run.stdout.split()[-1]))
    return statistics.median(times["string"]), statistics.median(times["file"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problem", type=Path, default=ROOT / "problems" / "flat_wood.toml")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    problem = load_problem(args.problem)
    with tempfile.TemporaryDirectory(prefix="slipplan-bench-") as tmp:
        plan(problem, cache=SolverCache(directory=tmp, disk=True))
        path = next(Path(tmp).glob("*.slipplan-solver"))
        with path.open("rb") as fh:
            fh.readline()
            header = json.loads(fh.readline())
        print(f"{path.name}: {path.stat().st_size / 1e6:.1f} MB")
        for name, size, _ in header["sections"]:
            print(f"  section {name}: {size / 1e6:.2f} MB")
        print(f"  solver file beside it: {header['solver_file'][0] / 1e6:.2f} MB")
    cache = SolverCache(disk=False)
    nlp = build_nlp(problem, cache=cache)
    opts = problem.solver
    options = solver_options("ipopt", opts.max_iter, opts.tol, False, None, opts.max_time_s)
    plain = nlp.structure.nlp
    x = casadi.SX.sym("x", plain.sparsity_in(0))
    p = casadi.SX.sym("p", plain.sparsity_in(1))
    cse = casadi.Function("nlp", [x, p], plain(x, p), ["x", "p"], ["f", "g"], {"cse": True})
    print(f"nlp instructions: {plain.n_instructions()}, with cse {cse.n_instructions()}")
    print("| solver | function | instructions | MB | deserialise CPU s |")
    print("| --- | --- | ---: | ---: | ---: |")
    inputs = dict(x0=nlp.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg, p=nlp.p)
    results = {}
    for label, fn in (("default", plain), ("cse", cse)):
        solver = casadi.nlpsol("bench", "ipopt", fn, options)
        describe(label, solver, args.repeats)
        solved = solver(**inputs)
        results[label] = (np.asarray(solved["x"]).ravel(), solver.stats()["iter_count"])
    gap = float(np.max(np.abs(results["default"][0] - results["cse"][0])))
    print(f"cold solve: {results['default'][1]} iterations (default), {results['cse'][1]} (cse);"
          f" largest difference in x {gap:.2e}")  # fmt: skip


if __name__ == "__main__":
    main()
