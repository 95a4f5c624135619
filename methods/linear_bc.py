"""Behaviour cloning of an affine policy by ridge regression on (noisy) expert demos."""

from __future__ import annotations

import numpy as np

from bench import Method, Param, method
from methods.common import LinearPolicy, features, needs_box_observation


@method
class LinearBC(Method):
    """Fitted linear policy: W = argmin sum_t ||W'[x_t, 1] - u_t||^2 + ridge ||W||^2."""

    name = "linear-bc"
    needs_demos = True

    @classmethod
    def skip(cls, task):
        return needs_box_observation(cls, task)

    parameters = {
        "n_demos": Param(2, "expert episodes used (at most the profile's demo_episodes)", low=1),
        "demo_noise": Param(0.0, "std of Gaussian noise added to the expert's actions", low=0.0),
        "ridge": Param(1e-6, "ridge penalty on W", low=0.0),
    }
    test_params = {"n_demos": 1}

    def fit(self, task, ctx):
        demos = ctx.demos[: ctx["n_demos"]]
        x = np.array([features(o) for d in demos for o in d.observations[:-1]])
        u = np.array([np.asarray(a, dtype=np.float64).ravel() for d in demos for a in d.actions])
        u = u + ctx.rng.normal(scale=ctx["demo_noise"], size=u.shape)
        gram = x.T @ x + ctx["ridge"] * np.eye(x.shape[1])
        weights = np.linalg.lstsq(gram, x.T @ u, rcond=None)[0]
        ctx.log.info("fitted W on %d samples from %d demos", len(x), len(demos))
        return {"weights": weights, "samples": len(x)}

    def policy(self, task, ctx):
        space = task.make_env(ctx.seed).action_space
        return LinearPolicy(ctx.fitted["weights"], space.low, space.high)
