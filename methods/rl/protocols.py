"""What the upper-level learners need of a task, as protocols (no torch here: declaring or
checking a task's capabilities imports no learner).

- :class:`GraphTask`: the state as a graph (the A2C-GNN, :mod:`methods.rl.a2c_gnn`);
- :class:`FeatureTask`: the state as a flat vector (SAC, :mod:`methods.rl.sac`).
"""

from __future__ import annotations

from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np


class GraphTask(Protocol):
    """What the A2C-GNN upper level needs of a task: the state as a graph."""

    subgoal_head: ClassVar[str] = "node"
    """The head a bi-level method samples its subgoal from (one of ``HEADS``)."""
    a2c_episodes: ClassVar[dict[str, int]] = {}
    """Per profile, the task's own A2C budget where the paper trains it longer."""

    def graph(self, obs: Any) -> dict[str, np.ndarray]:
        """x (n, d) node features, edge_index (2, m) message-passing edges, pair (n, n, k)
        pair features; optional gaussian (n,) bools: the nodes of the mixed head's
        Gaussian part."""


@runtime_checkable
class FeatureTask(Protocol):
    """What the SAC upper level needs of a task: the state as a flat vector."""

    def features(self, obs: Any) -> np.ndarray:
        """The upper level's input at this state: a flat float vector of fixed length."""
