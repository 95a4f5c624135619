"""Executors: identical results, failures contained, time limits, dead workers retried."""

import json

import pandas as pd
import pytest

from bench import spec
from bench.engine import plan as planner
from bench.engine.execute import RayExecutor, SerialExecutor, run_plan
from bench.storage.store import Store
from tests.conftest import lqr_exp, toy_exp

TIMING = ("step_time_median_s", "step_time_p95_s", "wall_time_s")


def _run(write_exp, tmp_path, data, executor, name="r"):
    exp = spec.load(write_exp(data, f"{name}.yaml"))
    plan = planner.build(exp)
    store = Store(tmp_path / name, exp.id)
    with store.locked():
        summary = run_plan(plan, store, executor)
    return summary, store.runs_table(plan), store, plan


def _metrics(table: pd.DataFrame) -> pd.DataFrame:
    return table.drop(columns=[c for c in TIMING if c in table])


def test_serial_and_ray_give_identical_metrics(write_exp, tmp_path, ray_session):
    data = lqr_exp(grid={"seed": [0, 1, 2], "demo_noise": [0.0, 0.3]})
    s_sum, serial, *_ = _run(write_exp, tmp_path, data, SerialExecutor(), "serial")
    r_sum, ray, *_ = _run(write_exp, tmp_path, data, RayExecutor(workers=2), "ray")
    assert s_sum.failed == r_sum.failed == 0
    assert (serial["status"] == "done").all()
    pd.testing.assert_frame_equal(_metrics(serial), _metrics(ray))
    assert serial["reward"].notna().all() and serial["reward"].nunique() > 3


def test_rerun_resumes_without_running_anything(write_exp, tmp_path):
    first, table, *_ = _run(write_exp, tmp_path, lqr_exp(), SerialExecutor())
    again, table2, *_ = _run(write_exp, tmp_path, lqr_exp(), SerialExecutor())
    assert first.ran == 12 and first.cached == 0
    assert again.ran == 0 and again.cached == 12
    pd.testing.assert_frame_equal(table, table2)


@pytest.mark.parametrize("executor", ["serial", "ray"])
def test_failing_stage_fails_its_cell_only(write_exp, tmp_path, executor, request):
    ex = SerialExecutor() if executor == "serial" else RayExecutor(workers=2)
    if executor == "ray":
        request.getfixturevalue("ray_session")
    data = toy_exp("flaky", seeds=[0, 1, 2], fail_seeds=[1])
    data["methods"]["mpc-oracle"] = {}
    summary, table, store, plan = _run(write_exp, tmp_path, data, ex)
    keys = list(zip(table["method"], table["seed"], strict=True))
    status = dict(zip(keys, table["status"], strict=True))
    assert status.pop(("toy-flaky", 1)) == "failed"
    assert set(status.values()) == {"done"}
    failed_row = table[table["status"] == "failed"].iloc[0]
    meta = json.loads((store.dir / "runs" / failed_row["run_id"] / "meta.json").read_text())
    assert "planned failure for seed 1" in meta["error"]
    assert "Traceback" in meta["error"]
    assert "upstream stage fit-" in meta["error"]
    assert summary.failed == 2  # the fit and its evaluation
    # a rerun retries the failed cell (and only it); it fails again the same way
    again, table2, *_ = _run(write_exp, tmp_path, data, SerialExecutor())
    assert again.ran == 0 and again.failed == 2
    assert (table2["status"] == table["status"]).all()


def test_stage_past_its_time_limit_is_stopped_serial(write_exp, tmp_path):
    data = toy_exp("hang", seeds=[0])
    data["settings"]["stage_timeout_s"] = 1
    data["methods"]["mpc-oracle"] = {}
    summary, table, store, _ = _run(write_exp, tmp_path, data, SerialExecutor())
    row = table.set_index("method").loc["toy-hang"]
    assert row["status"] == "failed"
    assert "time limit of 1 s" in row["error"] or "StageTimeout" in row["error"]
    assert table.set_index("method").loc["mpc-oracle", "status"] == "done"


def test_stage_past_its_time_limit_is_stopped_ray(write_exp, tmp_path, ray_session):
    data = toy_exp("hang", seeds=[0])
    data["settings"]["stage_timeout_s"] = 1
    summary, table, *_ = _run(write_exp, tmp_path, data, RayExecutor(workers=2))
    assert table["status"].tolist() == ["failed"]
    assert "time limit" in table["error"].iloc[0] or "StageTimeout" in table["error"].iloc[0]


def test_dead_worker_is_retried(write_exp, tmp_path, ray_session, capsys):
    markers = tmp_path / "markers"
    markers.mkdir()
    data = toy_exp("crashy", seeds=[0, 1], marker_dir=str(markers))
    summary, table, store, plan = _run(write_exp, tmp_path, data, RayExecutor(workers=2))
    assert sorted(p.name for p in markers.iterdir()) == ["crashed-0", "crashed-1"]
    assert (table["status"] == "done").all(), table["error"].tolist()
    # each fit records the death of its first worker in its meta.json
    fits = [s for s in plan.stages.values() if s.kind == "fit"]
    assert len(fits) == 2
    for stage in fits:
        retries = store.read_meta(stage)["retries"]
        assert len(retries) == 1
        assert "died" in retries[0]["error"].lower() or "Worker" in retries[0]["error"]
    evaluated = [s for s in plan.stages.values() if s.kind == "evaluate"]
    assert all("retries" not in store.read_meta(s) for s in evaluated)
    # and in plain sight: status, show and the report say which stage was retried and why
    from bench import cli
    from bench.reporting import report

    store.write_experiment(plan.experiment.as_dict())
    store.write_runs_table(plan)
    assert cli.main(["status", str(store.dir)]) == 0
    out = capsys.readouterr().out
    assert "retried stages (2;" in out and all(f"[{s.key}]" in out for s in fits)
    run = next((store.dir / "runs").iterdir())
    assert cli.main(["show", run.name, "--results", str(store.dir.parent)]) == 0
    assert "retried: 1 time (last:" in capsys.readouterr().out
    readme = report.render(store.dir, tmp_path / "rep").read_text()
    assert "## Retried stages" in readme and all(f"`{s.key}`" in readme for s in fits)


def test_dead_worker_past_its_retries_fails_the_cell(write_exp, tmp_path, ray_session):
    markers = tmp_path / "markers"
    markers.mkdir()
    data = toy_exp("crashy", seeds=[0], marker_dir=str(markers))
    data["settings"]["retries"] = 0
    summary, table, *_ = _run(write_exp, tmp_path, data, RayExecutor(workers=2))
    assert table["status"].tolist() == ["failed"]
    assert "Worker" in table["error"].iloc[0] or "died" in table["error"].iloc[0]


def test_serial_executor_gives_every_stage_its_own_copy(write_exp, tmp_path):
    data = toy_exp("mutating", seeds=[0])
    data["grid"]["gain"] = [0.0, 1.0, 2.0]  # evaluation-only: the three share one fit
    summary, table, *_ = _run(write_exp, tmp_path, data, SerialExecutor())
    assert summary.ran == 4  # one fit, three evaluations
    assert table["reward"].nunique() == 1, table["reward"].tolist()


def test_time_limit_holds_against_code_that_swallows_exceptions(write_exp, tmp_path):
    data = toy_exp("stubborn", seeds=[0])
    data["settings"]["stage_timeout_s"] = 0.5
    summary, table, *_ = _run(write_exp, tmp_path, data, SerialExecutor())
    assert table["status"].tolist() == ["failed"]
    assert "time limit" in table["error"].iloc[0]


def test_counters_are_counted_per_episode_after_reset(write_exp, tmp_path):
    data = toy_exp("counters", seeds=[0])
    data["settings"]["eval_episodes"] = 3
    summary, table, store, _ = _run(write_exp, tmp_path, data, SerialExecutor())
    episodes = pd.read_parquet(store.dir / "runs" / table["run_id"].iloc[0] /
                               "episodes.parquet")
    assert (episodes["fop_solves"] == episodes["episode_length"]).all()
    assert table["fop_solves"].iloc[0] == 5.0


def test_damaged_artifact_is_rebuilt_not_fatal(write_exp, tmp_path):
    import shutil

    first, table, store, plan = _run(write_exp, tmp_path, lqr_exp(), SerialExecutor())
    fit = next(s for s in plan.stages.values() if s.kind == "fit")
    (store.stage_dir(fit) / "artifact.pkl").write_bytes(b"")  # a torn file
    user = plan.stages[plan.cell_keys[fit.cells[0]]]
    shutil.rmtree(store.stage_dir(user))
    again, table2, *_ = _run(write_exp, tmp_path, lqr_exp(), SerialExecutor())
    assert again.failed == 0 and again.ran == 2  # the fit again, then its evaluation
    pd.testing.assert_frame_equal(_metrics(table), _metrics(table2))


def test_the_shipped_executors_and_stores_keep_their_protocols():
    """Executor and StageStore are the contracts of run_plan: the shipped ones have every
    member (a user's executor or store is checked the same way)."""
    from bench.core import contracts
    from bench.engine.execute import Executor, RayExecutor, SerialExecutor, StageStore
    from bench.engine.paper import RoutedStore
    from bench.storage.store import Store

    for cls in (SerialExecutor, RayExecutor):
        assert contracts.check(cls, Executor)[0] == [], cls
    for cls in (Store, RoutedStore):
        assert contracts.check(cls, StageStore)[0] == [], cls

    class Half:
        name, capacity = "half", 1

        def submit(self, stage, inputs):
            return 0

    problems, _ = contracts.check(Half, Executor)
    assert any(p.startswith("wait(") for p in problems)
