"""Inverse MPC by an inverse-KKT residual fit of a quadratic terminal cost.

After Zhang et al. (IEEE TII 2024), who learn the quadratic cost of a short-horizon MPC so
that its decisions match an expert's. Shipped here as the convex first stage their method
admits: for demos (obs_t, u_t) of the expert and the controller of :mod:`methods.terminal`
acting alone, with x_t = T_t (a_t + B_t u_t) + t0_t and M_t = T_t B_t, stationarity at u_t is

    r_t = g_t + M_t'(2 Q x_t + q) + G_t' lambda_t + E_t' w_t = 0,

g_t the gradient of the one-step cost (c + (P + 2 l I) u_t), G_t the inequality rows (H and
the bounds) and lambda_t >= 0 only on the rows active at u_t (complementary slackness
holds by construction). It is linear in (Q, q, lambda, w), so

    min  sum_t ||r_t||^2 / sum_t ||g_t||^2 + ridge (||Q||_F^2 + ||q||^2),  Q PSD (or diagonal)

is a convex QP with one optimum: no restarts, no step sizes, and no zero gradients of the
LP-shaped FOPs that a fit through a differentiable layer meets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from methods.structured import Demo, FOPData
from methods.structured.solvers import CLARABEL
from methods.structured.terms import demo_terms
from methods.terminal import TerminalCost
from methods.terminal.value import FORMS

ACTIVE_TOL = 1e-6
STAGE_COSTS = ("none", "diagonal")
"""The controller's stage cost beyond the FOP's own: none, or a fitted u'diag(R)u."""


@dataclass
class KKTDemo:
    """One demo for the terminal-cost fit: the controller's FOP without the subgoal, the
    action, and the terminal state map's numbers at it."""

    data: FOPData
    u: np.ndarray
    M: np.ndarray
    """T B: d(state) / du."""
    x: np.ndarray
    """The state after the action: T (a + B u) + t0."""
    m_step: int | None = None
    """The size of one step's decision where u plans several (None: u is one step)."""


@dataclass
class KKTResult:
    """The fitted terminal cost, the relative stationarity residual it leaves and the one
    the plain one-step FOP leaves (Q = 0, q = 0), so the fit's gain is visible."""

    V: TerminalCost
    residual: float
    baseline: float
    status: str
    R: np.ndarray | None = None
    """The diagonal stage cost u'diag(R)u of each step's decision (``stage: diagonal``)."""


def kkt_demo(data: FOPData, u: np.ndarray, T: np.ndarray, t0: np.ndarray,
             terminal: tuple | None = None, m_step: int | None = None) -> KKTDemo:
    """The numbers of one demo (``data``: the task's FOP with its subgoal rows; the state
    after the decision a_N + B_N u with (B_N, a_N) = ``terminal``, by default (B, a))."""
    BN, aN = terminal if terminal is not None else (data.B, data.a)
    BN = BN.toarray() if sp.issparse(BN) else np.asarray(BN, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    alone = FOPData(c=data.c, P=data.P, H=data.H, b=data.b, lb=data.lb, ub=data.ub)
    return KKTDemo(alone, u, T @ BN, T @ (np.asarray(aN, dtype=np.float64) + BN @ u) + t0,
                   m_step)


def fit_terminal_cost_kkt(demos: list[KKTDemo], l: float, ridge: float = 1e-4,
                          form: str = "full", stage: str = "none") -> KKTResult:
    """The quadratic terminal cost whose controller makes the demos closest to stationary;
    with ``stage`` diagonal also a stage cost u'diag(R)u (R >= 0) on each step's decision,
    whose gradient 2 R u adds to the stationarity (still linear in the unknowns)."""
    if not demos:
        raise ValueError("fit_terminal_cost_kkt: no demos")
    if form not in FORMS:
        raise ValueError(f"terminal_form: {form!r} is not one of {FORMS}")
    if stage not in STAGE_COSTS:
        raise ValueError(f"stage_cost: {stage!r} is not one of {STAGE_COSTS}")
    d = demos[0].x.size
    terms = demo_terms([Demo(k.data, u=k.u) for k in demos], l)
    Q = cp.Variable((d, d), PSD=True) if form == "full" else None
    Qd = cp.Variable(d, nonneg=True) if form == "diagonal" else None
    Qm = Q if Q is not None else cp.diag(Qd)
    q = cp.Variable(d)
    step = demos[0].m_step or demos[0].u.size
    R = cp.Variable(step, nonneg=True) if stage == "diagonal" else None
    scale = sum(float(t.g @ t.g) for t in terms) or 1.0
    residuals, baseline_rows = [], []
    for k, t in zip(demos, terms, strict=True):
        Mf = k.M[:, t.free]
        grad = Mf.T @ (2.0 * Qm @ k.x + q)
        stat = t.g + grad
        if R is not None:  # d/du of u'diag(R)u per step block: 2 R_i u_i
            block = np.arange(k.u.size) % step
            tile = sp.csr_matrix((2.0 * k.u[t.free], (np.arange(t.free.size),
                                                      block[t.free])),
                                 shape=(t.free.size, step))
            stat = stat + tile @ R
        base = t.g
        active = np.flatnonzero(t.s <= ACTIVE_TOL * (1.0 + np.abs(t.s).max(initial=0.0)))
        if active.size:
            stat = stat + t.G[active].T @ cp.Variable(active.size, nonneg=True)
        if t.E.shape[0]:
            stat = stat + t.E.T @ cp.Variable(t.E.shape[0])
        residuals.append(stat)
        baseline_rows.append((t, active, base))
    fit = sum(cp.sum_squares(r) for r in residuals) / scale
    penalty = cp.sum_squares(Qm) + cp.sum_squares(q)
    if R is not None:
        penalty = penalty + cp.sum_squares(R)
    problem = cp.Problem(cp.Minimize(fit + ridge * penalty))
    problem.solve(**CLARABEL)
    if problem.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"the inverse-KKT fit failed: {problem.status}")
    V = TerminalCost(np.asarray(Qm.value, dtype=np.float64), np.asarray(q.value), 0.0)
    R_value = None if R is None else np.maximum(np.asarray(R.value, dtype=np.float64), 0.0)
    return KKTResult(V, float(fit.value), _baseline(baseline_rows, scale), problem.status,
                     R_value)


def _baseline(rows: list[tuple[Any, np.ndarray, np.ndarray]], scale: float) -> float:
    """The relative stationarity residual of the plain one-step FOP (no terminal cost)."""
    total = 0.0
    for t, active, g in rows:
        stat = g
        if active.size:
            stat = stat + t.G[active].T @ cp.Variable(active.size, nonneg=True)
        if t.E.shape[0]:
            stat = stat + t.E.T @ cp.Variable(t.E.shape[0])
        if isinstance(stat, np.ndarray):
            total += float(stat @ stat)
            continue
        problem = cp.Problem(cp.Minimize(cp.sum_squares(stat)))
        problem.solve(**CLARABEL)
        total += float(problem.value)
    return total / scale
