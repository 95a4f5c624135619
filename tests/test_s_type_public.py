"""s-type-public: the public rule at the public levels, as a method of the harness."""

import pytest

from bench import rollout
from bench.core import registry
from bench.engine.check import check_method
from tasks.scim.instance import PUBLIC_ORDER_UP_TO
from tasks.scim.stype import PublicOrderUpTo


def test_it_runs_the_public_rule_at_the_instance_s_public_levels():
    method = registry.get_method("s-type-public")
    task = registry.get_task("scim")(instance="1f3s", dynamics="public")
    policy = method(check="public").policy(task, _Ctx({"check": "public"}))
    direct = PublicOrderUpTo(task, *PUBLIC_ORDER_UP_TO["1f3s"], check="public")
    env = task.make_env(0)
    ours, theirs = rollout(env, policy, seed=3), rollout(env, direct, seed=3)
    assert len(ours) == 31 and ours.total_reward == theirs.total_reward
    # the exact test is another rule: it moves the reward of an instance whose factory runs
    # short (1f2s)
    task2 = registry.get_task("scim")(instance="1f2s", dynamics="public")
    rewards = {check: rollout(task2.make_env(0), method(check=check).policy(
        task2, _Ctx({"check": check})), seed=1).total_reward for check in ("public", "exact")}
    assert rewards["public"] != rewards["exact"]


def test_an_instance_without_public_levels_and_a_task_other_than_scim_are_refused():
    method = registry.get_method("s-type-public")
    task = registry.get_task("scim")(instance="2w6s")
    with pytest.raises(ValueError, match="instance: '2w6s' has no public levels"):
        method(check="public").policy(task, _Ctx({"check": "public"}))
    skip, why = method.skip(registry.get_task("lqr"))
    assert skip and "SCIM" in why
    assert method.skip(registry.get_task("scim")) == (False, "")


def test_the_plug_in_checks_pass_and_repeat():
    metrics = check_method(registry.get_method("s-type-public"), registry.get_task("scim"),
                           task_params={"steps": 6, "mpc_horizon": 4, "instance": "1f2s"})
    assert metrics["reward"] < 0  # no stock at the start: the backlog penalty dominates


class _Ctx(dict):
    """The parameters a policy hook reads (``ctx[name]``)."""
