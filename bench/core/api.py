"""The plug-in contract: what a task and a method declare and implement.

A **task** is one folder under ``tasks/`` holding a :class:`Task` subclass. It makes the
environment (a gymnasium.Env whose action is the low-level control u), offers an expert
(the oracle MPC) and turns an episode into the paper's metrics. Anything more a method
needs of a task is a ``typing.Protocol`` (the shipped ones in ``tasks/protocols.py``) that
the task declares by inheriting it; the method lists the protocols it needs in
``requires`` (or per task in ``requirements``) and the harness checks the declarations
generically (:mod:`bench.core.contracts`) before anything runs. ``skip`` on either side says why
a pair does not apply (benchopt's ``skip``).

A **method** is one module under ``methods/`` holding a :class:`Method` subclass. The
harness runs its stages in order; each optional hook that a method overrides becomes a
stage of its own, keyed by a content hash of its inputs and cached in the store:

    demos    (harness)  expert rollouts of the task, when ``needs_demos``
    fit      (method)   e.g. inverse optimization, supervised learning     -> artifact
    train    (method)   e.g. RL with the profile's budget                  -> artifact
    evaluate (harness)  ``policy()`` run on fixed evaluation seeds, ``act`` timed

Plug-ins declare, the harness does: timing, seeding, caching, logging and parallelism
belong to the harness. Register a class with :func:`bench.core.registry.task` or
:func:`bench.core.registry.method`; outside packages use the entry-point groups
``bench.tasks`` and ``bench.methods``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from bench.core.params import Param


@runtime_checkable
class Policy(Protocol):
    """What evaluation runs: ``act(obs) -> u``. ``reset(seed)`` is optional.

    A policy may expose ``counters: dict[str, int]`` (for example solver failures); the
    harness records them per episode as metrics. A policy may also expose
    ``episode_summary() -> dict[str, float]``: metrics of the episode it just ran (for
    example means over its steps), read after each evaluation episode.
    """

    def act(self, obs: Any) -> Any:
        """The action for observation ``obs``."""
        ...


@dataclass
class Trajectory:
    """One episode: observations o_0..o_T, actions u_0..u_{T-1}, rewards and infos."""

    observations: list[Any] = field(default_factory=list)
    actions: list[Any] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    infos: list[dict[str, Any]] = field(default_factory=list)
    seed: int | None = None
    step_times: list[float] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def total_reward(self) -> float:
        return float(np.sum(self.rewards)) if self.rewards else 0.0


def rollout(
    env: gym.Env,
    policy: Policy,
    seed: int,
    max_steps: int | None = None,
    timer: Any = None,
    reset_policy: bool = True,
) -> Trajectory:
    """Run ``policy`` in ``env`` from ``env.reset(seed=seed)`` until the episode ends.

    ``timer`` (a zero-argument clock such as ``time.perf_counter``) times each ``act``;
    ``policy.reset(seed)`` is called first when the policy has it and ``reset_policy``.
    """
    traj = Trajectory(seed=seed)
    obs, _ = env.reset(seed=seed)
    if reset_policy and hasattr(policy, "reset"):
        policy.reset(seed)
    traj.observations.append(obs)
    done, steps = False, 0
    while not done:
        if timer is not None:
            t0 = timer()
            action = policy.act(obs)
            traj.step_times.append(timer() - t0)
        else:
            action = policy.act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        traj.actions.append(action)
        traj.rewards.append(float(reward))
        traj.infos.append(info)
        traj.observations.append(obs)
        steps += 1
        done = terminated or truncated or (max_steps is not None and steps >= max_steps)
    return traj


@dataclass
class Context:
    """What a method's hooks receive: its parameters, seed, budget, inputs and a logger.

    ``rng`` is seeded by the harness from the cell's seed and the stage, so a stage gives
    the same numbers on every executor. ``demos`` holds expert trajectories when the
    method ``needs_demos``; ``fitted`` and ``trained`` hold the artifacts of earlier stages.
    """

    params: dict[str, Any]
    seed: int
    profile: str
    budget: dict[str, Any]
    rng: np.random.Generator
    log: logging.Logger
    demos: list[Trajectory] | None = None
    fitted: Any = None
    trained: Any = None
    diagnostics: dict[str, float | str] = field(default_factory=dict)
    """Scalars the stage recorded with :meth:`record` (kept in its meta.json)."""
    time_limit: str | None = None
    """Set by :meth:`hit_time_limit`: the stage's result was cut short by a wall clock."""
    episodes: list[dict[str, float]] = field(default_factory=list)
    """Per training episode, the scalars the stage logged with :meth:`log_episode`."""

    def __getitem__(self, name: str) -> Any:
        return self.params[name]

    def record(self, name: str, value: float | int | str | bool | None) -> None:
        """Keep a diagnostic scalar of this stage (e.g. an inverse fit's loss). The harness
        stores it in the stage's meta and gives each cell that uses the stage a column
        ``<stage>.<name>`` in runs.parquet; the report tables them."""
        if value is not None and not isinstance(value, str | bool):
            value = float(value)
        self.diagnostics[name] = value

    def log_episode(self, **scalars: float) -> None:
        """Log one training episode's scalars: ``reward`` (its return, which the report's
        learning curves draw), and whatever else the trainer has (losses, entropy,
        ``steps_per_s``). The harness keeps them as the stage's ``training.parquet``;
        ``bench show`` prints the last values."""
        self.episodes.append({k: float(v) for k, v in scalars.items() if v is not None})

    def hit_time_limit(self, reason: str) -> None:
        """Say that a wall-clock safety cap truncated this stage's result. Budgets must be
        deterministic (iterations, nodes, episodes); a cap that fires is recorded as
        ``time_limit`` in the stage's meta and shown in the report, never hidden."""
        self.time_limit = reason


class Plugin:
    """Shared declarations of tasks and methods."""

    name: ClassVar[str] = ""
    """Registry name used in experiment files and reports (kebab-case)."""
    version: ClassVar[str] = "1"
    """Bump to invalidate cached stages when behaviour changes without a change in what the
    code means (an input file, a library's behaviour)."""
    parameters: ClassVar[dict[str, Param]] = {}
    """Parameters with defaults; any of them can be a grid axis."""
    test_params: ClassVar[dict[str, Any]] = {}
    """A tiny configuration used by the generic plug-in tests and ``check_*``."""

    def __init__(self, **params: Any) -> None:
        from bench.core.params import resolve_params

        self.params = resolve_params(self.parameters, params, f"{self.kind} {self.name!r}")

    kind: ClassVar[str] = "plugin"


class Task(Plugin):
    """A decision-making problem. Subclasses set ``name``, ``parameters`` and implement
    :meth:`make_env`; everything else is optional.

    ``metrics`` maps each metric :meth:`episode_metrics` returns to ``"higher"`` or
    ``"lower"`` (which is better); reports use it to orient differences.
    ``settings`` overrides the harness's profile settings per profile, for example
    ``{"smoke": {"eval_episodes": 1}}``.
    """

    kind: ClassVar[str] = "task"
    metrics: ClassVar[dict[str, str]] = {"reward": "higher"}
    optional_metrics: ClassVar[tuple[str, ...]] = ()
    """Declared metrics that only some parameter settings produce."""
    conditional_metrics: ClassVar[dict[str, str]] = {}
    """metric -> condition metric: defined only on episodes where the condition is nonzero
    (NaN elsewhere); a cell averages it over those episodes, e.g. the path length of
    successful runs ``{"path_length_m": "success"}``."""
    flags: ClassVar[dict[str, tuple[str, float, str]]] = {}
    """metric -> (">" or "<", threshold, what it means): a run whose metric crosses the
    threshold marks its method with ``*`` in the report's tables (the paper marks methods
    that collide this way), e.g. ``{"collisions": (">", 0.0, "collided")}``."""
    observation: ClassVar[str] = "box"
    """``box`` (a flat array: generic methods can read it) or ``dict`` (structured)."""
    settings: ClassVar[dict[str, dict[str, Any]]] = {}

    def make_env(self, seed: int) -> gym.Env:
        """A fresh environment; its action is the low-level control and it refuses
        infeasible actions with a clear error."""
        raise NotImplementedError

    def expert(self) -> Policy:
        """The oracle policy (long-horizon MPC with a perfect forecast)."""
        raise NotImplementedError

    def training_env(self, seed: int) -> gym.Env:
        """The environment of a training episode (expert demos, RL): ``make_env`` unless
        the task trains on other episodes than it is evaluated on (e.g. random layouts)."""
        return self.make_env(seed)

    def episode_metrics(self, trajectory: Trajectory) -> dict[str, float]:
        """The paper's metrics of one episode. Default: ``reward`` = sum of rewards."""
        return {"reward": trajectory.total_reward}

    def record(self, trajectory: Trajectory) -> dict[str, np.ndarray]:
        """Arrays of one evaluation episode to keep for figures (default: none)."""
        return {}

    @classmethod
    def report_data(cls, runs: Any, exp_dir: Any) -> dict[str, Any]:
        """The data of the task's own report figures, ``{name: DataFrame}``, read from the
        store through ``bench.storage.results.Results(exp_dir)`` (``runs``: the finished rows of
        this task). The report keeps each frame as ``figures/<task>-<name>.csv``: keep
        them small (the points drawn, not the artifacts)."""
        return {}

    @classmethod
    def report_figures(cls, data: dict[str, Any], out_dir: Any) -> list[tuple[str, Any]]:
        """Draw the task's figures from ``data`` (:meth:`report_data`'s frames as read back
        from their CSV files) into ``out_dir``; return ``[(title, path)]``. No store here:
        a report re-renders from its data alone (``bench report --from``)."""
        return []

    @classmethod
    def merged_report_data(cls, runs: Any, experiment: dict[str, Any],
                           described: dict[Any, dict[str, str]]) -> dict[str, Any]:
        """The frames of :meth:`report_data` that are a function of the runs alone, computed
        again on the whole of a grid run in parts (``bench report --from PART ...``), where
        a part's frame would hold its own rows only: ``runs`` the whole's rows of this task,
        ``experiment`` the whole's, ``described`` the pivot's described columns by row value
        (``{value: {column: text}}``). A frame returned replaces the parts'; default none."""
        return {}

    @classmethod
    def skip(cls, method: type[Method]) -> tuple[bool, str]:
        """(True, why) when ``method`` does not apply to this task although the task
        offers what it requires; the planner skips such pairs and says why."""
        return False, ""


class Expert(Protocol):
    """What the harness's demos stage (and the oracle) needs of a task."""

    def expert(self) -> Policy:
        """The oracle policy: long-horizon MPC with a perfect forecast."""


class Method(Plugin):
    """A way to act in a task. Subclasses set ``name``, ``parameters`` and implement
    :meth:`policy`; :meth:`fit` and :meth:`train` are optional stages.

    ``needs_demos``: the harness rolls out the task's expert and passes ``ctx.demos``.
    ``requires``: the protocols (``typing.Protocol`` classes) a task must implement for
    this method; :meth:`requirements` can choose them per task, :meth:`skip` rule a pair
    out with a reason.
    ``budgets``: per profile (``smoke``, ``quick``, ``paper``) the budget values
    (training steps, time limits) that ``ctx.budget`` holds; the same keys in each.
    ``budget_stages``: the first stage that reads each budget key (default ``train``); a
    stage's ``ctx.budget`` and key hold only the keys of its own and earlier stages, so an
    RL budget moves no fit.
    """

    kind: ClassVar[str] = "method"
    needs_demos: ClassVar[bool] = False
    requires: ClassVar[tuple[type, ...]] = ()
    budgets: ClassVar[dict[str, dict[str, Any]]] = {}
    budget_stages: ClassVar[dict[str, str]] = {}
    metrics: ClassVar[dict[str, str]] = {}
    """Metrics this method's policies report beyond the task's (``episode_summary``), each
    with its direction, ``higher`` or ``lower``."""

    @classmethod
    def requirements(cls, task: type[Task]) -> tuple[type, ...]:
        """The protocols ``task`` must implement for this method (default ``requires``, and
        :class:`Expert` when the method needs demos)."""
        return (*cls.requires, *((Expert,) if cls.needs_demos else ()))

    @classmethod
    def demo_steps(cls, params: dict[str, Any]) -> int:
        """Expert decisions (steps) this method's fit needs with ``params``: the demos
        stage rolls out episodes until it holds that many (at least the profile's
        ``demo_episodes``). Default 0: the episodes alone."""
        return 0

    @classmethod
    def skip(cls, task: type[Task]) -> tuple[bool, str]:
        """(True, why) when this method does not apply to ``task`` (e.g. it needs a flat
        observation); the planner skips such pairs and says why."""
        return False, ""

    def fit(self, task: Task, ctx: Context) -> Any:
        """Optional stage: learn from demos (or anything else); returns an artifact."""
        raise NotImplementedError

    def train(self, task: Task, ctx: Context) -> Any:
        """Optional stage: training with ``ctx.budget``; ``ctx.fitted`` holds fit's result."""
        raise NotImplementedError

    def policy(self, task: Task, ctx: Context) -> Policy:
        """The policy to evaluate, built from ``ctx.fitted`` / ``ctx.trained``."""
        raise NotImplementedError

    @classmethod
    def outputs(cls, fitted: Any, trained: Any) -> dict[str, Any]:
        """Named results of this method's stages that other code (task figures, reports)
        may read, e.g. learned cost terms as arrays; the artifacts' own layout stays the
        method's business. Default: none."""
        return {}

    @classmethod
    def stages_for(cls, params: dict[str, Any]) -> tuple[str, ...]:
        """The stages a cell with method parameters ``params`` runs before its evaluation
        (default: every stage of the method; e.g. a fit judged on held-out states needs no
        training)."""
        return cls.stages()

    @classmethod
    def stages(cls) -> tuple[str, ...]:
        """The method's own stages, in order: a subset of ("fit", "train")."""
        return tuple(
            s for s in ("fit", "train") if getattr(cls, s) is not getattr(Method, s)
        )
