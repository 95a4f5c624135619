"""How much the AV FOP can still choose once the subgoal is set, measured along expert
episodes (``python -m tasks.av.freedom [--share 1.0 0.5] [--episodes 2]``).

At each state, for a subgoal drawn from a Dirichlet: the dimension of the FOP's feasible set
(:func:`methods.structured.geometry.feasible_dimension`) against its 2 n^2 flows, the flows
its bounds fix (moves that do not exist, trips nobody requested), and how far a random
convex terminal cost of the post-dispatch distribution moves the decision (l = 0.01).
Training seeds only (the demos stream's, never an evaluation seed).
"""

from __future__ import annotations

import argparse

import numpy as np

from bench.core.registry import get_task
from bench.engine.stages import demo_seeds
from methods.structured import FOP
from methods.structured.geometry import feasible_dimension
from methods.terminal import TerminalCost, state_map, with_terminal_cost

SHAPES_RESULTS = False
"""A measurement for the reports: out of every stage key
(:func:`bench.core.registry.shapes_results`)."""


def measure(share: float, episodes: int = 2, **task_params) -> dict[str, float]:
    """Means over the states of ``episodes`` expert episodes at subgoal share ``share``."""
    task = get_task("av")(subgoal_share=share, **task_params)
    rng = np.random.default_rng(0)
    fop = FOP(l=0.01)
    rows = []
    for seed in demo_seeds(0, episodes):
        env, expert = task.training_env(seed), task.expert()
        obs, _ = env.reset(seed=seed)
        expert.reset(seed)
        done = False
        while not done:
            data = task.fop(obs)
            xhat = task.subgoal_from_action(obs, rng.dirichlet(np.ones(task.n)))
            free = feasible_dimension(data, xhat)
            L = rng.normal(size=(task.n, task.n))
            V = TerminalCost(L @ L.T, 10.0 * rng.normal(size=task.n))
            T, t0 = state_map(task, obs, data.r)
            u0 = fop.solve(data, xhat).u
            u1 = fop.solve(with_terminal_cost(data, V, T, t0, keep_subgoal=True), xhat).u
            rows.append((free.dimension, free.fixed, data.m - free.fixed - free.dimension,
                         np.abs(u1 - u0).sum() / max(np.abs(u0).sum(), 1e-9)))
            obs, _, terminated, truncated, _ = env.step(expert.act(obs))
            done = terminated or truncated
    d = np.asarray(rows)
    return {"share": share, "flows": float(data.m), "states": float(len(rows)),
            "dimension": float(d[:, 0].mean()), "dimension_min": float(d[:, 0].min()),
            "dimension_max": float(d[:, 0].max()), "fixed_by_bounds": float(d[:, 1].mean()),
            "taken_by_rows": float(d[:, 2].mean()),
            "terminal_cost_moves_l1": float(np.median(d[:, 3]))}


def main(argv: list[str] | None = None) -> None:
    """Print the measurement as a markdown table, one row per share."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--share", type=float, nargs="+", default=[1.0, 0.5])
    parser.add_argument("--episodes", type=int, default=2)
    args = parser.parse_args(argv)
    print("| share | flows 2n^2 | states | dimension (min-max) | fixed by bounds | taken by "
          "the rows | a terminal cost moves the decision (median, L1 share) |")
    print("|---|---|---|---|---|---|---|")
    for share in args.share:
        r = measure(share, args.episodes)
        print(f"| {share:g} | {r['flows']:.0f} | {r['states']:.0f} | {r['dimension']:.1f} "
              f"({r['dimension_min']:.0f}-{r['dimension_max']:.0f}) | "
              f"{r['fixed_by_bounds']:.1f} | {r['taken_by_rows']:.1f} | "
              f"{r['terminal_cost_moves_l1']:.2g} |")


if __name__ == "__main__":
    main()
