"""Bi-level-cvxpy: the same ReLU terms learned by gradient through a cvxpylayers layer."""

from __future__ import annotations

from bench import Param, method
from methods.bilevel import (
    DEMO_PARAMS,
    EVALUATION_PARAM,
    RL_BUDGETS,
    RL_PARAMS,
    SLACK_PARAM,
    LearnedLowerLevel,
)
from methods.bilevel.fit_record import record_fit


@method
class BilevelCvxpy(LearnedLowerLevel):
    """Fit: Adam on mean_t ||u*_t(theta) - u_t||^2 through the FOP; then RL over FOP_theta."""

    name = "bilevel-cvxpy"
    needs_demos = True
    parameters = {
        "K": Param(2, "number of ReLU terms", low=1),
        "l": Param(0.01, "stability weight l ||u||^2 of the FOP (> 0: differentiable)",
                   low=1e-6),
        **DEMO_PARAMS,
        "fit_epochs": Param(100, "Adam steps through the layer", low=1),
        "fit_lr": Param(0.05, "Adam learning rate of the layer fit", low=0.0),
        "slack_penalty": SLACK_PARAM,
        **RL_PARAMS,
        "evaluation": EVALUATION_PARAM,
    }
    budgets = RL_BUDGETS
    budget_stages = {"fit_time_limit": "fit"}
    """The layer fit reads the time cap alone: the solver budgets (fit_nodes, fit_descents)
    are bilevel-learned's, and never reach this fit or its key."""
    test_params = {"hidden": 16, "n_demos": 4, "K": 1, "fit_epochs": 2}

    def fit(self, task, ctx):
        from methods.structured.gradient import fit_relu_cost_gradient

        demos = self.demos(task, ctx)
        result = fit_relu_cost_gradient(demos, ctx["K"], l=ctx["l"], epochs=ctx["fit_epochs"],
                                        lr=ctx["fit_lr"], seed=int(ctx.rng.integers(2**31)),
                                        time_limit=ctx.budget["fit_time_limit"])
        ctx.log.info("layer fit: %s", result.message)
        record_fit(ctx, result, demos)
        return {"theta": result.theta, "nu": result.nu, "weight": result.weight,
                "gaps": result.gaps, "loss": result.loss, "history": result.history}
