"""A2C with a graph network (Gammelli et al., 2023): EdgeConv encoder, Dirichlet heads.

The task supplies ``graph(obs)``: node features ``x`` (n, d), message-passing edges
``edge_index`` (2, m) and pair features ``pair`` (n, n, k). Two heads:

- ``node``: one Dirichlet over the nodes (a distribution, e.g. the desired idle vehicles);
- ``options``: per node a Dirichlet over 2n + 1 options (n "trip to j", n "move to j",
  "stay"), scored from the two nodes' embeddings and the pair features;
- ``mixed``: a Dirichlet over the nodes and a Gaussian per node (used at the nodes the
  graph's ``gaussian`` mask marks, e.g. the warehouses' orders); the action is the
  concatenation [shares (n), z (n)].

Training is on-policy, one update per episode: discounted returns normalized, actor loss
-log pi(a) * (G - V), critic smooth-L1 to G, Adam, gradient-norm clipping; the parameters
of the best training episode are kept. The episode is rolled out without gradients and its
loss taken from one batched forward over its steps (:func:`episode_terms`). The caller's
``decode(obs, action) -> u`` turns the head's sample into the env's action (through the FOP,
or directly).
"""

from __future__ import annotations

import copy
import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from torch import nn
from torch_geometric.nn import EdgeConv

JITTER = 1e-3
HEADS = ("node", "options", "mixed")


def mlp(sizes: list[int]) -> nn.Sequential:
    """Linear layers with ReLU between them."""
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers[:-1])


class GraphActorCritic(nn.Module):
    """Shared EdgeConv encoder; a Dirichlet actor head and a critic summed over nodes."""

    def __init__(self, node_dim: int, pair_dim: int, head: str, hidden: int = 256) -> None:
        super().__init__()
        if head not in HEADS:
            raise ValueError(f"head: {head!r} is not one of {HEADS}")
        self.head = head
        self.conv = EdgeConv(mlp([2 * node_dim, hidden, hidden]), aggr="mean")
        z = node_dim + hidden
        self.critic = mlp([z, hidden, hidden, 1])
        if head in ("node", "mixed"):
            self.actor = mlp([z, hidden, hidden, 1])
        if head == "mixed":
            self.gauss_actor = mlp([z, hidden, hidden, 1])
            self.log_std = nn.Parameter(torch.tensor(-0.5))
        if head == "options":
            self.pair_actor = mlp([2 * z + pair_dim + 2, hidden, hidden, 1])
            self.stay_actor = mlp([z, hidden, hidden, 1])

    def forward(self, x: torch.Tensor, edge_index: torch.Tensor, pair: torch.Tensor,
                value: bool = True):
        """(head output, value) of one graph: the concentrations (n,) or (n, 2n + 1), or for
        ``mixed`` (concentrations (n,), Gaussian means (n,), log std); and a scalar, or None
        with ``value=False`` (the critic is skipped) (:meth:`forward_batch` of one step)."""
        out, v = self.forward_batch(x, edge_index, pair[None], 1, value)
        v = None if v is None else v[0]
        if isinstance(out, tuple):
            conc, mean, log_std = out
            return (conc[0], mean[0], log_std), v
        return out[0], v

    def forward_batch(self, x: torch.Tensor, edge_index: torch.Tensor, pair: torch.Tensor,
                      steps: int, value: bool = True):
        """:meth:`forward` of ``steps`` graphs of equal size at once: ``x`` (steps * n, d)
        and ``edge_index`` their disjoint union, ``pair`` (steps, n, n, k); the outputs gain
        a leading steps axis (values (steps,), or None with ``value=False``)."""
        h = torch.cat([x, torch.relu(self.conv(x, edge_index))], dim=-1)
        h = h.reshape(steps, -1, h.shape[-1])
        value = self.critic(h).squeeze(-1).sum(-1) if value else None
        if self.head in ("node", "mixed"):
            conc = nn.functional.softplus(self.actor(h)).squeeze(-1) + JITTER
            if self.head == "node":
                return conc, value
            return (conc, self.gauss_actor(h).squeeze(-1), self.log_std), value
        n = h.shape[1]
        hi = h[:, :, None, :].expand(steps, n, n, -1)
        hj = h[:, None, :, :].expand(steps, n, n, -1)
        scores = []
        for kind in (0, 1):  # trips, then moves
            tag = torch.zeros(steps, n, n, 2)
            tag[..., kind] = 1.0
            scores.append(self.pair_actor(torch.cat([hi, hj, pair, tag], dim=-1)).squeeze(-1))
        logits = torch.cat([scores[0], scores[1], self.stay_actor(h)], dim=-1)
        return nn.functional.softplus(logits) + JITTER, value


def _tensors(graph: dict[str, np.ndarray]):
    return (torch.as_tensor(graph["x"], dtype=torch.float32),
            torch.as_tensor(graph["edge_index"], dtype=torch.long),
            torch.as_tensor(graph["pair"], dtype=torch.float32))


class MixedDistribution:
    """A Dirichlet over the nodes and independent Gaussians at the masked nodes; samples
    are [shares (n), z (n)] (z is the mean where the mask is off)."""

    def __init__(self, conc, mean, log_std, mask: torch.Tensor) -> None:
        self.dirichlet = torch.distributions.Dirichlet(conc)
        self.normal = torch.distributions.Normal(mean, log_std.exp().expand_as(mean))
        self.mask, self.mu = mask, mean

    def sample(self) -> torch.Tensor:
        z = torch.where(self.mask, self.normal.sample(), self.mu.detach())
        return torch.cat([self.dirichlet.sample(), z])

    def log_prob(self, x: torch.Tensor) -> torch.Tensor:
        n = self.mu.shape[0]
        gauss = self.normal.log_prob(x[n:])[self.mask].sum()
        return self.dirichlet.log_prob(x[:n]) + gauss

    @property
    def mean(self) -> torch.Tensor:
        return torch.cat([self.dirichlet.mean, self.mu])


def episode_terms(model: GraphActorCritic, graphs: list[dict[str, np.ndarray]],
                  samples: list[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """(log pi(a_t | s_t), V(s_t)) for every step of an episode, from one forward and one
    backward over all its graphs (the rollout ran without gradients): the same values as a
    forward per step, summed in another order."""
    steps = len(graphs)
    n = graphs[0]["x"].shape[0]
    x = torch.cat([torch.as_tensor(g["x"], dtype=torch.float32) for g in graphs])
    edges = torch.cat([torch.as_tensor(g["edge_index"], dtype=torch.long) + t * n
                       for t, g in enumerate(graphs)], dim=1)
    pair = torch.stack([torch.as_tensor(g["pair"], dtype=torch.float32) for g in graphs])
    out, values = model.forward_batch(x, edges, pair, steps)
    sample = torch.stack(samples)
    if isinstance(out, tuple):  # mixed: Dirichlet shares, Gaussians at the masked nodes
        conc, mean, log_std = out
        mask = torch.stack([torch.as_tensor(g.get("gaussian", np.ones(n, bool)))
                            for g in graphs])
        gauss = torch.distributions.Normal(mean, log_std.exp().expand_as(mean))
        logp = torch.distributions.Dirichlet(conc).log_prob(sample[:, :n]) + torch.where(
            mask, gauss.log_prob(sample[:, n:]), torch.zeros(())).sum(-1)
        return logp, values
    logp = torch.distributions.Dirichlet(out).log_prob(sample)
    return (logp.sum(-1) if logp.dim() > 1 else logp), values


def _entropy(dist) -> float:
    """The policy's entropy at a step (the Dirichlet part of a mixed head plus its
    Gaussian part on the masked nodes)."""
    with torch.no_grad():
        if isinstance(dist, MixedDistribution):
            gauss = dist.normal.entropy()[dist.mask].sum()
            return float(dist.dirichlet.entropy().sum() + gauss)
        return float(dist.entropy().sum())


def _distribution(out, graph: dict[str, np.ndarray]):
    """The head's action distribution (Dirichlet, or :class:`MixedDistribution`)."""
    if isinstance(out, tuple):
        mask = torch.as_tensor(graph.get("gaussian", np.ones(out[1].shape[0], bool)))
        return MixedDistribution(*out, mask)
    return torch.distributions.Dirichlet(out)


class GraphPolicy:
    """Evaluation policy: the Dirichlet mean, decoded into an action."""

    def __init__(self, task: Any, model: GraphActorCritic,
                 decode: Callable[[Any, np.ndarray], np.ndarray], counters: Any = None) -> None:
        self.task, self.model, self.decode = task, model, decode
        self._counters = counters
        self.model.eval()

    @property
    def counters(self) -> dict[str, int]:
        return dict(self._counters()) if callable(self._counters) else {}

    def act(self, obs: Any) -> np.ndarray:
        with torch.no_grad():
            graph = self.task.graph(obs)
            out, _ = self.model(*_tensors(graph), value=False)
            mean = _distribution(out, graph).mean
        return self.decode(obs, mean.numpy().astype(np.float64))


def build_model(task: Any, head: str, hidden: int) -> GraphActorCritic:
    """A network sized for the task's graph features."""
    env = task.make_env(0)
    obs, _ = env.reset(seed=0)
    graph = task.graph(obs)
    return GraphActorCritic(graph["x"].shape[1], graph["pair"].shape[-1], head, hidden)


def train_a2c(task: Any, decode: Callable[[Any, np.ndarray], np.ndarray], head: str,
              episodes: int, lr: float, gamma: float, hidden: int, grad_clip: float,
              rng: np.random.Generator, log: logging.Logger,
              checkpoint_window: int = 1,
              on_episode: Callable[..., None] | None = None) -> dict[str, Any]:
    """Train on fresh episodes (seeds from ``rng``); returns the best parameters and the
    learning curve (the reward of each training episode). The kept parameters are those
    after the episode with the highest training reward (``checkpoint_window`` = 1, the
    paper's rule) or the highest mean reward over the last ``checkpoint_window`` episodes
    (robust to one lucky episode). ``on_episode(**scalars)`` (the harness's
    ``Context.log_episode``) receives each episode's reward, losses, entropy and speed."""
    model = build_model(task, head, hidden)
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    env = task.training_env(int(rng.integers(2**31)))
    best, best_state, curve = -np.inf, copy.deepcopy(model.state_dict()), []
    for episode in range(episodes):
        started = time.perf_counter()
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        graphs, samples, rewards, entropies = [], [], [], []
        done = False
        while not done:  # the rollout needs no gradients: episode_terms recomputes them
            graph = task.graph(obs)
            with torch.no_grad():
                out, _ = model(*_tensors(graph), value=False)  # the actor alone
                dist = _distribution(out, graph)
                entropies.append(_entropy(dist))
                sample = dist.sample()
            u = decode(obs, sample.numpy().astype(np.float64))
            obs, reward, terminated, truncated, _ = env.step(u)
            graphs.append(graph)
            samples.append(sample)
            rewards.append(float(reward))
            done = terminated or truncated
        returns, g = [], 0.0
        for r in reversed(rewards):
            g = r + gamma * g
            returns.insert(0, g)
        ret = torch.tensor(returns, dtype=torch.float32)
        ret = (ret - ret.mean()) / (ret.std() + 1e-8) if len(returns) > 1 else ret * 0
        logps, values_t = episode_terms(model, graphs, samples)
        advantage = ret - values_t.detach()
        actor = -(logps * advantage).sum()
        critic = nn.functional.smooth_l1_loss(values_t, ret, reduction="sum")
        loss = actor + critic
        optimizer.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(model.parameters(), grad_clip)
        optimizer.step()
        total = float(sum(rewards))
        curve.append(total)
        if on_episode is not None:
            seconds = time.perf_counter() - started
            on_episode(reward=total, actor_loss=float(actor.detach()),
                       critic_loss=float(critic.detach()),
                       entropy=float(np.mean(entropies)), steps=len(rewards),
                       steps_per_s=len(rewards) / seconds if seconds > 0 else None)
        score = float(np.mean(curve[-checkpoint_window:]))
        if len(curve) >= min(checkpoint_window, episodes) and score > best:
            best, best_state = score, copy.deepcopy(model.state_dict())
        if episode % max(1, episodes // 10) == 0:
            log.info("episode %d/%d: reward %.1f (best %.1f)", episode + 1, episodes, total,
                     best)
    return {"state_dict": best_state, "curve": curve, "best_reward": best, "head": head,
            "hidden": hidden}


def load_model(task: Any, trained: dict[str, Any]) -> GraphActorCritic:
    """The trained network from a ``train_a2c`` artifact."""
    model = build_model(task, trained["head"], trained["hidden"])
    model.load_state_dict(trained["state_dict"])
    return model
