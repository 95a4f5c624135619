"""Inverse MPC: the one-step FOP plus a quadratic terminal cost identified from the expert's
decisions by an inverse-KKT fit (after Zhang et al., IEEE TII 2024), acting alone."""

from __future__ import annotations

from bench import method
from bench.core.api import Method
from methods.bilevel import DEMO_PARAMS
from methods.terminal import (
    ACTING_PARAMS,
    KKT_PARAMS,
    TERMINAL_PARAMS,
    TerminalCost,
    TerminalCostFit,
    terminal_policy,
)
from tasks.protocols import FOPTask


@method
class InverseMPC(TerminalCostFit, Method):
    """Fit: Q (PSD), q so that the expert's decisions are stationary for min one-step cost +
    V(next state) (:mod:`methods.terminal.inverse_kkt`); act: that controller."""

    name = "inverse-mpc"
    needs_demos = True
    requires = (FOPTask,)
    parameters = {**DEMO_PARAMS, **TERMINAL_PARAMS, **KKT_PARAMS, **ACTING_PARAMS}
    test_params = {"n_demos": 4}

    def policy(self, task, ctx):
        return terminal_policy(task, TerminalCost.from_dict(ctx.fitted), ctx)
