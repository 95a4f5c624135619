"""The AV rebalancing environment: a fleet serving trip requests and repositioning.

Every ordered pair of regions (i, j) is an edge e = i * n + j. At each step the action is
u = [f, g]: rebalancing flows f_e and passenger flows g_e (vehicles, real-valued).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from tasks.av.scenario import Scenario
from tasks.spaces import CheckedBox, EpisodeGuard, flat_action

TOL = 1e-6


class FlowSpace(CheckedBox):
    """The flows [f, g] >= 0 whose ``contains`` is the env's feasibility check.

    ``sample`` draws random rebalancing moves (no trips) from at most min(idle now, idle at
    reset) vehicles per region, so that a sample is feasible now and also right after any
    reset (gymnasium's checker steps one sample after a reset).
    """

    def __init__(self, env: AVEnv) -> None:
        super().__init__(env, 0.0, np.inf, (2 * env.E,), np.float64)

    def sample(self, mask=None, probability=None) -> np.ndarray:
        env, n = self.env, self.env.n
        available = env.initial_idle() if env.idle is None else np.minimum(
            env.idle, env.initial_idle())
        shares = self.np_random.dirichlet(np.ones(n + 1), size=n)[:, :n]
        f = shares * available[:, None] * (1.0 - 1e-9) * env.scenario.moves
        return np.concatenate([f.ravel(), np.zeros(env.E)])


def sample_demand(rng: np.random.Generator, scenario: Scenario) -> np.ndarray:
    """Trip requests per step and pair, Poisson with the scenario's rates (T_total, n, n)."""
    return rng.poisson(scenario.rate).astype(np.float64)


class AVEnv(EpisodeGuard, gym.Env):
    """Autonomous mobility on demand with rebalancing.

    **Observation** (Dict): ``t`` the step; ``idle`` the idle vehicles per region;
    ``arrivals[k]`` the vehicles reaching each region in k + 1 steps; ``demand[i, j]`` the
    trip requests of this step.

    **Action** (Box, 2 n^2): [f, g], every entry >= 0, f_ii = 0, g <= demand, and the
    outflow of each region sum_j (f_ij + g_ij) at most its idle vehicles. Anything else is
    refused with an error that names the violated rule.

    **Dynamics**: a vehicle sent along (i, j) leaves now and becomes idle at j after the
    trip (passengers) or rebalancing (empty) travel time (one step later under the
    scenario's ``dvr`` dynamics, where moves go between neighbours only); unserved requests
    are lost.

    **Reward**: trip revenue - operating cost - rebalancing cost, where a passenger trip
    earns its price minus ``cost_per_minute`` times its minutes and a rebalancing move costs
    ``cost_per_minute`` times its minutes. ``info`` holds each term and the served demand.

    **Episode end**: truncated after ``steps`` steps. The fleet is split evenly at reset.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: Scenario, steps: int, cost_per_minute: float) -> None:
        self.scenario, self.steps, self.cost_per_minute = scenario, steps, cost_per_minute
        n = scenario.n
        self.n, self.E = n, n * n
        self.max_time = int(max(scenario.trip_time.max(), scenario.reb_time.max())) + \
            scenario.delay
        self.blocked = np.flatnonzero(~scenario.moves.ravel())  # no move along these
        self.observation_space = gym.spaces.Dict({
            "t": gym.spaces.Box(0, steps, (1,), np.float64),
            "idle": gym.spaces.Box(0, np.inf, (n,), np.float64),
            "arrivals": gym.spaces.Box(0, np.inf, (self.max_time, n), np.float64),
            "demand": gym.spaces.Box(0, np.inf, (n, n), np.float64),
        })
        self.action_space = FlowSpace(self)
        self.idle = None
        self.out_edges = np.repeat(np.arange(n), n)  # origin of edge e
        self.in_edges = np.tile(np.arange(n), n)  # destination of edge e

    def _obs(self) -> dict[str, np.ndarray]:
        return {"t": np.array([float(self.t)]), "idle": self.idle.copy(),
                "arrivals": self.arrivals.copy(), "demand": self.demand[self.t].copy()}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.demand = sample_demand(self.np_random, self.scenario)
        self.idle = self.initial_idle()
        self.arrivals = np.zeros((self.max_time, self.n))
        self.t = 0
        self._start()
        return self._obs(), {}

    def initial_idle(self) -> np.ndarray:
        """The fleet split over the regions (see ``Scenario.initial_idle``)."""
        return self.scenario.initial_idle()

    def check_action(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(f, g) of a feasible action; ValueError naming the violated rule otherwise."""
        u = flat_action(u, 2 * self.E, "flows [f, g]")
        f, g = u[: self.E].copy(), u[self.E:].copy()
        scale = TOL * max(1.0, float(self.idle.max(initial=0)))
        if u.min() < -scale:
            e = int(np.argmin(u)) % self.E
            kind = "f" if int(np.argmin(u)) < self.E else "g"
            raise ValueError(f"action: negative flow {kind}[{e}] = {u.min():.4g} on edge "
                             f"{divmod(e, self.n)}")
        if np.any(f[self.blocked] > scale):
            e = int(self.blocked[np.argmax(f[self.blocked])])
            i, j = divmod(e, self.n)
            what = ("rebalancing within a region is not a move" if i == j else
                    f"regions {i} and {j} are no neighbours of the city graph")
            raise ValueError(f"action: {what} (f[{i},{j}] = {f[e]:.4g})")
        demand = self.demand[self.t].ravel()
        over = g - demand
        if np.any(over > scale):
            e = int(np.argmax(over))
            raise ValueError(f"action: passenger flow g{divmod(e, self.n)} = {g[e]:.4g} is "
                             f"above the demand {demand[e]:.4g}")
        f, g = np.maximum(f, 0.0), np.clip(g, 0.0, demand)
        f[self.blocked] = 0.0
        outflow = np.bincount(self.out_edges, weights=f + g, minlength=self.n)
        excess = outflow - self.idle
        if np.any(excess > scale):
            i = int(np.argmax(excess))
            raise ValueError(f"action: region {i} sends {outflow[i]:.4g} vehicles but has "
                             f"{self.idle[i]:.4g} idle")
        # absorb tolerance-level excess so that idle vehicles never go negative
        ratio = np.where(outflow > self.idle, self.idle / np.maximum(outflow, 1e-12), 1.0)
        return f * ratio[self.out_edges], g * ratio[self.out_edges]

    def step(self, action):
        self._check_running()
        f, g = self.check_action(action)
        sc, t, n = self.scenario, self.t, self.n
        minutes = sc.step_minutes
        trip_steps = sc.trip_time[t].ravel()
        reb_steps = sc.reb_time.ravel()
        revenue = float(g @ sc.price[t].ravel())
        operating = float(self.cost_per_minute * minutes * (g @ trip_steps))
        rebalancing = float(self.cost_per_minute * minutes * (f @ reb_steps))
        outflow = np.bincount(self.out_edges, weights=f + g, minlength=n)
        self.idle = np.maximum(self.idle - outflow, 0.0)
        for flows, times in ((g, trip_steps), (f, reb_steps)):
            moving = flows > 0
            np.add.at(self.arrivals, (times[moving] - 1 + sc.delay, self.in_edges[moving]),
                      flows[moving])
        self.idle += self.arrivals[0]
        self.arrivals = np.vstack([self.arrivals[1:], np.zeros((1, n))])
        self.t += 1
        info: dict[str, Any] = {
            "served_demand": float(g.sum()), "demand": float(self.demand[t].sum()),
            "revenue": revenue, "operating_cost": operating, "rebalancing_cost": rebalancing,
            "rebalanced": float(f.sum()),
        }
        truncated = self.t >= self.steps
        self._finish(truncated)
        passenger = revenue - operating
        if sc.dynamics == "dvr":  # the public DVR env counts no step's passengers below 0
            passenger = max(passenger, 0.0)
        return self._obs(), passenger - rebalancing, False, truncated, info

    def vehicles(self) -> float:
        """Every vehicle of the fleet: idle plus on the way (conserved)."""
        return float(self.idle.sum() + self.arrivals.sum())
