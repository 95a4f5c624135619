"""Soft actor-critic upper level (stable-baselines3) over a task's structured features.

The task supplies ``features(obs)`` (a flat vector); training episodes come from its
``training_env(seed)`` (``make_env`` unless the task says otherwise). The SAC action lives
in [-1, 1]^d and the
caller's ``decode(obs, action) -> u`` turns it into the env's action (through the FOP, or
directly). Hyperparameters follow the paper's appendix: replay buffer 1e6, batch 256,
Adam 3e-4, gamma 0.99, tau 0.005, automatic entropy with target -dim(A), learning starts
after 400 transitions.
"""

from __future__ import annotations

import io
import logging
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import StopTrainingOnMaxEpisodes


class UpperLevelEnv(gym.Env):
    """The task's env seen from the upper level: features in, a [-1, 1]^d action out."""

    def __init__(self, task: Any, decode: Callable[[Any, np.ndarray], np.ndarray], dim: int,
                 rng: np.random.Generator) -> None:
        self.task, self.decode, self.rng = task, decode, rng
        self.make = task.training_env
        self.env = self.make(int(rng.integers(2**31)))
        obs, _ = self.env.reset(seed=0)
        size = len(task.features(obs))
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (size,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (dim,), np.float32)
        self.obs = obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        episode_seed = int(self.rng.integers(2**31))
        self.env = self.make(episode_seed)
        self.obs, info = self.env.reset(seed=episode_seed)
        return self.task.features(self.obs), info

    def step(self, action):
        u = self.decode(self.obs, np.asarray(action, dtype=np.float64))
        self.obs, reward, terminated, truncated, info = self.env.step(u)
        return self.task.features(self.obs), reward, terminated, truncated, info


def train_sac(task: Any, decode: Callable[[Any, np.ndarray], np.ndarray], dim: int,
              episodes: int, lr: float, gamma: float, hidden: int, rng: np.random.Generator,
              log: logging.Logger, batch_size: int = 256, buffer_size: int = 1_000_000,
              learning_starts: int = 400, tau: float = 0.005,
              on_episode: Callable[..., None] | None = None) -> dict[str, Any]:
    """Train SAC for ``episodes`` episodes; returns the saved model (bytes) and the curve.
    ``on_episode(**scalars)`` (the harness's ``Context.log_episode``) receives each
    episode's reward, length, speed and SB3's latest losses and entropy coefficient."""
    env = UpperLevelEnv(task, decode, dim, rng)
    max_steps = int(getattr(env.env, "max_steps", 1000))
    model = SAC("MlpPolicy", env, learning_rate=lr, buffer_size=buffer_size,
                batch_size=batch_size, tau=tau, gamma=gamma, learning_starts=learning_starts,
                ent_coef="auto", target_entropy=-float(dim), seed=int(rng.integers(2**31)),
                device="cpu", verbose=0, policy_kwargs={"net_arch": [hidden, hidden]})
    curve: list[float] = []
    clock = [time.perf_counter()]

    class _Curve(StopTrainingOnMaxEpisodes):
        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    curve.append(float(info["episode"]["r"]))
                    if on_episode is not None:
                        now = time.perf_counter()
                        seen, length = self.model.logger.name_to_value, info["episode"]["l"]
                        on_episode(reward=curve[-1], steps=length,
                                   steps_per_s=length / max(now - clock[0], 1e-9),
                                   actor_loss=seen.get("train/actor_loss"),
                                   critic_loss=seen.get("train/critic_loss"),
                                   ent_coef=seen.get("train/ent_coef"))
                        clock[0] = now
            return super()._on_step()

    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.monitor import Monitor

    model.set_env(Monitor(env))
    model.set_logger(Logger(folder=None, output_formats=[]))  # SB3's default makes a tmp dir
    model.learn(total_timesteps=episodes * max_steps, callback=_Curve(max_episodes=episodes))
    buffer = io.BytesIO()
    model.save(buffer, exclude=["replay_buffer"])
    log.info("SAC: %d episodes, last rewards %s", len(curve), np.round(curve[-5:], 1))
    return {"model": buffer.getvalue(), "curve": curve, "dim": dim}


class SACPolicy:
    """Evaluation: the deterministic SAC action, decoded into the env's action."""

    def __init__(self, task: Any, trained: dict[str, Any],
                 decode: Callable[[Any, np.ndarray], np.ndarray], counters: Any = None) -> None:
        self.task, self.decode = task, decode
        self.model = SAC.load(io.BytesIO(trained["model"]), device="cpu")
        self._counters = counters

    @property
    def counters(self) -> dict[str, int]:
        return dict(self._counters()) if callable(self._counters) else {}

    def act(self, obs: Any) -> np.ndarray:
        action, _ = self.model.predict(self.task.features(obs), deterministic=True)
        return self.decode(obs, np.asarray(action, dtype=np.float64))
