"""End-to-end RL: the A2C-GNN outputs the low-level action directly (no FOP)."""

from __future__ import annotations

from bench import Method, method
from methods.bilevel import RL_BUDGETS, RL_PARAMS
from methods.rl.a2c_gnn import GraphPolicy, load_model, train_a2c


@method
class E2ERL(Method):
    """Per node, a Dirichlet over the task's direct options (for AV: trips and moves to every
    region, or stay); the task turns the shares into a feasible action."""

    name = "e2e-rl"
    requires = ("graph", "direct_action")
    code_modules = ("methods.rl",)
    parameters = dict(RL_PARAMS)
    budgets = RL_BUDGETS
    test_params = {"hidden": 16}

    def train(self, task, ctx):
        return train_a2c(task, task.direct_action, "options", ctx.budget["episodes"],
                         ctx.budget["lr"], ctx["gamma"], ctx["hidden"], ctx["grad_clip"],
                         ctx.rng, ctx.log)

    def policy(self, task, ctx):
        return GraphPolicy(task, load_model(task, ctx.trained), task.direct_action)
