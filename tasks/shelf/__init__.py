"""One shelf: the harness's minimal structured task (the example of docs/extending.md).

A store orders u_t in [0, u_max] (units beyond the free shelf capacity - s_t are paid for
and discarded) and sells min(s_t + u_t, d_t) of a seasonal demand d_t = base (1 + 0.5
sin(2 pi t / period)); reward price * sold - cost * u - holding * s_{t+1}. The upper level
(SAC) proposes the stock after ordering, xhat; the FOP

    min_u  cost * u + w (s + u - xhat)^2   s.t.  0 <= u <= min(u_max, capacity - s)

turns it into the order. The expert orders up to the next ``horizon`` steps of demand.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from bench import Param, Task, Trajectory, task
from bench.core.api import Expert
from tasks.fop import FOPData
from tasks.protocols import FeatureTask, StructuredTask, SubgoalVector


class ShelfEnv(gym.Env):
    """Observation [s, t]; action the order u; refuses an order outside [0, u_max]."""

    def __init__(self, p: dict[str, Any]) -> None:
        self.p = p
        self.observation_space = gym.spaces.Box(0.0, np.inf, (2,), np.float64)
        self.action_space = gym.spaces.Box(0.0, p["u_max"], (1,), np.float64)

    def demand(self, t: int) -> float:
        return self.p["base"] * (1.0 + 0.5 * np.sin(2 * np.pi * t / self.p["period"]))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s, self.t = float(self.np_random.uniform(0.0, self.p["capacity"] / 2)), 0
        return np.array([self.s, 0.0]), {}

    def step(self, action):
        u = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        if not (np.isfinite(u) and -1e-9 <= u <= self.p["u_max"] + 1e-9):
            raise ValueError(f"order {u!r} is outside [0, u_max = {self.p['u_max']}]")
        d = self.demand(self.t)
        sold = min(self.s + u, d)
        self.s = min(self.s + u, self.p["capacity"]) - sold  # beyond the shelf: discarded
        self.t += 1
        reward = self.p["price"] * sold - self.p["cost"] * u - self.p["holding"] * self.s
        info = {"sold": sold, "demand": d}
        return np.array([self.s, float(self.t)]), reward, False, self.t >= self.p["steps"], info


class OrderUpToForecast:
    """The expert: order up to the next ``horizon`` steps of (known) demand."""

    def __init__(self, shelf: Shelf) -> None:
        self.shelf = shelf

    def act(self, obs: np.ndarray) -> np.ndarray:
        env, t = self.shelf.make_env(0), int(obs[1])
        need = sum(env.demand(t + k) for k in range(self.shelf.params["horizon"]))
        return self.shelf.project(obs, np.array([need - obs[0]]))


@task
class Shelf(Task, Expert, StructuredTask, FeatureTask, SubgoalVector):
    """One shelf with seasonal demand: a one-variable structured task (SAC upper level)."""

    name = "shelf"
    upper_level = "sac"  # tasks.protocols.UpperLevelChoice (SAC: FeatureTask, SubgoalVector)
    parameters = {
        "steps": Param(24, "steps per episode", low=1),
        "capacity": Param(40.0, "shelf capacity", low=1.0),
        "u_max": Param(20.0, "largest order", low=0.0),
        "base": Param(10.0, "mean demand per step", low=0.0),
        "period": Param(12, "steps per demand season", low=1),
        "price": Param(3.0, "revenue per unit sold", low=0.0),
        "cost": Param(1.0, "cost per unit ordered", low=0.0),
        "holding": Param(0.2, "cost per unit left on the shelf", low=0.0),
        "horizon": Param(3, "expert: steps of demand it orders for", low=1),
        "w": Param(0.5, "FOP: weight of the subgoal tracking", low=0.0),
    }
    test_params = {"steps": 8}
    metrics = {"reward": "higher", "lost_sales": "lower"}

    def make_env(self, seed: int) -> ShelfEnv:
        return ShelfEnv(self.params)

    def expert(self) -> OrderUpToForecast:
        return OrderUpToForecast(self)

    def episode_metrics(self, trajectory: Trajectory) -> dict[str, float]:
        lost = sum(i["demand"] - i["sold"] for i in trajectory.infos)
        return {"reward": trajectory.total_reward, "lost_sales": float(lost)}

    # tasks.protocols.StructuredTask
    def fop(self, obs: Any) -> FOPData:
        room = min(self.params["u_max"], self.params["capacity"] - obs[0])
        return FOPData(c=[self.params["cost"]], B=[[1.0]], a=[obs[0]], relation="soft",
                       weight=self.params["w"], lb=0.0, ub=max(room, 0.0))

    def subgoal_from_action(self, obs: Any, action: np.ndarray) -> np.ndarray:
        return np.array([self.params["capacity"] * (float(action[0]) + 1.0) / 2.0])

    def subgoal_of(self, obs: Any, u: np.ndarray) -> np.ndarray:
        return np.array([obs[0] + float(u[0])])

    def project(self, obs: Any, u: np.ndarray) -> np.ndarray:
        room = min(self.params["u_max"], self.params["capacity"] - obs[0])
        return np.clip(np.asarray(u, dtype=np.float64).reshape(1), 0.0, max(room, 0.0))

    # tasks.protocols.FeatureTask and tasks.protocols.SubgoalVector
    def features(self, obs: Any) -> np.ndarray:
        return np.array([obs[0] / self.params["capacity"], obs[1] / self.params["steps"]])

    def subgoal_dim(self) -> int:
        return 1
