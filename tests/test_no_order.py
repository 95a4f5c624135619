"""no-order: the zero action of SCIM, the floor of the public presets."""

import numpy as np

from bench import rollout
from bench.core import registry
from bench.engine.check import check_method


def test_it_never_orders_and_so_serves_nothing_and_pays_the_backlog():
    task = registry.get_task("scim")(instance="1f2s", dynamics="public")
    policy = registry.get_method("no-order")().policy(task, {})
    trajectory = rollout(task.make_env(0), policy, seed=4)
    assert all(np.array_equal(a, np.zeros(task.E + task.W)) for a in trajectory.actions)
    metrics = task.episode_metrics(trajectory)
    assert metrics["served_demand"] == 0 and metrics["production_cost"] == 0
    # every step's reward is a penalty, and the backlog it is charged on only grows
    assert all(r < 0 for r in trajectory.rewards)
    assert trajectory.rewards[-2] < trajectory.rewards[1]
    # the order-up-to rule at the public levels clears it by far
    public = registry.get_method("s-type-public")(check="public").policy(
        task, {"check": "public"})
    assert rollout(task.make_env(0), public, seed=4).total_reward > metrics["reward"] / 10


def test_the_plug_in_checks_pass_and_repeat():
    metrics = check_method(registry.get_method("no-order"), registry.get_task("scim"),
                           task_params={"steps": 6, "mpc_horizon": 4, "instance": "1f2s"})
    assert metrics["reward"] < 0 and metrics["served_demand"] == 0


def test_a_task_other_than_scim_is_skipped():
    method = registry.get_method("no-order")
    skip, why = method.skip(registry.get_task("lqr"))
    assert skip and "supply chain" in why
    assert method.skip(registry.get_task("scim")) == (False, "")
