"""A2C-GNN: the checkpoint rule and the heads' actions."""

import logging

import numpy as np
import pytest

from methods.rl.a2c_gnn import train_a2c

SCHEDULE = [5.0, 0.0, 0.0, 4.0, 4.0, 4.0]


class ScheduledEnv:
    """One-step episodes whose rewards follow SCHEDULE, whatever the action."""

    def __init__(self):
        self.episode = -1

    def reset(self, seed=None):
        self.episode += 1
        return {"t": 0}, {}

    def step(self, u):
        return {"t": 1}, SCHEDULE[self.episode], True, False, {}


class GraphTask:
    def __init__(self):
        self.env = ScheduledEnv()

    def make_env(self, seed):
        return self.env if seed else ScheduledEnv()  # the model-sizing probe gets its own

    training_env = make_env  # as bench.core.api.Task: training episodes are make_env's

    def graph(self, obs):
        n = 3
        return {"x": np.ones((n, 2), np.float32), "pair": np.zeros((n, n, 1), np.float32),
                "edge_index": np.array([[0, 1, 2], [1, 2, 0]]),
                "gaussian": np.array([True, False, False])}


@pytest.mark.parametrize("window, best", [(1, 5.0), (3, 4.0)])
def test_checkpoint_keeps_the_best_single_episode_or_window(window, best):
    actions = []
    trained = train_a2c(GraphTask(), lambda obs, a: actions.append(a) or a, "mixed",
                        len(SCHEDULE), 1e-3, 0.99, 8, 5.0, np.random.default_rng(1),
                        logging.getLogger("test"), checkpoint_window=window)
    assert trained["curve"] == SCHEDULE
    assert trained["best_reward"] == pytest.approx(best)
    # mixed actions: a distribution over the 3 nodes, then one z per node
    a = actions[0]
    assert a.shape == (6,) and a[:3].sum() == pytest.approx(1.0) and (a[:3] >= 0).all()


@pytest.mark.parametrize("head", ["node", "options", "mixed"])
def test_the_batched_episode_update_has_the_step_by_step_gradients(head):
    """One forward and backward over an episode's steps, after a rollout without
    gradients, gives the gradients of a forward per step (to float tolerance)."""
    import torch

    from methods.rl.a2c_gnn import GraphActorCritic, _distribution, _tensors, episode_terms

    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    n, steps = 4, 6
    model = GraphActorCritic(3, 2, head, hidden=16)
    graphs = [{"x": rng.normal(size=(n, 3)).astype(np.float32),
               "edge_index": np.array([[0, 1, 2, 3, 0], [1, 2, 3, 0, 2]]),
               "pair": rng.normal(size=(n, n, 2)).astype(np.float32),
               "gaussian": np.array([True, False, True, False])} for _ in range(steps)]
    with torch.no_grad():
        samples = [_distribution(model(*_tensors(g))[0], g).sample() for g in graphs]
    advantage = torch.as_tensor(rng.normal(size=steps), dtype=torch.float32)
    target = torch.as_tensor(rng.normal(size=steps), dtype=torch.float32)

    def gradients(logps, values):
        model.zero_grad()
        loss = -(logps * advantage).sum() + torch.nn.functional.smooth_l1_loss(
            values, target, reduction="sum")
        loss.backward()
        return [p.grad.clone() for p in model.parameters()]

    stepwise = []
    for g, sample in zip(graphs, samples, strict=True):
        out, value = model(*_tensors(g))
        stepwise.append((_distribution(out, g).log_prob(sample).sum(), value))
    one = gradients(torch.stack([lp for lp, _ in stepwise]),
                    torch.stack([v for _, v in stepwise]))
    logps, values = episode_terms(model, graphs, samples)
    assert torch.allclose(logps, torch.stack([lp for lp, _ in stepwise]), rtol=1e-5,
                          atol=1e-5)
    batched = gradients(logps, values)
    for a, b in zip(one, batched, strict=True):
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-5), (a - b).abs().max()
