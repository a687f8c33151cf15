"""Batch runs: sweep expansion, the parallel engine, failure isolation, resume and interruption.

The engine tests use a real, cheap job function (:func:`standing_job`): can a rigid robot
stand still on an inclined plane of the team's terrain family (:class:`slipplan.terrain.Plane`),
and does it still stick under a horizontal push? It follows the job-function interface of
``slipplan.pipeline.run`` (problem, out_dir, force, progress) and writes its own output file,
so the tests count the calls by the files it leaves behind. Worker processes are spawned, so
it must be a module-level function of this (importable) module.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import importlib
import importlib.util
import io
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
import uuid
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.batch import Job, Outcome, apply_overrides, expand_sweep, run_batch
from slipplan.errors import (
    OutputError,
    OutputExists,
    OutputLocked,
    ParameterError,
    PlanInfeasible,
    ProblemFileError,
)

G_MPS2 = 9.81
REPO = Path(__file__).resolve().parents[1]


# --- a real, cheap job function -----------------------------------------------------------------


def standing_job(problem: Path, out_dir: Path, *, force: bool = False, progress: object = None):
    """Static standing on a plane: the friction demand tan(slope) against mu, then a push.

    Problem keys: mu, slope_deg, push_mps2 (horizontal acceleration of the verification),
    calls_dir (where each call leaves a file), and the test hooks interrupt_once / exit_once
    (raise KeyboardInterrupt / kill the worker on the job's first call).
    """
    from slipplan.terrain import Plane

    data = tomllib.loads(Path(problem).read_text(encoding="utf-8"))
    calls = Path(data["calls_dir"])
    first_call = not any(calls.glob(f"{out_dir.name}--*"))
    (calls / f"{out_dir.name}--{uuid.uuid4().hex}").write_text(str(os.getpid()))
    if data.get("interrupt_once") and first_call:
        raise KeyboardInterrupt
    if data.get("exit_once") and first_call:
        os._exit(3)
    mu = float(data["mu"])  # mu = "wood" makes this a genuine unexpected ValueError
    start = time.perf_counter()
    slope_rad = math.radians(float(data["slope_deg"]))
    normal = Plane(slope_rad).normal(0.0, 0.0)
    weight = (0.0, 0.0, -G_MPS2)  # per unit mass; the ground pushes back with -weight
    f_n = -sum(w * n for w, n in zip(weight, normal, strict=True))
    f_t = math.sqrt(max(G_MPS2**2 - f_n**2, 0.0))
    out_dir.mkdir(parents=True, exist_ok=force)
    result = out_dir / "result.json"
    result.write_text(json.dumps({"ratio": f_t / f_n, "mu": mu}))
    if callable(progress):
        progress("plan", time.perf_counter() - start)
    if f_t / f_n >= mu:
        raise PlanInfeasible("precheck", "friction_cone", f"tan(slope)={f_t / f_n:.3f} >= mu")
    push = float(data.get("push_mps2", 0.0))  # along the downhill direction, worst case
    pushed = (f_t + push * math.cos(slope_rad)) / (f_n - push * math.sin(slope_rad))
    timings = {"plan": time.perf_counter() - start, "verify": 0.0}
    verified = 0 < pushed < mu
    return SimpleNamespace(
        verified=verified,
        status="verified" if verified else "slipped",
        timings_s=timings,
        outputs={"result": result},
    )


def standing_plan_job(
    problem: object, out_dir: Path, *, force: bool = False, progress: object = None
):
    """NAO standing still for 0.3 s at the problem's start stance on its terrain: plan.json
    (the start footholds, each carrying half the weight) and joints.csv, what
    ``slipplan simulate`` replays."""
    from postures import standing

    from slipplan.planner.result import Foothold, Plan

    feet, soles = [], []
    for side, (x, y) in (("left", problem.start.left_m), ("right", problem.start.right_m)):
        z = float(problem.terrain.height(x, y))
        normal = tuple(float(v) for v in problem.terrain.normal(x, y))
        mu = float(problem.friction.mu(x, y))
        feet.append(Foothold(side, (x, y, z), mu, normal, 0.0, 0.3))  # type: ignore[arg-type]
        soles.append([x, y, 0.0])
    com = [0.0, 0.0, 0.25]
    still = [[0.0, 0.0, 0.25 + feet[0].position_m[2]]] * 2
    half = [[0.0, 0.0, 0.5 * 5.3 * G_MPS2]] * 2
    plan = Plan(
        times_s=np.array([0.0, 0.3]), com_m=np.array(still), com_vel_mps=np.zeros((2, 3)),
        com_acc_mps2=np.zeros((2, 3)), footholds=tuple(feet),
        forces_n={"left": np.array(half), "right": np.array(half)},
        utilisation={"left": np.zeros(2), "right": np.zeros(2)}, status="Solve_Succeeded",
        iterations=0, timings={}, residuals={}, problem=problem,
    )  # fmt: skip
    out_dir.mkdir(parents=True, exist_ok=force)
    plan.to_json(out_dir / "plan.json")
    standing(soles[0], soles[1], com, n=31).to_csv(out_dir / "joints.csv")
    return SimpleNamespace(
        verified=True,
        status="verified",
        timings_s={"plan": 0.0},
        outputs={"plan": out_dir / "plan.json", "joints": out_dir / "joints.csv"},
        plan=plan,
    )


def planner_job(problem: object, out_dir: Path, *, force: bool = False, progress: object = None):
    """The planner as a job: plan the (sweep-modified) problem and write plan.json."""
    from slipplan.planner import plan
    from slipplan.problem import load_problem

    start = time.perf_counter()
    result = plan(problem if not isinstance(problem, Path) else load_problem(problem))
    out_dir.mkdir(parents=True, exist_ok=force)
    path = result.to_json(out_dir / "plan.json")
    return SimpleNamespace(
        verified=True,  # plan() re-checks every plan with the classifier, or raises
        status="verified",
        timings_s={"plan": time.perf_counter() - start},
        outputs={"plan": path},
        plan=result,
    )


def refused_job(problem: object, out_dir: Path, *, force: bool = False, progress: object = None):
    """An infeasible job that says whether its process would diagnose an infeasibility."""
    on = importlib.import_module("slipplan.planner.diagnose")._ENABLED.get()
    raise PlanInfeasible("Infeasible_Problem_Detected", "dynamics", f"diagnosis on: {on}")


def sleeping_job(problem: Path, out_dir: Path, *, force: bool = False, progress: object = None):
    """A job that says it started (``<out_dir>.started`` beside its folder) and then sleeps
    for the problem's ``sleep_s``: a worker busy for as long as a test needs."""
    data = tomllib.loads(Path(problem).read_text(encoding="utf-8"))
    started = out_dir.parent / f"{out_dir.name}.started"
    started.with_suffix(".part").write_text(str(os.getpid()))
    started.with_suffix(".part").replace(started)  # whole when it appears
    time.sleep(float(data["sleep_s"]))
    return standing_job(problem, out_dir, force=force, progress=progress)


def write_problem(folder: Path, name: str, **values: object) -> Path:
    calls = folder / "calls"
    calls.mkdir(exist_ok=True)
    values.setdefault("calls_dir", str(calls))
    lines = [f"{k} = {json.dumps(v)}" for k, v in values.items()]
    path = folder / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def calls(folder: Path, job: str) -> int:
    return len(list((folder / "calls").glob(f"{job}--*")))


def read_summary(out: Path) -> dict[str, dict[str, str]]:
    with (out / "summary.csv").open(newline="") as handle:
        return {row["job"]: row for row in csv.DictReader(handle)}


# --- sweep expansion ------------------------------------------------------------------------------


def write_sweep(folder: Path, text: str, base: str = "base.toml") -> Path:
    (folder / base).write_text("# a base problem\n")
    path = folder / "sweep.toml"
    path.write_text(text)
    return path


def test_sweep_is_the_cartesian_product_in_file_order(tmp_path: Path) -> None:
    sweep = write_sweep(
        tmp_path,
        'base = "base.toml"\nmu = [0.5, 0.25, 0.9]\nslope_deg = [10, -2.5]\nsteps = [8, 2]\n',
    )
    jobs = expand_sweep(sweep)
    assert len(jobs) == 3 * 2 * 2
    assert [dict(j.overrides) for j in jobs][:3] == [
        {"mu": 0.5, "slope_deg": 10.0, "steps": 8},
        {"mu": 0.5, "slope_deg": 10.0, "steps": 2},
        {"mu": 0.5, "slope_deg": -2.5, "steps": 8},
    ]
    names = [j.name for j in jobs]
    assert names[0] == "mu0.50_slope+10_steps8"
    assert names[3] == "mu0.50_slope-2.5_steps2"
    assert names[-1] == "mu0.90_slope-2.5_steps2"
    assert len(set(names)) == len(names)
    assert all(set(n) <= set("abcdefghijklmnopqrstuvwxyz0123456789._+-") for n in names)
    assert {j.problem_path for j in jobs} == {tmp_path / "base.toml"}
    assert expand_sweep(sweep) == jobs  # deterministic


def test_sweep_names_keep_every_value_apart(tmp_path: Path) -> None:
    sweep = write_sweep(tmp_path, 'base = "base.toml"\nmu = [0.25, 0.255, 1]\nslope_deg = [-0.0]\n')
    names = [j.name for j in expand_sweep(sweep)]
    assert names == ["mu0.25_slope+0", "mu0.255_slope+0", "mu1.00_slope+0"]


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ('base = "base.toml"\nmu = [0.5]\nfriction = [0.5]\n', "friction"),
        ("mu = [0.5]\n", "base"),
        ('base = "missing.toml"\nmu = [0.5]\n', "base"),
        ('base = "base.toml"\n', ""),
        ('base = "base.toml"\nmu = []\n', "mu"),
        ('base = "base.toml"\nmu = 0.5\n', "mu"),
        ('base = "base.toml"\nmu = [0.5, 0.0]\n', "mu[1]"),
        ('base = "base.toml"\nmu = [true]\n', "mu[0]"),
        ('base = "base.toml"\nmu = [0.5, 0.5]\n', "mu"),
        ('base = "base.toml"\nslope_deg = [90]\n', "slope_deg[0]"),
        ('base = "base.toml"\nsteps = [2.5]\n', "steps[0]"),
        ('base = "base.toml"\nsteps = [0]\n', "steps[0]"),
        ('base = "base.toml"\nmu = [0.5\n', ""),
    ],
)
def test_bad_sweep_files_name_the_file_and_key(tmp_path: Path, text: str, key: str) -> None:
    sweep = write_sweep(tmp_path, text)
    with pytest.raises(ProblemFileError) as info:
        expand_sweep(sweep)
    assert info.value.path == str(sweep)
    assert info.value.key == key


def test_the_fingerprint_follows_the_problem_its_height_map_and_the_overrides(
    tmp_path: Path,
) -> None:
    grid = tmp_path / "ground.csv"
    grid.write_text("0,0\n0,0\n")
    path = tmp_path / "rough.toml"
    path.write_text('[terrain]\nkind = "heightmap"\nfile = "ground.csv"\nresolution_m = 0.1\n')
    job = Job.from_file(path)
    first = job.fingerprint()
    assert Job.from_file(path).fingerprint() == first  # deterministic
    grid.write_text("0,0\n0,0.01\n")  # the same problem file, an edited height map
    edited = job.fingerprint()
    assert edited != first
    grid.unlink()
    assert job.fingerprint() not in (first, edited)  # a missing map is not a cached result
    grid.write_text("0,0\n0,0\n")
    assert job.fingerprint() == first
    assert dataclasses.replace(job, overrides={"mu": 0.3}).fingerprint() != first


def test_job_names_must_be_filesystem_safe() -> None:
    for bad in ["", "../up", "a/b", "summary.csv", ".hidden", "x" * 101, "sp ace"]:
        with pytest.raises(ParameterError):
            Job(bad, Path("p.toml"))
    assert Job.from_file("/some/dir/flat wood.v2.toml").name == "flat_wood.v2"


def simulated_standing_job(problem: Path, out_dir: Path, *, force: bool = False, progress=None):
    """standing_job with a simulation verdict, as ``pipeline.run(simulate=True)`` gives one."""
    result = standing_job(problem, out_dir, force=force, progress=progress)
    result.simulation = "walks" if result.verified else "slips"
    return result


# --- the engine -----------------------------------------------------------------------------------


def test_two_jobs_one_folder_each_and_a_summary(tmp_path: Path) -> None:
    wood = write_problem(tmp_path, "wood", mu=0.5, slope_deg=10.0)
    ice = write_problem(tmp_path, "ice", mu=0.25, slope_deg=20.0)  # tan 20 deg = 0.36 > 0.25
    pushed = write_problem(tmp_path, "pushed", mu=0.5, slope_deg=10.0, push_mps2=4.0)
    out = tmp_path / "out"
    stream = io.StringIO()
    jobs = [Job.from_file(p) for p in (wood, ice, pushed)]
    summary = run_batch(jobs, out, workers=2, job_fn=standing_job, progress=stream)
    by_name = {r.name: r for r in summary.records}
    assert [r.name for r in summary.records] == ["wood", "ice", "pushed"]
    assert by_name["wood"].outcome is Outcome.VERIFIED
    assert by_name["ice"].outcome is Outcome.INFEASIBLE
    assert by_name["ice"].error_type == "PlanInfeasible"
    assert "friction_cone" in by_name["ice"].reason
    # (sin 10 + 4/g cos 10) / (cos 10 - 4/g sin 10) = 0.629 > 0.5: the push makes it slip
    assert by_name["pushed"].outcome is Outcome.SLIPPED
    assert not summary.all_verified
    for name in ("wood", "ice", "pushed"):
        ratio = json.loads((out / name / "result.json").read_text())["ratio"]
        assert ratio == pytest.approx(math.tan(math.radians(10 if name != "ice" else 20)))
        done = json.loads((out / name / "done.json").read_text())
        assert done["outcome"] == by_name[name].outcome.value
    table = read_summary(out)
    assert {n: row["outcome"] for n, row in table.items()} == {
        "wood": "solved-verified",
        "ice": "infeasible",
        "pushed": "slipped",
    }
    assert float(table["wood"]["wall_s"]) > 0 and table["wood"]["plan_s"] != ""
    assert table["ice"]["plan_s"] != "" and table["ice"]["verify_s"] == ""  # failed after plan
    md = (out / "summary.md").read_text()
    assert "| wood | solved-verified |" in md and "| ice | infeasible |" in md
    lines = stream.getvalue().splitlines()  # not a terminal: one line per finished job
    assert len(lines) == 3 and all(line.startswith("batch [") for line in lines)


def test_a_failing_job_is_recorded_and_never_stops_the_others(tmp_path: Path) -> None:
    jobs = [
        Job.from_file(write_problem(tmp_path, "broken", mu="wood", slope_deg=0.0)),
        Job.from_file(write_problem(tmp_path, "a", mu=0.5, slope_deg=5.0)),
        Job.from_file(write_problem(tmp_path, "b", mu=0.9, slope_deg=5.0)),
    ]
    out = tmp_path / "out"
    summary = run_batch(jobs, out, workers=1, job_fn=standing_job, progress=False)
    outcomes = {r.name: r.outcome for r in summary.records}
    assert outcomes == {"broken": Outcome.FAILED, "a": Outcome.VERIFIED, "b": Outcome.VERIFIED}
    broken = summary.records[0]
    assert broken.error_type == "ValueError" and "wood" in broken.reason
    assert "ValueError" in (out / "broken" / "error.txt").read_text()
    assert not (out / "broken" / "done.json").exists()  # unexpected errors are retried
    assert read_summary(out)["broken"]["error_type"] == "ValueError"


def test_resume_skips_completed_jobs_and_reruns_changed_ones(tmp_path: Path) -> None:
    wood = write_problem(tmp_path, "wood", mu=0.5, slope_deg=10.0)
    ice = write_problem(tmp_path, "ice", mu=0.25, slope_deg=20.0)
    jobs = [Job.from_file(wood), Job.from_file(ice)]
    out = tmp_path / "out"
    run_batch(jobs, out, workers=2, job_fn=standing_job, progress=False)
    again = run_batch(jobs, out, workers=2, job_fn=standing_job, progress=False)
    assert (calls(tmp_path, "wood"), calls(tmp_path, "ice")) == (1, 1)
    assert all(r.resumed for r in again.records)
    assert [r.outcome for r in again.records] == [Outcome.VERIFIED, Outcome.INFEASIBLE]
    assert read_summary(out)["ice"]["resumed"] == "yes"
    # an edited problem file is a new job; a deleted output makes a job incomplete
    write_problem(tmp_path, "ice", mu=0.5, slope_deg=20.0)
    (out / "wood" / "result.json").unlink()
    third = run_batch(jobs, out, workers=2, job_fn=standing_job, progress=False)
    assert (calls(tmp_path, "wood"), calls(tmp_path, "ice")) == (2, 2)
    assert [r.outcome for r in third.records] == [Outcome.VERIFIED, Outcome.VERIFIED]
    run_batch(jobs, out, workers=2, job_fn=standing_job, progress=False, force=True)
    assert (calls(tmp_path, "wood"), calls(tmp_path, "ice")) == (3, 3)


def test_an_interrupted_run_leaves_no_marker_and_resumes_only_unfinished_jobs(
    tmp_path: Path,
) -> None:
    names = ["a", "b", "c"]
    problems = {
        "a": write_problem(tmp_path, "a", mu=0.5, slope_deg=5.0),
        "b": write_problem(tmp_path, "b", mu=0.5, slope_deg=5.0, interrupt_once=True),
        "c": write_problem(tmp_path, "c", mu=0.5, slope_deg=5.0),
    }
    jobs = [Job.from_file(problems[n]) for n in names]
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_batch(jobs, out, workers=1, job_fn=standing_job, progress=False)
    assert not (out / "b" / "done.json").exists()
    assert read_summary(out)["b"]["outcome"] == "interrupted"
    finished = {n for n in names if (out / n / "done.json").exists()}
    assert "a" in finished  # ran before b on the single worker
    # c may have started on the worker before the batch stopped it (a race on a loaded
    # machine): then it was killed half-way, without a marker, and must run once more
    started = {n: calls(tmp_path, n) for n in names}
    summary = run_batch(jobs, out, workers=1, job_fn=standing_job, progress=False)
    assert summary.all_verified
    assert {r.name for r in summary.records if r.resumed} == finished
    again = {n: calls(tmp_path, n) - started[n] for n in names}
    assert again == {n: 0 if n in finished else 1 for n in names}  # the unfinished, once more
    assert started["a"] == 1 and started["b"] == 1


def test_a_killed_worker_interrupts_its_jobs_and_resume_reruns_them(tmp_path: Path) -> None:
    jobs = [
        Job.from_file(write_problem(tmp_path, "killed", mu=0.5, slope_deg=5.0, exit_once=True)),
        Job.from_file(write_problem(tmp_path, "other", mu=0.5, slope_deg=5.0)),
    ]
    out = tmp_path / "out"
    summary = run_batch(jobs, out, workers=1, job_fn=standing_job, progress=False)
    assert summary.records[0].outcome is Outcome.INTERRUPTED
    assert not (out / "killed" / "done.json").exists()
    resumed = run_batch(jobs, out, workers=1, job_fn=standing_job, progress=False)
    assert resumed.all_verified
    assert calls(tmp_path, "killed") == 2
    assert calls(tmp_path, "other") == 1  # never completed twice


def test_bad_batches_are_refused(tmp_path: Path) -> None:
    problem = write_problem(tmp_path, "wood", mu=0.5, slope_deg=0.0)
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("a user's file")
    with pytest.raises(OutputExists):
        run_batch([Job.from_file(problem)], foreign, job_fn=standing_job, progress=False)
    assert (foreign / "notes.txt").read_text() == "a user's file"
    with pytest.raises(ParameterError, match="jobs"):
        run_batch([Job.from_file(problem)] * 2, tmp_path / "o", job_fn=standing_job)
    with pytest.raises(ParameterError, match="workers"):
        run_batch([Job.from_file(problem)], tmp_path / "o", workers=0, job_fn=standing_job)
    with pytest.raises(ParameterError, match="job_fn"):
        run_batch([Job.from_file(problem)], tmp_path / "o", job_fn=lambda *a, **k: None)


def test_a_folder_another_live_batch_writes_is_refused_and_a_dead_ones_lock_taken_over(
    tmp_path: Path,
) -> None:
    from slipplan.batch.lock import LOCK_FILE

    problem = write_problem(tmp_path, "wood", mu=0.5, slope_deg=10.0)
    out = tmp_path / "out"
    out.mkdir()
    lock = out / LOCK_FILE
    lock.write_text(f"{os.getpid()}\n")  # a live process holds it (this one)
    for force in (False, True):  # force re-runs jobs; it never writes over a running batch
        with pytest.raises(OutputLocked) as err:
            run_batch([Job.from_file(problem)], out, job_fn=standing_job, force=force)
        assert err.value.pid == os.getpid() and str(out) in str(err.value)
    assert sorted(p.name for p in out.iterdir()) == [LOCK_FILE]  # nothing written
    assert lock.read_text() == f"{os.getpid()}\n"
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        check=True,
        capture_output=True,
        text=True,
    )
    lock.write_text(dead.stdout)  # a batch that died without removing its lock
    summary = run_batch([Job.from_file(problem)], out, job_fn=standing_job, progress=False)
    assert summary.all_verified
    assert not lock.exists()  # released when the batch ends


# --- the command ----------------------------------------------------------------------------------


def test_command_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from slipplan.cli import main

    assert main(["batch", str(tmp_path / "missing.toml"), "-o", str(tmp_path / "o")]) == 2
    assert "missing.toml" in capsys.readouterr().err
    assert main(["batch", "-o", str(tmp_path / "o")]) == 2
    sweep = write_sweep(tmp_path, 'base = "base.toml"\nmu = [0.5]\nfrction = [1]\n')
    assert main(["batch", "--sweep", str(sweep), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "frction" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


# --- overrides on a real Problem --------------------------------------------------------------


def test_overrides_replace_mu_slope_and_steps_on_a_copy() -> None:
    from slipplan.problem import Goal, Problem, Stance
    from slipplan.terrain import Flat, FrictionMap, FrictionPatch

    ice = FrictionPatch.rectangle("ice", 0.2, 0.1, 0.2, -0.5, 0.5)
    base = Problem(
        terrain=Flat(0.02),
        friction=FrictionMap(0.5, (ice,)),
        start=Stance(left_m=(0.1, 0.05), right_m=(0.1, -0.05)),
        goal=Goal(position_m=(0.1, 0.6)),  # walking along +y
    )
    for slope_deg in (10.0, -10.0):
        new = apply_overrides(base, {"mu": 0.9, "slope_deg": slope_deg, "steps": 3})
        assert new.friction.default_mu == 0.9 and new.friction.patches == (ice,)
        assert (new.steps.count, new.steps.max_count) == (3, None)
        # the plane passes through the start midpoint and rises (falls) towards the goal
        assert float(new.terrain.height(0.1, 0.0)) == pytest.approx(0.02, abs=1e-12)
        rise = float(new.terrain.height(0.1, 0.6)) - 0.02
        assert rise == pytest.approx(0.6 * math.tan(math.radians(slope_deg)), rel=1e-12)
        assert float(new.terrain.height(0.7, 0.0)) == pytest.approx(0.02, abs=1e-12)  # level across
        normal = new.terrain.normal(0.0, 0.0)
        assert math.degrees(math.acos(normal[2])) == pytest.approx(abs(slope_deg), rel=1e-12)
    assert base.friction.default_mu == 0.5 and base.terrain == Flat(0.02)  # base untouched
    level = apply_overrides(base, {"slope_deg": 0.0})
    assert float(level.terrain.height(3.0, -2.0)) == pytest.approx(0.02)


def test_overrides_that_do_not_fit_are_refused() -> None:
    from slipplan.problem import Problem
    from slipplan.terrain import Flat, FrictionMap, Steps

    stairs = Problem(terrain=Steps([0.2], [0.0, 0.02]), friction=FrictionMap(0.5))
    with pytest.raises(ParameterError, match="slope_deg"):
        apply_overrides(stairs, {"slope_deg": 5.0})
    flat = Problem(terrain=Flat(), friction=FrictionMap(0.5))
    with pytest.raises(ParameterError, match="overrides"):
        apply_overrides(flat, {"height": 1.0})
    with pytest.raises(ParameterError):
        apply_overrides(flat, {"mu": -0.5})


def test_a_sweep_runs_the_planner_with_its_overrides(tmp_path: Path) -> None:
    base = REPO / "problems" / "flat_wood.toml"
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{base}"\nmu = [0.1, 0.9]\nslope_deg = [10]\nsteps = [4]\n')
    jobs = expand_sweep(sweep)
    out = tmp_path / "out"
    summary = run_batch(jobs, out, workers=2, job_fn=planner_job, progress=False)
    by_name = {r.name: r for r in summary.records}
    # tan(10 deg) = 0.176 > 0.1: no static stance sticks on that slope
    assert by_name["mu0.10_slope+10_steps4"].outcome is Outcome.INFEASIBLE
    assert by_name["mu0.90_slope+10_steps4"].outcome is Outcome.VERIFIED
    footholds = json.loads((out / "mu0.90_slope+10_steps4" / "plan.json").read_text())["footholds"]
    assert len(footholds) >= 4
    grade = math.tan(math.radians(10))
    for foothold in footholds:
        x, _, z = foothold["position"]
        assert z == pytest.approx(grade * x, abs=1e-6)  # on the swept plane
        assert foothold["mu"] == pytest.approx(0.9)
    # Each job folder holds the problem it planned, and plan.json names it (not the base).
    from slipplan.planner.result import Plan
    from slipplan.problem import load_problem

    for job in jobs:
        derived = out / job.name / "problem.toml"
        assert derived.is_file(), job.name  # the infeasible job's too
        problem = load_problem(derived)
        mu = dict(job.overrides)["mu"]
        assert problem.friction.default_mu == mu and problem.steps.count == 4
        normal = problem.terrain.normal(0.3, 0.0)
        assert math.degrees(math.acos(normal[2])) == pytest.approx(10.0, abs=1e-9)
        assert normal[0] < 0  # rising along +x, towards the goal
        assert problem.goal == load_problem(base).goal  # the base's goal kept
    done = out / "mu0.90_slope+10_steps4"
    plan_json = json.loads((done / "plan.json").read_text())
    assert plan_json["problem_file"] == "problem.toml"  # relative: the folder can move
    replanned = Plan.from_json(done / "plan.json")
    assert replanned.problem is not None and replanned.problem.name.startswith("flat_wood (")


def test_simulate_replays_a_sloped_sweep_job_on_its_slope_without_problem(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``slipplan simulate JOBDIR`` takes the floor from the job's own problem.toml: a
    5-degree sweep job of flat wood replays on that plane (before, plan.json named the base
    file, which does not give the job's footholds, and simulate asked for --problem)."""
    pytest.importorskip("mujoco")
    from slipplan.cli import main
    from slipplan.planner.result import Plan

    base = REPO / "problems" / "flat_wood.toml"
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{base}"\nslope_deg = [5]\n')
    out = tmp_path / "out"
    run_batch(expand_sweep(sweep), out, workers=1, job_fn=standing_plan_job, progress=False)
    job = out / "slope+5"
    assert Plan.from_json(job / "plan.json").problem is not None
    assert main(["simulate", str(job)]) == 0, capsys.readouterr().err
    sim = json.loads((job / "sim.json").read_text(encoding="utf-8"))
    assert sim["surface"] == "flat_wood (slope_deg=5)"
    # The same plan naming the base file, which does not give its footholds: the job's
    # problem.toml beside plan.json still does; without it the footholds are off level
    # ground, so the replay cannot guess the floor and asks for it.
    data = json.loads((job / "plan.json").read_text(encoding="utf-8"))
    data["problem_file"] = str(base)
    (job / "plan.json").write_text(json.dumps(data), encoding="utf-8")
    found = Plan.from_json(job / "plan.json").problem
    assert found is not None and found.source == (job / "problem.toml").resolve()
    (job / "problem.toml").unlink()
    assert main(["simulate", str(job), "--force"]) == 2
    assert "--problem" in capsys.readouterr().err


@settings(max_examples=40, deadline=None)
@given(
    mu=st.floats(0.05, 2.0),
    slope_deg=st.floats(-45.0, 45.0),
    steps=st.integers(1, 20),
    base=st.sampled_from(["flat_wood", "mixed_ice_patch", "slope_down_10deg"]),
)
def test_a_jobs_problem_file_reads_back_as_the_job_it_describes(mu, slope_deg, steps, base):
    """The derived problem.toml, read by the ordinary loader, gives the job's mu (the base's
    patches kept), the plane of its slope (closed form: the angle, rising towards the goal
    for + and away for -, through the start midpoint's height) and its step count."""
    from slipplan.batch.derived import derived_problem
    from slipplan.problem import load_problem

    path = REPO / "problems" / f"{base}.toml"
    job = Job("j", path, {"mu": mu, "slope_deg": slope_deg, "steps": steps})
    _, text = derived_problem(job.load(), path, Path("job") / "problem.toml")
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "problem.toml").write_text(text, encoding="utf-8")
        read = load_problem(Path(tmp) / "problem.toml")
    original = load_problem(path)
    assert read.friction.default_mu == mu and read.friction.patches == original.friction.patches
    assert (read.steps.count, read.steps.max_count) == (steps, None)
    assert read.start == original.start and read.goal == original.goal
    mid_x, mid_y = original.start.midpoint_m
    z_mid = float(original.terrain.height(mid_x, mid_y))
    ahead = original.goal.position_m[0] - mid_x  # every shipped goal lies along +x
    rise = float(read.terrain.height(mid_x + ahead, mid_y)) - z_mid
    assert rise == pytest.approx(ahead * math.tan(math.radians(slope_deg)), abs=1e-12)
    assert float(read.terrain.height(mid_x, mid_y + 0.3)) == pytest.approx(z_mid, abs=1e-12)


def test_a_height_map_jobs_problem_file_names_its_grid_relative_to_it_and_moves_with_it(
    tmp_path: Path,
) -> None:
    """A height-map job's problem.toml names the grid by a path relative to its own folder
    (no path of this machine in it): the tree that holds the base problem, its grid and the
    batch folder reads the same terrain after it is moved."""
    import shutil

    from slipplan.batch.derived import derived_problem
    from slipplan.problem import load_problem

    tree = tmp_path / "tree"
    (tree / "problems").mkdir(parents=True)
    for name in ("rough.toml", "rough_heightmap.csv"):
        shutil.copy(REPO / "problems" / name, tree / "problems" / name)
    path = tree / "problems" / "rough.toml"
    final = tree / "out" / "j" / "problem.toml"
    problem, text = derived_problem(Job("j", path, {"mu": 0.3}).load(), path, final)
    entry = tomllib.loads(text)["terrain"]["file"]
    assert entry == "../../problems/rough_heightmap.csv" and str(tmp_path) not in text
    assert problem.source == final.resolve()
    final.parent.mkdir(parents=True)
    final.write_text(text, encoding="utf-8")
    moved = tmp_path / "elsewhere" / "moved"
    moved.parent.mkdir()
    tree.rename(moved)
    read = load_problem(moved / "out" / "j" / "problem.toml")
    base = load_problem(REPO / "problems" / "rough.toml")
    x, y = np.meshgrid(np.linspace(0.0, 0.6, 13), np.linspace(-0.2, 0.2, 9))
    assert np.array_equal(read.terrain.height(x, y), base.terrain.height(x, y))
    assert read.friction.default_mu == 0.3 == problem.friction.default_mu


def test_a_sweep_value_no_problem_file_holds_is_refused_before_any_job(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from slipplan.cli import main

    base = REPO / "problems" / "flat_wood.toml"
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{base}"\nslope_deg = [70]\n')  # problem files: [0, 60] deg
    assert main(["batch", "--sweep", str(sweep), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "slope_deg" in err and "60" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_the_summary_says_whether_each_plan_reached_its_goal(tmp_path: Path) -> None:
    # flat_wood's goal is 0.4 m ahead: two steps of at most 8 cm cannot reach it, eight can.
    base = REPO / "problems" / "flat_wood.toml"
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{base}"\nsteps = [2, 8]\n')
    out = tmp_path / "out"
    run_batch(expand_sweep(sweep), out, workers=2, job_fn=planner_job, progress=False)
    for attempt in range(2):
        summary = read_summary(out)
        assert summary["steps2"]["resumed"] == ("yes" if attempt else "no")
        short, full = summary["steps2"], summary["steps8"]
        assert short["outcome"] == full["outcome"] == "solved-verified"
        # the front sole is at most 16 cm ahead and the COM ends at rest over a sole's CoP box
        # (at most 7 cm ahead of the sole point with NAO's 3 cm margin): >= 17 cm short
        assert short["goal_reached"] == "no" and float(short["goal_error_mm"]) > 150.0
        assert "goal NOT reached" in short["reason"]
        assert full["goal_reached"] == "yes" and float(full["goal_error_mm"]) < 10.0
        # resumed from done.json, the goal columns come back the same
        run_batch(expand_sweep(sweep), out, workers=1, job_fn=planner_job, progress=False)
    assert "| goal_error_mm | goal_reached |" in (out / "summary.md").read_text()


@pytest.mark.skipif(
    importlib.util.find_spec("slipplan.pipeline") is None,
    reason="slipplan.pipeline (the lead's part of issue 5) is not in the tree yet",
)
def test_batch_command_on_two_problems_interrupted_then_resumed(tmp_path: Path) -> None:
    from slipplan.cli import main
    from slipplan.pipeline import default_problem_path

    # two small problems: the built-in default (a few steps on wood) and the same on carpet
    default = default_problem_path().read_text(encoding="utf-8")
    assert "mu = 0.5\n" in default
    problems = []
    for name, mu in (("a_wood", 0.5), ("b_carpet", 0.9)):
        problems.append(tmp_path / f"{name}.toml")
        problems[-1].write_text(default.replace("mu = 0.5\n", f"mu = {mu}\n"))
    out = tmp_path / "out"
    args = ["batch", *map(str, problems), "-o", str(out), "--workers", "1"]
    # Ctrl-C as a terminal sends it: SIGINT to the whole process group, once job a is done
    proc = subprocess.Popen(
        [sys.executable, "-m", "slipplan", *args],
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 300
    try:
        while not (out / "a_wood" / "done.json").exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "job a did not finish in time"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert not (out / "b_carpet" / "done.json").exists()
    assert read_summary(out)["b_carpet"]["outcome"] == "interrupted"
    marker_a = out / "a_wood" / "done.json"
    before = (marker_a.read_bytes(), marker_a.stat().st_mtime_ns)

    rc = main(args)  # resumed: only b runs
    assert (marker_a.read_bytes(), marker_a.stat().st_mtime_ns) == before
    table = read_summary(out)
    assert (table["a_wood"]["resumed"], table["b_carpet"]["resumed"]) == ("yes", "no")
    assert table["a_wood"]["outcome"] == json.loads(before[0])["outcome"]
    outcomes = {name: row["outcome"] for name, row in table.items()}
    # the default problem verifies end to end (the pipeline's own test); on carpet too
    assert outcomes == {"a_wood": "solved-verified", "b_carpet": "solved-verified"}
    assert rc == 0
    for job, mu in (("a_wood", 0.5), ("b_carpet", 0.9)):
        done = json.loads((out / job / "done.json").read_text())
        assert done["outcome"] == "solved-verified"
        assert all((out / job / rel).exists() for rel in done["outputs"].values())
        for name in ("plan.json", "joints.csv", "joints_naoqi.json", "verification.json"):
            assert name in done["outputs"]
        assert {"plan", "ik", "verify"} <= set(done["timings_s"])
        plan = json.loads((out / job / "plan.json").read_text())
        assert {f["mu"] for f in plan["footholds"]} == {mu}


def test_simulation_verdict_is_a_summary_column_and_survives_a_resume(tmp_path: Path) -> None:
    wood = write_problem(tmp_path, "wood", mu=0.5, slope_deg=10.0)
    pushed = write_problem(tmp_path, "pushed", mu=0.5, slope_deg=10.0, push_mps2=4.0)
    out = tmp_path / "out"
    jobs = [Job.from_file(p) for p in (wood, pushed)]
    run_batch(jobs, out, workers=1, job_fn=simulated_standing_job, progress=False)
    rows = read_summary(out)
    assert rows["wood"]["simulation"] == "walks" and rows["pushed"]["simulation"] == "slips"
    again = run_batch(jobs, out, workers=1, job_fn=simulated_standing_job, progress=False)
    assert all(r.resumed for r in again.records)
    assert [r.simulation for r in again.records] == ["walks", "slips"]
    assert "| simulation |" in (out / "summary.md").read_text().replace("outcome | ", "")
    # Without a simulation the column is there and empty.
    plain = run_batch(jobs, tmp_path / "plain", workers=1, job_fn=standing_job, progress=False)
    assert [r.simulation for r in plain.records] == ["", ""]


def _children(pid: int) -> set[int]:
    """Process ids of the children of ``pid`` (Linux /proc; empty when unavailable)."""
    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):
            found |= {int(c) for c in (task / "children").read_text().split()}
    return found


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    stat = Path(f"/proc/{pid}/stat")
    with contextlib.suppress(OSError):
        return stat.read_text().split()[2] == "Z"  # a zombie is dead, waiting for its parent
    return True


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_to_the_batch_process_alone_stops_its_workers_and_keeps_the_truth(
    tmp_path: Path, signum: int
) -> None:
    """``kill -TERM`` / ``kill -INT`` of the batch's pid (not its process group): the workers
    are killed (no orphans), the job that finished stays finished, the running one is
    interrupted, exit 143 / 130; running again completes exactly the rest."""
    from slipplan.cli import main
    from slipplan.pipeline import default_problem_path

    default = default_problem_path().read_text(encoding="utf-8")
    problems = []
    for name in ("a_first", "b_second", "c_third"):
        problems.append(tmp_path / f"{name}.toml")
        problems[-1].write_text(default)
    out = tmp_path / "out"
    args = ["batch", *map(str, problems), "-o", str(out), "--workers", "1"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "slipplan", *args],
        start_new_session=True,  # the signal below reaches the batch process only
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 300
    try:
        while not (out / "a_first" / "done.json").exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "job a did not finish in time"
            time.sleep(0.01)
        workers = _children(proc.pid)
        assert workers, "the batch runs its jobs in worker processes"
        os.kill(proc.pid, signum)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 128 + signum, err
    assert "Traceback" not in err
    wait_until = time.monotonic() + 30
    while not all(_gone(pid) for pid in workers) and time.monotonic() < wait_until:
        time.sleep(0.05)
    assert all(_gone(pid) for pid in workers), "a worker outlived its batch"
    table = read_summary(out)
    assert table["a_first"]["outcome"] == "solved-verified"  # finished: not "interrupted"
    assert table["b_second"]["outcome"] == table["c_third"]["outcome"] == "interrupted"
    assert not (out / "b_second" / "done.json").exists()
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []  # no temporaries
    marker_a = out / "a_first" / "done.json"
    before = (marker_a.read_bytes(), marker_a.stat().st_mtime_ns)

    assert main([*args, "--workers", "2"]) == 0  # resumed: b and c run, a does not
    assert (marker_a.read_bytes(), marker_a.stat().st_mtime_ns) == before
    table = read_summary(out)
    assert {n: r["resumed"] for n, r in table.items()} == {
        "a_first": "yes",
        "b_second": "no",
        "c_third": "no",
    }
    assert {r["outcome"] for r in table.values()} == {"solved-verified"}


def test_a_second_batch_never_overwrites_another_batchs_summary(tmp_path: Path) -> None:
    wood = write_problem(tmp_path, "wood", mu=0.5, slope_deg=0.0)
    ice = write_problem(tmp_path, "ice", mu=0.3, slope_deg=0.0)
    out = tmp_path / "out"
    run_batch([Job.from_file(wood)], out, job_fn=standing_job, progress=False)
    before = (out / "summary.csv").read_bytes()
    with pytest.raises(OutputError, match="another batch"):
        run_batch([Job.from_file(ice)], out, job_fn=standing_job, progress=False)
    assert (out / "summary.csv").read_bytes() == before
    assert calls(tmp_path, "ice") == 0
    summary = run_batch([Job.from_file(ice)], out, job_fn=standing_job, progress=False, force=True)
    assert [r.name for r in summary.records] == ["ice"]


def test_a_rerun_job_leaves_no_file_of_its_earlier_run(tmp_path: Path) -> None:
    problem = write_problem(tmp_path, "wood", mu=0.5, slope_deg=0.0)
    out = tmp_path / "out"
    run_batch([Job.from_file(problem)], out, job_fn=standing_job, progress=False)
    (out / "wood" / "stale.txt").write_text("left by an earlier version of the job")
    run_batch([Job.from_file(problem)], out, job_fn=standing_job, progress=False, force=True)
    assert sorted(p.name for p in (out / "wood").iterdir()) == ["done.json", "result.json"]


def test_a_killed_batchs_temporaries_are_removed_by_the_next_run(tmp_path: Path) -> None:
    """SIGKILL leaves a job's hidden temporary folder and no lock holder alive; the next run
    of the batch removes the temporaries of dead processes and nothing else."""
    problem = write_problem(tmp_path, "stand", mu=0.5, slope_deg=5.0)
    out = tmp_path / "out"
    run_batch([Job.from_file(problem)], out, job_fn=standing_job, progress=False)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    pid = int(dead.stdout)
    stale = out / f".stand.{pid}.0123abcd.tmp"
    stale.mkdir()
    (stale / "result.json").write_text("half")
    (out / ".batch.lock").write_text(f"{pid}\n")  # the killed batch's lock
    mine = out / "notes.txt"
    mine.write_text("mine")
    summary = run_batch([Job.from_file(problem)], out, job_fn=standing_job, progress=False)
    assert summary.all_verified
    assert not stale.exists()
    assert mine.read_text() == "mine"
    assert not (out / ".batch.lock").exists()


def test_no_diagnose_runs_every_job_without_the_elastic_diagnosis(tmp_path: Path) -> None:
    """``run_batch(diagnose=False)`` (``--no-diagnose``) turns the diagnosis off in the
    workers; by default it stays on; the outcome is infeasible either way."""
    problem = write_problem(tmp_path, "p", mu=0.5, slope_deg=0.0)
    jobs = [Job.from_file(problem)]
    for diagnose, out in ((True, "on"), (False, "off")):
        summary = run_batch(
            jobs, tmp_path / out, workers=1, job_fn=refused_job, progress=False, diagnose=diagnose
        )
        (record,) = summary.records
        assert record.outcome is Outcome.INFEASIBLE
        assert record.reason.endswith(f"diagnosis on: {diagnose}"), record.reason


def test_a_signal_while_the_pool_runs_is_deferred_to_the_batch_loop_and_raised_once() -> None:
    """Inside the batch loop SIGINT and SIGTERM are recorded, not raised at whatever line the
    main thread is on (inside concurrent.futures' locks); check() raises them through their
    own handlers (KeyboardInterrupt, the CLI's Terminated), once; the handlers come back."""
    from slipplan.batch.engine import _Deferred
    from slipplan.errors import Terminated

    def terminated(signum: int, frame: object) -> None:
        raise Terminated(signum)

    before = signal.signal(signal.SIGTERM, terminated)
    try:
        with _Deferred() as stop:
            os.kill(os.getpid(), signal.SIGTERM)
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # both handled by now: nothing raised
            assert stop.caught == [signal.SIGTERM, signal.SIGINT]
            with pytest.raises(Terminated):
                stop.check()
            stop.check()  # raised once
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        assert signal.getsignal(signal.SIGTERM) is terminated
    finally:
        signal.signal(signal.SIGTERM, before)


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_workers_ignore_a_ctrl_c_and_end_themselves_when_the_batch_process_dies(
    tmp_path: Path,
) -> None:
    """A worker ignores SIGINT (the batch process alone acts on it, killing its workers), and
    a batch process killed outright (SIGKILL: no clean-up) leaves no worker running its job:
    each ends itself within a second, long before its 60 s job would."""
    problem = write_problem(tmp_path, "slow", mu=0.5, slope_deg=5.0, sleep_s=60.0)
    out = tmp_path / "out"
    script = (
        "import sys; from pathlib import Path; import test_batch as t; "
        "from slipplan.batch import Job, run_batch; "
        "run_batch([Job.from_file(Path(sys.argv[1]))], Path(sys.argv[2]), workers=1, "
        "job_fn=t.sleeping_job, progress=False)"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO / "tests"), str(REPO)])}
    proc = subprocess.Popen(
        [sys.executable, "-c", script, str(problem), str(out)], start_new_session=True, env=env
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / "slow.started").exists():
            assert proc.poll() is None and time.monotonic() < deadline, "the job did not start"
            time.sleep(0.01)
        worker = int((out / "slow.started").read_text())
        assert worker in _children(proc.pid)
        os.kill(worker, signal.SIGINT)  # ignored
        time.sleep(0.5)
        assert not _gone(worker) and proc.poll() is None
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        until = time.monotonic() + 20  # it polls twice a second; slack for a loaded machine
        while not _gone(worker) and time.monotonic() < until:
            time.sleep(0.05)
        assert _gone(worker), "a worker outlived its batch process"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert not (out / "slow" / "done.json").exists()
