"""Supply chain inventory management (SCIM), the paper's second case study.

Warehouses order (produce) and ship to stores that sell to seasonal demand. The upper level
proposes the desired inventory position q_hat of every store and the desired order w_hat
of every warehouse; the lower level (the paper's SCIM problem, appendix C: the subgoal as a
relaxed constraint whose violation eps is priced rho |eps|) is

    min_{f, w}  m_T'f + m_O'w + sum_j rho_f |pos_j + (A_in f)_j - q_hat_j|
                + sum_i rho_w |w_i - w_hat_i| + sum_k max(theta_k'[f; w] - nu_k, 0)
    s.t.        A_out f <= stock_W,   pos + A_in f <= c_S,
                stock_W - A_out f + w <= c_W,   f >= 0,   0 <= w <= w_max,

with pos_j = (stock_j - d_j)^+ + (units in transit to j), A_out / A_in the incidence of the
warehouse-to-store edges; m_T, m_O the transport and production costs. The ReLU terms act
on f and on w (the paper's theta and beta terms, stacked). As in the paper the weights rho
are estimated with them by inverse optimization (``tracking_weights``: learned), from the
prior rho_store / rho_order; ``tracking``: squared prices eps^2 instead.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from bench import Param, Task, Trajectory, task
from bench.core.api import Expert
from tasks.fop import FOPData
from tasks.protocols import (
    DirectActionTask,
    GraphTask,
    LabelledDemos,
    OrderUpToTask,
    StructuredTask,
)
from tasks.scim.env import SCIMEnv, after_demand
from tasks.scim.instance import DYNAMICS, PRESETS, mean_demand, preset, store_room
from tasks.scim.mpc import MPCExpert, project

FORECAST_STEPS = 3


def sigmoid(z: np.ndarray) -> np.ndarray:
    """1 / (1 + exp(-z)), clipped against overflow."""
    return 1.0 / (1.0 + np.exp(-np.clip(z, -30.0, 30.0)))


@task
class SCIM(Task, Expert, StructuredTask, GraphTask, DirectActionTask, OrderUpToTask, LabelledDemos):
    """Multi-warehouse inventory management with an LP MPC expert (HiGHS)."""

    name = "scim"
    subgoal_head = "mixed"
    direct_head = "mixed"
    a2c_episodes = {"paper": 20000}
    """The paper's A2C budget for this task (reference.yaml training_budgets.scim)."""
    parameters = {
        "instance": Param("2w6s", "network preset", choices=PRESETS),
        "steps": Param(30, "steps per episode", low=1),
        "dynamics": Param("paper", "how an episode ends: paper (after its steps, the "
                                   "paper's 30-step episodes) or public (the public env's "
                                   "loop: one more step with no demand, t = 0..steps)",
                          choices=DYNAMICS),
        "mpc_horizon": Param(10, "look-ahead of the expert MPC (steps)", low=1),
        "tracking": Param("l1", "FOP: the price of a missed subgoal: rho |eps| (l1, the "
                                "paper's) or rho eps^2 (squared)", choices=("l1", "squared")),
        "tracking_weights": Param("learned", "FOP: rho estimated with the ReLU terms by the "
                                             "inverse problem from the prior rho_store / "
                                             "rho_order (learned, the paper's), or fixed "
                                             "at the prior", choices=("learned", "fixed")),
        "rho_store": Param(None, "FOP: weight rho_f of the store inventory tracking (None: "
                                 "the unit price under l1, 0.2 under squared)",
                           type=float, low=0.0),
        "cover": Param(2.0, "steps of forecast demand a store's subgoal asks for at uniform "
                            "shares", low=0.0),
        "rho_order": Param(None, "FOP: weight rho_w of the order tracking (None: as "
                                 "rho_store's default)", type=float, low=0.0),
        "store_storage_cost": Param(None, "cost per unit on a store's shelf at the end of a "
                                          "step (None: the preset's)", type=float, low=0.0),
        "demo_orders": Param("attained", "the order subgoal the demos are labelled with: "
                                         "the expert's own orders (attained, the paper's: "
                                         "a demo's subgoal is what its action attains) or "
                                         "the upper level's neutral one (the expected "
                                         "orders)", choices=("attained", "neutral")),
    }
    test_params = {"steps": 6, "mpc_horizon": 4, "instance": "1f2s"}
    metrics = {"reward": "higher", "served_demand": "higher", "lost_sales": "lower",
               "production_cost": "lower", "transport_cost": "lower", "storage_cost": "lower"}
    observation = "dict"

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        inst = preset(self.params["instance"])
        if self.params["store_storage_cost"] is not None:
            cost = inst.storage_cost.copy()
            cost[inst.W:] = self.params["store_storage_cost"]
            inst = dataclasses.replace(inst, storage_cost=cost)
        self.inst = inst
        W, S, E = inst.W, inst.S, inst.E
        self.W, self.S, self.E, self.n = W, S, E, inst.n
        self.out_inc, self.in_inc = inst.out_incidence(), inst.in_incidence()
        self.B = np.block([[self.in_inc, np.zeros((S, W))], [np.zeros((W, E)), np.eye(W)]])
        self.H = np.block([[self.out_inc, np.zeros((W, W))],
                           [self.in_inc, np.zeros((S, W))],
                           [-self.out_inc, np.eye(W)]])
        self.scale = float(inst.capacity.max())
        self.cost_order = np.argsort(inst.transport_cost, kind="stable")

    # -- the harness interface ------------------------------------------------------------
    def make_env(self, seed: int) -> SCIMEnv:
        return SCIMEnv(self.inst, self.params["steps"], self.params["mpc_horizon"],
                       self.params["dynamics"])

    def expert(self) -> MPCExpert:
        return MPCExpert(self.inst, self.params["mpc_horizon"], self.params["steps"],
                         self.params["dynamics"])

    def episode_metrics(self, trajectory: Trajectory) -> dict[str, float]:
        """Reward, units sold (served demand), lost sales and the cost terms."""
        infos = trajectory.infos
        total = lambda key: float(sum(i[key] for i in infos))  # noqa: E731
        return {"reward": trajectory.total_reward, "served_demand": total("served_demand"),
                "lost_sales": total("demand") - total("served_demand"),
                "production_cost": total("production_cost"),
                "transport_cost": total("transport_cost"),
                "storage_cost": total("storage_cost")}

    def record(self, trajectory: Trajectory) -> dict[str, np.ndarray]:
        stock = np.stack([o["stock"] for o in trajectory.observations])
        u = np.stack([np.asarray(a, float) for a in trajectory.actions])
        return {"stock": stock, "shipments": u[:, : self.E], "orders": u[:, self.E:],
                "reward": np.asarray(trajectory.rewards)}

    # -- structured lower level -------------------------------------------------------------
    def position(self, obs: dict) -> np.ndarray:
        """Each store's inventory position before shipping: its stock after this step's
        demand ((stock - d)^+, or stock - d on a backlog instance) + in transit."""
        left = after_demand(self.inst, obs["stock"], obs["demand"])
        return left + np.asarray(obs["transit"], float)[:, self.W:].sum(0)

    def fop(self, obs: dict) -> FOPData:
        """The paper's SCIM lower level at this state, without the learned terms."""
        inst, W = self.inst, self.W
        stock = np.asarray(obs["stock"], float)
        arriving = np.asarray(obs["transit"], float)[0, :W]
        pos = self.position(obs)
        t = int(round(float(obs["t"][0])))
        b = np.concatenate([stock[:W], store_room(inst, t, pos),
                            np.maximum(inst.capacity[:W] - stock[:W] - arriving, 0.0)])
        rho_store, rho_order = self.tracking_prior()
        weight = np.concatenate([np.full(self.S, rho_store), np.full(W, rho_order)])
        return FOPData(c=np.concatenate([inst.transport_cost, inst.production_cost]),
                       B=self.B, a=np.concatenate([pos, np.zeros(W)]), relation="soft",
                       tracking=self.params["tracking"],
                       learn_weight=self.params["tracking_weights"] == "learned",
                       weight=weight, H=self.H, b=b, lb=0.0,
                       ub=np.concatenate([np.full(self.E, np.inf), inst.max_production]),
                       names={"f": slice(0, self.E), "w": slice(self.E, self.E + W)})

    def tracking_prior(self) -> tuple[float, float]:
        """(rho_f, rho_w): the given weights, else the form's default. Under l1 the unit
        price: a missed unit costs what a lost sale does, more than shipping or producing
        it, so the original FOP meets every feasible subgoal (an exact penalty); under
        squared 0.2."""
        default = self.inst.price if self.params["tracking"] == "l1" else 0.2
        return tuple(default if self.params[name] is None else float(self.params[name])
                     for name in ("rho_store", "rho_order"))

    def subgoal_of(self, obs: dict, u: np.ndarray) -> np.ndarray:
        """The subgoal an action attains: [store positions after shipping; orders]."""
        u = np.asarray(u, float)
        return np.concatenate([self.position(obs) + self.in_inc @ u[: self.E], u[self.E:]])

    def demo_subgoal(self, obs: dict, u: np.ndarray) -> np.ndarray:
        """The subgoal a demo is labelled with for the inverse problem: the store positions
        the expert's shipments attain, and the orders the expert placed (``demo_orders`` =
        attained, the paper's) or the ones the untrained upper level asks for, z = 0
        (neutral). Under the L1 tracking with estimated weights the order subgoal does not
        pin w, so the attained orders still leave the terms and the order weights to
        explain the expert's production; the neutral labels let the fit make the expert's
        orders one of many optima by lowering the order weights instead."""
        attained = self.subgoal_of(obs, u)
        if self.params["demo_orders"] == "neutral":
            return np.concatenate([attained[: self.S], self.expected_orders(obs)])
        return attained

    def expected_orders(self, obs: dict) -> np.ndarray:
        """Each warehouse's even share of the network's expected demand next step."""
        t = int(round(float(obs["t"][0])))
        return np.full(self.W, mean_demand(self.inst, t + 1).sum() / self.W)

    def forecast(self, obs: dict) -> np.ndarray:
        """Expected demand per store over the next ``FORECAST_STEPS`` steps, per step."""
        t = int(round(float(obs["t"][0])))
        return mean_demand(self.inst, np.arange(t + 1, t + 1 + FORECAST_STEPS)).mean(0)

    def subgoal_from_action(self, obs: dict, action: np.ndarray) -> np.ndarray:
        """action = [shares over the n nodes, z per node]:
        q_hat_j = n share_j * cover * (forecast demand of j) at the stores (uniform shares:
        ``cover`` steps of the forecast; the warehouses' shares scale every store down) and
        w_hat_i = 2 sigmoid(z_i) * (expected orders of i) (z = 0 orders the expected
        demand). Which warehouse ships where is the FOP's choice."""
        action = np.asarray(action, float)
        shares, z = action[: self.n], action[self.n:]
        target = self.n * shares[self.W:] * self.params["cover"] * self.forecast(obs)
        return np.concatenate([target, 2 * sigmoid(z[: self.W]) * self.expected_orders(obs)])

    def project(self, obs: dict, u: np.ndarray) -> np.ndarray:
        """A feasible action near u (see :func:`tasks.scim.mpc.project`)."""
        return project(self.inst, obs, u)

    def direct_action(self, obs: dict, action: np.ndarray) -> np.ndarray:
        """End to end: every warehouse ships share_j of its stock to store j (the
        warehouses' shares stay), and orders 2 sigmoid(z_i) * (expected orders of i); then
        projected."""
        action = np.asarray(action, float)
        shares, z = action[: self.n], action[self.n:]
        stock = np.asarray(obs["stock"], float)
        f = shares[self.inst.dst] * stock[self.inst.src]
        return self.project(obs, np.concatenate(
            [f, 2 * sigmoid(z[: self.W]) * self.expected_orders(obs)]))

    def order_up_to(self, obs: dict, store_cover: float, warehouse_cover: float) -> np.ndarray:
        """The S-type rule: ship (cheapest edges first) to bring every store's inventory
        position up to ``store_cover`` steps of its mean demand, then order to bring every
        warehouse's stock after shipping up to ``warehouse_cover`` steps of the mean
        demand it serves (the network's, split evenly over the warehouses)."""
        mean = self.inst.dmax / 2.0 + 1.0
        need = np.maximum(store_cover * mean - self.position(obs), 0.0)
        return self._ship_then_order(obs, need, warehouse_cover * mean.sum() / self.W)

    def order_up_to_levels(self, obs: dict, store_level: float, warehouse_level: float,
                           covered: float | None = None) -> np.ndarray:
        """The public presets' S-type rule in units (the public ``stype_policy.py``), on a
        one-factory instance. Every store desires ``store_level`` minus its stock before
        this step's demand and its units in transit (none below 0). When ``covered`` (the
        amount the rule compares with their sum; None: the factory's stock now) covers the
        desires, the factory ships them, else it shares its whole stock in proportion to
        them; never more than its stock. Then it orders what brings its stock after
        shipping up to ``warehouse_level``, at most its capacity. Neither is cut to a
        node's room (:meth:`project` is not applied): on a backlog instance the units above
        a capacity are discarded at the penalty, as in the public env.
        :class:`tasks.scim.stype.PublicOrderUpTo` passes the public rule's ``covered``."""
        inst, W = self.inst, self.W
        if W != 1 or self.E != self.S:
            raise ValueError(f"order_up_to_levels: the public rule has one factory with one "
                             f"edge a store; {inst.name} has {W} warehouses and {self.E} "
                             f"edges")
        stock = np.asarray(obs["stock"], float)
        held = stock[W:] + np.asarray(obs["transit"], float)[:, W:].sum(0)
        desire = np.maximum(store_level - held, 0.0)[inst.dst - W]
        have, total = max(float(stock[0]), 0.0), float(desire.sum())
        enough = have if covered is None else float(covered)
        f = desire if enough >= total or total <= 0 else desire * (have / total)
        if f.sum() > have:  # the public test passed on more than the stock
            f = f * (have / f.sum())
        w = np.clip(warehouse_level - (have - f.sum()), 0.0, inst.max_production[0])
        return np.concatenate([f, [w]])

    def _ship_then_order(self, obs: dict, need: np.ndarray, level: float) -> np.ndarray:
        """Ship each store's ``need`` along the cheapest edges first while stock lasts, then
        order up to ``level`` units at every warehouse; projected."""
        inst, W = self.inst, self.W
        need = need.copy()
        stock = np.asarray(obs["stock"], float)[:W].copy()
        f = np.zeros(self.E)
        for e in self.cost_order:
            j, i = inst.dst[e] - W, inst.src[e]
            f[e] = min(need[j], stock[i])
            need[j] -= f[e]
            stock[i] -= f[e]
        w = np.maximum(level - stock - np.asarray(obs["transit"], float)[0, :W], 0.0)
        return self.project(obs, np.concatenate([f, w]))

    def graph(self, obs: dict) -> dict[str, np.ndarray]:
        """Node features, message-passing edges and pair features for graph networks.

        Node features: warehouse flag, stock, inventory position, demand now and expected
        over the next steps (stores), capacity, production limit and cost (warehouses),
        and the time. Pair features: edge flag, transport cost and lead time. ``gaussian``
        marks the nodes whose Gaussian output is used (the warehouses' orders).
        """
        inst, W, n = self.inst, self.W, self.n
        t = int(round(float(obs["t"][0])))
        stock = np.asarray(obs["stock"], float)
        position = np.concatenate([stock[:W], self.position(obs)])
        demand = np.concatenate([np.zeros(W), np.asarray(obs["demand"], float)])
        future = np.concatenate([np.zeros(W), self.forecast(obs)])
        warehouse = np.arange(n) < W
        prod = np.zeros(n)
        prod[:W] = inst.max_production
        cost = np.zeros(n)
        cost[:W] = inst.production_cost
        x = np.column_stack([
            warehouse.astype(float), stock / self.scale, position / self.scale,
            demand / self.scale, future / self.scale, inst.capacity / self.scale,
            prod / self.scale, cost, np.full(n, t / max(1, self.params["steps"])),
        ]).astype(np.float32)
        pair = np.zeros((n, n, 3), dtype=np.float32)
        pair[inst.src, inst.dst, 0] = 1.0
        pair[inst.src, inst.dst, 1] = inst.transport_cost
        pair[inst.src, inst.dst, 2] = inst.lead / inst.max_lead
        edges = np.concatenate([np.column_stack([inst.src, inst.dst]),
                                np.column_stack([inst.dst, inst.src]),
                                np.column_stack([np.arange(n), np.arange(n)])]).T
        return {"x": x, "edge_index": edges.astype(np.int64), "pair": pair,
                "gaussian": warehouse}

    @classmethod
    def report_data(cls, runs: Any, exp_dir: Any) -> dict[str, Any]:
        """The frames of the task's own figures, read from the store
        (:func:`tasks.scim.figures.report_data`)."""
        from tasks.scim.figures import report_data

        return report_data(runs, exp_dir)

    @classmethod
    def report_figures(cls, data: dict[str, Any], out_dir: Any) -> list[tuple[str, Any]]:
        """The task's own figures, drawn from ``data`` alone
        (:func:`tasks.scim.figures.report_figures`)."""
        from tasks.scim.figures import report_figures

        return report_figures(data, out_dir)
