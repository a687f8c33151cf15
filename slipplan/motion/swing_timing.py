"""When a swing happens: its phases, and a timing the swing leg can follow.

A swing (:func:`slipplan.motion.swing.swing_poses`) lifts the sole vertically, carries it along the
line between its footholds and lowers it vertically; :class:`SwingTiming` says when. The
symmetric timing (lift-off and touch-down each over a fixed share of the swing, the travel a
quintic in time) ignores the body: on a long step it can put the swinging ankle ahead of
where the leg reaches before the hip has come forward, or leave it behind after the hip has
gone. :func:`choose_timing` keeps the symmetric timing when the ankle stays within
:class:`LegReach` and otherwise takes, among earlier lift-off ends, later touch-down starts and
travels that follow the hip's progress (:func:`timing_candidates`), among those that fit, the
one slowest to lift off and touch down (a 15 % lift-off on the stairs, where 20 % fits, ran
the stance knee into its effort limit in the replay), else the one with the most room in the
leg's reach and in its joints' velocity limits.
Units: m, s (phases are shares of a swing's duration).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan.robots.nao.params import link_m

__all__ = [
    "FIT_SPEED_RATIO",
    "SPEED_ROOM_M",
    "SWING_REACH_SLACK_M",
    "LegReach",
    "SwingTiming",
    "choose_timing",
    "smoothstep",
    "timing_candidates",
]

#: What a leg joint's velocity room is worth against the ankle's room inside the leg's reach
#: (m per unit of speed ratio): a joint 10 % under its velocity limit counts like an ankle 1 mm
#: inside the reach. The closed-form leg of :mod:`slipplan.motion.leg_reach` ignores how the
#: trunk and the COM move, so a swing it puts at 98 % of a joint's limit drives the whole-body
#: IK into that limit (measured on ``stairs_2cm``: a hip at 6.4 rad/s at two lift-offs).
SPEED_ROOM_M = 0.01
#: How far (m) a swinging ankle may pass the planner's longest leg (``leg_max_m``, NAO's
#: straight leg less a 12 mm IK margin): half that margin. A swing lifts off and touches down
#: with zero velocity, so when the planner ends a stance with the leg at its longest and the
#: hip moving away (or starts one with the hip approaching), the ankle is briefly a few mm
#: further out whatever the swing path; NAO's legs reach it (the stance legs' own hip offset
#: moves with the posture by as much).
SWING_REACH_SLACK_M = 0.006
#: Fastest leg joint, as a fraction of its velocity limit, at which a candidate timing counts
#: as fitting (:func:`choose_timing`); the whole-body IK adds the trunk's motion to the
#: closed-form leg's, and a swing at 98 % of a limit drove the IK into it.
FIT_SPEED_RATIO = 0.95


def smoothstep(u: NDArray) -> NDArray:
    """Quintic 0 -> 1 on [0, 1] with zero first and second derivatives at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


@dataclass(frozen=True)
class SwingTiming:
    """When the three phases of a swing happen, as shares of the swing's duration.

    The sole lifts vertically over ``[0, lift_end]``, travels over ``[lift_end, drop_start]``
    and comes down vertically over ``[drop_start, 1]``. The travel is a quintic blend of a
    warped clock: the swing's own time (``follow = 0``), or the progress of the hip along the
    step (``follow = 1``: the foot moves as the body moves over the stance foot, so it neither
    runs ahead of the hip nor lags behind it), or a mix of the two.

    Attributes:
        lift_end: End of the lift-off, in (0, 1).
        drop_start: Start of the touch-down, in (lift_end, 1).
        follow: Weight of the hip's progress in the travel's clock, in [0, 1].
    """

    lift_end: float
    drop_start: float
    follow: float = 0.0

    @classmethod
    def symmetric(cls, vertical_fraction: float) -> SwingTiming:
        """Lift-off and touch-down each over ``vertical_fraction`` of the swing, on its clock."""
        return cls(vertical_fraction, 1.0 - vertical_fraction, 0.0)

    def profiles(
        self, phase: NDArray, hip_progress: NDArray | None = None
    ) -> tuple[NDArray, NDArray, NDArray]:
        """``(lift, travel, drop)`` in [0, 1] at ``phase`` (n,) in [0, 1].

        ``hip_progress`` (n,): the hip's displacement along the step at each phase, in any
        unit (only its changes between ``lift_end`` and ``drop_start`` matter); ``None`` (or
        a hip that does not advance) uses the swing's own clock.
        """
        s = np.clip(np.asarray(phase, dtype=float), 0.0, 1.0)
        a, b = self.lift_end, self.drop_start
        clock = (s - a) / (b - a)
        if self.follow > 0.0 and hip_progress is not None and s.size > 1:
            h = np.asarray(hip_progress, dtype=float)
            h0, h1 = np.interp(a, s, h), np.interp(b, s, h)
            if h1 - h0 > 1e-6:
                body = np.maximum.accumulate(np.clip((h - h0) / (h1 - h0), 0.0, 1.0))
                body = np.where(s <= a, 0.0, np.where(s >= b, 1.0, body))
                clock = (1.0 - self.follow) * clock + self.follow * body
        return smoothstep(s / a), smoothstep(clock), smoothstep((s - b) / (1.0 - b))


@dataclass(frozen=True)
class LegReach:
    """Where a swinging ankle may be: between ``leg_min_m`` and ``leg_max_m`` from its hip
    and, with ``side``, where NAO's leg puts it with the sole flat and the trunk upright
    within every leg joint's position limits, and moves it no faster than their velocity
    limits (:mod:`slipplan.motion.leg_reach`).

    Attributes:
        hips_m: The swing side's hip (hip-pitch axis point) at every sample time (T, 3), m.
        leg_min_m: Shortest hip -> ankle distance (m).
        leg_max_m: Longest hip -> ankle distance (m).
        ankle_height_m: Ankle above the sole along the sole's z axis (m).
        side: ``"left"`` or ``"right"`` to check NAO's joints too; ``None``: distance only.
        times_s: Sample times (T,), s, for the joint speeds (with ``side``); ``None``: no
            speed check.
        hip_gain: How the hip moves with this side's ankle (T, 3, 3), d hip / d ankle (the
            whole body's: :func:`slipplan.motion.body_hips.body_hips_m`); ``None``: the hips
            stay at ``hips_m`` wherever the ankle goes.
        ankles_m: The ankle positions (T, 3), m, at which the hips are ``hips_m`` (needed
            with ``hip_gain``): a candidate ankle ``a`` has its hip at
            ``hips_m + hip_gain @ (a - ankles_m)``.
        clock_hips_m: The hips (T, 3), m, whose progress along the step a travel that
            follows the hip follows (:class:`SwingTiming`); ``None``: ``hips_m``. The whole
            body's hips move against the swinging foot, so a clock on them would chase the
            foot; the COM's (the planner's hips) carry the body's progress alone.
    """

    hips_m: NDArray
    leg_min_m: float
    leg_max_m: float
    ankle_height_m: float
    side: str | None = None
    times_s: NDArray | None = None
    hip_gain: NDArray | None = None
    ankles_m: NDArray | None = None
    clock_hips_m: NDArray | None = None

    @classmethod
    def of(
        cls,
        robot: Any,
        hips_m: NDArray,
        side: str,
        times_s: NDArray,
        hip_gain: NDArray | None = None,
        ankles_m: NDArray | None = None,
        clock_hips_m: NDArray | None = None,
    ) -> LegReach:
        """The swing reach of ``robot`` (a :class:`~slipplan.model.robot.RobotParams`: its
        leg range, the longest plus :data:`SWING_REACH_SLACK_M`, and ankle height) for the
        leg of ``side`` with its hip at ``hips_m`` (T, 3), m, at ``times_s`` (T,), s."""
        longest = robot.leg_max_m + SWING_REACH_SLACK_M
        return cls(
            hips_m,
            robot.leg_min_m,
            longest,
            robot.ankle_height_m,
            side,
            times_s,
            hip_gain,
            ankles_m,
            clock_hips_m,
        )

    def _offsets(self, poses: NDArray, rows: NDArray) -> NDArray:
        ankles = poses[:, :3, 3] + self.ankle_height_m * poses[:, :3, 2]
        hips = self.hips_m[rows]
        if self.hip_gain is not None and self.ankles_m is not None:
            moved = ankles - self.ankles_m[rows]
            hips = hips + np.einsum("nij,nj->ni", self.hip_gain[rows], moved)
        return ankles - hips

    def margins_m(self, poses: NDArray, rows: NDArray) -> NDArray:
        """How far (m) the ankle of each of ``poses`` (n, 4, 4) (sole poses at the sample rows
        ``rows``) is inside the reach, (n,); negative outside. A joint's margin (rad) counts
        as the ankle displacement it allows at the end of the thigh (``ThighLength``)."""
        rel = self._offsets(poses, rows)
        length = np.linalg.norm(rel, axis=1)
        out = np.minimum(self.leg_max_m - length, length - self.leg_min_m)
        if self.side is not None:
            from slipplan.motion.leg_reach import joint_margin_rad

            out = np.minimum(out, joint_margin_rad(self.side, rel) * link_m("ThighLength"))
        return out

    def margin_m(self, poses: NDArray, rows: NDArray) -> float:
        """Smallest of :meth:`margins_m` (m)."""
        return float(np.min(self.margins_m(poses, rows)))

    def speed_ratio(self, poses: NDArray, rows: NDArray) -> float:
        """Fastest leg joint along ``poses`` as a fraction of its velocity limit (0 without
        ``side`` or ``times_s``)."""
        if self.side is None or self.times_s is None:
            return 0.0
        from slipplan.motion.leg_reach import joint_speed_ratio

        return joint_speed_ratio(self.side, self._offsets(poses, rows), self.times_s[rows])


def timing_candidates(vertical_fraction: float) -> list[SwingTiming]:
    """Swing timings to try, the symmetric one of ``vertical_fraction`` first, then earlier
    lift-off ends and later touch-down starts (down to 40 % of the vertical fraction), each on
    the swing's clock, the hip's progress and half of each."""
    v = vertical_fraction
    shares = (1.0, 0.8, 0.6, 0.4)
    out = [
        SwingTiming(v * a, 1.0 - v * b, follow)
        for follow in (0.0, 0.5, 1.0)
        for a in shares
        for b in shares
    ]
    return sorted(out, key=lambda t: (t.follow, (v - t.lift_end) + (t.drop_start - 1 + v)))


def choose_timing(
    make: Callable[[SwingTiming, NDArray | None], NDArray],
    reach: LegReach,
    rows: NDArray,
    start: NDArray,
    end: NDArray,
    vertical_fraction: float,
) -> NDArray:
    """Sole poses (n, 4, 4) of one swing on the timing that suits the leg.

    The symmetric timing of ``vertical_fraction`` when it keeps the ankle within ``reach``
    and the joints within their velocity limits; else, of the candidates of
    :func:`timing_candidates` that fit (the ankle within ``reach``, no joint past
    :data:`FIT_SPEED_RATIO` of its velocity limit), the one whose shorter vertical phase
    (lift-off or touch-down) is longest, then whose longer one is, then with the most room:
    the smaller of the ankle's margin inside the reach and :data:`SPEED_ROOM_M` times the
    fastest joint's room under its velocity limit (1 - speed ratio). A quick lift-off
    accelerates the swing leg up and the IK drops the trunk against it to hold the COM, which
    the stance knee pays for (measured on ``stairs_2cm``: the right foot lifting off over 15 %
    of its swing where 20 % fits saturated the left knee at its effort limit, its servo asking
    5.5x the limit, 1.18x at 20 %). If none fits, the one with the most room; if none has room,
    the one that comes closest (the whole-body IK then has the last word).

    Args:
        make: ``make(timing, hip_progress)`` -> the swing's sole poses at the sample ``rows``.
        reach: The swing leg's reach at every sample.
        rows: The swing's sample rows (n,).
        start: Lift-off sole pose (4, 4).
        end: Touch-down sole pose (4, 4).
        vertical_fraction: Share of the symmetric timing's lift-off and touch-down.
    """
    step = end[:2, 3] - start[:2, 3]
    length = float(np.linalg.norm(step))
    along = step / length if length > 1e-9 else np.zeros(2)
    clock = reach.hips_m if reach.clock_hips_m is None else reach.clock_hips_m
    progress = clock[rows, :2] @ along
    best, best_score = np.empty((0, 4, 4)), -np.inf
    fit, fit_key = None, (-np.inf, -np.inf, -np.inf)
    for k, timing in enumerate(timing_candidates(vertical_fraction)):
        trial = make(timing, progress)
        margin = reach.margin_m(trial, rows)
        speed = reach.speed_ratio(trial, rows)
        if k == 0 and speed <= 1.0 and margin >= 0.0:
            return trial
        score = min(margin, SPEED_ROOM_M * (1.0 - speed))
        if score > best_score:
            best, best_score = trial, score
        # the vertical phases, shorter first, rounded past the shares' last bits
        short, long = sorted(round(v, 9) for v in (timing.lift_end, 1.0 - timing.drop_start))
        key = (short, long, score)
        if speed <= FIT_SPEED_RATIO and margin >= 0.0 and key > fit_key:
            fit, fit_key = trial, key
    return best if fit is None else fit
