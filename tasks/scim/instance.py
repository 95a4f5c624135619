"""Supply chain instances: warehouses that produce, stores that sell, and seasonal demand.

Nodes 0..W-1 are warehouses, W..W+S-1 stores; edge e ships from warehouse ``src[e]`` to
store ``dst[e]`` in ``lead[e]`` steps at ``transport_cost[e]`` per unit. Demand at store j
(0-based among the stores) at step t is the public presets' seasonal formula

    d_j(t) = round(dmax_j / 2 + dmax_j / 2 cos(4 pi (phase_j + t) / 30) + U{0, 1, 2}),

with phase_j = 2 (j + 1) in the public one-factory presets. Presets:

- ``2w6s``, this project's instance of the paper's multi-warehouse setting (the paper prints
  no numbers): two warehouses with different production costs and tight production limits,
  six stores, each one step from one warehouse and two from the other; the stores near each
  warehouse have the phases 0, 2, 4, so the network's demand is seasonal too; lost sales.
- ``1f2s``, ``1f3s``, ``1f10s``: the public one-factory instances (the A2C-GNN supply
  chain benchmark): price 15, production cost 5, a penalty of 1.5 x price per unit of
  negative stock and per unit above capacity, revenue on demand with unmet demand
  backlogged (``backlog``), every edge one step long (the public "random-tt" mode reads
  them from a fixed list of ones), no stock at the start, 30 steps (the public env's loop
  runs one more, without demand: the task's ``dynamics`` parameter). The public factory has
  no production limit; here an order is at most the factory's capacity (more would be
  discarded at the next step unless shipped at once).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PRESETS = ("2w6s", "1f2s", "1f3s", "1f10s")


@dataclass(frozen=True)
class Instance:
    """The static numbers of a supply chain network (arrays per node or per edge)."""

    name: str
    W: int
    S: int
    src: np.ndarray
    dst: np.ndarray
    lead: np.ndarray
    """Transport time of each edge in steps (>= 1)."""
    transport_cost: np.ndarray
    production_cost: np.ndarray
    """Cost per unit ordered (produced) at each warehouse."""
    max_production: np.ndarray
    capacity: np.ndarray
    """Storage capacity of every node."""
    storage_cost: np.ndarray
    """Cost per unit on hand at the end of a step, every node."""
    dmax: np.ndarray
    """Demand amplitude of each store."""
    phase: np.ndarray
    """Demand phase of each store (steps of the formula)."""
    price: float
    shortage_penalty: float
    initial_stock: np.ndarray
    backlog: bool = False
    """Unmet demand waits as negative store stock (penalty per unit and step) and the
    revenue is on demand; stock above capacity costs the penalty per unit and is
    discarded. False: lost sales (revenue on units sold) and hard capacities."""

    @property
    def n(self) -> int:
        return self.W + self.S

    @property
    def E(self) -> int:
        return self.src.size

    @property
    def max_lead(self) -> int:
        return int(self.lead.max())

    def out_incidence(self) -> np.ndarray:
        """(W, E): 1 where edge e leaves warehouse i."""
        out = np.zeros((self.W, self.E))
        out[self.src, np.arange(self.E)] = 1.0
        return out

    def in_incidence(self) -> np.ndarray:
        """(S, E): 1 where edge e reaches store j."""
        inc = np.zeros((self.S, self.E))
        inc[self.dst - self.W, np.arange(self.E)] = 1.0
        return inc


def mean_demand(instance: Instance, t: np.ndarray | int) -> np.ndarray:
    """Expected demand at every store at step(s) t, shape (..., S): the formula with
    U{0, 1, 2} at its mean 1 (before rounding)."""
    t = np.asarray(t, dtype=float)[..., None]
    half = instance.dmax / 2.0
    return half + half * np.cos(4 * np.pi * (instance.phase + t) / 30.0) + 1.0


def sample_demand(rng: np.random.Generator, instance: Instance, steps: int) -> np.ndarray:
    """Demand per step and store, shape (steps, S), from the seasonal formula."""
    t = np.arange(steps)[:, None]
    half = instance.dmax[None, :] / 2.0
    noise = rng.integers(0, 3, size=(steps, instance.S))
    season = np.cos(4 * np.pi * (instance.phase[None, :] + t) / 30.0)
    return np.round(half + half * season + noise).astype(float)


DYNAMICS = ("paper", "public")
"""How an episode ends: ``paper``, after ``steps`` steps (the paper's 30-step episodes);
``public``, as the public supply-chain env's loop does (``scim_env.py``: ``done`` once
``t >= tf``, so it runs t = 0..tf): one more step after the ``steps`` steps of demand, with
no demand (its demand table has ``tf`` rows and reads 0 beyond them), that still charges
the orders, shipments, storage and penalties."""


def episode_steps(steps: int, dynamics: str = "paper") -> int:
    """The steps an episode of ``steps`` steps of demand runs under ``dynamics``."""
    if dynamics not in DYNAMICS:
        raise ValueError(f"dynamics: {dynamics!r} is not one of {DYNAMICS}")
    return steps + 1 if dynamics == "public" else steps


def episode_demand(rng: np.random.Generator, instance: Instance, steps: int, lookahead: int,
                   dynamics: str = "paper") -> np.ndarray:
    """An episode's demand table, the episode's steps plus ``lookahead`` (the expert's
    horizon) plus one rows (the last observation's): the seasonal formula
    (:func:`sample_demand`), and under the ``public`` dynamics no demand from step
    ``steps`` on. The env and the expert draw the same table from the same seed."""
    table = sample_demand(rng, instance, episode_steps(steps, dynamics) + lookahead + 1)
    if dynamics == "public":
        table[steps:] = 0.0
    return table


PUBLIC = {
    # dmax per store, capacity (factory first), storage cost (factory first), transport
    "1f2s": ([2, 16], [20, 9, 12], [3, 2, 1], [0.3, 0.6]),
    "1f3s": ([1, 5, 24], [30, 15, 15, 15], [2, 1, 1, 1], [0.3] * 3),
    "1f10s": ([2] * 4 + [10] * 3 + [18] * 3, [100] + [15] * 10, [1] + [2] * 10, [0.3] * 10),
}
"""The public one-factory presets' numbers."""
PUBLIC_ORDER_UP_TO = {"1f2s": (16, 19), "1f3s": (18, 31), "1f10s": (18, 100)}
"""The public presets' order-up-to levels (store, factory), in units of stock before the
step's demand (the stores share one level): the defaults of the public ``main_<preset>.py``,
whose help calls them optimal. At the factory level, the public simulator's best shared
store level on 8, 10, ..., 24 is 18 on 1f3s and 1f10s but 14 on 1f2s
(``reports/reference/scim-public``)."""


def _one_factory(name: str) -> Instance:
    dmax, capacity, storage, transport = (np.asarray(x, dtype=float) for x in PUBLIC[name])
    S, W = dmax.size, 1
    price = 15.0
    return Instance(
        name=name, W=W, S=S, src=np.zeros(S, dtype=int), dst=np.arange(S) + W,
        lead=np.ones(S, dtype=int), transport_cost=transport,
        production_cost=np.array([5.0]), max_production=capacity[:W].copy(),
        capacity=capacity, storage_cost=storage, dmax=dmax,
        phase=2.0 * (np.arange(S) + 1), price=price, shortage_penalty=1.5 * price,
        initial_stock=np.zeros(W + S), backlog=True)


def _two_warehouses() -> Instance:
    W, S = 2, 6
    src = np.repeat(np.arange(W), S)
    dst = np.tile(np.arange(S), W) + W
    near = (dst - W) // (S // W) == src  # stores 0-2 near warehouse 0, 3-5 near 1
    return Instance(
        name="2w6s", W=W, S=S, src=src, dst=dst,
        lead=np.where(near, 1, 2), transport_cost=np.where(near, 0.3, 0.8),
        production_cost=np.array([1.0, 1.6]), max_production=np.array([22.0, 22.0]),
        capacity=np.concatenate([[120.0, 120.0], np.full(S, 30.0)]),
        # a store's shelf costs 1/12 of the price a step: inside the public one-factory
        # presets' range (store storage 1 or 2 at price 15: 1/15 to 2/15)
        storage_cost=np.concatenate([[0.3, 0.3], np.full(S, 0.5)]),
        dmax=np.full(S, 12.0), phase=2.0 * np.tile(np.arange(S // W), W), price=6.0,
        shortage_penalty=3.0,
        initial_stock=np.concatenate([[20.0, 20.0], np.full(S, 5.0)]))


def preset(name: str) -> Instance:
    """One of :data:`PRESETS`."""
    if name == "2w6s":
        return _two_warehouses()
    if name in ("1f2s", "1f3s", "1f10s"):
        return _one_factory(name)
    raise ValueError(f"instance: {name!r} is not one of {PRESETS}")


def store_room(instance: Instance, t: int, position: np.ndarray) -> np.ndarray:
    """How many more units each store's inventory position can take now: capacity -
    position, and on a backlog instance (whose capacity binds after the demand of the step
    the shipment lands in, one step on) also the expected demand of step t + 1."""
    room = instance.capacity[instance.W:] - np.asarray(position, float)
    if instance.backlog:
        room = room + mean_demand(instance, t + 1)
    return np.maximum(room, 0.0)

