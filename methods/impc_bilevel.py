"""IMPC-bi-level: the bi-level framework with the quadratic terminal cost that inverse MPC
identifies in place of the ReLU terms (the paper's appendix C.3.1).

The terminal cost V sees the state after the decision, the FOP's subgoal rows a + B u, and
the subgoal is kept. Where the subgoal fixes those rows on the whole feasible set, V is a
constant there and changes no decision: on AV at subgoal share 1 (the rows sum to the idle
fleet on both sides, so every one is tight) this method is bilevel-original with the
stability weight l; on AV it acts only below share 1 (``tests/tasks/test_av_subgoal.py``)."""

from __future__ import annotations

from bench import method
from methods.bilevel import (
    DEMO_PARAMS,
    RL_BUDGET_STAGES,
    RL_BUDGETS,
    RL_PARAMS,
    SLACK_PARAM,
    BilevelMethod,
    bilevel_policy,
    make_fop,
    train_upper_level,
)
from methods.terminal import (
    KKT_PARAMS,
    TERMINAL_PARAMS,
    TerminalCost,
    TerminalCostFit,
    terminal_view,
)


@method
class IMPCBilevel(TerminalCostFit, BilevelMethod):
    """Fit: inverse MPC's terminal cost V on the demos; then RL over FOP + V (the subgoal
    kept), the same upper level and budget as bilevel-learned."""

    name = "impc-bilevel"
    needs_demos = True
    parameters = {
        **DEMO_PARAMS,
        **TERMINAL_PARAMS,
        **KKT_PARAMS,
        "slack_penalty": SLACK_PARAM,
        **RL_PARAMS,
    }
    budgets = RL_BUDGETS
    budget_stages = RL_BUDGET_STAGES
    test_params = {"hidden": 16, "n_demos": 4}

    def _view(self, task, ctx):
        return terminal_view(task, TerminalCost.from_dict(ctx.fitted), ctx["horizon"],
                             ctx["state_map"], ctx.fitted.get("stage_R"))

    def train(self, task, ctx):
        return train_upper_level(self._view(task, ctx), ctx,
                                 make_fop(None, ctx["l"], ctx["slack_penalty"]))

    def policy(self, task, ctx):
        return bilevel_policy(self._view(task, ctx), ctx,
                              make_fop(None, ctx["l"], ctx["slack_penalty"]))
