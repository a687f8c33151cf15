"""slipplan: friction-aware gait planning for the NAO humanoid robot."""

from slipplan.errors import (
    DataFileError,
    IKFailed,
    NoSafeStep,
    OutputExists,
    ParameterError,
    PlanInfeasible,
    ProblemFileError,
    SlipplanError,
    SolverFailed,
)
from slipplan.robot import RobotParams

__version__ = "0.1.0"

__all__ = [
    "DataFileError",
    "IKFailed",
    "NoSafeStep",
    "OutputExists",
    "ParameterError",
    "PlanInfeasible",
    "ProblemFileError",
    "RobotParams",
    "SlipplanError",
    "SolverFailed",
    "__version__",
]
