"""FOP solve time per step (pytest-benchmark; ``make benchmark``).

An AV-sized LP (16 regions, 150 edges: 300 flow variables, 35 rows, K = 3 ReLU terms)
whose numbers change every step as they do in the env (idle vehicles, desired
distribution, demand), and a two-variable QP of the robot's kind whose matrix changes
every step (the heading). ``extra_info`` splits the time into solver and modelling.
"""

import numpy as np

from methods.structured import FOP, FOPData

N_NODES, N_EDGES, K = 16, 150, 3


def av_like_steps(n_steps: int = 50, seed: int = 0):
    rng = np.random.default_rng(seed)
    pairs = rng.choice(N_NODES * (N_NODES - 1), size=N_EDGES, replace=False)
    origin = pairs // (N_NODES - 1)
    dest = pairs % (N_NODES - 1)
    dest = dest + (dest >= origin)
    out_inc = np.zeros((N_NODES, N_EDGES))
    out_inc[origin, np.arange(N_EDGES)] = 1.0
    net = out_inc.copy()
    net[dest, np.arange(N_EDGES)] -= 1.0  # A: outflow minus inflow
    A2 = np.hstack([net, net])  # acting on [f, g]
    G2 = np.hstack([out_inc, out_inc])
    cost = np.concatenate([rng.uniform(0.5, 2.0, N_EDGES), -rng.uniform(5, 10, N_EDGES)])
    steps = []
    for _ in range(n_steps):
        q = rng.integers(5, 30, N_NODES).astype(float)
        qhat = q * rng.uniform(0.3, 0.9, N_NODES)
        demand = rng.integers(0, 6, N_EDGES).astype(float)
        data = FOPData(c=cost, B=-A2, a=q, relation="ge", H=G2, b=q, lb=0.0,
                       ub=np.concatenate([np.full(N_EDGES, np.inf), demand]))
        steps.append((data, qhat))
    theta = rng.normal(scale=0.5, size=(K, 2 * N_EDGES))
    return steps, theta, np.zeros(K)


def _bench(benchmark, fop, steps):
    it = iter(range(10**9))

    def one_step():
        data, xhat = steps[next(it) % len(steps)]
        return fop.solve(data, xhat)

    for data, xhat in steps:  # build the model and warm up once
        fop.solve(data, xhat)
    results = [fop.solve(d, x) for d, x in steps]
    assert all(r.ok for r in results)
    benchmark.extra_info["solver_share"] = float(
        sum(r.solver_time_s for r in results) / sum(r.solve_time_s for r in results))
    benchmark.extra_info["median_solver_s"] = float(np.median([r.solver_time_s for r in results]))
    benchmark.extra_info["median_total_s"] = float(np.median([r.solve_time_s for r in results]))
    benchmark.pedantic(one_step, rounds=200, iterations=1, warmup_rounds=10)


def test_fop_lp_av_size(benchmark):
    steps, theta, nu = av_like_steps()
    _bench(benchmark, FOP(theta, nu), steps)


def test_fop_qp_av_size_with_stability_weight(benchmark):
    steps, theta, nu = av_like_steps()
    _bench(benchmark, FOP(theta, nu, l=0.01), steps)


def test_fop_qp_two_variables(benchmark):
    rng = np.random.default_rng(0)
    steps = []
    for _ in range(50):
        heading, ts = rng.uniform(-np.pi, np.pi), 0.1
        B = ts * np.array([[np.cos(heading), 0.0], [np.sin(heading), 0.0], [0.0, 1.0]])
        normal = rng.normal(size=2)
        data = FOPData(c=np.zeros(2), P=0.02 * np.eye(2), B=B, a=rng.normal(size=3),
                       relation="soft", weight=1.0, H=(normal @ B[:2])[None, :],
                       b=[rng.uniform(0.1, 1.0)], lb=[0.0, -1.0], ub=[1.0, 1.0])
        steps.append((data, rng.normal(size=3)))
    _bench(benchmark, FOP(theta=rng.normal(size=(2, 2)), nu=np.zeros(2)), steps)
