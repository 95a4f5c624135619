"""The planner: stages deduplicated across cells, keys that change when inputs change."""

from bench import spec
from bench.core import registry
from bench.engine import plan as planner
from tests.conftest import lqr_exp, run_cli, toy_exp


def _plan(write_exp, data):
    return planner.build(spec.load(write_exp(data)))


def test_demos_of_a_seed_serve_every_method_and_noise_level():
    plan = planner.build(spec.load("smoke/lqr-main"))
    assert plan.count("demos") == 3  # one per seed
    assert plan.count("fit") == 9  # linear-bc: 3 seeds x 3 noise levels
    assert plan.count("train") == 3  # random-search, one per seed
    assert plan.count("evaluate") == len(plan.cells) == 15
    demo_users = [s for s in plan.stages.values() if "demos" in s.deps]
    assert len({s.deps["demos"] for s in demo_users}) == 3
    for key in plan.cell_keys:  # every dependency is planned before its user
        order = list(plan.stages)
        assert all(order.index(d) < order.index(key) for d in plan.upstream(key))


def test_keys_are_stable_and_follow_their_inputs(write_exp):
    first = _plan(write_exp, lqr_exp())
    again = _plan(write_exp, lqr_exp())
    assert list(first.stages) == list(again.stages)

    changed = _plan(write_exp, lqr_exp(tasks={"lqr": {"n": 3, "m": 1, "steps": 11}}))
    assert not set(first.stages) & set(changed.stages)  # a task parameter reaches every stage


def test_evaluation_only_parameter_reuses_the_fit(write_exp):
    a = _plan(write_exp, toy_exp("sleepy", seeds=[0], gain=0.0))
    b = _plan(write_exp, toy_exp("sleepy", seeds=[0], gain=1.0))
    fit_a = [k for k, s in a.stages.items() if s.kind == "fit"]
    fit_b = [k for k, s in b.stages.items() if s.kind == "fit"]
    assert fit_a == fit_b
    assert a.cell_keys != b.cell_keys


def test_code_version_is_part_of_the_key(write_exp, monkeypatch):
    before = _plan(write_exp, lqr_exp())
    monkeypatch.setattr(registry.get_method("linear-bc"), "version", "2")
    after = _plan(write_exp, lqr_exp())
    changed = {s.method for k, s in before.stages.items() if k not in after.stages}
    assert changed == {"linear-bc"}


def test_dry_run_counts_stages_in_store(write_exp, tmp_path):
    path = write_exp(lqr_exp())
    results = str(tmp_path / "r")
    proc = run_cli("run", str(path), "--results", results, "--dry-run")
    assert proc.returncode == 0, proc.stderr
    assert "6 cells, 12 stages, 0 in" in proc.stdout
    assert "demos         2 stages      0 in store      2 to run" in proc.stdout
    assert not (tmp_path / "r" / "t-smoke" / "runs").exists()
    run = run_cli("run", str(path), "--results", results, "--executor", "serial", "--quiet")
    assert run.returncode == 0, run.stderr
    again = run_cli("run", str(path), "--results", results, "--dry-run")
    assert "12 in" in again.stdout and "0 to run" in again.stdout


def test_the_harness_code_is_part_of_every_key(write_exp, monkeypatch):
    first = _plan(write_exp, lqr_exp())
    monkeypatch.setattr(registry, "harness_version", lambda: "an edited stage runner")
    again = _plan(write_exp, lqr_exp())
    assert not set(first.stages) & set(again.stages)


def test_an_rl_budget_moves_the_training_but_not_the_fit():
    # the fit reads only the fit_ budget keys (Method.budget_stages): av-rl-budget's fits are
    # av-main's, and the fit stage is never handed the RL keys
    plans = [planner.build(spec.load("smoke/av-main", overrides=[f"budget.episodes={n}"]))
             for n in (2, 3)]
    fits = [{k for k, s in p.stages.items() if s.kind == "fit"} for p in plans]
    trains = [{k for k, s in p.stages.items() if s.kind == "train"} for p in plans]
    assert fits[0] == fits[1] and fits[0]
    assert not trains[0] & trains[1]
    for stage in plans[0].stages.values():
        if stage.kind == "fit" and stage.method == "bilevel-learned":
            assert "fit_nodes" in stage.budget and "episodes" not in stage.budget
        if stage.kind == "train" and stage.method == "bilevel-learned":
            assert {"fit_nodes", "episodes", "lr"} <= stage.budget.keys()


def test_budget_stages_must_name_a_budget_key_and_a_stage():
    import pytest

    from bench.core.api import Method

    class Bad(Method):
        name = "bad-budget-stages"
        budgets = {"smoke": {"episodes": 1}}
        budget_stages = {"episode": "fit"}

        def policy(self, task, ctx):
            raise NotImplementedError

    with pytest.raises(ValueError, match="'episode', which no profile's budget has"):
        registry.method(Bad)
    Bad.budget_stages = {"episodes": "tune"}
    with pytest.raises(ValueError, match="is not a stage"):
        registry.method(Bad)
    assert "bad-budget-stages" not in registry.methods()


def test_the_layer_fit_is_keyed_on_its_time_cap_alone():
    plan = planner.build(spec.load("smoke/av-cvxpy"))
    fits = [s for s in plan.stages.values() if s.kind == "fit" and s.method == "bilevel-cvxpy"]
    assert fits and all(set(s.budget) == {"fit_time_limit"} for s in fits)
