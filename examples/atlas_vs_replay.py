"""Every job of an atlas judged three ways: verify, verify's compliance split, and the replay.

``slipplan atlas`` keeps a gait when ``slipplan.verify`` (NAO's sole wrench model, the
friction-optimal split of the double supports) calls its joints verified. This example takes
each job folder of an atlas output (``OUT/jobs/JOB``: ``joints.csv``, ``plan.json`` and
``problem.toml``, the problem it planned) and puts beside that verdict

* verify with ``double_support="compliance"`` (the servo-compliance split of the double
  supports, :mod:`slipplan.verification.compliance`), and
* verify with ``effort_limits=False`` (without the stance ankles' effort limits in single
  support, :mod:`slipplan.verification.effort`, which verify's default has; its agreement
  count follows the table), and
* the MuJoCo replay, exactly as ``slipplan simulate OUT/jobs/JOB --torque-limits urdf`` gives
  it (the job's own floor, NAO's effort limits, the control run at mu 2): its verdict, the
  largest slide of a stance phase beyond the control run's (the verdict "slips" beyond
  :data:`~slipplan.verification.simulate.SLIP_MARGIN_M`), the noise floor (the control run's
  largest slide), the largest single-support ``|F_t|/F_n`` and its 95th percentile (the
  larger of the two feet's), and the stance phase that slid most beyond the control run.

A replay ``sim.json`` already in a job folder (from ``slipplan simulate``) is read instead of
replaying again when it is newer than the job's joints and was made with the effort limits;
otherwise the replay runs here and its ``sim.json`` is written when the folder has none. Each
job's row is kept in ``JOB/atlas_vs_replay.json`` with a fingerprint of the job's inputs, so a
rerun only judges jobs that are new or changed (resumable). Bounded: each replay is at most
60 s of trajectory (simulate's limit), and no new job starts after ``--time-budget-s``.
``--sensitivity`` replays each job where a verify disagrees with the replay again at half and
twice the servo gains, the time step and the contact time constant (the knobs of
``examples/verify_vs_simulate.py --sensitivity``): a job whose replay verdict flips under one
of them is not clearly on one side, and its disagreement is marked "(near)". Jobs without that
study are marked "(near)" when their slide beyond the noise floor lies within
:data:`NEAR_THRESHOLD_M` of the slip threshold.

Prints a table of the jobs with the agreement counts and, for a spec over mu, slope and step
length like the shipped one, the same verdicts as one grid (:func:`matrix`, the README's).

Run (after the atlas; a replay took 3-13 s here, the 36 jobs 4 min, the sensitivity study 3 min)::

    slipplan atlas problems/atlas/atlas_nao.toml -o out/atlas
    python examples/atlas_vs_replay.py out/atlas --table out/atlas_vs_replay.md
    python examples/atlas_vs_replay.py out/atlas --sensitivity
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from slipplan.errors import ParameterError, SlipplanError

#: The files whose bytes make a job's fingerprint.
INPUTS = ("joints.csv", "plan.json", "problem.toml")
#: Where each job's row is kept.
RECORD = "atlas_vs_replay.json"
#: A replay whose slide beyond the noise floor lies this close to the slip threshold (m) is
#: marked "near" the threshold: its verdict is not clear.
NEAR_THRESHOLD_M = 0.3e-3


def fingerprint(job: Path) -> str:
    """SHA-256 of the job's input files (``INPUTS``, in order)."""
    digest = hashlib.sha256()
    for name in INPUTS:
        digest.update(name.encode() + b"\0" + (job / name).read_bytes() + b"\0")
    return digest.hexdigest()


def job_folders(atlas: Path) -> list[Path]:
    """The atlas's job folders that hold joints to judge, in name order."""
    jobs = atlas / "jobs"
    if not jobs.is_dir():
        raise ParameterError("ATLAS", str(atlas), "an atlas output folder (slipplan atlas -o OUT)")
    return sorted(j for j in jobs.iterdir() if all((j / n).is_file() for n in INPUTS))


def replay_figures(sim: dict[str, Any]) -> dict[str, Any]:
    """The replay's row cells from a ``SimReport.to_dict()`` (lengths in mm)."""
    metrics = sim["metrics"]
    excess = [e if e is not None else 0.0 for e in sim["excess_slides_m"]]
    worst = max(range(len(excess)), key=excess.__getitem__) if excess else None
    phase = metrics["phases"][worst] if worst is not None else None
    ratios = [r for r in metrics["ratio_single"] if r is not None]
    p95 = [r for r in metrics["ratio_single_p95"] if r is not None]
    return {
        "verdict": sim["verdict"],
        "beyond_noise_mm": 1e3 * sim["max_excess_slide_m"],
        "max_slide_mm": 1e3 * (metrics["max_slide_m"] or 0.0),
        "noise_floor_mm": 1e3 * (sim["noise_floor_m"] or math.nan),
        "single_ratio": max(ratios, default=math.nan),
        "single_ratio_p95": max(p95, default=math.nan),
        "worst_phase": None
        if phase is None
        else f"{phase['foot']} {phase['t_start_s']:.2f}-{phase['t_end_s']:.2f} s",
        "peak_torque_ratio": max(metrics["torque_ratio"].values()),
    }


def _replay(job: Path) -> dict[str, Any]:
    sim_json = job / "sim.json"
    if sim_json.is_file() and sim_json.stat().st_mtime >= (job / "joints.csv").stat().st_mtime:
        sim = json.loads(sim_json.read_text())
        if sim.get("torque_limits") is True and sim.get("control_mu") == 2.0:
            return replay_figures(sim)
    from slipplan.commands.simulate import simulate_folder

    report = simulate_folder(job, torque_limits=True)
    if not sim_json.exists():
        report.to_json(sim_json)
    return replay_figures(report.to_dict())


def sensitivity_settings() -> dict[str, Any]:
    """The replay's settings of the sensitivity study: name -> ContactSettings, each knob (the
    servo gains, the time step, the contact time constant) at half and at twice its default."""
    from slipplan.verification.simulate import ContactSettings

    base, out = ContactSettings(), {}
    for f in (0.5, 2.0):
        out[f"gains x{f:g}"] = replace(base, kp_nm_per_rad=f * base.kp_nm_per_rad,
                                       kd_nms_per_rad=f * base.kd_nms_per_rad)  # fmt: skip
        out[f"dt x{f:g}"] = replace(base, timestep_s=f * base.timestep_s)
        out[f"contact x{f:g}"] = replace(base, solref_timeconst_s=f * base.solref_timeconst_s)
    return out


def sensitivity(job: Path) -> dict[str, dict[str, Any]]:
    """The job's replay (effort limits, control run at mu 2) under each of
    :func:`sensitivity_settings`: name -> its verdict and slide beyond the noise floor (mm)."""
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.planner.result import Plan
    from slipplan.problem import load_problem
    from slipplan.verification.simulate import simulate

    trajectory = JointTrajectory.from_csv(job / "joints.csv")
    plan, problem = Plan.from_json(job / "plan.json"), load_problem(job / "problem.toml")
    out = {}
    for name, settings in sensitivity_settings().items():
        report = simulate(trajectory, problem, plan=plan, torque_limits=True, settings=settings)
        out[name] = {"verdict": report.verdict, "beyond_noise_mm": 1e3 * report.max_excess_slide_m}
    return out


def disagrees(row: dict[str, Any]) -> bool:
    """Some verify's verdict (verified or not) differs from the replay's (walks or not)."""
    walks = row["replay"]["verdict"] == "walks"
    return any((row[k]["verdict"] == "verified") != walks for k in ("verify", "compliance"))


def judge(job: Path) -> dict[str, Any]:
    """One job's row: both verify verdicts and the replay's figures."""
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.pipeline import verification_model
    from slipplan.planner.result import Plan
    from slipplan.problem import load_problem
    from slipplan.verification.anchor import verification_anchor_m
    from slipplan.verification.surface import Surface
    from slipplan.verification.verify import verify

    problem = load_problem(job / "problem.toml")
    trajectory = JointTrajectory.from_csv(job / "joints.csv")
    plan = Plan.from_json(job / "plan.json")
    anchor = verification_anchor_m(plan, trajectory.contacts)
    row: dict[str, Any] = {"job": job.name, "fingerprint": fingerprint(job)}
    for key, split in (("verify", "friction_optimal"), ("compliance", "compliance")):
        report = verify(trajectory, Surface(problem.terrain, problem.friction),
                        anchor_xy_m=anchor[:2], model=verification_model(problem),
                        double_support=split)  # fmt: skip
        row[key] = {"verdict": report.verdict, "max_utilisation": report.max_utilisation}
    report = verify(trajectory, Surface(problem.terrain, problem.friction),
                    anchor_xy_m=anchor[:2], model=verification_model(problem),
                    effort_limits=False)  # fmt: skip
    row["no_effort"] = {"verdict": report.verdict, "max_utilisation": report.max_utilisation}
    row["replay"] = _replay(job)
    return row


def agreement(row: dict[str, Any], key: str) -> str:
    """``"agrees"``, ``"false negative"`` (verified, the replay slips or falls), ``"false
    positive"`` (not verified, the replay walks); ``" (near)"`` added when the replay is not
    clearly on one side: with a sensitivity study in the row, when some setting's replay walks
    where the default's does not or the other way round; without one, when its slide beyond the
    noise floor lies within :data:`NEAR_THRESHOLD_M` of the slip threshold."""
    from slipplan.verification.simulate import SLIP_MARGIN_M

    replay = row["replay"]
    walks = replay["verdict"] == "walks"
    verified = row[key]["verdict"] == "verified"
    word = "agrees" if walks == verified else ("false negative" if verified else "false positive")
    if "sensitivity" in row:
        near = any((r["verdict"] == "walks") != walks for r in row["sensitivity"].values())
    else:
        near = abs(replay["beyond_noise_mm"] * 1e-3 - SLIP_MARGIN_M) <= NEAR_THRESHOLD_M
    return word + (" (near)" if near else "")


def _cell(row: dict[str, Any]) -> str:
    code = {"verified": "v", "slip found": "S", "tip found": "T"}
    v, c, s = row["verify"], row["compliance"], row["replay"]
    cell = (f"{code.get(v['verdict'], '?')} {v['max_utilisation']:.2f} / "
            f"{code.get(c['verdict'], '?')} {c['max_utilisation']:.2f} / {s['verdict']} "
            f"{s['beyond_noise_mm']:+.2f} ({s['noise_floor_mm']:.2f})")  # fmt: skip
    if "sensitivity" in row:
        flips = sum((r["verdict"] == "walks") != (s["verdict"] == "walks")
                    for r in row["sensitivity"].values())  # fmt: skip
        cell += f", {flips} of {len(row['sensitivity'])} flip"
    return f"**{cell}**" if disagrees(row) else cell


def matrix(rows: Sequence[dict[str, Any]], jobs_csv: Path) -> str:
    """The rows as one Markdown grid (the README's): a line per slope and step limit, a column
    per mu, read from the atlas's ``jobs.csv``; ``""`` when the spec has no such grid. A cell:
    verify's verdict (v verified, S slip found, T tip found) and worst utilisation / the same
    with the compliance split / the replay's verdict, slide beyond the noise floor (mm) and the
    noise floor (mm) in brackets; bold where a verify disagrees with the replay."""
    import csv

    if not jobs_csv.is_file():
        return ""
    with jobs_csv.open(newline="") as f:
        values = {r["job"]: r for r in csv.DictReader(f)}
    if not all(k in next(iter(values.values()), {}) for k in ("mu", "slope_deg", "step_length_m")):
        return ""
    grid: dict[tuple[float, float], dict[float, str]] = {}
    for row in rows:
        v = values.get(row["job"])
        if v is not None:
            key = (-float(v["slope_deg"]), float(v["step_length_m"]))
            grid.setdefault(key, {})[float(v["mu"])] = _cell(row)
    mus = sorted({mu for line in grid.values() for mu in line})
    lines = ["| slope, step limit | " + " | ".join(f"mu {mu:.2f}" for mu in mus) + " |",
             "| --- |" + " --- |" * len(mus)]  # fmt: skip
    for (down, length), line in sorted(grid.items()):
        where = "level" if down == 0 else f"{abs(down):g} deg {'down' if down > 0 else 'up'}"
        cells = " | ".join(line.get(mu, "-") for mu in mus)
        lines.append(f"| {where}, {100 * length:g} cm | {cells} |")
    return "\n".join(lines)


def table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a Markdown table and a count of the agreements."""
    lines = [
        "| job | verify | worst utilisation | compliance | its utilisation | replay | "
        "slide beyond noise mm | noise floor mm | single-support \\|Ft\\|/Fn max / 95th pct | "
        "slid most | "
        "verify vs replay | compliance vs replay |",
        "| --- | --- | ---: | --- | ---: | --- | ---: | ---: | ---: | --- | --- | --- |",
    ]
    for r in rows:
        v, c, s = r["verify"], r["compliance"], r["replay"]
        lines.append(
            f"| {r['job']} | {v['verdict']} | {v['max_utilisation']:.2f} | {c['verdict']} | "
            f"{c['max_utilisation']:.2f} | {s['verdict']} | {s['beyond_noise_mm']:+.2f} | "
            f"{s['noise_floor_mm']:.2f} | {s['single_ratio']:.2f} / {s['single_ratio_p95']:.3f} | "
            f"{s['worst_phase']} | "
            f"{agreement(r, 'verify')} | {agreement(r, 'compliance')} |"
        )
    for key in ("verify", "compliance", "no_effort"):
        if not all(key in r for r in rows):
            continue
        words = [agreement(r, key) for r in rows]
        clear = [w for w in words if not w.endswith("(near)")]
        lines.append(
            f"\n{key}: agrees with the replay on {words.count('agrees')} of {len(rows)} jobs, "
            f"{clear.count('agrees')} of the {len(clear)} clear ones; false negatives "
            f"{sum(w.startswith('false negative') for w in words)}, false positives "
            f"{sum(w.startswith('false positive') for w in words)}"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Judge every job of the atlas folder (resuming), print and optionally write the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("atlas", type=Path, nargs="?", default=Path("out/atlas"),
                        help="atlas output folder (slipplan atlas -o OUT)")  # fmt: skip
    parser.add_argument("--table", type=Path, help="also write the Markdown table here")
    parser.add_argument("--time-budget-s", type=float, default=3600.0,
                        help="start no new job after this much wall time (s)")  # fmt: skip
    parser.add_argument("--max-jobs", type=int, help="judge at most this many new jobs")
    parser.add_argument(
        "--sensitivity", action="store_true",
        help="replay every job where a verify disagrees with the replay again at half and twice "
        "the servo gains, time step and contact time constant (6 more replays each); a replay "
        "verdict that flips is not clear",
    )  # fmt: skip
    args = parser.parse_args(argv)
    try:
        if not (math.isfinite(args.time_budget_s) and args.time_budget_s > 0.0):
            raise ParameterError("--time-budget-s", args.time_budget_s, "a time > 0 s")
        started, judged, rows = time.monotonic(), 0, []
        for job in job_folders(args.atlas):
            record = job / RECORD
            row = json.loads(record.read_text()) if record.is_file() else None
            if row is None or row.get("fingerprint") != fingerprint(job):
                out_of_time = time.monotonic() - started > args.time_budget_s
                if out_of_time or (args.max_jobs is not None and judged >= args.max_jobs):
                    print(f"{job.name}: not judged (budget)", file=sys.stderr)
                    continue
                row, judged = judge(job), judged + 1
                record.write_text(json.dumps(row, indent=1) + "\n")
                print(f"{job.name}: {row['verify']['verdict']} / {row['replay']['verdict']}",
                      file=sys.stderr)  # fmt: skip
            if args.sensitivity and disagrees(row) and "sensitivity" not in row:
                if time.monotonic() - started > args.time_budget_s:
                    print(f"{job.name}: no sensitivity study (budget)", file=sys.stderr)
                else:
                    row["sensitivity"] = sensitivity(job)
                    record.write_text(json.dumps(row, indent=1) + "\n")
            rows.append(row)
        text = table(rows)
        grid = matrix(rows, args.atlas / "jobs.csv")
        text += f"\n\n{grid}" if grid else ""
        print(text)
        if args.table is not None:
            args.table.write_text(text + "\n")
    except SlipplanError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
