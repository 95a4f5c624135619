"""Inverse solve time against dimension m, ReLU count K and number of demos T, per solver.

pytest-benchmark (``make benchmark``); one round each, as the solves take seconds. The
exact solver runs under a 30 s limit; ``extra_info`` records its status and proven gap,
and for every solver the loss and the largest forward error on the demos.
"""

import pytest

from methods.structured.inverse import fit_relu_cost
from methods.structured.metrics import forward_instability
from methods.structured.planted import planted_instance

POINTS = sorted({(m, 2, 8) for m in (5, 20, 50)} | {(10, k, 8) for k in (1, 2, 3)}
                | {(10, 2, t) for t in (4, 8, 16)})


@pytest.mark.parametrize("solver", ["alternating", "scip", "bigm"])
@pytest.mark.parametrize(("m", "K", "T"), POINTS)
def test_inverse_scaling(benchmark, solver, m, K, T):
    planted = planted_instance(m, K, T, seed=0)

    def solve():
        return fit_relu_cost(planted.demos, K, rho=1e-6, l=planted.l, solver=solver,
                             time_limit=30.0, restarts=4)

    result = benchmark.pedantic(solve, rounds=1, iterations=1)
    assert result.ok, result.message
    benchmark.extra_info.update({
        "m": m, "K": K, "T": T, "solver": solver, "status": result.status,
        "loss": result.loss, "optimality_gap": result.optimality_gap,
        "forward_instability": forward_instability(planted.demos, result.theta, result.nu,
                                                   planted.l),
    })
