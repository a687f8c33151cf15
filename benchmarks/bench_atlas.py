"""Atlas engines: jobs per second on Dask distributed against the local engine, same run.

Two measurements, each on both engines with two single-threaded worker processes:

1. **Real jobs**: a small spec (8 jobs: 4 mu x 2 step lengths, four steps on level ground,
   the full pipeline without figures). The local engine starts its worker processes inside
   the run (cold: imports and NLP builds included); the Dask cluster is started first (its
   start-up time is reported on its own), then the spec runs twice on it: cold workers, then
   warm workers (the processes and their planner cache kept from the first run, as a
   long-lived cluster keeps them).
2. **Per-job overhead**: the same driver with a no-op job function (it writes one small
   file), at two job counts (16 and 196 by default). The difference of the wall times over the
   difference of the counts is what each job costs the engine and the driver (problem
   loading, fingerprint, submission, result transfer, writing the job folder and its
   done.json) on top of its own work; the rest is the run's fixed cost (worker start-up for
   the local engine, the final tables and figure).

Usage::

    python benchmarks/bench_atlas.py [--noop-side 14]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

from distributed import Client, LocalCluster

from slipplan.atlas import DaskEngine, LocalEngine, run_atlas

ROOT = Path(__file__).resolve().parents[1]
REAL = "mu = [0.3, 0.5, 0.7, 0.9]\nsteps = [4]\nstep_length_m = [0.04, 0.08]\n"


def noop_job(problem, out_dir, *, force, progress, figures):
    """A job that does nothing but write one small file (the engine's overhead)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "noop.txt").write_text("ok\n", encoding="utf-8")
    return SimpleNamespace(
        verified=True, status="verified", timings_s={}, outputs={"noop.txt": out / "noop.txt"}
    )


def write_spec(folder: Path, text: str) -> Path:
    path = folder / "spec.toml"
    base = (ROOT / "problems" / "flat_wood.toml").as_posix()
    path.write_text(f'base = "{base}"\n{text}', encoding="utf-8")
    return path


def timed(spec: Path, out: Path, engine, job_fn=None) -> tuple[float, int]:
    start = time.perf_counter()
    result = run_atlas(spec, out, engine=engine, progress=False, force=True, job_fn=job_fn)
    wall = time.perf_counter() - start
    assert result.complete, result.counts
    return wall, len(result.rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--noop-side", type=int, default=14, help="no-op grid side: side^2 jobs, and 16 [14]"
    )
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        real_spec = write_spec(folder, REAL)
        noop_specs = []
        for side in (4, args.noop_side):
            mus = ", ".join(f"{0.1 + 0.001 * i:.3f}" for i in range(side))
            lengths = ", ".join(f"{0.01 + 0.001 * i:.3f}" for i in range(side))
            (folder / f"noop{side}").mkdir()
            text = f"mu = [{mus}]\nsteps = [4]\nstep_length_m = [{lengths}]\n"
            noop_specs.append(write_spec(folder / f"noop{side}", text))

        wall, n = timed(real_spec, folder / "local", LocalEngine(2))
        rows.append(("real jobs, local engine (cold workers)", n, wall))
        start = time.perf_counter()
        with (
            LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster,
            Client(cluster) as client,
        ):
            cluster_s = time.perf_counter() - start
            wall, n = timed(real_spec, folder / "dask", DaskEngine(client))
            rows.append(("real jobs, dask (cold workers)", n, wall))
            wall, n = timed(real_spec, folder / "dask", DaskEngine(client))
            rows.append(("real jobs, dask (warm workers)", n, wall))
            for i, spec in enumerate(noop_specs):
                wall, n = timed(spec, folder / f"dask-noop{i}", DaskEngine(client), noop_job)
                rows.append(("no-op jobs, dask", n, wall))
        for i, spec in enumerate(noop_specs):
            wall, n = timed(spec, folder / f"local-noop{i}", LocalEngine(2), noop_job)
            rows.append(("no-op jobs, local engine", n, wall))

    print(f"Dask LocalCluster start-up (2 workers): {cluster_s:.2f} s")
    print("| run | jobs | wall s | jobs/s | s/job |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, n, wall in rows:
        print(f"| {name} | {n} | {wall:.2f} | {n / wall:.2f} | {wall / n:.3f} |")
    local, dask = rows[0][2], rows[1][2]
    print(f"dask / local wall time, real jobs, both cold: {dask / local:.2f}")
    for engine, (small, large) in (("dask", rows[3:5]), ("local", rows[5:7])):
        per_job = (large[2] - small[2]) / (large[1] - small[1])
        fixed = small[2] - small[1] * per_job
        print(f"{engine}: per-job overhead {1e3 * per_job:.1f} ms, fixed cost {fixed:.2f} s")


if __name__ == "__main__":
    main()
