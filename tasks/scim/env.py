"""The supply chain environment: warehouses order (produce) and ship to stores that sell.

Each step's action is u = [f, w]: shipments f_e on every warehouse-to-store edge and
orders w_i at every warehouse (units, real-valued).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from tasks.scim.instance import Instance, episode_demand, episode_steps
from tasks.spaces import CheckedBox, EpisodeGuard, flat_action

TOL = 1e-6


class OrderSpace(CheckedBox):
    """The actions [f, w] >= 0 whose ``contains`` is the env's feasibility check.

    ``sample`` draws orders only (no shipments), at most the room left now and at reset,
    so that a sample is feasible now and right after any reset."""

    def __init__(self, env: SCIMEnv) -> None:
        super().__init__(env, 0.0, np.inf, (env.inst.E + env.inst.W,), np.float64)

    def sample(self, mask=None, probability=None) -> np.ndarray:
        inst, env = self.env.inst, self.env
        room = inst.capacity[: inst.W] - inst.initial_stock[: inst.W]
        if env.stock is not None:
            room = np.minimum(room, inst.capacity[: inst.W] - env.stock[: inst.W]
                              - env.transit[0, : inst.W])
        top = np.clip(np.minimum(room, inst.max_production), 0.0, None) * (1.0 - 1e-9)
        w = self.np_random.uniform(size=inst.W) * top
        return np.concatenate([np.zeros(inst.E), w])


def after_demand(inst: Instance, stock: np.ndarray, demand: np.ndarray) -> np.ndarray:
    """Each store's stock once this step's demand is taken from it: (stock - d)^+ with lost
    sales, stock - d (negative: backlog) with ``inst.backlog``."""
    left = np.asarray(stock, float)[inst.W:] - np.asarray(demand, float)
    return left if inst.backlog else np.maximum(left, 0.0)


class SCIMEnv(EpisodeGuard, gym.Env):
    """Multi-warehouse, multi-store inventory management with lost sales or backlog.

    **Observation** (Dict): ``t`` the step; ``stock`` the units on hand at every node;
    ``transit[k]`` the units reaching each node in k + 1 steps; ``demand`` this step's
    demand at every store (revealed before the decision, sold from the stock on hand).

    **Action** (Box, E + W): [f, w] >= 0 with, at every warehouse i, shipments
    sum_e f_e <= stock_i, order w_i <= max_production_i and
    stock_i - shipments_i + w_i + arriving_i <= capacity_i; at every store j the inventory
    position (stock_j - d_j)^+ + in transit_j + shipments in_j <= capacity_j. Anything else
    is refused with an error naming the rule.

    **Dynamics**: stores sell min(stock, demand) (the rest is lost); shipments arrive after
    their edge's lead time, orders after one step.

    **Reward**: price * sold - production - transport - storage (cost per unit on hand after
    the step) - shortage penalty * lost sales; ``info`` holds every term and the units sold
    (``served_demand``).

    **Backlog instances** (``instance.backlog``, the public one-factory presets): demand is
    taken from the store's stock even below zero (the backlog is served first when units
    arrive); the revenue is price * demand; after the step's demand and shipments, every
    unit on hand costs its storage cost, every unit of backlog and every unit above a
    node's capacity the shortage penalty, and the units above capacity are discarded. The
    capacity rules above are not enforced (``stock`` may be negative at the stores);
    ``served_demand`` counts the demand met from the stock on hand.

    **Episode end**: truncated after ``steps`` steps (``dynamics``: paper), or after one
    more step with no demand (public: the public env's loop runs t = 0..tf, see
    :data:`tasks.scim.instance.DYNAMICS`). The demand table is drawn at reset for the
    episode plus ``lookahead`` steps (the expert's forecast horizon).
    """

    metadata = {"render_modes": []}

    def __init__(self, instance: Instance, steps: int, lookahead: int = 0,
                 dynamics: str = "paper") -> None:
        self.inst, self.steps, self.lookahead = instance, steps, lookahead
        self.dynamics, self.horizon = dynamics, episode_steps(steps, dynamics)
        n, W = instance.n, instance.W
        self.observation_space = gym.spaces.Dict({
            "t": gym.spaces.Box(0, self.horizon, (1,), np.float64),
            "stock": gym.spaces.Box(-np.inf if instance.backlog else 0, np.inf, (n,),
                                    np.float64),
            "transit": gym.spaces.Box(0, np.inf, (instance.max_lead, n), np.float64),
            "demand": gym.spaces.Box(0, np.inf, (instance.S,), np.float64),
        })
        self.action_space = OrderSpace(self)
        self.out_inc, self.in_inc = instance.out_incidence(), instance.in_incidence()
        self.stock: np.ndarray | None = None
        self.transit = np.zeros((instance.max_lead, n))
        self.W = W

    def _obs(self) -> dict[str, np.ndarray]:
        return {"t": np.array([float(self.t)]), "stock": self.stock.copy(),
                "transit": self.transit.copy(), "demand": self.demand[self.t].copy()}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.demand = episode_demand(self.np_random, self.inst, self.steps, self.lookahead,
                                     self.dynamics)
        self.stock = self.inst.initial_stock.astype(float).copy()
        self.transit = np.zeros((self.inst.max_lead, self.inst.n))
        self.t = 0
        self._start()
        return self._obs(), {}

    def check_action(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(f, w) of a feasible action; ValueError naming the violated rule otherwise."""
        inst, W = self.inst, self.W
        u = flat_action(u, inst.E + W, "shipments and orders [f, w]")
        scale = TOL * max(1.0, float(inst.capacity.max()))
        if u.min() < -scale:
            k = int(np.argmin(u))
            name = f"f[{k}] (edge {inst.src[k]}->{inst.dst[k]})" if k < inst.E else \
                f"w[{k - inst.E}]"
            raise ValueError(f"action: negative {name} = {u[k]:.4g}")
        u = np.maximum(u, 0.0)
        f, w = u[: inst.E], u[inst.E:]
        rules = [
            (w - inst.max_production,
             lambda i: f"w[{i}] = {w[i]:.4g} is above the production limit "
                       f"{inst.max_production[i]:.4g}"),
            (self.out_inc @ f - self.stock[:W],
             lambda i: f"warehouse {i} ships {(self.out_inc @ f)[i]:.4g} units but holds "
                       f"{self.stock[i]:.4g}"),
            (self.warehouse_level(f, w) - inst.capacity[:W],
             lambda i: f"warehouse {i} would hold {self.warehouse_level(f, w)[i]:.4g} "
                       f"units, above its capacity {inst.capacity[i]:.4g}"),
            (self.store_position(f) - inst.capacity[W:],
             lambda j: f"store {W + j} would have an inventory position of "
                       f"{self.store_position(f)[j]:.4g}, above its capacity "
                       f"{inst.capacity[W + j]:.4g}"),
        ]
        for excess, message in rules[:2] if inst.backlog else rules:
            if np.any(excess > scale):
                raise ValueError(f"action: {message(int(np.argmax(excess)))}")
        return f, w

    def warehouse_level(self, f: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Units at each warehouse after the step: stock - shipments + arrivals + order."""
        return self.stock[: self.W] - self.out_inc @ f + self.transit[0, : self.W] + w

    def store_position(self, f: np.ndarray) -> np.ndarray:
        """Inventory position of each store after the step: its stock after demand
        (:func:`after_demand`) + in transit + the shipments sent to it now."""
        left = after_demand(self.inst, self.stock, self.demand[self.t])
        return left + self.transit[:, self.W:].sum(0) + self.in_inc @ f

    def step(self, action):
        self._check_running()
        f, w = self.check_action(action)
        if self.inst.backlog:
            return self._step_backlog(f, w)
        inst, W = self.inst, self.W
        demand = self.demand[self.t]
        sold = np.minimum(self.stock[W:], demand)
        self.stock[W:] -= sold
        self.stock[:W] = np.maximum(self.stock[:W] - self.out_inc @ f, 0.0)
        np.add.at(self.transit, (inst.lead - 1, inst.dst), f)
        self.transit[0, :W] += w
        self.stock += self.transit[0]
        self.transit = np.vstack([self.transit[1:], np.zeros((1, inst.n))])
        info: dict[str, Any] = {
            "served_demand": float(sold.sum()), "demand": float(demand.sum()),
            "revenue": inst.price * float(sold.sum()),
            "production_cost": float(inst.production_cost @ w),
            "transport_cost": float(inst.transport_cost @ f),
            "storage_cost": float(inst.storage_cost @ self.stock),
            "shortage_cost": inst.shortage_penalty * float((demand - sold).sum()),
        }
        reward = info["revenue"] - info["production_cost"] - info["transport_cost"] - \
            info["storage_cost"] - info["shortage_cost"]
        self.t += 1
        truncated = self.t >= self.horizon
        self._finish(truncated)
        return self._obs(), reward, False, truncated, info

    def _step_backlog(self, f: np.ndarray, w: np.ndarray):
        """One step of a backlog instance (the public presets' order of events)."""
        inst, W = self.inst, self.W
        demand = self.demand[self.t]
        sold = np.clip(np.minimum(self.stock[W:], demand), 0.0, None)
        self.stock[W:] -= demand
        self.stock[:W] = np.maximum(self.stock[:W] - self.out_inc @ f, 0.0)
        over = np.maximum(self.stock - inst.capacity, 0.0)
        info: dict[str, Any] = {
            "served_demand": float(sold.sum()), "demand": float(demand.sum()),
            "revenue": inst.price * float(demand.sum()),
            "production_cost": float(inst.production_cost @ w),
            "transport_cost": float(inst.transport_cost @ f),
            "storage_cost": float(inst.storage_cost @ np.maximum(self.stock, 0.0)),
            "shortage_cost": inst.shortage_penalty * float(np.maximum(-self.stock, 0.0).sum()),
            "overflow_cost": inst.shortage_penalty * float(over.sum()),
            "discarded": float(over.sum()),
        }
        self.stock -= over
        np.add.at(self.transit, (inst.lead - 1, inst.dst), f)
        self.transit[0, :W] += w
        self.stock += self.transit[0]
        self.transit = np.vstack([self.transit[1:], np.zeros((1, inst.n))])
        reward = info["revenue"] - info["production_cost"] - info["transport_cost"] - \
            info["storage_cost"] - info["shortage_cost"] - info["overflow_cost"]
        self.t += 1
        truncated = self.t >= self.horizon
        self._finish(truncated)
        return self._obs(), reward, False, truncated, info

    def units(self) -> float:
        """Every unit in the network: on hand plus in transit."""
        return float(self.stock.sum() + self.transit.sum())
