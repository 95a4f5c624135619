"""Simplex iterations of SCIP's node budget on AV, measured on tuning seeds' demos.

``quick/av-inverse-solver`` stops SCIP on 20 nodes and on a budget of simplex iterations
(``scip_lp_iterations``), so that a fit whose node LPs stall ends on work, not on the wall
clock. This measures what 20 nodes cost on the demos of tuning seeds (never the evaluation
seeds 0-4): the AV task's defaults, 20 demos from the first expert episode, the quick
profile's fit (K 2, 2 restarts, 50 steps a descent), SCIP warm-started, without OBBT.
Usage: ``python reports/reference/scip_simplex_budget.py 100 101``.
"""

from __future__ import annotations

import re
import sys
import time

import numpy as np

from bench.core import registry
from bench.engine.stages import _demos, stream_seed
from methods.bilevel import demos_from
from methods.structured.inverse import fit_relu_cost


def simplex_iterations(seed: int, nodes: int = 20) -> tuple[int, str, float]:
    """(simplex iterations, SCIP's message, seconds) of one fit on tuning seed ``seed``."""
    task = registry.get_task("av")()
    rng = np.random.default_rng(stream_seed(seed, "fit"))
    demos = demos_from(task, _demos(task, seed, 1, min_steps=20), 20, 0.0, rng, "first", False)
    t0 = time.perf_counter()
    result = fit_relu_cost(demos, 2, rho=1e-3, l=0.01, solver="scip", time_limit=3000,
                           seed=int(rng.integers(2**31)), restarts=2, max_iter=50,
                           node_limit=nodes, scip_obbt=False)
    found = re.search(r"(\d+) simplex iterations", result.message)
    return (int(found.group(1)) if found else -1), result.message, time.perf_counter() - t0


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        iterations, message, seconds = simplex_iterations(int(arg))
        print(f"seed {arg}: {iterations} simplex iterations, {seconds:.0f} s ({message})")
