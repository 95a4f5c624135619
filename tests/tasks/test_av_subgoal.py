"""What the AV subgoal leaves the FOP: at subgoal share 1 every subgoal row is tight on the
whole feasible set, so a cost of the post-dispatch distribution alone (a terminal cost) is
constant there and cannot move the decision; at share 0.5 it can."""

import dataclasses

import numpy as np
import pytest

from bench.core.registry import get_task
from methods.structured import FOP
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
        data = task.fop(obs)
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


def _state_with_arrivals(form: str, share: float = 1.0):
    """A state of the small city with vehicles becoming idle at the next step."""
    task = get_task("av")(**{**SMALL, "subgoal_form": form, "subgoal_share": share})
    env, expert = task.training_env(5), task.expert()
    obs, _ = env.reset(seed=5)
    expert.reset(5)
    for _ in range(8):
        if np.asarray(obs["arrivals"])[0].sum() > 0:
            return task, env, obs
        obs, *_ = env.step(expert.act(obs))
    raise AssertionError("no state with arrivals at the next step")


SMALL = {"grid_rows": 2, "grid_cols": 3, "fleet": 60, "trips_per_step": 20.0, "steps": 8,
         "mpc_horizon": 4}


@pytest.mark.parametrize("form", ["joint", "matched", "available"])
def test_the_subgoal_forms_place_the_vehicles_they_name(form):
    """joint places the idle fleet; matched the idle vehicles the matching LP's trips leave;
    available those plus the next step's arrivals. The FOP's action keeps the env's rules,
    serves the matched trips exactly under the matched forms, and meets a share-1 subgoal
    with equality in every region."""
    task, env, obs = _state_with_arrivals(form)
    idle = np.asarray(obs["idle"], float)
    g_star = task.serve_only(obs)[task.E:]
    left = idle - task.out @ g_star
    arrivals = np.asarray(obs["arrivals"], float)[0]
    shares = np.random.default_rng(0).dirichlet(np.ones(task.n))
    # available: the arriving vehicles cannot move now, so a subgoal is attainable when it
    # asks each region for its arrivals at least (the rest is the movable vehicles' split)
    rho = shares if form != "available" else (arrivals + shares * left.sum()) / (
        arrivals.sum() + left.sum())
    xhat = task.subgoal_from_action(obs, rho)
    expected = {"joint": idle.sum(), "matched": left.sum(),
                "available": left.sum() + arrivals.sum()}[form]
    assert xhat.sum() == pytest.approx(expected)
    assert arrivals.sum() > 0 and (form != "available" or xhat.sum() > left.sum() + 1e-6)
    data = task.fop(obs)
    result = FOP().solve(data, xhat)
    assert result.ok and result.slack == pytest.approx(0.0, abs=1e-6)
    u = task.project(obs, result.u)
    env.check_action(u)  # raises on any broken rule
    np.testing.assert_allclose(task.subgoal_of(obs, u), xhat, atol=1e-6)
    if form != "joint":
        np.testing.assert_allclose(u[task.E:], g_star, atol=1e-7)


def test_a_matched_subgoal_labels_an_expert_that_served_other_trips():
    """The expert serves other trips than the matching LP: its label is its moves within the
    vehicles the matched trips leave, so the demo is feasible and sums to those vehicles."""
    from methods.bilevel import demos_from

    task = get_task("av")(**{**SMALL, "subgoal_form": "matched"})
    from bench import rollout

    trajectory = rollout(task.training_env(2), task.expert(), seed=2)
    demos = demos_from(task, [trajectory], 8, 0.0, np.random.default_rng(0))
    differs = 0
    for (obs, u_e), demo in zip(zip(trajectory.observations, trajectory.actions,
                                    strict=False), demos, strict=True):
        left = np.asarray(obs["idle"], float) - task.out @ task.serve_only(obs)[task.E:]
        assert demo.xhat.sum() == pytest.approx(left.sum())
        assert np.all(demo.data.H @ demo.u <= demo.data.b + 1e-6)
        np.testing.assert_allclose(demo.u[task.E:], task.serve_only(obs)[task.E:], atol=1e-6)
        differs += not np.allclose(np.asarray(u_e)[task.E:], demo.u[task.E:], atol=1e-6)
    assert differs > 0  # the expert does not serve the matching LP's trips everywhere
