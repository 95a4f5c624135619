"""The forward problem: FOP(x, xhat) -> u, built once per instance, numbers updated per step.

With x = [u, t, s] (t_k the epigraph of the k-th ReLU, s the subgoal slack) the FOP is

    min  q'u + 1/2 u'Qu + 1't + M 1's
    s.t. subgoal rows (with slack), H u <= b, theta_k'u - t_k <= nu_k, lb <= u <= ub, t, s >= 0,

where a soft subgoal under L1 tracking becomes equality rows a + Bu + s+ - s- = xhat whose
slacks cost the tracking weights instead of M (they are part of the FOP's cost, not a
failed subgoal),

an LP when Q = 0 (HiGHS, warm-started from the previous basis) and a QP otherwise
(Clarabel, data updated in place when only vectors change).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, replace

import clarabel
import highspy
import numpy as np
import scipy.sparse as sp

from methods.structured.solvers import CLARABEL_THREADS
from tasks.fop import DENSE_LIMIT, FOPData, is_zero

SLACK_TOL = 1e-6
ACCEPT_TOL = 1e-6
"""A stalled interior-point solve is kept when it violates no constraint by more than this
(relative to the right-hand sides)."""


@dataclass
class FOPResult:
    """The minimizer and how it was obtained.

    ``status``: ``optimal``; ``slack`` (the subgoal was infeasible and the penalized slack
    was used: u is the closest feasible action); ``infeasible`` (the hard constraints H, bounds
    have no solution); ``error`` (the solver failed). ``u`` is None unless optimal or slack.
    """

    u: np.ndarray | None
    status: str
    slack: float = 0.0
    objective: float = float("nan")
    solve_time_s: float = 0.0
    """Wall time of the whole call: assembling the numbers plus the solver."""
    solver_time_s: float = 0.0
    """Wall time inside the solver alone."""
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status in ("optimal", "slack")


def new_highs() -> highspy.Highs:
    """A HiGHS instance with its output off. HiGHS prints a banner to the process's stdout
    when the first instance is made; that one is made here with the descriptor muted."""
    global _BANNER_SHOWN
    if not _BANNER_SHOWN:
        sys.stdout.flush()
        saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 1)
            h = highspy.Highs()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            os.close(devnull)
        _BANNER_SHOWN = True
    else:
        h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    return h


_BANNER_SHOWN = False


def _fingerprint(mat) -> tuple | None:
    if mat is None:
        return None
    if not sp.issparse(mat):
        return (mat.shape, hash(mat.tobytes()))
    return (mat.shape, mat.nnz, hash(mat.indptr.tobytes()), hash(mat.indices.tobytes()),
            hash(mat.data.tobytes()))


class FOP:
    """A parametric FOP: fixed ReLU terms (theta, nu), stability weight l, slack penalty.

    ``solve(data, xhat)`` returns an :class:`FOPResult`. ``counters`` counts solves, slack
    uses and failures (the harness reports them per episode).
    """

    def __init__(self, theta: np.ndarray | None = None, nu: np.ndarray | None = None,
                 l: float = 0.0, slack_penalty: float = 1e4, backend: str = "auto",
                 weight: np.ndarray | None = None) -> None:
        self.theta = None if theta is None or np.size(theta) == 0 else np.atleast_2d(
            np.asarray(theta, dtype=np.float64))
        self.K = 0 if self.theta is None else self.theta.shape[0]
        self.nu = np.zeros(self.K) if nu is None else np.asarray(nu, dtype=np.float64).ravel()
        if self.nu.size != self.K:
            raise ValueError(f"nu: has {self.nu.size} entries, theta has {self.K} rows")
        if l < 0:
            raise ValueError(f"l: the stability weight must be >= 0, got {l}")
        if backend not in ("auto", "highs", "clarabel"):
            raise ValueError(f"backend: {backend!r} is not one of auto, highs, clarabel")
        self.l, self.slack_penalty, self.backend = float(l), float(slack_penalty), backend
        self.weight = None if weight is None else np.asarray(weight, dtype=np.float64).ravel()
        """Learned tracking weights (one per subgoal row) in place of the data's, or None."""
        if self.weight is not None and np.any(self.weight < 0):
            raise ValueError(f"weight: tracking weights must be >= 0, got {self.weight}")
        self.counters: dict[str, int] = {"fop_solves": 0, "fop_slack": 0, "fop_failures": 0}
        self._highs: _HighsLP | None = None
        self._clarabel: _ClarabelQP | None = None

    def _is_lp(self, data: FOPData) -> bool:
        if self.backend != "auto":
            return self.backend == "highs"
        squared = data.relation == "soft" and data.r and data.tracking == "squared"
        return is_zero(data.P) and is_zero(data.F) and self.l == 0 and not squared

    def with_weight(self, data: FOPData) -> FOPData:
        """The step's data with the learned tracking weights, where there are any."""
        if self.weight is None or data.relation != "soft":
            return data
        if self.weight.size != data.r:
            raise ValueError(f"weight: has {self.weight.size} entries, the subgoal has "
                             f"{data.r} rows")
        return replace(data, weight=self.weight, learn_weight=False)

    def solve(self, data: FOPData, xhat: np.ndarray | None = None) -> FOPResult:
        """Minimize the FOP for one step's data and subgoal."""
        data = self.with_weight(data)
        if self.theta is not None and self.theta.shape[1] != data.m:
            raise ValueError(f"theta: has {self.theta.shape[1]} columns, the FOP has {data.m} "
                             "variables")
        xhat = np.zeros(data.r) if xhat is None else np.asarray(xhat, dtype=np.float64).ravel()
        if data.relation != "soft" and xhat.size != data.r:
            raise ValueError(f"xhat: has {xhat.size} entries, the subgoal has {data.r} rows")
        t0 = time.perf_counter()
        if self._is_lp(data):
            if self._highs is None:
                self._highs = _HighsLP()
            result = self._highs.solve(self, data, xhat)
        else:
            if self._clarabel is None:
                self._clarabel = _ClarabelQP()
            result = self._clarabel.solve(self, data, xhat)
        result.solve_time_s = time.perf_counter() - t0
        self.counters["fop_solves"] += 1
        if result.status == "slack":
            self.counters["fop_slack"] += 1
        elif not result.ok:
            self.counters["fop_failures"] += 1
        return result

    def objective(self, data: FOPData, u: np.ndarray, xhat: np.ndarray | None = None) -> float:
        """The FOP's cost at u: c'u + 1/2 u'Pu + l ||u||^2 (+ the soft tracking term; the
        squared one up to its constant) + sum_k max(theta_k'u - nu_k, 0); the slack of a
        hard subgoal is not part of it."""
        u = np.asarray(u, dtype=np.float64).ravel()
        data = self.with_weight(data)
        xhat = np.zeros(data.r) if xhat is None else np.asarray(xhat, dtype=np.float64).ravel()
        Q, q = data.quadratic(xhat, self.l)
        value = float(q @ u + 0.5 * u @ (Q @ u))
        if data.l1:
            value += float(data.weights() @ np.abs(data.residual(u, xhat)))
        if self.theta is not None:
            value += float(np.maximum(self.theta @ u - self.nu, 0.0).sum())
        return value

    def solve_batch(self, datas: list[FOPData], xhats: list[np.ndarray]) -> list[FOPResult]:
        """Solve several steps in one call (warm starts carry over between them)."""
        return [self.solve(d, x) for d, x in zip(datas, xhats, strict=True)]


class _Lifted:
    """The lifted problem on x = [u, t, s, w] for one structure: matrices built once.

    Rows, in order: subgoal rows (with their slack columns), H rows, ReLU rows
    theta_k'u - t_k <= nu_k, low-rank rows F u - w = 0 (w only when the data has F; the QP
    prices 1/2 ||w||^2). ``key`` fingerprints everything the matrices depend on, so a
    step whose matrices are unchanged only recomputes vectors.
    """

    def __init__(self, fop: FOP, data: FOPData, key: tuple) -> None:
        self.key = key
        m, r, K = data.m, data.r, fop.K
        self.l1 = data.l1  # soft L1 tracking: lifted like an equality subgoal
        self.relation = "eq" if self.l1 else data.relation
        self.m, self.r, self.K = m, r, K
        hard = (data.relation != "soft" or self.l1) and r > 0
        self.ns = ({"eq": 2 * r, "ge": r, "le": r}[self.relation]) if hard else 0
        self.p = 0 if data.H is None else data.H.shape[0]
        self.k = 0 if data.F is None else data.F.shape[0]
        self.n = m + K + self.ns + self.k
        self.rows = (r if hard else 0) + self.p + K + self.k
        if self.rows * self.n <= DENSE_LIMIT:  # small: assemble with numpy
            A = np.zeros((self.rows, self.n))
            at = 0
            if hard:
                A[:r, :m] = _dense(data.B)
                eye = np.eye(r)
                A[:r, m + K:m + K + self.ns] = {"eq": np.hstack([eye, -eye]), "ge": eye,
                                                "le": -eye}[self.relation]
                at = r
            if self.p:
                A[at:at + self.p, :m] = _dense(data.H)
                at += self.p
            if K:
                A[at:at + K, :m] = fop.theta
                A[at:at + K, m:m + K] = -np.eye(K)
                at += K
            if self.k:
                A[at:, :m] = _dense(data.F)
                A[at:, m + K + self.ns:] = -np.eye(self.k)
            self.A = sp.csc_matrix(A)
            self.dense = A
        else:
            self.dense = None
            blocks = []
            if hard:
                eye = sp.identity(r, format="csr")
                slack = {"eq": sp.hstack([eye, -eye]), "ge": eye, "le": -eye}[self.relation]
                blocks.append(sp.hstack([data.B, sp.csr_matrix((r, K)), slack,
                                         sp.csr_matrix((r, self.k))]))
            if self.p:
                blocks.append(sp.hstack([data.H, sp.csr_matrix((self.p, self.n - m))]))
            if K:
                blocks.append(sp.hstack([sp.csr_matrix(fop.theta), -sp.identity(K),
                                         sp.csr_matrix((K, self.ns + self.k))]))
            if self.k:
                blocks.append(sp.hstack([sp.csr_matrix(data.F),
                                         sp.csr_matrix((self.k, K + self.ns)),
                                         -sp.identity(self.k)]))
            self.A = (sp.csc_matrix(sp.vstack(blocks)) if blocks
                      else sp.csc_matrix((0, self.n)))
        self.hard = hard

    def row_bounds(self, fop: FOP, data: FOPData, xhat: np.ndarray):
        """(lower, upper) of every row for this step's numbers."""
        lo, up = np.full(self.rows, -np.inf), np.empty(self.rows)
        at = 0
        if self.hard:
            target = xhat - data.a
            if self.relation == "eq":
                lo[:self.r] = up[:self.r] = target
            elif self.relation == "ge":
                lo[:self.r], up[:self.r] = target, np.inf
            else:
                up[:self.r] = target
            at = self.r
        if self.p:
            up[at:at + self.p] = data.b
            at += self.p
        if self.K:
            up[at:at + self.K] = fop.nu
            at += self.K
        if self.k:
            lo[at:] = up[at:] = 0.0
        return lo, up

    def col_bounds(self, data: FOPData):
        extra = self.K + self.ns
        return (np.concatenate([data.lb, np.zeros(extra), np.full(self.k, -np.inf)]),
                np.concatenate([data.ub, np.full(extra + self.k, np.inf)]))

    def costs(self, fop: FOP, q: np.ndarray, data: FOPData) -> np.ndarray:
        slack = np.tile(data.weights(), 2) if self.l1 else np.full(self.ns, fop.slack_penalty)
        return np.concatenate([q, np.ones(self.K), slack, np.zeros(self.k)])

    def result(self, x: np.ndarray, objective: float, solver_time: float) -> FOPResult:
        at = self.m + self.K
        slack = float(x[at:at + self.ns].sum()) if self.ns and not self.l1 else 0.0
        scale = max(1.0, np.abs(x[:self.m]).max(initial=0))
        status = "slack" if slack > SLACK_TOL * scale else "optimal"
        return FOPResult(u=x[:self.m].copy(), status=status, slack=slack, objective=objective,
                         solver_time_s=solver_time)


def _dense(x) -> np.ndarray:
    return x.toarray() if sp.issparse(x) else x


def _structure_key(fop: FOP, data: FOPData, extra: tuple = ()) -> tuple:
    theta = None if fop.theta is None else hash(fop.theta.tobytes())
    return (data.m, data.r, fop.K, data.relation, data.tracking, theta, _fingerprint(data.B),
            _fingerprint(data.H), _fingerprint(data.F), *extra)


class _HighsLP:
    """HiGHS simplex; the model is passed once per structure, then only numbers change and
    each solve starts from the previous basis."""

    def __init__(self) -> None:
        self.h = new_highs()
        self.lifted: _Lifted | None = None

    @staticmethod
    def _finite(x: np.ndarray) -> np.ndarray:
        return np.clip(x, -highspy.kHighsInf, highspy.kHighsInf)

    def solve(self, fop: FOP, data: FOPData, xhat: np.ndarray) -> FOPResult:
        key = _structure_key(fop, data)
        h = self.h
        fresh = self.lifted is None or self.lifted.key != key
        if fresh:
            self.lifted = _Lifted(fop, data, key)
        lay = self.lifted
        cost = lay.costs(fop, data.c, data)
        row_lo, row_up = map(self._finite, lay.row_bounds(fop, data, xhat))
        col_lo, col_up = map(self._finite, lay.col_bounds(data))
        if fresh:
            lp = highspy.HighsLp()
            _fill_lp(lp, lay, cost, row_lo, row_up, col_lo, col_up)
            h.clearModel()
            h.passModel(lp)
            self.cols = np.arange(lay.n, dtype=np.int32)
            self.row_idx = np.arange(lay.rows, dtype=np.int32)
        else:
            h.changeColsCost(lay.n, self.cols, cost)
            h.changeColsBounds(lay.n, self.cols, col_lo, col_up)
            if lay.rows:
                h.changeRowsBounds(lay.rows, self.row_idx, row_lo, row_up)
        result = _run_highs(h, lay)
        if not result.ok:
            self.lifted = None  # rebuild next time rather than trust a broken basis
        return result


class _ClarabelQP:
    """Clarabel interior point; q and b are updated in place while the matrices (and which
    bounds are finite, and which variables they fix) stay the same.

    A variable whose bounds are equal (lb = ub: a flow with no capacity, an idle region's
    outflow) is substituted before Clarabel, with its bound rows: the QP Clarabel sees is
    over the free variables alone, the cost and right-hand sides moved by the fixed values.
    """

    def __init__(self, eliminate: bool = True) -> None:
        self.settings = clarabel.DefaultSettings()
        self.settings.verbose = False
        self.settings.max_threads = CLARABEL_THREADS
        self.settings.presolve_enable = False  # keeps in-place data updates allowed
        self.eliminate = eliminate
        self.solver = None
        self.lifted: _Lifted | None = None

    def _build(self, fop: FOP, data: FOPData, lay: _Lifted, Q: sp.csr_matrix, lo, up,
               col_lo, col_up) -> None:
        n = lay.n
        self.eq = np.isfinite(lo) & np.isfinite(up) & (lo == up)
        self.up_rows = ~self.eq & np.isfinite(up)
        self.lo_rows = ~self.eq & np.isfinite(lo)
        eliminate = getattr(self, "eliminate", True)  # a solver pickled before the option
        self.fixed = (np.isfinite(col_lo) & (col_lo == col_up)) if eliminate \
            else np.zeros(n, bool)
        if self.fixed.all():  # nothing left to solve for: the plain problem
            self.fixed[:] = False
        self.free = ~self.fixed
        self.fin_up = np.isfinite(col_up) & self.free
        self.fin_lo = np.isfinite(col_lo) & self.free
        if lay.dense is not None and not sp.issparse(Q):  # small: numpy, one conversion
            full = np.zeros((n, n))
            full[:lay.m, :lay.m] = Q
            full[n - lay.k:, n - lay.k:] += np.eye(lay.k)  # 1/2 ||w||^2, w = F u
            self.P = sp.csc_matrix(np.triu(full))
            A, eye = lay.dense, np.eye(n)
            M = sp.csc_matrix(np.vstack([A[self.eq], A[self.up_rows], -A[self.lo_rows],
                                         eye[self.fin_up], -eye[self.fin_lo]]))
        else:
            Q = sp.csr_matrix(Q)
            rest = n - lay.m - lay.k
            full = sp.block_diag([Q, sp.csr_matrix((rest, rest))]
                                 + ([sp.identity(lay.k)] if lay.k else []))
            self.P = sp.triu(full, format="csc")
            A = sp.csr_matrix(lay.A)
            eye = sp.identity(n, format="csr")
            M = sp.csc_matrix(sp.vstack([A[self.eq], A[self.up_rows], -A[self.lo_rows],
                                         eye[self.fin_up], -eye[self.fin_lo]]))
        self.M_fixed = M[:, self.fixed]  # moves b by the fixed values
        self.M = M[:, self.free]
        sym = (self.P + self.P.T - sp.diags(self.P.diagonal())).tocsr()
        self.P_cross = sym[self.free][:, self.fixed]  # moves the cost by the fixed values
        self.P_fixed = sym[self.fixed][:, self.fixed]
        self.P_free = sp.triu(self.P[self.free][:, self.free], format="csc")
        self.n_eq = int(self.eq.sum())
        self.n_ineq = self.M.shape[0] - self.n_eq

    def _rhs(self, lo, up, col_lo, col_up) -> np.ndarray:
        b = np.concatenate([up[self.eq], up[self.up_rows], -lo[self.lo_rows],
                            col_up[self.fin_up], -col_lo[self.fin_lo]])
        return b - self.M_fixed @ col_lo[self.fixed] if self.fixed.any() else b

    def _reduced_cost(self, cost: np.ndarray, col_lo: np.ndarray) -> np.ndarray:
        if not self.fixed.any():
            return cost
        return cost[self.free] + self.P_cross @ col_lo[self.fixed]

    def _full(self, x: np.ndarray, col_lo: np.ndarray) -> np.ndarray:
        out = np.empty(self.free.size)
        out[self.free] = x
        out[self.fixed] = col_lo[self.fixed]
        return out

    def _constant(self, cost: np.ndarray, col_lo: np.ndarray) -> float:
        """The objective of the fixed values alone (the reduced QP leaves it out)."""
        if not self.fixed.any():
            return 0.0
        v = col_lo[self.fixed]
        return float(cost[self.fixed] @ v + 0.5 * v @ (self.P_fixed @ v))

    def solve(self, fop: FOP, data: FOPData, xhat: np.ndarray) -> FOPResult:
        Q, q = data.quadratic(xhat, fop.l, low_rank=False)  # F'F: lifted as w = F u
        fq = _fingerprint(Q)
        rows_pattern = (hash(np.isfinite(data.lb).tobytes()),
                        hash(np.isfinite(data.ub).tobytes()),
                        hash((np.asarray(data.lb) == np.asarray(data.ub)).tobytes()))
        key = _structure_key(fop, data, (fq, rows_pattern))
        fresh = self.lifted is None or self.lifted.key != key or self.solver is None
        if fresh:
            self.lifted = _Lifted(fop, data, key)
        lay = self.lifted
        lo, up = lay.row_bounds(fop, data, xhat)
        col_lo, col_up = lay.col_bounds(data)
        cost = lay.costs(fop, q, data)
        if fresh:
            self._build(fop, data, lay, Q, lo, up, col_lo, col_up)
        reduced, b = self._reduced_cost(cost, col_lo), self._rhs(lo, up, col_lo, col_up)
        if fresh:
            cones = []
            if self.n_eq:
                cones.append(clarabel.ZeroConeT(self.n_eq))
            if self.n_ineq:
                cones.append(clarabel.NonnegativeConeT(self.n_ineq))
            self.solver = clarabel.DefaultSolver(self.P_free, reduced, self.M, b, cones,
                                                 self.settings)
        else:
            self.solver.update(q=reduced, b=b)
        t0 = time.perf_counter()
        sol = self.solver.solve()
        solver_time = time.perf_counter() - t0
        status = str(sol.status)
        constant = self._constant(cost, col_lo)
        if status in ("Solved", "AlmostSolved"):
            return lay.result(self._full(np.asarray(sol.x), col_lo),
                              float(sol.obj_val) + constant, solver_time)
        self.solver = None
        x = np.asarray(sol.x, dtype=np.float64)
        if "Infeasible" not in status and x.size and np.all(np.isfinite(x)):
            # stalled (e.g. InsufficientProgress) at a point that keeps every constraint:
            # use it, and say so
            resid = self.M @ x - b
            eq_violation = np.abs(resid[:self.n_eq]).max(initial=0.0)
            ineq_violation = resid[self.n_eq:].max(initial=0.0)
            if max(eq_violation, ineq_violation) <= ACCEPT_TOL * (1.0 + np.abs(b).max()):
                res = lay.result(self._full(x, col_lo), float(sol.obj_val) + constant,
                                 solver_time)
                res.message = f"Clarabel {status}; the point is feasible and kept"
                return res
        if "Infeasible" in status:
            return FOPResult(None, "infeasible", message=status, solver_time_s=solver_time)
        fallback = _highs_qp(lay, self.P, cost, lo, up, col_lo, col_up)
        fallback.message = f"Clarabel {status}; solved by HiGHS QP instead ({fallback.message})"
        return fallback


def _fill_lp(lp, lay: _Lifted, cost, row_lo, row_up, col_lo, col_up) -> None:
    """A HiGHS LP of the lifted structure with these numbers (bounds already finite)."""
    lp.num_col_, lp.num_row_ = lay.n, lay.rows
    lp.col_cost_, lp.col_lower_, lp.col_upper_ = cost, col_lo, col_up
    lp.row_lower_, lp.row_upper_ = row_lo, row_up
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_, lp.a_matrix_.index_ = lay.A.indptr, lay.A.indices
    lp.a_matrix_.value_ = lay.A.data


def _highs_qp(lay: _Lifted, P_upper: sp.csc_matrix, cost: np.ndarray, lo, up, col_lo,
              col_up) -> FOPResult:
    """The same QP on HiGHS's active-set QP solver (the fallback of a stalled Clarabel)."""
    inf = highspy.kHighsInf
    h = new_highs()
    model = highspy.HighsModel()
    _fill_lp(model.lp_, lay, cost, *(np.clip(x, -inf, inf) for x in (lo, up, col_lo, col_up)))
    lower = sp.csc_matrix(P_upper.T)  # HiGHS reads the lower triangle, column-wise
    hess = model.hessian_
    hess.dim_ = lay.n
    hess.format_ = highspy.HessianFormat.kTriangular
    hess.start_, hess.index_, hess.value_ = lower.indptr, lower.indices, lower.data
    h.passModel(model)
    return _run_highs(h, lay)


def _run_highs(h, lay: _Lifted) -> FOPResult:
    """Run the model HiGHS holds: the lifted solution if optimal, else the status as an
    ``infeasible`` or ``error`` result."""
    t0 = time.perf_counter()
    h.run()
    solver_time = time.perf_counter() - t0
    status = h.getModelStatus()
    if status == highspy.HighsModelStatus.kOptimal:
        x = np.asarray(h.getSolution().col_value)
        return lay.result(x, h.getInfo().objective_function_value, solver_time)
    infeasible = status in (highspy.HighsModelStatus.kInfeasible,
                            highspy.HighsModelStatus.kUnboundedOrInfeasible)
    return FOPResult(None, "infeasible" if infeasible else "error",
                     message=h.modelStatusToString(status), solver_time_s=solver_time)
