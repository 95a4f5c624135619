"""Bi-level-learned: the FOP with ReLU terms learned by inverse optimization from demos."""

from __future__ import annotations

import numpy as np

from bench import Param, method
from methods.bilevel import (
    DEMO_PARAMS,
    EVALUATION_PARAM,
    RL_BUDGET_STAGES,
    RL_BUDGETS,
    RL_PARAMS,
    SLACK_PARAM,
    LearnedLowerLevel,
)
from methods.bilevel.fit_record import record_fit
from methods.structured.inverse import SOLVERS, fit_relu_cost


def fit_budget(ctx, name: str):
    """A fit budget (``fit_nodes``, ``fit_tol``): the method's parameter of that name where
    set, else the profile's budget."""
    given = ctx[name]
    return ctx.budget[name] if given is None else given


@method
class BilevelLearned(LearnedLowerLevel):
    """Fit: theta, nu = argmin sum eps_t^2 + rho ||theta||^2 on the demos; then RL over
    FOP_theta."""

    name = "bilevel-learned"
    needs_demos = True
    parameters = {
        "K": Param(2, "number of ReLU terms", low=1),
        "rho": Param(1e-3, "ridge weight on theta", low=0.0),
        "l": Param(0.01, "stability weight l ||u||^2 of the FOP", low=0.0),
        "solver": Param("alternating", "inverse solver", choices=tuple(SOLVERS)),
        **DEMO_PARAMS,
        "restarts": Param(2, "basin-hopping restarts of the alternating solver", low=0),
        "screen": Param(0, "the alternating solver's starts descend this many steps and only "
                           "the lowest continues (0: every start to its end)", low=0),
        "fit_nodes": Param(None, "branch-and-bound nodes of scip and bigm (None: the "
                                 "profile's budget fit_nodes); an experiment sets it where the "
                                 "profile's budget would run into the wall-clock safety cap",
                           type=int, low=1),
        "fit_tol": Param(None, "an alternating descent stops once a step lowers the loss by "
                               "at most this share of it (None: the profile's budget "
                               "fit_tol); a looser one ends the slow tails of the descents",
                         type=float, low=0.0),
        "scip_obbt": Param(True, "SCIP's optimization-based bound tightening (two LPs a "
                                 "bilinear variable at the root; off: looser bounds, the same "
                                 "exact search)"),
        "scip_lp_iterations": Param(None, "SCIP's simplex iterations in all (None: no "
                                          "limit), a deterministic work budget beside "
                                          "fit_nodes for fits whose node LPs stall",
                                    type=int, low=1),
        "slack_penalty": SLACK_PARAM,
        **RL_PARAMS,
        "evaluation": EVALUATION_PARAM,
    }
    budgets = RL_BUDGETS
    budget_stages = RL_BUDGET_STAGES
    test_params = {"hidden": 16, "n_demos": 4, "K": 1, "restarts": 0}

    def fit(self, task, ctx):
        demos = self.demos(task, ctx)
        budget = ctx.budget
        result = fit_relu_cost(demos, ctx["K"], rho=ctx["rho"], l=ctx["l"],
                               solver=ctx["solver"], time_limit=budget["fit_time_limit"],
                               seed=int(ctx.rng.integers(2**31)), restarts=ctx["restarts"],
                               max_iter=budget["fit_max_iter"],
                               max_descents=budget["fit_descents"],
                               node_limit=int(fit_budget(ctx, "fit_nodes")),
                               scip_obbt=ctx["scip_obbt"],
                               lp_iterations=ctx["scip_lp_iterations"],
                               tol=float(fit_budget(ctx, "fit_tol")), screen=ctx["screen"])
        record_fit(ctx, result, demos)
        ctx.log.info("inverse problem: %s, loss %.4g, max gap %.4g, %.1f s (%s)",
                     result.status, result.loss, result.eps0, result.solve_time_s,
                     result.message)
        if not result.ok:
            raise RuntimeError(f"the inverse problem gave no terms: {result.status}: "
                               f"{result.message}")
        if result.weight is not None:
            ctx.log.info("learned tracking weights: %s", np.round(result.weight, 4).tolist())
        return {"theta": result.theta, "nu": result.nu, "weight": result.weight,
                "gaps": result.gaps,
                "loss": result.loss, "status": result.status,
                "optimality_gap": result.optimality_gap, "solve_time_s": result.solve_time_s}
