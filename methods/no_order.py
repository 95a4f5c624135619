"""No order: a supply chain that never produces and never ships, u_t = 0 at every step.

On an instance with backlog (the public one-factory presets) every unit of demand then goes
unserved and is penalized as it accumulates: the floor every ordering policy must clear,
as no-rebalancing is on AV. On an instance without backlog it earns 0 less the stock's
storage cost."""

from __future__ import annotations

from typing import Any

import numpy as np

from bench import Method, method
from tasks.scim import SCIM


class NoOrderPolicy:
    """The zero action of a SCIM instance: no shipment f, no production order w."""

    def __init__(self, task: SCIM) -> None:
        self.zero = np.zeros(task.E + task.W)

    def act(self, obs: Any) -> np.ndarray:
        return self.zero.copy()


@method
class NoOrder(Method):
    """u_t = [f_t, w_t] = 0 at every step (no learning, no forecast)."""

    name = "no-order"

    @classmethod
    def skip(cls, task) -> tuple[bool, str]:
        if not issubclass(task, SCIM):
            return True, "no-order is the zero action of the supply chain task"
        return False, ""

    def policy(self, task, ctx):
        return NoOrderPolicy(task)
