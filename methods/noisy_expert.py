"""The noisy demonstrator: the expert's actions with the demos' noise, projected back to
feasibility (the paper's appendix "Sensitivity to Data Noise" compares the bi-level
framework whose lower level was learned from such demos with it)."""

from __future__ import annotations

from typing import Any

import numpy as np

from bench import Method, Param, method
from bench.core.api import Expert
from methods.bilevel import perturb
from tasks.protocols import ProjectedAction


class NoisyExpertPolicy:
    """u = project(u_E + e), e ~ N(0, (noise ||u_E|| / sqrt(m))^2 I), the noise of each
    episode drawn from its own seed."""

    def __init__(self, task: Any, noise: float, seed: int) -> None:
        self.task, self.noise, self.seed = task, noise, seed
        self.expert = task.expert()
        self.rng = np.random.default_rng([seed, 0])

    def reset(self, seed: int | None) -> None:
        if hasattr(self.expert, "reset"):
            self.expert.reset(seed)
        self.rng = np.random.default_rng([self.seed, 0 if seed is None else int(seed)])

    @property
    def counters(self) -> dict[str, int]:
        return dict(getattr(self.expert, "counters", {}) or {})

    def act(self, obs: Any) -> np.ndarray:
        return perturb(self.task, obs, self.expert.act(obs), self.noise, self.rng)


@method
class NoisyExpert(Method):
    """The expert with Gaussian noise on its actions (relative to their scale), projected."""

    name = "noisy-expert"
    requires = (Expert, ProjectedAction)
    parameters = {
        "demo_noise": Param(0.1, "std of the noise on each action, relative to its scale "
                                 "(as the bi-level methods' demo_noise)", low=0.0),
    }

    def policy(self, task, ctx):
        return NoisyExpertPolicy(task, ctx["demo_noise"], int(ctx.rng.integers(2**31)))
