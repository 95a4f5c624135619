"""Capabilities as typed protocols: generic checks, skips and refusals before anything runs."""

from __future__ import annotations

from typing import Any, ClassVar, Protocol

import numpy as np
import pytest
import yaml

from bench import cli, spec
from bench.core import contracts, registry
from bench.core.api import Expert, Task
from tasks.protocols import FeatureTask, FOPTask, GraphTask, ProjectedAction, StructuredTask
from tasks.shelf import Shelf


class Toy(Protocol):
    """A protocol with a method, a required attribute and an optional one."""

    size: int
    mode: ClassVar[str] = "plain"

    def act(self, obs: Any, u: np.ndarray) -> np.ndarray:
        """The action."""


def test_members_read_signatures_attributes_and_defaults():
    got = {m.name: m for m in contracts.members(Toy)}
    assert set(got) == {"act", "size", "mode"}
    assert got["act"].kind == "method" and "(self, obs: 'Any', u: 'np.ndarray')" in (
        got["act"].signature)
    assert not got["size"].optional
    assert got["mode"].optional and got["mode"].default == "plain"


def test_check_names_missing_misspelt_and_wrong_arity_members():
    class Misspelt:
        size = 3

        def akt(self, obs, u):
            return u

    problems, present = contracts.check(Misspelt, Toy)
    assert present == 1
    assert problems == ["act(self, obs: 'Any', u: 'np.ndarray') -> 'np.ndarray' (The action.) "
                        "is missing; 'akt' is defined: a misspelling?"]

    class Short:
        size = 3

        def act(self, obs):
            return obs

    problems, _ = contracts.check(Short, Toy)
    assert len(problems) == 1 and "act takes (self, obs)" in problems[0]

    class Fine:
        size = 3

        def act(self, obs, u, extra=None):
            return u

    assert contracts.check(Fine, Toy) == ([], 2)
    assert contracts.value(Fine(), Toy, "mode") == "plain"
    with pytest.raises(AttributeError, match="declares no member 'nope'"):
        contracts.value(Fine(), Toy, "nope")


def test_optional_protocol_attributes_fall_back_to_the_documented_default():
    assert contracts.value(registry.get_task("av")(), GraphTask, "subgoal_head") == "node"
    assert contracts.value(registry.get_task("scim")(), GraphTask, "subgoal_head") == "mixed"


def _experiment(tmp_path, task: str, methods: list[str]) -> Any:
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump({
        "name": "contracts", "profile": "smoke", "tasks": {task: {}},
        "methods": {m: {} for m in methods}, "grid": {"seed": [0]},
        "settings": {"eval_episodes": 1, "demo_episodes": 1}}))
    return path


def test_the_readme_task_runs_bilevel_original_and_bilevel_learned(tmp_path, capsys):
    path = _experiment(tmp_path, "shelf", ["bilevel-original", "bilevel-learned"])
    results = tmp_path / "results"
    assert cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    assert "2/2 cells" in capsys.readouterr().out


@pytest.fixture
def without_project():
    """The README's task with ``project`` removed, registered under another name: it still
    declares what the README's task declares."""
    body = {k: v for k, v in vars(Shelf).items() if k not in ("project", "__dict__",
                                                                "__weakref__")}
    body["name"] = "shelf-no-project"
    cls = type("ShelfNoProject", Shelf.__bases__, body)
    registry.task(cls)
    yield cls
    registry._TASKS.pop("shelf-no-project", None)


def test_a_task_missing_one_member_is_refused_naming_it_and_its_signature(tmp_path,
                                                                        without_project):
    path = _experiment(tmp_path, "shelf-no-project", ["bilevel-original"])
    with pytest.raises(spec.SpecError) as err:
        spec.load(path)
    message = str(err.value)
    assert "methods.bilevel-original: cannot run on task 'shelf-no-project'" in message
    assert "declares tasks.protocols.StructuredTask but: project(" in message
    assert "project(self, obs: 'Any', u: 'np.ndarray') -> 'np.ndarray'" in message
    assert not (tmp_path / "results").exists()


def test_a_task_with_none_of_a_protocol_is_skipped_with_the_protocol_named(tmp_path):
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump({
        "name": "mixed", "profile": "smoke", "tasks": {"lqr": {}, "shelf": {}},
        "methods": {"bilevel-original": {}}, "grid": {"seed": [0]}}))
    exp = spec.load(path)
    assert [(c.task, c.method) for c in exp.cells()] == [("shelf", "bilevel-original")]
    reason = exp.skips("lqr", "bilevel-original")
    assert reason.startswith("method 'bilevel-original' requires StructuredTask (project, "
                             "fop, subgoal_from_action, subgoal_of; tasks.protocols)")
    assert reason.endswith("that task 'lqr' does not declare")


def test_an_unknown_upper_level_is_refused_with_the_choices():
    class Odd(Shelf):
        upper_level = "ppo"

    reason, problems = contracts.pair(registry.get_method("bilevel-learned"), Odd, Task)
    assert reason is None
    assert problems and "upper_level 'ppo' is not one of ['a2c-gnn', 'sac']" in problems[0]


def test_every_builtin_structured_task_implements_the_structured_protocol():
    for name in ("av", "scim", "robot", "shelf"):
        assert contracts.implements(registry.get_task(name), StructuredTask, (Task,)), name
    assert not contracts.implements(registry.get_task("lqr"), StructuredTask, (Task,))


def test_bench_names_no_task_method_or_capability():
    """The harness stays generic: no registered task or method name and no member of a
    protocol that a method requires appears in bench/'s source."""
    import re
    from pathlib import Path

    names = set(registry.tasks()) | set(registry.methods())
    for method_cls in registry.methods().values():
        for task_cls in registry.tasks().values():
            try:
                protocols = method_cls.requirements(task_cls)
            except ValueError:
                continue
            for protocol in protocols:
                if not protocol.__module__.startswith("bench"):
                    names |= {m.name for m in contracts.members(protocol)}
    source = {p.name: p.read_text() for p in Path("bench").glob("*.py")}
    found = {(file, name) for file, text in source.items() for name in names
             if re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", text)}
    assert not found


@pytest.fixture
def imitation_only():
    """The README's task reduced to what imitation needs (project and features, and the
    expert for the demos), declaring just that: no FOP, no subgoal."""
    dropped = {"fop", "subgoal_from_action", "subgoal_of", "subgoal_dim", "__dict__",
               "__weakref__"}
    body = {k: v for k, v in vars(Shelf).items() if k not in dropped}
    body["name"] = "shelf-imitation-only"
    cls = type("ShelfImitationOnly", (Task, Expert, ProjectedAction, FeatureTask), body)
    registry.task(cls)
    yield cls
    registry._TASKS.pop("shelf-imitation-only", None)


def test_an_imitation_only_task_runs_imitation_and_skips_bilevel_learned(tmp_path, capsys,
                                                                        imitation_only):
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump({
        "name": "imitation-only", "profile": "smoke", "tasks": {"shelf-imitation-only": {}},
        "methods": {"imitation": {"target": "action", "n_demos": 6, "trees": 5},
                    "bilevel-learned": {}},
        "grid": {"seed": [0]}, "settings": {"eval_episodes": 1, "demo_episodes": 1}}))
    exp = spec.load(path)
    assert [c.method for c in exp.cells()] == ["imitation"]
    reason = exp.skips("shelf-imitation-only", "bilevel-learned")
    assert "requires StructuredTask" in reason and reason.endswith("does not declare")
    results = tmp_path / "results"
    assert cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "1/1 cells" in out and "skipped: bilevel-learned" in out


def test_members_without_the_declaration_count_for_nothing():
    """The match is by declaration: every member of StructuredTask present, the protocol
    not among the bases, and the pair is skipped, not run."""
    body = {k: v for k, v in vars(Shelf).items() if k not in ("__dict__", "__weakref__")}
    undeclared = type("ShelfUndeclared", (Task,), {**body, "name": "shelf-undeclared"})
    assert not contracts.check(undeclared, StructuredTask, (Task,))[0]  # all there
    assert not contracts.declares(undeclared, StructuredTask)
    assert not contracts.implements(undeclared, StructuredTask, (Task,))
    reason, problems = contracts.pair(registry.get_method("bilevel-original"), undeclared,
                                      Task)
    assert problems == [] and "does not declare" in reason
    assert contracts.declares(Shelf, StructuredTask) and contracts.declares(Shelf(), FOPTask)


def test_a_method_s_skip_hook_is_honoured():
    base = registry.get_method("imitation")

    class Picky(base):
        @classmethod
        def skip(cls, task):
            return task.name == "shelf", "picky skips the shelf"

    assert contracts.pair(Picky, Shelf, Task) == ("picky skips the shelf", [])
    assert contracts.pair(Picky, registry.get_task("scim"), Task) == (None, [])


def test_the_protocols_module_loads_no_solver_and_no_learner():
    import subprocess
    import sys

    code = ("import sys, tasks.protocols; heavy = {'torch', 'torch_geometric', 'cvxpy', "
            "'pyscipopt', 'highspy', 'casadi', 'sklearn'} & set(sys.modules); print(sorted(heavy))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize("name", ["av", "scim", "robot", "shelf", "planted"])
def test_every_structured_task_s_fop_is_typed_fop_data(name):
    from tasks.fop import FOPData

    cls = registry.get_task(name)
    task = cls(**cls.test_params)
    obs, _ = task.make_env(0).reset(seed=0)
    data = task.fop(obs)
    assert isinstance(data, FOPData) and data.m > 0
    assert contracts.declares(cls, StructuredTask)
