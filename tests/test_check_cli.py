"""``bench check PLUGIN``: every method on every task it applies to, run twice."""

import pytest

from bench import cli
from bench.core import registry


@pytest.fixture(autouse=True)
def shipped_methods_only(monkeypatch):
    """The shipped methods alone: a test plug-in registered by another test (a method that
    crashes its worker on purpose) is not this check's business."""
    registry.discover()
    monkeypatch.setattr(registry, "_METHODS", {
        name: cls for name, cls in registry._METHODS.items()
        if cls.__module__.split(".")[0] == "methods"})


def test_bench_check_of_a_task_runs_its_methods_twice_and_lists_the_skips(capsys):
    assert cli.main(["check", "lqr"]) == 0
    out = capsys.readouterr().out
    assert "ok  task lqr:" in out
    assert "ok  mpc-oracle on lqr: run twice, same numbers" in out
    assert "ok  linear-bc on lqr" in out
    assert "skipped  bilevel-learned on lqr: method 'bilevel-learned' requires " \
           "StructuredTask" in out


def test_bench_check_of_an_unknown_name_exits_2_with_a_suggestion(capsys):
    assert cli.main(["check", "lqx"]) == 2
    assert "did you mean 'lqr'" in capsys.readouterr().err


def test_bench_check_reports_a_broken_method_and_exits_1(capsys, monkeypatch):
    broken = registry.get_method("random-search")
    monkeypatch.setattr(broken, "policy", lambda self, task, ctx: None)
    assert cli.main(["check", "random-search"]) == 1
    out = capsys.readouterr().out
    assert "failed  random-search on lqr:" in out
