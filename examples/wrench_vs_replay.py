"""verify's ground wrench from the joints against the replay's measured sole forces, per sample.

``slipplan verify`` judges a walk by the total ground wrench its joint angles need
(:mod:`slipplan.verification.centroidal`) and the friction-optimal split of that wrench over
the stance soles (:mod:`slipplan.verification.wrench`); ``slipplan simulate`` replays the same
joints on PD servos in MuJoCo. This example puts the two side by side at every verification
sample, so that a disagreement of their verdicts can be traced to where it starts:

* **totals**: verify's ``m (c'' - g)`` against the sum of the replay's sole forces (N);
* **single support** (the split is unique): ``|F_t| / F_n`` from the joints against the
  replay's, mean and largest;
* **double support**, per phase: the tangential force of the *trailing* foot (the one that
  was in single support before the touch-down) as measured in the control replay (mu 2: no
  slip relieves it), as verify splits it (friction-optimal: parallel forces), and as a
  position-controlled model splits it (joint references that hold both soles still, legs of
  equal stiffness, the body's motion ignored: each sole keeps the tangential force it had at
  the touch-down, and a change of the total is shared equally; up a slope the control replay
  measures more than that on the trailing foot, down a slope between the two splits); then
  the trailing foot's force ratio under each split and in the control replay, and its forward
  force in the control replay beside the servo-compliance split's
  (:mod:`slipplan.verification.compliance`: legs as springs from their Jacobians and one
  servo stiffness, the landing sole unloaded at the touch-down);
* **slides**: how far the stance soles slide in the replay on the walk's floor beyond the
  control run, summed over the windows around the touch-downs, around the lift-offs and in the
  rest of the stance (mm); and per double support after a single support, how far its
  trailing sole slides in the replay (beyond the control run, from the touch-down to the
  planned lift-off) beside the estimate of :mod:`slipplan.verification.slide` (the
  servo-compliance split's excess over the cone moving the sole against the legs' springs).

By default it plans the atlas job whose replay slips although verify verifies it (mu 0.25, a
10-degree uphill, six steps of at most 9 cm, :func:`slipplan.atlas.spec.apply_atlas_overrides`
on ``problems/flat_wood.toml``) into ``--out`` and replays it on that problem's floor. Run::

    python examples/wrench_vs_replay.py --out out/wrench_vs_replay
    python examples/wrench_vs_replay.py --out out/level --slope-deg 0
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan.errors import SlipplanError

ROOT = Path(__file__).resolve().parents[1]
#: The replay's friction of the noise-floor control run (simulate's default).
CONTROL_MU = 2.0
#: Window around a touch-down whose slides count as the touch-down's (s before, s after).
TOUCH_DOWN_S = (0.04, 0.06)
#: Window around a lift-off whose slides count as the lift-off's (s before, s after).
LIFT_OFF_S = (0.08, 0.02)
#: Time after a touch-down left out of the double-support force comparison (the impact), s.
IMPACT_S = 0.03


def _tangential(force: NDArray, normal: NDArray) -> NDArray:
    return force - np.sum(force * normal, axis=-1, keepdims=True) * normal


def _runs(flags: Any) -> list[NDArray]:
    edges = np.flatnonzero(np.diff(flags.astype(int)) != 0) + 1
    return [r for r in np.split(np.arange(flags.size), edges) if flags[r[0]]]


def _position_controlled(total_t: NDArray, before: NDArray, trailing: int) -> NDArray:
    """Tangential forces (m, 2, 3) of a double support under joint references that hold both
    soles still (a model: equal leg stiffnesses, the body's motion ignored): the trailing sole
    keeps its touch-down force ``before`` (3,), the change of the total ``total_t`` (m, 3) is
    shared equally."""
    out = np.empty((total_t.shape[0], 2, 3))
    change = total_t - before
    out[:, trailing] = before + 0.5 * change
    out[:, 1 - trailing] = 0.5 * change
    return out


def trailing_ratios(report) -> list[tuple[float, int, NDArray, NDArray, NDArray]]:  # type: ignore[no-untyped-def]
    """Per double support after a single support: its start (s), the trailing foot (0 left, 1
    right), the samples after the impact window, and the trailing foot's ``|f_t| / f_n`` under
    verify's split and under the position-controlled split at those samples."""
    on, normal, force = report.contacts, report.normal, report.force_n
    out = []
    for run in _runs(on.all(axis=1)):
        if run[0] == 0:
            continue
        before = run[0] - 1
        trailing = 0 if on[before, 0] else 1
        total = _tangential(force[run].sum(axis=1), normal[run, 0])
        split = _position_controlled(
            total, _tangential(force[before].sum(axis=0), normal[before, 0]), trailing
        )
        fn = np.sum(force[run, trailing] * normal[run, trailing], axis=-1)
        keep = (report.times_s[run] - report.times_s[run[0]] > IMPACT_S) & (fn > 0.0)
        ft = np.linalg.norm(_tangential(force[run, trailing], normal[run, trailing]), axis=-1)
        pc = np.linalg.norm(split[:, trailing], axis=-1)
        out.append((float(report.times_s[run[0]]), trailing, run[keep],
                    ft[keep] / fn[keep], pc[keep] / fn[keep]))  # fmt: skip
    return out


def _servo_forces(trajectory, problem, anchor_xy_m) -> NDArray:  # type: ignore[no-untyped-def]
    """The soles' forces under :func:`slipplan.verification.compliance.compliance_split`
    (T, 2, 3), N; NaN outside the double supports it splits."""
    from slipplan.verification.centroidal import placed_wrench
    from slipplan.verification.compliance import compliance_split
    from slipplan.verification.kinematics import configurations, default_nao

    nao = default_nao()
    kin, wrench = placed_wrench(trajectory, nao, terrain=problem.terrain, anchor_xy_m=anchor_xy_m)
    q = configurations(trajectory, nao)
    return compliance_split(nao, q, kin.torso_pose, kin.com_m, wrench.force_n,
                            wrench.moment_nm, kin.contacts)  # fmt: skip


def _replay(job: Path, problem, mu: float, torque_limits: bool):  # type: ignore[no-untyped-def]
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.planner.result import Plan
    from slipplan.terrain import FrictionMap
    from slipplan.verification.anchor import verification_anchor_m
    from slipplan.verification.simulate import ContactSettings
    from slipplan.verification.simulate.model import build_model
    from slipplan.verification.simulate.replay import replay

    trajectory = JointTrajectory.from_csv(job / "joints.csv")
    plan = Plan.from_json(job / "plan.json")
    anchor = verification_anchor_m(plan, trajectory.contacts)
    sim = build_model(
        problem.terrain, FrictionMap(mu), torque_limits=torque_limits, settings=ContactSettings()
    )
    return replay(sim, trajectory, problem.terrain, anchor_xy_m=anchor[:2])


def _header(*cells: str) -> list[str]:
    """A blank line and a Markdown table header (first column left-aligned)."""
    return ["", f"| {' | '.join(cells)} |", "| --- |" + " ---: |" * (len(cells) - 1)]


def _path_mm(positions: NDArray, mask: NDArray) -> float:
    """Length of a sole's path over the samples of ``mask`` where consecutive samples both
    lie in it (mm)."""
    both = mask[1:] & mask[:-1]
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    return float(np.sum(steps[both]) * 1e3)


def compare(job: Path, problem, torque_limits: bool = True) -> list[str]:  # type: ignore[no-untyped-def]
    """The comparison's lines (Markdown) for the run folder ``job`` of ``problem``."""
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.planner.result import Plan
    from slipplan.verification.anchor import verification_anchor_m
    from slipplan.verification.verify import verify

    trajectory = JointTrajectory.from_csv(job / "joints.csv")
    plan = Plan.from_json(job / "plan.json")
    anchor = verification_anchor_m(plan, trajectory.contacts)
    report = verify(trajectory, (problem.terrain, problem.friction), anchor_xy_m=anchor[:2])
    mu = float(np.nanmax(report.mu))
    runs = {m: _replay(job, problem, m, torque_limits) for m in (mu, CONTROL_MU)}
    t, on, normal = report.times_s, report.contacts, report.normal
    idx = np.clip(np.searchsorted(runs[mu].times_s, t - 1e-9), 0, runs[mu].times_s.size - 1)
    weight = float(np.linalg.norm(np.sum(report.force_n[0], axis=0)))
    servo = verify(trajectory, (problem.terrain, problem.friction), anchor_xy_m=anchor[:2],
                   double_support="compliance")  # fmt: skip
    slid = verify(trajectory, (problem.terrain, problem.friction), anchor_xy_m=anchor[:2],
                  double_support="slide")  # fmt: skip
    slides = np.zeros(on.shape) if slid.slide_m is None else slid.slide_m
    lines = [f"job {job.name}: verify {report.verdict}, worst utilisation "
             f"{np.nanmax(report.utilisation):.2f} at mu {mu:g}; with double_support="
             f"'compliance': {servo.verdict}, {servo.max_utilisation:.2f}; with "
             f"double_support='slide': {slid.verdict}, longest estimated slide "
             f"{np.nanmax(slides, initial=0.0) * 1e3:.2f} mm"]  # fmt: skip
    single = on.sum(axis=1) == 1
    for label, where in (("single support", single), ("double support", on.all(axis=1))):
        diff = np.linalg.norm(
            report.force_n[where].sum(axis=1) - runs[mu].force_n[idx][where].sum(axis=1), axis=1
        )
        lines.append(
            f"total ground force, {label}: mean |verify - replay| {diff.mean():.2f} N "
            f"({100 * diff.mean() / weight:.1f} % of the weight)"
        )
    lines += _header(
        "single-support foot: \\|F_t\\|/F_n mean / 95th percentile",
        "verify",
        f"replay at mu {mu:g}",
        f"replay at mu {CONTROL_MU:g}",
    )
    ratios = {}
    for key, source in (
        ("verify", report.force_n),
        *((m, r.force_n[idx]) for m, r in runs.items()),
    ):
        f = np.asarray(source)
        fn = np.sum(f * normal, axis=-1)
        ft = np.linalg.norm(_tangential(f, normal), axis=-1)
        ratios[key] = np.divide(ft, fn, out=np.full(fn.shape, np.nan), where=fn > 0.0)
    for s, name in enumerate(("left", "right")):
        m = single & on[:, s]
        cells = [f"{np.nanmean(ratios[k][m, s]):.3f} / {np.nanpercentile(ratios[k][m, s], 95):.3f}"
                 for k in ("verify", mu, CONTROL_MU)]  # fmt: skip
        lines.append(f"| {name} | {' | '.join(cells)} |")
    lines += _header(
        "double support from s",
        "trailing foot",
        "its \\|f_t\\| N: control replay",
        "verify's split",
        "position-controlled split",
    )
    control = runs[CONTROL_MU].force_n[idx]
    for run in _runs(on.all(axis=1)):
        if run[0] == 0:
            continue
        before = run[0] - 1
        trailing = 0 if on[before, 0] else 1
        total = _tangential(report.force_n[run].sum(axis=1), normal[run, 0])
        split = _position_controlled(
            total, _tangential(report.force_n[before].sum(axis=0), normal[before, 0]), trailing
        )
        keep = t[run] - t[run[0]] > IMPACT_S
        magnitudes = [
            np.linalg.norm(_tangential(control[run, trailing], normal[run, trailing]), axis=-1),
            np.linalg.norm(
                _tangential(report.force_n[run, trailing], normal[run, trailing]), axis=-1
            ),
            np.linalg.norm(split[:, trailing], axis=-1),
        ]
        row = " | ".join(f"{c[keep].mean():.1f}" for c in magnitudes)
        lines.append(f"| {t[run[0]]:.2f} | {('left', 'right')[trailing]} | {row} |")
    lines += _header(
        "double support from s",
        "trailing foot \\|f_t\\|/f_n: control replay (median)",
        "verify's split (largest)",
        "position-controlled split (largest)",
        "control replay minus that split: forward / sideways N",
        "forward N: control replay / servo-compliance split",
    )
    forces = _servo_forces(trajectory, problem, anchor[:2])
    for start, trailing, rows, ratio, pc in trailing_ratios(report):
        f = control[rows, trailing]
        fn = np.sum(f * normal[rows, trailing], axis=-1)
        measured = np.linalg.norm(_tangential(f, normal[rows, trailing]), axis=-1)
        median = np.nanmedian(np.divide(measured, fn, out=np.full(fn.shape, np.nan), where=fn > 0))
        run = next(r for r in _runs(on.all(axis=1)) if r[0] > 0 and t[r[0]] == start)
        before = run[0] - 1
        total = _tangential(report.force_n[run].sum(axis=1), normal[run, 0])
        split = _position_controlled(
            total, _tangential(report.force_n[before].sum(axis=0), normal[before, 0]), trailing
        )[np.isin(run, rows), trailing]
        excess = np.mean(_tangential(f, normal[rows, trailing]) - split, axis=0)
        forward = _tangential(np.array([1.0, 0.0, 0.0]), normal[rows[0], trailing])
        forward /= np.linalg.norm(forward)
        side = np.cross(normal[rows[0], trailing], forward)
        ahead = (np.mean(_tangential(f, normal[rows, trailing]), axis=0) @ forward,
                 np.mean(_tangential(forces[rows, trailing], normal[rows, trailing]), axis=0)
                 @ forward)  # fmt: skip
        lines.append(f"| {start:.2f} | {median:.2f} | {ratio.max():.2f} | {pc.max():.2f} | "
                     f"{excess @ forward:+.1f} / {excess @ side:+.1f} | "
                     f"{ahead[0]:+.1f} / {ahead[1]:+.1f} |")  # fmt: skip
    lines += _header(
        "replay slides beyond the control run, mm", "touch-downs", "lift-offs", "rest of the stance"
    )
    sums = {}
    for m, r in runs.items():
        rt, planned = r.times_s, r.planned_contacts
        window = np.zeros((rt.size, 3), dtype=bool)
        for s in (0, 1):
            for k in np.flatnonzero(planned[1:, s] & ~planned[:-1, s]) + 1:
                window[:, 0] |= (rt > rt[k] - TOUCH_DOWN_S[0]) & (rt < rt[k] + TOUCH_DOWN_S[1])
            for k in np.flatnonzero(~planned[1:, s] & planned[:-1, s]) + 1:
                window[:, 1] |= (rt > rt[k] - LIFT_OFF_S[0]) & (rt < rt[k] + LIFT_OFF_S[1])
        window[:, 1] &= ~window[:, 0]
        window[:, 2] = ~(window[:, 0] | window[:, 1])
        sums[m] = [sum(_path_mm(r.sole_position_m[:, s], planned[:, s] & window[:, w])
                       for s in (0, 1)) for w in range(3)]  # fmt: skip
    excess = " | ".join(f"{a - b:+.2f}" for a, b in zip(sums[mu], sums[CONTROL_MU], strict=True))
    lines.append(f"| both soles, mu {mu:g} against mu {CONTROL_MU:g} | {excess} |")
    lines += _header(
        "double support from s",
        "trailing foot",
        f"its slide in the replay at mu {mu:g} beyond the control run, mm",
        "estimated (slipplan.verification.slide), mm",
    )
    for run in _runs(on.all(axis=1)):
        if run[0] == 0:
            continue
        trailing = 0 if on[run[0] - 1, 0] else 1
        paths = []
        for r in (runs[mu], runs[CONTROL_MU]):
            inside = (r.times_s >= t[run[0]] - 1e-9) & (r.times_s <= t[run[-1]] + 1e-9)
            inside &= r.planned_contacts[:, trailing]
            paths.append(_path_mm(r.sole_position_m[:, trailing], inside))
        estimate = slides[run[-1], trailing] * 1e3
        lines.append(f"| {t[run[0]]:.2f} | {('left', 'right')[trailing]} | "
                     f"{paths[0] - paths[1]:+.2f} | {estimate:.2f} |")  # fmt: skip
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """Plan the job (unless ``--out`` already holds one), replay it and print the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/wrench_vs_replay"))
    parser.add_argument("--base", type=Path, default=ROOT / "problems" / "flat_wood.toml")
    parser.add_argument("--mu", type=float, default=0.25, help="floor friction coefficient")
    parser.add_argument("--slope-deg", type=float, default=10.0, help="slope (degrees, + up)")
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--step-length-m", type=float, default=0.09, help="longest step (m)")
    parser.add_argument("--torque-limits", choices=("urdf", "off"), default="urdf")
    args = parser.parse_args(argv)
    try:
        from slipplan.atlas.spec import apply_atlas_overrides
        from slipplan.pipeline import run
        from slipplan.problem import load_problem

        overrides = {"mu": args.mu, "slope_deg": args.slope_deg, "steps": args.steps,
                     "step_length_m": args.step_length_m}  # fmt: skip
        problem = apply_atlas_overrides(load_problem(args.base), overrides)
        if not (args.out / "joints.csv").exists():
            run(problem, args.out, figures=False)
        print("\n".join(compare(args.out, problem, args.torque_limits == "urdf")))
    except SlipplanError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
