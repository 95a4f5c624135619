"""Every task's environment under a gymnasium id: ``gymnasium.make("hierbench/AV-v0",
scenario="porto", seed=3)`` builds the task with those parameters and returns its env.

Registered when the ``tasks`` package is imported (``import tasks``, or any task); the
keywords are the task's parameters (validated by the task, so a wrong one names itself)
and ``seed`` (the env's instance seed, as ``Task.make_env(seed)`` takes it).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

NAMESPACE = "hierbench"
ENVS = {"AV-v0": "av", "SCIM-v0": "scim", "Robot-v0": "robot", "LQR-v0": "lqr",
        "Shelf-v0": "shelf", "Planted-v0": "planted"}
"""gymnasium id (in the namespace) -> the registered task's name."""


def make_env(task: str, seed: int = 0, **params: Any) -> gym.Env:
    """The env of task ``task`` built with ``params`` (its defaults for the rest)."""
    from bench.core import registry

    return registry.get_task(task)(**params).make_env(seed)


def register_envs() -> None:
    """Register every id of :data:`ENVS` once (idempotent)."""
    for name, task in ENVS.items():
        env_id = f"{NAMESPACE}/{name}"
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=make_env, kwargs={"task": task},
                         disable_env_checker=False)
