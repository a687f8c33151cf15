"""The fixed contact schedule: phases, knots and which foothold each foot stands on.

Footholds are numbered: 0 = the start left foot, 1 = the start right foot, ``1 + j`` = the
foot placed by step ``j`` (1-based). Phases run double support, then for each step a single
support (the swing foot in the air) followed by a double support (the foot has landed). Knot
``k < N`` belongs to the phase of the interval ``[t_k, t_{k+1}]``; the last knot ``N`` belongs
to the final double support.

Contact convention: the force of knot ``k`` acts over the whole interval ``[t_k, t_{k+1}]``
(piecewise-constant acceleration), so a foot carries force from the knot where it lands to the
end of the last interval whose knot has it in stance. Its contact interval
(:meth:`Schedule.contact_interval`, the footholds' ``t_start_s`` / ``t_end_s``) is that closed
interval: at ``t_end`` (the lift-off instant, the first knot of the next single support) the
foot is still on the ground but unloaded. :attr:`Schedule.contact_foothold` gives the foothold
under each foot at each knot by that convention (the lift-off knots included).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slipplan.problem import SIDES, Timing


@dataclass(frozen=True)
class Schedule:
    """A contact schedule with its knots.

    Attributes:
        n_steps: Number of steps.
        step_sides: Side of each step's swing foot (length ``n_steps``).
        phase_kinds: ``"ds"`` / ``"ss"`` per phase.
        phase_knots: Intervals per phase.
        knot_phase: Phase of each knot, shape ``(N + 1,)``.
        knot_foothold: Foothold index under each side at each knot, ``-1`` in the air, shape
            ``(N + 1, 2)`` (columns left, right).
    """

    n_steps: int
    step_sides: tuple[str, ...]
    phase_kinds: tuple[str, ...]
    phase_knots: tuple[int, ...]
    knot_phase: np.ndarray
    knot_foothold: np.ndarray

    @property
    def n_intervals(self) -> int:
        """Number of intervals ``N`` (knots ``0..N``)."""
        return int(sum(self.phase_knots))

    @property
    def n_footholds(self) -> int:
        """Start feet plus one per step."""
        return 2 + self.n_steps

    def foothold_side(self, index: int) -> str:
        """Side of foothold ``index``."""
        return SIDES[index] if index < 2 else self.step_sides[index - 2]

    def phase_durations(self, timing: Timing) -> np.ndarray:
        """Nominal duration of each phase (s)."""
        return np.array(
            [
                timing.single_support_s if kind == "ss" else timing.double_support_s
                for kind in self.phase_kinds
            ]
        )

    def knot_times(self, durations_s: np.ndarray) -> np.ndarray:
        """Knot times (s) for the given phase durations, shape ``(N + 1,)``."""
        dt = np.repeat(np.asarray(durations_s) / np.array(self.phase_knots), self.phase_knots)
        return np.concatenate([[0.0], np.cumsum(dt)])

    @property
    def contact_foothold(self) -> np.ndarray:
        """Foothold touched by each side at each knot (``-1`` in the air), shape ``(N + 1, 2)``:
        :attr:`knot_foothold` plus the lift-off knots, where a foot that carried force over the
        previous interval is still on the ground (unloaded)."""
        out = self.knot_foothold.copy()
        lift = (self.knot_foothold[1:] < 0) & (self.knot_foothold[:-1] >= 0)
        out[1:][lift] = self.knot_foothold[:-1][lift]
        return out

    def contact_interval(self, index: int, times_s: np.ndarray) -> tuple[float, float]:
        """Touch-down and lift-off time (s) of foothold ``index``: from the knot where it lands
        to the end of the last interval over which it carries force."""
        side = SIDES.index(self.foothold_side(index))
        knots = np.flatnonzero(self.contact_foothold[:, side] == index)
        return float(times_s[knots[0]]), float(times_s[knots[-1]])

    @property
    def key(self) -> tuple:
        """What fixes the NLP's structure."""
        return (self.step_sides, self.phase_kinds, self.phase_knots)


def make_schedule(n_steps: int, first_side: str, timing: Timing) -> Schedule:
    """Build the schedule of ``n_steps`` alternating steps with the given timing."""
    n_ss = max(1, round(timing.single_support_s / timing.knot_dt_s))
    n_ds = max(1, round(timing.double_support_s / timing.knot_dt_s))
    first = SIDES.index(first_side)
    sides = tuple(SIDES[(first + j) % 2] for j in range(n_steps))
    kinds = ["ds"]
    for _ in range(n_steps):
        kinds += ["ss", "ds"]
    knots = [n_ss if k == "ss" else n_ds for k in kinds]
    n = sum(knots)
    knot_phase = np.empty(n + 1, dtype=int)
    knot_foothold = np.empty((n + 1, 2), dtype=int)
    current = [0, 1]
    k = 0
    for phase, (kind, count) in enumerate(zip(kinds, knots, strict=True)):
        step = (phase - 1) // 2  # index of the step this phase belongs to
        swing = SIDES.index(sides[step]) if kind == "ss" else -1
        if kind == "ds" and phase > 0:
            current[SIDES.index(sides[step])] = 2 + step
        for _ in range(count):
            knot_phase[k] = phase
            knot_foothold[k] = [-1 if s == swing else current[s] for s in (0, 1)]
            k += 1
    knot_phase[n] = len(kinds) - 1
    knot_foothold[n] = current
    return Schedule(n_steps, sides, tuple(kinds), tuple(knots), knot_phase, knot_foothold)
