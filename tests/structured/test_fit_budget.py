"""bilevel-learned's branch-and-bound budget: the ``fit_nodes`` parameter, else the profile's."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from bench import Context, rollout
from methods import bilevel_learned
from methods.bilevel import RL_BUDGETS
from methods.bilevel_learned import BilevelLearned
from tasks.planted import Planted


def _fit(monkeypatch, **params):
    """Run the fit stage on the planted task and return the node limit the solver got and
    the fitted result."""
    seen = {}
    real = bilevel_learned.fit_relu_cost

    def spy(*args, **kwargs):
        seen["node_limit"] = kwargs["node_limit"]
        return real(*args, **kwargs)

    monkeypatch.setattr(bilevel_learned, "fit_relu_cost", spy)
    task = Planted()
    demos = [rollout(task.make_env(0), task.expert(), seed=0)]
    method = BilevelLearned(solver="bigm", K=1, n_demos=4, restarts=0, **params)
    ctx = Context(params=method.params, seed=0, profile="smoke", budget=RL_BUDGETS["smoke"],
                  rng=np.random.default_rng(0), log=logging.getLogger("test"), demos=demos)
    fitted = method.fit(task, ctx)
    return seen["node_limit"], fitted


def test_the_profiles_node_budget_applies_when_fit_nodes_is_unset(monkeypatch):
    nodes, fitted = _fit(monkeypatch)
    assert nodes == RL_BUDGETS["smoke"]["fit_nodes"]
    assert np.isfinite(fitted["loss"])


def test_fit_nodes_overrides_the_profiles_budget(monkeypatch):
    nodes, fitted = _fit(monkeypatch, fit_nodes=1)
    assert nodes == 1
    assert fitted["status"] in ("optimal", "node_limit")


def test_fit_nodes_refuses_a_budget_below_one_node():
    with pytest.raises(ValueError, match="fit_nodes"):
        BilevelLearned(fit_nodes=0)
