"""Planted inverse problems as a task: an expert whose FOP has known ReLU terms.

Each step poses a resource allocation (the distribution of ``methods.structured.planted``):
costs c_t = c0 (1 + 0.3 U(-1, 1)) and a requirement x_t ~ U(0.2 m, 0.6 m),

    min_u  c_t'u + sum_k max(theta_k*'u - nu_k*, 0) + l ||u||^2   s.t.  1'u >= x_t, 0 <= u <= 1,

and the expert solves it with the planted terms (theta*, nu*); the reward is minus that cost
(a unit of the requirement left unmet costs ``SHORTFALL_PRICE``).
The one-step FOP knows c_t and the requirement but not the terms, so an inverse fit on the
expert's decisions should recover them: the task of the solve-time scaling study (grids
over the dimension m, the fitted K and the number of demos) and a check of any inverse
solver on instances whose answer is known.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from bench import Param, Task, Trajectory, task
from bench.core.api import Expert
from methods.structured import FOP
from methods.structured.planted import planted_instance
from tasks.fop import FOPData
from tasks.protocols import FeatureTask, StructuredTask, SubgoalVector

COST_NOISE = 0.3
SHORTFALL_PRICE = 10.0
"""Cost of a unit of the requirement left unmet (above every cost the expert pays for one)."""


class PlantedEnv(gym.Env):
    """Observation [c (m), x, t]; action u in [0, 1]^m (else refused); a requirement left
    unmet costs ``SHORTFALL_PRICE`` a unit."""

    def __init__(self, planted, steps: int) -> None:
        self.planted, self.steps = planted, steps
        m = planted.c0.size
        self.m = m
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (m + 2,), np.float64)
        self.action_space = gym.spaces.Box(0.0, 1.0, (m,), np.float64)

    def _draw(self) -> np.ndarray:
        c = self.planted.c0 * (1.0 + COST_NOISE * self.np_random.uniform(-1, 1, size=self.m))
        x = self.np_random.uniform(0.2 * self.m, 0.6 * self.m)
        return np.concatenate([c, [x, float(self.t)]])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        self.obs = self._draw()
        return self.obs.copy(), {}

    def step(self, action):
        u = np.asarray(action, dtype=np.float64).ravel()
        c, x = self.obs[: self.m], self.obs[self.m]
        if u.size != self.m or np.any(u < -1e-9) or np.any(u > 1 + 1e-9):
            raise ValueError(f"action outside [0, 1]^{self.m}: {u}")
        p = self.planted
        cost = float(c @ u + np.maximum(p.theta @ u - p.nu, 0.0).sum() + p.l * u @ u
                     + SHORTFALL_PRICE * max(x - u.sum(), 0.0))
        self.t += 1
        self.obs = self._draw()
        return self.obs.copy(), -cost, False, self.t >= self.steps, {"cost": cost}


class PlantedExpert:
    """The FOP with the planted terms."""

    def __init__(self, task: Planted) -> None:
        self.task = task
        p = task.planted
        self.fop = FOP(p.theta, p.nu, l=p.l)
        self.counters = {"expert_failures": 0}

    def act(self, obs: np.ndarray) -> np.ndarray:
        data = self.task.fop(obs)
        result = self.fop.solve(data, np.array([obs[self.task.m]]))
        if not result.ok:
            self.counters["expert_failures"] += 1
            return self.task.project(obs, np.ones(self.task.m))
        return self.task.project(obs, result.u)


@task
class Planted(Task, Expert, StructuredTask, FeatureTask, SubgoalVector):
    """Resource allocation whose expert pays known ReLU terms (a SAC upper level may raise
    the requirement it is given)."""

    name = "planted"
    upper_level = "sac"
    parameters = {
        "m": Param(10, "decision variables", low=1),
        "planted_terms": Param(2, "ReLU terms the expert pays", low=1),
        "instance": Param(0, "seed of the planted terms and mean costs", low=0),
        "steps": Param(20, "steps per episode", low=1),
    }
    test_params = {"m": 4, "steps": 5}
    metrics = {"reward": "higher"}

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        p = self.params
        self.m = p["m"]
        self.planted = planted_instance(p["m"], p["planted_terms"], 1, seed=p["instance"])

    def make_env(self, seed: int) -> PlantedEnv:
        return PlantedEnv(self.planted, self.params["steps"])

    def expert(self) -> PlantedExpert:
        return PlantedExpert(self)

    def episode_metrics(self, trajectory: Trajectory) -> dict[str, float]:
        return {"reward": trajectory.total_reward}

    # tasks.protocols.StructuredTask
    def fop(self, obs: Any) -> FOPData:
        return FOPData(c=np.asarray(obs[: self.m], float), B=np.ones((1, self.m)),
                       relation="ge", lb=0.0, ub=1.0)

    def subgoal_from_action(self, obs: Any, action: np.ndarray) -> np.ndarray:
        """The requirement, raised by up to 0.2 m (action -1: the requirement itself)."""
        return np.array([obs[self.m] + 0.1 * self.m * (float(np.ravel(action)[0]) + 1.0)])

    def subgoal_of(self, obs: Any, u: np.ndarray) -> np.ndarray:
        return np.array([float(np.sum(u))])

    def project(self, obs: Any, u: np.ndarray) -> np.ndarray:
        """Clip to [0, 1], then raise the entries in proportion to their room until 1'u
        meets the requirement."""
        u = np.clip(np.asarray(u, dtype=np.float64).ravel(), 0.0, 1.0)
        short = float(obs[self.m]) - u.sum()
        if short > 0:
            room = 1.0 - u
            u = u + room * min(short / max(room.sum(), 1e-12), 1.0)
        return u

    # tasks.protocols.FeatureTask and tasks.protocols.SubgoalVector
    def features(self, obs: Any) -> np.ndarray:
        return np.concatenate([obs[: self.m], [obs[self.m] / self.m,
                                               obs[self.m + 1] / self.params["steps"]]])

    def subgoal_dim(self) -> int:
        return 1
