"""S-type (order-up-to) heuristic: static base-stock levels tuned on training episodes."""

from __future__ import annotations

import itertools

import numpy as np

from bench import Method, Param, method, rollout
from tasks.protocols import OrderUpToTask


class OrderUpTo:
    """The task's order-up-to rule at fixed covers (steps of mean demand)."""

    def __init__(self, task, store_cover: float, warehouse_cover: float) -> None:
        self.task, self.store_cover, self.warehouse_cover = task, store_cover, warehouse_cover

    def act(self, obs):
        return self.task.order_up_to(obs, self.store_cover, self.warehouse_cover)


@method
class SType(Method):
    """Grid search: the store cover a in linspace(a_min, a_max, grid) and the warehouse cover
    b in linspace(b_min, b_max, grid) with the highest mean training reward over
    ``tune_episodes`` fresh episodes (seeds from the method's seed; never the evaluation
    seeds); the search table is kept in the artifact."""

    name = "s-type"
    requires = (OrderUpToTask,)
    parameters = {
        "store_cover_min": Param(0.5, "smallest store level (steps of mean demand)", low=0.0),
        "store_cover_max": Param(4.0, "largest store level (steps of mean demand)", low=0.0),
        "warehouse_cover_min": Param(0.5, "smallest warehouse level (steps of mean demand)",
                                     low=0.0),
        "warehouse_cover_max": Param(8.0, "largest warehouse level (steps of mean demand)",
                                     low=0.0),
        "grid": Param(8, "levels tried per axis", low=1),
    }
    budgets = {"smoke": {"tune_episodes": 1}, "quick": {"tune_episodes": 5},
               "paper": {"tune_episodes": 20}}
    test_params = {"grid": 2}

    def train(self, task, ctx):
        for lo, hi in (("store_cover_min", "store_cover_max"),
                       ("warehouse_cover_min", "warehouse_cover_max")):
            if ctx[lo] > ctx[hi]:
                raise ValueError(f"{lo}: {ctx[lo]} is above {hi} = {ctx[hi]}")
        stores = np.linspace(ctx["store_cover_min"], ctx["store_cover_max"], ctx["grid"])
        warehouses = np.linspace(ctx["warehouse_cover_min"], ctx["warehouse_cover_max"],
                                 ctx["grid"])
        seeds = [int(s) for s in ctx.rng.integers(2**31, size=ctx.budget["tune_episodes"])]
        env = task.make_env(ctx.seed)
        table = []
        for a, b in itertools.product(stores, warehouses):
            policy = OrderUpTo(task, float(a), float(b))
            rewards = [rollout(env, policy, seed=s).total_reward for s in seeds]
            table.append({"store_cover": float(a), "warehouse_cover": float(b),
                          "reward": float(np.mean(rewards))})
        best = max(table, key=lambda row: row["reward"])
        ctx.log.info("s-type levels: store cover %.2f, warehouse cover %.2f (training reward "
                     "%.1f)", best["store_cover"], best["warehouse_cover"], best["reward"])
        return {"store_cover": best["store_cover"], "warehouse_cover": best["warehouse_cover"],
                "search": table}

    def policy(self, task, ctx):
        return OrderUpTo(task, ctx.trained["store_cover"], ctx.trained["warehouse_cover"])
