"""Basic random search (Mania et al., 2018) over affine policies: a training-budget baseline."""

from __future__ import annotations

import numpy as np

from bench import Method, Param, method, rollout
from methods.common import LinearPolicy, features, needs_box_observation


@method
class RandomSearch(Method):
    """ARS v1: W <- W + step / (N sigma_R) sum_i [R(W + s d_i) - R(W - s d_i)] d_i."""

    name = "random-search"

    @classmethod
    def skip(cls, task):
        return needs_box_observation(cls, task)

    parameters = {
        "step_size": Param(0.02, "step size of the update", low=0.0),
        "directions": Param(8, "random directions per iteration", low=1),
        "exploration": Param(0.03, "std s of the perturbations", low=0.0),
    }
    budgets = {
        "smoke": {"iterations": 15},
        "quick": {"iterations": 100},
        "paper": {"iterations": 500},
    }

    def train(self, task, ctx):
        env = task.make_env(ctx.seed)
        low, high = env.action_space.low, env.action_space.high
        obs, _ = env.reset(seed=0)
        weights = np.zeros((features(obs).size, low.size))

        def episode_return(w, seed):
            return rollout(env, LinearPolicy(w, low, high), seed=int(seed)).total_reward

        curve = []
        for it in range(ctx.budget["iterations"]):
            deltas = ctx.rng.normal(size=(ctx["directions"], *weights.shape))
            seeds = ctx.rng.integers(2**31, size=ctx["directions"])
            s = ctx["exploration"]
            pairs = list(zip(deltas, seeds, strict=True))
            plus = np.array([episode_return(weights + s * d, sd) for d, sd in pairs])
            minus = np.array([episode_return(weights - s * d, sd) for d, sd in pairs])
            sigma = np.concatenate([plus, minus]).std() or 1.0
            weights = weights + ctx["step_size"] / (ctx["directions"] * sigma) * np.tensordot(
                plus - minus, deltas, axes=1)
            curve.append(float(np.mean(np.concatenate([plus, minus]))))
            ctx.log_episode(reward=curve[-1])
            ctx.log.info("iteration %d: mean return %.3f", it, curve[-1])
        return {"weights": weights, "curve": curve}

    def policy(self, task, ctx):
        space = task.make_env(ctx.seed).action_space
        return LinearPolicy(ctx.trained["weights"], space.low, space.high)
