"""The per-step data of a forward optimization problem (FOP) and its canonical LP/QP form:
what a task's ``fop(obs)`` returns and every lower-level solver reads.

A task's ``fop(obs)`` returns :class:`FOPData`; with the upper level's subgoal xhat, the
ReLU parameters (theta: K x m, nu: K) and the stability weight l, the FOP is

    min_u  c'u + 1/2 u'Pu + sum_k max(theta_k'u - nu_k, 0) + l ||u||^2  [+ tracking]
    s.t.   a + B u  (=, >=, <=)  xhat        (the subgoal relation; or soft, the bracket)
           H u <= b,   lb <= u <= ub,

where the soft relation's tracking term is sum_i w_i (a + Bu - xhat)_i^2 (``tracking`` =
"squared") or sum_i w_i |a + Bu - xhat|_i ("l1", the paper's penalty on the violation
eps of a relaxed subgoal constraint a + Bu = xhat + eps). With ``learn_weight`` the
weights w are unknowns of the inverse problem too, and ``weight`` is their prior.

A hard subgoal relation is softened by a slack s >= 0 with cost ``slack_penalty * 1's``, so
every subgoal yields an action; a positive slack means the subgoal itself was infeasible.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.sparse as sp

Relation = Literal["eq", "ge", "le", "soft"]
RELATIONS = ("eq", "ge", "le", "soft")
TRACKING = ("squared", "l1")


DENSE_LIMIT = 50_000
"""Matrices with at most this many entries are kept dense: numpy beats scipy.sparse's
per-call overhead there, and the FOP's hot path is per step."""

Matrix = np.ndarray | sp.csr_matrix


def _dense_or_sparse(x) -> Matrix | None:
    """Small matrices as dense float arrays, large ones as CSR."""
    if x is None:
        return None
    if sp.issparse(x):
        rows, cols = x.shape
        return x.toarray().astype(np.float64) if rows * cols <= DENSE_LIMIT else sp.csr_matrix(
            x, dtype=np.float64)
    x = np.atleast_2d(np.asarray(x, dtype=np.float64))
    return x if x.size <= DENSE_LIMIT else sp.csr_matrix(x)


def as_csr(x: Matrix) -> sp.csr_matrix:
    """A CSR view of a dense or sparse matrix."""
    return x if sp.issparse(x) else sp.csr_matrix(x)


def is_zero(x: Matrix | None) -> bool:
    """Whether a matrix is absent or all zeros."""
    if x is None:
        return True
    return x.nnz == 0 or not np.any(x.data) if sp.issparse(x) else not np.any(x)


@dataclass
class FOPData:
    """One step's FOP numbers, as plain arrays (matrices dense or scipy.sparse)."""

    c: np.ndarray
    P: np.ndarray | sp.spmatrix | None = None
    B: np.ndarray | sp.spmatrix | None = None
    a: np.ndarray | None = None
    relation: Relation = "eq"
    weight: float | np.ndarray = 1.0
    """Weight of the soft tracking term when ``relation == "soft"``: one number, or one per
    subgoal row."""
    tracking: Literal["squared", "l1"] = "squared"
    """The soft tracking term: sum_i w_i r_i^2 or sum_i w_i |r_i|, r = a + B u - xhat."""
    learn_weight: bool = False
    """Whether the inverse problem estimates the tracking weights (one per subgoal row,
    ``weight`` as the prior) beside the ReLU terms."""
    H: np.ndarray | sp.spmatrix | None = None
    b: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None
    names: dict[str, slice] = field(default_factory=dict)
    """Optional named blocks of u (e.g. {"f": slice(0, E), "g": slice(E, 2E)})."""
    F: np.ndarray | sp.spmatrix | None = None
    """A low-rank part of the quadratic cost kept factored: the cost adds 1/2 ||F u||^2
    (P + F'F). ``quadratic`` folds it in; the interior-point solver lifts w = F u instead,
    so a rank-k term on m variables costs k rows, not a dense m x m block."""

    def __post_init__(self) -> None:
        self.c = np.asarray(self.c, dtype=np.float64).ravel()
        m = self.c.size
        if self.relation not in RELATIONS:
            raise ValueError(f"FOPData.relation: {self.relation!r} is not one of {RELATIONS}")
        if self.tracking not in TRACKING:
            raise ValueError(f"FOPData.tracking: {self.tracking!r} is not one of {TRACKING}")
        if self.learn_weight and self.relation != "soft":
            raise ValueError("FOPData.learn_weight: only a soft subgoal relation has tracking "
                             f"weights to learn (relation is {self.relation!r})")
        self.P = _dense_or_sparse(self.P)
        self.B = _dense_or_sparse(self.B)
        self.H = _dense_or_sparse(self.H)
        self.F = _dense_or_sparse(self.F)
        for name in ("P", "B", "H", "F"):
            mat = getattr(self, name)
            if mat is not None and mat.shape[1] != m:
                raise ValueError(f"FOPData.{name}: has {mat.shape[1]} columns, c has {m} entries")
        if self.P is not None and self.P.shape[0] != m:
            raise ValueError(f"FOPData.P: must be {m} x {m}, got {self.P.shape}")
        r = 0 if self.B is None else self.B.shape[0]
        self.a = np.zeros(r) if self.a is None else np.asarray(self.a, dtype=np.float64).ravel()
        if self.a.size != r:
            raise ValueError(f"FOPData.a: has {self.a.size} entries, B has {r} rows")
        if self.H is not None:
            if self.b is None or np.asarray(self.b).size != self.H.shape[0]:
                raise ValueError(f"FOPData.b: needs {self.H.shape[0]} entries (rows of H)")
            self.b = np.asarray(self.b, dtype=np.float64).ravel()
        self.lb = np.full(m, -np.inf) if self.lb is None else np.broadcast_to(
            np.asarray(self.lb, dtype=np.float64), (m,)).copy()
        self.ub = np.full(m, np.inf) if self.ub is None else np.broadcast_to(
            np.asarray(self.ub, dtype=np.float64), (m,)).copy()
        if np.any(self.lb > self.ub):
            bad = int(np.argmax(self.lb > self.ub))
            raise ValueError(f"FOPData.lb/ub: lb[{bad}] = {self.lb[bad]} > ub[{bad}] = "
                             f"{self.ub[bad]}")
        w = np.asarray(self.weight, dtype=np.float64)
        if w.ndim > 1 or (w.ndim == 1 and w.size != r):
            raise ValueError(f"FOPData.weight: one number or {r} (one per subgoal row), got "
                             f"shape {w.shape}")
        if np.any(w < 0):
            raise ValueError(f"FOPData.weight: must be >= 0, got {self.weight}")
        self.weight = w if w.ndim else float(w)

    @property
    def m(self) -> int:
        """Number of decision variables."""
        return self.c.size

    @property
    def r(self) -> int:
        """Number of subgoal rows."""
        return 0 if self.B is None else self.B.shape[0]

    @property
    def l1(self) -> bool:
        """Whether the FOP tracks its subgoal with the L1 penalty (rows of slack columns)."""
        return self.relation == "soft" and self.tracking == "l1" and self.r > 0

    def weights(self) -> np.ndarray:
        """The tracking weight of every subgoal row."""
        return np.broadcast_to(np.asarray(self.weight, dtype=np.float64), (self.r,)).copy()

    def residual(self, u: np.ndarray, xhat: np.ndarray) -> np.ndarray:
        """r = a + B u - xhat, the subgoal violation the tracking term prices."""
        return self.subgoal_of(u) - np.asarray(xhat, dtype=np.float64)

    def subgoal_of(self, u: np.ndarray) -> np.ndarray:
        """The subgoal that action u attains: a + B u."""
        return self.a + (self.B @ u if self.B is not None else np.zeros(0))

    def quadratic(self, xhat: np.ndarray | None, l: float, tracking: bool = True,
                  low_rank: bool = True) -> tuple[Matrix, np.ndarray]:
        """The smooth part as (Q, q) with cost 1/2 u'Qu + q'u (squared soft tracking folded
        in unless ``tracking`` is False; the L1 tracking is not smooth, the solvers lift it;
        F'F folded in unless ``low_rank`` is False).

        Q is dense for small problems and CSR otherwise.
        """
        m = self.m
        q = self.c.copy()
        dense = m * m <= DENSE_LIMIT
        if self.P is None:
            Q = np.zeros((m, m)) if dense else sp.csr_matrix((m, m))
        else:
            Q = (self.P.toarray() if sp.issparse(self.P) else self.P.copy()) if dense else \
                as_csr(self.P).copy()
        if l:
            Q = Q + (np.eye(m) if dense else sp.identity(m, format="csr")) * (2.0 * l)
        if low_rank and self.F is not None:
            FtF = self.F.T @ self.F
            Q = Q + (FtF.toarray() if dense and sp.issparse(FtF) else FtF)
        if tracking and self.relation == "soft" and self.r and self.tracking == "squared":
            resid = self.a - np.asarray(xhat, dtype=np.float64)
            w = np.broadcast_to(np.asarray(self.weight, dtype=np.float64), (self.r,))
            WB = (self.B.multiply(w[:, None]).tocsr() if sp.issparse(self.B)
                  else self.B * w[:, None])
            BtWB = self.B.T @ WB
            if dense and sp.issparse(BtWB):
                BtWB = BtWB.toarray()
            Q = Q + BtWB * 2.0
            q = q + 2.0 * (WB.T @ resid)
        return (np.asarray(Q) if dense else sp.csr_matrix(Q)), q

    def inequalities(self, xhat: np.ndarray | None, bounds: bool = True,
                     columns: np.ndarray | None = None) -> tuple[sp.csr_matrix, np.ndarray]:
        """Every inequality as G u <= h: H rows, the subgoal rows if ge/le, and (``bounds``)
        the finite bounds, of every variable or only of those in ``columns``."""
        blocks, rhs = [], []
        if self.H is not None:
            blocks.append(as_csr(self.H))
            rhs.append(self.b)
        if self.relation in ("ge", "le") and self.r:
            sign = -1.0 if self.relation == "ge" else 1.0
            blocks.append(as_csr(self.B) * sign)
            rhs.append(sign * (np.asarray(xhat, dtype=np.float64) - self.a))
        eye = sp.identity(self.m, format="csr")
        up, lo = np.isfinite(self.ub) & bounds, np.isfinite(self.lb) & bounds
        if columns is not None:
            keep = np.zeros(self.m, dtype=bool)
            keep[columns] = True
            up, lo = up & keep, lo & keep
        if up.any():
            blocks.append(eye[up])
            rhs.append(self.ub[up])
        if lo.any():
            blocks.append(-eye[lo])
            rhs.append(-self.lb[lo])
        if not blocks:
            return sp.csr_matrix((0, self.m)), np.zeros(0)
        return sp.csr_matrix(sp.vstack(blocks)), np.concatenate(rhs)

    def equalities(self, xhat: np.ndarray | None) -> tuple[sp.csr_matrix, np.ndarray]:
        """The equality rows E u = e (the subgoal rows if the relation is eq)."""
        if self.relation == "eq" and self.r:
            return as_csr(self.B), np.asarray(xhat, dtype=np.float64) - self.a
        return sp.csr_matrix((0, self.m)), np.zeros(0)

    def pins_u(self) -> bool:
        """Whether the equality rows alone fix u (E of full column rank)."""
        if self.relation != "eq" or not self.r:
            return False
        B = self.B.toarray() if sp.issparse(self.B) else self.B
        return np.linalg.matrix_rank(B) == self.m


@dataclass
class Demo:
    """One expert decision: the step's FOP data, the subgoal it attains, and the action."""

    data: FOPData
    xhat: np.ndarray | None = None
    """The subgoal; None (or omitted, ``Demo(data, u=u)``) for a FOP without one."""
    u: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.u is None:
            raise ValueError("Demo.u: the expert's action is required")
        self.u = np.asarray(self.u, dtype=np.float64).ravel()
        if self.xhat is None and self.data.r:
            raise ValueError(f"Demo.xhat: the FOP has a subgoal of {self.data.r} rows; give "
                             f"the subgoal the demo attains")
        self.xhat = np.zeros(0) if self.xhat is None else np.asarray(
            self.xhat, dtype=np.float64).ravel()
        if self.u.size != self.data.m:
            raise ValueError(f"Demo.u: has {self.u.size} entries, the FOP has {self.data.m}")


def nearest_feasible(data: FOPData, xhat: np.ndarray | None, u: np.ndarray,
                     tol: float = 1e-7) -> np.ndarray:
    """u itself when it keeps the FOP's constraints, else its Euclidean projection onto them
    (a demo from an expert whose constraints are looser than the FOP's, e.g. the exact
    obstacle circle against its tangent half-plane)."""
    u = np.asarray(u, dtype=np.float64)
    G, h = data.inequalities(xhat)
    E, e = data.equalities(xhat)
    ok = (G.shape[0] == 0 or np.all(G @ u <= h + tol * (1 + np.abs(h)))) and (
        E.shape[0] == 0 or np.allclose(E @ u, e, atol=tol * (1 + np.abs(e).max())))
    if ok:
        return u
    import cvxpy as cp

    from methods.structured.solvers import CLARABEL

    v = cp.Variable(u.size)
    cons = ([G @ v <= h] if G.shape[0] else []) + ([E @ v == e] if E.shape[0] else [])
    problem = cp.Problem(cp.Minimize(cp.sum_squares(v - u)), cons)
    try:
        problem.solve(**CLARABEL)
    except cp.SolverError as err:
        raise ValueError(f"projecting the demo onto its FOP failed: {err}") from err
    if v.value is None:
        raise ValueError(f"the demo's FOP has no feasible point ({problem.status})")
    return np.minimum(np.maximum(np.asarray(v.value), data.lb), data.ub)
