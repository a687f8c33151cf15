"""The documented bounds on work: every solve, IK run and output is bounded by default.

Sizes are checked before any work starts and raise :class:`~slipplan.errors.ParameterError`
naming the limit; time limits stop a running solve or IK with
:class:`~slipplan.errors.SolverFailed` / :class:`~slipplan.errors.IKFailed` naming the limit.
The shipped problems stay far inside every bound (``benchmarks/RESULTS.md`` lists their sizes
and times): the largest, ``problems/stairs_2cm.toml``, has 855 knots and about 6 900 NLP
variables.
"""

from __future__ import annotations

__all__ = [
    "DEFAULT_DIAGNOSE_TIME_S",
    "DEFAULT_IK_TIME_S",
    "DEFAULT_SOLVE_TIME_S",
    "MAX_CLEARANCE_M",
    "MAX_HESSIAN_PERTURBATION",
    "MAX_IK_SAMPLES",
    "MAX_KNOTS",
    "MAX_MU",
    "MAX_NLP_VARIABLES",
    "MAX_PHASE_S",
    "MAX_RATE_HZ",
    "MIN_KNOT_DT_S",
]

#: Most knot intervals of one NLP (all phases of all steps). Building the symbolic NLP takes
#: about 12 ms per knot and the solve grows faster; 1500 knots is 30 s of walking at the
#: default 20 ms spacing (about 40 steps).
MAX_KNOTS = 1500

#: Most decision variables of one NLP (checked after the build, before the solve).
MAX_NLP_VARIABLES = 30_000

#: Longest phase (s), fixed or the upper bound of a free one: NAO steps last about a second.
MAX_PHASE_S = 10.0

#: Smallest knot spacing (s): 5 ms resolves NAO's fastest phases several times over.
MIN_KNOT_DT_S = 0.005

#: Default wall-clock limit of one NLP solve (s), ``[solver] max_time_s``; ``"none"`` in a
#: problem file (``None`` in Python) lifts it. The shipped problems solve in under 15 s.
DEFAULT_SOLVE_TIME_S = 60.0

#: Default wall-clock limit of the elastic diagnosis of one infeasible solve (s),
#: ``[solver] diagnose_time_s`` (:mod:`slipplan.planner.diagnose`: its build and both of its
#: re-solves, on top of the solve that proved the problem infeasible). Steep ice under the
#: leg-axis model is diagnosed in about 16 s here under load 5 (the elastic build 4.7 s, its two
#: re-solves 5.0 and 6.5 s); a diagnosis that runs out of it reports the
#: solver's last iterate instead.
DEFAULT_DIAGNOSE_TIME_S = 30.0

#: Most samples of one whole-body IK run (about 20 minutes of walking at 100 Hz).
MAX_IK_SAMPLES = 120_000

#: Default wall-clock limit of one whole-body IK run (s); about 1 ms per sample is typical.
DEFAULT_IK_TIME_S = 300.0

#: Highest joint-trajectory rate (Hz): NAO's motion loop runs at 100 Hz; 1 kHz is ten times it.
MAX_RATE_HZ = 1000.0

#: Highest swing-foot clearance (m): beyond about 5 cm NAO cannot lift a sole over the terrain
#: while the stance leg holds the planned COM (the IK fails).
MAX_CLEARANCE_M = 0.05

#: Highest friction coefficient of a surface: measured coefficients stay below about 2
#: (rubber on dry concrete); beyond 10 the cone constraint loses all meaning and its scaling
#: stalls the solver (mu = 1e9 ran into the time limit).
MAX_MU = 10.0

#: The largest Hessian regularisation IPOPT's inertia correction may add, in the planner's solves
#: (:mod:`slipplan.planner.solve`) and in the elastic diagnosis's
#: (:mod:`slipplan.planner.diagnose`): IPOPT's ``max_hessian_perturbation``, default 1e20; beyond it
#: IPOPT gives the iteration to its restoration phase. IPOPT checks ``max_time_s`` only between
#: iterations, and on problems that drive the regularisation up one iteration grows to minutes
#: (MUMPS refactorising an ill-conditioned KKT matrix, reallocating its memory). A 20 deg plane of
#: carpet with an ice strip across the path (past the precheck, which looks at the start and the
#: goal) reached 10^6.3: one iteration of 96 s, 110 s against the 60 s limit; capped, 60.1 s, the
#: longest iteration 3.2 s (steep ice past the precheck: 77.9 s and 27 s uncapped, 60.3 s and 11 s
#: capped). The shipped problems peak at 10^4.2 (mixed_ice_patch), so their plans do not change
#: (``benchmarks/bench_time_bound.py``, RESULTS.md).
MAX_HESSIAN_PERTURBATION = 1e5
