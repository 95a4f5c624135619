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
it drops the subgoal rows; under an upper level (``impc-bilevel``) it keeps them, and then V
can act only where the subgoal leaves a + B u free: on AV at subgoal share 1 the rows are
tight on the whole feasible set (they sum to the idle fleet on both sides), V is constant
there, and only the choice of trips and routes is left, which V does not see
(``python -m tasks.av.freedom`` measures that set).
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from bench import Param
from bench.core import contracts
from methods.structured import FOP, FOPData
from tasks.protocols import MultiStepTask, SymmetricDemos, TerminalController, TerminalState

CONTROLLERS = ("task", "fop")
"""Who acts for a terminal cost: the task's :class:`TerminalController` where it has one
(else the FOP), or always the FOP-based QP."""

STATE_MAPS = ("task", "subgoal")
"""What the terminal cost sees: the task's :class:`TerminalState` map of the state after the
decision (the identity where it has none), or the subgoal rows themselves."""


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


def state_map(task: Any, obs: Any, r: int, kind: str = "task") -> tuple[np.ndarray, np.ndarray]:
    """(T, t0) of the task's :class:`TerminalState` (``kind`` task), else the identity on
    the r rows."""
    if kind not in STATE_MAPS:
        raise ValueError(f"state_map: {kind!r} is not one of {STATE_MAPS}")
    if kind == "task" and contracts.declares(task, TerminalState):
        T, t0 = task.terminal_state(obs)
        return np.atleast_2d(np.asarray(T, dtype=np.float64)), np.asarray(t0, float).ravel()
    return np.eye(r), np.zeros(r)


def terminal_state_of(task: Any, obs: Any, data: FOPData, u: np.ndarray,
                      kind: str = "task") -> np.ndarray:
    """x = T (a + B u) + t0: the state the terminal cost sees after action u."""
    T, t0 = state_map(task, obs, data.r, kind)
    return T @ data.subgoal_of(np.asarray(u, dtype=np.float64)) + t0


@dataclass
class Program:
    """The short-horizon controller's program at one state, before the terminal cost: the
    FOP over z (subgoal rows of step 0), the state after its last step a_N + B_N z, the map
    (T, t0) the terminal cost sees it through and the size m of the decision now, z[:m]."""

    data: FOPData
    terminal: tuple[Any, np.ndarray]
    T: np.ndarray
    t0: np.ndarray
    m: int


def program(task: Any, obs: Any, horizon: int = 1, kind: str = "task") -> Program:
    """The one-step FOP (horizon 1), else the task's :class:`MultiStepTask` program."""
    one = task.fop(obs)
    if horizon == 1:
        data, terminal = one, (one.B, one.a)
    elif not contracts.declares(task, MultiStepTask):
        raise _no_multi_step(task, horizon)
    else:
        data, terminal = task.horizon_fop(obs, horizon)
    BN = terminal[0].toarray() if sp.issparse(terminal[0]) else np.asarray(terminal[0], float)
    T, t0 = state_map(task, obs, BN.shape[0], kind)
    return Program(data, (BN, np.asarray(terminal[1], float)), T, t0, one.m)


def with_terminal_cost(data: FOPData, V: TerminalCost, T: np.ndarray, t0: np.ndarray,
                       keep_subgoal: bool, terminal: tuple | None = None) -> FOPData:
    """The FOP plus V(T (a_N + B_N u) + t0), folded into its quadratic and linear costs;
    (B_N, a_N) = ``terminal``, by default the subgoal rows (B, a)."""
    if terminal is None:
        if not data.r:
            raise ValueError("with_terminal_cost: the FOP has no subgoal rows a + B u, so no "
                             "state after the decision for a terminal cost")
        terminal = (data.B, data.a)
    B = terminal[0].toarray() if sp.issparse(terminal[0]) else np.asarray(terminal[0])
    M = T @ B
    x0 = T @ np.asarray(terminal[1], dtype=np.float64) + t0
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


def with_stage_cost(data: FOPData, R: np.ndarray | None) -> FOPData:
    """The FOP plus u'diag(R)u on each step's decision (R over one step, tiled over the
    steps z plans): 2 diag(R) added to its quadratic."""
    if R is None:
        return data
    R = np.asarray(R, dtype=np.float64).ravel()
    if data.m % R.size:
        raise ValueError(f"stage_R: {R.size} weights do not tile the {data.m} decisions")
    extra = sp.diags(2.0 * np.tile(R, data.m // R.size))
    P = extra if data.P is None else sp.csr_matrix(data.P) + extra
    return dataclasses.replace(data, P=P)


class TerminalCostPolicy:
    """The short-horizon controller acting alone: min the cost of its ``horizon`` steps +
    V(the state after them); it applies the first step."""

    def __init__(self, task: Any, V: TerminalCost, l: float, horizon: int = 1,
                 state_map: str = "task", stage_R: np.ndarray | None = None) -> None:
        self.task, self.V, self.horizon, self.kind = task, V, horizon, state_map
        self.stage_R = stage_R
        self.fop = FOP(l=l)
        self.counters = {"fop_failures": 0}

    def act(self, obs: Any) -> np.ndarray:
        prog = program(self.task, obs, self.horizon, self.kind)
        data = with_stage_cost(prog.data, self.stage_R)
        result = self.fop.solve(with_terminal_cost(data, self.V, prog.T, prog.t0,
                                                   keep_subgoal=False, terminal=prog.terminal))
        if not result.ok:
            self.counters["fop_failures"] += 1
        u = result.u[:prog.m] if result.ok else np.zeros(prog.m)
        return self.task.project(obs, u)


def check_horizon(task: Any, ctx: Any) -> None:
    """Refuse, before any fit, a horizon N > 1 that the acting controller cannot plan: the
    FOP's needs the task's :class:`MultiStepTask` model."""
    own = ctx["controller"] == "task" and contracts.declares(task, TerminalController)
    if ctx["horizon"] > 1 and not own and not contracts.declares(task, MultiStepTask):
        raise _no_multi_step(task, ctx["horizon"])


def _no_multi_step(task: Any, horizon: int) -> ValueError:
    """The refusal of a horizon N > 1 on a task without a :class:`MultiStepTask` model."""
    name = getattr(task, "name", type(task).__name__)
    return ValueError(f"horizon: {horizon} needs a multi-step model of the task "
                      f"(horizon_fop); task {name!r} has none, so its controllers are "
                      f"one-step (horizon 1)")


def terminal_policy(task: Any, V: TerminalCost, ctx: Any) -> Any:
    """The acting controller of ``value-approx`` and ``inverse-mpc``: the task's own
    (``controller: task`` and a :class:`TerminalController`) or the FOP's QP."""
    stage_R = ctx.fitted.get("stage_R") if isinstance(ctx.fitted, dict) else None
    if ctx["controller"] not in CONTROLLERS:
        raise ValueError(f"controller: {ctx['controller']!r} is not one of {CONTROLLERS}")
    if ctx["controller"] == "task" and contracts.declares(task, TerminalController):
        return task.terminal_controller(V, ctx["horizon"], ctx["l"], ctx["state_map"], stage_R)
    return TerminalCostPolicy(task, V, ctx["l"], ctx["horizon"], ctx["state_map"], stage_R)


def terminal_view(task: Any, V: TerminalCost, horizon: int = 1, state_map: str = "task",
                  stage_R: np.ndarray | None = None) -> Any:
    """The same task (a shallow copy, of a subclass of its class) whose ``fop(obs)``
    carries V(the state after ``horizon`` steps) in its costs, the subgoal rows (of the
    step now) kept: an upper level trained over it sees the FOP plus the terminal cost, and
    every protocol check of the task holds for it unchanged. Over several steps its
    ``project`` and ``subgoal_of`` take the decision now, the first block of z."""
    base = type(task)

    class Terminal(base):
        def fop(self, obs: Any) -> FOPData:
            prog = program(task, obs, horizon, state_map)
            return with_terminal_cost(with_stage_cost(prog.data, stage_R), V, prog.T,
                                      prog.t0, keep_subgoal=True, terminal=prog.terminal)

        def project(self, obs: Any, u: np.ndarray) -> np.ndarray:
            return base.project(self, obs, self._now(obs, u))

        def subgoal_of(self, obs: Any, u: np.ndarray) -> np.ndarray:
            return base.subgoal_of(self, obs, self._now(obs, u))

        def _now(self, obs: Any, u: np.ndarray) -> np.ndarray:
            u = np.asarray(u, dtype=np.float64)
            if horizon == 1:
                return u
            return u[:base.fop(self, obs).m]

    Terminal.__name__ = Terminal.__qualname__ = f"{base.__name__}WithTerminalCost"
    view = copy.copy(task)
    view.__class__ = Terminal
    return view


def kkt_demos(task: Any, ctx: Any) -> list:
    """The demos of the terminal-cost fit, selected as bilevel-learned selects its own
    (``DEMO_PARAMS``): noisy actions projected back, then kept within the controller's
    constraints. Over a ``horizon`` of N > 1 steps a demo is the expert's decision and the
    next N - 1 of its episode (its closed-loop plan; none past the episode's end)."""
    from methods.bilevel import DEMO_SAMPLING, perturb
    from methods.terminal.inverse_kkt import kkt_demo
    from methods.terminal.value import sample_steps
    from tasks.fop import nearest_feasible

    horizon, kind = ctx["horizon"], ctx["state_map"]
    steps = sample_steps(ctx.demos)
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
    windows = [(traj.observations[t], [(traj.observations[k], traj.actions[k])
                                       for k in range(t, min(t + horizon, len(traj.actions)))])
               for traj, t in steps]
    if ctx["demo_symmetries"] and contracts.declares(task, SymmetricDemos):
        if horizon > 1:
            raise ValueError("demo_symmetries: the images of a demo are of one step, so "
                             "they need horizon 1")
        windows = [pair for o, w in windows
                   for pair in [(o, w), *[(o2, [(o2, u2)])
                                          for o2, u2 in task.demo_symmetries(o, w[0][1])]]]
    out = []
    for obs, window in windows:
        plan = [perturb(task, o, np.asarray(u, dtype=np.float64), ctx["demo_noise"], ctx.rng)
                for o, u in window]
        prog = program(task, obs, horizon, kind)
        z = np.zeros(prog.data.m)
        flat = np.concatenate(plan)[:prog.data.m]
        z[:flat.size] = flat
        d = prog.data
        alone = FOPData(c=d.c, P=d.P, H=d.H, b=d.b, lb=d.lb, ub=d.ub)
        out.append(kkt_demo(d, nearest_feasible(alone, None, z), prog.T, prog.t0,
                            terminal=prog.terminal, m_step=prog.m))
    return out


def fit_kkt(task: Any, ctx: Any) -> dict[str, Any]:
    """The inverse-MPC fit stage shared by ``inverse-mpc`` and ``impc-bilevel``."""
    from methods.terminal.inverse_kkt import fit_terminal_cost_kkt

    demos = kkt_demos(task, ctx)
    result = fit_terminal_cost_kkt(demos, ctx["l"], ridge=ctx["ridge"],
                                   form=ctx["terminal_form"], stage=ctx["stage_cost"])
    ctx.record("residual", result.residual)
    ctx.record("baseline_residual", result.baseline)
    ctx.record("demos", len(demos))
    ctx.log.info("inverse KKT on %d demos: relative stationarity residual %.4g (the plain "
                 "FOP: %.4g)", len(demos), result.residual, result.baseline)
    return {**result.V.to_dict(), "residual": result.residual, "baseline": result.baseline,
            "stage_R": result.R}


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


KKT_PARAMS = {
    "stage_cost": Param("none", "the controller's stage cost beyond the FOP's own: none "
                                "(the paper's inverse MPC learns the terminal cost) or a "
                                "diagonal u'diag(R)u fitted with it (Zhang et al.'s stage "
                                "weights)", choices=("none", "diagonal")),
}
"""The parameters of the inverse-KKT fit beyond :data:`TERMINAL_PARAMS`."""

ACTING_PARAMS = {
    "controller": Param("task", "who acts: the task's own controller where it has one (the "
                                "robot's IPOPT over the exact unicycle, obstacles hard), "
                                "else the FOP plus V (a QP); fop: always the QP "
                                "(for the methods that act alone; impc-bilevel's upper level "
                                "trains over the FOP)",
                        choices=CONTROLLERS),
}
"""Who acts for the methods whose controller acts alone (value-approx, inverse-mpc)."""

TERMINAL_PARAMS = {
    "horizon": Param(1, "steps N of the controller before its terminal cost (1: the "
                        "one-step FOP; more needs the task's multi-step model)", low=1),
    "state_map": Param("task", "the state the terminal cost sees: task (the task's "
                               "terminal_state map, e.g. the robot's pose relative to the "
                               "goal) or subgoal (the subgoal rows a + B u as they are)",
                       choices=STATE_MAPS),
    "ridge": Param(1e-4, "ridge on the terminal cost's Q and q (standardized units)",
                   low=0.0),
    "terminal_form": Param("full", "Q of the terminal cost: full (PSD) or diagonal",
                           choices=("full", "diagonal")),
    "l": Param(0.01, "stability weight l ||u||^2 of the controller", low=0.0),
}
