"""The one exception family of slipplan.

Every error a user can cause or meet derives from :class:`SlipplanError`, carries the data
that explains it as attributes, and has a one-line message that says what to change. The CLI
prints that line and exits non-zero; Python callers can catch the family or one member.
"""

from __future__ import annotations

from typing import Any


class SlipplanError(Exception):
    """Base class of every error raised by slipplan."""


class ParameterError(SlipplanError, ValueError):
    """A parameter is outside its valid range, not finite, or of the wrong shape.

    Attributes:
        name: Name of the parameter, as the caller spelled it.
        value: The offending value (or a short description of it for arrays).
        valid: Human-readable description of the valid range or shape.
    """

    def __init__(self, name: str, value: Any, valid: str, hint: str | None = None) -> None:
        self.name = name
        self.value = value
        self.valid = valid
        self.hint = hint
        message = f"{name}={_short(value)} is invalid: expected {valid}"
        if hint:
            message += f" ({hint})"
        super().__init__(message)


class ProblemFileError(SlipplanError, ValueError):
    """A problem file (TOML) cannot be read or holds a bad key or value.

    Attributes:
        path: The file.
        key: Dotted key inside the file (``""`` when the whole file is at fault).
        detail: What is wrong and what is valid.
    """

    def __init__(self, path: str, key: str, detail: str) -> None:
        self.path = str(path)
        self.key = key
        self.detail = detail
        where = f"{self.path}: {key}" if key else self.path
        super().__init__(f"{where}: {detail}")


class DataFileError(SlipplanError, ValueError):
    """A data file (height map, trajectory CSV/JSON, plan JSON) is unreadable or malformed."""

    def __init__(self, path: str, detail: str) -> None:
        self.path = str(path)
        self.detail = detail
        super().__init__(f"{self.path}: {detail}")


class NoSafeStep(SlipplanError):
    """No posture with both feet sticking exists for the requested surface.

    Attributes:
        mu: Friction coefficient of the surface.
        slope_rad: Slope of the surface (rad).
        reason: Why no safe step exists.
    """

    def __init__(self, mu: float, slope_rad: float, reason: str) -> None:
        self.mu = mu
        self.slope_rad = slope_rad
        self.reason = reason
        super().__init__(f"no safe step: {reason}")


class PlanInfeasible(SlipplanError):
    """The planning problem has no solution that satisfies its hard constraints.

    Attributes:
        status: Solver return status (or ``"precheck"`` when detected before solving).
        block: Name of the constraint block that is violated (e.g. ``"friction_cone"``).
        detail: Human-readable explanation.
        blocks: The blocks an elastic re-solve had to relax to find a plan, largest slack
            first (``block`` is the first; empty when not diagnosed, see
            :mod:`slipplan.planner.diagnose`).
        slack: Per block of ``blocks``, how far its rows had to be relaxed (the largest row
            slack, in the block's dimensionless row units).
    """

    def __init__(
        self,
        status: str,
        block: str,
        detail: str,
        *,
        blocks: tuple[str, ...] = (),
        slack: dict[str, float] | None = None,
    ) -> None:
        self.status = status
        self.block = block
        self.detail = detail
        self.blocks = tuple(blocks)
        self.slack = dict(slack or {})
        super().__init__(f"infeasible ({status}): constraint block '{block}': {detail}")


class SolverFailed(SlipplanError):
    """The NLP solver stopped without a solution (iteration limit, numerical failure...).

    Attributes:
        status: Solver return status.
        block: Constraint block with the largest violation at the last iterate.
        detail: Human-readable explanation.
    """

    def __init__(self, status: str, block: str, detail: str) -> None:
        self.status = status
        self.block = block
        self.detail = detail
        super().__init__(f"solver failed ({status}): worst block '{block}': {detail}")


class IKFailed(SlipplanError):
    """Inverse kinematics could not track a target within tolerance.

    Attributes:
        sample: Index of the sample that failed.
        time_s: Time of that sample (s).
        task: Name of the task that was not tracked (e.g. ``"left_sole"``, ``"com"``).
        error: Tracking error: m for the COM and sole positions, rad for orientations, the hip
            coupling and joint limits (the message prints mm or mrad).
        tolerance: The tolerance it exceeded (same unit; 0 when the QP had no solution).
    """

    def __init__(
        self, sample: int, time_s: float, task: str, error: float, tolerance: float
    ) -> None:
        self.sample = sample
        self.time_s = time_s
        self.task = task
        self.error = error
        self.tolerance = tolerance
        angular = any(word in task for word in ("orientation", "coupling", "joint_limits"))
        unit, scale = ("mrad" if angular else "mm"), 1e3  # errors are in rad or m
        bound = (
            f"exceeds tolerance {tolerance * scale:.3g} {unit}"
            if tolerance > 0.0
            else "(no solution within the hard limits)"
        )
        super().__init__(
            f"IK failed at sample {sample} (t={time_s:.3f} s): task '{task}' error "
            f"{error * scale:.3g} {unit} {bound}"
        )


class OutputExists(SlipplanError):
    """An output file or folder exists and would be overwritten without ``force`` (or holds a
    user's files that even ``force`` does not replace: then ``detail`` says so)."""

    def __init__(self, path: str, detail: str | None = None) -> None:
        self.path = str(path)
        self.detail = detail or "exists: refusing to overwrite it (use --force)"
        super().__init__(f"{self.path} {self.detail}")


class OutputError(SlipplanError):
    """An output cannot be written: permissions, a read-only file system, a missing folder, a
    file where a folder is expected, a full disk, or an image format that is not supported.

    Attributes:
        path: The file or folder.
        detail: What went wrong (the operating system's reason) and what to change.
    """

    def __init__(self, path: str, detail: str) -> None:
        self.path = str(path)
        self.detail = detail
        super().__init__(f"{self.path}: {detail}")


class OutputLocked(SlipplanError):
    """Another live process (a batch) is writing to the output folder.

    Attributes:
        path: The folder.
        pid: Process id of the batch holding its lock.
    """

    def __init__(self, path: str, pid: int) -> None:
        self.path = str(path)
        self.pid = int(pid)
        super().__init__(
            f"{self.path} is being written by another batch (process {self.pid}): wait for it "
            f"to finish or stop it (its lock file is {self.path}/.batch.lock)"
        )


def _short(value: Any) -> str:
    """Short representation of a value for an error message."""
    text = repr(value)
    if len(text) > 80:
        shape = getattr(value, "shape", None)
        text = f"<array shape {shape}>" if shape is not None else text[:77] + "..."
    return text


class MissingExtra(SlipplanError, ImportError):
    """An optional dependency (an extra of the package) is not installed.

    Attributes:
        module: The module that could not be imported.
        install: The command that installs it.
    """

    def __init__(self, module: str, install: str) -> None:
        self.module = module
        self.install = install
        super().__init__(f"{module} is not installed: {install}")


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: raised in the main thread by the CLI's handler so that a command stops
    the way Ctrl-C stops it (temporary outputs removed, a batch's workers stopped and its
    summary written). Not a :class:`SlipplanError`: it is a request to stop, not an error.

    Attributes:
        signum: The signal number (``signal.SIGTERM``).
    """

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(f"terminated by signal {self.signum}")
