"""An AV training episode of the bi-level methods (pytest-benchmark; ``make benchmark``).

The synthetic city at its quick defaults, the A2C-GNN upper level over the FOP:

- bilevel-original: the LP FOP (HiGHS);
- bilevel-learned: the QP FOP (stability weight l = 0.01, K = 2 ReLU terms; Clarabel).

Each is timed with the episode's update as it is (``batched``: a rollout without gradients,
then one forward and backward over the episode's steps) and as it was (``stepwise``: a
forward with gradients at every step, kept here as the baseline), and the QP with and without
the variables its bounds fix substituted before Clarabel. All of one run, on one machine:
the ratios are the gains.
"""

import logging

import numpy as np
import pytest
import torch
from torch import nn

from bench.core import registry
from methods.bilevel import FOPDecoder
from methods.rl.a2c_gnn import _distribution, _tensors, build_model, episode_terms
from methods.structured import FOP
from methods.structured.forward import _ClarabelQP

LOG = logging.getLogger("bench")


def setup_module():
    torch.set_num_threads(1)  # as in every stage (bench.engine.stages.seed_everything)


def _fop(kind: str, m: int, eliminate: bool) -> FOP:
    if kind == "original":
        return FOP()
    rng = np.random.default_rng(0)
    theta = rng.normal(scale=0.5, size=(2, m))
    fop = FOP(theta, np.zeros(2), l=0.01)
    fop._clarabel = _ClarabelQP(eliminate=eliminate)
    return fop


def _episode(task, model, optimizer, decode, seed: int, batched: bool) -> float:
    """One training episode and its update (actor-critic loss of a2c_gnn.train_a2c)."""
    env = task.training_env(seed)
    obs, _ = env.reset(seed=seed)
    graphs, samples, logps, values, rewards = [], [], [], [], []
    done = False
    while not done:
        graph = task.graph(obs)
        if batched:
            with torch.no_grad():
                sample = _distribution(model(*_tensors(graph), value=False)[0],
                                       graph).sample()
        else:
            out, value = model(*_tensors(graph))
            dist = _distribution(out, graph)
            sample = dist.sample()
            logps.append(dist.log_prob(sample).sum())
            values.append(value)
        obs, reward, terminated, truncated, _ = env.step(
            decode(obs, sample.numpy().astype(np.float64)))
        graphs.append(graph)
        samples.append(sample)
        rewards.append(float(reward))
        done = terminated or truncated
    ret = torch.tensor(np.cumsum(rewards[::-1])[::-1].copy(), dtype=torch.float32)
    ret = (ret - ret.mean()) / (ret.std() + 1e-8)
    if batched:
        logp, value_t = episode_terms(model, graphs, samples)
    else:
        logp, value_t = torch.stack(logps), torch.stack(values)
    loss = -(logp * (ret - value_t.detach())).sum() + nn.functional.smooth_l1_loss(
        value_t, ret, reduction="sum")
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    return float(sum(rewards))


@pytest.mark.parametrize("update", ["stepwise", "batched"])
@pytest.mark.parametrize("kind, eliminate", [("original", True), ("learned", False),
                                             ("learned", True)])
def test_av_training_episode(benchmark, kind, eliminate, update):
    task = registry.get_task("av")()
    torch.manual_seed(0)
    model = build_model(task, getattr(task, "subgoal_head", "node"), 256)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    obs, _ = task.make_env(0).reset(seed=0)

    m = task.fop(obs).m
    decode = FOPDecoder(task, _fop(kind, m, eliminate))
    seeds = iter(range(1000))
    benchmark.extra_info.update(method=f"bilevel-{kind}", update=update,
                                fixed_substituted=eliminate)
    benchmark.pedantic(lambda: _episode(task, model, optimizer, decode, next(seeds),
                                        update == "batched"),
                       rounds=24, warmup_rounds=2, iterations=1)
