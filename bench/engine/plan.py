"""Experiment -> plan: the unique stages of the grid, each keyed by a content hash.

A cell expands into ``demos -> fit -> train -> evaluate`` (the method's own stages only).
A stage's key hashes everything it depends on: the harness code that runs it and its
plug-ins' code versions (source closures, see :func:`bench.core.registry.code_version`), the task's
parameters, the method parameters that reach this stage (see ``Param.stage``), the seed,
the budget and settings it uses, and its inputs' keys. Equal keys are one stage, so the
demos of a seed serve every method and every K, and a fit serves every evaluation
parameter that does not change it.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

from bench.core import registry
from bench.core.params import STAGE_ORDER
from bench.spec import Cell, Experiment, profiles

STAGE_KINDS = ("demos", "fit", "train", "evaluate")


@dataclass
class Stage:
    """One unit of work: its key, what to run and which stages it needs."""

    kind: str
    key: str
    task: str
    task_params: dict[str, Any]
    seed: int
    method: str | None = None
    method_params: dict[str, Any] = field(default_factory=dict)
    profile: str = "smoke"
    budget: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)
    deps: dict[str, str] = field(default_factory=dict)
    """kind -> key of the stages whose artifacts this one receives."""
    plugins: list[str] = field(default_factory=list)
    cells: list[int] = field(default_factory=list)
    timeout_s: float = 0.0
    retries: int = 0
    code: dict[str, dict[str, str]] = field(default_factory=dict)
    """What its code meant when planned (:func:`bench.core.registry.code_record`): harness, task
    and method -> module -> hash; stored with the stage for ``bench verify``."""

    @property
    def label(self) -> str:
        who = f"{self.task}/{self.method}" if self.method else self.task
        return f"{self.kind} {who} seed={self.seed}"

    def payload(self) -> dict[str, Any]:
        """Everything a worker needs to run this stage (plain data)."""
        return {
            "kind": self.kind, "key": self.key, "task": self.task,
            "task_params": self.task_params, "seed": self.seed, "method": self.method,
            "method_params": self.method_params, "profile": self.profile,
            "budget": self.budget, "settings": self.settings, "plugins": self.plugins,
            "timeout_s": self.timeout_s,
        }


@dataclass
class Plan:
    """The stages of an experiment in dependency order, and each cell's evaluate key."""

    experiment: Experiment
    cells: list[Cell]
    stages: dict[str, Stage]
    cell_keys: list[str]

    def count(self, kind: str | None = None) -> int:
        return sum(1 for s in self.stages.values() if kind is None or s.kind == kind)

    def upstream(self, key: str) -> list[str]:
        """Every stage key that ``key`` depends on, transitively."""
        out, todo = [], list(self.stages[key].deps.values())
        while todo:
            k = todo.pop()
            if k not in out:
                out.append(k)
                todo.extend(self.stages[k].deps.values())
        return out


def digest(obj: Any) -> str:
    """A stable content hash of plain data."""
    text = json.dumps(obj, sort_keys=True, default=repr, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _stage_params(method_cls, params: dict[str, Any], kind: str) -> dict[str, Any]:
    upto = STAGE_ORDER.index(kind)
    return {
        name: value for name, value in params.items()
        if STAGE_ORDER.index(method_cls.parameters[name].stage) <= upto
    }


def _stage_budget(method_cls, budget: dict[str, Any], kind: str) -> dict[str, Any]:
    """The budget keys a ``kind`` stage reads: those whose first stage
    (``Method.budget_stages``, default train) is not after it."""
    upto = STAGE_ORDER.index(kind)
    return {name: value for name, value in budget.items()
            if STAGE_ORDER.index(method_cls.budget_stages.get(name, "train")) <= upto}


def build(exp: Experiment) -> Plan:
    """Expand the experiment's grid into unique, content-keyed stages."""
    cells = exp.cells()
    stages: dict[str, Stage] = {}
    cell_keys: list[str] = []

    def add(stage: Stage, identity: dict[str, Any], index: int) -> str:
        stage.key = f"{stage.kind}-{digest(identity)}"
        existing = stages.setdefault(stage.key, stage)
        existing.cells.append(index)
        return stage.key

    for index, cell in enumerate(cells):
        task_cls = registry.get_task(cell.task)
        method_cls = registry.get_method(cell.method)
        settings = profiles.settings_for(exp.profile, task_cls.settings, exp.settings)
        base = {
            "harness_code": registry.harness_version(),
            "task": cell.task, "task_code": registry.code_version(task_cls),
            "task_params": cell.task_params, "seed": cell.seed,
        }
        code = {"harness": registry.code_record(None), "task": registry.code_record(task_cls)}
        common = {"profile": exp.profile, "plugins": exp.plugins,
                  "timeout_s": settings["stage_timeout_s"], "retries": settings["retries"]}
        deps: dict[str, str] = {}
        if method_cls.needs_demos:
            demo_settings = {"demo_episodes": settings["demo_episodes"]}
            steps = int(method_cls.demo_steps(cell.method_params))
            if steps > 0:  # the method's decisions, beyond what the episodes hold
                demo_settings["demo_steps"] = steps
            deps["demos"] = add(
                Stage("demos", "", cell.task, cell.task_params, cell.seed,
                      settings=demo_settings, code=code, **common),
                {**base, "kind": "demos", **demo_settings}, index)
        budget = dict(method_cls.budgets.get(exp.profile, {}))
        budget.update({k: v for k, v in exp.budget.items() if k in budget})
        method_code = registry.code_version(method_cls)
        own = method_cls.stages_for(cell.method_params)
        if set(own) - set(method_cls.stages()):
            raise ValueError(f"{cell.method}: stages_for gave {own}, not a subset of its "
                             f"stages {method_cls.stages()}")
        for kind in (*own, "evaluate"):
            params = _stage_params(method_cls, cell.method_params, kind)
            stage_budget = _stage_budget(method_cls, budget, kind)
            stage_settings = (
                {"eval_episodes": settings["eval_episodes"]} if kind == "evaluate" else {})
            identity = {**base, "kind": kind, "method": cell.method, "method_code": method_code,
                        "method_params": params, "budget": stage_budget, "deps": dict(deps),
                        **stage_settings}
            key = add(Stage(kind, "", cell.task, cell.task_params, cell.seed, cell.method, params,
                            budget=stage_budget, settings=stage_settings, deps=dict(deps),
                            code={**code, "method": registry.code_record(method_cls)}, **common),
                      identity, index)
            if kind != "evaluate":
                deps[kind] = key
            else:
                cell_keys.append(key)
    return Plan(exp, cells, stages, cell_keys)
