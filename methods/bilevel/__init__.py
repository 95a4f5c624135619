"""Machinery shared by the bi-level methods: the FOP as the RL policy's action decoder,
demos as inverse-problem data, and the common RL parameters and budgets.

A bi-level policy maps the state to the upper level's output, the task turns it into the
subgoal xhat (``subgoal_from_action``), and the FOP with the task's per-step data (``fop``)
and the method's ReLU terms turns xhat into the action, made exactly feasible by the
task's ``project``. The upper level is the one the task names in ``upper_level``: the
A2C-GNN (the head the task names in ``subgoal_head``: ``node``, a distribution over
nodes, by default) or SAC (a vector in [-1, 1]^d over the
task's ``features``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench import Method, Param
from bench.core import contracts
from bench.core.api import Context, Trajectory
from methods.bilevel.protocols import UPPER_LEVELS, upper_level_of
from methods.structured import FOP, Demo
from tasks.fop import nearest_feasible
from tasks.protocols import GraphTask, LabelledDemos, StructuredTask, SymmetricDemos

RL_PARAMS = {
    "hidden": Param(256, "hidden units of the GNN and its heads", low=1, stage="train"),
    "gamma": Param(0.99, "discount factor", low=0.0, high=1.0, stage="train"),
    "grad_clip": Param(5.0, "gradient-norm clipping", low=0.0, stage="train"),
    "checkpoint_window": Param(1, "A2C keeps the parameters with the best mean training "
                                  "reward over this many episodes (1: the best single "
                                  "episode, the paper's rule)", low=1, stage="train"),
}
RL_BUDGETS = {
    # the paper's appendix (reference.yaml training_budgets): A2C-GNN 10000 episodes with
    # Adam 5e-5; SAC 500 episodes with Adam 3e-4 and batch 256. At quick a SAC update on a
    # batch of 128 costs a third of one on 256, so more episodes fit in the time.
    # Inverse fits stop on deterministic budgets: fit_descents (alternating starts plus
    # hops; None: all of them), fit_max_iter (steps a descent), fit_nodes (branch-and-bound
    # nodes of scip / bigm), fit_tol (an alternating descent stops once a step lowers the
    # loss by at most this share of it). fit_time_limit is a wall-clock safety cap, far
    # above what the budget needs; a fit that reaches it is marked time_limit in the store
    # and the report.
    "smoke": {"episodes": 2, "lr": 1e-3, "sac_episodes": 2, "sac_lr": 3e-4, "sac_batch": 64,
              "fit_descents": 1, "fit_max_iter": 8, "fit_nodes": 200,
              "fit_tol": 1e-4, "fit_time_limit": 600.0},
    "quick": {"episodes": 1000, "lr": 1e-3, "sac_episodes": 200, "sac_lr": 3e-4,
              "sac_batch": 128, "fit_descents": None, "fit_max_iter": 50, "fit_nodes": 20_000,
              "fit_tol": 1e-4, "fit_time_limit": 3000.0},
    "paper": {"episodes": 10000, "lr": 5e-5, "sac_episodes": 500, "sac_lr": 3e-4,
              "sac_batch": 256, "fit_descents": None, "fit_max_iter": 50,
              "fit_nodes": 1_000_000, "fit_tol": 1e-4, "fit_time_limit": 86_400.0},
}
RL_BUDGET_STAGES = {key: "fit" for key in RL_BUDGETS["quick"] if key.startswith("fit_")}
"""The inverse fit reads the fit_ keys; the RL keys (episodes, lr, sac_*) wait for train."""
DEMO_SAMPLING = ("first", "spread")
DEMO_PARAMS = {
    "n_demos": Param(20, "expert steps used by the inverse problem", low=1),
    "demo_noise": Param(0.0, "std of Gaussian noise on each expert action, relative to "
                             "its scale (sigma ||u||_2 / sqrt(m)), projected back to "
                             "feasibility", low=0.0),
    "demo_sampling": Param("first", "which expert steps: the first n_demos, or n_demos "
                                    "spread evenly over the expert's episodes",
                           choices=DEMO_SAMPLING),
    "demo_symmetries": Param(False, "add each demo step's images under the task's "
                                    "symmetries (demo_symmetries); the paper uses the raw "
                                    "demos"),
}


def upper_level(task: Any) -> str:
    """The task's upper-level learner (:class:`UpperLevelChoice`): ``a2c-gnn`` or ``sac``."""
    return upper_level_of(task)


def a2c_episodes(task: Any, ctx: Context) -> int:
    """The A2C episodes of this profile: the task's own budget where it names one (the
    paper trains some tasks longer), else the method's."""
    own = contracts.value(task, GraphTask, "a2c_episodes")
    return int(own.get(ctx.profile, ctx.budget["episodes"]))


class FOPDecoder:
    """subgoal -> action through the FOP; a failed solve falls back to doing nothing."""

    def __init__(self, task: Any, fop: FOP) -> None:
        self.task, self.fop = task, fop

    def __call__(self, obs: Any, action: np.ndarray) -> np.ndarray:
        xhat = self.task.subgoal_from_action(obs, action)
        data = self.task.fop(obs)
        result = self.fop.solve(data, xhat)
        u = result.u if result.ok else np.zeros(data.m)
        return self.task.project(obs, u)

    def counters(self) -> dict[str, int]:
        return dict(self.fop.counters)


def make_fop(fitted: dict | None, l: float, slack_penalty: float) -> FOP:
    """The FOP with the learned terms of ``fitted`` (ReLU terms and, where the FOP learns
    them, tracking weights; none: the original FOP)."""
    if not fitted:
        return FOP(l=l, slack_penalty=slack_penalty)
    return FOP(fitted["theta"], fitted["nu"], l=l, slack_penalty=slack_penalty,
               weight=fitted.get("weight"))


def perturb(task: Any, obs: Any, u: np.ndarray, noise: float,
            rng: np.random.Generator) -> np.ndarray:
    """u + e, e ~ N(0, (noise ||u||_2 / sqrt(m))^2 I), projected back to feasibility by the
    task (u itself when ``noise`` is 0): noise relative to the action's scale."""
    u = np.asarray(u, dtype=np.float64)
    if noise <= 0:
        return u
    scale = noise * float(np.linalg.norm(u)) / np.sqrt(max(u.size, 1))
    return task.project(obs, u + rng.normal(scale=scale, size=u.shape))


def demos_from(task: Any, demos: list[Trajectory], n_demos: int, noise: float,
               rng: np.random.Generator, sampling: str = "first",
               symmetries: bool = False) -> list[Demo]:
    """``n_demos`` expert steps as inverse-problem data: the first ones (``sampling`` =
    "first") or evenly spaced over all the expert's steps ("spread", which covers the ends
    of the episodes too). With ``noise`` > 0 the actions get Gaussian noise of that std
    relative to their scale (:func:`perturb`) and are projected back to feasibility; the
    subgoal of each demo is what its (noisy) action attains, or the task's
    ``demo_subgoal(obs, u)`` where it has one (a task whose subgoal pins part of the action
    labels that part otherwise, or the inverse problem learns nothing there). With
    ``symmetries``, a task with ``demo_symmetries(obs, u) -> [(obs', u'), ...]`` (images of
    the step under symmetries of its problem) adds those images after each step, so that
    state-independent terms cannot learn a preference the symmetry rules out (a departure
    from the paper, which fits the raw demos). An action outside the FOP's own constraints
    (a conservative restriction of the expert's) is replaced by its projection."""
    steps = [(obs, u) for d in demos for obs, u in zip(d.observations, d.actions, strict=False)]
    if n_demos > len(steps):
        raise ValueError(f"n_demos: {n_demos} requested but the expert rollouts hold "
                         f"{len(steps)} steps")
    if sampling not in DEMO_SAMPLING:
        raise ValueError(f"demo_sampling: {sampling!r} is not one of {DEMO_SAMPLING}")
    if sampling == "spread":
        steps = [steps[i] for i in np.linspace(0, len(steps) - 1, n_demos).round().astype(int)]
    label = task.demo_subgoal if contracts.declares(task, LabelledDemos) else task.subgoal_of
    steps = steps[:n_demos]
    if symmetries and contracts.declares(task, SymmetricDemos):
        steps = [pair for obs, u in steps for pair in [(obs, u), *task.demo_symmetries(obs, u)]]
    out = []
    for obs, u in steps:
        u = np.asarray(u, dtype=np.float64)
        u = perturb(task, obs, u, noise, rng)
        data = task.fop(obs)
        u = nearest_feasible(data, task.subgoal_of(obs, u), u)
        out.append(Demo(data, label(obs, u), u))
    return out


def train_upper_level(task: Any, ctx: Context, fop: FOP) -> dict[str, Any]:
    """The task's upper level with the FOP as the action decoder, on the profile's budget."""
    decoder = FOPDecoder(task, fop)
    if upper_level(task) == "sac":
        from methods.rl.sac import train_sac

        trained = train_sac(task, decoder, task.subgoal_dim(), ctx.budget["sac_episodes"],
                            ctx.budget["sac_lr"], ctx["gamma"], ctx["hidden"], ctx.rng, ctx.log,
                            batch_size=ctx.budget["sac_batch"], on_episode=ctx.log_episode)
    else:
        from methods.rl.a2c_gnn import train_a2c

        trained = train_a2c(task, decoder, contracts.value(task, GraphTask, "subgoal_head"),
                            a2c_episodes(task, ctx), ctx.budget["lr"], ctx["gamma"],
                            ctx["hidden"], ctx["grad_clip"], ctx.rng, ctx.log,
                            checkpoint_window=ctx["checkpoint_window"],
                            on_episode=ctx.log_episode)
    trained["fop_counters"] = dict(fop.counters)
    return trained


def bilevel_policy(task: Any, ctx: Context, fop: FOP):
    """The trained upper level (deterministic) over the FOP."""
    decoder = FOPDecoder(task, fop)
    if upper_level(task) == "sac":
        from methods.rl.sac import SACPolicy

        return SACPolicy(task, ctx.trained, decoder, decoder.counters)
    from methods.rl.a2c_gnn import GraphPolicy, load_model

    return GraphPolicy(task, load_model(task, ctx.trained), decoder, decoder.counters)


SLACK_PARAM = Param(1e4, "cost of a unit of subgoal slack", low=0.0, stage="train")
EVALUATIONS = ("rollout", "held-out")
EVALUATION_PARAM = Param("rollout", "rollout: the upper level over the FOP, in closed loop; "
                                    "held-out: the FOP alone (no training) at the subgoals "
                                    "the expert's actions attain on its own evaluation "
                                    "episodes, by its distance to the expert",
                         choices=EVALUATIONS, stage="evaluate")
HELD_OUT_METRICS = {"heldout_cosine_similarity": "higher",
                    "heldout_manhattan_distance": "lower", "heldout_relative_l1": "lower"}


class HeldOutProbe:
    """The expert drives (its own evaluation episodes: states no demo holds); at each state
    the FOP decides at the subgoal the expert's action attains (its demo label), and the
    episode summary is the mean distance of that decision to the noise-free expert's:
    cosine similarity, Manhattan distance and ||u_FOP - u_E||_1 / ||u_E||_1."""

    def __init__(self, task: Any, fop: FOP) -> None:
        self.task, self.fop, self.expert = task, fop, task.expert()
        self.counters = {"fop_failures": 0}
        self._rows: list[tuple[float, float, float]] = []

    def reset(self, seed: int | None) -> None:
        if hasattr(self.expert, "reset"):
            self.expert.reset(seed)
        self._rows = []

    def act(self, obs: Any) -> np.ndarray:
        from bench.core.distances import cosine_similarity, manhattan_distance

        u = np.asarray(self.expert.act(obs), dtype=np.float64)
        data = self.task.fop(obs)
        u_e = nearest_feasible(data, self.task.subgoal_of(obs, u), u)
        label = (self.task.demo_subgoal if contracts.declares(self.task, LabelledDemos)
                 else self.task.subgoal_of)(obs, u_e)
        result = self.fop.solve(data, label)
        if not result.ok:
            self.counters["fop_failures"] += 1
        u_f = result.u if result.ok else np.zeros(data.m)
        self._rows.append((cosine_similarity(u_f, u_e), manhattan_distance(u_f, u_e),
                           manhattan_distance(u_f, u_e) / max(np.abs(u_e).sum(), 1e-9)))
        return u

    def episode_summary(self) -> dict[str, float]:
        rows = np.asarray(self._rows, dtype=np.float64).reshape(-1, 3)
        means = rows.mean(0) if len(rows) else np.full(3, np.nan)
        return dict(zip(HELD_OUT_METRICS, means.tolist(), strict=True))


class BilevelMethod(Method):
    """A bi-level method: needs :class:`StructuredTask` and the protocols of the upper
    level the task declares. With ``evaluation: held-out`` it trains nothing and evaluates
    its FOP alone (:class:`HeldOutProbe`)."""

    requires = (StructuredTask,)
    metrics = {**HELD_OUT_METRICS, "fit.solve_time_s": "lower", "fit.loss": "lower",
               "fit.eps0": "lower"}

    @classmethod
    def stages_for(cls, params):
        if params.get("evaluation", "rollout") == "held-out":
            return tuple(s for s in cls.stages() if s != "train")
        return cls.stages()

    def held_out(self, ctx) -> bool:
        return ctx.params.get("evaluation", "rollout") == "held-out"

    @classmethod
    def requirements(cls, task: type) -> tuple[type, ...]:
        return (*super().requirements(task), *UPPER_LEVELS[upper_level_of(task)])


class LearnedLowerLevel(BilevelMethod):
    """A bi-level method whose ``fit`` stage returns ReLU terms {theta, nu}: RL over the FOP
    with those terms, and the same FOP at evaluation."""

    @classmethod
    def demo_steps(cls, params):
        """The ``n_demos`` expert decisions its inverse problem fits."""
        return int(params.get("n_demos", DEMO_PARAMS["n_demos"].default))

    @classmethod
    def outputs(cls, fitted: Any, trained: Any) -> dict[str, Any]:
        """The learned lower level: ReLU terms ``theta`` (K x m), ``nu`` (K) and, where the
        FOP learns them, the tracking weights ``weight`` (one per subgoal row)."""
        if not isinstance(fitted, dict):
            return {}
        return {"theta": fitted.get("theta"), "nu": fitted.get("nu"),
                "weight": fitted.get("weight")}

    def demos(self, task, ctx) -> list[Demo]:
        """The inverse-problem data its ``DEMO_PARAMS`` select from the expert rollouts."""
        return demos_from(task, ctx.demos, ctx["n_demos"], ctx["demo_noise"], ctx.rng,
                          ctx["demo_sampling"], ctx["demo_symmetries"])

    def train(self, task, ctx):
        return train_upper_level(task, ctx, make_fop(ctx.fitted, ctx["l"], ctx["slack_penalty"]))

    def policy(self, task, ctx):
        fop = make_fop(ctx.fitted, ctx["l"], ctx["slack_penalty"])
        if self.held_out(ctx):
            return HeldOutProbe(task, fop)
        return bilevel_policy(task, ctx, fop)
