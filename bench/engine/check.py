"""Checkers for plug-in authors: ``check_task`` and ``check_method`` raise on a broken contract.

Both run on the plug-in's ``test_params`` (a tiny configuration), so they take seconds::

    from bench.engine.check import check_task, check_method
    check_task(MyTask)
    check_method(MyMethod, MyTask)
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.utils.env_checker import check_env

from bench import spec
from bench.core import contracts
from bench.core.api import Expert, Method, Task, rollout
from bench.engine import plan as planner
from bench.runner import run
from bench.storage.store import Store


class ContractError(AssertionError):
    """A plug-in that does not keep the harness's contract (the message says which part)."""


def _finite_metrics(metrics: dict[str, Any], where: str,
                    conditional: dict[str, str] | None = None) -> None:
    """Every metric finite, except a conditional one that is NaN where its condition metric
    is 0 (e.g. the path length of an episode that missed the goal)."""
    conditional = conditional or {}
    for name, value in metrics.items():
        if name in conditional and isinstance(value, float) and math.isnan(value) \
                and not metrics.get(conditional[name], 1.0):
            continue
        if not isinstance(value, int | float) or not math.isfinite(float(value)):
            raise ContractError(f"{where}: metric {name!r} must be a finite number, got {value!r}")


def check_task(task_cls: type[Task], params: dict[str, Any] | None = None) -> None:
    """The env passes gymnasium's checker; expert rollouts are deterministic for a seed and
    give every declared metric as a finite number."""
    task = task_cls(**(task_cls.test_params if params is None else params))
    env = task.make_env(0)
    check_env(env, skip_render_check=True)
    if not contracts.implements(task_cls, Expert, (Task,)):
        return
    first = rollout(task.make_env(3), task.expert(), seed=3)
    again = rollout(task.make_env(3), task.expert(), seed=3)
    if len(first) == 0:
        raise ContractError(f"task {task_cls.name!r}: the expert's episode has no steps")
    if not np.allclose(first.rewards, again.rewards, equal_nan=True):
        raise ContractError(f"task {task_cls.name!r}: two expert rollouts with seed 3 differ "
                            f"({first.total_reward} vs {again.total_reward})")
    metrics = task.episode_metrics(first)
    missing = set(task_cls.metrics) - set(task_cls.optional_metrics) - set(metrics)
    if missing:
        raise ContractError(f"task {task_cls.name!r}: episode_metrics lacks the declared "
                            f"metrics {sorted(missing)}")
    _finite_metrics(metrics, f"task {task_cls.name!r}", task_cls.conditional_metrics)


def _run(task_cls, method_cls, task_params, method_params, root: str):
    data = {
        "name": f"check-{method_cls.name}",
        "tasks": {task_cls.name: task_params},
        "methods": {method_cls.name: method_params},
        "grid": {"seed": [0]},
        "profile": "smoke",
        "settings": {"eval_episodes": 1, "demo_episodes": 2},
    }
    exp = spec.validate(data, f"<check {method_cls.name}>")
    plan = planner.build(exp)
    summary = run(exp, root, "serial", plan=plan, reuse=False)
    store = Store(root, exp.id)
    table = store.runs_table(plan)
    return summary, table, store


def check_method(method_cls: type[Method], task_cls: type[Task],
                 method_params: dict[str, Any] | None = None,
                 task_params: dict[str, Any] | None = None) -> dict[str, float]:
    """Every stage of the method runs on the task's tiny configuration, the metrics are
    finite, and a second run from scratch gives the same numbers (seeding). Returns the
    metrics."""
    mp = method_cls.test_params if method_params is None else method_params
    tp = task_cls.test_params if task_params is None else task_params
    for profile in ("smoke", "quick", "paper"):
        if method_cls.budgets and set(method_cls.budgets.get(profile, {})) != set(
                next(iter(method_cls.budgets.values()))):
            raise ContractError(f"method {method_cls.name!r}: budgets must give the same keys "
                                f"for smoke, quick and paper")
    results = []
    for _ in range(2):
        with tempfile.TemporaryDirectory() as root:
            summary, table, store = _run(task_cls, method_cls, tp, mp, root)
            if summary.failed:
                rid = table["run_id"].iloc[0]
                meta_path = store.dir / "runs" / rid / "meta.json"
                error = (json.loads(meta_path.read_text()).get("error") if meta_path.exists()
                         else summary.errors)
                raise ContractError(f"method {method_cls.name!r} on task {task_cls.name!r} "
                                    f"failed:\n{error}")
            row = table.iloc[0].to_dict()
            if not results:
                check_save_load(store.dir, row["run_id"], Path(root) / "policy.zip")
            metrics = {k: row[k] for k in task_cls.metrics if k in row}
            _finite_metrics(metrics, f"method {method_cls.name!r}", task_cls.conditional_metrics)
            results.append(metrics)
    if not _same_metrics(results[0], results[1]):
        raise ContractError(f"method {method_cls.name!r}: two runs with seed 0 differ: "
                            f"{results[0]} vs {results[1]}")
    return results[0]


def check_save_load(exp_dir: Path, run_id: str, path: Path, steps: int = 5) -> None:
    """The run's policy saved to one archive and loaded back acts as the policy built from
    the store does, step by step on the same observations (stable-baselines3's
    test_save_load)."""
    from bench.engine.policies import build_policy, load_policy
    from bench.storage.results import Results

    results = Results(exp_dir)
    loaded, task = load_policy(results.save_policy(run_id, path))
    spec_ = results.run_spec(run_id)["stage"]
    fresh, _ = build_policy(spec_, results.upstream_artifact(run_id, "fit"),
                            results.upstream_artifact(run_id, "train"))
    env = task.make_env(7)
    obs, _ = env.reset(seed=7)
    for step in range(steps):
        a, b = np.asarray(fresh.act(obs)), np.asarray(loaded.act(obs))
        if a.shape != b.shape or not np.allclose(a, b, rtol=0.0, atol=0.0, equal_nan=True):
            raise ContractError(f"method {spec_['method']!r}: the loaded policy acts "
                                f"differently at step {step}: {a} against {b}")
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break


def _same_metrics(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Equal metrics, an undefined (NaN) value equal to another undefined one (a path
    length of a run that missed the goal)."""
    def same(x: Any, y: Any) -> bool:
        both_nan = isinstance(x, float) and isinstance(y, float) and math.isnan(x) and \
            math.isnan(y)
        return both_nan or x == y

    return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)



def check_plugin(name: str):
    """``bench check NAME``: the checks of plug-in ``name`` (a task or a method), one pair at
    a time, as benchopt's ``test`` does. For a task: :func:`check_task`, then
    :func:`check_method` for every method that applies to it; for a method: every task it
    applies to. Yields (task, method, outcome, detail), outcome ``ok``, ``skipped`` (the
    pair's reason) or ``failed`` (the contract error); the method is None for a task's own
    checks. An unknown name raises :class:`~bench.core.registry.UnknownPluginError`."""
    from bench.core import registry

    registry.discover()
    tasks, methods = registry.tasks(), registry.methods()
    if name in tasks:
        task_cls = tasks[name]
        try:
            check_task(task_cls)
            yield task_cls.name, None, "ok", "env checker, expert determinism, metrics"
        except Exception as err:  # noqa: BLE001 - reported, and the method checks go on
            yield task_cls.name, None, "failed", f"{type(err).__name__}: {err}"
        pairs = [(m, task_cls) for m in methods.values()]
    elif name in methods:
        pairs = [(methods[name], t) for t in tasks.values()]
    else:
        from bench.core.params import did_you_mean

        known = sorted([*tasks, *methods])
        raise registry.UnknownPluginError(f"unknown task or method {name!r}"
                                          f"{did_you_mean(name, known)}; registered: "
                                          f"{', '.join(known)}")
    for method_cls, task_cls in pairs:
        reason, problems = contracts.pair(method_cls, task_cls, Task)
        if problems:
            yield task_cls.name, method_cls.name, "failed", "; ".join(problems)
        elif reason:
            yield task_cls.name, method_cls.name, "skipped", reason
        else:
            try:
                metrics = check_method(method_cls, task_cls)
            except Exception as err:  # noqa: BLE001 - reported, and the next pair runs
                yield task_cls.name, method_cls.name, "failed", f"{type(err).__name__}: {err}"
            else:
                shown = ", ".join(f"{k} {v:.4g}" for k, v in metrics.items()
                                  if isinstance(v, int | float))
                yield task_cls.name, method_cls.name, "ok", f"run twice, same numbers: {shown}"
