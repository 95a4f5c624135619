"""The store: single writer, atomic files, provenance on every run."""

import json
import shutil

import numpy as np
import pytest

from bench import cli, spec
from bench.engine import plan as planner
from bench.engine.execute import SerialExecutor, run_plan
from bench.storage.store import LockedError, Store, read_metrics, write_json, write_meta
from tests.conftest import lqr_exp


def test_second_writer_is_refused(tmp_path, write_exp, capsys):
    first = Store(tmp_path, "t-smoke")
    first.lock()
    try:
        with pytest.raises(LockedError, match=r"being written by pid \d+"):
            Store(tmp_path, "t-smoke").lock()
        assert Store(tmp_path, "t-smoke").is_locked()
        path = write_exp(lqr_exp())
        code = cli.main(["run", str(path), "--results", str(tmp_path), "--executor", "serial"])
        assert code == cli.EXIT_LOCKED
        assert "being written by" in capsys.readouterr().err
        assert not (tmp_path / "t-smoke" / "runs").exists()
    finally:
        first.unlock()
    assert not Store(tmp_path, "t-smoke").is_locked()
    Store(tmp_path, "t-smoke").lock()  # free again


def test_write_json_is_atomic_and_standard(tmp_path):
    path = tmp_path / "x.json"
    write_json(path, {"a": float("nan"), "b": [1, 2], "c": float("-inf")})
    # standard JSON that keeps what diverged: non-finite numbers as text, read back as floats
    assert json.loads(path.read_text()) == {"a": "nan", "b": [1, 2], "c": "-inf"}
    back = read_metrics(path)
    assert np.isnan(back["a"]) and back["c"] == float("-inf")
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]


def test_every_run_records_provenance_and_its_files(tmp_path, write_exp):
    exp = spec.load(write_exp(lqr_exp()))
    plan = planner.build(exp)
    store = Store(tmp_path, exp.id)
    with store.locked():
        run_plan(plan, store, SerialExecutor())
    table = store.write_runs_table(plan)
    assert set(table.columns) >= {"experiment", "task", "method", "seed", "status", "reward",
                                  "step_time_median_s", "step_time_p95_s"}
    for run_id in table["run_id"]:
        folder = store.dir / "runs" / run_id
        assert {p.name for p in folder.iterdir()} >= {"spec.json", "metrics.json",
                                                      "episodes.parquet", "log.txt",
                                                      "meta.json", "artifacts"}
        meta = json.loads((folder / "meta.json").read_text())
        assert meta["status"] == "done"
        assert meta["host"] and meta["python"] and meta["wall_s"] > 0
        assert "numpy" in meta["versions"] and "ray" in meta["versions"]
        assert "commit" in meta["git"]
        assert meta["executor"] == "serial"
    fit_logs = list(store.dir.glob("stages/fit-*/log.txt"))
    assert fit_logs and "fitted W on" in fit_logs[0].read_text()


def test_untracked_code_makes_a_tree_dirty_and_other_untracked_files_do_not():
    from bench.engine.provenance import is_dirty

    assert not is_dirty("")
    assert not is_dirty("?? results/x/runs.parquet\n?? notes.txt")
    assert is_dirty("?? methods/my_new_method.py")
    assert is_dirty("?? tasks/new_task/__init__.py")
    assert is_dirty(" M README.md")


def test_an_intact_artifact_that_no_longer_loads_fails_its_users_naming_the_stage(
        tmp_path, write_exp):
    import hashlib

    exp = spec.load(write_exp(lqr_exp()))
    plan = planner.build(exp)
    store = Store(tmp_path / "r", exp.id)
    with store.locked():
        run_plan(plan, store, SerialExecutor())
    fit = next(s for s in plan.stages.values() if s.kind == "fit")
    blob = b"cno_such_module_anymore\nFitted\n."  # a class that was renamed away
    (store.stage_dir(fit) / "artifact.pkl").write_bytes(blob)
    meta_path = store.stage_dir(fit) / "meta.json"
    meta = json.loads(meta_path.read_text())
    meta["files"]["artifact.pkl"] = hashlib.sha256(blob).hexdigest()  # intact: as written
    write_meta(meta_path, meta)
    user = plan.stages[plan.cell_keys[fit.cells[0]]]
    shutil.rmtree(store.stage_dir(user))
    with store.locked():
        summary = run_plan(plan, store, SerialExecutor())
    assert summary.failed == 1 and summary.ran == 0  # nothing silently rerun
    error = json.loads((store.stage_dir(user) / "meta.json").read_text())["error"]
    assert fit.key in error and "no longer loads" in error and "ModuleNotFoundError" in error


def test_a_sibling_experiments_stages_are_copied_not_recomputed(tmp_path, write_exp, capsys):
    """Two experiments of one results folder share the cells with the same key: the second
    copies them (same numbers) and computes only its own; --no-reuse computes them all."""
    results = tmp_path / "results"
    first = write_exp(lqr_exp(name="main", grid={"seed": [0, 1]}), "main.yaml")
    assert cli.main(["run", str(first), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    wider = write_exp(lqr_exp(name="ablation", grid={"seed": [0, 1, 2]}), "ablation.yaml")
    assert cli.main(["run", str(wider), "--results", str(results), "--executor", "serial",
                     "--quiet", "--dry-run"]) == 0
    assert "would be copied from main-smoke" in capsys.readouterr().out
    assert cli.main(["run", str(wider), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    out = capsys.readouterr().out
    plan_main = planner.build(spec.load(first))
    shared = len(plan_main.stages)
    assert f"{shared} stages copied from main-smoke" in out
    plan = planner.build(spec.load(wider))
    assert f"{len(plan.stages) - shared} stages run" in out
    a = Store(results, "main-smoke").write_runs_table(plan_main)
    b = Store(results, "ablation-smoke").write_runs_table(plan)
    merged = a.merge(b, on=["method", "seed"], suffixes=("_a", "_b"))
    assert len(merged) == len(a) and (merged["reward_a"] == merged["reward_b"]).all()
    # a damaged source entry is not copied: that stage is computed
    # a damaged entry is not copied: the intact one of the other sibling is
    victim = sorted(Store(results, "ablation-smoke").dir.glob("runs/*.s0.*/metrics.json"))[0]
    victim.write_text(victim.read_text() + " ")
    third = write_exp(lqr_exp(name="third"), "third.yaml")
    assert cli.main(["run", str(third), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    out = capsys.readouterr().out
    assert f"{shared} stages copied from ablation-smoke, main-smoke" in out
    assert "0 stages run" in out
    own = write_exp(lqr_exp(name="own"), "own.yaml")
    assert cli.main(["run", str(own), "--results", str(results), "--executor", "serial",
                     "--quiet", "--no-reuse"]) == 0
    assert f"{shared} stages run" in capsys.readouterr().out


def test_a_grid_value_of_none_is_kept_apart_from_an_axis_that_does_not_apply(tmp_path,
                                                                             write_exp):
    """``null`` in a grid (a parameter's None default) shows as "null"; a method the axis
    does not reach keeps an empty value, so the report pairs it with every grid point."""
    data = {"name": "n", "profile": "smoke", "tasks": {"scim": {"steps": 3, "mpc_horizon": 2}},
            "methods": {"mpc-oracle": {}, "s-type": {}},
            "grid": {"seed": [0], "scim.store_storage_cost": [None, 1.0],
                     "s-type.grid": [2, 3]}}
    plan = planner.build(spec.load(write_exp(data)))
    table = Store(tmp_path, "n-smoke").runs_table(plan)
    oracle = table[table["method"] == "mpc-oracle"]
    assert sorted(map(str, oracle["scim.store_storage_cost"])) == ["1.0", "null"]
    assert oracle["s-type.grid"].isna().all()


def test_the_stored_runs_are_the_saved_experiment_s_cells_read_without_a_plan(tmp_path,
                                                                             monkeypatch):
    """What the report reads: no plan is built; a cell of an earlier grid is left out; a cell
    whose folder is gone stays listed, as pending."""
    import yaml

    from bench.storage import store as store_mod

    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(lqr_exp(grid={"seed": [0, 1]})))
    results = tmp_path / "r"
    assert cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    exp_dir = results / "t-smoke"
    saved = yaml.safe_load((exp_dir / "experiment.yaml").read_text())
    saved["grid"]["seed"] = [0]  # the experiment as saved now: an earlier grid had seed 1
    (exp_dir / "experiment.yaml").write_text(yaml.safe_dump(saved))

    def no_plan(*args, **kwargs):
        raise AssertionError("the stored runs need no plan")

    monkeypatch.setattr(planner, "build", no_plan)
    table = store_mod.stored_runs(exp_dir)
    assert set(table["seed"]) == {0} and len(table) == 3 and (table["status"] == "done").all()
    assert list(table["method"]) == list(saved["methods"])  # the experiment's order
    gone = table["run_id"].iloc[1]
    shutil.rmtree(exp_dir / "runs" / gone)
    table = store_mod.stored_runs(exp_dir)
    assert table.loc[table["run_id"] == gone, "status"].item() == "pending"
    assert len(table) == 3


def test_cells_copied_from_a_sibling_without_the_axis_show_their_axis_value(tmp_path,
                                                                             write_exp):
    """An ablation over a task parameter copies its default cells from a main experiment
    that has no such axis: the report's table gives those cells the axis value their key
    was made of (read from the stage's parameters), not an empty one, and none is pending."""
    from bench.storage.store import stored_runs

    results = tmp_path / "results"
    main = write_exp(lqr_exp(name="main", grid={"seed": [0]}), "main.yaml")
    assert cli.main(["run", str(main), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    ablation = write_exp(lqr_exp(name="ablation", grid={"seed": [0], "lqr.noise": [0.1, 0.2],
                                                        "linear-bc.ridge": [1e-3, 1.0]},
                                 methods={"mpc-oracle": {}, "linear-bc": {"n_demos": 1},
                                          "random-search": {}}),
                         "ablation.yaml")
    assert cli.main(["run", str(ablation), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    runs = stored_runs(results / "ablation-smoke")
    assert (runs["status"] == "done").all() and len(runs) == 2 * (1 + 2 + 1)
    assert sorted(runs["lqr.noise"].astype(float).unique()) == [0.1, 0.2]
    bc = runs[runs["method"] == "linear-bc"]
    assert sorted(bc["linear-bc.ridge"].astype(float)) == [1e-3, 1e-3, 1.0, 1.0]
    others = runs[runs["method"] != "linear-bc"]["linear-bc.ridge"]
    assert others.isna().all()  # the axis does not apply to them


def test_an_artifact_pickled_under_the_flat_layout_still_loads():
    # stores written before bench/ had subpackages name bench.api.Trajectory; read as
    # bench.core.api.Trajectory
    import importlib
    import pickle

    from bench.core.api import Trajectory
    from bench.storage import moved

    blob = pickle.dumps(Trajectory(observations=[1], actions=[2], rewards=[3.0]), protocol=2)
    old = blob.replace(b"bench.core.api", b"bench.api")
    assert b"bench.core.api" not in old
    with pytest.raises(ModuleNotFoundError):
        pickle.loads(old)  # noqa: S301 - built here
    loaded = moved.loads(old)
    assert isinstance(loaded, Trajectory) and loaded.rewards == [3.0]
    for new in moved.MOVED.values():  # every new path is a module
        importlib.import_module(new)
