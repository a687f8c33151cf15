"""The verdict of a replay against its high-friction control, and its outputs.

Verdict (first that applies): **falls** (trunk tilt above 30 degrees or the COM below 70 % of
its settled height, :mod:`~slipplan.verification.simulate.replay`); **slips** (some stance
phase slides more than :data:`SLIP_MARGIN_M` beyond the same phase of the control run, the
same joints on a floor of ``control_mu``: what the servos, the soft contacts and the
integrator move a sole that cannot slip is the noise floor, and only the excess is slip; a
control phase that moves more than :data:`NOISE_FLOOR_CAP_M` is no noise floor any more - the
walk rocks, tips or diverges there - so the allowance stops at that cap);
**over torque limits** (the servos were not clamped and some joint needed more than its URDF
effort limit); else **walks**.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from slipplan._io import write_new_text
from slipplan.verification.simulate.metrics import LOADED_FRACTION, Metrics
from slipplan.verification.simulate.model import ContactSettings
from slipplan.verification.simulate.replay import FALL_COM_DROP_FRACTION, FALL_TILT_RAD

__all__ = ["NOISE_FLOOR_CAP_M", "SLIP_MARGIN_M", "VERDICTS", "SimReport"]

#: A stance phase slips when it slides this much more than in the control run (m).
SLIP_MARGIN_M = 1e-3
#: The most a control run's slide in one phase excuses as noise (m).
NOISE_FLOOR_CAP_M = 2e-3
#: The verdicts, from worst to best.
VERDICTS = ("falls", "slips", "over torque limits", "walks")


def _clean(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.floating | np.integer):
        return _clean(value.item())
    return value


@dataclass(frozen=True, eq=False)
class SimReport:
    """A replay's figures, its control run's and the verdict.

    Attributes:
        metrics: Figures of the replay on the problem's floor.
        control: Figures of the same replay at ``control_mu`` (None when not run).
        control_mu: Friction of the control run's floor.
        surface: Description of the floor.
        torque_limits: Whether the servos were clamped to the URDF effort limits.
        settings: Time step, servo gains and contact softness.
        duration_s: Trajectory duration (s).
        wall_time_s: Wall time of both replays (s).
        missing_joints: Joints the trajectory does not name (held at 0 rad).
        series: Time series at 100 Hz for the figure: ``times_s`` (S,), ``ratio`` (S, 2)
            ``|F_t|/F_n`` per foot (NaN unloaded), ``mu`` (S, 2), ``control_ratio`` (S, 2) or None.
    """

    metrics: Metrics
    control: Metrics | None
    control_mu: float | None
    surface: str
    torque_limits: bool
    settings: ContactSettings
    duration_s: float
    wall_time_s: float
    missing_joints: tuple[str, ...] = ()
    series: dict[str, Any] | None = None

    @property
    def excess_slides_m(self) -> list[float]:
        """Per stance phase, its slide less the control run's slide of that phase (m; that
        allowance at most :data:`NOISE_FLOOR_CAP_M`)."""
        out = []
        control = self.control.phases if self.control is not None else ()
        for k, phase in enumerate(self.metrics.phases):
            base = control[k].slide_m if k < len(control) else 0.0
            base = min(base, NOISE_FLOOR_CAP_M) if math.isfinite(base) else 0.0
            slide = phase.slide_m if math.isfinite(phase.slide_m) else 0.0
            out.append(slide - base)
        return out

    @property
    def max_excess_slide_m(self) -> float:
        """Largest slide beyond the noise floor over all stance phases (m)."""
        return max(self.excess_slides_m, default=0.0)

    @property
    def noise_floor_m(self) -> float:
        """Largest slide of the control run (m; NaN without one)."""
        return self.control.max_slide_m if self.control is not None else math.nan

    @property
    def slipped(self) -> bool:
        """Some stance phase slid more than :data:`SLIP_MARGIN_M` beyond the control run."""
        return self.max_excess_slide_m > SLIP_MARGIN_M

    @property
    def control_fell_at_s(self) -> float | None:
        """When the control run fell (its noise floor stops there), or None."""
        return None if self.control is None else self.control.fell_at_s

    @property
    def fell(self) -> bool:
        """The robot fell."""
        return self.metrics.fell_at_s is not None

    @property
    def over_torque(self) -> bool:
        """Unclamped servos needed more than a URDF effort limit somewhere."""
        return not self.torque_limits and self.metrics.torque_over_s > 0.0

    @property
    def verdict(self) -> str:
        """``"falls"``, ``"slips"``, ``"over torque limits"`` or ``"walks"``."""
        if self.fell:
            return "falls"
        if self.slipped:
            return "slips"
        if self.over_torque:
            return "over torque limits"
        return "walks"

    @property
    def walks(self) -> bool:
        """The verdict is ``"walks"``."""
        return self.verdict == "walks"

    def summary(self) -> str:
        """One line: verdict, slide against the noise floor, force ratios, torque."""
        m = self.metrics
        worst_joint = max(m.torque_ratio, key=m.torque_ratio.__getitem__)
        floor = (
            f"noise floor {self.noise_floor_m * 1e3:.2f} mm at mu {self.control_mu:g}"
            if self.control is not None
            else "no control run"
        )
        if self.control_fell_at_s is not None:
            floor += f", the control run fell at t={self.control_fell_at_s:.2f} s"
        fall = f" at t={m.fell_at_s:.2f} s" if m.fell_at_s is not None else ""
        single = np.nanmax(m.ratio_single) if np.any(np.isfinite(m.ratio_single)) else math.nan
        return (
            f"simulation: {self.verdict}{fall} ({self.surface}); max slide "
            f"{m.max_slide_m * 1e3:.2f} mm ({floor}; slip above +{SLIP_MARGIN_M * 1e3:g} mm); "
            f"single-support |Ft|/Fn {single:.3f}; peak torque {worst_joint} "
            f"{m.torque_ratio[worst_joint]:.2f}x its limit"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready figures (SI units; NaN written as null)."""

        def metrics(m: Metrics | None) -> Any:
            if m is None:
                return None
            d = asdict(m)
            d["max_slide_m"] = m.max_slide_m
            d["max_tilt_rad"] = m.max_tilt_rad
            return d

        return _clean(
            {
                "verdict": self.verdict,
                "slipped": self.slipped,
                "fell": self.fell,
                "over_torque": self.over_torque,
                "thresholds": {
                    "slip_margin_m": SLIP_MARGIN_M,
                    "noise_floor_cap_m": NOISE_FLOOR_CAP_M,
                    "fall_tilt_rad": FALL_TILT_RAD,
                    "fall_com_drop_fraction": FALL_COM_DROP_FRACTION,
                    "loaded_fraction_of_weight": LOADED_FRACTION,
                },
                "noise_floor_m": self.noise_floor_m,
                "control_fell_at_s": self.control_fell_at_s,
                "max_excess_slide_m": self.max_excess_slide_m,
                "excess_slides_m": self.excess_slides_m,
                "surface": self.surface,
                "control_mu": self.control_mu,
                "torque_limits": self.torque_limits,
                "settings": asdict(self.settings),
                "duration_s": self.duration_s,
                "wall_time_s": self.wall_time_s,
                "missing_joints": list(self.missing_joints),
                "metrics": metrics(self.metrics),
                "control": metrics(self.control),
                "series": {k: np.asarray(v).tolist() for k, v in (self.series or {}).items()},
            }
        )

    def to_json(self, path: str | Path, *, force: bool = False) -> Path:
        """Write :meth:`to_dict` as JSON (refuses an existing file unless ``force``)."""
        return write_new_text(path, json.dumps(self.to_dict(), indent=1) + "\n", force=force)
