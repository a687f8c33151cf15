"""The atlas on a real Dask cluster (two worker processes) against the local engine: the same
table, a killed worker's job completed by the other, Ctrl-C and resume, an edited spec."""

from __future__ import annotations

import io
import math
import os
import signal
import socket
import sys
import threading
import time
from pathlib import Path

import cloudpickle
import pyarrow.parquet as pq
import pytest
from distributed import Client, LocalCluster

from slipplan.atlas import DaskEngine, LocalEngine, run_atlas
from slipplan.batch import Outcome

# the helpers below run on the workers, which cannot import this test module
cloudpickle.register_pickle_by_value(sys.modules[__name__])

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
#: Columns that differ between runs of the same job (times, where it ran).
VARYING = {"build_s", "solve_s", "wall_s", "worker", "resumed"}
#: Four cheap jobs: 2 cells x 2 step lengths, four steps on level ground.
#: 4 and 6 cm steps, the cheapest; four 8 cm steps verify too since the goal is where the feet
#: end (test_four_8cm_steps_end_standing_and_verify)
TINY = "mu = [0.3, 0.9]\nslope_deg = [0.0]\nsteps = [4]\nstep_length_m = [0.04, 0.06]\n"


def write_spec(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "spec.toml"
    base = (PROBLEMS / "flat_wood.toml").as_posix()
    path.write_text(f'base = "{base}"\ncriterion = "longest_step"\n{text}', encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def client():
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as dask_client,
    ):
        yield dask_client


@pytest.fixture(scope="module")
def local_result(tmp_path_factory):
    folder = tmp_path_factory.mktemp("local")
    return run_atlas(
        write_spec(folder, TINY), folder / "out", engine=LocalEngine(2), progress=False
    )


def table(path: Path, stem: str) -> list[dict]:
    rows = pq.read_table(str(path / f"{stem}.parquet")).to_pylist()
    return [{k: v for k, v in r.items() if k not in VARYING and not k.endswith("_s")} for r in rows]


def assert_same_rows(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.keys() == y.keys()
        for key in x:
            if isinstance(x[key], float) and isinstance(y[key], float):
                assert y[key] == pytest.approx(x[key], rel=1e-6, abs=1e-9), key
            else:
                assert x[key] == y[key], key


def test_dask_gives_the_local_engines_table_and_workers_keep_their_cache(
    client, local_result, tmp_path
):
    local = local_result
    assert local.counts["solved-verified"] == 4
    # the table says something: on mu 0.9 the longer step limit gives the longer verified step
    best = {c["mu"]: c for c in local.cells}
    assert best[0.9]["longest_step_m"] > 0.05
    assert all(c["required_mu"] <= c["mu"] for c in local.cells)

    result = run_atlas(write_spec(tmp_path, TINY), tmp_path / "out", engine=DaskEngine(client),
                       progress=False)  # fmt: skip
    assert_same_rows(table(local.out_dir, "atlas"), table(result.out_dir, "atlas"))
    assert_same_rows(table(local.out_dir, "jobs"), table(result.out_dir, "jobs"))
    pids = client.run(os.getpid)
    workers = {f"{socket.gethostname()}:{pid}" for pid in pids.values()}
    assert {r.worker for r in result.rows} <= workers
    # the planner's built structures survive between jobs in each worker process
    cached = client.run(_cache_size)
    assert sum(cached.values()) >= 1
    assert all(n >= 1 for addr, n in cached.items() if f"{socket.gethostname()}:{pids[addr]}"
               in {r.worker for r in result.rows})  # fmt: skip
    for row in result.rows:
        assert (result.out_dir / "jobs" / row.name / "plan.json").is_file()
        assert (result.out_dir / "jobs" / row.name / "done.json").is_file()


def _cache_size() -> int:
    from slipplan.planner.cache import default_cache

    return len(default_cache().memory)


class _InterruptAfterFirstJob(io.StringIO):
    """A progress stream that raises KeyboardInterrupt (as Ctrl-C would) after one job."""

    fired = False

    def write(self, text: str) -> int:
        if text.startswith("atlas [1/") and not self.fired:
            self.fired = True
            super().write(text)
            raise KeyboardInterrupt
        return super().write(text)


def test_ctrl_c_cancels_the_cluster_work_and_a_rerun_resumes_then_an_edit_recomputes(
    client, local_result, tmp_path
):
    spec = write_spec(tmp_path, TINY)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_atlas(spec, out, engine=DaskEngine(client), progress=_InterruptAfterFirstJob())
    rows = pq.read_table(str(out / "jobs.parquet")).to_pylist()
    finished = [r["job"] for r in rows if r["outcome"] != Outcome.INTERRUPTED.value]
    assert len(finished) == 1
    assert not (out / ".batch.lock").exists()
    # the run's tasks are gone from the scheduler
    deadline = time.monotonic() + 30
    while _atlas_tasks(client) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _atlas_tasks(client) == []

    marker = out / "jobs" / finished[0] / "done.json"
    stamp = marker.stat().st_mtime_ns
    result = run_atlas(spec, out, engine=DaskEngine(client), progress=False)
    assert result.complete
    assert [r.name for r in result.rows if r.resumed] == finished
    assert marker.stat().st_mtime_ns == stamp  # never recomputed
    assert_same_rows(table(local_result.out_dir, "atlas"), table(out, "atlas"))

    # an edited spec: mu 0.9 -> 0.8 computes the new cell's two jobs only
    write_spec(tmp_path, TINY.replace("0.9]", "0.8]"))
    edited = run_atlas(spec, out, engine=DaskEngine(client), progress=False)
    assert {r.name: r.resumed for r in edited.rows} == {
        "mu0.30_slope+0_steps4_len0.040": True,
        "mu0.30_slope+0_steps4_len0.060": True,
        "mu0.80_slope+0_steps4_len0.040": False,
        "mu0.80_slope+0_steps4_len0.060": False,
    }
    assert [c["mu"] for c in edited.cells] == [0.3, 0.8]


def _atlas_tasks(client: Client) -> list[str]:
    return client.run_on_scheduler(_scheduler_atlas_tasks)


def _scheduler_atlas_tasks(dask_scheduler) -> list[str]:
    return [str(k) for k in dask_scheduler.tasks if "slipplan-atlas" in str(k)]


def _executing(dask_worker) -> list[str]:
    return [str(ts.key) for ts in dask_worker.state.executing]


def test_a_killed_workers_job_is_completed_by_the_other_worker(client, tmp_path):
    # three steps: a structure the warm workers have not built yet, so the job runs long
    # enough (the build and the solve, seconds) to be killed while it executes
    spec = write_spec(tmp_path, "mu = [0.6]\nsteps = [3]\nstep_length_m = [0.06]\n")
    outcome: dict = {}
    runner = threading.Thread(
        target=lambda: outcome.update(
            result=run_atlas(spec, tmp_path / "out", engine=DaskEngine(client), progress=False)
        )
    )
    runner.start()
    victim = None
    deadline = time.monotonic() + 120
    while victim is None and time.monotonic() < deadline:
        for address, keys in client.run(_executing).items():
            if any("slipplan-atlas" in k for k in keys):
                victim = address
        time.sleep(0.05)
    assert victim is not None, "the job never started"
    pids = client.run(os.getpid)
    os.kill(pids[victim], signal.SIGKILL)
    runner.join(timeout=300)
    assert not runner.is_alive()
    result = outcome["result"]
    (row,) = result.rows
    assert row.outcome is Outcome.VERIFIED
    survivor = next(pid for address, pid in pids.items() if address != victim)
    assert row.worker == f"{socket.gethostname()}:{survivor}"
    assert math.isfinite(row.metrics["required_mu"]) and row.metrics["required_mu"] <= 0.6


def test_cli_on_a_finished_atlas_recomputes_nothing_and_reports_the_cells(local_result, capsys):
    from slipplan.cli import main

    out = local_result.out_dir
    spec = out.parent / "spec.toml"
    markers = {p: p.stat().st_mtime_ns for p in out.glob("jobs/*/done.json")}
    assert len(markers) == 4
    assert main(["atlas", str(spec), "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert "4 jobs: 4 solved-verified; 2/2 cells with a verified gait" in captured.out
    assert "4 done earlier" in captured.err
    assert {p: p.stat().st_mtime_ns for p in out.glob("jobs/*/done.json")} == markers
    csv_lines = (out / "atlas.csv").read_text(encoding="utf-8").splitlines()
    assert len(csv_lines) == 3 and csv_lines[0].startswith('"mu","slope_deg","criterion"')


def test_each_job_folder_holds_the_problem_it_planned_and_plan_json_names_it(local_result):
    """A job plans its base file with other values; its folder's problem.toml is that
    problem (mu, step limit, goal, no diagnosis), and plan.json's problem_file names it, so
    ``Plan.from_json`` (and ``slipplan simulate JOBDIR``) finds the plan's own floor."""
    import json

    from slipplan.planner.result import Plan
    from slipplan.problem import load_problem

    base = load_problem(PROBLEMS / "flat_wood.toml")
    for folder in sorted(local_result.out_dir.glob("jobs/*")):
        derived = folder / "problem.toml"
        done = json.loads((folder / "done.json").read_text(encoding="utf-8"))
        assert done["outputs"]["problem.toml"] == "problem.toml"
        problem = load_problem(derived)
        plan_json = json.loads((folder / "plan.json").read_text(encoding="utf-8"))
        assert plan_json["problem_file"] == "problem.toml"  # relative: the folder can move
        plan = Plan.from_json(folder / "plan.json")
        assert plan.problem is not None and plan.problem.source == derived.resolve()
        mu = float(folder.name.split("_")[0].removeprefix("mu"))
        assert problem.friction.default_mu == mu != base.friction.default_mu  # 0.3, 0.9
        assert {f.mu for f in plan.footholds} == {mu}
        length = float(folder.name.split("_len")[1])
        assert problem.limits.length_max_m == length
        assert problem.steps.count == 4 and problem.solver.diagnose is False
        # the goal where four steps of that length end: (4 - 1) x length ahead
        assert problem.goal.position_m == pytest.approx((3 * length, 0.0), abs=1e-12)
        assert problem.goal != base.goal and problem.limits != base.limits


def test_the_local_engine_reruns_the_job_of_a_killed_worker_in_a_new_pool(tmp_path, monkeypatch):
    import psutil

    scratch = tmp_path / "scratch"  # the worker's temporary folders: a job has started
    scratch.mkdir()
    monkeypatch.setenv("TMPDIR", str(scratch))
    spec = write_spec(tmp_path, "mu = [0.6]\nsteps = [3]\nstep_length_m = [0.06]\n")
    engine = LocalEngine(1)
    outcome: dict = {}
    runner = threading.Thread(
        target=lambda: outcome.update(
            result=run_atlas(spec, tmp_path / "out", engine=engine, progress=False)
        )
    )
    runner.start()
    deadline = time.monotonic() + 120
    while not any(scratch.glob("slipplan-atlas-*")) and time.monotonic() < deadline:
        time.sleep(0.05)
    workers = [
        p
        for p in psutil.Process().children()
        if "spawn_main" in " ".join(p.cmdline()) and p.environ().get("TMPDIR") == str(scratch)
    ]
    assert len(workers) == 1, "the job never started"
    os.kill(workers[0].pid, signal.SIGKILL)
    runner.join(timeout=300)
    assert not runner.is_alive()
    (row,) = outcome["result"].rows
    assert row.outcome is Outcome.VERIFIED
    assert row.worker != f"{socket.gethostname()}:{workers[0].pid}"
    assert engine.restarts == 1


def test_four_8cm_steps_end_standing_and_verify(tmp_path):
    """Four steps of at most 8 cm on mu 0.5: with the goal beyond reach (the atlas's goal until
    2026-12-17) the plan ended with the COM 69 mm ahead of the ankles, verify said tip and the
    MuJoCo replay fell, at mu 2 too. With the goal where the feet end (3 x 8 cm ahead) the
    COM ends within 2 cm of the feet's midpoint and the walk verifies (its replay walks,
    README "Safe-gait atlas")."""
    from slipplan.atlas import load_atlas_spec
    from slipplan.atlas.job import run_atlas_job

    spec = load_atlas_spec(
        write_spec(tmp_path, "mu = [0.5]\nsteps = [4]\nstep_length_m = [0.08]\n")
    )
    (job,) = spec.jobs()
    problem = job.load()
    assert problem.goal.position_m == pytest.approx((0.24, 0.0))
    result = run_atlas_job(job.name, problem)
    assert result.outcome is Outcome.VERIFIED, result.reason
    assert 0.07 <= result.metrics["longest_step_m"] <= 0.08 + 1e-6
    import json

    plan = json.loads(result.files["plan.json"])
    feet_x = [f["position"][0] for f in plan["footholds"][-2:]]
    assert abs(plan["com"][-1][0] - sum(feet_x) / 2) < 0.02
