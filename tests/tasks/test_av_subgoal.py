"""What the AV subgoal leaves the FOP: at subgoal share 1 every subgoal row is tight on the
whole feasible set, so a cost of the post-dispatch distribution alone (a terminal cost) is
constant there and cannot move the decision; at share 0.5 it can."""

import dataclasses

import numpy as np
import pytest

from bench.registry import get_task
from methods.structured import FOP, FOPData
from methods.structured.geometry import feasible_dimension
from methods.terminal import TerminalCost, state_map, with_terminal_cost


def _states(share: float, steps: int = 4):
    """(task, [(obs, FOPData, subgoal)]) along an expert episode of the synthetic city, at
    subgoals drawn from a Dirichlet."""
    task = get_task("av")(subgoal_share=share)
    env, expert = task.training_env(3), task.expert()
    obs, _ = env.reset(seed=3)
    expert.reset(3)
    rng = np.random.default_rng(0)
    out = []
    for _ in range(steps):
        data = FOPData(**task.fop(obs))
        out.append((obs, data, task.subgoal_from_action(obs, rng.dirichlet(np.ones(task.n)))))
        obs, *_ = env.step(expert.act(obs))
    return task, out


def _random_V(n: int, rng: np.random.Generator) -> TerminalCost:
    L = rng.normal(size=(n, n))
    return TerminalCost(L @ L.T, 10.0 * rng.normal(size=n))


@pytest.mark.parametrize("share", [1.0, 0.5])
def test_a_terminal_cost_moves_the_decision_only_below_share_one(share):
    task, states = _states(share)
    rng = np.random.default_rng(1)
    fop = FOP(l=0.01)  # strictly convex: one decision per program
    moved = []
    for obs, data, xhat in states:
        V = _random_V(task.n, rng)
        T, t0 = state_map(task, obs, data.r)
        u0 = fop.solve(data, xhat).u
        u1 = fop.solve(with_terminal_cost(data, V, T, t0, keep_subgoal=True), xhat).u
        moved.append(np.abs(u1 - u0).max() / max(1.0, np.abs(u0).max()))
        if share == 1.0:  # the post-dispatch distribution is the subgoal, with or without V
            np.testing.assert_allclose(data.subgoal_of(u1), xhat, atol=1e-6)
            np.testing.assert_allclose(V(data.subgoal_of(u1)), V(xhat), rtol=1e-7)
    if share == 1.0:
        assert max(moved) < 1e-2  # equal to solver tolerance
    else:
        assert min(moved) > 0.1  # V places the rest of the fleet


def test_at_share_one_the_subgoal_rows_are_equalities_of_the_feasible_set():
    """Every cost finds a + Bu = q_hat, and the set {a + Bu >= q_hat} is {a + Bu = q_hat}:
    same dimension; at share 0.5 the set is larger by the rank the rows took."""
    task, states = _states(1.0, steps=2)
    rng = np.random.default_rng(2)
    for _obs, data, xhat in states:
        for _ in range(5):
            cost = dataclasses.replace(data, c=rng.normal(size=data.m))
            u = FOP().solve(cost, xhat).u
            np.testing.assert_allclose(data.subgoal_of(u), xhat, atol=1e-6)
        ge = feasible_dimension(data, xhat)
        eq = feasible_dimension(dataclasses.replace(data, relation="eq"), xhat)
        assert ge.dimension == eq.dimension < data.m - ge.fixed
    _, half = _states(0.5, steps=2)
    for (_, data1, x1), (_, data5, x5) in zip(states, half, strict=True):
        assert feasible_dimension(data5, x5).dimension > feasible_dimension(data1, x1).dimension
