"""Imitation learning: a supervised regressor from the state's features to the expert's
decision, made feasible by the task's own lower level.

``target: subgoal`` (default) regresses the subgoal the expert's action attains (the task's
``demo_subgoal`` or ``subgoal_of``; in the features' frame where the task declares one,
:class:`SubgoalFrame`) and decodes it through the original FOP, the
behaviour-cloning recipe of the offline-RL AMoD work; ``target: action`` regresses the action
and projects it onto the feasible set. Models (scikit-learn estimators, inputs and outputs
standardized): ``knn`` (KNeighborsRegressor), ``forest`` (RandomForestRegressor) and ``mlp``
(a torch MLP with the scikit-learn API). Each episode counts how far the projection moved
the decoded action (``projection_shift``, L1) and the FOP's failures.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench import Method, Param, method
from bench.core import contracts
from methods.structured import FOP
from tasks.protocols import (
    FeatureTask,
    GraphTask,
    LabelledDemos,
    ProjectedAction,
    StructuredTask,
    SubgoalFrame,
)

MODELS = ("knn", "forest", "mlp")
TARGETS = ("subgoal", "action")


def state_features(task: Any, obs: Any) -> np.ndarray:
    """What the upper level sees: the task's feature vector, its graph's node features
    (flattened per node), or the observation itself."""
    if contracts.declares(task, FeatureTask):
        return np.asarray(task.features(obs), dtype=np.float64).ravel()
    if contracts.implements(task, GraphTask):
        return np.asarray(task.graph(obs)["x"], dtype=np.float64).ravel()
    return np.asarray(obs, dtype=np.float64).ravel()


def regression_target(task: Any, obs: Any, s: np.ndarray) -> np.ndarray:
    """The subgoal as regressed: in the task's :class:`SubgoalFrame` where it has one."""
    s = np.asarray(s, dtype=np.float64).ravel()
    return np.asarray(task.subgoal_to_frame(obs, s), float) \
        if contracts.declares(task, SubgoalFrame) else s


def decoded_subgoal(task: Any, obs: Any, y: np.ndarray) -> np.ndarray:
    """The inverse of :func:`regression_target`: a predicted target back to the subgoal."""
    y = np.atleast_1d(np.asarray(y, dtype=np.float64))
    return np.asarray(task.subgoal_from_frame(obs, y), float) \
        if contracts.declares(task, SubgoalFrame) else y


class ImitationPolicy:
    """Predict, decode (FOP or projection), count the projection's shift."""

    def __init__(self, task: Any, model: Any, target: str, stability: float) -> None:
        self.task, self.model, self.target = task, model, target
        self.fop = FOP(l=stability)
        self.counters = {"projection_shift": 0.0, "fop_failures": 0}

    def act(self, obs: Any) -> np.ndarray:
        y = self.model.predict(state_features(self.task, obs)[None, :])[0]
        if self.target == "subgoal":
            data = self.task.fop(obs)
            result = self.fop.solve(data, decoded_subgoal(self.task, obs, y))
            if not result.ok:
                self.counters["fop_failures"] += 1
            u = result.u if result.ok else np.zeros(data.m)
        else:
            u = np.asarray(y, dtype=np.float64)
        feasible = self.task.project(obs, u)
        self.counters["projection_shift"] += float(np.abs(feasible - u).sum())
        return feasible


@method
class Imitation(Method):
    """Supervised imitation of ``n_demos`` expert decisions (the first ones of the expert's
    rollouts; raise ``settings.demo_episodes`` for more)."""

    name = "imitation"
    needs_demos = True
    requires = (ProjectedAction,)
    parameters = {
        "model": Param("forest", "regressor: knn, forest or mlp", choices=MODELS),
        "target": Param("subgoal", "what is regressed: the subgoal the expert attains "
                                   "(decoded by the original FOP) or the action (projected)",
                        choices=TARGETS),
        "n_demos": Param(100, "expert decisions (steps) fitted", low=1),
        "neighbours": Param(5, "kNN: neighbours averaged", low=1),
        "trees": Param(100, "forest: trees", low=1),
        "hidden": Param(64, "MLP: units per hidden layer", low=1),
        "epochs": Param(300, "MLP: full-batch Adam steps", low=1),
        "lr": Param(1e-3, "MLP: Adam learning rate", low=0.0),
        "l": Param(0.01, "stability weight l ||u||^2 of the decoding FOP", low=0.0),
    }
    test_params = {"n_demos": 6, "trees": 5, "epochs": 20}

    @classmethod
    def demo_steps(cls, params):
        return int(params.get("n_demos", cls.parameters["n_demos"].default))

    def fit(self, task, ctx):
        if ctx["target"] == "subgoal" and not contracts.implements(task, StructuredTask):
            raise ValueError(f"target: 'subgoal' needs a task that declares "
                             f"{contracts.where(StructuredTask)}; task {task.name!r} does not "
                             f"(use target: action)")
        steps = [(o, u) for d in ctx.demos for o, u in zip(d.observations, d.actions,
                                                          strict=False)]
        if ctx["n_demos"] > len(steps):  # the demos stage rolls out demo_steps of them
            raise ValueError(f"n_demos: {ctx['n_demos']} requested but the expert rollouts "
                             f"hold {len(steps)} steps")
        steps = steps[: ctx["n_demos"]]
        label = task.demo_subgoal if contracts.declares(task, LabelledDemos) else getattr(
            task, "subgoal_of", None)
        x = np.stack([state_features(task, o) for o, _ in steps])
        y = np.stack([regression_target(task, o, label(o, u)) if ctx["target"] == "subgoal"
                      else np.asarray(u, dtype=np.float64).ravel() for o, u in steps])
        from methods.supervised.regressors import regressor

        model = regressor(ctx["model"], ctx.params, len(x), int(ctx.rng.integers(2**31)))
        model.fit(x, y)
        ctx.record("train_r2", float(model.score(x, y)))
        ctx.log.info("%s on %d decisions (%d features -> %d outputs), training R^2 %.3f",
                     ctx["model"], len(x), x.shape[1], y.shape[1], model.score(x, y))
        return {"model": model, "target": ctx["target"], "samples": len(x)}

    def policy(self, task, ctx):
        return ImitationPolicy(task, ctx.fitted["model"], ctx.fitted["target"], ctx["l"])
