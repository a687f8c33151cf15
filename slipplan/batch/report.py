"""Batch reporting: the summary table (CSV and Markdown) and the text progress bar (internal)."""

from __future__ import annotations

import csv
import dataclasses
import enum
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TextIO

from slipplan.batch.jobs import Job


class Outcome(enum.StrEnum):
    """How a job ended."""

    VERIFIED = "solved-verified"
    SLIPPED = "slipped"
    INFEASIBLE = "infeasible"
    FAILED = "failed"
    INTERRUPTED = "interrupted"


@dataclasses.dataclass(frozen=True)
class JobRecord:
    """What one job produced (a row of the summary).

    Attributes:
        name: Job name (its folder under the batch output folder).
        outcome: How it ended.
        reason: One line: why it did not verify, or ``""``.
        error_type: Exception class name for infeasible/failed jobs, else ``""``.
        wall_s: Wall time of the job inside its worker (s); 0 when interrupted.
        timings_s: Stage name -> time (s) as reported by the job function.
        outputs: Output name -> path relative to the job folder.
        resumed: True when the record was read from an earlier run's ``done.json``.
        required_mu: The plan's required mu (largest ``|f_t| / f_n`` over its loaded
            contacts), ``None`` without a plan.
        simulation: The MuJoCo replay's verdict (``walks``, ``slips``, ``falls``,
            ``over torque limits``) when the batch simulated, else ``""``.
        goal_error_m: Distance of the plan's final COM from its goal (m); None without a plan.
        goal_reached: Whether that is within the goal's tolerance; None without a plan.
    """

    name: str
    outcome: Outcome
    reason: str = ""
    error_type: str = ""
    wall_s: float = 0.0
    timings_s: Mapping[str, float] = dataclasses.field(default_factory=dict)
    outputs: Mapping[str, str] = dataclasses.field(default_factory=dict)
    resumed: bool = False
    required_mu: float | None = None
    simulation: str = ""
    goal_error_m: float | None = None
    goal_reached: bool | None = None


@dataclasses.dataclass(frozen=True)
class BatchSummary:
    """Result of :func:`run_batch`.

    Attributes:
        records: One record per job, in job order.
        out_dir: The batch output folder.
        summary_csv: Path of ``summary.csv``.
        summary_md: Path of ``summary.md``.
    """

    records: tuple[JobRecord, ...]
    out_dir: Path
    summary_csv: Path
    summary_md: Path

    @property
    def counts(self) -> dict[str, int]:
        """Number of jobs per outcome (every outcome listed, zeros included)."""
        return {o.value: sum(r.outcome is o for r in self.records) for o in Outcome}

    @property
    def all_verified(self) -> bool:
        """True when every job solved and verified."""
        return all(r.outcome is Outcome.VERIFIED for r in self.records)


def one_line(text: object) -> str:
    return " ".join(str(text).split())


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


_COLUMNS = (
    "job",
    "outcome",
    "simulation",
    "goal_error_mm",
    "goal_reached",
    "reason",
    "error_type",
    "required_mu",
    "wall_s",
)


def _goal_cells(r: JobRecord) -> list[str]:
    error = "" if r.goal_error_m is None else f"{r.goal_error_m * 1e3:.1f}"
    reached = "" if r.goal_reached is None else ("yes" if r.goal_reached else "no")
    return [error, reached]


def write_summary(out: Path, jobs: Sequence[Job], records: dict[str, JobRecord]) -> BatchSummary:
    rows = [records[job.name] for job in jobs]
    stages: list[str] = []
    for record in rows:
        stages += [s for s in record.timings_s if s not in stages]
    header = [*_COLUMNS, *(f"{s}_s" for s in stages), "resumed"]
    table = [
        [
            r.name,
            r.outcome.value,
            r.simulation,
            *_goal_cells(r),
            r.reason,
            r.error_type,
            f"{r.required_mu:.4f}" if r.required_mu is not None else "",
            f"{r.wall_s:.3f}",
            *(f"{r.timings_s[s]:.3f}" if s in r.timings_s else "" for s in stages),
            "yes" if r.resumed else "no",
        ]
        for r in rows
    ]
    csv_path, md_path = out / "summary.csv", out / "summary.md"
    tmp = csv_path.with_name(".summary.csv.tmp")
    with tmp.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(table)
    os.replace(tmp, csv_path)
    summary = BatchSummary(tuple(rows), out, csv_path, md_path)
    counts = ", ".join(f"{n} {o}" for o, n in summary.counts.items() if n)
    lines = [
        f"# Batch summary: {len(rows)} jobs ({counts or 'none'})",
        "",
        "Times in seconds; `simulation`: the MuJoCo replay's verdict (`--simulate`, else "
        "empty); `goal_error_mm`: distance of the plan's final COM from its goal "
        "(`goal_reached`: within its tolerance); `required_mu`: the plan's largest |f_t| / f_n; "
        "`resumed`: finished in an earlier run and skipped.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in table]
    write_atomic(md_path, "\n".join(lines) + "\n")
    return summary


class Progress:
    """Text progress on stderr, no dependency.

    On a terminal: one bar redrawn in place (done/total, elapsed time, outcome tally), with a
    line above it for every job that did not verify. Otherwise (a log, a pipe): quiet except
    one line per finished job.
    """

    WIDTH = 24

    def __init__(self, total: int, progress: bool | TextIO) -> None:
        self.total, self.count, self.start = total, 0, time.perf_counter()
        self.stream: TextIO | None = (sys.stderr if progress is True else progress) or None
        self.tty = bool(self.stream and getattr(self.stream, "isatty", lambda: False)())
        self.tally: dict[str, int] = {}

    def finished(self, record: JobRecord) -> None:
        """Count a finished (or skipped) job and report it."""
        self.count += 1
        self.tally[record.outcome.value] = self.tally.get(record.outcome.value, 0) + 1
        if self.stream is None:
            return
        note = " (earlier run)" if record.resumed else f" {record.wall_s:.1f} s"
        why = f": {record.reason}" if record.reason else ""
        line = f"{record.name} {record.outcome.value}{note}{why}"
        if not self.tty:
            self.stream.write(f"batch [{self.count}/{self.total}] {line}\n")
        elif record.outcome is not Outcome.VERIFIED:
            self.stream.write(f"\r\033[K{line}\n")
        self.tick()

    def tick(self) -> None:
        """Redraw the bar (terminal only; called on every event and about once a second)."""
        if self.stream is None or not self.tty:
            if self.stream is not None:
                self.stream.flush()
            return
        filled = self.WIDTH * self.count // max(self.total, 1)
        tally = ", ".join(f"{v} {k}" for k, v in sorted(self.tally.items()))
        elapsed = time.perf_counter() - self.start
        self.stream.write(
            f"\r\033[Kbatch [{'#' * filled}{'.' * (self.WIDTH - filled)}] "
            f"{self.count}/{self.total} jobs, {elapsed:.0f} s" + (f" ({tally})" if tally else "")
        )
        self.stream.flush()

    def note(self, text: str) -> None:
        """One line of text on its own (not counted)."""
        if self.stream is not None:
            self.stream.write(f"{text}\n")
            self.stream.flush()

    def close(self) -> None:
        """End the bar's line."""
        if self.stream is not None and self.tty:
            self.stream.write("\n")
            self.stream.flush()
