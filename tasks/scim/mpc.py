"""The expert: LP model-predictive control over T steps with the true future demand (HiGHS).

From step t with stock x_0 and units in transit, choose per step tau = 0..T-1 shipments
f_tau, orders w_tau and sales s_tau to maximize

    sum_tau  (price + penalty) 1's_tau - m_O'w_tau - m_T'f_tau - h'x_{tau+1}

subject to x_{tau+1} = x_tau - (shipped or sold) + (orders, arriving shipments, transit),
shipments_tau <= x_tau at warehouses, s_tau <= x_tau and 0 <= s_tau <= d_tau at stores,
warehouse stock and store inventory positions within capacity, 0 <= w <= max production;
apply the first step. Backlog instances plan with backlog and discarded units instead of
sales (:meth:`MPCExpert._plan_backlog`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from gymnasium.utils import seeding

from tasks.scim.env import after_demand
from tasks.scim.instance import Instance, episode_demand, mean_demand, store_room


class MPCExpert:
    """LP MPC with a perfect forecast: ``reset(seed)`` redraws the episode's demand."""

    def __init__(self, instance: Instance, horizon: int, steps: int,
                 dynamics: str = "paper") -> None:
        self.inst, self.T, self.steps, self.dynamics = instance, horizon, steps, dynamics
        self.demand: np.ndarray | None = None
        self.counters = {"mpc_failures": 0}

    def reset(self, seed: int | None) -> None:
        if seed is None:
            self.demand = None
            return
        rng, _ = seeding.np_random(seed)
        self.demand = episode_demand(rng, self.inst, self.steps, self.T, self.dynamics)

    def _forecast(self, t: int, now: np.ndarray) -> np.ndarray:
        if self.demand is not None and t + self.T <= self.demand.shape[0]:
            out = self.demand[t:t + self.T].copy()
        else:  # no seed: the demand of now, then the expected demand
            out = mean_demand(self.inst, np.arange(t, t + self.T))
        out[0] = now
        return out

    def _state(self, obs: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The demand over the horizon (now, then the forecast), the stock and the transit."""
        t = int(round(float(obs["t"][0])))
        d = self._forecast(t, np.asarray(obs["demand"], float))
        return d, np.asarray(obs["stock"], float), np.asarray(obs["transit"], float)

    def _first_step(self, cost, A_ub, b_ub, A_eq, b_eq, bounds) -> np.ndarray:
        """Solve the LP (HiGHS) and return its first block's [f_0, w_0] (nothing: a failure,
        counted)."""
        E, W = self.inst.E, self.inst.W
        from scipy.optimize import linprog  # here: `bench list` imports this module

        res = linprog(cost, A_ub=A_ub, b_ub=np.asarray(b_ub), A_eq=A_eq,
                      b_eq=np.asarray(b_eq), bounds=bounds, method="highs")
        if res.status != 0 or res.x is None:
            self.counters["mpc_failures"] += 1
            return np.zeros(E + W)
        return np.maximum(res.x[:E + W], 0.0)

    def plan(self, obs: dict) -> np.ndarray:
        """The first step [f_0, w_0] of the optimal plan from this state."""
        if self.inst.backlog:
            return self._plan_backlog(obs)
        inst, T = self.inst, self.T
        W, S, E, n = inst.W, inst.S, inst.E, inst.n
        d, x0, transit = self._state(obs)
        L = transit.shape[0]
        size = E + W + S + n  # block per tau: [f, w, s, x_{tau+1}]
        off = {"f": 0, "w": E, "s": E + W, "x": E + W + S}
        col = lambda tau, k: tau * size + off[k]  # noqa: E731
        N = T * size
        cost, lb, ub = np.zeros(N), np.zeros(N), np.full(N, np.inf)
        for tau in range(T):
            cost[col(tau, "f"):col(tau, "f") + E] = inst.transport_cost
            cost[col(tau, "w"):col(tau, "w") + W] = inst.production_cost
            cost[col(tau, "s"):col(tau, "s") + S] = -(inst.price + inst.shortage_penalty)
            cost[col(tau, "x"):col(tau, "x") + n] = inst.storage_cost
            ub[col(tau, "w"):col(tau, "w") + W] = inst.max_production
            ub[col(tau, "s"):col(tau, "s") + S] = d[tau]
            ub[col(tau, "x"):col(tau, "x") + W] = inst.capacity[:W]
        edges = np.arange(E)
        eq, b_eq = _Rows(N), []
        ub_rows, b_ub = _Rows(N), []
        for tau in range(T):
            known = transit[tau] if tau < L else np.zeros(n)
            # stock balance: x_{tau+1} - x_tau + out(f_tau) - w_tau + s_tau - landing = transit
            for i in range(W):
                cols = [col(tau, "x") + i, col(tau, "w") + i]
                vals = [1.0, -1.0]
                cols += list(col(tau, "f") + edges[inst.src == i])
                vals += [1.0] * int((inst.src == i).sum())
                rhs = known[i]
                if tau == 0:
                    rhs += x0[i]
                else:
                    cols.append(col(tau - 1, "x") + i)
                    vals.append(-1.0)
                eq.add(cols, vals)
                b_eq.append(rhs)
            for j in range(S):
                node = W + j
                cols, vals = [col(tau, "x") + node, col(tau, "s") + j], [1.0, 1.0]
                for e in edges[inst.dst == node]:
                    sent = tau + 1 - inst.lead[e]
                    if sent >= 0:
                        cols.append(col(sent, "f") + e)
                        vals.append(-1.0)
                rhs = known[node]
                if tau == 0:
                    rhs += x0[node]
                else:
                    cols.append(col(tau - 1, "x") + node)
                    vals.append(-1.0)
                eq.add(cols, vals)
                b_eq.append(rhs)
            # shipments <= stock at warehouses; sales <= stock at stores
            for i in range(W):
                cols = list(col(tau, "f") + edges[inst.src == i])
                vals = [1.0] * len(cols)
                if tau == 0:
                    rhs = x0[i]
                else:
                    cols.append(col(tau - 1, "x") + i)
                    vals.append(-1.0)
                    rhs = 0.0
                ub_rows.add(cols, vals)
                b_ub.append(rhs)
            for j in range(S):
                node = W + j
                if tau == 0:
                    ub_rows.add([col(0, "s") + j], [1.0])
                    b_ub.append(x0[node])
                else:
                    ub_rows.add([col(tau, "s") + j, col(tau - 1, "x") + node], [1.0, -1.0])
                    b_ub.append(0.0)
                # inventory position: x_tau - s_tau + transit after tau + planned in flight
                cols, vals = [col(tau, "s") + j], [-1.0]
                rhs = inst.capacity[node] - transit[tau:, node].sum()
                if tau == 0:
                    rhs -= x0[node]
                else:
                    cols.append(col(tau - 1, "x") + node)
                    vals.append(1.0)
                for e in edges[inst.dst == node]:
                    for sent in range(max(0, tau + 1 - inst.lead[e]), tau + 1):
                        cols.append(col(sent, "f") + e)
                        vals.append(1.0)
                ub_rows.add(cols, vals)
                b_ub.append(rhs)
        return self._first_step(cost, ub_rows.matrix(), b_ub, eq.matrix(), b_eq,
                                np.column_stack([lb, ub]))

    def _plan_backlog(self, obs: dict) -> np.ndarray:
        """The plan on a backlog instance, an LP over steps tau.

        Per step: shipments f, orders w, the stock on hand h after demand and shipping
        (every node), the backlog b (stores) and the units discarded above capacity o;
        minimize transport + production + storage on h + penalty (b + o) subject to

            warehouses: h_tau + out(f_tau) = h_{tau-1} - o_{tau-1} + w_{tau-1} + landing,
            stores:     h_tau - b_tau = h_{tau-1} - b_{tau-1} - o_{tau-1} + arrivals - d_tau,
            h_tau - o_tau <= capacity,   f, w, h, b, o >= 0,   w <= max production

        (at tau = 0 the right-hand sides are the stock now). The revenue (price * demand)
        does not depend on the plan."""
        inst, T = self.inst, self.T
        W, S, E, n = inst.W, inst.S, inst.E, inst.n
        d, x0, transit = self._state(obs)
        L = transit.shape[0]
        size = E + W + n + S + n  # block per tau: [f, w, h, b, o]
        off = {"f": 0, "w": E, "h": E + W, "b": E + W + n, "o": E + W + n + S}
        col = lambda tau, k: tau * size + off[k]  # noqa: E731
        N = T * size
        cost, ub = np.zeros(N), np.full(N, np.inf)
        for tau in range(T):
            cost[col(tau, "f"):col(tau, "f") + E] = inst.transport_cost
            cost[col(tau, "w"):col(tau, "w") + W] = inst.production_cost
            cost[col(tau, "h"):col(tau, "h") + n] = inst.storage_cost
            cost[col(tau, "b"):col(tau, "b") + S] = inst.shortage_penalty
            cost[col(tau, "o"):col(tau, "o") + n] = inst.shortage_penalty
            ub[col(tau, "w"):col(tau, "w") + W] = inst.max_production
        edges = np.arange(E)
        eq, b_eq, cap, b_cap = _Rows(N), [], _Rows(N), []
        for tau in range(T):
            landing = transit[tau - 1] if 1 <= tau <= L else np.zeros(n)
            for i in range(W):
                cols = [col(tau, "h") + i, *(col(tau, "f") + edges[inst.src == i])]
                vals = [1.0] * len(cols)
                rhs = x0[i] if tau == 0 else landing[i]
                if tau > 0:
                    cols += [col(tau - 1, "h") + i, col(tau - 1, "o") + i,
                             col(tau - 1, "w") + i]
                    vals += [-1.0, 1.0, -1.0]
                eq.add(cols, vals)
                b_eq.append(rhs)
            for j in range(S):
                node = W + j
                cols, vals = [col(tau, "h") + node, col(tau, "b") + j], [1.0, -1.0]
                rhs = (x0[node] if tau == 0 else landing[node]) - d[tau, j]
                if tau > 0:
                    cols += [col(tau - 1, "h") + node, col(tau - 1, "b") + j,
                             col(tau - 1, "o") + node]
                    vals += [-1.0, 1.0, 1.0]
                for e in edges[inst.dst == node]:
                    sent = tau - inst.lead[e]
                    if sent >= 0:
                        cols.append(col(sent, "f") + e)
                        vals.append(-1.0)
                eq.add(cols, vals)
                b_eq.append(rhs)
            for k in range(n):
                cap.add([col(tau, "h") + k, col(tau, "o") + k], [1.0, -1.0])
                b_cap.append(inst.capacity[k])
        return self._first_step(cost, cap.matrix(), b_cap, eq.matrix(), b_eq,
                                np.column_stack([np.zeros(N), ub]))

    def act(self, obs: dict) -> np.ndarray:
        """The plan's first step, repaired to the env's feasibility tolerances."""
        return project(self.inst, obs, self.plan(obs))


class _Rows:
    """Sparse constraint rows collected one at a time."""

    def __init__(self, n_cols: int) -> None:
        self.n_cols, self.count, self.rows, self.cols, self.vals = n_cols, 0, [], [], []

    def add(self, cols, vals) -> None:
        self.rows.append(np.full(len(cols), self.count))
        self.count += 1
        self.cols.append(np.asarray(cols, dtype=int))
        self.vals.append(np.asarray(vals, dtype=float))

    def matrix(self) -> sp.csr_matrix:
        if not self.count:
            return sp.csr_matrix((0, self.n_cols))
        return sp.csr_matrix((np.concatenate(self.vals), (np.concatenate(self.rows),
                                                          np.concatenate(self.cols))),
                             shape=(self.count, self.n_cols))


def project(inst: Instance, obs: dict, u: np.ndarray) -> np.ndarray:
    """A feasible action near u: clip to the bounds, scale each warehouse's shipments to
    its stock and each store's arriving shipments to its room, then cut orders to the
    warehouse room."""
    W, E = inst.W, inst.E
    u = np.maximum(np.asarray(u, dtype=np.float64).ravel(), 0.0)
    f, w = u[:E].copy(), np.minimum(u[E:], inst.max_production)
    stock, transit = np.asarray(obs["stock"], float), np.asarray(obs["transit"], float)
    out = np.bincount(inst.src, weights=f, minlength=W)
    ratio = np.where(out > stock[:W], stock[:W] / np.maximum(out, 1e-12), 1.0)
    f *= ratio[inst.src]
    left = after_demand(inst, stock, obs["demand"])
    room = store_room(inst, int(round(float(obs["t"][0]))), left + transit[:, W:].sum(0))
    inflow = np.bincount(inst.dst - W, weights=f, minlength=inst.S)
    ratio = np.where(inflow > room, room / np.maximum(inflow, 1e-12), 1.0)
    f *= ratio[inst.dst - W]
    out = np.bincount(inst.src, weights=f, minlength=W)
    w_room = np.maximum(inst.capacity[:W] - stock[:W] + out - transit[0, :W], 0.0)
    return np.concatenate([f, np.minimum(w, w_room)])
