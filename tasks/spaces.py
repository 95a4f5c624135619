"""Action spaces whose membership test is the env's own feasibility check."""

from __future__ import annotations

import gymnasium as gym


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
