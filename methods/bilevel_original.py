"""Bi-level-original: the A2C-GNN upper level over the FOP with its single-step cost only."""

from __future__ import annotations

from bench import Param, method
from methods.bilevel import (
    EVALUATION_PARAM,
    RL_BUDGETS,
    RL_PARAMS,
    BilevelMethod,
    HeldOutProbe,
    bilevel_policy,
    make_fop,
    train_upper_level,
)


@method
class BilevelOriginal(BilevelMethod):
    """RL proposes the subgoal; the unchanged one-step FOP (no learned terms) acts."""

    name = "bilevel-original"
    parameters = {
        "l": Param(0.0, "stability weight l ||u||^2 of the FOP", low=0.0),
        "slack_penalty": Param(1e4, "cost of a unit of subgoal slack", low=0.0),
        **RL_PARAMS,
        "evaluation": EVALUATION_PARAM,
    }
    budgets = RL_BUDGETS
    test_params = {"hidden": 16}

    def train(self, task, ctx):
        return train_upper_level(task, ctx, make_fop(None, ctx["l"], ctx["slack_penalty"]))

    @classmethod
    def requirements(cls, task):  # held out, the expert drives
        from bench.core.api import Expert

        return (*super().requirements(task), Expert)

    def policy(self, task, ctx):
        fop = make_fop(None, ctx["l"], ctx["slack_penalty"])
        if self.held_out(ctx):
            return HeldOutProbe(task, fop)
        return bilevel_policy(task, ctx, fop)
