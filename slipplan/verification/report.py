"""The verification report: per sample and foot, the labels, forces, centres of pressure,
utilisations and margins of :func:`slipplan.verification.verify.verify`, with its verdict,
worst contact, summary and JSON form (figures: :mod:`slipplan.plots.verify`)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan._io import write_new_text
from slipplan.geometry import SIDES
from slipplan.model.contact import ContactState
from slipplan.verification.inputs import MAX_UNBALANCED_SHARE
from slipplan.verification.sole import FootLabel

__all__ = ["VerificationReport", "WorstContact"]


@dataclass(frozen=True)
class WorstContact:
    """Where the smallest angle margin occurs.

    Attributes:
        sample: Sample index.
        time_s: Its time (s).
        foot: ``"left"`` or ``"right"``.
        margin_rad: ``arctan(mu) - angle(leg, normal)`` there (rad; negative slips).
        utilisation: ``|f_t| / (mu f_n)`` there.
        state: Label there (:class:`~slipplan.verification.sole.FootLabel`).
        cop_margin_m: CoP distance to the nearest sole edge there (m).
    """

    sample: int
    time_s: float
    foot: str
    margin_rad: float
    utilisation: float
    state: FootLabel
    cop_margin_m: float = math.nan


@dataclass(frozen=True, eq=False)
class VerificationReport:
    """Per-contact, per-sample verification figures (index 0 = left foot, 1 = right foot).

    Attributes:
        times_s: Sample times (T,), s.
        contacts: Feet in contact (T, 2), given or inferred.
        contacts_inferred: Whether the contacts were inferred from the kinematics.
        state: :class:`~slipplan.verification.sole.FootLabel` per foot (T, 2), int8: the
            :class:`~slipplan.model.contact.ContactState` values, and TIP (wrench model only).
        utilisation: ``|f_t| / (mu f_n)`` of each foot's reaction (T, 2); NaN out of
            contact; below 1 sticks.
        angle_margin_rad: ``arctan(mu) - angle(force, normal)`` (T, 2), rad (leg-axis: the
            force is along the leg); NaN out of contact.
        force_n: Ground reaction on the robot at each foot (T, 2, 3), N (zero out of contact).
        mu: Friction coefficient under each foot (T, 2).
        normal: Terrain normal under each foot (T, 2, 3).
        gap_m: Sole height above the terrain along its normal (T, 2), m.
        sole_position_m: Sole origins (T, 2, 3), m.
        sole_velocity_mps: Sole origin velocities (T, 2, 3), m/s.
        com_m: Whole-body COM (T, 3), m.
        com_acc_mps2: COM acceleration (T, 3), m/s^2.
        leg_length_m: Sole -> COM distance (T, 2), m; NaN out of contact.
        residual_n: Force-balance residual of the leg-axis model (T,), N (0 in flight).
        unbalanced: Residual above :data:`UNBALANCED_FRACTION` of the load (T,).
        mass_kg: Robot mass used (kg).
        missing_joints: Model joints absent from the trajectory (held at 0 rad).
        surface: Description of the surface.
        model: ``"wrench"`` or ``"leg_axis"``.
        cop_m: Centre of pressure of each foot (T, 2, 3), m (leg-axis: the sole point).
        cop_margin_m: CoP distance to the nearest sole edge (T, 2), m, negative outside;
            NaN out of contact.
        yaw_moment_nm: Wrench: yaw moment of each sole about its normal at the CoP (T, 2).
        yaw_utilisation: Wrench: that moment over the sole's torsional capacity (T, 2).
        moment_nm: Wrench: total ground moment about the COM, ``dL_G/dt`` (T, 3), N m.
        moment_residual_nm: Wrench: moment the distribution leaves unbalanced (T,), N m.
        exact: Wrench: the distribution is the program's optimum (T,) (see
            :mod:`slipplan.verification.wrench`).
        slide_m: Wrench model with ``double_support="slide"``: how far each trailing sole
            has slid since its double support began (T, 2), m, NaN elsewhere
            (:mod:`slipplan.verification.slide`).
        effort_tilt_n: Wrench model with the effort limits (the default): the change of each stance
            sole's tangential force its ankle's effort deficit makes (T, 2), N, NaN out of
            contact (:mod:`slipplan.verification.effort`).
    """

    times_s: NDArray
    contacts: NDArray
    contacts_inferred: bool
    state: NDArray
    utilisation: NDArray
    angle_margin_rad: NDArray
    force_n: NDArray
    mu: NDArray
    normal: NDArray
    gap_m: NDArray
    sole_position_m: NDArray
    sole_velocity_mps: NDArray
    com_m: NDArray
    com_acc_mps2: NDArray
    leg_length_m: NDArray
    residual_n: NDArray
    unbalanced: NDArray
    mass_kg: float
    missing_joints: tuple[str, ...]
    surface: str
    model: str = "leg_axis"
    cop_m: NDArray | None = None
    cop_margin_m: NDArray | None = None
    yaw_moment_nm: NDArray | None = None
    yaw_utilisation: NDArray | None = None
    moment_nm: NDArray | None = None
    moment_residual_nm: NDArray | None = None
    exact: NDArray | None = None
    slide_m: NDArray | None = None
    effort_tilt_n: NDArray | None = None

    @property
    def slip(self) -> NDArray:
        """Samples and feet that slip (T, 2) bool."""
        return self.state == ContactState.SLIP

    @property
    def tip(self) -> NDArray:
        """Samples and feet that tip (T, 2) bool (wrench model)."""
        return self.state == FootLabel.TIP

    @property
    def verified(self) -> bool:
        """No foot slips or tips at any sample, and the contact model balances the trajectory
        (:attr:`matches`): a verdict on a trajectory it cannot balance would not be true."""
        return self.matches and not bool(np.any(self.slip) or np.any(self.tip))

    @property
    def unbalanced_share(self) -> float:
        """Share of the samples with a foot on the ground that the contact model cannot
        balance and does not explain as a tipping foot (0 when no sample has a contact): a
        sample whose CoP leaves a sole is judged (tip), one the model cannot balance at all
        is not."""
        loaded = np.any(self.contacts, axis=1)
        count = int(np.sum(loaded))
        unexplained = self.unbalanced & ~np.any(self.tip, axis=1) & loaded
        return float(np.sum(unexplained)) / count if count else 0.0

    @property
    def matches(self) -> bool:
        """At most :data:`~slipplan.verification.inputs.MAX_UNBALANCED_SHARE` of the loaded
        samples are unbalanced; beyond it the trajectory does not match the surface or the
        model and no verdict is given."""
        return self.unbalanced_share <= MAX_UNBALANCED_SHARE

    @property
    def mismatch(self) -> str:
        """Why no verdict is given (``""`` when :attr:`matches`)."""
        if self.matches:
            return ""
        loaded = int(np.sum(np.any(self.contacts, axis=1)))
        return (
            f"the trajectory does not match the surface or the {self.model} model: "
            f"{round(self.unbalanced_share * loaded)} of {loaded} samples with a foot on the "
            "ground "
            f"({100 * self.unbalanced_share:.0f} %, more than "
            f"{100 * MAX_UNBALANCED_SHARE:g} %) cannot be balanced (largest residual "
            f"{float(np.max(self.residual_n)):.3g} N); check the surface (a slope checked "
            "with --mu?), the time unit and the joints"
        )

    @property
    def verdict(self) -> str:
        """``"verified"``, ``"slip found"``, (no slip) ``"tip found"`` or, when the contact
        model cannot balance the trajectory, ``"does not match the surface or the model"``."""
        if not self.matches:
            return "does not match the surface or the model"
        if self.verified:
            return "verified"
        return "slip found" if np.any(self.slip) else "tip found"

    @property
    def stance_samples(self) -> NDArray:
        """Samples where each foot is loaded on the ground (STICK or SLIP), (2,) counts."""
        return np.sum(self.state != ContactState.SEPARATION, axis=0)

    @property
    def slip_share(self) -> NDArray:
        """Share of each foot's stance samples that slip (2,); NaN without stance."""
        stance = self.stance_samples
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(stance > 0, np.sum(self.slip, axis=0) / np.maximum(stance, 1), np.nan)

    @property
    def max_utilisation(self) -> float:
        """Largest utilisation of a loaded foot (NaN when no foot is ever loaded)."""
        loaded = self.state != ContactState.SEPARATION
        return float(np.max(self.utilisation[loaded])) if np.any(loaded) else math.nan

    @property
    def worst(self) -> WorstContact | None:
        """The smallest angle margin of a loaded foot and where it occurs (None if none)."""
        loaded = self.state != ContactState.SEPARATION
        if not np.any(loaded):
            return None
        margins = np.where(loaded, self.angle_margin_rad, np.inf)
        k, i = np.unravel_index(int(np.argmin(margins)), margins.shape)
        return WorstContact(
            sample=int(k),
            time_s=float(self.times_s[k]),
            foot=SIDES[i],
            margin_rad=float(self.angle_margin_rad[k, i]),
            utilisation=float(self.utilisation[k, i]),
            state=FootLabel(int(self.state[k, i])),
            cop_margin_m=math.nan if self.cop_margin_m is None else float(self.cop_margin_m[k, i]),
        )

    def summary(self) -> str:
        """A few lines of text: verdict, worst margin and where, slip shares."""
        lines = [
            f"verdict: {self.verdict} ({self.times_s.size} samples, "
            f"{self.times_s[-1] - self.times_s[0]:.3f} s, surface {self.surface})"
        ]
        worst = self.worst
        if worst is None:
            lines.append("no foot is loaded on the ground at any sample")
        else:
            lines.append(
                f"worst angle margin {math.degrees(worst.margin_rad):+.2f} deg "
                f"(utilisation {worst.utilisation:.3f}) at sample {worst.sample}, "
                f"t={worst.time_s:.3f} s, {worst.foot} foot ({worst.state.name.lower()})"
            )
        for i, foot in enumerate(SIDES):
            share = self.slip_share[i]
            text = "no stance" if math.isnan(share) else f"{100 * share:.1f}% slip"
            if np.any(self.tip[:, i]):
                text += f", {int(np.sum(self.tip[:, i]))} samples tip"
            lines.append(f"{foot} foot: {int(self.stance_samples[i])} stance samples, {text}")
        loaded = self.state != ContactState.SEPARATION
        if self.cop_margin_m is not None and np.any(loaded):
            smallest = 1e3 * float(np.min(self.cop_margin_m[loaded]))
            lines.append(f"smallest CoP margin to the sole edge {smallest:+.1f} mm")
        if np.any(self.unbalanced):
            moment = self.moment_residual_nm
            lines.append(
                f"{int(np.sum(self.unbalanced))} samples the {self.model} model cannot balance "
                f"(max residual {float(np.max(self.residual_n)):.3g} N"
                + ("" if moment is None else f", {float(np.max(moment)):.3g} N m")
                + ")"
            )
        for name, mask in (("slip", self.slip), ("tip", self.tip)):
            runs = _runs(np.any(mask, axis=1))
            if runs:
                longest = max(runs, key=lambda r: r[1] - r[0])
                span = (longest[1] - longest[0]) * float(np.median(np.diff(self.times_s)))
                lines.append(
                    f"{name}: {len(runs)} events, the longest {longest[1] - longest[0]} samples "
                    f"({1e3 * span:.0f} ms) from t={self.times_s[longest[0]]:.3f} s"
                )
        if self.contacts_inferred:
            lines.append("contacts inferred from sole gap and speed")
        if self.missing_joints:
            lines.append(f"joints held at 0 rad: {', '.join(self.missing_joints)}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (NaN and infinity become ``null``)."""
        worst = self.worst
        return {
            "verdict": self.verdict,
            "verified": self.verified,
            "model": self.model,
            "surface": self.surface,
            "mass_kg": self.mass_kg,
            "contacts_inferred": self.contacts_inferred,
            "missing_joints": list(self.missing_joints),
            "max_utilisation": _clean(self.max_utilisation),
            "slip_share": {
                f: _clean(float(s)) for f, s in zip(SIDES, self.slip_share, strict=True)
            },
            "worst": None
            if worst is None
            else {
                "sample": worst.sample,
                "time_s": worst.time_s,
                "foot": worst.foot,
                "margin_rad": worst.margin_rad,
                "utilisation": _clean(worst.utilisation),
                "state": worst.state.name.lower(),
                "cop_margin_m": _clean(worst.cop_margin_m),
            },
            "samples": {
                "times_s": _clean(self.times_s),
                "contacts": self.contacts.tolist(),
                "state": [[FootLabel(int(s)).name.lower() for s in row] for row in self.state],
                "utilisation": _clean(self.utilisation),
                "angle_margin_rad": _clean(self.angle_margin_rad),
                "force_n": _clean(self.force_n),
                "mu": _clean(self.mu),
                "gap_m": _clean(self.gap_m),
                "sole_position_m": _clean(self.sole_position_m),
                "sole_velocity_mps": _clean(self.sole_velocity_mps),
                "com_m": _clean(self.com_m),
                "com_acc_mps2": _clean(self.com_acc_mps2),
                "residual_n": _clean(self.residual_n),
                **{k: _clean(getattr(self, k)) for k in _OPTIONAL if getattr(self, k) is not None},
            },
        }

    def stricter(self, utilisation: NDArray, **fields: Any) -> VerificationReport:
        """This report with each foot-sample's utilisation raised to ``utilisation`` (same
        shape; NaN: no opinion) where that is larger, its angle margin following, and a
        sticking sample whose raised utilisation reaches 1 labelled a slip; ``fields``
        replace other attributes too (a stricter check's own figures)."""
        worse = np.isfinite(utilisation) & ~(utilisation <= self.utilisation)
        slips = worse & (utilisation >= 1.0) & (self.state == FootLabel.STICK)
        angle = np.arctan(self.mu) - np.arctan(utilisation * self.mu)
        return replace(
            self,
            utilisation=np.where(worse, utilisation, self.utilisation),
            angle_margin_rad=np.where(worse, angle, self.angle_margin_rad),
            state=np.where(slips, np.int8(FootLabel.SLIP), self.state).astype(np.int8),
            **fields,
        )

    def to_json(self, path: str | Path, *, force: bool = False) -> Path:
        """Write :meth:`to_dict` as JSON; never overwrites without ``force``."""
        text = json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n"
        return write_new_text(path, text, force=force)


def _runs(flags: NDArray) -> list[tuple[int, int]]:
    """Runs ``[start, end)`` of consecutive true samples."""
    edges = np.diff(np.concatenate(([0], flags.astype(np.int8), [0])))
    return list(
        zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True)
    )


_OPTIONAL = ("cop_m", "cop_margin_m", "yaw_moment_nm", "yaw_utilisation", "moment_nm",
             "moment_residual_nm", "exact", "slide_m", "effort_tilt_n")  # fmt: skip


def _clean(value: Any) -> Any:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        v = float(arr)
        return v if math.isfinite(v) else None
    return [_clean(v) for v in arr]
