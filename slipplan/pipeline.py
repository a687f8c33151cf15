"""The whole job: problem -> plan -> NAO joint trajectory -> verified outputs.

:func:`run` chains the planner (:func:`slipplan.planner.result`), the gait targets
(:func:`slipplan.motion.targets.targets_from_plan`), the whole-body inverse kinematics
(:func:`slipplan.motion.ik.to_joints`) and the verification from the joint angles alone
(:func:`slipplan.verification.verify.verify`, with the contact model that matches the
plan's: :func:`verification_model`), and writes every output into one folder:

=====================  ==========================================================
``plan.json``          the plan (COM, footholds, forces, margins, solver record)
``side.png`` ...       the plan's figures (side view, top view, utilisation)
``joints.csv``         time (s), then one column per NAOqi joint (rad), contacts
``joints_naoqi.json``  ``ALMotion.angleInterpolation`` names / angleLists / timeLists
``verification.json``  per-sample, per-contact verification figures and the verdict
``verification.png``   friction utilisation and angle margin over time, from the joints
``summary.txt``        a short text summary of every stage
``sim.json``           with ``simulate=True``: the MuJoCo replay's figures and verdict
``sim.png``            with ``simulate=True``: its slides, force ratios and torques
``walk.gif``           with ``animate=True``: the robot walking (``plots.walk``)
=====================  ==========================================================

Every argument is checked before any work. The outputs are written into a temporary folder
beside the output folder and moved into place only when the run has finished (a slip found by
the verification is a finished run): a run that fails leaves nothing behind and an earlier
folder untouched. An existing, non-empty output folder is refused unless ``force`` is set, and
``force`` replaces it whole (no file of the earlier run survives beside the new ones) only
when it holds nothing but files a run writes, so nothing a user wrote is ever lost.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from slipplan._io import save_figure, write_text
from slipplan.errors import ParameterError
from slipplan.limits import MAX_CLEARANCE_M, MAX_RATE_HZ
from slipplan.motion.targets import GaitTargets
from slipplan.motion.trajectory import JointTrajectory
from slipplan.planner.result import Plan
from slipplan.plots.walk import animate_walk
from slipplan.problem import Problem, load_problem
from slipplan.verification.anchor import verification_anchor_m
from slipplan.verification.simulate.report import SimReport
from slipplan.verification.verify import VerificationReport

__all__ = [
    "OUTPUT_FILES",
    "REPLACEABLE",
    "SIM_OUTPUT_FILES",
    "RunResult",
    "check_run_arguments",
    "default_problem",
    "default_problem_path",
    "run",
    "verification_model",
]

#: The files :func:`run` writes (the plan's figures are listed by :func:`_plan_figures`).
OUTPUT_FILES = (
    "plan.json",
    "side.png",
    "top.png",
    "utilisation.png",
    "joints.csv",
    "joints_naoqi.json",
    "verification.json",
    "verification.png",
    "summary.txt",
)
#: The files :func:`run` adds with ``simulate=True``.
SIM_OUTPUT_FILES = ("sim.json", "sim.png")
#: The animation :func:`run` writes with ``animate=True``.
ANIMATION_FILE = "walk.gif"

#: Files an earlier run may leave in a folder that ``force`` replaces: the outputs, and the
#: marker and error note a batch writes beside them (anything else is a user's file).
REPLACEABLE = frozenset(
    (*OUTPUT_FILES, *SIM_OUTPUT_FILES, ANIMATION_FILE, "done.json", "error.txt")
)

#: ``progress(stage, seconds)`` is called after each stage with its wall time (s).
Progress = Callable[[str, float], None]


@dataclass(frozen=True, eq=False)
class RunResult:
    """Everything one run produced.

    Attributes:
        problem: The problem that was solved.
        plan: The re-checked plan.
        targets: COM, sole and trunk targets sampled for the IK.
        trajectory: NAO joint trajectory (NAOqi names, rad).
        report: Verification of the trajectory from its joint angles alone.
        outputs: Output name -> path.
        timings_s: Stage -> wall time (s): ``plan``, ``targets``, ``ik``, ``verify``, ``write``
            (and ``simulate``).
        sim: The MuJoCo replay's report when the run simulated, else None.
    """

    problem: Problem
    plan: Plan
    targets: GaitTargets
    trajectory: JointTrajectory
    report: VerificationReport
    outputs: dict[str, Path] = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)
    sim: SimReport | None = None

    @property
    def verified(self) -> bool:
        """No foot slips at any sample of the joint trajectory."""
        return self.report.verified

    @property
    def simulation(self) -> str:
        """The simulation's verdict (``walks``, ``slips``, ...), or ``""`` when not simulated."""
        return "" if self.sim is None else str(self.sim.verdict)

    @property
    def status(self) -> str:
        """``"verified"`` or ``"slipped"``."""
        return "verified" if self.verified else "slipped"

    def summary(self) -> str:
        """A few lines of text: the problem, each stage and the verdict."""
        plan = self.plan
        steps = plan.step_lengths_m()
        longest = float(steps.max()) if steps.size else 0.0
        err = {task: float(e.max()) for task, e in self.trajectory.tracking_errors.items()}
        sole_m = max(err.get("left_sole_position", 0.0), err.get("right_sole_position", 0.0))
        sole_rad = max(
            err.get("left_sole_orientation", 0.0), err.get("right_sole_orientation", 0.0)
        )
        lines = [
            f"problem: {self.problem.name}"
            + (f" ({self.problem.source})" if self.problem.source else ""),
            f"plan: {plan.status}, {plan.iterations} iterations, {len(steps)} steps "
            f"(longest {longest * 1e3:.1f} mm), {plan.duration_s:.2f} s, "
            f"planned max utilisation {plan.max_utilisation:.3f}, required mu "
            f"{plan.required_mu:.3f} ({plan.model} model); goal "
            + ("reached" if plan.goal_reached else "NOT reached")
            + f" (final COM {plan.goal_error_m * 1e3:.1f} mm from it, tolerance "
            f"{plan.goal_tolerance_m * 1e3:.1f} mm)",
            f"joints: {self.trajectory.n_samples} samples of {len(self.trajectory.joint_names)} "
            f"NAOqi joints; largest IK tracking errors: COM {err.get('com', 0.0) * 1e3:.3f} mm, "
            f"soles {sole_m * 1e3:.3f} mm and {sole_rad * 1e3:.2f} mrad, trunk "
            f"{err.get('trunk_orientation', 0.0) * 1e3:.1f} mrad",
            self.report.summary(),
            *([self.sim.summary()] if self.sim is not None else []),
            "timings: " + ", ".join(f"{k} {v:.3f} s" for k, v in self.timings_s.items()),
        ]
        return "\n".join(lines) + "\n"


def default_problem_path() -> Path:
    """The built-in default problem: a few steps on level wood (mu 0.5)."""
    return Path(str(resources.files("slipplan") / "data" / "default_wood.toml"))


def default_problem() -> Problem:
    """Load :func:`default_problem_path`."""
    return load_problem(default_problem_path())


def run(
    problem: Problem | str | Path | None,
    out_dir: str | Path,
    *,
    force: bool = False,
    rate_hz: float = 100.0,
    clearance_m: float = 0.02,
    progress: Progress | None = None,
    warm_start: Plan | None = None,
    simulate: bool = False,
    animate: bool = False,
    figures: bool = True,
) -> RunResult:
    """Plan, map to NAO joints, verify from the joint angles, and write the outputs.

    Args:
        problem: A :class:`~slipplan.problem.Problem`, a TOML problem file, or ``None`` for
            the built-in default (:func:`default_problem_path`).
        out_dir: Output folder: absent (created with its parents), empty or (with ``force``)
            an earlier run's.
        force: Replace an earlier run's output folder whole.
        rate_hz: Sampling rate of the joint trajectory (Hz), from
            :data:`slipplan.motion.ik.MIN_RATE_HZ` (50) to :data:`MAX_RATE_HZ`.
        clearance_m: Swing-foot clearance over the terrain (m), in [0, :data:`MAX_CLEARANCE_M`].
        progress: Called as ``progress(stage, seconds)`` after each stage.
        warm_start: An earlier plan of a problem of the same structure, to warm-start the NLP.
        simulate: Also replay the joints in MuJoCo on the problem's floor
            (:func:`slipplan.verification.simulate.simulate`, defaults; needs the ``sim``
            extra) and write ``sim.json`` and ``sim.png``.
        animate: Also write :data:`ANIMATION_FILE`, the robot walking
            (:func:`~slipplan.plots.walk.animate_walk`).
        figures: Write the PNG figures (False: the data files only, as the atlas does).

    Returns:
        A :class:`RunResult`; ``result.verified`` tells whether the joints stick throughout.

    Raises:
        ParameterError: A bad argument (see :func:`check_run_arguments`), checked first.
        OutputExists: ``out_dir`` holds files and ``force`` is not set.
        OutputError: The outputs cannot be written (permissions, read-only file system...).
        ProblemFileError: The problem file is bad.
        PlanInfeasible, SolverFailed: No plan. IKFailed: the plan cannot be tracked by NAO.
            After any error nothing is written and an earlier ``out_dir`` is unchanged.
        MissingExtra: ``simulate`` without ``mujoco`` installed (checked before planning).
    """
    from slipplan._io import output_folder
    from slipplan.motion.ik import to_joints
    from slipplan.motion.targets import targets_from_plan
    from slipplan.planner import plan as make_plan
    from slipplan.verification.surface import Surface
    from slipplan.verification.verify import verify

    final = check_run_arguments(out_dir, force=force, rate_hz=rate_hz, clearance_m=clearance_m)
    if simulate:
        from slipplan.verification.simulate import require_mujoco

        require_mujoco()
    if problem is None:
        problem = default_problem()
    elif not isinstance(problem, Problem):
        problem = load_problem(problem)
    if warm_start is not None and not isinstance(warm_start, Plan):
        raise ParameterError("warm_start", warm_start, "a Plan or None")
    timings: dict[str, float] = {}
    written: dict[str, str] = {}

    def stage(name: str, started: float) -> None:
        timings[name] = time.perf_counter() - started
        if progress is not None:
            progress(name, timings[name])

    with output_folder("out_dir", final, force=force, replaceable=REPLACEABLE) as out:
        t = time.perf_counter()
        planned = make_plan(problem, warm_start=warm_start)
        stage("plan", t)
        written.update(_write_plan(planned, out, figures, final))

        t = time.perf_counter()
        targets = targets_from_plan(
            planned, rate_hz=rate_hz, terrain=problem.terrain, clearance_m=clearance_m
        )
        stage("targets", t)

        t = time.perf_counter()
        trajectory = to_joints(targets)
        stage("ik", t)
        trajectory.to_csv(out / "joints.csv")
        trajectory.to_naoqi_json(out / "joints_naoqi.json")
        written.update({"joints.csv": "joints.csv", "joints_naoqi.json": "joints_naoqi.json"})

        t = time.perf_counter()
        anchor = verification_anchor_m(planned, trajectory.contacts)
        report = verify(
            trajectory,
            Surface(problem.terrain, problem.friction),
            anchor_xy_m=anchor[:2],
            model=verification_model(problem),
        )
        stage("verify", t)

        t = time.perf_counter()
        report.to_json(out / "verification.json")
        written["verification.json"] = "verification.json"
        if figures:
            from slipplan.plots.verify import utilisation_figure

            save_figure(utilisation_figure(report, name=problem.name), out / "verification.png")
            written["verification.png"] = "verification.png"
        stage("write", t)
        if animate:
            t = time.perf_counter()
            animate_walk(trajectory, report, planned, out / ANIMATION_FILE, anchor_xy_m=anchor[:2])
            written[ANIMATION_FILE] = ANIMATION_FILE
            stage("animate", t)

        sim = None
        if simulate:
            from slipplan.verification.simulate import simulate as simulate_joints

            t = time.perf_counter()
            sim = simulate_joints(trajectory, problem, plan=planned)
            sim.to_json(out / "sim.json")
            written["sim.json"] = "sim.json"
            if figures:
                from slipplan.plots.simulate import report_figure

                save_figure(report_figure(sim), out / "sim.png")
                written["sim.png"] = "sim.png"
            stage("simulate", t)

        outputs = {name: final / rel for name, rel in written.items()}
        outputs["summary.txt"] = final / "summary.txt"
        result = RunResult(problem, planned, targets, trajectory, report, outputs, timings, sim)
        write_text(out / "summary.txt", result.summary())
    return result


def check_run_arguments(
    out_dir: str | Path, *, force: bool, rate_hz: float, clearance_m: float
) -> Path:
    """Check the output folder and the sampling arguments of :func:`run` before any work.

    Returns:
        The output folder as a Path.

    Raises:
        ParameterError: A bad folder name, ``rate_hz`` outside [50, :data:`MAX_RATE_HZ`] Hz or
            ``clearance_m`` outside [0, :data:`MAX_CLEARANCE_M`] m.
        OutputExists: ``out_dir`` holds files and ``force`` is not set (or, with ``force``,
            files that :func:`run` did not write).
    """
    from slipplan._io import check_output_folder
    from slipplan._validate import check_scalar
    from slipplan.motion.ik import MIN_RATE_HZ

    check_scalar("rate_hz", rate_hz, MIN_RATE_HZ, MAX_RATE_HZ, unit="Hz")
    check_scalar("clearance_m", clearance_m, 0.0, MAX_CLEARANCE_M, unit="m")
    return check_output_folder("out_dir", out_dir, force=force, replaceable=REPLACEABLE)


def verification_model(problem: Problem) -> str:
    """The verification model that matches the plan's contact model: the paper's leg axis for
    ``leg_axis`` plans, NAO's sole wrench cones for ``wrench`` and ``cone`` plans (a free force
    per foot needs the soles' moments to balance the robot)."""
    return "leg_axis" if problem.model.kind == "leg_axis" else "wrench"


def _write_plan(
    planned: Plan, out: Path, figures: bool = True, final: Path | None = None
) -> dict[str, str]:
    """Write plan.json and (``figures``) the plan's figures into ``out`` (a temporary folder
    that becomes ``final``, which plan.json's problem_file is relative to); returns name ->
    file name."""
    from slipplan.plots.plan import all_figures

    planned.to_json(out / "plan.json", folder=final)
    written = {"plan.json": "plan.json"}
    if not figures:
        return written
    for stem, figure in all_figures(planned).items():
        save_figure(figure, out / f"{stem}.png")
        written[f"{stem}.png"] = f"{stem}.png"
    return written
