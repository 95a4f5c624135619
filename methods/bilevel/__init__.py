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

from bench import Method, Param, contracts
from bench.api import Context, Trajectory
from methods.bilevel.protocols import (
    UPPER_LEVELS,
    LabelledDemos,
    StructuredTask,
    SymmetricDemos,
    upper_level_of,
)
from methods.rl.a2c_gnn import GraphPolicy, GraphTask, load_model, train_a2c
from methods.structured import FOP, Demo, FOPData
from methods.structured.data import nearest_feasible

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
    # nodes of scip / bigm). fit_time_limit is a wall-clock safety cap, far above what the
    # budget needs; a fit that reaches it is marked time_limit in the store and the report.
    "smoke": {"episodes": 2, "lr": 1e-3, "sac_episodes": 2, "sac_lr": 3e-4, "sac_batch": 64,
              "fit_descents": 1, "fit_max_iter": 8, "fit_nodes": 200,
              "fit_time_limit": 600.0},
    "quick": {"episodes": 1000, "lr": 1e-3, "sac_episodes": 200, "sac_lr": 3e-4,
              "sac_batch": 128, "fit_descents": None, "fit_max_iter": 50, "fit_nodes": 20_000,
              "fit_time_limit": 3000.0},
    "paper": {"episodes": 10000, "lr": 5e-5, "sac_episodes": 500, "sac_lr": 3e-4,
              "sac_batch": 256, "fit_descents": None, "fit_max_iter": 50,
              "fit_nodes": 1_000_000, "fit_time_limit": 86_400.0},
}
DEMO_SAMPLING = ("first", "spread")
DEMO_PARAMS = {
    "n_demos": Param(20, "expert steps used by the inverse problem", low=1),
    "demo_noise": Param(0.0, "std of Gaussian noise on the expert's actions", low=0.0),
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
        data = FOPData(**self.task.fop(obs))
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


def demos_from(task: Any, demos: list[Trajectory], n_demos: int, noise: float,
               rng: np.random.Generator, sampling: str = "first",
               symmetries: bool = False) -> list[Demo]:
    """``n_demos`` expert steps as inverse-problem data: the first ones (``sampling`` =
    "first") or evenly spaced over all the expert's steps ("spread", which covers the ends
    of the episodes too). With ``noise`` > 0 the actions get Gaussian noise of that std and
    are projected back to feasibility; the subgoal of each demo is what its (noisy) action
    attains, or the task's ``demo_subgoal(obs, u)`` where it has one (a task whose subgoal
    pins part of the action labels that part otherwise, or the inverse problem learns
    nothing there). With ``symmetries``, a task with ``demo_symmetries(obs, u) ->
    [(obs', u'), ...]`` (images of the step under symmetries of its problem) adds those
    images after each step, so that state-independent terms cannot learn a preference the
    symmetry rules out (a departure from the paper, which fits the raw demos). An action
    outside the FOP's own constraints (a conservative restriction of the expert's) is
    replaced by its projection."""
    steps = [(obs, u) for d in demos for obs, u in zip(d.observations, d.actions, strict=False)]
    if n_demos > len(steps):
        raise ValueError(f"n_demos: {n_demos} requested but the expert rollouts hold "
                         f"{len(steps)} steps")
    if sampling not in DEMO_SAMPLING:
        raise ValueError(f"demo_sampling: {sampling!r} is not one of {DEMO_SAMPLING}")
    if sampling == "spread":
        steps = [steps[i] for i in np.linspace(0, len(steps) - 1, n_demos).round().astype(int)]
    label = task.demo_subgoal if isinstance(task, LabelledDemos) else task.subgoal_of
    steps = steps[:n_demos]
    if symmetries and isinstance(task, SymmetricDemos):
        steps = [pair for obs, u in steps for pair in [(obs, u), *task.demo_symmetries(obs, u)]]
    out = []
    for obs, u in steps:
        u = np.asarray(u, dtype=np.float64)
        if noise > 0:
            u = task.project(obs, u + rng.normal(scale=noise, size=u.shape))
        data = FOPData(**task.fop(obs))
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
    return GraphPolicy(task, load_model(task, ctx.trained), decoder, decoder.counters)


SLACK_PARAM = Param(1e4, "cost of a unit of subgoal slack", low=0.0, stage="train")


class BilevelMethod(Method):
    """A bi-level method: needs :class:`StructuredTask` and the protocols of the upper
    level the task declares."""

    requires = (StructuredTask,)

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

    @staticmethod
    def record_fit(ctx: Context, result: Any, demos: list[Demo]) -> None:
        """Record the fit's diagnostics (``fit.<name>`` columns of the runs table) and a
        wall-clock cap that truncated it."""
        from methods.structured.inverse import diagnostics

        for name, value in diagnostics(result, demos, ctx["l"]).items():
            ctx.record(name, value)
        if result.time_capped:
            ctx.hit_time_limit(f"the inverse fit reached its wall-clock safety cap of "
                               f"{ctx.budget['fit_time_limit']:g} s: {result.message}")

    def demos(self, task, ctx) -> list[Demo]:
        """The inverse-problem data its ``DEMO_PARAMS`` select from the expert rollouts."""
        return demos_from(task, ctx.demos, ctx["n_demos"], ctx["demo_noise"], ctx.rng,
                          ctx["demo_sampling"], ctx["demo_symmetries"])

    def train(self, task, ctx):
        return train_upper_level(task, ctx, make_fop(ctx.fitted, ctx["l"], ctx["slack_penalty"]))

    def policy(self, task, ctx):
        return bilevel_policy(task, ctx, make_fop(ctx.fitted, ctx["l"], ctx["slack_penalty"]))
