"""Value approximation: the one-step FOP plus a quadratic terminal cost fitted to the
expert's cost-to-go (after Abdufattokhov, Zanon and Bemporad, CDC 2021), acting alone.

The sampled states are the expert's (the states its first ``n_demos`` decisions lead to,
each decision perturbed by ``demo_noise`` as bilevel-learned's demos are)
plus ``perturbed_states`` off its path: at an expert step t the decision u_t + e
(:func:`methods.bilevel.perturb`, noise ``state_noise`` relative to the action's scale,
projected to feasibility), the state it leads to, and as its target minus the reward the
expert then collects over ``value_horizon`` steps from there (the episode replayed from its
seed with the recorded actions up to t), so that V is fitted where the short-sighted
controller goes, not only along the expert's path."""

from __future__ import annotations

import numpy as np

from bench import Param, method
from bench.core.api import Method, Trajectory
from methods.bilevel import DEMO_PARAMS, perturb
from methods.terminal import (
    ACTING_PARAMS,
    TERMINAL_PARAMS,
    TerminalCost,
    check_horizon,
    terminal_outputs,
    terminal_policy,
    terminal_state_of,
)
from methods.terminal.value import fit_quadratic_value, sample_steps, value_samples
from tasks.protocols import FOPTask


@method
class ValueApprox(Method):
    """Fit: V(x) = x'Qx + q'x + c0 (Q PSD) by least squares on the expert's cost-to-go at
    the states its first ``n_demos`` decisions lead to (optionally decreasing by the stage
    cost along its path); act: min the cost of ``horizon`` steps + V of the state after."""

    name = "value-approx"
    needs_demos = True
    requires = (FOPTask,)
    parameters = {
        "n_demos": Param(100, "expert decisions whose next states are sampled", low=2),
        "demo_noise": DEMO_PARAMS["demo_noise"],
        "value_horizon": Param(10, "steps of the expert's reward summed as the cost-to-go "
                                   "(fewer at the end of an episode)", low=1),
        "perturbed_states": Param(100, "sampled states off the expert's path: its decision "
                                       "at one of its first steps, perturbed", low=0),
        "state_noise": Param(0.3, "noise of a perturbed decision, relative to the "
                                  "action's scale", low=0.0),
        "value_intercept": Param("per-step", "one: a single V(x), as in the method's source (a "
                                        "time-invariant regulation task); per-step: an "
                                        "intercept per time step of the episode beside Q "
                                        "and q, a constant that no decision sees",
                                 choices=("one", "per-step")),
        "decrease": Param(False, "impose the source's decrease condition V(x_{t+1}) - V(x_t) "
                                 "<= -l_{t+1} on the expert's successive states (a "
                                 "regulation task only: one whose cost vanishes at a set "
                                 "point, e.g. the robot's goal)"),
        **TERMINAL_PARAMS,
        **ACTING_PARAMS,
    }
    test_params = {"n_demos": 6, "value_horizon": 2, "perturbed_states": 3}

    @classmethod
    def demo_steps(cls, params):
        return int(params.get("n_demos", cls.parameters["n_demos"].default))

    def fit(self, task, ctx):
        def state_of(obs, u):
            return terminal_state_of(task, obs, task.fop(obs), u, ctx["state_map"])

        check_horizon(task, ctx)
        if ctx["decrease"] and not getattr(task, "regulation", False):
            raise ValueError(f"decrease: task {task.name!r} is no regulation task (its cost "
                             f"does not vanish at a set point), so V need not decrease along "
                             f"the expert's path")
        def demo_state_of(obs, u):  # a noisy demonstrator: its decision perturbed, projected
            return state_of(obs, perturb(task, obs, u, ctx["demo_noise"], ctx.rng))

        x, y = value_samples(ctx.demos, ctx["n_demos"], ctx["value_horizon"], demo_state_of)
        decrease = successive_pairs(ctx.demos, len(y)) if ctx["decrease"] else None
        steps = [t for _, t in sample_steps(ctx.demos)]
        t_of = steps[:len(y)]
        if ctx["perturbed_states"]:
            xp, yp = perturbed_samples(task, ctx.demos, ctx["perturbed_states"],
                                       ctx["value_horizon"], ctx["state_noise"], state_of,
                                       ctx.rng)
            x, y = np.vstack([x, xp]), np.concatenate([y, yp])
            t_of += [steps[i % len(steps)] for i in range(len(yp))]
            ctx.record("perturbed_states", len(yp))
        groups = np.asarray(t_of) if ctx["value_intercept"] == "per-step" else None
        V = fit_quadratic_value(x, y, ridge=ctx["ridge"], form=ctx["terminal_form"],
                                groups=groups, decrease=decrease)
        resid, spread = V(x) - y, y - y.mean()
        if groups is not None:  # within each step: its intercept is no part of V
            for g in np.unique(groups):
                at = groups == g
                resid[at] -= resid[at].mean()
                spread[at] = y[at] - y[at].mean()
        r2 = 1.0 - float(np.sum(resid**2)) / max(float(np.sum(spread**2)), 1e-12)
        ctx.record("train_r2", r2)
        ctx.record("demos", len(y))
        ctx.log.info("value fit on %d states (dimension %d): R^2 %.3f", len(y), x.shape[1], r2)
        return {**V.to_dict(), "train_r2": r2}

    @classmethod
    def outputs(cls, fitted, trained):
        return terminal_outputs(fitted)

    def policy(self, task, ctx):
        return terminal_policy(task, TerminalCost.from_dict(ctx.fitted), ctx)


def successive_pairs(trajectories: list[Trajectory], n: int) -> tuple[np.ndarray, np.ndarray]:
    """The decrease condition's pairs among the first ``n`` expert samples (in
    :func:`sample_steps`' order): (k, k + 1) where sample k + 1 is the next step of the same
    episode, with the stage cost between them, l = -r_{t+1} (the reward of the decision
    that leads from x_t to x_{t+1})."""
    steps = sample_steps(trajectories)[:n]
    pairs, costs = [], []
    for k in range(len(steps) - 1):
        (traj, t), (nxt, t1) = steps[k], steps[k + 1]
        if nxt is traj and t1 == t + 1:
            pairs.append((k, k + 1))
            costs.append(-float(traj.rewards[t + 1]))
    return np.asarray(pairs, dtype=int).reshape(-1, 2), np.asarray(costs)


def perturbed_samples(task, trajectories: list[Trajectory], n: int, horizon: int,
                      noise: float, state_of, rng: np.random.Generator
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) at ``n`` states off the expert's path, one at each of its first ``n`` steps
    (cycling over them when n is larger): x = ``state_of(obs_t, u')`` for the perturbed
    decision u' and y = -(r_{t+1} + ... + r_{t+horizon}) of the expert acting after it.
    Each episode is replayed from its seed with the recorded actions, which needs a task
    whose episode is fixed by its seed and its actions (every shipped task)."""
    steps = sample_steps(trajectories)
    if not steps:
        raise ValueError("perturbed_states: the expert rollouts hold no steps")
    if any(traj.seed is None for traj, _ in steps):
        raise ValueError("perturbed_states: an expert rollout has no seed to replay it from")
    expert = task.expert()
    xs, ys = [], []
    for i in range(n):
        traj, t = steps[i % len(steps)]
        env = task.training_env(traj.seed)
        obs, _ = env.reset(seed=traj.seed)
        for u in traj.actions[:t]:
            obs, *_ = env.step(u)
        u = perturb(task, obs, np.asarray(traj.actions[t], dtype=np.float64), noise, rng)
        xs.append(state_of(obs, u))
        obs, _, terminated, truncated, _ = env.step(u)
        if hasattr(expert, "reset"):
            expert.reset(traj.seed)
        total = 0.0
        for _ in range(horizon):
            if terminated or truncated:
                break
            obs, reward, terminated, truncated, _ = env.step(expert.act(obs))
            total += float(reward)
        ys.append(-total)
    return np.stack(xs), np.asarray(ys)
