"""Quadratic terminal costs on the one-step FOP: the paper's terminal-cost baselines.

The state after a decision is the FOP's subgoal rows s = a + B u (AV: the idle distribution
after dispatch; SCIM: the store positions after shipping and the orders; robot: the next
pose), seen through the task's optional :class:`TerminalState` map x = T s + t0 (robot: the
pose relative to the goal). A terminal cost V(x) = x'Qx + q'x + c0 (Q PSD) on it turns the
one-step FOP into the short-horizon controller

    min_u  c'u + 1/2 u'Pu + l ||u||^2 + V(T (a + B u) + t0)   s.t.  H u <= b, lb <= u <= ub,

a QP (Clarabel): with M = T B and x0 = T a + t0 the terminal cost adds 2 M'QM to P and
M'(2 Q x0 + q) to c. The quadratic part is kept factored, 2 M'QM = F'F with
F = sqrt(2 Lambda) U' M from Q = U Lambda U' (rank at most d), so the solver lifts d rows
w = F u instead of a dense m x m block. Acting alone (``value-approx``, ``inverse-mpc``)
it drops the subgoal rows; under an upper level (``impc-bilevel``) it keeps them.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp

from bench import Param
from methods.structured import FOP, FOPData


@runtime_checkable
class ShortHorizonTask(Protocol):
    """What a terminal-cost controller needs of a task: the one-step FOP (its subgoal rows
    a + B u are the state after the decision) and a projection to feasibility."""

    def fop(self, obs: Any) -> dict[str, Any]:
        """The step's FOP: the keyword arguments of ``methods.structured.FOPData``."""

    def project(self, obs: Any, u: np.ndarray) -> np.ndarray:
        """A feasible env action near u (m,)."""


@runtime_checkable
class TerminalState(Protocol):
    """Optional: the state a terminal cost sees, an affine map of the subgoal rows."""

    def terminal_state(self, obs: Any) -> tuple[np.ndarray, np.ndarray]:
        """(T (d, r), t0 (d,)): x = T s + t0 for the subgoal rows s = a + B u at obs."""


@dataclass
class TerminalCost:
    """V(x) = x'Qx + q'x + c0 with Q symmetric PSD (d x d)."""

    Q: np.ndarray
    q: np.ndarray
    c0: float = 0.0

    def __post_init__(self) -> None:
        self.Q = np.asarray(self.Q, dtype=np.float64)
        self.Q = (self.Q + self.Q.T) / 2.0
        self.q = np.asarray(self.q, dtype=np.float64).ravel()
        if self.Q.shape != (self.q.size, self.q.size):
            raise ValueError(f"TerminalCost.Q: must be {self.q.size} x {self.q.size} (the size "
                             f"of q), got {self.Q.shape}")

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """V at one state (d,) or at each row of (n, d)."""
        x = np.asarray(x, dtype=np.float64)
        return np.einsum("...i,ij,...j->...", x, self.Q, x) + x @ self.q + self.c0

    def to_dict(self) -> dict[str, Any]:
        return {"Q": self.Q, "q": self.q, "c0": float(self.c0)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TerminalCost:
        return cls(d["Q"], d["q"], float(d.get("c0", 0.0)))


def state_map(task: Any, obs: Any, r: int) -> tuple[np.ndarray, np.ndarray]:
    """(T, t0) of the task's :class:`TerminalState`, else the identity on the r rows."""
    if isinstance(task, TerminalState):
        T, t0 = task.terminal_state(obs)
        return np.atleast_2d(np.asarray(T, dtype=np.float64)), np.asarray(t0, float).ravel()
    return np.eye(r), np.zeros(r)


def terminal_state_of(task: Any, obs: Any, data: FOPData, u: np.ndarray) -> np.ndarray:
    """x = T (a + B u) + t0: the state the terminal cost sees after action u."""
    T, t0 = state_map(task, obs, data.r)
    return T @ data.subgoal_of(np.asarray(u, dtype=np.float64)) + t0


def with_terminal_cost(data: FOPData, V: TerminalCost, T: np.ndarray, t0: np.ndarray,
                       keep_subgoal: bool) -> FOPData:
    """The FOP plus V(T (a + B u) + t0), folded into its quadratic and linear costs."""
    if not data.r:
        raise ValueError("with_terminal_cost: the FOP has no subgoal rows a + B u, so no "
                         "state after the decision for a terminal cost")
    B = data.B.toarray() if sp.issparse(data.B) else np.asarray(data.B)
    M = T @ B
    x0 = T @ data.a + t0
    if M.shape[0] != V.q.size:
        raise ValueError(f"with_terminal_cost: the terminal cost is over {V.q.size} states, "
                         f"the task's terminal state has {M.shape[0]}")
    F = low_rank_factor(V.Q, M)
    if data.F is not None and F is not None:
        F = np.vstack([data.F.toarray() if sp.issparse(data.F) else data.F, F])
    elif F is None:
        F = data.F
    c_new = data.c + M.T @ (2.0 * V.Q @ x0 + V.q)
    if keep_subgoal:
        return dataclasses.replace(data, c=c_new, F=F)
    return FOPData(c=c_new, P=data.P, H=data.H, b=data.b, lb=data.lb, ub=data.ub,
                   names=data.names, F=F)


def low_rank_factor(Q: np.ndarray, M: np.ndarray) -> np.ndarray | None:
    """F with F'F = 2 M'QM (Q symmetric PSD; its negative eigenvalues, round-off, are
    dropped), one row per positive eigenvalue; None when Q is zero."""
    lam, U = np.linalg.eigh(Q)
    keep = lam > 1e-12 * max(1.0, float(np.abs(lam).max(initial=0.0)))
    if not keep.any():
        return None
    return np.sqrt(2.0 * lam[keep])[:, None] * (U[:, keep].T @ M)


class TerminalCostPolicy:
    """The short-horizon controller acting alone: min one-step cost + V(next state)."""

    def __init__(self, task: Any, V: TerminalCost, l: float) -> None:
        self.task, self.V = task, V
        self.fop = FOP(l=l)
        self.counters = {"fop_failures": 0}

    def act(self, obs: Any) -> np.ndarray:
        data = FOPData(**self.task.fop(obs))
        T, t0 = state_map(self.task, obs, data.r)
        result = self.fop.solve(with_terminal_cost(data, self.V, T, t0, keep_subgoal=False))
        if not result.ok:
            self.counters["fop_failures"] += 1
        u = result.u if result.ok else np.zeros(data.m)
        return self.task.project(obs, u)


def terminal_view(task: Any, V: TerminalCost) -> Any:
    """The same task (a shallow copy, of a subclass of its class) whose ``fop(obs)``
    carries V(T (a + B u) + t0) in its costs, the subgoal rows kept: an upper level trained
    over it sees the FOP plus the terminal cost, and every protocol check of the task
    holds for it unchanged."""
    base = type(task)

    class Terminal(base):
        def fop(self, obs: Any) -> dict[str, Any]:
            data = FOPData(**base.fop(self, obs))
            T, t0 = state_map(self, obs, data.r)
            view = with_terminal_cost(data, V, T, t0, keep_subgoal=True)
            return {f.name: getattr(view, f.name) for f in dataclasses.fields(view)}

    Terminal.__name__ = Terminal.__qualname__ = f"{base.__name__}WithTerminalCost"
    view = copy.copy(task)
    view.__class__ = Terminal
    return view


def kkt_demos(task: Any, ctx: Any) -> list:
    """The demos of the terminal-cost fit, selected as bilevel-learned selects its own
    (``DEMO_PARAMS``): noisy actions projected back, then kept within the controller's
    constraints."""
    from methods.bilevel import DEMO_SAMPLING, SymmetricDemos, perturb
    from methods.structured.data import nearest_feasible
    from methods.terminal.inverse_kkt import kkt_demo

    steps = [(o, u) for d in ctx.demos for o, u in zip(d.observations, d.actions, strict=False)]
    n = ctx["n_demos"]
    if n > len(steps):
        raise ValueError(f"n_demos: {n} requested but the expert rollouts hold {len(steps)} "
                         f"steps")
    if ctx["demo_sampling"] not in DEMO_SAMPLING:
        raise ValueError(f"demo_sampling: {ctx['demo_sampling']!r} is not one of "
                         f"{DEMO_SAMPLING}")
    if ctx["demo_sampling"] == "spread":
        steps = [steps[i] for i in np.linspace(0, len(steps) - 1, n).round().astype(int)]
    steps = steps[:n]
    if ctx["demo_symmetries"] and isinstance(task, SymmetricDemos):
        steps = [pair for o, u in steps for pair in [(o, u), *task.demo_symmetries(o, u)]]
    out = []
    for obs, u in steps:
        u = perturb(task, obs, u, ctx["demo_noise"], ctx.rng)
        data = FOPData(**task.fop(obs))
        T, t0 = state_map(task, obs, data.r)
        alone = FOPData(c=data.c, P=data.P, H=data.H, b=data.b, lb=data.lb, ub=data.ub)
        out.append(kkt_demo(data, nearest_feasible(alone, None, u), T, t0))
    return out


def fit_kkt(task: Any, ctx: Any) -> dict[str, Any]:
    """The inverse-MPC fit stage shared by ``inverse-mpc`` and ``impc-bilevel``."""
    from methods.terminal.inverse_kkt import fit_terminal_cost_kkt

    demos = kkt_demos(task, ctx)
    result = fit_terminal_cost_kkt(demos, ctx["l"], ridge=ctx["ridge"], form=ctx["terminal_form"])
    ctx.record("residual", result.residual)
    ctx.record("baseline_residual", result.baseline)
    ctx.record("demos", len(demos))
    ctx.log.info("inverse KKT on %d demos: relative stationarity residual %.4g (the plain "
                 "FOP: %.4g)", len(demos), result.residual, result.baseline)
    return {**result.V.to_dict(), "residual": result.residual, "baseline": result.baseline}


def terminal_outputs(fitted: Any) -> dict[str, Any]:
    """The fitted terminal cost as named outputs: ``terminal_Q`` (d x d), ``terminal_q``."""
    if not isinstance(fitted, dict) or "Q" not in fitted:
        return {}
    return {"terminal_Q": np.asarray(fitted["Q"]), "terminal_q": np.asarray(fitted["q"])}


class TerminalCostFit:
    """The fit stage of the methods whose terminal cost inverse MPC identifies: the
    ``n_demos`` expert decisions of ``DEMO_PARAMS``, :func:`fit_kkt`, and the fitted cost
    as named outputs."""

    @classmethod
    def demo_steps(cls, params):
        from methods.bilevel import DEMO_PARAMS

        return int(params.get("n_demos", DEMO_PARAMS["n_demos"].default))

    def fit(self, task, ctx):
        return fit_kkt(task, ctx)

    @classmethod
    def outputs(cls, fitted, trained):
        return terminal_outputs(fitted)


TERMINAL_PARAMS = {
    "ridge": Param(1e-4, "ridge on the terminal cost's Q and q (standardized units)",
                   low=0.0),
    "terminal_form": Param("full", "Q of the terminal cost: full (PSD) or diagonal",
                           choices=("full", "diagonal")),
    "l": Param(0.01, "stability weight l ||u||^2 of the controller", low=0.0),
}
