"""One theta step of the alternating inverse fit on AV expert demos (pytest-benchmark;
``make benchmark``): the QP over (theta, nu, tau, lambda, w) for fixed z, compiled once and
re-solved, at N = 20 and N = 100 demos (93-95% of a fit's time is this step)."""

import numpy as np
import pytest

from bench.core import registry
from methods.structured import Demo
from methods.structured.inverse import default_bounds, demo_terms
from methods.structured.inverse.alternating import _ThetaStep, initial_starts

K, RHO = 2, 1e-3


def _av_demos(n: int) -> list[Demo]:
    task = registry.get_task("av")()
    env, expert, demos = task.make_env(0), task.expert(), []
    seed = 0
    while len(demos) < n:
        obs, _ = env.reset(seed=seed)
        seed += 1
        done = False
        while not done and len(demos) < n:
            u = np.asarray(expert.act(obs), dtype=np.float64)
            demos.append(Demo(task.fop(obs), task.subgoal_of(obs, u), u))
            obs, _, terminated, truncated, _ = env.step(u)
            done = terminated or truncated
    return demos


@pytest.mark.parametrize("n", [20, 100])
def test_theta_step(benchmark, n):
    terms = demo_terms(_av_demos(n), 0.0)
    step = _ThetaStep(terms, K, RHO, default_bounds(terms, None))
    z = initial_starts(terms, K)[0]
    assert step.solve(z) is not None  # the first solve compiles the problem
    benchmark.extra_info.update(demos=n, terms=K)
    benchmark.pedantic(step.solve, args=(z,), rounds=3 if n == 100 else 5, iterations=1)
