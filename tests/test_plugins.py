"""The generic plug-in test: every registered task and method keeps the contract."""

import pytest

from bench import registry
from bench.check import ContractError, check_method, check_task

TASKS = [n for n, c in registry.tasks().items() if c.__module__.startswith("tasks.")]
METHODS = [n for n, c in registry.methods().items() if c.__module__.startswith("methods.")]


def test_builtin_plugins_import_cleanly():
    assert not registry.broken()
    assert TASKS and METHODS


@pytest.mark.parametrize("name", TASKS)
def test_task_contract(name):
    check_task(registry.get_task(name))


def _compatible_task(method_cls):
    needed = set(method_cls.requires) | ({"expert"} if method_cls.needs_demos else set())
    for name in TASKS:
        task_cls = registry.get_task(name)
        if needed <= task_cls.capabilities():
            return task_cls
    pytest.skip(f"no built-in task offers {sorted(needed)}")


@pytest.mark.parametrize("name", METHODS)
def test_method_contract(name):
    method_cls = registry.get_method(name)
    metrics = check_method(method_cls, _compatible_task(method_cls))
    assert metrics


def test_checker_catches_a_nondeterministic_method(monkeypatch):
    from bench import Method

    class Noisy(Method):
        name = "noisy-check"

        def policy(self, task, ctx):
            import numpy as np

            m = task.params["m"]
            rng = np.random.default_rng()  # unseeded: a contract violation

            class P:
                def act(self, obs):
                    return rng.normal(size=m)

            return P()

    monkeypatch.setitem(registry._METHODS, "noisy-check", Noisy)
    with pytest.raises(ContractError, match="two runs with seed 0 differ"):
        check_method(Noisy, registry.get_task("lqr"))
