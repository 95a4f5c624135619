"""The task's expert as a method: long-horizon MPC with a perfect forecast (the oracle)."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from bench import Method, method
from bench.api import Expert


@runtime_checkable
class Oracle(Protocol):
    """Optional: a task whose demos' expert may know less than the oracle (AV's
    ``demo_expert``) names the oracle apart."""

    def oracle(self) -> Any:
        """The expert with everything it may know (a policy: ``act``, ``reset``)."""


@method
class MPCOracle(Method):
    """The task's expert (MPC with the true future): the upper bound of every table."""

    name = "mpc-oracle"
    requires = (Expert,)

    def policy(self, task, ctx):
        return task.oracle() if isinstance(task, Oracle) else task.expert()
