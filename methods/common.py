"""Small pieces shared by simple methods: an affine policy on flattened observations."""

from __future__ import annotations

from typing import Any

import numpy as np


def needs_box_observation(method: Any, task: Any) -> tuple[bool, str]:
    """``Method.skip`` of a method that reads the observation as a flat array."""
    if task.observation == "box":
        return False, ""
    return True, (f"method {method.name!r} reads a flat box observation; task {task.name!r} "
                  f"observes a {task.observation}")


def features(obs) -> np.ndarray:
    """[obs, 1]: the flattened observation with a constant for the offset."""
    return np.append(np.asarray(obs, dtype=np.float64).ravel(), 1.0)


class LinearPolicy:
    """u = clip(W' [obs, 1], low, high)."""

    def __init__(self, weights: np.ndarray, low: np.ndarray, high: np.ndarray) -> None:
        self.weights, self.low, self.high = np.asarray(weights), low, high

    def act(self, obs):
        u = features(obs) @ self.weights
        return np.clip(u.reshape(self.low.shape), self.low, self.high)
