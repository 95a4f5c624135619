"""Every stage is a function of its key: the same fit and the same grid give bit-identical
numbers alone and beside a CPU-saturating process; no budget is a wall clock."""

import contextlib
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from bench import cli
from methods.structured.inverse import fit_relu_cost
from methods.structured.planted import planted_instance

TIMING = ("step_time_median_s", "step_time_p95_s", "wall_time_s", "fit.solve_time_s")


@contextlib.contextmanager
def busy_cpus(n: int | None = None):
    """``n`` (default: one per core) busy-looping processes for the duration."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
             for _ in range(n or os.cpu_count() or 2)]
    try:
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait()


@pytest.mark.parametrize("solver", ["alternating", "scip", "bigm"])
def test_fit_is_bit_identical_alone_and_beside_a_busy_machine(solver):
    planted = planted_instance(6, 2, 10, seed=4)
    args = {"rho": 1e-4, "l": planted.l, "solver": solver, "restarts": 3, "seed": 11,
            "node_limit": 300}
    alone = fit_relu_cost(planted.demos, 2, **args)
    with busy_cpus():
        loaded = fit_relu_cost(planted.demos, 2, **args)
    assert alone.ok and not alone.time_capped
    np.testing.assert_array_equal(alone.theta, loaded.theta)
    np.testing.assert_array_equal(alone.nu, loaded.nu)
    assert alone.loss == loaded.loss and alone.message == loaded.message


def test_a_wall_clock_cap_is_reported_not_hidden():
    planted = planted_instance(6, 2, 10, seed=4)
    capped = fit_relu_cost(planted.demos, 2, rho=1e-4, l=planted.l, restarts=50,
                           time_limit=1e-9)
    assert capped.time_capped and capped.status == "time_limit"
    assert "safety cap" in capped.message


def _metrics(results) -> pd.DataFrame:
    runs = pd.read_parquet(next(results.iterdir()) / "runs.parquet")
    return runs.drop(columns=[c for c in TIMING if c in runs]).sort_values("run_id") \
        .reset_index(drop=True)


@pytest.mark.slow
def test_bench_run_twice_gives_identical_runs_even_under_load(tmp_path):
    args = ["run", "smoke/av-main", "--executor", "serial", "--quiet",
            "--set", "methods={mpc-oracle: {}, bilevel-learned: {}}",
            "--set", "report={table: [reward]}"]
    assert cli.main([*args, "--results", str(tmp_path / "a")]) == 0
    with busy_cpus():
        assert cli.main([*args, "--results", str(tmp_path / "b")]) == 0
    first, second = _metrics(tmp_path / "a"), _metrics(tmp_path / "b")
    pd.testing.assert_frame_equal(first, second)
    learned = first[first["method"] == "bilevel-learned"].iloc[0]
    # the fit's diagnostics reach the runs table, and no cap cut it short
    assert learned["fit.solver"] == "alternating" and learned["fit.status"] == "feasible"
    assert learned["fit.eps0"] >= 0 and np.isfinite(learned["fit.loss"])
    assert (first["time_limit"] == 0).all()


def test_a_budget_that_finishes_is_never_marked_capped(monkeypatch):
    # the cap is only checked while work remains: a fit whose last descent ends after the
    # cap has passed ran its whole budget and is not truncated
    import methods.structured.inverse.alternating as alt

    planted = planted_instance(4, 1, 6, seed=2)
    clock = iter(range(10_000))
    monkeypatch.setattr(alt.time, "perf_counter", lambda: float(next(clock)))
    result = fit_relu_cost(planted.demos, 1, rho=1e-4, l=planted.l, restarts=0,
                           max_descents=1, max_iter=1, time_limit=0.5)
    assert not result.time_capped and result.status == "feasible"


def test_every_clarabel_solve_of_a_fit_runs_on_one_thread(monkeypatch):
    """Clarabel's default threads follow the core count, and on large fits so do the last
    digits of its solutions: the inverse fit, the forward FOP and the cvxpylayers layer of
    the gradient learner pin one thread."""
    import clarabel

    from methods.structured import FOP
    from methods.structured.gradient import fit_relu_cost_gradient

    threads: list[int] = []
    real = clarabel.DefaultSolver

    def recording(P, q, A, b, cones, settings):
        threads.append(settings.max_threads)
        return real(P, q, A, b, cones, settings)

    monkeypatch.setattr(clarabel, "DefaultSolver", recording)
    planted = planted_instance(6, 2, 10, seed=4)
    fit = fit_relu_cost(planted.demos, 2, rho=1e-4, l=planted.l, restarts=1, seed=11)
    fop = FOP(fit.theta, fit.nu, l=planted.l, backend="clarabel")
    assert all(fop.solve(d.data, d.xhat).ok for d in planted.demos)
    n_direct = len(threads)
    fit_relu_cost_gradient(planted.demos, 1, l=planted.l, epochs=1, seed=3)
    assert n_direct and len(threads) > n_direct and set(threads) == {1}


def test_a_stage_seeds_torch_in_a_fresh_process_before_a_plug_in_imports_it():
    """Plug-ins import torch inside their stages (the CLI stays light): seeding a fresh
    process must seed the torch a stage imports afterwards, on one thread."""
    code = ("from bench.engine.stages import seed_everything\n"
            "seed_everything(7)\n"
            "import torch\n"
            "print(torch.rand(3).tolist(), torch.get_num_threads())\n")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True).stdout for _ in range(2)]
    assert runs[0] == runs[1]
    assert runs[0].strip().endswith(" 1")
