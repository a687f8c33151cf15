"""A lean primal-dual interior-point solver for the planner's NLP on a sparse LDL^T (qdldl)
(internal): :func:`solve_fast`, ``[solver] name = "fastip"``. IPOPT stays the reference and
the fallback (:mod:`slipplan.planner.solve` runs it when this solver fails or stalls).

Why: the planner's KKT system is very sparse and banded (a few nonzeros per row, the knots
one after another); MUMPS spends about two thirds of each IPOPT iteration on it, a plain
LDL^T with a fixed AMD ordering factors it about 5x faster (issue 14).

The method (Nocedal & Wright, ch. 19; Waechter & Biegler 2006 for the safeguards):

* ``min f(x)  s.t.  lbg <= g(x) <= ubg,  lbx <= x <= ubx`` with a slack ``s`` per inequality
  row (``g(x) - s = 0``, ``lbg <= s <= ubg``), fixed variables removed, log barriers on every
  finite bound of ``v = (x, s)``;
* the Newton step of the perturbed KKT conditions in the condensed system of
  :mod:`slipplan.planner.kkt`, factored by qdldl (AMD once per structure, numeric
  refactorisation per iteration); a warm start's step first on the unregularised factor
  with its curvature tested instead of the factor's inertia (Chiang & Zavala 2016: reading
  qdldl's pivots costs a third of a factorisation); otherwise, or where the test fails,
  IPOPT's inertia correction: ``delta`` grows until the factor has ``n`` positive and ``m``
  negative pivots, so that the step descends;
* the barrier parameter by Mehrotra's predictor-corrector rule (an affine step, the centring
  ``sigma = (mu_aff / mu)^3`` and the second-order complementarity correction), kept at least
  :data:`MU_SAFEGUARD` of the infeasibility; where its line search fails, IPOPT's monotone rule
  from there on (``mu`` fixed until the barrier problem is solved to ``10 mu``, then
  ``mu <- min(0.2 mu, mu^1.5)``; :mod:`slipplan.planner.barrier`);
* fraction-to-the-boundary limits (``tau = max(0.99, 1 - mu)``) and a backtracking line
  search with IPOPT's acceptance test (sufficient decrease of the infeasibility ``|c|_1`` or
  of the barrier objective; an Armijo step on the barrier objective where nearly feasible);
* convergence by IPOPT's scaled optimality error (dual infeasibility and constraint
  violation within ``tol``, complementarity within ``compl_tol``).

It never proves infeasibility: a failure returns ``success=False`` with the reason, and the
caller runs IPOPT (restoration phase, infeasibility detection).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from slipplan.planner.barrier import (
    Bounds,
    Point,
    fraction_to_boundary,
    inf_norm,
    monotone_mu,
)
from slipplan.planner.kkt import DELTA_C, Evaluator, Kkt, functions, make_kkt

#: Share of a bound's range the starting point keeps from it (IPOPT's bound_push and
#: bound_frac, 1e-2 each); a warm start keeps 1e-8.
BOUND_PUSH, WARM_BOUND_PUSH = 1e-2, 1e-8
#: Barrier parameter of a warm start (as IPOPT's warm start in slipplan).
WARM_MU = 1e-6
#: First inertia-correcting regularisation, its growth factor and its cap (IPOPT's
#: first_hessian_perturbation and kappa_w_plus; the cap is lower than IPOPT's 1e20: past it
#: the step is too short to matter and the fallback does better).
DELTA_FIRST, DELTA_GROW, DELTA_MAX = 1e-4, 8.0, 1e10
#: Armijo constant, the backtracking factor and the most backtracks of one line search.
ARMIJO, BACKTRACK, MAX_BACKTRACKS = 1e-4, 0.5, 12
#: IPOPT's acceptance constants: gamma_theta, gamma_phi, s_phi, s_theta.
GAMMA_THETA, GAMMA_PHI, S_PHI, S_THETA = 1e-5, 1e-8, 2.3, 1.1
#: Bound-multiplier safeguard (IPOPT's kappa_sigma).
KAPPA_SIGMA = 1e10
#: Mehrotra's barrier parameter is kept at least this share of the smaller of the average
#: complementarity and the larger scaled dual / primal error: unguarded, the rule drove ``mu``
#: to 1e-7 while the iterate was still far from feasible, which then crept along the bounds
#: (flat_wood: 38 iterations unguarded, 23 with 0.1; 0.01-1 gave 23-76, see RESULTS.md).
MU_SAFEGUARD = 0.1
#: Least curvature of a step per squared length that the inertia-free test accepts. The test
#: stands in for the inertia check on warm starts only: near a local minimum the inertia is
#: right unregularised and the test only confirms it; from cold starts, steps that merely
#: passed it led rough and slope_down_10deg to stall into the IPOPT fallback (measured).
CURVATURE_MIN = 1e-8


@dataclass
class FastResult:
    """The outcome of :func:`solve_fast`: casadi's result fields and the solver's record."""

    success: bool
    status: str
    iterations: int
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    f: float
    solve_s: float


class _Solver:
    """The iteration of :func:`solve_fast` on one KKT pattern."""

    def __init__(self, K: Kkt, ev: Evaluator, lbg: np.ndarray, bounds: Bounds) -> None:
        self.K, self.ev, self.bounds = K, ev, bounds
        self.s_fixed = lbg.copy()
        self.s_fixed[K.ineq] = 0.0
        self.bottom = np.full(K.m, -DELTA_C)
        #: ``grad f + J'y`` on the free variables at the iterate (one product per iteration)
        self.base = np.zeros(K.n)

    def evaluate(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        f, grad, g = self.ev.fg(x)
        return f, grad, g[self.K.rows]

    def residual(self, pt: Point) -> np.ndarray:
        """``c = g(x) - s`` (``s`` the slack, or the equality's value)."""
        c = pt.g - self.s_fixed
        c[self.K.ineq] -= pt.v[self.K.n :]
        return c

    def error(self, pt: Point, c: np.ndarray) -> tuple[float, float, float]:
        """IPOPT's scaled dual infeasibility, the constraint violation, the complementarity
        (and :attr:`base` at ``pt``)."""
        K, n = self.K, self.K.n
        self.base = pt.grad[K.free] + K.jt @ pt.y
        z_v = self.bounds.signed(pt.z)
        r_x = self.base + z_v[:n]
        r_s = z_v[n:] - pt.y[K.ineq]
        z_sum, z_count = float(pt.z.sum()), pt.z.size
        s_d = max(100.0, (float(np.abs(pt.y).sum()) + z_sum) / max(1, K.m + z_count)) / 100.0
        s_c = max(100.0, z_sum / max(1, z_count)) / 100.0
        dual = max(inf_norm(r_x), inf_norm(r_s)) / s_d
        return dual, inf_norm(c), inf_norm(pt.complementarity()) / s_c

    def _bottom(self, sigma: np.ndarray) -> np.ndarray:
        self.bottom[self.K.ineq] = -1.0 / sigma[self.K.n :]
        return self.bottom

    def factor_unchecked(self, h: np.ndarray, sigma: np.ndarray) -> bool:
        """Factor the KKT matrix unregularised, its inertia unchecked (the step's curvature
        is tested instead: :meth:`curvature_ok`)."""
        K = self.K
        return K.refactor(K.matrix(h, sigma[: K.n], self._bottom(sigma)))

    def curvature_ok(self, h: np.ndarray, sigma: np.ndarray, dv: np.ndarray) -> bool:
        """The inertia-free test (Chiang & Zavala 2016): the step ``dv`` has positive
        curvature ``dv' (W + Sigma) dv >= CURVATURE_MIN |dv|^2`` in ``v = (x, s)``."""
        n = self.K.n
        curv = self.K.curvature(h, sigma[:n], dv[:n]) + float((sigma[n:] * dv[n:] ** 2).sum())
        return bool(np.isfinite(curv) and curv >= CURVATURE_MIN * float((dv * dv).sum()))

    def factor(self, h: np.ndarray, sigma: np.ndarray) -> bool:
        """Assemble and factor the KKT matrix with the Hessian nonzeros ``h`` (selected) and the
        barrier diagonal ``sigma``, regularised until its inertia is right; ``False`` when no
        regularisation up to :data:`DELTA_MAX` gives it."""
        K = self.K
        bottom = self._bottom(sigma)
        delta = 0.0
        while delta <= DELTA_MAX:
            if K.inertia_ok(K.matrix(h, sigma[: K.n] + delta, bottom)):
                K.delta_last = delta
                return True
            if delta == 0.0:
                delta = DELTA_FIRST if K.delta_last == 0.0 else max(1e-20, K.delta_last / 3.0)
            else:
                delta *= DELTA_GROW
        return False

    def direction(
        self, pt: Point, c: np.ndarray, sigma: np.ndarray, target: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """The Newton step ``(dv, dy, dz, dd)`` for the complementarity targets ``target`` (one
        per bound) on the current factor: ``dd`` is each bound distance's rate along ``dv``
        (uses :attr:`base`, set by :meth:`error` at ``pt``)."""
        K, b, n = self.K, self.bounds, self.K.n
        mu_d = target / pt.d
        barrier = b.signed(mu_d)
        rs_mu = barrier[n:] - pt.y[K.ineq]
        rhs_c = -c
        rhs_c[K.ineq] -= rs_mu / sigma[n:]
        sol = K.solve(np.concatenate([-(self.base + barrier[:n]), rhs_c]))
        dy = sol[n:]
        dv = np.concatenate([sol[:n], (dy[K.ineq] - rs_mu) / sigma[n:]])
        dd = b.rate(dv)
        dz = mu_d - pt.z - pt.z / pt.d * dd
        return dv, dy, dz, dd

    @staticmethod
    def step_limits(pt: Point, step: tuple[np.ndarray, ...], tau: float) -> tuple[float, float]:
        """The largest primal and dual step lengths that keep ``1 - tau`` of each distance and
        multiplier."""
        _, _, dz, dd = step
        return fraction_to_boundary(pt.d, dd, tau), fraction_to_boundary(pt.z, dz, tau)

    def mehrotra(
        self, pt: Point, c: np.ndarray, sigma: np.ndarray, tol: float, errors: tuple
    ) -> tuple:
        """The corrected step and its barrier parameter (at least :data:`MU_SAFEGUARD` times
        the smaller of the average complementarity and the larger of the scaled dual and
        primal errors ``errors``)."""
        affine = self.direction(pt, c, sigma, np.zeros(pt.z.size))
        a_p, a_d = self.step_limits(pt, affine, 1.0)
        _, _, dz, dd = affine
        mu_now = float(pt.complementarity().mean()) if pt.z.size else 0.0
        after = float(((pt.d + a_p * dd) * (pt.z + a_d * dz)).mean()) if pt.z.size else 0.0
        centring = min(1.0, (after / mu_now) ** 3) if mu_now > 0 else 0.0
        mu = max(centring * mu_now, tol / 10.0, MU_SAFEGUARD * min(mu_now, max(errors[:2])))
        return self.direction(pt, c, sigma, mu - dd * dz), mu

    def line_search(
        self, pt: Point, c: np.ndarray, step: tuple, mu: float, theta_lim: tuple[float, float]
    ) -> Point | None:
        """The accepted trial point along ``step`` (``None``: no acceptable step length)."""
        K, b, n = self.K, self.bounds, self.K.n
        dv, dy, dz, dd = step
        tau = max(0.99, 1.0 - mu)
        a_max, a_z = self.step_limits(pt, step, tau)
        theta_max, theta_min = theta_lim
        theta = float(np.abs(c).sum())
        phi = pt.f - mu * float(np.log(pt.d).sum())
        # the barrier objective's slope along dv (sums, not a threaded BLAS dot)
        slope = float((pt.grad[K.free] * dv[:n]).sum()) - mu * float((dd / pt.d).sum())
        switching_base = theta <= theta_min and slope < 0
        alpha = a_max
        for _ in range(MAX_BACKTRACKS):
            v = pt.v + alpha * dv
            x = pt.x.copy()
            x[K.free] = v[:n]
            f, grad, g = self.evaluate(x)
            d = b.dist(v)
            trial = Point(v, x, f, grad, g, pt.y, pt.z, d)
            theta_t = float(np.abs(self.residual(trial)).sum())
            phi_t = f - mu * float(np.log(d).sum())
            if np.isfinite(phi_t) and theta_t <= theta_max:
                if switching_base and alpha * (-slope) ** S_PHI > theta**S_THETA:
                    ok = phi_t <= phi + ARMIJO * alpha * slope
                else:
                    ok = theta_t <= (1 - GAMMA_THETA) * theta or phi_t <= phi - GAMMA_PHI * theta
                if ok:
                    trial.y = pt.y + a_z * dy
                    mu_d = mu / d
                    trial.z = np.clip(pt.z + a_z * dz, mu_d / KAPPA_SIGMA, KAPPA_SIGMA * mu_d)
                    return trial
            alpha *= BACKTRACK
        return None


def _start(
    solver: _Solver, args: dict[str, Any], lbx: np.ndarray, ubx: np.ndarray, warm: bool
) -> Point:
    """The starting point: ``x0`` inside its bounds, the slacks at ``g(x0)`` inside theirs;
    cold: zero multipliers and unit bound multipliers (IPOPT's), warm: the given ones, each
    bound multiplier at least ``WARM_MU`` over its distance."""
    K, b = solver.K, solver.bounds
    x = np.clip(np.asarray(args["x0"], float).copy(), lbx, ubx)
    x[K.fixed] = lbx[K.fixed]
    _, _, g = solver.evaluate(x)
    v = b.push(np.concatenate([x[K.free], g[K.ineq]]), WARM_BOUND_PUSH if warm else BOUND_PUSH)
    x[K.free] = v[: K.n]
    f, grad, g = solver.evaluate(x)
    d = b.dist(v)
    if warm and "lam_g0" in args:
        y = np.asarray(args["lam_g0"], float).ravel()[K.rows].copy()
        z_v = np.concatenate([np.asarray(args["lam_x0"], float).ravel()[K.free], y[K.ineq]])
        z = np.maximum(np.maximum(-b.sign * z_v[b.index], 0.0), WARM_MU / d)
    else:
        y, z = np.zeros(K.m), np.ones(d.size)
    return Point(v, x, f, grad, g, y, z, d)


def prepare(cache: dict[str, Any], nlp_dict: Any) -> tuple[Any, Any]:
    """fastip's casadi Functions of a structure (:func:`slipplan.planner.kkt.functions`),
    generated into ``cache`` on the first call (a few seconds at 371 knots), reused after.

    A caller may put its own Functions with the same signatures (e.g. compiled ones) into
    ``cache["functions"]`` before the first solve."""
    if "functions" not in cache:
        cache["functions"] = functions(nlp_dict)
    return cache["functions"]


def solve_fast(
    cache: dict[str, Any],
    nlp_dict: Any,
    args: dict[str, Any],
    *,
    max_iter: int,
    tol: float,
    max_time_s: float | None,
    warm: bool,
    compl_tol: float | None = None,
) -> FastResult:
    """Solve the NLP ``nlp_dict`` for the numbers ``args`` (casadi's nlpsol arguments x0,
    lbx, ubx, lbg, ubg, p and, warm, lam_x0 and lam_g0).

    Args:
        cache: Per-structure store: the casadi Functions and the KKT patterns (built on the
            first call, reused after; not counted in ``solve_s``).
        nlp_dict: The structure's ``nlp(x, p) -> (f, g)`` (a casadi Function; or an
            ``{"x", "p", "f", "g"}`` dict).
        args: The numbers.
        max_iter: Iteration limit.
        tol: Scaled dual-infeasibility and constraint-violation tolerance.
        max_time_s: Wall-time limit (s), or ``None``.
        warm: Start from ``x0``, ``lam_x0``, ``lam_g0`` with a small barrier.
        compl_tol: Scaled complementarity tolerance (default ``tol``), a tenth of it the
            barrier parameter's floor: the objective's distance from the optimum is about the
            complementarity gap.
    """
    funcs = prepare(cache, nlp_dict)
    lbx, ubx = np.asarray(args["lbx"], float), np.asarray(args["ubx"], float)
    lbg, ubg = np.asarray(args["lbg"], float), np.asarray(args["ubg"], float)
    bounded = np.isfinite(lbg) | np.isfinite(ubg)
    mask = (lbx >= ubx).tobytes() + (lbg == ubg).tobytes() + bounded.tobytes()
    patterns = cache.setdefault("kkt", {})
    if mask not in patterns:
        patterns[mask] = make_kkt(funcs, lbx, ubx, lbg, ubg)
    K: Kkt = patterns[mask]
    start = time.perf_counter()
    if "evaluator" not in cache:
        cache["evaluator"] = Evaluator(funcs, args["p"], lbx.size, lbg.size)
    ev: Evaluator = cache["evaluator"]
    ev.p[:] = np.asarray(args["p"], float)
    lo, hi = lbg[K.rows], ubg[K.rows]
    bounds = Bounds(
        np.concatenate([lbx[K.free], lo[K.ineq]]), np.concatenate([ubx[K.free], hi[K.ineq]])
    )
    solver = _Solver(K, ev, lo, bounds)
    pt = _start(solver, args, lbx, ubx, warm)
    status, it = "Maximum_Iterations_Exceeded", 0
    tol_c = tol if compl_tol is None else compl_tol
    mu_fixed: float | None = None  # the monotone mode's barrier parameter, once in it
    theta0 = float(np.abs(solver.residual(pt)).sum())
    theta_lim = (1e4 * max(1.0, theta0), 1e-4 * max(1.0, theta0))
    for it in range(max_iter + 1):
        jac, hess = ev.jh(pt.x, _row_multipliers(K, pt, lbg.size))
        K.jf.data[:] = jac[K.j_sel]
        c = solver.residual(pt)
        errors = solver.error(pt, c)
        if errors[0] <= tol and errors[1] <= tol and errors[2] <= tol_c:
            status = "Solve_Succeeded"
            break
        if not np.all(np.isfinite(errors)):
            status = "Invalid_Number_Detected"
            break
        if it == max_iter:
            break
        if max_time_s is not None and time.perf_counter() - start > max_time_s:
            status = "Maximum_WallTime_Exceeded"
            break
        sigma = bounds.total(pt.z / pt.d)
        h = hess[K.h_sel]
        if mu_fixed is not None:
            mu_fixed = monotone_mu(mu_fixed, errors, pt, tol_c)
        step, mu = None, 0.0
        if warm and solver.factor_unchecked(h, sigma):  # (see CURVATURE_MIN)
            step, mu = _step(solver, pt, c, sigma, tol_c, errors, mu_fixed)
        if step is None or not solver.curvature_ok(h, sigma, step[0]):
            if not solver.factor(h, sigma):  # regularised until its inertia is right
                status = "Error_In_Step_Computation"
                break
            step, mu = _step(solver, pt, c, sigma, tol_c, errors, mu_fixed)
        trial = solver.line_search(pt, c, step, mu, theta_lim)
        if trial is None and mu_fixed is None:
            # Mehrotra's barrier stalled: IPOPT's monotone (Fiacco-McCormick) mode from here
            compl = pt.complementarity()
            mu_fixed = max(float(compl.mean()) if compl.size else tol_c, tol_c / 10.0)
            continue
        if trial is None:
            status = "Restoration_Needed"  # IPOPT's restoration phase takes over
            break
        pt = trial
    return FastResult(
        status == "Solve_Succeeded",
        status,
        it,
        pt.x,
        _bound_multipliers(solver, pt, lbx.size, jac),
        _row_multipliers(K, pt, lbg.size),
        pt.f,
        time.perf_counter() - start,
    )


def _step(
    solver: _Solver,
    pt: Point,
    c: np.ndarray,
    sigma: np.ndarray,
    tol: float,
    errors: tuple[float, float, float],
    mu_fixed: float | None,
) -> tuple[tuple[np.ndarray, ...], float]:
    """The step on the current factor and its barrier parameter: Mehrotra's, or the monotone
    mode's ``mu_fixed``."""
    if mu_fixed is None:
        return solver.mehrotra(pt, c, sigma, tol, errors)
    return solver.direction(pt, c, sigma, np.full(pt.z.size, mu_fixed)), mu_fixed


def _row_multipliers(K: Kkt, pt: Point, ng: int) -> np.ndarray:
    lam_g = np.zeros(ng)
    lam_g[K.rows] = pt.y
    return lam_g


def _bound_multipliers(solver: _Solver, pt: Point, nx: int, jac: np.ndarray) -> np.ndarray:
    """casadi's ``lam_x``: ``z_hi - z_lo`` on the free variables; on the fixed ones the
    multiplier that balances the Lagrangian's gradient (``jac``: the Jacobian's nonzeros at
    ``pt``, the loop's last evaluation)."""
    K = solver.K
    lam_x = np.zeros(nx)
    lam_x[K.free] = solver.bounds.signed(pt.z)[: K.n]
    if K.fixed.size:
        y_all = _row_multipliers(K, pt, solver.ev.y.size)
        jty = np.bincount(K.j_cols, weights=jac * y_all[K.j_rows], minlength=nx)
        lam_x[K.fixed] = -(pt.grad + jty)[K.fixed]
    return lam_x
