"""The KKT system of the fastip solver (internal): the casadi Functions of one structure, the
fixed CSC pattern of the condensed system and the qdldl factor that is refactored on it.

The condensed primal-dual system of :mod:`slipplan.planner.fastip`, upper triangle, on the
free variables (``lbx < ubx``) and the rows that bound anything (a finite ``lbg`` or ``ubg``)::

    [ W + Sigma_x + delta I    J^T ]
    [ J                        -D  ]

``W`` the Hessian of the Lagrangian ``f + y.g``, ``J`` the constraint Jacobian, ``Sigma_x``
the primal-dual barrier Hessian of the variable bounds, ``D`` the inverse slack barrier
Hessian on inequality rows and :data:`DELTA_C` on equality rows.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi
import numpy as np
import scipy.sparse as sp

from slipplan.planner.structure import symbolic

#: Regularisation of the equality rows' diagonal block (keeps the LDL^T pivots nonzero).
DELTA_C = 1e-9


def functions(nlp: casadi.Function | dict[str, Any]) -> tuple[casadi.Function, casadi.Function]:
    """fastip's two casadi Functions of ``nlp`` (SX, generated once per structure):

    * ``fastip_fg(x, p) -> (f, grad f, g)``, evaluated at every trial point;
    * ``fastip_jh(x, p, y) -> (J, triu W)``, the constraint Jacobian and the upper triangle of
      the Lagrangian Hessian (``W`` of ``f + y.g``) in one call (their common subexpressions
      once), evaluated once per iteration.

    ``nlp`` is the structure's ``nlp(x, p) -> (f, g)`` function (as built or read from the
    solver cache) or an ``{"x", "p", "f", "g"}`` dict. Any Functions with these signatures and
    output sparsities (e.g. compiled ones, :func:`casadi.external`) can stand in for them."""
    if isinstance(nlp, casadi.Function):
        x, p, f, g = symbolic(nlp)
    else:
        x, p, f, g = (nlp[k] for k in ("x", "p", "f", "g"))
    y = casadi.SX.sym("y", g.numel())
    fg = casadi.Function("fastip_fg", [x, p], [f, casadi.gradient(f, x), g])
    w = casadi.triu(casadi.hessian(f + casadi.dot(y, g), x)[0])
    jh = casadi.Function("fastip_jh", [x, p, y], [casadi.jacobian(g, x), w])
    return fg, jh


def _triplets(sparsity: casadi.Sparsity) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of a casadi sparsity's nonzeros, in its (column-major) order."""
    rows = np.array(sparsity.row(), dtype=np.int64)
    cols = np.repeat(np.arange(sparsity.size2()), np.diff(np.array(sparsity.colind())))
    return rows, cols


@dataclass
class Kkt:
    """The pattern of one structure with one set of fixed variables and bounded rows.

    Attributes:
        free, fixed: Indices of the free and the fixed variables.
        rows: Indices of the rows that bound anything; ``eq`` / ``ineq`` index into them.
        n, m: Free variables, bounded rows.
        j_sel: The Jacobian's nonzeros in free columns and bounded rows (CSC order of ``jf``).
        jf: ``J`` on the free columns and bounded rows (its data rewritten per iteration).
        jt: ``jf.T``, a CSR view sharing ``jf``'s data (no transpose built per product).
        h_sel: The Hessian's nonzeros in free rows and columns.
        k_index: Where each entry of ``(h, J^T, diagonal)`` lands in the KKT data (the
            Hessian's and the Jacobian's each at a place of its own, the diagonal's added).
        pattern: The KKT matrix's CSC pattern (upper triangle).
        h_r, h_c: The selected Hessian nonzeros' rows and columns among the free variables.
    """

    free: np.ndarray
    fixed: np.ndarray
    rows: np.ndarray
    eq: np.ndarray
    ineq: np.ndarray
    n: int
    m: int
    j_rows: np.ndarray
    j_cols: np.ndarray
    j_sel: np.ndarray
    jf: sp.csc_matrix
    h_sel: np.ndarray
    k_index: np.ndarray
    pattern: sp.csc_matrix
    h_r: np.ndarray
    h_c: np.ndarray
    jt: sp.csr_matrix = field(init=False)
    h_weight: np.ndarray = field(init=False)
    factor: Any = None
    delta_last: float = 0.0

    def __post_init__(self) -> None:
        self.jt = self.jf.T
        self.h_weight = np.where(self.h_r == self.h_c, 1.0, 2.0)

    def matrix(self, h: np.ndarray, top: np.ndarray, bottom: np.ndarray) -> sp.csc_matrix:
        """The KKT matrix with Hessian nonzeros ``h`` (selected), the current ``jf`` and the
        diagonal ``(top (n,), bottom (m,))`` added: :attr:`pattern` with its data rewritten in
        place."""
        data, nh, nj = self.pattern.data, self.h_sel.size, self.j_sel.size
        data.fill(0.0)
        data[self.k_index[:nh]] = h
        data[self.k_index[nh : nh + nj]] = self.jf.data
        data[self.k_index[nh + nj : nh + nj + self.n]] += top
        data[self.k_index[nh + nj + self.n :]] += bottom
        return self.pattern

    def refactor(self, matrix: sp.csc_matrix) -> bool:
        """Factor ``matrix`` (AMD ordering on the first call, numeric refactorisation after);
        ``False`` on a zero pivot."""
        import qdldl

        try:
            if self.factor is None:
                self.factor = qdldl.Solver(matrix, upper=True)
            else:
                self.factor.update(matrix, upper=True)
        except (ValueError, RuntimeError):
            self.factor = None
            return False
        return True

    def inertia_ok(self, matrix: sp.csc_matrix) -> bool:
        """Factor ``matrix`` and check its inertia: ``n`` positive and ``m`` negative pivots
        (reading the pivots costs about a third of the factorisation: qdldl hands them over
        only with a copy of ``L``)."""
        if not self.refactor(matrix):
            return False
        pivots = self.factor.factors()[1]
        return bool(
            np.count_nonzero(pivots > 0) == self.n and np.count_nonzero(pivots < 0) == self.m
        )

    def curvature(self, h: np.ndarray, diagonal: np.ndarray, u: np.ndarray) -> float:
        """``u' (W + diag(diagonal)) u`` for the selected Hessian nonzeros ``h`` (upper
        triangle, free variables) and ``u`` on the free variables."""
        # sums, not np.dot: a threaded BLAS dot of this length is 100x slower on a busy machine
        return float(
            (h * self.h_weight * u[self.h_r] * u[self.h_c]).sum() + (diagonal * u * u).sum()
        )

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """The last factor's solution of ``K d = rhs``."""
        return np.asarray(self.factor.solve(rhs))


def make_kkt(
    funcs: tuple, lbx: np.ndarray, ubx: np.ndarray, lbg: np.ndarray, ubg: np.ndarray
) -> Kkt:
    """The KKT pattern of ``funcs`` for these bounds (which variables are fixed, which rows
    are equalities or bound nothing)."""
    _, jh = funcs
    nx = lbx.size
    free, fixed = np.flatnonzero(lbx < ubx), np.flatnonzero(lbx >= ubx)
    rows = np.flatnonzero(np.isfinite(lbg) | np.isfinite(ubg))
    eq = np.flatnonzero(lbg[rows] == ubg[rows])
    ineq = np.flatnonzero(lbg[rows] < ubg[rows])
    n, m = free.size, rows.size
    where, row_where = np.full(nx, -1), np.full(lbg.size, -1)
    where[free], row_where[rows] = np.arange(n), np.arange(m)
    j_rows, j_cols = _triplets(jh.sparsity_out(0))
    j_sel = np.flatnonzero((where[j_cols] >= 0) & (row_where[j_rows] >= 0))
    jr, jc = row_where[j_rows[j_sel]], where[j_cols[j_sel]]
    jf = sp.csc_matrix((np.zeros(j_sel.size), (jr, jc)), shape=(m, n))
    jf.sort_indices()  # casadi's column-major order with sorted rows: the order of j_sel
    h_rows, h_cols = _triplets(jh.sparsity_out(1))
    h_sel = np.flatnonzero((where[h_rows] >= 0) & (where[h_cols] >= 0))
    h_r, h_c = where[h_rows[h_sel]], where[h_cols[h_sel]]
    rows_k = np.concatenate([h_r, jc, np.arange(n + m)])
    cols_k = np.concatenate([h_c, n + jr, np.arange(n + m)])
    unique, k_index = np.unique(cols_k * (n + m) + rows_k, return_inverse=True)
    u_cols, u_rows = np.divmod(unique, n + m)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(u_cols, minlength=n + m))])
    pattern = sp.csc_matrix(
        (np.ones(unique.size), u_rows.astype(np.int32), indptr), shape=(n + m, n + m)
    )
    return Kkt(
        free, fixed, rows, eq, ineq, n, m, j_rows, j_cols, j_sel, jf, h_sel, k_index, pattern,
        h_r, h_c,
    )  # fmt: skip


class Evaluator:
    """The casadi Functions evaluated into preallocated arrays (no DM conversions)."""

    def __init__(self, funcs: tuple, p: np.ndarray, nx: int, ng: int) -> None:
        fg, jh = funcs
        self.p = np.array(p, dtype=float)  # a copy: solves write their p into it
        self.x, self.y = np.zeros(nx), np.zeros(ng)
        self.f, self.grad, self.g = np.zeros(1), np.zeros(nx), np.zeros(ng)
        self.j = np.zeros(jh.sparsity_out(0).nnz())
        self.h = np.zeros(jh.sparsity_out(1).nnz())
        self._fg = self._bind(fg, [self.x, self.p], [self.f, self.grad, self.g])
        self._jh = self._bind(jh, [self.x, self.p, self.y], [self.j, self.h])

    @staticmethod
    def _bind(fn: casadi.Function, ins: list[np.ndarray], outs: list[np.ndarray]) -> Any:
        buf, trigger = fn.buffer()
        # the SWIG wrapper takes (index, buffer): its typemap supplies the size
        set_arg: Any = buf.set_arg
        set_res: Any = buf.set_res
        for i, a in enumerate(ins):
            set_arg(i, a.data)
        for i, a in enumerate(outs):
            set_res(i, a.data)
        return buf, trigger

    def fg(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """Objective, its gradient and the constraints at ``x`` (copies)."""
        self.x[:] = x
        self._fg[1]()
        return float(self.f[0]), self.grad.copy(), self.g.copy()

    def jh(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Jacobian's and the Lagrangian Hessian's upper-triangle nonzeros at ``x``,
        multipliers ``y`` (views of the buffers, valid until the next call)."""
        self.x[:] = x
        self.y[:] = y
        self._jh[1]()
        return self.j, self.h
