"""The generic plug-in test: every registered task and method keeps the contract."""

import pytest

from bench.core import contracts, registry
from bench.core.api import Task
from bench.engine.check import ContractError, check_method, check_task

TASKS = [n for n, c in registry.tasks().items() if c.__module__.startswith("tasks.")]
METHODS = [n for n, c in registry.methods().items() if c.__module__.startswith("methods.")]


def test_builtin_plugins_import_cleanly():
    assert not registry.broken()
    assert TASKS and METHODS


@pytest.mark.parametrize("name", TASKS)
def test_task_contract(name):
    check_task(registry.get_task(name))


def _pairs():
    """Every (method, task) pair of the built-ins whose task offers what the method needs:
    each method runs on every task it applies to (the SAC upper level of the bi-level
    methods on the robot as well as the A2C-GNN on the graph tasks)."""
    out = []
    for m in METHODS:
        method_cls = registry.get_method(m)
        out += [(m, t) for t in TASKS
                if not any(contracts.pair(method_cls, registry.get_task(t), Task))]
    return out


PAIRS = _pairs()


def test_every_method_applies_to_some_task():
    assert {m for m, _ in PAIRS} == set(METHODS)


@pytest.mark.parametrize(("name", "task"), PAIRS, ids=[f"{m}-{t}" for m, t in PAIRS])
def test_method_contract(name, task):
    metrics = check_method(registry.get_method(name), registry.get_task(task))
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
    # the save/load round trip sees it first: the loaded policy acts differently
    with pytest.raises(ContractError, match="the loaded policy acts differently at step 0"):
        check_method(Noisy, registry.get_task("lqr"))


def test_undefined_metrics_compare_equal_but_values_do_not():
    from bench.engine.check import _same_metrics

    nan = float("nan")
    assert _same_metrics({"success": 0.0, "path_length_m": nan},
                         {"success": 0.0, "path_length_m": nan})
    assert not _same_metrics({"path_length_m": nan}, {"path_length_m": 3.5})
    assert not _same_metrics({"success": 0.0}, {"success": 1.0})
