"""Value approximation: the one-step FOP plus a quadratic terminal cost fitted to the
expert's cost-to-go (after Abdufattokhov, Zanon and Bemporad, CDC 2021), acting alone."""

from __future__ import annotations

import numpy as np

from bench import Param, method
from bench.api import Method
from methods.structured import FOPData
from methods.terminal import (
    TERMINAL_PARAMS,
    ShortHorizonTask,
    TerminalCost,
    TerminalCostPolicy,
    terminal_outputs,
    terminal_state_of,
)
from methods.terminal.value import fit_quadratic_value, value_samples


@method
class ValueApprox(Method):
    """Fit: V(x) = x'Qx + q'x + c0 (Q PSD) by least squares on the expert's cost-to-go at
    the states its first ``n_demos`` decisions lead to; act: min one-step cost + V."""

    name = "value-approx"
    needs_demos = True
    requires = (ShortHorizonTask,)
    code_modules = ("methods.terminal", "methods.structured")
    parameters = {
        "n_demos": Param(100, "expert decisions whose next states are sampled", low=2),
        "value_horizon": Param(10, "steps of the expert's reward summed as the cost-to-go "
                                   "(fewer at the end of an episode)", low=1),
        **TERMINAL_PARAMS,
    }
    test_params = {"n_demos": 6, "value_horizon": 2}

    @classmethod
    def demo_steps(cls, params):
        return int(params.get("n_demos", cls.parameters["n_demos"].default))

    def fit(self, task, ctx):
        def state_of(obs, u):
            return terminal_state_of(task, obs, FOPData(**task.fop(obs)), u)

        x, y = value_samples(ctx.demos, ctx["n_demos"], ctx["value_horizon"], state_of)
        V = fit_quadratic_value(x, y, ridge=ctx["ridge"], form=ctx["terminal_form"])
        pred = V(x)
        r2 = 1.0 - float(np.sum((pred - y) ** 2)) / max(float(np.sum((y - y.mean()) ** 2)),
                                                        1e-12)
        ctx.record("train_r2", r2)
        ctx.record("demos", len(y))
        ctx.log.info("value fit on %d states (dimension %d): R^2 %.3f", len(y), x.shape[1], r2)
        return {**V.to_dict(), "train_r2": r2}

    @classmethod
    def outputs(cls, fitted, trained):
        return terminal_outputs(fitted)

    def policy(self, task, ctx):
        return TerminalCostPolicy(task, TerminalCost.from_dict(ctx.fitted), ctx["l"])
