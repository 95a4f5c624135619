"""Linear-quadratic regulation: x+ = A x + B u + w, stage cost x'x + r u'u, terminal x'Px.

The harness's minimal example task. With the terminal cost P from the discrete algebraic
Riccati equation, the stationary gain u = -Kx is the exact optimum of every horizon, so
the expert is a true oracle and E[cost] = x0'P x0 + steps * noise^2 * tr(P).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from scipy.linalg import solve_discrete_are

from bench import Param, Task, Trajectory, rollout, task
from bench.core.api import Expert


def random_system(n: int, m: int, seed: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """A random (A, B) whose A has spectral radius ``radius`` (> 1: open-loop unstable)."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    a *= radius / np.max(np.abs(np.linalg.eigvals(a)))
    return a, rng.normal(size=(n, m))


class LQREnv(gym.Env):
    """Observation: the state x. Action: u in [-u_max, u_max]^m (anything else is refused).

    Reward: -(x'x + r u'u) per step, and -x'Px at the last step. Episode end: truncated
    after ``steps`` steps. ``info["cost"]`` is the step's cost.
    """

    def __init__(self, a, b, p, r, steps, noise, x0_scale, u_max):
        self.a, self.b, self.p, self.r = a, b, p, r
        self.steps, self.noise, self.x0_scale = steps, noise, x0_scale
        n, m = b.shape
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float64)
        self.action_space = gym.spaces.Box(-u_max, u_max, (m,), np.float64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.np_random.normal(scale=self.x0_scale, size=self.a.shape[0])
        self.t = 0
        return self.x.copy(), {}

    def step(self, action):
        if not hasattr(self, "x") or self.t >= self.steps:
            raise RuntimeError("step() before reset() or after the episode ended: call reset()")
        u = np.asarray(action, dtype=np.float64)
        if u.shape != self.action_space.shape or not np.all(np.isfinite(u)):
            raise ValueError(f"action must be a finite array of shape "
                             f"{self.action_space.shape}, got {u!r}")
        if np.any(np.abs(u) > self.action_space.high + 1e-9):
            raise ValueError(f"action {u} is outside the bounds +-{self.action_space.high[0]}")
        cost = float(self.x @ self.x + self.r * u @ u)
        w = self.np_random.normal(scale=self.noise, size=self.x.shape)
        self.x = self.a @ self.x + self.b @ u + w
        self.t += 1
        truncated = self.t >= self.steps
        if truncated:
            cost += float(self.x @ self.p @ self.x)
        return self.x.copy(), -cost, False, truncated, {"cost": cost}


class RiccatiPolicy:
    """u = -K x with K = (rI + B'PB)^-1 B'PA, clipped to the action bounds."""

    def __init__(self, gain: np.ndarray, u_max: float) -> None:
        self.gain, self.u_max = gain, u_max

    def act(self, obs):
        return np.clip(-self.gain @ obs, -self.u_max, self.u_max)


@task
class LQR(Task, Expert):
    """Discrete-time LQR on a random open-loop-unstable system; Riccati oracle."""

    name = "lqr"
    parameters = {
        "n": Param(4, "state dimension", low=1),
        "m": Param(2, "input dimension", low=1),
        "r": Param(0.1, "input cost weight", low=1e-9),
        "steps": Param(30, "episode length", low=1),
        "noise": Param(0.1, "std of the Gaussian process noise", low=0.0),
        "x0_scale": Param(1.0, "std of the initial state", low=0.0),
        "u_max": Param(50.0, "bound on every input", low=1e-9),
        "radius": Param(1.05, "spectral radius of A", low=1e-6),
        "system_seed": Param(0, "seed of the random system (A, B)", low=0),
    }
    test_params = {"n": 3, "m": 1, "steps": 8}
    metrics = {"reward": "higher", "regret": "lower", "final_state_norm": "lower"}

    def __init__(self, **params):
        super().__init__(**params)
        p = self.params
        self.a, self.b = random_system(p["n"], p["m"], p["system_seed"], p["radius"])
        rmat = p["r"] * np.eye(p["m"])
        self.p = solve_discrete_are(self.a, self.b, np.eye(p["n"]), rmat)
        self.gain = np.linalg.solve(rmat + self.b.T @ self.p @ self.b, self.b.T @ self.p @ self.a)

    def make_env(self, seed: int) -> LQREnv:
        p = self.params
        return LQREnv(self.a, self.b, self.p, p["r"], p["steps"], p["noise"], p["x0_scale"],
                      p["u_max"])

    def expert(self) -> RiccatiPolicy:
        return RiccatiPolicy(self.gain, self.params["u_max"])

    def episode_metrics(self, trajectory: Trajectory) -> dict[str, float]:
        """reward = -cost; regret = cost - the oracle's cost on the same seed (same noise)."""
        oracle = rollout(self.make_env(trajectory.seed), self.expert(), seed=trajectory.seed)
        return {
            "reward": trajectory.total_reward,
            "regret": oracle.total_reward - trajectory.total_reward,
            "final_state_norm": float(np.linalg.norm(trajectory.observations[-1])),
        }
