"""Action spaces whose membership test is the env's own feasibility check."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class CheckedBox(gym.spaces.Box):
    """A Box whose ``contains`` is ``env.check_action`` (which raises ValueError on an
    infeasible action); subclasses give ``sample`` a feasible draw."""

    def __init__(self, env, low, high, shape, dtype) -> None:
        super().__init__(low, high, shape, dtype)
        self.env = env

    def contains(self, x) -> bool:
        try:
            self.env.check_action(x)
        except ValueError:
            return False
        return True


def flat_action(action, size: int, names: str) -> np.ndarray:
    """``action`` as a finite float vector of ``size`` entries (``names`` says what they are,
    e.g. "flows [f, g]"); ValueError naming the shape or the first bad value otherwise. A
    (2, E)-shaped array is refused, not silently flattened."""
    u = np.asarray(action, dtype=np.float64)
    if u.shape != (size,):
        raise ValueError(f"action: expected a vector of {size} {names}, got shape {u.shape}")
    bad = np.flatnonzero(~np.isfinite(u))
    if bad.size:
        raise ValueError(f"action: expected {size} finite {names}, got {u[bad[0]]} at index "
                         f"{int(bad[0])}")
    return u


class EpisodeGuard:
    """Refuses ``step()`` before ``reset()`` and after the episode ended: call ``_start()`` in
    reset, ``_check_running()`` first in step and ``_finish(ended)`` before returning."""

    _running: bool | None = None

    def _start(self) -> None:
        self._running = True

    def _check_running(self) -> None:
        if self._running is None:
            raise RuntimeError("step() before reset(): call env.reset(seed=...) first")
        if not self._running:
            raise RuntimeError("step() after the episode ended (terminated or truncated): "
                               "call env.reset() to start a new one")

    def _finish(self, ended: bool) -> None:
        if ended:
            self._running = False
