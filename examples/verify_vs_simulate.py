"""verify measured against the physics: a labelled set of NAO walks, judged by both.

The walks: slipplan's own plans (``problems/flat_carpet.toml``, ``flat_wood.toml``,
``flat_ice.toml``, each planned at its own mu) replayed on floors of their mu, half of it and
0.1; placo's walk generator (:mod:`slipplan.motion.ik_walk`) at 4 cm (0.5 / 0.25 s) and 8 cm
(0.4 / 0.2 s) steps on floors of 0.5, 0.25 and 0.1. Every walk is turned into NAO joints once
(slipplan's IK), then for each floor ``slipplan.verify`` gives its verdict from the joint
angles and ``slipplan.simulate`` replays the joints in MuJoCo (the control run at mu 2,
shared by the floors of one walk, gives the noise floor).

Prints a Markdown table (verify's verdict and worst utilisation next to the simulation's
verdict, slide, noise floor and force ratio) and the confusion counts for each verify model
(``--verify-model``, default both: ``leg_axis`` the paper's, ``wrench`` NAO's soles; every
model judges the same replays); ``--figure PATH`` draws the counts of the first model into
PATH and of each other into ``PATH`` with ``_<model>`` before the suffix. ``--sensitivity``
reruns every replay at two other servo gains, time steps and contact softnesses, reports which
simulation verdicts flip and marks those cases "at the threshold": the simulation does not put
them clearly on one side, and agreement there is not counted. Joints are cached in
``--cache`` (default ``out/verify_vs_simulate``) so a rerun does not plan again.

Run headless::

    python examples/verify_vs_simulate.py --figure docs/verify_vs_simulate.png --sensitivity
    python examples/verify_vs_simulate.py --verify-model wrench
    python examples/verify_vs_simulate.py --verify-model wrench --double-support compliance

``--no-effort-limits`` judges without the wrench model's stance-ankle effort limits
(:mod:`slipplan.verification.effort`, on by default). ``--double-support compliance`` judges
with the wrench model's servo-compliance split of the double supports
(:mod:`slipplan.verification.compliance`); ``--double-support slide`` by that split's
estimated slide of the trailing sole (:mod:`slipplan.verification.slide`; the tables
then give the longest estimated slide beside the worst utilisation).
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import sys
from collections.abc import Sequence, Set
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from slipplan.errors import ParameterError, SlipplanError
from slipplan.motion.trajectory import JointTrajectory
from slipplan.planner.result import Plan
from slipplan.verification.simulate import ContactSettings, SimReport, simulate
from slipplan.verification.verify import verify

ROOT = Path(__file__).resolve().parents[1]
#: slipplan's plans: problem file stem (planned at the file's own mu).
PLANS = ("flat_carpet", "flat_wood", "flat_ice")
#: placo's walks: name -> (step length m, single support s, double support s).
PLACO = {"placo 4cm": (0.04, 0.5, 0.25), "placo 8cm": (0.08, 0.4, 0.2)}
PLACO_MUS = (0.5, 0.25, 0.1)
CONTROL_MU = 2.0
#: The sensitivity study: name -> settings (the default, then two values of each knob).
_BASE = ContactSettings()
SETTINGS = {
    "default": _BASE,
    "gains x0.5": dataclasses.replace(
        _BASE, kp_nm_per_rad=0.5 * _BASE.kp_nm_per_rad, kd_nms_per_rad=0.5 * _BASE.kd_nms_per_rad
    ),
    "gains x2": dataclasses.replace(
        _BASE, kp_nm_per_rad=2.0 * _BASE.kp_nm_per_rad, kd_nms_per_rad=2.0 * _BASE.kd_nms_per_rad
    ),
    "dt 0.5 ms": dataclasses.replace(_BASE, timestep_s=0.5e-3),
    "dt 2 ms": dataclasses.replace(_BASE, timestep_s=2e-3),
    "contact x0.5": dataclasses.replace(_BASE, solref_timeconst_s=0.5 * _BASE.solref_timeconst_s),
    "contact x2": dataclasses.replace(_BASE, solref_timeconst_s=2.0 * _BASE.solref_timeconst_s),
}


@dataclass
class Walk:
    """One joint trajectory and the floors it is judged on."""

    name: str
    trajectory: JointTrajectory
    plan: Plan | None
    mus: tuple[float, ...]


@dataclass(frozen=True)
class Row:
    """One walk on one floor, judged by verify and by the simulation."""

    walk: str
    mu: float
    #: model -> (verdict, worst utilisation[, longest estimated slide m])
    verdicts: dict[str, tuple[str, float] | tuple[str, float, float]]
    sim_verdict: str
    slide_m: float
    shift_m: float
    noise_floor_m: float
    excess_slide_m: float
    ratio_single_p95: float
    ratio_single_max: float
    cone_edge_share: float
    cop_near_edge_share: float
    torque_ratio_max: float
    com_error_max_m: float

    def verify_slips(self, model: str) -> bool:
        """verify does not pass the walk (a foot slips, or tips under the wrench model)."""
        return self.verdicts[model][0] != "verified"

    @property
    def sim_slips(self) -> bool:
        """The simulation says the walk slips or falls (torque limits aside)."""
        return self.sim_verdict in ("slips", "falls")


def _walks(cache: Path, only: Sequence[str] | None = None) -> list[Walk]:
    """Plan / generate every walk (or those named in ``only``) and its joints, or read them
    from ``cache``."""
    from slipplan.motion.ik import to_joints

    out = []
    for stem in PLANS:
        if only and stem not in only:
            continue
        folder = cache / stem
        if not (folder / "joints.csv").is_file():
            from slipplan.pipeline import run

            print(f"planning {stem} ...", file=sys.stderr)
            run(ROOT / "problems" / f"{stem}.toml", folder, force=True)
        plan = Plan.from_json(folder / "plan.json")
        mu = min(f.mu for f in plan.footholds)
        mus = tuple(dict.fromkeys((mu, round(0.5 * mu, 3), 0.1)))
        out.append(Walk(stem, JointTrajectory.from_csv(folder / "joints.csv"), plan, mus))
    for name, (step, single, double) in PLACO.items():
        if only and name not in only:
            continue
        folder = cache / name.replace(" ", "_")
        if not (folder / "joints.csv").is_file():
            from slipplan.motion.ik_walk import WalkSpec, placo_walk_targets

            print(f"generating {name} ...", file=sys.stderr)
            folder.mkdir(parents=True, exist_ok=True)
            targets = placo_walk_targets(WalkSpec(name, step, 4, single, double))
            to_joints(targets).to_csv(folder / "joints.csv", force=True)
        out.append(Walk(name, JointTrajectory.from_csv(folder / "joints.csv"), None, PLACO_MUS))
    return out


def _verify(
    walk: Walk,
    mu: float,
    model: str,
    double_support: str = "friction_optimal",
    effort_limits: bool = True,
) -> tuple[str, float] | tuple[str, float, float]:
    kwargs: dict[str, Any] = {}
    if double_support != "friction_optimal":
        kwargs["double_support"] = double_support
    if not effort_limits and model == "wrench":
        kwargs["effort_limits"] = False
    if "model" in inspect.signature(verify).parameters:
        kwargs["model"] = model
    elif model != "leg_axis":
        raise ParameterError("--verify-model", model, "leg_axis (this verify has no other model)")
    anchor = (0.0, 0.05)
    if walk.plan is not None:
        left = next(f for f in walk.plan.footholds if f.side == "left")
        anchor = (float(left.position_m[0]), float(left.position_m[1]))
    report = verify(walk.trajectory, float(mu), anchor_xy_m=anchor, **kwargs)
    verdict = getattr(report, "verdict", "verified" if report.verified else "slip")
    slide = getattr(report, "slide_m", None)
    if slide is not None:  # double_support="slide": the longest estimated slide, m
        return str(verdict), float(report.max_utilisation), float(np.nanmax(slide, initial=0.0))
    return str(verdict), float(report.max_utilisation)


def _simulate(walk: Walk, mu: float, settings: ContactSettings, control: SimReport) -> SimReport:
    report = simulate(walk.trajectory, float(mu), plan=walk.plan, control_mu=None,
                      settings=settings)  # fmt: skip
    return dataclasses.replace(report, control=control.metrics, control_mu=CONTROL_MU)


def _replays(path: Path | None) -> dict[str, dict[tuple[str, float], dict]]:
    """The rows of an earlier ``--json`` output by setting and (walk, mu)."""
    if path is None:
        return {}
    data = json.loads(path.read_text(encoding="utf-8"))
    return {name: {(r["walk"], r["mu"]): r for r in rows} for name, rows in data.items()}


def judge(
    walks: Sequence[Walk],
    settings: ContactSettings,
    verify_models: Sequence[str],
    replays: dict[tuple[str, float], dict] | None = None,
    double_support: str = "friction_optimal",
    effort_limits: bool = True,
) -> list[Row]:
    """Every walk on every floor, judged by verify (its wrench model's ``double_support``)
    and by the simulation (or with the simulation's figures of ``replays``, an earlier run's
    rows)."""
    rows = []
    for walk in walks:
        if replays is not None:
            for mu in walk.mus:
                old = dict(replays[(walk.name, float(mu))])
                old["verdicts"] = {
                    m: _verify(walk, mu, m, double_support, effort_limits) for m in verify_models
                }
                rows.append(Row(**old))
            continue
        control = simulate(
            walk.trajectory, CONTROL_MU, plan=walk.plan, control_mu=None, settings=settings
        )
        for mu in walk.mus:
            verdicts = {
                m: _verify(walk, mu, m, double_support, effort_limits) for m in verify_models
            }
            sim = _simulate(walk, mu, settings, control)
            m = sim.metrics
            rows.append(
                Row(
                    walk=walk.name,
                    mu=float(mu),
                    verdicts=verdicts,
                    sim_verdict=sim.verdict,
                    slide_m=m.max_slide_m,
                    shift_m=m.max_shift_m,
                    noise_floor_m=sim.noise_floor_m,
                    excess_slide_m=sim.max_excess_slide_m,
                    ratio_single_p95=float(np.nanmax(m.ratio_single_p95)),
                    ratio_single_max=float(np.nanmax(m.ratio_single)),
                    cone_edge_share=float(np.nanmax(m.cone_edge_share)),
                    cop_near_edge_share=float(np.nanmax(m.cop_near_edge_share)),
                    torque_ratio_max=max(m.torque_ratio.values()),
                    com_error_max_m=m.com_error_max_m,
                )
            )
            said = ", ".join(f"{m} {v[0]}" for m, v in verdicts.items())
            print(f"{walk.name} mu {mu:g}: verify {said}, simulation {sim.verdict}",
                  file=sys.stderr)  # fmt: skip
    return rows


def _agree(row: Row, model: str, unclear: Set[tuple[str, float]]) -> str:
    if (row.walk, row.mu) in unclear:
        return "at the threshold"
    return "yes" if row.verify_slips(model) == row.sim_slips else "**no**"


def _verdict_cells(verdict: Sequence) -> str:  # type: ignore[type-arg]
    """verify's verdict and worst utilisation (and its longest estimated slide, mm)."""
    text = f"{verdict[0]} | {verdict[1]:.2f}"
    return text + (f", slide {verdict[2] * 1e3:.2f} mm" if len(verdict) > 2 else "")


def markdown_table(
    rows: Sequence[Row], verify_model: str, unclear: Set[tuple[str, float]] = frozenset()
) -> str:
    """The rows as a Markdown table (mm, ratios)."""
    lines = [
        f"| walk | mu | verify ({verify_model}) | worst utilisation | simulation | slide mm "
        "| sole shift mm | noise floor mm | beyond it mm | single-support \\|Ft\\|/Fn p95 / max "
        "| at the cone's edge | CoP within 5 mm of a sole edge | peak torque / limit | agree |",
        "| --- | ---: | --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: "
        "| --- |",
    ]
    for r in rows:
        agree = _agree(r, verify_model, unclear)
        lines.append(
            f"| {r.walk} | {r.mu:g} | {_verdict_cells(r.verdicts[verify_model])} | "
            f"{r.sim_verdict} | {r.slide_m * 1e3:.2f} | {r.shift_m * 1e3:.2f} | "
            f"{r.noise_floor_m * 1e3:.2f} | "
            f"{r.excess_slide_m * 1e3:+.2f} | {r.ratio_single_p95:.3f} / "
            f"{r.ratio_single_max:.3f} | {100 * r.cone_edge_share:.1f} % | "
            f"{100 * r.cop_near_edge_share:.1f} % | "
            f"{r.torque_ratio_max:.2f} | {agree} |"
        )
    return "\n".join(lines)


def compact_table(
    rows: Sequence[Row], verify_model: str, unclear: Set[tuple[str, float]] = frozenset()
) -> str:
    """The verdicts of one model beside the simulation's main figures."""
    lines = [
        f"| walk | mu | verify ({verify_model}) | worst utilisation | simulation "
        "| beyond the noise floor mm | CoP within 5 mm of a sole edge | agree |",
        "| --- | ---: | --- | ---: | --- | ---: | ---: | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r.walk} | {r.mu:g} | {_verdict_cells(r.verdicts[verify_model])} | "
            f"{r.sim_verdict} | "
            f"{r.excess_slide_m * 1e3:+.2f} | {100 * r.cop_near_edge_share:.1f} % | "
            f"{_agree(r, verify_model, unclear)} |"
        )
    return "\n".join(lines)


def confusion(rows: Sequence[Row], model: str) -> np.ndarray:
    """Counts [verify verified / slip or tip] x [simulation no slip / slips / falls]."""
    counts = np.zeros((2, 3), dtype=int)
    for r in rows:
        col = {"slips": 1, "falls": 2}.get(r.sim_verdict, 0)
        counts[int(r.verify_slips(model)), col] += 1
    return counts


def confusion_figure(counts: np.ndarray, verify_model: str):  # type: ignore[no-untyped-def]
    """The confusion counts as an annotated matrix."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5, 3.2), layout="constrained")
    ax = fig.subplots()
    ax.imshow(counts, cmap="Blues", vmin=0)
    for (i, j), n in np.ndenumerate(counts):
        ax.text(j, i, str(n), ha="center", va="center", fontsize=14,
                color="white" if n > counts.max() / 2 else "black")  # fmt: skip
    ax.set_xticks(range(3), ["walks\n(no slip)", "slips", "falls"])
    ax.set_yticks(range(2), ["verified", "slip\n(or tip)"])
    ax.set_xlabel("MuJoCo replay")
    ax.set_ylabel(f"verify ({verify_model})")
    ax.set_title(f"verify vs simulation: {int(counts.sum())} walk x floor cases")
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    """Build the labelled set, print the tables and the counts; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--verify-model", nargs="+", default=["leg_axis", "wrench"],
                        help="verify(model=...), one or more")  # fmt: skip
    parser.add_argument("--cache", type=Path, default=Path("out/verify_vs_simulate"))
    parser.add_argument("--figure", type=Path, help="write the confusion-count figures (PNG)")
    parser.add_argument("--json", type=Path, help="write the rows as JSON")
    parser.add_argument(
        "--sensitivity", action="store_true",
        help="rerun at two other servo gains, time steps and contact softnesses",
    )  # fmt: skip
    parser.add_argument("--walks", nargs="*", help="only these walks (names as in the table)")
    parser.add_argument(
        "--double-support", choices=("friction_optimal", "compliance", "slide"),
        default="friction_optimal", help="verify(double_support=...) of the wrench model",
    )  # fmt: skip
    parser.add_argument(
        "--no-effort-limits", dest="effort_limits", action="store_false",
        help="verify(effort_limits=False): the wrench model without the stance ankles' limits",
    )  # fmt: skip
    parser.add_argument(
        "--replays", type=Path,
        help="take the simulation's figures from this earlier --json output (verify only)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    models = list(dict.fromkeys(args.verify_model))
    try:
        walks = _walks(args.cache, args.walks)
        replays = _replays(args.replays)
        rows = judge(
            walks,
            SETTINGS["default"],
            models,
            replays.get("default"),
            args.double_support,
            args.effort_limits,
        )
        results = {"default": [dataclasses.asdict(r) for r in rows]}
        unclear: set[tuple[str, float]] = set()
        if args.sensitivity:
            lines = [
                "| setting | verdicts that flip (walk, mu: default -> this) | largest "
                "change of the slide beyond the noise floor mm |",
                "| --- | --- | ---: |",
            ]
            for name, settings in SETTINGS.items():
                if name == "default":
                    continue
                other = judge(walks, settings, models[:1], replays.get(name))
                results[name] = [dataclasses.asdict(r) for r in other]
                flipped = [(a, b) for a, b in zip(rows, other, strict=True)
                           if a.sim_slips != b.sim_slips]  # fmt: skip
                unclear |= {(a.walk, a.mu) for a, _ in flipped}
                flips = [
                    f"{a.walk} {a.mu:g}: {a.sim_verdict} -> {b.sim_verdict} "
                    f"({b.excess_slide_m * 1e3:+.2f} mm)"
                    for a, b in flipped
                ]
                change = max(abs(a.excess_slide_m - b.excess_slide_m)
                             for a, b in zip(rows, other, strict=True))  # fmt: skip
                lines.append(f"| {name} | {'; '.join(flips) or 'none'} | {change * 1e3:.2f} |")
            print("\n".join(lines) + "\n")
        for k, model in enumerate(models):
            table = markdown_table if k == 0 else compact_table
            print(table(rows, model, unclear))
            counts = confusion(rows, model)
            clear = [r for r in rows if (r.walk, r.mu) not in unclear]
            agree = sum(r.verify_slips(model) == r.sim_slips for r in clear)
            print(f"\n{model}: agrees on {agree} of the {len(clear)} cases the simulation puts "
                  f"clearly on one side ({len(rows)} in all); confusion [verify verified/slip "
                  f"or tip] x [simulation no slip/slips/falls]:\n{counts}\n")  # fmt: skip
            if args.figure:
                path = args.figure if k == 0 else args.figure.with_name(
                    f"{args.figure.stem}_{model}{args.figure.suffix}")  # fmt: skip
                confusion_figure(counts, model).savefig(path, dpi=110)
        if args.json:
            args.json.write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    except SlipplanError as exc:
        print(f"verify_vs_simulate: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
