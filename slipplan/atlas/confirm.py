"""Physics is the judge: confirm each atlas cell's best gait by a MuJoCo replay.

With ``replay = true`` in the spec (or ``slipplan atlas --replay``) the atlas does not take
verify's word for a cell's answer. After the jobs, each cell's verified gaits are replayed in
the criterion's order (:func:`~slipplan.atlas.table.ranked`): the best first, exactly as
``slipplan simulate JOBDIR --torque-limits urdf`` replays it (the job's own floor from its
``problem.toml``, NAO's effort limits, a control run at mu :data:`CONTROL_MU` for the noise
floor); a gait that slips, falls or runs out of time is passed over and the next one is
replayed, until one walks or none is left (:func:`~slipplan.atlas.runner.next_replays`). A
cell's answer (``best_job``) is then its best replay-confirmed gait; ``best_verified_job``
keeps verify's own pick.

Each replay runs on the engine's workers (:func:`replay_atlas_job`) and is bounded: at most
``replay_time_s`` of wall time (enforced where the worker runs its jobs on its main thread, as
the local engine's processes do; everywhere the trajectory may last at most 60 s, simulate's
limit). The driver writes the replay's ``sim.json`` and then ``replay.json`` (the verdict, the
largest stance-phase slide beyond the control run's, the noise floor, the wall time and a
fingerprint of the job's joints, plan, problem and the replay settings) into the job's folder,
so a rerun replays only what is new or changed; a replay that ran out of time or failed is not
kept and runs again on the next run.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import signal
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from slipplan.atlas.job import _PROCESS_LOCK, worker_id
from slipplan.batch.report import one_line

if TYPE_CHECKING:
    from slipplan.problem import Problem

#: Per job folder: the replay's verdict and fingerprint (written last), and its full report.
REPLAY_FILE = "replay.json"
SIM_FILE = "sim.json"
#: The job files a replay reads; their bytes make the replay's fingerprint.
REPLAY_INPUTS = ("joints.csv", "plan.json", "problem.toml")
#: Friction of the control run that measures the replay's noise floor (``slipplan simulate``'s).
CONTROL_MU = 2.0
#: What a replay is judged with; part of the fingerprint (a change replays every gait again).
REPLAY_SETTINGS = f"simulate torque_limits=urdf control_mu={CONTROL_MU:g} v1"
#: Verdicts of a replay that did not finish: it ran out of ``replay_time_s``, or it failed.
TIMEOUT, ERROR = "timeout", "error"
#: The replay's columns in both tables (lengths in m, times in s).
REPLAY_COLUMNS = ("replay_verdict", "replay_slide_m", "replay_noise_floor_m", "replay_s")


@dataclasses.dataclass(frozen=True)
class ReplayRow:
    """One job's replay.

    Attributes:
        verdict: ``"walks"``, ``"slips"``, ``"falls"`` (simulate's verdicts), :data:`TIMEOUT`
            or :data:`ERROR`.
        slide_m: Largest stance-phase slide beyond the control run's (m; NaN: none measured).
        noise_floor_m: The control run's largest slide (m; NaN: none measured).
        wall_s: Wall time of the replay and its control run (s).
        reason: Why a replay did not finish, or ``""``.
        deterministic: Whether the row may be kept (False for a timeout or a failure).
    """

    verdict: str
    slide_m: float = math.nan
    noise_floor_m: float = math.nan
    wall_s: float = 0.0
    reason: str = ""
    deterministic: bool = True

    @property
    def walks(self) -> bool:
        """The replay walks: the gait is confirmed."""
        return self.verdict == "walks"

    def record(self) -> dict[str, Any]:
        """The row's cells of the tables (:data:`REPLAY_COLUMNS`)."""
        values = (self.verdict, self.slide_m, self.noise_floor_m, self.wall_s)
        return dict(zip(REPLAY_COLUMNS, values, strict=True))

    def line(self) -> str:
        """One line for the progress output."""
        if self.verdict in (TIMEOUT, ERROR):
            return f"{self.verdict} after {self.wall_s:.1f} s: {self.reason}"
        return (
            f"{self.verdict}, slide {1e3 * self.slide_m:+.2f} mm beyond the control run's "
            f"(noise floor {1e3 * self.noise_floor_m:.2f} mm), {self.wall_s:.1f} s"
        )


def _number(value: Any) -> float:
    return math.nan if value is None else float(value)


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


@dataclasses.dataclass(frozen=True)
class ReplayResult:
    """What a worker sends back for one replay: the row and the files (``sim.json``)."""

    name: str
    row: ReplayRow
    files: Mapping[str, bytes]
    worker: str


def replay_fingerprint(files: Mapping[str, bytes]) -> str:
    """SHA-256 of the job's :data:`REPLAY_INPUTS` bytes and :data:`REPLAY_SETTINGS`."""
    digest = hashlib.sha256(REPLAY_SETTINGS.encode() + b"\0")
    for name in REPLAY_INPUTS:
        digest.update(name.encode() + b"\0" + files[name] + b"\0")
    return digest.hexdigest()


def read_inputs(folder: Path) -> dict[str, bytes] | None:
    """The job folder's :data:`REPLAY_INPUTS` bytes, or None when one is missing."""
    try:
        return {name: (folder / name).read_bytes() for name in REPLAY_INPUTS}
    except OSError:
        return None


def read_replay(folder: Path) -> ReplayRow | None:
    """The kept replay of a job folder, or None when there is none for its current files."""
    inputs = read_inputs(folder)
    if inputs is None:
        return None
    try:
        data = json.loads((folder / REPLAY_FILE).read_text(encoding="utf-8"))
        if data["fingerprint"] != replay_fingerprint(inputs):
            return None
        return ReplayRow(
            str(data["verdict"]),
            _number(data["slide_m"]),
            _number(data["noise_floor_m"]),
            float(data["wall_s"]),
        )
    except (OSError, ValueError, KeyError, TypeError):
        return None


def write_replay(folder: Path, result: ReplayResult, inputs: Mapping[str, bytes]) -> None:
    """Write a finished replay's files into the job folder, ``replay.json`` last (each file
    beside and renamed into place); a timeout or failure writes nothing."""
    if not result.row.deterministic:
        return
    row = result.row
    marker = {
        "fingerprint": replay_fingerprint(inputs),
        "settings": REPLAY_SETTINGS,
        "verdict": row.verdict,
        "slide_m": _finite(row.slide_m),
        "noise_floor_m": _finite(row.noise_floor_m),
        "wall_s": row.wall_s,
        "worker": result.worker,
    }
    texts = {**result.files, REPLAY_FILE: (json.dumps(marker, indent=2) + "\n").encode()}
    for name, data in texts.items():
        if "/" in name or name.startswith("."):
            continue  # a file name from a worker never leaves the job folder
        tmp = folder / f".{name}.tmp"
        tmp.write_bytes(data)
        os.replace(tmp, folder / name)


class _OutOfTime(BaseException):
    """The replay's wall-time limit passed (raised by the alarm inside the replay; a
    BaseException, so no ``except Exception`` inside the replay can take it for its own)."""


@contextlib.contextmanager
def _wall_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`_OutOfTime` inside the block after ``seconds`` of wall time, where this
    thread can take a signal (the main thread on Unix); elsewhere no limit."""
    usable = threading.current_thread() is threading.main_thread() and hasattr(signal, "SIGALRM")
    if not usable:
        yield
        return

    def alarm(signum: int, frame: object) -> None:
        raise _OutOfTime

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def default_replay(folder: Path, problem: Problem) -> Any:
    """``slipplan simulate FOLDER --torque-limits urdf`` on ``problem``'s floor: the
    :class:`~slipplan.verification.simulate.SimReport` of ``folder/joints.csv``."""
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.planner.result import Plan
    from slipplan.verification.simulate import simulate

    trajectory = JointTrajectory.from_csv(folder / "joints.csv")
    plan = Plan.from_json(folder / "plan.json")
    return simulate(trajectory, problem, plan=plan, torque_limits=True, control_mu=CONTROL_MU)


def replay_atlas_job(
    name: str,
    problem: Problem,
    inputs: Mapping[str, bytes],
    time_limit_s: float,
    replay_fn: Callable[[Path, Problem], Any] | None = None,
) -> ReplayResult:
    """Replay one job's joints in this process (a worker) within ``time_limit_s``.

    Args:
        name: The job's name.
        problem: The problem the job planned (its ``problem.toml``).
        inputs: The job's :data:`REPLAY_INPUTS` bytes (the worker needs no shared files).
        time_limit_s: Wall-time limit of the replay and its control run (s).
        replay_fn: ``replay_fn(folder, problem)`` returning a
            :class:`~slipplan.verification.simulate.SimReport`-like object (``verdict``,
            ``max_excess_slide_m``, ``noise_floor_m``, ``to_json(path)``); default
            :func:`default_replay`.

    A replay that runs out of time is :data:`TIMEOUT`; any exception is :data:`ERROR` with
    its message. Neither is kept, so a rerun replays again.
    """
    replay_fn = default_replay if replay_fn is None else replay_fn
    with _PROCESS_LOCK, tempfile.TemporaryDirectory(prefix="slipplan-replay-") as tmp:
        folder = Path(tmp) / name
        folder.mkdir()
        for file, data in inputs.items():
            (folder / file).write_bytes(data)
        start = time.perf_counter()
        try:
            with _wall_limit(time_limit_s):
                report = replay_fn(folder, problem)
        except _OutOfTime:
            why = f"over the replay's limit of {time_limit_s:g} s (replay_time_s)"
            row = ReplayRow(TIMEOUT, wall_s=time.perf_counter() - start, reason=why)
            return ReplayResult(name, dataclasses.replace(row, deterministic=False), {}, "")
        except Exception as exc:  # any failure of one replay must not stop the atlas
            row = ReplayRow(ERROR, wall_s=time.perf_counter() - start, reason=one_line(exc))
            return ReplayResult(name, dataclasses.replace(row, deterministic=False), {}, "")
        wall = time.perf_counter() - start
        report.to_json(folder / SIM_FILE)
        row = ReplayRow(
            str(report.verdict),
            float(report.max_excess_slide_m),
            float(report.noise_floor_m),
            wall,
        )
        return ReplayResult(name, row, {SIM_FILE: (folder / SIM_FILE).read_bytes()}, worker_id())
