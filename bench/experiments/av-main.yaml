# The paper's AV table: MPC (oracle) against the bi-level framework with the original and
# the learned lower level, and end-to-end RL, on the seeded synthetic city.
name: av-main
description: >
  AV rebalancing on a 3 x 4 synthetic city with a west-to-east peak-hour commute.
  mpc-oracle plans 10 steps ahead with the true demand; bilevel-original and
  bilevel-learned train an A2C-GNN over the one-step FOP, without and with ReLU terms
  learned by inverse optimization from expert demos; e2e-rl outputs the flows directly.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  no-rebalancing: {}
  # 20 demos and the alternating heuristic (2 restarts): the paper's 100 demos and exact MIP
  # do not fit the quick budget (av-n-demos and av-inverse-solver measure both)
  bilevel-learned: {}
  bilevel-original: {}
  inverse-mpc: {}
  e2e-rl: {}
reference: main_av
report:
  table: [reward, served_demand]
  gap_closed:
    oracle: mpc-oracle
    original: bilevel-original
    learned: bilevel-learned
    metric: reward
profiles:
  smoke:
    grid:
      seed: [0]
  quick:
    grid:
      seed: [0, 1, 2, 3, 4]
  # the paper's Inv-Bi-level: 100 expert decisions, the inverse problem solved exactly
  paper:
    methods:
      bilevel-learned: {n_demos: 100, solver: scip}
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
