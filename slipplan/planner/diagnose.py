"""Why a problem is infeasible: an elastic re-solve that names the constraint blocks whose
slack is needed (:func:`diagnose`; :func:`infeasible` is the hook
:func:`slipplan.planner.solve.solve` calls when the solver proves infeasibility).

When IPOPT proves a problem (locally) infeasible, its last iterate is wherever its
restoration phase stopped minimising the total violation, and the block violated most there
is usually ``dynamics`` (its rows are the cheapest to violate, a few mm/s per knot), which
says nothing about the cause. The elastic problem asks instead which *limits* must give:

* every row ``i`` of the relaxable blocks gets two slacks ``s_lo, s_hi >= 0`` (only on the
  finite sides of its bounds): ``lbg <= g_i(x) + s_lo - s_hi <= ubg``;
* one bound ``t_b >= 0`` per block on its rows' slacks (``s <= t_b``): how far that block's
  limits must move, whatever its row count (a sum over rows would favour the blocks with
  few rows, e.g. ``boundary``'s start velocity over hundreds of friction cones);
* the objective is the L1 norm of those bounds, ``sum_b w_b t_b`` with one weight per block
  (:data:`BLOCK_WEIGHTS`, 1 unless listed: every row is already dimensionless, see
  :mod:`slipplan.planner.contact_model`), plus :data:`REGULARISATION` times the plan's own
  objective (so that the elastic plan is the plan's, not any point); an L1 penalty is exact,
  so a block that need not give keeps zero slack;
* the laws of the model stay hard (:data:`HARD_BLOCKS`: ``dynamics``, ``moment``,
  ``terrain_contact``): relaxing them is an external push or a floating foot, which would
  explain every infeasibility and so diagnose none. Variable bounds (speeds, CoP boxes,
  ``rho <= mu / safety``) stay hard too.

The blocks whose slack bound exceeds :data:`SLACK_TOL` are ranked by it (the L1 optimum
may also spread a little slack over blocks whose rows are cheap to violate); the diagnosis
is the shortest
prefix of that ranking whose relaxation alone (every other row hard) solves: relaxing those
blocks, and only them, makes the problem feasible. Both solves are IPOPT
(whatever solver the plan used: the slacks break fatrop's stage structure) and share one
wall-time budget of their own (:func:`budget_s`: ``[solver] diagnose_time_s``, default
:data:`~slipplan.limits.DEFAULT_DIAGNOSE_TIME_S` = 30 s), which counts their build too: a
solve runs until the budget's deadline (IPOPT's iteration callback stops it), none starts
once it is spent, and the elastic NLP is built once for both, and once per structure: it is
kept with the structure (:func:`_elastic`), so the next infeasible problem of that structure
(another mu, slope or goal: a batch sweep's or a max-step search's trials) pays no build.
The build itself cannot be interrupted (4.7 s for steep ice's 2 264 variables under load 5
here): a budget shorter than it ends the diagnosis right after it, so the diagnosis adds at
most ``max(budget, build)`` to an infeasible solve. ``[solver] diagnose = false`` (or
:func:`no_diagnosis` around the solve) skips it: the infeasibility is raised at once, naming
the solver's last iterate.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import casadi
import numpy as np

from slipplan import limits
from slipplan.errors import PlanInfeasible
from slipplan.planner.callback import IterationCallback
from slipplan.planner.structure import Nlp, symbolic

__all__ = [
    "HARD_BLOCKS",
    "Diagnosis",
    "budget_s",
    "diagnose",
    "infeasible",
    "no_diagnosis",
]

#: Blocks that are the laws of the model, never relaxed.
HARD_BLOCKS = frozenset({"dynamics", "moment", "terrain_contact"})
#: Per-block weights of the L1 slack penalty (1 for every other block).
BLOCK_WEIGHTS: dict[str, float] = {}
#: Weight of the plan's own objective in the elastic objective (dimensionless).
REGULARISATION = 1e-6
#: A block whose largest row slack (dimensionless rows) exceeds this is needed (the
#: regularisation alone buys about 1e-7 on a feasible problem; steep ice needs 0.19 in
#: ``friction_cone``).
SLACK_TOL = 1e-4
#: A diagnosis with less than this much of its budget left (s) starts no further solve.
MIN_SOLVE_S = 0.05
#: IPOPT iterations per elastic solve.
MAX_ITER = 1000
#: IPOPT statuses of a solved elastic problem.
_SOLVED = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})

_ENABLED: contextvars.ContextVar[bool] = contextvars.ContextVar("diagnose", default=True)


@dataclass(frozen=True)
class Diagnosis:
    """What an elastic re-solve says about an infeasible NLP.

    Attributes:
        blocks: The blocks whose slack is needed, largest total slack first (empty when the
            problem needs none or the elastic solve did not converge).
        slack: Largest row slack per relaxed block of the last elastic solve (dimensionless
            rows; with :attr:`confirmed`, the solve that relaxed :attr:`blocks` alone).
        worst: Per needed block, its largest row slack and that row's label.
        confirmed: Whether the NLP with only :attr:`blocks` relaxed solved (relaxing them
            alone makes the problem feasible).
        status: IPOPT's status of the all-blocks elastic solve and of the confirmation.
        solve_s: Wall time of the diagnosis (s).
    """

    blocks: tuple[str, ...]
    slack: dict[str, float] = field(default_factory=dict)
    worst: dict[str, tuple[float, str]] = field(default_factory=dict)
    confirmed: bool = False
    status: str = ""
    solve_s: float = 0.0

    def summary(self) -> str:
        """One line: the blocks and whether relaxing them alone was confirmed."""
        if not self.blocks:
            return f"the elastic re-solve was inconclusive ({self.status})"
        names = " + ".join(self.blocks)
        where = "; ".join(
            f"{b}: largest slack {self.worst[b][0]:.3g} at {self.worst[b][1]}" for b in self.blocks
        )
        verdict = (
            f"relaxing only {names} makes it feasible"
            if self.confirmed
            else f"{names} need slack (relaxing only them did not solve)"
        )
        return f"{verdict} (elastic re-solve, {self.solve_s:.1f} s: {where})"


@contextlib.contextmanager
def no_diagnosis() -> Iterator[None]:
    """Within this context an infeasible solve raises at once, without the elastic re-solve
    (for searches that expect infeasible trials, e.g. :mod:`slipplan.planner.max_step`)."""
    token = _ENABLED.set(False)
    try:
        yield
    finally:
        _ENABLED.reset(token)


def budget_s(nlp: Nlp) -> float:
    """The diagnosis' wall time (s): the problem's ``[solver] diagnose_time_s``."""
    return float(nlp.problem.solver.diagnose_time_s)


class _Deadline(IterationCallback):
    """IPOPT's iteration callback: stops the solve once ``time.perf_counter()`` passes
    :attr:`at` (s), so that one built solver serves solves of different budgets."""

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        super().__init__("slipplan_elastic_deadline", nx, ng, np_)
        self.at = math.inf

    def iteration(self) -> bool:
        return time.perf_counter() > self.at


class _Elastic:
    """The elastic NLP of ``nlp``'s structure with every block of ``names`` relaxable, built
    once (:func:`_elastic`: once per structure, block list and tolerance); each :meth:`solve`
    takes one problem's numbers and relaxes a subset of the blocks (the other blocks' slacks
    fixed at zero, i.e. hard)."""

    def __init__(self, nlp: Nlp, names: list[str]) -> None:
        self.names = names
        structure = nlp.structure
        blocks = structure.g.block_indices()
        self.rows = np.concatenate([blocks[b] for b in names]).astype(int)
        self.owner = np.concatenate([np.full(blocks[b].size, i) for i, b in enumerate(names)])
        m, ng, nb = self.rows.size, int(np.size(nlp.lbg)), len(names)
        x, p, f, g = symbolic(structure.nlp)
        s_lo, s_hi = casadi.SX.sym("s_lo", m), casadi.SX.sym("s_hi", m)
        place = casadi.DM(casadi.Sparsity.triplet(ng, m, self.rows.tolist(), list(range(m))), 1.0)
        weights = np.array([BLOCK_WEIGHTS.get(b, 1.0) for b in names])
        # one bound t_b per block on its rows' slacks: the penalty is how far each block's
        # limits move, whatever its row count
        top = casadi.SX.sym("t", nb)
        spread = casadi.DM(casadi.Sparsity.triplet(m, nb, list(range(m)), self.owner.tolist()), 1.0)
        problem = {
            "x": casadi.vertcat(x, s_lo, s_hi, top),
            "p": p,
            "f": casadi.dot(casadi.DM(weights), top) + REGULARISATION * f,
            "g": casadi.vertcat(
                g + casadi.mtimes(place, s_lo - s_hi),
                s_lo - casadi.mtimes(spread, top),
                s_hi - casadi.mtimes(spread, top),
            ),
        }
        n = int(np.size(nlp.x0))
        self.deadline = _Deadline(n + 2 * m + nb, ng + 2 * m, int(np.size(nlp.p)))
        ipopt: dict[str, Any] = {
            "print_level": 0,
            "sb": "yes",
            "max_iter": MAX_ITER,
            "tol": nlp.problem.solver.tol,
            "linear_solver": "mumps",
            "mu_strategy": "adaptive",
            # the planner's cap (one iteration cannot run for minutes between two looks at
            # the deadline), read when the elastic NLP is built
            "max_hessian_perturbation": limits.MAX_HESSIAN_PERTURBATION,
        }
        #: The elastic solver's nlpsol options (IPOPT's under ``"ipopt"``).
        self.options: dict[str, Any] = {
            "expand": True,
            "print_time": False,
            "ipopt": ipopt,
            "iteration_callback": self.deadline,
        }
        self.solver = casadi.nlpsol("slipplan_elastic", "ipopt", problem, self.options)

    def solve(
        self, nlp: Nlp, relax: list[str], deadline: float
    ) -> tuple[str, dict[str, float], dict[str, tuple[float, str]]]:
        """Solve ``nlp`` (of the structure this was built for) with the blocks of ``relax``
        elastic until ``deadline`` (``time.perf_counter()``, s); IPOPT's status
        (``"Maximum_WallTime_Exceeded"`` when the deadline stopped it), the largest row slack
        per relaxed block and that row (slack, label)."""
        rows, owner = self.rows, self.owner
        m, nb = rows.size, len(self.names)
        on = np.array([b in relax for b in self.names])
        active = on[owner]
        g0 = np.asarray(nlp.structure.g_function(nlp.x0, nlp.p)).ravel()[rows]
        lo, hi = nlp.lbg[rows], nlp.ubg[rows]
        # start from the guess with the relaxed rows satisfied by their slacks
        lo_free, hi_free = np.isfinite(lo) & active, np.isfinite(hi) & active
        s_lo0 = np.where(lo_free, np.maximum(lo - g0, 0.0), 0.0)
        s_hi0 = np.where(hi_free, np.maximum(g0 - hi, 0.0), 0.0)
        t0 = np.array([np.max(np.maximum(s_lo0, s_hi0)[owner == i]) for i in range(nb)])
        free_lo, free_hi = np.where(lo_free, math.inf, 0.0), np.where(hi_free, math.inf, 0.0)
        self.deadline.at = deadline
        result = self.solver(
            x0=np.concatenate([nlp.x0, s_lo0, s_hi0, t0]),
            lbx=np.concatenate([nlp.lbx, np.zeros(2 * m + nb)]),
            ubx=np.concatenate([nlp.ubx, free_lo, free_hi, np.where(on, math.inf, 0.0)]),
            lbg=np.concatenate([nlp.lbg, np.full(2 * m, -math.inf)]),
            ubg=np.concatenate([nlp.ubg, np.zeros(2 * m)]),
            p=nlp.p,
        )
        status = str(self.solver.stats().get("return_status", "unknown"))
        if status == "User_Requested_Stop":
            status = "Maximum_WallTime_Exceeded"
        sol = np.asarray(result["x"]).ravel()
        n = int(np.size(nlp.x0))
        # (clipped at zero: IPOPT relaxes the bounds by about 1e-8)
        slack = np.maximum(sol[n : n + m], 0.0) + np.maximum(sol[n + m : n + 2 * m], 0.0)
        labels = nlp.structure.g.labels
        totals: dict[str, float] = {}
        worst: dict[str, tuple[float, str]] = {}
        for i, b in enumerate(self.names):
            if not on[i]:
                continue
            mine = owner == i
            totals[b] = float(slack[mine].max())
            j = int(np.flatnonzero(mine)[np.argmax(slack[mine])])
            worst[b] = (float(slack[j]), labels[int(rows[j])])
        return status, totals, worst


def _elastic(nlp: Nlp, names: list[str]) -> _Elastic:
    """The elastic NLP of ``nlp``'s structure with ``names`` relaxable: built on first use
    and kept with the structure (in its ``solvers``, so it lives as long as the structure in
    the solver cache's memory), so a later infeasible problem of the same structure (another
    mu, goal or slope) is diagnosed without a new build."""
    store: dict[tuple, _Elastic] = nlp.structure.solvers.setdefault(  # type: ignore[assignment]
        ("elastic",),
        {},  # type: ignore[arg-type]
    )
    key = (tuple(names), float(nlp.problem.solver.tol))
    if key not in store:
        store[key] = _Elastic(nlp, names)
    return store[key]


def _elastic_solve(
    nlp: Nlp, relax: list[str], max_time_s: float
) -> tuple[str, dict[str, float], dict[str, tuple[float, str]]]:
    """Solve the elastic NLP with only ``relax`` elastic (built, or taken from the
    structure), within ``max_time_s`` (s, from the end of the build); see
    :meth:`_Elastic.solve`."""
    elastic = _elastic(nlp, relax)
    return elastic.solve(nlp, relax, time.perf_counter() + max_time_s)


def diagnose(nlp: Nlp, *, max_time_s: float | None = None) -> Diagnosis:
    """The blocks of ``nlp`` whose slack an elastic re-solve needs (see the module).

    Args:
        nlp: An NLP the solver found infeasible.
        max_time_s: Wall time of both elastic solves together (s); default :func:`budget_s`.

    Returns:
        The diagnosis (``blocks`` empty when the elastic solve did not converge in time).
    """
    start = time.perf_counter()
    budget = budget_s(nlp) if max_time_s is None else float(max_time_s)
    deadline = start + budget
    names = [b for b in nlp.structure.g.names if b not in HARD_BLOCKS]

    def spent() -> float:
        return time.perf_counter() - start

    elastic = _elastic(nlp, names)
    if deadline - time.perf_counter() < MIN_SOLVE_S:
        why = f"out of time after the elastic build (solver.diagnose_time_s = {budget:g} s)"
        return Diagnosis((), {}, {}, False, why, spent())
    status, slack, worst = elastic.solve(nlp, names, deadline)
    if status not in _SOLVED:
        if status == "Maximum_WallTime_Exceeded":
            status += f" (diagnosis budget solver.diagnose_time_s = {budget:g} s)"
        return Diagnosis((), slack, {}, False, status, spent())
    ranked = sorted((b for b in names if slack[b] > SLACK_TOL), key=lambda b: -slack[b])
    if not ranked:
        return Diagnosis((), slack, {}, False, status + " (no slack needed)", spent())
    # The L1 optimum spreads some slack over blocks whose rows are cheap; the diagnosis is the
    # shortest prefix of the ranking whose relaxation alone solves.
    for count in range(1, len(ranked) + 1):
        if deadline - time.perf_counter() < MIN_SOLVE_S:
            break
        subset = ranked[:count]
        confirm, alone, where = elastic.solve(nlp, subset, deadline)
        if confirm in _SOLVED:
            return Diagnosis(
                tuple(subset),
                alone,
                {b: where[b] for b in subset},
                True,
                f"{status}; relaxing only {' + '.join(subset)}: {confirm}",
                spent(),
            )
    return Diagnosis(
        tuple(ranked),
        slack,
        {b: worst[b] for b in ranked},
        False,
        f"{status}; no prefix of the ranking confirmed within {budget:g} s",
        spent(),
    )


def infeasible(nlp: Nlp, status: str, block: str, detail: str) -> PlanInfeasible:
    """The :class:`~slipplan.errors.PlanInfeasible` of a solver-proven infeasibility:
    diagnosed by :func:`diagnose` (its first block named, all of them in ``blocks``), or as
    the solver's last iterate says when the diagnosis is off (:func:`no_diagnosis`) or
    inconclusive.

    Args:
        nlp: The infeasible NLP.
        status: The solver's status.
        block, detail: The block violated most at the solver's last iterate, and where.
    """
    if not (_ENABLED.get() and nlp.problem.solver.diagnose):
        return PlanInfeasible(status, block, detail)
    found = diagnose(nlp)
    last = f"the solver's last iterate violated {block!r}: {detail}"
    if not found.blocks:
        return PlanInfeasible(status, block, f"{detail}; {found.summary()}")
    return PlanInfeasible(
        status,
        found.blocks[0],
        f"{found.summary()}; {last}",
        blocks=found.blocks,
        slack={b: found.slack[b] for b in found.blocks},
    )
