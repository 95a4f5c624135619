"""The expert: LP model-predictive control over T steps with the true future demand (HiGHS).

From step t with idle vehicles q and vehicles already on the way, choose flows
(f_tau, g_tau), tau = 0..T-1, to maximize sum_tau [ p_net' g_tau - c' f_tau ] subject to
outflow_tau <= q_tau, q_{tau+1} = q_tau - outflow_tau + arrivals_{tau+1}, 0 <= g_tau <= demand,
f >= 0 with no self loops; apply the first step. p_net is the price minus the operating
cost of the trip, c the cost of the rebalancing move.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from gymnasium.utils import seeding

from tasks.av.env import sample_demand
from tasks.av.scenario import Scenario


def edge_costs(scenario: Scenario, t: int, cost_per_minute: float) -> tuple[np.ndarray, ...]:
    """(rebalancing cost per vehicle, net passenger profit per vehicle) per edge at step t."""
    minutes = scenario.step_minutes * cost_per_minute
    t = min(t, scenario.horizon - 1)
    reb = minutes * scenario.reb_time.ravel().astype(float)
    profit = scenario.price[t].ravel() - minutes * scenario.trip_time[t].ravel()
    return reb, profit


FORECASTS = ("realized", "expected")
"""What the expert MPC plans on beyond the requests of the step now: the episode's realized
demand (a perfect forecast, the oracle's) or its expected rates."""


class MPCExpert:
    """LP MPC over ``horizon`` steps: with ``forecast`` realized, ``reset(seed)`` redraws the
    episode's demand and the plan sees it (a perfect forecast); with expected, the plan sees
    the requests of the step now and the scenario's rates after, whatever the seed."""

    def __init__(self, scenario: Scenario, horizon: int, cost_per_minute: float,
                 forecast: str = "realized") -> None:
        if forecast not in FORECASTS:
            raise ValueError(f"forecast: {forecast!r} is not one of {FORECASTS}")
        self.sc, self.T, self.beta = scenario, horizon, cost_per_minute
        self.forecast = forecast
        self.n = scenario.n
        self.E = self.n * self.n
        self.out_edges = np.repeat(np.arange(self.n), self.n)
        self.in_edges = np.tile(np.arange(self.n), self.n)
        self.demand: np.ndarray | None = None
        self.counters = {"mpc_failures": 0}

    def reset(self, seed: int | None) -> None:
        if seed is None or self.forecast == "expected":
            self.demand = None
            return
        rng, _ = seeding.np_random(seed)
        self.demand = sample_demand(rng, self.sc)

    def _forecast(self, t: int, T: int, now: np.ndarray) -> np.ndarray:
        if self.demand is not None:
            out = self.demand[t:t + T].copy()
        else:  # no seed: the requests of now, then the expected rates
            out = self.sc.rate[t:t + T].copy()
        out[0] = now
        return out

    def plan(self, obs: dict) -> np.ndarray:
        """The first step [f_0, g_0] of the optimal plan from this state."""
        n, E = self.n, self.E
        t = int(round(float(obs["t"][0])))
        T = max(1, min(self.T, self.sc.horizon - t))
        demand = self._forecast(t, T, np.asarray(obs["demand"]))
        q0, arrivals = np.asarray(obs["idle"], float), np.asarray(obs["arrivals"], float)
        nf = 2 * E * T  # flow variables: [f_tau, g_tau] blocks
        nq = n * T  # q_1 .. q_T
        col = lambda tau, kind: tau * 2 * E + (0 if kind == "f" else E)  # noqa: E731
        cost = np.zeros(nf + nq)
        lb, ub = np.zeros(nf + nq), np.full(nf + nq, np.inf)
        blocked = np.flatnonzero(~self.sc.moves.ravel())
        for tau in range(T):
            reb, profit = edge_costs(self.sc, t + tau, self.beta)
            cost[col(tau, "f"):col(tau, "f") + E] = reb
            cost[col(tau, "g"):col(tau, "g") + E] = -profit
            ub[col(tau, "f") + blocked] = 0.0
            ub[col(tau, "g"):col(tau, "g") + E] = demand[tau].ravel()
        # outflow_tau <= q_tau
        rows, cols, vals = [], [], []
        b_ub = np.zeros(n * T)
        for tau in range(T):
            for kind in ("f", "g"):
                rows.append(tau * n + self.out_edges)
                cols.append(col(tau, kind) + np.arange(E))
                vals.append(np.ones(E))
            if tau == 0:
                b_ub[:n] = q0
            else:
                rows.append(tau * n + np.arange(n))
                cols.append(nf + (tau - 1) * n + np.arange(n))
                vals.append(-np.ones(n))
        A_ub = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(n * T, nf + nq))
        # q_{tau+1} - q_tau + outflow_tau - arrivals of flows landing at tau + 1 = transit
        rows, cols, vals = [], [], []
        b_eq = np.zeros(n * T)
        for tau in range(T):
            rows.append(tau * n + np.arange(n))
            cols.append(nf + tau * n + np.arange(n))
            vals.append(np.ones(n))
            if tau == 0:
                b_eq[:n] += q0
            else:
                rows.append(tau * n + np.arange(n))
                cols.append(nf + (tau - 1) * n + np.arange(n))
                vals.append(-np.ones(n))
            if tau < arrivals.shape[0]:
                b_eq[tau * n:(tau + 1) * n] += arrivals[tau]
            for kind in ("f", "g"):
                rows.append(tau * n + self.out_edges)
                cols.append(col(tau, kind) + np.arange(E))
                vals.append(np.ones(E))
                times = (self.sc.reb_time.ravel() if kind == "f"
                         else self.sc.trip_time[min(t + tau, self.sc.horizon - 1)].ravel())
                land = tau + times + self.sc.delay  # the q index (1-based) they join
                ok = land <= T
                rows.append((land[ok] - 1) * n + self.in_edges[ok])
                cols.append(col(tau, kind) + np.arange(E)[ok])
                vals.append(-np.ones(int(ok.sum())))
        A_eq = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(n * T, nf + nq))
        from scipy.optimize import linprog  # here: `bench list` imports this module

        res = linprog(cost, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq,
                      bounds=np.column_stack([lb, ub]), method="highs")
        if res.status != 0 or res.x is None:
            self.counters["mpc_failures"] += 1
            return np.zeros(2 * E)
        return np.maximum(res.x[:2 * E], 0.0)

    def act(self, obs: dict) -> np.ndarray:
        """The plan's first step, repaired to the env's feasibility tolerances."""
        return project(self.plan(obs), obs, self.n, self.sc.moves)


def project(u: np.ndarray, obs: dict, n: int, moves: np.ndarray | None = None) -> np.ndarray:
    """A feasible action near u: clip to 0 <= f, 0 <= g <= demand, no move but the existing
    ``moves`` (n x n; default: every pair but self loops), then scale each region's outflow
    down to its idle vehicles."""
    E = n * n
    u = np.asarray(u, dtype=np.float64).ravel().copy()
    f, g = np.maximum(u[:E], 0.0), np.clip(u[E:], 0.0, np.asarray(obs["demand"]).ravel())
    f[np.arange(n) * (n + 1)] = 0.0
    if moves is not None:
        f = f * np.asarray(moves, dtype=bool).ravel()
    idle = np.asarray(obs["idle"], dtype=np.float64)
    outflow = np.bincount(np.repeat(np.arange(n), n), weights=f + g, minlength=n)
    ratio = np.where(outflow > idle, idle / np.maximum(outflow, 1e-12), 1.0)
    ratio = np.repeat(ratio, n)
    return np.concatenate([f * ratio, g * ratio])
