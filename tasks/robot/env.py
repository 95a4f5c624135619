"""The mobile robot environment: a unicycle driving to a goal between circular obstacles."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from tasks.robot.layout import Layout
from tasks.spaces import EpisodeGuard, flat_action

TOL = 1e-6


def unicycle(state: np.ndarray, u: np.ndarray, ts: float) -> np.ndarray:
    """x+ = x + Ts [v cos th, v sin th, w] (heading wrapped to [-pi, pi))."""
    x, y, th = state
    v, w = u
    th_next = th + ts * w
    return np.array([x + ts * v * np.cos(th), y + ts * v * np.sin(th),
                     (th_next + np.pi) % (2 * np.pi) - np.pi])


def repulsive_field(p: np.ndarray, layout: Layout, amplitude: float, sigma: float) -> float:
    """sum_i A exp(-||p - o_i||^2 / (2 sigma^2)): the non-convex obstacle cost."""
    d2 = np.sum((layout.centres - np.asarray(p)[None, :2]) ** 2, axis=1)
    return float(np.sum(amplitude * np.exp(-d2 / (2 * sigma**2))))


class RobotEnv(EpisodeGuard, gym.Env):
    """Unicycle navigation.

    **Observation** (Box, 5 + 3 M): the pose (x, y, heading), the goal (x, y) and each
    obstacle's centre and radius (the layout is part of the state).
    **Action** (Box, 2): (v, w) within [0, v_max] x [-w_max, w_max]; anything else is
    refused with an error.
    **Reward**: 10 (d_t - d_{t+1}) - 0.1 - c_u (v^2 + w^2) [- the repulsive field at
    p_{t+1}, in the non-convex variant], with d the distance to the goal; +10 on reaching
    the goal, -10 on a collision.
    **Episode end**: terminated at the goal (within ``goal_radius``) or on touching an
    obstacle; truncated after ``max_steps`` steps. ``info`` has the clearance and flags.
    """

    metadata = {"render_modes": []}

    def __init__(self, layout: Layout, ts: float, v_max: float, w_max: float, c_u: float,
                 goal_radius: float, max_steps: int, field: tuple[float, float] | None) -> None:
        self.layout, self.ts, self.c_u = layout, ts, c_u
        self.goal_radius, self.max_steps, self.field = goal_radius, max_steps, field
        big = 100.0
        self.layout_part = np.concatenate([np.asarray(layout.goal, dtype=np.float64),
                                           np.column_stack([layout.centres,
                                                            layout.radii]).ravel()])
        size = 3 + self.layout_part.size
        low, high = np.full(size, -big), np.full(size, big)
        low[2], high[2] = -np.pi, np.pi
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float64)
        self.action_space = gym.spaces.Box(np.array([0.0, -w_max]), np.array([v_max, w_max]),
                                           dtype=np.float64)
        self.goal = np.asarray(layout.goal, dtype=np.float64)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = np.asarray(self.layout.start, dtype=np.float64)
        self.t = 0
        self._start()
        return self._obs(), {}

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.state, self.layout_part])

    def step(self, action):
        self._check_running()
        u = flat_action(action, 2, "controls (v, w)")
        low, high = self.action_space.low, self.action_space.high
        if np.any(u < low - TOL) or np.any(u > high + TOL):
            raise ValueError(f"action: (v, w) = {u} is outside [{low}, {high}]")
        u = np.clip(u, low, high)
        d_before = np.linalg.norm(self.state[:2] - self.goal)
        self.state = unicycle(self.state, u, self.ts)
        self.t += 1
        d_after = np.linalg.norm(self.state[:2] - self.goal)
        clearance = float(self.layout.clearance(self.state[:2]).min())
        collided = clearance < 0
        reached = d_after <= self.goal_radius
        reward = 10.0 * (d_before - d_after) - 0.1 - self.c_u * float(u @ u)
        if self.field is not None:
            reward -= repulsive_field(self.state, self.layout, *self.field)
        reward += 10.0 * reached - 10.0 * collided
        info = {"clearance": clearance, "collision": bool(collided), "success": bool(reached),
                "v": float(u[0]), "w": float(u[1])}
        self._finish(bool(reached or collided) or self.t >= self.max_steps)
        return (self._obs(), float(reward), bool(reached or collided),
                self.t >= self.max_steps, info)


def split(obs: np.ndarray) -> tuple[np.ndarray, Layout]:
    """(pose, layout) of an observation."""
    obs = np.asarray(obs, dtype=np.float64)
    obstacles = obs[5:].reshape(-1, 3)
    return obs[:3], Layout(start=tuple(obs[:3]), goal=(float(obs[3]), float(obs[4])),
                           centres=obstacles[:, :2], radii=obstacles[:, 2])
