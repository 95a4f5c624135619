"""``bench check PLUGIN``: every method on every task it applies to, run twice."""

from bench import cli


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
    from bench import registry

    registry.discover()
    broken = registry.get_method("random-search")
    monkeypatch.setattr(broken, "policy", lambda self, task, ctx: None)
    assert cli.main(["check", "random-search"]) == 1
    out = capsys.readouterr().out
    assert "failed  random-search on lqr:" in out
