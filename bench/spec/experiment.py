"""The experiment as data: a validated experiment file (:class:`Experiment`), the cells of
its grid (:class:`Cell`) and the error that refuses a file (:class:`SpecError`)."""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.core import registry

TOP_LEVEL = ("name", "description", "tasks", "methods", "grid", "profile", "profiles",
             "reference", "report", "settings", "budget", "plugins", "overrides", "skipped")
REPORT_KEYS = ("table", "figures", "gap_closed", "title", "oracle", "compare", "pivot")
HARNESS_METRICS = {"episode_length": "higher", "step_time_median_s": "lower",
                   "step_time_p95_s": "lower"}
PACKAGED_EXPERIMENTS = Path(__file__).resolve().parent.parent / "experiments"


class SpecError(ValueError):
    """A refused experiment file: ``file: field: reason``."""

    def __init__(self, file: str | Path, fieldname: str, reason: str) -> None:
        self.file, self.field, self.reason = str(file), fieldname, reason
        super().__init__(f"{file}: {fieldname}: {reason}")


@dataclass(frozen=True)
class Cell:
    """One point of the grid: a task and a method with all parameters and a seed."""

    task: str
    task_params: dict[str, Any]
    method: str
    method_params: dict[str, Any]
    seed: int
    axes: dict[str, Any]
    """The grid values of this cell by axis name (seed excluded)."""


@dataclass
class Experiment:
    """A validated experiment file."""

    name: str
    profile: str
    source: str
    tasks: dict[str, dict[str, Any]]
    methods: dict[str, dict[str, Any]]
    grid: dict[str, list[Any]]
    seeds: list[int]
    settings: dict[str, Any]
    budget: dict[str, Any] = field(default_factory=dict)
    """Budget keys set for every method of the profile that has them (e.g. the paper's A2C
    episodes in a quick experiment); the rest of each method's budget is the profile's."""
    reference: str | None = None
    reference_file: str | None = None
    report: dict[str, Any] = field(default_factory=dict)
    plugins: list[str] = field(default_factory=list)
    description: str = ""
    axis_targets: dict[str, list[tuple[str, str, str]]] = field(default_factory=dict)
    """axis -> [(kind, plug-in name, parameter)] it sets."""
    skipped: list[dict[str, str]] = field(default_factory=list)
    """The (task, method) pairs that get no cells, each with the reason (a capability the
    task lacks); set by validation, saved for the record, recomputed on every load."""
    overrides: list[str] = field(default_factory=list)
    """The ``--set KEY=VALUE`` items applied to the file, in order (the report says when
    they change the instance, so that the file's description and the paper no longer
    apply)."""

    @property
    def id(self) -> str:
        """The store folder name: ``<name>-<profile>``."""
        return f"{self.name}-{self.profile}"

    def cells(self) -> list[Cell]:
        """The grid expanded per (task, method), one cell per combination of the axes that
        apply to that pair. Each distinct parameter set builds its plug-in once (a task may
        solve a Riccati equation on construction), and the expansion is computed once."""
        fingerprint = json.dumps([self.tasks, self.methods, self.grid, self.seeds,
                                  self.axis_targets, self.skipped], sort_keys=True,
                                 default=repr)
        cached = self.__dict__.get("_cells")
        if cached is not None and cached[0] == fingerprint:
            return list(cached[1])
        built: dict[tuple[str, str], dict[str, Any]] = {}

        def params_of(cls, given: dict[str, Any]) -> dict[str, Any]:
            key = (cls.name, json.dumps(given, sort_keys=True, default=repr))
            if key not in built:
                built[key] = cls(**given).params
            return dict(built[key])

        out: list[Cell] = []
        for task_name, task_given in self.tasks.items():
            task_cls = registry.get_task(task_name)
            for method_name, method_given in self.methods.items():
                if self.skips(task_name, method_name):
                    continue
                method_cls = registry.get_method(method_name)
                axes = [
                    a for a, targets in self.axis_targets.items()
                    if any((k, n) in {("task", task_name), ("method", method_name)}
                           for k, n, _ in targets)
                ]
                for values in itertools.product(self.seeds, *(self.grid[a] for a in axes)):
                    seed, point = values[0], dict(zip(axes, values[1:], strict=True))
                    tp, mp = dict(task_given), dict(method_given)
                    for axis, value in point.items():
                        for kind, name, param in self.axis_targets[axis]:
                            if (kind, name) == ("task", task_name):
                                tp[param] = value
                            elif (kind, name) == ("method", method_name):
                                mp[param] = value
                    out.append(Cell(
                        task=task_name, task_params=params_of(task_cls, tp),
                        method=method_name, method_params=params_of(method_cls, mp),
                        seed=seed, axes=point,
                    ))
        self.__dict__["_cells"] = (fingerprint, out)
        return list(out)

    def skips(self, task: str, method: str) -> str | None:
        """Why ``method`` gets no cells on ``task`` (None: it runs there)."""
        return next((x["reason"] for x in self.skipped
                     if (x["task"], x["method"]) == (task, method)), None)

    def as_dict(self) -> dict[str, Any]:
        """A normalized, re-loadable form of the file (saved beside the results)."""
        data: dict[str, Any] = {
            "name": self.name, "profile": self.profile, "tasks": self.tasks,
            "methods": self.methods, "grid": {"seed": self.seeds, **self.grid},
        }
        if self.description:
            data["description"] = self.description
        if self.settings:
            data["settings"] = self.settings
        if self.budget:
            data["budget"] = self.budget
        if self.reference:
            data["reference"] = (
                {"table": self.reference, "file": self.reference_file}
                if self.reference_file else self.reference
            )
        if self.report:
            data["report"] = self.report
        if self.plugins:
            data["plugins"] = self.plugins
        if self.overrides:
            data["overrides"] = self.overrides
        if self.skipped:
            data["skipped"] = self.skipped
        return data

