"""How a walk's swinging soles land in the MuJoCo replay, with and without a landing tilt.

The PD servos of ``slipplan simulate`` give way under load, so a swinging sole comes down
ahead of time and rotated from its reference. For one problem this example plans the walk
once, maps it to joints with and without a :class:`slipplan.motion.swing.LandingTilt`,
verifies each and replays each (``--torque-limits urdf``, at the problem's mu and at the
control's mu 2), and prints per variant:

* the replay's verdict, its largest slide, the noise floor and the largest slide beyond it (mm);
* the stance soles' single-support |F_t|/F_n, 95th percentile, and the peak torque / limit;
* per touch-down (control run): how early the sole first carries 2 N (ms), its vertical speed
  then (mm/s), and where on the sole it first touches (centre of pressure, mm in the sole
  frame: +x toe, +y left; NAO's sole spans x -60..100 mm, y -44..44 mm about y +-3.4 mm).

Run::

    python examples/landing_profiles.py problems/flat_wood.toml
    python examples/landing_profiles.py --atlas-slope-deg 10 --toe-up-mrad 2.5 --outer-up-mrad 3
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from slipplan.errors import SlipplanError

ROOT = Path(__file__).resolve().parents[1]
#: Normal force (N) from which a landing sole counts as touching down.
TOUCH_N = 2.0


def _touch_downs(run) -> list[tuple[float, float, tuple[float, float]]]:  # type: ignore[no-untyped-def]
    """(ms early, vertical speed mm/s, first CoP mm) per planned touch-down of a replay."""
    t, pc = run.times_s, run.planned_contacts
    dt = float(t[1] - t[0])
    f_n = np.einsum("tij,tij->ti", run.force_n, run.sole_normal)
    out = []
    for s in (0, 1):
        for k in np.flatnonzero(pc[1:, s] & ~pc[:-1, s]) + 1:
            near = np.flatnonzero((t > t[k] - 0.15) & (t < t[k] + 0.1) & (f_n[:, s] > TOUCH_N))
            if near.size == 0:
                continue
            a = int(near[0])
            speed = (run.sole_position_m[a, s, 2] - run.sole_position_m[a - 3, s, 2]) / (3 * dt)
            cop = run.cop_m[min(a + 2, t.size - 1), s]
            out.append((1e3 * (t[k] - t[a]), 1e3 * speed, (1e3 * cop[0], 1e3 * cop[1])))
    return out


def measure(problem, plan, landing, torque_limits: bool = True) -> list[str]:  # type: ignore[no-untyped-def]
    """Lines describing the walk of ``plan`` with ``landing`` (a LandingTilt or None)."""
    from slipplan.motion.ik import to_joints
    from slipplan.motion.targets import targets_from_plan
    from slipplan.terrain import FrictionMap
    from slipplan.verification.anchor import verification_anchor_m
    from slipplan.verification.simulate import SimReport
    from slipplan.verification.simulate.metrics import measure as measure_replay
    from slipplan.verification.simulate.model import ContactSettings, build_model
    from slipplan.verification.simulate.replay import replay
    from slipplan.verification.verify import verify

    joints = to_joints(targets_from_plan(plan, terrain=problem.terrain, landing=landing))
    anchor = verification_anchor_m(plan, joints.contacts)
    report = verify(joints, (problem.terrain, problem.friction), anchor_xy_m=anchor[:2])
    settings = ContactSettings()
    runs = []
    for friction in (problem.friction, FrictionMap(2.0)):
        sim = build_model(problem.terrain, friction, torque_limits=torque_limits, settings=settings)
        runs.append(replay(sim, joints, problem.terrain, anchor_xy_m=anchor[:2]))
    sim_report = SimReport(
        metrics=measure_replay(runs[0]),
        control=measure_replay(runs[1]),
        control_mu=2.0,
        surface=problem.name,
        torque_limits=torque_limits,
        settings=settings,
        duration_s=runs[0].duration_s,
        wall_time_s=0.0,
        missing_joints=runs[0].missing_joints,
        series={},
    )
    m = sim_report.metrics
    lines = [
        f"verify: {report.verdict}; replay: {sim_report.verdict}, slide "
        f"{1e3 * m.max_slide_m:.2f} mm, noise floor {1e3 * sim_report.noise_floor_m:.2f} mm, "
        f"beyond it {1e3 * sim_report.max_excess_slide_m:+.2f} mm; single-support |F_t|/F_n "
        f"p95 {max(m.ratio_single_p95):.3f}; peak torque / limit {max(m.torque_ratio.values()):.2f}"
    ]
    for early, speed, cop in _touch_downs(runs[1]):
        lines.append(
            f"  touch-down {early:5.1f} ms early at {speed:6.1f} mm/s, "
            f"first CoP ({cop[0]:4.0f}, {cop[1]:4.0f}) mm"
        )
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """Plan the problem and print its landings without and with the tilt."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problem", nargs="?", type=Path, default=ROOT / "problems/flat_wood.toml")
    parser.add_argument(
        "--atlas-slope-deg", type=float, default=None,
        help="instead: the atlas job on that slope (degrees, + up), mu 0.25, 6 steps of 9 cm",
    )  # fmt: skip
    parser.add_argument("--toe-up-mrad", type=float, default=2.5, help="tilt (mrad)")
    parser.add_argument("--outer-up-mrad", type=float, default=3.0, help="tilt (mrad)")
    parser.add_argument("--settle-s", type=float, default=0.05, help="tilt's return (s)")
    args = parser.parse_args(argv)
    try:
        from slipplan.motion.swing import LandingTilt
        from slipplan.planner.api import plan as make_plan
        from slipplan.problem import load_problem

        problem = load_problem(args.problem)
        if args.atlas_slope_deg is not None:
            from slipplan.atlas.spec import apply_atlas_overrides

            overrides = {"mu": 0.25, "slope_deg": args.atlas_slope_deg, "steps": 6,
                         "step_length_m": 0.09}  # fmt: skip
            problem = apply_atlas_overrides(problem, overrides)
        tilt = LandingTilt(1e-3 * args.toe_up_mrad, 1e-3 * args.outer_up_mrad, args.settle_s)
        planned = make_plan(problem)
        for name, landing in (("no landing tilt", None), (str(tilt), tilt)):
            print(name)
            print("\n".join(measure(problem, planned, landing)))
    except SlipplanError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
