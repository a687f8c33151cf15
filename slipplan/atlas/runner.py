"""The atlas driver: resume, submit to an engine, write each result as it streams back.

The driver is the only process that writes into the atlas folder ``OUT``::

    OUT/atlas.json            the manifest: spec, criterion, jobs
    OUT/jobs/<job>/           one job's outputs (plan.json, joints.csv, ...), problem.toml
                              (the problem it planned, which plan.json names) and done.json
                              (with ``replay``: sim.json and replay.json, its replay's)
    OUT/atlas.parquet/.csv    one row per surface cell: its best verified gait
    OUT/jobs.parquet/.csv     one row per job
    OUT/atlas.png             maps of the best step length and its required mu

A job's folder is written next to its final place and renamed into it with ``done.json``
inside, so a folder is either complete or absent. Resume works as in ``slipplan batch``: a job
whose ``done.json`` matches its input's fingerprint (base problem bytes, data files, values)
and whose listed outputs exist is never recomputed; an edited spec computes only the jobs
whose values or base changed. With the spec's ``replay`` the jobs are followed by the
replays that confirm each cell's best gait (:mod:`slipplan.atlas.confirm`), as resumable.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from slipplan._io import remove_stale_temporaries, temporary_path
from slipplan.atlas.confirm import (
    ERROR,
    ReplayResult,
    ReplayRow,
    read_inputs,
    read_replay,
    replay_atlas_job,
    write_replay,
)
from slipplan.atlas.job import JobResult, run_atlas_job
from slipplan.atlas.spec import AtlasJob, AtlasSpec, load_atlas_spec
from slipplan.atlas.table import AtlasResult, JobRow, confirmed, write_tables
from slipplan.batch import Outcome
from slipplan.batch.derived import DERIVED_FILE, derived_problem
from slipplan.batch.lock import output_folder_lock
from slipplan.errors import ParameterError

if TYPE_CHECKING:
    from slipplan.atlas.engines import DaskEngine, LocalEngine
    from slipplan.batch.worker import RunLike

MANIFEST = "atlas.json"
DONE = "done.json"
JOBS_DIR = "jobs"


def run_atlas(
    spec: AtlasSpec | str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    engine: LocalEngine | DaskEngine | None = None,
    force: bool = False,
    progress: bool | TextIO = True,
    job_fn: Callable[..., RunLike] | None = None,
    replay_fn: Callable[[Path, Any], Any] | None = None,
) -> AtlasResult:
    """Compute an atlas (every job not done yet) and write its tables and figure.

    Args:
        spec: An :class:`~slipplan.atlas.spec.AtlasSpec` or the path of a spec file.
        out_dir: The atlas folder: new, empty or an earlier atlas's (holding ``atlas.json``),
            unless ``force``.
        engine: A :class:`~slipplan.atlas.engines.LocalEngine` or
            :class:`~slipplan.atlas.engines.DaskEngine` (default: local, ``min(2, CPUs)``
            workers).
        force: Recompute every job, and write into a folder that is not an atlas's.
        progress: True: one line per finished job on stderr; False: silent; or a text stream.
        job_fn: The job function (default :func:`slipplan.pipeline.run`), see
            :func:`~slipplan.atlas.job.run_atlas_job`.
        replay_fn: The replay function when the spec asks for replays (default
            ``slipplan simulate``'s, see :func:`~slipplan.atlas.confirm.replay_atlas_job`).

    Raises:
        ProblemFileError, ParameterError: A bad spec or a value its base cannot take (before
            any job runs).
        OutputExists: ``out_dir`` holds something else than an atlas, without ``force``.
        OutputLocked: Another live run writes to ``out_dir``.
        OutputError: ``out_dir`` cannot be written (permissions, read-only file system...).
        MissingExtra: pyarrow (or the engine's package) is not installed, or the spec asks
            for replays and mujoco (the ``sim`` extra) is not.
        KeyboardInterrupt: After cancelling the engine's work and writing the tables of the
            jobs that finished.
    """
    from slipplan.atlas.engines import import_extra, make_engine

    import_extra("pyarrow")
    if not isinstance(spec, AtlasSpec):
        spec = load_atlas_spec(spec)
    if spec.replay and replay_fn is None:
        from slipplan.verification.simulate import require_mujoco

        require_mujoco()
    jobs = spec.jobs()
    names = [job.name for job in jobs]
    if len(set(names)) != len(names):
        raise ParameterError("jobs", sorted({n for n in names if names.count(n) > 1}), "unique")
    out = Path(out_dir)
    problems = _load_all(jobs, out)  # bad values fail here, before any work
    engine = make_engine("local") if engine is None else engine
    stream = (sys.stderr if progress is True else progress) or None
    # a scheduler that cannot be reached: no folder
    with engine, output_folder_lock(out, manifest=MANIFEST, force=force, what="atlas"):
        remove_stale_temporaries(out / JOBS_DIR)  # of an earlier run that was killed
        _write_manifest(out, spec, jobs)
        rows: dict[str, JobRow] = {}
        replays: dict[str, ReplayRow] = {}
        todo = []
        for job in jobs:
            earlier = None if force else _read_done(out, job)
            if earlier is None:
                todo.append(job)
            else:
                rows[job.name] = earlier
        _note(stream, f"atlas: {len(jobs)} jobs, {len(jobs) - len(todo)} done earlier")
        try:
            if todo:
                _run(engine, todo, problems, job_fn, out, rows, stream, len(jobs))
            if spec.replay:
                _fill_interrupted(jobs, rows, "not finished")
                confirm_cells(engine, spec, jobs, rows, problems, out, replays, replay_fn, stream)
        except KeyboardInterrupt:
            _fill_interrupted(jobs, rows, "interrupted (Ctrl-C)")
            left = sum(r.outcome is Outcome.INTERRUPTED for r in rows.values())
            _note(stream, f"atlas interrupted: {left} job(s) unfinished; run again to resume")
            write_tables(out, spec, jobs, rows, replays)
            raise
        _fill_interrupted(jobs, rows, "not finished")
        return write_tables(out, spec, jobs, rows, replays)


def _load_all(jobs: Sequence[AtlasJob], out: Path) -> dict[str, tuple[Any, str]]:
    """Every job's problem, read back from its own problem file's text
    (:func:`~slipplan.batch.derived.derived_problem`, its source the file's place in the job's
    folder), and that text; each base file is read once (a job's values make a copy)."""
    from slipplan.problem import load_problem

    bases: dict[Path, Any] = {}
    problems = {}
    for job in jobs:
        if job.problem_path not in bases:
            bases[job.problem_path] = load_problem(job.problem_path)
        final = out / JOBS_DIR / job.name / DERIVED_FILE
        problems[job.name] = derived_problem(
            job.derive(bases[job.problem_path]), job.problem_path, final
        )
    return problems


def _run(
    engine: Any,
    todo: Sequence[AtlasJob],
    problems: dict[str, tuple[Any, str]],
    job_fn: Any,
    out: Path,
    rows: dict[str, JobRow],
    stream: TextIO | None,
    total: int,
) -> None:
    by_name = {job.name: job for job in todo}
    fingerprints = {job.name: job.fingerprint() for job in todo}  # the input when submitted
    calls = [(job.name, run_atlas_job, (job.name, problems[job.name][0], job_fn)) for job in todo]
    futures = engine.submit_all(calls)
    pending = dict(futures)
    try:
        for future, result in engine.as_completed(list(futures)):
            name = pending.pop(future)
            job = by_name[name]
            if isinstance(result, JobResult):
                derived = {DERIVED_FILE: problems[name][1].encode("utf-8")}
                result = dataclasses.replace(
                    result,
                    files={**result.files, **derived},
                    outputs={**result.outputs, DERIVED_FILE: DERIVED_FILE},
                )
                row = _write_job(out, job, fingerprints[name], result)
            else:
                why = f"lost: {type(result).__name__}: {' '.join(str(result).split())}"
                row = JobRow.interrupted(job, why[:300])
            rows[name] = row
            _note(stream, f"atlas [{len(rows)}/{total}] {row.line()}")
    except BaseException:
        engine.cancel(list(pending))
        raise


def _write_job(out: Path, job: AtlasJob, fingerprint: str, result: JobResult) -> JobRow:
    """Write one result's files into ``out/jobs/<job>/`` (renamed into place whole) with its
    done marker last, unless the outcome is not deterministic."""
    final = out / JOBS_DIR / job.name
    tmp = temporary_path(final)
    tmp.mkdir(parents=True)
    for rel, data in result.files.items():
        target = tmp / rel
        if tmp.resolve() not in target.resolve().parents:
            continue  # a file name from a worker never leaves the job folder
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    row = JobRow.from_result(job, result)
    if result.deterministic:
        marker = {"fingerprint": fingerprint, **row.to_json()}
        (tmp / DONE).write_text(json.dumps(marker, indent=2) + "\n", encoding="utf-8")
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)
    return row


def _read_done(out: Path, job: AtlasJob) -> JobRow | None:
    """The row of an earlier, complete run of ``job``, or None when it must run again."""
    folder = out / JOBS_DIR / job.name
    try:
        data = json.loads((folder / DONE).read_text(encoding="utf-8"))
        if data["fingerprint"] != job.fingerprint():
            return None
        row = JobRow.from_json(job, data)
        if not all((folder / p).exists() for p in row.outputs.values()):
            return None
        return row
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def confirm_cells(
    engine: Any,
    spec: AtlasSpec,
    jobs: Sequence[AtlasJob],
    rows: Mapping[str, JobRow],
    problems: Mapping[str, tuple[Any, str]],
    out: Path,
    replays: dict[str, ReplayRow],
    replay_fn: Callable[[Path, Any], Any] | None,
    stream: TextIO | None,
) -> None:
    """Replay, round by round on ``engine``, each cell's best verified gait not replayed yet
    until every cell has one that walks or has none left (the module docstring); ``replays``
    (job name -> row) receives the kept replays read back and every new one."""
    folders = {job.name: out / JOBS_DIR / job.name for job in jobs}
    for job in jobs:
        if rows[job.name].outcome is Outcome.VERIFIED and job.name not in replays:
            earlier = read_replay(folders[job.name])
            if earlier is not None:
                replays[job.name] = earlier
    cells = [[rows[j.name] for j in jobs if dict(j.cell) == cell] for cell in spec.cells()]
    kept = len(replays)
    done = 0
    while todo := next_replays(cells, spec.criterion, replays):
        inputs = {row.name: read_inputs(folders[row.name]) for row in todo}
        calls = []
        for row in todo:
            files = inputs[row.name]
            if files is None:  # a job folder without joints: nothing to replay
                replays[row.name] = ReplayRow(ERROR, reason="its joints.csv/plan.json is gone")
                continue
            arguments = (row.name, problems[row.name][0], files, spec.replay_time_s, replay_fn)
            calls.append((f"replay-{row.name}", replay_atlas_job, arguments))
        futures = engine.submit_all(calls)
        pending = dict(futures)
        try:
            for future, result in engine.as_completed(list(futures)):
                name = pending.pop(future).removeprefix("replay-")
                if isinstance(result, ReplayResult):
                    write_replay(folders[name], result, inputs[name] or {})
                    replay = result.row
                else:
                    why = f"lost: {type(result).__name__}: {' '.join(str(result).split())}"
                    replay = ReplayRow(ERROR, reason=why[:300], deterministic=False)
                replays[name] = replay
                done += 1
                _note(stream, f"atlas replay {done} (+{kept} kept) {name}: {replay.line()}")
        except BaseException:
            engine.cancel(list(pending))
            raise


def next_replays(
    cells: Sequence[Sequence[JobRow]], criterion: str, replays: Mapping[str, ReplayRow]
) -> list[JobRow]:
    """The rows to replay next: per cell without a confirmed gait, its best row not replayed."""
    out = []
    for members in cells:
        _, todo = confirmed(members, criterion, replays)
        if todo is not None:
            out.append(todo)
    return out


def _write_manifest(out: Path, spec: AtlasSpec, jobs: Sequence[AtlasJob]) -> None:
    manifest = {
        "spec": str(spec.path),
        "base": str(spec.base),
        "criterion": spec.criterion,
        "surface": {k: list(v) for k, v in spec.surface},
        "gait": {k: list(v) for k, v in spec.gait},
        "jobs": [{"name": j.name, "values": dict(j.overrides)} for j in jobs],
    }
    tmp = out / f".{MANIFEST}.tmp"
    tmp.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, out / MANIFEST)


def _fill_interrupted(jobs: Sequence[AtlasJob], rows: dict[str, JobRow], reason: str) -> None:
    for job in jobs:
        if job.name not in rows:
            rows[job.name] = JobRow.interrupted(job, reason)


def _note(stream: TextIO | None, text: str) -> None:
    if stream is not None:
        stream.write(text + "\n")
        stream.flush()
