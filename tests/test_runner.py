"""The public run API, ``bench.run``: one path for bench run, bench paper, bench tune and the
plug-in checks."""

import pytest

import bench
from bench import spec
from bench.core.errors import LockedError
from bench.engine import plan as planner
from bench.engine.execute import SerialExecutor
from bench.runner import ExperimentChanged
from bench.storage.store import Store
from tests.conftest import lqr_exp


def test_bench_run_runs_then_resumes_from_the_store(tmp_path, write_exp):
    exp = spec.load(write_exp(lqr_exp()))
    first = bench.run(exp, tmp_path, "serial")
    assert first.cells_done == len(exp.cells()) and first.ran > 0 and first.failed == 0
    again = bench.run(exp, tmp_path, "serial")
    assert again.ran == 0 and again.cached == first.ran


def test_a_different_experiment_under_the_same_name_is_refused_unless_forced(tmp_path,
                                                                          write_exp):
    bench.run(spec.load(write_exp(lqr_exp())), tmp_path, "serial")
    other = spec.load(write_exp(lqr_exp(grid={"seed": [0, 1, 2]}), "other.yaml"))
    with pytest.raises(ExperimentChanged) as err:
        bench.run(other, tmp_path, "serial")
    assert any(f.startswith("grid:") for f in err.value.fields)
    assert bench.run(other, tmp_path, "serial", force=True).cells_done == len(other.cells())


def test_a_given_executor_is_left_open_and_a_sibling_s_stages_are_copied(tmp_path, write_exp):
    bench.run(spec.load(write_exp(lqr_exp())), tmp_path, "serial")
    twin = spec.load(write_exp(lqr_exp(name="twin")))
    executor = SerialExecutor()
    summary = bench.run(twin, tmp_path, executor)
    assert summary.ran == 0 and set(summary.adopted.values()) == {"t-smoke"}
    assert bench.run(twin, tmp_path, executor).ran == 0  # still usable


def test_bench_run_loads_a_file_name_too(tmp_path):
    summary = bench.run("smoke/lqr-main", tmp_path, "serial")
    assert summary.failed == 0 and summary.cells_done > 0


def test_several_experiments_run_as_one_plan_each_folder_complete(tmp_path, write_exp):
    # bench paper's path: a stage two experiments share runs once and lands in both folders
    a = spec.load(write_exp(lqr_exp(name="ra")))
    b = spec.load(write_exp(lqr_exp(name="rb", grid={"seed": [0, 1, 2]}), "rb.yaml"))
    summary = bench.run([a, b], tmp_path, "serial")
    shared = set(planner.build(a).stages) & set(planner.build(b).stages)
    assert shared and summary.failed == 0
    assert summary.ran == len(set(planner.build(a).stages) | set(planner.build(b).stages))
    for exp in (a, b):
        alone = bench.run(exp, tmp_path, "serial")
        assert alone.ran == 0 and alone.cells_done == len(exp.cells())
    # a changed experiment in either folder refuses the whole run, naming each folder
    a2 = spec.load(write_exp(lqr_exp(name="ra", grid={"seed": [5]}), "ra2.yaml"))
    b2 = spec.load(write_exp(lqr_exp(name="rb", grid={"seed": [5]}), "rb2.yaml"))
    with pytest.raises(ExperimentChanged) as err:
        bench.run([a2, b2], tmp_path, "serial")
    assert set(err.value.changes) == {tmp_path / "ra-smoke", tmp_path / "rb-smoke"}
    with pytest.raises(ValueError, match="share a results folder"):
        bench.run([a, a], tmp_path, "serial")


def test_a_caller_holding_the_lock_runs_trial_after_trial(tmp_path, write_exp):
    # bench tune's path: the study holds the store's lock; each trial runs under it, and a
    # run that would take the lock itself is refused meanwhile
    exp = spec.load(write_exp(lqr_exp()))
    store = Store(tmp_path, exp.id)
    store.lock()
    try:
        with pytest.raises(LockedError):
            bench.run(exp, tmp_path, "serial")
        assert bench.run(exp, tmp_path, "serial", lock=False).failed == 0
        assert bench.run(exp, tmp_path, "serial", lock=False).ran == 0
    finally:
        store.unlock()
    assert bench.run(exp, tmp_path, "serial").ran == 0  # and the lock is free again
