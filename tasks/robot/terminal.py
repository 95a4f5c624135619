"""The robot's own terminal-cost controller: the exact unicycle over N steps by IPOPT.

The obstacles are kept hard; the cost is the FOP's stage cost and a quadratic terminal cost
V of the pose the terminal cost sees (by default relative to the goal, ``terminal_state``):

    min  sum_k [(c_u + l) ||u_k||^2 + u_k' diag(R) u_k] + V(T [p_N; th_N] + t0)
    s.t. x_{k+1} = x_k + Ts [v_k cos th_k, v_k sin th_k, w_k],
         ||p_k - o_j|| >= r_j + d_safe  (k = 1..N, every obstacle of the layout),
         0 <= v_k <= v_max,  |w_k| <= w_max;

it applies u_0. The FOP's linearized half-planes are a convex restriction of these discs;
here they are exact. A failed solve stands still (always safe) and is counted.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from tasks.robot.env import split
from tasks.robot.mpc import IPOPT_OPTIONS, solve_from_plan


class TerminalNMPC:
    """The controller for one terminal cost V (Q, q over d states), rebuilt per layout."""

    def __init__(self, robot: Any, Q: np.ndarray, q: np.ndarray, horizon: int,
                 stability: float, relative: bool, stage_R: np.ndarray | None = None) -> None:
        self.robot, self.horizon, self.relative = robot, int(horizon), relative
        self.stability = float(stability)
        self.Q, self.q = np.asarray(Q, dtype=float), np.asarray(q, dtype=float).ravel()
        self.stage_R = None if stage_R is None else np.asarray(stage_R, float).ravel()
        self.counters = {"fop_failures": 0}
        self._solver: dict[str, Any] | None = None
        self._key: bytes | None = None
        self._plan: tuple[np.ndarray, np.ndarray] | None = None

    def __getstate__(self) -> dict[str, Any]:  # the CasADi objects are rebuilt on use
        return {**self.__dict__, "_solver": None, "_key": None, "_plan": None}

    def reset(self, seed: int | None) -> None:
        self._plan = None

    def _build(self, obs: np.ndarray) -> dict[str, Any]:
        p, N = self.robot.params, self.horizon
        layout = split(obs)[1]
        opti = ca.Opti()
        X, U = opti.variable(3, N + 1), opti.variable(2, N)
        x0, T, t0 = opti.parameter(3), opti.parameter(self.q.size, 3), opti.parameter(self.q.size)
        opti.subject_to(X[:, 0] == x0)
        total = 0
        for k in range(N):
            v, w, th = U[0, k], U[1, k], X[2, k]
            opti.subject_to(X[:, k + 1] == X[:, k] + p["ts"] * ca.vertcat(v * ca.cos(th),
                                                                          v * ca.sin(th), w))
            total += (p["c_u"] + self.stability) * ca.sumsqr(U[:, k])
            if self.stage_R is not None:
                total += ca.dot(ca.DM(self.stage_R), U[:, k] ** 2)
            for c, rad in zip(layout.centres, layout.radii, strict=True):
                opti.subject_to(ca.sumsqr(X[:2, k + 1] - c) >= (rad + p["margin"]) ** 2)
        x_end = T @ X[:, N] + t0
        total += ca.bilin(ca.DM(self.Q), x_end, x_end) + ca.dot(ca.DM(self.q), x_end)
        opti.subject_to(opti.bounded(0, U[0, :], p["v_max"]))
        opti.subject_to(opti.bounded(-p["w_max"], U[1, :], p["w_max"]))
        opti.minimize(total)
        opti.solver("ipopt", IPOPT_OPTIONS)
        return {"opti": opti, "X": X, "U": U, "x0": x0, "T": T, "t0": t0}

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        key = obs[3:].tobytes()
        if self._solver is None or key != self._key:
            self._solver, self._key, self._plan = self._build(obs), key, None
        s = self._solver
        state = split(obs)[0]
        if self.relative:
            T, t0 = self.robot.terminal_state(obs)
        else:
            T, t0 = np.eye(3), np.zeros(3)
        opti = s["opti"]
        opti.set_value(s["x0"], state)
        opti.set_value(s["T"], T)
        opti.set_value(s["t0"], t0)
        self._plan = solve_from_plan(opti, s["X"], s["U"], state, self._plan)
        if self._plan is None:
            self.counters["fop_failures"] += 1
            return np.zeros(2)
        return self.robot.project(obs, self._plan[1][:, 0])
