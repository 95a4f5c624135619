"""The LQR task and its simple methods, against known optima."""

import numpy as np
import pytest

from bench import rollout
from bench.core.api import Context
from methods.common import LinearPolicy
from tasks.lqr import LQR


def test_riccati_oracle_cost_equals_the_value_function_without_noise():
    task = LQR(noise=0.0, steps=25)
    env = task.make_env(0)
    traj = rollout(env, task.expert(), seed=5)
    x0 = traj.observations[0]
    assert -traj.total_reward == pytest.approx(x0 @ task.p @ x0, rel=1e-9)


def test_oracle_beats_perturbed_gains_on_average():
    task = LQR()
    env = task.make_env(0)
    seeds = range(20)
    oracle = np.mean([rollout(env, task.expert(), seed=s).total_reward for s in seeds])
    for scale in (0.8, 1.2):
        w = np.vstack([-(scale * task.gain).T, np.zeros((1, task.params["m"]))])
        policy = LinearPolicy(w, env.action_space.low, env.action_space.high)
        other = np.mean([rollout(env, policy, seed=s).total_reward for s in seeds])
        assert other < oracle


def test_expected_cost_with_noise_matches_theory():
    task = LQR(noise=0.2, x0_scale=0.0, steps=20)
    env = task.make_env(0)
    costs = [-rollout(env, task.expert(), seed=s).total_reward for s in range(400)]
    expected = 20 * 0.2**2 * np.trace(task.p)  # x0 = 0
    assert np.mean(costs) == pytest.approx(expected, rel=0.1)


@pytest.mark.parametrize("action", [np.array([1e3, 0.0]), np.array([0.0]), np.array([np.nan, 0])])
def test_env_refuses_infeasible_actions(action):
    env = LQR().make_env(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def _ctx(params, demos=None, seed=0, **kw):
    import logging

    return Context(params=params, seed=seed, profile="smoke", budget=kw.get("budget", {}),
                   rng=np.random.default_rng(0), log=logging.getLogger("t"), demos=demos)


def test_linear_bc_recovers_the_riccati_gain_from_clean_demos():
    from methods.linear_bc import LinearBC

    task = LQR()
    demos = [rollout(task.make_env(s), task.expert(), seed=s) for s in range(2)]
    method = LinearBC(n_demos=2, ridge=0.0)
    fitted = method.fit(task, _ctx(method.params, demos))
    np.testing.assert_allclose(fitted["weights"][:-1].T, -task.gain, atol=1e-6)
    np.testing.assert_allclose(fitted["weights"][-1], 0.0, atol=1e-6)


def test_random_search_improves_on_the_zero_policy():
    from methods.random_search import RandomSearch

    task = LQR()
    method = RandomSearch()
    trained = method.train(task, _ctx(method.params, budget={"iterations": 15}))
    assert trained["curve"][-1] > trained["curve"][0]
