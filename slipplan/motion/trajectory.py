"""NAO joint trajectories: :class:`JointTrajectory`, with CSV and NAOqi JSON round trips.

CSV layout (one header line, comma separated, one row per sample)::

    time_s,HeadYaw,HeadPitch,...,RAnkleRoll[,contact_left,contact_right][,tracking_error:<task>...]

``time_s`` in seconds, then one column per NAOqi joint name in radians (``LHand``/``RHand`` are
NAOqi's opening fraction in [0, 1]). The optional trailing columns keep the contact flags
(0/1) and the per-task tracking errors of the IK, so that a file reads back to the same
trajectory. A plain file with only time and joint columns reads as well (a first column named
``time`` is accepted). Numbers are written with 17 significant digits: the round trip is exact.

NAOqi JSON is the argument triple of ``ALMotion.angleInterpolation(names, angleLists,
timeLists, True)``: ``{"names": [...], "angleLists": [[...], ...], "timeLists": [[...], ...]}``
with one list of angles (rad) and of times (s) per joint. NAOqi wants strictly positive times
measured from the call, so the file's times are the trajectory's times shifted to start at
``lead_s`` (default: one sample period) - the time NAOqi takes to reach the first posture. A
``"slipplan"`` entry (ignored by NAOqi) keeps the original times, the contacts and the tracking
errors so that :meth:`JointTrajectory.from_naoqi_json` restores the trajectory exactly; a file
written by other tools (no such entry) is read with its own times, which must be common to
all joints.

Writers never overwrite an existing file unless ``force=True``
(:class:`~slipplan.errors.OutputExists`); readers raise
:class:`~slipplan.errors.DataFileError` naming the file and what is wrong.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan._io import write_new_text
from slipplan._validate import as_float_array
from slipplan.errors import DataFileError, ParameterError, SlipplanError
from slipplan.robots.nao.params import NAOQI_JOINT_NAMES

__all__ = ["JointTrajectory"]

CONTACT_COLUMNS = ("contact_left", "contact_right")
ERROR_PREFIX = "tracking_error:"


def _frozen(array: NDArray) -> NDArray:
    out = np.array(array, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Joint angles of NAO sampled in time.

    Attributes:
        times_s: Sample times (T,), strictly increasing, s.
        joint_names: NAOqi joint names (J,), unique.
        positions_rad: Joint angles (T, J), rad (hands: opening fraction in [0, 1]).
        contacts: Contact flags (T, 2) ``[left, right]``, or ``None`` when unknown (the
            verifier then infers them from the kinematics).
        tracking_errors: Per-task tracking error of the IK, task name -> (T,) array (m or rad,
            as the task's unit); empty when unknown.
    """

    times_s: NDArray
    joint_names: tuple[str, ...]
    positions_rad: NDArray
    contacts: NDArray | None = None
    tracking_errors: Mapping[str, NDArray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        times = as_float_array("times_s", self.times_s)
        if times.ndim != 1 or times.size == 0:
            raise ParameterError("times_s", f"<shape {times.shape}>", "a non-empty 1-D array (s)")
        steps = np.diff(times)
        if np.any(steps <= 0.0):
            k = int(np.argmax(steps <= 0.0))
            raise ParameterError(
                "times_s",
                f"t[{k}]={times[k]:g}, t[{k + 1}]={times[k + 1]:g}",
                "strictly increasing times (s)",
            )
        names = tuple(str(n) for n in self.joint_names)
        unknown = [n for n in names if n not in NAOQI_JOINT_NAMES]
        if unknown:
            raise ParameterError(
                "joint_names", unknown[0], f"NAOqi joint names ({', '.join(NAOQI_JOINT_NAMES)})"
            )
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise ParameterError("joint_names", dup, "each joint name once")
        positions = as_float_array("positions_rad", self.positions_rad)
        if positions.shape != (times.size, len(names)):
            raise ParameterError(
                "positions_rad",
                f"<shape {positions.shape}>",
                f"shape (T, J) = ({times.size}, {len(names)})",
            )
        contacts = None
        if self.contacts is not None:
            raw = np.asarray(self.contacts)
            if raw.shape != (times.size, 2):
                raise ParameterError(
                    "contacts", f"<shape {raw.shape}>", f"shape (T, 2) = ({times.size}, 2) or None"
                )
            if raw.dtype != bool and not np.all(np.isin(raw, (0, 1))):
                raise ParameterError("contacts", "<non-boolean values>", "booleans (or 0/1)")
            contacts = _frozen(raw.astype(bool))
        errors: dict[str, NDArray] = {}
        for task, values in dict(self.tracking_errors).items():
            arr = as_float_array(f"tracking_errors[{task!r}]", values)
            if arr.shape != times.shape:
                raise ParameterError(
                    f"tracking_errors[{task!r}]", f"<shape {arr.shape}>", f"shape ({times.size},)"
                )
            if not str(task) or "," in str(task):
                raise ParameterError("tracking_errors task", task, "a non-empty name without ','")
            errors[str(task)] = _frozen(arr)
        object.__setattr__(self, "times_s", _frozen(times))
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "positions_rad", _frozen(positions))
        object.__setattr__(self, "contacts", contacts)
        object.__setattr__(self, "tracking_errors", errors)

    # --- access ---------------------------------------------------------------------------

    @property
    def n_samples(self) -> int:
        """Number of samples T."""
        return int(self.times_s.size)

    @property
    def duration_s(self) -> float:
        """Last time minus first time (s)."""
        return float(self.times_s[-1] - self.times_s[0])

    def position(self, name: str) -> NDArray:
        """Angles of joint ``name`` over time (T,), rad."""
        if name not in self.joint_names:
            raise ParameterError("name", name, f"one of {', '.join(self.joint_names)}")
        return self.positions_rad[:, self.joint_names.index(name)]

    def same_as(self, other: JointTrajectory, *, atol: float = 0.0) -> bool:
        """True when both trajectories hold the same samples (within ``atol``)."""
        if self.joint_names != other.joint_names or self.n_samples != other.n_samples:
            return False
        if (self.contacts is None) != (other.contacts is None):
            return False
        if (
            self.contacts is not None
            and other.contacts is not None
            and not np.array_equal(self.contacts, other.contacts)
        ):
            return False
        if set(self.tracking_errors) != set(other.tracking_errors):
            return False
        pairs = [(self.times_s, other.times_s), (self.positions_rad, other.positions_rad)]
        pairs += [(v, other.tracking_errors[k]) for k, v in self.tracking_errors.items()]
        return all(np.allclose(a, b, rtol=0.0, atol=atol) for a, b in pairs)

    # --- CSV ------------------------------------------------------------------------------

    def to_csv(self, path: str | Path, *, force: bool = False) -> Path:
        """Write the CSV file described in the module docstring; returns the path."""
        header = ["time_s", *self.joint_names]
        columns = [self.times_s[:, None], self.positions_rad]
        if self.contacts is not None:
            header += list(CONTACT_COLUMNS)
            columns.append(self.contacts.astype(float))
        for task, values in self.tracking_errors.items():
            header.append(ERROR_PREFIX + task)
            columns.append(values[:, None])
        table = np.hstack(columns)
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(header)
        for row in table:
            writer.writerow([_num(v) for v in row])
        return write_new_text(path, buffer.getvalue(), force=force)

    @classmethod
    def from_csv(cls, path: str | Path) -> JointTrajectory:
        """Read a CSV file written by :meth:`to_csv` (or time + NAOqi joint columns)."""
        text = _read(path)
        rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r)]
        if len(rows) < 2:
            raise DataFileError(str(path), "expected a header line and at least one sample row")
        header = [c.strip() for c in rows[0]]
        if header[0] not in ("time_s", "time"):
            raise DataFileError(str(path), f"first column must be 'time_s' (got {header[0]!r})")
        joints, contact_cols, error_cols = [], [], []
        for k, name in enumerate(header[1:], start=1):
            if name in NAOQI_JOINT_NAMES:
                joints.append(k)
            elif name in CONTACT_COLUMNS:
                contact_cols.append(k)
            elif name.startswith(ERROR_PREFIX) and len(name) > len(ERROR_PREFIX):
                error_cols.append(k)
            else:
                raise DataFileError(
                    str(path), f"column {k + 1} {name!r} is neither a NAOqi joint name nor "
                    f"{' / '.join(CONTACT_COLUMNS)} nor '{ERROR_PREFIX}<task>'"
                )  # fmt: skip
        if contact_cols and [header[k] for k in contact_cols] != list(CONTACT_COLUMNS):
            raise DataFileError(str(path), "contact columns must be contact_left,contact_right")
        values = np.empty((len(rows) - 1, len(header)))
        for i, row in enumerate(rows[1:], start=2):
            if len(row) != len(header):
                raise DataFileError(
                    str(path), f"line {i}: {len(row)} fields, the header has {len(header)}"
                )
            for k, cell in enumerate(row):
                try:
                    values[i - 2, k] = float(cell)
                except ValueError:
                    raise DataFileError(
                        str(path), f"line {i}, column {header[k]!r}: {cell!r} is not a number"
                    ) from None
        contacts = values[:, contact_cols] if contact_cols else None
        errors = {header[k][len(ERROR_PREFIX) :]: values[:, k] for k in error_cols}
        return _build(
            path,
            times_s=values[:, 0],
            joint_names=tuple(header[k] for k in joints),
            positions_rad=values[:, joints],
            contacts=contacts,
            tracking_errors=errors,
        )

    # --- NAOqi JSON -----------------------------------------------------------------------

    def to_naoqi_json(
        self, path: str | Path, *, force: bool = False, lead_s: float | None = None
    ) -> Path:
        """Write ``ALMotion.angleInterpolation`` arguments as JSON; returns the path.

        Args:
            path: Output file.
            force: Overwrite an existing file.
            lead_s: Time (s) NAOqi gets to reach the first sample; default one sample period
                (1 s for a single sample). Must be > 0.
        """
        if lead_s is None:
            lead_s = float(self.times_s[1] - self.times_s[0]) if self.n_samples > 1 else 1.0
        if not (math.isfinite(lead_s) and lead_s > 0.0):
            raise ParameterError("lead_s", lead_s, "a finite time > 0 s")
        naoqi_times = (self.times_s - self.times_s[0] + lead_s).tolist()
        payload = {
            "names": list(self.joint_names),
            "angleLists": [self.positions_rad[:, j].tolist() for j in range(len(self.joint_names))],
            "timeLists": [naoqi_times for _ in self.joint_names],
            "isAbsolute": True,
            "slipplan": {
                "times_s": self.times_s.tolist(),
                "lead_s": lead_s,
                "contacts": None if self.contacts is None else self.contacts.tolist(),
                "tracking_errors": {k: v.tolist() for k, v in self.tracking_errors.items()},
            },
        }
        return write_new_text(path, json.dumps(payload, indent=1) + "\n", force=force)

    @classmethod
    def from_naoqi_json(cls, path: str | Path) -> JointTrajectory:
        """Read ``angleInterpolation`` JSON (from :meth:`to_naoqi_json` or another tool)."""
        try:
            payload = json.loads(_read(path))
        except json.JSONDecodeError as exc:
            raise DataFileError(
                str(path), f"not valid JSON ({exc.msg}, line {exc.lineno})"
            ) from None
        if not isinstance(payload, dict):
            raise DataFileError(str(path), "expected a JSON object with names/angleLists/timeLists")
        missing = [k for k in ("names", "angleLists", "timeLists") if k not in payload]
        if missing:
            raise DataFileError(str(path), f"missing key(s): {', '.join(missing)}")
        names, angles, times = payload["names"], payload["angleLists"], payload["timeLists"]
        if isinstance(names, str):  # NAOqi's single-joint form: flat lists
            names, angles, times = [names], [angles], [times]
        if not (isinstance(names, list) and isinstance(angles, list) and isinstance(times, list)):
            raise DataFileError(str(path), "names, angleLists and timeLists must be lists")
        if not (len(names) == len(angles) == len(times)) or not names:
            raise DataFileError(
                str(path),
                f"names ({len(names)}), angleLists ({len(angles)}) and timeLists ({len(times)}) "
                "must have the same, non-zero length",
            )
        try:
            time_arrays = [np.asarray(t, dtype=float) for t in times]
            angle_arrays = [np.asarray(a, dtype=float) for a in angles]
        except (TypeError, ValueError):
            raise DataFileError(str(path), "angleLists/timeLists must hold numbers") from None
        base = time_arrays[0]
        for name, t, a in zip(names, time_arrays, angle_arrays, strict=True):
            if t.ndim != 1 or a.shape != t.shape:
                raise DataFileError(
                    str(path), f"joint {name!r}: angle and time lists must be flat and equally long"
                )
            if t.shape != base.shape or not np.array_equal(t, base):
                raise DataFileError(
                    str(path), f"joint {name!r} has its own time list; slipplan needs one time "
                    "base shared by all joints"
                )  # fmt: skip
        extra = payload.get("slipplan") or {}
        if not isinstance(extra, dict):
            raise DataFileError(str(path), "'slipplan' entry must be an object")
        times_s = base
        if "times_s" in extra:
            try:
                times_s = np.asarray(extra["times_s"], dtype=float)
                lead_s = float(extra.get("lead_s", 0.0))
            except (TypeError, ValueError):
                raise DataFileError(str(path), "slipplan.times_s must hold numbers") from None
            if times_s.shape != base.shape or not np.allclose(
                times_s - times_s[0] + lead_s, base, rtol=0.0, atol=1e-9
            ):
                raise DataFileError(str(path), "slipplan.times_s disagrees with timeLists")
        errors = extra.get("tracking_errors") or {}
        if not isinstance(errors, dict):
            raise DataFileError(str(path), "slipplan.tracking_errors must be an object")
        return _build(
            path,
            times_s=times_s,
            joint_names=tuple(str(n) for n in names),
            positions_rad=np.stack(angle_arrays, axis=1) if base.size else np.empty((0, 0)),
            contacts=extra.get("contacts"),
            tracking_errors=errors,
        )


def _num(value: float) -> str:
    return repr(float(value))


def _read(path: str | Path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataFileError(str(path), "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(str(path), f"cannot read ({exc})") from None


def _build(path: str | Path, **fields: Any) -> JointTrajectory:
    """Construct from file contents, turning validation errors into DataFileError."""
    try:
        return JointTrajectory(**fields)
    except (ParameterError, SlipplanError) as exc:
        raise DataFileError(str(path), str(exc)) from None
    except (TypeError, ValueError) as exc:
        raise DataFileError(str(path), f"malformed content ({exc})") from None
