"""The atlas's replay confirmation: each cell's best verified gait replayed in MuJoCo, the next
best when it does not walk, kept per job and resumed, and lookups that answer only from
replay-confirmed gaits."""

from __future__ import annotations

import concurrent.futures
import json
import math
import shutil
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.atlas import AtlasJob, JobRow, best_row, load_atlas_spec, lookup, run_atlas
from slipplan.atlas.confirm import REPLAY_FILE, SIM_FILE, TIMEOUT, ReplayRow, read_replay
from slipplan.atlas.runner import next_replays
from slipplan.atlas.table import confirmed, ranked
from slipplan.batch import Outcome
from slipplan.cli import main
from slipplan.errors import NoSafeStep, ProblemFileError

pytest.importorskip("pyarrow")

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
#: One level cell, two candidates of four steps (both verify on flat wood).
TWO = "mu = [0.9]\nslope_deg = [0.0]\nsteps = [4]\nstep_length_m = [0.04, 0.06]\n"
SHORT, LONG = "mu0.90_slope+0_steps4_len0.040", "mu0.90_slope+0_steps4_len0.060"


def write_spec(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "spec.toml"
    base = (PROBLEMS / "flat_wood.toml").as_posix()
    path.write_text(f'base = "{base}"\ncriterion = "longest_step"\n{text}', encoding="utf-8")
    return path


class InlineEngine:
    """Runs each call at once in this process (the engines' interface, no workers)."""

    name = "inline"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def submit_all(self, calls):
        out = {}
        for name, fn, args in calls:
            future = concurrent.futures.Future()
            try:
                future.set_result(fn(*args))
            except Exception as exc:
                future.set_exception(exc)
            out[future] = name
        return out

    def as_completed(self, futures):
        for future in futures:
            exc = future.exception()
            yield future, exc if exc is not None else future.result()

    def cancel(self, futures):
        return None


class FakeReport:
    """What the atlas reads of a replay (SimReport's names)."""

    def __init__(self, verdict, slide_m):
        self.verdict, self.max_excess_slide_m, self.noise_floor_m = verdict, slide_m, 0.4e-3

    def to_json(self, path):
        Path(path).write_text(json.dumps({"verdict": self.verdict}), encoding="utf-8")


class FakeReplay:
    """Says each job's verdict from a table, and counts the jobs it replayed."""

    def __init__(self, verdicts, sleep_s=0.0):
        self.verdicts, self.sleep_s, self.calls = verdicts, sleep_s, []

    def __call__(self, folder, problem):
        self.calls.append(folder.name)
        assert (folder / "joints.csv").is_file() and (folder / "plan.json").is_file()
        assert problem.friction.default_mu == pytest.approx(0.9)  # the job's own floor
        if self.sleep_s:
            time.sleep(self.sleep_s)
        verdict = self.verdicts[folder.name]
        return FakeReport(verdict, 3e-3 if verdict == "slips" else 0.1e-3)


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """The two jobs planned and verified once (no replays): an atlas folder to copy."""
    folder = tmp_path_factory.mktemp("confirm")
    result = run_atlas(
        write_spec(folder, TWO), folder / "out", engine=InlineEngine(), progress=False
    )
    assert [r.outcome for r in result.rows] == [Outcome.VERIFIED, Outcome.VERIFIED]
    assert result.cells[0]["best_job"] == LONG and result.cells[0]["confirmed_by"] == "verify"
    return folder


def replayed_atlas(planned, tmp_path, replay_fn, extra=""):
    shutil.copytree(planned / "out", tmp_path / "out")
    spec = write_spec(tmp_path, TWO + "replay = true\n" + extra)
    return run_atlas(spec, tmp_path / "out", engine=InlineEngine(), progress=False,
                     replay_fn=replay_fn)  # fmt: skip


# ------------------------------------------------------------ the order and the fallback
def _row(name, step, outcome=Outcome.VERIFIED, margin=0.2):
    metrics = {"longest_step_m": step, "speed_mps": 0.1, "friction_margin": margin}
    job = AtlasJob(name, PROBLEMS / "flat_wood.toml", {"mu": 0.5}, (("mu", 0.5),))
    return JobRow(job.name, dict(job.overrides), dict(job.cell), outcome, metrics=metrics)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([0.04, 0.06, 0.08]), st.booleans(),
                          st.sampled_from([0.1, 0.3])), min_size=1, max_size=6))  # fmt: skip
def test_ranked_is_best_row_again_and_again_over_the_verified_rows(specs):
    rows = [
        _row(f"j{i}", step, Outcome.VERIFIED if ok else Outcome.SLIPPED, margin)
        for i, (step, ok, margin) in enumerate(specs)
    ]
    order = ranked(rows, "longest_step")
    assert sorted(r.name for r in order) == sorted(
        r.name for r in rows if r.outcome is Outcome.VERIFIED
    )
    left = list(rows)
    for row in order:  # brute force: the best of what is left, each time
        assert best_row(left, "longest_step") is row
        left.remove(row)
    steps = [r.metrics["longest_step_m"] for r in order]
    assert steps == sorted(steps, reverse=True)


def test_the_next_best_verified_gait_is_replayed_when_the_best_one_slips():
    rows = [_row("a", 0.06), _row("b", 0.12), _row("c", 0.09), _row("d", 0.2, Outcome.SLIPPED)]
    walks, slips = ReplayRow("walks", 0.1e-3, 0.4e-3), ReplayRow("slips", 3e-3, 0.4e-3)
    assert confirmed(rows, "longest_step", {}) == (None, rows[1])  # d is never replayed
    assert confirmed(rows, "longest_step", {"b": slips}) == (None, rows[2])
    assert confirmed(rows, "longest_step", {"b": slips, "c": walks}) == (rows[2], None)
    timeout = ReplayRow(TIMEOUT, deterministic=False)
    assert confirmed(rows, "longest_step", {"b": timeout, "c": slips}) == (None, rows[0])
    everything = {"a": slips, "b": slips, "c": ReplayRow("falls")}
    assert confirmed(rows, "longest_step", everything) == (None, None)
    other = [_row("x", 0.05)]
    assert next_replays([rows, other], "longest_step", {"b": walks}) == [other[0]]
    assert next_replays([rows, other], "longest_step", everything) == [other[0]]


def test_spec_replay_keys_are_checked(tmp_path):
    spec = load_atlas_spec(write_spec(tmp_path, TWO))
    assert (spec.replay, spec.replay_time_s) == (False, 120.0)
    spec = load_atlas_spec(write_spec(tmp_path, TWO + "replay = true\nreplay_time_s = 30\n"))
    assert (spec.replay, spec.replay_time_s) == (True, 30.0)
    for text, key in (("replay = 1\n", "replay"), ("replay_time_s = 0\n", "replay_time_s"),
                      ("replay_time_s = 1e9\n", "replay_time_s")):  # fmt: skip
        with pytest.raises(ProblemFileError, match=key):
            load_atlas_spec(write_spec(tmp_path, TWO + text))


# ------------------------------------------------------------------ the atlas replays
def test_a_best_gait_that_slips_gives_way_to_the_next_and_a_rerun_replays_nothing(
    planned, tmp_path, capsys
):
    fake = FakeReplay({LONG: "slips", SHORT: "walks"})
    result = replayed_atlas(planned, tmp_path, fake)
    assert fake.calls == [LONG, SHORT]  # best first, then the next best
    cell = result.cells[0]
    assert (cell["best_job"], cell["best_verified_job"]) == (SHORT, LONG)
    assert cell["confirmed_by"] == "replay" and cell["n_replayed"] == 2
    assert cell["replay_verdict"] == "walks" and cell["replay_slide_m"] == pytest.approx(1e-4)
    assert cell["longest_step_m"] < 0.05  # the 4 cm gait's metrics, not the 6 cm one's
    jobs = tmp_path / "out" / "jobs"
    for name, verdict in ((LONG, "slips"), (SHORT, "walks")):
        assert read_replay(jobs / name).verdict == verdict
        assert json.loads((jobs / name / SIM_FILE).read_text())["verdict"] == verdict
    table = {r["job"]: r for r in _jobs_table(tmp_path / "out")}
    assert table[LONG]["replay_verdict"] == "slips"
    assert table[LONG]["replay_slide_m"] == pytest.approx(3e-3)
    # resumed: the kept replays answer, nothing is replayed again
    again = FakeReplay({})
    assert replayed_atlas_rerun(tmp_path, again).cells[0]["best_job"] == SHORT
    assert again.calls == []
    # a changed joints file replays that job again
    joints = jobs / SHORT / "joints.csv"
    joints.write_bytes(joints.read_bytes() + b"\n")
    assert read_replay(jobs / SHORT) is None
    # lookups answer from the confirmed gait and say so
    assert lookup(tmp_path / "out", 1.0)["best_job"] == SHORT
    code = main(["max-step", "--atlas", str(tmp_path / "out"), "--mu", "1.0"])
    out = capsys.readouterr().out
    assert code == 0 and SHORT in out and "replay-confirmed" in out and "+0.10 mm" in out
    # without replays the tables are verify's again, and the lookup says it was not replayed
    plain = run_atlas(write_spec(tmp_path, TWO), tmp_path / "out", engine=InlineEngine(),
                      progress=False)  # fmt: skip
    assert plain.cells[0]["confirmed_by"] == "verify" and plain.cells[0]["best_job"] == LONG
    assert plain.cells[0]["replay_verdict"] is None
    assert main(["max-step", "--atlas", str(tmp_path / "out"), "--mu", "1.0"]) == 0
    assert "not replayed" in capsys.readouterr().out


def replayed_atlas_rerun(tmp_path, replay_fn):
    spec = write_spec(tmp_path, TWO + "replay = true\n")
    return run_atlas(spec, tmp_path / "out", engine=InlineEngine(), progress=False,
                     replay_fn=replay_fn)  # fmt: skip


def _jobs_table(out):
    import pyarrow.parquet

    return pyarrow.parquet.read_table(str(out / "jobs.parquet")).to_pylist()


def test_a_cell_whose_every_gait_slips_has_no_answer(planned, tmp_path):
    result = replayed_atlas(planned, tmp_path, FakeReplay({LONG: "slips", SHORT: "falls"}))
    cell = result.cells[0]
    assert cell["best_job"] == "" and cell["best_verified_job"] == LONG
    assert cell["replay_verdict"] is None and math.isnan(cell["longest_step_m"])
    with pytest.raises(NoSafeStep, match="replay-confirmed"):
        lookup(tmp_path / "out", 1.0)


def test_a_replay_over_its_time_limit_is_passed_over_and_not_kept(planned, tmp_path):
    slow = FakeReplay({LONG: "walks", SHORT: "walks"}, sleep_s=1.0)
    result = replayed_atlas(planned, tmp_path, slow, extra="replay_time_s = 0.2\n")
    assert slow.calls == [LONG, SHORT]
    assert result.cells[0]["best_job"] == ""
    jobs = tmp_path / "out" / "jobs"
    assert not (jobs / LONG / REPLAY_FILE).exists() and not (jobs / SHORT / REPLAY_FILE).exists()
    table = {r["job"]: r for r in _jobs_table(tmp_path / "out")}
    assert table[LONG]["replay_verdict"] == TIMEOUT
    assert 0.2 <= table[LONG]["replay_s"] < 0.9  # stopped at the limit, not after the sleep
    fast = FakeReplay({LONG: "walks", SHORT: "walks"})
    assert replayed_atlas_rerun(tmp_path, fast).cells[0]["best_job"] == LONG
    assert fast.calls == [LONG]  # the timed-out replay runs again, the next is not needed


def test_the_default_replay_is_slipplan_simulate_with_the_effort_limits(planned, tmp_path):
    pytest.importorskip("mujoco")
    from slipplan.commands.simulate import simulate_folder

    result = replayed_atlas(planned, tmp_path, None)
    cell = result.cells[0]
    job = tmp_path / "out" / "jobs" / cell["best_verified_job"]
    report = simulate_folder(
        job, torque_limits=True
    )  # as `slipplan simulate JOB --torque-limits urdf`
    kept = read_replay(job)
    assert kept.verdict == report.verdict
    assert kept.slide_m == pytest.approx(report.max_excess_slide_m, abs=1e-9)
    assert kept.noise_floor_m == pytest.approx(report.noise_floor_m, abs=1e-9)
    assert json.loads((job / SIM_FILE).read_text())["torque_limits"] is True
    if report.walks:
        assert cell["best_job"] == job.name


def test_cli_replay_options_fail_in_one_line_before_any_job(tmp_path, capsys, monkeypatch):
    spec = write_spec(tmp_path, TWO)
    out = tmp_path / "o"
    assert main(["atlas", str(spec), "-o", str(out), "--replay-time-s", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--replay-time-s" in err[0] and "0 < s <= 3600" in err[0]
    monkeypatch.setitem(sys.modules, "mujoco", None)  # as if the sim extra were not installed
    assert main(["atlas", str(spec), "-o", str(out), "--replay"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "slipplan[sim]" in err[0]
    assert not out.exists()


def test_dask_gives_each_call_its_own_task_when_a_name_comes_again():
    # a job's replay is a second call under the job's name: Dask answers a task whose key it
    # has finished with that task's result, so each call needs a key of its own
    distributed = pytest.importorskip("distributed")
    from slipplan.atlas import DaskEngine

    with (
        distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
        DaskEngine(client) as engine,
    ):
        results = []
        for fn, arg in ((int, "7"), (str, 7)):
            futures = engine.submit_all([("job", fn, (arg,))])
            results += [r for _, r in engine.as_completed(list(futures))]
    assert results == [7, "7"]
