"""AV rebalancing (autonomous mobility on demand), the paper's first case study.

Regions are graph nodes; a step's action is the passenger flows g and rebalancing flows f
on every ordered pair of regions. The upper level proposes the desired idle distribution
q_hat of a share ``subgoal_share`` (kappa) of the idle fleet: a lower bound per region. The
paper's subgoal is the distribution of the whole idle fleet (kappa = 1, the default): the
post-dispatch distribution is then fixed, and the lower level still chooses which trips to
serve, how many vehicles rebalance and along which routes. Below 1 the lower level also
places the rest of the fleet (the ``av-subgoal-share`` ablation). The lower level (the
paper's AV problem) is

    min_{f, g}  c'f - p'g + sum_k max(theta_k'[f; g] - nu_k, 0)
    s.t.        q - A(f + g) >= q_hat,   G(f + g) <= q,   f >= 0,   0 <= g <= demand,

with A the node-edge incidence (outflow minus inflow), G the outflow incidence, c the
rebalancing cost and p the net trip profit; the subgoal is softened by a penalized slack.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np

from bench import Param, Task, Trajectory, task
from bench.core.api import Expert
from bench.core.distances import cosine_similarity, manhattan_distance
from tasks.av.cities import CALIBRATED, calibration, cities, city_file
from tasks.av.env import AVEnv
from tasks.av.horizon import horizon_fop
from tasks.av.mpc import FORECASTS, MPCExpert, edge_costs, project
from tasks.av.scenario import Scenario, load_json, synthetic_city
from tasks.fop import FOPData
from tasks.protocols import (
    DirectActionTask,
    GraphTask,
    MultiStepTask,
    Oracle,
    ServeOnlyTask,
    StructuredTask,
)

FEATURE_STEPS = 3
SUBGOAL_FORMS = ("joint", "matched", "available")
"""What the AV subgoal places (the ``subgoal_form`` parameter, :meth:`AV.fop`)."""
UNCALIBRATED = {"demand_ratio": 1.0, "start_hour": 19, "step_minutes": 4.0,
                "cost_per_minute": 0.5}
"""The values of the calibrated parameters for the synthetic city and a file by path."""


@functools.lru_cache(maxsize=16)
def _scenario(source: str, start_hour: int, step_minutes: float, demand_ratio: float,
              steps: int, lookahead: int, rows: int, cols: int, fleet: int,
              trips_per_step: float, imbalance: float, city_seed: int,
              dynamics: str) -> Scenario:
    if source == "synthetic":
        if dynamics != "amod":
            raise ValueError("dynamics: the synthetic city has the amod dynamics only (dvr "
                             "is the public DVR env's, for its city files)")
        return synthetic_city(rows, cols, steps, step_minutes, fleet, trips_per_step, imbalance,
                              city_seed, lookahead)
    return load_json(source, start_hour, step_minutes, demand_ratio, steps, lookahead,
                     dynamics)


@task
class AV(Task, Expert, Oracle, StructuredTask, GraphTask, MultiStepTask, DirectActionTask,
         ServeOnlyTask):
    """AV rebalancing on a seeded synthetic city or a public AMoD scenario file."""

    name = "av"
    parameters = {
        "scenario": Param("synthetic", "'synthetic', a public city's name (tasks/av/"
                                       "cities.yaml) or the path of an AMoD scenario file"),
        "start_hour": Param(None, "scenario file: the hour the episode starts (None: the "
                                  "city's calibration, else 19)", type=int, low=0, high=23),
        "step_minutes": Param(None, "minutes per step (None: the city's calibration, else 4)",
                              type=float, low=0.5),
        "demand_ratio": Param(None, "scenario file: scale of the demand rates (None: the "
                                    "city's calibration, else 1)", type=float, low=0.0),
        "steps": Param(20, "steps per episode", low=1),
        "cost_per_minute": Param(None, "operating and rebalancing cost per vehicle minute "
                                       "(None: the city's calibration, else 0.5)",
                                 type=float, low=0.0),
        "mpc_horizon": Param(10, "look-ahead of the expert MPC (steps)", low=1),
        "grid_rows": Param(3, "synthetic city: rows of regions", low=1),
        "grid_cols": Param(4, "synthetic city: columns of regions", low=2),
        "fleet": Param(240, "synthetic city: vehicles", low=1),
        "trips_per_step": Param(60.0, "synthetic city: mean trip requests per step", low=0.0),
        "imbalance": Param(0.8, "synthetic city: share of west-to-east commuting demand",
                           low=0.0, high=1.0),
        "city_seed": Param(0, "synthetic city: seed of the region weights", low=0),
        "dynamics": Param("amod", "scenario file: amod (any pair of regions, a vehicle idle "
                                  "when its trip ends) or dvr (the public DVR env's: "
                                  "neighbours only, idle one step later, fleet // n a "
                                  "region)", choices=("amod", "dvr")),
        "subgoal_form": Param("joint", "what the subgoal places: joint (the paper's program "
                                       "(eq:reb): the idle distribution after trips and "
                                       "moves, the FOP choosing both); matched (the public "
                                       "AMoD code's: trips matched first by the matching "
                                       "LP, then the moves place the idle vehicles left); "
                                       "available (as matched, counting the vehicles that "
                                       "become idle at the next step too; they cannot move "
                                       "now, so a subgoal below a region's arrivals is met "
                                       "with slack)",
                              choices=SUBGOAL_FORMS),
        "subgoal_share": Param(1.0, "share kappa of the idle fleet the subgoal places (1, "
                                    "the paper's: the whole post-dispatch distribution)",
                               low=1e-6, high=1.0),
        "demo_expert": Param("realized", "what the expert MPC plans on (its demos, the "
                                         "held-out probe and distance_to_expert): the "
                                         "episode's realized demand (the paper's MPC, the "
                                         "oracle's) or the expected rates; mpc-oracle always "
                                         "plans on the realized demand",
                             choices=FORECASTS),
        "distance_to_expert": Param(False, "also compare each step's rebalancing flows with "
                                           "the expert's (cosine, Manhattan)"),
    }
    test_params = {"steps": 4, "grid_rows": 2, "grid_cols": 2, "fleet": 40,
                   "trips_per_step": 12.0, "mpc_horizon": 3}
    metrics = {"reward": "higher", "served_demand": "higher", "rebalancing_cost": "lower",
               "cosine_similarity": "higher", "manhattan_distance": "lower"}
    optional_metrics = ("cosine_similarity", "manhattan_distance")
    observation = "dict"

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        p = self.params
        source = p["scenario"]
        defaults = dict(UNCALIBRATED)
        if source in cities():
            defaults.update(calibration(source))
            source = str(city_file(source))
        elif source != "synthetic" and not Path(source).is_file():
            raise ValueError(f"scenario: {source!r} is no file and no city "
                             f"({', '.join(sorted(cities()))}; or use 'synthetic')")
        for name in CALIBRATED:  # the values in force, as the env and the expert see them
            if p[name] is None:
                p[name] = type(UNCALIBRATED[name])(defaults[name])
        self.scenario = _scenario(source, p["start_hour"], p["step_minutes"],
                                  p["demand_ratio"], p["steps"], p["mpc_horizon"],
                                  p["grid_rows"], p["grid_cols"], p["fleet"],
                                  p["trips_per_step"], p["imbalance"], p["city_seed"],
                                  p["dynamics"])
        n = self.scenario.n
        self.n, self.E = n, n * n
        out = np.zeros((n, self.E))
        out[np.repeat(np.arange(n), n), np.arange(self.E)] = 1.0
        inc = np.zeros((n, self.E))
        inc[np.tile(np.arange(n), n), np.arange(self.E)] = 1.0
        self.A = out - inc  # outflow minus inflow
        self.out = out
        self.G2 = np.hstack([out, out])  # outflow of [f; g]
        self.B2 = -np.hstack([self.A, self.A])  # q + B2 u = the idle distribution after
        self.Bf = -np.hstack([self.A, np.zeros_like(self.A)])  # the moves' net inflow
        self.self_loops = np.arange(n) * (n + 1)
        self.moves = self.scenario.moves
        self.blocked = np.flatnonzero(~self.moves.ravel())  # rebalancing moves that do not exist
        self.scale = max(1.0, self.scenario.fleet / n)
        self.demand_scale = max(1.0, float(self.scenario.rate.max()))
        self.price_scale = max(1.0, float(self.scenario.price.max()))

    # -- the harness interface ------------------------------------------------------------
    def make_env(self, seed: int) -> AVEnv:
        return AVEnv(self.scenario, self.params["steps"], self.params["cost_per_minute"])

    def expert(self) -> MPCExpert:
        """The MPC whose demos the inverse problem fits (``demo_expert``: its forecast)."""
        return MPCExpert(self.scenario, self.params["mpc_horizon"],
                         self.params["cost_per_minute"], self.params["demo_expert"])

    def oracle(self) -> MPCExpert:
        """The MPC with the episode's realized demand: the oracle row, whatever the demos'
        expert knows."""
        return MPCExpert(self.scenario, self.params["mpc_horizon"],
                         self.params["cost_per_minute"])

    def episode_metrics(self, trajectory: Trajectory) -> dict[str, float]:
        """Reward and served demand over the episode; the cost terms; and, with
        ``distance_to_expert``, the mean per step of the cosine similarity and Manhattan
        distance between the rebalancing flows and the expert's at the same state."""
        infos = trajectory.infos
        out = {
            "reward": trajectory.total_reward,
            "served_demand": float(sum(i["served_demand"] for i in infos)),
            "rebalancing_cost": float(sum(i["rebalancing_cost"] for i in infos)),
            "revenue": float(sum(i["revenue"] for i in infos)),
            "rebalanced": float(sum(i["rebalanced"] for i in infos)),
        }
        if self.params["distance_to_expert"]:
            expert = self.expert()
            expert.reset(trajectory.seed)
            cos, man = [], []
            for obs, u in zip(trajectory.observations, trajectory.actions, strict=False):
                f_e = expert.act(obs)[: self.E]
                f = np.asarray(u, float)[: self.E]
                if f.any() or f_e.any():
                    cos.append(cosine_similarity(f, f_e))
                man.append(manhattan_distance(f, f_e))
            out["cosine_similarity"] = float(np.mean(cos)) if cos else 1.0
            out["manhattan_distance"] = float(np.mean(man))
        return out

    def record(self, trajectory: Trajectory) -> dict[str, np.ndarray]:
        idle = np.stack([o["idle"] for o in trajectory.observations])
        transit = np.stack([o["arrivals"].sum(0) for o in trajectory.observations])
        flows = np.stack([np.asarray(u, float) for u in trajectory.actions])
        return {"idle": idle, "in_transit": transit, "rebalancing": flows[:, : self.E],
                "passenger": flows[:, self.E:], "reward": np.asarray(trajectory.rewards)}

    # -- structured lower level -------------------------------------------------------------
    def fop(self, obs: dict) -> FOPData:
        """The AV lower level at this state, without the learned terms: the paper's
        (``subgoal_form`` joint), or with the trips fixed at the matching LP's and the
        subgoal rows on the moves alone."""
        t = int(round(float(obs["t"][0])))
        reb, profit = edge_costs(self.scenario, t, self.params["cost_per_minute"])
        idle = np.asarray(obs["idle"], dtype=np.float64)
        lb = np.zeros(2 * self.E)
        ub = np.concatenate([np.full(self.E, np.inf), np.asarray(obs["demand"]).ravel()])
        ub[self.blocked] = 0.0
        a, B = self._subgoal_rows(obs)
        if self.params["subgoal_form"] != "joint":
            lb[self.E:] = ub[self.E:] = self.matched(obs)
        return FOPData(c=np.concatenate([reb, -profit]), B=B, a=a,
                       relation="ge", H=self.G2, b=idle, lb=lb, ub=ub,
                       names={"f": slice(0, self.E), "g": slice(self.E, 2 * self.E)})

    def matched(self, obs: dict) -> np.ndarray:
        """The trips g of the matching LP at this state (:meth:`serve_only`), which the
        matched and available subgoal forms fix before the moves are chosen."""
        return self.serve_only(obs)[self.E:]

    def _subgoal_rows(self, obs: dict) -> tuple[np.ndarray, np.ndarray]:
        """(a, B) of the subgoal rows a + B u >= q_hat: joint, the idle vehicles and every
        flow; matched, the idle vehicles left after the matched trips and the moves alone;
        available, those plus the vehicles that become idle at the next step."""
        idle = np.asarray(obs["idle"], dtype=np.float64)
        form = self.params["subgoal_form"]
        if form == "joint":
            return idle, self.B2
        left = idle - self.out @ self.matched(obs)
        if form == "available":
            left = left + np.asarray(obs["arrivals"], dtype=np.float64)[0]
        return left, self.Bf

    def horizon_fop(self, obs: dict, horizon: int) -> tuple[FOPData, tuple]:
        """The lower level over ``horizon`` steps, condensed to the flows, and the state
        after its last step (:mod:`tasks.av.horizon`)."""
        return horizon_fop(self, obs, horizon)

    def subgoal_of(self, obs: dict, u: np.ndarray) -> np.ndarray:
        """The subgoal an action attains: kappa (a + B u), the share kappa of the
        distribution the flows lead to in the subgoal form's terms (joint: q - A(f + g); a
        lower bound the action satisfies). The matched forms read the action's moves, each
        region's scaled to the vehicles the matched trips leave it (an expert that served
        other trips labels the moves it made)."""
        a, B = self._subgoal_rows(obs)
        u = np.asarray(u, float)
        if self.params["subgoal_form"] != "joint":  # the moves, within the vehicles left
            f = u[: self.E]
            left = np.asarray(obs["idle"], float) - self.out @ self.matched(obs)
            sent = self.out @ f
            ratio = np.where(sent > left, np.maximum(left, 0.0) / np.maximum(sent, 1e-12), 1.0)
            u = np.concatenate([f * ratio[np.repeat(np.arange(self.n), self.n)],
                                np.zeros(self.E)])
        return self.params["subgoal_share"] * np.maximum(a + B @ u, 0.0)

    def subgoal_from_action(self, obs: dict, rho: np.ndarray) -> np.ndarray:
        """q_hat = kappa * rho * (the vehicles the subgoal places: the idle ones, or for
        the matched forms those left after the trips, plus the next step's arrivals for
        available), rho a distribution over regions."""
        share = self.params["subgoal_share"]
        a, _ = self._subgoal_rows(obs)
        return share * np.asarray(rho, float) * float(np.sum(a))

    def project(self, obs: dict, u: np.ndarray) -> np.ndarray:
        """A feasible action near u (clip to the bounds, scale outflows to idle vehicles)."""
        return project(u, obs, self.n, self.moves)

    def serve_only(self, obs: dict) -> np.ndarray:
        """The matching LP without rebalancing, max sum_ij profit_ij g_ij over 0 <= g <=
        demand with each origin's trips within its idle vehicles and f = 0: it splits by
        origin, and each origin serves its most profitable requests first (exact for one
        capacity row of unit weights), never one that loses money."""
        t = int(round(float(obs["t"][0])))
        _, profit = edge_costs(self.scenario, t, self.params["cost_per_minute"])
        demand = np.asarray(obs["demand"], dtype=np.float64).reshape(self.n, self.n)
        profit = profit.reshape(self.n, self.n)
        g = np.zeros((self.n, self.n))
        for i, idle in enumerate(np.asarray(obs["idle"], dtype=np.float64)):
            left = idle
            for j in np.argsort(-profit[i], kind="stable"):
                if left <= 0 or profit[i, j] <= 0:
                    break
                g[i, j] = min(demand[i, j], left)
                left -= g[i, j]
        return project(np.concatenate([np.zeros(self.E), g.ravel()]), obs, self.n, self.moves)

    def direct_action(self, obs: dict, shares: np.ndarray) -> np.ndarray:
        """Flows from each region's split of its idle vehicles over [trips to j (n),
        moves to j (n), stay]; trips beyond the demand stay. Feasible by construction."""
        shares = np.asarray(shares, float).reshape(self.n, 2 * self.n + 1)
        idle = np.asarray(obs["idle"], float)[:, None]
        g = np.minimum(shares[:, : self.n] * idle, np.asarray(obs["demand"], float))
        f = shares[:, self.n: 2 * self.n] * idle * self.moves  # no move: the vehicles stay
        return np.concatenate([f.ravel(), g.ravel()])

    def direct_options(self) -> int:
        """Options per node of :meth:`direct_action`."""
        return 2 * self.n + 1

    def graph(self, obs: dict) -> dict[str, np.ndarray]:
        """Node features, message-passing edges and pair features for graph networks.

        Node features: idle and arriving vehicles (next steps), requests out of and into
        the region now and expected over the next steps, and the time. Pair features:
        requests, net profit and rebalancing cost of (i, j).
        """
        sc, n = self.scenario, self.n
        t = int(round(float(obs["t"][0])))
        demand = np.asarray(obs["demand"], float)
        arr = np.asarray(obs["arrivals"], float)[:FEATURE_STEPS]
        arr = np.vstack([arr, np.zeros((FEATURE_STEPS - arr.shape[0], n))])
        future = sc.rate[t + 1: t + 1 + FEATURE_STEPS].sum(0) if t + 1 < sc.horizon else \
            np.zeros((n, n))
        x = np.column_stack([
            np.asarray(obs["idle"], float) / self.scale, arr.T / self.scale,
            demand.sum(1) / self.demand_scale / n, demand.sum(0) / self.demand_scale / n,
            future.sum(1) / self.demand_scale / n, future.sum(0) / self.demand_scale / n,
            np.full(n, t / max(1, self.params["steps"])),
        ]).astype(np.float32)
        reb, profit = edge_costs(sc, t, self.params["cost_per_minute"])
        pair = np.stack([demand / self.demand_scale, profit.reshape(n, n) / self.price_scale,
                         reb.reshape(n, n) / self.price_scale], axis=-1).astype(np.float32)
        edges = [(a, b) for a, b in sc.adjacency] + [(b, a) for a, b in sc.adjacency]
        edges += [(i, i) for i in range(n)]
        return {"x": x, "edge_index": np.asarray(edges, dtype=np.int64).T, "pair": pair}

    @classmethod
    def report_data(cls, runs: Any, exp_dir: Any) -> dict[str, Any]:
        """The frames of the task's own figures, read from the store
        (:func:`tasks.av.figures.report_data`)."""
        from tasks.av.figures import report_data

        return report_data(runs, exp_dir)

    @classmethod
    def report_figures(cls, data: dict[str, Any], out_dir: Any) -> list[tuple[str, Any]]:
        """The task's own figures, drawn from ``data`` alone
        (:func:`tasks.av.figures.report_figures`)."""
        from tasks.av.figures import report_figures

        return report_figures(data, out_dir)

    @classmethod
    def merged_report_data(cls, runs: Any, experiment: dict[str, Any],
                           described: dict[Any, dict[str, str]]) -> dict[str, Any]:
        """The gap closed by city on the whole of a grid run city by city
        (:func:`tasks.av.figures.merged_report_data`)."""
        from tasks.av.figures import merged_report_data

        return merged_report_data(runs, experiment, described)
