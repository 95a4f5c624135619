"""bilevel-learned's branch-and-bound budget: the ``fit_nodes`` parameter, else the profile's,
SCIP's simplex iteration budget ``scip_lp_iterations``, and the alternating descents'
stopping tolerance: the ``fit_tol`` parameter, else the profile's."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from bench import Context, rollout
from methods import bilevel_learned
from methods.bilevel import RL_BUDGETS
from methods.bilevel_learned import BilevelLearned
from tasks.planted import Planted


def _fit(monkeypatch, solver="bigm", key="node_limit", **params):
    """Run the fit stage on the planted task and return the budget ``key`` the solver got,
    the fitted result and the solver's InverseResult."""
    seen = {}
    real = bilevel_learned.fit_relu_cost

    def spy(*args, **kwargs):
        seen[key] = kwargs[key]
        seen["result"] = real(*args, **kwargs)
        return seen["result"]

    monkeypatch.setattr(bilevel_learned, "fit_relu_cost", spy)
    task = Planted()
    demos = [rollout(task.make_env(0), task.expert(), seed=0)]
    method = BilevelLearned(solver=solver, K=1, n_demos=4, restarts=0, **params)
    ctx = Context(params=method.params, seed=0, profile="smoke", budget=RL_BUDGETS["smoke"],
                  rng=np.random.default_rng(0), log=logging.getLogger("test"), demos=demos)
    fitted = method.fit(task, ctx)
    return seen[key], fitted, seen["result"]


def test_the_profiles_node_budget_applies_when_fit_nodes_is_unset(monkeypatch):
    nodes, fitted, _ = _fit(monkeypatch)
    assert nodes == RL_BUDGETS["smoke"]["fit_nodes"]
    assert np.isfinite(fitted["loss"])


def test_fit_nodes_overrides_the_profiles_budget(monkeypatch):
    nodes, fitted, _ = _fit(monkeypatch, fit_nodes=1)
    assert nodes == 1
    assert fitted["status"] in ("optimal", "node_limit")


def test_fit_nodes_refuses_a_budget_below_one_node():
    with pytest.raises(ValueError, match="fit_nodes"):
        BilevelLearned(fit_nodes=0)


def test_fit_tol_is_the_profiles_budget_unless_the_parameter_sets_it(monkeypatch):
    unset, _, _ = _fit(monkeypatch, solver="alternating", key="tol")
    assert unset == RL_BUDGETS["smoke"]["fit_tol"]
    given, fitted, result = _fit(monkeypatch, solver="alternating", key="tol", fit_tol=0.5)
    assert given == 0.5
    assert np.isfinite(fitted["loss"]) and result.ok


def test_fit_tol_refuses_a_negative_tolerance():
    with pytest.raises(ValueError, match="fit_tol"):
        BilevelLearned(fit_tol=-1e-3)


def test_scip_lp_iterations_reaches_the_solver_and_stops_it_on_that_budget(monkeypatch):
    unset, _, _ = _fit(monkeypatch, solver="scip", key="lp_iterations")
    assert unset is None
    budget, fitted, result = _fit(monkeypatch, solver="scip", key="lp_iterations",
                                  scip_lp_iterations=1)
    assert budget == 1
    assert fitted["status"] == result.status
    assert result.status == "optimal" or "lpiterlimit" in result.message, result.message
    assert not result.time_capped


def test_scip_lp_iterations_refuses_a_budget_below_one():
    with pytest.raises(ValueError, match="scip_lp_iterations"):
        BilevelLearned(scip_lp_iterations=0)
