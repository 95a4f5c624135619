"""No rebalancing: serve the trip requests the idle vehicles can (the matching LP) and never
move an empty vehicle; the floor every rebalancing method must clear."""

from __future__ import annotations

from typing import Any

import numpy as np

from bench import Method, method
from tasks.protocols import ServeOnlyTask


class ServeOnlyPolicy:
    """The task's serve-only action at each step."""

    def __init__(self, task: Any) -> None:
        self.task = task

    def act(self, obs: Any) -> np.ndarray:
        return self.task.serve_only(obs)


@method
class NoRebalancing(Method):
    """The task's serve-only action at every step (no learning, no forecast)."""

    name = "no-rebalancing"
    requires = (ServeOnlyTask,)

    def policy(self, task, ctx):
        return ServeOnlyPolicy(task)
