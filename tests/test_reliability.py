"""What a hostile user does to the store and the CLI: corrupt files, deleted runs, non-finite
metrics, paths that are files, a changed experiment under an old name, a running cluster."""

import json
import shutil

import numpy as np
import pandas as pd
import pytest
import yaml

from bench import cli
from bench.reporting import report
from bench.storage.store import read_runs
from tests.conftest import lqr_exp, run_cli, toy_exp


def _run(tmp_path, data, *extra, name="exp.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    results = tmp_path / "results"
    code = cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet", *extra])
    return code, results / f"{data['name']}-smoke"


def _first_run(exp_dir):
    return sorted((exp_dir / "runs").iterdir())[0]


def test_a_truncated_meta_json_is_reported_and_rerun_not_a_crash(tmp_path, capsys):
    code, exp_dir = _run(tmp_path, lqr_exp())
    assert code == 0
    run = _first_run(exp_dir)
    meta = run / "meta.json"
    meta.write_text(meta.read_text()[:40])  # truncated
    assert cli.main(["status", str(exp_dir)]) == 0
    out = capsys.readouterr().out
    assert "corrupt" in out and "unreadable meta.json" in out
    code, _ = _run(tmp_path, lqr_exp())
    assert code == 0
    assert json.loads(meta.read_text())["status"] == "done"  # rerun and repaired
    assert "damaged in the store, rerun" in capsys.readouterr().out


def test_an_edited_metrics_file_never_reaches_the_table_or_the_report(tmp_path, capsys):
    code, exp_dir = _run(tmp_path, lqr_exp())
    run = _first_run(exp_dir)
    metrics = json.loads((run / "metrics.json").read_text())
    metrics["reward"] = 1e9  # a well-formed but edited number
    (run / "metrics.json").write_text(json.dumps(metrics))
    table = read_runs(exp_dir)
    row = table[table["run_id"] == run.name].iloc[0]
    assert row["status"] == "corrupt" and "checksum" in row["error"]
    assert 1e9 not in set(table["reward"].dropna())
    cli.main(["status", str(exp_dir)])
    assert "damaged entries (1" in capsys.readouterr().out
    _run(tmp_path, lqr_exp())
    table = read_runs(exp_dir)
    assert (table["status"] == "done").all() and 1e9 not in set(table["reward"])


def test_a_flipped_byte_in_a_fit_artifact_reruns_that_fit(tmp_path, capsys):
    code, exp_dir = _run(tmp_path, lqr_exp())
    fit = next(p for p in (exp_dir / "stages").iterdir() if p.name.startswith("fit-"))
    blob = bytearray((fit / "artifact.pkl").read_bytes())
    blob[-3] ^= 0xFF
    (fit / "artifact.pkl").write_bytes(bytes(blob))
    before = read_runs(exp_dir)
    for run in (exp_dir / "runs").iterdir():  # make the fit's users run again
        if "linear-bc" in run.name:
            shutil.rmtree(run)
    code, _ = _run(tmp_path, lqr_exp())
    assert code == 0 and "damaged in the store, rerun: fit-" in capsys.readouterr().out
    after = read_runs(exp_dir)
    pd.testing.assert_series_equal(before["reward"], after["reward"])


def test_the_report_reads_the_run_folders_not_a_stale_table(tmp_path):
    code, exp_dir = _run(tmp_path, lqr_exp())
    run = _first_run(exp_dir)
    shutil.rmtree(run)
    table = read_runs(exp_dir)
    assert table.loc[table["run_id"] == run.name, "status"].item() == "pending"
    stale = pd.read_parquet(exp_dir / "runs.parquet")  # the convenience copy lags
    assert stale.loc[stale["run_id"] == run.name, "status"].item() == "done"
    readme = report.render(exp_dir, tmp_path / "rep").read_text()
    assert "pending" in readme


def test_non_finite_metrics_are_kept_counted_and_shown(tmp_path):
    data = toy_exp("nan-metric", seeds=[0, 1, 2])
    code, exp_dir = _run(tmp_path, data)
    table = read_runs(exp_dir)
    assert table["status"].eq("done").all()
    assert table["score"].isna().sum() == 1  # seed 1 diverged: kept as NaN, not dropped
    assert json.loads((_first_run(exp_dir).parent / table["run_id"][1] / "metrics.json")
                      .read_text())["score"] == "nan"
    readme = report.render(exp_dir, tmp_path / "rep").read_text()
    assert "| 2 (1 diverged) |" in readme


def test_paths_that_are_files_exit_2_naming_the_path(tmp_path, capsys):
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(lqr_exp()))
    a_file = tmp_path / "not-a-folder"
    a_file.write_text("")
    code = cli.main(["run", str(path), "--results", str(a_file), "--executor", "serial",
                     "--quiet"])
    assert code == cli.EXIT_BAD_INPUT
    assert "not-a-folder" in capsys.readouterr().err
    code = cli.main(["run", str(path), "--results", str(tmp_path / "r"), "--executor",
                     "serial", "--quiet", "--report", "--out", str(a_file)])
    assert code == cli.EXIT_BAD_INPUT  # the run itself is kept
    assert "not-a-folder" in capsys.readouterr().err
    assert (tmp_path / "r" / "t-smoke" / "runs.parquet").exists()


def test_a_changed_experiment_under_the_same_name_is_refused_unless_forced(tmp_path, capsys):
    assert _run(tmp_path, lqr_exp())[0] == 0
    code, exp_dir = _run(tmp_path, lqr_exp(grid={"seed": [0, 1, 2]}))
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "grid" in err and "--force" in err
    assert yaml.safe_load((exp_dir / "experiment.yaml").read_text())["grid"]["seed"] == [0, 1]
    code, _ = _run(tmp_path, lqr_exp(grid={"seed": [0, 1, 2]}), "--force")
    assert code == 0 and len(read_runs(exp_dir)) == 9


def test_the_embedded_ray_never_attaches_to_a_cluster_on_the_machine(monkeypatch):
    import ray

    from bench.engine import execute

    calls = []
    monkeypatch.setattr(ray, "init", lambda **kw: calls.append(kw))
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    execute.init_ray(workers=2)
    execute.init_ray(address="auto")
    assert calls[0]["address"] == "local" and calls[0]["num_cpus"] == 2
    assert calls[1]["address"] == "auto" and "num_cpus" not in calls[1]


def test_planning_builds_each_distinct_task_once_and_huge_grids_need_yes(tmp_path, monkeypatch,
                                                                        capsys):
    from bench import spec
    from bench.engine import plan as planner
    from tasks.lqr import LQR

    built = []
    original = LQR.__init__

    def counting(self, **params):
        built.append(dict(params))
        original(self, **params)

    monkeypatch.setattr(LQR, "__init__", counting)
    data = lqr_exp(grid={"seed": list(range(6)), "demo_noise": [0.0, 0.1, 0.2],
                         "lqr.noise": [0.0, 0.1]})
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(data))
    plan = planner.build(spec.load(path))
    assert len(plan.cells) == 6 * 2 * (1 + 1 + 3)
    assert len(built) <= 2 + 2  # one per distinct task parameter set (plus validation's own)
    monkeypatch.setattr(cli, "CONFIRM_CELLS", 10)
    args = ["run", str(path), "--results", str(tmp_path / "r"), "--executor", "serial",
            "--quiet"]
    assert cli.main(args) == cli.EXIT_BAD_INPUT
    assert "--yes" in capsys.readouterr().err and not (tmp_path / "r").exists()
    assert cli.main([*args, "--dry-run"]) == 0


def test_results_of_other_code_are_read_from_their_folders_not_shown_as_pending(tmp_path,
                                                                              monkeypatch):
    from bench.core import registry

    code, exp_dir = _run(tmp_path, lqr_exp())
    before = read_runs(exp_dir)
    assert "read_from_folders" not in before.attrs
    monkeypatch.setattr(registry, "harness_version", lambda: "another stage runner")
    after = read_runs(exp_dir)
    assert "code checked out now" in after.attrs["read_from_folders"]
    assert (after["status"] == "done").all()
    columns = [c for c in before.columns if c != "wall_time_s"]
    pd.testing.assert_frame_equal(
        after[columns].sort_values("run_id").reset_index(drop=True),
        before[columns].sort_values("run_id").reset_index(drop=True), check_dtype=False)


def test_an_interrupted_discovery_is_redone_not_left_half_done(monkeypatch):
    from bench.core import registry

    original = registry._import_package_tree
    calls = []

    def interrupted_once(package):
        calls.append(package)
        if len(calls) == 1:
            raise KeyboardInterrupt  # e.g. a stage's alarm firing during the imports
        original(package)

    monkeypatch.setattr(registry, "_DISCOVERED", False)
    monkeypatch.setattr(registry, "_import_package_tree", interrupted_once)
    try:
        registry.discover()
    except KeyboardInterrupt:
        pass
    assert registry._DISCOVERED is False
    assert "mpc-oracle" in registry.methods() and registry._DISCOVERED is True


@pytest.mark.slow
def test_a_cold_workers_discovery_is_outside_the_stage_time_limit(tmp_path):
    # the repro: in a fresh Ray worker discovery imports torch (seconds), which ran
    # inside a 1 s stage limit and left every later stage with "available methods: none"
    data = lqr_exp(methods={"mpc-oracle": {}, "linear-bc": {"n_demos": 1}},
                   settings={"eval_episodes": 1, "demo_episodes": 1, "stage_timeout_s": 1})
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(data))
    out = run_cli("run", str(path), "--results", str(tmp_path / "r"), "--workers", "1",
                  "--quiet")
    assert out.returncode == 0, out.stdout + out.stderr
    assert (read_runs(tmp_path / "r" / "t-smoke")["status"] == "done").all()


def test_an_infinite_noise_is_refused_naming_the_field(tmp_path, capsys):
    data = lqr_exp(tasks={"lqr": {"n": 3, "m": 1, "steps": 10, "noise": float("inf")}})
    code, _ = _run(tmp_path, data)
    assert code == cli.EXIT_BAD_INPUT
    assert "tasks.lqr.noise" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["lqr", "av", "scim", "robot"])
def test_envs_refuse_steps_outside_an_episode_and_name_bad_values(name):
    from bench.core import registry

    task_cls = registry.get_task(name)
    task = task_cls(**task_cls.test_params)
    env = task.make_env(0)
    size = env.action_space.shape[0]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(size))
    env.reset(seed=0)
    if name != "lqr":
        with pytest.raises(ValueError, match="shape"):  # never silently flattened
            env.step(np.zeros((2, size // 2 if size % 2 == 0 else size)))
        bad = np.zeros(size)
        bad[size - 1] = np.nan
        with pytest.raises(ValueError, match=f"nan at index {size - 1}"):
            env.step(bad)
    done = False
    expert = task.expert()
    obs, _ = env.reset(seed=0)
    while not done:
        obs, _, terminated, truncated, _ = env.step(expert.act(obs))
        done = terminated or truncated
    with pytest.raises(RuntimeError, match="ended|reset"):
        env.step(expert.act(obs))
