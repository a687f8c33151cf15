"""The atlas's tidy tables: one row per job, one row per surface cell with its best gait.

Both are written as Parquet (pyarrow) with a CSV export. The best gait of a cell is the
verified job (outcome ``solved-verified``) with the largest value of the spec's criterion:

* ``longest_step``: ``longest_step_m``, the longest forward step of the plan (m);
* ``fastest``: ``speed_mps``, horizontal COM travel over the walk's duration (m/s);
* ``largest_margin``: ``friction_margin``, one minus the largest friction utilisation the
  verification measured on the joint angles.

Values within :data:`TIE` of each other count as equal; ties go to the larger friction
margin, then to the job that comes first in the spec's order. A cell without a verified job
has a row with ``best_job`` empty and its gait and metric columns null.

With the spec's ``replay`` (:mod:`slipplan.atlas.confirm`) a cell's ``best_job`` is its best
verified gait that a MuJoCo replay confirmed (``confirmed_by`` ``"replay"``), and
``best_verified_job`` verify's own best; the replay columns (:data:`REPLAY_COLUMNS`) give the
best job's replay in the atlas table and each replayed job's in the job table (null where none
ran). Without it ``confirmed_by`` is ``"verify"`` and ``best_job`` is ``best_verified_job``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from slipplan.atlas.confirm import REPLAY_COLUMNS, ReplayRow
from slipplan.atlas.job import JobResult
from slipplan.atlas.metrics import METRIC_COLUMNS
from slipplan.atlas.spec import GAIT_KEYS, SURFACE_KEYS, AtlasJob, AtlasSpec, job_name
from slipplan.batch import Outcome

#: Criterion -> metric column it maximises.
CRITERION_COLUMN = {
    "longest_step": "longest_step_m",
    "fastest": "speed_mps",
    "largest_margin": "friction_margin",
}
#: Criterion values closer than this count as a tie (m, m/s or a share).
TIE = 1e-6
#: Pipeline stages whose wall times (s) the job table lists, as ``<stage>_s``.
STAGES = ("plan", "targets", "ik", "verify", "write")


@dataclasses.dataclass(frozen=True)
class JobRow:
    """One job of the atlas, as the job table lists it.

    Attributes:
        name: Job name (its folder is ``jobs/<name>``).
        values: The job's surface and gait values.
        cell: Its surface cell's values.
        outcome: How it ended.
        reason: One line: why it did not verify, or ``""``.
        error_type: Exception class name, or ``""``.
        metrics: :data:`~slipplan.atlas.metrics.METRIC_COLUMNS` -> value (NaN: none).
        timings_s: Stage -> wall time (s).
        wall_s: The job's wall time in its worker (s).
        outputs: Output name -> path relative to the job folder.
        worker: ``host:pid`` that computed it (``""``: never finished).
        resumed: Read from an earlier run's ``done.json``.
    """

    name: str
    values: Mapping[str, float | int]
    cell: Mapping[str, float]
    outcome: Outcome
    reason: str = ""
    error_type: str = ""
    metrics: Mapping[str, float] = dataclasses.field(default_factory=dict)
    timings_s: Mapping[str, float] = dataclasses.field(default_factory=dict)
    wall_s: float = 0.0
    outputs: Mapping[str, str] = dataclasses.field(default_factory=dict)
    worker: str = ""
    resumed: bool = False

    @classmethod
    def from_result(cls, job: AtlasJob, result: JobResult) -> JobRow:
        """The row of a :class:`~slipplan.atlas.job.JobResult`."""
        return cls(
            job.name,
            dict(job.overrides),
            dict(job.cell),
            result.outcome,
            result.reason,
            result.error_type,
            dict(result.metrics),
            dict(result.timings_s),
            float(result.wall_s),
            dict(result.outputs),
            result.worker,
        )

    @classmethod
    def interrupted(cls, job: AtlasJob, reason: str) -> JobRow:
        """The row of a job that did not finish."""
        metrics = dict.fromkeys(METRIC_COLUMNS, math.nan)
        return cls(
            job.name,
            dict(job.overrides),
            dict(job.cell),
            Outcome.INTERRUPTED,
            reason,
            metrics=metrics,
        )

    def to_json(self) -> dict[str, Any]:
        """The row as JSON (NaN as null) for ``done.json``."""
        return {
            "job": self.name,
            "values": dict(self.values),
            "outcome": self.outcome.value,
            "reason": self.reason,
            "error_type": self.error_type,
            "metrics": {k: _json_float(v) for k, v in self.metrics.items()},
            "timings_s": dict(self.timings_s),
            "wall_s": self.wall_s,
            "outputs": dict(self.outputs),
            "worker": self.worker,
        }

    @classmethod
    def from_json(cls, job: AtlasJob, data: Mapping[str, Any]) -> JobRow:
        """A row read back from ``done.json`` (``resumed``)."""
        metrics = {str(k): math.nan if v is None else float(v) for k, v in data["metrics"].items()}
        return cls(
            job.name,
            dict(job.overrides),
            dict(job.cell),
            Outcome(data["outcome"]),
            str(data["reason"]),
            str(data["error_type"]),
            {k: metrics.get(k, math.nan) for k in METRIC_COLUMNS},
            {str(k): float(v) for k, v in data["timings_s"].items()},
            float(data["wall_s"]),
            {str(k): str(v) for k, v in data["outputs"].items()},
            str(data["worker"]),
            resumed=True,
        )

    def line(self) -> str:
        """One line for the progress output."""
        note = "earlier run" if self.resumed else f"{self.wall_s:.1f} s on {self.worker or '-'}"
        why = f": {self.reason}" if self.reason else ""
        return f"{self.name} {self.outcome.value} ({note}){why}"


def _json_float(value: float) -> float | None:
    return None if not math.isfinite(value) else float(value)


@dataclasses.dataclass(frozen=True)
class AtlasResult:
    """What :func:`~slipplan.atlas.runner.run_atlas` produced.

    Attributes:
        rows: One :class:`JobRow` per job, in spec order.
        cells: One dict per surface cell (the atlas table's rows), in spec order.
        out_dir: The atlas folder.
        paths: ``atlas.parquet``, ``atlas.csv``, ``jobs.parquet``, ``jobs.csv`` and
            ``atlas.png`` -> their paths.
    """

    rows: tuple[JobRow, ...]
    cells: tuple[dict[str, Any], ...]
    out_dir: Path
    paths: Mapping[str, Path]

    @property
    def counts(self) -> dict[str, int]:
        """Number of jobs per outcome (every outcome listed)."""
        return {o.value: sum(r.outcome is o for r in self.rows) for o in Outcome}

    @property
    def complete(self) -> bool:
        """No job was left unfinished."""
        return all(r.outcome is not Outcome.INTERRUPTED for r in self.rows)


def best_row(rows: Sequence[JobRow], criterion: str) -> JobRow | None:
    """The best verified row by ``criterion`` (see the module docstring), or None."""
    column = CRITERION_COLUMN[criterion]
    best: JobRow | None = None
    for row in rows:
        if row.outcome is not Outcome.VERIFIED or not math.isfinite(row.metrics[column]):
            continue
        if best is None:
            best = row
            continue
        gain = row.metrics[column] - best.metrics[column]
        margin = row.metrics["friction_margin"] - best.metrics["friction_margin"]
        if gain > TIE or (abs(gain) <= TIE and margin > TIE):
            best = row
    return best


def ranked(rows: Sequence[JobRow], criterion: str) -> list[JobRow]:
    """A cell's verified rows, best first by ``criterion`` (the order of repeated
    :func:`~slipplan.atlas.table.best_row`: its ties go the same way)."""
    left, out = list(rows), []
    while (best := best_row(left, criterion)) is not None:
        out.append(best)
        left = [r for r in left if r is not best]
    return out


def confirmed(
    rows: Sequence[JobRow], criterion: str, replays: Mapping[str, ReplayRow]
) -> tuple[JobRow | None, JobRow | None]:
    """``(best confirmed row, next row to replay)`` of one cell: the first ranked row whose
    replay walks, when every better one was replayed and does not; else the first ranked row
    not replayed yet (None when all were)."""
    for row in ranked(rows, criterion):
        replay = replays.get(row.name)
        if replay is None:
            return None, row
        if replay.walks:
            return row, None
    return None, None


def job_columns(spec: AtlasSpec) -> list[str]:
    """Column names of the job table."""
    keys = [k for k, _ in spec.surface] + [k for k, _ in spec.gait]
    return [
        "job",
        "cell",
        *keys,
        "outcome",
        "reason",
        "error_type",
        *METRIC_COLUMNS,
        "wall_s",
        *(f"{s}_s" for s in STAGES),
        *REPLAY_COLUMNS,
        "worker",
        "resumed",
        "output_dir",
    ]


def cell_columns(spec: AtlasSpec) -> list[str]:
    """Column names of the atlas table (one row per cell)."""
    surface = [k for k, _ in spec.surface]
    gait = [k for k, _ in spec.gait]
    return [
        *surface,
        "criterion",
        "n_jobs",
        "n_verified",
        "confirmed_by",
        "n_replayed",
        "best_job",
        "best_verified_job",
        *gait,
        *METRIC_COLUMNS,
        *REPLAY_COLUMNS,
        "output_dir",
    ]


def job_record(row: JobRow, replay: ReplayRow | None = None) -> dict[str, Any]:
    """A row of the job table (``replay``: its replay, if one ran)."""
    return {
        "job": row.name,
        "cell": job_name(row.cell),
        **row.values,
        "outcome": row.outcome.value,
        "reason": row.reason,
        "error_type": row.error_type,
        **{k: row.metrics.get(k, math.nan) for k in METRIC_COLUMNS},
        "wall_s": row.wall_s,
        **{f"{s}_s": row.timings_s.get(s, math.nan) for s in STAGES},
        **(replay.record() if replay else dict.fromkeys(REPLAY_COLUMNS)),
        "worker": row.worker,
        "resumed": row.resumed,
        "output_dir": f"jobs/{row.name}" if row.outcome is not Outcome.INTERRUPTED else "",
    }


def cell_records(
    spec: AtlasSpec, rows: Sequence[JobRow], replays: Mapping[str, ReplayRow] | None = None
) -> list[dict[str, Any]]:
    """The atlas table's rows: each cell's best gait by the spec's criterion (with the spec's
    ``replay``: the best one its replay confirmed, from ``replays``, job name -> replay)."""
    gait = [k for k, _ in spec.gait]
    replays = {} if replays is None else replays
    out = []
    for cell in spec.cells():
        members = [r for r in rows if dict(r.cell) == cell]
        verified = best_row(members, spec.criterion)
        best = confirmed(members, spec.criterion, replays)[0] if spec.replay else verified
        record: dict[str, Any] = {
            **cell,
            "criterion": spec.criterion,
            "n_jobs": len(members),
            "n_verified": sum(r.outcome is Outcome.VERIFIED for r in members),
            "confirmed_by": "replay" if spec.replay else "verify",
            "n_replayed": sum(r.name in replays for r in members),
            "best_job": best.name if best else "",
            "best_verified_job": verified.name if verified else "",
        }
        record.update({k: best.values[k] if best else None for k in gait})
        record.update({k: best.metrics[k] if best else math.nan for k in METRIC_COLUMNS})
        replay = replays.get(best.name) if best else None
        record.update(replay.record() if replay else dict.fromkeys(REPLAY_COLUMNS))
        record["output_dir"] = f"jobs/{best.name}" if best else ""
        out.append(record)
    return out


def write_tables(
    out: Path,
    spec: AtlasSpec,
    jobs: Sequence[AtlasJob],
    rows: Mapping[str, JobRow],
    replays: Mapping[str, ReplayRow] | None = None,
) -> AtlasResult:
    """Write both tables (Parquet and CSV) and the figure; returns the :class:`AtlasResult`
    (``replays``: job name -> its replay, with the spec's ``replay``)."""
    from slipplan.atlas.figures import atlas_figure

    replays = {} if replays is None else replays
    ordered = tuple(rows[job.name] for job in jobs)
    cells = cell_records(spec, ordered, replays)
    paths: dict[str, Path] = {}
    records = [job_record(r, replays.get(r.name)) for r in ordered]
    paths.update(_write(out, "jobs", job_columns(spec), records))
    paths.update(_write(out, "atlas", cell_columns(spec), cells))
    figure = atlas_figure(spec, cells)
    png = out / "atlas.png"
    tmp = out / ".atlas.png.tmp.png"
    figure.savefig(tmp, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(figure)
    tmp.replace(png)
    paths["atlas.png"] = png
    return AtlasResult(ordered, tuple(cells), out, paths)


def _arrow_type(column: str, pa: Any) -> Any:
    if column in ("steps", "n_jobs", "n_verified", "n_replayed"):
        return pa.int64()
    if column == "resumed":
        return pa.bool_()
    numbers = (*SURFACE_KEYS, *GAIT_KEYS, *METRIC_COLUMNS, *REPLAY_COLUMNS[1:], "wall_s")
    if column in numbers or column.endswith("_s"):
        return pa.float64()
    return pa.string()


def _write(out: Path, stem: str, columns: list[str], records: list[dict[str, Any]]) -> dict:
    """``<stem>.parquet`` and ``<stem>.csv``, each written beside and renamed into place."""
    import pyarrow as pa
    import pyarrow.csv
    import pyarrow.parquet

    schema = pa.schema([(c, _arrow_type(c, pa)) for c in columns])
    data = {c: [_cell(r.get(c), schema.field(c).type, pa) for r in records] for c in columns}
    table = pa.table(data, schema=schema)
    written = {}
    for suffix, writer in (
        ("parquet", pyarrow.parquet.write_table),
        ("csv", pyarrow.csv.write_csv),
    ):
        path = out / f"{stem}.{suffix}"
        tmp = out / f".{stem}.{suffix}.tmp"
        writer(table, str(tmp))
        tmp.replace(path)
        written[path.name] = path
    return written


def _cell(value: Any, kind: Any, pa: Any) -> Any:
    """A value for an Arrow column: NaN and missing numbers become null."""
    if value is None:
        return None
    if kind == pa.float64():
        value = float(value)
        return value if math.isfinite(value) else None
    if kind == pa.int64():
        return None if isinstance(value, float) and not math.isfinite(value) else int(value)
    return value


def read_atlas(path: str | Path) -> list[dict[str, Any]]:
    """The atlas table of a folder (or an ``atlas.parquet`` file) as a list of dicts.

    Raises:
        DataFileError: No readable atlas table there.
        MissingExtra: pyarrow is not installed.
    """
    from slipplan.atlas.engines import import_extra
    from slipplan.errors import DataFileError

    parquet = import_extra("pyarrow.parquet")
    path = Path(path)
    file = path / "atlas.parquet" if path.is_dir() else path
    try:
        return parquet.read_table(str(file)).to_pylist()
    except (OSError, ValueError) as exc:
        raise DataFileError(str(file), f"cannot read an atlas table: {exc}") from exc
