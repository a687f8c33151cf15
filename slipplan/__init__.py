"""slipplan: friction-aware gait planning for the NAO humanoid robot.

The verbs, in the order of the pipeline (SI units throughout: m, s, rad, N, kg; world frame x
forward, y left, z up, gravity along -z):

* the paper's model: :func:`classify_contact` (eq. 1-6), :func:`check_stance` (eq. 7-15),
  :func:`region_map` and :func:`critical_mu` (Algorithm 1, Figure 6), :func:`max_safe_step`;
* planning: :func:`load_problem` -> :class:`Problem` -> :func:`plan` -> :class:`Plan`;
* joints: :func:`targets_from_plan` -> :class:`GaitTargets` -> :func:`to_joints` ->
  :class:`JointTrajectory` (NAOqi joint names, rad);
* verification from the joint angles alone: :func:`verify` -> :class:`VerificationReport`;
* physics ground truth (MuJoCo, the ``sim`` extra): :func:`simulate` -> :class:`SimReport`;
* all of it at once: :func:`run` -> :class:`RunResult`; many at once: :func:`run_batch`.

placo is imported only when :func:`to_joints` runs; pinocchio only when a NAO model is loaded;
mujoco only when :func:`simulate` runs.
"""

import importlib
from typing import TYPE_CHECKING, Any

from slipplan._version import __version__
from slipplan.errors import (
    DataFileError,
    IKFailed,
    MissingExtra,
    NoSafeStep,
    OutputError,
    OutputExists,
    OutputLocked,
    ParameterError,
    PlanInfeasible,
    ProblemFileError,
    SlipplanError,
    SolverFailed,
)

if TYPE_CHECKING:
    from slipplan.batch import BatchSummary, Job, expand_sweep, run_batch
    from slipplan.model.contact import ContactClassification, ContactState, classify_contact
    from slipplan.model.critical_mu import CriticalMu, critical_mu
    from slipplan.model.oscillator import OscillatorResult, simulate_oscillator
    from slipplan.model.regions import Region, RegionMap, region_map
    from slipplan.model.robot import RobotParams
    from slipplan.model.safestep import SURFACES, SafeStep, max_safe_step, surface_table
    from slipplan.model.stance import StanceCheck, check_stance
    from slipplan.motion.ik import to_joints
    from slipplan.motion.targets import GaitTargets, targets_from_plan
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.pipeline import RunResult, run
    from slipplan.planner import plan
    from slipplan.planner.result import Foothold, Plan
    from slipplan.problem import Problem, load_problem
    from slipplan.robots import load_nao, nao_urdf_path
    from slipplan.verification.simulate import SimReport, simulate
    from slipplan.verification.verify import VerificationReport, verify

#: The public names imported on first use (PEP 562), so that ``import slipplan`` (and every
#: command through it) does not load the batch engine, the IK, the simulation and their
#: dependencies before they are needed: ``slipplan plan`` imports the planner only.
_LAZY = {
    "BatchSummary": "slipplan.batch",
    "ContactClassification": "slipplan.model.contact",
    "ContactState": "slipplan.model.contact",
    "CriticalMu": "slipplan.model.critical_mu",
    "Foothold": "slipplan.planner.result",
    "GaitTargets": "slipplan.motion.targets",
    "Job": "slipplan.batch",
    "JointTrajectory": "slipplan.motion.trajectory",
    "OscillatorResult": "slipplan.model.oscillator",
    "Plan": "slipplan.planner.result",
    "Problem": "slipplan.problem",
    "Region": "slipplan.model.regions",
    "RegionMap": "slipplan.model.regions",
    "RobotParams": "slipplan.model.robot",
    "RunResult": "slipplan.pipeline",
    "SURFACES": "slipplan.model.safestep",
    "SafeStep": "slipplan.model.safestep",
    "SimReport": "slipplan.verification.simulate",
    "StanceCheck": "slipplan.model.stance",
    "VerificationReport": "slipplan.verification.verify",
    "check_stance": "slipplan.model.stance",
    "classify_contact": "slipplan.model.contact",
    "critical_mu": "slipplan.model.critical_mu",
    "expand_sweep": "slipplan.batch",
    "load_nao": "slipplan.robots",
    "load_problem": "slipplan.problem",
    "max_safe_step": "slipplan.model.safestep",
    "nao_urdf_path": "slipplan.robots",
    "plan": "slipplan.planner",
    "region_map": "slipplan.model.regions",
    "run": "slipplan.pipeline",
    "run_batch": "slipplan.batch",
    "simulate": "slipplan.verification.simulate",
    "simulate_oscillator": "slipplan.model.oscillator",
    "surface_table": "slipplan.model.safestep",
    "targets_from_plan": "slipplan.motion.targets",
    "to_joints": "slipplan.motion.ik",
    "verify": "slipplan.verification.verify",
}


def __getattr__(name: str) -> Any:
    """Import a public name of :data:`_LAZY` on first use."""
    if name not in _LAZY:
        raise AttributeError(f"module 'slipplan' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "SURFACES",
    "BatchSummary",
    "ContactClassification",
    "ContactState",
    "CriticalMu",
    "DataFileError",
    "Foothold",
    "GaitTargets",
    "IKFailed",
    "Job",
    "JointTrajectory",
    "MissingExtra",
    "NoSafeStep",
    "OscillatorResult",
    "OutputError",
    "OutputExists",
    "OutputLocked",
    "ParameterError",
    "Plan",
    "PlanInfeasible",
    "Problem",
    "ProblemFileError",
    "Region",
    "RegionMap",
    "RobotParams",
    "RunResult",
    "SafeStep",
    "SimReport",
    "SlipplanError",
    "SolverFailed",
    "StanceCheck",
    "VerificationReport",
    "__version__",
    "check_stance",
    "classify_contact",
    "critical_mu",
    "expand_sweep",
    "load_nao",
    "load_problem",
    "max_safe_step",
    "nao_urdf_path",
    "plan",
    "region_map",
    "run",
    "run_batch",
    "simulate",
    "simulate_oscillator",
    "surface_table",
    "targets_from_plan",
    "to_joints",
    "verify",
]
