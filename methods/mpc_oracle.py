"""The task's expert as a method: long-horizon MPC with a perfect forecast (the oracle)."""

from __future__ import annotations

from bench import Method, method
from bench.core import contracts
from bench.core.api import Expert
from tasks.protocols import Oracle


@method
class MPCOracle(Method):
    """The task's expert (MPC with the true future): the upper bound of every table."""

    name = "mpc-oracle"
    requires = (Expert,)

    def policy(self, task, ctx):
        return task.oracle() if contracts.declares(task, Oracle) else task.expert()
