"""The public one-factory presets' S-type rule as a policy at fixed levels.

The public rule (``supplychain/src/algos/stype_policy.py`` of
DanieleGammelli/graph-rl-for-network-optimization) decides whether the factory can ship
every store's desire by comparing their sum with the factory's stock *before* the
production that lands now plus the production ordered *two* steps ago (its
``acc[t-1] + arrival_prod[t-1]``), while the shares and the order it places use the stock
with the production that lands now (``arrival_prod[t]``). The test is not a function of
the observation, so the policy remembers its own last two orders. ``check``: ``public``
(that test, the rule that gives the public figures) or ``exact`` (the factory's stock now,
what :meth:`tasks.scim.SCIM.order_up_to_levels` does without ``covered``).
"""

from __future__ import annotations

import numpy as np

CHECKS = ("public", "exact")


class PublicOrderUpTo:
    """The public S-type rule at the store level ``store_level`` and the factory level
    ``factory_level`` (units; :data:`tasks.scim.instance.PUBLIC_ORDER_UP_TO`)."""

    def __init__(self, task, store_level: float, factory_level: float,
                 check: str = "public") -> None:
        if check not in CHECKS:
            raise ValueError(f"check: {check!r} is not one of {CHECKS}")
        self.task, self.store_level, self.factory_level = task, store_level, factory_level
        self.check = check
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.orders = (0.0, 0.0)
        """The factory's orders one and two steps ago."""

    def covered(self, obs: dict) -> float | None:
        """What the public test compares with the desires: the factory's stock now less
        the order that just landed plus the order of the step before (None: exact)."""
        if self.check == "exact":
            return None
        last, before = self.orders
        return float(np.asarray(obs["stock"], float)[0]) - last + before

    def act(self, obs: dict) -> np.ndarray:
        if int(round(float(obs["t"][0]))) == 0:
            self.reset()
        u = self.task.order_up_to_levels(obs, self.store_level, self.factory_level,
                                         self.covered(obs))
        self.orders = (float(u[-1]), self.orders[0])
        return u
