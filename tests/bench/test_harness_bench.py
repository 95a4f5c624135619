"""Harness overhead (pytest-benchmark; run with ``make benchmark``)."""

import tempfile

from bench import spec
from bench.engine import plan as planner
from bench.engine.execute import SerialExecutor, run_plan
from bench.storage.store import Store


def test_plan_smoke_grid(benchmark):
    exp = spec.load("smoke/lqr-main")
    plan = benchmark(planner.build, exp)
    assert len(plan.stages) == 30


def test_serial_smoke_grid_end_to_end(benchmark):
    exp = spec.load("smoke/lqr-main")

    def run():
        with tempfile.TemporaryDirectory() as root:
            store = Store(root, exp.id)
            with store.locked():
                return run_plan(planner.build(exp), store, SerialExecutor())

    summary = benchmark.pedantic(run, rounds=3, iterations=1)
    assert summary.failed == 0 and summary.cells_done == 15
