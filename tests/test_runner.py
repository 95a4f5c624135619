"""The public run API, ``bench.run``: one path for the CLI and the plug-in checks."""

import pytest

import bench
from bench import spec
from bench.engine.execute import SerialExecutor
from bench.runner import ExperimentChanged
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
