"""End-to-end RL: the task's upper-level learner outputs the low-level action directly."""

from __future__ import annotations

from bench import Method, method
from bench.core import contracts
from methods.bilevel import RL_BUDGETS, RL_PARAMS, a2c_episodes, upper_level
from tasks.protocols import DirectActionTask, DirectVector, FeatureTask, GraphTask

UPPER_LEVELS: dict[str, tuple[type, ...]] = {"a2c-gnn": (GraphTask,),
                                             "sac": (FeatureTask, DirectVector)}
"""The protocols each upper level needs of the task for end-to-end RL."""


@method
class E2ERL(Method):
    """No FOP: with the A2C-GNN, the head the task names in ``direct_head`` (default
    ``options``: per node a Dirichlet over the task's direct options, for AV trips and moves
    to every region, or stay; for SCIM ``mixed``: shipment shares and orders); with SAC, a
    vector in [-1, 1]^d (for the robot: (v, w)). The task turns it into a feasible action."""

    name = "e2e-rl"
    requires = (DirectActionTask,)
    parameters = dict(RL_PARAMS)
    budgets = RL_BUDGETS
    test_params = {"hidden": 16}

    @classmethod
    def requirements(cls, task: type) -> tuple[type, ...]:
        return (*super().requirements(task), *UPPER_LEVELS[upper_level(task)])

    def train(self, task, ctx):
        if upper_level(task) == "sac":
            from methods.rl.sac import train_sac

            return train_sac(task, task.direct_action, task.direct_dim(),
                             ctx.budget["sac_episodes"], ctx.budget["sac_lr"], ctx["gamma"],
                             ctx["hidden"], ctx.rng, ctx.log,
                             batch_size=ctx.budget["sac_batch"], on_episode=ctx.log_episode)
        from methods.rl.a2c_gnn import train_a2c

        return train_a2c(task, task.direct_action,
                         contracts.value(task, DirectActionTask, "direct_head"),
                         a2c_episodes(task, ctx), ctx.budget["lr"], ctx["gamma"],
                         ctx["hidden"], ctx["grad_clip"], ctx.rng, ctx.log,
                         checkpoint_window=ctx["checkpoint_window"],
                         on_episode=ctx.log_episode)

    def policy(self, task, ctx):
        if upper_level(task) == "sac":
            from methods.rl.sac import SACPolicy

            return SACPolicy(task, ctx.trained, task.direct_action)
        from methods.rl.a2c_gnn import GraphPolicy, load_model

        return GraphPolicy(task, load_model(task, ctx.trained), task.direct_action)
