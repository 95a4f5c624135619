"""What the pinned kernels cost (``bench.core.kernels``): the upper level's forward, backward and
Adam step on an AV-sized graph (16 regions, fully connected) and a SAC-sized MLP update
(batch 64, hidden 256). Run the suite once as it is and once with ``BENCH_KERNELS=native``;
the ratio of the two runs is the pin's cost on that machine.
"""

import torch
from torch import nn

from bench.core import kernels
from methods.rl.a2c_gnn import GraphActorCritic, mlp

N_NODES, NODE_DIM = 16, 6


def setup_module():
    torch.set_num_threads(1)  # as in every stage (bench.engine.stages.seed_everything)


def _step(model: nn.Module, optimizer: torch.optim.Optimizer, loss_of) -> float:
    optimizer.zero_grad()
    loss = loss_of()
    loss.backward()
    optimizer.step()
    return float(loss)


def test_a2c_gnn_update(benchmark):
    torch.manual_seed(0)
    model = GraphActorCritic(NODE_DIM, 0, "node")
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    x = torch.randn(N_NODES, NODE_DIM)
    edges = torch.tensor([(i, j) for i in range(N_NODES) for j in range(N_NODES) if i != j]).T
    pair = torch.zeros(N_NODES, N_NODES, 0)

    def loss_of():
        conc, value = model(x, edges, pair)
        dist = torch.distributions.Dirichlet(conc)
        return -dist.log_prob(dist.rsample()) + value ** 2

    benchmark.extra_info["kernels"] = kernels.in_force()["level"]
    benchmark(_step, model, optimizer, loss_of)


def test_sac_mlp_update(benchmark):
    torch.manual_seed(0)
    model = mlp([8, 256, 256, 2])
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-4)
    batch = torch.randn(64, 8)
    benchmark.extra_info["kernels"] = kernels.in_force()["level"]
    benchmark(_step, model, optimizer, lambda: (model(batch) ** 2).mean())
