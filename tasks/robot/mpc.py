"""The expert: nonlinear MPC of the unicycle with CasADi and IPOPT.

Over N steps, minimize the stage costs subject to the exact unicycle dynamics, the bounds
on (v, w) and ||p_k - o_j|| >= r_j + d_safe for every obstacle; apply u_0. Built once (an
``Opti`` with parameters), warm-started from the previous plan shifted by one step. Two
costs (``cost``):

- ``horizon-reward``: minus the environment's reward summed over the horizon. The progress terms
  10 (d_k - d_{k+1}) telescope, the time cost is constant, so it is
  10 ||p_N - goal|| + r sum_k ||u_k||^2 (+ the repulsive field at every p_k), with r = c_u;
  it has no reason to arrive early (the time cost lies beyond the horizon);
- ``tracking``: sum_k [q ||p_k - goal||^2 + r ||u_k||^2 (+ the field)] + q_N ||p_N - goal||^2.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from tasks.robot.layout import Layout

IPOPT_OPTIONS = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                 "ipopt.max_iter": 300, "ipopt.tol": 1e-6}
"""The robot's IPOPT settings: silent, at most 300 iterations (a deterministic budget)."""


class NMPCExpert:
    """IPOPT-solved nonlinear MPC; ``counters['mpc_failures']`` counts failed solves."""

    def __init__(self, layout: Layout, ts: float, v_max: float, w_max: float, margin: float,
                 horizon: int, q: float, r: float, q_terminal: float,
                 field: tuple[float, float] | None, cost: str = "tracking",
                 progress: float = 10.0) -> None:
        if cost not in ("tracking", "horizon-reward"):
            raise ValueError(f"expert_cost: {cost!r} is not one of ('tracking', "
                             f"'horizon-reward')")
        self.N, self.v_max, self.w_max = horizon, v_max, w_max
        opti = ca.Opti()
        X = opti.variable(3, horizon + 1)
        U = opti.variable(2, horizon)
        x0 = opti.parameter(3)
        goal = np.asarray(layout.goal, dtype=float)
        kind, total = cost, 0
        opti.subject_to(X[:, 0] == x0)
        for k in range(horizon):
            v, w, th = U[0, k], U[1, k], X[2, k]
            opti.subject_to(X[:, k + 1] == X[:, k] + ts * ca.vertcat(v * ca.cos(th),
                                                                    v * ca.sin(th), w))
            p = X[:2, k + 1]
            if kind == "tracking":
                total += q * ca.sumsqr(p - goal)
            total += r * ca.sumsqr(U[:, k])
            for c, rad in zip(layout.centres, layout.radii, strict=True):
                opti.subject_to(ca.sumsqr(p - c) >= (rad + margin) ** 2)
                if field is not None:
                    amp, sigma = field
                    total += amp * ca.exp(-ca.sumsqr(p - c) / (2 * sigma**2))
        if kind == "tracking":
            total += q_terminal * ca.sumsqr(X[:2, horizon] - goal)
        else:  # the distance, smoothed at 0 (1 mm) so that IPOPT has a gradient there
            total += progress * ca.sqrt(ca.sumsqr(X[:2, horizon] - goal) + 1e-6)
        opti.subject_to(opti.bounded(0, U[0, :], v_max))
        opti.subject_to(opti.bounded(-w_max, U[1, :], w_max))
        opti.minimize(total)
        opti.solver("ipopt", IPOPT_OPTIONS)
        self.opti, self.X, self.U, self.x0 = opti, X, U, x0
        self.counters = {"mpc_failures": 0}
        self.reset(None)

    def reset(self, seed: int | None) -> None:
        self._X = self._U = None

    def act(self, obs: np.ndarray) -> np.ndarray:
        state = np.asarray(obs, dtype=float)
        self.opti.set_value(self.x0, state)
        plan = None if self._U is None else (self._X, self._U)
        plan = solve_from_plan(self.opti, self.X, self.U, state, plan)
        if plan is None:  # IPOPT failed: stand still (always safe) and replan next step
            self.counters["mpc_failures"] += 1
            self._X = self._U = None
            return np.zeros(2)
        self._X, self._U = plan
        u = self._U[:, 0]
        return np.clip(u, [0.0, -self.w_max], [self.v_max, self.w_max])


def solve_from_plan(opti: ca.Opti, X: Any, U: Any, state: np.ndarray,
                    plan: tuple[np.ndarray, np.ndarray] | None
                    ) -> tuple[np.ndarray, np.ndarray] | None:
    """Solve an N-step unicycle ``Opti`` (its parameters already set) warm-started from the
    previous plan shifted by one step (or standing still at ``state``); the new plan (X
    (3, N + 1), U (2, N)), or None when IPOPT fails."""
    N = U.shape[1]
    if plan is None:
        opti.set_initial(X, np.repeat(state[:, None], N + 1, axis=1))
        opti.set_initial(U, np.zeros((2, N)))
    else:  # the previous plan, one step on
        Xp, Up = plan
        opti.set_initial(X, np.hstack([Xp[:, 1:], Xp[:, -1:]]))
        opti.set_initial(U, np.hstack([Up[:, 1:], Up[:, -1:]]))
    try:
        sol = opti.solve()
    except RuntimeError:
        return None
    return (np.asarray(sol.value(X)).reshape(3, N + 1),
            np.asarray(sol.value(U)).reshape(2, N))
