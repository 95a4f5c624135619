"""Experiment files: valid ones expand into the right cells; bad ones name file and field."""

import pytest

from bench import spec
from tests.conftest import lqr_exp, run_cli


def test_packaged_smoke_file_expands_method_only_axis():
    exp = spec.load("smoke/lqr-main")
    cells = exp.cells()
    by_method = {}
    for c in cells:
        by_method.setdefault(c.method, []).append(c)
    # demo_noise belongs to linear-bc only: 3 seeds x 3 values there, 3 seeds elsewhere
    assert len(by_method["linear-bc"]) == 9
    assert len(by_method["mpc-oracle"]) == 3 and len(by_method["random-search"]) == 3
    assert {c.method_params["demo_noise"] for c in by_method["linear-bc"]} == {0.0, 0.1, 0.3}
    assert all("demo_noise" not in c.axes for c in by_method["mpc-oracle"])
    assert exp.id == "lqr-main-smoke"


def test_profile_override_and_defaults(write_exp):
    exp = spec.load(write_exp(lqr_exp()), profile="quick")
    assert exp.profile == "quick" and exp.id == "t-quick"
    cell = exp.cells()[0]
    assert cell.task_params["noise"] == 0.1  # default filled in
    assert cell.task_params["n"] == 3


def test_qualified_axis_targets_one_plugin(write_exp):
    data = lqr_exp(grid={"seed": [0], "lqr.noise": [0.0, 0.2]})
    cells = spec.load(write_exp(data)).cells()
    assert sorted({c.task_params["noise"] for c in cells}) == [0.0, 0.2]
    assert len(cells) == 6


def test_reference_dotted_paths_resolve(write_exp):
    for table in ("main_av", "cvxpy_layers.av", "robot_reward_shaping.c_u_0.01"):
        exp = spec.load(write_exp(lqr_exp(reference=table)))
        assert exp.reference == table


BAD_CASES = {
    "unknown task": (lqr_exp(tasks={"lqrr": {}}), "tasks.lqrr", "did you mean 'lqr'"),
    "unknown method": (lqr_exp(methods={"mpc-orcale": {}}), "methods.mpc-orcale",
                       "unknown method"),
    "unknown parameter": (lqr_exp(tasks={"lqr": {"stepz": 3}}), "tasks.lqr.stepz",
                          "did you mean 'steps'"),
    "unknown method parameter": (lqr_exp(methods={"linear-bc": {"K": 3}}),
                                 "methods.linear-bc.K", "unknown parameter"),
    "unknown reference key": (lqr_exp(reference="main_avv"), "reference",
                              "unknown reference table 'main_avv'"),
    "wrong type": (lqr_exp(tasks={"lqr": {"n": "four"}}), "tasks.lqr.n", "expected int"),
    "wrong type in grid": (lqr_exp(grid={"seed": [0], "noise": ["high"]}), "grid.noise",
                           "expected float"),
    "empty grid": (lqr_exp(grid={}), "grid", "non-empty"),
    "empty seed list": (lqr_exp(grid={"seed": []}), "grid.seed", "non-empty list"),
    "empty axis": (lqr_exp(grid={"seed": [0], "noise": []}), "grid.noise", "non-empty list"),
    "axis nobody has": (lqr_exp(grid={"seed": [0], "K": [1, 2]}), "grid.K",
                        "no listed task or method has a parameter 'K'"),
    "unknown field": (lqr_exp(methds={}), "methds", "did you mean 'methods'"),
    "unknown profile": (lqr_exp(profile="fast"), "profile", "unknown profile 'fast'"),
    "unknown setting": (lqr_exp(settings={"eval_episode": 2}), "settings.eval_episode",
                        "did you mean 'eval_episodes'"),
    "unknown report metric": (lqr_exp(report={"table": ["rewrd"]}), "report.table",
                              "did you mean 'reward'"),
    "axis and fixed value": (lqr_exp(grid={"seed": [0], "noise": [0.1, 0.2]},
                                     tasks={"lqr": {"noise": 0.1}}),
                             "tasks.lqr.noise", "grid axis"),
    "value out of range": (lqr_exp(tasks={"lqr": {"steps": 0}}), "tasks.lqr.steps",
                           "below the minimum"),
    "the same parameter on two axes": (lqr_exp(grid={"seed": [0], "noise": [0.1],
                                                      "lqr.noise": [0.2]}),
                                       "grid.lqr.noise", "already the grid axis 'noise'"),
    "profile not a name": (lqr_exp(profile=["smoke"]), "profile", "expected a profile name"),
    "method list of lists": (lqr_exp(methods=[["linear-bc"]]), "methods",
                             "expected method names"),
    "plug-in refuses the value": (lqr_exp(tasks={"lqr": {"system_seed": -1}}),
                                  "tasks.lqr.system_seed", "below the minimum 0"),
    "NaN": (lqr_exp(tasks={"lqr": {"noise": float("nan")}}), "tasks.lqr.noise", "NaN"),
    "nested table entry": (lqr_exp(report={"table": [["reward"]]}), "report.table",
                           "expected a metric name"),
    "figures not a list": (lqr_exp(report={"figures": 3}), "report.figures",
                           "expected a list"),
    "reference file not a path": (lqr_exp(reference={"table": "main_av", "file": 3}),
                                  "reference.file", "expected a file path"),
    "infinite time limit": (lqr_exp(settings={"stage_timeout_s": float("inf")}),
                            "settings.stage_timeout_s", "finite number, got inf"),
    "no demos": (lqr_exp(settings={"demo_episodes": 0}), "settings.demo_episodes",
                 "below the minimum 1"),
    "huge seed": (lqr_exp(grid={"seed": [2**40]}), "grid.seed", "integers in [0, 2**32)"),
    "bad name": (lqr_exp(name="../up"), "name", "letters, digits"),
    "gap roles": (lqr_exp(report={"gap_closed": {"oracle": "mpc-oracle", "original": "x",
                                                 "learned": "linear-bc"}}),
                  "report.gap_closed.original", "not a method"),
    "pivot on no axis": (lqr_exp(report={"pivot": {"rows": "n_demos"}}), "report.pivot.rows",
                         "set by no grid axis"),
    "pivot metric": (lqr_exp(grid={"seed": [0], "linear-bc.n_demos": [1, 2]},
                             methods={"mpc-oracle": {}, "linear-bc": {}},
                             report={"pivot": {"rows": "n_demos", "metric": "rewad"}}),
                     "report.pivot.metric", "did you mean 'reward'"),
    "pivot gap without roles": (lqr_exp(grid={"seed": [0], "linear-bc.n_demos": [1, 2]},
                                        methods={"mpc-oracle": {}, "linear-bc": {}},
                                        report={"pivot": {"rows": "n_demos",
                                                          "gap_closed": True}}),
                                "report.pivot.gap_closed", "needs report.gap_closed"),
    "pivot describe": (lqr_exp(grid={"seed": [0], "linear-bc.n_demos": [1, 2]},
                               methods={"mpc-oracle": {}, "linear-bc": {}},
                               report={"pivot": {"rows": "n_demos", "describe": ["n"]}}),
                       "report.pivot.describe", "dotted attribute of the task"),
    "budget key": (lqr_exp(budget={"iteration": 5}), "budget.iteration",
                   "did you mean 'iterations'"),
    "budget type": (lqr_exp(budget={"iterations": "many"}), "budget.iterations",
                    "expected int"),
    "budget shape": (lqr_exp(budget=[5]), "budget", "expected a mapping"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_file_names_file_field_and_reason(case, write_exp):
    data, fieldname, reason = BAD_CASES[case]
    path = write_exp(data)
    with pytest.raises(spec.SpecError) as err:
        spec.load(path)
    message = str(err.value)
    assert message.startswith(f"{path}: {fieldname}: "), message
    assert reason in message
    assert err.value.field == fieldname


def test_unreadable_yaml_names_position(write_exp):
    path = write_exp("name: x\ntasks: {lqr: {n: 3}\nmethods: [a\n")
    with pytest.raises(spec.SpecError) as err:
        spec.load(path)
    assert str(err.value).startswith(f"{path}: line ")
    assert "unreadable YAML" in str(err.value)


def test_non_scalar_key_and_non_utf8_are_refused(write_exp, tmp_path):
    path = write_exp("name: x\n? [a, b]\n: 1\n")
    with pytest.raises(spec.SpecError, match="a key must be a name"):
        spec.load(path)
    raw = tmp_path / "latin1.yaml"
    raw.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(spec.SpecError, match=r"\(file\): not UTF-8"):
        spec.load(raw)


def test_scientific_notation_without_a_dot_is_a_float(write_exp):
    exp = spec.load(write_exp("name: x\ntasks: {lqr: {r: 1e-3}}\nmethods: {mpc-oracle: {}}\n"))
    assert exp.cells()[0].task_params["r"] == 1e-3


def test_duplicate_key_is_refused(write_exp):
    path = write_exp("name: x\ntasks: {lqr: {}}\nmethods: {mpc-oracle: {}}\ntasks: {}\n")
    with pytest.raises(spec.SpecError, match="duplicate key 'tasks'"):
        spec.load(path)


def test_missing_file(tmp_path):
    with pytest.raises(spec.SpecError, match=r"\(file\): cannot read the file"):
        spec.load(tmp_path / "nope.yaml")


def test_cli_refuses_bad_file_with_exit_2_and_starts_nothing(write_exp, tmp_path):
    path = write_exp(lqr_exp(tasks={"lqr": {"n": "four"}}))
    results = tmp_path / "results"
    proc = run_cli("run", str(path), "--results", str(results), "--executor", "serial")
    assert proc.returncode == 2
    assert f"{path}: tasks.lqr.n: expected int" in proc.stderr
    assert not results.exists()


def test_set_overrides_fields_and_names_bad_values(write_exp):
    path = write_exp(lqr_exp())
    exp = spec.load(path, overrides=["tasks.lqr.noise=0.3", "name=other", "grid.seed=[4, 5]"])
    assert exp.name == "other" and exp.seeds == [4, 5]
    assert exp.cells()[0].task_params["noise"] == 0.3
    with pytest.raises(spec.SpecError, match="--set: expected KEY=VALUE"):
        spec.load(path, overrides=["tasks.lqr.noise"])
    with pytest.raises(spec.SpecError, match="tasks.lqr.noise: expected float"):
        spec.load(path, overrides=["tasks.lqr.noise=high"])


def test_a_method_that_does_not_apply_to_a_task_is_skipped_there_with_the_reason(
        write_exp, tmp_path, capsys):
    from bench import cli
    from bench.reporting import report

    data = {"name": "pairs", "profile": "smoke",
            "tasks": {"lqr": {"n": 3, "m": 1, "steps": 5}, "av": {"steps": 4, "grid_rows": 2,
                                                                 "grid_cols": 2, "fleet": 40}},
            "methods": {"linear-bc": {"n_demos": 1}},
            "grid": {"seed": [0]}, "settings": {"eval_episodes": 1, "demo_episodes": 1}}
    path = write_exp(data)
    exp = spec.load(path)
    assert [(c.task, c.method) for c in exp.cells()] == [("lqr", "linear-bc")]
    assert exp.skips("av", "linear-bc") == ("method 'linear-bc' reads a flat box observation; "
                                            "task 'av' observes a dict")
    results = tmp_path / "results"
    assert cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "skipped: linear-bc on av: method 'linear-bc' reads a flat box" in out
    assert cli.main(["status", str(results / "pairs-smoke")]) == 0
    assert "skipped: linear-bc on av" in capsys.readouterr().out
    readme = report.render(results / "pairs-smoke", tmp_path / "report").read_text()
    assert "- skipped: linear-bc on av (method 'linear-bc' reads a flat box" in readme
    # a file none of whose pairs applies is refused, naming why
    with pytest.raises(spec.SpecError, match="no method applies to any task: method "
                                             "'linear-bc' reads a flat box"):
        spec.load(write_exp({**data, "tasks": {"av": {}}}, "none.yaml"))


def test_a_budget_override_reaches_the_methods_that_have_the_key_and_no_other(write_exp):
    """budget: {iterations: 7} sets random-search's training budget (its stage keys move,
    the others' stay) and is kept in the saved experiment."""
    from bench.engine import plan as planner

    plain = planner.build(spec.load(write_exp(lqr_exp(), "plain.yaml")))
    exp = spec.load(write_exp(lqr_exp(budget={"iterations": 7}), "budget.yaml"))
    assert exp.budget == {"iterations": 7} and exp.as_dict()["budget"] == {"iterations": 7}
    built = planner.build(exp)
    moved = {s.method for k, s in built.stages.items() if k not in plain.stages}
    assert moved == {"random-search"}
    train = next(s for s in built.stages.values()
                 if s.method == "random-search" and s.kind == "train")
    assert train.budget["iterations"] == 7
